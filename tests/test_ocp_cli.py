"""The ``ocp`` subcommand: option errors (exit 2, one line) and a small full run; the notebook."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from airship_casadi.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    "argv, text",
    [
        (["ocp", "cruise", "--controls", "T_main,rudder"], "--controls must be names among"),
        (["ocp", "cruise", "--elevator-limit", "-3"], "must be > 0"),
        (["ocp", "cruise", "--intervals", "1"], "--intervals needs an integer >= 2"),
        (["ocp", "hover"], "invalid choice"),
    ],
)
def test_bad_options_exit_2_with_one_line(argv, text):
    proc = subprocess.run(
        [sys.executable, "-m", "airship_casadi.cli", *argv],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT), "PATH": ""},
    )
    assert proc.returncode == 2
    assert text in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_cli_cruise_writes_outputs(tmp_path, capsys):
    assert (
        main(["ocp", "cruise", "--horizon", "400", "--intervals", "8", "--out", str(tmp_path)]) == 0
    )
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["solver"]["status"] == "Solve_Succeeded"
    assert (
        summary["replay"]["max_pitch_deviation_deg"]
        < summary["uncompensated"]["max_pitch_deviation_deg"]
    )
    for name in ("plan.csv", "plan.npz", "plan.json", "replay.npz", "plan_vs_uncompensated.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert "iterations" in capsys.readouterr().out


def test_notebook_executes():
    nbformat = pytest.importorskip("nbformat")
    from nbclient import NotebookClient

    nb = nbformat.read(ROOT / "notebooks" / "03_optimal_control.ipynb", as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code")  # stored cleared
    NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(ROOT)}}
    ).execute()
