"""Trim versus fuel fraction: one spec solved on a grid of fuel fractions with warm starts,
as a table (CSV, JSON) of states, controls and derived quantities."""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError, SolverError
from ..layout import unit
from ..outputs import atomic_file, write_text
from .solver import Trimmer, TrimResult
from .spec import TrimSpec

__all__ = ["sweep", "TrimSweep", "fuel_grid", "DERIVED_COLUMNS"]

#: Derived columns of the table besides states and controls (SI, rad).
DERIVED_COLUMNS = (
    "airspeed",
    "alpha",
    "beta",
    "flight_path_angle",
    "total_mass",
    "cm_x",
    "cm_y",
    "cm_z",
)


@dataclass
class TrimSweep:
    """Trims along fuel fraction.

    Parameters
    ----------
    spec : TrimSpec
        The request solved at every point (its own fuel fraction is replaced).
    results : list of TrimResult
        The solved points, in grid order.
    failures : list of (float, str)
        ``(fuel_fraction, message)`` of the points with no trim.
    """

    spec: TrimSpec
    results: list[TrimResult] = field(default_factory=list)
    failures: list[tuple[float, str]] = field(default_factory=list)

    @property
    def fuel_fractions(self) -> np.ndarray:
        """Fuel fractions of the solved points, in grid order."""
        return np.array([r.fuel_fraction for r in self.results])

    def column(self, name: str) -> np.ndarray:
        """The column ``name`` of the table (one of :meth:`columns`): a state, a control or a
        derived quantity (SI, rad), one value per solved point."""
        if not self.results:
            return np.array([])
        r0 = self.results[0]
        if name in r0.state_names:
            return np.array([r.x[r0.state_names.index(name)] for r in self.results])
        if name in r0.control_names:
            return np.array([r.u[r0.control_names.index(name)] for r in self.results])
        if name in ("cm_x", "cm_y", "cm_z"):
            return np.array([r.derived["cm"]["xyz".index(name[-1])] for r in self.results])
        if name in DERIVED_COLUMNS:
            return np.array([r.derived[name] for r in self.results])
        if name in ("residual", "iterations"):
            return np.array([getattr(r, name) for r in self.results])
        raise InputError(f"unknown column {name!r}; columns are {self.columns()}")

    def columns(self) -> list[str]:
        """Column names of :meth:`table`."""
        if not self.results:
            return ["fuel_fraction"]
        r0 = self.results[0]
        return (
            ["fuel_fraction"]
            + list(r0.state_names)
            + list(r0.control_names)
            + list(DERIVED_COLUMNS)
            + ["residual", "iterations"]
        )

    def table(self) -> np.ndarray:
        """The table as an array, one row per solved point, columns :meth:`columns`."""
        cols = self.columns()
        data = [self.fuel_fractions] + [self.column(c) for c in cols[1:]]
        return np.column_stack(data) if self.results else np.zeros((0, 1))

    def records(self) -> list[dict]:
        """JSON-ready records, one per solved point (see :meth:`TrimResult.to_record`)."""
        return [r.to_record() for r in self.results]

    def to_csv(self, path: str | Path) -> Path:
        """Write the table as CSV to ``path``; the header carries the units (``theta [rad]``).
        Returns the path."""
        path = Path(path)
        units = {
            "alpha": "rad",
            "beta": "rad",
            "flight_path_angle": "rad",
            "airspeed": "m/s",
            "total_mass": "kg",
            "cm_x": "m",
            "cm_y": "m",
            "cm_z": "m",
        }
        header = [
            f"{c} [{units.get(c) or unit(c)}]" if (units.get(c) or unit(c)) else c
            for c in self.columns()
        ]
        with atomic_file(path) as tmp, tmp.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for row in self.table():
                w.writerow([repr(float(v)) for v in row])
        return path

    def to_json(self, path: str | Path) -> Path:
        """Write the records (and failures) as JSON to ``path``. Returns the path."""
        path = Path(path)
        write_text(
            path,
            json.dumps(
                {
                    "records": self.records(),
                    "failures": [{"fuel_fraction": f, "error": m} for f, m in self.failures],
                },
                indent=1,
            ),
        )
        return path


def fuel_grid(n: int) -> np.ndarray:
    """``n`` fuel fractions from full (1) to empty (0), the order a flight burns them."""
    if int(n) != n or n < 2:
        raise InputError(f"a fuel-fraction grid needs an integer n >= 2 points, got {n}")
    return np.linspace(1.0, 0.0, int(n))


def sweep(
    spec: TrimSpec,
    fuel_fractions: Iterable[float],
    trimmer: Trimmer | None = None,
    params=None,
    stop_on_failure: bool = False,
    wind=None,
    north: float = 0.0,
    east: float = 0.0,
) -> TrimSweep:
    """Solve ``spec`` at each of ``fuel_fractions`` (in the given order), warm-starting each solve
    from the last solved point. Points without a trim go to ``failures`` (or raise, with
    ``stop_on_failure``). ``trimmer`` (reused, with its solvers) or ``params`` (default AS500).
    ``wind``, ``north``, ``east``: a wind field (or profile) and the horizontal trim point in it
    (m), as :meth:`Trimmer.solve <airship_casadi.trim.Trimmer.solve>` takes them (default: the
    spec's steady wind). Returns a :class:`TrimSweep`."""
    if trimmer is None:
        from ..params import AirshipParams

        trimmer = Trimmer(params if params is not None else AirshipParams.as500())
    fractions = [float(f) for f in fuel_fractions]
    if not fractions:
        raise InputError("fuel_fractions must not be empty")
    out = TrimSweep(spec)
    last = None
    for ff in fractions:
        try:
            last = trimmer.solve(spec.with_fuel_fraction(ff), last, wind, north, east)
        except SolverError as exc:
            if stop_on_failure:
                raise
            out.failures.append((ff, str(exc)))
            continue
        out.results.append(last)
    return out
