"""The atmospheric conditions a controller is flown in: calm, a gust, Dryden turbulence, any wind
field.

* ``calm`` — no wind.
* ``gust`` — a 1-cosine gust along north given by amplitude, start and length (the paper's is
  :data:`airship_casadi.cases.cruise.PAPER_GUST`: −10 m/s over 20 s, starting at 500 s).
* ``turbulence`` — MIL-F-8785C low-altitude Dryden turbulence for a wind speed at 20 ft W20,
  frozen at the start airspeed, one realisation per ``seed``; its intensities and scale lengths
  (:func:`~airship_casadi.wind.profiles.low_altitude_scales`) are, by ``scales``:

  - ``"start"`` (the default) — those of the start altitude, held for the whole flight
    (:meth:`~airship_casadi.wind.DrydenTurbulence.low_altitude`, a time profile);
  - ``"altitude"`` — those of the current altitude
    (:class:`~airship_casadi.wind.fields.DrydenField`, a field the plant meets at the airship's
    position), within the band ``altitudes`` (m; default :func:`altitude_band` of the start
    altitude: half to twice it, inside the model's 10–1000 ft), held at the band's ends beyond.
* ``field`` — any wind field W(p, t) (:class:`~airship_casadi.wind.fields.WindField`; a time
  profile is the uniform field, :func:`~airship_casadi.wind.fields.as_field`), which the plant
  meets at the airship's position (:mod:`airship_casadi.simulation`).

The plant is integrated by CVODES with the simulator's default tolerances (1e-9), except in
turbulence: its sum of sinusoids reaches 93 rad/s, and CVODES at 1e-9 takes about three times as
long as at 1e-6 for a difference of 3e-4 deg in pitch and 3 mm in altitude over 200 s (measured),
so turbulence runs use 1e-6 (:attr:`Condition.integrator`).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError
from ..settings import IntegratorOptions
from ..validation import finite, nonnegative, positive, vector
from ..wind.fields import DrydenField, WindField, as_field
from ..wind.profiles import LOW_ALTITUDE_RANGE, DrydenTurbulence, OneMinusCosineGust, WindProfile

__all__ = [
    "Condition",
    "CONDITION_KINDS",
    "DRYDEN_SCALES",
    "TURBULENCE_TOLERANCE",
    "altitude_band",
    "standard_conditions",
]

#: The kinds of condition.
CONDITION_KINDS: tuple[str, ...] = ("calm", "gust", "turbulence", "field")
#: Where the turbulence takes its scales: the start altitude (held) or the current one.
DRYDEN_SCALES: tuple[str, ...] = ("start", "altitude")


def altitude_band(altitude: float) -> tuple[float, float]:
    """The default altitude band (m) of turbulence with the current altitude's scales, for a
    flight starting at ``altitude`` (m): half to twice it, within the low-altitude model's
    10–1000 ft (:data:`~airship_casadi.wind.profiles.LOW_ALTITUDE_RANGE`).

    Examples
    --------
    >>> altitude_band(20.0)
    (10.0, 40.0)
    """
    lo, hi = LOW_ALTITUDE_RANGE
    return max(lo, altitude / 2), min(hi, 2 * altitude)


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
        Gust only (required): amplitude along north (m/s), start (s) and length (s, > 0).
    field : WindField, WindProfile or 3 numbers
        Field only (required): the wind (NED, m/s), as :func:`~airship_casadi.wind.fields.as_field`
        takes it.
    name : str
        Field only: its short name in tables and file names (default ``field``).
    scales : str
        Turbulence only: ``"start"`` or ``"altitude"`` (:data:`DRYDEN_SCALES`, module docstring).
    altitudes : (float, float), optional
        Turbulence with ``scales="altitude"`` only: the altitude band (m) whose scales are
        followed (default :func:`altitude_band` of the start altitude).

    Examples
    --------
    >>> Condition("turbulence", w20=5.0).key, Condition("gust", gust=(-10, 500, 20)).label
    ('turbulence-5', 'gust -10 m/s, 20 s at 500 s')
    >>> Condition("turbulence", w20=5.0, scales="altitude").key
    'turbulence-5-altitude'
    """

    kind: str
    w20: float = 0.0
    gust: tuple[float, float, float] | None = None
    field: WindField | None = None
    name: str = "field"
    scales: str = "start"
    altitudes: tuple[float, float] | None = None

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
        if self.scales not in DRYDEN_SCALES:
            raise InputError(
                f"turbulence scales must be one of {list(DRYDEN_SCALES)}, got {self.scales!r}"
            )
        if self.scales != "start" and self.kind != "turbulence":
            raise InputError("scales (of the Dryden turbulence) is for the turbulence condition")
        if self.altitudes is not None:
            if self.scales != "altitude":
                raise InputError(
                    "altitudes (the band of the turbulence's scales) needs scales='altitude'"
                )
            lo, hi = vector("turbulence altitudes (m)", self.altitudes, 2)
            object.__setattr__(self, "altitudes", (float(lo), float(hi)))
        if (self.kind == "field") != (self.field is not None):
            raise InputError("field (a wind field) is required for the field condition only")
        if self.field is not None:
            object.__setattr__(self, "field", as_field(self.field))
        if self.kind != "gust":
            if self.gust is not None:
                raise InputError("gust (amplitude, start, length) is for the gust condition")
            return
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
            return f"turbulence-{self.w20:g}" + ("-altitude" if self.scales == "altitude" else "")
        if self.kind == "field":
            return self.name
        return self.kind

    @property
    def label(self) -> str:
        """A readable name with the numbers."""
        if self.kind == "turbulence":
            at = ", scales at the current altitude" if self.scales == "altitude" else ""
            return f"Dryden W20 = {self.w20:g} m/s{at}"
        if self.kind == "gust":
            a, start, length = self.gust
            return f"gust {a:g} m/s, {length:g} s at {start:g} s"
        if self.kind == "field":
            return f"wind field {self.name}"
        return "calm"

    @property
    def integrator(self) -> IntegratorOptions:
        """The plant's integrator settings in this condition (see the module docstring)."""
        if self.kind == "turbulence":
            return IntegratorOptions(rtol=TURBULENCE_TOLERANCE, atol=TURBULENCE_TOLERANCE)
        return IntegratorOptions()

    def wind(
        self, altitude: float, airspeed: float, seed: int = 0
    ) -> WindProfile | WindField | None:
        """The wind of this condition (NED, m/s): ``None`` in calm air, a profile or a field.

        Parameters
        ----------
        altitude : float
            The start altitude (m): whose Dryden scales are held (``scales="start"``) or the
            centre of the default band (``"altitude"``).
        airspeed : float
            Speed through the frozen turbulence (m/s).
        seed : int
            Turbulence realisation.
        """
        if self.kind == "calm":
            return None
        if self.kind == "field":
            return self.field
        if self.kind == "gust":
            a, start, length = self.gust
            return OneMinusCosineGust([a, 0.0, 0.0], start, length)
        if self.scales == "altitude":
            band = self.altitudes or altitude_band(altitude)
            return DrydenField(self.w20, airspeed, band, seed=int(seed))
        return DrydenTurbulence.low_altitude(altitude, self.w20, airspeed, seed=int(seed))

    def describe(self) -> dict:
        """The condition as JSON-ready values."""
        out: dict = {"kind": self.kind, "key": self.key, "label": self.label}
        if self.kind == "gust":
            out["gust_amplitude_m_s"], out["gust_start_s"], out["gust_length_s"] = self.gust
        if self.kind == "turbulence":
            out["w20_m_s"] = self.w20
            out["scales"] = self.scales
            if self.altitudes is not None:
                out["altitudes_m"] = list(self.altitudes)
        return out


def standard_conditions(
    gust: tuple[float, float, float], w20s=(5.0, 10.0), scales: str = "start"
) -> tuple[Condition, ...]:
    """Calm, the gust ``gust`` (amplitude m/s, start s, length s) and Dryden turbulence at each
    W20 of ``w20s`` (m/s).

    Parameters
    ----------
    gust : (float, float, float)
        The gust condition's gust.
    w20s : sequence of float
        Wind speeds at 20 ft (m/s), one turbulence condition each.
    scales : str
        The turbulence's scales (:data:`DRYDEN_SCALES`): of the start altitude or the current one.

    Returns
    -------
    tuple of Condition
    """
    return (
        Condition("calm"),
        Condition("gust", gust=tuple(gust)),
        *(Condition("turbulence", w20=float(w), scales=scales) for w in w20s),
    )
