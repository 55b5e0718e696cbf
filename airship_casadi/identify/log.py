"""Flight logs: the commands flown and the channels measured, with each sensor's noise.

A :class:`FlightLog` holds, on one time grid ``t`` (s) sampled at a constant period:

* **commands** — the controls flown, by their layout names (``T_main`` (N), ``T_tail`` (N),
  ``gamma``, ``delta_e``, ``delta_r`` (rad), and the mass flows of an airship that has them,
  kg/s); each is held from its sample to the next (zero-order hold);
* **measured channels** — states by their layout names (``x`` … ``r``, ``m_fuel_1`` …) or the
  derived outputs ``airspeed``, ``alpha``, ``beta``, ``altitude``; SI units, radians;
* **noise** — the standard deviation of each measured channel's sensor (its unit), which
  weights the channel in the fit;
* **meta** — free-form labels; ``initial_state`` (a mapping of state names to values) says what
  is known at the start (the fuel loaded, kg), used when initial states are held fixed.

File formats (chosen by the extension; every writer is atomic):

* ``.csv`` — a first comment line ``# airship_casadi flight log: {JSON}`` with ``format``,
  ``commands``, ``measured``, ``noise_std`` and ``meta``; then a header whose every column states
  its unit, ``t [s],T_main [N],…,theta [rad],…``; then one row per sample.
* ``.npz`` — one array per column (``t`` and the channel names) and ``_log``, the same JSON with
  ``units`` added.
* ``.parquet`` — the columns, with the JSON (and units) in the schema metadata under
  ``airship_casadi``; needs ``pyarrow`` (the ``parquet`` extra).

Reading checks what a fit relies on, each failure a one-line
:class:`~airship_casadi.errors.InputError` naming the column and the sample: a missing or wrong
unit, a NaN or infinite value, a time that does not increase, and a gap (a sample period differing
from the log's median period by more than ``gap_tolerance``, relative).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..layout import unit
from ..model import AirshipModel
from ..outputs import atomic_file
from ..trajectory import Trajectory

__all__ = [
    "FlightLog",
    "load_log",
    "log_from_trajectory",
    "DEFAULT_CHANNELS",
    "DEFAULT_NOISE",
    "OUTPUT_CHANNELS",
    "LOG_SUFFIXES",
]

#: The derived outputs a log may carry besides states (they do not depend on the controls).
OUTPUT_CHANNELS = ("airspeed", "alpha", "beta", "altitude")

#: The channels :func:`log_from_trajectory` writes by default: GPS position, attitude (AHRS),
#: the velocity relative to the air (air data) and the body rates (gyros).
DEFAULT_CHANNELS = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")

#: Default sensor noise standard deviations by channel (its SI unit): 0.5 m on position,
#: 0.005 rad (0.29 deg) on attitude and flow angles, 0.05 m/s on velocities, 0.002 rad/s on rates.
DEFAULT_NOISE: dict[str, float] = {
    "x": 0.5,
    "y": 0.5,
    "z": 0.5,
    "altitude": 0.5,
    "phi": 0.005,
    "theta": 0.005,
    "psi": 0.005,
    "alpha": 0.005,
    "beta": 0.005,
    "u": 0.05,
    "v": 0.05,
    "w": 0.05,
    "airspeed": 0.05,
    "p": 0.002,
    "q": 0.002,
    "r": 0.002,
}

#: File extensions a log may have.
LOG_SUFFIXES = (".csv", ".npz", ".parquet")
_CSV_LABEL = "# airship_casadi flight log: "
_FORMAT = 1


def _channel_unit(name: str) -> str:
    return "s" if name == "t" else unit(name)


@dataclass
class FlightLog:
    """One flight: commands and measured channels on a uniform time grid, with sensor noise.

    Parameters
    ----------
    t : array_like
        Sample times (s), strictly increasing at a constant period (within ``gap_tolerance``).
    commands : mapping name -> array_like
        The controls flown, by layout name (N, rad, kg/s), one value per sample, each held until
        the next sample.
    measured : mapping name -> array_like
        The measured channels (states or :data:`OUTPUT_CHANNELS`; SI units, rad).
    noise_std : mapping name -> float
        Sensor noise standard deviation (> 0) of every measured channel, in its unit.
    meta : mapping, optional
        Labels; ``initial_state`` maps state names to their known values at ``t[0]``.
    name : str
        What the log is called in messages (its file name when read).
    gap_tolerance : float
        Largest relative deviation of a sample period from the median period (default 0.01).

    Raises
    ------
    InputError
        A NaN or infinite value, a time that does not increase, a gap, a channel of the wrong
        length, a noise level missing or not positive — naming the column and sample.
    """

    t: np.ndarray
    commands: dict[str, np.ndarray]
    measured: dict[str, np.ndarray]
    noise_std: dict[str, float]
    meta: dict = field(default_factory=dict)
    name: str = "log"
    gap_tolerance: float = 0.01

    def __post_init__(self) -> None:
        where = f"log {self.name!r}"
        self.t = np.asarray(self.t, dtype=float).ravel()
        if self.t.size < 2:
            raise InputError(f"{where}: needs at least 2 samples, got {self.t.size}")
        self._finite("t", self.t)
        dt = np.diff(self.t)
        bad = np.flatnonzero(dt <= 0)
        if bad.size:
            k = int(bad[0]) + 1
            raise InputError(
                f"{where}: time must increase, but t[{k}] = {self.t[k]:g} s follows "
                f"t[{k - 1}] = {self.t[k - 1]:g} s"
            )
        period = float(np.median(dt))
        gaps = np.flatnonzero(np.abs(dt - period) > self.gap_tolerance * period)
        if gaps.size:
            k = int(gaps[0])
            raise InputError(
                f"{where}: gap in time after t = {self.t[k]:g} s: step {dt[k]:g} s, the log's "
                f"sample period is {period:g} s (tolerance {self.gap_tolerance:g}, relative)"
            )
        self.commands = {n: self._column(n, v) for n, v in self.commands.items()}
        self.measured = {n: self._column(n, v) for n, v in self.measured.items()}
        if not self.measured:
            raise InputError(f"{where}: no measured channel")
        noise = {}
        for n in self.measured:
            if n not in self.noise_std:
                raise InputError(f"{where}: no noise_std for the measured channel {n!r}")
            s = float(self.noise_std[n])
            if not np.isfinite(s) or s <= 0:
                raise InputError(f"{where}: noise_std of {n!r} must be > 0 ({unit(n)}), got {s}")
            noise[n] = s
        self.noise_std = noise
        self.meta = dict(self.meta)

    def _finite(self, name: str, values: np.ndarray) -> None:
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            k = int(bad[0])
            at = "" if name == "t" else f" (t = {self.t[k]:g} s)"
            raise InputError(
                f"log {self.name!r}: column {name!r} has {values[k]} at sample {k}{at}"
            )

    def _column(self, name: str, values) -> np.ndarray:
        arr = np.asarray(values, dtype=float).ravel()
        if arr.size != self.t.size:
            raise InputError(
                f"log {self.name!r}: column {name!r} has {arr.size} samples, the time {self.t.size}"
            )
        self._finite(name, arr)
        return arr

    # ------------------------------------------------------------------ derived
    @property
    def period(self) -> float:
        """The sample period (s): the median step of ``t``."""
        return float(np.median(np.diff(self.t)))

    @property
    def channels(self) -> tuple[str, ...]:
        """The measured channel names, in order."""
        return tuple(self.measured)

    def require(self, commands: Sequence[str] = (), channels: Sequence[str] = ()) -> None:
        """Check that the log has the ``commands`` and the measured ``channels``.

        Raises :class:`~airship_casadi.errors.InputError` naming the first one absent."""
        for n in commands:
            if n not in self.commands:
                raise InputError(
                    f"log {self.name!r} lacks the command {n!r} (it has {list(self.commands)})"
                )
        for n in channels:
            if n not in self.measured:
                raise InputError(
                    f"log {self.name!r} lacks the measured channel {n!r} (it has "
                    f"{list(self.measured)})"
                )

    def _label(self) -> dict:
        return {
            "format": _FORMAT,
            "commands": list(self.commands),
            "measured": list(self.measured),
            "noise_std": self.noise_std,
            "meta": self.meta,
        }

    def _columns(self) -> dict[str, np.ndarray]:
        return {"t": self.t, **self.commands, **self.measured}

    # ------------------------------------------------------------------ writing
    def write(self, path: str | Path) -> Path:
        """Write the log to ``path`` (``.csv``, ``.npz`` or ``.parquet``, atomically).

        Returns the path."""
        path = Path(path)
        suffix = _suffix(path)
        cols = self._columns()
        label = self._label()
        if suffix == ".csv":
            header = ",".join(f"{n} [{_channel_unit(n)}]" for n in cols)
            data = np.column_stack(list(cols.values()))
            with atomic_file(path) as tmp:
                np.savetxt(
                    tmp,
                    data,
                    delimiter=",",
                    header=f"{_CSV_LABEL}{json.dumps(label, default=str)}\n{header}",
                    comments="",
                    fmt="%.17g",
                )
        elif suffix == ".npz":
            label["units"] = {n: _channel_unit(n) for n in cols}
            with atomic_file(path) as tmp, tmp.open("wb") as fh:
                np.savez(fh, _log=np.array(json.dumps(label, default=str)), **cols)
        else:
            pa, pq = _pyarrow()
            label["units"] = {n: _channel_unit(n) for n in cols}
            table = pa.table(cols).replace_schema_metadata(
                {"airship_casadi": json.dumps(label, default=str)}
            )
            with atomic_file(path) as tmp:
                pq.write_table(table, tmp)
        return path


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in LOG_SUFFIXES:
        raise InputError(f"flight logs must end in {', '.join(LOG_SUFFIXES)}, got {str(path)!r}")
    return suffix


def _pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise InputError(
            "Parquet flight logs need pyarrow: pip install 'airship_casadi[parquet]'"
        ) from None
    return pa, pq


def _from_columns(path: Path, label: dict, units: Mapping[str, str], cols: Mapping) -> FlightLog:
    """Check the label and units of a file's columns, then build the log."""
    name = path.name
    for key in ("commands", "measured", "noise_std"):
        if key not in label:
            raise InputError(f"{path}: the flight-log label has no {key!r}")
    for n in ["t", *label["commands"], *label["measured"]]:
        if n not in cols:
            raise InputError(f"{path}: no column {n!r}")
        got, want = units.get(n), _channel_unit(n)
        if not got:
            raise InputError(f"{path}: column {n!r} has no unit (write it as '{n} [{want}]')")
        if got != want:
            raise InputError(f"{path}: column {n!r} is in {got!r}, expected {want!r}")
    return FlightLog(
        t=np.asarray(cols["t"], dtype=float),
        commands={n: np.asarray(cols[n], dtype=float) for n in label["commands"]},
        measured={n: np.asarray(cols[n], dtype=float) for n in label["measured"]},
        noise_std=dict(label["noise_std"]),
        meta=dict(label.get("meta", {})),
        name=name,
    )


