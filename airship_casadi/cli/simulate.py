"""``airship-casadi simulate``: run a named scenario of the paper, or given controls and wind; write
CSV/NPZ."""

from __future__ import annotations

import argparse
import sys

from . import SUBCOMMANDS
from .options import (
    SCENARIO_CHOICES,
    add_airship_arguments,
    add_codegen_argument,
    add_wind_field_argument,
    codegen_switch,
    given,
    integer_at_least,
    named_value,
    number,
    numbers,
    once,
    one_line_errors,
    output_file,
    params_from_args,
    positive,
    refuse,
    within_run,
)

__all__ = ["register", "run"]

_EPILOG = """\
Examples:
  airship-casadi simulate --scenario thrust --out thrust.csv          (one file per case)
  airship-casadi simulate --scenario gust --case "No fuel" --out nf.csv
  airship-casadi simulate --duration 300 --thrust 20 --elevator 10 --elevator-time 100 \\
      --gust=-10,0,0,150,20 --out run.csv
  airship-casadi simulate --params as500_ballonets --flow blower_1=0.01@60 --flow valve_2=0.01@60 \\
      --mass m_air_1=0.5 --duration 600 --out trim.csv
  airship-casadi simulate --altitude 10 --elevator -10 --duration 300 --hull-gradient \\
      --wind-field "boundary_layer(speed=5, direction_deg=180) + gust(amplitude=[0, 3, 0], \\
      start=100, length=20)" --out climb.csv
Output: header 't' then every channel (states, controls, wind, derived outputs); SI units, radians.

Wind fields (--wind-field SPEC, docs/wind.md): SPEC is a TOML file (FILE.toml, one [[field]] table
per part with a 'type' key) or the inline form TYPE(key=value, ...) + TYPE(...) with TOML values.
The wind is evaluated at the airship's position: W (NED, m/s) and its rate along the flight.
Types and keys (SI units, NED; angles in degrees, keys *_deg; [optional]):
  steady          velocity=[N, E, D]
  gust            amplitude=[N, E, D], start, length          (1-cosine)
  step            change=[N, E, D], time, [rise_time]
  ramp            change=[N, E, D], start, end
  dryden          sigma=[3], length=[3], airspeed, [seed, n_modes]
  boundary_layer  speed, [height=10, direction_deg=0 (towards north), law='power'|'log',
                  exponent=1/7, roughness=0.03, floor=1]
  linear_shear    gradient=[[dWx/dx, dWx/dy, dWx/dz], [..Wy..], [..Wz..]] (1/s), [velocity, origin]
  shear_line      before=[3], after=[3], [normal_deg, offset, width=50, speed]
  downburst       [center=[N, E], radius=500, core_speed=10, outflow_depth=200, ground_layer=20]
  thermal         [center=[N, E], radius=100, updraft=2]
"""


