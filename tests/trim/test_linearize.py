"""Linearisation: Jacobians vs finite differences, batching, reduced models, export round-trips."""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

from airship_casadi import AirshipParams, InputError, StateError
from airship_casadi.linearize import Linearizer, LinearModel, linearize_trims
from airship_casadi.trim import Trimmer


@pytest.fixture(scope="module")
def lin(model):
    return Linearizer(model)


@pytest.fixture(scope="module")
def trajectory(model):
    """A burning 20 N climb from hover with a gusty wind, sampled every 10 s (CVODES, time-varying
    model)."""
    x = ca.SX.sym("x", model.nx)
    u = model.controls(T_main=20.0, delta_e=0.05, delta_r=0.02)
    wind = np.array([2.0, -1.0, 0.3, 0.01, 0.02, 0.0])
    t = np.linspace(0.0, 200.0, 21)
    sim = ca.integrator("traj", "cvodes", {"x": x, "ode": model.f(x, u, wind)}, 0.0, t[1:])
    X = np.column_stack(
        [model.hover_state(20.0), np.asarray(sim(x0=model.hover_state(20.0))["xf"])]
    ).T
    return t, X, np.tile(u, (t.size, 1)), np.tile(wind, (t.size, 1))


def finite_differences(f, x, u, w, h=1e-6):
    cols = {}
    for key, v in (("A", x), ("B", u), ("E", w)):
        J = np.zeros((x.size, v.size))
        for i in range(v.size):
            d = np.zeros(v.size)
            d[i] = h * max(1.0, abs(v[i]))
            args = {"A": (x, u, w), "B": (x, u, w), "E": (x, u, w)}[key]
            plus = [a.copy() for a in args]
            minus = [a.copy() for a in args]
            k = "ABE".index(key)
            plus[k] = plus[k] + d
            minus[k] = minus[k] - d
            J[:, i] = (np.asarray(f(*plus)).ravel() - np.asarray(f(*minus)).ravel()) / (2 * d[i])
        cols[key] = J
    return cols


def test_jacobians_match_finite_differences(model, lin, trajectory):
    _t, X, U, W = trajectory
    k = 12  # mid-flight: moving, burning, in wind
    lm = lin.at(X[k], U[k], W[k])
    fd = finite_differences(model.f, X[k], U[k], W[k])
    for key in "ABE":
        J = getattr(lm, key)[0]
        scale = np.maximum(1.0, np.abs(fd[key]))
        assert np.max(np.abs(J - fd[key]) / scale) < 1e-6, key
    np.testing.assert_allclose(lm.xdot0[0], model.xdot(X[k], U[k], W[k]), rtol=1e-12, atol=1e-14)


def test_batch_equals_single_points(model, lin, trajectory):
    t, X, U, W = trajectory
    lm = lin.along(t, X, U, W)
    assert lm.A.shape == (21, 13, 13) and lm.B.shape == (21, 13, 5) and lm.E.shape == (21, 13, 6)
    for k in (0, 7, 20):
        one = lin.at(X[k], U[k], W[k])
        np.testing.assert_array_equal(one.A[0], lm.A[k])
        np.testing.assert_array_equal(one.B[0], lm.B[k])
        np.testing.assert_array_equal(one.E[0], lm.E[k])
    np.testing.assert_allclose(lm.t, t)
    assert lm.fuel_fraction[0] == 1.0 and np.all(np.diff(lm.fuel_fraction) < 0)  # burning
    # the fuel row: dm/dt = -burn_rate |T| -> dm_dot/dT_main = -burn_rate (tank not dry)
    fuel, thrust = model.index("m_fuel_1"), model.layout.control.index("T_main")
    assert lm.B[5, fuel, thrust] == pytest.approx(-9.563e-6, rel=1e-3)
    assert len(lm[3:6]) == 3 and lm[4].t[0] == t[4]


def test_reduced_model_keeps_the_sub_matrices(model, lin, trajectory):
    t, X, U, W = trajectory
    lm = lin.along(t, X, U, W)
    red = lm.reduce()
    assert red.state_names == ("phi", "theta", "u", "v", "w", "p", "q", "r")
    idx = [lm.state_names.index(n) for n in red.state_names]
    np.testing.assert_array_equal(red.A, lm.A[:, idx][:, :, idx])
    np.testing.assert_array_equal(red.B, lm.B[:, idx])
    np.testing.assert_array_equal(red.dropped["m_fuel_1"], X[:, model.index("m_fuel_1")])
    assert lm.reduce(["position", "w"]).state_names == (
        "phi",
        "theta",
        "psi",
        "u",
        "v",
        "p",
        "q",
        "r",
        "m_fuel_1",
    )
    # position never feeds back: its columns of A are zero
    assert np.all(lm.A[:, :, :3] == 0)
    with pytest.raises(InputError, match="cannot drop"):
        lm.reduce(["altitude"])


