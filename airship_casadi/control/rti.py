"""Real-time-iteration NMPC: one Gauss-Newton SQP step per sample, split into preparation and
feedback.

**The problem** is the converged NMPC's (:func:`~.nmpc.nmpc_problem`: the same horizon,
objective, bounds and rate limits, transcribed by the same
:class:`~airship_casadi.ocp.solver.OcpSolver` into one NLP in scaled variables ``w`` with the
parameters ``p``). Instead of solving that NLP to convergence every sample, the controller takes
one SQP step from the previous solution shifted by one interval (``OcpSolver.shift``), as the
real-time iteration of Diehl, Bock and Schloeder (2005) does.

**Gauss-Newton.** The objective is a sum of squares, ``f(w, p) = ||r(w, p)||^2`` with one
residual per tracking term and node and per effort term and interval (:meth:`RTI.residuals`:
``sqrt(weight / N) (q - ref) / scale``). The QP's Hessian is ``2 J_r' J_r`` (positive
semi-definite by construction; no multipliers needed), its gradient ``2 J_r' r``.

**Preparation** (after the command of sample k is out, before the state of sample k+1 arrives):
at the shifted guess ``w_bar`` and the *predicted* parameters ``p_bar`` (the start state the
plan predicts for t_{k+1}, the command just sent as the control held before it, the references
at t_{k+1}) it evaluates the constraints, their Jacobians in ``w`` and in the feedback part
``p_f = [x0; u_prev]`` of the parameters, and the Gauss-Newton Hessian and gradient, and builds
the QP in the step ``dw``::

    min  1/2 dw' H dw + (grad + H_wp dp_f)' dw
    s.t. lbg - g - J_p dp_f <= J_w dw <= ubg - g - J_p dp_f,   lbw - w_bar <= dw <= ubw - w_bar

(``H_wp``: the objective's mixed second derivative in w and p_f, zero for this objective).

**Feedback** (when the state of sample k+1 arrives): ``dp_f`` (the measured start state and
control held before it, minus their predictions) enters the QP's bounds and gradient only —
the initial-value embedding, linearised — and the QP is solved once; the command is the first
control of ``w_bar + dw``. The feedback latency (:attr:`RTI.feedback_times`) is timed alone; the
preparation (:attr:`RTI.preparation_times`) runs after it within the same controller call, so the
loop's per-sample time (``ControllerLog.solve_time``) is the whole step.

**Start.** The first sample's guess is the converged NLP (Ipopt) at the task's start, solved
when the controller is built (offline, as the real-time iteration's initialisation is).

**Condensing** (default, ``condensed=True``): the continuity and collocation equations are
solved for the state steps (sparse LU of their block), ``dw = Z du + z0 + Z_p dp_f``, leaving a
dense QP in the free controls' steps with the rate limits and the states' finite bounds (the fuel
masses) as its rows; ``condensed=False`` gives the QP solver the sparse QP in every variable.

**QP solver by measurement** (``python bench/bench_rti.py --qp``, docs/control.md): every CasADi
QP plugin on both forms; :data:`DEFAULT_QP_SOLVER`, DAQP on the condensed QP, has the shortest
feedback with qpOASES (which prints a banner on first use).

**Failure.** A QP that fails (its status) is not used: the command is the shifted previous
plan's first control and the log records the QP's status, as the NMPC's fallback does.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping

import casadi as ca
import numpy as np
import scipy.sparse.linalg

from ..codegen import compiled
from ..errors import InputError
from ..ocp.result import Plan
from ..ocp.solver import OcpSolver
from ..ocp.transcription import Transcription
from ..settings import CodegenLike, CodegenOptions
from ..validation import positive
from .defaults import DEFAULT_HORIZON, DEFAULT_TS
from .log import STATUS_OK, Command
from .loop import Controller
from .nmpc import DEFAULT_TRANSCRIPTION, IPOPT_OPTIONS, NMPCWeights, nmpc_problem
from .task import TrackingTask

__all__ = ["RTI", "QP_SOLVERS", "DEFAULT_QP_SOLVER", "QP_OPTIONS", "DEFINITE_ONLY"]

#: CasADi QP plugins the controller accepts (``qp_solver=``).
QP_SOLVERS: tuple[str, ...] = ("qrqp", "osqp", "hpipm", "daqp", "proxqp", "qpoases", "highs")
#: The QP solver chosen by measurement (docs/control.md).
DEFAULT_QP_SOLVER = "daqp"
#: Options of each QP plugin: silent, and tolerances fine enough that the command is the QP's
#: solution to well below the actuators' resolution.
QP_OPTIONS: dict[str, dict] = {
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False},
    "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 20000}},
    "hpipm": {},
    "daqp": {},
    "proxqp": {"proxqp": {"eps_abs": 1e-9}},
    "qpoases": {"printLevel": "none"},
    "highs": {"highs": {"output_flag": False}},
}
#: QP plugins that need a positive definite Hessian: the condensed QP's only (the sparse QP's
#: Gauss-Newton Hessian is singular in the collocation's internal states).
DEFINITE_ONLY: tuple[str, ...] = ("daqp",)
#: Log status of a sample whose QP failed (the QP solver's own status follows it).
STATUS_QP_FAILED = "qp failed"


class RTI(Controller):
    """Real-time-iteration NMPC of a :class:`~.task.TrackingTask` (see the module docstring).

    Parameters
    ----------
    task : TrackingTask
        The task; the NLP is built for it.
    ts : float
        Sample time (s).
    horizon : float
        Prediction horizon (s), a whole number >= 2 of samples.
    weights : NMPCWeights, optional
        The objective (the converged NMPC's by default).
    transcription : Transcription, optional
        How the NLP is transcribed (default the NMPC's).
    qp_solver : str
        A CasADi QP plugin among :data:`QP_SOLVERS` (default :data:`DEFAULT_QP_SOLVER`).
    qp_options : mapping, optional
        Options of the QP plugin over :data:`QP_OPTIONS`.
    condensed : bool
        Condense the QP onto the free controls (default) or solve it sparse in every variable.
    codegen : CodegenOptions, bool or "auto"
        Compile the preparation's Function (:class:`~airship_casadi.settings.CodegenOptions`).

    Attributes
    ----------
    solver : OcpSolver
        The NLP (its Ipopt solves the start's guess).
    feedback_times, preparation_times : list of float
        Wall time of every feedback and preparation phase of the current run (s).
    plan : Plan or None
        The last plan flown.

    Examples
    --------
    >>> from airship_casadi.cases.cruise import cruise_task
    >>> from airship_casadi.control import run_closed_loop
    >>> task = cruise_task(duration=100.0)
    >>> rti = RTI(task, horizon=100.0)
    >>> res = run_closed_loop(task, rti)
    >>> res.log.statuses, len(rti.feedback_times)
    ({'ok': 10}, 10)
    """

    name = "RTI NMPC"

    def __init__(
        self,
        task: TrackingTask,
        ts: float = DEFAULT_TS,
        horizon: float = DEFAULT_HORIZON,
        weights: NMPCWeights | None = None,
        transcription: Transcription | None = None,
        qp_solver: str = DEFAULT_QP_SOLVER,
        qp_options: Mapping | None = None,
        condensed: bool = True,
        codegen: CodegenLike = False,
    ):
        if qp_solver not in QP_SOLVERS:
            raise InputError(f"qp_solver must be one of {list(QP_SOLVERS)}, got {qp_solver!r}")
        if not condensed and qp_solver in DEFINITE_ONLY:
            raise InputError(
                f"qp_solver {qp_solver!r} needs a positive definite Hessian: use it with "
                "condensed=True (the sparse QP's Hessian is singular)"
            )
        self.task, self.ts = task, positive("ts", ts, "s")
        self.problem = nmpc_problem(task, ts, horizon, weights)
        self.qp_solver = qp_solver
        self.codegen = CodegenOptions.of(codegen)
        self.solver = OcpSolver(
            self.problem,
            transcription or DEFAULT_TRANSCRIPTION,
            expand=True,
            ipopt=IPOPT_OPTIONS,
        )
        s = self.solver
        self._nf_p = s._na + s._nf  # the feedback part of the parameters: [x0; u_prev]
        self._build_functions()
        self._partition()
        self.condensed = bool(condensed)
        if self.condensed:
            nu, rows = self._cu.size, self._ineq.size + self._bounded.size
            sparsity = {"h": ca.Sparsity.dense(nu, nu), "a": ca.Sparsity.dense(rows, nu)}
        else:
            sparsity = {"h": self._H_sp, "a": self._A_sp}
        self._qp = ca.conic(
            "rti_qp",
            qp_solver,
            sparsity,
            {**QP_OPTIONS[qp_solver], **dict(qp_options or {}), "error_on_fail": False},
        )
        self._start_plan = s.solve()  # the converged NLP at the task's start: the first guess
        self.feedback_times: list[float] = []
        self.preparation_times: list[float] = []
        self.plan: Plan | None = None
        self._prepared: dict | None = None

    # ------------------------------------------------------------------ the functions
    def residuals(self, w, p):
        """The Gauss-Newton residuals ``r(w, p)`` (``f = ||r||^2``) of the decision vector ``w``
        and parameters ``p`` of the NLP (scaled, as :class:`OcpSolver` lays them out): the
        tracking terms at the nodes 1 … N, then the effort terms on the intervals."""
        s, prob = self.solver, self.problem
        N, na, nf = prob.N, s._na, s._nf
        W = ca.reshape(w[: s._rows_w * N], s._rows_w, N)
        q = prob.quantity_function.map(N)(W[:na, :], W[na : na + nf, :])
        n_track = len(prob.tracking_terms)
        ref = ca.reshape(p[na + nf : na + nf + n_track * N], n_track, N)
        r = []
        for k, tr in enumerate(prob.tracking_terms):
            row = q[prob.quantities.index(tr.name), :]
            r.append(math.sqrt(tr.weight / N) * (row - ref[k, :]).T / tr.scale)
        for ef in prob.effort_terms:
            i = prob.free_controls.index(ef.name)
            u = W[na + i, :] * s._su[i]
            r.append(math.sqrt(ef.weight / N) * (u - prob.u0[prob.free_indices[i]]).T / ef.scale)
        return ca.vertcat(*r)

    def _build_functions(self) -> None:
        """``rti_prepare(w, p) -> g, J_w, J_p, grad, H, H_wp``, expanded to SX (and compiled
        when asked), and the sparsity of the QP."""
        s = self.solver
        nlp = s.nlp
        w, p = nlp["x"], nlp["p"]
        pf = ca.MX.sym("pf", self._nf_p)
        p_sub = ca.vertcat(pf, p[self._nf_p :])
        g = ca.substitute(nlp["g"], p, p_sub)
        r = ca.substitute(self.residuals(w, p), p, p_sub)
        Jr = ca.jacobian(r, w)
        grad = 2 * ca.mtimes(Jr.T, r)
        H = 2 * ca.mtimes(Jr.T, Jr)
        outs = [g, ca.jacobian(g, w), ca.jacobian(g, pf), grad, H, ca.jacobian(grad, pf)]
        names = ["g", "J_w", "J_p", "grad", "H", "H_wp"]
        # the first entries of p (x0, u_prev) are replaced by pf, whatever their values
        fn = ca.Function("rti_prepare", [w, pf, p], outs, ["w", "pf", "p"], names).expand()
        self._prepare_fn = compiled(fn, self.codegen)
        gn = ca.sumsqr(self.residuals(w, p))
        self._gauss_newton_objective = ca.Function("rti_objective", [w, p], [gn])
        self._H_sp, self._A_sp = fn.sparsity_out("H"), fn.sparsity_out("J_w")

    def _partition(self) -> None:
        """Indices of the free controls (``_cu``, interval after interval) and of the states
        (``_cs``) in the decision vector; the equality rows (``_eq``: continuity and residuals)
        and the others (``_ineq``: rate limits) of the constraints; the states with a finite
        bound (``_bounded``: the fuel masses)."""
        s, N = self.solver, self.problem.N
        rows = np.arange(s.n_decision).reshape(N, s._rows_w)
        is_u = np.zeros(s._rows_w, dtype=bool)
        is_u[s._na : s._na + s._nf] = True
        self._cu, self._cs = rows[:, is_u].ravel(), rows[:, ~is_u].ravel()
        lbw, ubw, lbg, ubg = s._bounds(0.0)
        self._eq = np.flatnonzero(lbg == ubg)
        self._ineq = np.flatnonzero(lbg != ubg)
        finite = np.isfinite(lbw) | np.isfinite(ubw)
        self._bounded = self._cs[finite[self._cs]]
        if self._eq.size != self._cs.size:
            raise InputError(
                f"condensing needs one equality row per state variable, the NLP has "
                f"{self._eq.size} for {self._cs.size}"
            )

    # ------------------------------------------------------------------ the controller
    def start(self, task: TrackingTask, ts: float) -> None:
        """Check that ``task`` and ``ts`` (s) are those the NLP was built for; prepare the
        first sample from the converged start plan."""
        if task is not self.task and not (
            np.array_equal(task.x0, self.task.x0)
            and np.array_equal(task.u0, self.task.u0)
            and task.controls == self.task.controls
        ):
            raise InputError("the RTI NMPC was built for another task (start or controls)")
        if not math.isclose(ts, self.ts, rel_tol=1e-12):
            raise InputError(f"the RTI NMPC is built for ts = {self.ts:g} s, not {ts:g} s")
        self.feedback_times, self.preparation_times = [], []
        self.plan = None
        plan = self._start_plan
        self._prepare(0.0, plan, task.x0, task.u0)

    def _prepare(self, t: float, guess: Plan, x0_pred: np.ndarray, u_prev_pred: np.ndarray):
        """The preparation phase for the sample at ``t`` (s) from the plan ``guess`` (its
        decision vector is the linearisation point), with the predicted start ``x0_pred`` and
        control held before it ``u_prev_pred`` (full vectors, SI)."""
        s = self.solver
        t0 = time.perf_counter()
        w_bar = guess.decision
        p_bar = s._parameters(x0_pred, u_prev_pred, t)
        pf_bar = p_bar[: self._nf_p]
        g, J_w, J_p, grad, H, H_wp = self._prepare_fn(w_bar, pf_bar, p_bar)
        lbw, ubw, lbg, ubg = s._bounds(t)
        g = np.asarray(g).ravel()
        qp = {
            "grad": np.asarray(grad).ravel(),
            "J_p": np.asarray(ca.densify(J_p)),
            "H_wp": np.asarray(ca.densify(H_wp)),
            "lba": lbg - g,
            "uba": ubg - g,
            "lbx": lbw - w_bar,
            "ubx": ubw - w_bar,
        }
        if self.condensed:
            qp = self._condense(H.sparse(), J_w.sparse(), qp)
        else:
            qp.update(h=H, a=J_w)
        self._prepared = {"t": t, "guess": guess, "pf": pf_bar, "qp": qp}
        self.preparation_times.append(time.perf_counter() - t0)

    def _condense(self, H, A, qp: dict) -> dict:
        """The QP in the free controls' steps ``du`` alone: the equality rows (continuity and
        the transcription's residuals) solved for the state steps,
        ``dw = Z du + z0 + Z_p dp_f`` (sparse LU of their state block), the objective, the
        inequality rows and the finite bounds of the states expressed in ``du``."""
        cu, cs, eq = self._cu, self._cs, self._eq
        A_eq = A[eq]
        lu = scipy.sparse.linalg.splu(A_eq[:, cs].tocsc())
        rhs = np.column_stack(
            [qp["lba"][eq], -A_eq[:, cu].toarray(), -qp["J_p"][eq]]
        )  # lba = uba on the equality rows
        X = lu.solve(rhs)
        n, nu = A.shape[1], cu.size
        Z = np.zeros((n, nu + 1 + self._nf_p))
        Z[cs] = X[:, [0, *range(1, nu + 1), *range(nu + 1, X.shape[1])]]
        Z[cu, 1 : nu + 1] = np.eye(nu)
        z0, Zu, Zp = Z[:, 0], Z[:, 1 : nu + 1], Z[:, nu + 1 :]
        HZ = H @ Z
        gu = Zu.T @ (HZ[:, 0] + qp["grad"])
        gp = Zu.T @ (HZ[:, nu + 1 :] + qp["H_wp"])
        Hc = Zu.T @ HZ[:, 1 : nu + 1]
        ineq, bounded = self._ineq, self._bounded
        A_in = A[ineq]
        C = np.vstack([A_in @ Zu, Zu[bounded]])
        c0 = np.concatenate([A_in @ z0, z0[bounded]])
        Cp = np.vstack([A_in @ Zp + qp["J_p"][ineq], Zp[bounded]])
        lo = np.concatenate([qp["lba"][ineq], qp["lbx"][bounded]]) - c0
        hi = np.concatenate([qp["uba"][ineq], qp["ubx"][bounded]]) - c0
        return {
            "h": ca.DM(0.5 * (Hc + Hc.T)),
            "grad": gu,
            "H_wp": gp,
            "a": ca.DM(C),
            "J_p": Cp,
            "lba": lo,
            "uba": hi,
            "lbx": qp["lbx"][cu],
            "ubx": qp["ubx"][cu],
            "expand": (z0, Zu, Zp),
        }

    def __call__(self, t: float, x: np.ndarray, applied: np.ndarray) -> Command:
        """Feedback from the measured state ``x`` at ``t`` (s) and the free controls
        ``applied`` over the last sample, then the preparation of the next sample."""
        task, s, prep = self.task, self.solver, self._prepared
        if prep is None or not math.isclose(prep["t"], t, abs_tol=1e-9 * self.ts):
            raise InputError(
                f"the RTI NMPC was prepared for t = {prep['t'] if prep else None} s, called at "
                f"t = {t:g} s: call it once per sample, in order, after start()"
            )
        t0 = time.perf_counter()
        qp, guess = prep["qp"], prep["guess"]
        idx = s.problem.state_indices
        pf = np.concatenate(
            [np.asarray(x, dtype=float)[idx] / s._sx, np.asarray(applied, dtype=float) / s._su]
        )
        dp = pf - prep["pf"]
        shift = qp["J_p"] @ dp
        sol = self._qp(
            h=qp["h"],
            g=qp["grad"] + qp["H_wp"] @ dp,
            a=qp["a"],
            lba=qp["lba"] - shift,
            uba=qp["uba"] - shift,
            lbx=qp["lbx"],
            ubx=qp["ubx"],
        )
        step = np.asarray(sol["x"]).ravel()
        first = self._cu[: s._nf]  # the first interval's controls
        du = step[: s._nf] if self.condensed else step[first]
        values = (guess.decision[first] + du) * s._su
        self.feedback_times.append(time.perf_counter() - t0)
        stats = self._qp.stats()
        iterations = int(stats.get("iter_count", 0))
        x0 = s.problem.x0.copy()
        x0[idx] = np.asarray(x, dtype=float)[idx]
        if not stats["success"]:
            self.plan = s.shift(self.plan) if self.plan is not None else guess
            command = Command(
                task.free_part(self.plan.u[0]),
                f"{STATUS_QP_FAILED}: {stats.get('return_status', 'unknown')}",
                iterations,
                fallback=True,
                message="QP failed; flying the shifted previous plan",
            )
        else:
            if self.condensed:
                z0, Zu, Zp = qp["expand"]
                step = Zu @ step + z0 + Zp @ dp
            w = guess.decision + step
            self.plan = s._plan(w, x0, t, guess.stats, 0.0, guess.lam_x, guess.lam_g, None)
            command = Command(values, STATUS_OK, iterations)
        nxt = s.shift(self.plan)
        self._prepare(t + self.ts, nxt, nxt.x[0], task.full_controls(command.values))
        return command
