"""AirshipParams: the AS500 readings of App. A, validation rules, TOML round trip."""

import dataclasses

import numpy as np
import pytest

from airship_casadi import (
    AddedMass,
    AeroCoefficients,
    AirshipParams,
    Buoyancy,
    Engine,
    FuelTank,
    InputError,
    ParameterError,
)
from airship_casadi.params import AERO_NAMES


def test_as500_readings():
    p = AirshipParams.as500()
    assert p.rigid_mass == 18.375 and p.n_tanks == 1
    assert p.tanks[0].capacity == 1.97 and p.tanks[0].fuel == 1.97
    # "fueled c.m." is the CM with the tank full at its forward location
    np.testing.assert_allclose(p.fueled_cm, [0.0, 0.0, 0.4032], atol=1e-12)
    np.testing.assert_allclose(p.system_cm(), p.fueled_cm)
    # the rigid part's own CM lies aft of and above the fueled CM
    assert p.rigid_cm[0] < 0 and p.rigid_cm[2] < 0.4032
    # rho V equals the rigid mass: the density reading 1.225 kg/m^3
    assert p.air_density * p.volume == pytest.approx(p.rigid_mass)
    assert [e.name for e in p.engines] == ["main", "tail"]
    assert all(e.tank == "main" for e in p.engines)
    # the full-fuel CM of the box tank is the printed tank location
    np.testing.assert_allclose(np.array(p.tanks[0].fuel_cm(1.97)).ravel(), [0.95, 0, 1.17])


def test_fuel_cm_moves_towards_the_floor_as_the_tank_drains():
    t = AirshipParams.as500().tanks[0]
    z_full = float(t.fuel_cm(t.capacity)[2])
    z_half = float(t.fuel_cm(0.5 * t.capacity)[2])
    z_empty = float(t.fuel_cm(0.0)[2])
    assert z_full < z_half < z_empty == pytest.approx(t.floor_z)
    assert z_empty - z_full == pytest.approx(0.5 * t.capacity / (720.0 * 0.20 * 0.15))


def test_aero_readings():
    printed = AeroCoefficients.reading("printed")
    figures = AeroCoefficients.reading("figures")
    assert printed == AeroCoefficients()
    assert printed.CM1 == 2.2194 and printed.CN1 == -2.2194 and printed.CZ2 == printed.CY2
    for n in AERO_NAMES:
        sign = -1 if n[:2] in ("CM", "CN") else 1
        assert getattr(figures, n) == sign * getattr(printed, n)
    assert AirshipParams.as500().aero == figures
    assert AirshipParams.as500("printed").aero == printed
    with pytest.raises(ParameterError, match="aero reading"):
        AeroCoefficients.reading("upside-down")


def test_added_mass_is_symmetric_and_matches_eqs_25_30():
    k = AddedMass().matrix6()
    np.testing.assert_allclose(k, k.T)
    assert k[1, 5] == -56.89 and k[2, 4] == 55.27 and k[1, 3] == -1.231
    assert np.linalg.eigvalsh(k).min() > 0


@pytest.mark.parametrize(
    "change, match",
    [
        (dict(rigid_mass=-1.0), "rigid_mass must be > 0"),
        (dict(rigid_mass=float("nan")), "rigid_mass must be finite"),
        (dict(rigid_mass="heavy"), "rigid_mass must be a real number"),
        (dict(rigid_inertia=((1, 0, 0), (0, -1, 0), (0, 0, 1))), "positive definite"),
        (dict(rigid_inertia=((1, 0.5, 0), (0, 1, 0), (0, 0, 1))), "symmetric"),
        (dict(rigid_inertia=((1, 0), (0, 1))), "rigid_inertia must be a 3x3 matrix"),
        (dict(rigid_cm=(0, 0)), "rigid_cm must have 3 components"),
        (dict(rigid_cm=(20.0, 0, 0)), "rigid_cm must lie within ref_length"),
        (dict(air_density=0.0), "air_density must be > 0"),
        (dict(gravity=-9.81), "gravity must be >= 0"),
        (dict(tanks=()), "at least one FuelTank"),
        (dict(dry_threshold=0.0), "dry_threshold must be > 0"),
    ],
)
def test_invalid_airship_values_raise(change, match):
    with pytest.raises(ParameterError, match=match):
        AirshipParams.as500().replace(**change)


