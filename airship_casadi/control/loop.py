"""Closed-loop simulation: a discrete-time controller flying the burning airship in the simulator.

Every ``ts`` seconds the controller reads the time, the full state (perfect measurement, fuel
mass included — or, with an ``estimator`` (:class:`~.output_feedback.OutputFeedback`), the
estimate of the sensors read along the flight) and the controls applied over the last sample,
and returns a :class:`~.log.Command` for the free controls. The command passes through the
task's actuator limits (:class:`~.actuators.ActuatorLimits`: rate, then bounds — the same for
every controller), is held for one sample (zero-order hold), and the plant — the task's
fuel-burning model — is integrated over the sample by the project's simulator
(:class:`~airship_casadi.simulation.Simulator`, CVODES) with the condition's wind (calm, gust,
Dryden, or any wind field met at the airship's position). The result is a
:class:`~airship_casadi.trajectory.Trajectory` sampled every ``output_step`` seconds, plus the
:class:`~.log.ControllerLog` of every sample.

If the plant's integration fails (e.g. the pitch reaches the Euler singularity) or the estimator
diverges, the run stops there and the result is labelled partial (``result.partial``, the
reason in ``result.message``) in the trajectory and in every export. :func:`replay_commands`
re-simulates the applied commands open loop: a closed-loop trajectory must agree with it.

Ctrl-C (:mod:`airship_casadi.interrupts`) stops the run after the controller's call of the sample
(the command is neither logged nor flown): an interrupt that CasADi turned into a failed solve,
which the controller then covered with a fallback, is not flown for another sample.
"""

from __future__ import annotations

import abc
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .. import interrupts
from ..errors import InputError
from ..estimation.filter_model import FilterResult
from ..settings import CodegenLike, IntegratorLike, IntegratorOptions
from ..simulation import simulate, simulator_for
from ..trajectory import DENSE_STEP, Trajectory
from ..validation import positive
from ..wind.fields import WindField
from ..wind.profiles import WindProfile
from .conditions import Condition
from .defaults import DEFAULT_OUTPUT_STEP, DEFAULT_TS
from .log import Command, ControllerLog
from .task import TrackingTask

if TYPE_CHECKING:
    from .output_feedback import OutputFeedback

__all__ = [
    "Controller",
    "HeldControls",
    "ClosedLoopResult",
    "run_closed_loop",
    "replay_commands",
    "DEFAULT_TS",
]


class Controller(abc.ABC):
    """A discrete-time controller of a :class:`~.task.TrackingTask`.

    Subclasses set :attr:`name` and implement :meth:`start` (called once per run, before the first
    sample) and :meth:`__call__` (once per sample).
    """

    #: Name of the controller in logs and tables.
    name: str = "controller"

    @abc.abstractmethod
    def start(self, task: TrackingTask, ts: float) -> None:
        """Prepare a run of ``task`` (a :class:`~.task.TrackingTask`) sampled every ``ts`` seconds:
        reset every internal state."""

    @abc.abstractmethod
    def __call__(self, t: float, x: np.ndarray, applied: np.ndarray) -> Command:
        """The command at time ``t`` (s) for the measured state ``x`` (SI, rad), given the free
        controls ``applied`` over the previous sample (the start controls at ``t = 0``)."""


class HeldControls(Controller):
    """No control: the start's controls held throughout (the uncontrolled drift)."""

    name = "uncontrolled"

    def start(self, task: TrackingTask, ts: float) -> None:
        """Remember the start controls of ``task`` (``ts`` is not needed)."""
        self._u0 = task.free_part(task.u0)

    def __call__(self, t: float, x: np.ndarray, applied: np.ndarray) -> Command:
        """The start controls, whatever ``t``, ``x`` and ``applied``."""
        return Command(self._u0.copy())


