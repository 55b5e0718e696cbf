"""The benchmark runner works end to end (a smoke run: it reports; its numbers are never
asserted)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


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
