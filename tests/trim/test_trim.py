"""Trim: steady states, trims with targets, the hover limit, infeasible specs, sweeps."""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np
import pytest

from airship_casadi import AirshipModel, AirshipParams, InputError, SolverError
from airship_casadi.conventions import rotation_body_from_ned
from airship_casadi.layout import state_layout
from airship_casadi.trim import RESIDUAL_TOL, Trimmer, TrimSpec
from airship_casadi.trim.sweep import fuel_grid, sweep

DEG = math.pi / 180
#: u v w p q r phi theta: their derivatives in xdot
DYNAMIC = state_layout(1).indices("velocity", "rates", "phi", "theta")


@pytest.fixture(scope="module")
def params():
    return AirshipParams.as500()


@pytest.fixture(scope="module")
def trimmer(params):
    return Trimmer(params)


@pytest.fixture(scope="module")
def frozen(trimmer):
    return trimmer.model


def dynamic_derivatives(model, r):
    wind = np.concatenate([r.spec.wind, np.zeros(3)])
    return model.xdot(r.x, r.u, wind)[DYNAMIC]


def test_trimmer_uses_the_frozen_fuel_model(params):
    assert Trimmer(params).model.time_varying_mass is False
    assert Trimmer(AirshipModel(params, time_varying_mass=True)).model.time_varying_mass is False
    with pytest.raises(TypeError):
        Trimmer("AS500")


def test_steady_state_for_fixed_controls_matches_known_values(trimmer, frozen):
    r = trimmer.steady_state({"T_main": 20.0})
    assert r.solver == "newton" and r.status == "success"
    assert r.state["theta"] / DEG == pytest.approx(15.87, abs=0.01)
    assert r.state["u"] == pytest.approx(20.34, abs=0.01)
    assert abs(r.state["w"]) < 1e-9 and abs(r.state["phi"]) < 1e-9
    assert np.max(np.abs(dynamic_derivatives(frozen, r))) < 1e-9
    assert r.residual < RESIDUAL_TOL
    r = trimmer.steady_state({"T_main": 20.0, "delta_e": 10 * DEG})
    assert r.state["theta"] / DEG == pytest.approx(28.4, abs=0.05)
    assert r.state["w"] == pytest.approx(-0.266, abs=0.001)
    assert r.derived["alpha"] == pytest.approx(math.atan2(r.state["w"], r.state["u"]))


@pytest.mark.parametrize("fuel_fraction", [1.0, 0.5, 0.0])
def test_trim_equals_end_of_long_frozen_fuel_simulation(trimmer, frozen, fuel_fraction):
    """Simulate the frozen model from hover with fixed controls; the stable motion settles on the
    trim."""
    from airship_casadi.simulation import simulate

    controls = {"T_main": 15.0, "delta_e": 5 * DEG}
    r = trimmer.steady_state(controls, fuel_fraction=fuel_fraction)
    x0 = frozen.hover_state(20.0, fuel=[fuel_fraction * 1.97])
    traj = simulate(
        frozen,
        x0,
        [0.0, 300.0, 600.0],
        controls=frozen.controls(**controls),
        integrator={"rtol": 1e-11, "atol": 1e-11},
    )
    for name in ("phi", "theta", "u", "v", "w", "p", "q", "r"):
        assert traj[name][-1] == pytest.approx(r.state[name], abs=1e-6), name


@pytest.mark.parametrize("fuel_fraction, tank_y", [(0.5, 0.0), (0.3, 0.25)])
def test_hover_limit_puts_cm_under_cv(params, fuel_fraction, tank_y):
    """Neutral buoyancy, no thrust, no speed: the only moment is the weight's about the CV,
    so the trim attitude puts the system CM straight below the CV."""
    tank = params.tanks[0]
    p = params.replace(tanks=(dataclasses.replace(tank, full_cm=(0.95, tank_y, 1.17)),))
    r = Trimmer(p).solve(TrimSpec(fuel_fraction=fuel_fraction, airspeed=0.0))
    cm = p.system_cm([fuel_fraction * tank.capacity])  # independent of the solver
    cm_ned = np.asarray(rotation_body_from_ned(r.state["phi"], r.state["theta"], 0.0)).T @ cm
    assert abs(cm_ned[0]) < 1e-9 and abs(cm_ned[1]) < 1e-9 and cm_ned[2] > 0
    assert r.state["theta"] == pytest.approx(-math.atan2(cm[0], math.hypot(cm[1], cm[2])), abs=1e-9)
    if tank_y == 0.0:
        assert r.state["phi"] == 0.0
    else:
        assert r.state["phi"] == pytest.approx(math.atan2(cm[1], cm[2]), abs=1e-9)
    assert all(abs(r.state[n]) < 1e-12 for n in ("u", "v", "w", "p", "q", "r"))


