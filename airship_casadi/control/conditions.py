"""The atmospheric conditions a controller is flown in: calm, the paper's gust, Dryden turbulence.

* ``calm`` — no wind.
* ``gust`` — the paper's 1-cosine gust along north (:mod:`airship_casadi.cases.scenarios`:
  −10 m/s over 20 s, starting at 500 s), or one given by amplitude, start and length.
* ``turbulence`` — MIL-F-8785C low-altitude Dryden turbulence
  (:meth:`~airship_casadi.wind.DrydenTurbulence.low_altitude`) for a wind speed at 20 ft W20, with
  its scales taken at the start altitude (20 m; the low-altitude model is not defined for the
  altitudes the cruise climbs to, so the turbulence is the one met at the start) and frozen at the
  start airspeed; one realisation per ``seed``.

The plant is integrated by CVODES with the simulator's default tolerances (1e-9), except in
turbulence: its sum of sinusoids reaches 93 rad/s, and CVODES at 1e-9 takes about three times as
long as at 1e-6 for a difference of 3e-4 deg in pitch and 3 mm in altitude over 200 s (measured),
so turbulence runs use 1e-6 (:attr:`Condition.integrator`).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..cases.scenarios import GUST_AMPLITUDE, GUST_LENGTH, GUST_START
from ..errors import InputError
from ..settings import IntegratorOptions
from ..validation import finite, nonnegative, positive
from ..wind.profiles import DrydenTurbulence, OneMinusCosineGust, WindProfile

__all__ = ["Condition", "CONDITION_KINDS", "TURBULENCE_TOLERANCE", "standard_conditions"]

#: The kinds of condition.
CONDITION_KINDS: tuple[str, ...] = ("calm", "gust", "turbulence")
#: CVODES tolerance (relative and absolute) of the plant in turbulence.
TURBULENCE_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Condition:
    """One atmospheric condition (see the module docstring).

    Parameters
    ----------
    kind : str
        One of :data:`CONDITION_KINDS`.
    w20 : float
        Turbulence only: the wind speed at 20 ft, W20 (m/s, > 0).
    gust : (float, float, float)
        Gust only: amplitude along north (m/s), start (s) and length (s, > 0); default the
        paper's.

    Examples
    --------
    >>> Condition("turbulence", w20=5.0).key, Condition("gust").label
    ('turbulence-5', 'gust -10 m/s, 20 s at 500 s')
    """

    kind: str
    w20: float = 0.0
    gust: tuple[float, float, float] = (GUST_AMPLITUDE, GUST_START, GUST_LENGTH)

    def __post_init__(self) -> None:
        if self.kind not in CONDITION_KINDS:
            raise InputError(
                f"condition kind must be one of {list(CONDITION_KINDS)}, got {self.kind!r}"
            )
        w20 = nonnegative("w20", self.w20, "m/s")
        if (self.kind == "turbulence") != (w20 > 0):
            raise InputError(
                f"w20 (m/s) must be > 0 for turbulence and 0 otherwise, got {w20} for {self.kind!r}"
            )
        object.__setattr__(self, "w20", w20)
        try:
            a, start, length = self.gust
        except (TypeError, ValueError):
            raise InputError(
                f"gust must be (amplitude m/s, start s, length s), got {self.gust!r}"
            ) from None
        object.__setattr__(
            self,
            "gust",
            (
                finite("gust amplitude", a, "m/s"),
                finite("gust start", start, "s"),
                positive("gust length", length, "s"),
            ),
        )

    @property
    def stochastic(self) -> bool:
        """Whether the wind depends on a seed (turbulence)."""
        return self.kind == "turbulence"

    @property
    def key(self) -> str:
        """A short name for tables and file names (``calm``, ``gust``, ``turbulence-5`` …)."""
        if self.kind == "turbulence":
            return f"turbulence-{self.w20:g}"
        return self.kind

    @property
    def label(self) -> str:
        """A readable name with the numbers."""
        if self.kind == "turbulence":
            return f"Dryden W20 = {self.w20:g} m/s"
        if self.kind == "gust":
            a, start, length = self.gust
            return f"gust {a:g} m/s, {length:g} s at {start:g} s"
        return "calm"

    @property
    def integrator(self) -> IntegratorOptions:
        """The plant's integrator settings in this condition (see the module docstring)."""
        if self.kind == "turbulence":
            return IntegratorOptions(rtol=TURBULENCE_TOLERANCE, atol=TURBULENCE_TOLERANCE)
        return IntegratorOptions()

    def wind(self, altitude: float, airspeed: float, seed: int = 0) -> WindProfile | None:
        """The wind of this condition (NED, m/s): ``None`` in calm air.

        Parameters
        ----------
        altitude : float
            Altitude whose Dryden scales are used (m).
        airspeed : float
            Speed through the frozen turbulence (m/s).
        seed : int
            Turbulence realisation.
        """
        if self.kind == "calm":
            return None
        if self.kind == "gust":
            a, start, length = self.gust
            return OneMinusCosineGust([a, 0.0, 0.0], start, length)
        return DrydenTurbulence.low_altitude(altitude, self.w20, airspeed, seed=int(seed))

    def describe(self) -> dict:
        """The condition as JSON-ready values."""
        out: dict = {"kind": self.kind, "key": self.key, "label": self.label}
        if self.kind == "gust":
            out["gust_amplitude_m_s"], out["gust_start_s"], out["gust_length_s"] = self.gust
        if self.kind == "turbulence":
            out["w20_m_s"] = self.w20
        return out


def standard_conditions(w20s=(5.0, 10.0), gust=None) -> tuple[Condition, ...]:
    """Calm, a gust (``gust``: amplitude m/s, start s, length s; default the paper's) and Dryden
    turbulence at each W20 of ``w20s`` (m/s)."""
    return (
        Condition("calm"),
        Condition("gust") if gust is None else Condition("gust", gust=tuple(gust)),
        *(Condition("turbulence", w20=float(w)) for w in w20s),
    )
