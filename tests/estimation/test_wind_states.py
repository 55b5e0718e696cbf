"""The wind as filter states: off by default (the filters' functions unchanged), the step and
noise terms they add, the Dryden derivation, observability along the thrust run, the EKF
finding a steady crosswind, and the errors."""

import math

import casadi as ca
import numpy as np
import pytest
from flights import thrust_flight

from airship_casadi.errors import InputError
from airship_casadi.estimation import EKF, UKF, FilterModel, SensorSuite
from airship_casadi.estimation.consistency import observability
from airship_casadi.estimation.filter_model import WindStates
from airship_casadi.settings import rk4_step
from airship_casadi.wind.profiles import SteadyWind

SUITE = SensorSuite.default().without("fuel_gauge")
WALK = WindStates((0.05, 0.05, 0.02))


def _point(model, fm):
    """An augmented state with every model state, bias and wind entry non-zero."""
    rng = np.random.default_rng(0)
    xa = np.zeros(fm.n)
    xa[fm.model_slice] = model.hover_state(20.0) + 0.01 * rng.standard_normal(model.nx)
    xa[fm.model_slice.stop :] = 0.01 * rng.standard_normal(fm.n - model.nx)
    return xa


def test_off_by_default_the_filters_functions_are_the_plain_model(model):
    fm = FilterModel(model, SUITE)
    assert fm.wind_states is None and fm.wind_slice == slice(fm.n, fm.n) and fm.n == 19
    xa, u, wind = fm.symbols()
    xm, p = xa[fm.model_slice], xa[fm.model_slice.stop :]
    plain = rk4_step(lambda xs, s: model.f(xs, u, wind), xm, 0.1)
    direct = ca.Function("direct", [xa, u, wind], [ca.vertcat(plain, p)])
    x0 = _point(model, fm)
    args = (x0, model.layout.control.vector(T_main=20.0, delta_e=0.05), [1.0, -2.0, 0.5, 0.1, 0, 0])
    assert np.array_equal(np.asarray(fm.step_function(0.1)(*args)), np.asarray(direct(*args)))
    # the process and measurement noise are the constant ones, exactly
    q = fm.process_covariance_expression(xa, u, wind, 0.1)
    assert isinstance(q, ca.DM) and np.array_equal(np.asarray(q), fm.process_covariance(0.1))
    r = fm.measurement_variance_expression(SUITE.kinds, xa, u, wind, 0.1)
    assert np.array_equal(np.asarray(r).ravel(), fm.measurement_variance(SUITE.kinds))


