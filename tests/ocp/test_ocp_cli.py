"""The ``ocp`` subcommand: option errors (exit 2, one line) and a small full run; the notebook."""

import json
from pathlib import Path

import pytest
from inprocess import run_cli

from airship_casadi.cli import main
from notebooks import execute, notebook_test

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(
    "argv, text",
    [
        (
            ["ocp", "cruise", "--controls", "T_main,rudder"],
            "--controls must be distinct names among",
        ),
        (["ocp", "cruise", "--elevator-limit", "-3"], "must be > 0"),
        (["ocp", "cruise", "--intervals", "1"], "--intervals needs an integer >= 2"),
        (["ocp", "hover"], "invalid choice"),
        (["ocp", "cruise", "--distance", "5"], "--distance is an option of 'ocp climb'"),
        (
            ["ocp", "gust", "--pitch-tolerance", "1"],
            "--pitch-tolerance is an option of 'ocp cruise'",
        ),
        (["ocp", "climb", "--gust-start", "3"], "--gust-start is an option of 'ocp gust'"),
        (["ocp", "cruise", "--no-such-option"], "unrecognized arguments: --no-such-option"),
        (
            ["ocp", "cruise", "--transcription", "shooting", "--degree", "2"],
            "--degree: not an option of --transcription shooting",
        ),
        (["ocp", "cruise", "--transcription", "spline"], "invalid choice"),
    ],
)
def test_bad_options_exit_2_with_one_line(argv, text, capsys):
    proc = run_cli(capsys, *argv)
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
    assert "MANIFEST.json" in {p.name for p in tmp_path.iterdir()}  # written as one set
    out = capsys.readouterr().out
    assert "iterations" in out and summary["transcription"] in out  # the summary says how
    assert summary["transcription"].startswith("collocation")  # the cruise's default
    assert summary["replay_check"]["bands_held"]


def test_each_problem_has_its_own_help(capsys):
    texts = {}
    for argv in (["ocp"], ["ocp", "cruise"], ["ocp", "climb"], ["ocp", "gust"]):
        with pytest.raises(SystemExit):
            main([*argv, "--help"])
        texts[" ".join(argv)] = " ".join(capsys.readouterr().out.split())
    assert len(set(texts.values())) == 4
    assert "--distance" in texts["ocp climb"] and "--distance" not in texts["ocp cruise"]
    assert "--pitch-tolerance" in texts["ocp cruise"] and "--gust-start" in texts["ocp gust"]
    assert "largest final time" in texts["ocp climb"] and "default 120" in texts["ocp gust"]


def test_cli_climb_reports_its_own_measures(tmp_path, capsys):
    """The climb is measured against its targets, not the cruise's straight path; its horizon
    has no float noise even with the final time on its bound."""
    argv = ["ocp", "climb", "--intervals", "10", "--out", str(tmp_path)]
    assert main(argv) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["transcription"].startswith("collocation")
    replayed = summary["replay"]
    assert set(replayed) == {
        "final_altitude_error_m",
        "final_north_error_m",
        "final_time_s",
        "fuel_used_kg",
        "max_abs_pitch_deg",
    }
    # 100 s intervals: the replay ends within centimetres of the targets (RK4 vs CVODES)
    assert abs(replayed["final_altitude_error_m"]) < 0.1
    assert abs(replayed["final_north_error_m"]) < 0.1
    assert summary["horizon_s"] == 1000.0  # minimum fuel: the final time on its bound, exactly
    assert "max_pitch_deviation_deg" not in capsys.readouterr().out


@notebook_test
def test_notebook_executes(monkeypatch):
    run = execute("03_optimal_control.ipynb", monkeypatch, ROOT, timeout=300)
    assert run.text.count("bands held: True") == 2  # collocation and shooting, both replayed
    assert "t0 =   150 s" in run.text
