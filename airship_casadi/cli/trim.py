"""``airship-casadi trim``: trim at one fuel fraction or a sweep, as a table, JSON or CSV.

The trim options (targets, controls, bounds, fuel) are shared with ``linearize`` and ``modes``
through :func:`add_trim_arguments` and :func:`trims_from_args`. Angles are in degrees here.
"""

from __future__ import annotations

import argparse
import math
import sys

from . import SUBCOMMANDS
from .options import (
    PLOT_SUFFIXES,
    add_airship_arguments,
    add_codegen_argument,
    add_wind_field_argument,
    codegen_switch,
    integer_at_least,
    named_value,
    names,
    number,
    numbers,
    once,
    one_line_errors,
    output_file,
    params_from_args,
)

__all__ = [
    "register",
    "run",
    "add_trim_arguments",
    "spec_from_args",
    "fuel_fractions_from_args",
    "trims_from_args",
    "wind_from_args",
]

_CONTROL_OPTIONS = (
    ("T_main", "--T-main", "N"),
    ("T_tail", "--T-tail", "N"),
    ("gamma", "--tilt-deg", "deg"),
    ("delta_e", "--elevator-deg", "deg"),
    ("delta_r", "--rudder-deg", "deg"),
)


def _fraction_list(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers in [0, 1], got {text!r}"
        ) from None
    if not values or any(not 0.0 <= v <= 1.0 for v in values):
        raise argparse.ArgumentTypeError(f"fuel fractions must lie in [0, 1], got {text!r}")
    return values


def _bound(text: str) -> tuple[str, float, float]:
    try:
        name, rng = text.split("=")
        lo, hi = (float(v) for v in rng.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected NAME=LO:HI (e.g. delta_e=-30:30), got {text!r}"
        ) from None
    if not lo <= hi:
        raise argparse.ArgumentTypeError(f"--bound {name}: LO must be <= HI, got {lo} > {hi}")
    return name, lo, hi


def _check_names(args: argparse.Namespace, layout) -> None:
    """The names in ``--free``, ``--bound`` and ``--mass`` must be the airship's (``layout``):
    :class:`~airship_casadi.errors.InputError` naming the ones it has otherwise."""
    from ..errors import InputError

    controls, masses = layout.control.names, layout.state.group("mass")
    known = f"controls are {list(controls)}" + (f", masses are {list(masses)}" if masses else "")
    bad = [n for n in args.free or () if n not in controls and n not in masses]
    if bad:
        raise InputError(f"unknown control(s) {bad} in --free; {known}")
    once("--mass", [name for name, _ in args.mass])
    once("--bound", [name for name, _, _ in args.bound])
    once("--free", args.free or ())
    for name, _, _ in args.bound:
        if name not in controls and name not in masses:
            raise InputError(f"unknown control {name!r} in --bound; {known}")
    for name, _ in args.mass:
        if name not in masses:
            raise InputError(
                f"unknown tank or ballonet {name!r} in --mass; masses are {list(masses)}"
            )


