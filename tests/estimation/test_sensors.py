"""The sensors: their expressions against the physics and finite differences, their noise
statistics, reproducibility, and the sensor file's checks."""

import casadi as ca
import numpy as np
import pytest

from airship_casadi import AirshipParams, simulate
from airship_casadi.errors import InputError
from airship_casadi.estimation import SENSOR_KINDS, Sensor, SensorSuite
from airship_casadi.estimation.sensors import wrap_angle

G = AirshipParams.as500().gravity  # the parameters' g (m/s^2)


@pytest.fixture(scope="module")
def flight(model):
    """60 s of the paper's thrust scenario (20 N from hover), sampled every 0.1 s."""
    return simulate(
        model,
        model.hover_state(20.0),
        np.arange(0.0, 60.05, 0.1),
        controls={"T_main": 20.0},
        integrator={"method": "rk4"},
    )


def _point(model):
    """A state with every entry non-trivial, controls and a changing wind."""
    lay = model.layout
    x = lay.state.vector(
        x=3.0,
        y=-2.0,
        z=-25.0,
        phi=0.05,
        theta=0.12,
        psi=0.7,
        u=6.0,
        v=0.4,
        w=0.3,
        p=0.01,
        q=-0.02,
        r=0.03,
        m_fuel_1=1.5,
    )
    u = lay.control.vector(T_main=20.0, T_tail=1.0, gamma=0.1, delta_e=0.05, delta_r=-0.03)
    wind = lay.wind.vector(Wx=2.0, Wy=-1.0, Wz=0.2, dWx=0.1, dWy=0.05, dWz=-0.02)
    return x, u, wind


@pytest.mark.parametrize("kind", SENSOR_KINDS)
def test_measurement_jacobians_match_finite_differences(model, kind):
    suite = SensorSuite.default(vanes=True)
    sensor = suite[kind]
    h = suite.function(model, sensor, latency=True)
    xs = ca.SX.sym("x", model.nx)
    us, ws = ca.SX.sym("u", model.nu), ca.SX.sym("w", model.nw)
    b = ca.SX.sym("b", len(sensor.bias_names))
    H = ca.Function("H", [xs, us, ws, b], [ca.jacobian(h(xs, us, ws, b), xs)])
    x, u, wind = _point(model)
    bias = 0.01 * np.arange(1, len(sensor.bias_names) + 1)
    exact = np.asarray(H(x, u, wind, bias))
    fd = np.zeros_like(exact)
    for i in range(model.nx):
        e = np.zeros(model.nx)
        e[i] = 1e-6 * max(1.0, abs(x[i]))
        up = np.asarray(h(x + e, u, wind, bias)).ravel()
        down = np.asarray(h(x - e, u, wind, bias)).ravel()
        fd[:, i] = (up - down) / (2 * e[i])
    np.testing.assert_allclose(exact, fd, rtol=1e-5, atol=1e-6)


def test_imu_reads_minus_gravity_at_rest_and_the_model_acceleration(model):
    suite = SensorSuite.default()
    imu = suite.function(model, suite["imu"])
    lay = model.layout
    x = model.hover_state(20.0)
    y = np.asarray(imu(x, model.controls(), lay.wind.zeros(), np.zeros(6))).ravel()
    np.testing.assert_allclose(y, [0, 0, -G, 0, 0, 0], atol=1e-9)
    # calm, no rotation: specific force = U̇ − R g, with U̇ from the model's f
    x, u, _ = _point(model)
    x[lay.state.slice("rates")] = 0.0
    calm = lay.wind.zeros()
    udot = model.xdot(x, u, calm)[lay.state.slice("velocity")]
    st = lay.state.split(x)
    th, ph = st["theta"], st["phi"]
    g_body = G * np.array([-np.sin(th), np.sin(ph) * np.cos(th), np.cos(ph) * np.cos(th)])
    y = np.asarray(imu(x, u, calm, np.zeros(6))).ravel()
    np.testing.assert_allclose(y[:3], udot - g_body, atol=1e-9)
    # an IMU away from the CV adds the rotation's acceleration of its point
    x, u, wind = _point(model)
    r = np.array([0.5, -0.2, 1.0])
    away = SensorSuite([Sensor("imu", {"position": tuple(r)})])
    at_r = np.asarray(away.function(model, away["imu"])(x, u, wind, np.zeros(6))).ravel()
    at_cv = np.asarray(imu(x, u, wind, np.zeros(6))).ravel()
    w = x[lay.state.slice("rates")]
    wdot = model.xdot(x, u, wind)[lay.state.slice("rates")]
    np.testing.assert_allclose(
        at_r[:3] - at_cv[:3], np.cross(wdot, r) + np.cross(w, np.cross(w, r)), atol=1e-12
    )
    np.testing.assert_allclose(at_r[3:], w, atol=1e-15)


