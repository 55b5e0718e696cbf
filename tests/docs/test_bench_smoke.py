"""The benchmark runner works end to end (a smoke run: it reports; its numbers are never
asserted). The runner itself (machine header, one table per benchmark, a raising benchmark
reported, not fatal) is checked fast on two tiny benchmark modules; the run of a real benchmark
is slow (seconds of trims)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

TINY = """from common import Row


def run(quick=False):
    return [Row("tiny", "one sum", "sum", 0.5, "loop", 2.0, "s", "<= 1 s", True)]
"""


def test_run_all_writes_the_machine_and_a_table_per_benchmark(tmp_path, monkeypatch):
    """The runner in this process on two benchmark modules written here: the machine's header,
    each benchmark's table under its title, and a benchmark that raises reported as such."""
    (tmp_path / "bench_tiny.py").write_text(TINY)
    (tmp_path / "bench_broken.py").write_text("def run(quick=False):\n    raise RuntimeError\n")
    monkeypatch.setattr(sys, "path", [str(tmp_path), *sys.path])  # restored after the test
    monkeypatch.syspath_prepend(str(ROOT / "bench"))
    import run_all

    tiny = (("bench_tiny", "A tiny benchmark"), ("bench_broken", "A broken benchmark"))
    monkeypatch.setattr(run_all, "BENCHMARKS", tiny)
    out = tmp_path / "results.md"
    assert run_all.main(["--quick", "--out", str(out)]) == 0
    text = out.read_text()
    for needle in (
        "Written by `python bench/run_all.py --quick`",
        "**casadi**",
        "**OPENBLAS_CORETYPE**",
        "## A tiny benchmark",
        "| benchmark | project | value | baseline |",
        "| one sum | sum |",
        "## A broken benchmark",
        "Benchmark raised",
    ):
        assert needle in text, needle
    assert text.index("## A tiny benchmark") < text.index("## A broken benchmark")


@pytest.mark.slow  # the runner is checked fast above; this runs a real benchmark (trims)
def test_run_all_writes_results_with_machine_and_tables(tmp_path):
    out = tmp_path / "results.md"
    run = subprocess.run(
        [
            sys.executable,
            str(ROOT / "bench" / "run_all.py"),
            "--quick",
            "--only",
            "trim",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    text = out.read_text()
    for needle in (
        "**casadi**",
        "**OPENBLAS_CORETYPE**",
        "## Trim versus fuel fraction",
        "| benchmark | project | value | baseline |",
        "trim.sweep (newton)",
        "scipy root on NumPy",
    ):
        assert needle in text, needle
    assert "Benchmark raised" not in text


def test_run_all_rejects_unknown_benchmark(tmp_path):
    run = subprocess.run(
        [
            sys.executable,
            str(ROOT / "bench" / "run_all.py"),
            "--only",
            "nonsense",
            "--out",
            str(tmp_path / "r.md"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 2 and "unknown benchmark(s) ['nonsense']" in run.stderr
    assert not (tmp_path / "r.md").exists()
