"""The real-time-iteration NMPC (``airship_casadi.control.rti``): its Gauss-Newton objective is the
NMPC's, condensing does not change the QP's solution, the feedback is the linearised initial-value
embedding, and its closed loop follows the converged NMPC's."""

from __future__ import annotations

import numpy as np
import pytest

from airship_casadi.cases.cruise import cruise_task
from airship_casadi.control import NMPC, run_closed_loop
from airship_casadi.control.rti import RTI
from airship_casadi.errors import InputError

HORIZON = 100.0


@pytest.fixture(scope="module")
def task():
    return cruise_task(duration=200.0)


@pytest.fixture(scope="module")
def rti(task):
    return RTI(task, horizon=HORIZON)


def test_gauss_newton_objective_is_the_nlp_objective(rti, task):
    s = rti.solver
    plan = rti._start_plan
    rng = np.random.default_rng(1)
    w = plan.decision + 0.01 * rng.standard_normal(plan.decision.size)
    x0 = task.x0.copy()
    x0[task.model.index("theta")] += 0.01
    p = s._parameters(x0, task.u0, 30.0)
    ours = float(rti._gauss_newton_objective(w, p))
    assert ours == pytest.approx(float(s._objective_fn(w, p)), rel=1e-12)
    assert ours > 0


def test_condensed_and_sparse_qp_give_the_same_commands(task, rti):
    sparse = RTI(task, horizon=HORIZON, condensed=False, qp_solver="qrqp")
    a = run_closed_loop(task, rti)
    b = run_closed_loop(task, sparse)
    np.testing.assert_allclose(a.log.commanded, b.log.commanded, rtol=0, atol=1e-7)
    assert a.log.statuses == {"ok": 20}


def test_feedback_is_the_linearised_embedding(task, rti):
    """A measured state off the prediction: the feedback's command equals that of a preparation at
    that state (Radau collocation's constraints are linear in the start state, the rate limits in
    the control held before it, so the embedding is exact), and it moves with the offset."""
    rti.start(task, rti.ts)
    u0 = task.free_part(task.u0)
    base = rti(0.0, task.x0, u0).values
    prepared = rti._prepared
    x_pred = prepared["guess"].x[0]
    diffs, moved = [], []
    for eps in (1e-3, 2e-3):
        x = x_pred.copy()
        x[task.model.index("theta")] += eps
        rti._prepared = prepared
        fb = rti(10.0, x, base).values
        rti._prepared = None
        rti._prepare(10.0, prepared["guess"], x, task.full_controls(base))
        exact = rti(10.0, x, base).values
        diffs.append(np.abs(fb - exact).max())
        moved.append(np.abs(fb - rti._start_plan.u[1, task.free_index]).max())
    assert max(diffs) < 1e-9
    assert min(moved) > 1e-4


def test_rti_follows_the_converged_nmpc(task, rti):
    nmpc = NMPC(task, horizon=HORIZON)
    a = run_closed_loop(task, rti)
    b = run_closed_loop(task, nmpc)
    ea, eb = a.errors(), b.errors()
    for name in ("pitch", "altitude"):
        assert np.abs(ea[name]).max() == pytest.approx(np.abs(eb[name]).max(), rel=0.1)
    gap = np.abs(a.log.commanded - b.log.commanded).max(axis=0)
    assert np.all(gap < [0.05, np.radians(0.05)]), gap
    assert len(rti.feedback_times) == len(rti.preparation_times) - 1 == 20


def test_bad_inputs(task, rti):
    with pytest.raises(InputError, match="qp_solver must be one of"):
        RTI(task, horizon=HORIZON, qp_solver="gurobi")
    with pytest.raises(InputError, match="positive definite"):
        RTI(task, horizon=HORIZON, qp_solver="daqp", condensed=False)
    rti.start(task, rti.ts)
    with pytest.raises(InputError, match="prepared for t = 0"):
        rti(10.0, task.x0, task.free_part(task.u0))
    with pytest.raises(InputError, match="built for ts"):
        rti.start(task, 5.0)
