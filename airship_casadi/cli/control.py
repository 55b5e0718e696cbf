"""``airship-casadi control CONTROLLER|compare``: fly a tracking task (the paper's cruise, level
flight: ``--task``) in closed loop through the fuel burn and write trajectories, controller logs,
metrics, tables and figures to ``--out DIR`` (written as a whole, with a manifest). The
controllers are those of :data:`airship_casadi.control.registry.CONTROLLERS` (the built-ins and
the plug-ins'), one subcommand each. Angles on the command line in degrees."""

from __future__ import annotations

import argparse
import sys

from . import SUBCOMMANDS
from .options import (
    add_codegen_argument,
    add_plots_argument,
    add_wind_field_argument,
    codegen_switch,
    integer_at_least,
    names,
    number,
    numbers,
    once,
    one_line_errors,
    output_folder,
    positive,
    refuse,
    within_run,
    workers_option,
)

__all__ = ["register", "run", "controller_commands"]


def controller_commands() -> tuple[str, ...]:
    """The single-controller subcommands: every registered controller but the drift
    (``uncontrolled`` is flown beside each of them)."""
    from ..control.registry import CONTROLLERS

    return tuple(n for n in CONTROLLERS.names() if n != "uncontrolled")


_EPILOG = """\
Examples:
  airship-casadi control scheduled-lqr --out runs/sched           (calm air, 5000 s)
  airship-casadi control fixed-lqr --gust --out runs/fixed_gust    (the paper's gust)
  airship-casadi control nmpc --turbulence 10 --seeds 20 --out runs/nmpc_w20_10
  airship-casadi control scheduled-lqr --wind-field "boundary_layer(speed=3)" --out runs/bl
  airship-casadi control nmpc --task level-flight --out runs/level
  airship-casadi control scheduled-lqr --task level-cruise --task-option altitude=1000 --out runs/lc
  airship-casadi control nmpc --task station-keeping --gust --out runs/station
  airship-casadi control compare --seeds 20 --out runs/compare
  airship-casadi control scheduled-lqr --estimator ekf --gauge-failed --duration 1000 --out runs/of
"""


def _common(p) -> None:
    from ..cases.tasks import TASKS
    from ..control.defaults import DEFAULT_HORIZON, DEFAULT_TS

    p.add_argument(
        "--out", required=True, type=output_folder, help="output folder (replaced as a whole)"
    )
    p.add_argument(
        "--ts",
        type=positive,
        default=DEFAULT_TS,
        help=f"sample time of the controller (s), default {DEFAULT_TS:g}: a whole number of "
        "seconds that divides --duration",
    )
    p.add_argument(
        "--duration",
        type=positive,
        default=None,
        help="length of the flight (s), default the cruise's (about half the tank)",
    )
    p.add_argument(
        "--task",
        choices=TASKS.names(),
        default="cruise",
        help="the tracking task: "
        + "; ".join(f"{n} — {TASKS.help(n)}" for n in TASKS.names())
        + " (default cruise)",
    )
    p.add_argument(
        "--task-option",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="an option of the task's builder, SI units (repeatable), e.g. altitude=1000; the "
        "missions' options and ranges are in docs/control.md, Missions",
    )
    p.add_argument(
        "--settling-time",
        type=number,
        default=None,
        help="settling time (s) splitting the transient metrics (the peak before it) from the "
        "steady-state ones (the worst after it), default 1000",
    )
    p.add_argument(
        "--dryden-scales",
        choices=("start", "altitude"),
        default=None,
        help="the turbulence's intensities and scale lengths: of the start altitude, held "
        "(default), or of the current altitude",
    )
    p.add_argument(
        "--gamma",
        action="store_true",
        help="free the thrust tilt gamma as well as T_main and delta_e (the cruise)",
    )
    p.add_argument(
        "--horizon",
        type=positive,
        default=DEFAULT_HORIZON,
        help=f"prediction horizon of the predictive controllers (nmpc, rti; s), default "
        f"{DEFAULT_HORIZON:g}: a whole number >= 2 of --ts; only where one flies",
    )
    p.add_argument(
        "--workers",
        type=workers_option(),
        default=None,
        help="processes for several runs (default: every core; at most four per core)",
    )
    add_plots_argument(p, "the trajectories, logs and metrics")
    add_codegen_argument(p)


