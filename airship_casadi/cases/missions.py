"""Missions at altitude: level cruise, station keeping and a climb to a ceiling, in the standard
atmosphere, as tracking tasks (:class:`~airship_casadi.control.task.TrackingTask`) the
controllers fly by name (:data:`airship_casadi.cases.tasks.TASKS`).

Every mission flies the AS500 of the paper (:func:`mission_params`) in the International
Standard Atmosphere (``isa_offset`` for a hot or cold day) with its envelope's pressure height
``pressure_height`` (default :data:`MISSION_PRESSURE_HEIGHT`, 1500 m: below it the ballonets keep
the net lift, ``docs/model.md``, "The envelope rule"); the free controls are T_main and delta_e
within the named problems' bounds (T_main in [0, 25] N, delta_e within ±30 deg) and the rate
limits of :data:`~airship_casadi.control.defaults.DEFAULT_RATES`; the start is the frozen-fuel
trim at the mission's altitude with a full tank (the density there in buoyancy, dynamic
pressure and added mass). Each builder takes ``(controls, duration)`` and the mission's options
by keyword (``docs/control.md``, "Missions"; their ranges in the builders' ``options``,
:class:`~airship_casadi.cases.tasks.TaskOption`).

* :func:`level_cruise_task` (``level-cruise``) — hold ``altitude`` (default 1000 m, ±5 m) and
  ``airspeed`` (20 m/s) through the fuel burn, the pitch free within ±0.5 deg of the start's.
* :func:`station_keeping_task` (``station-keeping``) — hold the point 0 north, 0 east at
  ``altitude`` (default 50 m) within ``radius`` (10 m) heading into a boundary-layer wind
  (:class:`~airship_casadi.wind.fields.BoundaryLayer`, power law: ``wind_speed`` 5 m/s at
  ``reference_height`` 10 m, exponent 1/7, from the north), flying at the wind's speed there. The
  wind is the task's own (:attr:`MissionTask.wind`): :func:`in_mission_wind` adds it to any
  condition (calm, the paper's gust, turbulence, a field); the predictive controllers know it
  (the task's :attr:`~airship_casadi.control.task.TrackingTask.forecast`; ``forecast=0``: they
  predict calm air), not the gusts or turbulence on top of it. With ``hold_position=1`` the
  LQRs hold the north position (with its integral) instead of the airspeed, so they come back
  to the point after a gust; :mod:`airship_casadi.cases.station_bound` computes how close any
  controller can stay.
* :func:`climb_task` (``climb``) — from the steady climb at ``start_altitude`` climb at
  ``climb_rate`` to ``ceiling`` (below the pressure height), then hold it; the rate must be one
  the envelope allows (:class:`~airship_casadi.cases.envelope.EnvelopeRule`).

The AS500 has no ballonets; the envelope rule is evaluated with the ballonets of the example
airship ``as500_ballonets`` (:mod:`airship_casadi.cases.envelope`: the same airship with two
ballonets of 1.5 m^3, valves of 0.03 kg/s and blowers of 0.02 kg/s each), while the flight
itself is the AS500's (neutral buoyancy below the pressure height; the ballonet air's mass and
its moment are not states of the AS500 model). The missions as optimal-control problems are in
:mod:`airship_casadi.cases.mission_problems`.

Examples
--------
>>> task = level_cruise_task(duration=100.0)
>>> round(task.start_altitude), round(task.start_airspeed, 2), task.hold
(1000, 20.0, ('altitude', 'airspeed'))
>>> round(float(task.model.derived(task.x0, task.u0)["air_density"]), 4)  # ISA at 1000 m
1.1117
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from ..atmosphere import MAX_OFFSET, AtmosphereSpec
from ..control.actuators import ActuatorLimits
from ..control.conditions import Condition
from ..control.defaults import DEFAULT_RATES
from ..control.task import Channel, Reference, TrackingTask
from ..errors import InputError
from ..ocp.bounds import planning_bounds
from ..params import AirshipParams
from ..trajectory import Trajectory
from ..wind.fields import BoundaryLayer, WindField
from .cruise import CRUISE_DURATION
from .envelope import EnvelopeRule, mission_envelope
from .level_flight import LEVEL_CONTROLS, LEVEL_PITCH_WEIGHT, level_flight_task, level_start
from .problems import THRUST_HEADROOM, TILT_LIMIT, normal_model
from .tasks import TaskOption

__all__ = [
    "MissionTask",
    "MissionCondition",
    "Ramp",
    "mission_params",
    "level_cruise_task",
    "station_keeping_task",
    "climb_task",
    "in_mission_wind",
    "station_wind",
    "station_distance",
    "mission_bounds",
    "MISSION_CONTROLS",
    "MISSION_DURATION",
    "MISSION_PRESSURE_HEIGHT",
    "LEVEL_CRUISE_PITCH_BAND",
    "LEVEL_CRUISE_ALTITUDE_BAND",
    "CLIMB_ALTITUDE_BAND",
]

_DEG = math.pi / 180.0
#: The free controls of every mission.
MISSION_CONTROLS: tuple[str, ...] = LEVEL_CONTROLS
#: Default length of a mission (s): as the cruise, about half the tank at 20 N.
MISSION_DURATION = CRUISE_DURATION
#: Default pressure height of the missions' envelope (m): the gas fills it at 1500 m.
MISSION_PRESSURE_HEIGHT = 1500.0
#: Band of the level cruise's pitch around the start's (rad): ±0.5 deg.
LEVEL_CRUISE_PITCH_BAND = 0.5 * _DEG
#: Band of the level cruise's altitude (m).
LEVEL_CRUISE_ALTITUDE_BAND = 5.0
#: Band of the climb's altitude around its reference (m).
CLIMB_ALTITUDE_BAND = 5.0
_FREE_PITCH_SCALE = 5.0 * _DEG  # the NMPC's soft pull on a pitch without band


def _atmosphere_options() -> dict[str, TaskOption]:
    """The options every mission takes: the day and the envelope's pressure height."""
    return {
        "isa_offset": TaskOption(
            0.0, -MAX_OFFSET, MAX_OFFSET, "K", "temperature offset of the day"
        ),
        "pressure_height": TaskOption(
            MISSION_PRESSURE_HEIGHT, 0.0, 20000.0, "m", "altitude where the gas fills the envelope"
        ),
    }


