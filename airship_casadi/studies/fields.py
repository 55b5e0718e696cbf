"""The fields a study's axes vary: paths into the airship's parameters, and the jobs' own fields.

A :class:`Field` is one named input of a case with its type (``float``, ``int`` or ``str``) and
unit; :meth:`Field.coerce` checks a value against it.

**Parameter paths** name one scalar of the parameter set (:meth:`AirshipParams.to_dict` form),
dot-separated: ``rigid_cm.z``, ``air_density``, ``aero.CM1``, ``buoyancy.center.x``. Parts in
lists are named: ``tanks.main.capacity``, ``engines.tail.burn_rate``, ``ballonets.fore.volume``;
``tank.<field>`` is the only tank of a one-tank airship. The components ``x``, ``y``, ``z`` of a
tank are those of its full-tank CM (``tank.x`` = ``tanks.main.full_cm.x``), of an engine those of
its position, of a ballonet those of its centre; of any other 3-vector its components. Moving a
tank moves only the tank (the rigid part keeps its CM); changing a capacity keeps the tank's fill
fraction.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import InputError
from ..params import AirshipParams

__all__ = ["Field", "KINDS", "parameter_field", "parameter_slot", "with_parameters"]

#: The value types a field may have.
KINDS = (float, int, str)
_AXES = ("x", "y", "z")
#: The vector that ``x``/``y``/``z`` of a named part stand for.
_VECTOR_OF = {"tanks": "full_cm", "engines": "position", "ballonets": "center"}
#: Units of parameter keys (SI); other keys (aerodynamic coefficients, shares) are listed bare.
_UNITS = {
    "full_cm": "m",
    "position": "m",
    "rigid_cm": "m",
    "center": "m",
    "footprint": "m",
    "capacity": "kg",
    "fuel": "kg",
    "rigid_mass": "kg",
    "dry_threshold": "kg",
    "fuel_density": "kg/m^3",
    "air_density": "kg/m^3",
    "gas_density": "kg/m^3",
    "volume": "m^3",
    "gravity": "m/s^2",
    "ref_area": "m^2",
    "ref_length": "m",
    "burn_rate": "kg/(N s)",
    "thrust_smoothing": "N",
}


@dataclass(frozen=True)
class Field:
    """One input of a study's cases.

    Parameters
    ----------
    name : str
        The field's name (a parameter path or a job field, e.g. ``fuel_fraction``).
    kind : type
        ``float``, ``int`` or ``str``.
    unit : str
        SI unit (``""`` if none).
    description : str
        What it sets, for the docs and the column dictionary.
    choices : tuple of str
        The allowed values of a ``str`` field (empty: any string).
    """

    name: str
    kind: type = float
    unit: str = ""
    description: str = ""
    choices: tuple[str, ...] = ()

    def coerce(self, value: Any, where: str) -> float | int | str:
        """``value`` as this field's type, or :class:`~airship_casadi.errors.InputError` naming
        ``where`` (the spec key) if it is not one.

        Parameters
        ----------
        value : Any
            The value from the spec (or a random draw).
        where : str
            The spec key, for the message (e.g. ``grid.fuel_fraction``).

        Returns
        -------
        float, int or str
        """
        if self.kind is str:
            if not isinstance(value, str):
                raise InputError(f"{where} must be a name (string), got {value!r}")
            if self.choices and value not in self.choices:
                raise InputError(f"{where} must be one of {list(self.choices)}, got {value!r}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            what = "an integer" if self.kind is int else "a number"
            raise InputError(f"{where} must be {what}{_unit(self.unit)}, got {value!r}")
        if not math.isfinite(value):
            raise InputError(f"{where} must be finite, got {value!r}")
        if self.kind is int:
            if int(value) != value:
                raise InputError(f"{where} must be an integer, got {value!r}")
            return int(value)
        return float(value)


def _unit(unit: str) -> str:
    return f" ({unit})" if unit else ""


def _named_parts(value: Any) -> bool:
    """Whether ``value`` is a list of named tables (tanks, engines, ballonets …)."""
    return isinstance(value, list) and all(isinstance(v, dict) and "name" in v for v in value)


def _locate(data: dict, path: str) -> tuple[Any, Any, Any, str]:
    """(container, key, value, name of the last table key) of the scalar ``path`` names in the
    parameter data ``data``."""
    parts = path.split(".")
    node: Any = data
    owner = None
    if parts[0] == "tank":
        tanks = data["tanks"]
        if len(tanks) != 1:
            names = [t["name"] for t in tanks]
            raise InputError(
                f"'tank.' names the only tank, but the airship has the tanks {names}: "
                f"write tanks.<name>.{'.'.join(parts[1:]) or '<field>'}"
            )
        node, owner, parts = tanks[0], "tanks", parts[1:]
    elif _named_parts(data.get(parts[0])):
        items = {it["name"]: it for it in data[parts[0]]}
        if len(parts) < 3 or parts[1] not in items:
            raise InputError(
                f"{parts[0]}.<name>.<field> needs one of the names {list(items)}, got {path!r}"
            )
        node, owner, parts = items[parts[1]], parts[0], parts[2:]
    if not parts or not all(parts):
        raise InputError(f"{path!r} does not name a parameter")
    if owner in _VECTOR_OF and parts[0] in _AXES:
        parts = [_VECTOR_OF[owner], *parts]
    container, key, name = None, None, ""
    for part in parts:
        if isinstance(node, dict) and part in node:
            container, key, name = node, part, part
        elif isinstance(node, list) and len(node) == 3 and part in _AXES:
            container, key = node, _AXES.index(part)
        else:
            raise InputError(f"{path!r} does not name a parameter (no {part!r} there)")
        node = container[key]
    if isinstance(node, bool) or not isinstance(node, (int, float, str)):
        raise InputError(
            f"{path!r} is not one number or name of the parameters; name a component "
            "(.x, .y, .z) or a field inside it"
        )
    return container, key, node, name


def parameter_field(path: str, data: Mapping) -> Field:
    """The :class:`Field` of the parameter path ``path`` (module docstring) in the parameter data
    ``data`` (:meth:`AirshipParams.to_dict` form, lists for vectors).

    Parameters
    ----------
    path : str
        E.g. ``tank.x``, ``rigid_cm.z``, ``aero.CM1``.
    data : mapping
        The base parameter set, plain data.

    Returns
    -------
    Field
        A ``float`` field (a ``str`` field for names such as ``buoyancy.mode``).

    Raises
    ------
    InputError
        If ``path`` names no scalar of ``data``.

    Examples
    --------
    >>> import json
    >>> data = json.loads(json.dumps(AirshipParams.as500().to_dict()))
    >>> parameter_field("tank.x", data)
    Field(name='tank.x', kind=<class 'float'>, unit='m', description='parameter tank.x', choices=())
    """
    _, _, value, name = _locate(data, path)  # type: ignore[arg-type]
    kind = str if isinstance(value, str) else float
    return Field(path, kind, _UNITS.get(name, ""), f"parameter {path}")


def parameter_slot(path: str, data: Mapping) -> tuple[str, ...]:
    """Where the parameter path ``path`` points in ``data``: the keys from the top of the
    parameter data to the scalar (list entries by their ``name``, vector components by index).
    Two paths with equal slots name one number (``tank.x`` and ``tanks.main.full_cm.x``).

    Parameters
    ----------
    path : str
        A parameter path (module docstring).
    data : mapping
        The base parameter set, plain data.

    Returns
    -------
    tuple of str

    Examples
    --------
    >>> import json
    >>> data = json.loads(json.dumps(AirshipParams.as500().to_dict()))
    >>> parameter_slot("tank.x", data) == parameter_slot("tanks.main.full_cm.x", data)
    True
    """
    container, key, _, _ = _locate(dict(data), path)
    found = _path_to(dict(data), container)
    if found is None:  # pragma: no cover - _locate only returns containers inside data
        raise InputError(f"{path!r} does not name a parameter")
    return (*found, str(key))


def _path_to(node: Any, target: Any) -> tuple[str, ...] | None:
    """The keys from ``node`` down to the object ``target`` (by identity), or None."""
    if node is target:
        return ()
    children = (
        node.items()
        if isinstance(node, dict)
        else (
            (str(v.get("name", i)) if isinstance(v, dict) else str(i), v)
            for i, v in enumerate(node)
        )
        if isinstance(node, list)
        else ()
    )
    for key, child in children:
        if isinstance(child, (dict, list)):
            found = _path_to(child, target)
            if found is not None:
                return (str(key), *found)
    return None


def with_parameters(data: Mapping, values: Mapping[str, Any]) -> AirshipParams:
    """The airship of the parameter data ``data`` with the parameter paths ``values`` set.

    Parameters
    ----------
    data : mapping
        The base parameter set, plain data (not modified).
    values : mapping path -> value
        Parameter paths (module docstring) and their values (SI).

    Returns
    -------
    AirshipParams
        Validated again (:class:`~airship_casadi.errors.ParameterError` names a field out of
        range).
    """
    out = copy.deepcopy(dict(data))
    for path, value in values.items():
        container, key, old, _ = _locate(out, path)
        container[key] = value
        if key == "capacity" and container.get("fuel") is not None and old > 0:
            container["fuel"] = container["fuel"] / old * value  # keep the fill fraction
    return AirshipParams.from_dict(out)
