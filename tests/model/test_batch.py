"""Batch evaluation with Function.map (serial/thread, SX/compiled) against per-point evaluation."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from airship_casadi import CodegenOptions, InputError, StateError, codegen
from airship_casadi.batch import BatchDynamics, BatchEvaluator


def _points(model, n, seed=0):
    rng = np.random.default_rng(seed)
    lay = model.layout.state
    X = np.tile(model.hover_state(20.0), (n, 1))
    X[:, lay.slice("attitude")] = rng.uniform(-0.5, 0.5, (n, 3))
    X[:, lay.slice("velocity")] = rng.normal(scale=[10, 2, 2], size=(n, 3))
    X[:, lay.slice("rates")] = rng.normal(scale=0.1, size=(n, 3))
    X[:, model.index("m_fuel_1")] = rng.uniform(0, 1.97, n)
    U = np.column_stack([rng.uniform(0, 30, n), rng.uniform(-5, 5, n), rng.uniform(-1, 1, (n, 3))])
    W = rng.normal(size=(n, 6))
    return X, U, W


@pytest.mark.parametrize("parallelization", ["serial", "thread"])
def test_batch_xdot_and_jacobians_equal_pointwise(model, parallelization):
    X, U, W = _points(model, 37)
    bd = BatchDynamics(model, parallelization=parallelization, max_threads=2)
    xdot = bd.xdot(X, U, W)
    jac = bd.jacobians(X, U, W)
    jf = model.f.jacobian()
    zero = np.zeros(model.nx)
    assert xdot.shape == (37, model.nx)
    assert jac["A"].shape == (37, model.nx, model.nx)
    assert jac["B"].shape == (37, model.nx, model.nu) and jac["E"].shape == (37, model.nx, model.nw)
    for k in (0, 11, 36):
        np.testing.assert_array_equal(xdot[k], model.xdot(X[k], U[k], W[k]))
        np.testing.assert_array_equal(jac["xdot"][k], xdot[k])
        A, B, E = (np.array(m) for m in jf(X[k], U[k], W[k], zero))
        np.testing.assert_allclose(jac["A"][k], A, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(jac["B"][k], B, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(jac["E"][k], E, rtol=1e-13, atol=1e-13)


def test_jacobians_match_finite_differences(model):
    X, U, W = _points(model, 3, seed=4)
    A = BatchDynamics(model).jacobians(X, U, W)["A"]
    h = 1e-6
    for i in model.layout.state.indices("theta", "u", "q", "m_fuel_1"):
        dx = np.zeros(model.nx)
        dx[i] = h
        fd = (model.xdot(X[1] + dx, U[1], W[1]) - model.xdot(X[1] - dx, U[1], W[1])) / (2 * h)
        np.testing.assert_allclose(A[1][:, i], fd, rtol=1e-5, atol=1e-6)


def test_broadcast_of_one_control_and_no_wind(model):
    X, U, _ = _points(model, 5)
    bd = BatchDynamics(model)
    got = bd.xdot(X, U[0])
    for k in range(5):
        np.testing.assert_array_equal(got[k], model.xdot(X[k], U[0], np.zeros(6)))


def test_mapped_function_is_built_once_per_size(model):
    bd = BatchDynamics(model)
    X, U, W = _points(model, 8)
    bd.xdot(X, U, W)
    evaluator = bd._f
    first = evaluator._batch_function(8)[0]
    bd.xdot(X[::-1], U, W)
    assert bd._f is evaluator and evaluator._batch_function(8)[0] is first
    assert set(bd._f._mapped) == {8}


def test_bad_inputs_raise(model):
    bd = BatchDynamics(model)
    X, U, W = _points(model, 4)
    with pytest.raises(StateError, match=r"states must have shape \(N, 13\)"):
        bd.xdot(X[:, model.layout.state.slice("rigid")], U, W)
    with pytest.raises(InputError, match=r"input 'u' must have shape \(4, 5\)"):
        bd.xdot(X, U[:3], W)
    bad = X.copy()
    bad[2, model.index("u")] = np.nan
    with pytest.raises(StateError, match="states must be finite"):
        bd.xdot(bad, U, W)
    with pytest.raises(ValueError, match="parallelization must be one of"):
        BatchDynamics(model, parallelization="gpu")
    x = ca.SX.sym("x", 2, 2)
    with pytest.raises(ValueError, match="dense column vector"):
        BatchEvaluator(ca.Function("g", [x], [x]))


def test_sparse_outputs_are_densified():
    s = ca.SX.sym("s", 3)
    g = ca.Function("g", [s], [ca.diag(s), s[0] * s[2]])  # 3x3 with 3 nonzeros, and a scalar
    out = BatchEvaluator(g)(np.arange(6.0).reshape(2, 3))
    np.testing.assert_array_equal(out[0], np.array([np.diag([0.0, 1, 2]), np.diag([3.0, 4, 5])]))
    np.testing.assert_array_equal(out[1], [[0.0], [15.0]])


@pytest.mark.skipif(codegen.find_compiler() is None, reason="no C compiler")
def test_compiled_batch_equals_sx_batch(model, tmp_path):
    X, U, W = _points(model, 20, seed=2)
    sx = BatchDynamics(model).jacobians(X, U, W)
    cc = BatchDynamics(model, codegen=CodegenOptions(True, cache_dir=tmp_path)).jacobians(X, U, W)
    for key in ("xdot", "A", "B", "E"):
        np.testing.assert_allclose(cc[key], sx[key], rtol=1e-12, atol=1e-12)
