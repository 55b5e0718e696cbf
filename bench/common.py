"""Shared pieces of the benchmark scripts: timing, result rows, machine description, tables."""

from __future__ import annotations

import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if REPO not in sys.path:
    sys.path.insert(0, REPO)


def best_time(fn: Callable[[], object], repeat: int = 5, number: int = 1) -> float:
    """Best wall time (s) of ``number`` calls of ``fn`` over ``repeat`` rounds, per call (after one
    warm-up)."""
    fn()
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


@dataclass
class Row:
    """One benchmark line: the project's figure beside the baseline's, measured in the same run.

    ``project`` and ``baseline`` are in ``unit`` (smaller is better);
    ``ratio = baseline / project``. ``target`` is a human-readable target (e.g. ">= 100x" or "<= 1
    us"), ``met`` whether it holds.
    """

    group: str
    name: str
    project_label: str
    project: float
    baseline_label: str
    baseline: float | None
    unit: str
    target: str = ""
    met: bool | None = None
    note: str = ""

    @property
    def ratio(self) -> float | None:
        return None if self.baseline is None or self.project <= 0 else self.baseline / self.project


def fmt(v: float | None) -> str:
    if v is None:
        return "–"
    if v == 0:
        return "0"
    a = abs(v)
    if a >= 1000:
        return f"{v:,.0f}"
    if a >= 10:
        return f"{v:.1f}"
    if a >= 0.01:
        return f"{v:.3f}"
    return f"{v:.3g}"


def rows_table(rows: list[Row]) -> str:
    """Markdown table of rows."""
    out = [
        "| benchmark | project | value | baseline | value | unit | ratio | target | met |",
        "|---|---|---:|---|---:|---|---:|---|---|",
    ]
    for r in rows:
        ratio = (
            f"{r.ratio:,.0f}x"
            if r.ratio is not None and r.ratio >= 10
            else (f"{r.ratio:.2f}x" if r.ratio is not None else "–")
        )
        met = "" if r.met is None else ("yes" if r.met else "**no**")
        name = (r.name + (f" ({r.note})" if r.note else "")).replace("|", "/")
        out.append(
            f"| {name} | {r.project_label} | {fmt(r.project)} | {r.baseline_label} | "
            f"{fmt(r.baseline)} | {r.unit} | {ratio} | {r.target} | {met} |"
        )
    return "\n".join(out)


def machine_info() -> dict[str, str]:
    """Machine, Python and library versions, and the BLAS set-up NumPy runs with."""
    import casadi
    import scipy

    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    info = {
        "machine": f"{platform.machine()}, {cpu}, {os.cpu_count()} cores, {platform.system()} "
        f"{platform.release()}",
        "python": sys.version.split()[0],
        "casadi": casadi.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE", "(unset)"),
        "OPENBLAS_L2_SIZE": os.environ.get("OPENBLAS_L2_SIZE", "(unset)"),
    }
    try:
        from threadpoolctl import threadpool_info

        blas = [
            f"{d.get('internal_api')} {d.get('version')} kernel {d.get('architecture')}, "
            f"{d.get('num_threads')} threads"
            for d in threadpool_info()
            if d.get("user_api") == "blas"
        ]
        info["blas (threadpoolctl)"] = "; ".join(blas) or "none found"
    except ImportError:
        info["blas (threadpoolctl)"] = "threadpoolctl not installed (pip install '.[bench]')"
    try:
        import subprocess

        from airship_casadi.codegen import find_compiler

        cc = find_compiler()
        info["C compiler"] = (
            subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
            if cc
            else "none"
        )
    except (OSError, IndexError):
        info["C compiler"] = "unknown"
    try:
        load = os.getloadavg()
        info["load average at start"] = f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"
    except OSError:
        pass
    return info


def normal_case(model, duration: float = 5000.0):
    """The paper's Normal case: 20 N main thrust from level hover at 20 m, full tank, no wind."""
    x0 = model.hover_state(20.0)
    u = model.controls(T_main=20.0)
    return x0, u, np.zeros(model.nw), duration


def cli(
    run: Callable[[bool], list],
    description: str,
    quick_help: str,
    extra: Callable[[], str] | None = None,
) -> None:
    """The command line of one benchmark script: ``--quick`` (``quick_help``), then the table of
    ``run(quick)`` (and ``extra()``, if given) printed as Markdown."""
    import argparse

    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--quick", action="store_true", help=quick_help)
    print(rows_table(run(ap.parse_args().quick)))
    if extra is not None:
        print(extra())
