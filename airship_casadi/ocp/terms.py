"""The pieces an optimal-control problem is made of: constraints (:class:`Bound`), objective terms
(:class:`Term`), values given as constants or profiles of time, and the quantities they name.

Quantities: every state, plus ``airspeed`` (m/s), ``alpha`` and ``beta`` (rad) and ``altitude``
(m, = -z) (:data:`DERIVED_QUANTITIES`). SI units and radians.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..layout import unit

__all__ = [
    "DERIVED_QUANTITIES",
    "Profile",
    "Bound",
    "Term",
    "profile_values",
    "quantity_unit",
]

#: Quantities derived from the state (and controls) that constraints and objectives may name.
DERIVED_QUANTITIES: tuple[str, ...] = ("airspeed", "alpha", "beta", "altitude")
_DERIVED_UNITS = {"airspeed": "m/s", "alpha": "rad", "beta": "rad", "altitude": "m"}


#: A value given per node: a constant or a function of time (s) evaluated on the node times.
Profile = float | Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Bound:
    """A path or terminal constraint ``lower <= name <= upper`` (SI; constants or profiles of
    time).

    Parameters
    ----------
    name : str
        The quantity (a state or one of :data:`DERIVED_QUANTITIES`).
    lower, upper : float or callable
        The bounds, constants or functions of time (s) (terminal constraints: constants).
    """

    name: str
    lower: Profile
    upper: Profile


@dataclass(frozen=True)
class Term:
    """An objective term on a quantity or a free control.

    Parameters
    ----------
    name : str
        The quantity or free control.
    reference : float or callable
        Tracking reference (SI; a constant or a function of time, s); 0 for effort and smoothing.
    weight : float
        Weight of the term.
    scale : float
        Scale of the deviation, in the unit of ``name``.
    """

    name: str
    reference: Profile
    weight: float
    scale: float


def profile_values(value: Profile, t: np.ndarray, what: str) -> np.ndarray:
    """The profile ``value`` (a constant or a function of time) evaluated on the times ``t``
    (s); NaN raises :class:`~airship_casadi.errors.InputError` naming ``what``."""
    out = np.broadcast_to(np.asarray(value(t) if callable(value) else value, dtype=float), t.shape)
    if np.isnan(out).any():
        raise InputError(f"{what} must not be NaN")
    return np.array(out)


def quantity_unit(name: str) -> str:
    """SI unit of a state, control or derived quantity ``name``."""
    return unit(name) or _DERIVED_UNITS.get(name, "")
