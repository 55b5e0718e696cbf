"""Airship parameters: ``AirshipParams`` and its parts, with validation and TOML I/O.

Readings of the paper's App. A (AIAA 2009-735) used by :meth:`AirshipParams.as500`:

* ``M = 18.375 kg`` is the rigid (empty) mass; one fuel tank of 1.97 kg capacity.
* ``rho_CM = [0, 0, 0.4032] m`` ("fueled c.m.") is the CM of the airship with the tank
  full; the rigid part's own CM follows from it:
  ``c = ((M + m_full) rho_CM - m_full rho_tank) / M``.
* The inertia matrix ``diag(3.5976, 138.8312, 138.8312) kg m^2`` is the rigid part's, about the CV.
* The tank is a rectangular box whose full-fuel CM is at (0.95, 0, 1.17) m; the fuel level
  stays flat in the body frame so the fuel CM rises as the tank drains. The paper gives no
  dimensions: footprint 0.20 m x 0.15 m and fuel density 720 kg/m^3 by default.
* The aerodynamic coefficients of Eq. (42) are dimensional (they already contain the reference
  area and length): with them, 20 N of thrust gives the ~20 m/s of the paper's Fig. 4.
  ``CZ2`` is not printed; we take ``CZ2 = CY2`` (axisymmetric hull), and ``CN_i = -CM_i``.
* Eq. (42) as printed makes the 20 m/s flight oscillate with growing amplitude; the default
  reading ``"figures"`` flips the sign of the moment coefficients, which reproduces the paper's
  figures (``AeroCoefficients.reading``; evidence in ``docs/sign_study.md``).
* The air density is 1.225 kg/m^3 (then ``rho V = 18.375 kg = M``).
* Added masses/inertias (Eqs. 25, 30) are stored as the matrices the paper prints inside
  ``-rho [...]``; together they form a symmetric 6x6 matrix (``M2 = A2^T``), which is checked.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from . import validation
from .errors import InputError, ParameterError
from .layout import family_name
from .mass_channels import Ballonet, TransferLine, check_channels
from .outputs import write_text

# The shared checks, raising ParameterError: every value they check here is an airship parameter
# (or a parameter file).
choice = partial(validation.choice, error=ParameterError)
finite = partial(validation.finite, error=ParameterError)
nonnegative = partial(validation.nonnegative, error=ParameterError)
positive = partial(validation.positive, error=ParameterError)
read_toml = partial(validation.read_toml, error=ParameterError)
vector = partial(validation.vector, error=ParameterError)

__all__ = [
    "AirshipParams",
    "FuelTank",
    "Engine",
    "TransferLine",
    "Ballonet",
    "AeroCoefficients",
    "AddedMass",
    "Buoyancy",
    "ControlLimits",
    "AERO_NAMES",
    "ENGINE_AXES",
    "THRUST_INPUTS",
    "BUOYANCY_MODES",
    "AERO_READINGS",
    "EXAMPLES",
    "FILE_DEFAULTS",
]


Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

AERO_NAMES: tuple[str, ...] = (
    "CX1",
    "CX2",
    "CY1",
    "CY2",
    "CY3",
    "CY4",
    "CZ1",
    "CZ2",
    "CZ3",
    "CZ4",
    "CL2",
    "CM1",
    "CM2",
    "CM3",
    "CM4",
    "CN1",
    "CN2",
    "CN3",
    "CN4",
)
ENGINE_AXES = ("tilt", "y")
THRUST_INPUTS = ("T_main", "T_tail")
BUOYANCY_MODES = ("neutral", "fixed_volume")
AERO_READINGS = ("figures", "printed")
#: The example parameter sets shipped in ``airship_casadi/data`` (:meth:`AirshipParams.example`;
#: described in ``docs/model.md``, "Example airships").
EXAMPLES = ("as500_two_tanks", "as500_ballonets", "as500_twin")


# ----------------------------------------------------------------------------- checks
def _vector(name: str, value: Any, n: int) -> tuple[float, ...]:
    return tuple(float(v) for v in vector(name, value, n))


def _matrix3(name: str, value: Any) -> Mat3:
    try:
        rows = list(value)
    except TypeError:
        raise ParameterError(f"{name} must be a 3x3 list of numbers, got {value!r}") from None
    if len(rows) != 3:
        raise ParameterError(f"{name} must be a 3x3 matrix, got {len(rows)} rows")
    return tuple(_vector(f"{name}[{i}]", r, 3) for i, r in enumerate(rows))  # type: ignore[return-value]


def _no_unknown_keys(where: str, data: dict, cls) -> None:
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ParameterError(f"unknown key(s) in {where}: {unknown}; allowed: {sorted(known)}")


#: The keys a parameter file may leave out, per table, and the documented value they then take
#: (docs/model.md lists them). Every other key of the schema is required.
FILE_DEFAULTS: dict[str, dict[str, str]] = {
    "airship": {
        "thrust_smoothing": "1e-2 N (|T| of the fuel flow is exact above it, smoothed below)",
        "dry_threshold": "1e-4 kg (fuel over which an emptying tank fades out)",
        "transfer_lines": "none (no [[transfer_lines]] section)",
        "ballonets": "none (no [[ballonets]] section)",
        "limits": "the AS500's ([limits] section left out): T_main 0 to 20 N, T_tail -5 to 5 N, "
        "gamma -90 to 90 deg, delta_e and delta_r -30 to 30 deg (given in rad)",
    },
    "limits": {
        "T_main": "(0, 20) N",
        "T_tail": "(-5, 5) N",
        "gamma": "(-pi/2, pi/2) rad",
        "delta_e": "(-pi/6, pi/6) rad",
        "delta_r": "(-pi/6, pi/6) rad",
    },
    "tanks": {
        "footprint": "(0.20, 0.15) m",
        "fuel_density": "720 kg/m^3",
        "fuel": "the capacity (a full tank)",
    },
    "engines": {"share": "1 (the engine gives all of its thrust input)"},
    "transfer_lines": {"reversible": "true (the pump runs both ways)"},
    "ballonets": {"air": "0 kg (empty)"},
    "buoyancy": {
        "center": "(0, 0, 0) m, the CV",
        "gas_density": "0.1786 kg/m^3 (helium); required with mode 'fixed_volume'",
    },
}


def _checked_table(value: Any, where: str, cls, optional: Mapping[str, str] = ()) -> dict:
    """``value`` as a dict of the fields of ``cls``: a table with no unknown key and every key
    given that is not in ``optional``; otherwise :class:`ParameterError` naming the keys."""
    if not isinstance(value, dict):
        raise ParameterError(f"{where} must be a table, got {value!r}")
    _no_unknown_keys(where, value, cls)
    missing = [f.name for f in fields(cls) if f.name not in optional and f.name not in value]
    if missing:
        extra = f" (only {sorted(optional)} may be left out)" if optional else ""
        keys = f"key {missing[0]!r}" if len(missing) == 1 else f"keys {missing}"
        raise ParameterError(f"missing required {keys} in {where}{extra}")
    return dict(value)


def _aero_from_table(value: Any) -> AeroCoefficients:
    """``[aero]``: all nineteen coefficients, or ``reading = "<name>"`` alone."""
    if isinstance(value, dict) and "reading" in value:
        if set(value) != {"reading"}:
            raise ParameterError(
                'aero: give either reading = "figures" | "printed" alone, or all of '
                f"{list(AERO_NAMES)}; got reading together with {sorted(set(value) - {'reading'})}"
            )
        return AeroCoefficients.reading(value["reading"])
    try:
        return AeroCoefficients(**_checked_table(value, "aero", AeroCoefficients))
    except ParameterError as exc:
        if "missing required" in str(exc):
            raise ParameterError(f'{exc}; or write reading = "figures" alone') from None
        raise


# ----------------------------------------------------------------------------- parts
@dataclass(frozen=True)
class FuelTank:
    """A rectangular fuel tank aligned with the body axes, fuel level flat in the body frame.

    The fuel is a lumped mass at its own CM: with footprint ``a x b`` (m) and density ``rho_f``
    (kg/m^3), ``m`` kg of fuel fill a height ``h = m / (rho_f a b)`` above the tank floor, so
    its CM is ``(x_c, y_c, z_floor - h/2)`` in body axes (z down). ``full_cm`` is the CM with
    ``capacity`` kg in the tank; ``fuel`` is the nominal (initial) fuel mass.

    Parameters
    ----------
    name : str
        Unique, non-empty tank name (engines refer to it).
    capacity : float
        Fuel mass of a full tank (kg, > 0).
    full_cm : (float, float, float)
        CM of a full tank's fuel, body axes from the CV (m).
    footprint : (float, float)
        Tank floor lengths along body x and y (m, > 0).
    fuel_density : float
        Fuel density (kg/m^3, > 0).
    fuel : float or None
        Nominal (initial) fuel mass (kg, in [0, capacity]); ``None``: full.
    """

    name: str
    capacity: float  # kg
    full_cm: Vec3  # m, body axes, CM of a full tank
    footprint: tuple[float, float] = (0.20, 0.15)  # m, lengths along body x and y
    fuel_density: float = 720.0  # kg/m^3
    fuel: float | None = None  # kg, nominal fuel mass (default: full)

    def __post_init__(self) -> None:
        where = f"tanks[{self.name!r}]"
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError(f"tank name must be a non-empty string, got {self.name!r}")
        object.__setattr__(self, "capacity", positive(f"{where}.capacity", self.capacity))
        object.__setattr__(self, "full_cm", _vector(f"{where}.full_cm", self.full_cm, 3))
        fp = _vector(f"{where}.footprint", self.footprint, 2)
        for i, v in enumerate(fp):
            if v <= 0:
                raise ParameterError(f"{where}.footprint[{i}] must be > 0 m, got {v}")
        object.__setattr__(self, "footprint", fp)
        object.__setattr__(
            self, "fuel_density", positive(f"{where}.fuel_density", self.fuel_density)
        )
        fuel = self.capacity if self.fuel is None else nonnegative(f"{where}.fuel", self.fuel)
        if fuel > self.capacity:
            raise ParameterError(
                f"{where}.fuel must be within [0, capacity={self.capacity}] kg, got {fuel}"
            )
        object.__setattr__(self, "fuel", fuel)

    @property
    def full_height(self) -> float:
        """Height of the fuel column when full (m)."""
        return self.capacity / (self.fuel_density * self.footprint[0] * self.footprint[1])

    @property
    def floor_z(self) -> float:
        """Body-z of the tank floor (m, z down)."""
        return self.full_cm[2] + 0.5 * self.full_height

    def fuel_cm(self, m):
        """CM of ``m`` kg of fuel in this tank, body axes from the CV (m), as a CasADi 3-vector.
        ``m`` may be a float or a CasADi expression (the model differentiates it)."""
        import casadi as ca

        h = m / (self.fuel_density * self.footprint[0] * self.footprint[1])
        return ca.vertcat(self.full_cm[0], self.full_cm[1], self.floor_z - 0.5 * h)


@dataclass(frozen=True)
class Engine:
    """A propeller: thrust along ``axis`` at ``position`` (body axes, m), fed by tank ``tank``.

    ``axis = "tilt"``: force ``share * T [cos gamma, 0, sin gamma]`` (Eq. 40, main propellers);
    ``axis = "y"``: force ``share * T [0, 1, 0]`` (tail propeller). ``T`` is the control named
    ``thrust_input``. Fuel flow is ``burn_rate * |share * T|`` kg/s (a smooth magnitude), leaving
    the airship at ``position`` with zero velocity relative to the body.

    Parameters
    ----------
    name : str
        Unique, non-empty engine name.
    position : (float, float, float)
        Propeller location, body axes from the CV (m); also where the burnt fuel leaves.
    axis : str
        ``"tilt"`` (thrust in the body x-z plane, tilted by the control ``gamma``) or ``"y"`` (along
        body y).
    thrust_input : str
        The control giving the thrust: ``"T_main"`` or ``"T_tail"`` (N).
    tank : str
        Name of the tank that feeds it.
    burn_rate : float
        Fuel flow per unit thrust (kg/(N s), >= 0); the default gives the paper's 10300 s at 20 N.
    share : float
        Fraction of ``thrust_input`` this engine produces (e.g. 0.5 for each of two main
        propellers).
    """

    name: str
    position: Vec3
    axis: str
    thrust_input: str
    tank: str
    burn_rate: float = 9.563e-6  # kg/(N s)
    share: float = 1.0

    def __post_init__(self) -> None:
        where = f"engines[{self.name!r}]"
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError(f"engine name must be a non-empty string, got {self.name!r}")
        object.__setattr__(self, "position", _vector(f"{where}.position", self.position, 3))
        choice(f"{where}.axis", self.axis, ENGINE_AXES)
        choice(f"{where}.thrust_input", self.thrust_input, THRUST_INPUTS)
        if not isinstance(self.tank, str):
            raise ParameterError(f"{where}.tank must name a tank, got {self.tank!r}")
        object.__setattr__(self, "burn_rate", nonnegative(f"{where}.burn_rate", self.burn_rate))
        object.__setattr__(self, "share", finite(f"{where}.share", self.share))


@dataclass(frozen=True)
class AeroCoefficients:
    """Dimensional aerodynamic coefficients of Eqs. (22) and (29) (forces in N per Pa, moments
    in N m per Pa).

    The defaults are Eq. (42) as printed (``reading("printed")``); ``CZ2`` is not printed and is
    taken equal to ``CY2``. With ``qbar = rho V_a^2 / 2`` (Pa), alpha and beta in rad, the
    deflections in rad:

    Parameters
    ----------
    CX1, CX2 : float
        Axial force: ``AX = qbar (CX1 cos^2(a) cos^2(b) + CX2 sin(2a) sin(a/2))`` (m^2).
    CY1, CY2, CY3, CY4 : float
        Side force:
        ``AY = qbar (CY1 cos(b/2) sin(2b) + CY2 sin(2b) + CY3 sin(b)|sin(b)| + 2 CY4 delta_r)``
        (m^2).
    CZ1, CZ2, CZ3, CZ4 : float
        Normal force, as AY with alpha and ``delta_e`` (m^2).
    CL2 : float
        Rolling moment ``ML = qbar CL2 sin(b)|sin(b)|`` (m^3).
    CM1, CM2, CM3, CM4 : float
        Pitching moment, as AZ with the CM_i (m^3).
    CN1, CN2, CN3, CN4 : float
        Yawing moment, as AY with the CN_i (m^3).
    """

    CX1: float = -0.0789
    CX2: float = -0.7769
    CY1: float = -0.7769
    CY2: float = -0.4154
    CY3: float = -1.7211
    CY4: float = -0.0899
    CZ1: float = -0.7769
    CZ2: float = -0.4154  # not printed in the paper: CZ2 = CY2 (axisymmetric hull)
    CZ3: float = -1.2211
    CZ4: float = -0.0899
    CL2: float = 0.0
    CM1: float = 2.2194
    CM2: float = -1.4789
    CM3: float = -0.4816
    CM4: float = -0.1291
    CN1: float = -2.2194
    CN2: float = 1.4789
    CN3: float = 0.4816
    CN4: float = 0.1291

    def __post_init__(self) -> None:
        for name in AERO_NAMES:
            object.__setattr__(self, name, finite(f"aero.{name}", getattr(self, name)))

    @classmethod
    def reading(cls, name: str) -> AeroCoefficients:
        """Eq. (42)'s coefficients under the sign reading ``name`` (see ``docs/sign_study.md``).

        ``"printed"``: exactly as printed (the defaults of this class). With it the longitudinal
        oscillation at 20 m/s grows and a +10 deg elevator pitches the nose down.
        ``"figures"``: the moment coefficients CM_i, CN_i with the opposite sign; this reading
        reproduces the paper's figures (stable, smoothly settling responses; +10 deg elevator
        pitches up to ~28 deg with a full tank and ~41 deg with an empty one, as in Figs. 5 and 8).
        """
        choice("aero reading", name, AERO_READINGS)
        printed = cls()
        if name == "printed":
            return printed
        flipped = {n: -getattr(printed, n) for n in AERO_NAMES if n[:2] in ("CM", "CN")}
        return dataclasses.replace(printed, **flipped)


@dataclass(frozen=True)
class AddedMass:
    """Added-mass matrices per unit air density (kg per kg/m^3 …): A1 = -rho*A1, etc. (Eqs. 25, 30).

    ``A1`` (force per linear acceleration), ``A2`` (force per angular acceleration),
    ``M1`` (moment per angular acceleration), ``M2`` (moment per linear acceleration).
    The 6x6 matrix ``[[A1, A2], [M2, M1]]`` must be symmetric positive semi-definite.
    """

    A1: Mat3 = ((1.247, 0.0, 0.0), (0.0, 17.22, 0.0), (0.0, 0.0, 16.67))
    A2: Mat3 = ((0.0, 0.0, 0.0), (-1.231, 0.0, -56.89), (0.0, 55.27, 0.0))
    M1: Mat3 = ((13.38, 0.0, 3.658), (0.0, 311.9, 0.0), (3.658, 0.0, 316.8))
    M2: Mat3 = ((0.0, -1.231, 0.0), (0.0, 0.0, 55.27), (0.0, -56.89, 0.0))

    def __post_init__(self) -> None:
        for name in ("A1", "A2", "M1", "M2"):
            object.__setattr__(self, name, _matrix3(f"added_mass.{name}", getattr(self, name)))
        k = self.matrix6()
        if not np.allclose(k, k.T, rtol=1e-9, atol=1e-9):
            raise ParameterError(
                "added_mass: [[A1, A2], [M2, M1]] must be symmetric (M2 = A2^T, A1 and M1 "
                "symmetric)"
            )
        if np.linalg.eigvalsh(k).min() < -1e-9:
            raise ParameterError("added_mass: [[A1, A2], [M2, M1]] must be positive semi-definite")

    def matrix6(self) -> np.ndarray:
        """The 6x6 added-mass matrix per unit density, ``[[A1, A2], [M2, M1]]``."""
        return np.block(
            [[np.array(self.A1), np.array(self.A2)], [np.array(self.M2), np.array(self.M1)]]
        )


@dataclass(frozen=True)
class Buoyancy:
    """Buoyancy model. ``neutral``: equals the current total weight at all times (the paper's runs);
    ``fixed_volume``: ``(rho_air - gas_density) * volume * g`` (Eq. 12). Acts at ``center`` (body,
    m).

    Parameters
    ----------
    mode : str
        ``"neutral"`` or ``"fixed_volume"``.
    gas_density : float
        Lifting-gas density (kg/m^3, >= 0), used by ``"fixed_volume"``.
    center : (float, float, float)
        Centre of buoyancy, body axes from the CV (m).
    """

    mode: str = "neutral"
    gas_density: float = 0.1786  # kg/m^3 (helium at sea level)
    center: Vec3 = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        choice("buoyancy.mode", self.mode, BUOYANCY_MODES)
        object.__setattr__(
            self, "gas_density", nonnegative("buoyancy.gas_density", self.gas_density)
        )
        object.__setattr__(self, "center", _vector("buoyancy.center", self.center, 3))


# ----------------------------------------------------------------------------- control limits
_DEG = np.pi / 180.0


@dataclass(frozen=True)
class ControlLimits:
    """The ranges of the airship's standard controls (SI: N, rad): what its actuators can do.

    Every consumer that needs a control's range and is not told otherwise takes it from here:
    the trim (its free controls stay inside), the optimal-control problems (which may add an
    explicit headroom, :func:`~airship_casadi.ocp.bounds.planning_bounds`) and the controllers'
    actuator limits. The mass-flow controls' ranges belong to their channels
    (:class:`~airship_casadi.mass_channels.TransferLine`,
    :class:`~airship_casadi.mass_channels.Ballonet`); :meth:`AirshipParams.channel_bounds` lists
    them all.

    Parameters
    ----------
    T_main : (float, float)
        Main thrust (N). Default ``(0, 20)``: 20 N is the paper's full thrust (Sec. VI.A).
    T_tail : (float, float)
        Tail thrust (N), default ``(-5, 5)``.
    gamma : (float, float)
        Thrust tilt (rad), default ``(-pi/2, pi/2)``.
    delta_e : (float, float)
        Elevator deflection (rad), default +-30 deg.
    delta_r : (float, float)
        Rudder deflection (rad), default +-30 deg.

    Examples
    --------
    >>> from airship_casadi.params import ControlLimits
    >>> ControlLimits().bounds()["T_main"]
    (0.0, 20.0)
    >>> ControlLimits(T_main=(5.0, 1.0))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    airship_casadi.errors.ParameterError: limits.T_main must be (low, high) with low < high, ...
    """

    T_main: tuple[float, float] = (0.0, 20.0)
    T_tail: tuple[float, float] = (-5.0, 5.0)
    gamma: tuple[float, float] = (-90 * _DEG, 90 * _DEG)
    delta_e: tuple[float, float] = (-30 * _DEG, 30 * _DEG)
    delta_r: tuple[float, float] = (-30 * _DEG, 30 * _DEG)

    def __post_init__(self) -> None:
        for f in fields(self):
            name = f"limits.{f.name}"
            value = getattr(self, f.name)
            lo, hi = (float(v) for v in _vector(name, value, 2))
            if not lo < hi:
                raise ParameterError(f"{name} must be (low, high) with low < high, got {value}")
            object.__setattr__(self, f.name, (lo, hi))

    def bounds(self) -> dict[str, tuple[float, float]]:
        """The ranges by control name (SI)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


# ----------------------------------------------------------------------------- whole airship
@dataclass(frozen=True)
class AirshipParams:
    """All parameters of an airship with ``k`` fuel tanks and several engines (paper Sec. II).

    Frames and units: SI; vectors in body axes (x forward, y right, z down) from the CV.
    Every field is validated on construction (:class:`ParameterError` names the field and rule).

    Parameters
    ----------
    name : str
        Label of the airship (e.g. ``"AS500"``).
    rigid_mass : float
        Mass of the airship without fuel, ``M`` (kg, > 0).
    rigid_cm : (float, float, float)
        CM of the rigid part, body axes from the CV (m); within ``ref_length`` of the CV.
    rigid_inertia : 3x3 nested sequence
        Inertia of the rigid part about the CV, body axes (kg m^2, symmetric positive definite).
    tanks : sequence of FuelTank
        At least one tank, unique names; the fuel states follow this order.
    engines : sequence of Engine
        The propellers, unique names, each fed by one of ``tanks``.
    aero : AeroCoefficients
        Aerodynamic coefficients (default: Eq. (42) as printed).
    added_mass : AddedMass
        Added masses and inertias per unit air density (Eqs. 25, 30).
    buoyancy : Buoyancy
        Buoyancy model (default neutral).
    volume : float
        Envelope volume (m^3, > 0), used by ``Buoyancy("fixed_volume")``.
    air_density : float
        Air density rho (kg/m^3, > 0).
    gravity : float
        Gravitational acceleration g (m/s^2, >= 0), along NED +z.
    ref_area : float
        Reference area (m^2, > 0); documentation only, the coefficients are dimensional.
    ref_length : float
        Reference length (m, > 0); tanks, engines and ``rigid_cm`` must lie within it of the CV.
    thrust_smoothing : float
        Half-width ``delta`` (N, > 0) of the zone ``|T| < delta`` where the fuel flow's ``|T|`` is
        rounded off by a C² even polynomial (``model.smooth_abs``); the flow is exactly
        ``burn_rate |T|`` for ``|T| >= delta``.
    dry_threshold : float
        Mass (kg, > 0) over which an emptying tank's flow and its engines' thrust fade to 0; the
        flows of transfer lines and ballonets fade out over it as well, near empty and near full.
    transfer_lines : sequence of TransferLine
        Fuel transfer lines between the tanks (default none); one pump flow control each.
    ballonets : sequence of Ballonet
        Air ballonets inside the envelope (default none); one air-mass state and a blower and a
        valve flow control each.
    limits : ControlLimits
        The ranges of the standard controls (default :class:`ControlLimits`: the AS500's).
    """

    name: str
    rigid_mass: float  # kg
    rigid_cm: Vec3  # m, CM of the rigid part
    rigid_inertia: Mat3  # kg m^2, about the CV
    tanks: tuple[FuelTank, ...]
    engines: tuple[Engine, ...]
    aero: AeroCoefficients = field(default_factory=AeroCoefficients)
    added_mass: AddedMass = field(default_factory=AddedMass)
    buoyancy: Buoyancy = field(default_factory=Buoyancy)
    volume: float = 15.0  # m^3, envelope volume
    air_density: float = 1.225  # kg/m^3
    gravity: float = 9.81  # m/s^2
    ref_area: float = 2.8352  # m^2 (documentation only: coefficients are dimensional)
    ref_length: float = 7.8  # m; tanks and engines must lie within one ref_length of the CV
    thrust_smoothing: float = 1e-2  # N, |T| of the fuel flow exact above it, smoothed below
    dry_threshold: float = 1e-4  # kg, fuel below which a tank's flow and engines fade out
    transfer_lines: tuple[TransferLine, ...] = ()
    ballonets: tuple[Ballonet, ...] = ()
    limits: ControlLimits = field(default_factory=ControlLimits)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ParameterError(f"name must be a string, got {self.name!r}")
        object.__setattr__(self, "rigid_mass", positive("rigid_mass", self.rigid_mass))
        object.__setattr__(self, "rigid_cm", _vector("rigid_cm", self.rigid_cm, 3))
        inertia = _matrix3("rigid_inertia", self.rigid_inertia)
        arr = np.array(inertia)
        if not np.allclose(arr, arr.T, rtol=1e-12, atol=1e-12):
            raise ParameterError("rigid_inertia must be symmetric")
        if np.linalg.eigvalsh(arr).min() <= 0:
            raise ParameterError("rigid_inertia must be positive definite (all eigenvalues > 0)")
        object.__setattr__(self, "rigid_inertia", inertia)
        for name in (
            "volume",
            "air_density",
            "ref_area",
            "ref_length",
            "thrust_smoothing",
            "dry_threshold",
        ):
            object.__setattr__(self, name, positive(name, getattr(self, name)))
        object.__setattr__(self, "gravity", nonnegative("gravity", self.gravity))
        for name, cls in (
            ("aero", AeroCoefficients),
            ("added_mass", AddedMass),
            ("buoyancy", Buoyancy),
            ("limits", ControlLimits),
        ):
            if not isinstance(getattr(self, name), cls):
                raise ParameterError(f"{name} must be an {cls.__name__}")
        tanks = tuple(self.tanks)
        engines = tuple(self.engines)
        if not tanks:
            raise ParameterError("tanks must hold at least one FuelTank")
        if not all(isinstance(t, FuelTank) for t in tanks):
            raise ParameterError("tanks must be FuelTank objects")
        if not all(isinstance(e, Engine) for e in engines):
            raise ParameterError("engines must be Engine objects")
        names = [t.name for t in tanks]
        if len(set(names)) != len(names):
            raise ParameterError(f"tank names must be unique, got {names}")
        enames = [e.name for e in engines]
        if len(set(enames)) != len(enames):
            raise ParameterError(f"engine names must be unique, got {enames}")
        reach = self.ref_length
        if np.linalg.norm(self.rigid_cm) > reach:
            raise ParameterError(
                f"rigid_cm must lie within ref_length={reach} m of the CV, got {self.rigid_cm}"
            )
        for t in tanks:
            lo = np.array(t.full_cm) - [
                0.5 * t.footprint[0],
                0.5 * t.footprint[1],
                0.5 * t.full_height,
            ]
            hi = np.array(t.full_cm) + [
                0.5 * t.footprint[0],
                0.5 * t.footprint[1],
                0.5 * t.full_height,
            ]
            if np.max(np.abs(np.concatenate([lo, hi]))) > reach:
                raise ParameterError(
                    f"tanks[{t.name!r}] box (full_cm {t.full_cm}, footprint {t.footprint}, height "
                    f"{t.full_height:.3g} m) must lie within ref_length={reach} m of the CV in "
                    "every axis"
                )
        for e in engines:
            if e.tank not in names:
                raise ParameterError(
                    f"engines[{e.name!r}].tank must be one of {names}, got {e.tank!r}"
                )
            if np.linalg.norm(e.position) > reach:
                raise ParameterError(
                    f"engines[{e.name!r}].position must lie within ref_length={reach} m of the CV, "
                    f"got {e.position}"
                )
        object.__setattr__(self, "tanks", tanks)
        object.__setattr__(self, "engines", engines)
        lines, ballonets = tuple(self.transfer_lines), tuple(self.ballonets)
        check_channels(lines, ballonets, names, self.air_density, self.volume, reach)
        object.__setattr__(self, "transfer_lines", lines)
        object.__setattr__(self, "ballonets", ballonets)

    # ------------------------------------------------------------------ the paper's airship
    @classmethod
    def as500(cls, aero_reading: str = "figures") -> AirshipParams:
        """The Airspeed Airships AS500 of the paper's App. A (see the module docstring for the
        readings).

        Parameters
        ----------
        aero_reading : str
            Sign reading of Eq. (42), see :meth:`AeroCoefficients.reading`; the default
            ``"figures"`` is the one that reproduces the paper's plots.

        Returns
        -------
        AirshipParams
            One full 1.97 kg tank, a main (tilting) and a tail propeller.
        """
        rigid_mass = 18.375
        capacity = 1.97
        tank_cm = (0.95, 0.0, 1.17)
        fueled_cm = np.array([0.0, 0.0, 0.4032])
        rigid_cm = ((rigid_mass + capacity) * fueled_cm - capacity * np.array(tank_cm)) / rigid_mass
        return cls(
            name="AS500",
            rigid_mass=rigid_mass,
            rigid_cm=tuple(rigid_cm),
            rigid_inertia=((3.5976, 0, 0), (0, 138.8312, 0), (0, 0, 138.8312)),
            aero=AeroCoefficients.reading(aero_reading),
            tanks=(FuelTank("main", capacity=capacity, full_cm=tank_cm),),
            engines=(
                Engine(
                    "main",
                    position=(-0.31, 0.0, 1.1),
                    axis="tilt",
                    thrust_input="T_main",
                    tank="main",
                ),
                Engine(
                    "tail",
                    position=(-3.29, 0.0, 0.25),
                    axis="y",
                    thrust_input="T_tail",
                    tank="main",
                ),
            ),
        )

    @classmethod
    def example(cls, name: str) -> AirshipParams:
        """An example parameter set shipped with the package (one of :data:`EXAMPLES`).

        Parameters
        ----------
        name : str
            ``"as500_two_tanks"``: the AS500 with a forward and an aft tank and a transfer line;
            ``"as500_ballonets"``: the AS500 with fore and aft ballonets; ``"as500_twin"``: the
            AS500 with twin engines left and right, each fed by its own tank (``docs/model.md``).

        Returns
        -------
        AirshipParams

        Examples
        --------
        >>> p = AirshipParams.example("as500_two_tanks")
        >>> [t.name for t in p.tanks], p.transfer_lines[0].max_flow
        (['fore', 'aft'], 0.001)
        """
        choice("example", name, EXAMPLES)
        return cls.load_toml(Path(__file__).with_name("data") / f"{name}.toml")

    # ------------------------------------------------------------------ derived quantities
    @property
    def n_tanks(self) -> int:
        """Number of fuel tanks ``k``."""
        return len(self.tanks)

    def tank_index(self, name: str) -> int:
        """0-based index of the tank called ``name``; :class:`InputError` if there is none."""
        for j, t in enumerate(self.tanks):
            if t.name == name:
                return j
        raise InputError(f"no tank named {name!r}; tanks are {[t.name for t in self.tanks]}")

    @property
    def n_transfer_lines(self) -> int:
        """Number of fuel transfer lines."""
        return len(self.transfer_lines)

    @property
    def n_ballonets(self) -> int:
        """Number of air ballonets."""
        return len(self.ballonets)

    def nominal_fuel(self) -> np.ndarray:
        """Nominal fuel masses of the tanks (kg)."""
        return np.array([t.fuel for t in self.tanks], dtype=float)

    def capacities(self) -> np.ndarray:
        """Tank capacities (kg)."""
        return np.array([t.capacity for t in self.tanks], dtype=float)

    def nominal_air(self) -> np.ndarray:
        """Nominal air masses of the ballonets (kg, shape ``(n_ballonets,)``)."""
        return np.array([b.air for b in self.ballonets], dtype=float)

    def air_capacities(self) -> np.ndarray:
        """Air masses of the full ballonets, ``air_density * volume`` (kg)."""
        return np.array([b.capacity(self.air_density) for b in self.ballonets], dtype=float)

    def channel_bounds(self) -> dict[str, tuple[float, float]]:
        """The ranges of the controls and mass states, by layout name: the standard controls in
        :attr:`limits` (N, rad), fuel and air masses in ``[0, capacity]`` (kg), pump flows in
        :attr:`TransferLine.bounds`, blower and valve flows in ``[0, blower_max]`` and
        ``[0, valve_max]`` (kg/s)."""
        out = self.limits.bounds()
        out.update(
            {family_name("fuel", j): (0.0, float(c)) for j, c in enumerate(self.capacities())}
        )
        out.update(
            {family_name("air", b): (0.0, float(c)) for b, c in enumerate(self.air_capacities())}
        )
        out.update({family_name("pumps", i): ln.bounds for i, ln in enumerate(self.transfer_lines)})
        for b, bal in enumerate(self.ballonets):
            out[family_name("blowers", b)] = (0.0, bal.blower_max)
            out[family_name("valves", b)] = (0.0, bal.valve_max)
        return out

    def system_cm(
        self, fuel: Iterable[float] | None = None, air: Iterable[float] | None = None
    ) -> np.ndarray:
        """CM of rigid part + fuel + ballonet air, body axes from the CV (m, shape ``(3,)``).

        ``fuel``: fuel mass per tank (kg), ``air``: air mass per ballonet (kg); default the
        nominal masses."""
        m = self.nominal_fuel() if fuel is None else np.asarray(list(fuel), dtype=float)
        a = self.nominal_air() if air is None else np.asarray(list(air), dtype=float)
        first = self.rigid_mass * np.array(self.rigid_cm)
        for t, mj in zip(self.tanks, m):
            first = first + mj * np.array(t.fuel_cm(mj)).ravel()
        for b, ab in zip(self.ballonets, a):
            first = first + ab * np.array(b.center)
        return first / (self.rigid_mass + m.sum() + a.sum())

    @property
    def fueled_cm(self) -> np.ndarray:
        """CM with every tank full (the paper's "fueled c.m."), body axes (m)."""
        return self.system_cm(self.capacities())

    def replace(self, **changes) -> AirshipParams:
        """A copy with the fields given as keyword ``changes`` replaced (validated again)."""
        return dataclasses.replace(self, **changes)

    def with_fuel(self, fuel: Iterable[float]) -> AirshipParams:
        """A copy whose tanks hold the nominal fuel masses ``fuel`` (kg, one per tank)."""
        fuel = list(fuel)
        if len(fuel) != self.n_tanks:
            raise ParameterError(
                f"fuel must have {self.n_tanks} entries (one per tank), got {len(fuel)}"
            )
        return self.replace(
            tanks=tuple(dataclasses.replace(t, fuel=f) for t, f in zip(self.tanks, fuel))
        )

    def with_air(self, air: Iterable[float]) -> AirshipParams:
        """A copy whose ballonets hold the nominal air masses ``air`` (kg, one per ballonet)."""
        air = list(air)
        if len(air) != self.n_ballonets:
            raise ParameterError(
                f"air must have {self.n_ballonets} entries (one per ballonet), got {len(air)}"
            )
        return self.replace(
            ballonets=tuple(dataclasses.replace(b, air=a) for b, a in zip(self.ballonets, air))
        )

    # ------------------------------------------------------------------ TOML
    def to_dict(self) -> dict:
        """Plain-data form (the TOML schema): nested dicts and lists, SI units."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> AirshipParams:
        """Build from ``data``, the plain-data form of :meth:`to_dict` (the TOML schema).

        Every field must be given except those of :data:`FILE_DEFAULTS`; ``[aero]`` holds either
        all nineteen coefficients or ``reading = "figures"`` / ``"printed"`` alone (see
        :meth:`AeroCoefficients.reading`). Unknown keys, missing keys and values of the wrong
        type (a bool or a string where a number is due) raise :class:`ParameterError` naming them.
        """
        data = _checked_table(data, "airship parameters", cls, FILE_DEFAULTS["airship"])
        data["aero"] = _aero_from_table(data["aero"])
        data["added_mass"] = AddedMass(
            **_checked_table(data["added_mass"], "added_mass", AddedMass)
        )
        buoy = _checked_table(data["buoyancy"], "buoyancy", Buoyancy, FILE_DEFAULTS["buoyancy"])
        if buoy.get("mode") == "fixed_volume" and "gas_density" not in buoy:
            raise ParameterError(
                "missing key 'gas_density' in buoyancy: mode 'fixed_volume' needs the lifting-gas "
                "density (kg/m^3)"
            )
        data["buoyancy"] = Buoyancy(**buoy)
        if "limits" in data:
            data["limits"] = ControlLimits(
                **_checked_table(data["limits"], "limits", ControlLimits, FILE_DEFAULTS["limits"])
            )
        parts = (
            ("tanks", FuelTank),
            ("engines", Engine),
            ("transfer_lines", TransferLine),
            ("ballonets", Ballonet),
        )
        for key, part in parts:
            if key not in data:  # the mass channels may be left out (FILE_DEFAULTS)
                continue
            items = data[key]
            required = key in ("tanks", "engines")
            if not isinstance(items, (list, tuple)) or (required and not items):
                what = "a non-empty array" if required else "an array"
                raise ParameterError(
                    f"{key} must be {what} of tables ([[{key}]] sections), got {items!r}"
                )
            data[key] = tuple(
                part(**_checked_table(item, f"{key}[{i}]", part, FILE_DEFAULTS.get(key, {})))
                for i, item in enumerate(items)
            )
        return cls(**data)

    def save_toml(self, path: str | Path) -> None:
        """Write the parameter set to the TOML file ``path`` (replaced atomically)."""
        write_text(path, _dumps_toml(self.to_dict()))

    @classmethod
    def load_toml(cls, path: str | Path) -> AirshipParams:
        """Read a parameter set from the TOML file ``path`` (as written by :meth:`save_toml`);
        a missing or invalid file raises ``ParameterError``."""
        path = Path(path)
        data = read_toml(path, "parameter file")
        try:
            return cls.from_dict(data)
        except ParameterError as exc:
            raise ParameterError(f"{path}: {exc}") from None


# ----------------------------------------------------------------------------- TOML writer
def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if v is None:
        raise ParameterError("None cannot be written to TOML")
    raise ParameterError(f"cannot write {type(v).__name__} to TOML")


def _dumps_toml(data: dict) -> str:
    """Serialise the parameter schema: scalars/arrays, sub-tables, and arrays of tables."""
    lines: list[str] = []
    tables = {k: v for k, v in data.items() if isinstance(v, dict)}
    arrays = {
        k: v
        for k, v in data.items()
        if isinstance(v, (list, tuple)) and v and isinstance(v[0], dict)
    }
    for k, v in data.items():
        if k not in tables and k not in arrays:
            lines.append(f"{k} = {_toml_value(v)}")
    for k, v in tables.items():
        lines += ["", f"[{k}]"] + [f"{kk} = {_toml_value(vv)}" for kk, vv in v.items()]
    for k, items in arrays.items():
        for item in items:
            lines += ["", f"[[{k}]]"] + [f"{kk} = {_toml_value(vv)}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"