def test_level_flight_trim(trimmer, frozen):
    spec = TrimSpec(airspeed=20.0, flight_path_angle=0.0, free=("T_main", "delta_e"))
    r = trimmer.solve(spec)
    assert r.solver == "ipopt" and r.status == "Solve_Succeeded"
    assert np.max(np.abs(dynamic_derivatives(frozen, r))) < 1e-8
    assert r.derived["airspeed"] == pytest.approx(20.0, abs=1e-8)
    assert abs(r.derived["flight_path_angle"]) < 1e-8
    assert r.state["theta"] == pytest.approx(r.derived["alpha"], abs=1e-8)  # level: theta = alpha
    assert 0 < r.control["T_main"] <= 20.0 and abs(r.control["delta_e"]) <= 30 * DEG
    assert r.control["T_tail"] == 0.0 and r.active_bounds == ()
    record = r.to_record()
    assert set(record["x"]) == set(frozen.state_names) and set(record["u"]) == set(
        frozen.control_names
    )
    json.dumps(record)


def test_climb_and_steady_wind(trimmer, frozen):
    climb = trimmer.solve(
        TrimSpec(airspeed=15.0, flight_path_angle=5 * DEG, free=("T_main", "delta_e"))
    )
    assert climb.derived["flight_path_angle"] == pytest.approx(5 * DEG, abs=1e-8)
    # a steady wind changes the ground track, not the motion relative to the air
    calm = trimmer.steady_state({"T_main": 20.0})
    windy = trimmer.steady_state({"T_main": 20.0}, wind=(4.0, -3.0, 0.5))
    for name in ("theta", "u", "w"):
        assert windy.state[name] == pytest.approx(calm.state[name], abs=1e-8)
    assert np.max(np.abs(dynamic_derivatives(frozen, windy))) < 1e-9


def test_coordinated_turn(trimmer, frozen):
    omega = 2 * DEG
    spec = TrimSpec(
        airspeed=15.0,
        flight_path_angle=0.0,
        turn_rate=omega,
        sideslip=0.0,
        free=("T_main", "T_tail", "delta_e", "delta_r"),
    )
    r = trimmer.solve(spec)
    xdot = frozen.xdot(r.x, r.u)
    assert np.max(np.abs(xdot[DYNAMIC])) < 1e-8
    assert xdot[frozen.index("psi")] == pytest.approx(omega, abs=1e-9)
    assert abs(r.derived["beta"]) < 1e-8 and r.derived["airspeed"] == pytest.approx(15.0)
    assert abs(r.state["phi"]) > 1e-4  # banked: the CM pendulum swings out


def test_over_determined_but_consistent_spec_is_solved_by_least_squares(trimmer):
    base = trimmer.solve(TrimSpec(airspeed=20.0, flight_path_angle=0.0, free=("T_main", "delta_e")))
    spec = TrimSpec(airspeed=20.0, flight_path_angle=0.0, turn_rate=0.0, free=("T_main", "delta_e"))
    assert trimmer.problem(spec).mode == "least_squares"
    r = trimmer.solve(spec)
    np.testing.assert_allclose(r.u, base.u, atol=1e-7)
    np.testing.assert_allclose(r.x, base.x, atol=1e-7)


def test_elevator_out_of_reach_is_reported_with_the_needed_deflection(trimmer):
    spec = TrimSpec(
        fuel_fraction=0.5, airspeed=5.0, flight_path_angle=0.0, free=("T_main", "delta_e")
    )
    with pytest.raises(SolverError) as info:
        trimmer.solve(spec)
    err = info.value
    assert err.status == "infeasible_bounds" and err.details["violated"] == ["delta_e"]
    needed = err.details["needed"]["delta_e"]
    assert needed < -30 * DEG
    assert (
        "delta_e would need" in str(err)
        and "[-30, 30] deg" in str(err)
        and "not a trim" in str(err)
    )
    # the reported deflection is the trim once the bound admits it
    wide = dataclasses.replace(spec, bounds={"delta_e": (-90 * DEG, 90 * DEG)})
    assert trimmer.solve(wide).control["delta_e"] == pytest.approx(needed, abs=1e-6)


def test_thrust_out_of_reach(trimmer):
    with pytest.raises(
        SolverError, match=r"T_main would need 2\d\.\d* N, outside its bound \[0, 20\] N"
    ):
        trimmer.solve(TrimSpec(airspeed=22.0, flight_path_angle=0.0, free=("T_main", "delta_e")))


