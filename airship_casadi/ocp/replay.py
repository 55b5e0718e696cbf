"""Replay a plan's controls open loop through an integrator other than the planner's RK4.

The planned zero-order-hold controls are fed to the model and integrated interval by interval
with SciPy's adaptive DOP853 (tolerances 1e-10), so the replay shows whether the plan holds
without the planner's discretisation. States are returned on ``samples_per_interval`` points per
interval (SI units, NED).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.integrate import solve_ivp

from ..errors import SolverError
from ..model import AirshipModel
from .result import Plan


@dataclass(frozen=True)
class Replay:
    """Replayed flight: times ``t`` (s), states ``x`` (len(t), nx), full controls ``u`` (len(t), nu)."""

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    state_names: tuple[str, ...]

    def state(self, name: str) -> np.ndarray:
        return self.x[:, self.state_names.index(name)]


def replay(model: AirshipModel, plan_or_schedule, x0, wind: Callable[[float], np.ndarray] | None = None,
           samples_per_interval: int = 4, rtol: float = 1e-10, atol: float = 1e-10) -> Replay:
    """Integrate ``model`` from ``x0`` under the plan's controls (or a ``(t, u)`` schedule: node
    times (N+1,) and controls (N, nu)) with DOP853; ``wind(t)`` is the NED wind (m/s, m/s^2)."""
    t_nodes, u = (plan_or_schedule.t, plan_or_schedule.u) if isinstance(plan_or_schedule, Plan) else plan_or_schedule
    t_nodes, u = np.asarray(t_nodes, dtype=float), np.asarray(u, dtype=float)
    f = model.f
    no_wind = np.zeros(model.nw)
    ts, xs, us = [t_nodes[:1]], [np.asarray(x0, dtype=float)[None, :]], [u[:1]]
    x = np.asarray(x0, dtype=float)
    for k in range(len(u)):
        def rhs(t, xk, uk=u[k]):
            return np.asarray(f(xk, uk, no_wind if wind is None else wind(t))).ravel()
        grid = np.linspace(t_nodes[k], t_nodes[k + 1], samples_per_interval + 1)
        sol = solve_ivp(rhs, (grid[0], grid[-1]), x, method="DOP853", t_eval=grid[1:], rtol=rtol, atol=atol)
        if not sol.success:
            raise SolverError(f"replay failed in interval {k} (t = {grid[0]:.6g} s): {sol.message}",
                              status=str(sol.status))
        x = sol.y[:, -1]
        ts.append(sol.t)
        xs.append(sol.y.T)
        us.append(np.tile(u[k], (len(sol.t), 1)))
    return Replay(np.concatenate(ts), np.vstack(xs), np.vstack(us), model.state_names)
