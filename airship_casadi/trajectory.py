"""``Trajectory``: a simulation result as named channels on a time grid, with CSV/NPZ export.

Channels (SI units, radians; see :func:`channel_unit`): every state (``x`` … ``m_fuel_k``), every
control (``T_main`` …), every wind input (``Wx`` … ``dWz``) and every derived output of
``AirshipModel.outputs`` flattened to scalars: vectors get ``_x/_y/_z`` suffixes (``cm_x``),
the inertia matrix ``inertia_xx`` … ``inertia_zz`` (row-major), per-tank quantities a tank
number (``fuel_cm_1_x``, ``fuel_flow_1``).

A *partial* result (the integrator failed and the caller asked for what was computed) carries
``partial = True`` and the reason in ``message``; events of the run (a tank running dry) are in
``meta["events"]``. Both survive every format: NPZ keeps them in ``_labels``; a CSV file (header
``t`` then the channel names) carries them on a first comment line
``# airship_casadi: {"partial": …, "message": …, "events": […]}`` whenever there is something to
label. Files are written atomically (:mod:`airship_casadi.outputs`).
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from .errors import InputError
from .layout import OUTPUT_UNITS, unit
from .outputs import atomic_file
from .validation import within_memory

__all__ = [
    "Trajectory",
    "load_trajectory",
    "channel_unit",
    "dense_times",
    "OUTPUT_UNITS",
    "DENSE_STEP",
    "trajectory_fits",
]

#: Largest spacing (s) of the samples an acceptance metric is measured on (largest deviations,
#: band excursions, peaks): replays of plans, closed-loop runs and the paper's comparison are
#: sampled at least this densely, so a peak between two control samples is not missed.
DENSE_STEP = 1.0

#: The start of the comment line that labels a CSV trajectory (partial, events).
_CSV_LABEL = "# airship_casadi: "


#: Channels of a trajectory (states, controls, wind, derived outputs) and the copies of it held
#: while it is computed and written, for the size estimate of :func:`trajectory_fits`.
_CHANNELS, _COPIES = 80, 3


def trajectory_fits(what: str, samples: float, advice: str) -> None:
    """Refuse a run whose trajectories of ``samples`` output samples in all would not fit in
    memory (:func:`~airship_casadi.validation.within_memory`), before any of it is allocated.

    Parameters
    ----------
    what : str
        What asks for the samples, as the user wrote it (options and values).
    samples : float
        Output samples of every trajectory the run keeps, in all.
    advice : str
        How to ask for fewer.

    Raises
    ------
    InputError
        If the estimate exceeds :data:`~airship_casadi.validation.MEMORY_LIMIT`.

    Examples
    --------
    >>> trajectory_fits("dt = 1e-06 s over 5000 s", 5e9, "raise dt")
    Traceback (most recent call last):
    ...
    airship_casadi.errors.InputError: dt = 1e-06 s over 5000 s: 5e+09 output samples, about \
