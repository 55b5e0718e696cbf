"""Closed-loop simulation: a discrete-time controller flying the burning airship in the simulator.

Every ``ts`` seconds the controller reads the time, the full state (perfect measurement, fuel
mass included) and the controls applied over the last sample, and returns a :class:`~.log.Command`
for the free controls. The command passes through the task's actuator limits
(:class:`~.actuators.ActuatorLimits`: rate, then bounds — the same for every controller), is held
for one sample (zero-order hold), and the plant — the task's fuel-burning model — is integrated
over the sample by the project's simulator (:class:`~airship_casadi.simulation.Simulator`, CVODES)
with the condition's wind (calm, gust, Dryden, or any wind field met at the airship's position).
The result is a
:class:`~airship_casadi.trajectory.Trajectory` sampled every ``output_step`` seconds, plus the
:class:`~.log.ControllerLog` of every sample.

If the plant's integration fails (e.g. the pitch reaches the Euler singularity), the run stops
there and the result is labelled partial (``result.partial``, the reason in ``result.message``)
in the trajectory and in every export. :func:`replay_commands` re-simulates the applied commands
open loop: a closed-loop trajectory must agree with it.
"""

from __future__ import annotations

import abc
import time
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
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

    @property
    def partial(self) -> bool:
        """Whether the run stopped early (the plant's integration failed)."""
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

    Returns
    -------
    ClosedLoopResult

    Examples
    --------
    >>> from airship_casadi.cases.cruise import cruise_task
    >>> res = run_closed_loop(cruise_task(duration=100.0), HeldControls())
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
    log = ControllerLog(controller.name, task.controls, ts)
    start = time.perf_counter()
    controller.start(task, ts)
    x, applied = task.x0.copy(), task.free_part(task.u0)
    pieces: list[Trajectory] = []
    for k in range(n):
        t = k * ts
        t0 = time.perf_counter()
        command = controller(t, x.copy(), applied.copy())
        solve_time = time.perf_counter() - t0
        limited = task.limits.apply(command.values, applied, ts)
        log.record(t, command, limited, solve_time)
        applied = limited.applied
        piece = sim.run(
            x,
            t + np.linspace(0.0, ts, m + 1),
            controls=task.full_controls(applied),
            wind=wind,
            allow_partial=True,
        )
        pieces.append(piece)
        if piece.partial:
            break
        x = piece.matrix(task.model.state_names)[-1]
    traj = _joined(pieces, meta={"controller": controller.name, "condition": condition.key})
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
    )


def _joined(pieces: list[Trajectory], meta: dict) -> Trajectory:
    """One trajectory from the per-sample pieces (each piece's last sample is the next one's
    first)."""
    last = pieces[-1]
    cut = [len(p) - 1 for p in pieces[:-1]] + [len(last)]
    channels = {
        name: np.concatenate([p[name][:c] for p, c in zip(pieces, cut)]) for name in last.names
    }
    return Trajectory(
        np.concatenate([p.t[:c] for p, c in zip(pieces, cut)]),
        channels,
        partial=last.partial,
        message=last.message,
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