def test_gnss_velocity_is_the_position_rate_and_latency_looks_back(model, flight):
    suite = SensorSuite.default()
    x, u, wind = _point(model)
    gnss = suite.function(model, suite["gnss"])
    y = np.asarray(gnss(x, u, wind, np.zeros(0))).ravel()
    lay = model.layout.state
    np.testing.assert_allclose(y[3:], model.xdot(x, u, wind)[lay.slice("position")], atol=1e-12)
    # the delayed form predicts the fix of L seconds ago from the state now (first order)
    late = suite.function(model, suite["gnss"], latency=True)
    k = 400  # t = 40 s, accelerating
    now = flight.matrix(lay.names)[k]
    before = flight.matrix(lay.names)[k - 1]  # 0.1 s earlier = the latency
    ctl = flight.matrix(model.layout.control.names)[k]
    pred = np.asarray(late(now, ctl, np.zeros(6), np.zeros(0))).ravel()
    then = np.asarray(gnss(before, ctl, np.zeros(6), np.zeros(0))).ravel()
    np.testing.assert_allclose(pred, then, atol=2e-3)


def test_noise_statistics_and_biases(model, flight):
    suite = SensorSuite.default()
    lay = model.layout
    seeds = range(4)
    residuals = {k: [] for k in suite.kinds}
    for seed in seeds:
        meas = suite.measure(model, flight, seed=seed)
        for s in suite.sensors:
            h = suite.function(model, s).map(meas.t.size)
            states = np.column_stack(
                [np.interp(meas.t - s.latency, flight.t, flight[n]) for n in lay.state.names]
            )
            clean = np.asarray(
                h(
                    states.T,
                    meas.controls.T,
                    np.zeros((model.nw, meas.t.size)),
                    meas.biases[s.kind].T,
                )
            ).T
            r = meas.values[s.kind] - clean
            ok = np.all(np.isfinite(r), axis=1)
            if s.kind == "magnetometer":
                r = wrap_angle(r)
            residuals[s.kind].append(r[ok])
    for s in suite.sensors:
        r = np.vstack(residuals[s.kind])
        n = r.shape[0]
        sd = np.sqrt(s.variance)
        # mean within 4.5 sigma of its sampling error; std within 10 %
        assert np.all(np.abs(r.mean(axis=0)) < 4.5 * sd / np.sqrt(n)), s.kind
        np.testing.assert_allclose(r.std(axis=0), sd, rtol=0.1, err_msg=s.kind)
    # rates: gnss every other IMU step, the gauge every 10th
    meas = suite.measure(model, flight, seed=0)
    assert np.isfinite(meas.values["gnss"][:, 0]).sum() == 300  # first fix (t = 0) is too early
    assert np.isfinite(meas.values["fuel_gauge"][:, 0]).sum() == 61
    # the gauge reads in quanta of 0.02 kg; its offset is constant, the IMU's walks
    g = meas.values["fuel_gauge"][np.isfinite(meas.values["fuel_gauge"][:, 0]), 0]
    np.testing.assert_allclose(g / 0.02, np.round(g / 0.02), atol=1e-9)
    assert np.ptp(meas.biases["fuel_gauge"]) == 0.0
    assert np.ptp(meas.biases["imu"][:, 0]) > 0.0


