"""The air the airship flies in: density (and pressure, temperature) as a function of altitude.

Three atmospheres, each usable with floats, NumPy arrays and CasADi expressions (the model
builds them into its SX graph):

* :class:`ConstantAtmosphere` — one density at every altitude: the paper's (the default).
* :class:`StandardAtmosphere` — the International Standard Atmosphere (ISO 2533:1975, identical
  to the U.S. Standard Atmosphere 1976 below 32 km): temperature, pressure, density and speed of
  sound of the *geopotential* altitude ``H`` over its first three layers (troposphere to 11 km,
  isothermal layer to 20 km, the first stratospheric layer to 32 km), optionally on a hot or
  cold day (a temperature offset ``dT``; the pressure then follows from the hydrostatic equation
  with the shifted temperature, sea-level pressure unchanged).
* :class:`TableAtmosphere` — a measured or user-given table of altitude and density (and
  optionally pressure and temperature), interpolated by a monotone piecewise-cubic Hermite
  spline (PCHIP): C¹, and between two rows it never leaves the range of their values.

The model sees the geometric altitude ``h = -z`` (NED, m above the sea-level datum);
:func:`geopotential_altitude` converts it for the standard atmosphere,
``H = r0 h / (r0 + h)`` with the standard's Earth radius ``r0 = 6 356 766 m``. Outside an
atmosphere's :attr:`~StandardAtmosphere.altitude_range` its numbers are not defined; the
simulator stops a run there (labelled partial) rather than report an extrapolation.

:class:`AtmosphereSpec` is the ``[atmosphere]`` table of a parameter file
(:class:`~airship_casadi.params.AirshipParams`), which the model turns into one of the three
with :meth:`AtmosphereSpec.build`; the envelope's pressure height is part of it
(``docs/model.md``, "Atmosphere").

Examples
--------
>>> isa = StandardAtmosphere()
>>> round(float(isa.density(11000.0)), 6), round(float(isa.pressure(11000.0)), 1)
(0.363918, 22632.0)
>>> hot = StandardAtmosphere(offset=15.0)  # ISA + 15 K
>>> bool(hot.density_at(1000.0) < isa.density_at(1000.0))
True
>>> import casadi as ca
>>> h = ca.SX.sym("h")
>>> rho = ca.Function("rho", [h], [isa.density_at(h)])
>>> round(float(rho(1000.0)), 5)
1.11166
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property, partial
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from . import validation
from .errors import ParameterError

__all__ = [
    "ConstantAtmosphere",
    "StandardAtmosphere",
    "TableAtmosphere",
    "AtmosphereSpec",
    "ATMOSPHERE_MODELS",
    "geopotential_altitude",
    "geometric_altitude",
    "EARTH_RADIUS",
    "G0",
    "R_AIR",
    "GAMMA_AIR",
    "ISA_LAYERS",
    "MAX_OFFSET",
]

choice = partial(validation.choice, error=ParameterError)  # the airship's parameters
finite = partial(validation.finite, error=ParameterError)

#: The ``model`` values of :class:`AtmosphereSpec`.
ATMOSPHERE_MODELS = ("constant", "isa", "table")
#: Earth radius of the geopotential conversion (m; ISO 2533, US 1976).
EARTH_RADIUS = 6_356_766.0
#: Standard gravity of the geopotential altitude (m/s^2).
G0 = 9.80665
#: Specific gas constant of dry air (J/(kg K); ISO 2533: 287.05287).
R_AIR = 287.05287
#: Ratio of specific heats of air (ISO 2533: 1.4).
GAMMA_AIR = 1.4
#: The standard's layers used here: (base geopotential altitude (m), base temperature (K) of the
#: standard day, lapse rate (K/m)); the last layer ends at 32 km. The troposphere's formula
#: holds down to -2 km, where the standard's tables start.
ISA_LAYERS: tuple[tuple[float, float, float], ...] = (
    (0.0, 288.15, -0.0065),
    (11000.0, 216.65, 0.0),
    (20000.0, 216.65, 0.001),
)
_ISA_RANGE = (-2000.0, 32000.0)  # geopotential altitude, m
_P0 = 101325.0  # Pa, sea-level pressure
#: Largest temperature offset of a hot or cold day accepted (K): the hottest and coldest days
#: on record are about 60 K from the standard's.
MAX_OFFSET = 100.0


def geopotential_altitude(h):
    """Geopotential altitude ``H = r0 h / (r0 + h)`` (m) of the geometric altitude ``h`` (m).

    Works on floats, NumPy arrays and CasADi expressions (``r0`` = :data:`EARTH_RADIUS`).

    Examples
    --------
    >>> round(geopotential_altitude(20000.0), 3)
    19937.272
    """
    return EARTH_RADIUS * h / (EARTH_RADIUS + h)


def geometric_altitude(H):
    """Geometric altitude ``h = r0 H / (r0 - H)`` (m) of the geopotential altitude ``H`` (m);
    the inverse of :func:`geopotential_altitude`."""
    return EARTH_RADIUS * H / (EARTH_RADIUS - H)


def _is_casadi(*values) -> bool:
    return any(isinstance(v, (ca.SX, ca.MX, ca.DM)) for v in values)


def _where(cond, a, b):
    """``a`` where ``cond`` else ``b``: CasADi's ``if_else`` on expressions, NumPy otherwise."""
    if _is_casadi(cond, a, b):
        return ca.if_else(cond, a, b)
    return np.where(cond, a, b)


