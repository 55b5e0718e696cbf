"""Wind fields from a written specification: a small TOML file or an inline form (the command
line's ``--wind-field``; the forms are documented in ``docs/wind.md``).

A specification is a sum of *parts*, each of a type (:data:`FIELD_TYPES`, a registry that
plug-ins add types to: :class:`FieldType`) with its keys; angles are given in degrees (keys
ending in ``_deg``), everything else in SI units, NED.

**TOML file** — one ``[[field]]`` table per part::

    [[field]]
    type = "boundary_layer"
    speed = 5.0  # m/s at the reference height
    height = 10.0  # m
    direction_deg = 180.0  # blowing towards the south (a north wind)

    [[field]]
    type = "gust"
    amplitude = [0.0, 3.0, 0.0]
    start = 50.0
    length = 20.0

**Inline form** — the parts joined by ``+``, each ``type(key=value, ...)`` with TOML values::

    boundary_layer(speed=5, height=10, direction_deg=180) + gust(
        amplitude=[0, 3, 0], start=50, length=20
    )

Every error is one :class:`~airship_casadi.errors.InputError` line naming the part and the
key.
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

from ..errors import InputError
from ..registry import Registry
from ..validation import read_toml
from .fields import (
    BoundaryLayer,
    Downburst,
    LinearShear,
    ShearLine,
    SumField,
    ThermalColumn,
    UniformWind,
    WindField,
)
from .profiles import DrydenTurbulence, OneMinusCosineGust, RampWind, SteadyWind, StepWind

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

__all__ = ["FIELD_TYPES", "FieldType", "field_from_parts", "parse_field", "load_field"]


class FieldType(NamedTuple):
    """A type of wind-field part: how the parser builds it from its keys.

    Parameters
    ----------
    build : callable
        Builds the part (a :class:`~airship_casadi.wind.fields.WindField`) from the keys as
        keyword arguments; keys ending in ``_deg`` are angles in degrees, passed in radians
        without the suffix.
    required : tuple of str
        The keys a part must give.
    optional : tuple of str
        The keys it may give.
    integers : tuple of str
        Keys whose values are integers (the others are numbers or lists of numbers).
    texts : tuple of str
        Keys whose values are strings.
    """

    build: Callable[..., WindField]
    required: tuple[str, ...] = ()
    optional: tuple[str, ...] = ()
    integers: tuple[str, ...] = ()
    texts: tuple[str, ...] = ()


def _uniform(profile):
    return lambda **kw: UniformWind(profile(**kw))


#: The types of wind-field parts by name (:class:`FieldType` entries): the ``type`` of a
#: ``[[field]]`` table, the ``TYPE`` of the inline form. A plug-in registers its own with
#: ``FIELD_TYPES.register("name", FieldType(build, required, optional), help="...")``.
FIELD_TYPES = Registry("wind field type")
for _name, _type, _help in (
    ("steady", FieldType(_uniform(SteadyWind), ("velocity",)), "steady uniform wind"),
    (
        "gust",
        FieldType(_uniform(OneMinusCosineGust), ("amplitude", "start", "length")),
        "uniform 1-cosine gust",
    ),
    (
        "step",
        FieldType(_uniform(StepWind), ("change", "time"), ("rise_time",)),
        "uniform step of the wind",
    ),
    ("ramp", FieldType(_uniform(RampWind), ("change", "start", "end")), "uniform wind ramp"),
    (
        "dryden",
        FieldType(
            _uniform(DrydenTurbulence),
            ("sigma", "length", "airspeed"),
            ("seed", "n_modes"),
            integers=("seed", "n_modes"),
        ),
        "uniform Dryden turbulence (frozen field flown through)",
    ),
    (
        "boundary_layer",
        FieldType(
            BoundaryLayer,
            ("speed",),
            ("height", "direction_deg", "law", "exponent", "roughness", "floor"),
            texts=("law",),
        ),
        "wind speed growing with height above the ground (power or log law)",
    ),
    (
        "linear_shear",
        FieldType(LinearShear, ("gradient",), ("velocity", "origin")),
        "wind changing linearly with position",
    ),
    (
        "shear_line",
        FieldType(ShearLine, ("before", "after"), ("normal_deg", "offset", "width", "speed")),
        "a front: one wind before a line, another after it",
    ),
    (
        "downburst",
        FieldType(
            Downburst, (), ("center", "radius", "core_speed", "outflow_depth", "ground_layer")
        ),
        "a downburst: a column of sinking air spreading out near the ground",
    ),
    (
        "thermal",
        FieldType(ThermalColumn, (), ("center", "radius", "updraft")),
        "a thermal: a column of rising air",
    ),
):
    FIELD_TYPES.register(_name, _type, help=_help)
del _name, _type, _help


def _number_like(value) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, (int, float)):
        return True
    return isinstance(value, list) and all(_number_like(v) for v in value)


def _part(i: int, table: Any) -> WindField:
    where = f"wind field part {i + 1}"
    if not isinstance(table, dict):
        raise InputError(f"{where} must be a table of keys, got {table!r}")
    kind = table.get("type")
    if kind not in FIELD_TYPES:
        raise InputError(f"{where}: key 'type' must be one of {sorted(FIELD_TYPES)}, got {kind!r}")
    where = f"{where} ({kind})"
    part = FIELD_TYPES.get(kind)
    keys = {k: v for k, v in table.items() if k != "type"}
    unknown = sorted(set(keys) - set(part.required) - set(part.optional))
    if unknown:
        raise InputError(
            f"{where}: unknown key(s) {unknown}; keys are {list(part.required + part.optional)}"
        )
    missing = [k for k in part.required if k not in keys]
    if missing:
        raise InputError(f"{where}: missing key(s) {missing}")
    args = {}
    for key, value in keys.items():
        if key in part.texts:
            if not isinstance(value, str):
                raise InputError(f"{where}: key {key!r} must be a string, got {value!r}")
            args[key] = value
            continue
        if key in part.integers:
            if isinstance(value, bool) or not isinstance(value, int):
                raise InputError(f"{where}: key {key!r} must be an integer, got {value!r}")
        elif not _number_like(value):
            raise InputError(f"{where}: key {key!r} must be numbers, got {value!r}")
        if key.endswith("_deg"):
            args[key[: -len("_deg")]] = math.radians(value)
        else:
            args[key] = value
    try:
        return part.build(**args)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


def field_from_parts(parts: list) -> WindField:
    """The field of the parts ``parts`` (a list of tables, each with a ``type`` and its keys, as
    in the TOML form): one part as itself, several as their :class:`SumField`."""
    if not isinstance(parts, list) or not parts:
        raise InputError("a wind field needs at least one part ([[field]] tables)")
    fields = [_part(i, t) for i, t in enumerate(parts)]
    return fields[0] if len(fields) == 1 else SumField(fields)


_INLINE = re.compile(r"^\s*([A-Za-z_]+)\s*\((.*)\)\s*$", re.DOTALL)


def _split_parts(text: str) -> list[str]:
    """``text`` split at the ``+`` signs outside parentheses and brackets."""
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth -= 1
        if ch == "+" and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    return parts + [text[start:]]


def parse_field(text: str) -> WindField:
    """The field of the inline form ``text`` (module docstring), e.g.
    ``"boundary_layer(speed=5, height=10) + gust(amplitude=[0, 3, 0], start=50, length=20)"``.

    Examples
    --------
    >>> f = parse_field("boundary_layer(speed=5, height=10, direction_deg=90)")
    >>> [round(float(v), 6) for v in f([0.0, 0.0, -10.0], 0.0)[0]]
    [0.0, 5.0, 0.0]
    """
    tables = []
    for i, chunk in enumerate(_split_parts(text)):
        found = _INLINE.match(chunk)
        if not found:
            raise InputError(
                f"wind field part {i + 1}: expected TYPE(key=value, ...), got {chunk.strip()!r}"
            )
        kind, body = found.groups()
        try:
            table = tomllib.loads(f"part = {{{body.strip()}}}")["part"]
        except tomllib.TOMLDecodeError as exc:
            raise InputError(
                f"wind field part {i + 1} ({kind}): the keys must read key=value, ... with TOML "
                f"values: {exc}"
            ) from None
        if "type" in table:
            raise InputError(f"wind field part {i + 1} ({kind}): 'type' is the name before (")
        tables.append({"type": kind, **table})
    return field_from_parts(tables)


def load_field(spec: str | Path) -> WindField:
    """The field of ``spec``: a TOML file (a path ending in ``.toml``, or an existing file) with
    ``[[field]]`` tables, or else the inline form (:func:`parse_field`)."""
    path = Path(spec)
    if str(spec).endswith(".toml") or ("(" not in str(spec) and _is_file(path)):
        data = read_toml(path, "wind field file")
        unknown = sorted(set(data) - {"field"})
        if unknown:
            raise InputError(f"{path}: unknown key(s) {unknown}; the parts are [[field]] tables")
        try:
            return field_from_parts(data.get("field"))
        except InputError as exc:
            raise InputError(f"{path}: {exc}") from None
    return parse_field(str(spec))


def _is_file(path: Path) -> bool:
    """Whether ``path`` names an existing file (a text too long for a file name does not)."""
    try:
        return path.is_file()
    except OSError:
        return False
