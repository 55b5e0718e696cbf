"""A controller added from one file outside the package (tests/plugins/toy_plugin.py) flies
through ``airship-casadi control`` and through the closed-loop study job, without touching the
package."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from airship_casadi import registry
from airship_casadi.cases.cruise import cruise_task
from airship_casadi.cases.jobs.closed_loop import ClosedLoop
from airship_casadi.control import ControllerSettings, build_controller, run_closed_loop
from airship_casadi.control.metrics import run_metrics
from airship_casadi.control.registry import CONTROLLERS
from airship_casadi.errors import InputError
from airship_casadi.params import AirshipParams

ROOT = Path(__file__).resolve().parents[2]
PLUGIN = ROOT / "tests" / "plugins" / "toy_plugin.py"
DURATION = 100.0


@pytest.fixture(scope="module")
def toy():
    registry.load_plugin(PLUGIN)
    yield CONTROLLERS.get("toy")


def test_the_plugin_registers_a_controller(toy):
    assert "toy" in CONTROLLERS.names()
    assert CONTROLLERS.help("toy") == "a toy proportional law from a plug-in file"
    task = cruise_task(duration=DURATION)
    res = run_closed_loop(task, build_controller("toy", task))
    # the law is what the plug-in says: T_main = u0 - 0.05 * the first held channel's error (the
    # cruise's pitch) at each sample
    error = task.errors(res.trajectory)[task.hold[0]]
    start = task.free_part(task.u0)[0]
    at_samples = np.searchsorted(res.trajectory.t, res.log.t)
    np.testing.assert_allclose(res.log.commanded[:, 0], start - 0.05 * error[at_samples], atol=1e-9)
    assert np.ptp(res.log.commanded[:, 0]) > 0


def test_the_cli_flies_the_plugin_controller(tmp_path, toy):
    env = {**os.environ, registry.PLUGIN_VARIABLE: str(PLUGIN)}
    out = tmp_path / "toy"
    run = subprocess.run(
        [sys.executable, "-m", "airship_casadi", "control", "toy", "--duration", "100",
         "--no-plots", "--out", str(out)],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["controller"] == "toy"
    task = cruise_task(duration=DURATION)
    here = run_metrics(run_closed_loop(task, build_controller("toy", task)))
    assert metrics["runs"][0]["max_altitude_error_m"] == here["max_altitude_error_m"]
    helps = subprocess.run(
        [sys.executable, "-m", "airship_casadi", "control", "--help"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert "a toy proportional law from a plug-in file" in helps.stdout


def test_the_closed_loop_job_flies_the_plugin_controller(toy):
    job, params = ClosedLoop(), AirshipParams.as500()
    settings = job.settings({"controller": "toy", "duration": DURATION}, "closed_loop", params)
    prepared = job.prepare(params, settings, False, {})
    out = job.run(prepared, settings, {})
    task = cruise_task(duration=DURATION)
    ctrl = build_controller("toy", task, ControllerSettings())
    here = run_metrics(run_closed_loop(task, ctrl))
    assert out["loop.max_pitch_error_deg"] == here["max_pitch_error_deg"]
    assert out["loop.fuel_used_kg"] == here["fuel_used_kg"]
    with pytest.raises(InputError, match=r"closed_loop\.controller must be one of \[.*'toy'"):
        job.settings({"controller": "pid"}, "closed_loop", params)
