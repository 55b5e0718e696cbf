"""The full 6-DOF flight: level flight through the burn with the heading or the ground track held.

The tasks here are level flight through the fuel burn
(:func:`~airship_casadi.cases.level_flight.level_flight_task`: altitude and airspeed held with
T_main and delta_e) flown in all axes: the rudder delta_r and the tail thrust T_tail are free as
well (:data:`FULL_CONTROLS`), so the generic LQRs (:mod:`airship_casadi.control.lqr`) design on
the coupled 6-DOF linearisation (the lateral states phi, psi, v, p, r join the design states) and
integrate two lateral errors besides the altitude and the airspeed:

* ``heading`` — :func:`heading_hold_task`: the heading psi (reference 0: north, band ±2 deg,
  :data:`HEADING_BAND`) and the sideslip velocity v (reference 0, scale 0.5 m/s): the airship
  points north and, in a crosswind, drifts with it;
* ``track`` — :func:`track_hold_task`: the ground track along north (the east position y,
  reference 0, band ±10 m, :data:`CROSS_TRACK_BAND`) and the sideslip velocity: in a crosswind the
  airship turns into the wind (crabs) and keeps its track; the heading is measured, not held.

Rudder and tail propeller both push sideways at the tail, so their effects on the sway force and
the yaw moment are nearly parallel: holding a zero sideslip as well as the heading or the track
asks them for nearly opposite moves, which is why the sideslip integral is faster (scale
:data:`SIDESLIP_INTEGRAL`: 0.5 m/s over 10 s; over 100 s its closed-loop pole was at 0.992 per
10 s sample) than the altitude, airspeed and heading integrals (over 100 s); the cross-track
integral is over 30 s (:data:`CROSS_TRACK_INTEGRAL`).

The channels, with the level flight's pitch (free within ±1 deg), altitude, airspeed and north:
``heading`` (psi), ``cross_track`` (y), ``sideslip`` (v) and ``roll`` (phi, measured with the scale
:data:`ROLL_SCALE`; no band: the roll is not controlled, the airship's pendulum stability holds
it). The channel not held (the cross track of the heading hold, the heading of the track hold)
and the roll have weight 0 in the NMPC's cost: measured, not requested. Every operating point is
the straight-flight trim at the fuel fraction (no turn, zero sideslip, the held heading;
:mod:`airship_casadi.control.operating_points`).

The named tasks (:data:`~airship_casadi.cases.tasks.TASKS`):

* ``heading-hold`` — the AS500, heading held;
* ``crosswind-track`` — the AS500, ground track held (a crosswind from ``--wind-field``);
* ``uneven-burn`` — the twin-engine airship (``AirshipParams.example("as500_twin")``) with the
  port engine burning :data:`UNEVEN_BURN_FACTOR` times its fuel per newton
  (:func:`~airship_casadi.cases.asymmetric_burn.feeding_faster`): the port tank drains first and
  the CM moves to starboard (12 mm in 5000 s), heading held. The gain schedule is on the
  total fuel fraction and its trims are symmetric: the lateral CM offset is a disturbance the
  integrals hold.

Examples
--------
>>> task = heading_hold_task(duration=100.0)
>>> task.controls, task.hold
(('T_main', 'T_tail', 'delta_e', 'delta_r'), ('altitude', 'airspeed', 'heading', 'sideslip'))
"""

from __future__ import annotations

import dataclasses
import math

from ..control.actuators import ActuatorLimits
from ..control.task import Channel, Reference, TrackingTask
from ..errors import InputError
from ..params import AirshipParams
from .asymmetric_burn import feeding_faster
from .cruise import CRUISE_DURATION
from .level_flight import LEVEL_AIRSPEED, LEVEL_CONTROLS, level_flight_task
from .problems import START_ALTITUDE, normal_model

__all__ = [
    "full_flight_task",
    "heading_hold_task",
    "track_hold_task",
    "uneven_burn_task",
    "uneven_burn_params",
    "heading_hold",
    "crosswind_track",
    "uneven_burn",
    "FULL_CONTROLS",
    "HOLDS",
    "HEADING_BAND",
    "CROSS_TRACK_BAND",
    "CROSS_TRACK_INTEGRAL",
    "SIDESLIP_SCALE",
    "SIDESLIP_INTEGRAL",
    "ROLL_SCALE",
    "UNEVEN_BURN_ENGINE",
    "UNEVEN_BURN_FACTOR",
]

#: The free controls: the level flight's and the lateral ones (rudder, tail thrust).
FULL_CONTROLS: tuple[str, ...] = ("T_main", "T_tail", "delta_e", "delta_r")
#: What a full-flight task holds besides altitude and airspeed: ``heading`` or ``track``.
HOLDS: tuple[str, ...] = ("heading", "track")
#: Band of the heading error (rad): ±2 deg.
HEADING_BAND = math.radians(2.0)
#: Band of the cross-track error (m).
CROSS_TRACK_BAND = 10.0
#: The LQR's scale of the cross-track integral (m s): the band over 30 s (over 100 s the track
#: came back into its band about 370 s after a 3 m/s crosswind step instead of 140 s, measured).
CROSS_TRACK_INTEGRAL = CROSS_TRACK_BAND * 30.0
#: Scale of the sideslip velocity (m/s).
SIDESLIP_SCALE = 0.5
#: The LQR's scale of the sideslip integral (m): 0.5 m/s over 10 s.
SIDESLIP_INTEGRAL = SIDESLIP_SCALE * 10.0
#: Scale of the roll angle in the metrics (rad): 2 deg.
ROLL_SCALE = math.radians(2.0)
#: The engine of the twin that burns faster in ``uneven-burn``, and by how much.
UNEVEN_BURN_ENGINE = "port"
UNEVEN_BURN_FACTOR = 2.0


