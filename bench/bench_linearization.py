"""Linearisation along the fuel-burn trajectory: 1000 (A, B, E) triples at once vs NumPy finite
differences.

The trajectory is the 5000 s Normal case sampled at 1000 points (``simulate``). The project's
figures are ``Linearizer.along`` and ``BatchDynamics.jacobians`` (the same AD Jacobians, both
through ``Function.buffer``; SX VM and compiled, ``codegen=True``); the
baseline is central differences of the NumPy baseline (2 x (nx + nu + nw) = 48 evaluations per
point), timed on a subset and scaled to 1000 points. Target (issue 4 §6): 1000 A/B pairs in <= 0.5
s. Run: ``python bench/bench_linearization.py [--quick]``.
"""

from __future__ import annotations

import tempfile

import numpy as np
from common import Row, best_time, cli, normal_case

from airship_casadi import AirshipModel, AirshipParams
from airship_casadi.batch import BatchDynamics
from airship_casadi.codegen import find_compiler
from airship_casadi.linearize import Linearizer
from airship_casadi.settings import CodegenOptions
from airship_casadi.simulation import simulate
from bench.bench_dynamics import _fd_jacobians
from bench.numpy_baseline import NumpyAirship

N_POINTS = 1000


def trajectory(model: AirshipModel) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Times, states (N_POINTS, nx), controls and wind of the Normal case (the project's
    ``simulate``)."""
    x0, u, wind, T = normal_case(model)
    grid = np.linspace(0.0, T, N_POINTS)
    traj = simulate(model, x0, grid, controls=u, integrator={"rtol": 1e-8, "atol": 1e-10})
    return grid, traj.matrix(model.state_names), u, wind


def run(quick: bool = False) -> list[Row]:
    model = AirshipModel(AirshipParams.as500())
    t, X, u, wind = trajectory(model)
    base = NumpyAirship(model.params)
    rep = 3 if quick else 5
    n_fd = 20 if quick else 100
    t_fd = (
        best_time(
            lambda: [
                _fd_jacobians(base, X[k], u, wind) for k in range(0, N_POINTS, N_POINTS // n_fd)
            ],
            repeat=2,
        )
        / n_fd
        * N_POINTS
    )
    switches = [False] + ([True] if find_compiler() is not None else [])
    rows = []
    with tempfile.TemporaryDirectory() as cache:
        for cg in switches:
            lin = Linearizer(model, codegen=CodegenOptions(cg, cache_dir=cache, verbose=False))
            lin.along(t, X, u, wind)  # builds (compiles) once
            tl = best_time(lambda lin=lin: lin.along(t, X, u, wind), repeat=rep)
            rows.append(
                Row(
                    "linearisation",
                    f"{N_POINTS} (A, B, E) along the Normal case",
                    f"Linearizer.along (buffer, {'compiled' if cg else 'SX'})",
                    tl,
                    "NumPy central differences",
                    t_fd,
                    "s",
                    "<= 0.5 s",
                    tl <= 0.5,
                    note=f"baseline timed on {n_fd} points",
                )
            )
        for cg in switches:
            label = f"BatchDynamics.jacobians (buffer, {'compiled' if cg else 'SX'})"
            bd = BatchDynamics(model, codegen=CodegenOptions(cg, cache_dir=cache, verbose=False))
            tb = best_time(lambda bd=bd: bd.jacobians(X, u, wind), repeat=rep)
            rows.append(
                Row(
                    "linearisation",
                    f"{N_POINTS} (A, B, E) along the Normal case",
                    label,
                    tb,
                    "NumPy central differences",
                    t_fd,
                    "s",
                    "<= 0.5 s",
                    tb <= 0.5,
                    note=f"baseline timed on {n_fd} points",
                )
            )
    return rows


def main() -> None:
    cli(run, __doc__, "fewer repeats and baseline points")


if __name__ == "__main__":
    main()
