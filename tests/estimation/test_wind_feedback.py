"""Output feedback on the full 6-DOF heading hold with the EKF estimating the wind: the run
flies through a crosswind step without the estimator stopping, and the wind is found."""

import numpy as np

from airship_casadi.cases import full_flight
from airship_casadi.control import Condition, OutputFeedback, run_closed_loop
from airship_casadi.control.lqr import fixed_gain_lqr
from airship_casadi.estimation import EKF, FilterModel, SensorSuite, WindStates
from airship_casadi.wind.spec import parse_field


def test_heading_hold_on_the_ekf_with_wind_states_in_a_crosswind_step():
    task = full_flight.heading_hold_task(duration=20.0)
    step = parse_field("step(change=[0, 2, 0], time=2, rise_time=3)")
    cond = Condition("field", field=step, name="crosswind step")
    fm = FilterModel(task.model, SensorSuite.default(), wind_states=WindStates.gust(2.0, 3.0))
    res = run_closed_loop(
        task, fixed_gain_lqr(task), cond, seed=1, estimator=OutputFeedback(EKF(fm))
    )
    est, traj = res.estimation, res.trajectory
    assert not res.trajectory.partial and not est.partial, est.message
    true_wy = np.interp(est.t, traj.t, traj["Wy"])
    assert abs(true_wy[-1] - 2.0) < 1e-9
    err = est.estimate("Wy") - true_wy
    assert abs(err[-1]) < 3 * est.sigma("Wy")[-1] and abs(err[-1]) < 0.3
    # the controller flew on the estimate, not the truth (the start is drawn around it: 2 deg
    # of heading, the magnetometer's), and after the first sample the two agree
    psi = task.model.layout.state.index("psi")
    est_psi, true_psi = res.log.estimate[:, psi], res.log.truth[:, psi]
    assert not np.array_equal(est_psi, true_psi)
    assert np.abs(est_psi - true_psi)[1:].max() < np.radians(0.5)
    # the NEES against the truth (wind included) stays near its dimension
    assert np.nanmean(est.nees) < 3 * fm.n
