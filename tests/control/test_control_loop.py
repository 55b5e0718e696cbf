"""The closed loop: actuator limits, the controller log, replay of the commands, the calm-air
acceptance band."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from airship_casadi.cases.cruise import ALTITUDE_BAND, PAPER_GUST, PITCH_BAND, cruise_task
from airship_casadi.control import (
    ActuatorLimits,
    Command,
    Condition,
    Controller,
    ControllerLog,
    HeldControls,
    fixed_gain_lqr,
    replay_commands,
    run_closed_loop,
    run_metrics,
    scheduled_lqr,
)
from airship_casadi.errors import InputError
from airship_casadi.params import AirshipParams
from airship_casadi.trajectory import Trajectory

DEG = math.pi / 180


# ----------------------------------------------------------------------------- actuator limits
LIMITS = ActuatorLimits(
    ("T_main", "delta_e"), {"T_main": (0.0, 25.0), "delta_e": (-30 * DEG, 30 * DEG)}
)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-100, 100),
    st.floats(-2, 2),
    st.floats(0, 25),
    st.floats(-30 * DEG, 30 * DEG),
    st.floats(0.1, 20),
)
def test_limits_keep_every_command_within_bounds_and_rates(t_cmd, de_cmd, t_prev, de_prev, ts):
    out = LIMITS.apply([t_cmd, de_cmd], [t_prev, de_prev], ts)
    assert LIMITS.contains(out.applied, [t_prev, de_prev], ts)
    unlimited = ~(out.at_bound | out.rate_limited)
    np.testing.assert_array_equal(out.applied[unlimited], np.array([t_cmd, de_cmd])[unlimited])


def test_limits_apply_the_rate_then_the_bounds():
    out = LIMITS.apply([30.0, -1.0], [24.0, 0.0], ts=10.0)
    assert out.applied[0] == 25.0 and out.at_bound[0] and out.rate_limited[0]
    assert out.applied[1] == pytest.approx(-10 * DEG) and out.rate_limited[1]
    assert not out.at_bound[1]


def test_limits_reject_unknown_controls_and_bad_rates():
    thrust = {"T_main": (0.0, 25.0)}
    with pytest.raises(InputError, match="not free controls"):
        ActuatorLimits(("T_main",), thrust, rates={"delta_e": 1.0})
    with pytest.raises(InputError, match="rate limit of T_main"):
        ActuatorLimits(("T_main",), thrust, rates={"T_main": -1.0})
    with pytest.raises(InputError, match=r"bounds: none given for \['T_main'\]"):
        ActuatorLimits(("T_main",))


def test_default_limits_are_the_airships():
    """Without bounds, the actuators can do what the airship's ControlLimits say; the cruise adds
    the planning headroom of the optimal-control problems."""
    params = AirshipParams.as500()
    lim = ActuatorLimits.of(params, ("T_main", "gamma"), {"gamma": (-0.1, 0.1)})
    assert lim.bounds == {"T_main": params.limits.T_main, "gamma": (-0.1, 0.1)}
    assert cruise_task().limits.bounds["T_main"] == (0.0, 1.25 * params.limits.T_main[1])


# ----------------------------------------------------------------------------- the loop
class _Wild(Controller):
    """Commands far outside the bounds, alternating in sign: every sample is limited."""

    name = "wild"

    def start(self, task, ts):
        self.k = 0

    def __call__(self, t, x, applied):
        self.k += 1
        return Command(np.array([20.0 + 100 * (-1) ** self.k, (-1) ** self.k]), status="wild")


def test_every_command_is_limited_alike_and_logged(task):
    res = run_closed_loop(task.with_duration(200.0), _Wild())
    log = res.log
    log.check_complete(200.0)
    assert log.statuses == {"wild": 20}
    prev = task.free_part(task.u0)
    for applied in log.applied:
        assert task.limits.contains(applied, prev, 10.0)
        prev = applied
    assert log.rate_limited.all()
    # the trajectory's control channels are what the plant received
    traj = res.trajectory
    np.testing.assert_array_equal(traj["T_main"][::10][:-1], log.applied[:, 0])


def test_log_accounts_for_every_step_and_round_trips(tmp_path, task, scheduled):
    res = run_closed_loop(task.with_duration(300.0), scheduled)
    log = res.log
    log.check_complete(300.0)
    with pytest.raises(InputError, match="holds 30 records, the run has 31 samples"):
        log.check_complete(310.0)
    for suffix in (".npz", ".json"):
        back = ControllerLog.load(log.save(tmp_path / f"log{suffix}"))
        np.testing.assert_array_equal(back.applied, log.applied)
        np.testing.assert_array_equal(back.solve_time, log.solve_time)
        assert back.status == log.status and back.controller == log.controller
    text = log.save(tmp_path / "log.csv").read_text().splitlines()
    assert text[0].startswith("t [s],commanded_T_main [N],commanded_delta_e [rad]")
    assert len(text) == 31


def test_closed_loop_agrees_with_an_open_loop_replay_of_its_commands(task, scheduled):
    res = run_closed_loop(task.with_duration(700.0), scheduled, Condition("gust", gust=PAPER_GUST))
    rep = replay_commands(res)
    names = task.model.state_names
    closed = res.trajectory.matrix(names)  # sample for sample, every output step (1 s)
    assert np.array_equal(rep.t, res.trajectory.t) and np.diff(rep.t).max() <= 1.0
    np.testing.assert_allclose(rep.matrix(names), closed, rtol=1e-6, atol=1e-6)
    # the gust moved the airship: the agreement is not that of a quiet flight
    assert np.abs(res.errors()["airspeed"]).max() > 3.0


def test_metrics_are_measured_on_a_dense_output(task):
    """The trajectory the metrics read is sampled at least every second; a coarser output step
    is refused before the run."""
    res = run_closed_loop(task.with_duration(100.0), HeldControls(), output_step=0.5)
    assert np.diff(res.trajectory.t).max() == pytest.approx(0.5)
    with pytest.raises(InputError, match=r"output_step must be in \(0, 1\] s"):
        run_closed_loop(task.with_duration(100.0), HeldControls(), output_step=2.0)


def test_a_failing_plant_gives_a_labelled_partial_run(tmp_path, task, scheduled):
    res = run_closed_loop(task.with_duration(100.0), scheduled, integrator={"max_steps": 3})
    assert res.partial and "failed" in res.message
    assert len(res.log) == 1
    assert Trajectory.from_npz(res.trajectory.to_npz(tmp_path / "t.npz")).partial
    m = run_metrics(res)
    assert m["partial"] and not m["within_band"]


def test_calm_air_scheduled_lqr_holds_the_band_1000s(task, scheduled):
    res = run_closed_loop(task.with_duration(1000.0), scheduled)
    m = run_metrics(res)
    assert m["max_pitch_error_deg"] < 0.05 and m["max_altitude_error_m"] < 0.5
    assert m["within_band"] and m["steps"] == 100


def test_uncontrolled_drift_leaves_the_band(task):
    m = run_metrics(run_closed_loop(task.with_duration(1000.0), HeldControls()))
    assert m["max_pitch_error_deg"] > 1.0 and not m["within_band"]


@pytest.mark.slow
@pytest.mark.parametrize("make", [scheduled_lqr, fixed_gain_lqr])
def test_calm_air_5000s(task, make):
    """The scheduled LQR holds pitch within ±0.5 deg and altitude within ±5 m of the no-burn path
    over 5000 s; the fixed gain is reported (printed), not asserted."""
    ctrl = make(task)
    res = run_closed_loop(task, ctrl)
    e = res.errors()
    pitch, alt = np.abs(e["pitch"]).max(), np.abs(e["altitude"]).max()
    print(f"{ctrl.name}: max pitch error {math.degrees(pitch):.3f} deg, altitude {alt:.3f} m")
    if make is scheduled_lqr:
        assert pitch <= PITCH_BAND and alt <= ALTITUDE_BAND


def test_the_cruise_is_a_tracking_task_of_named_channels(task):
    """The cruise's channels, their units and bands (the errors and metrics are by these
    names); the no-burn path is the start's airspeed along its air-path angle."""
    from airship_casadi.cases.cruise import ERROR_NAMES

    assert task.error_units == ERROR_NAMES
    assert task.hold == ("pitch", "altitude")
    assert task.channels["pitch"].band == PITCH_BAND
    assert task.channels["altitude"].band == ALTITUDE_BAND
    assert task.channels["north"].tracked is False
    path = task.path_angle
    assert task.climb_rate == pytest.approx(task.airspeed0 * math.sin(path), rel=1e-12)
    north = task.channels["north"].reference
    assert north.rate == pytest.approx(task.airspeed0 * math.cos(path), rel=1e-12)
