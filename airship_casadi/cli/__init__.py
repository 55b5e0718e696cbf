"""The ``airship-casadi`` command line. Each subcommand lives in its own module of this package
and exposes ``register(subparsers)``; errors from bad options end in a one-line message and
exit 2."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import signal
import sys
import threading
import warnings

from ..errors import AirshipError
from ..version import __version__
from .options import one_line_errors, record_given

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
    "study",
    "identify",
)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every subcommand registered."""
    parser = one_line_errors(
        argparse.ArgumentParser(
            prog="airship-casadi",
            description="Time-varying-mass airship dynamics (AIAA 2009-735) in CasADi. "
            "SI units; angles in degrees on the command line where labelled (deg).",
        )
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    for subparser in sub.choices.values():
        record_given(subparser)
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
    with _interrupts() as interrupted, _one_line_warnings(args.command):
        try:
            return int(args.run(args) or 0)
        except BaseException as exc:
            # An interrupt inside CasADi's C code can surface as another exception (a failed
            # Ipopt status, a None result, a SystemError): once Ctrl-C was pressed, it is an
            # interrupt, whatever it looks like.
            if interrupted.is_set() or isinstance(exc, KeyboardInterrupt):
                print(f"airship-casadi {args.command}: interrupted", file=sys.stderr)
                return 130
            if isinstance(exc, (AirshipError, ValueError, OSError)):
                print(f"airship-casadi {args.command}: error: {exc}", file=sys.stderr)
                return 2
            raise


@contextlib.contextmanager
def _interrupts():
    """SIGINT sets a flag (then raises KeyboardInterrupt as usual) for the duration of a command;
    the previous handler is restored afterwards. Only in the main thread (signals go there)."""
    flag = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum, frame):
        flag.set()
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def _one_line_warnings(command: str):
    """Warnings of the library as one line each on stderr (``airship-casadi CMD: warning: …``),
    without the source line Python prints by default."""

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"airship-casadi {command}: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
