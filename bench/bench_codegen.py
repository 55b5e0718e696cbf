"""Code generation: compile time vs evaluation speed at -O0 … -O3 (the basis of DEFAULT_FLAGS).

Functions: the dynamics ``f``; the Linearizer's (f, A, B, E); one RK4 interval of 10 sub-steps
with its Jacobian (the kind of function an OCP calls), as MX calling ``f`` and as inlined SX. Each
is compiled into a fresh cache (so the time includes generation, compilation and the verification
evaluation) and evaluated in a batch through ``Function.map``; the baseline is the SX virtual
machine on the same batch. Run: ``python bench/bench_codegen.py [--quick]``.
"""

from __future__ import annotations

import tempfile
import time

import casadi as ca
import numpy as np
from common import Row, best_time, cli

from airship_casadi import AirshipModel, AirshipParams
from airship_casadi.batch import BatchEvaluator
from airship_casadi.codegen import compiled, find_compiler
from airship_casadi.linearize import Linearizer
from airship_casadi.settings import CodegenOptions

LEVELS = ("-O0", "-O1", "-O2", "-O3")


def rk4_interval(
    model: AirshipModel, sym=ca.MX, dt: float = 10.0, substeps: int = 10
) -> ca.Function:
    """One shooting interval: ``substeps`` RK4 steps of ``dt/substeps`` s with constant u, no wind,
    and the Jacobian of the end state w.r.t. (x, u): ``(x, u) -> (xf, dxf_dx, dxf_du)``.
    ``sym=ca.MX`` calls ``model.f`` as a function (small code); ``ca.SX`` inlines every call."""
    x = sym.sym("x", model.nx)
    u = sym.sym("u", model.nu)
    w = ca.DM.zeros(model.nw)
    h = dt / substeps
    xk = x
    for _ in range(substeps):
        k1 = model.f(xk, u, w)
        k2 = model.f(xk + h / 2 * k1, u, w)
        k3 = model.f(xk + h / 2 * k2, u, w)
        k4 = model.f(xk + h * k3, u, w)
        xk = xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    name = f"rk4_interval_{sym.__name__}"
    return ca.Function(
        name,
        [x, u],
        [xk, ca.densify(ca.jacobian(xk, x)), ca.densify(ca.jacobian(xk, u))],
        ["x", "u"],
        ["xf", "dxf_dx", "dxf_du"],
    )


def run(quick: bool = False) -> list[Row]:
    if find_compiler() is None:
        return []
    model = AirshipModel(AirshipParams.as500())
    n = 2000 if quick else 10000
    rep = 3 if quick else 5
    x = np.tile(model.hover_state(20.0), (n, 1))
    x[:, model.index("u")] = np.linspace(0, 20, n)
    x[:, model.index("theta")] = 0.2
    u = np.tile(model.controls(T_main=20.0), (n, 1))
    w = np.zeros((n, model.nw))
    cases = [
        ("dynamics f", model.f, (x, u, w), levels := (("-O1", "-O2") if quick else LEVELS)),
        ("f + A, B, E (Linearizer)", Linearizer(model).jacobians, (x, u, w), levels),
        (
            "RK4 interval (10 sub-steps) + Jacobian, MX calling f",
            rk4_interval(model, ca.MX),
            (x, u),
            ("-O1",) if quick else ("-O1", "-O2"),
        ),
    ]
    if not quick:  # the inlined SX interval compiles for minutes at -O1 and above
        cases.append(
            (
                "RK4 interval (10 sub-steps) + Jacobian, SX inlined",
                rk4_interval(model, ca.SX),
                (x, u),
                ("-O0", "-O1"),
            )
        )
    rows = []
    for label, fn, args, levels in cases:
        n_eval = n if not fn.name().startswith("rk4_interval") else n // 20
        args = tuple(a[:n_eval] for a in args)
        sx = BatchEvaluator(fn)
        t_sx = best_time(lambda sx=sx, args=args: sx(*args), repeat=rep) / n_eval
        for flags in levels:
            with tempfile.TemporaryDirectory() as cache:
                t0 = time.perf_counter()
                cf = compiled(
                    fn, CodegenOptions(True, cache_dir=cache, flags=(flags,), verbose=False)
                )
                t_compile = time.perf_counter() - t0
                ev = BatchEvaluator(cf)
                t_c = best_time(lambda ev=ev, args=args: ev(*args), repeat=rep) / n_eval
            rows.append(
                Row(
                    "codegen",
                    f"{label}, {fn.n_instructions()} {'SX' if fn.is_a('SXFunction') else 'MX'} "
                    "instructions",
                    f"compiled {flags}",
                    t_c * 1e6,
                    f"{'SX' if fn.is_a('SXFunction') else 'MX'} VM map",
                    t_sx * 1e6,
                    "us/eval",
                    note=f"compile {t_compile:.2f} s",
                )
            )
    return rows


def main() -> None:
    cli(run, __doc__, "only -O1 and -O2, fewer points")


if __name__ == "__main__":
    main()
