"""The result of an optimal-control solve: the plan (state and control schedules by name), the
solver statistics, and exports to CSV, NPZ and JSON.

Times in s; states and controls in SI units and radians (see :mod:`airship_casadi.conventions`).
Controls are piecewise constant: ``u[k]`` acts on ``[t[k], t[k+1])``.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError, StateError
from ..layout import state_group, unit
from ..outputs import atomic_file, write_text

__all__ = ["Plan", "SolveStats"]


@dataclass(frozen=True)
class SolveStats:
    """Ipopt's outcome and timings: build (NLP construction, s) and solve (Ipopt, s) separately.

    Parameters
    ----------
    status : str
        Ipopt's return status (e.g. ``"Solve_Succeeded"``).
    success : bool
        Whether Ipopt reports success.
    iterations : int
        Ipopt iterations.
    objective : float
        Final objective value (dimensionless: the objective terms are scaled).
    build_time : float
        Building the NLP and the solver, including any compilation (s).
    solve_time : float
        The Ipopt call (s).
    n_decision : int
        Number of decision variables.
    n_constraints : int
        Number of NLP constraints.
    """

    status: str
    success: bool
    iterations: int
    objective: float
    build_time: float
    solve_time: float
    n_decision: int
    n_constraints: int

    @property
    def time_per_iteration(self) -> float:
        """Solve time per Ipopt iteration (s)."""
        return self.solve_time / max(self.iterations, 1)

    def as_dict(self) -> dict:
        """The statistics as a JSON-ready dict, with ``time_per_iteration`` and ``total_time``
        (s)."""
        return {
            **asdict(self),
            "time_per_iteration": self.time_per_iteration,
            "total_time": self.build_time + self.solve_time,
        }


@dataclass(frozen=True)
class Plan:
    """A solved plan: node times ``t`` (N+1,), states ``x`` (N+1, nx), full controls ``u`` (N, nu).

    Parameters
    ----------
    name : str
        The problem's name (e.g. ``"cruise"``).
    t, x, u : numpy.ndarray
        Node times (s), states at the nodes (SI, rad) and full controls per interval (SI, rad).
    state_names, control_names : tuple of str
        Column names of ``x`` and ``u``.
    free_controls : tuple of str
        The controls the plan chose (the others were held).
    stats : SolveStats
        Ipopt's outcome and timings.
    max_constraint_violation : float
        The largest violation of the (scaled) NLP constraints.
    decision, lam_x, lam_g : numpy.ndarray or None
        Ipopt's primal and dual solution (for warm starts).
    transcription : str
        How the plan was computed (the transcription's one-line description).
    offset : numpy.ndarray or None
        Defect-correction offsets of a corrected collocation (scaled states, one column per
        interval), carried to the next solve of a receding horizon; None otherwise.
    """

    name: str
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]
    free_controls: tuple[str, ...]
    stats: SolveStats
    max_constraint_violation: float
    decision: np.ndarray | None = field(default=None, repr=False)
    lam_x: np.ndarray | None = field(default=None, repr=False)
    lam_g: np.ndarray | None = field(default=None, repr=False)
    transcription: str = ""
    offset: np.ndarray | None = field(default=None, repr=False)

    @property
    def horizon(self) -> float:
        """Length T of the plan (s): last node time minus the first."""
        return float(self.t[-1] - self.t[0])

    def state(self, name: str) -> np.ndarray:
        """The values of state ``name`` at the nodes (SI)."""
        if name not in self.state_names:
            raise StateError(f"unknown state {name!r}; states are {list(self.state_names)}")
        return self.x[:, self.state_names.index(name)]

    def control(self, name: str) -> np.ndarray:
        """The value of control ``name`` on each interval (SI)."""
        if name not in self.control_names:
            raise InputError(f"unknown control {name!r}; controls are {list(self.control_names)}")
        return self.u[:, self.control_names.index(name)]

    def __getitem__(self, name: str) -> np.ndarray:
        """A state at the nodes or a control per interval, by name (as ``Trajectory[name]``)."""
        return self.control(name) if name in self.control_names else self.state(name)

    def fuel_used(self) -> float:
        """Fuel burnt over the horizon (kg, all tanks)."""
        fuel = [self.state_names.index(n) for n in state_group("fuel", self.state_names)]
        return float(np.sum(self.x[0, fuel] - self.x[-1, fuel]))

    # ------------------------------------------------------------------ exports
    def columns(self) -> dict[str, np.ndarray]:
        """Node table by column: ``t``, every state, every control (the last node repeats the last
        control)."""
        u_nodes = np.vstack([self.u, self.u[-1:]])
        cols = {"t": self.t}
        cols.update({n: self.x[:, i] for i, n in enumerate(self.state_names)})
        cols.update({n: u_nodes[:, i] for i, n in enumerate(self.control_names)})
        return cols

    def to_csv(self, path: str | Path) -> Path:
        """Write the node table as CSV to ``path``, in the simulator's format: header ``t`` then the
        names, SI units and radians, full precision. Returns the path."""
        path = Path(path)
        cols = self.columns()
        with atomic_file(path) as tmp:
            np.savetxt(
                tmp,
                np.column_stack(list(cols.values())),
                delimiter=",",
                header=",".join(cols),
                comments="",
                fmt="%.17g",
            )
        return path

    def to_npz(self, path: str | Path) -> Path:
        """Write ``t``, ``x``, ``u``, the names and the solver's primal/dual solution as NPZ to
        ``path``."""
        path = Path(path)
        with atomic_file(path) as tmp, tmp.open("wb") as fh:
            np.savez(
                fh,
                t=self.t,
                x=self.x,
                u=self.u,
                state_names=np.array(self.state_names),
                control_names=np.array(self.control_names),
                free_controls=np.array(self.free_controls),
                decision=self.decision,
                lam_x=self.lam_x,
                lam_g=self.lam_g,
                transcription=np.array(self.transcription),
            )
        return path

    def summary(self) -> dict:
        """JSON-ready summary: name, transcription, start time, horizon, free controls, fuel used
        and the solver statistics."""
        return {
            "name": self.name,
            "transcription": self.transcription,
            "start_time_s": float(self.t[0]),
            "horizon_s": self.horizon,
            "n_intervals": len(self.u),
            "free_controls": list(self.free_controls),
            "fuel_used_kg": self.fuel_used(),
            "max_constraint_violation": self.max_constraint_violation,
            "solver": self.stats.as_dict(),
        }

    def to_json(self, path: str | Path, extra: dict | None = None) -> Path:
        """Write :meth:`summary` (plus the entries of ``extra``) and the node table as JSON to
        ``path``."""
        data = {
            **self.summary(),
            **(extra or {}),
            "units": {n: (unit(n) or "s") for n in self.columns()},
            "nodes": {n: v.tolist() for n, v in self.columns().items()},
        }
        return write_text(path, json.dumps(data, indent=1))
