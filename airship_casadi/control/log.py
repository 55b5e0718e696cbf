"""The controller log: one record per sample of a closed-loop run.

Every sample ``k`` (time ``t_k = k ts``) gets one record, whatever happened: the command the
controller returned (:class:`Command`), the values applied after the actuator limits, which
controls were at a bound or rate-limited, the wall time of the controller call, the controller's
status, its solver iterations and whether it fell back (an NMPC that failed or was late flies the
shifted previous plan). :meth:`ControllerLog.check_complete` proves that the log accounts for
every step of a run.

On output feedback (the controller given an estimate, :mod:`~.output_feedback`) each record
also holds the true state, the estimate (the estimator's augmented state: the model's state,
the sensor biases …) and the diagonal of its covariance at the sample (:attr:`ControllerLog.truth`,
:attr:`~ControllerLog.estimate`, :attr:`~ControllerLog.variance`).

Exports: CSV (one row per sample, units in the header), NPZ and JSON (all fields and the labels);
:meth:`ControllerLog.load` reads the NPZ and JSON back.
"""

from __future__ import annotations

import collections
import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..array_files import load_arrays, save_arrays
from ..errors import InputError
from ..layout import unit
from ..outputs import atomic_file
from .actuators import LimitedCommand

__all__ = ["Command", "ControllerLog", "LOG_FORMATS", "STATUS_OK"]

#: Export formats of :meth:`ControllerLog.save`, by suffix.
LOG_FORMATS = (".csv", ".npz", ".json")
#: Status of a sample on which the controller did what it is meant to do.
STATUS_OK = "ok"
#: The numeric fields of a log, as exported.
_ARRAY_FIELDS = (
    "t",
    "commanded",
    "applied",
    "at_bound",
    "rate_limited",
    "solve_time",
    "iterations",
    "fallback",
)
#: The numeric fields of a log on output feedback, besides :data:`_ARRAY_FIELDS`.
_ESTIMATE_FIELDS = ("truth", "estimate", "variance")


@dataclass(frozen=True)
class Command:
    """What a controller returns at one sample.

    Parameters
    ----------
    values : numpy.ndarray
        The commanded free controls, in the task's order (SI, rad).
    status : str
        :data:`STATUS_OK`, or what went wrong (an NMPC's solver status, ``"late"`` …).
    iterations : int
        Solver iterations spent on this sample (0 for a control law).
    fallback : bool
        The command is a fallback (the shifted previous plan), not a fresh solution.
    message : str
        Free text for the log (why a fallback happened).
    """

    values: np.ndarray
    status: str = STATUS_OK
    iterations: int = 0
    fallback: bool = False
    message: str = ""


