"""The parameters a fit may free, by name, and how a fitted value goes back into the airship.

Names (case-sensitive):

* an aerodynamic coefficient of Eq. (42): ``CX1`` … ``CN4``
  (:data:`~airship_casadi.params.AERO_NAMES`; m^2 for forces, m^3 for moments);
* ``added_mass_u``, ``added_mass_v``, ``added_mass_w`` (the diagonal of ``A1``) and
  ``added_mass_p``, ``added_mass_q``, ``added_mass_r`` (the diagonal of ``M1``), per unit air
  density (m^3, m^5);
* ``burn_rate_<engine>``: an engine's fuel flow per unit thrust (kg/(N s));
* ``rigid_cm_x``, ``rigid_cm_y``, ``rigid_cm_z``: the CM of the dry airship (body axes, m);
* ``tank_<tank>_x``, ``_y``, ``_z``: a tank's full-fuel CM (body axes, m);
* ``bias_<channel>``: an additive bias of a measured channel's sensor (its unit) — part of the
  measurement, not of the airship.

Each model parameter maps to a path of :func:`airship_casadi.model.parameter_value`, the form the
model takes for its symbolic inputs (``AirshipModel(params, symbolic=paths)``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..layout import unit
from ..model import parameter_value
from ..params import AERO_NAMES, AirshipParams

__all__ = ["FreeParameter", "free_parameters", "with_values", "parameter_names"]

_AXES = "xyz"
_ADDED = {"u": ("A1", 0), "v": ("A1", 1), "w": ("A1", 2), "p": ("M1", 0), "q": ("M1", 1)}
_ADDED["r"] = ("M1", 2)


@dataclass(frozen=True)
class FreeParameter:
    """One parameter a fit estimates.

    Parameters
    ----------
    name : str
        Its name (module docstring).
    path : str or None
        Its path in :class:`~airship_casadi.params.AirshipParams`; ``None`` for a sensor bias.
    channel : str or None
        The measured channel of a bias (``None`` otherwise).
    unit : str
        Its SI unit.
    value : float
        Its value in the parameters it was taken from (0 for a bias).
    lower, upper : float
        Bounds of the fit (default unbounded; ``>= 0`` for burn rates and added masses).
    """

    name: str
    path: str | None
    channel: str | None
    unit: str
    value: float
    lower: float = -np.inf
    upper: float = np.inf

    @property
    def is_bias(self) -> bool:
        """Whether this is a sensor bias (not an airship parameter)."""
        return self.path is None


def parameter_names(params: AirshipParams) -> tuple[str, ...]:
    """Every airship-parameter name of ``params`` a fit may free (biases aside)."""
    names = list(AERO_NAMES) + [f"added_mass_{a}" for a in _ADDED]
    names += [f"burn_rate_{e.name}" for e in params.engines]
    names += [f"rigid_cm_{a}" for a in _AXES]
    names += [f"tank_{t.name}_{a}" for t in params.tanks for a in _AXES]
    return tuple(names)


def _resolve(params: AirshipParams, name: str) -> tuple[str, str, float]:
    """``(path, unit, lower bound)`` of the airship parameter ``name``."""
    if name in AERO_NAMES:
        return f"aero.{name}", "m^2" if name[:2] in ("CX", "CY", "CZ") else "m^3", -np.inf
    if name.startswith("added_mass_") and name[11:] in _ADDED:
        mat, i = _ADDED[name[11:]]
        return f"added_mass.{mat}.{i}.{i}", "m^3" if mat == "A1" else "m^5", 0.0
    for j, e in enumerate(params.engines):
        if name == f"burn_rate_{e.name}":
            return f"engines.{j}.burn_rate", "kg/(N s)", 0.0
    for i, a in enumerate(_AXES):
        if name == f"rigid_cm_{a}":
            return f"rigid_cm.{i}", "m", -np.inf
        for j, t in enumerate(params.tanks):
            if name == f"tank_{t.name}_{a}":
                return f"tanks.{j}.full_cm.{i}", "m", -np.inf
    raise InputError(
        f"unknown parameter {name!r}; free parameters are {list(parameter_names(params))} or "
        "bias_<measured channel>"
    )


def free_parameters(
    params: AirshipParams,
    names: Sequence[str],
    bounds: Mapping[str, tuple[float, float]] | None = None,
) -> tuple[FreeParameter, ...]:
    """The :class:`FreeParameter` of each name in ``names``, valued from ``params``.

    Parameters
    ----------
    params : AirshipParams
        Where the values (the fit's start) come from.
    names : sequence of str
        Parameter names (module docstring), distinct, at least one.
    bounds : mapping name -> (lower, upper), optional
        Bounds replacing the defaults.

    Returns
    -------
    tuple of FreeParameter

    Raises
    ------
    InputError
        An unknown or repeated name, a bound for a name not freed, or ``lower > upper``.

    Examples
    --------
    >>> from airship_casadi import AirshipParams
    >>> [(p.path, p.unit) for p in free_parameters(AirshipParams.as500(), ["CM1", "rigid_cm_z"])]
    [('aero.CM1', 'm^3'), ('rigid_cm.2', 'm')]
    """
    names = list(names)
    if not names:
        raise InputError("name at least one parameter to free")
    if len(set(names)) != len(names):
        raise InputError(f"free parameters must be distinct, got {names}")
    bounds = dict(bounds or {})
    for n in bounds:
        if n not in names:
            raise InputError(f"bounds given for {n!r}, which is not a free parameter {names}")
    out = []
    for n in names:
        if n.startswith("bias_") and len(n) > 5:
            channel = n[5:]
            p = FreeParameter(n, None, channel, unit(channel), 0.0)
        else:
            path, u, lo = _resolve(params, n)
            p = FreeParameter(n, path, None, u, parameter_value(params, path), lower=lo)
        if n in bounds:
            lo, hi = (float(b) for b in bounds[n])
            if not lo <= hi:
                raise InputError(f"bounds of {n!r} must have lower <= upper, got ({lo}, {hi})")
            p = dataclasses.replace(p, lower=lo, upper=hi)
        if not p.lower <= p.value <= p.upper:
            raise InputError(
                f"the start value of {n!r}, {p.value:g} {p.unit}, is outside its bounds "
                f"[{p.lower:g}, {p.upper:g}]"
            )
        out.append(p)
    return tuple(out)


def _replaced(obj, keys: list[str], value: float):
    """``obj`` with the number at ``keys`` set to ``value``, rebuilt (and so validated) level by
    level."""
    head, rest = keys[0], keys[1:]
    if isinstance(obj, tuple):
        i = int(head)
        return obj[:i] + (_replaced(obj[i], rest, value) if rest else value,) + obj[i + 1 :]
    new = _replaced(getattr(obj, head), rest, value) if rest else value
    return dataclasses.replace(obj, **{head: new})


def with_values(params: AirshipParams, values: Mapping[str, float]) -> AirshipParams:
    """A copy of ``params`` with the airship parameters in ``values`` (name -> value) set;
    biases are skipped. The copy is validated (:class:`~airship_casadi.errors.ParameterError`
    names a field a value makes invalid).

    Examples
    --------
    >>> from airship_casadi import AirshipParams
    >>> with_values(AirshipParams.as500(), {"CM4": -0.1291}).aero.CM4
    -0.1291
    """
    out = params
    for name, v in values.items():
        if name.startswith("bias_"):
            continue
        path, _, _ = _resolve(params, name)
        out = _replaced(out, path.split("."), float(v))
    return out
