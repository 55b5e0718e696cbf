"""``airship-casadi ocp cruise|climb|gust|mass-trim``: solve a named optimal-control problem, replay
the plan in an independent integrator next to the uncompensated flight, and write plan, replay,
plot and summary to ``--out DIR``. ``mass-trim`` solves the elevator cruise as well and compares
the two (:mod:`airship_casadi.ocp.comparison`). Angles on the command line in degrees."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from .options import (
    add_airship_arguments,
    add_codegen_argument,
    codegen_switch,
    integer_at_least,
    one_line_errors,
    params_from_args,
    positive,
)

__all__ = ["register", "run"]

DEG = math.pi / 180.0


def register(sub) -> None:
    p = one_line_errors(
        sub.add_parser(
            "ocp",
            help="optimal control: plans that compensate CM drift (cruise, or by moving mass: "
            "mass-trim), climb, reject a gust",
            description="Solve a named optimal-control problem by multiple shooting (Ipopt).",
        )
    )
    p.add_argument("problem", choices=("cruise", "climb", "gust", "mass-trim"))
    p.add_argument(
        "--intervals",
        type=integer_at_least("--intervals", 2),
        default=None,
        help="shooting intervals N (default: per problem)",
    )
    p.add_argument(
        "--horizon",
        type=positive,
        default=None,
        help="horizon (s): cruise default 5000, gust 120; climb: largest final time (default 1000)",
    )
    p.add_argument(
        "--controls",
        default=None,
        help="free controls, comma-separated among T_main,delta_e,gamma (default T_main,delta_e)",
    )
    p.add_argument(
        "--elevator-limit", type=positive, default=30.0, help="|delta_e| bound (deg), default 30"
    )
    p.add_argument(
        "--gamma-limit", type=positive, default=30.0, help="|gamma| bound (deg), default 30"
    )
    p.add_argument(
        "--thrust-max", type=positive, default=25.0, help="T_main upper bound (N), default 25"
    )
    p.add_argument(
        "--effort-weight", type=positive, default=None, help="weight of the control-effort terms"
    )
    p.add_argument(
        "--pitch-tolerance",
        type=positive,
        default=0.45,
        help="cruise: pitch band (deg) of the plan, default 0.45 (a margin inside the +-0.5 deg "
        "acceptance)",
    )
    p.add_argument(
        "--altitude-tolerance",
        type=positive,
        default=5.0,
        help="cruise: altitude band (m), default 5",
    )
    p.add_argument(
        "--altitude-gain",
        type=positive,
        default=150.0,
        help="climb: altitude gain (m), default 150",
    )
    p.add_argument(
        "--distance", type=positive, default=2000.0, help="climb: distance north (m), default 2000"
    )
    p.add_argument(
        "--objective", choices=("fuel", "time"), default="fuel", help="climb: minimise fuel or time"
    )
    p.add_argument(
        "--flow-limit",
        type=positive,
        default=None,
        metavar="KG/S",
        help="mass-trim: largest mass flow (kg/s), default 1e-3",
    )
    add_airship_arguments(
        p.add_argument_group("airship (mass-trim only; default the AS500 with ballonets)")
    )
    p.add_argument("--out", default=None, help="output folder for plan, replay, plot and summary")
    add_codegen_argument(p)
    p.set_defaults(run=run)


def _mass_trim(args: argparse.Namespace) -> int:
    """``ocp mass-trim``: the mass-trim plan and the elevator plan on one airship, compared."""
    from ..errors import ParameterError
    from ..ocp import problems
    from ..ocp.comparison import compare_mass_trim
    from ..outputs import OutputFolder
    from ..plotting.ocp import mass_trim_vs_elevator

    if args.controls:
        raise ParameterError(
            "--controls: mass-trim frees T_main and every mass flow of the airship; the "
            "elevator plan it is compared with frees T_main and delta_e"
        )
    params = params_from_args(args) if (args.params or args.aero_reading) else None
    model = problems.mass_trim_model(params)
    kw = {"n_intervals": args.intervals or 50, "horizon": args.horizon or 5000.0}
    if args.flow_limit:
        kw["flow_limit"] = args.flow_limit
    cmp = compare_mass_trim(model, codegen=codegen_switch(args), **kw)
    for name, plan in cmp.plans.items():
        print(
            f"ocp {name} ({model.params.name}): {plan.stats.status}, {plan.stats.iterations} "
            f"iterations, build {plan.stats.build_time:.2f} s, solve {plan.stats.solve_time:.2f} s"
        )
    print(cmp.table(), end="")
    if args.out:
        with OutputFolder(args.out) as out:
            for name, plan in cmp.plans.items():
                stem = name.replace("-", "_")
                plan.to_csv(out / f"{stem}_plan.csv")
                cmp.flights[name].to_npz(out / f"{stem}_replay.npz")
            cmp.flights["uncompensated"].to_npz(out / "uncompensated.npz")
            mass_trim_vs_elevator(cmp, out / "mass_trim_vs_elevator.png")
            (out / "summary.json").write_text(json.dumps(cmp.as_dict(), indent=1))
        print(
            f"  wrote {args.out}/: mass_trim_plan.csv, elevator_plan.csv, their replays, "
            "uncompensated.npz, mass_trim_vs_elevator.png, summary.json"
        )
    return 0


def run(args: argparse.Namespace) -> int:
    from ..errors import ParameterError
    from ..ocp import problems
    from ..ocp.replay import replay
    from ..plotting.ocp import plan_vs_uncompensated

    if args.problem == "mass-trim":
        return _mass_trim(args)
    if args.params or args.aero_reading or args.flow_limit:
        raise ParameterError(
            "--params, --aero-reading and --flow-limit apply to mass-trim only (the other "
            "problems fly the AS500)"
        )
    controls = (
        tuple(c.strip() for c in args.controls.split(","))
        if args.controls
        else ("T_main", "delta_e")
    )
    allowed = ("T_main", "delta_e", "gamma")
    if not set(controls) <= set(allowed):
        raise ParameterError(
            f"--controls must be names among {list(allowed)}, got {list(controls)}"
        )
    bounds = {
        "T_main": (0.0, args.thrust_max),
        "delta_e": (-args.elevator_limit * DEG, args.elevator_limit * DEG),
        "gamma": (-args.gamma_limit * DEG, args.gamma_limit * DEG),
    }
    common = {"controls": controls, "bounds": bounds}
    if args.intervals:
        common["n_intervals"] = args.intervals
    if args.effort_weight:
        common["effort_weight"] = args.effort_weight
    model = problems.normal_model()
    common["start"] = problems.steady_start(model)
    wind = None
    if args.problem == "cruise":
        prob = problems.cruise(
            model,
            horizon=args.horizon or 5000.0,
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
            max_horizon=args.horizon or 1000.0,
            **common,
        )
        guess = None
    else:
        prob = problems.gust(model, horizon=args.horizon or 120.0, **common)
        wind, guess = prob.wind, None
    plan = prob.solve(guess=guess, codegen=codegen_switch(args))
    x0, u0 = prob.x0, prob.u0
    theta0 = float(x0[model.index("theta")])
    rep = replay(model, plan, x0, wind=wind)
    held = replay(model, (plan.t, np.tile(u0, (len(plan.u), 1))), x0, wind=wind)
    _, ref_alt = problems.reference_path(model, x0)

    def deviations(r) -> dict:
        return {
            "max_pitch_deviation_deg": float(np.degrees(np.abs(r["theta"] - theta0).max())),
            "max_altitude_deviation_m": float(np.abs(-r["z"] - ref_alt(r.t)).max()),
            "final_altitude_m": float(-r["z"][-1]),
            "final_north_m": float(r["x"][-1]),
        }

    summary = {**plan.summary(), "replay": deviations(rep), "uncompensated": deviations(held)}
    print(
        f"ocp {args.problem}: {plan.stats.status}, {plan.stats.iterations} iterations, objective "
        f"{plan.stats.objective:.6g}, build {plan.stats.build_time:.2f} s, solve "
        f"{plan.stats.solve_time:.2f} s"
    )
    print(f"  fuel used {plan.fuel_used():.4f} kg over {plan.horizon:.1f} s")
    for key, label in (("replay", "plan (replayed)"), ("uncompensated", "uncompensated")):
        d = summary[key]
        print(
            f"  {label}: max |pitch - start| {d['max_pitch_deviation_deg']:.3f} deg, "
            f"max |altitude - reference| {d['max_altitude_deviation_m']:.3f} m, final altitude "
            f"{d['final_altitude_m']:.2f} m, final north {d['final_north_m']:.2f} m"
        )
    if args.out:
        out = Path(args.out)
        plan.to_csv(out / "plan.csv")
        plan.to_npz(out / "plan.npz")
        plan.to_json(out / "plan.json")
        rep.to_npz(out / "replay.npz")
        held.to_npz(out / "uncompensated.npz")
        plan_vs_uncompensated(
            rep,
            held,
            plan,
            None if args.problem == "climb" else ref_alt,
            theta0,
            out / "plan_vs_uncompensated.png",
            f"ocp {args.problem}: plan vs uncompensated flight",
        )
        (out / "summary.json").write_text(json.dumps(summary, indent=1))
        print(
            f"  wrote {out}/: plan.csv, plan.npz, plan.json, replay.npz, uncompensated.npz, "
            "plan_vs_uncompensated.png, summary.json"
        )
    return 0
