"""The command line answers at once: ``--help``, ``--version`` and every subcommand's parser are
built without CasADi, NumPy, matplotlib, SciPy or Dask; those come with the work."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from airship_casadi.cases.scenarios import SCENARIO_NAMES
from airship_casadi.cli import build_parser
from airship_casadi.cli.options import SCENARIO_CHOICES

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("casadi", "numpy", "matplotlib", "scipy", "distributed", "dask", "hypothesis")

_PROBE = """
import sys
from airship_casadi.cli import main
try:
    main({argv!r})
except SystemExit:
    pass
print("heavy:", ",".join(m for m in {heavy!r} if m in sys.modules))
"""


@pytest.mark.parametrize(
    "argv",
    [
        ["--help"],
        ["--version"],
        ["study", "--help"],
        ["control", "nmpc", "--help"],
        ["ocp", "--help"],
        ["ocp", "cruise", "--help"],
        ["figures", "--help"],
    ],
)
def test_help_and_version_import_nothing_heavy(argv):
    run = subprocess.run(
        [sys.executable, "-c", _PROBE.format(argv=argv, heavy=HEAVY)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.splitlines()[-1] == "heavy: ", run.stdout.splitlines()[-1]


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
