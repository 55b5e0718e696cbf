"""``airship-casadi estimate LOG``: a recorded flight in, the estimates file out (atomic); a bad
log is one line naming what is wrong."""

import subprocess
import sys

import numpy as np
import pytest

from airship_casadi import simulate
from airship_casadi.errors import InputError
from airship_casadi.estimation import SensorSuite
from airship_casadi.trajectory import Trajectory, load_trajectory


@pytest.fixture(scope="module")
def log_file(model, tmp_path_factory):
    flight = simulate(
        model,
        model.hover_state(20.0),
        np.arange(0.0, 30.05, 0.1),
        controls={"T_main": 20.0},
        integrator={"method": "rk4"},
    )
    suite = SensorSuite.default()
    meas = suite.measure(model, flight, seed=2)
    path = tmp_path_factory.mktemp("log") / "flight.csv"
    meas.to_trajectory(suite, model.control_names).to_csv(path)
    return path, flight


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "airship_casadi", "estimate", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_estimate_writes_the_estimates(log_file, tmp_path):
    path, flight = log_file
    out = tmp_path / "est.npz"
    run = _cli(path, "--out", out, "--fuel-guess", "1.5", "--fuel-std", "0.5")
    assert run.returncode == 0, run.stderr
    est = load_trajectory(out)
    fuel, sd = est["m_fuel_1"][-1], est["std_m_fuel_1"][-1]
    assert abs(fuel - flight["m_fuel_1"][-1]) < 3 * sd < 0.05
    assert abs(est["z"][-1] - flight["z"][-1]) < 3 * est["std_z"][-1]
    assert "fuel at t = 30 s" in run.stdout


def test_a_bad_log_is_one_line(model, log_file, tmp_path):
    path, _ = log_file
    log = load_trajectory(path)
    channels = {n: log[n] for n in log.names}
    t = log.t.copy()
    t[5] = t[3]
    bad = tmp_path / "bad.csv"
    Trajectory(t, channels).to_csv(bad)
    run = _cli(bad, "--out", tmp_path / "x.csv")
    assert run.returncode == 2
    assert run.stderr.strip().count("\n") == 0
    assert "time is not increasing at row 5" in run.stderr
    assert not (tmp_path / "x.csv").exists()
    suite = SensorSuite.default()
    del channels["baro_altitude"]
    with pytest.raises(InputError, match="no channel 'baro_altitude'"):
        suite.from_log(model, Trajectory(log.t, channels))
    with pytest.raises(InputError, match=r"step 0.2 s after t = 0 s"):
        suite.from_log(model, Trajectory(log.t[::2], {n: log[n][::2] for n in log.names}))
