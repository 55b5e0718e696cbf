"""The Dryden wind states' noise from the spectra: the stage covariance and the latency's
increment against the package's turbulence realisations, and the filter's process and
measurement noise against what a turbulent flight does in one step (the truth's one-step
mismatch, the sensors' residual at the true state). Statistical, on a short flight; the
Monte Carlo over seeds is slow."""

import math

import casadi as ca
import numpy as np
import pytest
from flights import thrust_flight

from airship_casadi.errors import InputError
from airship_casadi.estimation import EKF, FilterModel, SensorSuite, consistency_summary
from airship_casadi.estimation.filter_model import WindStates
from airship_casadi.settings import IntegratorOptions
from airship_casadi.wind.profiles import DrydenTurbulence

SUITE = SensorSuite.default().without("fuel_gauge")
DT = 0.1
DRYDEN = WindStates.dryden(20.0, 5.0, 20.0)


def _samples(lags, seeds=3, t_end=200.0):
    """The package's turbulence at ``t + lag`` for each lag, ``t`` every 0.1 s over
    ``t_end`` s of ``seeds`` realisations: values and rates, ``(samples, len(lags), 3)``."""
    values, rates = [], []
    for seed in range(seeds):
        d = DrydenTurbulence.low_altitude(20.0, 5.0, 20.0, seed=seed)
        t = np.arange(0.0, t_end, DT)
        parts = [d.evaluate(t + lag) for lag in lags]
        values.append(np.stack([v for v, _ in parts], axis=1))
        rates.append(np.stack([r for _, r in parts], axis=1))
    return np.concatenate(values), np.concatenate(rates)


@pytest.fixture(scope="module")
def stages():
    """The turbulence at the stages of two RK4 steps per filter step."""
    return _samples((0.0, 0.025, 0.05, 0.075, 0.1), seeds=2, t_end=150.0)


def test_the_stage_covariance_is_the_turbulences(stages):
    """What the spectra say of the wind and its rate at the RK4 stages, given the wind at the
    start, against the realisations' sample covariance (each entry within 6 % of the geometric
    mean of its row's and column's variances)."""
    values, rates = stages
    C = DRYDEN.stage_covariance(DT, 2)
    assert C.shape == (3, 9, 9)
    for axis in range(3):
        z = np.hstack([values[:, :, axis], rates[:, :, axis]])
        full = np.cov(z.T)
        rest = np.r_[1:10]
        cond = full[np.ix_(rest, rest)] - np.outer(full[rest, 0], full[0, rest]) / full[0, 0]
        scale = np.sqrt(np.outer(np.diag(cond), np.diag(cond)))
        assert np.all(np.abs(C[axis] - cond) <= 0.06 * scale), axis
        assert np.linalg.eigvalsh(C[axis]).min() > -1e-9 * np.abs(C[axis]).max()


def test_the_wind_increment_over_a_latency(stages):
    walk = WindStates((0.1, 0.2, 0.3))
    np.testing.assert_allclose(walk.increment_variance(0.1), np.square([0.1, 0.2, 0.3]) * 0.1)
    gm = WindStates.gauss_markov(1.0, 5.0)
    q2 = gm.intensity[0] ** 2
    assert gm.increment_variance(0.1)[0] == pytest.approx(q2 * 5.0 * (1 - math.exp(-0.02)))
    # the spectra's 2 (σ² − R(L)) against the realisations' mean squared change over 0.1 s
    values, _ = stages
    sample = np.mean((values[:, 4] - values[:, 0]) ** 2, axis=0)
    np.testing.assert_allclose(DRYDEN.increment_variance(0.1), sample, rtol=0.08)
    with pytest.raises(InputError, match="no spectra"):
        walk.stage_covariance(0.1, 1)


def test_bad_turbulence_steps(model):
    with pytest.raises(InputError, match="turbulence_steps must be an integer >= 1, got 0"):
        FilterModel(model, SUITE, wind_states=DRYDEN, turbulence_steps=0)


@pytest.fixture(scope="module")
def turbulent(model):
    """A 20 s flight in W20 = 5 m/s turbulence, its samples and the filter model with the
    flight's RK4 steps per filter step (the simulator's split of the grid's intervals)."""
    flight = thrust_flight(model, 20.0, DrydenTurbulence.low_altitude(20.0, 5.0, 20.0, seed=3))
    steps = int(np.ceil(np.max(np.diff(flight.t)) / IntegratorOptions().rk4_max_step))
    fm = FilterModel(model, SUITE, wind_states=DRYDEN, turbulence_steps=steps)
    meas = SUITE.measure(model, flight, seed=3)
    return fm, meas, fm.truth(meas)


