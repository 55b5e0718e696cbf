"""Replay a plan's controls open loop through the simulator (CVODES), not the planner's RK4.

The planned zero-order-hold controls are fed to :func:`airship_casadi.simulation.simulate` with
tight tolerances (1e-10), so the replay shows whether the plan holds without the planner's
discretisation. The result is a :class:`~airship_casadi.trajectory.Trajectory` sampled at
``samples_per_interval`` points per shooting interval (SI units, NED).
"""

from __future__ import annotations

import numpy as np

from ..model import AirshipModel
from ..settings import IntegratorOptions
from ..simulation import simulate
from ..trajectory import Trajectory
from ..wind import WindProfile
from .result import Plan

__all__ = ["replay"]


def replay(
    model: AirshipModel,
    plan_or_schedule,
    x0,
    wind: WindProfile | None = None,
    samples_per_interval: int = 4,
    tol: float = 1e-10,
) -> Trajectory:
    """Simulate ``model`` from ``x0`` under ``plan_or_schedule``: a :class:`Plan`, or a schedule
    ``(t, u)`` of node times (N+1,) in s and full controls (N, nu) in SI/rad, held on each interval.

    ``wind`` is the (previewed) wind profile or None (calm); ``samples_per_interval`` output samples
    per shooting interval; ``tol`` the CVODES relative and absolute tolerance."""
    if isinstance(plan_or_schedule, Plan):
        t_nodes, u = plan_or_schedule.t, plan_or_schedule.u
    else:
        t_nodes, u = (np.asarray(a, dtype=float) for a in plan_or_schedule)
    n = int(samples_per_interval)
    frac = np.arange(n) / n
    t_grid = np.r_[(t_nodes[:-1, None] + np.diff(t_nodes)[:, None] * frac).ravel(), t_nodes[-1]]
    return simulate(
        model,
        x0,
        t_grid,
        controls=np.repeat(u, n, axis=0),
        wind=wind,
        integrator=IntegratorOptions(method="cvodes", rtol=tol, atol=tol),
        meta={"replay_of": "ocp plan"},
    )
