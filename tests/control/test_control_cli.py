"""``airship-casadi control``: output folders, one-line errors, the comparison."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from inprocess import run_cli

from airship_casadi.cases.cruise import cruise_task
from airship_casadi.cli import main
from airship_casadi.control import GainSchedule
from airship_casadi.outputs import read_manifest

ROOT = Path(__file__).resolve().parents[2]


def test_scheduled_lqr_writes_a_complete_folder(tmp_path, capsys):
    out = tmp_path / "sched"
    assert main(["control", "scheduled-lqr", "--duration", "100", "--out", str(out)]) == 0
    files = set(read_manifest(out)["files"])
    assert {
        "trajectory.csv",
        "trajectory.npz",
        "log.csv",
        "log.npz",
        "metrics.json",
        "closed_loop.png",
        "schedule.npz",
        "schedule.mat",
        "schedule.json",
        "schedule.png",
        "uncontrolled.npz",
    } <= files
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["controller"] == "scheduled LQR" and not metrics["partial"]
    assert metrics["runs"][0]["steps"] == 10 and metrics["runs"][0]["within_band"]
    sch = GainSchedule.load(out / "schedule.json")
    assert sch.controls == ("T_main", "delta_e") and len(sch) == 21
    assert "max |pitch error|" in capsys.readouterr().out


def test_fixed_lqr_in_the_paper_gust(tmp_path):
    out = tmp_path / "gust"
    argv = ["control", "fixed-lqr", "--duration", "600", "--gust", "--out", str(out)]
    assert main(argv) == 0
    run = json.loads((out / "metrics.json").read_text())["runs"][0]
    assert run["condition"] == "gust" and run["max_airspeed_error_m_s"] > 3.0
    assert json.loads((out / "schedule.json").read_text())["fuel_fraction"] == [1.0]


def test_nmpc_writes_its_step_times(tmp_path):
    out = tmp_path / "nmpc"
    argv = ["control", "nmpc", "--duration", "100", "--horizon", "100", "--out", str(out)]
    assert main(argv) == 0
    files = set(read_manifest(out)["files"])
    assert "solve_times.png" in files and "schedule.npz" not in files
    run = json.loads((out / "metrics.json").read_text())["runs"][0]
    assert run["controller"] == "NMPC" and run["steps"] == 10 and run["fallbacks"] == 0


@pytest.mark.parametrize(
    "args, message",
    [
        (["scheduled-lqr", "--ts", "-1"], "--ts"),
        (["scheduled-lqr", "--gust=1,2"], "--gust"),
        (["scheduled-lqr", "--duration", "15"], "duration"),
        (["scheduled-lqr", "--gust", "--turbulence", "5"], "choose one condition"),
        (["compare", "--controllers", "fixed-lqr,pid"], "--controllers"),
    ],
)
def test_bad_options_end_in_one_line_and_exit_2(tmp_path, args, message, capsys):
    proc = run_cli(capsys, "control", *args, "--out", str(tmp_path))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr


def test_compare_reports_whether_scheduling_beats_the_fixed_gain(tmp_path):
    out = tmp_path / "cmp"
    argv = [
        "control",
        "compare",
        "--duration",
        "40",
        "--gust=-10,10,20",
        "--seeds",
        "1",
        "--turbulence",
        "5",
        "--workers",
        "1",
        "--controllers",
        "fixed-lqr,scheduled-lqr",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    md = (out / "comparison.md").read_text()
    assert "Does scheduling beat the fixed gain?" in md and "- calm: scheduled vs fixed" in md
    data = json.loads((out / "comparison.json").read_text())
    assert len(data["runs"]) == 2 * (1 + 1 + 1)  # calm, gust, one turbulence seed
    assert {r["condition"] for r in data["summary"]} == {"calm", "gust", "turbulence-5"}
    assert {"comparison.png", "gust.png", "monte_carlo.png", "runs.csv"} <= set(
        read_manifest(out)["files"]
    )
    # the per-run table holds every run's metrics bit for bit, and the command that made them
    from airship_casadi.cases.comparison_results import read_runs_table

    table = read_runs_table(out)
    assert [r["rms_pitch_error_deg"] for r in table] == [
        r["rms_pitch_error_deg"] for r in data["runs"]
    ]
    assert data["command"].startswith("airship-casadi control compare --task cruise --duration 40")


def test_task_description_names_the_reference():
    d = cruise_task().describe()
    assert d["theta0_deg"] == pytest.approx(15.866, abs=1e-3)
    assert d["climb_rate_m_s"] == pytest.approx(5.5616, abs=1e-4)