def _exp(x):
    return ca.exp(x) if _is_casadi(x) else np.exp(x)


def _numeric(value):
    """A float for a scalar, an array otherwise (NumPy results of the numeric path)."""
    arr = np.asarray(value, dtype=float)
    return float(arr) if arr.ndim == 0 else arr


@dataclass(frozen=True)
class ConstantAtmosphere:
    """One air density at every altitude: the paper's model (the default).

    Parameters
    ----------
    density : float
        Air density (kg/m^3, > 0).
    """

    density: float = 1.225

    kind = "constant"
    #: Geometric altitudes (m) where the atmosphere is defined: all.
    altitude_range = (-math.inf, math.inf)

    def __post_init__(self) -> None:
        if finite("atmosphere density", self.density, "kg/m^3") <= 0:
            raise ParameterError(f"atmosphere density must be > 0 kg/m^3, got {self.density}")

    def density_at(self, h):
        """The density (kg/m^3) at the geometric altitude ``h`` (m): the constant itself (a
        float, so a model built with it holds exactly the paper's numbers)."""
        return self.density


@dataclass(frozen=True)
class StandardAtmosphere:
    """The International Standard Atmosphere (ISO 2533 / US 1976) up to 32 km, with an optional
    temperature offset for hot or cold days.

    With the layers' base altitudes ``H_b``, lapse rates ``L_b`` and the day's base temperatures
    ``T_b + dT``: ``T = T_b + dT + L_b (H - H_b)``, and the hydrostatic equation
    ``dp/dH = -g0 p / (R T)`` integrated layer by layer from ``p0 = 101325 Pa`` at ``H = 0``
    gives ``p = p_b (T / (T_b + dT))^(-g0 / (R L_b))`` in a gradient layer and
    ``p = p_b exp(-g0 (H - H_b) / (R T))`` in the isothermal one; ``rho = p / (R T)``,
    ``a = sqrt(gamma R T)``. Methods take the *geopotential* altitude ``H`` (m); the ``*_at``
    methods the geometric altitude (m, the model's ``-z``).

    Parameters
    ----------
    offset : float
        Temperature offset ``dT`` of the day (K, within ±:data:`MAX_OFFSET`): 0 for the
        standard day, > 0 hot, < 0 cold.

    Examples
    --------
    >>> isa = StandardAtmosphere()
    >>> float(isa.temperature(0.0)), round(float(isa.speed_of_sound(0.0)), 2)
    (288.15, 340.29)
    """

    offset: float = 0.0

    kind = "isa"

    def __post_init__(self) -> None:
        dT = finite("atmosphere isa_offset", self.offset, "K")
        if abs(dT) > MAX_OFFSET:
            raise ParameterError(
                f"atmosphere isa_offset must be within [-{MAX_OFFSET:g}, {MAX_OFFSET:g}] K, "
                f"got {dT:g}"
            )
        object.__setattr__(self, "offset", dT)

    @cached_property
    def _bases(self) -> tuple[tuple[float, float, float, float], ...]:
        """Per layer: (base altitude H_b, the day's base temperature, lapse rate, base
        pressure), the pressures chained from p0 by the closed forms."""
        out, p_b = [], _P0
        for i, (H_b, T_b, L) in enumerate(ISA_LAYERS):
            T_b = T_b + self.offset
            out.append((H_b, T_b, L, p_b))
            if i + 1 < len(ISA_LAYERS):
                p_b = self._layer_pressure(ISA_LAYERS[i + 1][0], H_b, T_b, L, p_b)
        return tuple(out)

    @staticmethod
    def _layer_pressure(H, H_b, T_b, L, p_b):
        if L == 0.0:
            return p_b * _exp(-G0 * (H - H_b) / (R_AIR * T_b))
        return p_b * ((T_b + L * (H - H_b)) / T_b) ** (-G0 / (R_AIR * L))

    @property
    def altitude_range(self) -> tuple[float, float]:
        """Geometric altitudes (m) where the atmosphere is defined: -2 km to 32 km geopotential."""
        return tuple(geometric_altitude(H) for H in _ISA_RANGE)  # type: ignore[return-value]

    def _piecewise(self, H, per_layer):
        """``per_layer(layer)`` in the layer holding ``H``: the first layer below 11 km, the last
        from 20 km up."""
        layers = self._bases
        value = per_layer(layers[-1])
        for layer, nxt in zip(layers[-2::-1], layers[:0:-1]):
            value = _where(nxt[0] > H, per_layer(layer), value)
        return value

    def _out(self, H, value):
        return value if _is_casadi(H) else _numeric(value)

    def temperature(self, H):
        """Temperature (K) at the geopotential altitude ``H`` (m)."""
        H = H if _is_casadi(H) else np.asarray(H, dtype=float)
        return self._out(H, self._piecewise(H, lambda b: b[1] + b[2] * (H - b[0])))

    def pressure(self, H):
        """Pressure (Pa) at the geopotential altitude ``H`` (m)."""
        H = H if _is_casadi(H) else np.asarray(H, dtype=float)
        return self._out(H, self._piecewise(H, lambda b: self._layer_pressure(H, *b)))

    def density(self, H):
        """Density ``p / (R T)`` (kg/m^3) at the geopotential altitude ``H`` (m)."""
        H = H if _is_casadi(H) else np.asarray(H, dtype=float)
        return self._out(
            H,
            self._piecewise(
                H, lambda b: self._layer_pressure(H, *b) / (R_AIR * (b[1] + b[2] * (H - b[0])))
            ),
        )

    def speed_of_sound(self, H):
        """Speed of sound ``sqrt(gamma R T)`` (m/s) at the geopotential altitude ``H`` (m)."""
        T = self.temperature(H)
        return ca.sqrt(GAMMA_AIR * R_AIR * T) if _is_casadi(T) else np.sqrt(GAMMA_AIR * R_AIR * T)

    def density_at(self, h):
        """Density (kg/m^3) at the geometric altitude ``h`` (m)."""
        return self.density(geopotential_altitude(h))

    def pressure_at(self, h):
        """Pressure (Pa) at the geometric altitude ``h`` (m)."""
        return self.pressure(geopotential_altitude(h))

    def temperature_at(self, h):
        """Temperature (K) at the geometric altitude ``h`` (m)."""
        return self.temperature(geopotential_altitude(h))


