"""The one-line summary of ``control``: the task's own channels, with the numbers of
``metrics.json``."""

import json

from inprocess import run_cli


def test_a_full_flight_task_prints_its_own_channels(capsys, tmp_path):
    out = tmp_path / "hh"
    step = "step(change=[0, 3, 0], time=5, rise_time=5)"
    argv = ["control", "fixed-lqr", "--task", "heading-hold", "--duration", "60", "--no-plots",
            "--wind-field", step, "--out", str(out)]  # fmt: skip
    res = run_cli(capsys, *argv)
    assert res.returncode == 0, res.stderr
    line = next(s for s in res.stdout.splitlines() if s.startswith("control "))
    run = json.loads((out / "metrics.json").read_text())["runs"][0]
    for text, key in (
        ("heading error| {:.3f} deg", "max_heading_error_deg"),
        ("sideslip error| {:.3f} m/s", "max_sideslip_error_m_s"),
        ("cross_track error| {:.3f} m", "max_cross_track_error_m"),
        ("altitude error| {:.3f} m", "max_altitude_error_m"),
        ("airspeed error| {:.3f} m/s", "max_airspeed_error_m_s"),
    ):
        assert text.format(run[key]) in line, (text, line)
    assert run["max_heading_error_deg"] > 0.01  # the crosswind turns it: not a zero printed
    # channels the task does not have are not printed
    assert "pitch error|" in line and "north error|" not in line