def add_trim_arguments(p: argparse.ArgumentParser) -> None:
    """The options that state a trim, and ``--codegen`` (shared by trim, linearize and modes);
    the destinations of the trim-request options proper are kept as ``args.trim_options``."""
    add_airship_arguments(p.add_argument_group("airship"))
    g = p.add_argument_group("trim request (angles in degrees)")
    fuel = g.add_mutually_exclusive_group()
    fuel.add_argument(
        "--fuel-fraction",
        type=_fraction_list,
        default=None,
        metavar="F[,F...]",
        help="fuel fraction(s) of capacity in [0, 1] (default 1 = full)",
    )
    fuel.add_argument(
        "--sweep",
        type=integer_at_least("--sweep", 2),
        default=None,
        metavar="N",
        help="sweep N fuel fractions from full (1) to empty (0), warm-started",
    )
    g.add_argument(
        "--mass",
        type=named_value("kg"),
        action="append",
        default=[],
        metavar="NAME=KG",
        help="mass of one tank or ballonet by state name (m_fuel_j, m_air_b), kg: held, or the "
        "value a free one stays closest to; repeatable (overrides --fuel-fraction for it)",
    )
    g.add_argument(
        "--air-fraction",
        type=number,
        default=None,
        metavar="F",
        help="air in every ballonet not named by --mass, fraction of capacity in [0, 1] "
        "(default: the nominal fill)",
    )
    g.add_argument(
        "--total-fuel",
        type=number,
        default=None,
        metavar="KG",
        help="target: the fuel masses add up to KG (with free fuel masses: redistribute, not add)",
    )
    g.add_argument(
        "--airspeed", type=number, default=None, metavar="M/S", help="airspeed target (m/s)"
    )
    g.add_argument(
        "--flight-path-deg",
        type=number,
        metavar="DEG",
        default=None,
        help="flight-path angle target (deg, climb > 0)",
    )
    g.add_argument(
        "--sideslip-deg", type=number, metavar="DEG", default=None, help="sideslip target (deg)"
    )
    g.add_argument(
        "--turn-rate-deg",
        type=number,
        metavar="DEG/S",
        default=None,
        help="turn rate target (deg/s)",
    )
    g.add_argument(
        "--free",
        type=names,
        default=None,
        metavar="NAMES",
        help="comma-separated free controls and masses (m_fuel_j, m_air_b) (default: "
        "T_main,delta_e when a target is set, otherwise none: the steady state for fixed "
        "controls)",
    )
    for name, flag, u in _CONTROL_OPTIONS:
        g.add_argument(
            flag,
            dest=f"c_{name}",
            type=number,
            default=None,
            metavar=u.upper(),
            help=f"{name} ({u}): fixed value, or the initial guess if free (default 0)",
        )
    g.add_argument(
        "--bound",
        type=_bound,
        action="append",
        default=[],
        metavar="NAME=LO:HI",
        help="bounds of a free control or mass (N for thrusts, deg for angles, kg for masses); "
        "repeatable. Defaults: T_main 0:20 N, T_tail -5:5 N, gamma -90:90, delta_e/delta_r "
        "-30:30 deg, masses 0 to capacity",
    )
    g.add_argument(
        "--wind",
        type=numbers(3),
        default=(0.0, 0.0, 0.0),
        metavar="WX,WY,WZ",
        help="steady wind, NED (m/s)",
    )
    add_wind_field_argument(
        g,
        "added to --wind; the trim is taken in it at north = east = 0 and --altitude, and must "
        "be steady there (the wind it meets along its path constant)",
    )
    g.add_argument(
        "--heading-deg",
        type=number,
        metavar="DEG",
        default=0.0,
        help="heading psi (deg; matters with wind)",
    )
    g.add_argument(
        "--altitude",
        type=number,
        default=20.0,
        metavar="M",
        help="altitude of the reported state (m)",
    )
    p.set_defaults(trim_options=tuple(a.dest for a in g._group_actions))
    add_codegen_argument(p)


def _si(name: str, value: float) -> float:
    from ..layout import unit

    return math.radians(value) if unit(name) == "rad" else value


def spec_from_args(args: argparse.Namespace, layout=None):
    """The ``TrimSpec`` the options describe (at the first fuel fraction), on the airship's
    ``layout`` (a :class:`~airship_casadi.layout.SystemLayout`; default the standard one)."""
    from ..layout import CONTROL_NAMES, STANDARD_LAYOUT
    from ..trim import TrimSpec

    layout = layout or STANDARD_LAYOUT
    _check_names(args, layout)

    def rad(v):
        return None if v is None else math.radians(v)

    targets = dict(
        airspeed=args.airspeed,
        flight_path_angle=rad(args.flight_path_deg),
        sideslip=rad(args.sideslip_deg),
        turn_rate=rad(args.turn_rate_deg),
        total_fuel=args.total_fuel,
    )
    free = args.free
    if free is None:
        free = ("T_main", "delta_e") if any(v is not None for v in targets.values()) else ()
    controls = {
        n: _si(n, getattr(args, f"c_{n}"))
        for n in CONTROL_NAMES
        if getattr(args, f"c_{n}") is not None
    }
    bounds = {n: (_si(n, lo), _si(n, hi)) for n, lo, hi in args.bound}
    return TrimSpec(
        free=free,
        controls=controls,
        bounds=bounds,
        wind=args.wind,
        heading=math.radians(args.heading_deg),
        altitude=args.altitude,
        masses=dict(args.mass),
        air_fraction=args.air_fraction,
        layout=layout,
        **targets,
    )


#: Largest --sweep (points); each trim takes a few ms, so this is minutes of work at most.
_MAX_SWEEP = 100_000


