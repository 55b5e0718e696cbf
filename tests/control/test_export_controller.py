"""The controllers exported as C (``airship_casadi.control.c_export``): the C closed loop flies
the same commands as the Python loop, with no allocation in the step and libm only."""

from __future__ import annotations

import dataclasses
import subprocess

import numpy as np
import pytest

from airship_casadi.cases.cruise import cruise_task
from airship_casadi.cases.level_flight import level_flight_task
from airship_casadi.cli import export as cli_export
from airship_casadi.codegen import find_compiler
from airship_casadi.control import run_closed_loop, scheduled_lqr
from airship_casadi.control.c_export import (
    CONTROLLER_KINDS,
    PLANT_STEP,
    export_controller,
    plant_integrator,
)
from airship_casadi.control.rti import RTI
from airship_casadi.errors import InputError

needs_cc = pytest.mark.skipif(find_compiler() is None, reason="no C compiler")
ALLOCATORS = {"malloc", "calloc", "realloc", "free"}
LIBM = {
    "atan2",
    "cos",
    "sin",
    "sincos",
    "sqrt",
    "tan",
    "fmin",
    "fmax",
    "exp",
    "log",
    "pow",
    "fabs",
    "tanh",
    "asin",
    "acos",
    "atan",
}


#: The compiled plant objects of this module's builds, by source and flags: every export of
#: the same model writes the same ``airship_plant.c``, compiled once (its object copied in,
#: newer than the source, so that ``make`` keeps it).
_PLANTS: dict[tuple[str, str], bytes] = {}


def _build(folder, cflags: str | None = None):
    """``make`` in ``folder`` (with ``CFLAGS`` if given), the plant's object reused."""
    flags = [f"CFLAGS={cflags}"] if cflags else []
    key = ((folder / "airship_plant.c").read_text(), cflags or "")
    if key in _PLANTS:
        (folder / "airship_plant.o").write_bytes(_PLANTS[key])
    run = subprocess.run(
        ["make", "-s", *flags], cwd=folder, capture_output=True, text=True, timeout=600
    )
    assert run.returncode == 0, run.stderr
    _PLANTS[key] = (folder / "airship_plant.o").read_bytes()


