"""The sensors read piece by piece along a flight; the filters stepped one IMU period at a time."""

import itertools

import numpy as np
import pytest

from airship_casadi import AirshipModel, AirshipParams, simulate
from airship_casadi.errors import InputError
from airship_casadi.estimation import (
    EKF,
    SENSOR_FIELDS,
    FilterModel,
    OnlineEstimator,
    Sensor,
    SensorStream,
    SensorSuite,
)
from airship_casadi.trajectory import Trajectory


@pytest.fixture(scope="module")
def model():
    return AirshipModel(AirshipParams.as500())


@pytest.fixture(scope="module")
def flight(model):
    return simulate(
        model,
        model.hover_state(20.0),
        np.arange(0.0, 6.05, 0.1),
        controls={"T_main": 20.0},
        integrator={"method": "rk4"},
    )


def _pieces(flight: Trajectory, edges):
    """The flight cut at the sample indices ``edges`` (each piece's last sample is the next's
    first), as the closed loop gives it."""
    for a, b in itertools.pairwise(edges):
        keep = slice(a, b + 1)
        yield Trajectory(flight.t[keep], {n: flight[n][keep] for n in flight.names})


def _noiseless() -> SensorSuite:
    """Every sensor with no noise, no bias, no quantum (the GNSS's latency kept)."""
    sensors = []
    for kind, spec in SENSOR_FIELDS.items():
        settings = {name: 0.0 for name, (_, _, rule, _) in spec.items() if rule == "noise"}
        sensors.append(Sensor(kind, settings))
    return SensorSuite(sensors)


def test_the_stream_reads_what_the_batch_measures(model, flight):
    """Noiseless, the readings piece by piece equal the batch's on the whole flight: the same
    rates, phases and GNSS latency across the pieces' boundaries."""
    suite = _noiseless()
    batch = suite.measure(model, flight, seed=0)
    stream = SensorStream(suite, model, step=0.1, seed=0)
    rows = {k: [] for k in suite.kinds}
    for i, piece in enumerate(_pieces(flight, [0, 10, 25, 40, 60])):
        meas = stream.read(piece)
        for k in suite.kinds:
            rows[k].append(meas.values[k] if i == 0 else meas.values[k][1:])
    for k in suite.kinds:
        got = np.vstack(rows[k])
        assert np.array_equal(np.isnan(got), np.isnan(batch.values[k])), k
        ok = np.isfinite(got)
        assert np.allclose(got[ok], batch.values[k][ok], rtol=1e-12, atol=1e-9), k
    assert np.isfinite(batch.values["gnss"]).any() and np.isnan(batch.values["gnss"][0]).all()


def test_the_stream_is_seeded_and_its_noise_and_biases_are_the_sensors(model, flight):
    suite = SensorSuite.default()

    def read(seed):
        stream = SensorStream(suite, model, step=0.1, seed=seed)
        return [stream.read(p) for p in _pieces(flight, [0, 30, 60])]

    a, b, c = read(4), read(4), read(5)
    assert np.array_equal(a[1].values["imu"], b[1].values["imu"], equal_nan=True)
    assert not np.array_equal(a[1].values["imu"], c[1].values["imu"], equal_nan=True)
    clean = _noiseless().measure(model, flight, seed=0).values["baro"][::1]
    got = np.vstack([a[0].values["baro"], a[1].values["baro"][1:]])
    noise = (got - clean)[np.isfinite(got)]
    assert noise.size == 61 and 0.3 < noise.std() < 0.7  # the barometer's 0.5 m
    # the IMU biases: drawn at take-off, walking on across the pieces
    bias = np.vstack([a[0].biases["imu"], a[1].biases["imu"][1:]])
    assert np.array_equal(a[0].biases["imu"][-1], a[1].biases["imu"][0])
    assert np.all(np.abs(np.diff(bias, axis=0)) < 1e-3) and np.any(np.abs(bias[0]) > 1e-4)


