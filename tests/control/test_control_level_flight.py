"""Level flight through the fuel burn, a task the paper does not have, on the generic tracking
task: its operating points are level trims, and the scheduled LQR and the NMPC hold the altitude
and the airspeed while the CM moves, the pitch within its band; the runs replay in the
simulator."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from inprocess import run_cli

from airship_casadi.cases.level_flight import (
    LEVEL_ALTITUDE_BAND,
    LEVEL_PITCH_BAND,
    level_flight_task,
)
from airship_casadi.control import (
    NMPC,
    RTI,
    HeldControls,
    NMPCWeights,
    replay_commands,
    run_closed_loop,
    run_metrics,
    scheduled_lqr,
)
from airship_casadi.control.nmpc import nmpc_problem
from airship_casadi.control.operating_points import operating_points


@pytest.fixture(scope="module")
def task():
    return level_flight_task(duration=1000.0)


def test_the_start_is_a_level_trim_within_the_airships_limits(task):
    model = task.model
    frozen = model.with_frozen_fuel()
    xdot = frozen.xdot(task.x0, task.u0)
    assert np.abs(xdot[model.layout.state.indices("velocity", "rates")]).max() < 1e-8
    assert abs(xdot[model.index("z")]) < 1e-8  # level: no climb
    assert task.start_airspeed == pytest.approx(20.0, abs=1e-9)
    assert task.limits.bounds["T_main"] == model.params.limits.T_main


def test_operating_points_are_level_trims_that_move_the_elevator(task):
    ops = operating_points(task, [1.0, 0.5])
    for trim in ops.trims:
        assert trim.derived["airspeed"] == pytest.approx(20.0, abs=1e-6)
        assert trim.state["theta"] - trim.derived["alpha"] == pytest.approx(0.0, abs=1e-9)
    theta = ops.x[:, task.model.index("theta")]
    elevator = ops.u[:, task.model.layout.control.index("delta_e")]
    # the CM moves aft-up as fuel burns: the level trim pitches up and needs more down-elevator
    assert theta[1] > theta[0] and elevator[1] < elevator[0] - math.radians(5)


def _check(task, res) -> dict:
    metrics = run_metrics(res)
    assert not res.partial and metrics["within_band"]
    errors = res.errors()
    assert np.abs(errors["altitude"]).max() <= LEVEL_ALTITUDE_BAND
    assert np.abs(errors["pitch"]).max() <= LEVEL_PITCH_BAND
    replay = replay_commands(res)
    for name in ("theta", "z", "u"):
        assert np.abs(replay[name] - res.trajectory[name]).max() < 1e-6, name
    return metrics


def test_scheduled_lqr_holds_level_flight_through_the_burn(task):
    drift = run_metrics(run_closed_loop(task, HeldControls()))
    assert drift["max_altitude_error_m"] > 100.0  # lighter, it climbs away when left alone
    metrics = _check(task, run_closed_loop(task, scheduled_lqr(task)))
    assert metrics["max_altitude_error_m"] < 0.1 and metrics["max_airspeed_error_m_s"] < 0.01


def test_the_nmpc_cost_leaves_out_a_channel_of_weight_zero(task):
    with_pitch = nmpc_problem(task, horizon=100.0)
    names = [t.name for t in with_pitch.tracking_terms]
    assert names == ["theta", "altitude", "airspeed"]
    without = nmpc_problem(task, horizon=100.0, weights=NMPCWeights(weights={"pitch": 0.0}))
    assert [t.name for t in without.tracking_terms] == ["altitude", "airspeed"]


@pytest.mark.slow
def test_nmpc_holds_level_flight_through_the_burn(task):
    metrics = _check(task, run_closed_loop(task, NMPC(task)))
    assert metrics["max_altitude_error_m"] < 0.1 and metrics["fallbacks"] == 0


def test_the_cli_flies_level_flight(tmp_path, capsys):
    out = tmp_path / "level"
    run = run_cli(
        capsys, "control", "scheduled-lqr", "--task", "level-flight", "--duration", "200",
        "--no-plots", "--out", str(out),
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["task"]["task"] == "level flight"
    assert metrics["task"]["hold"] == ["altitude", "airspeed"]
    assert metrics["runs"][0]["within_band"] is True
    bad = run_cli(
        capsys, "control", "nmpc", "--task", "level-flight", "--gamma", "--out", str(tmp_path / "x")
    )
    assert bad.returncode == 2 and "level flight frees ['T_main', 'delta_e']" in bad.stderr


def test_the_rti_nmpc_flies_level_flight_too():
    short = level_flight_task(duration=300.0)
    _check(short, run_closed_loop(short, RTI(short, horizon=100.0)))