# ----------------------------------------------------------------------------- the airship
def mission_params(
    isa_offset: float = 0.0, pressure_height: float = MISSION_PRESSURE_HEIGHT
) -> AirshipParams:
    """The AS500 of the paper in the standard atmosphere of the day ``isa_offset`` (K) with the
    envelope's pressure height ``pressure_height`` (m)."""
    spec = AtmosphereSpec("isa", isa_offset=isa_offset, pressure_height=pressure_height)
    return AirshipParams.as500().replace(atmosphere=spec)


def mission_bounds(params: AirshipParams, altitude=None) -> dict[str, tuple[float, float]]:
    """The missions' bounds: the named problems' planning bounds of ``params`` (T_main in
    [0, 25] N, delta_e and gamma within ±30 deg for the AS500), with ``altitude`` (m, low and
    high, optional) as the altitude band of a plan."""
    return planning_bounds(
        params, thrust_headroom=THRUST_HEADROOM, tilt_limit=TILT_LIMIT, altitude=altitude
    )


# ----------------------------------------------------------------------------- references
@dataclass(frozen=True)
class Ramp(Reference):
    """A reference that moves at ``rate`` until the time ``end`` (s) and stays there:
    ``r(t) = value + rate * min(t, end)``; its operating points are those of the rate (the
    climb's).

    Parameters
    ----------
    value, rate : float
        As :class:`~airship_casadi.control.task.Reference`.
    end : float
        When the rate stops (s, > 0).

    Examples
    --------
    >>> Ramp(20.0, 2.0, 10.0)([0.0, 5.0, 100.0]).tolist()
    [20.0, 30.0, 40.0]
    """

    end: float = math.inf

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.end > 0:
            raise InputError(f"a ramp's end (s) must be > 0, got {self.end!r}")

    def __call__(self, t) -> np.ndarray:
        return self.value + self.rate * np.minimum(np.asarray(t, dtype=float), self.end)


