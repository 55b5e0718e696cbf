"""The paper's cruise as a tracking task: hold the no-burn path while fuel burns.

:func:`cruise_task` starts from the frozen-fuel steady flight at 20 N with a full tank
(:func:`~airship_casadi.cases.problems.steady_start`: theta = 15.87 deg, airspeed 20.34 m/s,
alpha = 0, at 20 m) on the burning model, and asks a controller to hold the *no-burn path* — the
straight flight the airship would keep if its CM did not move
(:func:`~airship_casadi.cases.problems.reference_path`): the start's pitch theta_0, its airspeed
V_0, and the altitude along the path, ``h_ref(t) = h_0 + V_0 sin(gamma_0) t`` — for ``duration``
seconds (5000 s: about half the tank).

It is a :class:`~airship_casadi.control.task.TrackingTask` with four error channels
(:data:`ERROR_NAMES`): ``pitch`` = theta − theta_0 (rad, band ±0.5 deg, :data:`PITCH_BAND`),
``altitude`` − h_ref(t) (m, band ±5 m, :data:`ALTITUDE_BAND`: the acceptance band of the
optimal-control cruise), ``airspeed`` − V_0 (m/s; no band, scale 1 m/s and weight 0.1 in the
NMPC: the airspeed must give way, see :mod:`airship_casadi.control.operating_points`) and
``north`` − north_ref(t) (m, measured at the end only). The free controls are T_main and delta_e,
optionally with the thrust tilt gamma (:data:`TASK_CONTROLS`); the channels held in steady state
are pitch and altitude, and airspeed as well when gamma is free (:func:`held_channels`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..control.actuators import ActuatorLimits
from ..control.task import Channel, Reference, TrackingTask
from ..errors import InputError
from ..layout import names_in
from ..model import AirshipModel
from ..ocp.bounds import planning_bounds
from .problems import THRUST_HEADROOM, TILT_LIMIT, normal_model, steady_start
from .scenarios import GUST_AMPLITUDE, GUST_LENGTH, GUST_START

__all__ = [
    "CruiseTask",
    "cruise_task",
    "held_channels",
    "TASK_CONTROLS",
    "PITCH_BAND",
    "ALTITUDE_BAND",
    "CRUISE_DURATION",
    "ERROR_NAMES",
    "HEADLINE_METRICS",
    "PAPER_GUST",
]

#: Controls a cruise task may free (the others are held at the start's values).
TASK_CONTROLS: tuple[str, ...] = ("T_main", "delta_e", "gamma")
#: Acceptance band of the pitch error (rad): ±0.5 deg.
PITCH_BAND = 0.5 * math.pi / 180.0
#: Acceptance band of the altitude error (m).
ALTITUDE_BAND = 5.0
#: The task's duration (s): 5000 s, about half the tank at 20 N.
CRUISE_DURATION = 5000.0
#: The cruise's error channels, with their units.
ERROR_NAMES: dict[str, str] = {"pitch": "rad", "altitude": "m", "airspeed": "m/s", "north": "m"}
#: The metrics the comparison tables show first.
HEADLINE_METRICS: tuple[str, ...] = (
    "max_pitch_error_deg",
    "rms_pitch_error_deg",
    "max_altitude_error_m",
    "rms_altitude_error_m",
    "max_airspeed_error_m_s",
    "rms_airspeed_error_m_s",
    "fuel_used_kg",
)
#: The paper's gust along north: amplitude (m/s), start (s), length (s).
PAPER_GUST: tuple[float, float, float] = (GUST_AMPLITUDE, GUST_START, GUST_LENGTH)
#: The LQR's scale of the airspeed integral (m s): 0.5 m/s over 100 s.
_AIRSPEED_INTEGRAL = 0.5 * 100.0


@dataclass(frozen=True, eq=False)
class CruiseTask(TrackingTask):
    """The cruise (:func:`cruise_task`): a :class:`~airship_casadi.control.task.TrackingTask`
    with the no-burn path's numbers by name.

    Parameters
    ----------
    model, x0, u0, controls, limits, channels, hold, duration, name, forecast : see TrackingTask
        As for :class:`~airship_casadi.control.task.TrackingTask`; the ``channels`` are
        :data:`ERROR_NAMES`.
    """

    @property
    def theta0(self) -> float:
        """Start (and reference) pitch (rad)."""
        return self.channels["pitch"].reference.value

    @property
    def airspeed0(self) -> float:
        """Start (and reference) airspeed (m/s)."""
        return self.channels["airspeed"].reference.value

    @property
    def climb_rate(self) -> float:
        """Climb rate of the no-burn path, V_0 sin(gamma_0) (m/s)."""
        return self.channels["altitude"].reference.rate

    @property
    def path_angle(self) -> float:
        """Air-path angle of the no-burn path, theta_0 − alpha_0 (rad, climb > 0)."""
        return self.theta0 - float(self.model.derived(self.x0, self.u0)["alpha"])

    def reference_altitude(self, t) -> np.ndarray:
        """Altitude of the no-burn path at the times ``t`` (s), in m."""
        return self.channels["altitude"].reference_at(t)

    def reference_north(self, t) -> np.ndarray:
        """North position of the no-burn path at the times ``t`` (s), in m."""
        return self.channels["north"].reference_at(t)

    def describe(self) -> dict:
        """The task in JSON-ready numbers (SI, with the angles also in degrees)."""
        return {
            **super().describe(),
            "theta0_deg": math.degrees(self.theta0),
            "airspeed0_m_s": self.airspeed0,
            "path_angle_deg": math.degrees(self.path_angle),
            "climb_rate_m_s": self.climb_rate,
        }


def held_channels(controls: Sequence[str]) -> tuple[str, ...]:
    """The channels held in steady state with the free ``controls``: pitch and altitude, and
    airspeed when gamma is free (one per control).

    Parameters
    ----------
    controls : sequence of str
        The free controls.

    Returns
    -------
    tuple of str
    """
    return ("pitch", "altitude", "airspeed") if "gamma" in controls else ("pitch", "altitude")


def cruise_task(
    controls: Sequence[str] = ("T_main", "delta_e"),
    duration: float = CRUISE_DURATION,
    model: AirshipModel | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    rates: Mapping[str, float] | None = None,
) -> CruiseTask:
    """The paper's cruise as a :class:`CruiseTask` (module docstring).

    Parameters
    ----------
    controls : sequence of str
        Free controls among :data:`TASK_CONTROLS` (default T_main and delta_e).
    duration : float
        Length of the flight (s), default :data:`CRUISE_DURATION`.
    model : AirshipModel, optional
        The burning plant (default :func:`~airship_casadi.cases.problems.normal_model`, the AS500).
    bounds, rates : mapping, optional
        Actuator bounds (N, rad) and rate limits (N/s, rad/s) overriding the defaults: the
        bounds of the named optimal-control problems (the airship's limits with the planning
        headroom :data:`~airship_casadi.cases.problems.THRUST_HEADROOM` and
        :data:`~airship_casadi.cases.problems.TILT_LIMIT`: for the AS500 T_main in [0, 25] N,
        delta_e and gamma within ±30 deg) and :data:`~airship_casadi.control.defaults.
        DEFAULT_RATES`.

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
    if not set(controls) <= set(TASK_CONTROLS):
        raise InputError(
            f"controls must be distinct names among {list(TASK_CONTROLS)}, got {list(controls)}"
        )
    planning = planning_bounds(model.params, thrust_headroom=THRUST_HEADROOM, tilt_limit=TILT_LIMIT)
    limits = ActuatorLimits.of(
        model.params, controls, {c: planning[c] for c in controls} | dict(bounds or {}), rates
    )
    # the no-burn path (cases.problems.reference_path): the start's airspeed along its air-path
    # angle, written as references with a constant rate
    out = model.derived(x0, np.zeros(model.nu))
    s = model.layout.state.split(x0)
    V, path = float(out["airspeed"]), float(s["theta"] - out["alpha"])
    theta0 = float(x0[model.index("theta")])
    airspeed0 = float(model.derived(x0, u0)["airspeed"])
    channels = {
        "pitch": Channel("theta", Reference(theta0), band=PITCH_BAND),
        "altitude": Channel("altitude", Reference(-s["z"], V * math.sin(path)), band=ALTITUDE_BAND),
        "airspeed": Channel(
            "airspeed",
            Reference(airspeed0),
            scale=1.0,
            weight=0.1,
            integral_scale=_AIRSPEED_INTEGRAL,
        ),
        "north": Channel("x", Reference(s["x"], V * math.cos(path)), tracked=False),
    }
    return CruiseTask(
        model,
        x0,
        u0,
        limits.controls,
        limits,
        channels,
        held_channels(limits.controls),
        duration,
        "the cruise",
    )
