"""Simulator: accuracy (CVODES vs RK4, exact limiting cases), inputs, dry tank, failures, export."""

import numpy as np
import pytest

from airship_casadi import AirshipModel, AirshipParams
from airship_casadi.errors import InputError, SolverError, StateError
from airship_casadi.model import FUEL_ROUNDOFF
from airship_casadi.schedules import ControlSchedule, Step, Table
from airship_casadi.simulation import Simulator, simulate, simulator_for
from airship_casadi.trajectory import Trajectory, channel_unit, load_trajectory
from airship_casadi.wind import OneMinusCosineGust, SteadyWind


@pytest.fixture(scope="module")
def frozen():
    return AirshipModel(AirshipParams.as500(), time_varying_mass=False)


def test_cvodes_and_rk4_agree(model):
    t = np.arange(0.0, 301.0, 5.0)
    u = model.controls(T_main=20.0, delta_e=np.radians(5))
    a = simulate(model, model.hover_state(20.0), t, controls=u)
    b = simulate(
        model,
        model.hover_state(20.0),
        t,
        controls=u,
        integrator={"method": "rk4", "rk4_max_step": 0.25},
    )
    for name in ("x", "z", "theta", "u", "w", "q", "m_fuel_1"):
        scale = max(1.0, np.max(np.abs(a[name])))
        np.testing.assert_allclose(b[name], a[name], atol=1e-6 * scale, err_msg=name)


def test_drifts_with_steady_wind_exactly(model):
    # at rest relative to the air, with no thrust: the airship stays in equilibrium and is carried
    # along
    t = np.linspace(0.0, 100.0, 11)
    tr = simulate(model, model.hover_state(20.0), t, wind=SteadyWind([3.0, -1.0, 0.0]))
    np.testing.assert_allclose(tr["x"], 3.0 * t, atol=1e-9)
    np.testing.assert_allclose(tr["y"], -1.0 * t, atol=1e-9)
    np.testing.assert_allclose(tr.matrix(["u", "v", "w", "theta", "q"]), 0.0, atol=1e-9)
    np.testing.assert_allclose(tr["Wx"], 3.0)


def test_frozen_equals_time_varying_at_zero_thrust(model, frozen):
    t = np.arange(0.0, 200.0, 2.0)
    gust = OneMinusCosineGust([-5.0, 1.0, 0.5], 20.0, 30.0)
    u = model.controls(delta_e=np.radians(10))
    a = simulate(model, model.hover_state(20.0), t, controls=u, wind=gust)
    b = simulate(frozen, frozen.hover_state(20.0), t, controls=u, wind=gust)
    assert np.max(np.abs(a["theta"])) > 1e-3  # the gust moves it
    np.testing.assert_allclose(a.matrix(model.state_names), b.matrix(model.state_names), atol=1e-8)


def test_gust_inside_a_coarse_interval_is_resolved(model):
    x0 = model.hover_state(20.0)
    u = model.controls(T_main=20.0)
    gust = OneMinusCosineGust([-10.0, 0.0, 0.0], 103.0, 4.0)  # entirely inside [100, 110]
    coarse = simulate(model, x0, np.arange(0.0, 201.0, 10.0), controls=u, wind=gust)
    fine = simulate(model, x0, np.arange(0.0, 200.5, 0.5), controls=u, wind=gust)
    calm = simulate(model, x0, np.arange(0.0, 201.0, 10.0), controls=u)
    assert abs(coarse["u"][11] - calm["u"][11]) > 0.1  # the gust leaves a mark
    for name in ("x", "u", "w", "theta", "q"):
        np.testing.assert_allclose(coarse[name], fine[name][::20], atol=1e-6, err_msg=name)


def test_piecewise_constant_array_equals_held_table(model):
    t = np.arange(0.0, 101.0, 10.0)
    values = np.linspace(5.0, 25.0, t.size - 1)
    arr = np.zeros((t.size - 1, model.nu))
    arr[:, 0] = values
    a = simulate(model, model.hover_state(), t, controls=arr)
    b = simulate(
        model,
        model.hover_state(),
        t,
        controls=ControlSchedule(T_main=Table(t[:-1], values, "previous")),
    )
    np.testing.assert_allclose(
        a.matrix(model.state_names), b.matrix(model.state_names), rtol=1e-6, atol=1e-6
    )
    np.testing.assert_allclose(a["T_main"][:-1], values)


def test_step_schedule_applies_at_its_time(model):
    t = np.arange(0.0, 21.0, 1.0)
    tr = simulate(
        model,
        model.hover_state(),
        t,
        controls={"T_main": 20.0, "delta_e": Step(10.0, np.radians(10))},
    )
    assert tr["delta_e"][9] == 0.0 and tr["delta_e"][10] == pytest.approx(np.radians(10))
    assert tr["q"][9] == pytest.approx(
        simulate(model, model.hover_state(), t[:11], controls=model.controls(T_main=20.0))["q"][9],
        abs=1e-10,
    )