# ----------------------------------------------------------------------------- tasks
@dataclass(frozen=True, eq=False)
class MissionTask(TrackingTask):
    """A mission: a :class:`~airship_casadi.control.task.TrackingTask` with its own wind and the
    options it was built with.

    Parameters
    ----------
    model, x0, u0, controls, limits, channels, hold, duration, name, forecast : see TrackingTask
        As for :class:`~airship_casadi.control.task.TrackingTask` (``forecast``: the wind the
        predictive controllers know).
    wind : WindField, optional
        The mission's ambient wind (NED, m/s; None: calm), added to every condition it is
        flown in (:func:`in_mission_wind`).
    options : mapping name -> float
        The mission's options (SI).
    """

    wind: WindField | None = None
    options: Mapping[str, float] = field(default_factory=dict)

    def describe(self) -> dict:
        """The task in JSON-ready numbers, with its options and wind."""
        out = {**super().describe(), "options": dict(self.options)}
        if self.wind is not None:
            out["wind"] = {"type": type(self.wind).__name__, "params": self.wind.params().tolist()}
        return out


def _mission(task: TrackingTask, wind=None, options=None, **changes) -> MissionTask:
    """``task`` as a :class:`MissionTask` (with ``changes`` to its fields)."""
    fields = {f.name: getattr(task, f.name) for f in dataclasses.fields(TrackingTask)}
    return MissionTask(**{**fields, **changes}, wind=wind, options=dict(options or {}))


def _options(mission: str, spec: Mapping[str, TaskOption], given: Mapping) -> dict[str, float]:
    unknown = sorted(set(given) - set(spec))
    if unknown:
        raise InputError(f"{mission}: unknown option(s) {unknown}; choose among {sorted(spec)}")
    return {k: o.check(mission, k, given[k]) if k in given else o.default for k, o in spec.items()}


def _controls(mission: str, controls) -> None:
    if tuple(controls) != MISSION_CONTROLS:
        raise InputError(
            f"{mission} frees {list(MISSION_CONTROLS)}, got {list(controls)} (no --gamma)"
        )


def _mission_inputs(
    mission: str, spec: Mapping[str, TaskOption], controls, given: Mapping
) -> tuple[dict[str, float], AirshipParams]:
    """A mission builder's checked controls and options, and its airship in the atmosphere
    they give."""
    _controls(mission, controls)
    o = _options(mission, spec, given)
    return o, mission_params(o["isa_offset"], o["pressure_height"])


def _check_envelope(
    mission: str, params: AirshipParams, low: float, envelope: EnvelopeRule | None = None
) -> None:
    """The pressure height must be one the ballonets (of ``envelope``, default the missions')
    can give at the lowest altitude ``low`` (m) flown below it."""
    atm = params.atmosphere.build(params.air_density)
    hp = params.atmosphere.pressure_height
    if hp <= low:
        return  # at or above the pressure height throughout: no ballonet air needed
    top = (envelope or mission_envelope()).highest_pressure_height(atm, low)
    if hp > top:
        raise InputError(
            f"{mission} option pressure_height (m) must lie in [0, {top:.0f}] (the ballonets "
            f"full at {low:g} m give at most {top:.0f} m), got {hp:g}"
        )


