"""Input checks shared by every module: each returns the cleaned value or raises
``ParameterError`` (a ``ValueError``) naming the field, the rule and, where given, the unit."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .errors import ParameterError

__all__ = ["finite", "positive", "nonnegative", "vector", "choice"]


def _with_unit(unit: str) -> str:
    return f" ({unit})" if unit else ""


def finite(name: str, value: Any, unit: str = "") -> float:
    """``value`` as a finite float.

    Parameters
    ----------
    name : str
        Field name used in the error message.
    value : Any
        The input to check.
    unit : str
        Unit shown in the error message (``""``: none).

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        If ``value`` is not a real number or not finite.
    """
    if not _is_number(value):
        raise ParameterError(f"{name} must be a real number{_with_unit(unit)}, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be finite{_with_unit(unit)}, got {v}")
    return v


def _is_number(value: Any) -> bool:
    """A real number: int, float or a NumPy real scalar; not a bool, not a string."""
    if isinstance(value, (bool, np.bool_)):
        return False
    if isinstance(value, (int, float, np.integer, np.floating)):
        return True
    return isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf"


def positive(name: str, value: Any, unit: str = "") -> float:
    """``value`` as a finite float > 0; ``name``, ``unit`` and errors as :func:`finite`."""
    v = finite(name, value, unit)
    if v <= 0.0:
        raise ParameterError(f"{name} must be > 0{_with_unit(unit)}, got {v}")
    return v


def nonnegative(name: str, value: Any, unit: str = "") -> float:
    """``value`` as a finite float >= 0; ``name``, ``unit`` and errors as :func:`finite`."""
    v = finite(name, value, unit)
    if v < 0.0:
        raise ParameterError(f"{name} must be >= 0{_with_unit(unit)}, got {v}")
    return v


def vector(name: str, value: Any, n: int) -> np.ndarray:
    """``value`` as a finite float vector of length ``n``.

    Parameters
    ----------
    name : str
        Field name used in the error message.
    value : Any
        A 1-D sequence of numbers.
    n : int
        The required length.

    Returns
    -------
    numpy.ndarray
        Shape ``(n,)``, dtype float.
    """
    if isinstance(value, np.ndarray):
        ok = value.dtype.kind in "iuf"
    else:
        try:
            ok = all(_is_number(v) for v in value)
        except TypeError:  # not a sequence
            ok = False
    if not ok:
        raise ParameterError(f"{name} must be a list of {n} real numbers, got {value!r}")
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1:
        raise ParameterError(f"{name} must be a list of {n} numbers, got {value!r}")
    if arr.size != n:
        raise ParameterError(f"{name} must have {n} components, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def choice(name: str, value: Any, allowed: Sequence[str]) -> str:
    """``value`` if it is one of ``allowed``, else :class:`ParameterError` naming ``name`` and the
    choices.

    Parameters
    ----------
    name : str
        Field name used in the error message.
    value : Any
        The input to check.
    allowed : sequence of str
        The accepted values.

    Returns
    -------
    str
    """
    if value not in allowed:
        raise ParameterError(f"{name} must be one of {list(allowed)}, got {value!r}")
    return str(value)