def full_flight_task(
    hold: str = "heading",
    params: AirshipParams | None = None,
    duration: float = CRUISE_DURATION,
    airspeed: float = LEVEL_AIRSPEED,
    altitude: float = START_ALTITUDE,
    name: str | None = None,
) -> TrackingTask:
    """Level flight of ``params`` through the burn in all axes, holding the heading or the
    ground track (module docstring).

    Parameters
    ----------
    hold : str
        ``"heading"`` (psi held at 0, north) or ``"track"`` (the east position held at 0: a
        ground track along north).
    params : AirshipParams, optional
        The airship (default the AS500).
    duration : float
        Length of the flight (s), default 5000 s.
    airspeed : float
        Airspeed to hold (m/s).
    altitude : float
        Altitude to hold (m).
    name : str, optional
        The task's name (default ``"heading hold"`` or ``"track hold"``).

    Returns
    -------
    TrackingTask
        Free controls :data:`FULL_CONTROLS` within the airship's ranges; held channels
        altitude, airspeed, heading or cross_track, and sideslip.
    """
    if hold not in HOLDS:
        raise InputError(f"hold must be one of {list(HOLDS)}, got {hold!r}")
    base = level_flight_task(airspeed, duration, normal_model(params), altitude)
    lateral = "heading" if hold == "heading" else "cross_track"
    channels = {
        **base.channels,
        "heading": Channel(
            "psi",
            Reference(0.0),
            band=HEADING_BAND if hold == "heading" else None,
            scale=HEADING_BAND,
            weight=float(hold == "heading"),
        ),
        "cross_track": Channel(
            "y",
            Reference(0.0),
            band=CROSS_TRACK_BAND if hold == "track" else None,
            scale=CROSS_TRACK_BAND,
            weight=float(hold == "track"),
            integral_scale=CROSS_TRACK_INTEGRAL,
        ),
        "sideslip": Channel(
            "v", Reference(0.0), scale=SIDESLIP_SCALE, integral_scale=SIDESLIP_INTEGRAL
        ),
        "roll": Channel("phi", Reference(0.0), scale=ROLL_SCALE, weight=0.0),
    }
    return dataclasses.replace(
        base,
        controls=FULL_CONTROLS,
        limits=ActuatorLimits.of(base.model.params, FULL_CONTROLS),
        channels=channels,
        hold=("altitude", "airspeed", lateral, "sideslip"),
        name=name or f"{hold} hold",
    )


def heading_hold_task(duration: float = CRUISE_DURATION) -> TrackingTask:
    """:func:`full_flight_task` of the AS500 holding the heading, for ``duration`` seconds."""
    return full_flight_task("heading", duration=duration)


def track_hold_task(duration: float = CRUISE_DURATION) -> TrackingTask:
    """:func:`full_flight_task` of the AS500 holding the ground track, for ``duration``
    seconds."""
    return full_flight_task("track", duration=duration)


def uneven_burn_params(
    engine: str = UNEVEN_BURN_ENGINE, factor: float = UNEVEN_BURN_FACTOR
) -> AirshipParams:
    """The twin-engine airship with ``engine`` burning ``factor`` times its fuel per newton."""
    return feeding_faster(AirshipParams.example("as500_twin"), engine, factor)


def uneven_burn_task(duration: float = CRUISE_DURATION) -> TrackingTask:
    """:func:`full_flight_task` of :func:`uneven_burn_params` holding the heading, for
    ``duration`` seconds."""
    return full_flight_task(
        "heading", uneven_burn_params(), duration, name="uneven burn, heading hold"
    )


def _registry_builder(build):
    """The task registry's builder ``(controls, duration)`` of ``build(duration)``: the
    ``controls`` given must be :data:`~airship_casadi.cases.level_flight.LEVEL_CONTROLS` (the
    lateral controls are the task's own)."""

    def builder(controls=LEVEL_CONTROLS, duration: float = CRUISE_DURATION) -> TrackingTask:
        if tuple(controls) != LEVEL_CONTROLS:
            raise InputError(
                f"the full-flight tasks free {list(FULL_CONTROLS)}, got the longitudinal "
                f"{list(controls)} (no --gamma)"
            )
        return build(duration)

    builder.__doc__ = (
        f"The registry's builder of :func:`{build.__name__}` (``controls``: the longitudinal "
        "T_main and delta_e, to which the task adds T_tail and delta_r; ``duration`` in s)."
    )
    return builder


#: The builders of the task registry (:data:`~airship_casadi.cases.tasks.TASKS`).
heading_hold = _registry_builder(heading_hold_task)
crosswind_track = _registry_builder(track_hold_task)
uneven_burn = _registry_builder(uneven_burn_task)
