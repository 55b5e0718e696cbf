"""Dynamics evaluation: NumPy baseline per point vs model.f (SX VM single, SX map batch, compiled
batch).

Also the Jacobians (A, B, E) per point: NumPy central differences vs batched CasADi AD.
Run: ``python bench/bench_dynamics.py [--quick]``.
"""

from __future__ import annotations

import os
import tempfile

import numpy as np
from common import Row, best_time, cli

from airship_casadi import AirshipModel, AirshipParams
from airship_casadi.batch import BatchDynamics
from airship_casadi.codegen import compiled, find_compiler
from airship_casadi.settings import CodegenOptions
from bench.numpy_baseline import NumpyAirship


def _points(model, n: int, seed: int = 0):
    """Flight-like random points: attitudes, airspeeds up to ~25 m/s, rates, fuel, wind."""
    rng = np.random.default_rng(seed)
    st = model.layout.state
    X = np.tile(model.hover_state(20.0), (n, 1))
    X[:, st.slice("attitude")] = rng.uniform(-0.4, 0.4, (n, 3))
    X[:, st.index("u")] = rng.uniform(0, 25, n)
    X[:, st.indices("v", "w")] = rng.normal(scale=1.0, size=(n, 2))
    X[:, st.slice("rates")] = rng.normal(scale=0.05, size=(n, 3))
    X[:, st.index("m_fuel_1")] = rng.uniform(0.1, 1.97, n)
    U = np.column_stack(
        [rng.uniform(0, 30, n), rng.uniform(-3, 3, n), rng.uniform(-0.3, 0.3, (n, 3))]
    )
    W = np.column_stack([rng.normal(scale=3, size=(n, 3)), rng.normal(scale=0.3, size=(n, 3))])
    return X, U, W


def _fd_jacobians(base: NumpyAirship, x, u, w, h: float = 1e-6):
    """A, B, E by central differences of the NumPy baseline (what one does without AD)."""
    cols = []
    for vec, which in ((x, 0), (u, 1), (w, 2)):
        for i in range(vec.size):
            d = np.zeros(vec.size)
            d[i] = h
            args_p = [x, u, w]
            args_m = [x, u, w]
            args_p[which] = vec + d
            args_m[which] = vec - d
            cols.append((base.xdot(*args_p) - base.xdot(*args_m)) / (2 * h))
    return np.array(cols).T


def _buffer_trigger(mapped, *rows: np.ndarray):
    """A zero-argument call of ``mapped`` (inputs n x N) on the row arrays (N, n) (or single points
    (n,)), through Function.buffer: the cost of the evaluation itself, without Python-side
    conversions."""
    buf, trigger = mapped.buffer()
    keep = [np.ascontiguousarray(a) for a in rows] + [
        np.empty((mapped.size2_out(0), mapped.size1_out(0)))
    ]
    for i, a in enumerate(keep[:-1]):
        buf.set_arg(i, memoryview(a))
    buf.set_res(0, memoryview(keep[-1]))
    trigger.keep = (
        mapped,
        buf,
        keep,
    )  # the Function, its buffer and the arrays must outlive the trigger
    return trigger