8.94e+03 GiB in memory (limit 2 GiB): raise dt
    """
    within_memory(what, samples, "output samples", _CHANNELS * 8 * _COPIES, advice)


def channel_unit(name: str) -> str:
    """SI unit of the trajectory channel ``name`` (``""`` if dimensionless or unknown)."""
    if name == "t":
        return "s"
    base = unit(name)
    if base:
        return base
    for prefix in sorted(OUTPUT_UNITS, key=len, reverse=True):
        if name == prefix or name.startswith(prefix + "_"):
            return OUTPUT_UNITS[prefix]
    return ""


def dense_times(t_nodes, step: float = DENSE_STEP) -> tuple[np.ndarray, np.ndarray]:
    """Output times that split every interval of ``t_nodes`` into equal parts of at most ``step``.

    Parameters
    ----------
    t_nodes : array_like
        Strictly increasing node times (s), at least two (e.g. a plan's control intervals).
    step : float
        Largest spacing of the output times (s, > 0).

    Returns
    -------
    times : numpy.ndarray
        The output times (s), the nodes among them.
    nodes : numpy.ndarray
        Index of each node in ``times``.

    Examples
    --------
    >>> times, nodes = dense_times([0.0, 2.0, 2.5])
    >>> times.tolist(), nodes.tolist()
    ([0.0, 1.0, 2.0, 2.5], [0, 2, 3])
    """
    t = np.asarray(t_nodes, dtype=float).ravel()
    if t.size < 2 or not np.all(np.diff(t) > 0) or not np.all(np.isfinite(t)):
        raise InputError("t_nodes must be at least two finite, strictly increasing times (s)")
    if not (np.isfinite(step) and step > 0):
        raise InputError(f"step must be a finite number > 0 s, got {step!r}")
    dt = np.diff(t)
    parts = np.maximum(1, np.ceil(dt / step - 1e-9).astype(int))
    times = np.concatenate(
        [t[k] + dt[k] * np.arange(n) / n for k, n in enumerate(parts)] + [t[-1:]]
    )
    return times, np.r_[0, np.cumsum(parts)]


class Trajectory:
    """Named channels sampled at the times ``t`` (s).

    ``traj["theta"]`` is a 1-D array (rad), ``traj.t`` the times, ``traj.names`` the channel
    names in order, ``traj.matrix(["u", "w"])`` a ``(len(t), 2)`` array. ``meta`` holds
    free-form labels (scenario, case, integrator statistics).

    Parameters
    ----------
    t : array_like
        Sample times (s).
    channels : mapping name -> array_like
        One value per sample for every channel (SI units, rad); ``"t"`` is reserved.
    partial : bool
        The run failed and this is the part computed before the failure.
    message : str
        Why a partial run stopped (``""`` otherwise).
    meta : mapping, optional
        Free-form labels.
    """

    def __init__(
        self,
        t,
        channels: Mapping[str, Iterable[float]],
        partial: bool = False,
        message: str = "",
        meta: Mapping | None = None,
    ):
        self.t = np.asarray(t, dtype=float).ravel()
        self._data: dict[str, np.ndarray] = {}
        for name, values in channels.items():
            arr = np.asarray(values, dtype=float).ravel()
            if arr.size != self.t.size:
                raise InputError(
                    f"channel {name!r} has {arr.size} samples, the time grid {self.t.size}"
                )
            if name == "t":
                raise InputError("'t' is the time grid, not a channel name")
            self._data[name] = arr
        self.partial = bool(partial)
        self.message = str(message)
        self.meta = dict(meta or {})

    # ------------------------------------------------------------------ access
    @property
    def names(self) -> tuple[str, ...]:
        """Channel names, in order."""
        return tuple(self._data)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        try:
            return self._data[name]
        except KeyError:
            raise KeyError(f"no channel {name!r}; channels are {list(self._data)}") from None

    def __contains__(self, name: str) -> bool:
        return name == "t" or name in self._data

    def __len__(self) -> int:
        return self.t.size

    def matrix(self, names: Iterable[str]) -> np.ndarray:
        """The channels ``names`` side by side, shape ``(len(t), len(names))``."""
        return np.column_stack([self[n] for n in names])

    def deg(self, name: str) -> np.ndarray:
        """The angle or angular-rate channel ``name`` in degrees (deg or deg/s, for plots and
        tables)."""
        if channel_unit(name) not in ("rad", "rad/s"):
            raise InputError(
                f"channel {name!r} is not an angle or angular rate (unit {channel_unit(name)!r}): "
                "deg() takes a channel in rad or rad/s"
            )
        return np.degrees(self[name])

    def __repr__(self) -> str:
        label = " PARTIAL" if self.partial else ""
        span = f"{self.t[0]:g}..{self.t[-1]:g} s" if self.t.size else "empty"
        return f"Trajectory({self.t.size} samples, {span}, {len(self._data)} channels{label})"

    # ------------------------------------------------------------------ export / import
    def to_csv(self, path: str | Path) -> Path:
        """Write CSV to ``path``: header ``t`` then the channel names; SI units, radians; full
        precision. Returns the path."""
        path = Path(path)
        data = np.column_stack([self.t] + [self._data[n] for n in self.names])
        header = ",".join(("t",) + self.names)
        label = self._label()
        if label:
            header = f"{_CSV_LABEL}{json.dumps(label, default=str)}\n{header}"
        with atomic_file(path) as tmp:
            np.savetxt(tmp, data, delimiter=",", header=header, comments="", fmt="%.17g")
        return path

    def _label(self) -> dict:
        """What a CSV must say besides the numbers: partial, its reason, the run's events."""
        events = self.meta.get("events") or []
        if not (self.partial or events):
            return {}
        return {"partial": self.partial, "message": self.message, "events": events}

    def to_npz(self, path: str | Path) -> Path:
        """Write NPZ to ``path``: ``t``, one array per channel, and ``_labels`` (JSON: order,
        partial, message, meta). Returns the path."""
        path = Path(path)
        labels = json.dumps(
            {
                "names": list(self.names),
                "partial": self.partial,
                "message": self.message,
                "meta": self.meta,
            },
            default=str,
        )
        with atomic_file(path) as tmp, tmp.open("wb") as fh:
            np.savez(fh, t=self.t, _labels=np.array(labels), **self._data)
        return path

    @classmethod
    def from_csv(cls, path: str | Path) -> Trajectory:
        """Read the CSV at ``path`` written by :meth:`to_csv`."""
        path = Path(path)
        label: dict = {}
        try:
            with path.open(encoding="utf-8") as fh:
                first = fh.readline()
                if first.startswith(_CSV_LABEL):
                    label = json.loads(first[len(_CSV_LABEL) :])
                    first = fh.readline()
            header = first.strip().split(",")
            if not header or header[0] != "t":
                raise InputError(f"{path}: not a trajectory CSV (the header must start with 't')")
            data = np.loadtxt(path, delimiter=",", skiprows=2 if label else 1, ndmin=2)
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            if isinstance(exc, InputError):
                raise
            raise InputError(f"cannot read trajectory {str(path)!r}: {exc}") from None
        if data.shape[1] != len(header):
            raise InputError(f"{path}: {data.shape[1]} columns for {len(header)} header names")
        meta = {"events": label["events"]} if label.get("events") else {}
        return cls(
            data[:, 0],
            {n: data[:, i + 1] for i, n in enumerate(header[1:])},
            partial=bool(label.get("partial", False)),
            message=str(label.get("message", "")),
            meta=meta,
        )

    @classmethod
    def from_npz(cls, path: str | Path) -> Trajectory:
        """Read the NPZ at ``path`` written by :meth:`to_npz` (with its labels)."""
        try:
            with np.load(Path(path), allow_pickle=False) as f:
                if "_labels" not in f.files:
                    raise InputError(
                        f"{path}: not a trajectory NPZ (written by Trajectory.to_npz: it has no "
                        "_labels)"
                    )
                labels = json.loads(str(f["_labels"]))
                return cls(
                    f["t"],
                    {n: f[n] for n in labels["names"]},
                    partial=labels["partial"],
                    message=labels["message"],
                    meta=labels["meta"],
                )
        except InputError:
            raise
        except (OSError, ValueError, KeyError, zipfile.BadZipFile) as exc:
            raise InputError(f"cannot read trajectory {str(path)!r}: {exc}") from None


def load_trajectory(path: str | Path) -> Trajectory:
    """Load a trajectory from ``path``, a ``.csv`` or ``.npz`` file (chosen by extension)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".csv":
        return Trajectory.from_csv(path)
    if suffix == ".npz":
        return Trajectory.from_npz(path)
    raise InputError(f"trajectory files must end in .csv or .npz, got {str(path)!r}")