def test_a_sensor_faster_than_the_plant_step_is_refused(model):
    with pytest.raises(InputError, match=r"sensors.imu.rate = 10 Hz is above the integrator's 5"):
        SensorStream(SensorSuite.default(), model, step=0.2, seed=0)


def test_the_online_ekf_is_the_batch_ekf(model, flight):
    """Stepped piece by piece on the batch's measurements, the online EKF gives the batch's
    estimates."""
    fm = FilterModel(model, SensorSuite.default().without("fuel_gauge"))
    short = Trajectory(flight.t[:21], {n: flight[n][:21] for n in flight.names})
    meas = fm.suite.measure(model, short, seed=2)
    guess = model.hover_state(20.0, fuel=[1.6])
    mean, cov = fm.prior(guess, fuel_std=0.5)
    ekf = EKF(fm)
    batch = ekf.run(meas, mean, cov)
    online = OnlineEstimator(ekf, mean, cov)
    truth = fm.truth(meas)
    for a, b in ((0, 8), (8, 20)):
        keep = slice(a, b + 1)
        part = type(meas)(
            meas.t[keep],
            {k: v[keep] for k, v in meas.values.items()},
            meas.controls[keep],
            {k: v[keep] for k, v in meas.biases.items()},
        )
        assert online.advance(part, truth[keep])
    res = online.result()
    assert np.allclose(res.mean, batch.mean, rtol=0, atol=1e-12)
    assert np.allclose(res.nees[1:], batch.nees[1:], rtol=1e-9)
    with pytest.raises(InputError, match="measurements start at"):
        online.advance(part, truth[keep])


@pytest.mark.parametrize("fuel_off", [0.0, 0.5])
def test_the_ekf_stepped_in_one_call_per_piece_is_the_ekf_row_by_row(model, flight, fuel_off):
    """``batched`` (one ``EKF.steps`` per piece, checks vectorised) against one ``EKF.step``
    per row on the same readings: the same estimates, NIS and NEES, and a filter sure of a
    wrong fuel (``fuel_off`` kg) stopped at the same step with the same message."""
    fm = FilterModel(model, SensorSuite.default().without("fuel_gauge"))
    mean, cov = fm.prior(model.hover_state(20.0), fuel_std=1e-4 if fuel_off else 0.5)
    mean[fm.index("m_fuel_1")] -= fuel_off
    ekf = EKF(fm)
    runs = {}
    for batched in (False, True):
        stream = SensorStream(fm.suite, model, step=0.1, seed=5)
        online = OnlineEstimator(ekf, mean, cov, batched=batched)
        for piece in _pieces(flight, [0, 25, 60]):
            meas = stream.read(piece)
            if not online.advance(meas, fm.truth(meas)):
                break
        runs[batched] = online
    a, b = (runs[k].result() for k in (False, True))
    assert a.t.size == b.t.size and np.array_equal(a.t, b.t)
    assert np.allclose(b.mean, a.mean, rtol=1e-12, atol=1e-12)
    assert np.allclose(b.std, a.std, rtol=1e-10, atol=1e-15)
    assert np.allclose(b.nis, a.nis, rtol=1e-9, equal_nan=True)
    assert np.array_equal(a.nis_dof, b.nis_dof) and a.nis_dof[1:].min() > 0
    assert np.allclose(b.nees, a.nees, rtol=1e-9, equal_nan=True)
    assert (a.partial, a.message) == (b.partial, b.message)
    assert a.partial == bool(fuel_off) and (not fuel_off or "diverged" in b.message)
    np.testing.assert_allclose(runs[True].cov, runs[False].cov, rtol=1e-10, atol=1e-15)


def test_the_first_step_with_a_problem_is_found_in_a_batch():
    from airship_casadi.estimation.online import _good_steps

    covs = np.tile(np.eye(3), (5, 1, 1))
    means = np.zeros((5, 3))
    assert _good_steps(means, covs) == 5
    covs[3, 0, 0] = -1.0  # not positive definite
    assert _good_steps(means, covs) == 3
    means[1, 2] = np.nan
    assert _good_steps(means, covs) == 1
