"""Named arrays with their metadata in one file: NPZ, MATLAB ``.mat`` or JSON, by suffix.

One writer and one reader for every export of arrays (linearisations, gain schedules, controller
logs): the arrays by name, and a JSON-ready ``meta`` dict (names, units, labels). Files are
written atomically (:func:`airship_casadi.outputs.atomic_file`); NPZ files are read with
``allow_pickle=False``.

* NPZ: the arrays, and ``meta`` as a JSON string;
* ``.mat``: the arrays, any extra MATLAB variables, and ``meta_json``;
* JSON: one object, ``meta``'s entries and the arrays as (nested) lists.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError
from .outputs import atomic_file

__all__ = ["save_arrays", "load_arrays"]


def _format(path: Path, formats: Iterable[str], what: str, error: type[InputError]) -> str:
    suffix = path.suffix.lower()
    if suffix not in formats:
        raise error(
            f"{what} format must be one of {list(formats)} (by file suffix), got {path.name!r}"
        )
    return suffix


def save_arrays(
    path: str | Path,
    arrays: Mapping[str, np.ndarray],
    meta: Mapping[str, Any],
    formats: Iterable[str] = (".npz", ".mat", ".json"),
    what: str = "export",
    mat_extra: Mapping[str, Any] | None = None,
    error: type[InputError] = InputError,
) -> Path:
    """Write ``arrays`` and ``meta`` to ``path`` in the format its suffix names (atomically).

    Parameters
    ----------
    path : str or Path
        The file; its suffix (case-insensitive) is one of ``formats``.
    arrays : mapping name -> numpy.ndarray
        The arrays.
    meta : mapping
        JSON-ready metadata.
    formats : iterable of str
        The suffixes allowed for this kind of file.
    what : str
        What is written, for the error message.
    mat_extra : mapping, optional
        More variables for a ``.mat`` file (e.g. the names as MATLAB cell arrays).
    error : type
        The :class:`~airship_casadi.errors.InputError` subclass raised for a wrong suffix.

    Returns
    -------
    Path
    """
    path = Path(path)
    suffix = _format(path, formats, what, error)
    with atomic_file(path) as tmp, tmp.open("wb") as fh:
        if suffix == ".npz":
            np.savez(fh, **arrays, meta=json.dumps(meta))
        elif suffix == ".mat":
            from scipy.io import savemat

            savemat(
                fh,
                {**arrays, **(mat_extra or {}), "meta_json": json.dumps(meta)},
                do_compression=True,
            )
        else:
            text = json.dumps({**meta, **{k: np.asarray(v).tolist() for k, v in arrays.items()}})
            fh.write(text.encode())
    return path


def load_arrays(
    path: str | Path,
    keys: Iterable[str],
    formats: Iterable[str] = (".npz", ".mat", ".json"),
    what: str = "arrays",
    error: type[InputError] = InputError,
) -> tuple[dict[str, np.ndarray], dict]:
    """Read a file written by :func:`save_arrays`: ``(arrays, meta)``.

    Parameters
    ----------
    path : str or Path
        The file.
    keys : iterable of str
        The array names to read (those the file holds; ``.mat`` returns them at least 2-D, as
        scipy.io does, for the caller to reshape).
    formats : iterable of str
        The suffixes allowed.
    what : str
        What is read, for the error message.
    error : type
        The :class:`~airship_casadi.errors.InputError` subclass raised for a wrong suffix.

    Returns
    -------
    (dict, dict)
        The arrays by name and the metadata.

    Raises
    ------
    InputError
        If the file cannot be read as one of ``formats`` (naming it).
    """
    path = Path(path)
    keys = tuple(keys)
    suffix = path.suffix.lower()
    if suffix not in formats:
        raise error(f"cannot read {path.name!r}: format must be one of {list(formats)}")
    try:
        if suffix == ".npz":
            with np.load(path, allow_pickle=False) as f:
                return {k: f[k] for k in keys if k in f.files}, json.loads(str(f["meta"]))
        if suffix == ".mat":
            from scipy.io import loadmat

            f = loadmat(path)
            return {k: np.asarray(f[k]) for k in keys if k in f}, json.loads(str(f["meta_json"][0]))
        data = json.loads(path.read_text())
        return {k: np.asarray(data[k]) for k in keys if k in data}, data
    except (OSError, ValueError, KeyError, IndexError, zipfile.BadZipFile) as exc:
        raise InputError(f"cannot read {what} from {str(path)!r}: {exc}") from None
