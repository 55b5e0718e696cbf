"""The two commands a user waits for, whole and phase by phase: ``airship-casadi figures --out
DIR`` and ``airship-casadi ocp cruise --out DIR``.

Each round runs the command as a fresh process (``python -m airship_casadi ...``, wall clock from
spawn to exit, CPU time of the process and its plot workers), then once more under a phase timer:
a child process that imports what the command imports (timed), wraps the functions of each phase
(wall time of every call, summed per phase; the plot workers, forked from it, time their drawing
and saving into a shared file) and runs the command's ``main``. The phases of a command sum to
less than its wall time where they overlap (the workers draw while the main process simulates or
solves); "rest" is the main process's time outside every phase (argument parsing, file writes,
waiting for the workers). The timed child imports the command's modules before its ``main``
(to time them): the plot workers fork after them there, while the command itself forks its
workers earlier (``ocp``: once NumPy and CasADi are imported); the whole-command rounds time
that.

Run the rounds from a folder without an ``airship_casadi`` package in it: ``python -m`` puts
the working directory first on ``sys.path`` (``run`` starts the command in this file's folder).

Targets: ``figures --out DIR`` <= 4 s, ``ocp cruise --out DIR`` <= 1.5 s wall. Run:
``python bench/bench_commands.py [--quick]`` (3 rounds, 1 with ``--quick``); the phase table is
printed, the rows go to ``bench/results.md`` through ``bench/run_all.py``.
"""

from __future__ import annotations

import functools
import importlib
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# as an installed package starts: its bytecode cached (a cache of its own, outside the source tree)
ENV = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONPYCACHEPREFIX=str(ROOT / "bench/_cache/pyc"))
ENV.pop("PYTHONDONTWRITEBYTECODE", None)

#: The commands (after ``airship-casadi``; the output folder is appended), what they import
#: before their work starts, and their phases: label -> "module:qualified.name" of the
#: functions timed (every reference to one in the package's loaded modules is replaced).
COMMANDS = {
    "figures": {
        "argv": ["figures", "--out"],
        "imports": [
            "airship_casadi.cli",
            "airship_casadi.cli.figures",
            "airship_casadi.cases.paper",
        ],
        "phases": {
            "build the models (8 cases)": ["airship_casadi.cases.scenarios:scenario"],
            "simulate the 8 cases": ["airship_casadi.cases.scenarios:Scenario.run"],
            "  of which: channels (winds, outputs)": [
                "airship_casadi.simulation:Simulator._trajectory"
            ],
            "comparison table": [
                "airship_casadi.cases.paper:comparison",
                "airship_casadi.cases.paper:write_table",
            ],
            "wait for the figures": ["airship_casadi.cases.paper:_collect"],
            "draw (workers)": ["airship_casadi.plotting.paper:draw_all"],
            "  of which: save (render + PNG)": ["airship_casadi.plotting:save"],
            "Matplotlib import (workers)": ["airship_casadi.plotting.render:_prepare"],
        },
    },
    "ocp cruise": {
        "argv": ["ocp", "cruise", "--out"],
        "imports": [
            "airship_casadi.cli",
            "airship_casadi.cli.ocp",
            "airship_casadi.cases.problems",
            "airship_casadi.ocp.replay",
            "airship_casadi.plotting.render",
        ],
        "phases": {
            "build the problem": [
                "airship_casadi.cases.problems:normal_model",
                "airship_casadi.cases.problems:steady_start",
                "airship_casadi.cases.problems:cruise",
                "airship_casadi.cases.problems:reference_guess",
            ],
            "build the solver": ["airship_casadi.ocp.problem:OptimalControlProblem.solver"],
            "solve": ["airship_casadi.ocp.solver:OcpSolver.solve"],
            "replay check of the plan": ["airship_casadi.ocp.replay:check"],
            "replay with the controls held": ["airship_casadi.ocp.replay:replay"],
            "make the figure ahead (worker)": ["airship_casadi.plotting.ocp:prepare_plan_figure"],
            "draw (worker)": ["airship_casadi.plotting.ocp:plan_vs_uncompensated"],
            "  of which: save (render + PNG)": ["airship_casadi.plotting:save"],
            "Matplotlib import (worker)": ["airship_casadi.plotting.render:_prepare"],
        },
    },
}


