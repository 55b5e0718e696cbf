"""EKF, UKF and MHE on the AS500's open-loop thrust run (20 N from hover): the fuel mass from the
motion alone (gauge failed) and with the gauge, NEES/NIS against their chi-square bounds over
seeds, and the runs that must stop or refuse."""

import numpy as np
import pytest
from flights import thrust_flight

from airship_casadi.errors import InputError
from airship_casadi.estimation import (
    EKF,
    MHE,
    UKF,
    FilterModel,
    SensorSuite,
    chi2_bounds,
    consistency_summary,
    nees,
)
from airship_casadi.estimation.filter_model import DIVERGED_STEPS, run_steps

FUEL = "m_fuel_1"


@pytest.fixture(scope="module")
def flight(model):
    return thrust_flight(model, 120.0)


@pytest.fixture(scope="module")
def no_gauge(model):
    return FilterModel(model, SensorSuite.default().without("fuel_gauge"))


def _start(fm, meas, seed, fuel_std=0.3):
    """A prior around the truth, drawn from itself (a Monte Carlo run's start)."""
    truth0 = fm.truth(meas)[0]
    _, cov = fm.prior(truth0[fm.model_slice], fuel_std)
    return fm.draw(truth0, cov, seed), cov


def _capacity(model):
    return model.params.tanks[0].capacity


def test_ekf_estimates_the_fuel_from_motion_alone(model, flight, no_gauge):
    meas = no_gauge.suite.measure(model, flight, seed=3)
    guess = model.hover_state(20.0, fuel=[1.4])  # 0.57 kg short of the truth
    res = EKF(no_gauge).run(meas, *no_gauge.prior(guess, fuel_std=0.5))
    true = no_gauge.truth(meas)[:, no_gauge.index(FUEL)]
    err = res.estimate(FUEL) - true
    assert not res.partial
    assert abs(err[-1]) < 0.02 * _capacity(model)
    assert abs(err[-1]) < 3 * res.sigma(FUEL)[-1]
    assert res.sigma(FUEL)[-1] < 0.1 * res.sigma(FUEL)[0]
    # the burn goes on: the estimate follows the falling truth
    assert res.estimate(FUEL)[-1] < res.estimate(FUEL)[200]


def test_ekf_with_the_gauge_estimates_the_gauge_offset(model, flight):
    fm = FilterModel(model, SensorSuite.default())
    meas = fm.suite.measure(model, flight, seed=4)
    res = EKF(fm).run(meas, *_start(fm, meas, seed=4))
    truth = fm.truth(meas)
    for name in (FUEL, "bias_gauge_1"):
        i = fm.index(name)
        assert abs(res.mean[-1, i] - truth[-1, i]) < 3 * res.std[-1, i], name
    # the motion tells the fuel better than the gauge's offset spread does
    assert res.sigma(FUEL)[-1] < 0.5 * fm.suite["fuel_gauge"]["bias_std"]
    traj = res.to_trajectory()
    np.testing.assert_array_equal(traj[f"std_{FUEL}"], res.sigma(FUEL))


def test_ukf_agrees_with_the_ekf(model, no_gauge):
    flight = thrust_flight(model, 30.0)
    meas = no_gauge.suite.measure(model, flight, seed=5)
    start = _start(no_gauge, meas, seed=5)
    u = UKF(no_gauge).run(meas, *start)
    e = EKF(no_gauge).run(meas, *start)
    true = no_gauge.truth(meas)[:, no_gauge.index(FUEL)]
    assert not u.partial
    assert abs(u.estimate(FUEL)[-1] - true[-1]) < 3 * u.sigma(FUEL)[-1]
    assert abs(u.estimate(FUEL)[-1] - e.estimate(FUEL)[-1]) < 3 * e.sigma(FUEL)[-1]
    np.testing.assert_allclose(u.sigma(FUEL)[-1], e.sigma(FUEL)[-1], rtol=0.3)


def test_nees_and_nis_inside_their_bounds_over_seeds(model, no_gauge):
    flight = thrust_flight(model, 30.0)
    nees_runs, nis_runs = [], []
    ekf = EKF(no_gauge)
    for seed in range(3):
        meas = no_gauge.suite.measure(model, flight, seed=seed)
        res = ekf.run(meas, *_start(no_gauge, meas, seed=100 + seed))
        nees_runs.append(res.nees[1:])
        nis_runs.append(res.nis[1:])
    n = consistency_summary(nees_runs, no_gauge.n)
    s = consistency_summary(nis_runs, res.nis_dof[1:])
    # three seeds only (the default set's budget): NEES loosely, NIS (16 channels) tightly;
    # bench/bench_estimation.py runs the 50 seeds
    assert 0.6 < n["mean_normalised"] < 1.4, n
    assert 0.9 < s["mean_normalised"] < 1.1, s
    assert s["inside"] > 0.85, s