@dataclass(frozen=True, eq=False)
class ClosedLoopResult:
    """One closed-loop run.

    Parameters
    ----------
    task : TrackingTask
        What was flown.
    controller : str
        Name of the controller.
    condition : Condition
        The atmospheric condition.
    seed : int
        The turbulence realisation (0 when the condition has none).
    ts : float
        Sample time (s).
    trajectory : Trajectory
        Every channel of the flight every ``output_step`` seconds; the control channels hold the
        applied (limited) controls.
    log : ControllerLog
        One record per sample.
    wind : WindProfile, WindField or None
        The wind flown through (NED, m/s).
    wall_time : float
        Wall time of the whole run (s), plant and controller.
    estimation : FilterResult or None
        With output feedback: the estimator's every estimate (the IMU's rate), its standard
        deviations, NIS and NEES against the true flight.
    """

    task: TrackingTask
    controller: str
    condition: Condition
    seed: int
    ts: float
    trajectory: Trajectory
    log: ControllerLog
    wind: WindProfile | WindField | None
    wall_time: float
    estimation: FilterResult | None = None

    @property
    def partial(self) -> bool:
        """Whether the run stopped early (the plant's integration failed or the estimator
        diverged)."""
        return self.trajectory.partial

    @property
    def message(self) -> str:
        """Why a partial run stopped (``""`` otherwise)."""
        return self.trajectory.message

    def errors(self) -> dict[str, np.ndarray]:
        """The flight's errors from the task's references (:meth:`~.task.TrackingTask.errors`)."""
        return self.task.errors(self.trajectory)

    def label(self) -> str:
        """``controller, condition[, seed]`` for titles and tables."""
        seed = f", seed {self.seed}" if self.condition.stochastic else ""
        return f"{self.controller}, {self.condition.label}{seed}"


def run_closed_loop(
    task: TrackingTask,
    controller: Controller,
    condition: Condition | None = None,
    seed: int = 0,
    ts: float = DEFAULT_TS,
    output_step: float = DEFAULT_OUTPUT_STEP,
    integrator: IntegratorLike = None,
    codegen: CodegenLike = False,
    estimator: OutputFeedback | None = None,
) -> ClosedLoopResult:
    """Fly ``task`` with ``controller`` in ``condition`` (see the module docstring).

    Parameters
    ----------
    task : TrackingTask
        The task (start, reference, duration, actuator limits).
    controller : Controller
        The controller; :meth:`Controller.start` is called first.
    condition : Condition, optional
        Calm (default), gust, turbulence or a wind field.
    seed : int
        Turbulence realisation.
    ts : float
        Sample time (s); the duration must be a whole number of samples.
    output_step : float
        Spacing of the trajectory's samples (s, at most
        :data:`~airship_casadi.trajectory.DENSE_STEP`: the metrics are measured on them); ``ts``
        must be a whole number of them.
    integrator : IntegratorOptions or mapping, optional
        The plant's integrator (default: the condition's, :attr:`.Condition.integrator`).
    codegen : CodegenOptions, bool or "auto"
        Compile the plant's right-hand side (:class:`~airship_casadi.settings.CodegenOptions`).
    estimator : OutputFeedback, optional
        Fly on the estimate of its sensors instead of the true state
        (:mod:`~.output_feedback`): the plant is then sampled every IMU period, which must be a
        whole number of the integrator's ``rk4_max_step`` and divide ``output_step``; noise and
        start are drawn with ``seed``. ``None``: the true state.

    Returns
    -------
    ClosedLoopResult

    Examples
    --------
    >>> from airship_casadi.control.actuators import ActuatorLimits
    >>> from airship_casadi.control.task import Channel, Reference
    >>> from airship_casadi.model import AirshipModel
    >>> from airship_casadi.params import AirshipParams
    >>> model = AirshipModel(AirshipParams.as500(), time_varying_mass=True)
    >>> task = TrackingTask(
    ...     model,
    ...     model.hover_state(altitude=20.0),
    ...     model.layout.control.vector(T_main=10.0),
    ...     ("T_main",),
    ...     ActuatorLimits(("T_main",), {"T_main": (0.0, 25.0)}),
    ...     {"altitude": Channel("altitude", Reference(20.0), band=5.0)},
    ...     hold=("altitude",),
    ...     duration=100.0,
    ... )
    >>> res = run_closed_loop(task, HeldControls())
    >>> len(res.log), float(res.trajectory.t[-1]), res.partial
    (10, 100.0, False)
    """
    condition = condition or Condition("calm")
    if not 0 < positive("output_step", output_step, "s") <= DENSE_STEP:
        raise InputError(
            f"output_step must be in (0, {DENSE_STEP:g}] s: the run's metrics are measured on "
            f"its samples; got {output_step!r}"
        )
    n, m = task.samples(ts, output_step)
    options = IntegratorOptions.of(integrator) if integrator is not None else condition.integrator
    sim = simulator_for(task.model, options, codegen)
    wind = condition.wind(task.start_altitude, task.start_airspeed, seed)
    feedback, every = None, 1
    if estimator is not None:  # the plant sampled at the IMU's rate, the output every `every`
        feedback = estimator.start(task, options.rk4_max_step, seed)
        every = _whole_steps("output_step", output_step, feedback.dt)
        m *= every
    log = ControllerLog(
        controller.name,
        task.controls,
        ts,
        None if feedback is None else (task.model.state_names, feedback.fm.names),
    )
    start = time.perf_counter()
    controller.start(task, ts)
    x, applied = task.x0.copy(), task.free_part(task.u0)
    pieces: list[Trajectory] = []
    stopped = ""
    for k in range(n):
        t = k * ts
        seen = x if feedback is None else feedback.state()
        t0 = time.perf_counter()
        command = controller(t, seen.copy(), applied.copy())
        solve_time = time.perf_counter() - t0
        interrupts.check()  # Ctrl-C that a solver turned into a failure the controller fell back on
        limited = task.limits.apply(command.values, applied, ts)
        log.record(
            t, command, limited, solve_time, **({} if feedback is None else feedback.record(x))
        )
        applied = limited.applied
        piece = sim.run(
            x,
            t + np.linspace(0.0, ts, m + 1),
            controls=task.full_controls(applied),
            wind=wind,
            allow_partial=True,
        )
        if feedback is not None:
            if not piece.partial and not feedback.advance(piece):
                stopped = feedback.message
            piece = _every(piece, every)
        pieces.append(piece)
        if piece.partial or stopped:
            break
        x = piece.matrix(task.model.state_names)[-1]
    traj = _joined(
        pieces, meta={"controller": controller.name, "condition": condition.key}, stopped=stopped
    )
    return ClosedLoopResult(
        task,
        controller.name,
        condition,
        int(seed) if condition.stochastic else 0,
        ts,
        traj,
        log,
        wind,
        time.perf_counter() - start,
        None if feedback is None else feedback.result(),
    )


