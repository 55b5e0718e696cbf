"""Output feedback: the closed loop flown on the estimate of sensors read along the flight."""

import json

import numpy as np
import pytest

from airship_casadi.cases.cruise import cruise_task
from airship_casadi.control import scheduled_lqr
from airship_casadi.control.log import ControllerLog
from airship_casadi.control.loop import HeldControls, replay_commands, run_closed_loop
from airship_casadi.control.output_feedback import (
    FeedbackSettings,
    OutputFeedback,
    estimation_metrics,
)
from airship_casadi.errors import InputError
from airship_casadi.estimation import EKF, MHE, SENSOR_FIELDS, FilterModel, SensorSuite
from airship_casadi.simulation import simulator_for


@pytest.fixture(scope="module")
def task():
    return cruise_task(duration=20.0)


@pytest.fixture(scope="module")
def sched(task):
    return scheduled_lqr(task, fuel_fractions=[1.0, 0.6])


@pytest.fixture(scope="module")
def ekf(task):
    return EKF(FilterModel(task.model, SensorSuite.default()))


@pytest.fixture(scope="module")
def flown(task, sched, ekf):
    return run_closed_loop(task, sched, estimator=OutputFeedback(ekf), seed=3)


def test_without_an_estimator_the_loop_is_the_sampled_loop_bit_for_bit(task, sched):
    """The loop without an estimator, against the sampled loop written out here: the controller
    given the true state every ts, the actuator limits, one CVODES run per sample."""
    res = run_closed_loop(task, sched)
    sched.start(task, 10.0)
    sim = simulator_for(task.model, res.condition.integrator, False)
    x, applied, states, commands = task.x0.copy(), task.free_part(task.u0), [], []
    for k in range(2):
        cmd = sched(10.0 * k, x.copy(), applied.copy())
        applied = task.limits.apply(cmd.values, applied, 10.0).applied
        commands.append(cmd.values)
        piece = sim.run(x, 10.0 * k + np.linspace(0, 10, 11), controls=task.full_controls(applied))
        states.append(piece.matrix(task.model.state_names)[:-1])
        x = piece.matrix(task.model.state_names)[-1]
    states = np.vstack([*states, x])
    assert np.array_equal(res.trajectory.matrix(task.model.state_names), states)
    assert np.array_equal(res.log.commanded, np.array(commands))
    assert res.estimation is None and not res.log.output_feedback


def test_the_log_holds_truth_estimate_and_variance_and_the_replay_holds(task, flown):
    log, traj = flown.log, flown.trajectory
    names = task.model.state_names
    assert log.truth.shape == (2, len(names)) and log.estimate.shape == (2, 20)
    assert log.variance.shape == (2, 20) and np.all(log.variance > 0)
    at = np.searchsorted(traj.t, log.t)
    assert np.array_equal(log.truth, traj.matrix(names)[at])  # the truth at each sample
    # the estimate is not the truth, but close to it once the sensors are read
    fm_names = log.estimate_names
    err = log.estimate[:, : len(names)] - log.truth
    z = fm_names.index("z")
    assert 0 < abs(err[-1, z]) < 3 * np.sqrt(log.variance[-1, z]) + 1e-9
    replay = replay_commands(flown)
    assert np.abs(replay.matrix(names) - traj.matrix(names)).max() < 1e-6
    # the estimates at the IMU's rate, from the start to the end
    est = flown.estimation
    assert est.t.size == 201 and est.t[-1] == pytest.approx(20.0) and not est.partial
    assert np.array_equal(est.mean[[0, 100]], log.estimate)


