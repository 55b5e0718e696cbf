"""LQR with integral action: the fixed-gain design at the full-tank trim and the gain schedule.

**Design model.** At an operating point (:mod:`.operating_points`) the frozen-fuel model is
linearised (:class:`~airship_casadi.linearize.Linearizer`) and reduced to the longitudinal states
without the north position (:data:`LQR_STATES`: z, theta, u, w, q — the lateral states stay zero
in symmetric flight, the north position feeds nothing back, and the fuel is the scheduling
variable; the north position x is added when a held channel measures it — a station, whose
scale is that channel's unless the weights give one) or, when the task frees a lateral control
(T_tail, delta_r), to the coupled 6-DOF
states (:func:`design_states`: also phi, psi, v, p, r, and the east position y when a held
channel measures it — a ground track along north), then discretised with a zero-order hold at
the sample time ``ts`` and augmented with the integrals of the errors that must vanish in steady
state: the task's held channels
(:attr:`~.task.TrackingTask.hold`, one per free control; the cruise: pitch and altitude, plus
airspeed when gamma is free). Without them the CM drift would leave a proportional offset; with
them the loop settles on the operating point whatever the gain. The altitude enters as its error
from the task's altitude reference (the z entry of the design state), so the task needs a channel
on ``altitude``.

**Weights** (:class:`LQRWeights`, Bryson's rule: each quantity divided by what it may reach):
5 m for z, 0.5 deg for theta, 0.5 m/s for u and w, 0.5 deg/s for q (and for the lateral states
5 m for y, 2 deg for phi and psi, 0.5 m/s for v, 0.5 deg/s for p and r), each held channel's
integral scale (:attr:`~.task.Channel.lqr_integral_scale`: its band times 100 s unless the task
says otherwise), 2 N of main thrust, 0.5 N of tail thrust and 5 deg of a surface. They were
chosen on the calm-air full-tank design of the cruise (closed loop stable with margin, no command
near a rate limit after the first samples; the lateral ones on the level flight in all axes,
:mod:`airship_casadi.cases.full_flight`) and are the same for the fixed and the scheduled
controller. In symmetric flight the linearisation has no coupling between the longitudinal and
the lateral motion, so the 6-DOF gain is the longitudinal one with a lateral block beside it.

**Controllers.** :func:`fixed_gain_lqr` designs once at the task's start (the full-tank trim,
whose controls are the feedforward); :func:`scheduled_lqr` designs at the operating points over
the fuel fractions the task burns through and interpolates on the measured fuel
(:class:`~.gains.GainSchedule`, the law written there). Both are :class:`LQRController`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from ..errors import InputError, SolverError
from ..linearize import Linearizer
from ..validation import positive
from .defaults import DEFAULT_TS
from .gains import GainSchedule
from .log import Command
from .loop import Controller
from .operating_points import OperatingPoints, operating_points
from .task import MEASURED, Reference, TrackingTask

__all__ = [
    "LQR_STATES",
    "LATERAL_LQR_STATES",
    "design_states",
    "LQRWeights",
    "LQRController",
    "discretize",
    "augment",
    "dlqr",
    "design_schedule",
    "schedule_fuel_fractions",
    "fixed_gain_lqr",
    "scheduled_lqr",
    "fixed_gain_scheduled_feedforward",
]

_DEG = math.pi / 180.0
#: The design model's states of a task that frees longitudinal controls only.
LQR_STATES: tuple[str, ...] = ("z", "theta", "u", "w", "q")
#: The states added to them when the task frees a lateral control (T_tail, delta_r); the east
#: position y is added too when a held channel measures it (a ground track along north).
LATERAL_LQR_STATES: tuple[str, ...] = ("phi", "psi", "v", "p", "r")


def _default_states() -> dict[str, float]:
    return {
        "z": 5.0,
        "theta": 0.5 * _DEG,
        "u": 0.5,
        "w": 0.5,
        "q": 0.5 * _DEG,
        "y": 5.0,
        "phi": 2.0 * _DEG,
        "psi": 2.0 * _DEG,
        "v": 0.5,
        "p": 0.5 * _DEG,
        "r": 0.5 * _DEG,
    }


def _default_controls() -> dict[str, float]:
    return {
        "T_main": 2.0,
        "delta_e": 5.0 * _DEG,
        "gamma": 5.0 * _DEG,
        "T_tail": 0.5,
        "delta_r": 5.0 * _DEG,
    }


def design_states(task: TrackingTask) -> tuple[str, ...]:
    """The design model's states of ``task``, in the model's order: :data:`LQR_STATES` (and the
    north position x if a held channel measures it: a station), and with a lateral control free
    (the control group ``lateral``: T_tail, delta_r) also :data:`LATERAL_LQR_STATES` and, if a
    held channel measures it, the east position y.

    Parameters
    ----------
    task : TrackingTask
        The task.

    Returns
    -------
    tuple of str

    Examples
    --------
    >>> from airship_casadi.cases.cruise import cruise_task
    >>> design_states(cruise_task())
    ('z', 'theta', 'u', 'w', 'q')
    """
    held = {task.channels[n].channel for n in task.hold}
    if not set(task.controls) & set(task.model.layout.control.group("lateral")):
        if "x" not in held:
            return LQR_STATES
        return tuple(n for n in task.model.state_names if n in {"x", *LQR_STATES})
    keep = set(LQR_STATES) | set(LATERAL_LQR_STATES) | ({"x", "y"} & held)
    return tuple(n for n in task.model.state_names if n in keep)


@dataclass(frozen=True)
class LQRWeights:
    """Bryson scales of the LQR cost (``Q = diag(1/scale^2)``, ``R`` likewise; SI, rad).

    Parameters
    ----------
    states : mapping name -> float
        Scales of the design states (m, rad, m/s, rad/s): at least :data:`LQR_STATES`, and
        those of :func:`design_states` for a task with a lateral control free.
    integrals : mapping name -> float
        Scales of the error integrals by channel name (unit s), overriding the task's
        (:attr:`~.task.Channel.lqr_integral_scale`).
    controls : mapping name -> float
        Scales of the free controls (N, rad).
    """

    states: Mapping[str, float] = field(default_factory=_default_states)
    integrals: Mapping[str, float] = field(default_factory=dict)
    controls: Mapping[str, float] = field(default_factory=_default_controls)

    def __post_init__(self) -> None:
        for what in ("states", "integrals", "controls"):
            given = dict(getattr(self, what))
            checked = {k: positive(f"LQR {what} scale of {k}", v) for k, v in given.items()}
            object.__setattr__(self, what, checked)
        missing = [s for s in LQR_STATES if s not in self.states]
        if missing:
            raise InputError(f"LQR state scales missing for {missing}")

    def matrices(
        self,
        outputs: Sequence[str],
        controls: Sequence[str],
        states: Sequence[str] = LQR_STATES,
    ):
        """``(Q, R)`` for the augmented state ``[states; outputs]`` (``states``: the design
        states, default :data:`LQR_STATES`; ``outputs``: the integrated errors) and the free
        ``controls``."""
        missing = (
            [s for s in states if s not in self.states]
            + [o for o in outputs if o not in self.integrals]
            + [c for c in controls if c not in self.controls]
        )
        if missing:
            raise InputError(f"LQR weights give no scale for {missing}")
        q = [self.states[s] for s in states] + [self.integrals[o] for o in outputs]
        r = [self.controls[c] for c in controls]
        return np.diag(1.0 / np.square(q)), np.diag(1.0 / np.square(r))

    def for_task(self, task: TrackingTask) -> LQRWeights:
        """These weights with the integral scales of ``task``'s held channels where not given,
        and the scale of a held north position x (a station) from its channel's where the
        states give none."""
        scales = {n: task.channels[n].lqr_integral_scale for n in task.hold}
        held = [task.channels[n] for n in task.hold]
        station = {c.channel: c.scale for c in held if c.channel == "x" and "x" not in self.states}
        return LQRWeights({**station, **self.states}, {**scales, **self.integrals}, self.controls)

    def describe(self) -> dict:
        """The scales as a JSON-ready dict."""
        return {k: dict(getattr(self, k)) for k in ("states", "integrals", "controls")}


def _output_matrix(
    task: TrackingTask, outputs: Sequence[str], x_op: np.ndarray, states: Sequence[str]
) -> np.ndarray:
    """Rows of the integrated errors ``outputs`` (channel names of ``task``) in the design states
    ``states`` at the operating point ``x_op``."""
    i = {s: k for k, s in enumerate(states)}
    C = np.zeros((len(outputs), len(states)))
    for r, name in enumerate(outputs):
        channel = task.channels[name].channel
        if channel == "altitude":
            C[r, i["z"]] = -1.0
        elif channel == "airspeed" and "v" not in i:  # v = 0 in symmetric flight
            u, w = x_op[i["u"]], x_op[i["w"]]
            V = math.hypot(u, w)
            C[r, i["u"]], C[r, i["w"]] = u / V, w / V
        elif channel == "airspeed":
            u, v, w = x_op[i["u"]], x_op[i["v"]], x_op[i["w"]]
            V = math.hypot(u, v, w)
            C[r, i["u"]], C[r, i["v"]], C[r, i["w"]] = u / V, v / V, w / V
        elif channel in i:
            C[r, i[channel]] = 1.0
        else:
            raise InputError(
                f"the LQR integrates channels on {list(MEASURED)} or the design states "
                f"{list(states)}; {name} measures {channel}"
            )
    return C


def _altitude_reference(task: TrackingTask) -> Reference:
    """The reference of ``task``'s altitude channel (the z entry of the design state)."""
    name = task.channel_on("altitude")
    ref = task.channels[name].reference if name is not None else None
    if not isinstance(ref, Reference):
        raise InputError(
            "the LQR needs a channel on altitude with a constant or constant-rate reference"
        )
    return ref


