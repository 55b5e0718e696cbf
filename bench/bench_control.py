"""Closed-loop control: LQR loop time, NMPC step times and tracking beside do-mpc, Monte Carlo
speed-up.

* LQR: the 5000 s closed loop of the fixed-gain and the scheduled LQR in calm air (wall time,
  plant included), beside the plant alone (controls held, the same 500 samples). Target (issue
  12): <= 1 s.
* NMPC against do-mpc (optional extra ``do-mpc``; :mod:`dompc_baseline`): the same task, model,
  start, sample time (10 s), horizon (600 s = 60 steps; also 300 s in the full run), objective
  terms and collocation (Radau, degree 2), both warm-started, both flown by the project's closed
  loop (the same plant, the same actuator limits). Rows: median and p99 step (ms, the first,
  cold step included), the first step, the 5000 s closed loop (s), Ipopt iterations, and the
  tracking (max and RMS pitch error, max altitude error). Targets: median <= 10 ms, p99 <= 50
  ms, closed loop <= 10 s, tracking at least as good as do-mpc's.
* Monte Carlo: turbulence runs of the fixed-gain LQR through the parallel runner on every core,
  beside the same runs in one process. Target: both cores busy (speed-up close to 2).

Quick mode: 500 s flights, 4 Monte Carlo runs of 200 s. Run: ``python bench/bench_control.py
[--quick]``.
"""

from __future__ import annotations

import os
import time

from common import Row, cli
from dompc_baseline import DoMpcController, available

from airship_casadi.cases.controller_comparison import ComparisonSettings, compare
from airship_casadi.cases.cruise import cruise_task
from airship_casadi.control import (
    NMPC,
    Condition,
    HeldControls,
    fixed_gain_lqr,
    run_closed_loop,
    run_metrics,
    scheduled_lqr,
)
from airship_casadi.control.defaults import DEFAULT_HORIZON

TS = 10.0


def _lqr_rows(duration: float) -> list[Row]:
    task = cruise_task(duration=duration)
    held = run_closed_loop(task, HeldControls()).wall_time
    rows = []
    for make in (fixed_gain_lqr, scheduled_lqr):
        ctrl = make(task, TS)
        run_closed_loop(task.with_duration(10 * TS), ctrl)  # warm the simulator's integrators
        res = run_closed_loop(task, ctrl)
        m = run_metrics(res)
        rows.append(
            Row(
                "control",
                f"{ctrl.name} closed loop, {duration:g} s calm (max pitch error "
                f"{m['max_pitch_error_deg']:.3f} deg)",
                "project",
                res.wall_time,
                "plant alone",
                held,
                "s",
                "<= 1 s" if duration == 5000 else "",
                res.wall_time <= 1.0 if duration == 5000 else None,
            )
        )
    return rows


def _flight(task, ctrl) -> tuple[dict, float]:
    res = run_closed_loop(task, ctrl)
    m = run_metrics(res)
    m["first_step_ms"] = float(res.log.solve_time[0] * 1e3)
    return m, res.wall_time


def _nmpc_rows(duration: float, horizon: float) -> list[Row]:
    task = cruise_task(duration=duration)
    t0 = time.perf_counter()
    nmpc = NMPC(task, TS, horizon)
    build = time.perf_counter() - t0
    ours, ours_wall = _flight(task, nmpc)
    theirs, theirs_wall = None, None
    note = ""
    if available():
        t0 = time.perf_counter()
        dompc = DoMpcController(task, TS, horizon)
        note = f"build {build:.2f} s vs do-mpc {time.perf_counter() - t0:.2f} s"
        theirs, theirs_wall = _flight(task, dompc)
    else:
        note = "do-mpc not installed (pip install '.[bench]')"

    def get(m, key):
        return None if m is None else m[key]

    full = duration == 5000 and horizon == DEFAULT_HORIZON
    h = f"{horizon:g} s horizon"
    rows = [
        Row(
            "control",
            f"NMPC step, median ({h})",
            "NMPC",
            ours["solve_time_median_ms"],
            "do-mpc",
            get(theirs, "solve_time_median_ms"),
            "ms",
            "<= 10 ms" if horizon == DEFAULT_HORIZON else "",
            ours["solve_time_median_ms"] <= 10 if horizon == DEFAULT_HORIZON else None,
            note,
        ),
        Row(
            "control",
            f"NMPC step, p99 ({h})",
            "NMPC",
            ours["solve_time_p99_ms"],
            "do-mpc",
            get(theirs, "solve_time_p99_ms"),
            "ms",
            "<= 50 ms" if horizon == DEFAULT_HORIZON else "",
            ours["solve_time_p99_ms"] <= 50 if horizon == DEFAULT_HORIZON else None,
        ),
        Row(
            "control",
            f"NMPC first (cold) step ({h})",
            "NMPC",
            ours["first_step_ms"],
            "do-mpc",
            get(theirs, "first_step_ms"),
            "ms",
        ),
        Row(
            "control",
            f"NMPC closed loop, {duration:g} s calm ({h})",
            "NMPC",
            ours_wall,
            "do-mpc",
            theirs_wall,
            "s",
            "<= 10 s" if full else "",
            ours_wall <= 10 if full else None,
        ),
        Row(
            "control",
            f"NMPC Ipopt iterations per step, median ({h})",
            "NMPC",
            ours["iterations_median"],
            "do-mpc",
            get(theirs, "iterations_median"),
            "",
        ),
    ]
    for key, label in (
        ("max_pitch_error_deg", "max pitch error"),
        ("rms_pitch_error_deg", "RMS pitch error"),
        ("max_altitude_error_m", "max altitude error"),
        ("max_airspeed_error_m_s", "max airspeed error"),
    ):
        unit = key.rsplit("_", 1)[-1] if not key.endswith("m_s") else "m/s"
        mine, other = ours[key], get(theirs, key)
        rows.append(
            Row(
                "control",
                f"NMPC tracking: {label} ({h})",
                "NMPC",
                mine,
                "do-mpc",
                other,
                unit,
                "<= do-mpc" if other is not None else "",
                (mine <= other * (1 + 1e-3) + 1e-6) if other is not None else None,
            )
        )
    return rows


def _monte_carlo_rows(duration: float, runs: int) -> list[Row]:
    settings = ComparisonSettings(ts=TS, duration=duration)
    cond = [Condition("turbulence", w20=10.0)]
    kw = {"controllers": ["fixed-lqr"], "seeds": runs, "progress": False}
    serial = compare(settings, cond, workers=1, **kw)
    cores = os.cpu_count() or 1
    parallel = compare(settings, cond, workers=cores, **kw)
    speedup = serial.wall_time / parallel.wall_time
    return [
        Row(
            "control",
            f"Monte Carlo, {runs} turbulence runs of {duration:g} s (speed-up "
            f"{speedup:.2f} on {parallel.workers} processes)",
            f"{parallel.workers} processes",
            parallel.wall_time,
            "1 process",
            serial.wall_time,
            "s",
            f">= {0.8 * min(cores, runs):.1f}x",
            speedup >= 0.8 * min(cores, runs),
        )
    ]


def run(quick: bool = False) -> list[Row]:
    duration = 500.0 if quick else 5000.0
    rows = _lqr_rows(duration)
    rows += _nmpc_rows(duration, DEFAULT_HORIZON)
    if not quick:
        rows += _nmpc_rows(duration, 300.0)
    rows += _monte_carlo_rows(200.0 if quick else 1000.0, 4 if quick else 8)
    return rows


def main() -> None:
    cli(run, __doc__, "500 s flights, 4 Monte Carlo runs of 200 s")


if __name__ == "__main__":
    main()