def level_cruise_task(
    controls: Sequence[str] = MISSION_CONTROLS, duration: float = MISSION_DURATION, **options
) -> MissionTask:
    """Level cruise at ``altitude`` and ``airspeed`` through the fuel burn (module docstring).

    From the level trim at the altitude with a full tank, hold the altitude (band ±5 m,
    :data:`LEVEL_CRUISE_ALTITUDE_BAND`) and the airspeed (scale 0.5 m/s); the pitch is free within
    ±0.5 deg of the start's (:data:`LEVEL_CRUISE_PITCH_BAND`; weight 0.1 in the NMPC's cost).

    Parameters
    ----------
    controls : sequence of str
        The free controls: :data:`MISSION_CONTROLS`.
    duration : float
        Length of the flight (s).
    **options : float
        ``altitude`` (m), ``airspeed`` (m/s), ``isa_offset`` (K), ``pressure_height`` (m);
        ranges in ``level_cruise_task.options``.

    Returns
    -------
    MissionTask
    """
    o, params = _mission_inputs("level-cruise", level_cruise_task.options, controls, options)
    _check_envelope("level-cruise", params, o["altitude"])
    task = level_flight_task(
        o["airspeed"],
        duration,
        normal_model(params),
        o["altitude"],
        pitch_band=LEVEL_CRUISE_PITCH_BAND,
        bounds=_control_bounds(params),
        name=f"level cruise at {o['altitude']:g} m",
    )
    altitude = dataclasses.replace(task.channels["altitude"], band=LEVEL_CRUISE_ALTITUDE_BAND)
    return _mission(task, options=o, channels={**task.channels, "altitude": altitude})


level_cruise_task.options = {
    "altitude": TaskOption(1000.0, 0.0, 3000.0, "m", "altitude to hold"),
    "airspeed": TaskOption(20.0, 8.0, 25.0, "m/s", "airspeed to hold"),
    **_atmosphere_options(),
}


def _control_bounds(params: AirshipParams) -> dict[str, tuple[float, float]]:
    b = mission_bounds(params)
    return {c: b[c] for c in MISSION_CONTROLS}


def station_wind(o: Mapping[str, float]) -> BoundaryLayer:
    """The boundary-layer wind of the station-keeping options ``o``: ``wind_speed`` (m/s) at
    ``reference_height`` (m), power law of ``exponent``, blowing from the north (towards the
    azimuth pi)."""
    return BoundaryLayer(
        o["wind_speed"], o["reference_height"], direction=math.pi, exponent=o["exponent"]
    )


def station_keeping_task(
    controls: Sequence[str] = MISSION_CONTROLS, duration: float = MISSION_DURATION, **options
) -> MissionTask:
    """Hold a point in a boundary-layer wind (module docstring).

    From the level trim at the station's altitude at the airspeed of the wind there, heading
    north into it (ground speed 0, at the point), hold the altitude (held, band ``radius``) and
    the airspeed of the mean wind (held, scale 0.5 m/s: in the mean wind that is ground speed 0)
    and the north position (band ``radius``: the NMPC tracks it at the radius as its scale; the
    LQR's design states have no position); the east position is measured (band ``radius``), the
    pitch is free (weight 0.1 at a 5 deg scale in the NMPC). With ``hold_position=1`` the held
    channels are the altitude and the north position instead: the LQRs' design states include
    the north position x (scale ``radius``) and they integrate its error (scale ``radius`` times
    100 s), the operating points are the trims at the start's airspeed over the point, and the
    airspeed is free (still tracked by the NMPC). :func:`station_distance` is the distance from
    the point.

    Parameters
    ----------
    controls : sequence of str
        The free controls: :data:`MISSION_CONTROLS`.
    duration : float
        Length of the flight (s).
    **options : float
        ``altitude`` (m), ``radius`` (m), ``wind_speed`` (m/s), ``reference_height`` (m),
        ``exponent``, ``forecast`` (1 or 0), ``hold_position`` (0 or 1), ``thrust_rate`` (N/s,
        the main thrust's rate limit; default the missions' 0.5), ``isa_offset`` (K),
        ``pressure_height`` (m); ranges in ``station_keeping_task.options``.

    Returns
    -------
    MissionTask
    """
    o, params = _mission_inputs("station-keeping", station_keeping_task.options, controls, options)
    _check_envelope("station-keeping", params, o["altitude"])
    wind = station_wind(o)
    W = float(np.linalg.norm(wind([0.0, 0.0, -o["altitude"]], 0.0)[0]))
    task = level_flight_task(
        W,
        duration,
        normal_model(params),
        o["altitude"],
        bounds=_control_bounds(params),
        name=f"station keeping at {o['altitude']:g} m in {o['wind_speed']:g} m/s wind",
    )
    for flag in ("forecast", "hold_position"):
        if o[flag] not in (0.0, 1.0):
            raise InputError(f"station-keeping option {flag} must be 0 or 1, got {o[flag]:g}")
    r = o["radius"]
    ch = task.channels
    channels = {
        "pitch": Channel(
            "theta", ch["pitch"].reference, scale=_FREE_PITCH_SCALE, weight=LEVEL_PITCH_WEIGHT
        ),
        "altitude": dataclasses.replace(ch["altitude"], band=r),
        "airspeed": ch["airspeed"],
        "north": Channel("x", Reference(0.0), band=r),
        "east": Channel("y", Reference(0.0), band=r, tracked=False),
    }
    forecast = wind if o["forecast"] else None
    hold = ("altitude", "north") if o["hold_position"] else task.hold
    limits = ActuatorLimits(
        task.limits.controls, task.limits.bounds, {**task.limits.rates, "T_main": o["thrust_rate"]}
    )
    return _mission(task, wind, o, channels=channels, forecast=forecast, hold=hold, limits=limits)


