"""The flight-control task: the paper's cruise held while fuel burns.

:class:`CruiseTask` starts from the frozen-fuel steady flight at 20 N with a full tank
(:func:`airship_casadi.cases.problems.steady_start`: theta = 15.87 deg, airspeed 20.34 m/s,
alpha = 0,
at 20 m) on the burning model, and asks a controller to hold the *no-burn path* — the straight
flight the airship would keep if its CM did not move (:func:`~airship_casadi.cases.problems.
reference_path`): the start's pitch theta_0, its airspeed V_0, and the altitude along the path,
``h_ref(t) = h_0 + V_0 sin(gamma_0) t`` — for ``duration`` seconds (5000 s: about half the tank).

The free controls are T_main and delta_e (``controls``), optionally with the thrust tilt gamma; the
others are held at the start's values. The actuators' bounds and rate limits
(:class:`~.actuators.ActuatorLimits`) belong to the task, so every controller flies with the same.

The errors of a flight (:meth:`CruiseTask.errors`) are pitch − theta_0 (rad), altitude − h_ref(t)
(m), airspeed − V_0 (m/s) and north − north_ref(t) (m). The acceptance band of the optimal-control
cruise applies: pitch within ±0.5 deg and altitude within ±5 m (:data:`PITCH_BAND`,
:data:`ALTITUDE_BAND`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..cases.problems import normal_model, reference_path, steady_start
from ..errors import InputError
from ..layout import names_in
from ..model import AirshipModel
from ..trajectory import Trajectory
from ..validation import positive
from .actuators import ActuatorLimits

__all__ = [
    "CruiseTask",
    "cruise_task",
    "TASK_CONTROLS",
    "PITCH_BAND",
    "ALTITUDE_BAND",
    "CRUISE_DURATION",
    "ERROR_NAMES",
]

#: Controls a cruise task may free (the others are held at the start's values).
TASK_CONTROLS: tuple[str, ...] = ("T_main", "delta_e", "gamma")
#: Acceptance band of the pitch error (rad): ±0.5 deg.
PITCH_BAND = 0.5 * math.pi / 180.0
#: Acceptance band of the altitude error (m).
ALTITUDE_BAND = 5.0
#: The task's duration (s): 5000 s, about half the tank at 20 N.
CRUISE_DURATION = 5000.0
#: Names of :meth:`CruiseTask.errors`, with their units.
ERROR_NAMES: dict[str, str] = {"pitch": "rad", "altitude": "m", "airspeed": "m/s", "north": "m"}


@dataclass(frozen=True, eq=False)
class CruiseTask:
    """Hold the no-burn path from ``x0`` for ``duration`` seconds (see the module docstring).

    Parameters
    ----------
    model : AirshipModel
        The plant, with fuel burning (``time_varying_mass=True``).
    x0 : numpy.ndarray
        Start state (``model.state_names``; SI, rad): a steady flight.
    u0 : numpy.ndarray
        Start controls (N, rad); the controls not in ``controls`` stay at these values.
    controls : tuple of str
        The free controls, among :data:`TASK_CONTROLS`.
    duration : float
        Length of the flight (s).
    limits : ActuatorLimits
        Bounds and rate limits of the free controls.
    """

    model: AirshipModel
    x0: np.ndarray
    u0: np.ndarray
    controls: tuple[str, ...]
    duration: float = CRUISE_DURATION
    limits: ActuatorLimits = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if not isinstance(self.model, AirshipModel) or not self.model.time_varying_mass:
            raise InputError("the task's model must be an AirshipModel with burning fuel")
        object.__setattr__(self, "x0", self.model.check_state(self.x0))
        object.__setattr__(self, "u0", self.model.check_control(self.u0))
        controls = tuple(self.controls)
        if (
            not controls
            or not set(controls) <= set(TASK_CONTROLS)
            or len(set(controls)) != len(controls)
        ):
            raise InputError(
                f"controls must be distinct names among {list(TASK_CONTROLS)}, got {list(controls)}"
            )
        controls = tuple(c for c in self.model.control_names if c in controls)
        object.__setattr__(self, "controls", controls)
        object.__setattr__(self, "duration", positive("duration", self.duration, "s"))
        limits = self.limits if self.limits is not None else ActuatorLimits(controls)
        if tuple(limits.controls) != controls:
            raise InputError(
                f"limits are for {list(limits.controls)}, the task frees {list(controls)}"
            )
        if not limits.contains(self.free_part(self.u0), self.free_part(self.u0), 1.0):
            raise InputError("the start controls u0 lie outside the actuator bounds")
        object.__setattr__(self, "limits", limits)

    # ------------------------------------------------------------------ controls
    @cached_property
    def free_index(self) -> list[int]:
        """Positions of the free controls in the control vector."""
        return self.model.layout.control.indices(*self.controls)

    def free_part(self, u) -> np.ndarray:
        """The free controls of the full control vector ``u`` (N, rad)."""
        return np.asarray(u, dtype=float)[self.free_index]

    def full_controls(self, free) -> np.ndarray:
        """The full control vector: ``free`` (one value per free control) with the held controls
        at ``u0``."""
        u = self.u0.copy()
        u[self.free_index] = np.asarray(free, dtype=float).ravel()
        return u

    # ------------------------------------------------------------------ the reference
    @cached_property
    def theta0(self) -> float:
        """Start (and reference) pitch (rad)."""
        return float(self.x0[self.model.index("theta")])

    @cached_property
    def airspeed0(self) -> float:
        """Start (and reference) airspeed (m/s)."""
        return float(self.model.derived(self.x0, self.u0)["airspeed"])

    @cached_property
    def path_angle(self) -> float:
        """Air-path angle of the no-burn path, theta_0 − alpha_0 (rad, climb > 0)."""
        return self.theta0 - float(self.model.derived(self.x0, self.u0)["alpha"])

    @property
    def climb_rate(self) -> float:
        """Climb rate of the no-burn path, V_0 sin(gamma_0) (m/s)."""
        return self.airspeed0 * math.sin(self.path_angle)

    @cached_property
    def _path(self):
        return reference_path(self.model, self.x0)

    def reference_altitude(self, t) -> np.ndarray:
        """Altitude of the no-burn path at the times ``t`` (s), in m."""
        return np.asarray(self._path[1](np.asarray(t, dtype=float)), dtype=float)

    def reference_north(self, t) -> np.ndarray:
        """North position of the no-burn path at the times ``t`` (s), in m."""
        return np.asarray(self._path[0](np.asarray(t, dtype=float)), dtype=float)

    @cached_property
    def fuel_capacity(self) -> float:
        """Total fuel capacity (kg)."""
        return float(np.sum(self.model.params.capacities()))

    def fuel_fraction(self, x) -> float:
        """Fuel fraction (total fuel over total capacity) of the state ``x``."""
        fuel = np.asarray(x, dtype=float)[self.model.layout.state.slice("fuel")]
        return float(np.sum(fuel) / self.fuel_capacity)

    def errors(self, traj: Trajectory) -> dict[str, np.ndarray]:
        """The errors of the flight ``traj`` from the no-burn path, by name (:data:`ERROR_NAMES`):
        ``pitch`` (rad), ``altitude`` (m), ``airspeed`` (m/s), ``north`` (m), one per sample."""
        return {
            "pitch": traj["theta"] - self.theta0,
            "altitude": -traj["z"] - self.reference_altitude(traj.t),
            "airspeed": traj["airspeed"] - self.airspeed0,
            "north": traj["x"] - self.reference_north(traj.t),
        }

    def sample_time(self, ts: float) -> float:
        """``ts`` checked as a controller's sample time for this task: > 0 and at most the
        duration (a controller acts at least once after the start), in s.

        Parameters
        ----------
        ts : float
            The sample time (s).

        Returns
        -------
        float

        Examples
        --------
        >>> cruise_task(duration=100.0).sample_time(1e9)
        Traceback (most recent call last):
        ...
        airship_casadi.errors.InputError: ts (s) must lie in (0, 100] s (the task's duration), \
got 1e+09
        """
        ts = positive("ts", ts, "s")
        if ts > self.duration:
            raise InputError(
                f"ts (s) must lie in (0, {self.duration:g}] s (the task's duration), got {ts:g}"
            )
        return ts

    def samples(self, ts: float, output_step: float) -> tuple[int, int]:
        """The samples of a closed-loop flight of this task at the sample time ``ts`` with
        trajectory samples every ``output_step`` (s): ``(controller samples, output samples per
        controller sample)``; the duration must be a whole number of ``ts`` and ``ts`` one of
        ``output_step``.

        Parameters
        ----------
        ts : float
            The controller's sample time (s), as :meth:`sample_time`.
        output_step : float
            The trajectory's sample spacing (s).

        Returns
        -------
        (int, int)

        Examples
        --------
        >>> cruise_task(duration=100.0).samples(10.0, 1.0)
        (10, 10)
        """
        ts = self.sample_time(ts)
        return (
            _whole("duration", self.duration, ts),
            _whole("ts", ts, positive("output_step", output_step, "s")),
        )

    def with_duration(self, duration: float) -> CruiseTask:
        """The same task flown for ``duration`` seconds."""
        return CruiseTask(self.model, self.x0, self.u0, self.controls, duration, self.limits)

    def describe(self) -> Mapping[str, object]:
        """The task in JSON-ready numbers (SI, with the angles also in degrees)."""
        return {
            "controls": list(self.controls),
            "duration_s": self.duration,
            "theta0_deg": math.degrees(self.theta0),
            "airspeed0_m_s": self.airspeed0,
            "path_angle_deg": math.degrees(self.path_angle),
            "climb_rate_m_s": self.climb_rate,
            "start_altitude_m": float(-self.x0[self.model.index("z")]),
            "bounds": {c: list(b) for c, b in self.limits.bounds.items()},
            "rate_limits": dict(self.limits.rates),
        }


def _whole(name: str, value: float, step: float) -> int:
    n = round(value / step)
    if n < 1 or not math.isclose(n * step, value, rel_tol=1e-9):
        raise InputError(f"{name} ({value:g} s) must be a whole number >= 1 of {step:g} s")
    return n


def cruise_task(
    controls: Sequence[str] = ("T_main", "delta_e"),
    duration: float = CRUISE_DURATION,
    model: AirshipModel | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    rates: Mapping[str, float] | None = None,
) -> CruiseTask:
    """The paper's cruise as a :class:`CruiseTask`.

    Parameters
    ----------
    controls : sequence of str
        Free controls among :data:`TASK_CONTROLS` (default T_main and delta_e).
    duration : float
        Length of the flight (s), default :data:`CRUISE_DURATION`.
    model : AirshipModel, optional
        The burning plant (default :func:`~airship_casadi.cases.problems.normal_model`, the AS500).
    bounds, rates : mapping, optional
        Actuator bounds (N, rad) and rate limits (N/s, rad/s) overriding the defaults of
        :mod:`.actuators`.

    Returns
    -------
    CruiseTask

    Examples
    --------
    >>> task = cruise_task()
    >>> round(math.degrees(task.theta0), 2), round(task.airspeed0, 2), task.controls
    (15.87, 20.34, ('T_main', 'delta_e'))
    """
    model = model or normal_model()
    x0, u0 = steady_start(model)
    controls = names_in(model.layout.control, controls)
    limits = ActuatorLimits(controls, bounds or {}, rates or {})
    return CruiseTask(model, x0, u0, limits.controls, duration, limits)
