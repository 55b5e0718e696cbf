"""Start-up of the command line: ``--help``, ``--version`` and a subcommand's ``--help`` against
the interpreter importing CasADi alone (what any answer cost when the package was imported before
argparse), and how soon ``figures`` says something.

Each command runs as a fresh process (``python -m airship_casadi ...``), best of several repeats
(wall clock, spawn to exit). Target (issue 23): ``airship-casadi --help`` <= 0.2 s; ``figures``
says what it does within 1 s. Run: ``python bench/bench_startup.py``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import Row, cli

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(ROOT))


def _wall(argv: list[str], repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, *argv], env=ENV, capture_output=True, timeout=120)
        best = min(best, time.perf_counter() - t0)
    return best


def _first_line(repeats: int) -> float:
    """Seconds from spawning ``figures`` to its first line on stderr (then it is stopped)."""
    best = float("inf")
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            proc = subprocess.Popen(
                [sys.executable, "-m", "airship_casadi", "figures", "--out", f"{tmp}/f"],
                env=ENV,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
            )
            try:
                proc.stderr.readline()
                best = min(best, time.perf_counter() - t0)
            finally:
                proc.kill()
                proc.wait()
    return best


def run(quick: bool = False) -> list[Row]:
    repeats = 3 if quick else 7
    bare = _wall(["-c", "pass"], repeats)
    casadi = _wall(["-c", "import casadi"], repeats)
    rows = []
    for argv, target in (
        (["--help"], 0.2),
        (["--version"], 0.2),
        (["study", "--help"], 0.2),
        (["control", "nmpc", "--help"], 0.2),
    ):
        t = _wall(["-m", "airship_casadi", *argv], repeats)
        rows.append(
            Row(
                "startup",
                f"airship-casadi {' '.join(argv)}",
                "python -m airship_casadi",
                t,
                "python -c 'import casadi'",
                casadi,
                "s",
                f"<= {target:g} s",
                t <= target,
                note=f"the interpreter alone {bare:.3f} s",
            )
        )
    first = _first_line(repeats)
    rows.append(
        Row(
            "startup",
            "figures: first line on stderr",
            "python -m airship_casadi figures",
            first,
            "–",
            None,
            "s",
            "<= 1 s",
            first <= 1.0,
        )
    )
    return rows


def main() -> None:
    cli(run, __doc__, "fewer repeats")


if __name__ == "__main__":
    main()
