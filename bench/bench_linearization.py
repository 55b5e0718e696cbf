"""Linearisation along the fuel-burn trajectory: 1000 (A, B, E) triples at once vs NumPy finite differences.

The trajectory is the 5000 s Normal case sampled at 1000 points (CVODES). The project's figure is
``BatchDynamics.jacobians`` (``Function.map`` of the CasADi AD Jacobians, SX VM and compiled); the
baseline is central differences of the NumPy baseline (2 x (nx + nu + nw) = 48 evaluations per point),
timed on a subset and scaled to 1000 points. Target (issue 4 §6): 1000 A/B pairs in <= 0.5 s.
Run: ``python bench/bench_linearization.py [--quick]``.
"""
from __future__ import annotations

import argparse
import tempfile

import casadi as ca
import numpy as np

from common import Row, best_time, normal_case, rows_table

from airship_casadi import AirshipModel, AirshipParams
from airship_casadi.batch import BatchDynamics
from airship_casadi.codegen import find_compiler
from bench.bench_dynamics import _fd_jacobians
from bench.numpy_baseline import NumpyAirship

N_POINTS = 1000


def trajectory(model: AirshipModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """States (N_POINTS, nx) of the Normal case at evenly spaced times, with its controls and wind."""
    x0, u, wind, T = normal_case(model)
    x = ca.SX.sym("x", model.nx)
    grid = np.linspace(0.0, T, N_POINTS)
    integ = ca.integrator("normal_case", "cvodes", {"x": x, "ode": model.f(x, u, wind)}, 0.0, grid,
                          {"reltol": 1e-8, "abstol": 1e-10})
    return np.array(integ(x0=x0)["xf"]).T, u, wind


def run(quick: bool = False) -> list[Row]:
    model = AirshipModel(AirshipParams.as500())
    X, u, wind = trajectory(model)
    base = NumpyAirship(model.params)
    rep = 3 if quick else 5
    n_fd = 20 if quick else 100
    t_fd = best_time(lambda: [_fd_jacobians(base, X[k], u, wind) for k in range(0, N_POINTS, N_POINTS // n_fd)],
                     repeat=2) / n_fd * N_POINTS
    variants = [("SX AD, map", False)]
    if find_compiler() is not None:
        variants.append(("compiled AD, map", True))
    rows = []
    with tempfile.TemporaryDirectory() as cache:
        for label, cg in variants:
            bd = BatchDynamics(model, codegen=cg, cache_dir=cache)
            t = best_time(lambda: bd.jacobians(X, u, wind), repeat=rep)
            rows.append(Row("linearisation", f"{N_POINTS} (A, B, E) along the Normal case", label, t,
                            "NumPy central differences", t_fd, "s", "<= 0.5 s", t <= 0.5,
                            note=f"baseline timed on {n_fd} points"))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repeats and baseline points")
    print(rows_table(run(ap.parse_args().quick)))


if __name__ == "__main__":
    main()
