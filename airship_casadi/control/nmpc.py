"""Nonlinear model-predictive control of a tracking task on the fuel-burning model.

**The problem** (built once with the project's optimal-control code,
:class:`~airship_casadi.ocp.problem.OptimalControlProblem`, and transcribed once into a
re-solvable NLP, :class:`~airship_casadi.ocp.solver.OcpSolver`): over a horizon of ``horizon``
seconds in control intervals of the sample time ``ts``, the burning model predicts the flight in
calm air (the controller does not know the wind), or in the task's wind forecast
(:attr:`~.task.TrackingTask.forecast`, e.g. a mission's mean wind) if it has one; the objective
(:class:`NMPCWeights`) tracks every tracked channel of the task to its reference
(:class:`~.task.Channel`: its scale and weight; the cruise: the pitch theta_0 at 0.5 deg, the
altitude of the no-burn path at 5 m and the airspeed V_0 at 1 m/s with weight 0.1), plus a small
control effort (:data:`~.defaults.EFFORT_SCALES`); the free controls have the task's bounds and
rate limits (the rates as constraints between intervals, from the control applied before the
sample). There are no state constraints, so every sample's NLP is feasible.

**Every sample** the NLP is re-solved from the measured state at the sample time (the references
move with it), warm-started with the previous solution shifted by one interval (primal and dual,
:meth:`~airship_casadi.ocp.solver.OcpSolver.shift`). The first sample starts cold from the
simulated flight with the controls held.

**Fallback.** A solve that fails (Ipopt's status, e.g. ``Maximum_Iterations_Exceeded``) or
takes longer than ``deadline`` seconds (default: the sample time) is not used: the command is the
shifted previous plan's first control, the log records the status (``"late"`` or Ipopt's) and
the fallback, and the next warm start is that plan shifted again. If there is no previous plan
(the very first solve fails) the start controls are held. A :class:`KeyboardInterrupt` is never
a fallback: it stops the run.

**Horizon and transcription by measurement** (docs/control.md): 600 s in 60 intervals of 10 s
(:data:`~.defaults.DEFAULT_HORIZON`), Radau IIA collocation of degree 2 expanded to SX
(:data:`DEFAULT_TRANSCRIPTION`): multiple shooting needs RK4 steps below 1.2 s for the fastest
mode (-2.3 1/s), ten per interval, and its Jacobians made a warm solve ten times slower; Ipopt's
options in :data:`IPOPT_OPTIONS`. Both Ipopt instances of the solver (cold and warm) are built
when the controller is, by a warm-up solve from the task's start.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .. import interrupts
from ..errors import InputError, SolverError
from ..ocp.collocation import Collocation
from ..ocp.problem import OptimalControlProblem
from ..ocp.result import Plan
from ..ocp.transcription import Transcription
from ..settings import CodegenLike
from ..validation import nonnegative, positive
from .defaults import DEFAULT_HORIZON, DEFAULT_TS, EFFORT_SCALES
from .log import STATUS_OK, Command
from .loop import Controller
from .task import Reference, TrackingTask

__all__ = [
    "NMPC",
    "NMPCWeights",
    "DEFAULT_HORIZON",
    "DEFAULT_TRANSCRIPTION",
    "IPOPT_OPTIONS",
    "STATUS_LATE",
    "nmpc_problem",
    "horizon_intervals",
]

#: Default transcription of the NMPC's NLP: Radau IIA collocation of degree 2, one sub-interval.
DEFAULT_TRANSCRIPTION = Collocation(degree=2)
#: Ipopt options of every NMPC solve (besides the warm-start options of the solver): the
#: variables are scaled to order one by the OCP, so Ipopt's gradient scaling and MUMPS's
#: scaling and permutation (MC64, half the time of a warm solve) are left out.
IPOPT_OPTIONS = {
    "max_iter": 50,
    "tol": 1e-6,
    "nlp_scaling_method": "none",
    "mumps_scaling": 0,
    "mumps_permuting_scaling": 0,
}
#: Log status of a solve that succeeded after its deadline.
STATUS_LATE = "late"


@dataclass(frozen=True)
class NMPCWeights:
    """The NMPC objective: tracking scales and weights by channel, control effort (SI, rad).

    Parameters
    ----------
    scales : mapping name -> float
        The error of a channel (by the task's channel name) that costs 1, overriding the
        channel's own :attr:`~.task.Channel.scale`.
    weights : mapping name -> float
        Weights of the channels' terms (>= 0; 0 leaves a channel out), overriding the
        channels' own.
    effort_weight : float
        Weight of the control-effort terms (scales of :data:`~.defaults.EFFORT_SCALES`).
    """

    scales: Mapping[str, float] = field(default_factory=dict)
    weights: Mapping[str, float] = field(default_factory=dict)
    effort_weight: float = 1e-3

    def __post_init__(self) -> None:
        scales = {k: positive(f"NMPC scale of {k}", v) for k, v in self.scales.items()}
        weights = {k: nonnegative(f"NMPC weight of {k}", v) for k, v in self.weights.items()}
        object.__setattr__(self, "scales", scales)
        object.__setattr__(self, "weights", weights)
        positive("NMPC effort_weight", self.effort_weight)


def horizon_intervals(ts: float, horizon: float) -> int:
    """The number of control intervals of an NMPC horizon of ``horizon`` seconds at the sample
    time ``ts`` (s): a whole number >= 2, else :class:`~airship_casadi.errors.InputError`.

    Parameters
    ----------
    ts : float
        Sample time = control interval (s).
    horizon : float
        Prediction horizon (s).

    Returns
    -------
    int

    Examples
    --------
    >>> horizon_intervals(10.0, 600.0)
    60
    """
    ts = positive("ts", ts, "s")
    n = round(positive("horizon", horizon, "s") / ts)
    if n < 2 or not math.isclose(n * ts, horizon, rel_tol=1e-9):
        raise InputError(
            f"horizon ({horizon:g} s) must be a whole number >= 2 of the sample time {ts:g} s"
        )
    return n


def nmpc_problem(
    task: TrackingTask,
    ts: float = DEFAULT_TS,
    horizon: float = DEFAULT_HORIZON,
    weights: NMPCWeights | None = None,
) -> OptimalControlProblem:
    """The NMPC's optimal-control problem for ``task`` (see the module docstring).

    Parameters
    ----------
    task : TrackingTask
        The task: start, references, free controls, actuator limits.
    ts : float
        Sample time = control interval (s).
    horizon : float
        Prediction horizon (s), a whole number of samples.
    weights : NMPCWeights, optional
        The objective (default :class:`NMPCWeights`).

    Returns
    -------
    OptimalControlProblem
    """
    n = horizon_intervals(task.sample_time(ts), horizon)
    w = weights or NMPCWeights()
    prob = OptimalControlProblem(
        task.model, task.x0, task.u0, horizon, n, task.controls, wind=task.forecast, name="nmpc"
    )
    for name, c in task.channels.items():
        weight = w.weights.get(name, c.weight)
        if not c.tracked or weight == 0.0:
            continue
        ref = c.reference
        if isinstance(ref, Reference) and ref.constant:
            ref = ref.value
        prob.track(
            c.channel, ref, weight=w.weights.get(name, c.weight), scale=w.scales.get(name, c.scale)
        )
    for c in task.controls:
        prob.bound_control(c, *task.limits.bounds[c])
        if math.isfinite(task.limits.rates[c]):
            prob.limit_rate(c, task.limits.rates[c])
        prob.effort(c, weight=w.effort_weight, scale=EFFORT_SCALES[c])
    return prob


class NMPC(Controller):
    """Receding-horizon control with the project's re-solvable OCP (module docstring).

    Parameters
    ----------
    task : TrackingTask
        The task; the NLP is built for it (its start, references and limits).
    ts : float
        Sample time (s).
    horizon : float
        Prediction horizon (s).
    weights : NMPCWeights, optional
        The objective.
    transcription : Transcription, optional
        How the NLP is transcribed (default :data:`DEFAULT_TRANSCRIPTION`).
    codegen : CodegenOptions, bool or "auto"
        Compile the NLP's functions (:class:`~airship_casadi.settings.CodegenOptions`).
    deadline : float, optional
        Longest acceptable solve (s); default ``ts``.
    ipopt : dict, optional
        Ipopt options over :data:`IPOPT_OPTIONS` (without the ``ipopt.`` prefix).
    expand : bool
        Expand the NLP to SX (default; faster iterations, see docs/control.md).

    Attributes
    ----------
    solver : OcpSolver
        The NLP, built once.
    plan : Plan or None
        The last plan flown (fresh or shifted).
    """

    name = "NMPC"

    def __init__(
        self,
        task: TrackingTask,
        ts: float = DEFAULT_TS,
        horizon: float = DEFAULT_HORIZON,
        weights: NMPCWeights | None = None,
        transcription: Transcription | None = None,
        codegen: CodegenLike = False,
        deadline: float | None = None,
        ipopt: dict | None = None,
        expand: bool = True,
    ):
        self.task, self.ts, self.horizon = task, positive("ts", ts, "s"), float(horizon)
        self.problem = nmpc_problem(task, ts, horizon, weights)
        self.deadline = self.ts if deadline is None else positive("deadline", deadline, "s")
        self.solver = self.problem.solver(
            transcription or DEFAULT_TRANSCRIPTION,
            codegen=codegen,
            expand=expand,
            ipopt={**IPOPT_OPTIONS, **(ipopt or {})},
        )
        kept = set(self.problem.states)
        self._held = np.array(
            [i for i, n in enumerate(task.model.state_names) if n not in kept], dtype=int
        )
        self.plan: Plan | None = None
        self._next: Plan | None = None
        self._warm_up()

    def _warm_up(self) -> None:
        """One cold and one warm solve from the task's start, so that both of the solver's Ipopt
        instances are built before the first sample (a failed solve still builds them)."""
        try:
            plan = self.solver.solve()
            shifted = self.solver.shift(plan)
            self.solver.solve(x0=plan.x[1], t0=plan.t[1], u_prev=plan.u[0], guess=shifted)
        except SolverError:
            interrupts.check()  # a solve that Ctrl-C stopped is not a failure to build past

    def measured(self, x: np.ndarray) -> np.ndarray:
        """The start state the NLP is given for the measured state ``x``: the states the NLP
        holds (the states outside the NLP — the lateral ones on a longitudinal task, zero in
        symmetric flight) at the task's start values; a task that frees the lateral controls
        keeps them all."""
        out = np.array(x, dtype=float)
        out[self._held] = self.problem.x0[self._held]
        return out

    def start(self, task: TrackingTask, ts: float) -> None:
        """Check that ``task`` and ``ts`` (s) are those the NLP was built for; forget the last
        plan (the first sample starts cold)."""
        if task is not self.task and not (
            np.array_equal(task.x0, self.task.x0)
            and np.array_equal(task.u0, self.task.u0)
            and task.controls == self.task.controls
        ):
            raise InputError("the NMPC was built for another task (start or controls)")
        if not math.isclose(ts, self.ts, rel_tol=1e-12):
            raise InputError(f"the NMPC is built for ts = {self.ts:g} s, not {ts:g} s")
        self.plan, self._next = None, None

    def __call__(self, t: float, x: np.ndarray, applied: np.ndarray) -> Command:
        """Solve from the measured state ``x`` at ``t`` (s) with the previously ``applied``
        free controls as the rate limits' start; fall back when the solve fails or is late."""
        task = self.task
        u_prev = task.full_controls(applied)
        t0 = time.perf_counter()
        try:
            plan = self.solver.solve(x0=self.measured(x), t0=t, u_prev=u_prev, guess=self._next)
        except SolverError as exc:
            return self._fallback(applied, exc.status or "failed", str(exc), 0)
        elapsed = time.perf_counter() - t0
        if elapsed > self.deadline:
            self._next = self.solver.shift(plan)  # the late solution still warms the next one
            return self._fallback(
                applied,
                STATUS_LATE,
                f"solve took {elapsed:.3g} s > deadline {self.deadline:g} s",
                plan.stats.iterations,
                keep_next=True,
            )
        self.plan, self._next = plan, self.solver.shift(plan)
        return Command(task.free_part(plan.u[0]), STATUS_OK, plan.stats.iterations)

    def _fallback(
        self, applied, status: str, message: str, iterations: int, keep_next: bool = False
    ) -> Command:
        """The shifted previous plan's first control (or ``applied`` held if there is none)."""
        if self.plan is None:
            return Command(
                np.asarray(applied, dtype=float).copy(),
                status,
                iterations,
                fallback=True,
                message=f"{message}; no previous plan: controls held",
            )
        self.plan = self.solver.shift(self.plan)
        if not keep_next:
            self._next = self.plan
        return Command(
            self.task.free_part(self.plan.u[0]),
            status,
            iterations,
            fallback=True,
            message=f"{message}; flying the shifted previous plan",
        )