def register(sub) -> None:
    p = one_line_errors(
        sub.add_parser(
            "control",
            help=SUBCOMMANDS["control"],
            description="Fly a tracking task — the paper's cruise (pitch, airspeed, altitude of "
            "the no-burn path) unless --task says otherwise — for --duration seconds while fuel "
            "burns, with a sampled controller, actuator bounds and rate limits, in calm air, a "
            "gust, Dryden turbulence or a wind field.",
            epilog=_EPILOG,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
    )
    from ..control.registry import CONTROLLERS

    which = p.add_subparsers(dest="controller", metavar="CONTROLLER")
    which.required = True
    for name in controller_commands():
        q = one_line_errors(
            which.add_parser(
                name,
                help=CONTROLLERS.help(name),
                description=f"Fly the task with {name}: {CONTROLLERS.help(name)}. Calm air "
                "unless --gust, --turbulence or --wind-field.",
            )
        )
        _common(q)
        q.add_argument(
            "--turbulence",
            type=positive,
            default=None,
            metavar="W20",
            help="Dryden turbulence for this wind speed at 20 ft (m/s)",
        )
        q.add_argument(
            "--seeds",
            type=integer_at_least("--seeds", 1),
            default=1,
            help="turbulence realisations (seeds 0..N-1), default 1; only with --turbulence",
        )
        q.add_argument(
            "--gust",
            nargs="?",
            const="paper",
            default=None,
            metavar="A,START,LENGTH",
            help="a 1-cosine gust along north: alone the paper's (-10 m/s, 20 s at 500 s), or "
            "amplitude (m/s), start (s), length (s) as --gust=-10,500,20",
        )
        add_wind_field_argument(q, "the plant meets it at the airship's position")
        _feedback_options(q)
        q.set_defaults(run=run)
    c = one_line_errors(
        which.add_parser(
            "compare",
            help="every controller on calm, gust and turbulence",
            description="Fly every controller (the uncontrolled drift, fixed-gain LQR, "
            "fixed gain with the scheduled feedforward, gain-scheduled LQR, NMPC) on the same "
            "conditions — calm air, the paper's gust and "
            "Dryden turbulence with --seeds realisations per wind speed — and compare the "
            "median and worst seed of each metric (comparison.md/.csv/.json, runs.csv).",
        )
    )
    _common(c)
    c.add_argument(
        "--seeds",
        type=integer_at_least("--seeds", 1),
        default=20,
        help="turbulence realisations per W20 (seeds 0..N-1), default 20",
    )
    c.add_argument(
        "--turbulence",
        default="5,10",
        metavar="W20,...",
        help="Dryden wind speeds at 20 ft (m/s), comma-separated, default 5,10; '' for none",
    )
    c.add_argument(
        "--gust",
        type=numbers(3),
        default=None,
        metavar="A,START,LENGTH",
        help="the gust condition's 1-cosine gust along north: amplitude (m/s), start (s), "
        "length (s) as --gust=-10,500,20; default the paper's (-10 m/s, 20 s at 500 s)",
    )
    c.add_argument(
        "--controllers",
        type=names,
        default=None,
        help="controllers, comma-separated, among the registered ones "
        f"({', '.join(CONTROLLERS.names())}); default uncontrolled, fixed-lqr, "
        "lqr-scheduled-ff, scheduled-lqr, nmpc",
    )
    c.set_defaults(run=run)


def _feedback_options(p) -> None:
    """The output-feedback options of a single controller's subcommand."""
    from ..control.defaults import DEFAULT_FUEL_STD, ESTIMATOR_NAMES

    g = p.add_argument_group(
        "output feedback",
        "fly on the estimate of the sensors (read along the flight at their rates, the "
        "estimator stepped at the IMU's) instead of the true state",
    )
    g.add_argument(
        "--estimator",
        choices=ESTIMATOR_NAMES,
        default=None,
        help="the estimator the controller is given the state by; without it, the true state",
    )
    g.add_argument(
        "--sensors",
        default=None,
        metavar="FILE.toml",
        help="sensor file ([sensors.<kind>] sections, docs/estimation.md; default every sensor "
        "with its defaults); only with --estimator",
    )
    g.add_argument(
        "--gauge-failed",
        action="store_true",
        help="the fuel gauge has failed: the fuel is estimated from the motion alone; only "
        "with --estimator",
    )
    g.add_argument(
        "--fuel-std",
        type=positive,
        default=DEFAULT_FUEL_STD,
        metavar="KG",
        help=f"doubt of the fuel at the start (kg, 1 sigma), default {DEFAULT_FUEL_STD:g}; "
        "only with --estimator",
    )


def _feedback(args, settings):
    """The output feedback of ``args`` (``None`` without --estimator), its sensors checked."""
    from ..control.output_feedback import FeedbackSettings

    if getattr(args, "estimator", None) is None:
        if args.controller != "compare":
            refuse(args, ("sensors", "gauge_failed", "fuel_std"), "only with --estimator")
        return None
    fb = FeedbackSettings(
        args.estimator, args.sensors, args.gauge_failed, args.fuel_std, settings.codegen
    )
    task = settings.task()
    suite = fb.suite(task.model.params.n_tanks)  # a bad file fails here, in one line
    suite.check_step(_condition(args).integrator.rk4_max_step)
    return fb


def _gust(text: str | None):
    """The ``(amplitude, start, length)`` of ``--gust`` (``None`` or ``paper``: the paper's)."""
    from ..cases.cruise import PAPER_GUST
    from ..errors import InputError

    if text is None or text == "paper":
        return PAPER_GUST
    try:
        return tuple(numbers(3)(text))
    except argparse.ArgumentTypeError as exc:
        raise InputError(f"--gust: {exc}") from None


def _within_flight(cond, paper: bool, duration: float):
    """Refuse the gust condition ``cond`` (``paper``: the paper's gust, by default) if its gust
    starts outside the flight; returns ``cond``."""
    what = "the start of the paper's gust" if paper else "the gust's start"
    within_run("--gust", what, cond.gust[1], duration, "--duration", end_open=True)
    return cond


def _condition(args):
    from ..control.conditions import Condition
    from ..errors import InputError

    given = [
        o
        for o, v in (
            ("--turbulence", args.turbulence),
            ("--gust", args.gust),
            ("--wind-field", args.wind_field),
        )
        if v is not None
    ]
    if len(given) > 1:
        raise InputError(f"{' and '.join(given)}: choose one condition")
    if args.turbulence is not None:
        return Condition("turbulence", w20=args.turbulence, scales=args.dryden_scales or "start")
    refuse(args, ("dryden_scales",), "the turbulence's scales, only with --turbulence")
    if getattr(args, "estimator", None) is None:
        refuse(
            args,
            ("seeds",),
            "turbulence realisations (sensor noise with --estimator), only with --turbulence "
            "or --estimator",
        )
    if args.wind_field is not None:
        return Condition("field", field=args.wind_field)
    if args.gust is None:
        return Condition("calm")
    cond = Condition("gust", gust=_gust(args.gust))
    return _within_flight(cond, args.gust == "paper", args.duration)


def _in_task_wind(settings, conditions) -> tuple:
    """``conditions`` with the task's own wind added (a mission's boundary layer)."""
    from ..cases.missions import in_mission_wind

    task = settings.task()
    return tuple(in_mission_wind(task, c) for c in conditions)


def _compare_plan(args):
    """The controllers and conditions of ``control compare``, checked."""
    from ..cases.controller_comparison import COMPARED, comparison_conditions
    from ..control.registry import CONTROLLERS
    from ..errors import InputError

    try:
        w20s = [positive(w) for w in args.turbulence.split(",")] if args.turbulence else []
    except argparse.ArgumentTypeError as exc:
        raise InputError(f"--turbulence: {exc}") from None
    once("--turbulence", [f"{w:g}" for w in w20s])
    if not w20s:
        refuse(args, ("seeds",), "turbulence realisations, and --turbulence gives none")
        refuse(args, ("dryden_scales",), "the turbulence's scales, and --turbulence gives none")
    names = list(CONTROLLERS.names())
    keys = COMPARED if args.controllers is None else args.controllers
    if not keys:
        raise InputError(f"--controllers: empty; name some among {names}")
    unknown = [k for k in keys if k not in CONTROLLERS]
    if unknown:
        raise InputError(f"--controllers: unknown {unknown}; choose among {names}")
    once("--controllers", keys)
    conditions = comparison_conditions(w20s, args.gust, args.dryden_scales or "start")
    _within_flight(conditions[1], args.gust is None, args.duration)
    return keys, conditions


def _check(args, settings, keys) -> None:
    """Refuse what does not apply to the controllers ``keys`` and what would not fit, before any
    run."""
    from ..control.nmpc import horizon_intervals, nmpc_problem
    from ..errors import InputError

    predictive = {"nmpc", "rti"} & set(keys)
    if not predictive:
        refuse(args, ("horizon",), "the prediction horizon; no nmpc or rti is flown")
    task = settings.task()
    try:
        task.samples(settings.ts, settings.output_step)
    except InputError as exc:
        raise InputError(
            f"--duration {settings.duration:g} s, --ts {settings.ts:g} s: {exc}"
        ) from None
    if predictive:
        try:
            horizon_intervals(settings.ts, settings.horizon)
            nmpc_problem(task, settings.ts, settings.horizon)  # an NLP too large fails here
        except InputError as exc:
            raise InputError(
                f"--horizon {settings.horizon:g} s at --ts {settings.ts:g} s: {exc}"
            ) from None


#: Estimated bytes of one run's record beside its step times (its metrics: a few dozen numbers).
_RUN_RECORD_BYTES = 4096


def _settings(args):
    from ..cases.controller_comparison import ComparisonSettings
    from ..cases.cruise import CRUISE_DURATION
    from ..cases.tasks import parse_task_options

    if args.duration is None:
        args.duration = CRUISE_DURATION
    controls = ("T_main", "delta_e", "gamma") if args.gamma else ("T_main", "delta_e")
    return ComparisonSettings(
        ts=args.ts,
        duration=args.duration,
        controls=controls,
        horizon=args.horizon,
        codegen=codegen_switch(args),
        task_name=args.task,
        task_options=parse_task_options(args.task, args.task_option),
        **({} if args.settling_time is None else {"settling_time": args.settling_time}),
    )


def run(args: argparse.Namespace) -> int:
    from ..outputs import OutputFolder
    from ..trajectory import trajectory_fits
    from ..validation import within_memory

    settings = _settings(args)
    if args.controller == "compare":
        keys, conditions = _compare_plan(args)
        flights = len(keys) * len(conditions)
    else:
        keys, conditions = (args.controller,), (_condition(args),)
        flights = 2  # the controlled flight and the drift without control
    conditions = _in_task_wind(settings, conditions)
    feedback = _feedback(args, settings)
    trajectory_fits(
        f"--duration {args.duration:g} s, {flights} flights kept",
        flights * (args.duration / settings.output_step + 1),
        "shorten --duration",
    )
    _check(args, settings, keys)  # bad settings fail here, before any output
    runs = sum(args.seeds if c.stochastic or feedback else 1 for c in conditions) * len(keys)
    within_memory(
        f"--seeds {args.seeds}, {runs} runs",
        runs,
        "runs recorded",
        _RUN_RECORD_BYTES + 8 * args.duration / args.ts,  # metrics, and every step's time
        "lower --seeds",
    )
    with OutputFolder(args.out) as out:
        if args.controller == "compare":
            status = _compare(args, settings, out, keys, conditions)
        elif feedback is not None:
            status = _single_feedback(args, settings, out, conditions[0], feedback)
        else:
            status = _single(args, settings, out, conditions[0])
    print(f"  wrote {args.out}/")
    return status


def _single(args, settings, out, cond) -> int:
    import json

    from ..cases.controller_comparison import compare, fly, make_controller
    from ..outputs import write_text

    key = args.controller
    seeds = args.seeds if cond.stochastic else 1
    comp = compare(settings, [cond], [key], seeds=seeds, workers=args.workers, progress=seeds > 1)
    if comp.errors:
        from ..errors import SolverError

        raise SolverError(f"control {key}: {comp.errors[0]}", status="run failed")
    first = comp.runs(key, cond)[0]
    drift = fly("uncontrolled", cond, 0, settings)
    task = settings.task()
    traj = first.trajectory
    partial = traj.partial
    stem = "trajectory_PARTIAL" if partial else "trajectory"
    traj.to_csv(out / f"{stem}.csv")
    traj.to_npz(out / f"{stem}.npz")
    first.log.save(out / "log.csv")
    first.log.save(out / "log.npz")
    drift.trajectory.to_npz(out / "uncontrolled.npz")
    summary = {
        "task": task.describe(),
        "condition": cond.describe(),
        "controller": first.metrics["controller"],
        "partial": partial,
        "runs": comp.records,
        "summary": comp.summary(),
        "runner": {"workers": comp.workers, "wall_time_s": comp.wall_time},
    }
    write_text(out / "metrics.json", json.dumps(summary, indent=1))
    if seeds > 1:
        comp.save(out.path)
    ctrl = make_controller(key, settings)
    schedule = getattr(ctrl, "schedule", None)
    if schedule is not None:
        for suffix in (".npz", ".mat", ".json"):
            schedule.save(out / f"schedule{suffix}")
    if args.plots:
        _single_figures(out, comp, first, drift, task, cond, key, schedule, seeds)
    _report(comp, partial, task)
    return 1 if partial else 0


def _single_feedback(args, settings, out, cond, feedback) -> int:
    """A single controller on output feedback: ``--seeds`` runs (turbulence, sensor noise and
    start drawn with each seed), the first one's flight, log and estimates written."""
    import json
    import os

    import numpy as np

    from ..control.output_feedback import fly_output_feedback
    from ..outputs import write_text
    from ..parallel import run_scenarios

    key, task = args.controller, settings.task()
    scenarios = [
        {
            "controller": key,
            "condition": cond,
            "seed": s,
            "settings": settings,
            "feedback": feedback,
            "keep": s == 0,
        }
        for s in range(args.seeds)
    ]
    results = run_scenarios(
        fly_output_feedback,
        scenarios=scenarios,
        workers=min(args.workers or os.cpu_count() or 1, args.seeds),
        progress=args.seeds > 1,
        label=f"control {key} on {feedback.label}",
    )
    outcomes = [r.value for r in results]
    first = outcomes[0]
    traj, est, log = first.trajectory, first.estimation, first.log
    partial = any(o.metrics["partial"] for o in outcomes)
    stem = "trajectory_PARTIAL" if traj.partial else "trajectory"
    traj.to_csv(out / f"{stem}.csv")
    traj.to_npz(out / f"{stem}.npz")
    log.save(out / "log.csv")
    log.save(out / "log.npz")
    est.to_trajectory().to_npz(out / ("estimates_PARTIAL.npz" if est.partial else "estimates.npz"))
    records = [o.metrics for o in outcomes]
    summary = {
        name: float(np.median([r[name] for r in records]))
        for name, v in records[0].items()
        if isinstance(v, (int, float)) and not isinstance(v, bool)
    }
    data = {
        "task": task.describe(),
        "condition": cond.describe(),
        "controller": first.metrics["controller"],
        "feedback": feedback.label,
        "sensors": args.sensors or "defaults",
        "partial": partial,
        "message": traj.message,
        "runs": records,
        "median": summary,
    }
    write_text(out / "metrics.json", json.dumps(data, indent=1))
    if args.plots:
        _feedback_figures(out, first, task, cond, feedback)
    m = first.metrics
    print(
        f"control {m['controller']} on {feedback.label} ({cond.label}, {len(records)} run(s), "
        f"first seed): {_channel_errors(task, m)}; fuel estimate error at the end "
        f"{m['final_fuel_error_kg']:+.5f} kg ({m['final_fuel_error_pct_tank']:.3f} % of the "
        f"tank, {'inside' if m['fuel_within_3_sigma'] else 'OUTSIDE'} 3 sigma)"
    )
    if partial:
        print(f"warning: partial run: {traj.message}", file=sys.stderr)
    return 1 if partial else 0


def _feedback_figures(out, first, task, cond, feedback) -> None:
    """The figures of an output-feedback run: the flight, its estimates, their NEES."""
    from ..plotting.control import closed_loop_comparison
    from ..plotting.estimation import estimate_figure, nees_figure

    traj, est = first.trajectory, first.estimation
    label = f"{first.metrics['controller']} on {feedback.label}"
    flag = " (PARTIAL)" if traj.partial else ""
    closed_loop_comparison(
        {label: traj},
        {label: task.errors(traj)},
        task.controls,
        out / "closed_loop.png",
        f"{label}: {cond.label}{flag}",
        task.channels["pitch"].band if "pitch" in task.channels else None,
        task.channels["altitude"].band if "altitude" in task.channels else None,
    )
    estimate_figure(est, traj, out / "estimates.png", f"{label}: estimate ± 3σ and truth{flag}")
    nees_figure(est.t, est.nees, len(est.names), out / "nees.png", f"{label}: NEES{flag}")


def _single_figures(out, comp, first, drift, task, cond, key, schedule, seeds) -> None:
    """The figures of a single controller's run (``control … --out DIR`` without --no-plots)."""
    from ..plotting.control import (
        closed_loop_comparison,
        gain_schedule_figure,
        monte_carlo_distributions,
        solve_time_histogram,
    )

    traj = first.trajectory
    if seeds > 1:
        monte_carlo_distributions(
            comp.records,
            ["max_pitch_error_deg", "max_altitude_error_m", "rms_airspeed_error_m_s"],
            out / "monte_carlo.png",
            f"{first.metrics['controller']}: {cond.label}, {seeds} seeds",
        )
    label = first.metrics["controller"]
    closed_loop_comparison(
        {label: traj, "uncontrolled": drift.trajectory},
        {label: task.errors(traj), "uncontrolled": task.errors(drift.trajectory)},
        task.controls,
        out / "closed_loop.png",
        f"{label}: {cond.label}" + (" (PARTIAL)" if traj.partial else ""),
        task.channels["pitch"].band,
        task.channels["altitude"].band,
    )
    if schedule is not None:
        gain_schedule_figure(schedule, out / "schedule.png", f"{label}: gains over fuel fraction")
    if key in ("nmpc", "rti"):
        solve_time_histogram(
            {label: first.log.solve_time}, out / "solve_times.png", f"{label}: step times", 10.0
        )


def _channel_errors(task, metrics: dict) -> str:
    """``max |<channel> error| <value> <unit>`` for each of ``task``'s channels that has the
    metric (a channel without a reference has none), in the task's order."""
    from ..control.metrics import metric_label

    parts = []
    for name, c in task.channels.items():
        label = metric_label(c.channel)[0]
        key = f"max_{name}_error_{label}"
        if key in metrics:
            parts.append(f"max |{name} error| {metrics[key]:.3f} {label.replace('_', '/')}")
    return ", ".join(parts)


def _report(comp, partial: bool, task) -> None:
    """One line per summary row: the task's channels' largest errors (medians over the runs),
    the fuel, the step times, the fallbacks and the band."""
    import numpy as np

    for r in comp.summary():
        runs = [
            m
            for m in comp.records
            if m["condition"] == r["condition"] and m["controller"] == r["controller"]
        ]
        medians = {
            k: float(np.median([m[k] for m in runs])) for k in runs[0] if k.startswith("max_")
        }
        print(
            f"control {r['controller']} ({r['condition']}, {r['runs']} run(s), medians): "
            f"{_channel_errors(task, medians)}, fuel {r['fuel_used_kg']:.4f} kg, "
            f"step median {r['solve_time_median_ms']:.3g} ms, p99 {r['solve_time_p99_ms']:.3g} ms, "
            f"fallbacks {r['fallbacks']:g}; within the band: {100 * r['within_band']:.0f} %"
        )
    if partial:
        print("warning: the run is partial (the plant's integration failed)", file=sys.stderr)


def _compare(args, settings, out, keys, conditions) -> int:
    from ..cases.controller_comparison import compare

    comp = compare(settings, conditions, keys, seeds=args.seeds, workers=args.workers)
    comp.save(out.path)
    if args.plots:
        _compare_figures(out, comp, settings.task(), keys, conditions, args.seeds)
    print(comp.markdown())
    partial = any(r["partial"] for r in comp.records)
    if comp.errors:
        print(f"warning: {len(comp.errors)} run(s) failed (see comparison.md)", file=sys.stderr)
    return 1 if (partial or comp.errors) else 0


def _compare_figures(out, comp, task, keys, conditions, seeds: int) -> None:
    """The figures of ``control compare`` (without --no-plots)."""
    from ..plotting.control import closed_loop_comparison, monte_carlo_distributions

    for cond in conditions[:2]:
        runs = {o.metrics["controller"]: o.trajectory for k in keys for o in comp.runs(k, cond)}
        closed_loop_comparison(
            runs,
            {label: task.errors(tr) for label, tr in runs.items()},
            task.controls,
            out / ("comparison.png" if cond.kind == "calm" else f"{cond.key}.png"),
            f"{task.name} through the fuel burn: {cond.label}",
            task.channels["pitch"].band,
            task.channels["altitude"].band,
        )
    mc = [
        r
        for r in comp.records
        if r["condition"].startswith("turbulence") and r["controller_key"] != "uncontrolled"
    ]
    if mc:
        monte_carlo_distributions(
            mc,
            ["max_pitch_error_deg", "max_altitude_error_m", "rms_pitch_error_deg"],
            out / "monte_carlo.png",
            f"Dryden turbulence, {seeds} seeds per condition",
        )