def test_imu_bias_spread_and_walk_over_seeds(model, flight):
    suite = SensorSuite([Sensor("imu")])
    imu = suite["imu"]
    first, growth = [], []
    for seed in range(100):
        b = suite.measure(model, flight, seed=seed).biases["imu"]
        first.append(b[0])
        growth.append(b[-1] - b[0])
    # 100 seeds: a standard deviation known to about 7 %; 20 % is three of those
    np.testing.assert_allclose(np.std(first, axis=0), imu.bias_std, rtol=0.2)
    # a random walk: the spread grows as walk * sqrt(elapsed time)
    np.testing.assert_allclose(
        np.std(growth, axis=0), imu.bias_walk * np.sqrt(flight.t[-1]), rtol=0.2
    )


def test_seeded_noise_is_reproducible(model, flight):
    suite = SensorSuite.default()
    a, b = (suite.measure(model, flight, seed=7) for _ in range(2))
    c = suite.measure(model, flight, seed=8)
    for k in suite.kinds:
        np.testing.assert_array_equal(a.values[k], b.values[k])
    assert not np.allclose(np.nan_to_num(a.values["imu"]), np.nan_to_num(c.values["imu"]))


def test_sensor_file_round_trip_and_errors(tmp_path, model, flight):
    suite = SensorSuite.default(vanes=True)
    path = tmp_path / "sensors.toml"
    path.write_text(suite.to_toml())
    again = SensorSuite.from_toml(path)
    assert [s.settings for s in again.sensors] == [s.settings for s in suite.sensors]

    def bad(text, match):
        path.write_text(text)
        with pytest.raises(InputError, match=match):
            SensorSuite.from_toml(path)

    imu = suite["imu"]
    body = "\n".join(
        f"{k} = {v!r}"
        for k, v in imu.settings.items()
        if k not in ("position", "accel_noise_density", "rate")
    )
    bad(f"[sensors.imu]\n{body}\n", r"sensors\.imu\.accel_noise_density is missing")
    bad(
        f"[sensors.imu]\n{body}\naccel_noise_density = -1e-3\n",
        r"sensors\.imu\.accel_noise_density must be >= 0",
    )
    bad(
        f"[sensors.imu]\n{body}\naccel_noise_density = 1e-3\nrate = 0\n",
        r"sensors\.imu\.rate must be > 0",
    )
    bad(
        f"[sensors.imu]\n{body}\naccel_noise_density = 1e-3\ncolour = 1\n",
        r"unknown field\(s\) \['colour'\]",
    )
    bad(
        "[sensors.gnss]\nhorizontal_std = 1.0\nvertical_std = 1.0\nvelocity_std = 0.1\n",
        "an imu section is required",
    )
    bad("[sensors.sonar]\n", r"unknown sensor\(s\) \['sonar'\]")
    bad("[other]\n", r"no \[sensors\] table")
    # a rate above the integrator's, and one that does not divide the IMU's period
    fast = SensorSuite([Sensor("imu", {"rate": 20.0})])
    with pytest.raises(
        InputError, match=r"sensors\.imu\.rate = 20 Hz is above the integrator's 10 Hz"
    ):
        fast.measure(model, flight)
    odd = SensorSuite([Sensor("imu"), Sensor("gnss", {"rate": 3.0})])
    with pytest.raises(InputError, match=r"sensors\.gnss\.rate = 3 Hz: its period must be a whole"):
        odd.measure(model, flight)
    with pytest.raises(InputError, match=r"sensors\.imu\.rate = 10 Hz must be the fastest"):
        SensorSuite([Sensor("imu"), Sensor("baro", {"rate": 20.0})])
    with pytest.raises(InputError, match=r"sensors\.imu\.position must be three numbers"):
        Sensor("imu", {"position": [0, 1]})
