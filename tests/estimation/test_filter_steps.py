"""The EKF's one fused step against the batch update written out in NumPy (the previous route),
its Jacobians against finite differences, and the MHE's Gauss–Newton against Ipopt."""

import casadi as ca
import numpy as np
import pytest

from airship_casadi import simulate
from airship_casadi.errors import InputError, SolverError
from airship_casadi.estimation import EKF, MHE, FilterModel, SensorSuite
from airship_casadi.estimation.sensors import wrap_angle


@pytest.fixture(scope="module")
def fm(model):
    return FilterModel(model, SensorSuite.default())


def _point(fm, model):
    """A state with every entry non-zero, a full covariance and samples near the prediction."""
    rng = np.random.default_rng(7)
    x = np.r_[np.asarray(model.hover_state(20.0, fuel=[1.5])).ravel(), np.zeros(fm.n - model.nx)]
    x += 0.05 * rng.standard_normal(fm.n)
    x[fm.index("u")] = 3.0  # airspeed away from 0 (its Jacobian is |U|'s)
    A = rng.standard_normal((fm.n, fm.n))
    P = 1e-3 * A @ A.T + np.diag(np.full(fm.n, 1e-2))
    u = np.asarray(model.controls(T_main=20.0, delta_e=0.05)).ravel()
    kinds = fm.suite.kinds
    y = np.asarray(fm.measurement_function(kinds)(x, u, np.zeros(model.nw))).ravel()
    return x, P, u, kinds, y + 0.01 * rng.standard_normal(y.size)


def _batch_update(fm, ekf, x, P, u, kinds, y, Phi, H):
    """The previous route: predict, then one batch update in the Joseph form, in NumPy, with the
    Jacobians given (``Phi`` of the step at ``x``, ``H`` of the sensors at the prediction)."""
    wind = ekf.wind
    x_pred = np.asarray(fm.step_function(ekf.dt)(x, u, wind)).ravel()
    P_pred = Phi @ P @ Phi.T + ekf.Q
    h = np.asarray(fm.measurement_function(kinds)(x_pred, u, wind)).ravel()
    nu = y - h
    angle = fm.angle_mask(kinds)
    nu[angle] = wrap_angle(nu[angle])
    R = np.diag(fm.measurement_variance(kinds))
    S = H @ P_pred @ H.T + R
    K = np.linalg.solve(S, H @ P_pred).T
    IKH = np.eye(fm.n) - K @ H
    return x_pred + K @ nu, IKH @ P_pred @ IKH.T + K @ R @ K.T, float(nu @ np.linalg.solve(S, nu))


def _jacobians_ad(fm, ekf, x, u, kinds):
    xa, us, ws = fm.symbols()
    step = fm.step_expression(xa, us, ws, ekf.dt)
    Phi = ca.Function("Phi", [xa, us, ws], [ca.jacobian(step, xa)])(x, u, ekf.wind)
    x_pred = np.asarray(fm.step_function(ekf.dt)(x, u, ekf.wind)).ravel()
    hs = fm.measurement_expression(kinds, xa, us, ws)
    H = ca.Function("H", [xa, us, ws], [ca.jacobian(hs, xa)])(x_pred, u, ekf.wind)
    return np.asarray(Phi), np.asarray(H)


def _jacobians_fd(fm, ekf, x, u, kinds, eps=1e-6):
    """Central finite differences of the filter's step and of the sensors, column by column
    (step ``eps`` times the entry's scale)."""
    step = fm.step_function(ekf.dt)
    h = fm.measurement_function(kinds)
    x_pred = np.asarray(step(x, u, ekf.wind)).ravel()
    cols_phi, cols_h = [], []
    for j in range(fm.n):
        d = np.zeros(fm.n)
        d[j] = eps * max(1.0, abs(x[j]))
        cols_phi.append(
            (np.asarray(step(x + d, u, ekf.wind)) - np.asarray(step(x - d, u, ekf.wind))).ravel()
            / (2 * d[j])
        )
        cols_h.append(
            (
                np.asarray(h(x_pred + d, u, ekf.wind)) - np.asarray(h(x_pred - d, u, ekf.wind))
            ).ravel()
            / (2 * d[j])
        )
    return np.column_stack(cols_phi), np.column_stack(cols_h)


