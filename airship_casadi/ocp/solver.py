"""The NLP of an optimal-control problem, built once and solved as often as needed.

:class:`OcpSolver` assembles the problem (what:
:class:`~airship_casadi.ocp.problem.OptimalControlProblem`) and a transcription (how:
:mod:`.multiple_shooting`, :mod:`.collocation`) into one Ipopt NLP, in six steps: variables,
dynamics (the transcription's intervals and the continuity of the nodes), path constraints,
terminal constraints, rate limits, objective.

Layout (all scaled to order one). Decision variables: per control interval k = 0 … N-1 one
column ``[x_{k+1}; u_k; internal_k]`` (the node state at the interval's end, the free controls,
the transcription's internal states), column after column, then the final time T / horizon if it
is free. Constraints: per interval one column (continuity ``x_end(k) - x_{k+1}``, the
transcription's residuals, the path constraints at node k+1 on derived quantities, the rate
limits of interval k), column after column, then the terminal constraints. Shifting a plan by one
interval (:meth:`OcpSolver.shift`) is therefore a shift of these columns.

Parameters of the NLP (changed between solves without rebuilding): the start state ``x0``, the
control held before the start ``u_prev`` (rate limits and smoothing start from it), the tracking
references at the node times, and the previewed wind at the transcription's sample times — the
last two evaluated at ``t0 + node time``, so the start time ``t0`` moves them. Path bounds given
as profiles of time are solver bounds, evaluated at the same times on every solve.
"""

from __future__ import annotations

import itertools
import math
import multiprocessing
import os
import time
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from ..codegen import compiled, compiled_nlpsol
from ..errors import InputError, SolverError
from ..settings import CodegenLike, CodegenOptions
from ..trajectory import Trajectory
from .multiple_shooting import MultipleShooting
from .result import Plan, SolveStats
from .terms import profile_values, quantity_unit
from .transcription import Transcription

__all__ = ["HESSIANS", "JACOBIANS", "OcpSolver"]

#: Hessian choices (``hessian=``): of the Lagrangian, or of the objective only.
HESSIANS: tuple[str, ...] = ("exact", "objective")
#: Constraint Jacobian choices (``jacobian=``): assembled from the interval column's SX Jacobian,
#: or CasADi's own algorithmic differentiation of the NLP.
JACOBIANS: tuple[str, ...] = ("assembled", "casadi")
#: Scaled constraint violation above which a failed solve that ended with controls on their bounds
#: is reported as probably infeasible.
_STILL_INFEASIBLE = 1e-3
#: Defect correction stops when the offsets (scaled states) change by less than this. The rounds
#: contract by 0.07-0.2 (measured on the cruise), so the offsets are then within about 2e-6 of
#: their fixed point: 2e-7 rad in pitch, 8x inside the replay's band tolerance on the cruise's
#: 0.9 deg pitch band (1e-4 of it, 1.6e-6 rad). 1e-5 instead of 1e-6 saves one round (an Ipopt
#: call and an integration of the horizon) of the six at N = 500 and of the five at N = 200.
_REFINED = 1e-5
#: The correction also stops, without integrating the horizon once more, when the change that
#: integration would measure is predicted below ``_MARGIN * _REFINED``: the last change times
#: the slowest contraction seen so far (two changes needed). On the cruise the prediction was
#: 1.6e-6 where the integration then measured 8.5e-7 (N = 100); it saves the last of the three
#: integrations of the horizon at N = 100, of the five at N = 500 (the plan is the same: it is
#: the solve with the latest offsets either way).
_MARGIN = 0.5
#: Ipopt options of the first solve of a corrected collocation: it is corrected anyway, so it
#: stops at a looser tolerance (the corrected rounds solve to Ipopt's default 1e-8).
_ROUGH_OPTIONS = {"ipopt.tol": 1e-3}
#: MUMPS's fill-reducing ordering: approximate minimum degree (0) instead of its automatic choice
#: (7). The same iterates (same plans, the same iteration counts on the cruise) at a cheaper
#: analysis, which every Ipopt call repeats: the default cruise at N = 500 (five calls) 2.7-3.0 s
#: CPU instead of 3.3-3.4 s (three runs each, interleaved, one process each), N = 100 equal or
#: a little faster (0.65-0.75 s against 0.73-0.76 s).
_MUMPS_ORDERING = {"ipopt.mumps_pivot_order": 0}
#: Relative distance below which a free final time counts as on its bound (Ipopt's tolerance).
_ON_BOUND = 1e-8
#: Largest change of a held (lateral) state that a new start may bring.
_HELD_TOL = 1e-9
#: Most threads of the correction's reference integration in the virtual machine.
_MAX_THREADS = 4

_HINTS = {
    "Infeasible_Problem_Detected": "the constraints cannot all be met within the bounds; widen the "
    "bounds of the controls on a bound or the constraint named above, or "
    "free another control (e.g. gamma) - bounds are never widened automatically",
    "Restoration_Failed": "Ipopt could not reduce the constraint violation; the problem is "
    "probably infeasible within the bounds (widen the bounds of the controls on a bound or free "
    "another control), or start from a better guess",
    "Maximum_Iterations_Exceeded": "raise max_iter, or warm-start from a simulation or a previous "
    "plan",
    "Maximum_CpuTime_Exceeded": "raise max_cpu_time, or warm-start from a simulation or a "
    "previous plan",
    "Invalid_Option": "an Ipopt option is invalid (this casadi build has the MUMPS linear solver "
    "only)",
}
#: Ipopt options of a warm start (primal and dual solution of a previous solve): the start
#: point is kept (bound pushes 1e-12) and the barrier starts small and decreases monotonically
#: (measured: after a one-interval shift 5-6 iterations instead of 7-10 with the adaptive
#: strategy on the 5000 s cruise, 2 on a 600 s receding horizon).
_WARM_OPTIONS = {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.warm_start_bound_push": 1e-12,
    "ipopt.warm_start_mult_bound_push": 1e-12,
    "ipopt.mu_strategy": "monotone",
    "ipopt.mu_init": 1e-9,
}
#: The three Ipopt solvers of one NLP (sharing its functions): a cold start, the rough first
#: round of a corrected collocation, a primal-dual warm start.
_KINDS = {"cold": {}, "rough": _ROUGH_OPTIONS, "warm": _WARM_OPTIONS}


