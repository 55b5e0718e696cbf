"""``airship-casadi figures``: regenerate the paper's Figs. 2–12 and the comparison table."""

from __future__ import annotations

import argparse
import sys

from . import SUBCOMMANDS
from .options import (
    add_airship_arguments,
    add_codegen_argument,
    add_plots_argument,
    codegen_switch,
    one_line_errors,
    output_folder,
    params_from_args,
    positive,
)

__all__ = ["register", "run"]


def register(sub) -> None:
    p = one_line_errors(
        sub.add_parser(
            "figures",
            help=SUBCOMMANDS["figures"],
            description="Run the paper's scenarios (Sec. VI.B: thrust, elevator, gust; plus the "
            "tank-empty run), write Figs. 2-12 as PNG (angles in deg, time in s) and "
            "comparison.md / comparison.csv, and print the table.",
        )
    )
    p.add_argument(
        "--out", required=True, type=output_folder, help="output folder (replaced as a whole)"
    )
    p.add_argument(
        "--dt",
        type=positive,
        default=1.0,
        help="output step of the long runs (s), default 1; the gust window is always sampled at "
        "0.1 s",
    )
    add_plots_argument(p, "and print the comparison table")
    add_airship_arguments(p)
    add_codegen_argument(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    def say(message: str) -> None:
        print(f"airship-casadi figures: {message}", file=sys.stderr, flush=True)

    say(f"the paper's scenarios, then Figs. 2-12 and the comparison table into {args.out}")
    from ..cases.paper import FAILS, reproduce, table_markdown

    params = params_from_args(args)
    figures, checks, timings = reproduce(
        args.out,
        params=params,
        dt=args.dt,
        codegen=codegen_switch(args),
        plots=args.plots,
        progress=say,
    )
    print(table_markdown(checks))
    held = sum(c.verdict != FAILS for c in checks)
    drawn = f"{len(figures)} figures and " if args.plots else ""
    print(
        f"{drawn}comparison.md/.csv written to {args.out} "
        f"(simulation {timings['simulate']:.2f} s, figures {timings['figures']:.2f} s); "
        f"{held} of {len(checks)} statements hold at least partly",
        file=sys.stderr,
    )
    return 0
