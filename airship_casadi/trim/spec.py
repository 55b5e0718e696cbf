"""What a trim asks for: ``TrimSpec`` (targets, fuel state, free/fixed controls and their bounds).

A trim is a *quasi-steady* flight condition: the body velocities and rates (u, v, w, p, q, r)
are constant and the roll and pitch angles are constant, with the fuel masses held at the given
values. Targets are optional; each one given adds one equation:

* ``airspeed`` V_a (m/s): ``|U| = V_a`` (U: velocity of the CV relative to the air, body axes);
* ``flight_path_angle`` (rad, climb > 0): the air-path angle, sin(gamma_a) = -(R_BI^T U)_z / V_a;
* ``sideslip`` beta (rad): beta = atan2(v, sqrt(u^2 + w^2)), as ``model.outputs``;
* ``turn_rate`` (rad/s): psi_dot = turn_rate (a steady turn about the NED z axis);
  ``sideslip=0`` together with ``turn_rate`` is the coordinated turn.

Controls not listed in ``free`` are fixed at ``controls[name]`` (default 0). Free controls are
bounded by ``bounds`` (defaults in :data:`DEFAULT_BOUNDS`); a trim never leaves its bounds.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..layout import CONTROL_NAMES
from ..validation import finite

__all__ = ["TrimSpec", "DEFAULT_BOUNDS", "TARGET_NAMES", "MAX_ATTITUDE"]

_DEG = math.pi / 180.0

#: Default bounds of each control (SI: N, rad). T_main <= 20 N: the paper's "full thrust"
#: (burn rate 9.563e-6 kg/(N s) empties the 1.97 kg tank in 10300 s at 20 N, Sec. VI.A).
DEFAULT_BOUNDS: dict[str, tuple[float, float]] = {
    "T_main": (0.0, 20.0),
    "T_tail": (-5.0, 5.0),
    "gamma": (-90 * _DEG, 90 * _DEG),
    "delta_e": (-30 * _DEG, 30 * _DEG),
    "delta_r": (-30 * _DEG, 30 * _DEG),
}

#: Target names, in the order their equations enter the trim problem.
TARGET_NAMES: tuple[str, ...] = ("airspeed", "flight_path_angle", "sideslip", "turn_rate")

#: Largest ``|phi|``, ``|theta|`` a trim may have (rad): keeps clear of the ZYX Euler singularity.
MAX_ATTITUDE = 85 * _DEG


@dataclass(frozen=True)
class TrimSpec:
    """A trim request (SI units, radians; see the module docstring for the equations).

    Parameters
    ----------
    fuel_fraction : float
        Fuel in every tank as a fraction of its capacity, in [0, 1] (1 = full).
    airspeed, flight_path_angle, sideslip, turn_rate : float or None
        Targets (m/s, rad, rad, rad/s); ``None`` leaves that quantity free.
    free : tuple of control names
        Controls the trim may choose, within ``bounds``; the others are fixed.
    controls : mapping name -> value
        Values of the fixed controls (N or rad; default 0) and the initial guess of free ones.
    bounds : mapping name -> (lo, hi)
        Bounds of free controls, overriding :data:`DEFAULT_BOUNDS`.
    wind : (Wx, Wy, Wz)
        Steady wind, NED (m/s). Not allowed together with a turn (it would not be steady).
    heading : float
        Yaw angle psi of the reported state (rad); matters only with wind.
    altitude : float
        Altitude of the reported state (m); the dynamics do not depend on it.
    """

    fuel_fraction: float = 1.0
    airspeed: float | None = None
    flight_path_angle: float | None = None
    sideslip: float | None = None
    turn_rate: float | None = None
    free: tuple[str, ...] = ()
    controls: Mapping[str, float] = field(default_factory=dict)
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    wind: tuple[float, float, float] = (0.0, 0.0, 0.0)
    heading: float = 0.0
    altitude: float = 20.0

    def __post_init__(self) -> None:
        ff = finite("fuel_fraction", self.fuel_fraction, "fraction of capacity")
        if not 0.0 <= ff <= 1.0:
            raise ParameterError(f"fuel_fraction must lie in [0, 1], got {ff}")
        object.__setattr__(self, "fuel_fraction", ff)
        units = {
            "airspeed": "m/s",
            "flight_path_angle": "rad",
            "sideslip": "rad",
            "turn_rate": "rad/s",
        }
        for name in TARGET_NAMES:
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, finite(name, value, units[name]))
        if self.airspeed is not None and self.airspeed < 0:
            raise ParameterError(f"airspeed must be >= 0 m/s, got {self.airspeed}")
        if self.airspeed == 0.0 and (
            self.flight_path_angle is not None or self.sideslip is not None
        ):
            raise ParameterError(
                "flight_path_angle and sideslip are undefined at airspeed 0; leave them None"
            )
        for name in ("flight_path_angle", "sideslip"):
            value = getattr(self, name)
            if value is not None and abs(value) > MAX_ATTITUDE:
                raise ParameterError(
                    f"{name} must lie within +-{math.degrees(MAX_ATTITUDE):g} deg "
                    f"(+-{MAX_ATTITUDE:.4f} rad), got {math.degrees(value):g} deg"
                )

        free = tuple(self.free)
        unknown = sorted(set(free) - set(CONTROL_NAMES))
        if unknown:
            raise ParameterError(
                f"unknown free control(s) {unknown}; controls are {list(CONTROL_NAMES)}"
            )
        if len(set(free)) != len(free):
            raise ParameterError(f"free controls must not repeat, got {list(free)}")
        object.__setattr__(self, "free", tuple(n for n in CONTROL_NAMES if n in free))

        controls = dict(self.controls)
        unknown = sorted(set(controls) - set(CONTROL_NAMES))
        if unknown:
            raise ParameterError(
                f"unknown control(s) {unknown}; controls are {list(CONTROL_NAMES)}"
            )
        object.__setattr__(
            self, "controls", {n: finite(f"controls[{n!r}]", v, "SI") for n, v in controls.items()}
        )

        bounds = dict(self.bounds)
        unknown = sorted(set(bounds) - set(CONTROL_NAMES))
        if unknown:
            raise ParameterError(f"unknown bound(s) {unknown}; controls are {list(CONTROL_NAMES)}")
        checked = {}
        for n, b in bounds.items():
            try:
                lo, hi = b
            except (TypeError, ValueError):
                raise ParameterError(f"bounds[{n!r}] must be a pair (lo, hi), got {b!r}") from None
            lo = float(lo)
            hi = float(hi)
            if math.isnan(lo) or math.isnan(hi) or lo > hi:
                raise ParameterError(f"bounds[{n!r}] must satisfy lo <= hi, got ({lo}, {hi})")
            checked[n] = (lo, hi)
        object.__setattr__(self, "bounds", checked)
        fixed = sorted(n for n in checked if n not in free)
        if fixed:
            raise ParameterError(
                f"bounds given for control(s) {fixed} that are not free (free: {list(free)}): a "
                "bound applies to a free control only; add them to free"
            )
        for n in free:
            lo, hi = self.bound(n)
            guess = self.controls.get(n)
            if guess is not None and not lo <= guess <= hi:
                raise ParameterError(
                    f"initial value of free control {n} = {guess} is outside its bounds [{lo}, "
                    f"{hi}]"
                )

        wind = tuple(finite(f"wind[{i}]", w, "m/s") for i, w in enumerate(self.wind))
        if len(wind) != 3:
            raise ParameterError(f"wind must be (Wx, Wy, Wz) in m/s (NED), got {len(wind)} values")
        object.__setattr__(self, "wind", wind)
        if self.turn_rate not in (None, 0.0) and any(wind):
            raise ParameterError(
                "a turn in a steady wind is not a steady state: set wind to 0 or turn_rate to "
                "None/0"
            )
        object.__setattr__(self, "heading", finite("heading", self.heading, "rad"))
        object.__setattr__(self, "altitude", finite("altitude", self.altitude, "m"))

    # ------------------------------------------------------------------ structure and numbers
    @property
    def targets(self) -> tuple[str, ...]:
        """Names of the targets that are set (in :data:`TARGET_NAMES` order)."""
        return tuple(n for n in TARGET_NAMES if getattr(self, n) is not None)

    @property
    def structure(self) -> tuple:
        """What shapes the trim problem (one solver per structure; the numbers are parameters)."""
        return (self.free, self.targets, self.airspeed == 0.0)

    def bound(self, name: str) -> tuple[float, float]:
        """Bounds of control ``name`` (SI)."""
        return self.bounds.get(name, DEFAULT_BOUNDS[name])

    def control_vector(self) -> np.ndarray:
        """Fixed control values (and initial guesses of free ones), in ``CONTROL_NAMES`` order."""
        return np.array([self.controls.get(n, 0.0) for n in CONTROL_NAMES])

    def target_vector(self) -> np.ndarray:
        """Target values in ``TARGET_NAMES`` order (0 where unset)."""
        return np.array([getattr(self, n) or 0.0 for n in TARGET_NAMES])

    def fuel_masses(self, capacities) -> np.ndarray:
        """Fuel masses (kg) for tank capacities ``capacities`` (kg)."""
        return self.fuel_fraction * np.asarray(capacities, dtype=float)

    def with_fuel_fraction(self, fuel_fraction: float) -> TrimSpec:
        """The same request at ``fuel_fraction`` (fraction of capacity, in [0, 1])."""
        return dataclasses.replace(self, fuel_fraction=fuel_fraction)

    def describe(self) -> str:
        """One line naming the request, with angles in degrees, for messages."""
        parts = [f"fuel fraction {self.fuel_fraction:g}"]
        if self.airspeed is not None:
            parts.append(f"airspeed {self.airspeed:g} m/s")
        if self.flight_path_angle is not None:
            parts.append(f"flight-path angle {math.degrees(self.flight_path_angle):g} deg")
        if self.sideslip is not None:
            parts.append(f"sideslip {math.degrees(self.sideslip):g} deg")
        if self.turn_rate is not None:
            parts.append(f"turn rate {math.degrees(self.turn_rate):g} deg/s")
        parts.append(f"free controls {list(self.free) or 'none'}")
        return ", ".join(parts)
