"""Parameter sweep on the machine's cores: fuel fraction x gust amplitude x tank position.

Each scenario builds its airship (tank forward at x = +0.95 m or mirrored aft), flies 5000 s at 20 N
main thrust from hover, and meets a 1-cosine north gust (length 100 s, from t = 300 s); it returns
the final pitch and altitude. The project's figure is ``airship_casadi.parallel.run_scenarios`` on
every core; the baseline is the same scenarios in a plain serial loop in one process.
Run: ``python bench/bench_sweep.py [--quick]``.
"""

from __future__ import annotations

import dataclasses
import os
import time
from functools import cache

import casadi as ca
import numpy as np
from common import Row, cli

from airship_casadi import AirshipModel, AirshipParams
from airship_casadi.parallel import run_scenarios

GUST_START, GUST_LENGTH, DURATION = 300.0, 100.0, 5000.0


@cache
def _integrator(tank_x: float):
    """Model and CVODES integrator (parameter: gust amplitude) for a tank at body x = tank_x (m)."""
    p = AirshipParams.as500()
    p = p.replace(
        tanks=(dataclasses.replace(p.tanks[0], full_cm=(tank_x, 0.0, p.tanks[0].full_cm[2])),)
    )
    model = AirshipModel(p)
    x, t, amp = ca.SX.sym("x", model.nx), ca.SX.sym("t"), ca.SX.sym("amp")
    s = (t - GUST_START) / GUST_LENGTH
    inside = ca.logic_and(s > 0, s < 1)
    wx = ca.if_else(inside, amp / 2 * (1 - ca.cos(2 * np.pi * s)), 0)  # 1-cos gust, NED north
    dwx = ca.if_else(inside, amp / 2 * 2 * np.pi / GUST_LENGTH * ca.sin(2 * np.pi * s), 0)
    wind = ca.vertcat(wx, 0, 0, dwx, 0, 0)
    ode = ca.vertcat(model.f(x, ca.DM(model.controls(T_main=20.0)), wind), 1)
    xt = ca.vertcat(x, t)
    integ = ca.integrator(
        "gust_case",
        "cvodes",
        {"x": xt, "p": amp, "ode": ode},
        0.0,
        DURATION,
        {"reltol": 1e-8, "abstol": 1e-10, "max_num_steps": 200000},
    )
    return model, integ


def scenario(fuel_fraction: float, gust: float, tank_x: float) -> dict:
    """Final pitch (deg) and altitude (m) after the gusted flight."""
    model, integ = _integrator(tank_x)
    x0 = np.r_[model.hover_state(20.0, fuel=[fuel_fraction * model.params.tanks[0].capacity]), 0.0]
    xf = np.array(integ(x0=x0, p=gust)["xf"]).ravel()
    return {"theta_deg": float(np.degrees(xf[4])), "altitude_m": float(-xf[2])}


def run(quick: bool = False) -> list[Row]:
    grid = {
        "fuel_fraction": [0.25, 1.0] if quick else [0.0, 0.25, 0.5, 0.75, 1.0],
        "gust": [-10.0, -5.0] if quick else [-10.0, -5.0, 0.0, 5.0],
        "tank_x": [0.95, -0.95],
    }
    n = int(np.prod([len(v) for v in grid.values()]))
    t0 = time.perf_counter()
    serial = run_scenarios(scenario, grid, workers=1, progress=False)
    t_serial = time.perf_counter() - t0
    _integrator.cache_clear()  # the parallel workers build their own, too
    t0 = time.perf_counter()
    par = run_scenarios(scenario, grid, label="bench sweep")
    t_par = time.perf_counter() - t0
    same = all(a.value == b.value for a, b in zip(serial, par))
    cores = os.cpu_count() or 1
    return [
        Row(
            "sweep",
            f"{n} scenarios (fuel x gust x tank), 5000 s each",
            f"run_scenarios() on {cores} processes",
            t_par,
            "serial loop",
            t_serial,
            "s",
            note=f"results identical: {same}; includes model builds and process start",
        )
    ]


def main() -> None:
    cli(run, __doc__, "8 scenarios instead of 40")


if __name__ == "__main__":
    main()