station_keeping_task.options = {
    "altitude": TaskOption(50.0, 10.0, 1000.0, "m", "altitude of the point"),
    "radius": TaskOption(10.0, 0.1, 1000.0, "m", "acceptance radius"),
    "wind_speed": TaskOption(5.0, 1.0, 10.0, "m/s", "mean wind at the reference height"),
    "reference_height": TaskOption(10.0, 1.0, 1000.0, "m", "reference height of the wind"),
    "exponent": TaskOption(1.0 / 7.0, 0.0, 0.5, "", "power-law exponent of the wind profile"),
    "forecast": TaskOption(1.0, 0.0, 1.0, "", "1: the predictive controllers know the wind"),
    "hold_position": TaskOption(
        0.0, 0.0, 1.0, "", "1: the LQRs hold the north position (else the airspeed)"
    ),
    "thrust_rate": TaskOption(
        DEFAULT_RATES["T_main"], 0.01, 100.0, "N/s", "rate limit of the main thrust"
    ),
    **_atmosphere_options(),
}


def station_distance(task: TrackingTask, traj: Trajectory) -> np.ndarray:
    """Distance (m) of the flight ``traj`` from the station of the station-keeping ``task`` at
    every sample: the norm of the north, east and altitude errors."""
    e = task.errors(traj)
    return np.sqrt(e["north"] ** 2 + e["east"] ** 2 + e["altitude"] ** 2)


