"""Run every benchmark and write ``bench/results.md`` (machine, versions, one table per benchmark).

Each benchmark module has ``run(quick) -> list[Row]``; a row sets the project's figure beside the
baseline's, both measured in this run, with their ratio and the target it is held against.
Benchmarks report; they never fail (a benchmark that raises is reported as such).

    python bench/run_all.py [--quick] [--only dynamics,simulation,...] [--out bench/results.md]

NumPy speed depends on OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE (set on some machines here for old
OpenBLAS builds); to benchmark a current NumPy, unset both in this command alone:
``env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE python bench/run_all.py``. The table header
records the values and the BLAS kernel in use (threadpoolctl).
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import sys
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

from common import machine_info, rows_table  # noqa: E402

#: (module, title) in the order they run and appear.
BENCHMARKS: tuple[tuple[str, str], ...] = (
    ("bench_dynamics", "Dynamics evaluation and Jacobians"),
    ("bench_simulation", "The 5000 s Normal case"),
    ("bench_trim", "Trim versus fuel fraction"),
    ("bench_atmosphere_trim", "Trim versus fuel fraction at five altitudes (ISA)"),
    ("bench_linearization", "Linearisation along the trajectory"),
    ("bench_ocp", "Optimal control: collocation versus multiple shooting"),
    ("bench_replay", "The replay check of a plan: tolerance 1e-9 versus 1e-10"),
    ("bench_codegen", "Code generation: optimisation level"),
    ("bench_sweep", "Parallel scenario sweep"),
    ("bench_control", "Closed-loop control through the fuel burn"),
    ("bench_studies", "Parameter studies (local processes, Dask)"),
    ("bench_fmi", "The FMU in FMPy (model exchange, co-simulation)"),
    ("bench_startup", "Start-up of the command line"),
    ("bench_commands", "The figures and ocp cruise commands, phase by phase"),
    ("bench_rti", "Real-time-iteration NMPC against the converged NMPC and do-mpc"),
    ("bench_estimation", "State estimation: EKF, UKF and MHE steps, fuel from motion"),
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description="Run the airship_casadi benchmarks and write bench/results.md."
    )
    ap.add_argument(
        "--quick", action="store_true", help="fewer points, repeats and cases (a smoke run)"
    )
    ap.add_argument(
        "--only", default="", help="comma-separated benchmark names, e.g. dynamics,simulation"
    )
    ap.add_argument("--out", default=str(HERE / "results.md"), help="output Markdown file")
    args = ap.parse_args(argv)
    known = {m.removeprefix("bench_"): (m, t) for m, t in BENCHMARKS}
    chosen = [s.strip() for s in args.only.split(",") if s.strip()] or list(known)
    unknown = [c for c in chosen if c not in known]
    if unknown:
        ap.error(f"unknown benchmark(s) {unknown}; choose from {list(known)}")
    started = datetime.datetime.now(datetime.timezone.utc)
    lines = [
        "# airship_casadi benchmark results",
        "",
        f"Written by `python bench/run_all.py{' --quick' if args.quick else ''}` on "
        f"{started:%Y-%m-%d %H:%M} UTC. Times are the best of several repeats (wall clock); "
        "`ratio` = baseline / project (higher is better for the project).",
        "",
    ]
    lines += [f"- **{k}**: {v}" for k, v in machine_info().items()]
    for name in chosen:
        module, title = known[name]
        print(f"== {title} ({module})", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        lines += ["", f"## {title}", ""]
        try:
            mod = importlib.import_module(module)
            rows = mod.run(quick=args.quick)
            lines.append(
                rows_table(rows) if rows else "(nothing to measure here: see the module docstring)"
            )
            extra = getattr(mod, "EXTRA_MARKDOWN", None)
            if extra:
                lines += ["", extra()]
        except Exception:  # a benchmark reports; it never fails the run
            lines.append("Benchmark raised:\n\n```\n" + traceback.format_exc(limit=4) + "```")
        lines.append(f"\n_{module}: {time.perf_counter() - t0:.1f} s_")
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
