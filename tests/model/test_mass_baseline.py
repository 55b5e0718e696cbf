"""The NumPy baseline of bench/ against model.f for airships with transfer lines and ballonets:
an independent cross-check of every mass-channel term at random points."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from airship_casadi import AirshipModel, AirshipParams, Ballonet, TransferLine
from bench.numpy_baseline import NumpyAirship

TOL = 1e-10


def _everything(mode: str) -> AirshipParams:
    """Two tanks with two lines (one one-way), three ballonets off the axes, fast flows, narrow
    tanks and a wide fade-out so that every term is O(1)."""
    two = AirshipParams.example("as500_two_tanks")
    tanks = tuple(dataclasses.replace(t, footprint=(0.1, 0.08)) for t in two.tanks)
    lines = (
        TransferLine("aft to fore", "aft", "fore", max_flow=0.2),
        TransferLine("fore to aft", "fore", "aft", max_flow=0.1, reversible=False),
    )
    ballonets = (
        Ballonet("fore", (2.0, 0.3, 0.5), volume=1.5, blower_max=0.5, valve_max=0.5, air=0.5),
        Ballonet("aft", (-2.0, -0.2, 0.4), volume=1.0, blower_max=0.5, valve_max=0.5, air=0.5),
        Ballonet("top", (0.1, 0.0, -0.6), volume=0.5, blower_max=0.5, valve_max=0.5),
    )
    buoyancy = dataclasses.replace(two.buoyancy, mode=mode, center=(0.05, 0.0, -0.1))
    return two.replace(
        tanks=tanks,
        transfer_lines=lines,
        ballonets=ballonets,
        buoyancy=buoyancy,
        dry_threshold=0.05,
        engines=tuple(dataclasses.replace(e, burn_rate=5e-3) for e in two.engines),
    )


def _points(model: AirshipModel, n: int, seed: int):
    rng = np.random.default_rng(seed)
    lay = model.layout
    bounds = model.params.channel_bounds()
    X = np.zeros((n, model.nx))
    X[:, lay.state.slice("position")] = rng.normal(scale=100.0, size=(n, 3))
    X[:, lay.state.slice("attitude")] = rng.uniform(-1.2, 1.2, (n, 3))
    X[:, lay.state.slice("velocity")] = rng.normal(scale=[10.0, 3.0, 3.0], size=(n, 3))
    X[:, lay.state.slice("rates")] = rng.normal(scale=0.3, size=(n, 3))
    for name in lay.state.group("mass"):  # anywhere, a third of them near an end
        hi = bounds[name][1]
        col = rng.uniform(0, hi, n)
        near = rng.random(n) < 0.33
        thr = model.params.dry_threshold
        col[near] = np.where(
            rng.random(near.sum()) < 0.5,
            rng.uniform(0, thr, near.sum()),
            hi - rng.uniform(0, thr, near.sum()),
        )
        X[:, lay.state.index(name)] = col
    U = np.zeros((n, model.nu))
    U[:, lay.control.indices("standard")] = np.column_stack(
        [
            rng.uniform(-40, 40, n),
            rng.uniform(-10, 10, n),
            rng.uniform(-1.5, 1.5, n),
            rng.uniform(-0.6, 0.6, n),
            rng.uniform(-0.6, 0.6, n),
        ]
    )
    for name in lay.control.group("flows"):
        U[:, lay.control.index(name)] = rng.uniform(*bounds[name], n)
    W = np.column_stack([rng.normal(scale=5.0, size=(n, 3)), rng.normal(scale=1.0, size=(n, 3))])
    return X, U, W


@pytest.mark.parametrize("mode", ["neutral", "fixed_volume"])
@pytest.mark.parametrize("tvm", [True, False])
def test_baseline_matches_model_with_mass_channels(mode, tvm):
    params = _everything(mode)
    model = AirshipModel(params, time_varying_mass=tvm)
    base = NumpyAirship(params, time_varying_mass=tvm)
    X, U, W = _points(model, 300, seed=14)
    ref = np.asarray(model.f.map(len(X))(X.T, U.T, W.T)).T
    got = np.array([base.xdot(x, u, w) for x, u, w in zip(X, U, W)])
    err = float(np.max(np.abs(ref - got) / (1.0 + np.abs(ref))))
    assert err < TOL, f"max relative difference {err:.3e}"
    # the comparison sees the channels: they move the accelerations far above TOL
    lay = model.layout
    still = U.copy()
    still[:, lay.control.indices("flows")] = 0.0
    quiet = np.array([base.xdot(x, u, w) for x, u, w in zip(X, still, W)])
    acc = lay.state.indices("velocity", "rates")
    assert (np.abs(got[:, acc] - quiet[:, acc]).max() > 1e3 * TOL) == tvm
