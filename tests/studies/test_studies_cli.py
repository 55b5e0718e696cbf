"""``airship-casadi study``: a run, one-line errors, Ctrl-C then ``--resume``, the Dask options."""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from airship_casadi.cli import main

ROOT = Path(__file__).resolve().parents[2]
STEADY = """job = "modes"
title = "steady flight vs thrust"
[grid]
"controls.T_main" = [10.0, 20.0]
fuel_fraction = [1.0, 0.5]
"""


def cli(*args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "airship_casadi.cli", "study", *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_a_study_from_the_command_line(tmp_path, capsys):
    (tmp_path / "steady.toml").write_text(STEADY)
    out = tmp_path / "steady"
    code = main(["study", str(tmp_path / "steady.toml"), "--out", str(out), "--workers", "1"])
    err = capsys.readouterr().err
    assert code == 0
    assert "study modes [" in err and "4/4 100%, 0 failed, 0 left" in err
    assert "4 cases (4 ok, 0 failed, 0 lost; 4 run now)" in err and "on 1 local process" in err
    with (out / "table.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["controls.T_main"] for r in rows] == ["10.0", "10.0", "20.0", "20.0"]
    assert (out / "study.png").is_file()  # a two-axis study has its picture


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (STEADY.replace("fuel_fraction", "fuel_fracton"), "grid.fuel_fracton: unknown field"),
        (STEADY.replace("[1.0, 0.5]", "[]"), "grid.fuel_fraction: empty axis"),
        (STEADY.replace("[1.0, 0.5]", '["full"]'), "grid.fuel_fraction[0] must be a number"),
        (STEADY + "[modes]\nairpseed = 3.0\n", "modes.airpseed: unknown key"),
        ("job = 'modes'\n[grid\n", "not valid TOML"),
    ],
)
def test_a_bad_spec_is_one_line_and_exit_2(tmp_path, capsys, text, message):
    (tmp_path / "bad.toml").write_text(text)
    code = main(["study", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("airship-casadi study: error: ") and message in err
    assert not (tmp_path / "o").exists()


def test_an_output_that_cannot_be_a_folder_fails_before_any_case(tmp_path, capsys):
    (tmp_path / "steady.toml").write_text(STEADY)
    (tmp_path / "taken").write_text("a file")
    code = main(["study", str(tmp_path / "steady.toml"), "--out", str(tmp_path / "taken")])
    err = capsys.readouterr().err
    assert code == 2 and "exists and is not a folder" in err and "study modes [" not in err
    assert not (tmp_path / "taken.partial").exists()


@pytest.mark.parametrize("kind", ["root", "others_files"])
def test_an_output_folder_the_study_must_not_replace_is_refused_first(tmp_path, capsys, kind):
    (tmp_path / "steady.toml").write_text(STEADY)
    theirs = tmp_path / "theirs"
    theirs.mkdir()
    (theirs / "notes.txt").write_text("keep me")
    out, message = {
        "root": ("/", r"output folder '/': name a folder of its own"),
        "others_files": (str(theirs), r"holds files that are not an output set \(no MANIFEST"),
    }[kind]
    code = main(["study", str(tmp_path / "steady.toml"), "--out", out, "--workers", "1"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and re.search(message, err), err
    assert (theirs / "notes.txt").read_text() == "keep me"  # nothing ran, nothing replaced
    assert not list(tmp_path.glob("*.partial"))


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--tls-cert", "c.pem"], "--tls-ca-file, --tls-cert and --tls-key go together"),
        (
            ["--workers", "1", "--tls-ca-file", "a", "--tls-cert", "b", "--tls-key", "c"],
            "with a tls:// --scheduler",
        ),
        (["--dashboard"], "--dashboard applies to --local-cluster only"),
        (["--scheduler", "tls://127.0.0.1:1"], "is a TLS address: give the certificate files"),
        (["--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", "0"], "must be > 0"),
    ],
)
def test_the_dask_options_are_checked_before_connecting(tmp_path, capsys, options, message):
    pytest.importorskip("distributed")
    (tmp_path / "steady.toml").write_text(STEADY)
    try:
        code = main(
            ["study", str(tmp_path / "steady.toml"), "--out", str(tmp_path / "o"), *options]
        )
    except SystemExit as exc:  # an option argparse refuses
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and message in err, err
    assert not (tmp_path / "o.partial").exists()


def test_the_dask_options_need_the_extra(tmp_path, capsys, monkeypatch):
    (tmp_path / "steady.toml").write_text(STEADY)
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if it were not installed
    code = main(
        [
            "study",
            str(tmp_path / "steady.toml"),
            "--out",
            str(tmp_path / "o"),
            "--local-cluster",
            "2",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and 'pip install "airship_casadi[dask]"' in err and err.count("\n") == 1
    with pytest.raises(SystemExit) as exc:
        main(["study", "x.toml", "--out", "o", "--workers", "2", "--scheduler", "tcp://h:1"])
    assert exc.value.code == 2 and "not allowed with argument" in capsys.readouterr().err


# the pool's Ctrl-C in the default set; the one-process child's (its Ctrl-C is the interrupt
# tests' too, the resume on a pool the resume tests') is slow
@pytest.mark.parametrize("workers", ["2", pytest.param("1", marks=pytest.mark.slow)])
def test_ctrl_c_keeps_the_rows_and_resume_runs_the_rest(tmp_path, capsys, workers):
    """Ctrl-C of a study child (one process, or a pool); the resume then runs in this process,
    on the other kind of executor than the interrupted run."""
    spec = tmp_path / "map.toml"
    spec.write_text(
        'job = "modes"\n[grid]\n"tank.x" = {start = -0.9, stop = 0.9, num = 12}\n'
        "fuel_fraction = [0.5]\n"
    )
    out = tmp_path / "map"
    journal = tmp_path / "map.partial" / "journal.jsonl"
    run = cli(str(spec), "--out", str(out), "--workers", workers, "--chunk", "1", "--no-progress")
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and run.poll() is None:
        if journal.exists() and journal.read_text().count('"case"') >= 3:
            break
        time.sleep(0.02)
    run.send_signal(signal.SIGINT)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 130, err
    assert err.splitlines()[-1] == "airship-casadi study: interrupted"
    kept = journal.read_text().count('"case"')
    assert f"study: {kept} of 12 cases kept in" in err and 3 <= kept < 12
    assert journal.read_text().count('"status": "ok"') == kept  # no interrupt became a failure
    assert not out.exists()
    other = {"1": "2", "2": "1"}[workers]
    capsys.readouterr()
    code = main(["study", str(spec), "--out", str(out), "--resume", "--workers", other,
                 "--no-progress"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 0, err
    assert f"12 cases (12 ok, 0 failed, 0 lost; {12 - kept} run now)" in err
    with (out / "timings.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert sorted(int(r["case"]) for r in rows) == list(range(12))  # no case ran twice
    assert json.loads((out / "study.json").read_text())["sessions"] == 2


@pytest.mark.slow
def test_a_study_on_dask_workers_started_as_the_docs_say(tmp_path):
    """``dask scheduler`` and ``dask worker`` processes, then ``--scheduler ADDRESS``; and the same
    study on ``--local-cluster 2``: both give the table of local processes."""
    pytest.importorskip("distributed")
    (tmp_path / "steady.toml").write_text(STEADY)
    local = cli(str(tmp_path / "steady.toml"), "--out", str(tmp_path / "local"), "--no-progress")
    assert local.wait(120) == 0
    info = tmp_path / "scheduler.json"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "distributed.cli.dask_scheduler",
                "--scheduler-file",
                str(info),
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--dashboard-address",
                "127.0.0.1:0",
            ],
            env=env,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        deadline = time.monotonic() + 60
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        procs.append(
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "distributed.cli.dask_worker",
                    address,
                    "--nworkers",
                    "2",
                    "--nthreads",
                    "1",
                    "--host",
                    "127.0.0.1",
                ],
                env=env,
                stderr=subprocess.DEVNULL,
            )
        )
        remote = cli(
            str(tmp_path / "steady.toml"),
            "--out",
            str(tmp_path / "remote"),
            "--scheduler",
            address,
            "--no-progress",
        )
        _, err = remote.communicate(timeout=180)
        assert remote.returncode == 0, err
        assert f"the Dask scheduler at {address}" in err
    finally:
        for p in reversed(procs):
            p.terminate()
            p.wait(30)
    lc = cli(
        str(tmp_path / "steady.toml"),
        "--out",
        str(tmp_path / "lc"),
        "--local-cluster",
        "2",
        "--no-progress",
    )
    _, err = lc.communicate(timeout=180)
    assert lc.returncode == 0, err
    table = (tmp_path / "local" / "table.csv").read_bytes()
    assert (tmp_path / "remote" / "table.csv").read_bytes() == table
    assert (tmp_path / "lc" / "table.csv").read_bytes() == table


def _processes_running(marker: str) -> list[int]:
    """Pids of the processes whose command line holds ``marker``."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if marker in (d / "cmdline").read_bytes().decode(errors="replace"):
                    pids.append(int(d.name))
            except OSError:
                continue
    return pids


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads /proc")
@pytest.mark.parametrize(
    "delay",
    [0.0, 0.02, *(pytest.param(d, marks=pytest.mark.slow) for d in (0.01, 0.03, 0.05, 0.07))],
)
def test_ctrl_c_as_the_pool_starts_exits_at_once_and_leaves_no_worker(tmp_path, delay):
    """A Ctrl-C that lands while the pool forks its workers (within ~0.1 s of the journal's
    creation) was lost, or left a worker the pool did not know of, blocked on its pipe."""
    spec = tmp_path / "starting.toml"
    spec.write_text('job = "modes"\n[grid]\n"tank.x" = {start = -0.9, stop = 0.9, num = 30}\n')
    out = tmp_path / "map"
    run = cli(str(spec), "--out", str(out), "--workers", "2", "--chunk", "1", "--no-progress")
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and run.poll() is None:
            if (tmp_path / "map.partial" / "journal.jsonl").exists():  # the pool starts now
                break
            time.sleep(0.005)
        time.sleep(delay)
        run.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        _, err = run.communicate(timeout=10)  # a worker left behind would hold the pipe
        assert time.monotonic() - t0 < 5, err
        assert run.returncode == 130, err
        assert err.splitlines()[-1] == "airship-casadi study: interrupted"
        deadline = time.monotonic() + 5  # workers ending with their parent take a moment;
        while _processes_running(str(spec)) and time.monotonic() < deadline:  # an orphan stays
            time.sleep(0.02)
        assert _processes_running(str(spec)) == []  # no orphaned worker
    finally:
        for pid in _processes_running(str(spec)):
            os.kill(pid, signal.SIGKILL)
        run.kill()