def _read_csv(path: Path) -> FlightLog:
    with path.open(encoding="utf-8") as fh:
        first = fh.readline()
        if not first.startswith(_CSV_LABEL):
            raise InputError(f"{path}: not a flight log (the first line must be '{_CSV_LABEL}…')")
        label = json.loads(first[len(_CSV_LABEL) :])
        header = fh.readline().strip().split(",")
    names, units = [], {}
    for col in header:
        col = col.strip()
        base, _, rest = col.partition(" [")
        names.append(base)
        if rest.endswith("]"):
            units[base] = rest[:-1]
    data = np.genfromtxt(path, delimiter=",", skip_header=2, ndmin=2)
    if data.shape[1] != len(names):
        raise InputError(f"{path}: {data.shape[1]} columns for {len(names)} header names")
    return _from_columns(path, label, units, {n: data[:, i] for i, n in enumerate(names)})


def _read_npz(path: Path) -> FlightLog:
    with np.load(path, allow_pickle=False) as f:
        if "_log" not in f.files:
            raise InputError(f"{path}: not a flight log NPZ (it has no _log)")
        label = json.loads(str(f["_log"]))
        cols = {n: f[n] for n in f.files if n != "_log"}
    return _from_columns(path, label, label.get("units", {}), cols)


def _read_parquet(path: Path) -> FlightLog:
    _, pq = _pyarrow()
    table = pq.read_table(path)
    meta = table.schema.metadata or {}
    if b"airship_casadi" not in meta:
        raise InputError(f"{path}: not a flight log Parquet file (no airship_casadi metadata)")
    label = json.loads(meta[b"airship_casadi"])
    cols = {n: table.column(n).to_numpy() for n in table.column_names}
    return _from_columns(path, label, label.get("units", {}), cols)


