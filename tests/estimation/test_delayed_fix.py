"""A fix one filter step old (the GNSS, latency = the step) in a filter with wind states: the
EKF and UKF update it at the step's start, before the predict. Checked against the batch
conditioning of the linearised joint Gaussian of the step's start and end states, and the
compensated treatment's double count of the step's noise shown."""

import casadi as ca
import numpy as np
import pytest

from airship_casadi.estimation import EKF, UKF, FilterModel, SensorSuite
from airship_casadi.estimation.ekf import _step_and_jacobian
from airship_casadi.estimation.filter_model import WindStates

SUITE = SensorSuite.default().without("fuel_gauge")
WIND = WindStates.gauss_markov((1.0, 1.0, 0.5), 30.0)


@pytest.fixture(scope="module")
def setting(model):
    fm = FilterModel(model, SUITE, wind_states=WIND)
    rng = np.random.default_rng(3)
    x0 = model.hover_state(20.0) + 0.01 * rng.standard_normal(model.nx)
    mean, cov = fm.prior(x0, 0.3)
    u = model.layout.control.vector(T_main=20.0, delta_e=0.05)
    return fm, mean, cov, u


def _batch(fm, mean, cov, u, y, dt):
    """The exact posterior of the step's end state of the linear Gaussian system linearised
    at ``mean``: the joint of ``(x_start, x_end)``, ``x_end = F(x) + Φ (x_start − x) + w``,
    conditioned at once on the GNSS fix ``y = h(x_start) + v`` (``h`` uncompensated)."""
    xa, us, ws = fm.symbols()
    x_end, phi = _step_and_jacobian(fm, xa, us, ws, dt)
    h = fm.measurement_expression(("gnss",), xa, us, ws, compensate=False)
    q = fm.process_covariance_expression(xa, us, ws, dt)
    fn = ca.Function("lin", [xa, us, ws], [x_end, phi, h, ca.jacobian(h, xa), q])
    F, Phi, hx, H, Q = (np.asarray(a) for a in fn(mean, u, np.zeros(fm.model.nw)))
    n = fm.n
    joint_mean = np.r_[mean, F.ravel()]
    joint = np.block([[cov, cov @ Phi.T], [Phi @ cov, Phi @ cov @ Phi.T + Q]])
    G = np.hstack([H, np.zeros_like(H)])  # the fix reads the start state
    S = G @ joint @ G.T + np.diag(fm.measurement_variance(("gnss",)))
    nu = y - hx.ravel()
    K = joint @ G.T @ np.linalg.inv(S)
    post_mean = joint_mean + K @ nu
    post_cov = joint - K @ S @ K.T
    return post_mean[n:], post_cov[n:, n:], float(nu @ np.linalg.solve(S, nu)), S


@pytest.mark.parametrize("kind", [EKF, UKF])
def test_the_delayed_fix_is_the_batch_conditioning(setting, kind):
    """The filters' step with a one-step-old fix: the batch posterior's mean, covariance and
    NIS (zero innovation: the same linearisation point, to rounding for the EKF; a small
    innovation: its gain to second order). The UKF's predict spreads its points over the
    prior (a 1 m/s wind, 0.02 rad attitudes): the linearised batch to 2 % of the spreads."""
    fm, mean, cov, u = setting
    dt = fm.suite.dt
    assert fm.delayed(("imu", "gnss"), dt) == ("gnss",) and fm.suite["gnss"].latency == dt
    f = kind(fm)
    h0 = np.asarray(fm.measurement_function(("gnss",), False)(mean, u, f.wind)).ravel()
    nu = 0.3 * np.sqrt(fm.measurement_variance(("gnss",)))
    for y, tol in ((h0, 1e-9), (h0 + nu, 1e-2)):
        m_b, P_b, nis_b, _ = _batch(fm, mean, cov, u, y, dt)
        m_f, P_f, nis_f = f.step(mean, cov, u, ("gnss",), y)
        scale = np.sqrt(np.diag(P_b))
        loose = tol if kind is EKF else 2e-2
        assert np.abs((m_f - m_b) / scale).max() < loose
        np.testing.assert_allclose(
            P_f / np.outer(scale, scale), P_b / np.outer(scale, scale), atol=loose
        )
        assert nis_f == pytest.approx(nis_b, rel=loose, abs=1e-12 if kind is EKF else 1e-3)


