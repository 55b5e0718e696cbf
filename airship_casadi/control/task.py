"""The flight-control task: follow a reference over named channels while fuel burns.

A :class:`TrackingTask` is everything a controller is given and measured on:

* the plant — a burning :class:`~airship_casadi.model.AirshipModel` — and its start ``(x0, u0)``;
* the free controls (the others are held at ``u0``) and their actuator limits
  (:class:`~.actuators.ActuatorLimits`: every controller flies with the same);
* the error channels (:class:`Channel`, by name): each one a quantity of the flight — a state by its
  layout name (``theta``, ``x``, …) or one of the measured outputs :data:`MEASURED` (``altitude``
  = −z, ``airspeed`` = ``|v|``) — with its reference r(t) (:class:`Reference`: a constant or a
  constant rate), its acceptance band (SI, rad; optional) and its scales in the controllers' costs;
* the channels that must vanish in steady state (``hold``: one per free control; the LQR integrates
  them, its operating points hold them);
* the duration;
* optionally a wind ``forecast``: the wind the predictive controllers (NMPC, RTI) predict the
  flight in — e.g. a mission's mean wind (default none: they predict calm air). It is what the
  controllers know, not what the plant meets: that is the condition's
  (:class:`~.conditions.Condition`).

The errors of a flight are ``channel − r(t)`` (:meth:`TrackingTask.errors`); it is *within the
band* when every banded channel stays within its band. The named tasks (the paper's cruise, level
flight through the burn) are built in :mod:`airship_casadi.cases`.

Examples
--------
>>> import math
>>> from airship_casadi.model import AirshipModel
>>> from airship_casadi.params import AirshipParams
>>> model = AirshipModel(AirshipParams.as500(), time_varying_mass=True)
>>> x0 = model.hover_state(altitude=20.0)
>>> u0 = model.layout.control.vector(T_main=0.0)
>>> task = TrackingTask(
...     model,
...     x0,
...     u0,
...     ("T_main", "delta_e"),
...     ActuatorLimits(("T_main", "delta_e"), {"T_main": (0, 25), "delta_e": (-0.5, 0.5)}),
...     {
...         "altitude": Channel("altitude", Reference(20.0), band=5.0),
...         "pitch": Channel("theta", Reference(0.0), band=math.radians(2)),
...     },
...     hold=("altitude", "pitch"),
...     duration=100.0,
... )
>>> task.error_units
{'altitude': 'm', 'pitch': 'rad'}
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import InputError
from ..layout import unit
from ..model import AirshipModel
from ..trajectory import Trajectory
from ..validation import finite, nonnegative, positive
from ..wind.fields import WindField
from ..wind.profiles import WindProfile
from .actuators import ActuatorLimits

__all__ = [
    "TrackingTask",
    "Channel",
    "Reference",
    "MEASURED",
    "INTEGRAL_TIME",
    "channel_value",
]

#: Channels measured from the state besides the states themselves: altitude = −z (m) and
#: airspeed = ``|v|`` (m/s, the body velocity's norm: the controller does not know the wind).
MEASURED: tuple[str, ...] = ("altitude", "airspeed")
#: Default time (s) over which an error integral reaches its channel's scale: the LQR's integral
#: scale is ``scale * INTEGRAL_TIME``.
INTEGRAL_TIME = 100.0


@dataclass(frozen=True)
class Reference:
    """The reference ``r(t) = value + rate * t`` of a channel (its unit, per s).

    Parameters
    ----------
    value : float
        The reference at t = 0.
    rate : float
        Its constant rate (unit/s); 0 for a constant reference.

    Examples
    --------
    >>> Reference(20.0, 0.5)([0.0, 10.0]).tolist()
    [20.0, 25.0]
    """

    value: float
    rate: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", finite("reference value", self.value))
        object.__setattr__(self, "rate", finite("reference rate", self.rate))

    def __call__(self, t) -> np.ndarray:
        """The reference at the times ``t`` (s)."""
        return self.value + self.rate * np.asarray(t, dtype=float)

    @property
    def constant(self) -> bool:
        """Whether the reference does not change in time."""
        return self.rate == 0.0


@dataclass(frozen=True)
class Channel:
    """One error channel of a :class:`TrackingTask` (SI units, rad).

    Parameters
    ----------
    channel : str
        What is measured: a state name (``theta``, ``x`` …) or one of :data:`MEASURED`.
    reference : Reference, float or callable
        Its reference r(t): a :class:`Reference`, a constant, or any function of time (s) — the
        LQR's operating points need a :class:`Reference`.
    band : float, optional
        Acceptance band: ``|error| <= band`` throughout (the channel's unit).
    scale : float, optional
        The error that costs 1 in the controllers' costs (default ``band``).
    weight : float
        Weight of the channel in the NMPC's cost (>= 0; 0: measured and banded, not tracked by
        the NMPC — e.g. a pitch left free within its band).
    integral_scale : float, optional
        The LQR's scale of the error integral (unit s; default ``scale * INTEGRAL_TIME``).
    tracked : bool
        Whether the controllers track it (the NMPC's cost; the max and RMS metrics); an untracked
        channel is measured by its final error only.
    """

    channel: str
    reference: Reference | float | Callable = 0.0
    band: float | None = None
    scale: float | None = None
    weight: float = 1.0
    integral_scale: float | None = None
    tracked: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.channel, str) or not self.channel:
            raise InputError(f"a channel must be a state name or one of {list(MEASURED)}")
        if not isinstance(self.reference, Reference) and not callable(self.reference):
            object.__setattr__(self, "reference", Reference(self.reference))
        if self.band is not None:
            object.__setattr__(self, "band", positive(f"band of {self.channel}", self.band))
        scale = (
            self.band if self.scale is None else positive(f"scale of {self.channel}", self.scale)
        )
        if self.tracked and scale is None:
            raise InputError(f"the tracked channel {self.channel} needs a band or a scale")
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "weight", nonnegative(f"weight of {self.channel}", self.weight))
        if self.integral_scale is not None:
            value = positive(f"integral scale of {self.channel}", self.integral_scale)
            object.__setattr__(self, "integral_scale", value)

    def reference_at(self, t) -> np.ndarray:
        """The reference at the times ``t`` (s)."""
        return np.asarray(self.reference(np.asarray(t, dtype=float)), dtype=float)

    @property
    def lqr_integral_scale(self) -> float:
        """The LQR's scale of this channel's error integral (unit s)."""
        if self.integral_scale is not None:
            return self.integral_scale
        if self.scale is None:
            raise InputError(f"the channel {self.channel} has no scale for its integral")
        return self.scale * INTEGRAL_TIME


def channel_value(model: AirshipModel, channel: str, x: np.ndarray) -> float:
    """The channel ``channel`` (a state name or one of :data:`MEASURED`) of the state ``x`` of
    ``model`` (SI, rad)."""
    if channel == "altitude":
        return -x[model.index("z")]
    if channel == "airspeed":
        return float(np.linalg.norm(x[model.layout.state.indices("velocity")]))
    return x[model.index(channel)]


@dataclass(frozen=True, eq=False)
class TrackingTask:
    """Follow the references of ``channels`` from ``(x0, u0)`` for ``duration`` seconds with the
    free ``controls`` (see the module docstring).

    Parameters
    ----------
    model : AirshipModel
        The plant, with fuel burning (``time_varying_mass=True``).
    x0 : numpy.ndarray
        Start state (``model.state_names``; SI, rad).
    u0 : numpy.ndarray
        Start controls (N, rad); the controls not in ``controls`` stay at these values.
    controls : tuple of str
        The free controls (sorted into the model's control order).
    limits : ActuatorLimits
        Bounds and rate limits of the free controls.
    channels : mapping name -> Channel
        The error channels, by the names of the errors and the metrics.
    hold : tuple of str
        The channels (names of ``channels``) that vanish in steady state, one per free control.
    duration : float
        Length of the flight (s).
    name : str
        What the task is, for titles and tables.
    forecast : WindField or WindProfile, optional
        The wind the predictive controllers predict with (NED, m/s; default None: calm air).
    """

    model: AirshipModel
    x0: np.ndarray
    u0: np.ndarray
    controls: tuple[str, ...]
    limits: ActuatorLimits
    channels: Mapping[str, Channel]
    hold: tuple[str, ...]
    duration: float
    name: str = "tracking task"
    forecast: WindField | WindProfile | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.model, AirshipModel) or not self.model.time_varying_mass:
            raise InputError("the task's model must be an AirshipModel with burning fuel")
        object.__setattr__(self, "x0", self.model.check_state(self.x0))
        object.__setattr__(self, "u0", self.model.check_control(self.u0))
        controls = tuple(self.controls)
        names = self.model.control_names
        if not controls or not set(controls) <= set(names) or len(set(controls)) != len(controls):
            raise InputError(
                f"controls must be distinct control names among {list(names)}, got {list(controls)}"
            )
        controls = tuple(c for c in names if c in controls)
        object.__setattr__(self, "controls", controls)
        object.__setattr__(self, "duration", positive("duration", self.duration, "s"))
        if not isinstance(self.limits, ActuatorLimits) or tuple(self.limits.controls) != controls:
            given = getattr(self.limits, "controls", self.limits)
            raise InputError(f"limits must be ActuatorLimits of {list(controls)}, got {given}")
        if not self.limits.contains(self.free_part(self.u0), self.free_part(self.u0), 1.0):
            raise InputError("the start controls u0 lie outside the actuator bounds")
        channels = dict(self.channels)
        if not channels or not all(isinstance(c, Channel) for c in channels.values()):
            raise InputError("channels must map error names to Channel objects (one at least)")
        known = set(self.model.state_names) | set(MEASURED)
        unknown = sorted(c.channel for c in channels.values() if c.channel not in known)
        if unknown:
            raise InputError(f"channels {unknown} are neither states nor among {list(MEASURED)}")
        object.__setattr__(self, "channels", channels)
        hold = tuple(self.hold)
        if not set(hold) <= set(channels) or len(set(hold)) != len(hold):
            raise InputError(
                f"hold must name distinct channels among {list(channels)}, got {list(hold)}"
            )
        object.__setattr__(self, "hold", hold)
        if self.forecast is not None and not isinstance(self.forecast, (WindField, WindProfile)):
            raise InputError(
                "forecast must be a WindField or a WindProfile (airship_casadi.wind) or None, "
                f"got {type(self.forecast).__name__}"
            )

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

    # ------------------------------------------------------------------ the start
    @cached_property
    def start_airspeed(self) -> float:
        """Airspeed of the start (m/s)."""
        return float(self.model.derived(self.x0, self.u0)["airspeed"])

    @property
    def start_altitude(self) -> float:
        """Altitude of the start (m)."""
        return float(-self.x0[self.model.index("z")])

    @cached_property
    def fuel_capacity(self) -> float:
        """Total fuel capacity (kg)."""
        return float(np.sum(self.model.params.capacities()))

    def fuel_fraction(self, x) -> float:
        """Fuel fraction (total fuel over total capacity) of the state ``x``."""
        fuel = np.asarray(x, dtype=float)[self.model.layout.state.slice("fuel")]
        return float(np.sum(fuel) / self.fuel_capacity)

    # ------------------------------------------------------------------ the errors
    @property
    def error_units(self) -> dict[str, str]:
        """The SI unit of each error channel, by name."""
        return {name: unit(c.channel) for name, c in self.channels.items()}

    def channel_on(self, quantity: str) -> str | None:
        """The name of the first error channel measuring ``quantity`` (``None`` if none)."""
        return next((n for n, c in self.channels.items() if c.channel == quantity), None)

    def errors(self, traj: Trajectory) -> dict[str, np.ndarray]:
        """The errors of the flight ``traj`` from the references, by channel name, one per
        sample (the channels' units)."""
        return {name: traj[c.channel] - c.reference_at(traj.t) for name, c in self.channels.items()}

    def error_at(self, name: str, t: float, x: np.ndarray) -> float:
        """The error of the channel ``name`` at time ``t`` (s) for the state ``x``."""
        c = self.channels[name]
        return channel_value(self.model, c.channel, x) - float(c.reference_at(t))

    def within_band(self, errors: Mapping[str, np.ndarray]) -> bool:
        """Whether every banded channel of ``errors`` (as :meth:`errors`) stays within its
        band."""
        return all(
            np.abs(errors[name]).max() <= c.band
            for name, c in self.channels.items()
            if c.band is not None
        )

    # ------------------------------------------------------------------ samples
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
        """
        ts = self.sample_time(ts)
        return (
            _whole("duration", self.duration, ts),
            _whole("ts", ts, positive("output_step", output_step, "s")),
        )

    def with_duration(self, duration: float) -> TrackingTask:
        """The same task flown for ``duration`` seconds."""
        return dataclasses.replace(self, duration=duration)

    def describe(self) -> dict:
        """The task in JSON-ready numbers (SI, with the angles also in degrees)."""
        channels = {}
        for name, c in self.channels.items():
            entry: dict = {"channel": c.channel, "unit": unit(c.channel)}
            if isinstance(c.reference, Reference):
                entry["reference"] = c.reference.value
                entry["reference_rate"] = c.reference.rate
            if c.band is not None:
                entry["band"] = c.band
                if unit(c.channel) == "rad":
                    entry["band_deg"] = math.degrees(c.band)
            channels[name] = entry
        return {
            "task": self.name,
            "controls": list(self.controls),
            "duration_s": self.duration,
            "start_airspeed_m_s": self.start_airspeed,
            "start_altitude_m": self.start_altitude,
            "channels": channels,
            "hold": list(self.hold),
            "bounds": {c: list(b) for c, b in self.limits.bounds.items()},
            "rate_limits": dict(self.limits.rates),
            "forecast": None if self.forecast is None else type(self.forecast).__name__,
        }


def _whole(name: str, value: float, step: float) -> int:
    n = round(value / step)
    if n < 1 or not math.isclose(n * step, value, rel_tol=1e-9):
        raise InputError(f"{name} ({value:g} s) must be a whole number >= 1 of {step:g} s")
    return n