@pytest.mark.parametrize("suffix", [".npz", ".mat", ".json"])
def test_export_round_trip(tmp_path, lin, trajectory, suffix):
    t, X, U, W = trajectory
    lm = lin.along(t, X, U, W).reduce(["position"])
    back = LinearModel.load(lm.save(tmp_path / f"lin{suffix}"))
    for key in ("A", "B", "E", "x0", "u0", "w0", "xdot0", "t", "fuel_fraction"):
        np.testing.assert_array_equal(getattr(back, key), getattr(lm, key), err_msg=key)
    assert back.state_names == lm.state_names and back.control_names == lm.control_names
    assert back.wind_names == lm.wind_names and back.units == lm.units
    np.testing.assert_array_equal(back.dropped["z"], lm.dropped["z"])


def test_mat_file_is_readable_without_this_package(tmp_path, lin, trajectory):
    from scipy.io import loadmat

    t, X, U, W = trajectory
    lm = lin.along(t, X, U, W)
    raw = loadmat(lm.save(tmp_path / "lin.mat"))
    assert raw["A"].shape == (21, 13, 13)
    assert [s.item() for s in raw["state_names"].ravel()] == list(lm.state_names)
    assert [s.item() for s in raw["control_units"].ravel()] == ["N", "N", "rad", "rad", "rad"]
    meta = json.loads(str(raw["meta_json"][0]))
    assert meta["state_units"][lm.state_names.index("theta")] == "rad"


def test_python_control_agrees_on_the_eigenvalues(lin):
    control = pytest.importorskip("control")
    r = Trimmer(lin.model.params).steady_state({"T_main": 20.0})
    lm = linearize_trims([r], lin).reduce()
    ss = lm.to_statespace()
    assert isinstance(ss, control.StateSpace)
    assert ss.ninputs == 11 and ss.noutputs == 8 and list(ss.state_labels) == list(lm.state_names)
    ours = np.sort_complex(np.linalg.eigvals(lm.A[0]))
    theirs = np.sort_complex(np.asarray(ss.poles()))
    np.testing.assert_allclose(theirs, ours, rtol=1e-9, atol=1e-12)


def test_bad_inputs(lin, tmp_path):
    x = lin.model.hover_state()
    with pytest.raises(InputError, match="shape"):
        lin.at(x, np.zeros(4))
    with pytest.raises(StateError, match="columns"):
        lin.at(x[lin.model.layout.state.indices("position", "phi", "theta")], np.zeros(5))
    with pytest.raises(StateError, match="finite"):
        lin.at(np.full(13, np.nan), np.zeros(5))
    with pytest.raises(InputError, match="export format"):
        lin.at(x, np.zeros(5)).save(tmp_path / "lin.csv")
    with pytest.raises(InputError):
        linearize_trims([], lin)


def test_along_a_simulator_trajectory(model, lin):
    from airship_casadi.simulation import simulate

    t = np.linspace(0.0, 300.0, 31)
    traj = simulate(
        model,
        model.hover_state(20.0),
        t,
        controls=model.controls(T_main=20.0),
        wind=(1.0, 0.5, 0.0),
        meta={"scenario": "test", "case": "steady wind"},
    )
    lm = lin.along_trajectory(traj, every=3)
    ref = lin.along(
        t[::3],
        traj.matrix(model.state_names)[::3],
        traj.matrix(model.control_names)[::3],
        traj.matrix(model.wind_names)[::3],
    )
    assert len(lm) == 11 and lm.description == "trajectory test / steady wind"
    np.testing.assert_array_equal(lm.A, ref.A)
    np.testing.assert_array_equal(lm.w0[:, :3], np.tile([1.0, 0.5, 0.0], (11, 1)))
    np.testing.assert_allclose(lm.fuel_fraction, traj["m_fuel_1"][::3] / 1.97)
    with pytest.raises(InputError, match="every"):
        lin.along_trajectory(traj, every=0)


def test_along_a_named_scenario_uses_the_case_model():
    from airship_casadi.cases.scenarios import linearize_case

    normal = linearize_case("thrust", "Normal", every=500)
    frozen = linearize_case("thrust", "No burn", every=500)
    assert len(normal) == len(frozen) == 11
    from airship_casadi.cases.scenarios import main_burn_rate

    burn = main_burn_rate(AirshipParams.as500()) / 1.97  # fraction per second at 20 N
    np.testing.assert_allclose(normal.fuel_fraction, 1.0 - burn * normal.t, atol=1e-6)
    np.testing.assert_array_equal(frozen.fuel_fraction, 1.0)
    fuel = normal.state_names.index("m_fuel_1")
    assert normal.B[0, fuel, 0] < 0 and np.all(
        frozen.B[:, fuel] == 0
    )  # only the burning model burns
    with pytest.raises(InputError, match="no case"):
        linearize_case("thrust", "Sideways")
