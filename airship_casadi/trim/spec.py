"""What a trim asks for: ``TrimSpec`` (targets, masses, free/fixed controls and their bounds).

A trim is a *quasi-steady* flight condition: the body velocities and rates (u, v, w, p, q, r)
are constant and the roll and pitch angles are constant, with the masses (fuel in each tank, air
in each ballonet) held. Targets are optional; each one given adds one equation:

* ``airspeed`` V_a (m/s): ``|U| = V_a`` (U: velocity of the CV relative to the air, body axes);
* ``flight_path_angle`` (rad, climb > 0): the air-path angle, sin(gamma_a) = -(R_BI^T U)_z / V_a;
* ``sideslip`` beta (rad): beta = atan2(v, sqrt(u^2 + w^2)), as ``model.outputs``;
* ``turn_rate`` (rad/s): psi_dot = turn_rate (a steady turn about the NED z axis);
  ``sideslip=0`` together with ``turn_rate`` is the coordinated turn;
* ``total_fuel`` (kg): the fuel masses add up to it (with free fuel masses: the fuel may be
  distributed over the tanks, not added).

The masses are given (``masses`` by state name, kg; otherwise ``fuel_fraction`` of each tank's
capacity and ``air_fraction`` of each ballonet's, or its nominal fill) or *free*: a mass state
named in ``free`` is chosen by the trim within its bounds (default ``[0, capacity]``), as close
as it can to its given value. Controls not listed in ``free`` are fixed at ``controls[name]``
(default 0); free ones are bounded by ``bounds`` (defaults: the airship's ranges,
:meth:`~airship_casadi.params.AirshipParams.channel_bounds` — its control limits and its
flow ranges); a trim never leaves its bounds.

Names are those of a layout: ``layout`` (default
:data:`~airship_casadi.layout.STANDARD_LAYOUT`: the standard controls, one tank) or, bound by
:meth:`TrimSpec.bind` — the :class:`~airship_casadi.trim.Trimmer` does it — the airship's own
(``model.layout``), with its pumps, blowers, valves, tanks and ballonets.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..layout import STANDARD_LAYOUT, SystemLayout
from ..params import ControlLimits
from ..validation import finite, vector

__all__ = ["TrimSpec", "TARGET_NAMES", "MAX_ATTITUDE"]

_DEG = math.pi / 180.0
#: The standard controls' limits of an airship that does not say otherwise (the bound of a spec
#: not yet bound to an airship).
_STANDARD_BOUNDS = ControlLimits().bounds()

#: Target names, in the order their equations enter the trim problem.
TARGET_NAMES: tuple[str, ...] = (
    "airspeed",
    "flight_path_angle",
    "sideslip",
    "turn_rate",
    "total_fuel",
)
_TARGET_UNITS = {
    "airspeed": "m/s",
    "flight_path_angle": "rad",
    "sideslip": "rad",
    "turn_rate": "rad/s",
    "total_fuel": "kg",
}

#: Largest ``|phi|``, ``|theta|`` a trim may have (rad): keeps clear of the ZYX Euler singularity.
MAX_ATTITUDE = 85 * _DEG


@dataclass(frozen=True)
class TrimSpec:
    """A trim request (SI units, radians; see the module docstring for the equations).

    Parameters
    ----------
    fuel_fraction : float
        Fuel in every tank not named in ``masses``, as a fraction of its capacity, in [0, 1]
        (1 = full).
    airspeed, flight_path_angle, sideslip, turn_rate : float or None
        Targets (m/s, rad, rad, rad/s); ``None`` leaves that quantity free.
    free : tuple of names
        Controls and mass states (``m_fuel_j``, ``m_air_b``) the trim may choose, within
        ``bounds``; the others are fixed.
    controls : mapping name -> value
        Values of the fixed controls (N, rad, kg/s; default 0) and the initial guess of free ones.
    bounds : mapping name -> (lo, hi)
        Bounds of free controls and masses, overriding the airship's (and ``[0,
        capacity]`` for masses, the flow ranges for mass flows).
    wind : (Wx, Wy, Wz)
        Steady wind, NED (m/s). Not allowed together with a turn (it would not be steady).
    wind_gradient : 3x3 nested sequence
        Gradient of the steady wind at the trim point, ``[i][j] = ∂W_i/∂p_j`` (NED, 1/s); used
        by a model with the hull-gradient term (``AirshipModel(..., hull_gradient=True)``).
        Default zero.
    heading : float
        Yaw angle psi of the reported state (rad); matters only with wind.
    altitude : float
        Altitude of the reported state (m); the dynamics do not depend on it.
    masses : mapping name -> kg
        Masses of single tanks or ballonets by state name (kg, >= 0): the held value, or for a
        free one the value it stays closest to (and starts from).
    air_fraction : float or None
        Air in every ballonet not named in ``masses``, as a fraction of its capacity, in [0, 1];
        ``None``: the airship's nominal fill (``Ballonet.air``).
    total_fuel : float or None
        Target (kg, >= 0): the sum of the fuel masses; needs a free fuel mass.
    layout : SystemLayout
        The layouts the names refer to (default the standard one; :meth:`bind`).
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
    wind_gradient: tuple = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    heading: float = 0.0
    altitude: float = 20.0
    masses: Mapping[str, float] = field(default_factory=dict)
    air_fraction: float | None = None
    total_fuel: float | None = None
    layout: SystemLayout = field(default=STANDARD_LAYOUT, repr=False)

    def __post_init__(self) -> None:
        ff = finite("fuel_fraction", self.fuel_fraction, "fraction of capacity")
        if not 0.0 <= ff <= 1.0:
            raise InputError(f"fuel_fraction must lie in [0, 1], got {ff}")
        object.__setattr__(self, "fuel_fraction", ff)
        if self.air_fraction is not None:
            af = finite("air_fraction", self.air_fraction, "fraction of capacity")
            if not 0.0 <= af <= 1.0:
                raise InputError(f"air_fraction must lie in [0, 1], got {af}")
            object.__setattr__(self, "air_fraction", af)
        for name in TARGET_NAMES:
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, finite(name, value, _TARGET_UNITS[name]))
        if self.airspeed is not None and self.airspeed < 0:
            raise InputError(f"airspeed must be >= 0 m/s, got {self.airspeed}")
        if self.total_fuel is not None and self.total_fuel < 0:
            raise InputError(f"total_fuel must be >= 0 kg, got {self.total_fuel}")
        if self.airspeed == 0.0 and (
            self.flight_path_angle is not None or self.sideslip is not None
        ):
            raise InputError(
                "flight_path_angle and sideslip are undefined at airspeed 0; leave them None"
            )
        for name in ("flight_path_angle", "sideslip"):
            value = getattr(self, name)
            if value is not None and abs(value) > MAX_ATTITUDE:
                raise InputError(
                    f"{name} must lie within +-{math.degrees(MAX_ATTITUDE):g} deg "
                    f"(+-{MAX_ATTITUDE:.4f} rad), got {math.degrees(value):g} deg"
                )
        if not isinstance(self.layout, SystemLayout):
            raise InputError(f"layout must be a SystemLayout, got {type(self.layout).__name__}")
        control_names = self.layout.control.names
        mass_names = self.layout.state.group("mass")
        names = f"controls are {list(control_names)}, masses are {list(mass_names)}"

        free = tuple(self.free)
        unknown = sorted(set(free) - set(control_names) - set(mass_names))
        if unknown:
            raise InputError(f"unknown free control(s) or mass(es) {unknown}; {names}")
        if len(set(free)) != len(free):
            raise InputError(f"free controls must not repeat, got {list(free)}")
        object.__setattr__(self, "free", tuple(n for n in control_names + mass_names if n in free))

        controls = dict(self.controls)
        unknown = sorted(set(controls) - set(control_names))
        if unknown:
            raise InputError(f"unknown control(s) {unknown}; controls are {list(control_names)}")
        object.__setattr__(
            self, "controls", {n: finite(f"controls[{n!r}]", v, "SI") for n, v in controls.items()}
        )
        masses = dict(self.masses)
        unknown = sorted(set(masses) - set(mass_names))
        if unknown:
            raise InputError(
                f"unknown mass(es) {unknown}; the tanks and ballonets are {list(mass_names)}"
            )
        checked_masses = {}
        for n, v in masses.items():
            checked_masses[n] = finite(f"masses[{n!r}]", v, "kg")
            if checked_masses[n] < 0:
                raise InputError(f"masses[{n!r}] must be >= 0 kg, got {v}")
        object.__setattr__(self, "masses", checked_masses)
        if self.total_fuel is not None and not set(free) & set(self.layout.state.group("fuel")):
            raise InputError(
                "total_fuel needs a free fuel mass (name one of "
                f"{list(self.layout.state.group('fuel'))} in free)"
            )

        bounds = dict(self.bounds)
        unknown = sorted(set(bounds) - set(control_names) - set(mass_names))
        if unknown:
            raise InputError(f"unknown bound(s) {unknown}; {names}")
        checked = {}
        for n, b in bounds.items():
            try:
                lo, hi = b
            except (TypeError, ValueError):
                raise InputError(f"bounds[{n!r}] must be a pair (lo, hi), got {b!r}") from None
            lo = float(lo)
            hi = float(hi)
            if math.isnan(lo) or math.isnan(hi) or lo > hi:
                raise InputError(f"bounds[{n!r}] must satisfy lo <= hi, got ({lo}, {hi})")
            checked[n] = (lo, hi)
        object.__setattr__(self, "bounds", checked)
        fixed = sorted(n for n in checked if n not in free)
        if fixed:
            raise InputError(
                f"bounds given for control(s) {fixed} that are not free (free: {list(free)}): a "
                "bound applies to a free control only; add them to free"
            )
        for n in free:
            guess = self.controls.get(n, self.masses.get(n))
            if guess is None or (n not in self.bounds and n not in _STANDARD_BOUNDS):
                continue  # default bounds of masses and mass flows are the airship's
            lo, hi = self.bound(n)
            if not lo <= guess <= hi:
                raise InputError(
                    f"initial value of free control {n} = {guess} is outside its bounds [{lo}, "
                    f"{hi}]"
                )

        wind = tuple(finite(f"wind[{i}]", w, "m/s") for i, w in enumerate(self.wind))
        if len(wind) != 3:
            raise InputError(f"wind must be (Wx, Wy, Wz) in m/s (NED), got {len(wind)} values")
        object.__setattr__(self, "wind", wind)
        try:
            rows = [vector(f"wind_gradient[{i}]", r, 3) for i, r in enumerate(self.wind_gradient)]
        except TypeError:
            rows = []
        if len(rows) != 3:
            raise InputError(
                f"wind_gradient must be a 3x3 list of numbers (1/s), got {self.wind_gradient!r}"
            )
        object.__setattr__(self, "wind_gradient", tuple(tuple(map(float, r)) for r in rows))
        if self.turn_rate not in (None, 0.0) and any(wind):
            raise InputError(
                "a turn in a steady wind is not a steady state: set wind to 0 or turn_rate to "
                "None/0"
            )
        object.__setattr__(self, "heading", finite("heading", self.heading, "rad"))
        object.__setattr__(self, "altitude", finite("altitude", self.altitude, "m"))

    def bind(self, layout: SystemLayout) -> TrimSpec:
        """The same request on the layouts ``layout`` (e.g. ``model.layout``), its names checked
        against them; ``self`` if it already is."""
        return self if layout == self.layout else dataclasses.replace(self, layout=layout)

    # ------------------------------------------------------------------ structure and numbers
    @property
    def targets(self) -> tuple[str, ...]:
        """Names of the targets that are set (in :data:`TARGET_NAMES` order)."""
        return tuple(n for n in TARGET_NAMES if getattr(self, n) is not None)

    @property
    def structure(self) -> tuple:
        """What shapes the trim problem (one solver per structure; the numbers are parameters)."""
        return (self.free, self.targets, self.airspeed == 0.0)

    def bound(
        self, name: str, defaults: Mapping[str, tuple[float, float]] | None = None
    ) -> tuple[float, float]:
        """Bounds of the control or mass ``name`` (SI): ``bounds[name]``, else ``defaults[name]``
        (the airship's ``channel_bounds()``), else the standard controls' default limits
        (:class:`~airship_casadi.params.ControlLimits`)."""
        if name in self.bounds:
            return self.bounds[name]
        if defaults is not None and name in defaults:
            return defaults[name]
        return _STANDARD_BOUNDS[name]

    def control_vector(self) -> np.ndarray:
        """Fixed control values (and initial guesses of free ones), in the order of
        ``layout.control``."""
        return np.array([self.controls.get(n, 0.0) for n in self.layout.control.names])

    def target_vector(self) -> np.ndarray:
        """Target values in ``TARGET_NAMES`` order (0 where unset)."""
        return np.array([getattr(self, n) or 0.0 for n in TARGET_NAMES])

    def fuel_masses(self, capacities) -> np.ndarray:
        """Fuel masses (kg) of the tanks of capacities ``capacities`` (kg): ``masses`` where
        named, ``fuel_fraction`` of the capacity otherwise."""
        names = self.layout.state.group("fuel")
        caps = np.asarray(capacities, dtype=float).ravel()
        if len(names) != caps.size:
            raise InputError(
                f"{caps.size} tank capacities for a layout of {len(names)} tanks: bind the spec "
                "to the airship's layout first (TrimSpec.bind)"
            )
        return np.array([self.masses.get(n, self.fuel_fraction * c) for n, c in zip(names, caps)])

    def air_masses(self, capacities, nominal) -> np.ndarray:
        """Air masses (kg) of the ballonets of capacities ``capacities`` and nominal fills
        ``nominal`` (kg): ``masses`` where named, else ``air_fraction`` of the capacity, else the
        nominal fill."""
        names = self.layout.state.group("air")
        return np.array(
            [
                self.masses.get(n, a if self.air_fraction is None else self.air_fraction * c)
                for n, c, a in zip(names, capacities, nominal)
            ]
        )

    def with_fuel_fraction(self, fuel_fraction: float) -> TrimSpec:
        """The same request at ``fuel_fraction`` (fraction of capacity, in [0, 1])."""
        return dataclasses.replace(self, fuel_fraction=fuel_fraction)

    def describe(self) -> str:
        """One line naming the request, with angles in degrees, for messages."""
        parts = [f"fuel fraction {self.fuel_fraction:g}"]
        if self.air_fraction is not None:
            parts.append(f"air fraction {self.air_fraction:g}")
        parts += [f"{n} {v:g} kg" for n, v in self.masses.items()]
        if self.total_fuel is not None:
            parts.append(f"total fuel {self.total_fuel:g} kg")
        if self.airspeed is not None:
            parts.append(f"airspeed {self.airspeed:g} m/s")
        if self.flight_path_angle is not None:
            parts.append(f"flight-path angle {math.degrees(self.flight_path_angle):g} deg")
        if self.sideslip is not None:
            parts.append(f"sideslip {math.degrees(self.sideslip):g} deg")
        if self.turn_rate is not None:
            parts.append(f"turn rate {math.degrees(self.turn_rate):g} deg/s")
        parts.append(f"free {list(self.free) or 'none'}")
        return ", ".join(parts)