def _position_reference(task: TrackingTask, position: str) -> float:
    """The constant position (m) of ``task``'s held channel on ``position``: y (east, its
    ground track along north) or x (north, its station)."""
    name = next(n for n in task.hold if task.channels[n].channel == position)
    ref = task.channels[name].reference
    if not isinstance(ref, Reference) or not ref.constant:
        what = "a track along north" if position == "y" else "a station"
        raise InputError(f"the LQR needs a constant reference of {name} ({what})")
    return ref.value


def _references(task: TrackingTask, outputs: Sequence[str]) -> dict:
    """The schedule's record of the references it was designed for (JSON-ready)."""
    refs = {}
    for name in outputs:
        c = task.channels[name]
        if not isinstance(c.reference, Reference):
            raise InputError(f"the LQR needs a constant or constant-rate reference of {name}")
        refs[name] = [c.channel, c.reference.value, c.reference.rate]
    alt = _altitude_reference(task)
    return {"outputs": refs, "altitude": [alt.value, alt.rate]}


def discretize(A: np.ndarray, B: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation ``(Ad, Bd)`` of ``dx/dt = A x + B u`` over ``ts`` (s), for
    ``A`` ``(n, n)`` and ``B`` ``(n, m)``."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A, B
    E = scipy.linalg.expm(M * ts)
    return E[:n, :n], E[:n, n:]


def augment(Ad: np.ndarray, Bd: np.ndarray, C: np.ndarray, ts: float):
    """``(Phi, Gamma)`` of ``[x; xi]`` for the discrete model ``Ad``, ``Bd``
    (``x_{k+1} = Ad x_k + Bd u_k``) and
    ``xi_{k+1} = xi_k + ts C x_k`` (the integrals of the outputs ``C x`` by the rectangle rule over
    the sample time ``ts``, s)."""
    n, m = Bd.shape
    p = C.shape[0]
    Phi = np.block([[Ad, np.zeros((n, p))], [ts * C, np.eye(p)]])
    Gamma = np.vstack([Bd, np.zeros((p, m))])
    return Phi, Gamma


def dlqr(Phi: np.ndarray, Gamma: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The discrete LQR gain ``K`` minimising ``sum x'Qx + u'Ru`` (weights ``Q``, ``R``) for
    ``x+ = Phi x + Gamma u`` (``Phi``, ``Gamma``; ``u = -K x``), from the discrete algebraic
    Riccati equation."""
    try:
        P = scipy.linalg.solve_discrete_are(Phi, Gamma, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(f"the discrete Riccati equation has no solution: {exc}", "DARE") from None
    return np.linalg.solve(R + Gamma.T @ P @ Gamma, Gamma.T @ P @ Phi)


def design_schedule(
    task: TrackingTask,
    points: OperatingPoints,
    ts: float = DEFAULT_TS,
    weights: LQRWeights | None = None,
    description: str = "",
) -> GainSchedule:
    """LQR gains at every operating point of ``points`` (see the module docstring).

    Parameters
    ----------
    task : TrackingTask
        The task (free controls, held channels, references).
    points : OperatingPoints
        Where to design (frozen-fuel trims).
    ts : float
        Sample time (s).
    weights : LQRWeights, optional
        The cost (default :class:`LQRWeights`).
    description : str
        Label of the schedule.

    Returns
    -------
    GainSchedule
    """
    ts = task.sample_time(ts)
    weights = (weights or LQRWeights()).for_task(task)
    lin = Linearizer(task.model.with_frozen_fuel()).at(
        points.x, points.u, fuel_fraction=points.fuel_fraction
    )
    states = design_states(task)
    lm = lin.reduce([n for n in lin.state_names if n not in states])
    if lm.state_names != states:
        raise InputError(f"design states {lm.state_names} are not {states}")
    outputs = task.hold
    reference = _references(task, outputs)
    Q, R = weights.matrices(outputs, task.controls, states)
    B = lm.B[:, :, task.free_index]
    x_op = lm.x0.copy()
    x_op[:, states.index("z")] = 0.0  # on the reference path
    for position in {"x", "y"} & set(states):  # on the held ground track or station
        x_op[:, states.index(position)] = _position_reference(task, position)
    Ks, Phis, Gammas = [], [], []
    for A_i, B_i, x_i in zip(lm.A, B, lm.x0):
        C = _output_matrix(task, outputs, x_i, states)
        Phi, Gamma = augment(*discretize(A_i, B_i, ts), C, ts)
        Ks.append(dlqr(Phi, Gamma, Q, R))
        Phis.append(Phi)
        Gammas.append(Gamma)
    return GainSchedule(
        fuel_fraction=points.fuel_fraction,
        K=np.array(Ks),
        x_op=x_op,
        u_op=points.u[:, task.free_index],
        A=lm.A,
        B=B,
        Phi=np.array(Phis),
        Gamma=np.array(Gammas),
        states=states,
        outputs=outputs,
        controls=task.controls,
        ts=ts,
        reference=reference,
        weights=weights.describe(),
        description=description,
    )


class LQRController(Controller):
    """The LQR law of a :class:`~.gains.GainSchedule` (a fixed gain when it has one point).

    Parameters
    ----------
    schedule : GainSchedule
        Gains and trim feedforward over fuel fraction.
    name : str
        Name in logs and tables.
    """

    def __init__(self, schedule: GainSchedule, name: str = "LQR"):
        self.schedule = schedule
        self.name = name

    def start(self, task: TrackingTask, ts: float) -> None:
        """Check that the schedule fits ``task`` and the sample time ``ts`` (s); reset the
        integrals."""
        sch = self.schedule
        if not math.isclose(ts, sch.ts, rel_tol=1e-12):
            raise InputError(f"the gains are designed for ts = {sch.ts:g} s, not {ts:g} s")
        if tuple(task.controls) != sch.controls:
            raise InputError(
                f"the gains are for the controls {list(sch.controls)}, the task frees "
                f"{list(task.controls)}"
            )
        if sch.reference != _references(task, sch.outputs):
            raise InputError("the gains were designed for other references than the task's")
        self._task, self._ts = task, ts
        self._idx = [task.model.index(s) for s in sch.states]
        self._z = sch.states.index("z")
        self._altitude = _altitude_reference(task)
        self._xi = np.zeros(len(sch.outputs))
        self._last: tuple[np.ndarray, np.ndarray] | None = None  # (error, command)

    def errors(self, t: float, x: np.ndarray) -> np.ndarray:
        """The integrated errors at time ``t`` (s) and state ``x``, in the schedule's order of
        outputs (the channels' units)."""
        task = self._task
        return np.array([task.error_at(o, t, x) for o in self.schedule.outputs])

    def __call__(self, t: float, x: np.ndarray, applied: np.ndarray) -> Command:
        """The law of :mod:`.gains` at time ``t`` (s), state ``x``; ``applied`` tells whether
        the last command was limited (then the integrals are not advanced)."""
        if self._last is not None:
            error, command = self._last
            if np.array_equal(applied, command):
                self._xi = self._xi + self._ts * error
        K, x_op, u_op = self.schedule.at(self._task.fuel_fraction(x))
        dx = x[self._idx] - x_op
        dx[self._z] = x[self._idx[self._z]] + float(self._altitude(t))
        u = u_op - K @ np.r_[dx, self._xi]
        self._last = (self.errors(t, x), u)
        return Command(u)


def schedule_fuel_fractions(task: TrackingTask, n: int = 21, margin: float = 0.1) -> np.ndarray:
    """``n`` fuel fractions from full down to what ``task`` burns at its start thrust over its
    duration, less ``margin`` (never below 0)."""
    if int(n) != n or n < 2:
        raise InputError(f"a schedule needs an integer n >= 2 points, got {n}")
    flow = -float(np.sum(task.model.derived(task.x0, task.u0)["fuel_flow"]))
    end = task.fuel_fraction(task.x0) - flow * task.duration / task.fuel_capacity
    return np.linspace(task.fuel_fraction(task.x0), max(0.0, end - margin), int(n))


def fixed_gain_lqr(
    task: TrackingTask, ts: float = DEFAULT_TS, weights: LQRWeights | None = None
) -> LQRController:
    """The fixed-gain LQR of ``task``: designed once at its start (the full-tank trim), whose
    controls are the feedforward throughout.

    Parameters
    ----------
    task : TrackingTask
        The task.
    ts : float
        Sample time (s).
    weights : LQRWeights, optional
        The cost (default :class:`LQRWeights`).

    Returns
    -------
    LQRController

    Examples
    --------
    >>> from airship_casadi.cases.cruise import cruise_task
    >>> lqr = fixed_gain_lqr(cruise_task())
    >>> len(lqr.schedule), bool(lqr.schedule.spectral_radius()[0] < 1)
    (1, True)
    """
    start = OperatingPoints(
        np.array([task.fuel_fraction(task.x0)]), task.x0[None, :], task.u0[None, :], ()
    )
    schedule = design_schedule(task, start, ts, weights, "fixed gain at the full-tank trim")
    return LQRController(schedule, "fixed-gain LQR")


def scheduled_lqr(
    task: TrackingTask,
    ts: float = DEFAULT_TS,
    weights: LQRWeights | None = None,
    fuel_fractions: Sequence[float] | None = None,
) -> LQRController:
    """The gain-scheduled LQR of ``task``: gains and trim feedforward at its operating points,
    interpolated on the measured fuel fraction.

    Parameters
    ----------
    task : TrackingTask
        The task.
    ts : float
        Sample time (s).
    weights : LQRWeights, optional
        The cost (default :class:`LQRWeights`).
    fuel_fractions : sequence of float, optional
        The schedule's points (default :func:`schedule_fuel_fractions`).

    Returns
    -------
    LQRController
    """
    grid = schedule_fuel_fractions(task) if fuel_fractions is None else fuel_fractions
    points = operating_points(task, grid)
    schedule = design_schedule(
        task, points, ts, weights, "gains and trim feedforward over fuel fraction"
    )
    return LQRController(schedule, "scheduled LQR")


def fixed_gain_scheduled_feedforward(
    task: TrackingTask,
    ts: float = DEFAULT_TS,
    weights: LQRWeights | None = None,
    fuel_fractions: Sequence[float] | None = None,
) -> LQRController:
    """The fixed gain of :func:`fixed_gain_lqr` with the trim feedforward of
    :func:`scheduled_lqr`: the schedule's operating points ``x_op(f)``, ``u_op(f)`` at every
    point, the full-tank gain ``K`` throughout — what the scheduled trims buy without the
    scheduled gains.

    Parameters
    ----------
    task : TrackingTask
        The task.
    ts : float
        Sample time (s).
    weights : LQRWeights, optional
        The cost of both designs (default :class:`LQRWeights`).
    fuel_fractions : sequence of float, optional
        The feedforward's points (default :func:`schedule_fuel_fractions`).

    Returns
    -------
    LQRController
    """
    scheduled = scheduled_lqr(task, ts, weights, fuel_fractions).schedule
    K = fixed_gain_lqr(task, ts, weights).schedule.K[0]
    schedule = dataclasses.replace(
        scheduled,
        K=np.broadcast_to(K, scheduled.K.shape).copy(),
        description="full-tank gain with the trim feedforward over fuel fraction",
    )
    return LQRController(schedule, "fixed gain, scheduled feedforward")