def load_log(path: str | Path) -> FlightLog:
    """Read a flight log written by :meth:`FlightLog.write` (or filled in by hand in that format).

    Parameters
    ----------
    path : str or Path
        A ``.csv``, ``.npz`` or ``.parquet`` file.

    Returns
    -------
    FlightLog

    Raises
    ------
    InputError
        The file cannot be read, is not a flight log, lacks a unit or a column, or fails the
        checks of :class:`FlightLog` (NaNs, time order, gaps); the message names the file and
        the column.
    """
    path = Path(path)
    suffix = _suffix(path)
    try:
        if suffix == ".csv":
            return _read_csv(path)
        if suffix == ".npz":
            return _read_npz(path)
        return _read_parquet(path)
    except InputError as exc:
        msg = str(exc)
        raise InputError(msg if str(path.name) in msg else f"{path}: {msg}") from None
    except (OSError, ValueError, KeyError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read flight log {str(path)!r}: {exc}") from None


def log_from_trajectory(
    traj: Trajectory,
    model: AirshipModel,
    channels: Sequence[str] = DEFAULT_CHANNELS,
    noise_std: Mapping[str, float] | None = None,
    seed: int | None = 0,
    name: str = "simulated",
) -> FlightLog:
    """A flight log from a simulated :class:`~airship_casadi.trajectory.Trajectory`, with seeded
    Gaussian sensor noise.

    Parameters
    ----------
    traj : Trajectory
        A run of :func:`~airship_casadi.simulation.simulate` on a uniform grid, its controls held
        over each interval (a schedule whose switches fall on the grid, or a per-interval array).
    model : AirshipModel
        The model that flew it: every one of its controls is logged as a command.
    channels : sequence of str
        The channels measured (states or :data:`OUTPUT_CHANNELS`); default
        :data:`DEFAULT_CHANNELS`.
    noise_std : mapping, optional
        Noise standard deviation by channel (its unit); default :data:`DEFAULT_NOISE`.
    seed : int or None
        Seed of the noise (``numpy.random.default_rng``).
    name : str
        The log's name in messages.

    Returns
    -------
    FlightLog
        ``meta["initial_state"]`` holds the true state at ``t[0]``, ``meta["seed"]`` the seed.

    Examples
    --------
    >>> import numpy as np
    >>> from airship_casadi import AirshipModel, AirshipParams, simulate
    >>> model = AirshipModel(AirshipParams.as500())
    >>> traj = simulate(model, model.hover_state(), np.linspace(0, 10, 101), {"T_main": 20.0})
    >>> log = log_from_trajectory(traj, model, channels=("theta", "q"), seed=1)
    >>> round(log.period, 9), log.noise_std["q"], sorted(log.commands)[:2]
    (0.1, 0.002, ['T_main', 'T_tail'])
    """
    if traj.partial:
        raise InputError(f"cannot log a partial trajectory: {traj.message}")
    noise = dict(DEFAULT_NOISE if noise_std is None else noise_std)
    rng = np.random.default_rng(seed)
    measured = {}
    for n in channels:
        if n not in traj:
            raise InputError(f"the trajectory has no channel {n!r} to measure")
        if n not in noise:
            raise InputError(f"no noise_std given for the channel {n!r}")
        measured[n] = traj[n] + rng.normal(0.0, noise[n], traj.t.size)
    state0 = {n: float(traj[n][0]) for n in model.state_names}
    return FlightLog(
        t=traj.t,
        commands={n: traj[n] for n in model.control_names},
        measured=measured,
        noise_std={n: noise[n] for n in channels},
        meta={"initial_state": state0, "seed": seed, "source": "simulation"},
        name=name,
    )
