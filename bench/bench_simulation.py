"""The 5000 s Normal case: SciPy ``solve_ivp`` on the NumPy baseline vs CasADi CVODES (SX and
compiled).

The project's ``simulate`` (CVODES) and CVODES built directly on ``model.f`` (SX and compiled).
Same case (20 N main thrust from level hover at 20 m, full tank, no wind), same tolerances
(rtol 1e-8, atol 1e-10) and the same output grid for every integrator. The baseline is the fastest
SciPy method measured in the same run (LSODA, BDF, Radau; RK45 for information).
CVODES with an output grid stops at every grid point (CasADi allows the controls to change there),
so the grid spacing matters: 5 s (1001 points) is the main figure, 1 s (5001 points) is reported
too. Run: ``python bench/bench_simulation.py [--quick]``.
"""

from __future__ import annotations

import tempfile
import time

import casadi as ca
import numpy as np
from common import Row, best_time, cli, normal_case
from scipy.integrate import solve_ivp

from airship_casadi import AirshipModel, AirshipParams
from airship_casadi.codegen import compiled, find_compiler
from airship_casadi.settings import CodegenOptions
from airship_casadi.simulation import Simulator
from bench.numpy_baseline import NumpyAirship

RTOL, ATOL = 1e-8, 1e-10


def cvodes(f: ca.Function, nx: int, u, wind, tgrid) -> ca.Function:
    """CVODES (BDF, CasADi defaults otherwise) on ``xdot = f(x, u, wind)`` with constant u and
    wind."""
    x = ca.MX.sym("x", nx) if f.class_name() == "External" else ca.SX.sym("x", nx)
    dae = {"x": x, "ode": f(x, ca.DM(u), ca.DM(wind))}
    return ca.integrator(
        "normal_case", "cvodes", dae, float(tgrid[0]), tgrid, {"reltol": RTOL, "abstol": ATOL}
    )


def run(quick: bool = False) -> list[Row]:
    model = AirshipModel(AirshipParams.as500())
    x0, u, wind, T = normal_case(model)
    base = NumpyAirship(model.params)
    rep = 2 if quick else 5
    rows: list[Row] = []
    n_points = (1001,) if quick else (1001, 5001)
    methods = ("LSODA", "BDF") if quick else ("LSODA", "BDF", "Radau", "RK45")
    tg = np.linspace(0.0, T, 1001)
    scipy_times, finals = {}, {}
    for meth in methods:
        t0 = time.perf_counter()
        sol = solve_ivp(
            base.ode(u, wind), (0.0, T), x0, method=meth, rtol=RTOL, atol=ATOL, t_eval=tg
        )
        once = time.perf_counter() - t0
        scipy_times[meth] = (
            once
            if meth in ("RK45", "Radau")
            else min(
                once,
                best_time(
                    lambda meth=meth: solve_ivp(
                        base.ode(u, wind),
                        (0.0, T),
                        x0,
                        method=meth,
                        rtol=RTOL,
                        atol=ATOL,
                        t_eval=tg,
                    ),
                    repeat=max(1, rep - 2),
                ),
            )
        )
        finals[meth] = sol.y[:, -1]
    best = min(scipy_times, key=scipy_times.get)
    t_np = scipy_times[best]

    variants = [("CVODES, SX model", model.f)]
    cache = tempfile.TemporaryDirectory()
    if find_compiler() is not None:
        variants.append(
            (
                "CVODES, compiled f + Jacobian",
                compiled(
                    model.f,
                    CodegenOptions(True, cache_dir=cache.name, verbose=False),
                    with_jacobian=True,
                ),
            )
        )
    for n in n_points:
        grid = np.linspace(0.0, T, n)
        for label, f in variants:
            integ = cvodes(f, model.nx, u, wind, grid)
            t_build = best_time(
                lambda f=f, grid=grid: cvodes(f, model.nx, u, wind, grid), repeat=rep
            )
            t_run = best_time(lambda integ=integ: integ(x0=x0), repeat=rep)
            xf = np.array(integ(x0=x0)["xf"])[:, -1]
            steps = integ.stats().get("nsteps")
            # the ratio targets against LSODA are retired (the runs take milliseconds): <= 1 s
            target = "<= 1 s" if n == 1001 else ""
            met = t_run <= 1.0 if n == 1001 else None
            rows.append(
                Row(
                    "simulation",
                    f"5000 s Normal case, {n} output points",
                    label,
                    t_run,
                    f"solve_ivp {best} on NumPy",
                    t_np if n == 1001 else None,
                    "s",
                    target,
                    met,
                    note=f"{steps} steps, build {t_build * 1e3:.1f} ms, theta(T) "
                    f"{np.degrees(xf[4]):.4f} deg",
                )
            )
    simulators = [("project simulate() (CVODES)", Simulator(model, {"rtol": RTOL, "atol": ATOL}))]
    if find_compiler() is not None:
        simulators.append(
            (
                "project simulate(codegen=True) (CVODES)",
                Simulator(
                    model,
                    {"rtol": RTOL, "atol": ATOL},
                    codegen=CodegenOptions(True, cache_dir=cache.name, verbose=False),
                ),
            )
        )
    for n in n_points:
        grid = np.linspace(0.0, T, n)
        for label, sim in simulators:
            t0 = time.perf_counter()
            sim.run(x0, grid, controls=u)  # builds (compiles) and caches
            t_first = time.perf_counter() - t0
            t_sim = best_time(lambda sim=sim, grid=grid: sim.run(x0, grid, controls=u), repeat=rep)
            rows.append(
                Row(
                    "simulation",
                    f"5000 s Normal case, {n} output points",
                    label,
                    t_sim,
                    f"solve_ivp {best} on NumPy",
                    t_np if n == 1001 else None,
                    "s",
                    "<= 1 s" if n == 1001 else "",
                    t_sim <= 1.0 if n == 1001 else None,
                    note="incl. the derived outputs of the Trajectory; first run "
                    f"{t_first * 1e3:.0f} ms",
                )
            )
    cache.cleanup()
    for meth in methods:
        rows.append(
            Row(
                "simulation",
                f"SciPy solve_ivp {meth} on NumPy, 1001 output points",
                "–",
                scipy_times[meth],
                "–",
                None,
                "s",
                note=f"theta(T) {np.degrees(finals[meth][4]):.4f} deg",
            )
        )
    return rows


def main() -> None:
    cli(run, __doc__, "fewer methods and repeats")


if __name__ == "__main__":
    main()
