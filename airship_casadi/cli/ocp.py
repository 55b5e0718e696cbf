"""``airship-casadi ocp cruise|climb|gust|mass-trim|level-cruise|climb-to-ceiling``: solve a named
optimal-control problem, replay the plan in the simulator next to the flight with the controls
held, measure both as the problem is judged, and write plan, replays, plot and summary to
``--out DIR``. ``mass-trim`` solves the elevator cruise as well, on the same airship, and
compares the two (:mod:`airship_casadi.cases.plan_comparison`); ``level-cruise`` and
``climb-to-ceiling`` are the missions in the standard atmosphere
(:mod:`airship_casadi.cases.mission_problems`; their options by ``--task-option NAME=VALUE``, as
``control --task``). Angles on the command line in degrees.

Every problem has its own options (``ocp PROBLEM --help``); an option of another problem is
refused with a one-line error. The options common to all (intervals, controls and bounds,
transcription, ``--out``, ``--codegen``) may stand before or after the problem's name.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import TYPE_CHECKING

from ..ocp.transcription import TRANSCRIPTIONS
from . import SUBCOMMANDS
from .options import (
    WIND_FIELD_HELP,
    add_codegen_argument,
    add_plots_argument,
    codegen_switch,
    integer_at_least,
    names,
    one_line_errors,
    output_folder,
    params_from_args,
    positive,
    wind_field,
    within_run,
)

if TYPE_CHECKING:
    from ..model import AirshipModel
    from ..ocp.problem import OptimalControlProblem
    from ..plotting.render import Renderer

__all__ = ["register", "run"]

DEG = math.pi / 180.0
#: The free controls the command line offers (the longitudinal ones).
CONTROLS = ("T_main", "delta_e", "gamma")
#: What each named problem asks, for its ``--help``.
DESCRIPTIONS = {
    "cruise": "Cruise: keep the start's pitch, air-path angle and airspeed for the horizon while "
    "fuel burns and the CM drifts (tracking, with a pitch band and an altitude band around the "
    "straight reference path). Measured by the largest pitch and altitude deviations.",
    "climb": "Climb: reach --altitude-gain above the start and --distance north of it at a free "
    "final time of at most --horizon, with minimum fuel or time; pitch within +-30 deg, the "
    "elevator and tilt rate-limited. Measured by the final errors against the targets, the "
    "final time and the fuel used.",
    "gust": "Gust: reject the paper's previewed 1-cosine gust (-10 m/s along north over 20 s, "
    "from --gust-start) with minimum deviation from the steady flight. Measured by the largest "
    "pitch, altitude and airspeed deviations.",
    "level-cruise": "Level-cruise: the mission at altitude in the standard atmosphere (default "
    "1000 m, 20 m/s) through the fuel burn: track the altitude and the airspeed, the start's "
    "pitch softly, the altitude within --altitude-band as a path constraint; T_main and delta_e "
    "free within the missions' bounds. Measured by the largest altitude, airspeed and pitch "
    "errors of the replay and the fuel used.",
    "climb-to-ceiling": "Climb-to-ceiling: the climb mission in the standard atmosphere (default "
    "2 m/s from 20 m to a ceiling of 1000 m, then the ceiling): track its altitude ramp and the "
    "airspeed, the altitude between the start and the ceiling + --altitude-band. Measured as "
    "level-cruise, with the highest altitude.",
    "mass-trim": "Mass-trim: the cruise with the elevator held at 0 and the pitch held by moving "
    "mass only (fuel pumped between tanks, air blown into and let out of ballonets; --params, "
    "default the AS500 with ballonets). Solved with the elevator cruise on the same airship and "
    "compared: fuel, effort and tracking of the replayed flights.",
}
#: The missions' problems -> the mission (task) each plans.
MISSION_TASKS = {"level-cruise": "level-cruise", "climb-to-ceiling": "climb"}
_MISSIONS = tuple(MISSION_TASKS)
#: Options of some problems only: flag -> (problem or problems, argparse keywords).
_OWN = {
    "--horizon": None,  # every problem has one, with its own meaning (below)
    "--pitch-tolerance": (
        ("cruise", "mass-trim"),
        dict(
            type=positive,
            default=0.45,
            help="pitch band of the plan (deg), default 0.45 (a margin inside the +-0.5 deg "
            "acceptance)",
        ),
    ),
    "--altitude-tolerance": (
        ("cruise", "mass-trim"),
        dict(
            type=positive,
            default=5.0,
            help="altitude band around the reference path (m), default 5",
        ),
    ),
    "--altitude-gain": (
        "climb",
        dict(type=positive, default=150.0, help="altitude gain (m), default 150"),
    ),
    "--distance": (
        "climb",
        dict(type=positive, default=2000.0, help="distance north (m), default 2000"),
    ),
    "--objective": (
        "climb",
        dict(choices=("fuel", "time"), default="fuel", help="minimise fuel (default) or time"),
    ),
    "--wind-field": (
        ("cruise", "gust"),
        dict(
            type=wind_field,
            default=None,
            metavar="SPEC",
            help=WIND_FIELD_HELP + "; previewed by the plan (gust: added to the gust), evaluated "
            "at the airship's position; the start is the calm trim (the steady flight relative to "
            "the air it meets at the start)",
        ),
    ),
    "--gust-start": (
        "gust",
        dict(type=positive, default=50.0, help="start of the gust (s), default 50"),
    ),
    "--task-option": (
        _MISSIONS,
        dict(
            action="append",
            default=None,
            metavar="NAME=VALUE",
            help="an option of the mission (SI units; repeatable), as control --task-option: "
            "docs/control.md, 'Missions'",
        ),
    ),
    "--altitude-band": (
        _MISSIONS,
        dict(
            type=positive,
            default=5.0,
            help="altitude band of the plan (m) around the tracked altitude (climb: above the "
            "ceiling), default 5",
        ),
    ),
    "--flow-limit": (
        "mass-trim",
        dict(type=positive, default=None, help="largest mass flow (kg/s), default 1e-3"),
    ),
    "--params": (
        "mass-trim",
        dict(
            default=None,
            help="airship parameter TOML file, or the name of an example parameter set "
            "(as500_two_tanks, as500_ballonets); default as500_ballonets",
        ),
    ),
    "--aero-reading": (
        "mass-trim",
        dict(
            choices=("figures", "printed"),
            default=None,
            help="sign reading of Eq. (42) for the built-in AS500 (refused with --params)",
        ),
    ),
}
_HORIZON = {
    "cruise": dict(default=5000.0, help="horizon (s), default 5000"),
    "climb": dict(default=1000.0, help="largest final time (s), default 1000"),
    "gust": dict(default=120.0, help="horizon (s), default 120"),
    "mass-trim": dict(default=5000.0, help="horizon (s), default 5000"),
    "level-cruise": dict(default=5000.0, help="horizon (s), default 5000"),
    "climb-to-ceiling": dict(default=5000.0, help="horizon (s), default 5000"),
}
#: The options of some transcriptions that have a flag of their own (collocation's): the others
#: are given as ``--transcription-option KEY=VALUE``.
_TRANSCRIPTION_FLAGS = ("degree", "scheme", "subintervals", "refine")


def _key_value(text: str) -> tuple[str, str]:
    """``KEY=VALUE`` as ``(key, value text)``; the value is read as TOML when the option is
    used."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip().isidentifier() or not value.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    return key.strip(), value.strip()