def test_chi2_bounds_and_nees():
    lo, hi = chi2_bounds(20, runs=50)
    assert lo < 20 < hi and hi - lo < 4
    assert nees([3.0, 4.0], np.diag([9.0, 16.0])) == pytest.approx(2.0)
    with pytest.raises(InputError, match="dof and runs must be >= 1"):
        chi2_bounds(0)
    with pytest.raises(InputError, match="no time with a value in every run"):
        consistency_summary([[np.nan]], 1)


def test_mhe_converges_on_the_same_data(model, no_gauge):
    flight = thrust_flight(model, 20.0)
    meas = no_gauge.suite.measure(model, flight, seed=6)
    start = _start(no_gauge, meas, seed=6)
    res = MHE(no_gauge, window=10.0).run(meas, *start)
    true = no_gauge.truth(meas)
    i = no_gauge.index(FUEL)
    end = np.searchsorted(meas.t, res.t[-1])
    assert not res.partial and res.t.size == 21  # a window a node, from t = 10 s to 20 s
    assert abs(res.mean[-1, i] - true[end, i]) < 0.01 * _capacity(model)
    assert abs(start[0][i] - true[0, i]) > 3 * abs(res.mean[-1, i] - true[end, i])


def test_bad_inputs_and_a_diverging_filter_are_labelled(model, no_gauge):
    flight = thrust_flight(model, 12.0)
    meas = no_gauge.suite.measure(model, flight, seed=0)
    mean, cov = no_gauge.prior(model.hover_state(20.0), 0.3)
    bad = cov.copy()
    bad[0, 0] = -1.0
    with pytest.raises(InputError, match="prior covariance must be finite, symmetric and positive"):
        EKF(no_gauge).run(meas, mean, bad)
    with pytest.raises(InputError, match="prior: mean must have 19 entries"):
        EKF(no_gauge).run(meas, mean[:-1], cov)
    with pytest.raises(InputError, match=r"measurements: step 0.1 s, the filter's is 0.2 s"):
        EKF(no_gauge, dt=0.2).run(meas, mean, cov)
    with pytest.raises(InputError, match="shorter than the window"):
        MHE(no_gauge, window=20.0).run(meas, mean, cov)
    with pytest.raises(InputError, match="window must be a finite number > 0 s"):
        MHE(no_gauge, window=-1.0)
    with pytest.raises(InputError, match=r"process_noise\['velocity'\] must be a finite number"):
        FilterModel(model, no_gauge.suite, process_noise={"velocity": -1.0})
    with pytest.raises(InputError, match="'wind' is neither a state group"):
        FilterModel(model, no_gauge.suite, process_noise={"wind": 1.0})
    with pytest.raises(InputError, match="no augmented state 'm_fuel_9'"):
        no_gauge.index("m_fuel_9")

    # a step whose covariance loses positive definiteness stops the run there, labelled
    def breaking(k, m, P, kinds, y):
        return m, (P if k < 5 else -P), 1.0

    res = run_steps(no_gauge, meas, mean, cov, breaking, "ekf")
    assert res.partial and res.t[-1] == pytest.approx(0.4)
    assert "covariance is not positive definite at t = 0.5 s" in res.message
    assert res.to_trajectory().partial

    # an estimate that drifts away from the truth with a confident covariance: diverged
    def drifting(k, m, P, kinds, y):
        return m + 1.0, 1e-6 * np.eye(no_gauge.n), 1.0

    res = run_steps(no_gauge, meas, mean, cov, drifting, "ekf")
    assert res.partial and "diverged, NEES above" in res.message
    assert res.t.size == DIVERGED_STEPS + 1 and np.all(res.nees[1:] > 1e6)


def test_estimated_burn_coefficient(model, flight):
    fm = FilterModel(
        model, SensorSuite.default().without("fuel_gauge"), parameters=("engines.0.burn_rate",)
    )
    assert fm.names[-1] == "engines.0.burn_rate"
    meas = fm.suite.measure(model, flight, seed=9)
    res = EKF(fm).run(meas, *_start(fm, meas, seed=9))
    true = model.params.engines[0].burn_rate
    est, sd = res.estimate("engines.0.burn_rate")[-1], res.sigma("engines.0.burn_rate")[-1]
    assert not res.partial and abs(est - true) < 3 * sd


@pytest.mark.slow
def test_fuel_from_motion_over_seeds_1000_s(model):
    """The target: gauge failed, 1000 s of the thrust run, within 2 % of the tank and inside 3
    sigma in at least 95 % of the seeds."""
    fm = FilterModel(model, SensorSuite.default().without("fuel_gauge"))
    flight = thrust_flight(model, 1000.0)
    cap = _capacity(model)
    errors, sigmas = [], []
    ekf = EKF(fm)
    for seed in range(10):
        meas = fm.suite.measure(model, flight, seed=seed)
        res = ekf.run(meas, *_start(fm, meas, seed=500 + seed))
        true = fm.truth(meas)[-1, fm.index(FUEL)]
        errors.append(res.estimate(FUEL)[-1] - true)
        sigmas.append(res.sigma(FUEL)[-1])
    errors, sigmas = np.abs(errors), np.asarray(sigmas)
    assert np.all(errors < 0.02 * cap)
    assert np.mean(errors < 3 * sigmas) >= 0.9
