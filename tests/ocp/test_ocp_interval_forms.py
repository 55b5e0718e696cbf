"""The RK4 interval as an MX Function calling one SX RK4 step (``inline=False`` /
``MultipleShooting(interval="calls")``) equals the inlined SX interval: same interval map, same
plan."""

import numpy as np
import pytest

from airship_casadi.cases import problems
from airship_casadi.errors import InputError
from airship_casadi.ocp import MultipleShooting
from airship_casadi.ocp.multiple_shooting import IntervalIntegrator


@pytest.fixture(scope="module")
def prob():
    return problems.cruise(horizon=40.0, n_intervals=10, transcription=MultipleShooting())


def test_calling_interval_equals_the_inlined_one(prob):
    shooting = MultipleShooting()
    inl = shooting.interval_integrator(prob, "inline")
    calls = shooting.interval_integrator(prob, "calls")
    assert shooting.substeps(prob) == 4 and inl.inline and not calls.inline
    assert calls.step.is_a("MXFunction") and inl.step.is_a("SXFunction")
    # the calling form holds one RK4 step, not `substeps` of them
    assert calls.rk4_step.n_instructions() * 2 < inl.step.n_instructions()
    rng = np.random.default_rng(1)
    n = 3
    x = prob.x0[prob.state_indices][:, None] + rng.normal(scale=0.1, size=(len(prob.states), n))
    u = prob.u0[prob.free_indices][:, None] + rng.normal(
        scale=0.1, size=(len(prob.free_indices), n)
    )
    wind = rng.normal(size=(prob.model.nw, n * inl.n_wind_samples))  # a time-varying wind
    dt = np.array([[2.0, 4.0, 7.0]])
    a = np.array(inl.mapped(n)(x, u, wind, dt))
    b = np.array(calls.mapped(n)(x, u, wind, dt))
    assert np.abs(a - x).max() > 1e-3  # it moved
    np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12)
    # on two threads (the correction's reference integration): the same numbers
    threaded = calls.mapped(n, threads=2)
    assert threaded.class_name() != calls.mapped(n).class_name()  # not the serial Map
    np.testing.assert_array_equal(np.array(threaded(x, u, wind, dt)), b)


@pytest.mark.parametrize(
    "hessian", ["objective", "exact"]
)  # exact: second derivatives through the calls
def test_calls_gives_the_same_plan(prob, hessian):
    ref = prob.solve(hessian=hessian)
    plan = prob.solve(transcription=MultipleShooting(interval="calls"), hessian=hessian)
    assert plan.stats.iterations == ref.stats.iterations
    np.testing.assert_allclose(plan.decision, ref.decision, rtol=1e-8, atol=1e-10)


def test_interval_form_is_validated(prob):
    with pytest.raises(InputError, match="interval must be one of"):
        MultipleShooting(interval="unrolled")
    with pytest.raises(InputError, match="inline must be True or False"):
        IntervalIntegrator(prob.model, 2, inline="no")