def _fly(folder) -> tuple[np.ndarray, str]:
    run = subprocess.run(["./closed_loop"], cwd=folder, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    return np.loadtxt(run.stdout.splitlines(), delimiter=",", ndmin=2), run.stderr


#: The default set's build flags: -O0 compiles fastest (and the module's builds share the
#: plant's object); the slow tests build with the Makefile's own.
QUICK_CFLAGS = "-O0 -std=c99"


def _compare(tmp_path, duration, task=None, cflags=QUICK_CFLAGS):
    task = task or cruise_task(duration=duration)
    ctrl = scheduled_lqr(task)
    folder = export_controller(task, "scheduled-lqr", tmp_path / "lqr", controller=ctrl)
    _build(folder, cflags)
    rows, timing = _fly(folder)
    ref = run_closed_loop(task, ctrl, integrator=plant_integrator())
    assert rows.shape == (len(ref.log), 1 + 2 * len(task.controls))
    np.testing.assert_array_equal(rows[:, 0], ref.log.t)
    nf = len(task.controls)
    np.testing.assert_allclose(rows[:, 1 : 1 + nf], ref.log.commanded, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rows[:, 1 + nf :], ref.log.applied, rtol=0, atol=1e-9)
    # the commands move: the comparison is not of constants
    assert np.ptp(ref.log.commanded, axis=0).max() > 1e-3
    return folder, timing


@needs_cc
def test_scheduled_lqr_in_c_matches_the_python_loop(tmp_path):
    folder, _ = _compare(tmp_path, 500.0)
    for obj in ("airship_controller.o", "airship_plant.o"):
        nm = subprocess.run(["nm", "-u", obj], cwd=folder, capture_output=True, text=True)
        assert nm.returncode == 0
        undefined = {line.split()[-1] for line in nm.stdout.splitlines() if line.strip()}
        assert not undefined & ALLOCATORS, f"{obj} allocates: {undefined & ALLOCATORS}"
        assert undefined <= LIBM  # libm only (no libc beyond it, no CasADi)


@needs_cc
def test_the_c_export_flies_any_tracking_task(tmp_path):
    """Level flight (altitude and airspeed held, a constant reference): the C step computes the
    errors of the task's own channels and matches the Python loop."""
    folder, _ = _compare(tmp_path, 500.0, level_flight_task(duration=500.0))
    source = (folder / "airship_controller.c").read_text()
    assert "sqrt(" in source  # the airspeed channel, integrated


def _rti_compare(tmp_path, duration, horizon, cflags=None, pitch_offset=0.0):
    """The RTI NMPC exported, built (with ``cflags``, default the Makefile's), flown in C from
    the cruise's start ``pitch_offset`` (rad) off in pitch; its commands against the Python
    loop's, and the Python loop's log."""
    task = cruise_task(duration=duration)
    if pitch_offset:
        x0 = task.x0.copy()
        x0[task.model.index("theta")] += pitch_offset
        task = dataclasses.replace(task, x0=x0)
    ctrl = RTI(task, horizon=horizon, qp_solver="qrqp")
    folder = export_controller(task, "nmpc-rti", tmp_path / "rti", controller=ctrl)
    _build(folder, cflags)
    run = subprocess.run(
        ["./closed_loop", "timing.csv"], cwd=folder, capture_output=True, text=True, timeout=600
    )
    assert run.returncode == 0, run.stderr
    rows = np.loadtxt(run.stdout.splitlines(), delimiter=",", ndmin=2)
    ref = run_closed_loop(task, ctrl, integrator=plant_integrator())
    assert ref.log.statuses == {"ok": len(ref.log)}
    nf = len(task.controls)
    np.testing.assert_array_equal(rows[:, 0], ref.log.t)
    np.testing.assert_allclose(rows[:, 1 : 1 + nf], ref.log.commanded, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rows[:, 1 + nf :], ref.log.applied, rtol=0, atol=1e-9)
    assert np.ptp(ref.log.commanded, axis=0).max() > 1e-3
    timing = np.loadtxt(folder / "timing.csv", delimiter=",", ndmin=2)
    assert timing.shape == (len(ref.log), 3) and np.all(timing[:, 1] <= timing[:, 2])
    return folder, run.stderr, ref.log


@needs_cc
def test_rti_in_c_matches_the_python_loop(tmp_path):
    """A short horizon (3 intervals) so that the generated C builds in seconds, from a start
    5 deg off in pitch so that constraints bind on the first sample (the active-set Riccati
    solves its QP, in C as in Python): the C loop's commands are the Python loop's; the
    step's objects allocate nothing and need libm only (memset/memmove: the compiler's own
    calls for clearing and copying loops, in every C runtime, even a freestanding one)."""
    folder, stderr, log = _rti_compare(
        tmp_path, 200.0, 30.0, QUICK_CFLAGS, pitch_offset=np.radians(5.0)
    )
    assert "0 fallbacks" in stderr
    assert np.count_nonzero(np.asarray(log.iterations) == 1) >= 1, log.iterations
    header = (folder / "airship_controller.h").read_text()
    assert "AIRSHIP_RTI_SZ_W" in header and "airship_controller_feedback" in header
    for obj in ("airship_controller.o", "airship_rti.o", "airship_plant.o"):
        nm = subprocess.run(["nm", "-u", obj], cwd=folder, capture_output=True, text=True)
        assert nm.returncode == 0
        undefined = {line.split()[-1] for line in nm.stdout.splitlines() if line.strip()}
        assert not undefined & ALLOCATORS, f"{obj} allocates: {undefined & ALLOCATORS}"
        assert undefined <= LIBM | {"memset", "memmove", "memcpy"} | {
            f"rti_{k}" for k in ("prepare", "feedback", "expand", "shift")
        }, undefined


@pytest.mark.slow
@needs_cc
def test_rti_in_c_5000_s(tmp_path):
    """The RTI NMPC of the benchmark (600 s horizon) over the 5000 s cruise, in C."""
    _, stderr, _ = _rti_compare(tmp_path, 5000.0, 600.0)
    assert "0 fallbacks" in stderr


@pytest.mark.slow
@needs_cc
def test_scheduled_lqr_in_c_5000_s(tmp_path):
    _, timing = _compare(tmp_path, 5000.0, cflags=None)
    loop = float(timing.split()[1])
    assert loop <= 0.5, timing


def test_bad_kind_and_controller(tmp_path):
    task = cruise_task(duration=100.0)
    with pytest.raises(InputError, match="kind must be one of"):
        export_controller(task, "pid", tmp_path / "x")
    with pytest.raises(InputError, match="LQRController"):
        export_controller(task, "scheduled-lqr", tmp_path / "x", controller=object())
    with pytest.raises(InputError, match="must be an RTI"):
        export_controller(task, "nmpc-rti", tmp_path / "x", controller=object())
    daqp = RTI(task, horizon=30.0, qp_solver="daqp")
    with pytest.raises(InputError, match="QP solver whose code CasADi generates"):
        export_controller(task, "nmpc-rti", tmp_path / "x", controller=daqp)
    assert not (tmp_path / "x").exists()


def test_cli_choices_are_the_exporters():
    assert cli_export.CONTROLLER_KINDS == CONTROLLER_KINDS
    assert cli_export.PLANT_STEP == PLANT_STEP
    assert "controller" in cli_export.EXPORTERS


def test_cli_export_controller(tmp_path, capsys):
    from airship_casadi.cli import main

    out = tmp_path / "c"
    assert (
        main(
            [
                "export",
                "controller",
                "--kind",
                "scheduled-lqr",
                "--duration",
                "100",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert "10 samples" in capsys.readouterr().out
    assert (out / "airship_controller.h").read_text().count("typedef struct") == 1
    assert "#define AIRSHIP_N_SAMPLES 10" in (out / "airship_task.h").read_text()


def test_cli_export_rti(tmp_path, capsys):
    from airship_casadi.cli import main

    out = tmp_path / "rti"
    args = ["export", "controller", "--kind", "nmpc-rti", "--horizon", "30", "--duration", "100"]
    assert main([*args, "--out", str(out)]) == 0
    assert "10 samples" in capsys.readouterr().out
    header = (out / "airship_controller.h").read_text()
    assert "int airship_controller_feedback(" in header
    assert "int airship_controller_prepare(" in header
    # the stage-wise QP of 3 intervals: each its stage state (7 states, the 2 controls held) and
    # its 2 control steps, then the final stage state
    assert "#define AIRSHIP_RTI_NV 42" in header
    assert "airship_rti.o" in (out / "Makefile").read_text()
    assert "qrqp" in (out / "airship_rti.c").read_text()
    lqr = ["export", "controller", "--kind", "scheduled-lqr", "--horizon", "30"]
    assert main([*lqr, "--out", str(tmp_path / "x")]) == 2
    assert "--horizon applies to --kind nmpc-rti only" in capsys.readouterr().err