class ControllerLog:
    """The records of one closed-loop run (see the module docstring).

    Parameters
    ----------
    controller : str
        Name of the controller.
    controls : tuple of str
        The free controls, in the order of the command vectors.
    ts : float
        Sample time (s).
    estimation : (tuple of str, tuple of str), optional
        On output feedback: the names of the true state's entries (the model's states) and of
        the estimate's (the estimator's augmented state); every record then holds them.

    Examples
    --------
    >>> import numpy as np
    >>> from airship_casadi.control.actuators import ActuatorLimits
    >>> lim = ActuatorLimits(("T_main", "delta_e"), {"T_main": (0.0, 25.0), "delta_e": (-0.5, 0.5)})
    >>> log = ControllerLog("demo", lim.controls, ts=10.0)
    >>> cmd = Command(np.array([20.0, 0.0]))
    >>> log.record(0.0, cmd, lim.apply(cmd.values, cmd.values, 10.0), solve_time=1e-4)
    >>> len(log), log.fallbacks, log.statuses
    (1, 0, {'ok': 1})
    """

    def __init__(
        self,
        controller: str,
        controls: tuple[str, ...],
        ts: float,
        estimation: tuple[tuple[str, ...], tuple[str, ...]] | None = None,
    ):
        self.controller = str(controller)
        self.controls = tuple(controls)
        self.ts = float(ts)
        self.state_names: tuple[str, ...] = () if estimation is None else tuple(estimation[0])
        self.estimate_names: tuple[str, ...] = () if estimation is None else tuple(estimation[1])
        self._rows: list[tuple] = []
        self._estimates: list[tuple] = []

    @property
    def output_feedback(self) -> bool:
        """Whether the controller was given an estimate (the records hold truth and estimate)."""
        return bool(self.estimate_names)

    def record(
        self,
        t: float,
        command: Command,
        limited: LimitedCommand,
        solve_time: float,
        truth=None,
        estimate=None,
        variance=None,
    ) -> None:
        """Append the record of the sample at time ``t`` (s): the controller's ``command``, the
        result ``limited`` of the actuator limits and the wall time ``solve_time`` (s) of the
        controller call; on output feedback also the true state ``truth``, the ``estimate``
        and its covariance's diagonal ``variance`` (SI, rad)."""
        if self.output_feedback:
            parts = [np.asarray(v, dtype=float).ravel().copy() for v in (truth, estimate, variance)]
            sizes = (len(self.state_names), len(self.estimate_names), len(self.estimate_names))
            if any(p.size != n for p, n in zip(parts, sizes)):
                raise InputError(
                    f"controller log: truth, estimate and variance of {sizes} entries expected "
                    f"at t = {t:g} s"
                )
            self._estimates.append(tuple(parts))
        elif truth is not None or estimate is not None or variance is not None:
            raise InputError("controller log: no estimation names given, so no estimate to record")
        self._rows.append(
            (
                float(t),
                np.asarray(command.values, dtype=float).copy(),
                limited.applied.copy(),
                limited.at_bound.copy(),
                limited.rate_limited.copy(),
                float(solve_time),
                int(command.iterations),
                bool(command.fallback),
                str(command.status),
                str(command.message),
            )
        )

    def __len__(self) -> int:
        return len(self._rows)

    def _column(self, i: int, n: int | None = None, dtype=float) -> np.ndarray:
        if not self._rows:
            return np.zeros((0, n) if n else 0, dtype=dtype)
        return np.array([r[i] for r in self._rows], dtype=dtype)

    # ------------------------------------------------------------------ the records
    @property
    def t(self) -> np.ndarray:
        """Sample times (s), shape ``(n,)``."""
        return self._column(0)

    @property
    def commanded(self) -> np.ndarray:
        """Commands before the limits, ``(n, n_free)`` (SI, rad)."""
        return self._column(1, len(self.controls))

    @property
    def applied(self) -> np.ndarray:
        """Values applied to the plant, ``(n, n_free)`` (SI, rad)."""
        return self._column(2, len(self.controls))

    @property
    def at_bound(self) -> np.ndarray:
        """Which controls sat on a bound, ``(n, n_free)`` bool."""
        return self._column(3, len(self.controls), bool)

    @property
    def rate_limited(self) -> np.ndarray:
        """Which controls the rate limit clipped, ``(n, n_free)`` bool."""
        return self._column(4, len(self.controls), bool)

    @property
    def solve_time(self) -> np.ndarray:
        """Wall time of each controller call (s), ``(n,)``."""
        return self._column(5)

    @property
    def iterations(self) -> np.ndarray:
        """Solver iterations of each sample, ``(n,)``."""
        return self._column(6, dtype=int)

    @property
    def fallback(self) -> np.ndarray:
        """Which samples flew a fallback, ``(n,)`` bool."""
        return self._column(7, dtype=bool)

    @property
    def status(self) -> list[str]:
        """The controller's status of each sample."""
        return [r[8] for r in self._rows]

    @property
    def messages(self) -> list[str]:
        """The controller's message of each sample (``""`` when none)."""
        return [r[9] for r in self._rows]

    def _estimate_column(self, i: int, n: int) -> np.ndarray:
        if not self._estimates:
            return np.zeros((0, n))
        return np.array([r[i] for r in self._estimates])

    @property
    def truth(self) -> np.ndarray:
        """On output feedback: the true state at each sample, ``(n, len(state_names))``."""
        return self._estimate_column(0, len(self.state_names))

    @property
    def estimate(self) -> np.ndarray:
        """On output feedback: the estimate at each sample, ``(n, len(estimate_names))``."""
        return self._estimate_column(1, len(self.estimate_names))

    @property
    def variance(self) -> np.ndarray:
        """On output feedback: the diagonal of the estimate's covariance at each sample."""
        return self._estimate_column(2, len(self.estimate_names))

    @property
    def fallbacks(self) -> int:
        """Number of samples that flew a fallback."""
        return int(self.fallback.sum())

    @property
    def statuses(self) -> dict[str, int]:
        """How many samples ended with each status."""
        return dict(collections.Counter(self.status))

    def solve_time_percentiles(self, q=(50.0, 99.0)) -> dict[str, float]:
        """Percentiles ``q`` (in %) of the controller call times, in ms, keyed ``p50`` …, plus
        ``max``; the first call (a cold start) is included."""
        st = self.solve_time * 1e3
        if not st.size:
            return {}
        out = {f"p{v:g}": float(np.percentile(st, v)) for v in q}
        out["max"] = float(st.max())
        return out

    def check_complete(self, t_end: float) -> None:
        """Raise :class:`~airship_casadi.errors.InputError` unless the log has exactly one record
        per sample ``k ts`` in ``[0, t_end)``, in order; ``t_end`` is the run's end (s)."""
        n = round(t_end / self.ts)
        expected = np.arange(n) * self.ts
        if len(self) != n or not np.allclose(self.t, expected, rtol=0, atol=1e-9 * self.ts * n):
            raise InputError(
                f"controller log of {self.controller!r} holds {len(self)} records, the run has "
                f"{n} samples of {self.ts:g} s"
            )

    # ------------------------------------------------------------------ export
    def _meta(self) -> dict:
        return {
            "controller": self.controller,
            "controls": list(self.controls),
            "units": [unit(c) for c in self.controls],
            "ts": self.ts,
            "fallbacks": self.fallbacks,
            "statuses": self.statuses,
            "solve_time_ms": self.solve_time_percentiles(),
            "state_names": list(self.state_names),
            "estimate_names": list(self.estimate_names),
        }

    def _arrays(self) -> dict[str, np.ndarray]:
        fields = _ARRAY_FIELDS + (_ESTIMATE_FIELDS if self.output_feedback else ())
        return {name: getattr(self, name) for name in fields}

    def save(self, path: str | Path) -> Path:
        """Write the log to ``path``, a ``.csv``, ``.npz`` or ``.json`` file chosen by the suffix
        (atomically). Returns the path."""
        path = Path(path)
        arrays = self._arrays()
        if path.suffix.lower() == ".csv":
            with atomic_file(path) as tmp:
                self._write_csv(tmp, arrays)
            return path
        arrays["status"] = np.array(self.status, dtype=str)
        arrays["message"] = np.array(self.messages, dtype=str)
        return save_arrays(path, arrays, self._meta(), LOG_FORMATS, "log")

    def _write_csv(self, path: Path, arrays: dict) -> None:
        header = ["t [s]"]
        for kind in ("commanded", "applied"):
            header += [f"{kind}_{c} [{unit(c)}]" for c in self.controls]
        header += [f"at_bound_{c}" for c in self.controls]
        header += [f"rate_limited_{c}" for c in self.controls]
        header += ["solve_time [s]", "iterations", "fallback", "status", "message"]
        header += [f"truth_{n} [{unit(n)}]" for n in self.state_names]
        header += [f"estimate_{n} [{unit(n)}]" for n in self.estimate_names]
        header += [f"variance_{n} [({unit(n)})^2]" for n in self.estimate_names]
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for k in range(len(self)):
                w.writerow(
                    [repr(float(arrays["t"][k]))]
                    + [repr(float(v)) for v in arrays["commanded"][k]]
                    + [repr(float(v)) for v in arrays["applied"][k]]
                    + [int(v) for v in arrays["at_bound"][k]]
                    + [int(v) for v in arrays["rate_limited"][k]]
                    + [
                        repr(float(arrays["solve_time"][k])),
                        int(arrays["iterations"][k]),
                        int(arrays["fallback"][k]),
                        self.status[k],
                        self.messages[k],
                    ]
                    + [
                        repr(float(v))
                        for name in (_ESTIMATE_FIELDS if self.output_feedback else ())
                        for v in arrays[name][k]
                    ]
                )

    @classmethod
    def load(cls, path: str | Path) -> ControllerLog:
        """Read a log written by :meth:`save` as ``.npz`` or ``.json`` from ``path``."""
        data, meta = load_arrays(
            path,
            ("status", "message", *_ARRAY_FIELDS, *_ESTIMATE_FIELDS),
            (".npz", ".json"),
            "a controller log",
        )
        names = (tuple(meta.get("state_names", ())), tuple(meta.get("estimate_names", ())))
        feedback = bool(names[1])
        log = cls(
            meta["controller"], tuple(meta["controls"]), meta["ts"], names if feedback else None
        )
        n_free = len(log.controls)
        sizes = (len(names[0]), len(names[1]), len(names[1]))
        for k in range(len(data["t"])):
            values = np.asarray(data["commanded"], dtype=float).reshape(-1, n_free)[k]
            command = Command(
                values,
                status=str(data["status"][k]),
                iterations=int(data["iterations"][k]),
                fallback=bool(data["fallback"][k]),
                message=str(data["message"][k]),
            )
            limited = LimitedCommand(
                np.asarray(data["applied"], dtype=float).reshape(-1, n_free)[k],
                np.asarray(data["at_bound"], dtype=bool).reshape(-1, n_free)[k],
                np.asarray(data["rate_limited"], dtype=bool).reshape(-1, n_free)[k],
            )
            extra = {}
            if feedback:
                extra = {
                    f: np.asarray(data[f], dtype=float).reshape(-1, n)[k]
                    for f, n in zip(_ESTIMATE_FIELDS, sizes)
                }
            log.record(float(data["t"][k]), command, limited, float(data["solve_time"][k]), **extra)
        return log
