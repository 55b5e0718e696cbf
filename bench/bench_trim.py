"""Trim versus fuel fraction: the project's 101-point sweep vs SciPy ``root`` on the NumPy baseline.

Two specifications, each on 101 fuel fractions from full to empty with warm starts:
* "steady state for fixed controls" (T_main = 20 N, the rest 0; square: CasADi Newton rootfinder);
* "airspeed 15 m/s, T_main free" (Ipopt).
Both use the frozen-fuel model (as ``Trimmer`` does). Baseline: ``scipy.optimize.root`` (hybr,
finite-difference Jacobian) on the same equations built from the NumPy baseline (unknowns phi,
theta, u, v, w, p, q, r [, T_main]; equations the body accelerations and the roll/pitch rates [,
airspeed]), warm-started the same way. Target (issue 4 §6): the 101-point sweep in <= 1 s. Run:
``python bench/bench_trim.py``.
"""

from __future__ import annotations

import tempfile
import time

import numpy as np
from common import Row, cli
from scipy.optimize import root

from airship_casadi import AirshipParams
from airship_casadi.codegen import find_compiler
from airship_casadi.layout import system_layout
from airship_casadi.settings import CodegenOptions
from airship_casadi.trim import Trimmer, TrimSpec
from airship_casadi.trim.sweep import fuel_grid, sweep
from bench.numpy_baseline import NumpyAirship

_LAYOUT = system_layout(AirshipParams.as500())
_ST = _LAYOUT.state
_DYN = _ST.indices("velocity", "rates", "phi", "theta")  # u..r accelerations, phi_dot, theta_dot
_UNKNOWNS = ("phi", "theta", "u", "v", "w", "p", "q", "r")


def scipy_sweep(base: NumpyAirship, fractions, thrust: float, airspeed: float | None):
    """Warm-started ``root`` at each fuel fraction; returns (theta per point, failures)."""
    cap = base.p.tanks[0].capacity
    names = _UNKNOWNS + (("T_main",) if airspeed is not None else ())
    start = {"u": 15.0 if airspeed is None else airspeed, "T_main": thrust}
    z = np.array([start.get(n, 0.0) for n in names])
    thetas, fails = [], 0
    for ff in fractions:

        def residual(zz, ff=ff):
            val = dict(zip(names, zz))
            x = _ST.vector({n: val[n] for n in _UNKNOWNS}, m_fuel_1=ff * cap)
            u = _LAYOUT.control.vector(T_main=val.get("T_main", thrust))
            r = base.xdot(x, u, _LAYOUT.wind.zeros())[_DYN]
            speed = np.linalg.norm([val["u"], val["v"], val["w"]])
            return r if airspeed is None else np.r_[r, speed - airspeed]

        sol = root(residual, z, method="hybr", tol=1e-12)
        if sol.success:
            z = sol.x
            thetas.append(z[names.index("theta")])
        else:
            fails += 1
            thetas.append(np.nan)
    return np.array(thetas), fails


def run(quick: bool = False) -> list[Row]:
    params = AirshipParams.as500()
    base = NumpyAirship(
        params, time_varying_mass=False
    )  # trims hold the fuel frozen, as Trimmer does
    fractions = fuel_grid(101)
    specs = [
        ("steady state, T_main = 20 N fixed", TrimSpec(controls={"T_main": 20.0}), 20.0, None),
        ("airspeed 15 m/s, T_main free", TrimSpec(airspeed=15.0, free=("T_main",)), 10.0, 15.0),
    ]
    rows = []
    switches = [False] + (
        [True] if find_compiler() is not None and not quick else []
    )  # quick: no compiling
    with tempfile.TemporaryDirectory() as cache:
        for label, spec, thrust, airspeed in specs:
            t0 = time.perf_counter()
            thetas, fails = scipy_sweep(base, fractions, thrust, airspeed)
            t_np = time.perf_counter() - t0
            for cg in switches:
                t0 = time.perf_counter()
                trimmer = Trimmer(
                    params, codegen=CodegenOptions(cg, cache_dir=cache, verbose=False)
                )
                sweep(
                    spec, fractions[:2], trimmer
                )  # builds (compiles) the solvers of this structure
                t_build = time.perf_counter() - t0
                t0 = time.perf_counter()
                res = sweep(spec, fractions, trimmer)
                t_proj = time.perf_counter() - t0
                proj_theta = np.array([r.x[4] for r in res.results])
                agree = (
                    np.nanmax(np.abs(proj_theta - thetas))
                    if len(proj_theta) == len(thetas)
                    else float("nan")
                )
                iters = sum(r.iterations for r in res.results)
                rows.append(
                    Row(
                        "trim",
                        f"101-point fuel sweep: {label}",
                        f"trim.sweep ({res.results[0].solver}{', codegen' if cg else ''})",
                        t_proj,
                        "scipy root on NumPy",
                        t_np,
                        "s",
                        "<= 1 s",
                        t_proj <= 1.0,
                        note=f"{len(res.results)} solved, {len(res.failures)} failed, {iters} "
                        f"iterations; model + solver build {t_build:.2f} s; SciPy failed {fails}; "
                        f"max theta difference {np.degrees(agree):.1e} deg",
                    )
                )
    return rows


def main() -> None:
    cli(run, __doc__, "(same as the full run)")


if __name__ == "__main__":
    main()
