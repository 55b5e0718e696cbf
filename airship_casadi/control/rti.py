"""Real-time-iteration NMPC: one Gauss-Newton SQP step per sample, split into preparation and
feedback, every phase one CasADi Function (compiled with ``codegen``, exported as C by
:mod:`.c_export`).

**The problem** is the converged NMPC's (:func:`~.nmpc.nmpc_problem`: the same horizon,
objective, bounds and rate limits, transcribed by the same
:class:`~airship_casadi.ocp.solver.OcpSolver` into one NLP in scaled variables ``w`` whose
interval columns ``[s_k, u_k, z_k]`` hold the state at the interval's end node, its free
controls and the collocation states). Instead of solving that NLP to convergence every sample,
the controller takes one SQP step from the previous solution shifted by one interval, as the
real-time iteration of Diehl, Bock and Schloeder (2005) does.

**Gauss-Newton.** The objective is a sum of squares, ``f(w, p) = ||r(w, p)||^2`` with one
residual per tracking term and node and per effort term and interval (:meth:`RTI.residuals`:
``sqrt(weight / N) (q - ref) / scale``). The QP's Hessian is ``2 J_r' J_r`` (positive
semi-definite by construction; no multipliers needed), its gradient ``2 J_r' r``.

**The stage-wise QP** (the preparation's work, :attr:`RTI.functions` ``prepare``; cost, code
and memory O(N)): one stage Function, mapped over the N intervals, linearises one interval
column (the NLP's own constraint rows and residuals of that column, ``OcpSolver``'s column
symbols, in SX); its equality rows (continuity and collocation) are solved for the column's
states by a sparse Householder QR written out symbolically when the controller is built (the
Jacobian's structure is known then: no factorisation at run time),
``d[s_k; z_k] = L_k [1; dx_{k-1}; du_k]``. With the stage state
``x_k = [dx_{k-1}; du_{k-1}]`` (the previous column's state and control steps; ``x_0`` is the
feedback ``dp = [dx_0; du_prev]``, the measured start state and the control held before it,
minus their predictions) every stage is local: the dynamics ``x_{k+1} = c_k + F_k [x_k; du_k]``,
the residuals ``r_k + R_k [x_k; du_k]``, the rate limits and the states' finite bounds (the
fuel) affine in ``[x_k; du_k]``. The QP in ``z = [x_0, du_0, x_1, du_1, ..., x_N]`` ::

    min  1/2 z' H z + g' z
    s.t. lba <= A z <= uba,   lbx <= z <= ubx,   x_0 = dp

has the block-diagonal Hessian ``2 R_k' R_k`` and the dynamics and inequality rows stage by
stage; only ``x_0``'s bounds depend on ``dp``.

**Riccati.** Without its inequalities the QP is solved by a Riccati recursion over the stages
(``mapaccum``): backward from the last stage the value function ``x' P_k x + 2 p_k' x`` and the
control law ``du_k = k_k + K_k x_k`` (prepared), forward from ``x_0 = dp`` every
``[x_k; du_k]``, the dynamics rows' multipliers ``-2 (P_{k+1} x_{k+1} + p_{k+1})`` and the
stages' constraint values (in the feedback: a rollout of 60 small matrix-vector products).

**Active set.** Where the Riccati solution breaks an inequality (a rate limit or a control
bound binds) the QP is solved by a dual active-set method (Goldfarb and Idnani) over the same
recursion: from the Riccati solution (the unconstrained minimiser, dual feasible) each
iteration takes the most broken constraint, solves the QP with it and the active ones as
equalities (a Riccati recursion whose stages eliminate them: each stage's KKT system in its
control steps and active multipliers, fixed size with the inactive ones masked, reduced to its
Schur complement in the multipliers, regularised by :data:`ACTIVE_SET_REGULARISATION`), and
steps to it, or part of the way when an active multiplier would change sign, dropping that
constraint; it stops when nothing is broken, at most :attr:`RTI.active_set` iterations (a
switch skips the rest). Only the first :data:`ACTIVE_SET_STAGES` stages' constraints are made
active (the later stages keep the prepared value function). If its answer fails the KKT check
(more iterations needed, a constraint active later, degenerate sets) the QP solver solves the QP
(:attr:`RTI.qp_solver`). The log's iteration count says which: 0 Riccati, 1 active set, 2 QP
solver.

**Preparation** (after the command of sample k is out, before the state of sample k+1 arrives):
the QP's step is expanded stage by stage (``expand``), the solution shifted by one interval
(``shift``: as :meth:`OcpSolver.shift` does it), and the stage-wise QP and its Riccati
recursion built at the shifted point with the *predicted* start (the plan's next node) and the
command just sent as the control held before it (``prepare``). **Feedback** (when the state of
sample k+1 arrives): ``dp`` enters as ``x_0`` — the initial-value embedding, linearised. The
Riccati solution is the QP's solution wherever it satisfies the inequalities and bounds (a
convex QP); otherwise the active set, then the QP solver, solve it (``feedback``; short-circuit
``if_else``: only the branch taken is evaluated). The active set's and the QP solver's answers
are checked by their KKT residual (with their multipliers) against :data:`KKT_TOL`; the
Riccati solution satisfies the dynamics and its stationarity by construction, so only its
finiteness is checked there (a singular stage). The command is the first control of the
linearisation point plus the step. The feedback latency (:attr:`RTI.feedback_times`) is timed
alone; the preparation (:attr:`RTI.preparation_times`) runs after it within the same
controller call, so the loop's per-sample time (``ControllerLog.solve_time``) is the whole step.
The phases run on preallocated arrays (``casadi.Function.buffer``: nothing is converted or
allocated per call), laid out as the C export's state struct.

**Start.** The first sample's guess is the converged NLP (Ipopt) at the task's start, solved
when the controller is built (offline, as the real-time iteration's initialisation is).

**Restrictions** (checked when the controller is built): the references are affine in time
(:class:`~.task.Reference`; they are computed inside ``prepare`` from the sample time), the
bounds do not change in time, the transcription's equality rows are one per column state, its
inequality rows and residuals involve one column and the previous column's states and
controls, and there is no wind preview, free final time or defect correction. (A stage whose
control Hessian is singular, no effort term, makes the Riccati solution NaN: the KKT check
fails and the feedback solves the QP.)

**QP solver by measurement** (``python bench/bench_rti.py --qp``, docs/control.md):
:data:`DEFAULT_QP_SOLVER` (qrqp, a sparse active-set solver, whose code CasADi generates as
plain C: the C export flies it, :data:`GENERATED_QP_SOLVERS`) for the samples the active set
leaves. HPIPM is told the stage structure; the dense DAQP cannot take the stage-wise QP (its
Hessian is only semi-definite).

**Failure.** A QP that fails is not used: the command is the shifted previous plan's first
control and the log records the QP's message, as the NMPC's fallback does.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping

import casadi as ca
import numpy as np

from ..codegen import compiled
from ..errors import InputError
from ..ocp.result import Plan
from ..ocp.solver import OcpSolver
from ..ocp.terms import profile_values
from ..ocp.transcription import Transcription
from ..settings import CodegenLike, CodegenOptions
from ..validation import positive
from .defaults import DEFAULT_HORIZON, DEFAULT_TS
from .log import STATUS_OK, Command
from .loop import Controller
from .nmpc import DEFAULT_TRANSCRIPTION, IPOPT_OPTIONS, NMPCWeights, nmpc_problem
from .task import TrackingTask

__all__ = [
    "RTI",
    "QP_SOLVERS",
    "DEFAULT_QP_SOLVER",
    "QP_OPTIONS",
    "GENERATED_QP_SOLVERS",
    "KKT_TOL",
    "ACTIVE_SET_ITERATIONS",
]

#: CasADi QP plugins the controller accepts (``qp_solver=``).
QP_SOLVERS: tuple[str, ...] = (
    "qrqp",
    "daqp",
    "osqp",
    "hpipm",
    "fatrop",
    "proxqp",
    "qpoases",
    "highs",
)
#: The QP solver chosen by measurement on the stage-wise QP (docs/control.md): qrqp, the
#: fastest there, and the one whose code CasADi generates (the C export flies it).
DEFAULT_QP_SOLVER = "qrqp"
#: QP plugins whose code CasADi generates (the feedback is then compiled with ``codegen``).
GENERATED_QP_SOLVERS: tuple[str, ...] = ("qrqp",)
#: Options of each QP plugin: silent, and tolerances fine enough that the command is the QP's
#: solution to well below the actuators' resolution.
QP_OPTIONS: dict[str, dict] = {
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False},
    "daqp": {},
    "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 20000}},
    "hpipm": {},
    "fatrop": {},
    "proxqp": {"proxqp": {"eps_abs": 1e-9}},
    "qpoases": {"printLevel": "none"},
    "highs": {"highs": {"output_flag": False}},
}
#: Most iterations of the active-set Riccati (``RTI(active_set=)``): each adds the most broken
#: constraint, or drops one whose multiplier would change sign; the paper's gust's QPs take 5-6,
#: a gust three times as strong needs more than 8 on some samples (they went to the QP solver).
ACTIVE_SET_ITERATIONS = 16
#: The first stages whose constraints the active-set Riccati makes active (2 minutes at the
#: 10 s sample time; a QP with a constraint active later goes to the QP solver).
ACTIVE_SET_STAGES = 12
#: Regularisation of the active-set Riccati's stage KKT systems (scaled units).
ACTIVE_SET_REGULARISATION = 1e-12
#: Largest constraint violation (scaled) the active-set Riccati leaves.
VIOLATION_TOL = 1e-9
#: Largest KKT residual of an accepted QP solution (:func:`_kkt_residual`, relative).
KKT_TOL = 1e-6
#: Log status of a sample whose QP failed (the QP solver's message follows it).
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
    active_set : int
        Most iterations of the active-set Riccati that solves the QP where the Riccati
        solution breaks a constraint (default :data:`ACTIVE_SET_ITERATIONS`; 0: the QP solver
        solves it).
    codegen : CodegenOptions, bool or "auto"
        Compile the phases' Functions (:class:`~airship_casadi.settings.CodegenOptions`; the
        feedback only with a QP solver of :data:`GENERATED_QP_SOLVERS`).

    Attributes
    ----------
    solver : OcpSolver
        The NLP (its Ipopt solves the start's guess).
    functions : dict of casadi.Function
        The phases, uncompiled: ``feedback``, ``expand``, ``shift``, ``prepare``.
    feedback_times, preparation_times : list of float
        Wall time of every feedback and preparation phase of the current run (s).
    feedback_cpu_times, preparation_cpu_times : list of float
        Their CPU time (the thread's, s): what the phases cost apart from a loaded machine's
        scheduler.

    Examples
    --------
    A task of 100 s built from its parts (the cruise's start, references and limits are in
    ``airship_casadi.cases.cruise``; any trimmed start works):

    >>> from airship_casadi import AirshipModel, AirshipParams, Trimmer
    >>> from airship_casadi.control import ActuatorLimits, Channel, Reference, TrackingTask
    >>> from airship_casadi.control import run_closed_loop
    >>> params = AirshipParams.as500()
    >>> trim = Trimmer(params).steady_state({"T_main": 20.0}, fuel_fraction=1.0)
    >>> model, controls = AirshipModel(params), ("T_main", "delta_e")
    >>> pitch = Channel("theta", Reference(float(trim.x[model.index("theta")])), scale=0.01)
    >>> task = TrackingTask(
    ...     model,
    ...     trim.x,
    ...     trim.u,
    ...     controls,
    ...     ActuatorLimits.of(params, controls),
    ...     {"pitch": pitch},
    ...     hold=(),
    ...     duration=100.0,
    ... )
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
        codegen: CodegenLike = False,
        active_set: int = ACTIVE_SET_ITERATIONS,
    ):
        if qp_solver not in QP_SOLVERS:
            raise InputError(f"qp_solver must be one of {list(QP_SOLVERS)}, got {qp_solver!r}")
        self.task, self.ts = task, positive("ts", ts, "s")
        self.problem = nmpc_problem(task, ts, horizon, weights)
        self.qp_solver = qp_solver
        whole = isinstance(active_set, (int, np.integer)) and not isinstance(active_set, bool)
        if not whole or active_set < 0:
            raise InputError(f"active_set must be a whole number >= 0, got {active_set!r}")
        self.active_set = int(active_set)
        self.qp_options = {**QP_OPTIONS[qp_solver], **dict(qp_options or {})}
        self.codegen = CodegenOptions.of(codegen)
        self.solver = OcpSolver(
            self.problem, transcription or DEFAULT_TRANSCRIPTION, expand=True, ipopt=IPOPT_OPTIONS
        )
        self._check_supported()
        self.functions = fns = self._build_functions()
        self._start_plan = self.solver.solve()  # the converged NLP at the task's start
        self._fn = {k: compiled(fns[k], self.codegen) for k in ("prepare", "expand", "shift")}
        self._fn["feedback"] = fns["feedback"]
        if qp_solver in GENERATED_QP_SOLVERS and self.codegen.on:  # checked at the start's QP
            w, pf = self._start_point()
            qp = self._fn["prepare"](w, pf, 0.0)[:-1]
            point = [*qp, w[self._u.tolist()], ca.DM.zeros(pf.numel())]
            self._fn["feedback"] = compiled(fns["feedback"], self.codegen, test_point=point)
        self.feedback_times: list[float] = []
        self.preparation_times: list[float] = []
        self.feedback_cpu_times: list[float] = []
        self.preparation_cpu_times: list[float] = []
        self._last: tuple | None = None
        self._t_prepared: float | None = None
        self._bind()

    # ------------------------------------------------------------------ checks
    def _check_supported(self) -> None:
        """Refuse what the stage-wise QP does not handle (module docstring)."""
        s, prob = self.solver, self.problem
        if prob.free_final_time:
            raise InputError("the RTI NMPC needs a fixed horizon (no free final time)")
        if s.wind is not None or s.offset is not None or s._final:
            raise InputError(
                "the RTI NMPC needs a transcription without wind preview, defect correction "
                "or final constraints"
            )
        if prob.smoothing_terms:
            raise InputError("the RTI NMPC's Gauss-Newton residuals have no smoothing terms")
        t_late = 1000.0 * self.ts + 0.5
        for a, b in zip(s._bounds(0.0), s._bounds(t_late)):
            if not np.array_equal(a, b):
                raise InputError("the RTI NMPC needs bounds that do not change in time")
        self._ref_value, self._ref_rate = [], []
        tau = prob.node_times[1:]
        for tr in prob.tracking_terms:
            r0 = profile_values(tr.reference, tau, f"reference of {tr.name}")
            rate = profile_values(tr.reference, tau + 1.0, f"reference of {tr.name}") - r0
            late = profile_values(tr.reference, tau + t_late, f"reference of {tr.name}")
            if not np.allclose(late, r0 + rate * t_late, rtol=1e-12, atol=1e-9):
                raise InputError(f"the RTI NMPC needs an affine reference of {tr.name} in time")
            self._ref_value.append(r0)
            self._ref_rate.append(rate)

    # ------------------------------------------------------------------ the functions
    def residuals(self, w, p):
        """The Gauss-Newton residuals ``r(w, p)`` (``f = ||r||^2``) of the decision vector ``w``
        and parameters ``p`` of the NLP (scaled, as :class:`OcpSolver` lays them out), column
        by column: the tracking terms at the column's node, then its effort terms."""
        s, N = self.solver, self.problem.N
        column = ca.Function("rti_residuals", [s.cur, s.ref], [self._column_residuals()])
        W = ca.reshape(w[: s._rows_w * N], s._rows_w, N)
        n_track = len(self.problem.tracking_terms)
        na, nf = s._na, s._nf
        ref = ca.reshape(p[na + nf : na + nf + n_track * N], n_track, N)
        return ca.vec(column.map(N)(W, ref))

    def _column_residuals(self):
        """The residuals of one interval column (``OcpSolver``'s column symbols)."""
        s, prob = self.solver, self.problem
        N, na = prob.N, s._na
        r = []
        for k, tr in enumerate(prob.tracking_terms):
            q = s.q[prob.quantities.index(tr.name)]
            r.append(math.sqrt(tr.weight / N) * (q - s.ref[k]) / tr.scale)
        for ef in prob.effort_terms:
            i = prob.free_controls.index(ef.name)
            u = s.cur[na + i] * s._su[i]
            r.append(math.sqrt(ef.weight / N) * (u - prob.u0[prob.free_indices[i]]) / ef.scale)
        return ca.vertcat(*r)

    def _stage_function(
        self, col_in, J_y, rhs, g_in, r_col, y, bounded, lo, hi, u_lo, u_hi
    ) -> ca.Function:
        """One stage of the stage-wise QP from one interval column (MX, mapped over the N
        intervals). Its maps act on ``[1; x_k; du_k]``, the stage state ``x_k = [dx_{k-1};
        du_{k-1}]`` (the previous column's state and control steps) and the column's control
        step: the column's states ``d[s_k; z_k] = L_k [1; dx_{k-1}; du_k]`` (its equality rows
        solved by a sparse QR), the dynamics ``x_{k+1} = dyn_k [1; x_k; du_k]``, the
        residuals ``res_k [1; x_k; du_k]``, and the QP's blocks on ``[x_k; du_k]``: Hessian
        ``2 R' R``, gradient, the dynamics rows ``-dyn_k`` (the next state's ``+I`` is added
        by the caller) and the inequality rows (the NLP's own, then the states' finite bounds)
        with their bounds; and the stage's constraints ``C_k [x_k; du_k]`` in ``[clo_k,
        chi_k]`` (those inequality rows, then the control steps' bounds ``u_lo - u_k``,
        ``u_hi - u_k``, scaled) for the active-set solver."""
        s = self.solver
        na, nf, prev, cur = s._na, s._nf, s.prev, s.cur
        nx = na + nf
        ne = 1 + nx + nf
        in_names = ca.Function("rti_column", col_in, [J_y]).name_in()
        Ls = ca.SX.sym("L", J_y.shape[0], 1 + na + nf)  # d[s; z] on [1; dx_{k-1}; du_k]
        L = ca.horzcat(Ls[:, : 1 + na], ca.SX(Ls.shape[0], nf), Ls[:, 1 + na :])  # [1; x; du]
        one = ca.DM(np.eye(1, ne))
        u_rows = ca.DM(np.eye(nf, ne, 1 + nx))  # du_k
        E = ca.vertcat(L[:na, :], u_rows, L[na:, :])  # d(column) on [1; x; du]
        dyn = ca.vertcat(L[:na, :], u_rows)  # the next stage state [dx_k; du_k]
        d_prev = ca.DM(np.eye(nx, ne, 1))  # d(previous column's states and controls) = x
        res = ca.mtimes(ca.jacobian(r_col, cur), E) + ca.mtimes(r_col, one)
        J_prev, J_cur = ca.jacobian(g_in, prev[:nx]), ca.jacobian(g_in, cur)
        rows = ca.vertcat(
            ca.mtimes(J_prev, d_prev) + ca.mtimes(J_cur, E) + ca.mtimes(g_in, one),
            L[bounded.tolist(), :] + ca.mtimes(cur[y[bounded].tolist()], one),
        )
        R, r0 = res[:, 1:], res[:, 0]
        u_cur = cur[na : na + nf]
        outs = [
            2 * ca.mtimes(R.T, R),
            2 * ca.mtimes(R.T, r0),
            ca.vertcat(-dyn[:, 1:], rows[:, 1:]),
            ca.vertcat(dyn[:, 0], ca.DM(lo) - rows[:, 0]),
            ca.vertcat(dyn[:, 0], ca.DM(hi) - rows[:, 0]),
            dyn,
            res,
            E,
            ca.vertcat(rows[:, 1:], u_rows[:, 1:]),  # the stage's constraints on [x_k; du_k]
            ca.vertcat(ca.DM(lo) - rows[:, 0], ca.DM(u_lo) - u_cur),
            ca.vertcat(ca.DM(hi) - rows[:, 0], ca.DM(u_hi) - u_cur),
        ]
        names = ["H", "g", "A", "lba", "uba", "dyn", "res", "E", "C", "clo", "chi"]
        blocks = ca.Function("rti_blocks", [*col_in, Ls], [ca.densify(o) for o in outs])
        # the column's equality rows solved symbolically by a sparse Householder QR (the
        # Jacobian's 80 of 441 nonzeros, an approximate-minimum-degree column order): unrolled
        # at build time, no factorisation left for run time
        V, R_qr, beta, prinv, pc = ca.qr_sparse(J_y, True)
        L_val = -ca.qr_solve(rhs, V, R_qr, beta, prinv, pc)
        return ca.Function("rti_stage", col_in, blocks(*col_in, L_val), in_names, names)

    def _riccati_functions(self, n_res: int) -> tuple[ca.Function, ca.Function]:
        """The unconstrained stage-wise QP solved by a Riccati recursion over the stages:
        ``backward`` (from the last stage, the value function ``x' P x + 2 p' x`` and the
        stage's control law ``du = K [1; x]``) and ``forward`` (from ``x_0 = dp``, with the
        laws ``Ku`` of the control steps and ``Kv`` of the active constraints' multipliers:
        each stage's ``[x_k; du_k]``, the dynamics rows' multipliers ``-2 (P_{k+1} x_{k+1} +
        p_{k+1})``, the constraints' multipliers and values ``C_k [x_k; du_k]``); both
        ``mapaccum`` over the N stages."""
        N, na, nf = self.problem.N, self.solver._na, self.solver._nf
        nx = na + nf
        ne = 1 + nx + nf
        P, p = ca.SX.sym("P", nx, nx), ca.SX.sym("p", nx)
        dyn, res = ca.SX.sym("dyn", nx, ne), ca.SX.sym("res", n_res, ne)
        c, Fx, Fu = dyn[:, 0], dyn[:, 1 : 1 + nx], dyn[:, 1 + nx :]
        r0, Rx, Ru = res[:, 0], res[:, 1 : 1 + nx], res[:, 1 + nx :]
        Pc = ca.mtimes(P, c) + p
        PFx = ca.mtimes(P, Fx)
        Qux = ca.mtimes(Ru.T, Rx) + ca.mtimes(Fu.T, PFx)
        Quu = ca.mtimes(Ru.T, Ru) + ca.mtimes([Fu.T, P, Fu])
        qu = ca.mtimes(Ru.T, r0) + ca.mtimes(Fu.T, Pc)
        K = -ca.solve(Quu, ca.horzcat(qu, Qux))  # [k | K]: du = k + K x
        P_new = ca.mtimes(Rx.T, Rx) + ca.mtimes(Fx.T, PFx) + ca.mtimes(Qux.T, K[:, 1:])
        p_new = ca.mtimes(Rx.T, r0) + ca.mtimes(Fx.T, Pc) + ca.mtimes(Qux.T, K[:, 0])
        step = ca.Function("rti_riccati_step", [P, p, dyn, res], [(P_new + P_new.T) / 2, p_new, K])
        backward = step.mapaccum("rti_riccati", N, 2, {})
        nc = self._sizes["nc"]
        X, Ku, Kv = ca.SX.sym("x", nx), ca.SX.sym("Ku", nf, 1 + nx), ca.SX.sym("Kv", nc, 1 + nx)
        P1, p1 = ca.SX.sym("P_next", nx, nx), ca.SX.sym("p_next", nx)
        Ck = ca.SX.sym("C", nc, nx + nf)
        du = ca.mtimes(Ku, ca.vertcat(1, X))
        x_next = ca.mtimes(dyn, ca.vertcat(1, X, du))
        roll = ca.Function(
            "rti_rollout_step",
            [X, Ku, Kv, dyn, P1, p1, Ck],
            [
                x_next,
                ca.vertcat(X, du),
                -2 * (ca.mtimes(P1, x_next) + p1),
                2 * ca.mtimes(Kv, ca.vertcat(1, X)),  # the constraints' multipliers (QP's)
                ca.mtimes(Ck, ca.vertcat(X, du)),
            ],
        )
        return backward, roll.mapaccum("rti_rollout", N, 1, {})

    def _active_set_function(self, n_res: int, forward: ca.Function) -> ca.Function:
        """The stage-wise QP with its inequalities, solved by a primal-dual active-set method
        over the Riccati recursion: ``(dyn, res, C, clo, chi, dp, upper, lower) -> (z, lam_a,
        lam_u)``, from the active sets ``upper`` and ``lower`` (0/1, nc x N: the constraints
        the Riccati solution breaks). Every iteration solves the QP with the active
        constraints as equalities by a Riccati recursion whose stages eliminate them (each
        stage's KKT system in its control steps and active constraints' multipliers, fixed size
        with the inactive ones masked, solved by a symbolic Householder QR), then keeps the
        active constraints whose multiplier has the right sign and adds the broken ones; it
        stops when the active sets repeat (a switch skips the remaining iterations), at most
        :attr:`RTI.active_set` iterations. The answer is the last iterate's: ``z``, the rows'
        multipliers ``lam_a`` (dynamics, then inequality rows, as the QP's ``A``) and the
        control steps' bounds' ``lam_u`` (nf x N); its KKT residual decides (the caller)."""
        N, na, nf, nc = self.problem.N, self._sizes["na"], self._sizes["nf"], self._sizes["nc"]
        nx = na + nf
        nb, ng = nx + nf, nc - nf
        ne, nz = 1 + nb, self._sizes["nv"]
        P, p = ca.SX.sym("P", nx, nx), ca.SX.sym("p", nx)
        dyn, res = ca.SX.sym("dyn", nx, ne), ca.SX.sym("res", n_res, ne)
        Ck = ca.SX.sym("C", nc, nb)
        lo, hi, up, low = (ca.SX.sym(n, nc) for n in ("lo", "hi", "upper", "lower"))
        c, Fx, Fu = dyn[:, 0], dyn[:, 1 : 1 + nx], dyn[:, 1 + nx :]
        r0, Rx, Ru = res[:, 0], res[:, 1 : 1 + nx], res[:, 1 + nx :]
        Pc, PFx = ca.mtimes(P, c) + p, ca.mtimes(P, Fx)
        Qxx = ca.mtimes(Rx.T, Rx) + ca.mtimes(Fx.T, PFx)
        Qux = ca.mtimes(Ru.T, Rx) + ca.mtimes(Fu.T, PFx)
        Quu = ca.mtimes(Ru.T, Ru) + ca.mtimes([Fu.T, P, Fu])
        qx = ca.mtimes(Rx.T, r0) + ca.mtimes(Fx.T, Pc)
        qu = ca.mtimes(Ru.T, r0) + ca.mtimes(Fu.T, Pc)
        on = up + low  # the active constraints (0/1)
        target = ca.if_else(up, hi, 0) + ca.if_else(low, lo, 0)  # 0 * inf would be NaN
        Cx, Cu = Ck[:, :nx], Ck[:, nx:]
        # the stage's KKT system in [du; nu] by its Schur complement in the multipliers,
        # S = M Cu Quu^-1 Cu' M + eps M + (1 - M) (M: the active rows), symmetric positive
        # definite: two active rows that fix the same control step (a rate limit and a bound)
        # give a huge multiplier of the wrong sign, not a singular system, and the iteration
        # drops one of them (eps: ACTIVE_SET_REGULARISATION)
        Mc = ca.diag(on)
        QiC = ca.solve(Quu, ca.mtimes(Cu.T, Mc))  # Quu^-1 Cu' M
        Qiq = ca.solve(Quu, ca.horzcat(qu, Qux))  # Quu^-1 [qu, Qux]
        S = ca.mtimes(ca.mtimes(Mc, Cu), QiC) + ca.diag(ACTIVE_SET_REGULARISATION * on + 1 - on)
        rhs = -ca.mtimes(ca.mtimes(Mc, Cu), Qiq) - ca.horzcat(on * target, -ca.mtimes(Mc, Cx))
        V, R_qr, beta, prinv, pc = ca.qr_sparse(S, True)
        nu_law = ca.qr_solve(rhs, V, R_qr, beta, prinv, pc)  # nu on [1; x]
        law = ca.vertcat(-Qiq - ca.mtimes(QiC, nu_law), nu_law)  # [du; nu] on [1; x]
        k, K = law[:nf, 0], law[:nf, 1:]
        KQ = ca.mtimes(K.T, Quu)
        P_new = Qxx + ca.mtimes(Qux.T, K) + ca.mtimes(K.T, Qux) + ca.mtimes(KQ, K)
        p_new = qx + ca.mtimes(K.T, qu) + ca.mtimes(Qux.T, k) + ca.mtimes(KQ, k)
        step = ca.Function(
            "rti_active_riccati_step",
            [P, p, dyn, res, Ck, lo, hi, up, low],
            [(P_new + P_new.T) / 2, p_new, law[:nf, :], law[nf:, :]],
        )
        # ---- one dual active-set iteration (Goldfarb and Idnani) on the MX level
        data = [
            ca.MX.sym("dyn", nx, ne * N),
            ca.MX.sym("res", n_res, ne * N),
            ca.MX.sym("C", nc, nb * N),
            ca.MX.sym("clo", nc, N),
            ca.MX.sym("chi", nc, N),
            ca.MX.sym("P_next", nx, nx * N),
            ca.MX.sym("p_next", nx, N),
            ca.MX.sym("K", nf, (1 + nx) * N),
            ca.MX.sym("dp", nx),
        ]
        dyn_m, res_m, C_m, clo_m, chi_m, Pn_m, pn_m, K_m, dp_m = data
        Ka = min(ACTIVE_SET_STAGES, N)  # the stages whose constraints it makes active
        head = step.mapaccum("rti_active_riccati", Ka, 2, {})

        def solve(mu, ml):
            """The QP with the active sets ``mu`` (upper) and ``ml`` (lower) as equalities: the
            backward recursion over the first ``Ka`` stages from the prepared value function
            (the later stages' are the unconstrained Riccati's), the rollout over all."""
            P_end, p_end = Pn_m[:, (Ka - 1) * nx : Ka * nx], pn_m[:, Ka - 1]
            first = [(dyn_m, ne), (res_m, ne), (C_m, nb), (clo_m, 1), (chi_m, 1), (mu, 1)]
            Pk, pk, Kus, Kvs = head(
                P_end,
                p_end,
                *[_reversed(a[:, : Ka * w], w) for a, w in [*first, (ml, 1)]],
            )
            P_next = ca.horzcat(_reversed(Pk, nx)[:, nx:], P_end, Pn_m[:, Ka * nx :])
            p_next = ca.horzcat(_reversed(pk, 1)[:, 1:], p_end, pn_m[:, Ka:])
            Ku = ca.horzcat(_reversed(Kus, 1 + nx), K_m[:, Ka * (1 + nx) :])
            Kv = ca.horzcat(_reversed(Kvs, 1 + nx), ca.DM(nc, (1 + nx) * (N - Ka)))
            Xs, XU, lams, nus, cv = forward(dp_m, Ku, Kv, dyn_m, P_next, p_next, C_m)
            return [ca.vertcat(ca.vec(XU), Xs[:, -1]), lams, nus, cv]

        def broken(act_up, act_lo, cv):
            """How far each constraint outside the active sets is broken, above and below."""
            free = (1 - act_up) * (1 - act_lo)
            return ca.if_else(free, cv - chi_m, -ca.inf), ca.if_else(free, clo_m - cv, -ca.inf)

        names = ["upper", "lower", "p_upper", "p_lower", "done", "z", "lam", "nu", "c"]
        shapes = [(nc, N)] * 4 + [(1, 1), (nz, 1), (nx, N), (nc, N), (nc, N)]
        carry = [ca.MX.sym(n, *sh) for n, sh in zip(names, shapes)]
        act_up, act_lo, pend_up, pend_lo = carry[:4]
        nu0, cv0 = carry[7:]
        v_up, v_lo = broken(act_up, act_lo, cv0)
        v_max = ca.mmax(ca.fmax(v_up, v_lo))
        new_up = (v_up == v_max) * (v_max > VIOLATION_TOL)
        new_lo = (v_lo == v_max) * (v_max > VIOLATION_TOL) * (1 - new_up)
        pending = ca.sum1(ca.sum2(pend_up + pend_lo)) > 0  # a partial step's constraint
        p_up, p_lo = ca.if_else(pending, pend_up, new_up), ca.if_else(pending, pend_lo, new_lo)
        mu, ml = act_up + p_up, act_lo + p_lo
        full_point = solve(mu, ml)  # the constraint p added at its bound
        sign = act_up - act_lo
        g, g_full = sign * nu0, sign * full_point[2]  # active multipliers, sign-corrected
        blocked = (sign != 0) * (g_full < 0)
        t_drop = ca.if_else(blocked, g / (g - g_full), ca.inf)
        t_min = ca.mmin(t_drop)
        full = t_min >= 1  # else: a partial step to where the first active multiplier is 0
        t = ca.fmin(t_min, 1)
        point = [ca.if_else(full, b, a + t * (b - a)) for a, b in zip(carry[5:], full_point)]
        drop = (t_drop == t_min) * (1 - full)
        up_new = ca.if_else(full, mu, act_up * (1 - drop))
        lo_new = ca.if_else(full, ml, act_lo * (1 - drop))
        b_up, b_lo = broken(up_new, lo_new, point[3])
        done = full * (ca.mmax(ca.fmax(b_up, b_lo)) <= VIOLATION_TOL)
        zero = ca.DM(nc, N)
        after = [up_new, lo_new, (1 - full) * p_up, (1 - full) * p_lo, done, *point]
        io_names = [*names, "dyn", "res", "C", "clo", "chi", "P_next", "p_next", "K", "dp"]
        new_names = [f"{n}_new" for n in names]
        iterate = ca.Function("rti_active_set_step", [*carry, *data], after, io_names, new_names)
        keep = ca.Function("rti_active_set_keep", [*carry, *data], carry, io_names, new_names)
        switch = ca.Function.if_else("rti_active_set_iteration", keep, iterate)  # done: keep
        start = [ca.MX.sym("z", nz), ca.MX.sym("lam", nx, N), ca.MX.sym("c", nc, N)]
        current = [zero, zero, zero, zero, ca.MX(0), start[0], start[1], ca.MX(nc, N), start[2]]
        for _ in range(self.active_set):
            current = switch(current[4], *current, *data)
        z, lams, nus = current[5:8]
        return ca.Function(
            "rti_active_set",
            [*data, *start],
            [z, ca.vec(ca.vertcat(lams, nus[:ng, :])), nus[ng:, :]],
            [*io_names[len(names) :], "z", "lam", "c"],
            ["z_opt", "lam_a", "lam_u"],
        )

    def _qp_structure(self, N: int, nx: int, nf: int, ng: int) -> dict:
        """HPIPM's stage structure of the QP (other QP solvers take none)."""
        if self.qp_solver != "hpipm":
            return {}
        return {"N": N, "nx": [nx] * (N + 1), "nu": [nf] * N + [0], "ng": [ng] * N + [0]}

    def _build_functions(self) -> dict[str, ca.Function]:
        """The phases as CasADi Functions (module docstring); sizes and index sets on ``self``."""
        s, prob = self.solver, self.problem
        N, na, nf, rows = prob.N, s._na, s._nf, s._rows_w
        ni = rows - na - nf
        prev, cur, ref = s.prev, s.cur, s.ref
        lbw, ubw, lbg, ubg = s._bounds(0.0)
        n_rows = lbg.size // N
        eq = (lbg == ubg).reshape(N, n_rows)
        if not (eq == eq[0]).all():
            raise InputError("the RTI NMPC needs the same equality rows in every column")
        eq = eq[0]
        y = np.r_[0:na, na + nf : rows]  # the column's states: [s_k; z_k]
        uu = np.arange(na, na + nf)
        g_col = ca.vertcat(*[r.expr for r in s._rows])
        g_eq, g_in = g_col[np.flatnonzero(eq).tolist()], g_col[np.flatnonzero(~eq).tolist()]
        if g_eq.shape[0] != y.size or ca.depends_on(g_eq, prev[na:]):
            raise InputError(
                "the RTI NMPC needs one equality row per column state, depending on the "
                "previous column's states only"
            )
        r_col = self._column_residuals()
        if ca.depends_on(r_col, prev):
            raise InputError("the RTI NMPC needs residuals of one column each")
        if ca.depends_on(g_in, prev[na + nf :]):
            raise InputError(
                "the RTI NMPC needs inequality rows that depend on the previous column's states "
                "and controls only"
            )
        J_y = ca.jacobian(g_eq, cur[y.tolist()])
        rhs = ca.horzcat(g_eq, ca.jacobian(g_eq, prev[:na]), ca.jacobian(g_eq, cur[uu.tolist()]))
        col_in = [prev, cur] + ([ref] if ref is not None else [])
        # ---- sizes, indices, constants
        lbw_c, ubw_c = lbw.reshape(N, rows), ubw.reshape(N, rows)
        bounded = np.flatnonzero(np.isfinite(lbw_c[0, y]) | np.isfinite(ubw_c[0, y]))
        lo = np.concatenate([lbg.reshape(N, n_rows)[0, ~eq], lbw_c[0, y[bounded]]])
        hi = np.concatenate([ubg.reshape(N, n_rows)[0, ~eq], ubw_c[0, y[bounded]]])
        nx = npf = na + nf  # the stage state [dx_{k-1}; du_{k-1}], at k = 0 the feedback dp
        nb, ng, ne = nx + nf, lo.size, 1 + nx + nf  # a stage's variables, rows, map columns
        m = nx + ng  # a stage's QP rows: its dynamics, then its inequalities
        nz = nb * N + nx  # the QP's variables [x_0, du_0, x_1, du_1, ..., x_N]
        self._sizes = {"N": N, "na": na, "nf": nf, "ni": ni, "nv": nz, "np": npf}
        self._y, self._u = y, uu
        u_lo, u_hi = lbw_c[0, uu], ubw_c[0, uu]
        stage = self._stage_function(col_in, J_y, rhs, g_in, r_col, y, bounded, lo, hi, u_lo, u_hi)
        nc = ng + nf  # a stage's constraints: its inequality rows, its control steps' bounds
        self._sizes["nc"] = nc
        backward, forward = self._riccati_functions(r_col.shape[0])

        # ---- prepare(w, pf, t): the stage-wise QP and its unconstrained solution at w
        w = ca.MX.sym("w", s.n_decision)
        pf = ca.MX.sym("pf", npf)
        t = ca.MX.sym("t")
        cols_w = ca.reshape(w, rows, N)  # the interval columns
        first = ca.vertcat(pf, ca.MX.zeros(ni))
        args = [ca.horzcat(first, cols_w[:, : N - 1]), cols_w]
        if ref is not None:
            args.append(ca.DM(np.vstack(self._ref_value)) + t * ca.DM(np.vstack(self._ref_rate)))
        Hs, gs, As, lbas, ubas, dyn, res, E, Cs, clo, chi = stage.map(N)(*args)
        P, p, K = backward(ca.DM(nx, nx), ca.DM(nx, 1), _reversed(dyn, ne), _reversed(res, ne))
        # stage k's gain is the backward pass's step N-1-k; P_{k+1} its step N-2-k, P_N = 0
        P_next = ca.horzcat(_reversed(P, nx)[:, nx:], ca.DM(nx, nx))
        p_next = ca.horzcat(_reversed(p, 1)[:, 1:], ca.DM(nx, 1))
        H = ca.MX(_block_diagonal(N, nb, nb, nx), ca.vec(Hs))
        couple = np.zeros((m * N, nz))  # +I on the next stage state in every dynamics row
        for k in range(N):
            couple[k * m + np.arange(nx), nb * (k + 1) + np.arange(nx)] = 1.0
        A = ca.MX(_block_diagonal(N, m, nb, 0), ca.vec(As))
        A = ca.horzcat(A, ca.MX(m * N, nx)) + ca.DM(ca.sparsify(ca.DM(couple)))
        Wu, free = cols_w[uu.tolist(), :], ca.DM(np.full((nx, N), np.inf))
        bound_u = [ca.DM(np.tile(b[0, uu], (N, 1)).T) - Wu for b in (lbw_c, ubw_c)]
        lbx = ca.vertcat(ca.vec(ca.vertcat(-free, bound_u[0])), -free[:, 0])[npf:]
        ubx = ca.vertcat(ca.vec(ca.vertcat(free, bound_u[1])), free[:, 0])[npf:]
        qp_names = ["H", "g", "A", "lba", "uba", "lbx", "ubx"]
        qp_outs = [H, ca.vertcat(ca.vec(gs), ca.DM(nx, 1)), A, ca.vec(lbas), ca.vec(ubas)]
        qp_outs += [lbx, ubx]
        qp_names += ["dyn", "res", "C", "clo", "chi", "P_next", "p_next", "K"]  # the stages'
        qp_outs += [dyn, res, Cs, clo, chi, P_next, p_next, _reversed(K, 1 + nx)]
        prepare = ca.Function(
            "rti_prepare", [w, pf, t], [*qp_outs, E], ["w", "pf", "t"], [*qp_names, "L"]
        )
        # ---- feedback(qp, u_lin, dp): the unconstrained solution where feasible, else the QP
        qp_in = [ca.MX.sym(n, prepare.sparsity_out(n)) for n in qp_names]
        u_lin, dp = ca.MX.sym("u_lin", nf), ca.MX.sym("dp", npf)
        Hq, gq, Aq, lba, uba, lbx_r, ubx_r = qp_in[:7]
        stages = qp_in[7:]  # dyn, res, C, clo, chi, P_next, p_next, K
        dyn_q, _, C_q, clo_q, chi_q, Pn_q, pn_q, K_q = stages
        lbx_q, ubx_q = ca.vertcat(dp, lbx_r), ca.vertcat(dp, ubx_r)
        conic = ca.conic(
            "rti_qp",
            self.qp_solver,
            {"h": Hq.sparsity(), "a": Aq.sparsity()},
            {**self.qp_options, **self._qp_structure(N, nx, nf, ng), "error_on_fail": False},
        )
        qp_args = (Hq, gq, Aq, lba, uba, lbx_q, ubx_q)
        sol = conic(h=Hq, g=gq, a=Aq, lba=lba, uba=uba, lbx=lbx_q, ubx=ubx_q)
        solved = ca.vertcat(sol["x"], _kkt_residual(*qp_args, sol), 2)

        def with_start_multipliers(z, lam, lam_u):
            """The solution with the bounds' multipliers: the fixed start's from its
            stationarity rows, the control steps' ``lam_u`` (nf x N)."""
            x0_rows = ca.mtimes(Hq[:npf, :], z) + gq[:npf] + ca.mtimes(lam.T, Aq[:, :npf]).T
            tail = ca.vec(ca.vertcat(ca.DM(nx, N), lam_u))[npf:]
            return {"x": z, "lam_a": lam, "lam_x": ca.vertcat(-x0_rows, tail, ca.DM(nx, 1))}

        # the Riccati solution: the prepared control laws rolled out from x_0 = dp
        Xs, XU, lam_dyn, _, c_val = forward(
            dp, K_q, ca.DM(nc, (1 + nx) * N), dyn_q, Pn_q, pn_q, C_q
        )
        z = ca.vertcat(ca.vec(XU), Xs[:, -1])
        lam = ca.vec(ca.vertcat(lam_dyn, ca.DM(ng, N)))
        feasible = ca.mmin(ca.vertcat(c_val - clo_q, chi_q - c_val)) >= 0
        # the Riccati solution satisfies the dynamics and stationarity by construction (a
        # test checks its step against the full-space QP's): a singular stage (NaN, inf) fails
        kkt = ca.if_else(ca.fabs(ca.sum1(z) + ca.sum1(lam)) < 1e20, 0, 1e20)
        # the active-set Riccati from the broken constraints; the QP solver if it fails
        constrained = solved
        if self.active_set:
            active = self._active_set_function(stages[1].shape[0], forward)
            z_a, lam_a, lam_u = active(*stages, dp, z, lam_dyn, c_val)
            kkt_a = _kkt_residual(*qp_args, with_start_multipliers(z_a, lam_a, lam_u))
            constrained = ca.if_else(kkt_a <= KKT_TOL, ca.vertcat(z_a, kkt_a, 1), solved, True)
        out = ca.if_else(feasible, ca.vertcat(z, kkt, 0), constrained, True)  # only if needed
        dz = out[:nz]
        command = (u_lin + dz[npf : npf + nf]) * ca.DM(s._su)
        feedback = ca.Function(
            "rti_feedback",
            [*qp_in, u_lin, dp],
            [dz, command, out[nz], out[nz + 1]],
            [*qp_names, "u_lin", "dp"],
            ["dv", "command", "kkt", "qp_solved"],
            {"cse": True},  # A z and H z once
        )
        # ---- expand(w, L, dv): the solution w + dw, stage by stage
        Ls = ca.MX.sym("L", E.sparsity())
        dvs, ws = ca.MX.sym("dv", nz), ca.MX.sym("w", s.n_decision)
        Ek, zk = ca.SX.sym("E", rows, ne), ca.SX.sym("z", nb)
        column_step = ca.Function("rti_expand_stage", [Ek, zk], [ca.mtimes(Ek, ca.vertcat(1, zk))])
        steps = column_step.map(N)(Ls, ca.reshape(dvs[: nb * N], nb, N))
        expand = ca.Function(
            "rti_expand", [ws, Ls, dvs], [ws + ca.vec(steps)], ["w", "L", "dv"], ["w_new"]
        )
        # ---- shift(w): one interval on (as OcpSolver.shift), and the next predicted pf
        Wsh = ca.reshape(ws, rows, N)
        states = np.zeros(rows)
        states[y] = 1.0
        last = Wsh[:, N - 1] + ca.DM(states) * (Wsh[:, N - 1] - Wsh[:, N - 2])
        shifted = ca.vec(ca.horzcat(Wsh[:, 1:], last))
        shift_fn = ca.Function(
            "rti_shift",
            [ws],
            [shifted, ca.vertcat(Wsh[:na, 0], Wsh[na : na + nf, 0])],
            ["w"],
            ["w_next", "pf_next"],
        )
        return {"feedback": feedback, "expand": expand, "shift": shift_fn, "prepare": prepare}

    # ------------------------------------------------------------------ the controller
    def _bind(self) -> None:
        """The phases bound to preallocated arrays (``Function.buffer``), as the C export
        lays them out: every call reads and writes the arrays in place, no argument is
        converted (``self._arrays``: the linearisation point ``w``, its ``pf``, the time
        ``t``, the prepared QP's arrays by name, the feedback's ``dp``, ``dv``, ``command``,
        ``kkt``, ``qp_solved`` and the expanded ``w_new``)."""
        fns, prep = self._fn, self.functions["prepare"]
        na, nf = self._sizes["na"], self._sizes["nf"]
        arr = {"w": np.zeros(self.solver.n_decision), "pf": np.zeros(self._sizes["np"])}
        arr["t"] = np.zeros(1)
        qp = [prep.name_out(i) for i in range(prep.n_out())]
        arr.update({n: np.zeros(prep.nnz_out(n)) for n in qp})
        arr.update(dp=np.zeros(self._sizes["np"]), dv=np.zeros(self._sizes["nv"]))
        arr.update(command=np.zeros(nf), kkt=np.zeros(1), qp_solved=np.zeros(1))
        arr["w_new"] = np.zeros(self.solver.n_decision)
        u_lin = arr["w"][na : na + nf]  # the linearisation point's first controls (a view)
        io = {
            "prepare": (["w", "pf", "t"], qp),
            "feedback": ([*qp[:-1], u_lin, "dp"], ["dv", "command", "kkt", "qp_solved"]),
            "expand": (["w", "L", "dv"], ["w_new"]),
            "shift": (["w_new"], ["w", "pf"]),
        }
        self._arrays, self._calls, self._buffers = arr, {}, []
        for name, (ins, outs) in io.items():
            buf, call = fns[name].buffer()
            for i, a in enumerate(ins):
                buf.set_arg(i, memoryview(arr[a] if isinstance(a, str) else a))
            for i, a in enumerate(outs):
                buf.set_res(i, memoryview(arr[a]))
            self._buffers.append(buf)  # keeps the buffer (and its arrays) alive
            self._calls[name] = call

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
        self.feedback_cpu_times, self.preparation_cpu_times = [], []
        self._last = None
        t0, c0 = time.perf_counter(), time.thread_time()
        w, pf = self._start_point()
        self._arrays["w"][:] = np.asarray(w).ravel()
        self._arrays["pf"][:] = np.asarray(pf).ravel()
        self._prepare(0.0, t0, c0)

    def _start_point(self) -> tuple[ca.DM, ca.DM]:
        """The first linearisation point (the converged start plan) and its ``pf`` (scaled)."""
        s, prob = self.solver, self.problem
        pf = np.concatenate(
            [prob.x0[prob.state_indices] / s._sx, prob.u0[prob.free_indices] / s._su]
        )
        return ca.DM(self._start_plan.decision), ca.DM(pf)

    def _prepare(self, t: float, t0: float, c0: float) -> None:
        """The stage-wise QP for the sample at ``t`` (s) at the point ``w`` with the predicted
        ``pf`` (both in ``self._arrays``); the preparation's wall and CPU times are counted
        from ``t0`` and ``c0``."""
        self._arrays["t"][0] = t
        self._calls["prepare"]()
        self._t_prepared = t
        self.preparation_times.append(time.perf_counter() - t0)
        self.preparation_cpu_times.append(time.thread_time() - c0)

    @property
    def prepared(self) -> dict[str, np.ndarray]:
        """A copy of the prepared sample: its time ``t`` (s), the linearisation point ``w``,
        its predicted ``pf`` and the prepared QP's arrays by name (the nonzeros of
        ``functions["prepare"]``'s outputs); :meth:`restore` puts it back."""
        if self._t_prepared is None:
            raise InputError("the RTI NMPC is not prepared: call start() first")
        names = ["w", "pf", *self.functions["prepare"].name_out()]
        return {"t": self._t_prepared, **{n: self._arrays[n].copy() for n in names}}

    def restore(self, prepared: Mapping) -> None:
        """Make ``prepared`` (from :attr:`prepared`) the prepared sample again."""
        for name, values in prepared.items():
            if name != "t":
                self._arrays[name][:] = values
        self._t_prepared = float(prepared["t"])

    @property
    def plan(self) -> Plan | None:
        """The last plan flown (the QP's step from the linearisation point; ``None`` before
        the first sample)."""
        if self._last is None:
            return None
        s = self.solver
        w, x0, t = self._last
        guess = self._start_plan
        return s._plan(w, x0, t, guess.stats, 0.0, guess.lam_x, guess.lam_g, None)

    def __call__(self, t: float, x: np.ndarray, applied: np.ndarray) -> Command:
        """Feedback from the measured state ``x`` at ``t`` (s) and the free controls
        ``applied`` over the last sample, then the preparation of the next sample."""
        t0, c0 = time.perf_counter(), time.thread_time()
        tp, arr, s = self._t_prepared, self._arrays, self.solver
        if tp is None or not math.isclose(tp, t, abs_tol=1e-9 * self.ts):
            raise InputError(
                f"the RTI NMPC was prepared for t = {tp} s, called at t = {t:g} s: call it once "
                "per sample, in order, after start()"
            )
        na, idx = self._sizes["na"], self.problem.state_indices
        x = np.asarray(x, dtype=float)
        dp = arr["dp"]
        dp[:na] = x[idx] / s._sx
        dp[na:] = np.asarray(applied, dtype=float) / s._su
        dp -= arr["pf"]
        self._calls["feedback"]()
        kkt, solved = float(arr["kkt"][0]), int(arr["qp_solved"][0])
        ok = kkt <= KKT_TOL
        command = arr["command"].copy() if ok else arr["w"][na : na + len(s._su)] * s._su
        self.feedback_times.append(time.perf_counter() - t0)
        self.feedback_cpu_times.append(time.thread_time() - c0)
        t1, c1 = time.perf_counter(), time.thread_time()
        if ok:
            self._calls["expand"]()
            status = Command(command, STATUS_OK, solved)
        else:
            arr["w_new"][:] = arr["w"]  # the shifted previous plan
            status = Command(
                command,
                f"{STATUS_QP_FAILED}: KKT residual {kkt:.3g} > {KKT_TOL:g}",
                solved,
                fallback=True,
                message="QP failed; flying the shifted previous plan",
            )
        x0 = self.problem.x0.copy()
        x0[idx] = x[idx]
        self._last = (arr["w_new"].copy(), x0, t)
        self._calls["shift"]()
        self._prepare(t + self.ts, t1, c1)
        return status


