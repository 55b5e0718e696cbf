"""Level flight through the fuel burn: a tracking task the paper does not have.

:func:`level_flight_task` starts from the frozen-fuel *level* trim of the full tank at
``airspeed`` (default 20 m/s: T_main 19.38 N, delta_e −12.69 deg, theta 0.95 deg, at 20 m) on
the burning model and asks a controller to hold that altitude and that airspeed for ``duration``
seconds while the fuel burns (about half the tank in 5000 s). The pitch is left free within a band
of ±:data:`LEVEL_PITCH_BAND` around the start's: as the CM moves, the level trim pitches up (about
0.5 deg at 40 % fuel), and the elevator and the thrust must move to hold the altitude.

It is a :class:`~airship_casadi.control.task.TrackingTask` with the channels

* ``altitude`` − h_0 (m, constant reference, band ±5 m: :data:`LEVEL_ALTITUDE_BAND`), held;
* ``airspeed`` − V_0 (m/s, scale 0.5 m/s), held;
* ``pitch`` − theta_0 (rad, band ±1 deg): free within the band — not held in steady state, and in
  the NMPC's cost only with weight 0.1 at the band as its scale (:data:`LEVEL_PITCH_WEIGHT`; a
  soft pull to the start's pitch that damps the predicted motion: without it the NMPC let the
  pitch swing by 4.6 deg and the altitude by 4.1 m over 5000 s, measured);
* ``north`` − V_0 t (m, measured at the end only).

The free controls are T_main and delta_e, within the airship's own ranges
(:meth:`~airship_casadi.control.actuators.ActuatorLimits.of`: the AS500's T_main up to its rated
20 N, delta_e within ±30 deg). Its operating points (the trims that hold it along the
fuel burn, :mod:`airship_casadi.control.operating_points`) are level trims at V_0: each a thrust
and an elevator for the fuel fraction, no search.

Examples
--------
>>> task = level_flight_task(duration=100.0)
>>> round(task.start_airspeed, 2), task.hold, task.channels["altitude"].reference.rate
(20.0, ('altitude', 'airspeed'), 0.0)
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from ..control.actuators import ActuatorLimits
from ..control.task import Channel, Reference, TrackingTask
from ..errors import InputError
from ..model import AirshipModel
from ..trim import Trimmer, TrimSpec
from ..validation import positive
from .cruise import CRUISE_DURATION
from .problems import START_ALTITUDE, normal_model

__all__ = [
    "level_flight_task",
    "level_task",
    "level_start",
    "LEVEL_AIRSPEED",
    "LEVEL_PITCH_BAND",
    "LEVEL_ALTITUDE_BAND",
    "LEVEL_PITCH_WEIGHT",
    "LEVEL_CONTROLS",
]

#: Default airspeed of the level flight (m/s).
LEVEL_AIRSPEED = 20.0
#: Band of the free pitch around the start's (rad): ±1 deg.
LEVEL_PITCH_BAND = math.radians(1.0)
#: Weight of the pitch in the NMPC's cost (its scale: the band).
LEVEL_PITCH_WEIGHT = 0.1
#: Band of the altitude error (m).
LEVEL_ALTITUDE_BAND = 5.0
#: The free controls.
LEVEL_CONTROLS: tuple[str, ...] = ("T_main", "delta_e")
_AIRSPEED_SCALE = 0.5  # m/s


def level_start(
    model: AirshipModel,
    limits: ActuatorLimits,
    airspeed: float = LEVEL_AIRSPEED,
    altitude: float = START_ALTITUDE,
    climb_rate: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The level trim of ``model`` at ``airspeed`` (m/s) with its nominal masses (the AS500: a
    full tank), thrust and elevator free within ``limits``, placed at the origin at ``altitude``
    (m): ``(x0, u0)``; with ``climb_rate`` the steady climb at that rate instead.

    Parameters
    ----------
    model : AirshipModel
        The airship.
    limits : ActuatorLimits
        Bounds of the free controls.
    airspeed : float
        Airspeed (m/s, > 0).
    altitude : float
        Altitude (m).
    climb_rate : float
        Rate of climb ``V sin(gamma_a)`` (m/s, below ``airspeed`` in size; 0: level).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
    """
    airspeed = positive("airspeed", airspeed, "m/s")
    if not abs(climb_rate) < airspeed:
        raise InputError(
            f"climb_rate must lie within (-{airspeed:g}, {airspeed:g}) m/s (the airspeed), got "
            f"{climb_rate:g}"
        )
    lay, prm = model.layout, model.params
    nominal = dict(zip(lay.state.group("mass"), [*prm.nominal_fuel(), *prm.nominal_air()]))
    spec = TrimSpec(
        airspeed=airspeed,
        flight_path_angle=math.asin(climb_rate / airspeed),
        free=tuple(limits.controls),
        bounds=dict(limits.bounds),
        masses=nominal,
        altitude=float(altitude),
        layout=lay,
    )
    res = Trimmer(model).solve(spec)
    x0 = np.asarray(res.x, dtype=float).copy()
    x0[lay.state.indices("x", "y")] = 0.0
    x0[lay.state.index("z")] = -float(altitude)
    return x0, np.asarray(res.u, dtype=float)


