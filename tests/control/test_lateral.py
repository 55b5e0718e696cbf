"""The LQR in all axes: lateral design states, straight-flight operating points, heading and
ground-track hold in calm air, a crosswind step and with an uneven burn, replay."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from airship_casadi.cases.full_flight import (
    CROSS_TRACK_BAND,
    HEADING_BAND,
    full_flight_task,
    heading_hold_task,
    track_hold_task,
    uneven_burn_params,
    uneven_burn_task,
)
from airship_casadi.cases.level_flight import level_flight_task
from airship_casadi.cases.problems import normal_model
from airship_casadi.control import Condition, replay_commands, run_closed_loop, run_metrics
from airship_casadi.control.lqr import (
    LATERAL_LQR_STATES,
    LQR_STATES,
    LQRWeights,
    design_states,
    fixed_gain_lqr,
    scheduled_lqr,
)
from airship_casadi.control.operating_points import operating_points
from airship_casadi.errors import InputError
from airship_casadi.linearize import Linearizer
from airship_casadi.trim import Trimmer, TrimSpec
from airship_casadi.wind.profiles import StepWind

LATERAL = ("y", "phi", "psi", "v", "p", "r")
#: A crosswind from the west (blowing east) of 3 m/s, rising over 10 s from 50 s.
CROSSWIND = Condition("field", field=StepWind([0.0, 3.0, 0.0], 50.0, rise_time=10.0), name="step")


@pytest.fixture(scope="module")
def heading():
    return heading_hold_task(duration=400.0)


@pytest.fixture(scope="module")
def track():
    return track_hold_task(duration=400.0)


@pytest.fixture(scope="module")
def level():
    return level_flight_task(duration=400.0)


def _lateral_max(model, traj) -> float:
    return max(float(np.abs(traj[n]).max()) for n in LATERAL)


def _back_in_band(t, error, band) -> float:
    """The time after which ``|error|`` stays within ``band`` (s; infinite if it ends out)."""
    out = np.nonzero(np.abs(error) > band)[0]
    if not out.size:
        return float(t[0])
    return float(t[out[-1] + 1]) if out[-1] + 1 < t.size else math.inf


def test_design_states_follow_the_free_controls(heading, track, level):
    assert design_states(level) == LQR_STATES
    assert design_states(heading) == ("z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
    assert set(design_states(heading)) == set(LQR_STATES) | set(LATERAL_LQR_STATES)
    assert design_states(track)[0] == "y" and len(design_states(track)) == 11


def test_symmetric_operating_points_are_the_level_trims(heading, level):
    ops = operating_points(heading, [1.0, 0.6])
    ref = operating_points(level, [1.0, 0.6])
    lay = heading.model.layout
    np.testing.assert_allclose(ops.x, ref.x, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(ops.u, ref.u, rtol=1e-8, atol=1e-9)
    assert np.abs(ops.x[:, lay.state.indices("phi", "psi", "v", "p", "r")]).max() < 1e-9
    assert np.abs(ops.u[:, lay.control.indices("T_tail", "delta_r")]).max() < 1e-9


def test_symmetric_gain_is_the_longitudinal_one_with_a_lateral_block(heading, level):
    K6 = fixed_gain_lqr(heading).schedule
    K3 = fixed_gain_lqr(level).schedule
    rows = [K6.controls.index(c) for c in K3.controls]
    cols = [K6.states.index(s) for s in K3.states] + [
        len(K6.states) + K6.outputs.index(o) for o in K3.outputs
    ]
    np.testing.assert_allclose(K6.K[0][np.ix_(rows, cols)], K3.K[0], rtol=1e-6, atol=1e-9)
    lat_rows = [K6.controls.index(c) for c in ("T_tail", "delta_r")]
    assert np.abs(K6.K[0][np.ix_(lat_rows, cols)]).max() < 1e-9
    assert np.abs(K6.K[0][lat_rows]).max() > 0.1  # the lateral block acts
    assert K6.spectral_radius()[0] < 1


def test_symmetric_flight_stays_symmetric_and_flies_the_longitudinal_loop(heading, level):
    sym = run_closed_loop(heading, scheduled_lqr(heading, fuel_fractions=[1.0, 0.9]))
    lon = run_closed_loop(level, scheduled_lqr(level, fuel_fractions=[1.0, 0.9]))
    assert _lateral_max(heading.model, sym.trajectory) < 1e-9
    assert np.abs(sym.log.applied[:, [1, 3]]).max() < 1e-9  # T_tail, delta_r
    for name in ("x", "z", "theta", "u", "w", "q", "m_fuel_1"):
        np.testing.assert_allclose(
            sym.trajectory[name], lon.trajectory[name], rtol=1e-7, atol=1e-7, err_msg=name
        )


def test_a_crosswind_step_is_rejected_by_the_heading_hold(heading):
    res = run_closed_loop(heading, fixed_gain_lqr(heading), CROSSWIND)
    e, t = res.errors(), res.trajectory.t
    assert np.abs(e["heading"]).max() > 2 * HEADING_BAND  # the wind turns the airship
    assert _back_in_band(t, e["heading"], HEADING_BAND) < 250.0
    assert abs(e["sideslip"][-1]) < 0.05 and abs(e["heading"][-1]) < math.radians(0.2)
    # heading hold: the airship drifts with the wind
    assert e["cross_track"][-1] > 2.5 * (t[-1] - 100.0)
    assert np.abs(e["altitude"]).max() < 5.0


def test_a_crosswind_step_is_rejected_by_the_track_hold(track):
    res = run_closed_loop(track, fixed_gain_lqr(track), CROSSWIND)
    e, t = res.errors(), res.trajectory.t
    assert np.abs(e["cross_track"]).max() > 2 * CROSS_TRACK_BAND
    assert _back_in_band(t, e["cross_track"], CROSS_TRACK_BAND) < 350.0
    # the airship crabs into the wind: heading -asin(3 / 20), no sideslip
    crab = -math.asin(3.0 / track.start_airspeed)
    assert e["heading"][-1] == pytest.approx(crab, abs=math.radians(0.5))
    assert abs(e["sideslip"][-1]) < 0.05
    assert np.abs(e["altitude"]).max() < 5.0


def _uneven_start(task):
    """``task`` started with the port tank at a third: the CM well to starboard."""
    x0 = task.x0.copy()
    x0[task.model.index("m_fuel_1")] /= 3.0
    return dataclasses.replace(task, x0=x0)


def test_the_uneven_burn_yaw_is_held_and_drifts_without_lateral_control():
    held = _uneven_start(uneven_burn_task(duration=400.0))
    free = _uneven_start(level_flight_task(duration=400.0, model=held.model))
    with_lat = run_closed_loop(held, fixed_gain_lqr(held))
    without = run_closed_loop(free, fixed_gain_lqr(free))
    psi = with_lat.trajectory["psi"]
    assert np.abs(psi).max() < HEADING_BAND and abs(psi[-1]) < math.radians(0.2)
    assert abs(without.trajectory["psi"][-1]) > 10 * HEADING_BAND  # it turns away
    # the bank that puts the CM under the centre of buoyancy; the rudder or tail thrust that
    # hold the yaw
    assert abs(with_lat.trajectory["phi"][-1]) > math.radians(0.5)
    assert np.abs(with_lat.log.applied[-1, [1, 3]]).max() > 1e-3


def test_the_logged_commands_replay_the_flight(track):
    res = run_closed_loop(track.with_duration(200.0), fixed_gain_lqr(track), CROSSWIND)
    replay = replay_commands(res)
    names = track.model.state_names
    np.testing.assert_allclose(
        replay.matrix(names), res.trajectory.matrix(names), rtol=1e-6, atol=1e-6
    )
    m = run_metrics(res)
    assert m["max_cross_track_error_m"] > 10 and "max_roll_error_deg" in m


def test_the_lateral_linearisation_matches_finite_differences():
    """The lateral block of A and B (rows and columns of the lateral states, the lateral
    controls' columns) at the banked trim of the twin with an uneven burn."""
    model = normal_model(uneven_burn_params()).with_frozen_fuel()
    spec = TrimSpec(
        airspeed=20.0,
        flight_path_angle=0.0,
        sideslip=0.0,
        turn_rate=0.0,
        free=("T_main", "T_tail", "delta_e", "delta_r"),
        masses={"m_fuel_1": 0.3, "m_fuel_2": 0.985},
        layout=model.layout,
    )
    trim = Trimmer(model).solve(spec)
    assert abs(trim.state["phi"]) > math.radians(0.5)
    lm = Linearizer(model).at(trim.x, trim.u)
    w = np.zeros(model.nw)

    def f(x, u):
        return np.asarray(model.f(x, u, w)).ravel()

    lat = model.layout.state.indices(*LATERAL)
    cols = lat + model.layout.state.indices("theta", "u", "w", "q")
    for i in cols:
        h = 1e-6 * max(1.0, abs(trim.x[i]))
        dx = np.zeros(model.nx)
        dx[i] = h
        fd = (f(trim.x + dx, trim.u) - f(trim.x - dx, trim.u)) / (2 * h)
        np.testing.assert_allclose(lm.A[0][lat, i], fd[lat], rtol=1e-6, atol=1e-8)
    for name in ("T_tail", "delta_r"):
        j = model.layout.control.index(name)
        du = np.zeros(model.nu)
        du[j] = 1e-6
        fd = (f(trim.x, trim.u + du) - f(trim.x, trim.u - du)) / 2e-6
        np.testing.assert_allclose(lm.B[0][:, j], fd, rtol=1e-6, atol=1e-8)
    assert np.abs(lm.B[0][lat, model.layout.control.index("delta_r")]).max() > 1e-3


def test_bad_full_flight_requests_are_refused(heading):
    with pytest.raises(InputError, match="hold must be one of"):
        full_flight_task("roll")
    with pytest.raises(InputError, match="no scale for"):
        LQRWeights(states=dict.fromkeys(LQR_STATES, 1.0)).matrices(
            ("altitude",), ("T_main",), design_states(heading)
        )
    bad = dataclasses.replace(heading, hold=("altitude", "airspeed", "heading", "roll"))
    with pytest.raises(InputError, match=r"and \['psi', 'v', 'y'\] in straight flight"):
        operating_points(bad, [1.0])


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["heading", "uneven"])
def test_5000_s_in_all_axes_in_calm_air(kind):
    task = heading_hold_task() if kind == "heading" else uneven_burn_task()
    res = run_closed_loop(task, scheduled_lqr(task))
    e = res.errors()
    assert task.within_band(e) and not res.partial
    assert np.abs(e["heading"]).max() < math.radians(0.2)
    if kind == "heading":  # numerically zero cross gains: 1e-6 m in y after 5000 s
        assert _lateral_max(task.model, res.trajectory) < 1e-5
    else:  # the CM moves to starboard: a bank, and the heading held
        assert np.abs(e["roll"]).max() > math.radians(1.0)


@pytest.mark.slow
def test_5000_s_track_hold_in_a_crosswind():
    task = track_hold_task()
    res = run_closed_loop(task, scheduled_lqr(task), CROSSWIND)
    e, t = res.errors(), res.trajectory.t
    assert _back_in_band(t, e["cross_track"], CROSS_TRACK_BAND) < 350.0
    assert np.abs(e["altitude"]).max() < 5.0
    np.testing.assert_allclose(
        replay_commands(res).matrix(task.model.state_names),
        res.trajectory.matrix(task.model.state_names),
        rtol=1e-6,
        atol=1e-6,
    )