def test_the_process_noise_is_the_flights_one_step_mismatch(model, turbulent):
    """Along the true turbulent flight, the filter model's step from the true state misses the
    next true state by what ``Q`` says: per moving state, the mean squared mismatch over the
    mean of ``Q``'s diagonal within [0.7, 1.4] (measured 0.89-1.13; the previous model, a
    white rate of intensity ``σ √(2/τ)`` held over the step, gave 0.51 for the north wind and
    1.7 for the altitude over 3 seeds x 60 s)."""
    fm, meas, X = turbulent
    k = X.shape[0] - 1
    calm = np.zeros((model.nw, k))
    step = fm.step_function(DT).map(k)
    mismatch = X[1:] - np.asarray(step(X[:-1].T, meas.controls[:-1].T, calm)).T
    Q = fm.process_covariance_function(DT).map(k)(X[:-1].T, meas.controls[:-1].T, calm)
    diag = np.asarray(Q).reshape(fm.n, fm.n, k, order="F").diagonal(axis1=0, axis2=1)
    for name in ("z", "theta", "u", "v", "w", "p", "q", "r", "Wx", "Wy", "Wz"):
        i = fm.index(name)
        ratio = np.mean(mismatch[:, i] ** 2) / np.mean(diag[:, i])
        assert 0.7 < ratio < 1.4, (name, ratio)


def test_the_gnss_velocity_variance_is_the_latencys(model, turbulent):
    """The GNSS fix is 0.1 s old: its velocity differs from the compensated output at the true
    state by the wind's change over the latency, which the variance carries (within
    [0.65, 1.55] of the residual's mean square over the 100 fixes; the variance of the
    instantaneous rate, used before, gave 0.1-0.5)."""
    fm, meas, X = turbulent
    xs, us, ws = fm.symbols()
    h = ca.Function("h", [xs, us, ws], [fm.measurement_expression(("gnss",), xs, us, ws)])
    r = ca.Function(
        "r", [xs, us, ws], [fm.measurement_variance_expression(("gnss",), xs, us, ws, DT)]
    )
    rows = np.flatnonzero(np.isfinite(meas.values["gnss"][:, 0]))
    rows = rows[rows > 0]
    calm = np.zeros(model.nw)
    res = np.array(
        [
            meas.values["gnss"][k] - np.asarray(h(X[k], meas.controls[k - 1], calm)).ravel()
            for k in rows
        ]
    )
    var = np.array([np.asarray(r(X[k], meas.controls[k - 1], calm)).ravel() for k in rows])
    for c, name in enumerate(SUITE["gnss"].channels):
        ratio = np.mean(res[:, c] ** 2) / np.mean(var[:, c])
        assert 0.65 < ratio < 1.55, (name, ratio)


@pytest.mark.slow
def test_the_ekf_is_consistent_in_turbulence_over_seeds(model):
    """10 seeds x 30 s in W20 = 5 m/s turbulence, Dryden wind states, the default floor: no run
    stops, the seed-averaged NEES and NIS near their dimensions."""
    steps = 2  # the flights' RK4 steps per 0.1 s interval (thrust_flight's grid)
    fm = FilterModel(model, SUITE, wind_states=DRYDEN, turbulence_steps=steps)
    ekf = EKF(fm, codegen="auto")
    nees, nis, dof = [], [], None
    for seed in range(10):
        wind = DrydenTurbulence.low_altitude(20.0, 5.0, 20.0, seed=seed)
        meas = SUITE.measure(model, thrust_flight(model, 30.0, wind), seed=seed)
        x0 = fm.truth(meas)[0]
        _, cov = fm.prior(x0[fm.model_slice], 0.3)
        res = ekf.run(meas, fm.draw(x0, cov, 1000 + seed), cov)
        assert not res.partial, res.message
        nees.append(res.nees[1:])
        nis.append(res.nis[1:])
        dof = res.nis_dof[1:]
    n = consistency_summary(nees, fm.n)
    s = consistency_summary(nis, dof)
    assert 0.85 < n["mean_normalised"] < 1.2 and n["inside"] > 0.6
    assert 0.9 < s["mean_normalised"] < 1.1 and s["inside"] > 0.7
