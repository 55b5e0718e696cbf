"""Operating points, LQR design and gain schedules of the closed-loop cruise."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from airship_casadi.cases.cruise import cruise_task, held_channels
from airship_casadi.control import (
    GainSchedule,
    fixed_gain_lqr,
)
from airship_casadi.control.lqr import LQR_STATES, LQRWeights
from airship_casadi.control.operating_points import operating_points
from airship_casadi.errors import InputError


@pytest.fixture(scope="module")
def fixed(task):
    return fixed_gain_lqr(task)


def test_operating_points_keep_the_pitch_and_the_climb_rate(task):
    ops = operating_points(task, [1.0, 0.5])
    for trim in ops.trims:
        V, path = trim.derived["airspeed"], trim.derived["flight_path_angle"]
        assert trim.state["theta"] == pytest.approx(task.theta0, abs=1e-9)
        assert V * math.sin(path) == pytest.approx(task.climb_rate, abs=1e-9)
    # full tank: the start itself; half tank: the airspeed goes up
    np.testing.assert_allclose(ops.x[0], task.x0, atol=1e-8)
    assert ops.trims[1].derived["airspeed"] == pytest.approx(21.093, abs=1e-3)


def test_operating_points_with_gamma_also_keep_the_airspeed():
    task = cruise_task(("T_main", "delta_e", "gamma"))
    ops = operating_points(task, [0.5])
    trim = ops.trims[0]
    assert trim.state["theta"] == pytest.approx(task.theta0, abs=1e-9)
    assert trim.derived["airspeed"] == pytest.approx(task.airspeed0, abs=1e-9)
    assert trim.derived["flight_path_angle"] == pytest.approx(task.path_angle, abs=1e-9)
    assert math.degrees(trim.control["gamma"]) == pytest.approx(-18.76, abs=0.01)


def test_closed_loop_is_stable_at_every_fuel_fraction_of_the_schedule(scheduled):
    """Recomputed from the exported continuous A, B: ZOH by the matrix exponential, the
    integrals of pitch and altitude, the schedule's own gain."""
    sch = scheduled.schedule
    assert len(sch) == 21 and sch.fuel_fraction.min() < 0.5
    nl, ni = len(sch.states), len(sch.outputs)
    for A, B, K in zip(sch.A, sch.B, sch.K):
        n, m = B.shape
        E = scipy.linalg.expm(np.block([[A, B], [np.zeros((m, n + m))]]) * sch.ts)
        C = np.zeros((ni, nl))
        C[0, sch.states.index("theta")] = 1.0
        C[1, sch.states.index("z")] = -1.0
        Phi = np.block([[E[:n, :n], np.zeros((n, ni))], [sch.ts * C, np.eye(ni)]])
        Gamma = np.vstack([E[:n, n:], np.zeros((ni, m))])
        assert np.abs(np.linalg.eigvals(Phi - Gamma @ K)).max() < 0.99
    assert sch.spectral_radius().max() < 0.99


def test_scheduled_equals_fixed_at_full_tank(task, scheduled, fixed):
    """Two computations of the full-tank design: the start's trim (steady_start) and the
    operating-point search at fuel fraction 1."""
    K_s, x_s, u_s = scheduled.schedule.at(1.0)
    K_f, x_f, u_f = fixed.schedule.at(1.0)
    np.testing.assert_allclose(K_s, K_f, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(x_s, x_f, atol=1e-9)
    np.testing.assert_allclose(u_s, u_f, atol=1e-9)
    # the same command from the same perturbed full-tank state
    x = task.x0.copy()
    x[task.model.index("theta")] += math.radians(0.3)
    x[task.model.index("z")] -= 2.0
    for c in (scheduled, fixed):
        c.start(task, 10.0)
    u0 = task.free_part(task.u0)
    np.testing.assert_allclose(scheduled(0.0, x, u0).values, fixed(0.0, x, u0).values, rtol=1e-6)


def test_schedule_and_fixed_gain_differ_away_from_full_tank(scheduled, fixed):
    K_s, _, u_s = scheduled.schedule.at(0.5)
    K_f, _, u_f = fixed.schedule.at(0.5)
    assert np.abs(u_s - u_f).max() > 1.0  # T_main 21.5 N against 20 N
    assert np.abs(K_s - K_f).max() > 1e-3 * np.abs(K_f).max()


def test_dlqr_agrees_with_python_control(task, fixed):
    control = pytest.importorskip("control")
    sch = fixed.schedule
    Q, R = LQRWeights().for_task(task).matrices(sch.outputs, sch.controls)
    K, _, _ = control.dlqr(sch.Phi[0], sch.Gamma[0], Q, R)
    np.testing.assert_allclose(sch.K[0], K, rtol=1e-6)


def test_integral_action_follows_the_free_controls():
    assert held_channels(("T_main", "delta_e")) == ("pitch", "altitude")
    assert held_channels(("T_main", "delta_e", "gamma"))[-1] == "airspeed"
    assert LQR_STATES == ("z", "theta", "u", "w", "q")


def test_schedule_interpolates_linearly_and_holds_beyond(scheduled):
    sch = scheduled.schedule
    f = sch.fuel_fraction
    mid = 0.5 * (f[3] + f[4])
    K, x, u = sch.at(mid)
    np.testing.assert_allclose(K, 0.5 * (sch.K[3] + sch.K[4]))
    np.testing.assert_allclose(x, 0.5 * (sch.x_op[3] + sch.x_op[4]))
    np.testing.assert_allclose(u, 0.5 * (sch.u_op[3] + sch.u_op[4]))
    K_low, _, _ = sch.at(-1.0)
    np.testing.assert_allclose(K_low, sch.K[np.argmin(f)])
    K_high, _, _ = sch.at(2.0)
    np.testing.assert_allclose(K_high, sch.K[np.argmax(f)])


@pytest.mark.parametrize("suffix", [".npz", ".mat", ".json"])
def test_schedule_export_round_trip(tmp_path, scheduled, suffix):
    sch = scheduled.schedule
    back = GainSchedule.load(sch.save(tmp_path / f"schedule{suffix}"))
    for name in ("fuel_fraction", "K", "x_op", "u_op", "A", "B", "Phi", "Gamma"):
        np.testing.assert_allclose(getattr(back, name), getattr(sch, name), rtol=1e-15)
    assert (back.states, back.outputs, back.controls) == (sch.states, sch.outputs, sch.controls)
    assert back.ts == sch.ts and back.reference == sch.reference
    np.testing.assert_allclose(back.at(0.61)[0], sch.at(0.61)[0])


def test_schedule_export_rejects_an_unknown_format(tmp_path, scheduled):
    with pytest.raises(InputError, match=r"\.npz"):
        scheduled.schedule.save(tmp_path / "schedule.txt")


def test_controller_refuses_another_sample_time(task, fixed):
    with pytest.raises(InputError, match="ts = 10 s"):
        fixed.start(task, 5.0)


def test_a_sample_time_longer_than_the_task_is_refused():
    """The Riccati equation of a 1e9 s sample has no solution; the rule says why first."""
    short = cruise_task(duration=100.0)
    assert short.sample_time(100.0) == 100.0
    with pytest.raises(InputError, match=r"ts \(s\) must lie in \(0, 100\] s"):
        fixed_gain_lqr(short, 1e9)