class _Refused(argparse.Action):
    """An option of another problem: refused with a one-line error naming its problem."""

    def __init__(self, option_strings, dest, owner: str = "", problem: str = "", **kwargs):
        self.owner, self.problem = owner, problem
        super().__init__(option_strings, dest, nargs="?", help=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        parser.error(
            f"{option_string} is an option of 'ocp {self.owner}', not of 'ocp {self.problem}'"
        )


def _common(p: argparse.ArgumentParser, suppress: bool) -> None:
    """The options of every problem; ``suppress``: no defaults (given after the problem's name,
    they must not override those given before it)."""

    def add(*flags, **kw):
        if suppress:
            kw["default"] = argparse.SUPPRESS
        p.add_argument(*flags, **kw)

    add(
        "--intervals",
        type=integer_at_least("--intervals", 2),
        default=None,
        help="control intervals N (default: per problem: cruise 100, climb 40, gust 60, "
        "mass-trim 50, level-cruise 100, climb-to-ceiling 250)",
    )
    add(
        "--controls",
        default=None,
        help=f"free controls, comma-separated among {','.join(CONTROLS)} (default T_main,delta_e; "
        "mass-trim: T_main and the airship's mass flows, fixed)",
    )
    add(
        "--elevator-limit",
        type=positive,
        help="|delta_e| bound (deg); default the airship's limit (30 for the AS500)",
    )
    add(
        "--gamma-limit",
        type=positive,
        help="|gamma| bound (deg); default the problems' planning tilt limit, 30",
    )
    add(
        "--thrust-max",
        type=positive,
        help="T_main upper bound (N); default the airship's limit times the problems' planning "
        "headroom 1.25 (25 for the AS500)",
    )
    add("--effort-weight", type=positive, default=None, help="weight of the control-effort terms")
    add(
        "--transcription",
        choices=TRANSCRIPTIONS.names(),
        default=None,
        help="how the dynamics are enforced, one of: "
        + ", ".join(f"{n} ({h})" for n, h in TRANSCRIPTIONS.items()).replace("%", "%%")
        + "; shooting takes RK4 steps <= 1 s (gust 0.5 s); default: the problem's, the fastest "
        "at quality parity (collocation, see docs/ocp.md)",
    )
    add(
        "--transcription-option",
        action="append",
        type=_key_value,
        default=None,
        metavar="KEY=VALUE",
        help='a keyword option of the transcription (VALUE in TOML: 3, 0.5, "radau", '
        "{rk4_max_step = 0.5}); repeatable",
    )
    add(
        "--degree",
        type=integer_at_least("--degree", 1),
        default=None,
        help="collocation: points per sub-interval (default: the problem's)",
    )
    add(
        "--scheme",
        choices=("radau", "legendre"),
        default=None,
        help="collocation: Radau IIA or Gauss-Legendre points (default radau)",
    )
    add(
        "--subintervals",
        type=integer_at_least("--subintervals", 1),
        default=None,
        help="collocation: sub-intervals per control interval (default: the problem's)",
    )
    add(
        "--refine",
        type=integer_at_least("--refine", 0),
        default=None,
        help="collocation: most rounds of defect correction against the shooting integrator "
        "(0: none; default: the problem's)",
    )
    add(
        "--out",
        type=output_folder,
        default=None,
        help="output folder for plan, replays, plot and summary (replaced as a whole)",
    )
    add_plots_argument(p, "the plan, the replays and the summary")
    add_codegen_argument(p)
    if suppress:
        for action in p._actions:
            if action.dest == "codegen":
                action.default = argparse.SUPPRESS


def _strict(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Unknown options after a problem's name end in the problem's one-line error (the top-level
    parser would print its usage too)."""
    parse = parser.parse_known_args

    def parse_known_args(args=None, namespace=None):
        namespace, extras = parse(args, namespace)
        if extras:
            parser.error(f"unrecognized arguments: {' '.join(extras)}")
        return namespace, extras

    parser.parse_known_args = parse_known_args  # type: ignore[method-assign]
    return parser


def register(sub) -> None:
    p = one_line_errors(
        sub.add_parser(
            "ocp",
            help=SUBCOMMANDS["ocp"],
            description="Solve a named optimal-control problem (Ipopt), replay the plan in the "
            "simulator and measure it. 'ocp PROBLEM --help' lists the options of each problem; "
            "the options below are common to all.",
        )
    )
    _common(p, suppress=False)
    problems = p.add_subparsers(dest="problem", metavar="PROBLEM")
    problems.required = True
    for name, text in DESCRIPTIONS.items():
        q = _strict(
            one_line_errors(
                problems.add_parser(
                    name, help=text.split(":")[1].split(".")[0].strip(), description=text
                )
            )
        )
        q.add_argument("--horizon", type=positive, **_HORIZON[name])
        for flag, spec in _OWN.items():
            if spec is None:
                continue
            owners, kw = spec
            owners = (owners,) if isinstance(owners, str) else owners
            if name in owners:
                q.add_argument(flag, **kw)
            else:
                owner = "' or 'ocp ".join(owners)
                q.add_argument(flag, action=_Refused, owner=owner, problem=name, dest="refused")
        _common(q, suppress=True)
        q.set_defaults(run=run)


def _transcription(args, default):
    """The transcription the options select (``None``: the problem's default ``default``).

    A transcription the problem has a setting of (its default, its shooting reference) starts
    from that setting, with the options given replacing its fields; any other is built from
    the registry with the options given."""
    import dataclasses

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - exercised on Python 3.10 only
        import tomli as tomllib

    from ..cases.problems import SHOOTING
    from ..errors import InputError
    from ..ocp.transcription import make_transcription, transcription_options

    given = {k: getattr(args, k) for k in _TRANSCRIPTION_FLAGS if getattr(args, k) is not None}
    for key, text in args.transcription_option or ():
        try:
            given[key] = tomllib.loads(f"value = {text}")["value"]
        except tomllib.TOMLDecodeError:
            raise InputError(
                f'--transcription-option {key}: the value must be TOML (3, 0.5, "radau", '
                f"{{rk4_max_step = 0.5}}), got {text!r}"
            ) from None
    name = args.transcription or (default.name if given else None)
    if name is None:
        return None
    known = transcription_options(name)
    unknown = [k for k in given if k not in known]
    if unknown:
        flags = ", ".join(f"--{k}" if k in _TRANSCRIPTION_FLAGS else k for k in unknown)
        raise InputError(f"{flags}: not an option of --transcription {name} (its: {list(known)})")
    shooting = SHOOTING.get(args.problem)  # the missions have no shooting setting of their own
    setting = {t.name: t for t in (shooting, default) if t is not None}.get(name)
    if setting is None or type(setting) is not TRANSCRIPTIONS.get(name):
        return make_transcription(name, **given)
    if given.get("scheme") == "legendre" and "refine" not in given:
        given["refine"] = 0  # the correction needs Radau
    return dataclasses.replace(setting, **given)


def _si_to_cli(values: dict) -> dict:
    """``name -> (value, unit)`` as JSON entries with the unit in the name, angles in degrees."""
    out = {}
    for name, (value, unit) in values.items():
        if unit == "rad":
            out[f"{name}_deg"] = math.degrees(value)
        else:
            out[f"{name}_{unit.replace('/', '_per_')}"] = value
    return out


def run(args: argparse.Namespace) -> int:
    from ..errors import InputError

    if args.problem == "mass-trim":
        return _mass_trim(args)
    if args.problem in MISSION_TASKS:
        return _with_renderer(args, _mission)
    controls = ("T_main", "delta_e") if args.controls is None else names(args.controls)
    if not controls or not set(controls) <= set(CONTROLS) or len(set(controls)) < len(controls):
        raise InputError(
            f"--controls must be distinct names among {list(CONTROLS)}, got {args.controls!r}"
        )
    if args.problem == "gust":
        within_run(
            "--gust-start", "the gust's start", args.gust_start, args.horizon, "--horizon", True
        )
    return _with_renderer(args, _problem, controls)


def _with_renderer(args: argparse.Namespace, solve, *extra) -> int:
    """``solve(args, *extra, renderer)`` with the plot's worker forked first, once NumPy and
    CasADi are imported (both processes need them: imported once) and before the problem's
    modules are: it imports Matplotlib while this process imports, builds and solves (the
    figure is drawn on the worker's path, which starts here)."""
    import casadi  # noqa: F401  (and NumPy with it)

    from ..plotting.render import Renderer, plot_workers

    with Renderer(min(1, plot_workers()) if args.out and args.plots else 0) as renderer:
        return solve(args, *extra, renderer)


def _problem(args: argparse.Namespace, controls: tuple[str, ...], renderer: Renderer) -> int:
    """``ocp cruise|climb|gust``: the problem built from the options, solved and written."""
    from ..cases import problems

    bounds = {}  # what is not given is the problem's default (cases.problems)
    if args.thrust_max is not None:
        bounds["T_main"] = (0.0, args.thrust_max)
    if args.elevator_limit is not None:
        bounds["delta_e"] = (-args.elevator_limit * DEG, args.elevator_limit * DEG)
    if args.gamma_limit is not None:
        bounds["gamma"] = (-args.gamma_limit * DEG, args.gamma_limit * DEG)
    common = {"controls": controls, "bounds": bounds}
    if args.intervals:
        common["n_intervals"] = args.intervals
    if args.effort_weight:
        common["effort_weight"] = args.effort_weight
    model = problems.normal_model()
    field = getattr(args, "wind_field", None)  # climb has none (free final time)
    wind = field
    if args.problem == "gust":
        gust = problems.fig7_gust(start=args.gust_start)
        wind = gust if field is None else gust + field
    common["start"] = problems.steady_start(model)
    if args.problem == "cruise":
        prob = problems.cruise(
            model,
            horizon=args.horizon,
            wind=wind,
            pitch_tolerance=args.pitch_tolerance * DEG,
            altitude_tolerance=args.altitude_tolerance,
            **common,
        )
        guess = problems.reference_guess(prob)
    elif args.problem == "climb":
        prob = problems.climb(
            model,
            altitude_gain=args.altitude_gain,
            distance=args.distance,
            objective=args.objective,
            max_horizon=args.horizon,
            **common,
        )
        guess = None
    else:
        prob = problems.gust(model, horizon=args.horizon, wind=wind, **common)
        guess = None
    return _solve_with_plot(args, prob, model, guess, renderer)


def _solve_with_plot(args: argparse.Namespace, prob, model, guess, renderer: Renderer) -> int:
    """:func:`_solve_and_write` with the plot's figure made ahead by ``renderer``'s worker
    while this process solves."""
    if renderer.workers:
        from ..plotting.ocp import prepare_plan_figure

        renderer.submit(prepare_plan_figure, len(prob.free_controls), _title(args))
    return _solve_and_write(args, prob, model, guess, renderer)


def _title(args: argparse.Namespace) -> str:
    """The title of the plan's figure."""
    return f"ocp {args.problem}: plan vs controls held"


def _mission(args: argparse.Namespace, renderer: Renderer) -> int:
    """``ocp level-cruise|climb-to-ceiling``: the mission's problem (its options from
    ``--task-option``), solved, replayed and written as the other problems."""
    from ..cases import mission_problems
    from ..cases.tasks import parse_task_options
    from ..errors import InputError

    fixed = [
        f
        for f, v in (
            ("--controls", args.controls),
            ("--thrust-max", args.thrust_max),
            ("--elevator-limit", args.elevator_limit),
            ("--gamma-limit", args.gamma_limit),
        )
        if v is not None
    ]
    if fixed:
        raise InputError(
            f"{', '.join(fixed)}: the missions fly T_main and delta_e within the missions' "
            f"bounds (docs/control.md, 'Missions'); not an option of 'ocp {args.problem}'"
        )
    options = dict(parse_task_options(MISSION_TASKS[args.problem], args.task_option or ()))
    build = {
        "level-cruise": mission_problems.level_cruise_problem,
        "climb-to-ceiling": mission_problems.climb_problem,
    }[args.problem]
    kw = {"horizon": args.horizon, "altitude_band": args.altitude_band}
    if args.intervals:
        kw["n_intervals"] = args.intervals
    if args.effort_weight:
        kw["effort_weight"] = args.effort_weight
    prob = build(**kw, **options)
    return _solve_with_plot(args, prob, prob.model, None, renderer)


def _solve_and_write(
    args: argparse.Namespace,
    prob: OptimalControlProblem,
    model: AirshipModel,
    guess: dict | None,
    renderer: Renderer,
) -> int:
    """Solve ``prob``, replay and measure the plan and the flight with the controls held, print
    the summary and write the output folder (the plot drawn by ``renderer``)."""
    import functools
    import json

    import numpy as np

    from ..cases import problems
    from ..ocp.replay import check, replay
    from ..outputs import OutputFolder, write_text

    mission = args.problem in MISSION_TASKS
    if mission:  # the missions' modules only for a mission (a tenth of a second of imports)
        from ..cases import mission_problems
    measures = mission_problems.mission_measures if mission else problems.measures
    codegen = codegen_switch(args)
    solver = prob.solver(_transcription(args, prob.transcription), codegen=codegen)
    plan = solver.solve(guess=guess)
    checked = check(solver, plan, codegen=codegen)  # compiled RK4 where the cache has it
    rep = checked.trajectory
    held = replay(model, (plan.t, np.tile(prob.u0, (len(plan.u), 1))), prob.x0, prob.wind)
    measured = {
        "replay": _si_to_cli(measures(prob, rep)),
        "uncompensated": _si_to_cli(measures(prob, held)),
    }
    summary = {
        **plan.summary(),
        "horizon_s": round(plan.horizon, 9),
        "replay_check": checked.as_dict(),
        **measured,
    }
    s = plan.stats
    print(
        f"ocp {args.problem} ({plan.transcription}): {s.status}, {s.iterations} iterations, "
        f"objective {s.objective:.6g}, build {s.build_time:.2f} s, solve {s.solve_time:.2f} s"
    )
    print(
        f"  horizon {summary['horizon_s']:g} s, fuel used {plan.fuel_used():.4f} kg; replayed: "
        f"objective {checked.objective:.6g}, bands {'held' if checked.bands_held else 'NOT held'}"
    )
    for key, label in (("replay", "plan (replayed)"), ("uncompensated", "controls held")):
        text = ", ".join(f"{k} {v:.4g}" for k, v in measured[key].items())
        print(f"  {label}: {text}")
    if args.out:
        theta0 = float(prob.x0[model.index("theta")])
        with OutputFolder(args.out) as out:
            drawing = None
            if args.plots:
                from ..plotting.ocp import plan_vs_uncompensated, shown

                alt = None
                if mission:  # the tracked altitude
                    at = mission_problems.altitude_reference(prob, rep.t - rep.t[0])
                    alt = functools.partial(np.interp, xp=rep.t, fp=at)
                elif args.problem != "climb":  # the reference path's altitude at the samples
                    at = problems.reference_path(model, prob.x0, prob.wind)[1](rep.t)
                    alt = functools.partial(np.interp, xp=rep.t, fp=at)
                drawing = renderer.submit(
                    plan_vs_uncompensated,
                    shown(rep),
                    shown(held),
                    plan,
                    alt,
                    theta0,
                    out / "plan_vs_uncompensated.png",
                    _title(args),
                )
            plan.to_csv(out / "plan.csv")
            plan.to_npz(out / "plan.npz")
            plan.to_json(out / "plan.json")
            rep.to_npz(out / "replay.npz")
            held.to_npz(out / "uncompensated.npz")
            write_text(out / "summary.json", json.dumps(summary, indent=1))
            if drawing is not None:
                drawing.result()
        plot = "plan_vs_uncompensated.png, " if args.plots else ""
        print(
            f"  wrote {args.out}/: plan.csv, plan.npz, plan.json, replay.npz, "
            f"uncompensated.npz, {plot}summary.json"
        )
    return 0


def _mass_trim(args: argparse.Namespace) -> int:
    """``ocp mass-trim``: the mass-trim plan and the elevator plan on one airship, compared."""
    import json

    from ..cases import problems
    from ..cases.plan_comparison import compare_mass_trim
    from ..errors import InputError
    from ..outputs import OutputFolder, write_text

    if args.controls is not None:
        raise InputError(
            "--controls: mass-trim frees T_main and every mass flow of the airship; the "
            "elevator plan it is compared with frees T_main and delta_e"
        )
    params = params_from_args(args) if (args.params or args.aero_reading) else None
    model = problems.mass_trim_model(params)
    kw = {
        "n_intervals": args.intervals or 50,
        "horizon": args.horizon,
        "pitch_tolerance": args.pitch_tolerance * DEG,
        "altitude_tolerance": args.altitude_tolerance,
        "transcription": _transcription(args, problems.DEFAULT_TRANSCRIPTIONS["mass-trim"]),
    }
    if args.flow_limit:
        kw["flow_limit"] = args.flow_limit
    if args.effort_weight:
        kw["effort_weight"] = args.effort_weight
    cmp = compare_mass_trim(model, codegen=codegen_switch(args), **kw)
    for name, plan in cmp.plans.items():
        s = plan.stats
        print(
            f"ocp {name} ({model.params.name}, {plan.transcription}): {s.status}, "
            f"{s.iterations} iterations, build {s.build_time:.2f} s, solve {s.solve_time:.2f} s"
        )
    print(cmp.table(), end="")
    if args.out:
        with OutputFolder(args.out) as out:
            for name, plan in cmp.plans.items():
                stem = name.replace("-", "_")
                plan.to_csv(out / f"{stem}_plan.csv")
                cmp.flights[name].to_npz(out / f"{stem}_replay.npz")
            cmp.flights["uncompensated"].to_npz(out / "uncompensated.npz")
            if args.plots:
                from ..plotting.ocp import mass_trim_vs_elevator

                mass_trim_vs_elevator(cmp, out / "mass_trim_vs_elevator.png")
            write_text(out / "summary.json", json.dumps(cmp.as_dict(), indent=1))
        plot = "mass_trim_vs_elevator.png, " if args.plots else ""
        print(
            f"  wrote {args.out}/: mass_trim_plan.csv, elevator_plan.csv, their replays, "
            f"uncompensated.npz, {plot}summary.json"
        )
    return 0
