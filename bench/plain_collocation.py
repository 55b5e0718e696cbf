"""A plain CasADi Radau collocation of an OCP problem: the baseline of the OCP benchmark.

Written as a user would write it from CasADi's documented example
``docs/examples/python/direct_collocation.py``: the Lagrange coefficients ``C`` and ``D`` on the
Radau points, lists of MX symbols (node state, control, the ``degree`` collocation points per
control interval) with their bounds and initial values, the collocation equations
``h f(x_j, u) - x'(tau_j) = 0`` and the continuity of the nodes appended interval by interval,
``nlpsol("ipopt")`` with its defaults (exact Hessian by CasADi's algorithmic differentiation,
tolerance 1e-8), output suppressed.

The same problem as the project's: the reduced (longitudinal) dynamics, the same scaled
variables, control bounds, fuel never below empty, path constraints at the nodes 1 … N (states
as variable bounds, derived quantities as constraints), and the same objective (tracking at the
nodes, control effort per interval, means over N), from the same initial guess. It is not the
project's code: none of its NLP assembly (mapped interval Functions, assembled derivatives,
defect correction) is used. Calm air, fixed final time (the cruise).
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from airship_casadi.ocp.collocation import collocation_coefficients
from airship_casadi.ocp.result import Plan, SolveStats
from airship_casadi.ocp.terms import profile_values


def solve(prob, guess: dict, degree: int = 3) -> tuple[Plan, float]:
    """Build and solve ``prob`` (an OptimalControlProblem with a fixed final time and no wind) by
    plain Radau collocation of ``degree`` from ``guess`` (``t``, ``x`` full states); returns the
    plan and the build + solve time (s)."""
    t_start = time.perf_counter()
    _, C, D = collocation_coefficients(degree, "radau")
    tau = np.append(0.0, ca.collocation_points(degree, "radau"))
    N, T = prob.N, prob.horizon
    h = T / N
    sx, su = prob.state_scales, prob.control_scales
    na, nf = len(sx), len(su)
    f = prob.dynamics
    q = prob.quantity_function
    idx = prob.state_indices
    lay_q = prob.quantities
    wind = ca.DM.zeros(prob.model.nw)

    def guess_at(t):
        return np.array([np.interp(t, guess["t"], guess["x"][:, i]) for i in idx]) / sx

    x_lo, x_hi = np.full(na, -np.inf), np.full(na, np.inf)
    for j, i in enumerate(idx):
        if i in prob.mass_ranges:
            x_lo[j], x_hi[j] = (v / sx[j] for v in prob.mass_ranges[i])
    u_lo = np.array([prob.control_bounds[c][0] for c in prob.free_controls]) / su
    u_hi = np.array([prob.control_bounds[c][1] for c in prob.free_controls]) / su
    u0 = prob.u0[prob.free_indices]

    w, w0, lbw, ubw = [], [], [], []
    g, lbg, ubg = [], [], []
    J = 0
    Xk = ca.DM(prob.x0[idx] / sx)  # the start is given
    for k in range(N):
        Uk = ca.MX.sym(f"U_{k}", nf)
        w.append(Uk)
        lbw.append(u_lo)
        ubw.append(u_hi)
        w0.append(u0 / su)
        Xc = []
        for j in range(degree):
            Xkj = ca.MX.sym(f"X_{k}_{j}", na)
            Xc.append(Xkj)
            w.append(Xkj)
            lbw.append(x_lo)
            ubw.append(x_hi)
            w0.append(guess_at((k + tau[j + 1]) * h))
        Xk_end = D[0] * Xk
        for j in range(1, degree + 1):
            xp = C[0, j] * Xk
            for r in range(degree):
                xp = xp + C[r + 1, j] * Xc[r]
            fj = f(Xc[j - 1] * sx, Uk * su, wind)[0]
            g.append((h * fj) / sx - xp)
            lbg.append(np.zeros(na))
            ubg.append(np.zeros(na))
            Xk_end = Xk_end + D[j] * Xc[j - 1]
        t_node = (k + 1) * h
        Xk = ca.MX.sym(f"X_{k + 1}", na)
        w.append(Xk)
        lo, hi = x_lo.copy(), x_hi.copy()
        qk = q(Xk, Uk)
        for b in prob.path_constraints:
            i = lay_q.index(b.name)
            b_lo = float(profile_values(b.lower, np.array([t_node]), b.name)[0])
            b_hi = float(profile_values(b.upper, np.array([t_node]), b.name)[0])
            if i in idx:
                j = idx.index(i)
                lo[j], hi[j] = max(lo[j], b_lo / sx[j]), min(hi[j], b_hi / sx[j])
            else:
                g.append(qk[i])
                lbg.append([b_lo])
                ubg.append([b_hi])
        lbw.append(lo)
        ubw.append(hi)
        w0.append(guess_at(t_node))
        g.append(Xk_end - Xk)
        lbg.append(np.zeros(na))
        ubg.append(np.zeros(na))
        for tr in prob.tracking_terms:
            ref = float(profile_values(tr.reference, np.array([t_node]), tr.name)[0])
            J = J + tr.weight * ((qk[lay_q.index(tr.name)] - ref) / tr.scale) ** 2 / N
        for ef in prob.effort_terms:
            i = prob.free_controls.index(ef.name)
            J = J + ef.weight * ((Uk[i] * su[i] - u0[i]) / ef.scale) ** 2 / N
    nlp = {"f": J, "x": ca.vertcat(*w), "g": ca.vertcat(*g)}
    quiet = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}
    solver = ca.nlpsol("solver", "ipopt", nlp, quiet)
    sol = solver(
        x0=np.concatenate(w0),
        lbx=np.concatenate(lbw),
        ubx=np.concatenate(ubw),
        lbg=np.concatenate([np.ravel(v) for v in lbg]),
        ubg=np.concatenate([np.ravel(v) for v in ubg]),
    )
    elapsed = time.perf_counter() - t_start
    st = solver.stats()
    z = np.asarray(sol["x"]).ravel().reshape(N, nf + (degree + 1) * na)
    u = z[:, :nf] * su
    nodes = z[:, nf + degree * na :] * sx
    stats = SolveStats(
        status=st["return_status"],
        success=bool(st["success"]),
        iterations=int(st["iter_count"]),
        objective=float(sol["f"]),
        build_time=0.0,
        solve_time=elapsed,
        n_decision=int(nlp["x"].numel()),
        n_constraints=int(nlp["g"].numel()),
    )
    plan = Plan(
        name=prob.name,
        t=np.linspace(0.0, T, N + 1),
        x=np.vstack([prob.x0, prob.embed(nodes)]),
        u=prob.full_controls(u),
        state_names=prob.model.state_names,
        control_names=prob.model.control_names,
        free_controls=prob.free_controls,
        stats=stats,
        max_constraint_violation=0.0,
        decision=None,
        lam_x=None,
        lam_g=None,
        transcription=f"plain CasADi collocation (direct_collocation example), Radau {degree}",
        offset=None,
    )
    return plan, elapsed