def _reversed(M, width: int):
    """The blocks of ``width`` columns of ``M`` (a horizontal concatenation) in reverse order."""
    n = M.shape[1] // width
    return M[:, [k * width + j for k in reversed(range(n)) for j in range(width)]]


def _block_diagonal(n: int, rows: int, cols: int, tail: int) -> ca.Sparsity:
    """``n`` dense ``rows x cols`` blocks on the diagonal, then an empty ``tail x tail`` block."""
    blocks = [ca.Sparsity.dense(rows, cols)] * n + ([ca.Sparsity(tail, tail)] if tail else [])
    return ca.diagcat(*blocks)


def _kkt_residual(H, g, A, lba, uba, lbx, ubx, sol):
    """The KKT residual of the QP solution ``sol`` (``x``, ``lam_a``, ``lam_x``, CasADi's signs:
    positive at an upper bound): the largest of the stationarity residual relative to the
    gradient's size, the bound violations, and the complementarity products (an infinite bound
    counts as 1e20). It is the QP's verdict whatever the QP solver (NaN counts as failure)."""
    x, la, lx = sol["x"], sol["lam_a"], sol["lam_x"]
    ax = ca.mtimes(A, x)
    stat = ca.mtimes(H, x) + g + ca.mtimes(la.T, A).T + lx  # A' la without transposing A
    size = 1 + ca.fmax(ca.norm_inf(g), ca.norm_inf(ca.mtimes(H, x)))
    big = 1e20
    lo_a, hi_a, lo_x, hi_x = (ca.fmax(ca.fmin(b, big), -big) for b in (lba, uba, lbx, ubx))
    viol = ca.vertcat(lo_a - ax, ax - hi_a, lo_x - x, x - hi_x, 0)
    comp = ca.vertcat(
        ca.fmax(la, 0) * (hi_a - ax),
        ca.fmin(la, 0) * (lo_a - ax),
        ca.fmax(lx, 0) * (hi_x - x),
        ca.fmin(lx, 0) * (lo_x - x),
    )
    res = ca.fmax(ca.fmax(ca.norm_inf(stat) / size, ca.mmax(viol)), ca.norm_inf(comp) / size)
    total = ca.sum1(x) + ca.sum1(la) + ca.sum1(lx)  # NaN or inf in the solution propagates here
    return ca.if_else(ca.fabs(total) < big, res, big)  # (fmax and norm_inf skip a NaN)