def test_the_wind_states_feed_the_model_and_carry_their_noise(model):
    fm = FilterModel(model, SUITE, wind_states=WALK)
    assert fm.names[-3:] == ("Wx", "Wy", "Wz") and fm.n == 22
    lay = model.layout
    x0 = _point(model, fm)
    u = lay.control.vector(T_main=20.0)
    calm = lay.wind.zeros()
    step = np.asarray(fm.step_function(0.1)(x0, u, calm)).ravel()
    # a random walk holds the wind over the step: the model's step in that steady wind
    w_in = lay.wind.vector(dict(zip(("Wx", "Wy", "Wz"), x0[fm.wind_slice], strict=True)))
    plain = FilterModel(model, SUITE).step_function(0.1)
    ref = np.asarray(plain(x0[: fm.wind_slice.start], u, w_in)).ravel()
    np.testing.assert_allclose(step[: fm.wind_slice.start], ref, rtol=1e-13, atol=1e-13)
    assert np.array_equal(step[fm.wind_slice], x0[fm.wind_slice])
    Q = np.asarray(fm.process_covariance_function(0.1)(x0, u, calm))
    wind = fm.wind_slice
    # the wind rate's white part moves the wind by dt per unit: q² dt on the wind states
    np.testing.assert_allclose(np.diag(Q)[wind], np.square(WALK.intensity) * 0.1, rtol=1e-12)
    # ... and the air-relative velocity through the model (with it correlated)
    vel = lay.state.indices("velocity")
    assert np.all(np.diag(Q)[vel] > 10 * fm.process_covariance(0.1).diagonal()[vel])
    assert abs(Q[lay.state.index("u"), fm.index("Wx")]) > 0
    np.testing.assert_allclose(Q, Q.T, atol=1e-18)
    # the IMU reads the wind's rate (added mass) and the GNSS velocity's latency compensation
    # its effect over 0.1 s: their variances grow; the gyros', positions' and baro's do not
    xs, us, ws = fm.symbols()
    kinds = ("imu", "gnss", "baro")
    r_expr = fm.measurement_variance_expression(kinds, xs, us, ws, 0.1)
    r = np.asarray(ca.Function("r", [xs, us, ws], [r_expr])(x0, u, calm)).ravel()
    base = fm.measurement_variance(kinds)
    channels = [c for k in kinds for c in SUITE[k].channels]
    at = {c: channels.index(c) for c in channels}
    accel = [at[c] for c in ("imu_fx", "imu_fy", "imu_fz")]
    assert np.all(r[accel] > 10 * base[accel])
    vel = [at[c] for c in ("gnss_vn", "gnss_ve", "gnss_vd")]
    assert np.all(r[vel] > base[vel])
    same = [at[c] for c in ("imu_wx", "imu_wy", "imu_wz", "gnss_x", "gnss_y", "gnss_z")]
    np.testing.assert_array_equal(r[same], base[same])
    assert r[at["baro_altitude"]] == base[at["baro_altitude"]]


def test_the_dryden_wind_states():
    ws = WindStates.dryden(altitude=20.0, wind_speed_20ft=5.0, airspeed=20.0)
    from airship_casadi.wind.profiles import FT, low_altitude_scales

    su, sw, lu, lw = low_altitude_scales(20.0 / FT, 5.0)
    np.testing.assert_allclose(ws.tau, (lu / 20.0, lu / 20.0, lw / 20.0), rtol=1e-14)
    np.testing.assert_allclose(ws.start_std, (su, su, sw), rtol=1e-14)
    # the Gauss–Markov process of that sigma and tau: q = sigma sqrt(2 / tau)
    np.testing.assert_allclose(ws.intensity[0], su * math.sqrt(2 * 20.0 / lu), rtol=1e-14)

    # the rate over the package's band [1e-3, 1e2] V/L: for u, in closed form
    # sigma² (2/pi) (V/L)² [a − atan a] between the band's ends
    def closed(a):
        return a - math.atan(a)

    var = su**2 * 2 / math.pi * (20.0 / lu) ** 2 * (closed(100.0) - closed(1e-3))
    assert ws.rate_std[0] == pytest.approx(math.sqrt(var), rel=1e-4)
    assert ws.rate_variance(0.1)[2] == pytest.approx(ws.rate_std[2] ** 2)
    assert WindStates((0.1, 0.1, 0.1)).rate_variance(0.1) == pytest.approx([0.1] * 3)


def test_air_data_and_gnss_make_the_wind_observable(model):
    truth = thrust_flight(model, 60.0)
    x = np.array([truth[n][-1] for n in model.layout.state.names])
    u = model.layout.control.vector(T_main=20.0)

    def rank(suite, ws):
        fm = FilterModel(model, suite, wind_states=ws)
        xa = np.zeros(fm.n)
        xa[fm.model_slice] = x
        sv = observability(fm, xa, u, suite.kinds, steps=30)
        return int(np.sum(sv > sv[0] * 1e-9)), fm.n

    assert rank(SUITE, None) == (19, 19)
    assert rank(SUITE, WALK) == (22, 22)
    full, n = rank(SUITE.without("gnss"), WALK)
    assert full <= n - 3  # without GNSS the wind and the position are not observable
    with pytest.raises(InputError, match="steps must be >= 1"):
        observability(FilterModel(model, SUITE), np.zeros(19), u, SUITE.kinds, steps=0)