def test_the_compensated_fix_counted_the_steps_noise_twice(setting):
    """The fix compensated to the step's end instead: its innovation variance holds the step's
    wind noise once in the prediction's ``H Q Hᵀ`` and again in the latency variance, where the
    batch (the fix reads the start state) holds it in neither — on the GNSS east and down
    velocities (across the northward flight) 9-17 % of the batch's variance for this wind."""
    fm, mean, cov, u = setting
    cov = 1e-2 * cov  # a converged filter's spread: the step's noise is not drowned in it
    dt, wind = fm.suite.dt, np.zeros(fm.model.nw)
    _, _, _, S_batch = _batch(fm, mean, cov, u, np.zeros(6), dt)
    xa, us, ws = fm.symbols()
    x_end, phi = _step_and_jacobian(fm, xa, us, ws, dt)
    q = fm.process_covariance_expression(xa, us, ws, dt)
    hl = fm.measurement_expression(("gnss",), xa, us, ws)
    r = fm.measurement_variance_expression(("gnss",), xa, us, ws, dt)
    pred = ca.Function("pred", [xa, us, ws], [x_end, phi, q])
    F, Phi, Q = (np.asarray(a) for a in pred(mean, u, wind))
    lin = ca.Function("lin", [xa, us, ws], [ca.jacobian(hl, xa), r])
    H, R = (np.asarray(a) for a in lin(F.ravel(), u, wind))
    S_old = np.diag(H @ (Phi @ cov @ Phi.T + Q) @ H.T) + R.ravel()
    double = np.diag(H @ Q @ H.T) + R.ravel() - fm.measurement_variance(("gnss",))
    # what the compensated S holds beyond the batch's is the double count, to 1 %
    np.testing.assert_allclose(S_old - double, np.diag(S_batch), rtol=1e-2)
    # across the flight (north) the wind's change moves the ground velocity
    east_down = [fm.suite["gnss"].channels.index(c) for c in ("gnss_ve", "gnss_vd")]
    assert np.all(double[east_down] > 0.08 * np.diag(S_batch)[east_down])


def test_the_masked_step_updates_the_fix_at_the_start_too(setting):
    """The masked step (all the suite's channels, weights 0 or 1: the online and batched
    route) with the fix present: the per-sensor step's numbers, the delayed fix included."""
    fm, mean, cov, u = setting
    ekf = EKF(fm)
    kinds = ("imu", "gnss")
    y_all, present, y = [], [], []
    for kind in fm.suite.kinds:
        h = np.asarray(fm.measurement_function((kind,))(mean, u, ekf.wind)).ravel() + 0.01
        y_all.append(h)
        present.append(np.full(h.size, 1.0 if kind in kinds else 0.0))
        if kind in kinds:
            y.append(h)
    masked = ekf.masked_step_function()(
        mean, cov, u, ekf.wind, np.concatenate(y_all), np.concatenate(present)
    )
    plain = ekf.step(mean, cov, u, kinds, np.concatenate(y))
    np.testing.assert_allclose(np.asarray(masked[0]).ravel(), plain[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(np.asarray(masked[1]), plain[1], rtol=1e-9, atol=1e-14)
    assert float(masked[2]) == pytest.approx(plain[2], rel=1e-12)


def test_which_fixes_are_delayed(model, setting):
    """Only with wind states, and only a latency equal to the filter's step: without wind
    states, or at another step, the fix stays compensated (those filters unchanged)."""
    fm = setting[0]
    dt = fm.suite.dt
    assert fm.delayed(fm.suite.kinds, dt) == ("gnss",)
    assert fm.delayed(fm.suite.kinds, 2 * dt) == ()
    assert fm.delayed(("imu", "baro"), dt) == ()
    assert FilterModel(model, SUITE).delayed(SUITE.kinds, dt) == ()
