"""The station keeper that sees the gust (``airship_casadi.cases.station_control``): the
position-hold LQR on the velocity relative to the mean wind with the gust's drag fed forward;
the full 5000 s flight is ``slow`` (docs/control.md, "Missions")."""

from __future__ import annotations

import numpy as np
import pytest

from airship_casadi.cases.cruise import PAPER_GUST
from airship_casadi.cases.missions import (
    in_mission_wind,
    level_cruise_task,
    station_distance,
    station_keeping_task,
)
from airship_casadi.cases.station_control import GroundSpeedLQR, ground_speed_lqr
from airship_casadi.control import fixed_gain_lqr
from airship_casadi.control.conditions import Condition
from airship_casadi.control.defaults import DEFAULT_RATES
from airship_casadi.control.loop import run_closed_loop
from airship_casadi.control.registry import CONTROLLERS, ControllerSettings, build_controller
from airship_casadi.errors import InputError

#: The paper's gust, from 20 s.
EARLY_GUST = (PAPER_GUST[0], 20.0, PAPER_GUST[2])


@pytest.fixture(scope="module")
def fast():
    """The station with the position held and a thrust rate of 2 N/s, for 60 s."""
    return station_keeping_task(duration=60.0, hold_position=1.0, thrust_rate=2.0)


def _distance(task, controller, ts=1.0):
    cond = in_mission_wind(task, Condition("gust", gust=EARLY_GUST))
    res = run_closed_loop(task, controller, cond, ts=ts, output_step=1.0)
    return res, station_distance(task, res.trajectory)


def test_seeing_the_gust_the_lqr_holds_the_point_within_its_radius(fast):
    # at a 1 s sample and 2 N/s the plain position-hold LQR, fed the air-relative velocity, cuts
    # the thrust as the headwind rises and is blown 58 m back; fed the velocity relative to the
    # mean wind with the drag fed forward it stays within 4 m
    res, seen = _distance(fast, ground_speed_lqr(fast, 1.0))
    _, plain = _distance(fast, fixed_gain_lqr(fast, 1.0))
    assert seen.max() < 5.0 < fast.options["radius"] < 30.0 < plain.max()
    thrust = res.log.applied[:, fast.controls.index("T_main")]
    assert np.abs(np.diff(thrust)).max() <= 2.0 * (1 + 1e-9)  # N per 1 s sample
    assert thrust.max() > 10.0  # N: the drag of the gust answered


def test_the_thrust_rate_is_a_station_keeping_option(fast):
    assert fast.limits.rates["T_main"] == 2.0
    plain = station_keeping_task(duration=60.0)
    assert plain.limits.rates == {c: DEFAULT_RATES[c] for c in plain.controls}
    assert level_cruise_task(duration=60.0).limits.rates["T_main"] == DEFAULT_RATES["T_main"]
    with pytest.raises(InputError, match=r"thrust_rate \(N/s\) must lie in \[0.01, 100\]"):
        station_keeping_task(duration=60.0, thrust_rate=0.0)


def test_the_ground_speed_lqr_needs_the_held_station(fast):
    with pytest.raises(InputError, match="needs the station-keeping task with hold_position=1"):
        ground_speed_lqr(station_keeping_task(duration=60.0))
    ctrl = ground_speed_lqr(fast, 1.0)
    with pytest.raises(InputError, match="flies the station-keeping task with hold_position=1"):
        ctrl.start(level_cruise_task(duration=60.0), 1.0)


def test_it_is_the_station_lqr_of_the_controllers(fast):
    assert "station-lqr" in CONTROLLERS.names()
    ctrl = build_controller("station-lqr", fast, ControllerSettings(ts=1.0))
    assert isinstance(ctrl, GroundSpeedLQR) and ctrl.lqr.schedule.ts == 1.0


@pytest.mark.slow
def test_with_two_newtons_per_second_the_station_is_kept_through_the_paper_gust():
    """docs/control.md, "Missions": 5000 s, the paper's gust at 500 s, a 1 s sample."""
    task = station_keeping_task(hold_position=1.0, thrust_rate=2.0)
    cond = in_mission_wind(task, Condition("gust", gust=PAPER_GUST))
    res = run_closed_loop(task, ground_speed_lqr(task, 1.0), cond, ts=1.0, output_step=1.0)
    d, t = station_distance(task, res.trajectory), res.trajectory.t
    assert d.max() == pytest.approx(3.86, abs=0.01)
    assert d.max() <= task.options["radius"]
    assert d[t >= 1000.0].max() < 0.1