#: Columns of a table file: name in the CSV header, unit, required.
TABLE_COLUMNS = (
    ("altitude_m", "m", True),
    ("density_kg_m3", "kg/m^3", True),
    ("pressure_pa", "Pa", False),
    ("temperature_k", "K", False),
)


def _pchip_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The node slopes of the monotone piecewise-cubic Hermite interpolant of Fritsch and Carlson
    (weighted harmonic means of the secants, zero at a local extremum; three-point ends limited
    to keep monotonicity), as SciPy's ``PchipInterpolator``."""
    from scipy.interpolate import PchipInterpolator

    return PchipInterpolator(x, y).derivative()(x)


@dataclass(frozen=True)
class TableAtmosphere:
    """An atmosphere given as a table of geometric altitude and density (pressure and temperature
    optional), interpolated by a monotone cubic Hermite spline (PCHIP).

    Rows must have strictly increasing altitudes, positive values, a density that does not
    increase with altitude and (if given) a strictly decreasing pressure — the hydrostatic
    equation's and a statically stable atmosphere's orders; a row that breaks a rule is refused
    by number (:class:`~airship_casadi.errors.ParameterError`). The interpolant is C¹ and keeps
    each interval's values between its two rows, so the density is monotone like the table.

    Parameters
    ----------
    altitude : sequence of float
        Geometric altitudes (m above the datum; the model's ``-z``), at least two.
    density : sequence of float
        Air density at each altitude (kg/m^3).
    pressure, temperature : sequence of float, optional
        Pressure (Pa) and temperature (K) at each altitude.
    source : str
        Where the table came from (named in error messages).

    Examples
    --------
    >>> t = TableAtmosphere((0.0, 1000.0, 2000.0), (1.225, 1.112, 1.007))
    >>> round(float(t.density_at(1000.0)), 3), t.altitude_range
    (1.112, (0.0, 2000.0))
    """

    altitude: Sequence[float]
    density: Sequence[float]
    pressure: Sequence[float] | None = None
    temperature: Sequence[float] | None = None
    source: str = "atmosphere table"

    kind = "table"

    def __post_init__(self) -> None:
        where = self.source
        columns = {"altitude": self.altitude, "density": self.density}
        for name in ("pressure", "temperature"):
            if getattr(self, name) is not None:
                columns[name] = getattr(self, name)
        arrays = {}
        n = None
        for name, values in columns.items():
            try:
                arr = np.asarray(values, dtype=float).ravel()
            except (TypeError, ValueError):
                raise ParameterError(f"{where}: {name} must be numbers, got {values!r}") from None
            if n is None:
                n = arr.size
            if arr.size != n:
                raise ParameterError(
                    f"{where}: {name} has {arr.size} rows, altitude has {n}; give one per row"
                )
            arrays[name] = arr
        if n < 2:
            raise ParameterError(f"{where}: the table needs at least 2 rows, got {n}")
        for i in range(n):
            for name, arr in arrays.items():
                if not math.isfinite(arr[i]):
                    raise ParameterError(f"{where}: row {i + 1}: {name} must be finite")
                if name != "altitude" and arr[i] <= 0:
                    raise ParameterError(
                        f"{where}: row {i + 1}: {name} must be > 0, got {arr[i]:g}"
                    )
            if i == 0:
                continue
            alt = arrays["altitude"]
            if alt[i] <= alt[i - 1]:
                raise ParameterError(
                    f"{where}: row {i + 1}: altitudes must increase strictly, got {alt[i]:g} m "
                    f"after {alt[i - 1]:g} m"
                )
            rho = arrays["density"]
            if rho[i] > rho[i - 1]:
                raise ParameterError(
                    f"{where}: row {i + 1}: density must not increase with altitude, got "
                    f"{rho[i]:g} kg/m^3 after {rho[i - 1]:g} kg/m^3"
                )
            if "pressure" in arrays and arrays["pressure"][i] >= arrays["pressure"][i - 1]:
                raise ParameterError(
                    f"{where}: row {i + 1}: pressure must decrease with altitude, got "
                    f"{arrays['pressure'][i]:g} Pa after {arrays['pressure'][i - 1]:g} Pa"
                )
        for name, arr in arrays.items():
            object.__setattr__(self, name, tuple(float(v) for v in arr))

    @classmethod
    def from_csv(cls, path: str | Path) -> TableAtmosphere:
        """Read a table from the CSV file ``path``: a header naming the columns ``altitude_m``,
        ``density_kg_m3`` and optionally ``pressure_pa``, ``temperature_k`` (any order), then one
        row per altitude. Errors name the file and the row."""
        path = Path(path)
        try:
            with path.open(newline="", encoding="utf-8-sig") as fh:
                rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
        except OSError as exc:
            raise ParameterError(f"atmosphere table {path}: cannot be read ({exc})") from None
        if not rows:
            raise ParameterError(f"atmosphere table {path}: empty")
        header = [h.strip() for h in rows[0]]
        known = [c[0] for c in TABLE_COLUMNS]
        unknown = [h for h in header if h not in known]
        if unknown:
            raise ParameterError(
                f"atmosphere table {path}: unknown column(s) {unknown}; allowed: {known}"
            )
        for name, _, required in TABLE_COLUMNS:
            if required and name not in header:
                raise ParameterError(f"atmosphere table {path}: missing column {name!r}")
        values: dict[str, list[float]] = {h: [] for h in header}
        for i, row in enumerate(rows[1:], start=1):
            if len(row) != len(header):
                raise ParameterError(
                    f"atmosphere table {path}: row {i}: {len(row)} values, header has {len(header)}"
                )
            for h, text in zip(header, row):
                try:
                    values[h].append(float(text))
                except ValueError:
                    raise ParameterError(
                        f"atmosphere table {path}: row {i}: {h} must be a number, got {text!r}"
                    ) from None
        return cls(
            values["altitude_m"],
            values["density_kg_m3"],
            values.get("pressure_pa"),
            values.get("temperature_k"),
            source=f"atmosphere table {path}",
        )

    @property
    def altitude_range(self) -> tuple[float, float]:
        """Geometric altitudes (m) where the table is defined: its first and last rows."""
        return (self.altitude[0], self.altitude[-1])

    @cached_property
    def _functions(self) -> dict[str, ca.Function]:
        """One SX Function ``h -> value`` per column: the PCHIP cubic of the interval holding
        ``h`` (the end intervals' cubics outside the table)."""
        x = np.array(self.altitude)
        h = ca.SX.sym("h")
        out = {}
        for name in ("density", "pressure", "temperature"):
            y = getattr(self, name)
            if y is None:
                continue
            y = np.array(y)
            d = _pchip_slopes(x, y)
            value = None
            for i in range(x.size - 2, -1, -1):
                dx = x[i + 1] - x[i]
                t = (h - x[i]) / dx
                h00, h10 = (1 + 2 * t) * (1 - t) ** 2, t * (1 - t) ** 2
                h01, h11 = t * t * (3 - 2 * t), t * t * (t - 1)
                cubic = h00 * y[i] + h10 * dx * d[i] + h01 * y[i + 1] + h11 * dx * d[i + 1]
                value = cubic if value is None else ca.if_else(h < x[i + 1], cubic, value)
            out[name] = ca.Function(f"table_{name}", [h], [value])
        return out

    def _evaluate(self, name: str, h):
        fn = self._functions.get(name)
        if fn is None:
            raise ParameterError(f"{self.source} has no {name} column")
        if _is_casadi(h):
            return fn(h)
        arr = np.asarray(h, dtype=float)
        flat = np.asarray(fn.map(max(arr.size, 1))(arr.reshape(1, -1))).ravel()
        return _numeric(flat.reshape(arr.shape))

    def density_at(self, h):
        """Density (kg/m^3) at the geometric altitude ``h`` (m)."""
        return self._evaluate("density", h)

    def pressure_at(self, h):
        """Pressure (Pa) at the geometric altitude ``h`` (m), if the table has it."""
        return self._evaluate("pressure", h)

    def temperature_at(self, h):
        """Temperature (K) at the geometric altitude ``h`` (m), if the table has it."""
        return self._evaluate("temperature", h)