def climb_task(
    controls: Sequence[str] = MISSION_CONTROLS,
    duration: float = MISSION_DURATION,
    envelope: EnvelopeRule | None = None,
    **options,
) -> MissionTask:
    """Climb to a ceiling at a rate the envelope allows, then hold it (module docstring).

    From the steady climb at ``climb_rate`` at ``start_altitude`` (full tank), follow the
    altitude ``h(t) = start_altitude + climb_rate min(t, t_c)`` up to ``ceiling`` (reached at
    ``t_c``; band ±5 m, :data:`CLIMB_ALTITUDE_BAND`) at ``airspeed`` (held, scale 0.5 m/s); the
    pitch is free (it changes by the climb's path angle at the ceiling; weight 0.1 at a 5 deg
    scale in the NMPC). The ceiling must lie below the pressure height, the pressure height be
    one the ballonets give at the start, and the climb rate at most the valves' limit over the
    climb (:meth:`~airship_casadi.cases.envelope.EnvelopeRule.max_climb_rate`).

    Parameters
    ----------
    controls : sequence of str
        The free controls: :data:`MISSION_CONTROLS`.
    duration : float
        Length of the flight (s).
    envelope : EnvelopeRule, optional
        The envelope's ballonets (default:
        :func:`~airship_casadi.cases.envelope.mission_envelope`).
    **options : float
        ``start_altitude``, ``ceiling`` (m), ``climb_rate``, ``airspeed`` (m/s), ``isa_offset``
        (K), ``pressure_height`` (m); ranges in ``climb_task.options``.

    Returns
    -------
    MissionTask
    """
    o, params = _mission_inputs("climb", climb_task.options, controls, options)
    h0, ceiling, rate = o["start_altitude"], o["ceiling"], o["climb_rate"]
    hp = o["pressure_height"]
    if not h0 < ceiling < hp:
        raise InputError(
            f"climb option ceiling (m) must lie in ({h0:g}, {hp:g}) (above start_altitude, below "
            f"pressure_height), got {ceiling:g}"
        )
    envelope = envelope or mission_envelope()
    _check_envelope("climb", params, h0, envelope)
    atm = params.atmosphere.build(params.air_density)
    limit = envelope.max_climb_rate(atm, h0, ceiling)
    if rate > limit:
        raise InputError(
            f"climb option climb_rate (m/s) must lie in (0, {limit:.3g}] (what the ballonets' "
            f"valves allow between {h0:g} and {ceiling:g} m), got {rate:g}"
        )
    model = normal_model(params)
    task = level_flight_task(
        o["airspeed"],
        duration,
        model,
        h0,
        bounds=_control_bounds(params),
        name=f"climb to {ceiling:g} m at {rate:g} m/s",
    )
    x0, u0 = level_start(model, task.limits, o["airspeed"], h0, climb_rate=rate)
    theta0 = float(x0[model.index("theta")])
    channels = {
        "pitch": Channel(
            "theta", Reference(theta0), scale=_FREE_PITCH_SCALE, weight=LEVEL_PITCH_WEIGHT
        ),
        "altitude": Channel(
            "altitude", Ramp(h0, rate, (ceiling - h0) / rate), band=CLIMB_ALTITUDE_BAND
        ),
        "airspeed": task.channels["airspeed"],
    }
    return _mission(task, None, {**o, "max_climb_rate": limit}, x0=x0, u0=u0, channels=channels)


climb_task.options = {
    "start_altitude": TaskOption(20.0, 0.0, 3000.0, "m", "altitude of the start"),
    "ceiling": TaskOption(1000.0, 0.0, 5000.0, "m", "altitude to climb to and hold"),
    "climb_rate": TaskOption(2.0, 0.01, 10.0, "m/s", "rate of climb"),
    "airspeed": TaskOption(20.0, 8.0, 25.0, "m/s", "airspeed to hold"),
    **_atmosphere_options(),
}


# ----------------------------------------------------------------------------- the wind
@dataclass(frozen=True)
class MissionCondition(Condition):
    """A :class:`~airship_casadi.control.conditions.Condition` with a mission's ambient wind
    added: the plant meets ``ambient`` plus the condition's own wind (calm: the ambient alone).

    Parameters
    ----------
    kind, w20, gust, field, name, scales, altitudes : see Condition
        The condition flown on top of the ambient wind.
    ambient : WindField
        The mission's wind (NED, m/s).
    """

    ambient: WindField | None = None

    def wind(self, altitude: float, airspeed: float, seed: int = 0):
        """The ambient wind plus the condition's.

        Parameters
        ----------
        altitude, airspeed, seed : float, float, int
            As :meth:`~airship_casadi.control.conditions.Condition.wind` (m, m/s, realisation).
        """
        own = super().wind(altitude, airspeed, seed)
        return self.ambient if own is None else self.ambient + own

    @property
    def key(self) -> str:
        return f"mission-wind+{super().key}" if self.kind != "calm" else "mission-wind"

    @property
    def label(self) -> str:
        what = "the mission's wind"
        return what if self.kind == "calm" else f"{what} + {super().label}"

    def describe(self) -> dict:
        return {**super().describe(), "ambient": type(self.ambient).__name__}


def in_mission_wind(task: TrackingTask, condition: Condition) -> Condition:
    """``condition`` with the ambient wind of ``task`` (a :class:`MissionTask` with a wind)
    added; any other task's condition unchanged."""
    wind = getattr(task, "wind", None)
    if wind is None or isinstance(condition, MissionCondition):
        return condition
    return MissionCondition(
        **{f.name: getattr(condition, f.name) for f in fields(condition)}, ambient=wind
    )