@dataclass
class _Rows:
    """A block of per-interval constraint rows: ``expr`` (r rows of one interval column), bounds
    (r x N arrays, or a function of the column end times giving them) and one label per row:
    (text with ``{k}`` for the interval, ``{node}`` and ``{t}`` for its end node, factor to SI,
    unit)."""

    expr: ca.SX | ca.MX
    lower: object
    upper: object
    labels: list[tuple[str, float, str]]

    def bounds(self, t_end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lo = self.lower(t_end) if callable(self.lower) else self.lower
        hi = self.upper(t_end) if callable(self.upper) else self.upper
        shape = (len(self.labels), t_end.size)
        return np.broadcast_to(lo, shape), np.broadcast_to(hi, shape)


class OcpSolver:
    """An optimal-control problem transcribed into one Ipopt NLP, built once, solved many times.

    Parameters
    ----------
    problem : OptimalControlProblem
        What to solve (its constraints and objective terms as they are now; later additions to
        the problem need a new solver).
    transcription : Transcription or None
        How (:class:`~airship_casadi.ocp.multiple_shooting.MultipleShooting`,
        :class:`~airship_casadi.ocp.collocation.Collocation`); default the problem's own
        ``transcription``, else multiple shooting.
    codegen : CodegenOptions, bool or "auto"
        Run the NLP functions as compiled C (:func:`airship_casadi.codegen.compiled_nlpsol`,
        cached on disk; the cache directory and flags come with the
        :class:`~airship_casadi.settings.CodegenOptions`). Off, the NLP functions and the
        defect correction's integration step still run compiled when an earlier run with it
        on left them in that cache (looked up, checked, never compiled here).
    hessian : str or None
        ``"exact"`` (Hessian of the Lagrangian) or ``"objective"`` (the objective's Hessian only,
        the constraints' curvature dropped: Gauss-Newton-like, cheaper per iteration on tracking
        problems). Default: ``"objective"`` when the objective has no fuel or time term (it is
        then a sum of squares), else ``"exact"``.
    expand : bool
        Expand the whole NLP to SX (faster iterations, slower to build).
    jacobian : str or None
        ``"assembled"``: the constraint Jacobian from the SX Jacobian of one interval column,
        mapped over the intervals and placed block by block (2-4x cheaper per Ipopt iteration
        than CasADi's differentiation of the mapped NLP, and its C compiles in a quarter of the
        time); ``"casadi"``: CasADi's own. Default ``"assembled"``, except with ``expand`` (and
        with MX interval Functions: CVODES, the RK4 ``"calls"`` form), where CasADi's is used.
    verbose : bool
        Print Ipopt's iteration log.
    ipopt : dict or None
        Extra Ipopt options (without the ``ipopt.`` prefix), for every solve.

    Attributes
    ----------
    problem, transcription : the problem and the transcription.
    intervals : Intervals
        The transcription applied to the problem (its interval Function).
    build_time : float
        Building the NLP and the first solver, including any compilation (s).
    n_decision, n_constraints : int
        Sizes of the NLP.

    Examples
    --------
    A receding horizon: solve, shift by one interval, re-solve from the next start warm (the
    defect-correction offsets travel with the shifted plan; ``refine=0`` keeps them).

    >>> from airship_casadi.cases import problems
    >>> prob = problems.cruise(horizon=200.0, n_intervals=10)
    >>> solver = prob.solver()  # built once
    >>> plan = solver.solve()  # from prob.x0 at t0 = 0
    >>> shifted = solver.shift(plan)  # the warm start for the next interval
    >>> nxt = solver.solve(x0=plan.x[1], t0=plan.t[1], u_prev=plan.u[0], guess=shifted, refine=0)
    >>> nxt.stats.status, float(nxt.t[0]), nxt.stats.iterations <= 3
    ('Solve_Succeeded', 20.0, True)
    """

    def __init__(
        self,
        problem,
        transcription: Transcription | None = None,
        codegen: CodegenLike = False,
        hessian: str | None = None,
        expand: bool = False,
        verbose: bool = False,
        ipopt: dict | None = None,
        jacobian: str | None = None,
    ):
        t_start = time.perf_counter()
        self.problem = problem
        self.transcription = transcription or problem.transcription or MultipleShooting()
        if not isinstance(self.transcription, Transcription):
            raise InputError(
                "transcription must be a Transcription (MultipleShooting, Collocation) or None, "
                f"got {type(self.transcription).__name__}"
            )
        self.codegen = CodegenOptions.of(codegen)
        if hessian is None:
            hessian = "exact" if (problem.fuel_weight or problem.time_weight) else "objective"
        if hessian not in HESSIANS:
            raise InputError(f"hessian must be one of {list(HESSIANS)}, got {hessian!r}")
        self.hessian = hessian
        if jacobian is None:
            jacobian = "casadi" if expand else "assembled"
        if jacobian not in JACOBIANS:
            raise InputError(f"jacobian must be one of {list(JACOBIANS)}, got {jacobian!r}")
        self.jacobian = jacobian
        self.intervals = self.transcription.discretize(problem, self.codegen.on)
        self._rows: list[_Rows] = []
        self._variables()
        self._dynamics()
        self._path()
        self._terminal()
        self._rates()
        self._objective()
        self._assemble(hessian, bool(expand), bool(verbose), ipopt or {})
        # the solver of the first solve from a guess (the rough one of a corrected collocation)
        # holds the NLP's functions; the others are built from them when first needed
        first = "rough" if self._reference is not None and self.transcription.refine else "cold"
        self._base = self._nlpsol(_KINDS[first])
        self._solvers: dict[str, ca.Function] = {first: self._base}
        self.build_time = time.perf_counter() - t_start
        self._pending_build = self.build_time

    # ------------------------------------------------------------------ 1. variables
    def _variables(self) -> None:
        """The decision vector ``w`` and parameters ``p`` (MX), and the SX symbols of one
        interval column: the previous column ``prev`` (for the first interval: the start state
        and ``u_prev``), this column ``cur``, the interval length, the wind samples and the
        references at the column's node."""
        prob, N = self.problem, self.problem.N
        na, nf, ni = len(prob.state_indices), len(prob.free_controls), self.intervals.n_internal
        self._na, self._nf, self._ni = na, nf, ni
        self._rows_w = rows = na + nf + ni
        self._w = ca.MX.sym("w", rows * N + int(prob.free_final_time))
        self._W = ca.reshape(self._w[: rows * N], rows, N)
        self._T = self._w[-1] * prob.horizon if prob.free_final_time else prob.horizon
        self._sx, self._su = prob.state_scales, prob.control_scales
        n_track = len(prob.tracking_terms)
        n_wind = self.intervals.wind_fractions.size if prob.wind is not None else 0
        nw = prob.wind_rows
        self._reference = self.transcription.reference(prob)
        self._ends = None  # the mapped interval Functions of the correction, built on first use
        n_offset = na * N if self._reference is not None else 0
        sizes = {
            "x0": na,
            "u_prev": nf,
            "reference": n_track * N,
            "wind": nw * n_wind * N,
            "offset": n_offset,
        }
        self._p = ca.MX.sym("p", sum(sizes.values()))
        parts, start = {}, 0
        for key, size in sizes.items():
            parts[key] = self._p[start : start + size]
            start += size
        self._first = ca.vertcat(parts["x0"], parts["u_prev"], ca.MX.zeros(ni))  # scaled
        self._x0, self._u_prev = parts["x0"], parts["u_prev"]
        # the column symbols (SX unless the interval Function is MX) and the MX values they take,
        # interval by interval
        sym = ca.SX if self.intervals.function.is_a("SXFunction") else ca.MX
        self.prev, self.cur = sym.sym("prev", rows), sym.sym("cur", rows)
        self._column_in = [self.prev, self.cur]
        self._column_mx = [ca.horzcat(self._first, self._W[:, : N - 1]), self._W]
        self.dt = prob.horizon / N
        if prob.free_final_time:
            self.dt = sym.sym("dt")
            self._column_in.append(self.dt)
            self._column_mx.append(self._T / N)
        self.wind = None
        if n_wind:
            self.wind = sym.sym("wind", nw, n_wind)
            self._column_in.append(self.wind)
            self._column_mx.append(ca.reshape(parts["wind"], nw, n_wind * N))
        self.ref = None
        if n_track:
            self.ref = sym.sym("ref", n_track)
            self._column_in.append(self.ref)
            self._column_mx.append(ca.reshape(parts["reference"], n_track, N))
        self.offset = None
        if n_offset:
            self.offset = sym.sym("offset", na)
            self._column_in.append(self.offset)
            self._column_mx.append(ca.reshape(parts["offset"], na, N))
        # the physical quantities at this column's node (with the control of its interval)
        self.q = prob.quantity_function(self.cur[:na], self.cur[na : na + nf])

    # ------------------------------------------------------------------ 2. dynamics
    def _dynamics(self) -> None:
        prob, na, nf = self.problem, self._na, self._nf
        args = [self.prev[:na], self.cur[na : na + nf], self.cur[na + nf :]]
        if prob.free_final_time:
            args.append(self.dt)
        if self.wind is not None:
            args.append(self.wind)
        x_end, residual = self.intervals.function(*args)
        if self.offset is not None:  # the defect correction (see solve)
            x_end = x_end + self.offset
        names = [prob.model.state_names[i] for i in prob.state_indices]
        self._add(
            x_end - self.cur[:na],
            0.0,
            0.0,
            [
                (f"continuity of {n}, interval {{k}}", float(s), quantity_unit(n))
                for s, n in zip(self._sx, names)
            ],
        )
        iv = self.intervals
        if iv.n_residual:
            self._add(
                residual,
                0.0,
                0.0,
                [(text, f, u) for text, (f, u) in zip(iv.residual_labels, iv.residual_units)],
            )

    # ------------------------------------------------------------------ 3. path constraints
    def _path(self) -> None:
        prob, m = self.problem, self.problem.model
        self._state_bounds: list[tuple[int, object]] = []
        for b in prob.path_constraints:
            i = prob.quantities.index(b.name)
            if i in prob.state_indices:
                self._state_bounds.append((prob.state_indices.index(i), b))
            elif i < m.nx:
                t = prob.node_times[1:]
                lo = profile_values(b.lower, t, f"lower path bound of {b.name}")
                hi = profile_values(b.upper, t, f"upper path bound of {b.name}")
                if np.any(lo > prob.x0[i]) or np.any(hi < prob.x0[i]):
                    raise InputError(
                        f"path bounds of {b.name} exclude its value {prob.x0[i]}, which "
                        "stays constant in this (symmetric) flight"
                    )
            else:

                def bound(t, value, what):
                    return profile_values(value, t, what)[None, :]

                self._add(
                    self.q[i],
                    lambda t, b=b: bound(t, b.lower, f"lower path bound of {b.name}"),
                    lambda t, b=b: bound(t, b.upper, f"upper path bound of {b.name}"),
                    [
                        (
                            f"path constraint on {b.name}, node {{node}} (t = {{t:.6g}} s)",
                            1.0,
                            quantity_unit(b.name),
                        )
                    ],
                )

    # ------------------------------------------------------------------ 4. terminal constraints
    def _terminal(self) -> None:
        prob, na, nf = self.problem, self._na, self._nf
        last = self._W[:, -1]
        q_end = prob.quantity_function(last[:na], last[na : na + nf])
        self._final = [
            (
                q_end[prob.quantities.index(b.name)],
                (b.lower, b.upper),
                (f"final constraint on {b.name}", 1.0, quantity_unit(b.name)),
            )
            for b in prob.final_constraints
        ]

    # ------------------------------------------------------------------ 5. rate limits
    def _increment(self, i: int):
        """``u_k - u_{k-1}`` (SI) of free control ``i`` in this column (``u_{-1} = u_prev``)."""
        j = self._na + i
        return (self.cur[j] - self.prev[j]) * self._su[i]

    def _rates(self) -> None:
        prob = self.problem
        for i, c in enumerate(prob.free_controls):
            if c in prob.rate_limits:
                self._add(
                    self._increment(i) / (prob.rate_limits[c] * self.dt),
                    -1.0,
                    1.0,
                    [(f"rate limit of {c}, interval {{k}}", 1.0, "x the limit")],
                )

    # ------------------------------------------------------------------ 6. objective
    def _objective(self) -> None:
        """The column's share of the objective (tracking, effort, smoothing: means over the
        nodes and intervals) and the terms of the whole horizon (fuel, time)."""
        prob, N, na = self.problem, self.problem.N, self._na
        j = 0
        for r, tr in enumerate(prob.tracking_terms):
            q = self.q[prob.quantities.index(tr.name)]
            j += tr.weight * ((q - self.ref[r]) / tr.scale) ** 2 / N
        for ef in prob.effort_terms:
            i = prob.free_controls.index(ef.name)
            u = self.cur[na + i] * self._su[i]
            j += ef.weight * ((u - prob.u0[prob.free_indices[i]]) / ef.scale) ** 2 / N
        for sm in prob.smoothing_terms:
            i = prob.free_controls.index(sm.name)
            j += sm.weight * (self._increment(i) / sm.scale) ** 2 / N
        self._j = j if isinstance(j, (ca.SX, ca.MX)) else type(self.cur)(j)
        J = 0
        if prob.fuel_weight:
            tanks = prob.model.layout.state.indices("fuel")
            fuel = [k for k, i in enumerate(prob.state_indices) if i in tanks]
            burnt = ca.sum1((self._x0[fuel] - self._W[fuel, N - 1]) * self._sx[fuel])
            J += prob.fuel_weight * burnt
        if prob.time_weight:
            J += prob.time_weight * self._T / prob.horizon
        self._J_horizon = J

    def _add(self, expr, lower, upper, labels) -> None:
        self._rows.append(_Rows(expr, lower, upper, labels))

    # ------------------------------------------------------------------ the NLP
    def _assemble(self, hessian: str, expand: bool, verbose: bool, ipopt: dict) -> None:
        """The interval column as one SX Function mapped over the intervals, the NLP, and its
        constraint Jacobian assembled from the column's SX Jacobian (block bidiagonal)."""
        N = self.problem.N
        g_col = ca.vertcat(*[r.expr for r in self._rows])
        self._n_rows = g_col.shape[0]
        column = ca.Function("interval_constraints", self._column_in, [g_col])
        column_cost = ca.Function("interval_objective", self._column_in, [self._j])
        G = column.map(N)(*self._column_mx)
        finals = [e for e, _, _ in self._final]
        g = ca.vertcat(ca.vec(G), *finals)
        self._J = ca.sum2(column_cost.map(N)(*self._column_mx)) + self._J_horizon
        self._nlp = {"x": self._w, "p": self._p, "f": self._J, "g": g}
        self.n_decision, self.n_constraints = self._w.shape[0], g.shape[0]
        self._options = {
            "ipopt.print_level": 5 if verbose else 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": 300,
            "ipopt.mu_strategy": "adaptive",
            **_MUMPS_ORDERING,
            "expand": expand,
            "calc_lam_p": False,
        }
        if hessian == "objective":
            self._options["hess_lag"] = self._objective_hessian()
        if self.jacobian == "assembled" and isinstance(g_col, ca.SX):
            self._options["jac_g"] = self._jacobian(g_col, g, finals)
        self._user_ipopt = {f"ipopt.{k}": v for k, v in ipopt.items()}
        self._objective_fn = ca.Function("objective", [self._w, self._p], [self._J])

    def _jacobian(self, g_col, g, finals) -> ca.Function:
        """``nlp_jac_g(x, p) -> g, jac_g_x``: the column's SX Jacobian, mapped, placed on the
        block diagonal (this column) and the block below it (the previous column)."""
        prob, N, rows = self.problem, self.problem.N, self._rows_w
        outs = [ca.jacobian(g_col, self.prev), ca.jacobian(g_col, self.cur)]
        if prob.free_final_time:
            outs.append(ca.jacobian(g_col, self.dt))
        jac_col = ca.Function("interval_column_jac", self._column_in, outs)
        J = jac_col.map(N)(*self._column_mx)
        on = ca.diagcat(*ca.horzsplit(J[1], rows))
        below = ca.diagcat(*ca.horzsplit(J[0], rows)[1:])
        below = ca.vertcat(ca.MX(self._n_rows, rows * (N - 1)), below)
        Jw = on + ca.horzcat(below, ca.MX(self._n_rows * N, rows))
        if prob.free_final_time:  # dt = T / N, T = w[-1] * horizon
            Jw = ca.horzcat(Jw, ca.vec(J[2]) * (prob.horizon / N))
        if finals:
            Jw = ca.vertcat(Jw, ca.jacobian(ca.vertcat(*finals), self._w))
        return ca.Function("nlp_jac_g", [self._w, self._p], [g, Jw], ["x", "p"], ["g", "jac_g_x"])

    def _objective_hessian(self) -> ca.Function:
        """Ipopt's ``hess_lag`` with the objective's curvature only: ``lam_f * triu(d2f/dw2)``.

        With SX columns it is assembled from the column objective's SX Hessian (the fuel and
        time terms are linear): block (k, k) holds this column's ``cur``-``cur`` block and the
        next column's ``prev``-``prev`` block, block (k-1, k) the ``prev``-``cur`` block."""
        lam_f = ca.MX.sym("lam_f")
        lam_g = ca.MX.sym("lam_g", self._nlp["g"].shape[0])
        if isinstance(self._j, ca.SX):
            N, rows = self.problem.N, self._rows_w
            H_cc = ca.triu(ca.hessian(self._j, self.cur)[0])
            H_pp = ca.triu(ca.hessian(self._j, self.prev)[0])
            H_pc = ca.jacobian(ca.gradient(self._j, self.prev), self.cur)
            blocks = ca.Function("interval_objective_hessian", self._column_in, [H_cc, H_pp, H_pc])
            cc, pp, pc = (ca.horzsplit(b, rows) for b in blocks.map(N)(*self._column_mx))
            H = ca.diagcat(*cc) + ca.diagcat(*pp[1:], ca.MX(rows, rows))
            upper = ca.diagcat(ca.MX(0, rows), *pc[1:])  # block (k-1, k): rows of k-1, cols of k
            H = H + ca.vertcat(upper, ca.MX(rows, rows * N))
            if self.problem.free_final_time:
                H = ca.diagcat(H, ca.MX(1, 1))
            H = lam_f * H
        else:
            H = lam_f * ca.triu(ca.hessian(self._J, self._w)[0])
        return ca.Function(
            "hess_lag_objective",
            [self._w, self._p, lam_f, lam_g],
            [H],
            ["x", "p", "lam_f", "lam_g"],
            ["triu_hess_gamma_x_x"],
        )

    def _nlpsol(self, extra: dict) -> ca.Function:
        opts = {**self._options, **extra, **self._user_ipopt}
        return compiled_nlpsol(self._name, "ipopt", self._nlp, opts, self.codegen, lookup=True)

    @property
    def _name(self) -> str:
        return f"ocp_{self.problem.name}_{self.transcription.name}"

    def _sibling(self, extra: dict, suffix: str) -> ca.Function:
        """Ipopt with the options ``extra`` on the first solver's own functions (compiled ones
        too), so nothing is derived or compiled again: the other kinds of ``_KINDS``."""
        shared = {
            option: self._base.get_function(f"nlp_{name}")
            for option, name in (("jac_g", "jac_g"), ("grad_f", "grad_f"), ("hess_lag", "hess_l"))
            if self._base.has_function(f"nlp_{name}")
        }
        opts = {**self._options, **extra, **self._user_ipopt, **shared}
        opts.pop("expand")  # the shared functions are already what expanding would make
        return ca.nlpsol(f"{self._name}_{suffix}", "ipopt", self._base.oracle(), opts)

    def _solver(self, kind: str) -> tuple[ca.Function, float]:
        """The Ipopt solver of ``kind`` (one of ``_KINDS``) and the time spent building it now
        (s; 0 once built)."""
        if kind in self._solvers:
            return self._solvers[kind], 0.0
        t = time.perf_counter()
        self._solvers[kind] = self._sibling(_KINDS[kind], kind)
        return self._solvers[kind], time.perf_counter() - t

    def solver_options(self) -> dict:
        """The ``nlpsol("ipopt")`` options of the cold solve (to pass the same NLP to another
        front end)."""
        return {**self._options, **self._user_ipopt}

    @property
    def nlp(self) -> dict:
        """The NLP as a dict ``{"x", "p", "f", "g"}`` of MX expressions (scaled variables)."""
        return dict(self._nlp)

    # ------------------------------------------------------------------ per solve: data
    def _node_times(self, t0: float) -> np.ndarray:
        """Nominal node times from ``t0`` (s), (N+1,)."""
        return t0 + self.problem.node_times

    def _bounds(self, t0: float):
        """Variable and constraint bounds (scaled) for a solve starting at ``t0``."""
        prob, N, na = self.problem, self.problem.N, self._na
        t_end = self._node_times(t0)[1:]
        lbw = np.full((self._rows_w, N), -np.inf)
        ubw = np.full((self._rows_w, N), np.inf)
        masses = prob.mass_ranges  # fuel and air never below empty, nor above full where filled
        for j, i in enumerate(prob.state_indices):
            if i in masses:
                lbw[j], ubw[j] = (v / self._sx[j] for v in masses[i])
        for j, b in self._state_bounds:
            lo = profile_values(b.lower, t_end, f"lower path bound of {b.name}")
            hi = profile_values(b.upper, t_end, f"upper path bound of {b.name}")
            if np.any(lo > hi):
                raise InputError(
                    f"path bounds of {b.name}: lower must be <= upper, got lower > upper at "
                    f"{int(np.sum(lo > hi))} of {np.size(lo > hi)} times"
                )
            lbw[j] = np.maximum(lbw[j], lo / self._sx[j])
            ubw[j] = np.minimum(ubw[j], hi / self._sx[j])
        for i, c in enumerate(prob.free_controls):
            if c in prob.control_bounds:
                lo, hi = prob.control_bounds[c]
                lbw[na + i], ubw[na + i] = lo / self._su[i], hi / self._su[i]
        lbw, ubw = [lbw.ravel(order="F")], [ubw.ravel(order="F")]
        if prob.free_final_time:
            lbw.append([prob.horizon_bounds[0] / prob.horizon])
            ubw.append([prob.horizon_bounds[1] / prob.horizon])
        los, his = zip(*(r.bounds(t_end) for r in self._rows))
        lo_g, hi_g = np.vstack(los), np.vstack(his)
        if np.any(lo_g > hi_g):
            raise InputError("path bounds: every lower bound must be <= its upper bound")
        lbg = [lo_g.ravel(order="F"), [b[0] for _, b, _ in self._final]]
        ubg = [hi_g.ravel(order="F"), [b[1] for _, b, _ in self._final]]
        return np.concatenate(lbw), np.concatenate(ubw), np.concatenate(lbg), np.concatenate(ubg)

    def _start(self, x0, u_prev) -> tuple[np.ndarray, np.ndarray]:
        """The full start state and control held before it, checked against what this NLP
        holds."""
        prob = self.problem
        x0 = prob.x0 if x0 is None else prob.model.check_state(x0)
        held = [i for i in range(prob.model.nx) if i not in prob.state_indices]
        if held and np.abs(x0[held] - prob.x0[held]).max() > _HELD_TOL:
            names = [prob.model.state_names[i] for i in held]
            raise InputError(
                f"x0 changes the states {names}, which this NLP holds at the problem's start "
                "values (symmetric flight); build a solver from a problem that starts there"
            )
        u = prob.u0 if u_prev is None else prob.model.check_control(u_prev)
        return x0, u

    def _parameters(
        self, x0: np.ndarray, u_prev: np.ndarray, t0: float, offset: np.ndarray | None = None
    ) -> np.ndarray:
        """The parameter vector: start, ``u_prev``, references and wind at ``t0`` + node times,
        and the defect-correction offsets ``offset`` (na x N, scaled; default zero)."""
        prob = self.problem
        t_end = self._node_times(t0)[1:]
        p = [x0[prob.state_indices] / self._sx, u_prev[prob.free_indices] / self._su]
        refs = [
            profile_values(tr.reference, t_end, f"reference of {tr.name}")
            for tr in prob.tracking_terms
        ]
        if refs:  # one column per node, as the NLP's reference matrix
            p.append(np.vstack(refs).ravel(order="F"))
        if self.wind is not None:
            p.append(
                prob.wind_samples(self._sample_times(t0, self.intervals.wind_fractions)).ravel()
            )
        if self._reference is not None:
            p.append(np.zeros(self._na * prob.N) if offset is None else offset.ravel(order="F"))
        return np.concatenate(p)

    def _offsets(self, w: np.ndarray, x0: np.ndarray, t0: float) -> np.ndarray:
        """Defect-correction offsets at the point ``w``: the reference integrator's end state of
        every interval minus the transcription's (na x N, scaled)."""
        prob, N, na, nf = self.problem, self.problem.N, self._na, self._nf
        if self._ends is None:  # compiled along with the NLP when it is; else on the cores,
            # or the reference's step compiled from the cache when an earlier run left it there
            threads = 1 if self.codegen.on else _reference_threads()
            self._ends = (
                compiled(self.intervals.mapped(N), self.codegen),
                self._reference.mapped(N, threads, self.codegen),
            )
        coll, ref = self._ends
        nodes, u, T = self._unpack(w)
        W = w[: self._rows_w * N].reshape(N, self._rows_w).T
        start = np.vstack([x0[prob.state_indices], nodes[: N - 1]]).T
        args = [start / self._sx[:, None], W[na : na + nf], W[na + nf :]]
        if prob.free_final_time:
            args.append(T / N)
        if self.wind is not None:
            args.append(
                prob.wind_samples(self._sample_times(t0, self.intervals.wind_fractions, T)).T
            )
        fractions = np.arange(self._reference.n_wind_samples) / (self._reference.n_wind_samples - 1)
        wind = prob.wind_samples(self._sample_times(t0, fractions, T)).T
        x_ref = np.asarray(ref(start, u.T, wind, T / N)) / self._sx[:, None]
        return x_ref - np.asarray(coll(*args)[0])

    def _sample_times(self, t0: float, fractions: np.ndarray, T: float | None = None):
        """Times ``t0 + (k + fraction) dt`` of every interval k, interval after interval."""
        T = self.problem.horizon if T is None else T
        dt = T / self.problem.N
        return (t0 + (np.arange(self.problem.N)[:, None] + fractions[None, :]) * dt).ravel()

    # ------------------------------------------------------------------ per solve: guesses
    def _pack(self, t0: float, T: float, states, controls) -> np.ndarray:
        """Decision vector from ``states(t) -> (len(t), nx)`` (full states, absolute times) and
        the free controls ``controls`` ``(N, n_free)``, for the final time ``T``."""
        prob, N = self.problem, self.problem.N
        t_end = t0 + np.linspace(0.0, T, N + 1)[1:]
        cols = [states(t_end)[:, prob.state_indices] / self._sx, controls / self._su]
        if self._ni:
            fr = self.intervals.internal_fractions
            xi = states(self._sample_times(t0, fr, T))[:, prob.state_indices] / self._sx
            cols.append(xi.reshape(N, fr.size * self._na))
        w = [np.hstack(cols).ravel()]
        if prob.free_final_time:
            w.append([T / prob.horizon])
        return np.concatenate(w)

    def _unpack(self, w: np.ndarray):
        """Node states 1..N (kept, SI), free controls (SI) and T from a decision vector."""
        prob, N = self.problem, self.problem.N
        W = w[: self._rows_w * N].reshape(N, self._rows_w)
        x = W[:, : self._na] * self._sx
        u = W[:, self._na : self._na + self._nf] * self._su
        T = float(w[-1]) * prob.horizon if prob.free_final_time else prob.horizon
        return x, u, T

    def _guess(self, guess, x0, t0):
        """Initial point and warm-start multipliers from ``guess`` (see :meth:`solve`)."""
        prob = self.problem
        if isinstance(guess, Plan):
            if (
                guess.decision is not None
                and guess.decision.size == self.n_decision
                and guess.lam_g is not None
                and guess.lam_g.size == self.n_constraints
                and guess.transcription == self.transcription.describe()
            ):
                return guess.decision, {"lam_x0": guess.lam_x, "lam_g0": guess.lam_g}
            guess = {"t": guess.t, "x": guess.x, "u": guess.u}
        if isinstance(guess, Trajectory):
            guess = {
                "t": guess.t,
                "x": guess.matrix(prob.model.state_names),
                "u": guess.matrix(prob.model.control_names),
            }
        u_held = np.tile(prob.u0[prob.free_indices], (prob.N, 1))
        if guess is None:  # the start's flight continued: positions and fuel at their start rates
            lay = prob.model.layout.state
            moving = lay.indices("position") + lay.indices("fuel")
            rate = np.zeros(prob.model.nx)
            rate[moving] = prob.model.xdot(x0, prob.u0, prob.wind_input(x0, t0)[0])[moving]
            fuel = lay.slice("fuel")

            def straight(ts):
                x = x0 + np.outer(ts - t0, rate)
                x[:, fuel] = np.maximum(x[:, fuel], 0.0)
                return x

            return self._pack(t0, prob.horizon, straight, u_held), {}
        if not isinstance(guess, dict) or "t" not in guess or "x" not in guess:
            raise InputError(
                "guess must be None, a Plan, a Trajectory or a dict with 't', 'x' (and 'u')"
            )
        t_g = np.asarray(guess["t"], dtype=float).ravel()
        x_g = np.asarray(guess["x"], dtype=float)
        if x_g.shape != (t_g.size, prob.model.nx):
            raise InputError(f"guess x must have shape (len(t), {prob.model.nx}), got {x_g.shape}")
        T = prob.horizon
        if prob.free_final_time:
            T = float(np.clip(t_g[-1] - t0, *prob.horizon_bounds))
        u = u_held
        if guess.get("u") is not None:
            u_g = np.asarray(guess["u"], dtype=float)
            t_u = t0 + np.linspace(0.0, T, prob.N + 1)[:-1]
            u = np.column_stack(
                [np.interp(t_u, t_g[: len(u_g)], u_g[:, i]) for i in prob.free_indices]
            )
        return self._pack(t0, T, lambda ts: _interp(ts, t_g, x_g), u), {}

    # ------------------------------------------------------------------ solve
    def solve(
        self, x0=None, t0: float = 0.0, u_prev=None, guess=None, refine: int | None = None
    ) -> Plan:
        """Solve from the start ``x0`` at ``t0``; returns a :class:`Plan` or raises
        :class:`~airship_casadi.errors.SolverError`. Nothing is rebuilt.

        Parameters
        ----------
        x0 : array (nx,) or None
            Start state (SI, rad); default the problem's. States the NLP holds (the lateral ones
            in symmetric flight) must keep the problem's start values.
        t0 : float
            Start time (s): the node times are ``t0 + k T / N``; the tracking references, the
            time-varying path bounds and the previewed wind are evaluated there.
        u_prev : array (nu,) or None
            The control held before ``t0`` (rate limits and smoothing start from it); default the
            problem's ``u0``.
        guess : None, Plan, Trajectory or dict
            The initial point. ``None``: the start's flight continued straight (attitude and
            velocities held, positions and fuel moving at their start rates under ``u0``). A
            :class:`Plan` of this solver (same transcription and size, e.g. from
            :meth:`shift`): a warm start with its primal and dual solution; any other Plan, a
            :class:`~airship_casadi.trajectory.Trajectory` or a dict with ``t`` (s, absolute),
            ``x`` ``(len(t), nx)`` and optionally ``u`` (full controls per sample): interpolated
            onto the nodes and the transcription's internal points.
        refine : int or None
            Most rounds of defect correction in this solve (a corrected collocation only);
            default the transcription's ``refine``. A receding horizon may pass 0: the offsets of
            the warm-start plan (shifted with it) are used as they are.

        Returns
        -------
        Plan
            Node times from ``t0``, states, full controls, statistics (``build_time``: what was
            built for this solve: the NLP on the first, a warm-start solver on the first warm
            one, else 0), the primal and dual solution.
        """
        t0 = float(t0)
        x0, u_prev = self._start(x0, u_prev)
        w, warm = self._guess(guess, x0, t0)
        build, self._pending_build = self._pending_build, 0.0
        lbw, ubw, lbg, ubg = self._bounds(t0)
        refining = self._reference is not None
        offset = guess.offset if refining and warm else None
        rounds = self.transcription.refine if refine is None else int(refine)
        if rounds < 0:
            raise InputError(f"refine must be an integer >= 0 or None, got {refine!r}")
        rounds = rounds if refining else 0
        elapsed, iterations = 0.0, 0
        changes: list[float] = []  # of the offsets, round by round
        for round_ in range(1 + rounds):
            kind = "warm" if warm else ("rough" if rounds else "cold")
            solver, built = self._solver(kind)
            build += built
            p = self._parameters(x0, u_prev, t0, offset)
            t1 = time.perf_counter()
            sol = solver(x0=np.clip(w, lbw, ubw), p=p, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg, **warm)
            st = solver.stats()
            iterations += int(st.get("iter_count", 0))
            w = np.asarray(sol["x"]).ravel()
            warm = {"lam_x0": np.asarray(sol["lam_x"]).ravel(), "lam_g0": sol["lam_g"]}
            if st["success"] and round_ < rounds and _predicted(changes) > _REFINED * _MARGIN:
                new = self._offsets(w, x0, t0)
                changes.append(float(np.abs(new - (0.0 if offset is None else offset)).max()))
                offset = new
                elapsed += time.perf_counter() - t1
                if changes[-1] <= _REFINED and kind != "rough":
                    break
                continue
            elapsed += time.perf_counter() - t1
            break
        stats = SolveStats(
            status=st["return_status"],
            success=bool(st["success"]),
            iterations=iterations,
            objective=float(sol["f"]),
            build_time=build,
            solve_time=elapsed,
            n_decision=self.n_decision,
            n_constraints=self.n_constraints,
        )
        if self.problem.free_final_time:  # a final time on its bound to Ipopt's tolerance is on it
            T = np.clip(w[-1], lbw[-1], ubw[-1])
            for bound in (lbw[-1], ubw[-1]):
                if abs(T - bound) <= _ON_BOUND * abs(bound):
                    T = bound
            w[-1] = T
        gval = np.asarray(sol["g"]).ravel()
        viol = np.maximum(np.maximum(lbg - gval, gval - ubg), 0.0)
        if not stats.success:
            raise self._failure(stats, viol, w, lbw, ubw, t0)
        return self._plan(
            w,
            x0,
            t0,
            stats,
            float(viol.max(initial=0.0)),
            warm["lam_x0"],
            np.asarray(sol["lam_g"]).ravel(),
            offset,  # the latest: at the solution when computed there
        )

    def _plan(self, w, x0, t0, stats, violation, lam_x, lam_g, offset) -> Plan:
        prob = self.problem
        x, u, T = self._unpack(w)
        return Plan(
            name=prob.name,
            t=t0 + np.linspace(0.0, T, prob.N + 1),
            x=np.vstack([x0, prob.embed(x)]),
            u=prob.full_controls(u),
            state_names=prob.model.state_names,
            control_names=prob.model.control_names,
            free_controls=prob.free_controls,
            stats=stats,
            max_constraint_violation=violation,
            decision=w,
            lam_x=lam_x,
            lam_g=lam_g,
            transcription=self.transcription.describe(),
            offset=offset,
        )

    # ------------------------------------------------------------------ receding horizon
    def shift(self, plan: Plan, intervals: int = 1) -> Plan:
        """``plan`` moved on by ``intervals`` control intervals: the warm start of the next solve
        of a receding horizon.

        Every per-interval block of the primal and dual solution (and of the defect-correction
        offsets) moves ``intervals`` columns to the left. The new last intervals repeat the last
        one: its controls and multipliers as they are, its states continued by the last
        interval's change (so that positions keep moving on). The node times start at
        ``plan.t[intervals]`` and the states and controls of the plan move with them, so the
        shifted plan is also the fallback schedule if the next solve fails.

        Parameters
        ----------
        plan : Plan
            A plan of this solver.
        intervals : int
            Intervals to move on (1 … N-1).

        Returns
        -------
        Plan
            The shifted plan (same statistics as ``plan``).
        """
        N = self.problem.N
        if int(intervals) != intervals or not 1 <= intervals < N:
            raise InputError(f"intervals must be an integer in [1, {N - 1}], got {intervals!r}")
        if (
            plan.decision is None
            or plan.decision.size != self.n_decision
            or (plan.transcription != self.transcription.describe())
        ):
            raise InputError("plan must come from this solver (same transcription and size)")
        n = int(intervals)
        na, nf = self._na, self._nf
        states = np.r_[0:na, na + nf : self._rows_w]  # rows of W that are states

        def moved(a: np.ndarray, continued=()) -> np.ndarray:
            tail = np.repeat(a[-1:], n, axis=0)
            continued = list(continued)
            if continued:
                step = a[-1, continued] - a[-2, continued]
                tail[:, continued] += np.outer(np.arange(1, n + 1), step)
            return np.vstack([a[n:], tail])

        def cols(v: np.ndarray, rows: int, continued=()) -> np.ndarray:
            head = moved(v[: rows * N].reshape(N, rows), continued)
            return np.concatenate([head.ravel(), v[rows * N :]])

        dt = plan.t[1] - plan.t[0]
        offset = None if plan.offset is None else moved(plan.offset.T).T
        return replace(
            plan,
            t=plan.t + n * dt,
            x=moved(plan.x, range(plan.x.shape[1])),
            u=moved(plan.u),
            decision=cols(plan.decision, self._rows_w, states),
            lam_x=cols(plan.lam_x, self._rows_w),
            lam_g=cols(plan.lam_g, self._n_rows),
            offset=offset,
        )

    # ------------------------------------------------------------------ evaluation
    def objective(self, t: np.ndarray, x: np.ndarray, u: np.ndarray) -> float:
        """The problem's objective for the node times ``t`` (N+1,), full node states ``x``
        ``(N+1, nx)`` and full controls ``u`` ``(N, nu)`` (e.g. a plan's nodes replayed in the
        simulator), with the references at those times."""
        prob = self.problem
        t = np.asarray(t, dtype=float)
        nodes = np.asarray(x, dtype=float)
        free = np.asarray(u, dtype=float)[:, prob.free_indices]
        T = float(t[-1] - t[0])
        w = self._pack(t[0], T, lambda ts: _interp(ts, t, nodes), free)
        p = self._parameters(nodes[0], prob.u0, float(t[0]))
        return float(self._objective_fn(w, p))

    # ------------------------------------------------------------------ failures
    def _label(self, row: int, t0: float) -> tuple[str, float, str]:
        N = self.problem.N
        if row >= self._n_rows * N:
            return self._final[row - self._n_rows * N][2]
        k, r = divmod(row, self._n_rows)
        labels = [lab for block in self._rows for lab in block.labels]
        text, factor, unit = labels[r]
        t = self._node_times(t0)[k + 1]
        return text.format(k=k, node=k + 1, t=t), factor, unit

    def _failure(self, stats: SolveStats, viol, w, lbw, ubw, t0) -> SolverError:
        """A SolverError naming Ipopt's status, the largest constraint violation and a hint."""
        prob = self.problem
        where = "no constraint is violated at the last iterate"
        if viol.size and viol.max() > 0:
            k = int(np.argmax(viol))
            text, factor, unit = self._label(k, t0)
            where = f"largest violation {viol[k] * factor:.3g} {unit} at {text}"
        _, uf, _ = self._unpack(w)
        _, lo, _ = self._unpack(np.where(np.isfinite(lbw), lbw, np.nan))
        _, hi, _ = self._unpack(np.where(np.isfinite(ubw), ubw, np.nan))
        on_bound = [
            c
            for i, c in enumerate(prob.free_controls)
            if np.any(
                np.isclose(uf[:, i], lo[:, i], rtol=0, atol=1e-6 * np.abs(lo[:, i]).max(initial=1))
                | np.isclose(
                    uf[:, i], hi[:, i], rtol=0, atol=1e-6 * np.abs(hi[:, i]).max(initial=1)
                )
            )
        ]
        bound = f"; controls on a bound: {on_bound}" if on_bound else ""
        hint = _HINTS.get(stats.status, "inspect the bounds and start from a better guess")
        if (
            on_bound
            and viol.max(initial=0.0) > _STILL_INFEASIBLE
            and "Infeasible" not in stats.status
        ):
            hint = (
                f"the constraints are still violated with {on_bound} on a bound: the request is "
                "probably infeasible within the bounds (widen them or free another control, e.g. "
                f"gamma); else {hint}"
            )
        msg = (
            f"OCP {prob.name!r} ({self.transcription.describe()}) failed: Ipopt status "
            f"{stats.status} after {stats.iterations} iterations; {where}{bound}; hint: {hint}"
        )
        return SolverError(
            msg, status=stats.status, details={"stats": stats, "largest_violation": where}
        )


def _predicted(changes: list[float]) -> float:
    """The next change of the correction's offsets predicted from ``changes`` (round by round):
    the last one times the slowest contraction between two consecutive ones; infinite with
    fewer than two (or a first one of zero)."""
    if len(changes) < 2 or not all(changes[:-1]):
        return math.inf
    return changes[-1] * max(b / a for a, b in itertools.pairwise(changes))


def _reference_threads() -> int:
    """Threads for the correction's reference integration (its intervals are independent): the
    cores this process may run on, at most ``_MAX_THREADS``; one in a worker process (a
    pool of processes, e.g. a study, already uses the cores)."""
    if multiprocessing.parent_process() is not None:
        return 1
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(cores or 1, _MAX_THREADS))


def _interp(t: np.ndarray, t_data: np.ndarray, x_data: np.ndarray) -> np.ndarray:
    """Columns of ``x_data`` (on ``t_data``) interpolated linearly at ``t``, ``(len(t), cols)``."""
    return np.column_stack([np.interp(t, t_data, x_data[:, i]) for i in range(x_data.shape[1])])