def test_the_fused_ekf_step_equals_the_batch_joseph_update(model, fm):
    ekf = EKF(fm)
    x, P, u, kinds, y = _point(fm, model)
    got = ekf.step(x, P, u, kinds, y)
    Phi, H = _jacobians_ad(fm, ekf, x, u, kinds)
    want = _batch_update(fm, ekf, x, P, u, kinds, y, Phi, H)
    np.testing.assert_allclose(got[0], want[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got[1], want[1], rtol=1e-10, atol=1e-13 * np.abs(want[1]).max())
    assert got[2] == pytest.approx(want[2], rel=1e-10)
    np.testing.assert_array_equal(got[1], got[1].T)  # symmetric by construction
    # predict only: no update, NIS not a number
    x_pred, P_pred, nis = ekf.step(x, P, u, (), np.zeros(0))
    np.testing.assert_allclose(x_pred, np.asarray(fm.step_function(ekf.dt)(x, u, ekf.wind)).ravel())
    np.testing.assert_allclose(P_pred, Phi @ P @ Phi.T + ekf.Q, rtol=1e-12, atol=1e-15)
    assert np.isnan(nis)


def test_the_exact_jacobians_match_finite_differences(model, fm):
    ekf = EKF(fm)
    x, P, u, kinds, _ = _point(fm, model)
    Phi, H = _jacobians_ad(fm, ekf, x, u, kinds)
    Phi_fd, H_fd = _jacobians_fd(fm, ekf, x, u, kinds)
    np.testing.assert_allclose(Phi, Phi_fd, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(H, H_fd, rtol=1e-6, atol=1e-7)
    # the step with them: the batch update on the finite-difference Jacobians agrees too
    _, _, _, _, y = _point(fm, model)
    got = ekf.step(x, P, u, kinds, y)
    want = _batch_update(fm, ekf, x, P, u, kinds, y, Phi_fd, H_fd)
    np.testing.assert_allclose(got[0], want[0], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(got[1], want[1], rtol=1e-5, atol=1e-9)


def test_the_ekf_steps_in_one_call_are_its_steps_one_by_one(model, fm):
    """``EKF.steps`` (the masked step accumulated over the rows) against ``EKF.step`` row by
    row with the sensors present: every sensor set (none, some, all) on one run; the absent
    channels' samples (absurd here) are not read."""
    ekf = EKF(fm)
    x, _, u, kinds, _ = _point(fm, model)
    _, P = fm.prior(x[fm.model_slice], 0.3)
    rng = np.random.default_rng(3)
    sizes = [len(fm.suite[k].channels) for k in kinds]
    sets = [(), ("imu",), kinds, ("imu", "gnss", "magnetometer"), kinds[1:]]
    controls = np.tile(u, (len(sets), 1))
    y, mask = [], []
    mean, cov, want = x, P, []
    for kinds_j in sets:
        here = np.repeat([k in kinds_j for k in kinds], sizes)
        x_pred = fm.step_function(ekf.dt)(mean, u, ekf.wind)
        y_pred = np.asarray(fm.measurement_function(kinds)(x_pred, u, ekf.wind)).ravel()
        y_j = np.where(here, y_pred + 0.01 * rng.standard_normal(y_pred.size), 1e3)
        mean, cov, nis = ekf.step(mean, cov, u, kinds_j, y_j[here])
        want.append((mean, cov, nis))
        y.append(y_j)
        mask.append(here.astype(float))
    means, covs, nis = ekf.steps(x, P, controls, np.array(y), np.array(mask))
    for j, (m, c, v) in enumerate(want):
        np.testing.assert_allclose(means[j], m, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(covs[j], c, rtol=1e-12, atol=1e-15 * np.abs(c).max())
        assert nis[j] == (0.0 if np.isnan(v) else pytest.approx(v, rel=1e-12))


@pytest.fixture(scope="module")
def window_data(model):
    fm = FilterModel(model, SensorSuite.default().without("fuel_gauge"))
    flight = simulate(
        model,
        model.hover_state(20.0),
        np.arange(0.0, 6.05, 0.1),
        controls={"T_main": 20.0},
        integrator={"method": "rk4"},
    )
    meas = fm.suite.measure(model, flight, seed=11)
    truth0 = fm.truth(meas)[0]
    _, cov = fm.prior(truth0[fm.model_slice], 0.3)
    return fm, meas, fm.draw(truth0, cov, 11), cov


def _window(mhe, meas):
    nodes = np.arange(0, mhe.N * mhe.every + 1, mhe.every)
    Y = np.vstack([meas.values[k][nodes].T for k in mhe.kinds])
    return Y, np.isfinite(Y).astype(float), meas.controls[nodes[:-1]].T


def test_mhe_gauss_newton_solves_the_problem_ipopt_solves(window_data):
    fm, meas, mean, cov = window_data
    gn = MHE(fm, window=5.0)
    ip = MHE(fm, window=5.0, method="ipopt", ipopt={"tol": 1e-10})
    Y, M, U = _window(gn, meas)
    a, b = gn.solve(mean, cov, Y, M, U), ip.solve(mean, cov, Y, M, U)
    assert a["status"] == "converged" and a["iterations"] >= 1
    sd = np.sqrt(np.diag(a["end_cov"]))
    assert np.all(np.abs(a["end"] - b["end"]) < 1e-3 * sd)
    # the covariances agree relative to the standard deviations (Gauss-Newton's is taken at its
    # last step's start)
    assert np.all(np.abs(a["end_cov"] - b["end_cov"]) < 1e-3 * np.outer(sd, sd))
    # from the solution, the next solve takes no step
    gn._warm = a["start"]
    again = gn.solve(mean, cov, Y, M, U)
    assert again["iterations"] == 0
    np.testing.assert_array_equal(again["start"], a["start"])


def test_mhe_solver_settings_and_a_solve_that_does_not_converge(window_data):
    fm, meas, mean, cov = window_data
    with pytest.raises(InputError, match="method must be one of"):
        MHE(fm, window=5.0, method="newton")
    with pytest.raises(InputError, match="max_iter must be an integer >= 1"):
        MHE(fm, window=5.0, max_iter=0)
    with pytest.raises(InputError, match="tol must be a finite number > 0"):
        MHE(fm, window=5.0, tol=0.0)
    mhe = MHE(fm, window=5.0, max_iter=1, tol=1e-12)
    far = mean.copy()
    far[fm.index("m_fuel_1")] -= 1.0  # a cold start far off: one step is not enough
    with pytest.raises(SolverError, match="did not converge in 1 steps"):
        mhe.solve(far, cov, *_window(mhe, meas))


def test_the_step_through_its_buffers_is_the_functions(fm, model):
    """``EKF.step`` (one call through pre-allocated buffers, the covariance copied into a
    column-major view) equals the step Function called with ``casadi.DM`` arguments bit for
    bit, for a covariance whose two triangles differ too (the Function reads the lower one),
    and returns new arrays (a later step does not overwrite them)."""
    ekf = EKF(fm)
    x, P, u, kinds, y = _point(fm, model)
    P_odd = P + np.triu(np.full((fm.n, fm.n), 1e-3), 1)  # the upper triangle off
    for cov in (P, P_odd):
        mean, cov_next, nis = ekf.step(x, cov, u, kinds, y)
        ref = ekf.step_function(kinds)(x, cov, u, ekf.wind, y)
        assert np.array_equal(mean, np.asarray(ref[0]).ravel())
        assert np.array_equal(cov_next, np.asarray(ref[1]))
        assert nis == float(ref[2])
    kept = mean.copy(), cov_next.copy()
    ekf.step(x + 0.01, P, u, kinds, y)
    assert np.array_equal(mean, kept[0]) and np.array_equal(cov_next, kept[1])
