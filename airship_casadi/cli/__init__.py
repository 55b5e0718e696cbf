"""The ``airship-casadi`` command line. Each subcommand lives in its own module of this package
and exposes ``register(subparsers)``; errors from bad options end in a one-line message and
exit 2.

``--plugin FILE`` (before the subcommand, repeatable) loads a plug-in file
(:func:`airship_casadi.registry.load_plugin`) before the subcommands' parsers are built, so that
their choices and help list what it registers; the file is also named in
``AIRSHIP_CASADI_PLUGINS`` for the processes the command starts (a study's workers)."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import sys
from collections.abc import Collection

from .. import interrupts

__all__ = ["main", "entry", "build_parser", "SUBCOMMANDS"]

#: Subcommand modules, in the order ``--help`` lists them, and their one-line help.
SUBCOMMANDS: dict[str, str] = {
    "figures": "regenerate Figs. 2-12 of the paper and the paper-vs-simulation table",
    "simulate": "simulate a scenario of the paper or given controls/wind and write CSV",
    "trim": "trim (steady flight) at a fuel fraction or over a fuel-fraction sweep",
    "linearize": "export linearised A/B/E matrices at trims, along a scenario or a trajectory",
    "modes": "modal analysis at trims (e.g. vs fuel fraction)",
    "demo": "evaluate the AS500 dynamics at hover with a given thrust",
    "ocp": "optimal control: plans that compensate CM drift (cruise), climb, reject a gust",
    "control": "closed-loop control of the cruise through the fuel burn (LQR, scheduled LQR, NMPC)",
    "study": "parameter study over a grid or a random sample (local processes or Dask)",
    "export": "export the airship for other tools (an FMU, a controller in C)",
    "identify": "fit model parameters to flight logs, with their uncertainty",
    "estimate": "estimate the state and the fuel burn of a recorded flight (EKF, UKF, MHE)",
}


def build_parser(commands: Collection[str] | None = None):
    """The top-level parser (an ``argparse.ArgumentParser``) with the subcommands registered.

    Parameters
    ----------
    commands : collection of str, optional
        The subcommands to build in full, with all their options (default: every one); the
        others get only their name and one-line help (:data:`SUBCOMMANDS`), which is all that
        ``--help`` lists. Building a subcommand imports its module, none of which imports
        CasADi, NumPy or matplotlib at the top: each imports what it needs inside its ``run``.
    """
    import argparse
    import importlib

    from ..version import __version__
    from .options import one_line_errors, record_given

    parser = one_line_errors(
        argparse.ArgumentParser(
            prog="airship-casadi",
            description="Time-varying-mass airship dynamics (AIAA 2009-735) in CasADi. "
            "SI units; angles in degrees on the command line where labelled (deg).",
        )
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument(
        "--plugin",
        action="append",
        default=[],
        metavar="FILE",
        help="a plug-in: a Python file that registers transcriptions, wind-field types, study "
        "jobs or controllers (docs/plugins.md); loaded first, repeatable, passed on to worker "
        "processes",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, summary in SUBCOMMANDS.items():
        if commands is None or name in commands:
            importlib.import_module(f"{__name__}.{name}").register(sub)
        else:
            sub.add_parser(name, help=summary, add_help=False)  # never parsed: listed only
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
        The exit status: 0 on success, 1 for a partial result, 2 for an error, 130 when
        interrupted (Ctrl-C: one line, no output replaced; :mod:`airship_casadi.interrupts`).

    Examples
    --------
    >>> main(["demo", "--thrust", "10"])  # doctest: +ELLIPSIS
    AS500: state derivative at hover, altitude 20.0 m, T_main 10.0 N
      dx/dt =  0.000000e+00
    ...
    0
    """
    with interrupts.handling() as interrupted:
        interrupts.ready("start")
        command = None
        try:
            interrupts.check()  # a SIGINT that was pending when the handler came
            files, named = _global(sys.argv[1:] if argv is None else argv)
            with _plugins(files):
                args = build_parser(named).parse_args(argv)
                command = args.command
                with _one_line_warnings(command), _without_interrupt_echoes():
                    status = int(args.run(args) or 0)
            interrupts.check()  # an interrupt CasADi swallowed after the last output
            return status
        except BaseException as exc:
            prog = f"airship-casadi {command}" if command else "airship-casadi"
            try:
                return _report(exc, prog, interrupted.is_set())
            except KeyboardInterrupt:  # Ctrl-C again, while reporting
                return _report(KeyboardInterrupt(), prog, True)


def _report(exc: BaseException, prog: str, interrupted: bool) -> int:
    """The one line and the exit status of a command that raised ``exc``; re-raises what is not
    an interrupt or a user error."""
    # An interrupt inside CasADi's C code can surface as another exception (a failed Ipopt
    # status, a None result, a SystemError): once Ctrl-C was pressed, it is an interrupt,
    # whatever it looks like.
    if interrupted or isinstance(exc, KeyboardInterrupt):
        interrupts.settle()
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    from ..errors import AirshipError

    if isinstance(exc, (AirshipError, ValueError, OSError)):
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    raise exc