def register(sub) -> None:
    p = one_line_errors(
        sub.add_parser(
            "simulate",
            help=SUBCOMMANDS["simulate"],
            description="Simulate the airship from a level hover and write the trajectory "
            "(.csv: header 't' then the channel names, SI units, radians; .npz also keeps labels).",
            epilog=_EPILOG,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
    )
    p.add_argument(
        "--out",
        required=True,
        type=output_file(".csv", ".npz"),
        help="output file, .csv or .npz; with several cases, one file per case "
        "(<stem>_<case><ext>)",
    )
    src = p.add_argument_group("named scenario (Sec. VI.B of the paper)")
    src.add_argument(
        "--scenario",
        choices=SCENARIO_CHOICES,
        help="run this scenario instead of the options below",
    )
    src.add_argument(
        "--case",
        help="only this case of the scenario (e.g. 'Normal', 'No burn', 'No fuel'), or a variant "
        "that is not the paper's ('Aft tank, rigid part unchanged'; docs/scenarios.md)",
    )
    p.add_argument(
        "--dt", type=positive, default=1.0, help="output step (s), default 1 (both kinds of run)"
    )
    user = p.add_argument_group("user-given run (refused with --scenario)")
    user.add_argument(
        "--duration", type=positive, default=100.0, help="simulated time (s), default 100"
    )
    user.add_argument(
        "--altitude", type=number, default=20.0, help="initial hover altitude (m), default 20"
    )
    user.add_argument(
        "--fuel", type=number, default=None, help="initial fuel of each tank (kg), default full"
    )
    user.add_argument(
        "--mass",
        type=named_value("kg"),
        action="append",
        default=[],
        metavar="NAME=KG",
        help="initial mass of one tank or ballonet by state name (m_fuel_j, m_air_b), kg; "
        "repeatable; overrides --fuel",
    )
    user.add_argument(
        "--no-burn",
        action="store_true",
        help="freeze the masses (no time-varying mass effect: no burn, no transfer, no ballonet "
        "flow)",
    )
    user.add_argument(
        "--thrust", type=number, default=20.0, help="main thrust T_main (N), default 20"
    )
    user.add_argument(
        "--tail-thrust", type=number, default=0.0, help="tail thrust T_tail (N), default 0"
    )
    user.add_argument(
        "--tilt", type=number, default=0.0, help="main propeller tilt gamma (deg), default 0"
    )
    user.add_argument(
        "--elevator", type=number, default=0.0, help="elevator deflection delta_e (deg), default 0"
    )
    user.add_argument(
        "--elevator-time",
        type=number,
        default=None,
        help="apply --elevator from this time (s) on, within the run; default: from the start",
    )
    user.add_argument(
        "--rudder", type=number, default=0.0, help="rudder deflection delta_r (deg), default 0"
    )
    user.add_argument(
        "--flow",
        type=named_value("kg/s", timed=True),
        action="append",
        default=[],
        metavar="NAME=KG/S[@T]",
        help="a mass-flow control of the airship (pump_i, blower_b, valve_b; kg/s), from the "
        "start or from time T (s) on; repeatable",
    )
    user.add_argument(
        "--wind", type=numbers(3), default=None, metavar="WX,WY,WZ", help="steady wind, NED (m/s)"
    )
    user.add_argument(
        "--gust",
        type=numbers(5),
        default=None,
        metavar="AX,AY,AZ,START,LENGTH",
        help="1-cosine gust: amplitude NED (m/s), start (s), length (s); write as "
        "--gust=-10,0,0,50,20",
    )
    user.add_argument(
        "--turbulence",
        type=number,
        default=None,
        metavar="W20",
        help="add MIL-F-8785C low-altitude Dryden turbulence for a wind speed at 20 ft W20 (m/s), "
        "frozen at 20 m/s airspeed",
    )
    add_wind_field_argument(user, "added to the winds above (types and keys below)")
    user.add_argument(
        "--hull-gradient",
        action="store_true",
        help="model the wind gradient over the hull (two stations, docs/model.md); the output "
        "then also holds the gradient dWx_dx ... dWz_dz (1/s)",
    )
    user.add_argument(
        "--seed",
        type=integer_at_least("--seed", 0),
        default=0,
        help="--turbulence random seed (integer >= 0), default 0",
    )
    p.set_defaults(user_options=tuple(a.dest for a in user._group_actions))
    num = p.add_argument_group("model and integrator")
    add_airship_arguments(num)
    num.add_argument(
        "--method", choices=("cvodes", "rk4"), default="cvodes", help="integrator, default cvodes"
    )
    num.add_argument(
        "--rtol", type=positive, default=1e-9, help="CVODES relative tolerance, default 1e-9"
    )
    num.add_argument(
        "--atol", type=positive, default=1e-9, help="CVODES absolute tolerance, default 1e-9"
    )
    num.add_argument(
        "--rk4-step", type=positive, default=0.1, help="largest RK4 step (s), default 0.1"
    )
    add_codegen_argument(num)
    num.add_argument(
        "--allow-partial",
        action="store_true",
        help="if the integration fails, write what was computed (labelled) instead of failing",
    )
    p.set_defaults(run=run)


def _user_case(args, params):
    import numpy as np

    from ..cases.scenarios import Case
    from ..errors import InputError
    from ..model import AirshipModel
    from ..schedules import ControlSchedule, Step
    from ..wind.fields import SumField
    from ..wind.profiles import DrydenTurbulence, OneMinusCosineGust, SteadyWind

    if args.fuel is not None:
        params = params.with_fuel([args.fuel] * params.n_tanks)
    model = AirshipModel(
        params, time_varying_mass=not args.no_burn, hull_gradient=args.hull_gradient
    )
    lay = model.layout
    x0 = model.hover_state(args.altitude)
    once("--mass", [name for name, _ in args.mass])
    for name, kg in args.mass:
        if name not in lay.state.group("mass"):
            raise InputError(
                f"--mass: unknown tank or ballonet {name!r}; this airship has "
                f"{list(lay.state.group('mass'))}"
            )
        x0[lay.state.index(name)] = kg
    once("--flow", [name for name, _, _ in args.flow])
    flows = {}
    for name, value, when in args.flow:
        if when is not None:
            within_run("--flow", f"the start of {name}", when, args.duration, "--duration")
        if name not in lay.control.group("flows"):
            raise InputError(
                f"--flow: unknown mass-flow control {name!r}; this airship has "
                f"{list(lay.control.group('flows')) or 'none'}"
            )
        flows[name] = value if when is None else Step(when, value)
    if args.elevator_time is not None:
        within_run(
            "--elevator-time",
            "the elevator's step",
            args.elevator_time,
            args.duration,
            "--duration",
        )
    de = np.radians(args.elevator)
    ctrl = ControlSchedule(
        T_main=args.thrust,
        T_tail=args.tail_thrust,
        gamma=np.radians(args.tilt),
        delta_r=np.radians(args.rudder),
        delta_e=de if args.elevator_time is None else Step(args.elevator_time, de),
        **flows,
        layout=lay.control,
    )
    parts = []
    if args.wind is not None:
        parts.append(SteadyWind(args.wind))
    if args.gust is not None:
        within_run("--gust", "the gust's start", args.gust[3], args.duration, "--duration", True)
        parts.append(OneMinusCosineGust(args.gust[:3], args.gust[3], args.gust[4]))
    if args.turbulence is not None:
        parts.append(
            DrydenTurbulence.low_altitude(
                args.altitude, args.turbulence, airspeed=20.0, seed=args.seed
            )
        )
    if args.wind_field is not None:
        parts.append(args.wind_field)
    wind = SumField(parts) if parts else None
    t_grid = np.r_[np.arange(0.0, args.duration, args.dt), args.duration]
    return t_grid, [Case("run", model, model.check_state(x0), ctrl, wind)]


def run(args: argparse.Namespace) -> int:
    from ..cases.scenarios import scenario
    from ..errors import InputError
    from ..outputs import atomic_files
    from ..settings import IntegratorOptions
    from ..simulation import simulate
    from ..trajectory import trajectory_fits

    if args.method == "rk4":
        refuse(args, ("rtol", "atol"), "CVODES tolerances; --method rk4 takes --rk4-step")
    else:
        refuse(args, ("rk4_step",), "the RK4 step; only with --method rk4")
    params = params_from_args(args)
    if args.scenario:
        refuse(
            args,
            args.user_options,
            "only for a user-given run; --scenario runs the paper's cases as they are",
        )
        sc = scenario(args.scenario, params, args.dt)
        cases = [sc.case(args.case)] if args.case else list(sc.cases)
        t_grid = sc.t_grid
    else:
        if args.case:
            raise InputError("--case needs --scenario")
        if args.turbulence is None:
            refuse(args, ("seed",), "the seed of --turbulence, which is not given")
        if not given(args, "elevator"):
            refuse(args, ("elevator_time",), "the time of the --elevator step; give --elevator")
        trajectory_fits(
            f"--duration {args.duration:g} s at --dt {args.dt:g} s",
            args.duration / args.dt + 1,
            "raise --dt or shorten --duration",
        )
        t_grid, cases = _user_case(args, params)
    paths = [
        args.out
        if len(cases) == 1
        else args.out.with_name(
            f"{args.out.stem}_{case.name.replace(' ', '_').replace(',', '')}{args.out.suffix}"
        )
        for case in cases
    ]
    status = 0
    # the cases' files are one set: all of them are put in place at the end, or none
    with atomic_files(*paths) as temps:
        for case, path, tmp in zip(cases, paths, temps):
            tr = simulate(
                case.model,
                case.x0,
                t_grid,
                controls=case.controls,
                wind=case.wind,
                integrator=IntegratorOptions(
                    method=args.method, rtol=args.rtol, atol=args.atol, rk4_max_step=args.rk4_step
                ),
                allow_partial=args.allow_partial,
                codegen=codegen_switch(args),
                meta={"scenario": args.scenario or "user", "case": case.name},
            )
            if path.suffix.lower() == ".csv":
                tr.to_csv(tmp)
            else:
                tr.to_npz(tmp)
            label = " (PARTIAL: " + tr.message + ")" if tr.partial else ""
            print(
                f"{case.name}: {len(tr)} samples, t = {tr.t[0]:g}..{tr.t[-1]:g} s -> {path}{label}"
            )
            for ev in tr.meta.get("events", []):
                print(
                    f"airship-casadi simulate: {case.name}: tank {ev['tank']!r} ran dry at t = "
                    f"{ev['t']:.0f} s; its engines give no thrust after that (see the thrust_* "
                    "columns)",
                    file=sys.stderr,
                )
            status = max(status, 1 if tr.partial else 0)
    if status:
        print("warning: some runs are partial (see above)", file=sys.stderr)
    return status