Atmosphere = ConstantAtmosphere | StandardAtmosphere | TableAtmosphere


@dataclass(frozen=True)
class AtmosphereSpec:
    """The ``[atmosphere]`` table of a parameter file: which atmosphere the airship flies in and
    the envelope's pressure height (``docs/model.md``, "Atmosphere").

    Parameters
    ----------
    model : str
        ``"constant"`` (default: the airship's ``air_density`` at every altitude, the paper's),
        ``"isa"`` (the standard atmosphere) or ``"table"`` (the CSV file ``table``).
    isa_offset : float
        Temperature offset of the day (K; ``"isa"`` only; within ±:data:`MAX_OFFSET`).
    table : str
        The CSV file of a ``"table"`` atmosphere (:meth:`TableAtmosphere.from_csv`); ``""``
        otherwise. A relative path in a parameter file is relative to that file.
    pressure_height : float
        Geometric altitude (m) where the lifting gas, at ambient pressure and temperature, fills
        the envelope; above it gas is valved (default 0: the gas fills the envelope at sea
        level). Within the atmosphere's range; no effect with ``"constant"``.
    """

    model: str = "constant"
    isa_offset: float = 0.0
    table: str = ""
    pressure_height: float = 0.0
    _table: TableAtmosphere | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        choice("atmosphere.model", self.model, ATMOSPHERE_MODELS)
        object.__setattr__(
            self, "isa_offset", finite("atmosphere.isa_offset", self.isa_offset, "K")
        )
        object.__setattr__(
            self, "pressure_height", finite("atmosphere.pressure_height", self.pressure_height, "m")
        )
        if not isinstance(self.table, str):
            raise ParameterError(f"atmosphere.table must be a file name, got {self.table!r}")
        if self.model != "isa" and self.isa_offset != 0.0:
            raise ParameterError(
                f"atmosphere.isa_offset applies to model 'isa' only, got {self.isa_offset:g} K "
                f"with model {self.model!r}"
            )
        if (self.model == "table") != bool(self.table):
            raise ParameterError(
                "atmosphere.table: give the CSV file with model 'table' (and only then), got "
                f"model {self.model!r} and table {self.table!r}"
            )
        if self.model == "table":
            object.__setattr__(self, "_table", TableAtmosphere.from_csv(self.table))
        if self.model != "constant":
            lo, hi = self.build(1.0).altitude_range
            if not lo <= self.pressure_height <= hi:
                raise ParameterError(
                    f"atmosphere.pressure_height must lie within the atmosphere's range "
                    f"[{lo:g}, {hi:g}] m, got {self.pressure_height:g} m"
                )

    @property
    def is_constant(self) -> bool:
        """Whether the density is the same at every altitude (the paper's model)."""
        return self.model == "constant"

    def build(self, air_density: float) -> Atmosphere:
        """The atmosphere this spec describes; ``air_density`` (kg/m^3) is the constant one's."""
        if self.model == "constant":
            return ConstantAtmosphere(air_density)
        if self.model == "isa":
            return StandardAtmosphere(self.isa_offset)
        return self._table

    def to_dict(self) -> dict[str, Any]:
        """The plain-data form (TOML keys)."""
        return {
            "model": self.model,
            "isa_offset": self.isa_offset,
            "table": self.table,
            "pressure_height": self.pressure_height,
        }