def _global(argv: list[str]) -> tuple[list[str], set[str]]:
    """The ``--plugin`` files before the subcommand in ``argv``, and the subcommand ``argv``
    names (its first word that is neither an option nor a ``--plugin`` value; the other
    top-level options take no value), as a set of at most one name."""
    files: list[str] = []
    words = iter(argv)
    for word in words:
        if word == "--plugin":
            files.append(next(words, ""))
        elif word.startswith("--plugin="):
            files.append(word.partition("=")[2])
        elif not word.startswith("-"):
            return files, ({word} if word in SUBCOMMANDS else set())
    return files, set()


@contextlib.contextmanager
def _plugins(files: list[str]):
    """Load the plug-in ``files`` and name them in ``AIRSHIP_CASADI_PLUGINS`` (for the processes
    started in the block; the variable is restored after it). A plug-in that fails to load is
    an :class:`~airship_casadi.errors.InputError` naming it."""
    if not files:
        yield
        return
    from ..errors import InputError
    from ..registry import PLUGIN_VARIABLE, load_plugin

    for file in files:
        try:
            load_plugin(file)
        except InputError:
            raise
        except Exception as exc:
            raise InputError(f"--plugin {file}: {type(exc).__name__}: {exc}") from exc
    before = os.environ.get(PLUGIN_VARIABLE)
    paths = [os.path.abspath(f) for f in files]
    os.environ[PLUGIN_VARIABLE] = os.pathsep.join([*filter(None, [before]), *paths])
    try:
        yield
    finally:
        if before is None:
            del os.environ[PLUGIN_VARIABLE]
        else:
            os.environ[PLUGIN_VARIABLE] = before


def entry() -> None:
    """The process entry point (the ``airship-casadi`` script, ``python -m airship_casadi``):
    :func:`main` on ``sys.argv``, then exit with its status.

    After an interrupt the process ends with ``os._exit(130)`` once the streams are flushed and
    any worker processes it started are terminated: every output is already safe then (an
    interrupted set was never put in place, its staging folder is removed), and skipping the
    interpreter's finalisation avoids its two failure modes after an aborted evaluation —
    CasADi objects destroyed during shutdown (``Fatal Python error``, exit 134) and ``atexit``
    joins on pool workers that never return. After a normal run the interpreter exits as usual;
    a Ctrl-C during that shutdown is reported as an interrupt (one line, 130)."""
    status = main()
    if status == 130:
        _exit_now(130)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _late_interrupt)
    sys.exit(status)


def _late_interrupt(signum, frame) -> None:
    print("airship-casadi: interrupted", file=sys.stderr)
    _exit_now(130)


def _exit_now(status: int) -> None:
    """Flush the streams, terminate the worker processes started here, ``os._exit(status)``."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    mp = sys.modules.get("multiprocessing")
    if mp is not None:
        for child in mp.active_children():
            with contextlib.suppress(Exception):
                child.terminate()
    os._exit(status)


#: What CasADi and SUNDIALS write on stderr when an interrupt aborts an evaluation (the Python
#: stream is theirs too); dropped once Ctrl-C was pressed, so that the interrupt is one line.
_ECHOES = re.compile(r"KeyboardInterrupt|^At t = .* failed|^CasADi - .*(WARNING|ERROR)")


class _EchoFilter:
    """``sys.stderr`` for the duration of a command: written through as it is, except that once
    Ctrl-C was pressed whole lines are collected and CasADi's echoes of the interrupt
    (:data:`_ECHOES`) dropped."""

    def __init__(self, stream):
        self._stream, self._partial = stream, ""

    def write(self, text: str) -> int:
        if not interrupts.interrupted() and not self._partial:
            return self._stream.write(text)
        lines = (self._partial + text).split("\n")
        self._partial = lines.pop()
        for line in lines:
            if not _ECHOES.search(line):
                self._stream.write(line + "\n")
        return len(text)

    def flush(self) -> None:
        if self._partial and not interrupts.interrupted():
            self._stream.write(self._partial)
            self._partial = ""
        self._stream.flush()

    def __getattr__(self, name):
        return getattr(self._stream, name)


@contextlib.contextmanager
def _without_interrupt_echoes():
    """Install :class:`_EchoFilter` on ``sys.stderr`` for the block."""
    stream = sys.stderr
    sys.stderr = _EchoFilter(stream)
    try:
        yield
    finally:
        sys.stderr = stream


@contextlib.contextmanager
def _one_line_warnings(command: str):
    """Warnings of the library as one line each on stderr (``airship-casadi CMD: warning: …``),
    without the source line Python prints by default."""

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"airship-casadi {command}: warning: {message}", file=sys.stderr)

    import warnings

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


if __name__ == "__main__":  # pragma: no cover
    entry()
