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
from inprocess import run_cli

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
def toy(toy_plugin):
    """The plug-in's controller (``toy_plugin`` in conftest: its entries removed afterwards)."""
    return CONTROLLERS.get("toy")


@pytest.fixture(scope="module")
def flown(toy):
    """The cruise task and the plug-in's controller flying it through the API, once for the
    tests that compare the command line and the study job with it."""
    task = cruise_task(duration=DURATION)
    return task, run_closed_loop(task, build_controller("toy", task, ControllerSettings()))


def test_the_plugin_registers_a_controller(flown):
    assert "toy" in CONTROLLERS.names()
    assert CONTROLLERS.help("toy") == "a toy proportional law from a plug-in file"
    task, res = flown
    # the law is what the plug-in says: T_main = u0 - 0.05 * the first held channel's error (the
    # cruise's pitch) at each sample
    error = task.errors(res.trajectory)[task.hold[0]]
    start = task.free_part(task.u0)[0]
    at_samples = np.searchsorted(res.trajectory.t, res.log.t)
    np.testing.assert_allclose(res.log.commanded[:, 0], start - 0.05 * error[at_samples], atol=1e-9)
    assert np.ptp(res.log.commanded[:, 0]) > 0


def test_the_cli_flies_the_plugin_controller(tmp_path, flown, capsys):
    out = tmp_path / "toy"
    run = run_cli(capsys, "control", "toy", "--duration", "100", "--no-plots", "--out", str(out))
    assert run.returncode == 0, run.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["controller"] == "toy"
    here = run_metrics(flown[1])
    assert metrics["runs"][0]["max_altitude_error_m"] == here["max_altitude_error_m"]


def test_a_fresh_process_finds_the_plugin_controller_by_the_variable():
    """A new interpreter with only the environment variable: the plug-in's controller is a
    ``control`` subcommand."""
    env = {**os.environ, registry.PLUGIN_VARIABLE: str(PLUGIN)}
    helps = subprocess.run(
        [sys.executable, "-m", "airship_casadi", "control", "--help"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert helps.returncode == 0, helps.stderr
    assert "a toy proportional law from a plug-in file" in helps.stdout


def test_the_closed_loop_job_flies_the_plugin_controller(flown):
    job, params = ClosedLoop(), AirshipParams.as500()
    settings = job.settings({"controller": "toy", "duration": DURATION}, "closed_loop", params)
    prepared = job.prepare(params, settings, False, {})
    out = job.run(prepared, settings, {})
    here = run_metrics(flown[1])
    assert out["loop.max_pitch_error_deg"] == here["max_pitch_error_deg"]
    assert out["loop.fuel_used_kg"] == here["fuel_used_kg"]
    with pytest.raises(InputError, match=r"closed_loop\.controller must be one of \[.*'toy'"):
        job.settings({"controller": "pid"}, "closed_loop", params)
