"""The command line answers at once: ``--help``, ``--version`` and every subcommand's parser are
built without CasADi, NumPy, matplotlib, SciPy or Dask; those come with the work."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from airship_casadi.cases.scenarios import SCENARIO_NAMES
from airship_casadi.cli import build_parser
from airship_casadi.cli.options import SCENARIO_CHOICES
from airship_casadi.errors import InputError

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("casadi", "numpy", "matplotlib", "scipy", "distributed", "dask", "hypothesis")
#: What no ``--help`` imports besides :data:`HEAVY`: the study machinery and the cases' modules
#: come with the work (the package's own plug-in only declares its entries), the process pools
#: with a study.
LIGHT = (
    "multiprocessing",
    "concurrent.futures",
    "airship_casadi.parallel",
    "airship_casadi.studies.run",
    "airship_casadi.studies.spec",
    "airship_casadi.cases.jobs",
    "airship_casadi.cases.problems",
    "airship_casadi.cases.missions",
    "airship_casadi.cases.scenarios",
    "airship_casadi.ocp.problem",
    "airship_casadi.model",
)
#: Each ``--help`` (and ``--version``) and what it imports of :data:`LIGHT` besides nothing:
#: the registry a help lists is imported with it (``study --help`` lists the jobs).
HELPS = {
    ("--help",): (),
    ("--version",): (),
    ("ocp", "--help"): (),
    ("ocp", "cruise", "--help"): (),
    ("study", "--help"): (),
    ("control", "--help"): (),
    ("control", "nmpc", "--help"): (),
    ("figures", "--help"): (),
    ("simulate", "--help"): (),
    ("trim", "--help"): (),
    ("export", "--help"): (),
    ("identify", "--help"): (),
    ("estimate", "--help"): (),
}
#: Registries whose modules a help may import, and those it must not (``ocp cruise --help``
#: lists the transcriptions, not the study jobs).
NOT_BY = {
    ("ocp", "cruise", "--help"): ("airship_casadi.studies.jobs", "airship_casadi.control.registry"),
    ("control", "nmpc", "--help"): ("airship_casadi.studies.jobs",),
    ("--help",): ("airship_casadi.registry",),
}

# One interpreter forks a child per command line: each child starts with nothing of the package
# imported, runs it and reports the modules it imported (a process each would cost ~0.2 s).
_PROBE = """
import json, os, sys
for argv in json.loads(sys.argv[1]):
    sys.stdout.flush()
    if os.fork() == 0:
        import contextlib, io
        with contextlib.redirect_stdout(io.StringIO()):
            from airship_casadi.cli import main
            try:
                status = main(argv)
            except SystemExit as exc:
                status = exc.code
        print(json.dumps([argv, status, sorted(sys.modules)]))
        sys.stdout.flush()
        os._exit(0)
    os.wait()
"""


@pytest.fixture(scope="module")
def imported() -> dict[tuple[str, ...], tuple[int, set[str]]]:
    """Each command line of :data:`HELPS`: its exit status and the modules it imported."""
    run = subprocess.run(
        [sys.executable, "-c", _PROBE, json.dumps([list(a) for a in HELPS])],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    rows = [json.loads(line) for line in run.stdout.splitlines()]
    return {tuple(argv): (status, set(modules)) for argv, status, modules in rows}


@pytest.mark.parametrize("argv", list(HELPS), ids=" ".join)
def test_help_and_version_import_nothing_heavy(imported, argv):
    status, modules = imported[argv]
    assert status in (0, None)
    assert [m for m in HEAVY if m in modules] == []
    allowed = HELPS[argv]
    light = [m for m in LIGHT if m not in allowed and any(n.startswith(m) for n in modules)]
    assert light == [], light
    assert [m for m in NOT_BY.get(argv, ()) if m in modules] == []


def test_the_study_help_lists_the_declared_jobs_without_their_modules(imported):
    """``study --help`` names the package's jobs and their help from their declarations."""
    run = subprocess.run(
        [sys.executable, "-m", "airship_casadi", "study", "--help"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    text = " ".join(run.stdout.split())
    assert run.returncode == 0 and "modes: trim, linearise the burning model" in text
    assert "closed_loop: fly the cruise task" in text
    assert not any(
        m.startswith("airship_casadi.cases.jobs") for m in imported["study", "--help"][1]
    )


def test_declared_entries_join_their_registry_on_first_use():
    from airship_casadi.registry import Registry, declare

    declare("startup probe", "late", "json:dumps", help="declared before the registry")
    probes = Registry("startup probe")
    assert repr(probes) == "Registry('startup probe', names=[])"  # nothing registered yet
    assert probes.names() == ("late",) and probes.help("late") == "declared before the registry"
    assert probes.get("late") is json.dumps
    with pytest.raises(InputError, match=r"startup probe must be one of \['late'\], got 'x'"):
        probes.get("x")
    declare("startup probe", "late", "json:loads", help="a plug-in declares it again")
    assert probes.get("late") is json.loads  # the later declaration replaces the entry


def test_the_parser_lists_the_scenarios_of_the_model():
    assert SCENARIO_CHOICES == SCENARIO_NAMES


def test_every_subcommand_has_a_description():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        assert p.description, name
        inner = [a for a in p._actions if a.dest == "controller"]
        for q in inner[0].choices.values() if inner else ():
            assert q.description, q.prog


def test_demo_offers_codegen(capsys):
    args = build_parser().parse_args(["demo", "--codegen", "auto"])
    assert args.codegen == "auto"


def test_figures_says_what_it_does_before_the_work(tmp_path):
    """Its first line comes at once, before the work (which here stops at once: no such parameter
    file)."""
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "airship_casadi",
            "figures",
            "--out",
            str(tmp_path / "f"),
            "--params",
            str(tmp_path / "missing.toml"),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    lines = run.stderr.splitlines()
    assert run.returncode == 2 and lines[0].startswith("airship-casadi figures: the paper's")
    assert lines[-1].startswith("airship-casadi figures: error:") and not (tmp_path / "f").exists()


@pytest.mark.slow
def test_demo_compiled_prints_what_the_virtual_machine_prints(capsys, tmp_path, monkeypatch):
    from airship_casadi.cli import main
    from airship_casadi.codegen import find_compiler

    if find_compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("AIRSHIP_CASADI_CACHE", str(tmp_path))
    assert main(["demo", "--thrust", "15"]) == 0
    plain = capsys.readouterr().out
    assert main(["demo", "--thrust", "15", "--codegen", "on"]) == 0
    assert capsys.readouterr().out == plain
