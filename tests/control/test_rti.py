"""The real-time-iteration NMPC (``airship_casadi.control.rti``): its Gauss-Newton objective is the
NMPC's, the stage-wise QP (collocation states eliminated, Riccati solution) gives the full-space
QP's step, the feedback is the linearised initial-value embedding, the unconstrained shortcut
and the QP agree, the phases grow linearly with the horizon, and its closed loop follows the
converged NMPC's."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from airship_casadi.cases.cruise import cruise_task
from airship_casadi.control import NMPC, run_closed_loop
from airship_casadi.control.rti import KKT_TOL, QP_OPTIONS, RTI, _kkt_residual
from airship_casadi.errors import InputError

HORIZON = 100.0


@pytest.fixture(scope="module")
def task():
    return cruise_task(duration=200.0)


@pytest.fixture(scope="module")
def rti(task):
    return RTI(task, horizon=HORIZON)


def _full_space_step(rti, w, x0, u_prev, t):
    """The Gauss-Newton QP of the whole NLP (every variable, the NLP's own constraint Jacobian)
    at the point ``w`` with the start ``x0`` and ``u_prev``, solved by qrqp: the step ``dw``."""
    s = rti.solver
    wx, px = s.nlp["x"], s.nlp["p"]
    r = rti.residuals(wx, px)
    J_r = ca.jacobian(r, wx)
    fn = ca.Function(
        "qp", [wx, px], [s.nlp["g"], ca.jacobian(s.nlp["g"], wx), 2 * J_r.T @ r, 2 * J_r.T @ J_r]
    )
    p = s._parameters(x0, u_prev, t)
    g, J, grad, H = fn(w, p)
    lbw, ubw, lbg, ubg = s._bounds(t)
    g = np.asarray(g).ravel()
    qp = ca.conic("full", "qrqp", {"h": H.sparsity(), "a": J.sparsity()}, QP_OPTIONS["qrqp"])
    sol = qp(h=H, g=grad, a=J, lba=lbg - g, uba=ubg - g, lbx=lbw - w, ubx=ubw - w)
    assert qp.stats()["success"]
    return np.asarray(sol["x"]).ravel()


def test_gauss_newton_objective_is_the_nlp_objective(rti, task):
    s = rti.solver
    rng = np.random.default_rng(1)
    w = rti._start_plan.decision + 0.01 * rng.standard_normal(s.n_decision)
    x0 = task.x0.copy()
    x0[task.model.index("theta")] += 0.01
    p = s._parameters(x0, task.u0, 30.0)
    ours = float(ca.sumsqr(rti.residuals(ca.DM(w), ca.DM(p))))
    assert ours == pytest.approx(float(s._objective_fn(w, p)), rel=1e-12)
    assert ours > 0


def test_the_stage_wise_step_is_the_full_space_step(rti, task):
    """Prepared at a point off the solution, fed back a measured state off the prediction: the
    stage-wise QP's step (its Riccati solution), expanded stage by stage, is the full-space
    QP's step."""
    s, fn = rti.solver, rti._fn
    rng = np.random.default_rng(2)
    w = rti._start_plan.decision + 1e-5 * rng.standard_normal(s.n_decision)
    idx = rti.problem.state_indices
    x0 = task.x0.copy()
    x0[task.model.index("theta")] += 2e-3
    x0[task.model.index("w")] += 0.05
    u_prev = task.full_controls(task.free_part(task.u0) + [0.3, 0.01])
    pf_pred = np.concatenate([task.x0[idx] / s._sx, task.free_part(task.u0) / s._su])
    pf = np.concatenate([x0[idx] / s._sx, task.free_part(u_prev) / s._su])
    out = fn["prepare"](w, pf_pred, 0.0)
    dv, _, kkt, _ = fn["feedback"](*out[:-1], w[rti._u], pf - pf_pred)
    assert float(kkt) < KKT_TOL
    ours = np.asarray(fn["expand"](w, out[-1], dv)).ravel() - w
    full = _full_space_step(rti, w, x0, u_prev, 0.0)
    assert np.abs(full).max() > 1e-3  # a real step
    np.testing.assert_allclose(ours, full, rtol=0, atol=1e-8)


def test_feedback_is_the_linearised_embedding(task, rti):
    """A measured state off the prediction: the feedback's command equals that of a preparation at
    that state (Radau collocation's constraints are linear in the start state, the rate limits in
    the control held before it, so the embedding is exact), and it moves with the offset."""
    rti.start(task, rti.ts)
    u0 = task.free_part(task.u0)
    base = rti(0.0, task.x0, u0).values
    prepared = rti.prepared
    s, fn, idx = rti.solver, rti._fn, rti.problem.state_indices
    x_pred = prepared["pf"][: len(idx)] * s._sx
    moved = []
    for eps in (1e-3, 2e-3):
        x = task.x0.copy()
        x[idx] = x_pred
        x[task.model.index("theta")] += eps
        rti.restore(prepared)
        fb = rti(10.0, x, base).values
        pf = np.concatenate([x[idx] / s._sx, base / s._su])
        out = fn["prepare"](prepared["w"], pf, 10.0)
        exact = np.asarray(fn["feedback"](*out[:-1], prepared["w"][rti._u], np.zeros(pf.size))[1])
        np.testing.assert_allclose(fb, exact.ravel(), rtol=0, atol=1e-9)
        moved.append(np.abs(fb - rti._start_plan.u[1, task.free_index]).max())
    assert min(moved) > 1e-4


def test_the_qp_is_solved_when_the_shortcut_is_infeasible(task, rti):
    """A start 3 deg off in pitch: the unconstrained minimiser breaks the rate limits, so the
    feedback solves the QP (the log's iteration count); its command keeps the rate limits and
    is the full-space QP's."""
    rti.start(task, rti.ts)
    x = task.x0.copy()
    x[task.model.index("theta")] += np.radians(3.0)
    u0 = task.free_part(task.u0)
    w = rti._start_plan.decision
    cmd = rti(0.0, x, u0)
    assert cmd.status == "ok" and cmd.iterations == 1
    step = task.limits.rate * rti.ts
    assert np.all(np.abs(cmd.values - u0) <= step * (1 + 1e-9))
    assert np.abs(cmd.values - u0).max() >= step.min() * (1 - 1e-9)  # a rate limit binds
    full = _full_space_step(rti, w, x, task.u0, 0.0)
    s = rti.solver
    np.testing.assert_allclose(cmd.values, (w + full)[rti._u] * s._su, rtol=0, atol=1e-8)


def test_kkt_residual_tells_a_solution_from_a_wrong_one():
    H, g, A = ca.DM([[2.0, 0.0], [0.0, 2.0]]), ca.DM([-2.0, -4.0]), ca.DM([[1.0, 1.0]])
    lba, uba, lbx, ubx = ca.DM(-np.inf), ca.DM(1.0), ca.DM([-np.inf] * 2), ca.DM([np.inf] * 2)
    qp = ca.conic("q", "qrqp", {"h": H.sparsity(), "a": A.sparsity()}, QP_OPTIONS["qrqp"])
    sol = qp(h=H, g=g, a=A, lba=lba, uba=uba, lbx=lbx, ubx=ubx)
    assert float(_kkt_residual(H, g, A, lba, uba, lbx, ubx, sol)) < 1e-12
    wrong = {**sol, "x": ca.DM([1.0, 2.0])}  # the unconstrained minimiser: infeasible
    assert float(_kkt_residual(H, g, A, lba, uba, lbx, ubx, wrong)) > 0.1
    sign = {**sol, "lam_a": -sol["lam_a"]}  # a multiplier of the wrong sign
    assert float(_kkt_residual(H, g, A, lba, uba, lbx, ubx, sign)) > 0.1
    nan = {**sol, "x": ca.DM([np.nan, 0.5])}  # fmax and norm_inf would skip the NaN
    assert float(_kkt_residual(H, g, A, lba, uba, lbx, ubx, nan)) >= 1e20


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
    assert rti.plan is not None and rti.plan.t[0] == pytest.approx(190.0)


def test_bad_inputs(task, rti):
    with pytest.raises(InputError, match="qp_solver must be one of"):
        RTI(task, horizon=HORIZON, qp_solver="gurobi")
    for bad in (-1, 2.5):
        with pytest.raises(InputError, match="active_set must be a whole number >= 0"):
            RTI(task, horizon=HORIZON, active_set=bad)
    rti.start(task, rti.ts)
    with pytest.raises(InputError, match="prepared for t = 0"):
        rti(10.0, task.x0, task.free_part(task.u0))
    with pytest.raises(InputError, match="built for ts"):
        rti.start(task, 5.0)


def test_the_phases_grow_linearly_with_the_horizon(task, rti):
    """The stage-wise QP: the preparation and feedback are the same instructions at any
    horizon (one stage Function mapped, the Riccati recursion a ``mapaccum``), their work
    arrays grow in proportion to the number of intervals (not its square)."""
    longer = RTI(task, horizon=2 * HORIZON)
    for name in ("prepare", "feedback", "expand"):
        a, b = rti.functions[name], longer.functions[name]
        assert a.n_instructions() == b.n_instructions(), name
        assert b.sz_w() < 2.2 * a.sz_w(), (name, a.sz_w(), b.sz_w())
    n = longer._sizes
    assert n["nv"] == n["N"] * (n["np"] + n["nf"]) + n["np"]  # [x_0, du_0, ..., x_N]


def test_hpipm_on_the_stage_structure_gives_the_active_sets_command(task, rti):
    """Without the active-set Riccati (``active_set=0``) the QP solver solves the QP of a start
    3 deg off in pitch (the rate limits bind): HPIPM, told the QP's stage structure, gives the
    active-set Riccati's command."""
    x = task.x0.copy()
    x[task.model.index("theta")] += np.radians(3.0)
    u0 = task.free_part(task.u0)
    commands = []
    for ctrl, method in (
        (rti, 1),
        (RTI(task, horizon=HORIZON, qp_solver="hpipm", active_set=0), 2),
    ):
        ctrl.start(task, ctrl.ts)
        cmd = ctrl(0.0, x, u0)
        assert cmd.status == "ok" and cmd.iterations == method
        commands.append(cmd.values)
    np.testing.assert_allclose(commands[1], commands[0], rtol=0, atol=1e-6)


@pytest.mark.parametrize("offset_deg", [6.0, -8.0])
def test_the_active_set_solves_qps_with_bounds_and_rate_limits(task, rti, offset_deg):
    """Large pitch offsets: several rate limits and control bounds bind (the active-set
    Riccati takes 3 and 5 iterations, measured: with fewer the QP solver takes over); its
    command is the full-space QP's."""
    rti.start(task, rti.ts)
    x = task.x0.copy()
    x[task.model.index("theta")] += np.radians(offset_deg)
    u0 = task.free_part(task.u0)
    cmd = rti(0.0, x, u0)
    assert cmd.status == "ok" and cmd.iterations == 1  # the active set, not the QP solver
    full = _full_space_step(rti, rti._start_plan.decision, x, task.u0, 0.0)
    w = rti._start_plan.decision
    np.testing.assert_allclose(cmd.values, (w + full)[rti._u] * rti.solver._su, rtol=0, atol=1e-8)
