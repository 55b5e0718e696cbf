"""The re-solvable NLP (``OcpSolver``): built once, re-solved from new starts with a primal-dual
warm start after a shift, for every transcription; the shift itself; bad starts."""

import numpy as np
import pytest

from airship_casadi import InputError
from airship_casadi.cases import problems
from airship_casadi.ocp import Collocation, MultipleShooting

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
    prob = solver.problem
    rows = solver.n_decision // prob.N
    W, Ws = plan.decision.reshape(-1, rows), sh.decision.reshape(-1, rows)
    np.testing.assert_array_equal(Ws[:-1], W[1:])
    na, nf = len(prob.states), len(prob.free_controls)
    controls = slice(na, na + nf)
    np.testing.assert_array_equal(Ws[-1, controls], W[-1, controls])  # controls held on
    states = np.r_[0:na, na + nf : rows]
    np.testing.assert_allclose(Ws[-1, states], 2 * W[-1, states] - W[-2, states])  # moving on
    x = prob.model.index("x")
    assert sh.x[-1, x] - sh.x[-2, x] == pytest.approx(plan.x[-1, x] - plan.x[-2, x])
    assert sh.lam_g.size == plan.lam_g.size and sh.lam_x.size == plan.lam_x.size
    lam = plan.lam_x.reshape(-1, rows)
    np.testing.assert_array_equal(sh.lam_x.reshape(-1, rows)[-1], lam[-1])  # duals held on
    with pytest.raises(InputError, match="intervals must be"):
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


@pytest.mark.parametrize(
    "make, transcription",
    [
        (lambda m, s: problems.gust(m, start=s, horizon=30.0, n_intervals=10), MultipleShooting()),
        (
            lambda m, s: problems.climb(
                m, start=s, altitude_gain=30.0, distance=300.0, n_intervals=6, max_horizon=100.0
            ),
            Collocation(degree=2, subintervals=2),
        ),
    ],
    ids=["gust-shooting", "climb-collocation"],
)
def test_assembled_jacobian_gives_casadis_iterates(
    burning_model, normal_start, make, transcription
):
    """The constraint Jacobian assembled from one interval column (wind as parameters, free final
    time, rate limits, terminal constraints) equals CasADi's own: the same Ipopt iterates."""
    prob = make(burning_model, normal_start)
    a = prob.solver(transcription)
    b = prob.solver(transcription, jacobian="casadi")
    assert "jac_g" in a.solver_options() and "jac_g" not in b.solver_options()
    pa, pb = a.solve(), b.solve()
    assert pa.stats.iterations == pb.stats.iterations
    np.testing.assert_allclose(pa.decision, pb.decision, rtol=1e-7, atol=1e-9)


def test_assembled_objective_hessian_equals_casadis(burning_model, normal_start):
    """The objective's Hessian assembled from one column (tracking, effort and smoothing terms)
    equals CasADi's Hessian of the whole objective, at a random point."""
    import casadi as ca

    prob = problems.cruise(burning_model, start=normal_start, horizon=200.0, n_intervals=6)
    prob.smooth("delta_e", weight=0.3, scale=0.01)
    solver = prob.solver(Collocation(degree=2, subintervals=2), hessian="objective")
    nlp = solver.nlp
    reference = ca.Function("h", [nlp["x"], nlp["p"]], [ca.triu(ca.hessian(nlp["f"], nlp["x"])[0])])
    rng = np.random.default_rng(0)
    w, p = rng.normal(size=nlp["x"].shape[0]), rng.normal(size=nlp["p"].shape[0])
    lam_g = np.zeros(nlp["g"].shape[0])
    H = solver.solver_options()["hess_lag"](w, p, 1.0, lam_g)
    np.testing.assert_allclose(ca.densify(H), ca.densify(reference(w, p)), rtol=1e-10, atol=1e-9)


def _threads_in_a_worker():
    from airship_casadi.ocp.solver import _reference_threads

    return _reference_threads()


def test_reference_integration_threads_only_outside_a_process_pool():
    from concurrent.futures import ProcessPoolExecutor

    from airship_casadi.ocp.solver import _MAX_THREADS, _reference_threads

    assert 1 <= _reference_threads() <= _MAX_THREADS
    with ProcessPoolExecutor(1) as pool:  # a study's worker: the pool already uses the cores
        assert pool.submit(_threads_in_a_worker).result(timeout=60) == 1


def test_the_correction_predicts_its_next_change_from_the_slowest_contraction():
    """The last change times the slowest contraction seen; unknown (infinite) before two."""
    from airship_casadi.ocp.solver import _predicted

    assert _predicted([]) == _predicted([2.8e-4]) == _predicted([0.0, 1e-6]) == float("inf")
    assert _predicted([2.8e-4, 2.1e-5]) == pytest.approx(2.1e-5 * 2.1e-5 / 2.8e-4)
    assert _predicted([1e-2, 1e-4, 5e-5]) == pytest.approx(5e-5 * 0.5)  # the slowest: 0.5
