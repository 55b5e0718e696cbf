"""The ``airship-casadi`` command line. Each subcommand lives in its own module of this package
and exposes ``register(subparsers)``; errors from bad options end in a one-line message and
exit 2."""

from __future__ import annotations

import argparse
import importlib
import sys

from ..errors import AirshipError

__all__ = ["main", "build_parser", "SUBCOMMANDS"]

#: Subcommand modules, in the order ``--help`` lists them.
SUBCOMMANDS: tuple[str, ...] = (
    "figures",
    "simulate",
    "trim",
    "linearize",
    "modes",
    "demo",
    "ocp",
    "control",
)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="airship-casadi",
        description="Time-varying-mass airship dynamics (AIAA 2009-735) in CasADi. "
        "SI units; angles in degrees on the command line where labelled (deg).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point: parse, run the subcommand, turn library errors into one-line messages.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 on success, 1 for a partial result, 2 for an error.

    Examples
    --------
    >>> main(["demo", "--thrust", "10"])  # doctest: +ELLIPSIS
    AS500: state derivative at hover, altitude 20.0 m, T_main 10.0 N
      dx/dt =  0.000000e+00
    ...
    0
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except KeyboardInterrupt:
        print(f"airship-casadi {args.command}: interrupted", file=sys.stderr)
        return 130
    except (AirshipError, ValueError, OSError) as exc:
        print(f"airship-casadi {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