def test_unreachable_targets_without_free_controls(trimmer):
    # fixed controls and a demanded speed: over-determined and inconsistent
    with pytest.raises(SolverError, match="cannot all be met"):
        trimmer.solve(TrimSpec(airspeed=10.0, controls={"T_main": 20.0}))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"fuel_fraction": 1.5}, "fuel_fraction must lie in"),
        ({"airspeed": -1.0}, "airspeed must be >= 0"),
        ({"airspeed": 0.0, "sideslip": 0.0}, "undefined at airspeed 0"),
        ({"free": ("thrust",)}, "unknown free control"),
        ({"controls": {"elevator": 0.1}}, "unknown control"),
        ({"free": ("delta_e",), "bounds": {"delta_e": (0.2, -0.2)}}, "lo <= hi"),
        ({"free": ("delta_e",), "controls": {"delta_e": 1.0}}, "outside its bounds"),
        ({"turn_rate": 0.05, "wind": (3.0, 0.0, 0.0)}, "not a steady state"),
        ({"flight_path_angle": 2.0}, "flight_path_angle must lie within"),
        ({"airspeed": float("nan")}, "must be finite"),
    ],
)
def test_bad_specs_raise(kwargs, match):
    with pytest.raises(InputError, match=match):
        TrimSpec(**kwargs)


def test_sweep_reuses_one_solver_and_writes_tables(tmp_path, params):
    trimmer = Trimmer(params)
    spec = TrimSpec(airspeed=20.0, flight_path_angle=0.0, free=("T_main", "delta_e"))
    result = sweep(spec, fuel_grid(11), trimmer)
    assert len(trimmer._problems) == 1 and not result.failures
    assert result.column("iterations").max() <= 10  # warm starts
    np.testing.assert_allclose(result.fuel_fractions, np.linspace(1, 0, 11))
    np.testing.assert_allclose(result.column("m_fuel_1"), 1.97 * np.linspace(1, 0, 11))
    # less fuel forward of the CV: the CM moves aft and the elevator must push the nose down harder
    assert np.all(np.diff(result.column("cm_x")) < 0) and np.all(
        np.diff(result.column("delta_e")) < 0
    )
    path = result.to_csv(tmp_path / "trim.csv")
    with path.open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:6] == ["fuel_fraction", "x [m]", "y [m]", "z [m]", "phi [rad]", "theta [rad]"]
    assert len(rows) == 12
    np.testing.assert_allclose(np.array(rows[1:], dtype=float), result.table(), rtol=0, atol=0)
    data = json.loads(result.to_json(tmp_path / "trim.json").read_text())
    assert data["records"][3]["u"]["delta_e"] == result.results[3].control["delta_e"]


def test_sweep_records_infeasible_points(trimmer):
    spec = TrimSpec(airspeed=10.0, flight_path_angle=0.0, free=("T_main", "delta_e"))
    result = sweep(spec, fuel_grid(5), trimmer)
    assert result.fuel_fractions.tolist() == [1.0, 0.75]
    assert [f for f, _ in result.failures] == [0.5, 0.25, 0.0]
    assert all("delta_e would need" in m for _, m in result.failures)
    with pytest.raises(SolverError):
        sweep(spec, fuel_grid(5), trimmer, stop_on_failure=True)
    with pytest.raises(InputError):
        fuel_grid(1)


def test_active_bounds_and_under_determined_requests(trimmer, frozen):
    base = trimmer.solve(TrimSpec(airspeed=20.0, flight_path_angle=0.0, free=("T_main", "delta_e")))
    need = base.control["T_main"]
    tight = trimmer.solve(
        TrimSpec(
            airspeed=20.0,
            flight_path_angle=0.0,
            free=("T_main", "delta_e"),
            bounds={"T_main": (0.0, need)},
        )
    )
    assert tight.active_bounds == ("T_main",)
    # three free controls for two targets: the trim of least scaled control effort (solver.py)
    r = trimmer.solve(
        TrimSpec(airspeed=20.0, flight_path_angle=0.0, free=("T_main", "gamma", "delta_e"))
    )
    assert trimmer.problem(r.spec).n_eq < trimmer.problem(r.spec).n_z
    assert np.max(np.abs(dynamic_derivatives(frozen, r))) < 1e-8

    def effort(c):
        return (
            (c["T_main"] / 10) ** 2
            + (c["gamma"] / (90 * DEG)) ** 2
            + (c["delta_e"] / (30 * DEG)) ** 2
        )

    assert effort(r.control) < effort(base.control)