def fuel_fractions_from_args(args: argparse.Namespace) -> list[float]:
    from ..errors import InputError
    from ..trim.sweep import fuel_grid

    if args.sweep is not None:
        if args.sweep > _MAX_SWEEP:
            raise InputError(
                f"--sweep {args.sweep} asks for {args.sweep} trims (about "
                f"{args.sweep * 2e-3 / 60:.3g} min and {args.sweep * 5e-3:.3g} MB of results); "
                f"at most {_MAX_SWEEP}: lower --sweep"
            )
        return list(fuel_grid(args.sweep))
    once("--fuel-fraction", [f"{f:g}" for f in args.fuel_fraction or ()])
    return args.fuel_fraction or [1.0]


def wind_from_args(args: argparse.Namespace):
    """The wind field of ``--wind-field`` plus the steady ``--wind`` (NED, m/s), or None without
    ``--wind-field`` (the trims then take ``--wind`` alone, as their spec's steady wind)."""
    if args.wind_field is None:
        return None
    if not any(args.wind):
        return args.wind_field
    from ..wind.fields import SumField
    from ..wind.profiles import SteadyWind

    return SumField([SteadyWind(args.wind), args.wind_field])


def trims_from_args(args: argparse.Namespace):
    """Solve the request: ``(params, TrimSweep)``; points without a trim are reported on stderr."""
    from ..layout import system_layout
    from ..trim import Trimmer
    from ..trim.sweep import sweep

    params = params_from_args(args)
    spec = spec_from_args(args, system_layout(params))
    result = sweep(
        spec,
        fuel_fractions_from_args(args),
        Trimmer(params, codegen=codegen_switch(args)),
        wind=wind_from_args(args),
    )
    for ff, message in result.failures:
        print(f"airship-casadi {args.command}: fuel fraction {ff:g}: {message}", file=sys.stderr)
    return params, result


def register(sub) -> None:
    p = one_line_errors(
        sub.add_parser(
            "trim",
            usage="airship-casadi trim [options]",
            help=SUBCOMMANDS["trim"],
            description="Quasi-steady trim of the airship with fuel held (frozen-fuel model). "
            "Without targets: the steady state for the given fixed controls.",
        )
    )
    add_trim_arguments(p)
    out = p.add_argument_group("output")
    out.add_argument(
        "--json",
        action="store_true",
        help="print a JSON list of records (fuel_fraction, x, u as name->value maps in SI/rad, "
        "residual, status); points without a trim have x = u = null",
    )
    out.add_argument(
        "--csv",
        type=output_file(".csv"),
        default=None,
        metavar="FILE",
        help="write the table as CSV (SI units, rad)",
    )
    out.add_argument(
        "--plot",
        type=output_file(*PLOT_SUFFIXES, optional_suffix=True),
        default=None,
        metavar="FILE.png",
        help="plot the trims against fuel fraction",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import json

    _, result = trims_from_args(args)
    if args.json:
        records = result.records() + [
            {
                "fuel_fraction": ff,
                "x": None,
                "u": None,
                "residual": None,
                "status": "infeasible",
                "error": msg,
            }
            for ff, msg in result.failures
        ]
        order = fuel_fractions_from_args(args)
        records.sort(key=lambda r: order.index(r["fuel_fraction"]))
        print(json.dumps(records, indent=1))
    else:
        print(
            f"{'fuel':>6} {'theta deg':>10} {'u m/s':>8} {'w m/s':>8} {'phi deg':>8} "
            f"{'T_main N':>9} {'delta_e deg':>11} {'alpha deg':>9} {'residual':>9}  status"
        )
        for r in result.results:
            s, c, d = r.state, r.control, r.derived
            print(
                f"{r.fuel_fraction:>6.3f} {math.degrees(s['theta']):>10.4f} {s['u']:>8.4f} "
                f"{s['w']:>8.4f} {math.degrees(s['phi']):>8.4f} {c['T_main']:>9.4f} "
                f"{math.degrees(c['delta_e']):>11.4f} {math.degrees(d['alpha']):>9.4f} "
                f"{r.residual:>9.2e}  {r.status}"
                + (f" (active: {', '.join(r.active_bounds)})" if r.active_bounds else "")
                + "".join(
                    f"  {n} {s[n]:.4g} kg"
                    for n in r.spec.free
                    if n in r.spec.layout.state.group("mass")
                )
            )
    if args.csv:
        result.to_csv(args.csv)
    if args.plot and result.results:
        from ..plotting.trim import trim_sweep

        trim_sweep(result, args.plot)
    return 1 if result.failures else 0
