"""The NumPy baseline of bench/ against model.f: an independent cross-check of the equations."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from airship_casadi import AirshipModel, AirshipParams, Engine, FuelTank
from airship_casadi.layout import CONTROL_LAYOUT, state_layout
from bench.numpy_baseline import NumpyAirship

TOL = 1e-10


def _heavy_burn(params: AirshipParams) -> AirshipParams:
    """Large burn rate and a narrow tank so that every mass-rate term is O(1)."""
    tanks = tuple(dataclasses.replace(t, footprint=(0.1, 0.08)) for t in params.tanks)
    engines = tuple(dataclasses.replace(e, burn_rate=2e-2) for e in params.engines)
    return params.replace(tanks=tanks, engines=engines)


def _two_tanks() -> AirshipParams:
    """Two tanks (fore and aft, off-axis), each feeding one engine, fixed-volume buoyancy off the
    CV."""
    base = AirshipParams.as500()
    tanks = (
        FuelTank("fore", capacity=1.2, full_cm=(0.95, 0.1, 1.17), footprint=(0.1, 0.1)),
        FuelTank(
            "aft",
            capacity=0.8,
            full_cm=(-0.9, -0.05, 1.1),
            footprint=(0.12, 0.1),
            fuel_density=800.0,
        ),
    )
    engines = (
        Engine(
            "main",
            position=(-0.31, 0.0, 1.1),
            axis="tilt",
            thrust_input="T_main",
            tank="fore",
            burn_rate=5e-3,
        ),
        Engine(
            "tail",
            position=(-3.29, 0.0, 0.25),
            axis="y",
            thrust_input="T_tail",
            tank="aft",
            burn_rate=8e-3,
            share=0.7,
        ),
    )
    buoyancy = dataclasses.replace(base.buoyancy, mode="fixed_volume", center=(0.02, 0.0, -0.05))
    return base.replace(tanks=tanks, engines=engines, buoyancy=buoyancy, volume=17.0)


CASES = {
    "as500": AirshipParams.as500(),
    "as500_printed": AirshipParams.as500(aero_reading="printed"),
    "heavy_burn": _heavy_burn(AirshipParams.as500()),
    "two_tanks": _two_tanks(),
}


def _random_points(params: AirshipParams, n: int, seed: int):
    """Random states (all attitudes, fuel levels incl. the dry fade region), controls, winds."""
    rng = np.random.default_rng(seed)
    k = params.n_tanks
    lay = state_layout(k)
    caps = params.capacities()
    X = np.empty((n, lay.size))
    X[:, lay.slice("position")] = rng.normal(scale=100.0, size=(n, 3))
    X[:, lay.index("phi")] = rng.uniform(-np.pi, np.pi, n)
    X[:, lay.index("theta")] = rng.uniform(-1.4, 1.4, n)
    X[:, lay.index("psi")] = rng.uniform(-np.pi, np.pi, n)
    X[:, lay.slice("velocity")] = rng.normal(scale=[10.0, 3.0, 3.0], size=(n, 3))
    X[:, lay.slice("rates")] = rng.normal(scale=0.3, size=(n, 3))
    X[:, lay.slice("fuel")] = rng.uniform(0, 1, (n, k)) * caps
    fade = rng.random(n) < 0.25  # a quarter inside the last dry_threshold kg
    X[fade, lay.slice("fuel")] = rng.uniform(0.05, 0.95, (fade.sum(), k)) * params.dry_threshold
    U = np.column_stack(
        [
            rng.uniform(-40, 40, n),
            rng.uniform(-10, 10, n),
            rng.uniform(-1.5, 1.5, n),
            rng.uniform(-0.6, 0.6, n),
            rng.uniform(-0.6, 0.6, n),
        ]
    )
    # a fifth of the thrusts inside the rounded zone |T| < thrust_smoothing of the burn law
    small = rng.random(n) < 0.2
    for name in ("T_main", "T_tail"):
        U[small, CONTROL_LAYOUT.index(name)] = (
            rng.uniform(-1.2, 1.2, small.sum()) * params.thrust_smoothing
        )
    W = np.column_stack([rng.normal(scale=5.0, size=(n, 3)), rng.normal(scale=1.0, size=(n, 3))])
    return X, U, W


def _max_rel_err(model: AirshipModel, base: NumpyAirship, X, U, W) -> float:
    fmap = model.f.map(len(X))
    ref = np.asarray(fmap(X.T, U.T, W.T)).T
    got = np.array([base.xdot(x, u, w) for x, u, w in zip(X, U, W)])
    assert np.all(np.isfinite(ref)) and np.all(np.isfinite(got))
    return float(np.max(np.abs(ref - got) / (1.0 + np.abs(ref))))


@pytest.mark.parametrize("case", sorted(CASES))
def test_baseline_matches_model_at_random_points(airship, case):
    params = CASES[case]
    err = _max_rel_err(airship(params), NumpyAirship(params), *_random_points(params, 400, seed=1))
    assert err < TOL, f"{case}: max relative difference {err:.3e}"


@pytest.mark.parametrize(
    "switches",
    [
        dict(time_varying_mass=False),
        dict(with_gravity=False),
        dict(with_aerodynamics=False),
        dict(with_added_mass=False),
        dict(
            time_varying_mass=False,
            with_gravity=False,
            with_aerodynamics=False,
            with_added_mass=False,
        ),
    ],
)
def test_baseline_matches_model_with_switches(switches):
    params = _heavy_burn(AirshipParams.as500())
    err = _max_rel_err(
        AirshipModel(params, **switches),
        NumpyAirship(params, **switches),
        *_random_points(params, 100, seed=2),
    )
    assert err < TOL, f"{switches}: max relative difference {err:.3e}"


def test_baseline_matches_model_at_hover_and_empty_tank(airship):
    """The guarded points: zero airspeed (flow angles undefined) and an empty tank (no thrust, no
    flow)."""
    params = AirshipParams.as500()
    model, base = airship(params), NumpyAirship(params)
    u = model.controls(T_main=20.0, T_tail=3.0, gamma=0.2, delta_e=0.1)
    for fuel in (1.97, 0.0):
        x = model.hover_state(20.0, fuel=[fuel])
        for wind in (np.zeros(6), np.array([3.0, -1.0, 0.5, 0.2, 0.1, -0.3])):
            ref = model.xdot(x, u, wind)
            np.testing.assert_allclose(base.xdot(x, u, wind), ref, rtol=TOL, atol=TOL)
    empty = model.hover_state(20.0, fuel=[0.0])
    no_thrust = model.controls(gamma=0.2, delta_e=0.1)
    got = base.xdot(empty, u, np.zeros(6))
    assert got[model.index("m_fuel_1")] == 0.0  # an empty tank does not flow ...
    np.testing.assert_allclose(
        got, base.xdot(empty, no_thrust, np.zeros(6)), rtol=0, atol=1e-15
    )  # ... nor push


def test_mass_rate_terms_are_visible_to_the_comparison():
    """Guard against a vacuous comparison: the heavy-burn case's mass-rate terms are far above
    TOL."""
    params = _heavy_burn(AirshipParams.as500())
    X, U, W = _random_points(params, 50, seed=3)
    lay = state_layout(params.n_tanks)
    X[:, lay.slice("fuel")] = 0.5 * params.capacities()  # away from the fade: same thrust in both
    burn = NumpyAirship(params)
    frozen = NumpyAirship(params, time_varying_mass=False)
    acc = lay.indices("velocity", "rates")
    diff = max(
        np.max(np.abs(burn.xdot(x, u, w)[acc] - frozen.xdot(x, u, w)[acc]))
        for x, u, w in zip(X, U, W)
    )
    assert diff > 1e3 * TOL
