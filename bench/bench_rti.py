"""Real-time-iteration NMPC against the converged NMPC and do-mpc, side by side in one process.

* The QP solver of the RTI by measurement: every CasADi QP plugin on the condensed QP (the free
  controls only) and the best on the sparse QP, over a short flight: feedback median.
* The 5000 s flight in calm air and through the gust: per-step median, p99 and maximum of the
  RTI's feedback phase, its preparation and the whole step, against the converged NMPC's step and
  do-mpc's (its iteration counts reported); the closed-loop errors of the RTI against the
  converged NMPC's.

The machine may be shared: the ratios, measured in one process, are what counts.

    python bench/bench_rti.py [--quick]
"""

from __future__ import annotations

import time

import numpy as np
from common import Row, cli
from dompc_baseline import USER_IPOPT, DoMpcController, available

from airship_casadi.cases.cruise import PAPER_GUST, cruise_task
from airship_casadi.control import NMPC, Condition, run_closed_loop, run_metrics
from airship_casadi.control.defaults import DEFAULT_HORIZON
from airship_casadi.control.rti import DEFINITE_ONLY, QP_SOLVERS, RTI

TS = 10.0
HORIZON = DEFAULT_HORIZON


def _stats(times_s) -> dict[str, float]:
    ms = np.asarray(times_s, dtype=float) * 1e3
    return {"median": float(np.median(ms)), "p99": float(np.percentile(ms, 99)), "max": ms.max()}


def qp_solver_table(duration: float = 200.0) -> list[dict]:
    """Feedback and preparation medians (ms) of every QP plugin, condensed and sparse, over a
    ``duration`` s calm flight (plugins that fail are reported with their error)."""
    task = cruise_task(duration=duration)
    out = []
    for condensed in (True, False):
        for qp in QP_SOLVERS:
            if not condensed and qp in (*DEFINITE_ONLY, "qpoases"):
                continue  # dense solvers (DAQP: positive definite Hessians only)
            row = {"qp_solver": qp, "condensed": condensed}
            try:
                rti = RTI(task, TS, HORIZON, qp_solver=qp, condensed=condensed)
                res = run_closed_loop(task, rti)
                row.update(
                    feedback_ms=_stats(rti.feedback_times[1:])["median"],
                    preparation_ms=_stats(rti.preparation_times[1:])["median"],
                    statuses=res.log.statuses,
                    first_command=res.log.commanded[1].tolist(),
                )
            except Exception as exc:  # a plugin that cannot take this QP is reported, not fatal
                row["error"] = f"{type(exc).__name__}: {str(exc).splitlines()[-1][:80]}"
            out.append(row)
            print(row, flush=True)
    return out


def _flight(task, ctrl, condition):
    res = run_closed_loop(task, ctrl, condition)
    m = run_metrics(res)
    return res, m


def run(quick: bool = False) -> list[Row]:
    duration = 500.0 if quick else 5000.0
    task = cruise_task(duration=duration)
    rows: list[Row] = []
    t0 = time.perf_counter()
    rti = RTI(task, TS, HORIZON)
    rti_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    nmpc = NMPC(task, TS, HORIZON)
    nmpc_build = time.perf_counter() - t0
    dompc = DoMpcController(task, TS, HORIZON, ipopt=USER_IPOPT) if available() else None
    for kind in ("calm", "gust"):
        cond = Condition(kind, gust=PAPER_GUST if kind == "gust" else None)
        r_res, r_m = _flight(task, rti, cond)
        fb, prep = _stats(rti.feedback_times), _stats(rti.preparation_times)
        whole = _stats(r_res.log.solve_time)
        n_res, n_m = _flight(task, nmpc, cond)
        nm = _stats(n_res.log.solve_time)
        d_m, d_iter = None, None
        if dompc is not None and kind == "calm":
            d_res, d_m = _flight(task, dompc, cond)
            d_st = _stats(d_res.log.solve_time)
            d_iter = (int(d_res.log.iterations[0]), float(np.median(d_res.log.iterations[1:])))
        for stat in ("median", "p99", "max"):
            rows.append(
                Row(
                    "rti",
                    f"RTI feedback, {stat} ({kind})",
                    "RTI feedback",
                    fb[stat],
                    "NMPC step",
                    nm[stat],
                    "ms",
                    {"median": "<= 5 ms (VM)", "p99": "<= 5 ms (VM)"}.get(stat, ""),
                    fb[stat] <= 5.0 if stat != "max" else None,
                )
            )
            rows.append(
                Row(
                    "rti",
                    f"RTI whole step (feedback + preparation), {stat} ({kind})",
                    "RTI step",
                    whole[stat],
                    "NMPC step",
                    nm[stat],
                    "ms",
                    ">= 20x" if stat == "median" else "",
                    nm[stat] / whole[stat] >= 20 if stat == "median" else None,
                    f"preparation {prep[stat]:.3g} ms",
                )
            )
            if d_m is not None:
                rows.append(
                    Row(
                        "rti",
                        f"RTI whole step vs do-mpc step, {stat} ({kind})",
                        "RTI step",
                        whole[stat],
                        "do-mpc step",
                        d_st[stat],
                        "ms",
                        ">= 50x" if stat == "median" else "",
                        d_st[stat] / whole[stat] >= 50 if stat == "median" else None,
                        f"do-mpc iterations: first {d_iter[0]}, then median {d_iter[1]:g}",
                    )
                )
        for err in ("pitch_error_deg", "altitude_error_m"):
            ours, ref = r_m[f"max_{err}"], n_m[f"max_{err}"]
            rows.append(
                Row(
                    "rti",
                    f"max {err.replace('_', ' ')} ({kind})",
                    "RTI",
                    ours,
                    "converged NMPC",
                    ref,
                    err.rsplit("_", 1)[1],
                    "within 10%",
                    abs(ours - ref) <= 0.1 * abs(ref),
                )
            )
    rows[0].note = f"build: RTI {rti_build:.2f} s, NMPC {nmpc_build:.2f} s"
    return rows


def main() -> None:
    cli(run, __doc__, "500 s flights")


if __name__ == "__main__":
    import sys

    if "--qp" in sys.argv:
        qp_solver_table()
    else:
        main()
