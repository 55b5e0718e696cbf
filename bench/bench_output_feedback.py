"""Output feedback: the scheduled LQR flown on the true state and on the estimates of an EKF, a UKF
and an MHE (with the fuel gauge and with the gauge failed), in calm air, a gust and Dryden
turbulence, over seeds; and the wall time of a long output-feedback closed loop.

Every run is one :func:`airship_casadi.control.output_feedback.fly_output_feedback` of the
paper's cruise (``cases.cruise``): the sensors read at their rates (10 Hz IMU) along the true
flight, the estimator at 10 Hz compiled (``codegen``), the controller every 10 s given the
estimate. Each seed draws the sensor noise, the start estimate (fuel 0.3 kg, 1 sigma, off) and,
in turbulence, the Dryden realisation. Runs are spread over ``--workers`` processes; the whole is
time-boxed (``--budget`` seconds: the runs not started by then are skipped and counted).

``--timing`` flies only the long loop (``--long`` seconds, gauge-failed EKF, calm), in this
process, on the two routes side by side: the EKF stepped over each controller sample's readings
in one call (the default) and one call per IMU period (the previous route); it prints both wall
times, their largest differences and the replay error of each.

    python bench/bench_output_feedback.py [--duration S] [--seeds N] [--ukf-seeds N]
        [--mhe-seeds N] [--long S] [--fuel-duration S] [--fuel-seeds N] [--workers N]
        [--budget S] [--out FILE.json] [--timing]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

import numpy as np

from airship_casadi.cases.controller_comparison import ComparisonSettings, comparison_conditions
from airship_casadi.control.output_feedback import FeedbackSettings, fly_output_feedback

CONTROLLER = "scheduled-lqr"
FEEDBACKS = {
    "true state": None,
    "EKF": FeedbackSettings("ekf", codegen=True),
    "UKF": FeedbackSettings("ukf", codegen=True),
    "MHE": FeedbackSettings("mhe", codegen=True),
    "EKF, gauge failed": FeedbackSettings("ekf", gauge_failed=True, codegen=True),
    "UKF, gauge failed": FeedbackSettings("ukf", gauge_failed=True, codegen=True),
    "MHE, gauge failed": FeedbackSettings("mhe", gauge_failed=True, codegen=True),
}
SETTLE = 100.0  # s: the errors "after the start" are measured from here


def one(label, condition, seed, settings, feedback) -> dict:
    t0 = time.perf_counter()
    out = fly_output_feedback(CONTROLLER, condition, seed, settings, feedback, keep=True)
    m = dict(out.metrics)
    traj = out.trajectory
    late = traj.t >= SETTLE
    if late.any():
        err = settings.task().errors(traj)
        m["max_pitch_error_after_settle_deg"] = float(np.degrees(np.abs(err["pitch"][late]).max()))
        m["max_altitude_error_after_settle_m"] = float(np.abs(err["altitude"][late]).max())
    m.update(label=label, condition=condition.key, seed=seed, run_s=time.perf_counter() - t0)
    m["duration"] = settings.duration
    return {k: v for k, v in m.items() if isinstance(v, (int, float, str, bool))}


def plan(args) -> list[tuple]:
    """The runs, most wanted first: the timed long loop, the gauge-failed fuel flights, then
    seed by seed the true state and the EKFs (``--seeds``), the UKFs (``--ukf-seeds``) and the
    MHEs (``--mhe-seeds``) in every condition."""
    conds = comparison_conditions((5.0,), (-10.0, args.gust_start, 20.0))
    settings = ComparisonSettings(duration=args.duration, codegen=True)
    gauge_failed = FEEDBACKS["EKF, gauge failed"]
    jobs = []
    if args.long > 0:
        long = ComparisonSettings(duration=args.long, codegen=True)
        jobs.append(("EKF, gauge failed", conds[0], 0, long, gauge_failed))
    fuel = ComparisonSettings(duration=args.fuel_duration, codegen=True)
    jobs += [("EKF, gauge failed", conds[0], s, fuel, gauge_failed) for s in range(args.fuel_seeds)]
    seeds = {"UKF": args.ukf_seeds, "MHE": args.mhe_seeds}
    n = {label: seeds.get(label.split(",")[0], args.seeds) for label in FEEDBACKS}
    for s in range(max(n.values())):
        for label, fb in FEEDBACKS.items():
            if s < n[label]:
                jobs += [(label, c, s, settings, fb) for c in conds]
    return jobs


def timing(long: float) -> None:
    """The long loop on the batched route and on the previous one, in this process."""
    from dataclasses import replace

    from airship_casadi.control.loop import replay_commands, run_closed_loop
    from airship_casadi.control.registry import build_controller

    cond = comparison_conditions((5.0,), (-10.0, 100.0, 20.0))[0]
    settings = ComparisonSettings(duration=long, codegen=True)
    task = settings.task()
    controller = build_controller(CONTROLLER, task, settings.controller())
    new = FEEDBACKS["EKF, gauge failed"]
    routes = {"batched": new, "per IMU period (previous)": replace(new, batched=False)}

    def fly(fb, t):
        return run_closed_loop(
            t,
            controller,
            cond,
            seed=0,
            ts=settings.ts,
            output_step=settings.output_step,
            codegen=True,
            estimator=fb.build(t),
        )

    short = replace(task, duration=20.0)  # the same model: the same estimator (built once)
    for fb in routes.values():  # build and compile (cached) first: the walls are the loops'
        fly(fb, short)
    runs = {}
    for label, fb in routes.items():
        t0, c0 = time.perf_counter(), time.process_time()
        res = fly(fb, task)
        runs[label] = (res, time.perf_counter() - t0, time.process_time() - c0)
    names = task.model.state_names
    for label, (res, wall, cpu) in runs.items():
        replay = np.abs(replay_commands(res).matrix(names) - res.trajectory.matrix(names)).max()
        print(
            f"{long:g} s output-feedback loop, {label}: {wall:.1f} s wall, {cpu:.1f} s CPU; "
            f"partial {res.partial}; replay error {replay:.1e}"
        )
    (a, wall_a, cpu_a), (b, wall_b, cpu_b) = runs.values()
    dx = np.abs(a.trajectory.matrix(names) - b.trajectory.matrix(names)).max()
    de = np.abs(a.estimation.mean - b.estimation.mean).max()
    print(f"largest difference of the routes: states {dx:.1e}, estimates {de:.1e}")
    print(f"speed-up {wall_b / wall_a:.1f}x wall, {cpu_b / cpu_a:.1f}x CPU; target <= 20 s")
    print(
        "load average {:.1f} / {:.1f} / {:.1f}, {} cores".format(*os.getloadavg(), os.cpu_count())
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--gust-start", type=float, default=100.0)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--ukf-seeds", type=int, default=20)
    ap.add_argument("--mhe-seeds", type=int, default=20)
    ap.add_argument("--fuel-duration", type=float, default=1000.0)
    ap.add_argument("--fuel-seeds", type=int, default=5)
    ap.add_argument("--long", type=float, default=5000.0, help="the timed loop (s); 0: none")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--budget", type=float, default=3000.0, help="wall seconds for the runs")
    ap.add_argument("--out", default="output_feedback.jsonl")
    ap.add_argument(
        "--keep",
        default=None,
        help="a --out file of an earlier run: its records are kept, "
        "their runs not flown again (those of --rerun labels excepted)",
    )
    ap.add_argument("--rerun", default="", help="labels to fly again, comma-separated")
    ap.add_argument("--timing", action="store_true", help="only the long loop, both routes")
    args = ap.parse_args()
    if args.timing:
        timing(args.long)
        return
    start = time.perf_counter()
    jobs = plan(args)
    kept = []
    if args.keep:
        rerun = {label.strip() for label in args.rerun.split(",") if label.strip()}
        with open(args.keep) as fh:
            kept = [json.loads(line) for line in fh if line.strip()]
        kept = [r for r in kept if "error" not in r and r["label"] not in rerun]
        have = {(r["label"], r["condition"], r["seed"], r["duration"]) for r in kept}
        jobs = [j for j in jobs if (j[0], j[1].key, j[2], j[3].duration) not in have]
    done, skipped = 0, 0
    with open(args.out, "w") as fh, ProcessPoolExecutor(args.workers) as pool:
        for rec in kept:
            fh.write(json.dumps(rec) + "\n")
        pending, queue = set(), list(jobs)
        while queue or pending:
            while queue and len(pending) < args.workers:
                if time.perf_counter() - start > args.budget:
                    skipped += len(queue)
                    queue.clear()
                    break
                pending.add(pool.submit(one, *queue.pop(0)))
            if not pending:
                break
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                try:
                    rec = f.result()
                except Exception as exc:  # a failed run is recorded, not hidden
                    rec = {"error": f"{type(exc).__name__}: {exc}"}
                fh.write(json.dumps(rec) + "\n")
                fh.flush()
                done += 1
    print(f"{done} runs in {time.perf_counter() - start:.0f} s, {skipped} skipped (budget)")
    table(args.out)


def table(path: str) -> None:
    """The Markdown table of the records in ``path``: medians over the seeds."""
    with open(path) as fh:
        recs = [json.loads(line) for line in fh if line.strip()]
    errors = [r for r in recs if "error" in r]
    recs = [r for r in recs if "error" not in r]
    groups: dict = {}
    for r in recs:
        groups.setdefault((r["duration"], r["condition"], r["label"]), []).append(r)
    cols = (
        ("max_pitch_error_deg", "max pitch error [deg]", "{:.3f}"),
        ("max_altitude_error_m", "max altitude error [m]", "{:.2f}"),
        ("max_pitch_error_after_settle_deg", "after 100 s [deg]", "{:.3f}"),
        ("max_altitude_error_after_settle_m", "after 100 s [m]", "{:.2f}"),
        ("final_fuel_error_pct_tank", "final fuel error [% tank]", "{:.3g}"),
        ("fuel_within_3_sigma", "fuel inside 3σ", "{:.0%}"),
        ("mean_nees_per_state", "mean NEES / n", "{:.2f}"),
        ("within_band", "within band", "{:.0%}"),
        ("wall_time_s", "run wall [s]", "{:.1f}"),
    )
    print("| duration | condition | feedback | seeds | " + " | ".join(c[1] for c in cols) + " |")
    print("|---" * (4 + len(cols)) + "|")
    for (dur, cond, label), rs in sorted(groups.items(), key=lambda g: (g[0][0], g[0][1])):
        cells = []
        for key, _, fmt in cols:
            vals = [float(r[key]) for r in rs if key in r]
            vals = [v for v in vals if not math.isnan(v)]
            if not vals:
                cells.append("–")
            elif key in ("fuel_within_3_sigma", "within_band"):
                cells.append(fmt.format(np.mean(vals)))
            else:
                cells.append(fmt.format(np.median(vals)) + f" ({fmt.format(max(vals))})")
        stopped = sum(bool(r.get("partial")) for r in rs)
        extra = f", {stopped} partial" if stopped else ""
        print(f"| {dur:g} s | {cond} | {label} | {len(rs)}{extra} | " + " | ".join(cells) + " |")
    for e in errors:
        print(f"- failed: {e['error']}")


if __name__ == "__main__":
    main()
