"""``airship-casadi modes``: eigenvalues, frequencies, damping, time constants and mode names at
trim points (one or a fuel sweep), with a root-locus plot."""

from __future__ import annotations

import argparse

from . import SUBCOMMANDS
from .options import PLOT_SUFFIXES, codegen_switch, one_line_errors, output_file
from .trim import add_trim_arguments, trims_from_args, wind_from_args

__all__ = ["register", "run"]


def register(sub) -> None:
    p = one_line_errors(
        sub.add_parser(
            "modes",
            usage="airship-casadi modes [options]",
            help=SUBCOMMANDS["modes"],
            description="Modes of the rigid-body motion (position, heading and fuel dropped) "
            "of the time-varying model linearised at each trim point.",
        )
    )
    add_trim_arguments(p)
    p.add_argument(
        "--json", action="store_true", help="print the mode table as JSON records (SI units)"
    )
    p.add_argument(
        "--plot",
        type=output_file(*PLOT_SUFFIXES, optional_suffix=True),
        default=None,
        metavar="FILE.png",
        help="root-locus style plot vs fuel fraction",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import json

    from ..linearize import Linearizer, linearize_trims
    from ..model import AirshipModel
    from ..modes import format_table, mode_table

    params, result = trims_from_args(args)
    if not result.results:
        return 1
    lin = Linearizer(AirshipModel(params), codegen=codegen_switch(args), wind=wind_from_args(args))
    lm = linearize_trims(result.results, lin).reduce(("position", "heading", "fuel"))
    rows = mode_table(lm)
    print(json.dumps(rows, indent=1) if args.json else format_table(rows))
    if args.plot:
        from ..plotting.modes import root_locus

        root_locus(lm, args.plot)
    return 1 if result.failures else 0
