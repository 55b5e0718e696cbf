"""The least distance from its point any controller can keep the station-keeping airship at
through a gust (``airship_casadi.cases.station_bound``): a short window by default, the paper's
gust over the full window ``slow`` (docs/control.md, "Missions")."""

from __future__ import annotations

import math

import numpy as np
import pytest

from airship_casadi.cases.missions import (
    in_mission_wind,
    station_distance,
    station_keeping_task,
)
from airship_casadi.cases.station_bound import REPLAY_STEP, bound_start, station_bound
from airship_casadi.control import fixed_gain_lqr
from airship_casadi.control.actuators import ActuatorLimits
from airship_casadi.control.conditions import Condition
from airship_casadi.control.loop import run_closed_loop
from airship_casadi.errors import InputError

#: A short gust on top of the boundary layer: 5 m/s more headwind over 10 s from 5 s.
SHORT_GUST = (-5.0, 5.0, 10.0)
SHORT_END = 25.0


@pytest.fixture(scope="module")
def task40():
    return station_keeping_task(duration=40.0, hold_position=1.0)


@pytest.fixture(scope="module")
def short(task40):
    return task40, station_bound(task40, gust=SHORT_GUST, end=SHORT_END, step=1.0)


def test_the_bound_is_the_largest_distance_of_its_plan_replayed(short):
    task, bound = short
    assert bound.status == "Solve_Succeeded"
    assert bound.t[0] == 0.0 and bound.t[-1] == SHORT_END and np.allclose(np.diff(bound.t), 1.0)
    traj = bound.trajectory
    assert np.diff(traj.t).max() <= REPLAY_STEP + 1e-9
    d = station_distance(task, traj)
    assert bound.replay_radius == pytest.approx(d.max(), rel=1e-12)
    nodes = np.searchsorted(traj.t, bound.t[1:] - 1e-9)
    # the epigraph variable is the largest node distance (RK4 of 1 s against CVODES: 2 %)
    assert bound.radius == pytest.approx(d[nodes].max(), rel=0.02)
    assert bound.radius <= bound.replay_radius * 1.02
    assert np.abs(traj["y"]).max() < 1e-9  # symmetric flight: the lateral states stay zero


def test_the_bound_flies_within_the_actuator_limits(short):
    task, bound = short
    lim = task.limits
    assert np.all(bound.controls >= lim.lower - 1e-9) and np.all(bound.controls <= lim.upper + 1e-9)
    steps = np.diff(np.vstack([task.free_part(task.u0), bound.controls]), axis=0)
    assert np.all(np.abs(steps) <= lim.rate * 1.0 * (1 + 1e-6) + 1e-9)
    assert np.abs(steps[:, 0]).max() == pytest.approx(lim.rates["T_main"], rel=1e-4)  # binding
    thrust = bound.control("T_main")
    assert thrust.max() > task.free_part(task.u0)[0] + 1.0  # N: it answers the gust


def test_no_controller_holds_the_point_closer_than_the_bound(short):
    # the position-hold LQR at a 1 s sample, the same limits and gust: a flight the bound covers
    task, bound = short
    flight = task.with_duration(SHORT_END)
    cond = in_mission_wind(flight, Condition("gust", gust=SHORT_GUST))
    res = run_closed_loop(flight, fixed_gain_lqr(flight, ts=1.0), cond, ts=1.0, output_step=0.5)
    lqr = station_distance(flight, res.trajectory).max()
    assert lqr >= bound.radius
    held = run_closed_loop(flight, _held(flight), cond, ts=1.0, output_step=0.5)
    assert station_distance(flight, held.trajectory).max() > 3 * bound.replay_radius


def _held(task):
    from airship_casadi.control.registry import build_controller

    return build_controller("uncontrolled", task)


def test_the_bound_starts_at_rest_over_the_point():
    task = station_keeping_task()
    x, u = bound_start(task, 0.0)
    assert x is task.x0 and u is task.u0
    x4, u4 = bound_start(task, 400.0)
    frozen = task.model.with_frozen_fuel()
    xdot = frozen.xdot(x4, u4, np.zeros(frozen.nw))
    lay = frozen.layout.state
    assert np.abs(xdot[lay.indices("velocity", "rates")]).max() < 1e-8
    flow = -float(np.sum(task.model.derived(task.x0, task.u0)["fuel_flow"]))
    assert task.fuel_fraction(x4) == pytest.approx(
        task.fuel_fraction(task.x0) - flow * 400.0 / task.fuel_capacity, rel=1e-12
    )


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"start": 30.0, "end": 20.0}, r"window \[start, end\] \(s\) must lie in \[0, 40\]"),
        ({"end": 50.0}, r"window \[start, end\] \(s\) must lie in \[0, 40\]"),
        ({"end": 25.0, "step": 2.0}, r"whole number >= 2 of step 2 s"),
        ({"step": -1.0}, r"step"),
        ({"limits": ActuatorLimits(("T_main",), {"T_main": (0.0, 25.0)})}, r"limits must be"),
    ],
)
def test_bad_bound_inputs_are_input_errors(task40, kwargs, message):
    with pytest.raises(InputError, match=message):
        station_bound(task40, gust=SHORT_GUST, **kwargs)


def test_the_bound_needs_a_station_keeping_task():
    from airship_casadi.cases.missions import level_cruise_task

    with pytest.raises(InputError, match="needs a station-keeping task"):
        station_bound(level_cruise_task(duration=40.0), gust=SHORT_GUST)


# ----------------------------------------------------------------------------- the paper's gust
@pytest.mark.slow
def test_with_foresight_the_mission_limits_hold_the_point_within_two_metres():
    """docs/control.md, "Missions": the paper's gust known in advance, the controls on a 1 s
    grid from 400 s: 1.55 m, far inside the 10 m radius."""
    task = station_keeping_task()
    bound = station_bound(task, start=400.0, end=700.0)
    assert bound.radius == pytest.approx(1.537, abs=0.01)
    assert bound.replay_radius == pytest.approx(1.553, abs=0.01)
    assert bound.control("T_main").max() < 10.0  # N: far from the 25 N bound


@pytest.mark.slow
def test_a_controller_that_learns_of_the_gust_at_its_onset_cannot_hold_ten_metres():
    """The controls held until the gust begins, then the whole gust known: 12.95 m > 10 m with
    the thrust's 0.5 N/s."""
    task = station_keeping_task()
    bound = station_bound(task, start=480.0, end=700.0, free_from=500.0)
    assert bound.radius == pytest.approx(12.95, abs=0.05)
    assert bound.radius > task.options["radius"]
    assert np.all(
        bound.controls[bound.t[:-1] < 500.0] == task.free_part(bound_start(task, 480.0)[1])
    )
    assert math.isfinite(bound.replay_radius)