def _whole_steps(name: str, value: float, step: float) -> int:
    n = round(value / step)
    if n < 1 or abs(n * step - value) > 1e-9 * value:
        raise InputError(
            f"{name} ({value:g} s) must be a whole number >= 1 of the IMU's period ({step:g} s)"
        )
    return n


def _every(piece: Trajectory, k: int) -> Trajectory:
    """Every ``k``-th sample of ``piece``, its last included (a partial piece's last sample
    too)."""
    keep = np.arange(0, len(piece), k)
    if keep[-1] != len(piece) - 1:
        keep = np.r_[keep, len(piece) - 1]
    return Trajectory(
        piece.t[keep],
        {name: piece[name][keep] for name in piece.names},
        partial=piece.partial,
        message=piece.message,
        meta=piece.meta,
    )


def _joined(pieces: list[Trajectory], meta: dict, stopped: str = "") -> Trajectory:
    """One trajectory from the per-sample pieces (each piece's last sample is the next one's
    first); ``stopped``: why the estimator stopped the run (labelled partial)."""
    last = pieces[-1]
    cut = [len(p) - 1 for p in pieces[:-1]] + [len(last)]
    channels = {
        name: np.concatenate([p[name][:c] for p, c in zip(pieces, cut)]) for name in last.names
    }
    return Trajectory(
        np.concatenate([p.t[:c] for p, c in zip(pieces, cut)]),
        channels,
        partial=last.partial or bool(stopped),
        message=last.message or stopped,
        meta={**last.meta, **meta},
    )


def replay_commands(result: ClosedLoopResult, integrator: IntegratorLike = None) -> Trajectory:
    """Re-simulate the controls applied in ``result`` open loop, from its start, in its wind.

    Parameters
    ----------
    result : ClosedLoopResult
        A closed-loop run.
    integrator : IntegratorOptions or mapping, optional
        The integrator (default: the condition's).

    Returns
    -------
    Trajectory
        Sampled at the closed-loop trajectory's times (every ``output_step``, at most
        :data:`~airship_casadi.trajectory.DENSE_STEP`), up to the start of the sample on which
        the plant failed for a partial run.
    """
    task, log = result.task, result.log
    controls = np.array([task.full_controls(a) for a in log.applied])
    grid = result.trajectory.t
    if result.partial:  # up to the start of the sample on which the plant failed
        grid = grid[grid <= log.t[-1] * (1 + 1e-12)]
    sample = np.searchsorted(log.t, grid[:-1] * (1 + 1e-12), side="right") - 1
    return simulate(
        task.model,
        task.x0,
        grid,
        controls=controls[sample],
        wind=result.wind,
        integrator=integrator if integrator is not None else result.condition.integrator,
        allow_partial=True,
        meta={"replay_of": result.label()},
    )
