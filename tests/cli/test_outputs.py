"""Outputs are never half-written: atomic files and folders replaced as a whole."""

from __future__ import annotations

import os

import pytest

from airship_casadi.errors import InputError
from airship_casadi.outputs import (
    MANIFEST,
    OutputFolder,
    atomic_file,
    check_output,
    read_manifest,
    write_text,
)


def test_atomic_file_keeps_the_old_file_when_interrupted(tmp_path):
    target = tmp_path / "a.csv"
    write_text(target, "old\n")
    with pytest.raises(KeyboardInterrupt), atomic_file(target) as tmp:
        tmp.write_text("half of the new")
        raise KeyboardInterrupt
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["a.csv"]  # no temporary left behind


def test_atomic_file_needs_something_written(tmp_path):
    with pytest.raises(InputError, match="nothing was written"), atomic_file(tmp_path / "x"):
        pass


def test_output_folder_replaces_the_set_as_a_whole(tmp_path):
    target = tmp_path / "figures"
    with OutputFolder(target, command="first") as out:
        for name in ("fig02.png", "fig03.png", "comparison.md"):
            (out / name).write_text(f"first {name}")
    assert read_manifest(target)["command"] == "first"
    # an interrupted second run leaves the first set exactly as it was
    with pytest.raises(KeyboardInterrupt), OutputFolder(target, command="second") as out:
        (out / "fig02.png").write_text("second fig02.png")
        raise KeyboardInterrupt
    assert (target / "fig02.png").read_text() == "first fig02.png"
    assert read_manifest(target)["command"] == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figures"]
    # a completed second run replaces every file, and drops the ones it no longer writes
    with OutputFolder(target, command="second") as out:
        (out / "fig02.png").write_text("second fig02.png")
    assert sorted(p.name for p in target.iterdir()) == [MANIFEST, "fig02.png"]


def test_manifest_detects_a_mixed_or_incomplete_folder(tmp_path):
    target = tmp_path / "run"
    with OutputFolder(target) as out:
        (out / "a.txt").write_text("1")
    (target / "a.txt").write_text("changed by someone else")
    with pytest.raises(InputError, match="does not match"):
        read_manifest(target)
    with pytest.raises(InputError, match="no readable"):
        read_manifest(tmp_path)


def test_bad_targets_are_one_line_errors(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(InputError, match="exists and is not a folder"):
        OutputFolder(tmp_path / "file")
    with (
        pytest.raises(InputError, match="cannot create the folder"),
        atomic_file(tmp_path / "file" / "sub" / "x.csv"),
    ):
        pass


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into read-only folders")
def test_read_only_folder_is_a_one_line_error(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(InputError, match="permission denied"), atomic_file(ro / "x.csv"):
            pass
    finally:
        ro.chmod(0o700)


@pytest.mark.parametrize(
    "make, folder, match",
    [
        (lambda d: d / "taken", True, "exists and is not a folder"),
        (lambda d: d / "sub", False, "is a folder: give a file name"),
        (lambda d: d / "taken" / "x.csv", False, "is a file"),
        (lambda d: d / "taken" / "deeper" / "run", True, "is a file"),
        (lambda d: "/", True, "the root folder"),
        (lambda d: "/", False, "the root folder"),
        (lambda d: "", False, "empty"),
        (lambda d: d, True, "holds the working directory"),
        (lambda d: d / "sub" / "..", True, "holds the working directory"),
    ],
)
def test_an_output_that_cannot_be_written_is_refused_before_any_work(
    tmp_path, monkeypatch, make, folder, match
):
    (tmp_path / "taken").write_text("a file")
    (tmp_path / "sub").mkdir()
    monkeypatch.chdir(tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    with pytest.raises(InputError, match=match):
        check_output(make(tmp_path), folder=folder)
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing was created


def test_atomic_file_and_output_folder_refuse_what_check_output_refuses(tmp_path):
    (tmp_path / "sub").mkdir()
    with pytest.raises(InputError, match="is a folder"), atomic_file(tmp_path / "sub"):
        pass
    with pytest.raises(InputError, match="root folder"):
        OutputFolder("/")
    assert check_output(tmp_path / "new" / "deeper" / "x.csv").name == "x.csv"
    assert not (tmp_path / "new").exists()  # a check creates nothing