def run(quick: bool = False) -> list[Row]:
    model = AirshipModel(AirshipParams.as500())
    base = NumpyAirship(model.params)
    n_np = 300 if quick else 2000
    n_batch = 2000 if quick else 20000
    X, U, W = _points(model, n_batch)
    rep = 3 if quick else 7

    t_np = best_time(lambda: [base.xdot(X[k], U[k], W[k]) for k in range(n_np)], repeat=rep) / n_np
    f = model.f
    t_call = best_time(lambda: [f(X[k], U[k], W[k]) for k in range(n_np // 4)], repeat=rep) / (
        n_np // 4
    )
    t_single = best_time(_buffer_trigger(f, X[0], U[0], W[0]), repeat=rep, number=n_np)
    sx = BatchDynamics(model)
    t_sx = best_time(lambda: sx.xdot(X, U, W), repeat=rep) / n_batch
    sx_thr = BatchDynamics(model, parallelization="thread")
    t_sx_thr = best_time(lambda: sx_thr.xdot(X, U, W), repeat=rep) / n_batch
    us = 1e6
    rows = [
        Row(
            "dynamics",
            "one evaluation, plain call f(x,u,w)",
            "SX VM, NumPy args",
            t_call * us,
            "NumPy baseline",
            t_np * us,
            "us/eval",
            note="Python call overhead dominates",
        ),
        Row(
            "dynamics",
            "one evaluation, buffer call (no conversions)",
            "SX VM (Function.buffer)",
            t_single * us,
            "NumPy baseline",
            t_np * us,
            "us/eval",
        ),
        Row(
            "dynamics",
            f"batch of {n_batch}, map serial",
            "SX VM map",
            t_sx * us,
            "NumPy baseline",
            t_np * us,
            "us/eval",
        ),
        Row(
            "dynamics",
            f"batch of {n_batch}, map thread",
            f"SX VM map ({os.cpu_count()} threads)",
            t_sx_thr * us,
            "NumPy baseline",
            t_np * us,
            "us/eval",
        ),
    ]

    n_jac = 100 if quick else 300
    t_fd = best_time(
        lambda: [_fd_jacobians(base, X[k], U[k], W[k]) for k in range(n_jac // 10)],
        repeat=max(2, rep // 2),
    ) / (n_jac // 10)
    t_ad = best_time(lambda: sx.jacobians(X, U, W), repeat=rep) / n_batch
    rows.append(
        Row(
            "jacobians",
            f"A,B,E per point, batch of {n_batch}",
            "SX AD map",
            t_ad * us,
            "NumPy central differences",
            t_fd * us,
            "us/point",
        )
    )

    if find_compiler() is None:
        return rows
    with tempfile.TemporaryDirectory() as cache:
        cf = compiled(f, CodegenOptions(True, cache_dir=cache, verbose=False))
        t_c1 = best_time(_buffer_trigger(cf, X[0], U[0], W[0]), repeat=rep, number=n_np)
        cb = BatchDynamics(model, codegen=CodegenOptions(True, cache_dir=cache, verbose=False))
        t_cb = best_time(lambda: cb.xdot(X, U, W), repeat=rep) / n_batch
        # the batch loop itself in C: code generation of the mapped Function, called through its
        # buffer
        t_cm = (
            best_time(
                _buffer_trigger(
                    compiled(f.map(n_batch), CodegenOptions(True, cache_dir=cache, verbose=False)),
                    X,
                    U,
                    W,
                ),
                repeat=rep,
            )
            / n_batch
        )
        t_cj = best_time(lambda: cb.jacobians(X, U, W), repeat=rep) / n_batch
    rows += [
        Row(
            "dynamics",
            "one evaluation, buffer call (no conversions)",
            "compiled (-O1)",
            t_c1 * us,
            "NumPy baseline",
            t_np * us,
            "us/eval",
        ),
        Row(
            "dynamics",
            f"batch of {n_batch}, map of compiled f",
            "compiled (-O1)",
            t_cb * us,
            "NumPy baseline",
            t_np * us,
            "us/eval",
            "<= 1 us and >= 300x",
            t_cb * us <= 1 and t_np / t_cb >= 300,
        ),
        Row(
            "dynamics",
            f"batch of {n_batch}, compiled map (loop in C)",
            "compiled (-O1)",
            t_cm * us,
            "NumPy baseline",
            t_np * us,
            "us/eval",
            note="no input checks",
        ),
        Row(
            "jacobians",
            f"A,B,E per point, batch of {n_batch}",
            "compiled AD map",
            t_cj * us,
            "NumPy central differences",
            t_fd * us,
            "us/point",
        ),
    ]
    return rows


def main() -> None:
    cli(run, __doc__, "fewer points and repeats")


if __name__ == "__main__":
    main()
