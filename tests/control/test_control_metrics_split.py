"""The transient and steady-state metrics: the split at the settling time, the measured settling
time, and the fixed gain with the scheduled trim feedforward."""

from __future__ import annotations

import math

import numpy as np
import pytest

from airship_casadi.cases.level_flight import level_task
from airship_casadi.control import HeldControls, build_controller, run_closed_loop, run_metrics
from airship_casadi.control.lqr import (
    fixed_gain_lqr,
    fixed_gain_scheduled_feedforward,
    scheduled_lqr,
)
from airship_casadi.control.metrics import settling_time
from airship_casadi.errors import InputError


@pytest.fixture(scope="module")
def drift():
    """100 s of the uncontrolled level flight: its errors grow from zero."""
    return run_closed_loop(level_task(duration=100.0), HeldControls())


def test_settling_time_is_the_last_exit_from_the_tolerance():
    t = np.arange(6.0)
    assert settling_time(t, np.array([3.0, 0.5, 2.0, 0.5, 0.1, -0.2]), 1.0) == 3.0
    assert settling_time(t, np.zeros(6), 1.0) == 0.0
    assert math.isnan(settling_time(t, np.array([0, 0, 0, 0, 0, 2.0]), 1.0))


def test_transient_peak_before_and_worst_after_the_settling_time(drift):
    m = run_metrics(drift, settling=40.0)
    t = drift.trajectory.t
    e = np.degrees(np.abs(drift.errors()["pitch"]))
    assert m["settling_time_s"] == 40.0
    assert m["transient_max_pitch_error_deg"] == float(e[t <= 40.0].max())
    assert m["steady_max_pitch_error_deg"] == float(e[t > 40.0].max())
    assert m["steady_rms_pitch_error_deg"] == pytest.approx(np.sqrt(np.mean(e[t > 40.0] ** 2)))
    # the old whole-flight maximum is the larger of the two
    assert m["max_pitch_error_deg"] == max(
        m["transient_max_pitch_error_deg"], m["steady_max_pitch_error_deg"]
    )
    # the drift grows: the transient peak is smaller than the worst after it
    assert m["transient_max_altitude_error_m"] < m["steady_max_altitude_error_m"]
    # a settling time after the end leaves no steady state
    late = run_metrics(drift, settling=1000.0)
    assert math.isnan(late["steady_max_pitch_error_deg"])
    assert late["transient_max_pitch_error_deg"] == m["max_pitch_error_deg"]
    with pytest.raises(InputError, match="settling time"):
        run_metrics(drift, settling=-1.0)


def test_measured_settling_time_of_a_drift_that_grows(drift):
    m = run_metrics(drift)
    band = drift.task.channels["altitude"].scale
    e = np.abs(drift.errors()["altitude"])
    assert e[-1] > 0.1 * band  # the drift never settles
    assert math.isnan(m["settled_altitude_s"])


def test_fixed_gain_with_the_scheduled_feedforward():
    task = level_task(duration=1000.0)
    grid = (1.0, 0.6)
    s = fixed_gain_scheduled_feedforward(task, fuel_fractions=grid).schedule
    fixed, sched = fixed_gain_lqr(task).schedule, scheduled_lqr(task, fuel_fractions=grid).schedule
    assert len(s) == len(sched) == 2
    np.testing.assert_array_equal(s.u_op, sched.u_op)
    np.testing.assert_array_equal(s.x_op, sched.x_op)
    for K in s.K:
        np.testing.assert_array_equal(K, fixed.K[0])
    assert np.all(s.spectral_radius() < 1)
    # the registered controller is this law (on the default schedule)
    from airship_casadi.control.controllers import lqr_scheduled_ff
    from airship_casadi.control.registry import CONTROLLERS

    assert CONTROLLERS.get("lqr-scheduled-ff") is lqr_scheduled_ff


@pytest.mark.slow
def test_turbulence_with_the_current_altitude_scales_replays():
    """The loop flies the altitude-following Dryden field, and an open-loop replay of its
    commands in the same field gives the same flight."""
    from airship_casadi.control import Condition, replay_commands
    from airship_casadi.wind import DrydenField

    task = level_task(duration=200.0)
    cond = Condition("turbulence", w20=5.0, scales="altitude")
    res = run_closed_loop(task, build_controller("fixed-lqr", task), cond, seed=1)
    assert isinstance(res.wind, DrydenField) and not res.partial
    replay = replay_commands(res)
    for name in ("z", "theta", "u", "w"):
        np.testing.assert_allclose(replay[name], res.trajectory[name], atol=1e-5)
    assert run_metrics(res, 100.0)["steady_max_altitude_error_m"] > 0
