"""The generic tracking task: references, channels, bad input named, and what the LQR's
operating points can hold."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from airship_casadi.cases.cruise import cruise_task
from airship_casadi.cases.level_flight import level_flight_task
from airship_casadi.control import Channel, Reference, TrackingTask, scheduled_lqr
from airship_casadi.control.operating_points import operating_points
from airship_casadi.errors import InputError
from airship_casadi.trajectory import Trajectory


@pytest.fixture(scope="module")
def cruise():
    return cruise_task(duration=100.0)


def test_a_reference_is_value_plus_rate_times_t():
    ref = Reference(2.0, -0.5)
    np.testing.assert_array_equal(ref([0.0, 4.0]), [2.0, 0.0])
    assert Reference(3.0).constant and not ref.constant
    with pytest.raises(InputError, match="reference rate"):
        Reference(1.0, math.nan)


def test_errors_are_channel_minus_reference(cruise):
    t = np.array([0.0, 10.0])
    channels = {n: np.zeros(2) for n in ("theta", "altitude", "airspeed", "x")}
    errors = cruise.errors(Trajectory(t, channels))
    np.testing.assert_allclose(errors["altitude"], -cruise.reference_altitude(t))
    assert errors["pitch"].tolist() == [-cruise.theta0] * 2
    x = cruise.x0.copy()
    assert cruise.error_at("altitude", 0.0, x) == 0.0
    assert cruise.error_at("airspeed", 0.0, x) == pytest.approx(0.0, abs=1e-12)
    assert cruise.within_band({"pitch": np.zeros(2), "altitude": np.array([4.9, -4.9])})
    assert not cruise.within_band({"pitch": np.zeros(2), "altitude": np.array([5.1, 0.0])})


def test_bad_tasks_are_refused_by_name(cruise):
    with pytest.raises(InputError, match=r"channels \['omega'\] are neither states nor among"):
        dataclasses.replace(cruise, channels={"spin": Channel("omega", 0.0, band=1.0)}, hold=())
    with pytest.raises(InputError, match="hold must name distinct channels among"):
        dataclasses.replace(cruise, hold=("pitch", "depth"))
    with pytest.raises(InputError, match="needs a band or a scale"):
        Channel("theta", 0.0)
    with pytest.raises(InputError, match="controls must be distinct control names"):
        dataclasses.replace(cruise, controls=("T_main", "thrust"))
    with pytest.raises(InputError, match="limits must be ActuatorLimits of"):
        dataclasses.replace(cruise, controls=("T_main",))


def test_the_operating_points_say_what_they_cannot_hold(cruise):
    no_altitude = dataclasses.replace(cruise, hold=("pitch", "airspeed"))
    with pytest.raises(InputError, match="need the altitude among the held channels"):
        operating_points(no_altitude, [1.0])
    one = dataclasses.replace(cruise, hold=("altitude",))
    with pytest.raises(InputError, match="holds 1 channels"):
        operating_points(one, [1.0])
    north = dataclasses.replace(cruise, hold=("altitude", "north"))  # a moving station
    with pytest.raises(InputError, match="need a constant reference of x"):
        scheduled_lqr(north)
    forward = Channel("u", 20.0, band=1.0)
    surge = dataclasses.replace(
        cruise, channels={**cruise.channels, "surge": forward}, hold=("altitude", "surge")
    )
    with pytest.raises(InputError, match="hold distinct altitude, airspeed and theta"):
        operating_points(surge, [1.0])


def test_a_task_is_any_airship_and_any_reference():
    """The level-flight task flown at another airspeed: a TrackingTask like the cruise, its
    operating points level trims at that airspeed."""
    task = level_flight_task(airspeed=15.0, duration=100.0)
    assert isinstance(task, TrackingTask) and task.start_airspeed == pytest.approx(15.0)
    ops = operating_points(task, [1.0, 0.8])
    for trim in ops.trims:
        assert trim.derived["airspeed"] == pytest.approx(15.0, abs=1e-6)


def test_any_function_of_time_is_a_reference_for_the_nmpc_not_the_lqr(cruise):
    from airship_casadi.control.nmpc import nmpc_problem

    def wave(t):
        return 20.0 + np.sin(np.asarray(t) / 50.0)

    channels = {**cruise.channels, "altitude": Channel("altitude", wave, band=5.0)}
    task = dataclasses.replace(cruise, channels=channels)
    errors = task.errors(
        Trajectory(
            np.array([0.0]), {n: np.zeros(1) for n in ("theta", "altitude", "airspeed", "x")}
        )
    )
    assert errors["altitude"].tolist() == [-20.0]
    prob = nmpc_problem(task, horizon=100.0)
    assert [t.name for t in prob.tracking_terms] == ["theta", "altitude", "airspeed"]
    with pytest.raises(InputError, match="need a constant reference of altitude"):
        scheduled_lqr(task)
