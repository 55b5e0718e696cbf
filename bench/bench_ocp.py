"""Optimal control: ``cruise`` construction and solve time, iterations and time per iteration vs N,
and the time per Ipopt iteration with and without code generation of the NLP functions.

* N sweep: ``ocp.cruise(n_intervals=N)`` over the paper's 5000 s horizon (N = 50 … 800; quick:
  500 s, N = 20, 50), solved from the default guess; the full run writes ``bench/ocp_vs_N.png``.
* Code generation: a short cruise (60 s, N = 20, 3 RK4 steps per interval; quick: 20 s) solved by
  the project's ``solve()`` (SX/MX virtual machine) and by ``solve(codegen=True)`` (compiled C,
  -O1, the interval as MX calling one SX RK4 step, ``interval="calls"``; the compile time is
  reported apart). Target (issue 6): time per iteration >= 2x lower with code generation.
* Compiled long horizons (full run only): the 5000 s cruise at N = 100 and 500 with
  ``codegen=True``, first solve (compiling into a fresh cache) and second solve (same cache), wall
  time including building. Targets (issue 5): <= 5 s (N = 100), <= 30 s (N = 500). (With the
  inlined SX interval the generated C grows with the RK4 steps per interval: 200 s / N = 20 took
  ~70 s to compile, the 5000 s problem did not compile in a session.)
Run: ``python bench/bench_ocp.py [--quick]``.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np
from common import Row, cli

from airship_casadi.codegen import CACHE_ENV, find_compiler

HERE = Path(__file__).resolve().parent
_LAST: list[dict] = []  # the N sweep of the last run, for EXTRA_MARKDOWN
_PLOT = HERE / "ocp_vs_N.png"


def _ocp():
    try:
        from airship_casadi.ocp import problems
    except ImportError:
        return None
    return problems


def _solve_compiled(prob, cache: str):
    """``prob.solve(codegen=True)`` with a fresh cache: (compile + build time, solve time,
    iterations, objective, decision vector)."""
    old = os.environ.get(CACHE_ENV)
    os.environ[CACHE_ENV] = cache
    try:
        plan = prob.solve(codegen=True)
    finally:
        if old is None:
            os.environ.pop(CACHE_ENV, None)
        else:
            os.environ[CACHE_ENV] = old
    s = plan.stats
    return s.build_time, s.solve_time, s.iterations, s.objective, plan.decision


def run(quick: bool = False) -> list[Row]:
    ocp = _ocp()
    if ocp is None:
        return []
    horizon = 500.0 if quick else 5000.0
    Ns = (20, 50) if quick else (50, 100, 200, 400, 500, 800)
    rows: list[Row] = []
    _LAST.clear()
    for N in Ns:
        t0 = time.perf_counter()
        prob = ocp.cruise(horizon=horizon, n_intervals=N)
        t_setup = time.perf_counter() - t0
        plan = prob.solve()
        s = plan.stats
        _LAST.append(
            {
                "N": N,
                "setup": t_setup,
                "build": s.build_time,
                "solve": s.solve_time,
                "iterations": s.iterations,
                "per_iter": s.time_per_iteration,
            }
        )
        target, met = "", None
        if horizon == 5000.0 and N in (100, 500):
            limit = 5.0 if N == 100 else 30.0
            target, met = f"<= {limit:g} s total", t_setup + s.build_time + s.solve_time <= limit
        rows.append(
            Row(
                "ocp",
                f"cruise {horizon:g} s, N = {N}",
                "build + solve (Ipopt)",
                t_setup + s.build_time + s.solve_time,
                "–",
                None,
                "s",
                target,
                met,
                note=f"setup {t_setup:.2f} s, NLP build {s.build_time:.2f} s, solve "
                f"{s.solve_time:.2f} s, {s.iterations} iterations, {s.time_per_iteration:.3f} "
                "s/iteration",
            )
        )
    if not quick:  # the committed plot is the full run's
        _plot(horizon)
        _LAST[-1]["plotted"] = True

    if find_compiler() is None:
        return rows
    cg_horizon = (
        20.0 if quick else 60.0
    )  # 1 or 3 RK4 sub-steps per interval: the C code grows with them
    prob = ocp.cruise(horizon=cg_horizon, n_intervals=20)
    plan = prob.solve()
    s = plan.stats
    with tempfile.TemporaryDirectory() as cache:
        t_build, t_solve, iters, _obj, w = _solve_compiled(prob, cache)
    per_c = t_solve / max(iters, 1)
    same = float(np.max(np.abs(w - plan.decision))) if plan.decision is not None else float("nan")
    rows.append(
        Row(
            "ocp",
            f"cruise {cg_horizon:g} s, N = 20: time per Ipopt iteration",
            "compiled NLP (-O1)",
            per_c,
            "SX/MX VM (solve())",
            s.time_per_iteration,
            "s/iteration",
            ">= 2x",
            s.time_per_iteration / per_c >= 2,
            note=f"compile + build {t_build:.1f} s vs build {s.build_time:.2f} s; iterations "
            f"{iters} vs {s.iterations}; max decision difference {same:.1e}",
        )
    )
    if not quick:
        rows += _compiled_long_horizons(ocp, {r["N"]: r for r in _LAST})
    return rows


def _compiled_long_horizons(ocp, vm: dict) -> list[Row]:
    """5000 s cruise with ``codegen=True`` at N = 100 and 500: first (compiling) and cached solve,
    against the VM solve of the N sweep (``vm``: its rows by N)."""
    rows: list[Row] = []
    for N, limit in ((100, 5.0), (500, 30.0)):
        base = vm.get(N)
        base_total = base["setup"] + base["build"] + base["solve"] if base else None
        with tempfile.TemporaryDirectory() as cache:
            for run_name in ("first (compiles)", "cached"):
                t0 = time.perf_counter()
                prob = ocp.cruise(n_intervals=N)
                t_setup = time.perf_counter() - t0
                t_build, t_solve, iters, _, _ = _solve_compiled(prob, cache)
                total = t_setup + t_build + t_solve
                rows.append(
                    Row(
                        "ocp",
                        f"cruise 5000 s, N = {N}, compiled NLP, {run_name}",
                        "build + solve (codegen=True)",
                        total,
                        "SX/MX VM (solve())",
                        base_total,
                        "s",
                        f"<= {limit:g} s total",
                        total <= limit,
                        note=f"setup {t_setup:.2f} s, build (+compile) {t_build:.2f} s, solve "
                        f"{t_solve:.2f} s, {iters} iterations, {t_solve / max(iters, 1):.3f} "
                        "s/iteration",
                    )
                )
    return rows


def _plot(horizon: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    N = [r["N"] for r in _LAST]
    pos = list(range(len(N)))  # N = 50 … 800 evenly spaced, labelled
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    axes[0].plot(pos, [r["setup"] + r["build"] for r in _LAST], "o-", label="construction")
    axes[0].plot(pos, [r["solve"] for r in _LAST], "s-", label="Ipopt solve")
    axes[0].set_ylabel("time (s)")
    axes[0].legend()
    axes[1].plot(pos, [r["iterations"] for r in _LAST], "o-")
    axes[1].set_ylabel("Ipopt iterations")
    axes[2].plot(pos, [r["per_iter"] for r in _LAST], "o-")
    axes[2].set_ylabel("time per iteration (s)")
    for ax in axes:
        ax.set_xlabel("shooting intervals N")
        ax.set_xticks(pos, [str(n) for n in N])
        ax.set_ylim(bottom=0)
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"cruise, {horizon:g} s horizon (RK4 steps <= 1 s)")
    fig.tight_layout()
    fig.savefig(_PLOT, dpi=110)
    plt.close(fig)


def EXTRA_MARKDOWN() -> str:
    """The N sweep as its own table, with the plot."""
    if not _LAST:
        return ""
    lines = [
        "| N | construction (s) | solve (s) | iterations | s / iteration |",
        "|---:|---:|---:|---:|---:|",
    ]
    lines += [
        f"| {r['N']} | {r['setup'] + r['build']:.2f} | {r['solve']:.2f} | {r['iterations']} | "
        f"{r['per_iter']:.3f} |"
        for r in _LAST
    ]
    plot = f"\n\n![cruise vs N]({_PLOT.name})" if _LAST[-1].get("plotted") else ""
    return "\n".join(lines) + plot


def main() -> None:
    cli(run, __doc__, "500 s horizon, N = 20 and 50", extra=EXTRA_MARKDOWN)


if __name__ == "__main__":
    main()