def test_the_loop_on_the_ekf_in_one_call_per_sample_is_the_loop_row_by_row(task, sched, ekf, flown):
    """The EKF stepped over a controller sample's readings in one call (the default) against
    one call per IMU period: the same flight, commands and estimates to rounding."""
    rows = run_closed_loop(task, sched, estimator=OutputFeedback(ekf, batched=False), seed=3)
    names = task.model.state_names
    np.testing.assert_allclose(
        flown.trajectory.matrix(names), rows.trajectory.matrix(names), rtol=1e-12, atol=1e-12
    )
    np.testing.assert_allclose(flown.log.commanded, rows.log.commanded, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(flown.estimation.mean, rows.estimation.mean, rtol=0, atol=1e-10)
    np.testing.assert_allclose(flown.estimation.std, rows.estimation.std, rtol=1e-9, atol=0)


def test_the_controller_is_given_the_estimate_scheduled_on_the_estimated_fuel(task, sched, ekf):
    fm = ekf.fm
    mean, cov = fm.prior(task.x0, 0.3)
    mean[fm.index("m_fuel_1")] -= 0.6  # the estimate believes 0.6 kg less fuel
    res = run_closed_loop(task, sched, estimator=OutputFeedback(ekf, prior=(mean, cov)))
    u0 = task.free_part(task.u0)
    sched.start(task, 10.0)
    on_estimate = sched(0.0, mean[fm.model_slice], u0).values
    sched.start(task, 10.0)
    on_truth = sched(0.0, task.x0, u0).values
    assert np.array_equal(res.log.commanded[0], on_estimate)
    assert np.abs(on_estimate - on_truth).max() > 1e-3  # another point of the schedule


def test_a_diverging_filter_stops_the_run_labelled_partial(task, sched, ekf):
    fm = ekf.fm
    mean, cov = fm.prior(task.x0, 1e-4)
    mean[fm.index("m_fuel_1")] -= 0.5  # sure of a wrong fuel: the NEES stays far out
    res = run_closed_loop(task, sched, estimator=OutputFeedback(ekf, prior=(mean, cov)))
    assert res.partial and "diverged" in res.message and "partial" in res.message
    assert res.estimation.partial and res.trajectory.t[-1] < task.duration
    assert len(res.log) < 2


def test_the_gauge_failed_mhe_flies_and_estimates_the_fuel(task, sched):
    fm = FilterModel(task.model, SensorSuite.default().without("fuel_gauge"))
    mhe = MHE(fm, window=1.0, every=5)
    res = run_closed_loop(task, sched, estimator=OutputFeedback(mhe, fuel_std=0.05), seed=1)
    m = estimation_metrics(res.estimation, res.trajectory, task.fuel_capacity)
    assert not res.partial and m["estimator"] == "mhe"
    assert np.isfinite(res.estimation.nees).sum() > 10  # a NEES at each solved window
    assert abs(m["final_fuel_error_kg"]) < 0.05


def test_the_log_with_estimates_round_trips(flown, tmp_path):
    log = flown.log
    for suffix in (".npz", ".json"):
        back = ControllerLog.load(log.save(tmp_path / f"log{suffix}"))
        assert back.estimate_names == log.estimate_names
        assert np.array_equal(back.estimate, log.estimate)
        assert np.array_equal(back.truth, log.truth)
    first = log.save(tmp_path / "log.csv").read_text().splitlines()[0]
    assert "estimate_m_fuel_1 [kg]" in first and "variance_theta [(rad)^2]" in first
    with pytest.raises(InputError, match="no estimation names"):
        ControllerLog("x", ("T_main",), 10.0).record(0.0, None, None, 0.0, truth=np.zeros(13))


def test_bad_output_feedback_input_is_refused(task, ekf):
    with pytest.raises(InputError, match="IMU's period"):
        run_closed_loop(task, HeldControls(), estimator=OutputFeedback(ekf), output_step=0.25)
    with pytest.raises(InputError, match="above the integrator's 2 Hz"):
        run_closed_loop(
            task,
            HeldControls(),
            estimator=OutputFeedback(ekf),
            integrator={"rk4_max_step": 0.5},
        )
    with pytest.raises(InputError, match="fuel_std"):
        OutputFeedback(ekf, fuel_std=-1.0)
    with pytest.raises(InputError, match="estimator must be one of"):
        FeedbackSettings("kalman")


@pytest.mark.slow
def test_the_command_line_flies_on_an_estimate_and_writes_it(tmp_path, capsys):
    from airship_casadi.cli import main
    from airship_casadi.outputs import read_manifest

    out = tmp_path / "of"
    argv = ["control", "fixed-lqr", "--estimator", "ekf", "--gauge-failed", "--duration", "20"]
    assert main([*argv, "--out", str(out)]) == 0
    files = set(read_manifest(out)["files"])
    assert {"trajectory.npz", "log.npz", "estimates.npz", "metrics.json"} <= files
    assert {"closed_loop.png", "estimates.png", "nees.png"} <= files
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["feedback"] == "EKF, gauge failed" and not metrics["partial"]
    assert "gauge_1" not in ControllerLog.load(out / "log.npz").estimate_names
    assert "fuel estimate error" in capsys.readouterr().out


@pytest.mark.parametrize(
    "text, message",
    [
        ("[sensors.imu]\nrate = 20.0\n", "above the integrator's 10 Hz"),
        ("[sensors.baro]\nrate = 10.0\n", "sensors.baro.altitude_std is missing"),
        ("[sensors.baro]\naltitude_std = -0.5\n", "sensors.baro.altitude_std must be >= 0"),
    ],
)
def test_a_bad_sensor_file_is_one_line(tmp_path, capsys, text, message):
    imu = "".join(
        f"{name} = {d!r}\n"
        for name, (d, _, rule, _) in SENSOR_FIELDS["imu"].items()
        if rule == "noise"
    )
    imu_given = text.startswith("[sensors.imu]")
    body = text + imu if imu_given else f"[sensors.imu]\n{imu}\n{text}"
    path = tmp_path / "sensors.toml"
    path.write_text(body)
    from airship_casadi.cli import main

    argv = ["control", "scheduled-lqr", "--estimator", "ekf", "--sensors", str(path)]
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines
    assert not (tmp_path / "o").exists()  # refused before any flight