# ----------------------------------------------------------------------------- the child
def _resolve(path: str):
    module, _, qual = path.partition(":")
    owner = importlib.import_module(module)
    *parents, name = qual.split(".")
    for p in parents:
        owner = getattr(owner, p)
    return owner, name


_ACTIVE = [0]  # phases under way in this process (a phase called inside another is not counted)


def _wrap(path: str, label: str, log: Path) -> None:
    """Time every call of the function at ``path`` under ``label``, appending ``pid label
    seconds`` to ``log`` (plot workers inherit the wrapper when forked)."""
    owner, name = _resolve(path)
    original = owner.__dict__[name] if isinstance(owner, type) else getattr(owner, name)

    part = label.startswith(" ")  # an "of which" part of the phase it is called in

    @functools.wraps(original)
    def timed(*args, **kwargs):
        nested = _ACTIVE[0] > 0 and not part  # inside another phase: counted there
        _ACTIVE[0] += not part
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            return original(*args, **kwargs)
        finally:
            _ACTIVE[0] -= not part
            if not nested:
                wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                with log.open("a") as fh:
                    fh.write(f"{os.getpid()}\t{label}\t{wall}\t{cpu}\n")

    setattr(owner, name, timed)
    if isinstance(owner, type):
        return
    for mod in list(sys.modules.values()):  # the references imported by name
        if getattr(mod, "__name__", "").startswith("airship_casadi") and mod is not owner:
            for attr, value in list(vars(mod).items()):
                if value is original:
                    setattr(mod, attr, timed)


def _install(command: str, log: Path) -> None:
    """Time the phases of ``command`` in this process (and in the workers forked from it)."""
    for label, targets in COMMANDS[command]["phases"].items():
        for target in targets:
            _wrap(target, label, log)


def child(command: str, out: str, log: str, spawned: str) -> int:
    """Run ``command`` into ``out`` with its phases timed into ``log`` (``spawned``: the time
    the process was started, ``time.time()``)."""
    started, cpu0 = time.time() - float(spawned), time.process_time()
    spec = COMMANDS[command]
    t0 = time.perf_counter()
    for module in spec["imports"]:
        importlib.import_module(module)
    imports = time.perf_counter() - t0
    path = Path(log)
    with path.open("a") as fh:
        fh.write(f"{os.getpid()}\tinterpreter start-up\t{started}\t{cpu0}\n")
        fh.write(f"{os.getpid()}\timports\t{imports}\t{time.process_time() - cpu0}\n")
    _install(command, path)  # the plot workers, forked from this process, inherit the wrappers
    from airship_casadi.cli import main

    with open(os.devnull, "w") as null:
        sys.stdout = null
        status = main([*spec["argv"], out])
    cpu = time.process_time()
    with path.open("a") as fh:
        fh.write(f"{os.getpid()}\tmain process total\t{time.time() - float(spawned)}\t{cpu}\n")
    return status


# ----------------------------------------------------------------------------- the parent
def tree(argv: list[str]) -> int:
    """Run ``argv`` and print its wall time (until it exits) and the CPU time (s) of it and of
    every process it started, the plot workers included: this process adopts the
    orphans (a child subreaper, Linux) and waits for all of them."""
    import ctypes

    ctypes.CDLL(None).prctl(36, 1)  # PR_SET_CHILD_SUBREAPER
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=Path(__file__).parent
    )
    _, err = proc.communicate(timeout=600)
    wall = time.perf_counter() - t0
    while True:  # the plot workers, once the command is gone
        try:
            os.wait()
        except ChildProcessError:
            break
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode:
        sys.stderr.write(err.decode()[-2000:])
    print(json.dumps({"wall": wall, "cpu": usage.ru_utime + usage.ru_stime}))
    return proc.returncode


def _whole(command: str) -> tuple[float, float]:
    """Wall time (s) of the command as the user runs it, and the CPU time (s) of all its
    processes."""
    with tempfile.TemporaryDirectory() as tmp:
        argv = [sys.executable, "-m", "airship_casadi", *COMMANDS[command]["argv"], f"{tmp}/out"]
        run = subprocess.run(
            [sys.executable, __file__, "--tree", *argv], env=ENV, capture_output=True, timeout=660
        )
    if run.returncode:
        raise RuntimeError(run.stderr.decode()[-2000:])
    times = json.loads(run.stdout)
    return times["wall"], times["cpu"]