@pytest.mark.parametrize("kind", ["ekf", pytest.param("ukf", marks=pytest.mark.slow)])
def test_the_filters_find_a_steady_crosswind(model, kind):
    flight = thrust_flight(model, 20.0, SteadyWind((0.0, 3.0, 0.0)))
    fm = FilterModel(model, SUITE, wind_states=WALK)
    meas = SUITE.measure(model, flight, seed=2)
    truth = fm.truth(meas)
    assert truth[-1, fm.index("Wy")] == pytest.approx(3.0)
    x0 = truth[0].copy()
    x0[fm.wind_slice] = 0.0  # the filter starts calm
    _, cov = fm.prior(x0[fm.model_slice], 0.3)
    cov[fm.wind_slice, fm.wind_slice] = np.diag([4.0, 4.0, 1.0])
    res = (EKF if kind == "ekf" else UKF)(fm).run(meas, x0, cov)
    assert not res.partial, res.message
    err = res.mean[-1] - truth[-1]
    for name in ("Wx", "Wy", "Wz"):
        i = fm.index(name)
        assert abs(err[i]) < 3 * res.std[-1, i] and abs(err[i]) < 0.3, name
    # without wind states the same filter diverges on the same data: the air data and the GNSS
    # disagree by the wind
    plain = FilterModel(model, SUITE)
    start = plain.prior(truth[0, plain.model_slice], 0.3)
    assert EKF(plain).run(meas, *start).partial


def test_bad_wind_states(model):
    with pytest.raises(InputError, match=r"wind_states.intensity must be 3 finite numbers >= 0"):
        WindStates((-1.0, 0.0, 0.0))
    with pytest.raises(InputError, match=r"wind_states.tau must be 3 numbers > 0 s"):
        WindStates((0.1,) * 3, tau=(0.0, 1.0, 1.0))
    with pytest.raises(InputError, match=r"wind_states.start_std must be 3 finite numbers > 0"):
        WindStates((0.1,) * 3, start_std=0.0)
    with pytest.raises(InputError, match=r"wind_states.rate_std must be 3 finite numbers >= 0"):
        WindStates((0.1,) * 3, rate_std=(math.nan, 0, 0))
    with pytest.raises(InputError, match="sigma must be > 0 m/s and tau finite"):
        WindStates.gauss_markov(0.0, 5.0)
    with pytest.raises(InputError, match="airspeed must be > 0 m/s"):
        WindStates.dryden(20.0, 5.0, 0.0)
    with pytest.raises(InputError, match="gust amplitude must be finite and length > 0 s"):
        WindStates.gust(3.0, 0.0)
    with pytest.raises(InputError, match="wind_states must be a WindStates or None"):
        FilterModel(model, SUITE, wind_states=(0.1, 0.1, 0.1))


def test_the_ekf_step_and_its_jacobian_carry_the_wind_states(model):
    """The EKF's variational RK4 step (``ekf._step_and_jacobian``) with wind states: the filter
    model's step and its AD Jacobian, wind rows and columns included, to rounding."""
    from airship_casadi.estimation.ekf import _step_and_jacobian

    fm = FilterModel(model, SUITE, wind_states=WindStates.gauss_markov((1.0, 1.0, 0.5), 30.0))
    xa, u, wind = fm.symbols()
    x_var, phi_var = _step_and_jacobian(fm, xa, u, wind, 0.1)
    x_ad = fm.step_expression(xa, u, wind, 0.1)
    both = ca.Function("both", [xa, u, wind], [x_var, phi_var, x_ad, ca.jacobian(x_ad, xa)])
    args = (_point(model, fm), model.layout.control.vector(T_main=20.0, delta_e=0.05), [0.0] * 6)
    xv, pv, xd, pd = (np.asarray(a) for a in both(*args))
    np.testing.assert_allclose(xv, xd, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(pv, pd, rtol=1e-10, atol=1e-12)
    assert np.abs(pv[fm.model_slice, fm.wind_slice]).max() > 1e-4  # the wind moves the airship
