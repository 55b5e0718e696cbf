"""Ctrl-C never leaves a half-written output and is reported as one line, exit status 130.

Each command is started as a process and sent SIGINT at several moments; afterwards its outputs
are either the old ones, untouched, or the complete new ones, never a mix or a truncated file."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from airship_casadi.outputs import read_manifest
from airship_casadi.trajectory import load_trajectory

ROOT = Path(__file__).resolve().parents[1]


def _interrupted(argv: list[str], after: float) -> subprocess.CompletedProcess:
    """Run the CLI with ``argv`` and send it SIGINT ``after`` s later (if still running)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "airship_casadi", *argv],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(after)
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=300)
    return subprocess.CompletedProcess(argv, proc.returncode, out, err)


def _check_interrupt_report(run: subprocess.CompletedProcess) -> None:
    if run.returncode == 130:
        lines = [ln for ln in run.stderr.splitlines() if ln.strip()]
        assert lines[-1].endswith(": interrupted"), run.stderr
        assert "Traceback" not in run.stderr and "Ipopt status" not in run.stderr
    else:
        # it finished before the signal, or the signal came while the interpreter was exiting
        # after the work was done (then Python dies of SIGINT, -2, with every output in place)
        assert run.returncode in (0, -signal.SIGINT), run.stderr


@pytest.fixture(scope="module")
def old_figures(tmp_path_factory):
    out = tmp_path_factory.mktemp("figs") / "figures"
    run = subprocess.run(
        [sys.executable, "-m", "airship_casadi", "figures", "--out", str(out), "--dt", "20"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    return out


@pytest.mark.parametrize("after", [0.8, 2.5, 4.0])
def test_interrupted_figures_leave_the_old_set_or_a_complete_new_one(old_figures, after, tmp_path):
    target = tmp_path / "figures"
    subprocess.run(["cp", "-a", str(old_figures), str(target)], check=True)
    old = read_manifest(target)
    run = _interrupted(["figures", "--out", str(target), "--dt", "10"], after)
    _check_interrupt_report(run)
    now = read_manifest(target)  # raises if the folder is a mix or incomplete
    if run.returncode == 130:
        assert now == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figures"]  # no staging left behind


@pytest.mark.parametrize("after", [1.0, 2.0])
def test_interrupted_csv_keeps_the_old_file(tmp_path, after):
    target = tmp_path / "big.csv"
    first = subprocess.run(
        [
            sys.executable,
            "-m",
            "airship_casadi",
            "simulate",
            "--duration",
            "20",
            "--out",
            str(target),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert first.returncode == 0, first.stderr
    before = target.read_bytes()
    run = _interrupted(
        ["simulate", "--duration", "5000", "--dt", "0.05", "--out", str(target)], after
    )
    _check_interrupt_report(run)
    if run.returncode == 130:
        assert target.read_bytes() == before
    assert len(load_trajectory(target)) > 0
    assert [p.name for p in tmp_path.iterdir()] == ["big.csv"]


def test_interrupt_inside_the_integrator_is_not_reported_as_a_failure(tmp_path):
    """The issue's reproduction: SIGINT during a long CVODES run of a scenario."""
    for after in (1.0, 2.0):
        run = _interrupted(
            ["simulate", "--scenario", "thrust", "--dt", "0.01", "--out", str(tmp_path / "s.csv")],
            after,
        )
        _check_interrupt_report(run)
        assert "AttributeError" not in run.stderr and "SystemError" not in run.stderr


@pytest.mark.skipif(os.name != "posix", reason="POSIX signals")
def test_interrupted_parallel_trim_sweep_is_one_line(tmp_path):
    run = _interrupted(["trim", "--sweep", "4000", "--T-main", "20"], 1.5)
    _check_interrupt_report(run)
