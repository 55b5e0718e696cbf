"""The command line run in the test's own process (no interpreter start, no re-import): what a
subprocess test checks of a command's exit code and output, seconds faster. The true subprocess
tests (start-up, entry point, Ctrl-C, plug-ins in a fresh process) stay subprocesses."""

from __future__ import annotations

from types import SimpleNamespace


def run_cli(capsys, *argv: str) -> SimpleNamespace:
    """``airship-casadi ARGV`` through :func:`airship_casadi.cli.main` with ``capsys`` capturing:
    ``returncode`` (argparse's exits included), ``stdout``, ``stderr`` of this run only."""
    from airship_casadi.cli import main

    capsys.readouterr()
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return SimpleNamespace(returncode=code, stdout=out, stderr=err)