def _phases(command: str) -> dict[str, tuple[float, float]]:
    """Wall and CPU seconds per phase of one timed run (summed over calls and processes)."""
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "phases.tsv"
        code = "import sys; from bench.bench_commands import child; sys.exit(child(*sys.argv[1:]))"
        argv = ["-c", code, command, f"{tmp}/out", str(log), repr(time.time())]
        run = subprocess.run(
            [sys.executable, *argv],
            env=ENV,
            capture_output=True,
            timeout=600,
            cwd=Path(__file__).parent,
        )
        if run.returncode:
            raise RuntimeError(run.stderr.decode()[-2000:])
        rows = [line.split("\t") for line in log.read_text().splitlines()]
    main_pid = next(pid for pid, label, *_ in rows if label == "imports")
    totals: dict[str, tuple[float, float]] = {}
    own = [0.0, 0.0]  # the main process's own phases (not the workers', not the parts)
    for pid, label, wall, cpu in rows:
        w, c = totals.get(label, (0.0, 0.0))
        totals[label] = (w + float(wall), c + float(cpu))
        if pid == main_pid and not label.startswith(" ") and label != "main process total":
            own[0] += float(wall)
            own[1] += float(cpu)
    w, c = totals["main process total"]
    totals["rest (main process)"] = (w - own[0], c - own[1])
    return totals


def measure(command: str, rounds: int) -> dict:
    """``rounds`` whole runs and ``rounds`` timed runs of ``command``: the walls and CPU times
    (s), the median wall and CPU time of each phase and the load average."""
    walls, cpus, phases = [], [], []
    load = os.getloadavg()[0]
    for _ in range(rounds):
        wall, cpu = _whole(command)
        walls.append(wall)
        cpus.append(cpu)
        phases.append(_phases(command))
    first = [
        "interpreter start-up",
        "imports",
        *COMMANDS[command]["phases"],
    ]
    labels = dict.fromkeys([*first, "rest (main process)", "main process total"])
    return {
        "walls": walls,
        "cpus": cpus,
        "phases": {
            k: tuple(statistics.median(p.get(k, (0.0, 0.0))[i] for p in phases) for i in (0, 1))
            for k in labels
        },
        "load": (load + os.getloadavg()[0]) / 2,
    }


#: Wall-time targets (s) of the whole commands.
TARGETS = {"figures": 4.0, "ocp cruise": 1.5}


def table(command: str, m: dict) -> str:
    """The phases of ``command`` measured by :func:`measure`, as Markdown."""
    lines = [
        f"`airship-casadi {command} --out DIR`: wall "
        + ", ".join(f"{w:.2f}" for w in m["walls"])
        + f" s (CPU with the workers {', '.join(f'{c:.2f}' for c in m['cpus'])} s), load "
        f"average {m['load']:.1f}; phases under the timer (median of {len(m['walls'])}):",
        "",
        "| phase | wall s | CPU s |",
        "|---|---:|---:|",
    ]
    lines += [f"| {k} | {w:.3f} | {c:.3f} |" for k, (w, c) in m["phases"].items()]
    return "\n".join(lines)


_TABLES: list[str] = []  # the phase tables of the last run()


def EXTRA_MARKDOWN() -> str:  # the name bench/run_all.py looks for
    """The phase tables of the commands measured by :func:`run`."""
    return "\n\n".join(_TABLES)


def run(quick: bool = False) -> list:
    from common import Row

    rows = []
    for command, target in TARGETS.items():
        m = measure(command, 1 if quick else 3)
        _TABLES.append(table(command, m))
        best = min(m["walls"])
        top = sorted(
            (c, k)
            for k, (_, c) in m["phases"].items()
            if not k.startswith(" ") and "total" not in k
        )[::-1][:3]
        rows.append(
            Row(
                "commands",
                f"{command} --out DIR",
                "python -m airship_casadi",
                best,
                "–",
                None,
                "s",
                f"<= {target:g} s",
                best <= target,
                note=f"CPU {min(m['cpus']):.2f} s; load average {m['load']:.1f}; most CPU: "
                + ", ".join(f"{k} {c:.2f} s" for c, k in top),
            )
        )
    return rows


def main() -> None:
    from common import cli

    cli(run, __doc__, "one round", EXTRA_MARKDOWN)


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--tree":
        sys.exit(tree(sys.argv[2:]))
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    main()
