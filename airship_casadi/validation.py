"""Input checks shared by every module: each returns the cleaned value or raises ``error``
(default :class:`~airship_casadi.errors.InputError`, a ``ValueError``; the airship's parameters
pass :class:`~airship_casadi.errors.ParameterError`) naming the field, the rule and, where
given, the unit."""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError

__all__ = [
    "is_number",
    "numeric_array",
    "finite",
    "positive",
    "nonnegative",
    "vector",
    "choice",
    "MEMORY_LIMIT",
    "within_memory",
    "read_toml",
]

#: Largest memory one request may need (bytes): beyond it, :func:`within_memory` refuses the
#: request before anything is allocated.
MEMORY_LIMIT = 2 * 1024**3


def _with_unit(unit: str) -> str:
    return f" ({unit})" if unit else ""


def finite(name: str, value: Any, unit: str = "", *, error: type[InputError] = InputError) -> float:
    """``value`` as a finite float.

    Parameters
    ----------
    name : str
        Field name used in the error message.
    value : Any
        The input to check.
    unit : str
        Unit shown in the error message (``""``: none).
    error : type[InputError]
        The class raised (:class:`~airship_casadi.errors.ParameterError` for an airship
        parameter).

    Returns
    -------
    float

    Raises
    ------
    InputError
        ``error``, if ``value`` is not a real number or not finite.
    """
    if not is_number(value):
        raise error(f"{name} must be a real number{_with_unit(unit)}, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise error(f"{name} must be finite{_with_unit(unit)}, got {v}")
    return v


def is_number(value: Any) -> bool:
    """Whether ``value`` is a real number: an int, a float or a NumPy real scalar; a bool or a
    string is not.

    Parameters
    ----------
    value : Any
        The input to test.

    Returns
    -------
    bool
    """
    if isinstance(value, (bool, np.bool_)):
        return False
    if isinstance(value, (int, float, np.integer, np.floating)):
        return True
    return isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf"


def numeric_array(name: str, value: Any) -> np.ndarray:
    """``value`` (a number, a NumPy array or a nested list of numbers) as a float array, with
    :class:`~airship_casadi.errors.InputError` naming ``name`` if an entry is not a real number
    (a bool, a string, ``None``) or the nesting is ragged.

    Parameters
    ----------
    name : str
        What the value is, for the message.
    value : Any
        The input.

    Returns
    -------
    numpy.ndarray
    """

    def numeric(v: Any) -> bool:
        if isinstance(v, np.ndarray):
            return v.dtype.kind in "iuf"
        if isinstance(v, (list, tuple)):
            return all(numeric(x) for x in v)
        return is_number(v)

    if not numeric(value):
        raise InputError(f"{name} must be real numbers, got {value!r}")
    try:
        return np.asarray(value, dtype=float)
    except ValueError:
        raise InputError(f"{name} must be a regular array of numbers, got {value!r}") from None


def positive(
    name: str, value: Any, unit: str = "", *, error: type[InputError] = InputError
) -> float:
    """``value`` as a finite float > 0; ``name``, ``unit`` and ``error`` as :func:`finite`."""
    v = finite(name, value, unit, error=error)
    if v <= 0.0:
        raise error(f"{name} must be > 0{_with_unit(unit)}, got {v}")
    return v


def nonnegative(
    name: str, value: Any, unit: str = "", *, error: type[InputError] = InputError
) -> float:
    """``value`` as a finite float >= 0; ``name``, ``unit`` and ``error`` as :func:`finite`."""
    v = finite(name, value, unit, error=error)
    if v < 0.0:
        raise error(f"{name} must be >= 0{_with_unit(unit)}, got {v}")
    return v


def vector(name: str, value: Any, n: int, *, error: type[InputError] = InputError) -> np.ndarray:
    """``value`` as a finite float vector of length ``n``.

    Parameters
    ----------
    name : str
        Field name used in the error message.
    value : Any
        A 1-D sequence of numbers.
    n : int
        The required length.
    error : type[InputError]
        The class raised, as for :func:`finite`.

    Returns
    -------
    numpy.ndarray
        Shape ``(n,)``, dtype float.
    """
    if isinstance(value, np.ndarray):
        ok = value.dtype.kind in "iuf"
    elif isinstance(value, (list, tuple)):
        ok = all(is_number(v) for v in value)
    else:  # a string, a table, a scalar …
        ok = False
    if not ok:
        raise error(f"{name} must be a list of {n} real numbers, got {value!r}")
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 1:
        raise error(f"{name} must be a list of {n} numbers, got {value!r}")
    if arr.size != n:
        raise error(f"{name} must have {n} components, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise error(f"{name} must be finite, got {arr.tolist()}")
    return arr


def choice(
    name: str, value: Any, allowed: Sequence[str], *, error: type[InputError] = InputError
) -> str:
    """``value`` if it is one of ``allowed``, else ``error`` (as for :func:`finite`) naming
    ``name`` and the choices.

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
        raise error(f"{name} must be one of {list(allowed)}, got {value!r}")
    return str(value)


def within_memory(what: str, count: float, items: str, item_bytes: float, advice: str) -> float:
    """Refuse a request of ``count`` ``items`` of ``item_bytes`` bytes each that would need more
    than :data:`MEMORY_LIMIT`, before any of it is allocated (the estimate is the caller's).

    Parameters
    ----------
    what : str
        What asked for it, as the user wrote it (e.g. ``"--duration 1e+12 s at --dt 1 s"``).
    count : float
        How many items the request makes.
    items : str
        What an item is, plural (e.g. ``"output samples"``).
    item_bytes : float
        Estimated bytes held per item.
    advice : str
        How to ask for less.

    Returns
    -------
    float
        The estimated size (bytes).

    Raises
    ------
    InputError
        ``"<what>: <count> <items>, about <size> GiB in memory (limit 2 GiB): <advice>"``.

    Examples
    --------
    >>> within_memory("--n 10", 10, "points", 8, "lower --n")
    80.0
    >>> within_memory("--n 1e9", 1e9, "points", 8, "lower --n")
    Traceback (most recent call last):
    ...
    airship_casadi.errors.InputError: --n 1e9: 1e+09 points, about 7.45 GiB in memory \
(limit 2 GiB): lower --n
    """
    size = float(count) * float(item_bytes)
    if not size <= MEMORY_LIMIT:  # NaN too
        raise InputError(
            f"{what}: {count:.3g} {items}, about {size / 1024**3:.3g} GiB in memory "
            f"(limit {MEMORY_LIMIT / 1024**3:g} GiB): {advice}"
        )
    return size


def read_toml(path: str | Path, what: str, *, error: type[InputError] = InputError) -> dict:
    """The table of the TOML file ``path`` (UTF-8, with or without a byte-order mark), or
    ``error`` (as for :func:`finite`) saying, in one line, why the ``what`` (e.g. ``"wind field
    file"``) cannot be read: not found, a folder, not text, not valid TOML, unreadable.

    Parameters
    ----------
    path : str or Path
        The TOML file.
    what : str
        What the file holds, for the messages.
    error : type[InputError]
        The class raised (:class:`~airship_casadi.errors.ParameterError` for a parameter file).

    Returns
    -------
    dict
        The file's top-level table.

    Examples
    --------
    >>> read_toml("no/such.toml", "wind field file")
    Traceback (most recent call last):
    ...
    airship_casadi.errors.InputError: wind field file not found: no/such.toml
    """
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - exercised on Python 3.10 only
        import tomli as tomllib

    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except FileNotFoundError:
        raise error(f"{what} not found: {path}") from None
    except IsADirectoryError:
        raise error(f"{what} {path} is a folder, not a TOML file") from None
    except UnicodeDecodeError:
        raise error(f"{path}: not a text (UTF-8) TOML file") from None
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None
