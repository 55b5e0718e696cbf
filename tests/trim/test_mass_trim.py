"""Trim with per-tank fuel and ballonet air given or free, and the mass-flow controls' names."""

import dataclasses
import json
import math

import numpy as np
import pytest

from airship_casadi import (
    AirshipParams,
    InputError,
    SolverError,
    Trimmer,
    TrimSpec,
)
from airship_casadi.cli import main

DEG = math.pi / 180


@pytest.fixture(scope="module")
def two_tanks():
    return Trimmer(AirshipParams.example("as500_two_tanks"))


@pytest.fixture(scope="module")
def ballonets():
    return Trimmer(AirshipParams.example("as500_ballonets"))


def _equilibrium(trimmer, r):
    """Largest rigid-body derivative of the frozen model at the trim (independent of its
    equations: the model's own xdot)."""
    xd = trimmer.model.xdot(r.x, r.u)
    return np.abs(xd[trimmer.model.layout.state.indices("velocity", "rates")]).max()


def test_per_tank_masses_are_held(two_tanks):
    lay = two_tanks.model.layout  # names of this airship's tanks (the standard layout has one)
    spec = TrimSpec(
        controls={"T_main": 20.0}, masses={"m_fuel_1": 0.3, "m_fuel_2": 1.1}, layout=lay
    )
    r = two_tanks.solve(spec)
    assert (r.state["m_fuel_1"], r.state["m_fuel_2"]) == (0.3, 1.1)
    # the same as trimming the airship whose nominal fuel is that
    p = two_tanks.params.with_fuel([0.3, 1.1])
    fixed = Trimmer(p).solve(TrimSpec(controls={"T_main": 20.0}, fuel_fraction=0.3 / 1.2))
    assert fixed.state["m_fuel_2"] == pytest.approx(0.3)  # fraction applies to every tank ...
    same = Trimmer(p).solve(spec)
    np.testing.assert_allclose(same.x, r.x, atol=1e-12)  # ... masses to each its own
    assert r.state["theta"] > fixed.state["theta"]  # fuel aft: nose up
    assert _equilibrium(two_tanks, r) < 1e-9


def test_fuel_redistributed_to_trim_pitch(two_tanks):
    """Fixed thrust, elevator 0, the fuel free but its total held: the flight-path angle is
    trimmed by moving fuel forward (the pitch follows: alpha = 0 here)."""
    spec = TrimSpec(
        controls={"T_main": 20.0},
        flight_path_angle=12 * DEG,
        free=("m_fuel_1", "m_fuel_2"),
        masses={"m_fuel_1": 0.75, "m_fuel_2": 0.75},
        total_fuel=1.5,
        layout=two_tanks.model.layout,
    )
    r = two_tanks.solve(spec)
    fore, aft = r.state["m_fuel_1"], r.state["m_fuel_2"]
    assert fore + aft == pytest.approx(1.5, abs=1e-9) and fore > 1.0 > 0.5 > aft
    assert r.derived["flight_path_angle"] == pytest.approx(12 * DEG, abs=1e-9)
    assert r.control["delta_e"] == 0.0 and _equilibrium(two_tanks, r) < 1e-8
    # beyond what the tanks can hold: no trim, and the message says which equation fails
    with pytest.raises(SolverError, match="cannot all be met"):
        two_tanks.solve(dataclasses.replace(spec, flight_path_angle=5 * DEG))


def test_ballonet_air_trims_level_flight_without_elevator(ballonets):
    """Level 15 m/s with the elevator at 0: the air moves forward, as little as it can (the two
    ballonets mirror each other, so the moves are equal and opposite)."""
    spec = TrimSpec(
        airspeed=15.0,
        flight_path_angle=0.0,
        free=("T_main", "m_air_1", "m_air_2"),
        layout=ballonets.model.layout,
    )
    r = ballonets.solve(spec)
    nominal = ballonets.params.nominal_air()
    d1, d2 = r.state["m_air_1"] - nominal[0], r.state["m_air_2"] - nominal[1]
    assert d1 > 0.1 and d1 == pytest.approx(-d2, rel=1e-6)
    assert r.state["theta"] == pytest.approx(0.0, abs=1e-9) and _equilibrium(ballonets, r) < 1e-8
    # the elevator trim of the same flight, for comparison, needs a nose-down deflection
    elev = ballonets.solve(
        TrimSpec(airspeed=15.0, flight_path_angle=0.0, free=("T_main", "delta_e"))
    )
    assert elev.control["delta_e"] < -5 * DEG
    # bounds of a free mass are respected
    tight = ballonets.solve(
        dataclasses.replace(spec, bounds={"m_air_1": (0.0, nominal[0] + 0.5 * d1)})
    )
    assert tight.state["m_air_1"] == pytest.approx(nominal[0] + 0.5 * d1)
    assert "m_air_1" in tight.active_bounds
    # air_fraction sets the held fill of every ballonet
    half = ballonets.steady_state({"T_main": 10.0})
    empty = ballonets.solve(TrimSpec(controls={"T_main": 10.0}, air_fraction=0.0))
    assert half.state["m_air_1"] == nominal[0] and empty.state["m_air_1"] == 0.0


