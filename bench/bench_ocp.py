"""Optimal control: each named problem by direct collocation (its default transcription) side by
side with multiple shooting, at quality parity, in one run.

Every collocation plan is replayed in the simulator (CVODES, 1 s output) and held against the
shooting plan: its replayed objective within 1 % of the shooting one's, and every band held as
well as the shooting plan holds it (``ocp.replay.check``). Rows:

* cruise (5000 s) versus N: build + solve of both transcriptions (N = 50 … 500; quick: 500 s,
  N = 20, 50), and "today": multiple shooting with CasADi's own NLP derivatives
  (``jacobian="casadi"``, the derivative path the project had before the assembled Jacobian).
  Targets: N = 100 at parity <= 0.1 s, N = 500 <= 0.4 s.
* cruise against a plain CasADi Radau-3 collocation (``plain_collocation.py``: the problem
  written as in CasADi's ``direct_collocation`` example, timed with its build), N = 100 and 500
  (quick: 500 s, N = 20): target >= 3x faster and <= 0.1 s (N = 100), <= 0.4 s (N = 500), the
  project's plan at parity with the shooting plan (replayed objective within 0.1 %, every band
  held on the 1 s replay); the project in the virtual machine and with its compiled functions
  looked up in a codegen cache that one run with code generation on filled (its time given).
  Side by side in ``plain_table()``.
* compiled (``codegen`` with a fresh cache, then the same cache again): cruise N = 100, target
  <= 0.1 s with a warm cache; the first run's compile time is reported.
* climb and gust at their defaults against today's multiple shooting: target >= 5x.
* a warm re-solve after a shift of one interval (primal-dual warm start, nothing rebuilt), for
  the default cruise and for a receding-horizon cruise (600 s, N = 60): target <= 20 ms.
* the replay check of the default cruise plan (``ocp.replay.check``, outputs every 1 s) at the
  CVODES tolerances 1e-6 ... 1e-9 against 1e-11: the largest pitch and altitude differences on
  the dense samples, the replayed objective, the band excursion, the CVODES steps and the time.
* the same dense replay by fixed-step RK4 (steps 1, 0.5, 0.25 s; ``replay_rk4``) against the
  CVODES check, in the virtual machine and compiled from a warm cache: its accuracy against the
  band's tolerance and its CPU time.

Run: ``python bench/bench_ocp.py [--quick]``.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

from common import Row, cli

from airship_casadi.codegen import find_compiler

HERE = Path(__file__).resolve().parent
_LAST: list[dict] = []  # the N sweep of the last run, for EXTRA_MARKDOWN
_PLOT = HERE / "ocp_vs_N.png"
_REPEAT = 3  # best of
_CPU: dict[int, float] = {}  # process CPU time (s) of the best runs, by id of their plan
_PLAIN: list[dict] = []  # the plain-collocation comparison of the last run, for EXTRA_MARKDOWN


def _ocp():
    try:
        from airship_casadi.cases import problems
        from airship_casadi.ocp.replay import check
    except ImportError:
        return None
    return problems, check


def _timed(make, transcription=None, repeat: int = _REPEAT, **options):
    """Best of ``repeat`` runs of build + solve of the problem ``make()``: (seconds, solver,
    plan); the CPU time of the best run is kept in ``_CPU[id(plan)]``."""
    problems, _ = _ocp()
    best = None
    for _ in range(repeat):
        prob = make()
        guess = problems.reference_guess(prob) if prob.name == "cruise" else None
        t0, c0 = time.perf_counter(), time.process_time()
        solver = prob.solver(transcription, **options)
        plan = solver.solve(guess=guess)
        elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
        if best is None or elapsed < best[0]:
            best = (elapsed, solver, plan)
            _CPU[id(plan)] = cpu
    return best


def _parity(check, reference, solver, plan, objective_tolerance: float = 0.01) -> tuple[bool, str]:
    """Whether ``plan`` (of ``solver``'s problem) is at quality parity with the shooting
    ``reference`` (a ReplayCheck): bands held, replayed objective within
    ``objective_tolerance`` (relative); and a note."""
    mine = check(solver, plan)
    rel = mine.objective / reference.objective - 1.0
    bands = all(
        v <= max(mine.tolerance[k], 1.05 * {**reference.path, **reference.final}[k])
        for k, v in {**mine.path, **mine.final}.items()
    )
    worst = max({**mine.path, **mine.final}.items(), key=lambda kv: kv[1], default=("-", 0.0))
    ok = bands and abs(rel) <= objective_tolerance
    note = (
        f"replayed objective {100 * rel:+.3f} % of shooting's, bands "
        f"{'held' if bands else 'NOT held'} (largest excursion {worst[0]} {worst[1]:.2g})"
    )
    return ok, note


def run(quick: bool = False) -> list[Row]:
    ocp = _ocp()
    if ocp is None:
        return []
    problems, check = ocp
    from airship_casadi.ocp import MultipleShooting

    horizon = 500.0 if quick else 5000.0
    Ns = (20, 50) if quick else (50, 100, 200, 500)
    repeat = 1 if quick else _REPEAT
    rows: list[Row] = []
    _LAST.clear()
    for N in Ns:

        def make(N=N):
            return problems.cruise(horizon=horizon, n_intervals=N)

        t_ms, s_ms, p_ms = _timed(make, MultipleShooting(), repeat)
        t_co, s_co, p_co = _timed(make, None, repeat)
        ok, note = _parity(check, check(s_ms, p_ms), s_co, p_co)
        _LAST.append(
            {
                "N": N,
                "shooting": t_ms,
                "collocation": t_co,
                "it_ms": p_ms.stats.iterations,
                "it_co": p_co.stats.iterations,
                "parity": ok,
                "transcription": p_co.transcription,
            }
        )
        target, met = "", None
        if horizon == 5000.0 and N in (100, 500):
            limit = 0.1 if N == 100 else 0.4
            target, met = f"<= {limit:g} s at parity", ok and t_co <= limit
        rows.append(
            Row(
                "ocp",
                f"cruise {horizon:g} s, N = {N}, build + solve",
                "collocation (default)",
                t_co,
                "multiple shooting",
                t_ms,
                "s",
                target,
                met,
                note=f"{p_co.transcription}; CPU {_CPU[id(p_co)]:.3f} vs {_CPU[id(p_ms)]:.2f} s; "
                f"{p_co.stats.iterations} vs {p_ms.stats.iterations} iterations; {note}",
            )
        )
        if N == 100 and not quick:
            t_old, _, p_old = _timed(make, MultipleShooting(), 1, jacobian="casadi")
            rows.append(
                Row(
                    "ocp",
                    "cruise 5000 s, N = 100, against today's multiple shooting",
                    "collocation (default)",
                    t_co,
                    "shooting, CasADi's derivatives",
                    t_old,
                    "s",
                    ">= 18x",
                    t_old / t_co >= 18,
                    note=f"{p_old.stats.iterations} iterations; assembled-Jacobian shooting "
                    f"{t_ms:.2f} s",
                )
            )
    if not quick:  # the committed plot is the full run's
        _plot(horizon)
        _LAST[-1]["plotted"] = True
    rows += _plain(problems, check, quick)
    rows += _others(problems, check, quick)
    rows += _warm_resolves(problems, quick)
    rows += _replay_tolerance(problems, check, quick)
    rows += _replay_rk4(problems, check, quick)
    if find_compiler() is not None and not quick:
        rows += _compiled(problems)
    return rows


def _plain(problems, check, quick: bool) -> list[Row]:
    """The default cruise against a plain CasADi Radau-3 collocation of the same problem (build +
    solve of both, best of the repeats), both replayed against the shooting plan; the project
    in the virtual machine, and again with its compiled functions in the codegen cache (filled
    by one run with code generation on, then looked up with it off). The side-by-side table is
    ``_PLAIN`` (``EXTRA_MARKDOWN``)."""
    import plain_collocation

    from airship_casadi.ocp import MultipleShooting
    from airship_casadi.settings import CodegenOptions

    rows = []
    _PLAIN.clear()
    cases = ((500.0, 20),) if quick else ((5000.0, 100), (5000.0, 500))
    repeat = 1 if quick else _REPEAT
    for horizon, N in cases:

        def make(horizon=horizon, N=N):
            return problems.cruise(horizon=horizon, n_intervals=N)

        t_co, s_co, p_co = _timed(make, None, repeat)
        cached = None
        if find_compiler() is not None:
            with tempfile.TemporaryDirectory() as cache:
                on = CodegenOptions(True, cache, verbose=False)
                fill, _, _ = _timed(make, None, 1, codegen=on)
                t_ca, s_ca, p_ca = _timed(make, None, repeat, codegen=CodegenOptions(False, cache))
                cached = (t_ca, fill, s_ca, p_ca)
        prob = make()  # the plain collocation once: it takes seconds
        c0 = time.process_time()
        p_plain, t_plain = plain_collocation.solve(prob, problems.reference_guess(prob))
        cpu_plain = time.process_time() - c0
        t_ms, s_ms, p_ms = _timed(make, MultipleShooting(), 1)
        ref = check(s_ms, p_ms)
        ok, note = _parity(check, ref, s_co, p_co, objective_tolerance=0.001)
        plain_ok, plain_note = _parity(check, ref, s_ms, p_plain, objective_tolerance=0.001)
        limit = 0.1 if N == 100 else 0.4
        target = ">= 3x, at parity (0.1 %)" + (f"; <= {limit:g} s" if horizon == 5000.0 else "")
        entry = {
            "N": N,
            "project": (t_co, _CPU[id(p_co)], p_co.stats.iterations, note),
            "plain": (t_plain, cpu_plain, p_plain.stats.iterations, plain_note, plain_ok),
            "shooting": t_ms,
        }
        variants = [("collocation (default), VM", t_co, p_co, ok, note)]
        if cached is not None:
            t_ca, fill, s_ca, p_ca = cached
            ok_ca, note_ca = _parity(check, ref, s_ca, p_ca, objective_tolerance=0.001)
            entry["cached"] = (t_ca, _CPU[id(p_ca)], p_ca.stats.iterations, note_ca, fill)
            variants.append(
                (
                    "collocation (default), compiled from the cache",
                    t_ca,
                    p_ca,
                    ok_ca,
                    f"{note_ca}; filling the cache (codegen on, compiling) {fill:.1f} s",
                )
            )
        _PLAIN.append(entry)
        for label, t, plan, at_parity, text in variants:
            met = at_parity and t_plain / t >= 3 and (horizon != 5000.0 or t <= limit)
            rows.append(
                Row(
                    "ocp",
                    f"cruise {horizon:g} s, N = {N}, build + solve, against a plain collocation",
                    label,
                    t,
                    "plain CasADi Radau 3 (direct_collocation example)",
                    t_plain,
                    "s",
                    target,
                    met,
                    note=f"{plan.transcription}; CPU {_CPU[id(plan)]:.3f} vs {cpu_plain:.2f} s; "
                    f"{plan.stats.iterations} vs {p_plain.stats.iterations} iterations; project: "
                    f"{text}; plain: {plain_note}; shooting {t_ms:.2f} s",
                )
            )
    return rows


def _others(problems, check, quick: bool) -> list[Row]:
    """Climb and gust at their defaults: collocation against today's multiple shooting."""
    rows = []
    climb = dict(altitude_gain=100.0, distance=800.0, n_intervals=12, max_horizon=200.0)
    gust = dict(wind=problems.fig7_gust(start=20.0), horizon=60.0, n_intervals=30)
    for name, make in (
        ("climb", lambda: problems.climb(**(climb if quick else {}))),
        ("gust", lambda: problems.gust(**(gust if quick else {}))),
    ):
        shooting = problems.SHOOTING[name]
        repeat = 1 if quick else _REPEAT
        t_co, s_co, p_co = _timed(make, None, repeat)
        t_ms, s_ms, p_ms = _timed(make, shooting, repeat)
        t_old, _, _ = _timed(make, shooting, 1, jacobian="casadi")
        ok, note = _parity(check, check(s_ms, p_ms), s_co, p_co)
        rows.append(
            Row(
                "ocp",
                f"{name} ({'small' if quick else 'defaults'}), build + solve",
                "collocation (default)",
                t_co,
                "today's shooting (CasADi's derivatives)",
                t_old,
                "s",
                ">= 5x at parity",
                ok and t_old / t_co >= 5,
                note=f"{p_co.transcription}; CPU {_CPU[id(p_co)]:.3f} s; {note}; shooting with the "
                "assembled Jacobian "
                f"{t_ms:.2f} s ({shooting.describe()})",
            )
        )
    return rows


def _warm_resolves(problems, quick: bool) -> list[Row]:
    """Median time of a warm re-solve after a one-interval shift (5 shifts)."""
    rows = []
    cases = [("cruise 5000 s, N = 100", dict(horizon=5000.0, n_intervals=100))]
    cases.append(("receding-horizon cruise 600 s, N = 60", dict(horizon=600.0, n_intervals=60)))
    if quick:
        cases = [("cruise 200 s, N = 10", dict(horizon=200.0, n_intervals=10))]
    for label, kw in cases:
        prob = problems.cruise(**kw)
        solver = prob.solver()
        plan = solver.solve(guess=problems.reference_guess(prob))
        cold = plan.stats.build_time + plan.stats.solve_time
        times, iterations = [], []
        for _ in range(2 if quick else 6):
            shifted = solver.shift(plan)
            t0 = time.perf_counter()
            plan = solver.solve(
                x0=plan.x[1], t0=plan.t[1], u_prev=plan.u[0], guess=shifted, refine=0
            )
            times.append(time.perf_counter() - t0)
            iterations.append(plan.stats.iterations)
        warm = statistics.median(times[1:])  # the first builds the warm-start solver
        rows.append(
            Row(
                "ocp",
                f"{label}: warm re-solve after a one-interval shift (median)",
                "solve(guess=shift(plan), refine=0)",
                warm * 1e3,
                "cold build + solve",
                cold * 1e3,
                "ms",
                "<= 20 ms",
                warm <= 0.020,
                note=f"{plan.transcription}; iterations {iterations}",
            )
        )
    return rows


def replay_tolerance(problems, check, quick: bool = False, tols=(1e-6, 1e-7, 1e-8, 1e-9)):
    """The default cruise plan's replay check at each tolerance of ``tols`` and at 1e-11: per
    tolerance (tol, seconds (best of 2), max |pitch difference| (rad), max |altitude
    difference| (m), relative objective difference, theta band excursion (rad), its tolerance,
    CVODES steps of the first segment) against the 1e-11 replay."""
    import numpy as np

    prob = problems.cruise(**({"horizon": 500.0, "n_intervals": 20} if quick else {}))
    solver = prob.solver()
    plan = solver.solve(guess=problems.reference_guess(prob))
    ref = check(solver, plan, tol=1e-11)
    out = []
    for tol in tols:
        best = float("inf")
        for _ in range(2):
            t0 = time.perf_counter()
            mine = check(solver, plan, tol=tol)
            best = min(best, time.perf_counter() - t0)
        a, b = mine.trajectory, ref.trajectory
        out.append(
            (
                tol,
                best,
                float(np.max(np.abs(a["theta"] - b["theta"]))),
                float(np.max(np.abs(a["altitude"] - b["altitude"]))),
                mine.objective / ref.objective - 1.0,
                mine.path["theta"],
                mine.tolerance["theta"],
            )
        )
    return out


def _replay_tolerance(problems, check, quick: bool) -> list[Row]:
    from airship_casadi.ocp.replay import REPLAY_TOL

    rows = []
    for tol, secs, dth, dalt, dobj, band, allowed in replay_tolerance(problems, check, quick):
        rows.append(
            Row(
                "ocp",
                f"cruise replay check at tol {tol:g} (vs 1e-11: pitch {dth:.1e} rad, altitude "
                f"{dalt:.1e} m, objective {dobj:+.1e}; band excursion {band:.2e} of {allowed:.1e} "
                "rad)",
                "check(tol)" + (" (default)" if tol == REPLAY_TOL else ""),
                secs,
                "–",
                None,
                "s",
            )
        )
    return rows


def replay_rk4(problems, check, quick: bool = False, steps=(1.0, 0.5, 0.25)):
    """The default cruise plan's dense replay (outputs every 1 s) by fixed-step RK4 at each step
    of ``steps`` (s) against the replay check at ``REPLAY_TOL`` (CVODES): per step (step, CPU s
    in the virtual machine, CPU s compiled from a warm cache, max |pitch difference| (rad) from
    a replay at 1e-11, relative objective difference, the band's tolerance (rad)), then the
    CVODES check's own (None, CPU s, compiled CPU s, pitch difference, objective difference,
    tolerance). CPU: process time, best of 2; the compiled step's compile (a first call, in a
    fresh cache) is not timed."""
    import numpy as np

    from airship_casadi.settings import CodegenOptions, IntegratorOptions
    from airship_casadi.simulation import simulate
    from airship_casadi.trajectory import dense_times

    prob = problems.cruise(**({"horizon": 500.0, "n_intervals": 20} if quick else {}))
    solver = prob.solver()
    plan = solver.solve(guess=problems.reference_guess(prob))
    ref = check(solver, plan, tol=1e-11)
    t_grid, nodes = dense_times(plan.t)
    controls = np.repeat(plan.u, np.diff(nodes), axis=0)
    names = prob.model.state_names

    def cpu(run) -> tuple[float, object]:
        best, out = float("inf"), None
        for _ in range(2):
            c0 = time.process_time()
            out = run()
            best = min(best, time.process_time() - c0)
        return best, out

    def measured(integrator, cache) -> tuple[float, float, float, float]:
        def run(codegen=False):
            return simulate(
                prob.model,
                plan.x[0],
                t_grid,
                controls,
                prob.wind,
                integrator=integrator,
                codegen=codegen,
            )

        vm, rep = cpu(run)
        cg = CodegenOptions(enabled=True, cache_dir=cache, verbose=False)
        compiled = cpu(lambda: run(cg))[0]
        objective = solver.objective(plan.t, rep.matrix(names)[nodes], plan.u)
        return (
            vm,
            compiled,
            float(np.max(np.abs(rep["theta"] - ref.trajectory["theta"]))),
            objective / ref.objective - 1.0,
        )

    out = []
    with tempfile.TemporaryDirectory() as cache:
        for h in steps:
            out.append(
                (
                    h,
                    *measured(IntegratorOptions(method="rk4", rk4_max_step=h), cache),
                    ref.tolerance["theta"],
                )
            )
        out.append((None, *measured(None, cache), ref.tolerance["theta"]))
    return out


def _replay_rk4(problems, check, quick: bool) -> list[Row]:
    rows = []
    *rk4, (_, cv_vm, cv_cg, cv_dth, cv_dobj, allowed) = replay_rk4(problems, check, quick)
    for h, vm, cg, dth, dobj, _ in rk4:
        rows.append(
            Row(
                "ocp",
                f"cruise dense replay by RK4, step {h:g} s (vs 1e-11: pitch {dth:.1e} rad of the "
                f"band's {allowed:.1e}, objective {dobj:+.1e}; compiled from a warm cache "
                f"{cg:.3f} s vs CVODES {cv_cg:.3f} s)",
                f"RK4 {h:g} s (VM)",
                vm,
                "CVODES at REPLAY_TOL (VM)",
                cv_vm,
                "s",
                note=f"CVODES: pitch {cv_dth:.1e} rad, objective {cv_dobj:+.1e}",
            )
        )
    return rows


def _compiled(problems) -> list[Row]:
    """Cruise N = 100 with a compiled NLP: a fresh cache (compiles), then the same cache."""
    from airship_casadi.settings import CodegenOptions

    rows = []
    with tempfile.TemporaryDirectory() as cache:
        cg = CodegenOptions(enabled=True, cache_dir=cache, verbose=False)

        def make():
            return problems.cruise(n_intervals=100)

        first, _, _ = _timed(make, None, 1, codegen=cg)
        again, _, p2 = _timed(make, None, _REPEAT, codegen=cg)
        vm, _, _ = _timed(make, None, _REPEAT)
        rows.append(
            Row(
                "ocp",
                "cruise 5000 s, N = 100, compiled NLP, warm cache",
                "collocation, codegen",
                again,
                "collocation, VM",
                vm,
                "s",
                "<= 0.1 s",
                again <= 0.1,
                note=f"first run (compiles into a fresh cache) {first:.2f} s; "
                f"{p2.stats.iterations} iterations",
            )
        )
    return rows


def _plot(horizon: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    N = [r["N"] for r in _LAST]
    pos = list(range(len(N)))
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for key, style in (("shooting", "o-"), ("collocation", "s-")):
        label = "multiple shooting" if key == "shooting" else "collocation (default)"
        axes[0].plot(pos, [r[key] for r in _LAST], style, label=label)
    axes[0].set_ylabel("build + solve (s)")
    axes[0].set_yscale("log")
    axes[0].legend()
    axes[1].plot(pos, [r["it_ms"] for r in _LAST], "o-", label="multiple shooting")
    axes[1].plot(pos, [r["it_co"] for r in _LAST], "s-", label="collocation (all rounds)")
    axes[1].set_ylabel("Ipopt iterations")
    axes[1].legend()
    for ax in axes:
        ax.set_xlabel("control intervals N")
        ax.set_xticks(pos, [str(n) for n in N])
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"cruise, {horizon:g} s horizon: multiple shooting vs collocation at parity")
    fig.tight_layout()
    fig.savefig(_PLOT, dpi=110)
    plt.close(fig)


def plain_table() -> str:
    """The plain-collocation comparison of the last run side by side (Markdown; empty if none):
    build + solve wall and CPU time, iterations, and the replay's verdict, per N."""
    if not _PLAIN:
        return ""
    lines = [
        "| cruise | project, VM: wall / CPU (iterations) | project, from the cache: wall / CPU "
        "| plain Radau 3: wall / CPU (iterations) | ratio (wall, VM / cache) | replay vs shooting "
        "(project; plain) |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for r in _PLAIN:
        t, cpu, it, note = r["project"]
        tp, cpu_p, it_p, note_p, _ = r["plain"]
        cache, ratio_cache = "–", ""
        if "cached" in r:
            tc, cpu_c, _, _, fill = r["cached"]
            cache = f"{tc:.3f} s / {cpu_c:.3f} s (filling it: {fill:.1f} s)"
            ratio_cache = f" / {tp / tc:.1f}x"
        lines.append(
            f"| N = {r['N']} | {t:.3f} s / {cpu:.3f} s ({it}) | {cache} | {tp:.2f} s / "
            f"{cpu_p:.2f} s ({it_p}) | {tp / t:.1f}x{ratio_cache} | {note}; {note_p} |"
        )
    return "\n".join(lines)


def EXTRA_MARKDOWN() -> str:
    """The N sweep as its own table, with the plot, and the plain-collocation comparison."""
    if not _LAST:
        return plain_table()
    lines = [
        "| N | shooting (s) | iterations | collocation (s) | iterations | parity | ratio |",
        "|---:|---:|---:|---:|---:|---|---:|",
    ]
    lines += [
        f"| {r['N']} | {r['shooting']:.2f} | {r['it_ms']} | {r['collocation']:.3f} | "
        f"{r['it_co']} | {'yes' if r['parity'] else '**no**'} | "
        f"{r['shooting'] / r['collocation']:.0f}x |"
        for r in _LAST
    ]
    plot = f"\n\n![cruise vs N]({_PLOT.name})" if _LAST[-1].get("plotted") else ""
    return "\n".join(lines) + plot + ("\n\n" + plain_table() if _PLAIN else "")


def main() -> None:
    cli(run, __doc__, "500 s horizon, N = 20 and 50, small climb and gust", extra=EXTRA_MARKDOWN)


if __name__ == "__main__":
    main()