def test_dry_tank_run_continues_without_thrust(model):
    x0 = model.hover_state(20.0, fuel=[2e-3])  # ~10 s of fuel at 20 N
    t = np.arange(0.0, 301.0, 1.0)
    tr = simulate(model, x0, t, controls=model.controls(T_main=20.0))
    assert len(tr) == t.size and not tr.partial
    assert np.all(tr["m_fuel_1"] >= -FUEL_ROUNDOFF)  # never negative beyond round-off
    assert tr["m_fuel_1"][-1] < 1e-6
    assert abs(tr["fuel_flow_1"][-1]) < 1e-8  # flow stopped ...
    k = int(np.argmax(tr["u"]))
    assert 5 < k < 60 and tr["u"][-1] < 0.5 * tr["u"][k]  # ... so did the thrust: drag slows it


def test_integrators_are_built_once_and_reused(model):
    sim = Simulator(model)
    t = np.arange(0.0, 51.0, 5.0)
    sim.run(
        model.hover_state(),
        t,
        controls=model.controls(T_main=10.0),
        wind=OneMinusCosineGust([1, 0, 0], 5, 10),
    )
    n = len(sim._integrators)
    sim.run(
        model.hover_state(),
        t * 2,
        controls=model.controls(T_main=20.0),
        wind=OneMinusCosineGust([2, 0, 0], 10, 20),
    )
    assert len(sim._integrators) == n
    assert simulator_for(model) is simulator_for(model)


def test_channels_and_derived_outputs(model):
    t = np.arange(0.0, 31.0, 10.0)
    tr = simulate(model, model.hover_state(), t, controls=model.controls(T_main=20.0))
    names = set(tr.names)
    assert set(model.state_names) | set(model.control_names) | set(model.wind_names) <= names
    assert {
        "airspeed",
        "alpha",
        "cm_z",
        "inertia_yy",
        "fuel_cm_1_z",
        "fuel_flow_1",
        "total_mass",
    } <= names
    x = tr.matrix(model.state_names)[-1]
    d = model.derived(x, model.controls(T_main=20.0))
    assert tr["airspeed"][-1] == pytest.approx(float(d["airspeed"]))
    assert tr["inertia_yy"][-1] == pytest.approx(float(d["inertia"][1, 1]))
    assert tr["fuel_cm_1_z"][-1] == pytest.approx(float(np.ravel(d["fuel_cm"])[2]))
    assert channel_unit("theta") == "rad" and channel_unit("fuel_cm_dot_1_z") == "m/s"
    assert channel_unit("inertia_xy") == "kg m^2"


def test_csv_and_npz_round_trip(model, tmp_path):
    tr = simulate(
        model,
        model.hover_state(),
        np.arange(0.0, 21.0, 5.0),
        controls=model.controls(T_main=20.0),
        meta={"case": "demo"},
    )
    header = tr.to_csv(tmp_path / "a.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t" and tuple(header[1:]) == tr.names
    for path in (tmp_path / "a.csv", tr.to_npz(tmp_path / "a.npz")):
        back = load_trajectory(path)
        np.testing.assert_array_equal(back.t, tr.t)
        np.testing.assert_array_equal(back.matrix(tr.names), tr.matrix(tr.names))
    assert Trajectory.from_npz(tmp_path / "a.npz").meta["case"] == "demo"
    with pytest.raises(InputError, match=r"\.csv or \.npz"):
        load_trajectory(tmp_path / "a.txt")


def test_failure_names_time_and_what_was_tried():
    printed = AirshipModel(AirshipParams.as500("printed"))
    t = np.arange(0.0, 201.0, 1.0)
    with pytest.raises(
        SolverError, match=r"between t = \d+ s and t = \d+ s: theta reached .*tried CVODES"
    ) as info:
        simulate(printed, printed.hover_state(), t, controls=printed.controls(T_main=20.0))
    t_fail = info.value.details["t_fail"][0]
    part = simulate(
        printed,
        printed.hover_state(),
        t,
        controls=printed.controls(T_main=20.0),
        allow_partial=True,
    )
    assert part.partial and "failed" in part.message and part.t[-1] == t_fail
    assert np.all(np.abs(part["theta"]) < np.pi / 2)


def test_integrator_failure_status(model):
    with pytest.raises(SolverError, match="CV_TOO_MUCH_WORK") as info:
        simulate(
            model,
            model.hover_state(),
            [0.0, 100.0],
            controls=model.controls(T_main=20.0),
            integrator={"max_steps": 2},
        )
    assert info.value.status == "CV_TOO_MUCH_WORK"


@pytest.mark.parametrize(
    "kwargs, err, match",
    [
        (dict(t_grid=[0.0]), InputError, "at least 2"),
        (dict(t_grid=[0.0, 2.0, 1.0]), InputError, "increase"),
        (dict(controls=np.zeros((3, 5))), InputError, "shape"),
        (dict(controls=[1.0, 2.0]), InputError, "5 entries"),
        (dict(controls={"thrust": 1.0}), InputError, "unknown control"),
        (dict(wind=[1.0, 2.0]), InputError, "wind"),
        (dict(integrator={"method": "euler"}), InputError, "method"),
        (dict(integrator={"rtol": 0.0}), InputError, "rtol"),
        (dict(integrator={"rtl": 1e-6}), InputError, "unknown integrator option"),
        (dict(x0=np.zeros(3)), StateError, "state must have"),
    ],
)
def test_bad_inputs(model, kwargs, err, match):
    args = dict(x0=model.hover_state(), t_grid=np.arange(0.0, 11.0))
    args.update(kwargs)
    with pytest.raises(err, match=match):
        simulate(model, args.pop("x0"), args.pop("t_grid"), **args)