def test_names_through_the_models_layout(two_tanks, ballonets):
    with pytest.raises(InputError, match=r"unknown control\(s\) \['pump_1'\]"):
        TrimSpec(controls={"pump_1": 0.0})  # the standard layout has no pump
    spec = TrimSpec(controls={"T_main": 20.0, "pump_1": 0.0}, layout=two_tanks.model.layout)
    r = two_tanks.solve(spec)
    assert r.control["pump_1"] == 0.0 and len(r.u) == two_tanks.model.nu
    assert two_tanks.steady_state({"T_main": 20.0, "pump_1": 0.0}).x == pytest.approx(r.x)
    with pytest.raises(InputError, match=r"free \['pump_1'\]: a trim holds every mass"):
        two_tanks.solve(TrimSpec(free=("pump_1",), layout=two_tanks.model.layout))
    with pytest.raises(InputError, match=r"unknown control\(s\) \['m_air_1'\]"):
        two_tanks.solve(TrimSpec(free=("m_air_1",), layout=ballonets.model.layout))
    with pytest.raises(InputError, match=r"masses\['m_fuel_1'\] must lie in \[0, 1.2\] kg"):
        two_tanks.solve(TrimSpec(masses={"m_fuel_1": 1.5}))
    with pytest.raises(InputError, match=r"unknown mass\(es\) \['m_fuel_2'\]"):
        TrimSpec(masses={"m_fuel_2": 1.0})  # the standard layout has one tank
    with pytest.raises(InputError, match="total_fuel needs a free fuel mass"):
        TrimSpec(total_fuel=1.0)
    with pytest.raises(InputError, match="air_fraction must lie in"):
        TrimSpec(air_fraction=1.5)


def test_cli_trim_with_masses(capsys):
    argv = [
        "trim",
        "--params",
        "as500_ballonets",
        "--airspeed",
        "15",
        "--flight-path-deg",
        "0",
        "--free",
        "T_main,m_air_1,m_air_2",
        "--json",
    ]
    assert main(argv) == 0
    record = json.loads(capsys.readouterr().out)[0]
    assert record["x"]["m_air_1"] > 1.0 and abs(record["x"]["theta"]) < 1e-9
    assert main(["trim", "--params", "as500_two_tanks", "--mass", "m_air_1=1"]) == 2
    assert "unknown tank or ballonet 'm_air_1' in --mass" in capsys.readouterr().err


def test_linearisation_of_a_ballonet_airship(ballonets):
    """The ballonets' air masses are integrators: an integrator led by one is named "air", the
    default reduction drops (holds) them like the fuel; the blower's column of B moves its
    ballonet's mass."""
    from airship_casadi import AirshipModel, Linearizer
    from airship_casadi.modes import modes_of, name_mode

    trim = ballonets.steady_state({"T_main": 20.0})
    lm = Linearizer(AirshipModel(ballonets.params)).at(trim.x, trim.u)
    still = dict.fromkeys(("roll", "pitch", "yaw", "surge", "sway", "heave"), 0.0)
    lead = np.zeros(len(lm.state_names))
    lead[lm.state_names.index("m_air_2")] = 1.0
    assert name_mode(still, False, lead, lm.state_names) == "air"
    i, j = lm.state_names.index("m_air_1"), lm.control_names.index("blower_1")
    assert lm.B[0][i, j] == pytest.approx(1.0)
    reduced = lm.reduce()
    assert not {"m_fuel_1", "m_air_1", "m_air_2"} & set(reduced.state_names)
    assert "air" not in [m.name for m in modes_of(reduced)[0]]
