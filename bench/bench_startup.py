"""Start-up of the command line: ``--help``, ``--version`` and a subcommand's ``--help`` against
the interpreter importing CasADi alone (what any answer cost when the package was imported before
argparse), how soon ``figures`` says something, and the whole commands the user waits for.

Each command runs as a fresh process (``python -m airship_casadi ...``), best of several repeats
(wall clock, spawn to exit; the CPU time of the process and its plot workers in the note).
Targets: ``airship-casadi --help`` <= 0.2 s; ``figures`` says what it does within 1 s;
``figures --out DIR`` <= 4 s, against the same run drawing its figures in its own process
(``reproduce(workers=0)``); ``ocp cruise --out DIR`` <= 1.5 s.

The CPU time of the subcommands' ``--help`` and of the imports of ``ocp cruise --out DIR
--no-plots`` (``-X importtime``, the main process) against the same command run after what the
plug-ins' loading imported before the package's plug-in declared its entries (:data:`_EAGER`:
the study jobs' registry and its process pools, the missions' problems). Run:
``python bench/bench_startup.py``.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import Row, cli

ROOT = Path(__file__).resolve().parents[1]
# as an installed package starts: with its bytecode cached (a cache of its own, outside the
# source tree, filled by the first of the repeats), also where the environment turned it off
ENV = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONPYCACHEPREFIX=str(ROOT / "bench/_cache/pyc"))
ENV.pop("PYTHONDONTWRITEBYTECODE", None)


def _wall(argv: list[str], repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, *argv], env=ENV, capture_output=True, timeout=120)
        best = min(best, time.perf_counter() - t0)
    return best


def _whole(argv: list[str], repeats: int) -> tuple[float, float]:
    """Best wall time (s) of ``python argv`` into a fresh output folder, and the CPU time (s,
    user + system of the process and its children) of that run."""
    best = (float("inf"), 0.0)
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            run = subprocess.run(
                [sys.executable, *argv, f"{tmp}/out"], env=ENV, capture_output=True, timeout=600
            )
            wall = time.perf_counter() - t0
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if run.returncode:
            raise RuntimeError(run.stderr.decode()[-2000:])
        cpu = sum(getattr(after, f) - getattr(before, f) for f in ("ru_utime", "ru_stime"))
        best = min(best, (wall, cpu))
    return best


_HERE_DRAWN = (
    "-c",
    "import sys; from airship_casadi.cases.paper import reproduce; "
    "reproduce(sys.argv[1], workers=0)",
)


def _commands(repeats: int) -> list[Row]:
    """``figures --out DIR`` (against its figures drawn in its own process) and ``ocp cruise
    --out DIR``, whole."""
    fig, fig_cpu = _whole(["-m", "airship_casadi", "figures", "--out"], repeats)
    here, here_cpu = _whole(list(_HERE_DRAWN), repeats)
    ocp, ocp_cpu = _whole(["-m", "airship_casadi", "ocp", "cruise", "--out"], repeats)
    load = os.getloadavg()[0]
    return [
        Row(
            "startup",
            "figures --out DIR (8 runs, 11 figures, the table)",
            "plot workers",
            fig,
            "drawn in the process",
            here,
            "s",
            "<= 4 s",
            fig <= 4.0,
            note=f"CPU {fig_cpu:.2f} s vs {here_cpu:.2f} s; load average {load:.1f}",
        ),
        Row(
            "startup",
            "ocp cruise --out DIR (solve, replays, plot, files)",
            "python -m airship_casadi",
            ocp,
            "–",
            None,
            "s",
            "<= 1.5 s",
            ocp <= 1.5,
            note=f"CPU {ocp_cpu:.2f} s; load average {load:.1f}",
        ),
    ]


#: What a command imported before it needed it: the package's plug-in importing the study jobs'
#: registry (and its process pools); ``ocp`` imported the missions' problems for every problem.
_EAGER = "import airship_casadi.parallel, airship_casadi.studies.jobs"
_MISSIONS = "; import airship_casadi.cases.mission_problems"
_RUN = "; import sys; from airship_casadi.cli import entry; sys.argv[1:] = {argv!r}; entry()"


def _cpu(argv: list[str], repeats: int) -> float:
    """Least CPU time (s, user + system) of ``python argv`` over ``repeats`` runs."""
    best = float("inf")
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run([sys.executable, *argv], env=ENV, capture_output=True, timeout=120)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        best = min(
            best, sum(getattr(after, f) - getattr(before, f) for f in ("ru_utime", "ru_stime"))
        )
    return best


def _import_time(argv: list[str], repeats: int) -> float:
    """Least total import time (s) of the main process of ``python -X importtime argv`` (the
    top-level imports' cumulative times)."""
    best = float("inf")
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            run = subprocess.run(
                [sys.executable, "-X", "importtime", *[a.replace("DIR", tmp) for a in argv]],
                env=ENV,
                capture_output=True,
                text=True,
                timeout=600,
            )
        lines = [ln.split("|") for ln in run.stderr.splitlines() if ln.startswith("import time:")]
        total = sum(int(c) for _, c, name in lines[1:] if not name.startswith("  "))
        best = min(best, total * 1e-6)
    return best


def _imports(repeats: int) -> list[Row]:
    """The CPU time of each ``--help`` and the import time of ``ocp cruise``, against the same
    run after the imports that were eager (:data:`_EAGER`)."""
    load = os.getloadavg()[0]
    rows = []
    for argv in (["ocp", "cruise", "--help"], ["study", "--help"], ["control", "nmpc", "--help"]):
        now = _cpu(["-c", _RUN.format(argv=argv).lstrip("; ")], repeats)
        eager = _cpu(["-c", _EAGER + _RUN.format(argv=argv)], repeats)
        rows.append(
            Row(
                "startup",
                f"CPU of airship-casadi {' '.join(argv)}",
                "plug-ins declared, entry points read",
                now,
                "with the eager plug-in imports",
                eager,
                "s",
                note=f"best of {repeats}; load average {load:.1f}",
            )
        )
    cruise = ["ocp", "cruise", "--out", "DIR/o", "--no-plots"]
    now = _import_time(["-c", _RUN.format(argv=cruise).lstrip("; ")], repeats)
    eager = _import_time(["-c", _EAGER + _MISSIONS + _RUN.format(argv=cruise)], repeats)
    rows.append(
        Row(
            "startup",
            "imports of ocp cruise --out DIR --no-plots (main process, -X importtime)",
            "what it uses",
            now,
            "with the eager imports",
            eager,
            "s",
            note=f"best of {repeats}; load average {load:.1f}",
        )
    )
    return rows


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
    return rows + _imports(repeats) + _commands(1 if quick else 2)


def main() -> None:
    cli(run, __doc__, "fewer repeats")


if __name__ == "__main__":
    main()
