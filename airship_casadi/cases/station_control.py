"""A station keeper that sees the gust: the position-hold LQR of the station-keeping task fed
the airship's velocity relative to the *mean* wind, from its measured ground velocity, with a
feedforward of the extra drag.

The LQR of the station-keeping task (:func:`~airship_casadi.cases.missions.station_keeping_task`
with ``hold_position=1``) is designed in the mean wind, where the body velocity (relative to the
air) and the ground velocity differ by that wind only. In a gust they do not: the airspeed jumps
while the airship has not moved yet, and an LQR fed the air-relative velocity reads the jump as
flying forward — it cuts the thrust the moment the headwind rises. :class:`GroundSpeedLQR`
feeds it instead the body velocity the airship would have in the mean wind with its measured
ground velocity (the position's change over the last sample, NED: what a GPS gives):

.. code-block:: text

    v_mean = R(phi, theta, psi) (dp/dt - W_mean(p)),

and adds to the main thrust the drag the gust adds, the trim's thrust scaled with the airspeed
squared (drag ~ V^2 at the small angles of level flight):

.. code-block:: text

    T_main += (T_0 / V_0^2) (|v|^2 - |v_mean|^2)

(``T_0``, ``V_0``: the start's thrust and airspeed; ``|v|`` the measured airspeed). The first
sample has no ground velocity yet and flies the plain LQR law. ``station-lqr`` in the
controllers' registry (``airship-casadi control station-lqr --task station-keeping
--task-option hold_position=1``). ``docs/control.md``, "Missions".

Examples
--------
>>> from airship_casadi.cases.missions import station_keeping_task
>>> task = station_keeping_task(duration=100.0, hold_position=1.0)
>>> ctrl = ground_speed_lqr(task, ts=10.0)
>>> ctrl.name, ctrl.lqr.schedule.states
('ground-speed LQR', ('x', 'z', 'theta', 'u', 'w', 'q'))
"""

from __future__ import annotations

import numpy as np

from ..control.defaults import DEFAULT_TS
from ..control.log import Command
from ..control.loop import Controller
from ..control.lqr import LQRController, fixed_gain_lqr
from ..control.registry import ControllerSettings
from ..control.task import TrackingTask
from ..conventions import rotation_body_from_ned
from ..errors import InputError
from .missions import MissionTask

__all__ = ["GroundSpeedLQR", "ground_speed_lqr", "station_lqr"]


class GroundSpeedLQR(Controller):
    """The LQR law of ``lqr`` on the velocity relative to the mean wind, with the gust's drag fed
    forward (module docstring).

    Parameters
    ----------
    lqr : LQRController
        The position-hold LQR of a station-keeping task.
    feedforward : bool
        Add the drag feedforward to the main thrust.
    """

    name = "ground-speed LQR"

    def __init__(self, lqr: LQRController, feedforward: bool = True):
        self.lqr = lqr
        self.feedforward = bool(feedforward)

    def start(self, task: TrackingTask, ts: float) -> None:
        """Start the LQR on ``task`` (a station-keeping :class:`MissionTask` holding its north
        position) at the sample time ``ts`` (s); forget the last position."""
        if not isinstance(task, MissionTask) or task.wind is None or "north" not in task.hold:
            raise InputError(
                "the ground-speed LQR flies the station-keeping task with hold_position=1 (a "
                "mission with a wind that holds its north position)"
            )
        self.lqr.start(task, ts)
        lay = task.model.layout.state
        self._task, self._ts, self._last = task, ts, None
        self._sent: tuple[np.ndarray, np.ndarray] | None = None  # (command, the LQR's part)
        self._position, self._velocity = lay.slice("position"), lay.slice("velocity")
        self._attitude = [task.model.index(n) for n in ("phi", "theta", "psi")]
        self._thrust = task.controls.index("T_main")
        self._drag = task.free_part(task.u0)[self._thrust] / task.start_airspeed**2  # N s²/m²

    def mean_wind_velocity(self, t: float, x: np.ndarray) -> np.ndarray | None:
        """The body velocity (m/s) relative to the mean wind at time ``t`` (s) from the ground
        velocity since the last sample's state; None at the first sample."""
        if self._last is None:
            return None
        ground = (x[self._position] - self._last[self._position]) / self._ts  # NED, m/s
        W = np.asarray(self._task.wind(x[self._position], t)[0], dtype=float)
        R = np.asarray(rotation_body_from_ned(*x[self._attitude]), dtype=float)
        return R @ (ground - W)

    def __call__(self, t: float, x: np.ndarray, applied: np.ndarray) -> Command:
        """The command at ``t`` (s) for the state ``x``, given the controls ``applied`` over the
        last sample: when they are what was sent (not limited), the LQR is told its own law's
        part, so that it advances its integrals."""
        if self._sent is not None and np.array_equal(applied, self._sent[0]):
            applied = self._sent[1]
        seen = np.array(x, dtype=float)
        v = self.mean_wind_velocity(t, seen)
        self._last = seen.copy()
        if v is not None:
            air = seen[self._velocity].copy()
            seen[self._velocity] = v
        law = np.array(self.lqr(t, seen, applied).values, dtype=float)
        u = law.copy()
        if v is not None and self.feedforward:
            u[self._thrust] += self._drag * (air @ air - v @ v)
        self._sent = (u, law)
        return Command(u)


def ground_speed_lqr(
    task: MissionTask, ts: float = DEFAULT_TS, feedforward: bool = True
) -> GroundSpeedLQR:
    """The :class:`GroundSpeedLQR` on the fixed-gain position-hold LQR of ``task`` at ``ts``
    (s; :func:`~airship_casadi.control.lqr.fixed_gain_lqr`: over a station the operating point
    hardly moves with the fuel).

    Parameters
    ----------
    task : MissionTask
        The station-keeping task with ``hold_position=1``.
    ts : float
        Sample time (s).
    feedforward : bool
        Add the drag feedforward.

    Returns
    -------
    GroundSpeedLQR
    """
    if "north" not in getattr(task, "hold", ()):
        raise InputError(
            "the ground-speed LQR needs the station-keeping task with hold_position=1 (it holds "
            f"{list(getattr(task, 'hold', ()))})"
        )
    return GroundSpeedLQR(fixed_gain_lqr(task, ts), feedforward)


def station_lqr(task: MissionTask, settings: ControllerSettings) -> GroundSpeedLQR:
    """``station-lqr`` of the controllers' registry: :func:`ground_speed_lqr` of ``task`` at
    ``settings.ts``."""
    return ground_speed_lqr(task, settings.ts)
