"""The re-solvable NLP (``OcpSolver``): built once, re-solved from new starts with a primal-dual
warm start after a shift, for every transcription; the shift itself; bad starts."""

import numpy as np
import pytest

from airship_casadi import InputError, ParameterError
from airship_casadi.ocp import Collocation, MultipleShooting, problems

TRANSCRIPTIONS = [MultipleShooting(), Collocation(degree=3, subintervals=1)]


@pytest.fixture(scope="module", params=TRANSCRIPTIONS, ids=lambda t: t.name)
def solved(request, burning_model, normal_start):
    prob = problems.cruise(burning_model, start=normal_start, horizon=300.0, n_intervals=10)
    solver = prob.solver(request.param)
    return solver, solver.solve(guess=problems.reference_guess(prob))


def test_shift_moves_every_interval_block_by_one(solved):
    solver, plan = solved
    sh = solver.shift(plan)
    np.testing.assert_allclose(sh.t, plan.t + 30.0)
    np.testing.assert_array_equal(sh.u[:-1], plan.u[1:])
    np.testing.assert_array_equal(sh.u[-1], plan.u[-1])
    np.testing.assert_array_equal(sh.x[:-1], plan.x[1:])
    rows = solver.n_decision // solver.problem.N
    W, Ws = plan.decision.reshape(-1, rows), sh.decision.reshape(-1, rows)
    np.testing.assert_array_equal(Ws[:-1], W[1:])
    np.testing.assert_array_equal(Ws[-1], W[-1])
    assert sh.lam_g.size == plan.lam_g.size and sh.lam_x.size == plan.lam_x.size
    with pytest.raises(ParameterError, match="intervals must be"):
        solver.shift(plan, intervals=10)


def test_warm_resolve_after_a_shift_without_rebuilding(solved):
    solver, plan = solved
    nxt = solver.solve(x0=plan.x[1], t0=plan.t[1], u_prev=plan.u[0], guess=solver.shift(plan))
    assert nxt.stats.success and nxt.stats.iterations <= 4 < plan.stats.iterations
    assert nxt.stats.build_time < 0.5 * solver.build_time  # at most the warm solver, no NLP
    np.testing.assert_allclose(nxt.t[0], 30.0)
    np.testing.assert_array_equal(nxt.x[0], plan.x[1])
    # the same flight, re-planned: the overlapping controls barely move
    np.testing.assert_allclose(nxt.u[:-2], plan.u[1:-1], atol=2e-3)
    again = solver.solve(x0=plan.x[1], t0=plan.t[1], u_prev=plan.u[0], guess=nxt)
    assert again.stats.build_time == 0.0 and again.stats.iterations <= 2


def test_new_start_moves_the_plan(solved, burning_model):
    """A disturbed start (1 deg more pitch) is a parameter: the plan changes, the NLP does not."""
    solver, plan = solved
    x0 = plan.x[0].copy()
    x0[burning_model.index("theta")] += np.radians(1.0)
    moved = solver.solve(x0=x0, guess=plan)
    assert moved.stats.success
    assert np.abs(moved.u - plan.u).max() > 1e-3
    np.testing.assert_array_equal(moved.x[0], x0)


def test_start_changing_a_held_state_is_refused(solved, burning_model):
    solver, plan = solved
    x0 = plan.x[0].copy()
    x0[burning_model.index("v")] = 0.5
    with pytest.raises(InputError, match="holds"):
        solver.solve(x0=x0)