def test_invalid_parts_raise():
    with pytest.raises(ParameterError, match=r"fuel must be within \[0, capacity=1.97\]"):
        FuelTank("t", capacity=1.97, full_cm=(0, 0, 1), fuel=2.5)
    with pytest.raises(ParameterError, match="fuel must be >= 0"):
        FuelTank("t", capacity=1.97, full_cm=(0, 0, 1), fuel=-0.1)
    with pytest.raises(ParameterError, match="capacity must be > 0"):
        FuelTank("t", capacity=0.0, full_cm=(0, 0, 1))
    with pytest.raises(ParameterError, match=r"footprint\[1\] must be > 0"):
        FuelTank("t", capacity=1.0, full_cm=(0, 0, 1), footprint=(0.2, 0.0))
    with pytest.raises(ParameterError, match="axis must be one of"):
        Engine("e", position=(0, 0, 0), axis="z", thrust_input="T_main", tank="main")
    with pytest.raises(ParameterError, match="thrust_input must be one of"):
        Engine("e", position=(0, 0, 0), axis="y", thrust_input="T_side", tank="main")
    with pytest.raises(ParameterError, match="burn_rate must be >= 0"):
        Engine("e", position=(0, 0, 0), axis="y", thrust_input="T_tail", tank="main", burn_rate=-1)
    with pytest.raises(ParameterError, match=r"buoyancy\.mode must be one of"):
        Buoyancy(mode="sinking")
    with pytest.raises(ParameterError, match="symmetric"):
        AddedMass(A2=((1, 0, 0), (0, 0, 0), (0, 0, 0)))
    with pytest.raises(ParameterError, match=r"aero\.CX1 must be finite"):
        AeroCoefficients(CX1=float("inf"))


def test_tank_and_engine_placement_rules():
    p = AirshipParams.as500()
    far = dataclasses.replace(p.tanks[0], full_cm=(9.0, 0.0, 1.17))
    with pytest.raises(ParameterError, match=r"box .* must lie within ref_length"):
        p.replace(tanks=(far,))
    orphan = dataclasses.replace(p.engines[0], tank="nowhere")
    with pytest.raises(ParameterError, match=r"tank must be one of \['main'\]"):
        p.replace(engines=(orphan, p.engines[1]))
    with pytest.raises(ParameterError, match="tank names must be unique"):
        p.replace(tanks=(p.tanks[0], p.tanks[0]))


def test_k_tanks_general_model():
    p = AirshipParams.as500()
    left = FuelTank("left", capacity=1.0, full_cm=(0.5, -0.4, 1.1))
    right = FuelTank("right", capacity=1.0, full_cm=(0.5, 0.4, 1.1), fuel=0.3)
    engines = (
        dataclasses.replace(p.engines[0], tank="left"),
        dataclasses.replace(p.engines[1], tank="right"),
    )
    q = p.replace(tanks=(left, right), engines=engines)
    assert q.n_tanks == 2 and q.tank_index("right") == 1
    np.testing.assert_allclose(q.nominal_fuel(), [1.0, 0.3])
    with pytest.raises(InputError, match="no tank named") as info:
        q.tank_index("centre")
    assert not isinstance(info.value, ParameterError)  # a lookup, not a parameter
    with pytest.raises(ParameterError, match="2 entries"):
        q.with_fuel([1.0])


def test_toml_round_trip(tmp_path):
    p = AirshipParams.as500().with_fuel([1.2])
    path = tmp_path / "as500.toml"
    p.save_toml(path)
    q = AirshipParams.load_toml(path)
    assert q == p


