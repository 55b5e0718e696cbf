"""``airship-casadi control --task level-cruise|station-keeping|climb`` and ``--task-option``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from airship_casadi.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_level_cruise_at_a_chosen_altitude_from_the_command_line(tmp_path):
    out = tmp_path / "lc"
    argv = ["control", "fixed-lqr", "--task", "level-cruise", "--task-option", "altitude=500"]
    argv += ["--task-option", "airspeed=18", "--duration", "50", "--no-plots", "--out", str(out)]
    assert main(argv) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    task = metrics["task"]
    assert task["options"]["altitude"] == 500.0 and task["options"]["airspeed"] == 18.0
    assert task["start_altitude_m"] == 500.0 and task["start_airspeed_m_s"] == pytest.approx(18.0)
    assert metrics["runs"][0]["within_band"]


def test_station_keeping_flies_in_its_own_wind(tmp_path):
    out = tmp_path / "sk"
    argv = ["control", "fixed-lqr", "--task", "station-keeping", "--duration", "50"]
    assert main([*argv, "--no-plots", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["condition"]["key"] == "mission-wind"
    run = metrics["runs"][0]
    assert run["max_north_error_m"] < 0.05 and run["within_band"]  # at rest over the point


@pytest.mark.parametrize(
    "args, message",
    [
        (["--task", "level-cruise", "--task-option", "altitude=9000"], "altitude (m) must lie in"),
        (["--task", "cruise", "--task-option", "altitude=100"], "takes no options"),
        (["--task", "climb", "--task-option", "ceiling=2000"], "below pressure_height"),
        (["--task", "station-keeping", "--task-option", "gusts=1"], "no option 'gusts'"),
    ],
)
def test_bad_task_options_end_in_one_line_with_status_2(tmp_path, capsys, args, message):
    argv = ["control", "fixed-lqr", *args, "--duration", "50", "--out", str(tmp_path / "x")]
    assert main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines
    assert not (tmp_path / "x").exists()


def test_a_bad_task_option_is_one_line_from_the_process(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "airship_casadi.cli", "control", "nmpc", "--task", "climb"]
        + ["--task-option", "climb_rate=50", "--out", str(tmp_path / "x")],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "climb_rate (m/s) must lie in [0.01, 10]" in lines[0], lines


def test_ocp_level_cruise_writes_the_plan_and_its_replay_check(tmp_path):
    out = tmp_path / "plan"
    argv = ["ocp", "level-cruise", "--horizon", "300", "--intervals", "10"]
    assert main([*argv, "--task-option", "altitude=500", "--no-plots", "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"plan.csv", "plan.npz", "replay.npz", "uncompensated.npz", "summary.json"} <= names
    summary = json.loads((out / "summary.json").read_text())
    assert summary["solver"]["success"] and summary["replay_check"]["bands_held"]
    replayed, held = summary["replay"], summary["uncompensated"]
    assert replayed["max_altitude_error_m"] < 0.5 < held["max_altitude_error_m"]  # the plan holds
    assert replayed["final_altitude_m"] == pytest.approx(500.0, abs=0.5)
    assert replayed["max_pitch_deviation_deg"] < 0.5 and replayed["fuel_used_kg"] > 0


def test_ocp_climb_to_ceiling_reaches_the_ceiling_in_the_replay(tmp_path):
    out = tmp_path / "climb"
    argv = ["ocp", "climb-to-ceiling", "--horizon", "300", "--intervals", "15"]
    assert main([*argv, "--task-option", "ceiling=200", "--no-plots", "--out", str(out)]) == 0
    replayed = json.loads((out / "summary.json").read_text())["replay"]
    assert replayed["final_altitude_m"] == pytest.approx(200.0, abs=1.0)
    assert replayed["highest_altitude_m"] <= 205.0  # the ceiling + the band, a path constraint


def test_ocp_level_cruise_takes_the_transcription_options(tmp_path):
    out = tmp_path / "shooting"
    argv = ["ocp", "level-cruise", "--horizon", "100", "--intervals", "4"]
    assert main([*argv, "--transcription", "shooting", "--no-plots", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["transcription"].startswith("multiple shooting")
    assert summary["replay_check"]["bands_held"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["ocp", "level-cruise", "--controls", "T_main"], "--controls: the missions fly"),
        (["ocp", "level-cruise", "--thrust-max", "30"], "--thrust-max: the missions fly"),
        (["ocp", "climb-to-ceiling", "--task-option", "ceiling=2000"], "below pressure_height"),
        (["ocp", "level-cruise", "--task-option", "foo=1"], "no option 'foo'"),
        (["ocp", "cruise", "--task-option", "altitude=1"], "an option of 'ocp level-cruise'"),
        (["ocp", "climb", "--altitude-band", "3"], "an option of 'ocp level-cruise'"),
    ],
)
def test_bad_mission_ocp_options_end_in_one_line_with_status_2(tmp_path, capsys, argv, message):
    out = tmp_path / "x"
    code = None
    try:
        code = main([*argv, "--out", str(out)])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    assert code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines
    assert not out.exists()