def level_flight_task(
    airspeed: float = LEVEL_AIRSPEED,
    duration: float = CRUISE_DURATION,
    model: AirshipModel | None = None,
    altitude: float = START_ALTITUDE,
    *,
    pitch_band: float = LEVEL_PITCH_BAND,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    name: str = "level flight",
) -> TrackingTask:
    """Level flight at ``altitude`` and ``airspeed`` through the fuel burn (module docstring).

    Parameters
    ----------
    airspeed : float
        Airspeed to hold (m/s), default :data:`LEVEL_AIRSPEED`.
    duration : float
        Length of the flight (s), default 5000 s.
    model : AirshipModel, optional
        The burning plant (default :func:`~airship_casadi.cases.problems.normal_model`).
    altitude : float
        Altitude to hold (m), default 20 m.
    pitch_band : float
        Band of the free pitch around the start's (rad), default :data:`LEVEL_PITCH_BAND`.
    bounds : mapping name -> (lo, hi), optional
        Actuator bounds (N, rad) overriding the airship's own ranges.
    name : str
        The task's name.

    Returns
    -------
    TrackingTask
    """
    model = model or normal_model()
    limits = ActuatorLimits.of(model.params, LEVEL_CONTROLS, bounds)
    x0, u0 = level_start(model, limits, airspeed, altitude)
    theta0 = float(x0[model.index("theta")])
    V0 = float(model.derived(x0, u0)["airspeed"])
    channels = {
        "pitch": Channel("theta", Reference(theta0), band=pitch_band, weight=LEVEL_PITCH_WEIGHT),
        "altitude": Channel("altitude", Reference(float(altitude)), band=LEVEL_ALTITUDE_BAND),
        "airspeed": Channel("airspeed", Reference(V0), scale=_AIRSPEED_SCALE),
        "north": Channel("x", Reference(0.0, V0), tracked=False),
    }
    return TrackingTask(
        model,
        x0,
        u0,
        LEVEL_CONTROLS,
        limits,
        channels,
        ("altitude", "airspeed"),
        duration,
        name,
    )


def level_task(controls=LEVEL_CONTROLS, duration: float = CRUISE_DURATION) -> TrackingTask:
    """:func:`level_flight_task` at its defaults for ``duration`` seconds: the builder of the
    task registry (:data:`airship_casadi.cases.tasks.TASKS`), whose ``controls`` must be
    :data:`LEVEL_CONTROLS`.

    Parameters
    ----------
    controls : sequence of str
        The free controls: T_main and delta_e.
    duration : float
        Length of the flight (s).

    Returns
    -------
    TrackingTask
    """
    if tuple(controls) != LEVEL_CONTROLS:
        raise InputError(
            f"level flight frees {list(LEVEL_CONTROLS)}, got {list(controls)} (no --gamma)"
        )
    return level_flight_task(duration=duration)