def test_toml_errors(tmp_path):
    path = tmp_path / "bad.toml"
    AirshipParams.as500().save_toml(path)
    text = path.read_text()
    path.write_text(text.replace("rigid_mass = 18.375", "rigid_mass = 18.375\nwingspan = 3.0"))
    with pytest.raises(
        ParameterError, match=r"unknown key\(s\) in airship parameters: \['wingspan'\]"
    ):
        AirshipParams.load_toml(path)
    path.write_text(text.replace('mode = "neutral"', 'mode = "neutral"\ncolour = "red"'))
    with pytest.raises(ParameterError, match=r"unknown key\(s\) in buoyancy"):
        AirshipParams.load_toml(path)
    path.write_text(text.replace("capacity = 1.97", 'capacity = 1.97\nshape = "round"'))
    with pytest.raises(ParameterError, match=r"unknown key\(s\) in tanks\[0\]"):
        AirshipParams.load_toml(path)
    path.write_text(text.replace("rigid_mass = 18.375", "rigid_mass = -18.375"))
    with pytest.raises(ParameterError, match="rigid_mass must be > 0"):
        AirshipParams.load_toml(path)
    path.write_text(text.replace("rigid_mass = 18.375\n", ""))
    with pytest.raises(ParameterError, match="missing required key 'rigid_mass'"):
        AirshipParams.load_toml(path)
    path.write_text("rigid_mass = = 3")
    with pytest.raises(ParameterError, match="not valid TOML"):
        AirshipParams.load_toml(path)
    with pytest.raises(ParameterError, match="not found"):
        AirshipParams.load_toml(tmp_path / "missing.toml")


# ----------------------------------------------------------------------------- control limits
def test_control_limits_are_the_airships_and_reach_every_default():
    """The standard controls' ranges have one home, AirshipParams.limits: the trim, the
    planning bounds and channel_bounds() read them, and a file's [limits] changes them all."""
    import math

    from airship_casadi.ocp.bounds import planning_bounds
    from airship_casadi.params import ControlLimits
    from airship_casadi.trim import TrimSpec

    params = AirshipParams.as500()
    assert params.limits == ControlLimits()
    bounds = params.channel_bounds()
    assert bounds["T_main"] == (0.0, 20.0) and bounds["gamma"] == (-math.pi / 2, math.pi / 2)
    assert bounds["m_fuel_1"] == (0.0, params.tanks[0].capacity)
    plan = planning_bounds(params, thrust_headroom=1.25, tilt_limit=math.radians(30))
    assert plan["T_main"] == (0.0, 25.0) and plan["gamma"] == (-math.radians(30), math.radians(30))
    assert plan["delta_e"] == bounds["delta_e"]

    narrow = params.replace(limits=ControlLimits(T_main=(0.0, 12.0)))
    assert narrow.channel_bounds()["T_main"] == (0.0, 12.0)
    assert planning_bounds(narrow, thrust_headroom=1.25)["T_main"] == (0.0, 15.0)
    spec = TrimSpec(free=("T_main", "delta_e"), airspeed=10.0)
    assert spec.bound("T_main", narrow.channel_bounds()) == (0.0, 12.0)
    again = AirshipParams.from_dict(narrow.to_dict())
    assert again.limits == narrow.limits


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"T_main": (5.0, 1.0)}, r"limits\.T_main must be \(low, high\) with low < high"),
        ({"gamma": (0.0,)}, r"limits\.gamma"),
        ({"delta_e": (float("nan"), 1.0)}, r"limits\.delta_e"),
    ],
)
def test_bad_control_limits_name_the_field(kwargs, match):
    from airship_casadi.params import ControlLimits

    with pytest.raises(ParameterError, match=match):
        ControlLimits(**kwargs)


def test_planning_headroom_is_checked():
    from airship_casadi.errors import InputError
    from airship_casadi.ocp.bounds import planning_bounds

    with pytest.raises(InputError, match="thrust_headroom must be >= 1"):
        planning_bounds(AirshipParams.as500(), thrust_headroom=0.5)
    with pytest.raises(InputError, match="tilt_limit must be within"):
        planning_bounds(AirshipParams.as500(), tilt_limit=2.0)
