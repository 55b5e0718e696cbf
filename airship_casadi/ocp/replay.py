"""Plans replayed open loop in the simulator (CVODES), not in the planner's discretisation, and
checked there.

:func:`replay` feeds a plan's zero-order-hold controls to
:func:`airship_casadi.simulation.simulate` with tight tolerances (1e-10), so the replay shows
whether the plan holds without the transcription's approximation (RK4 steps, collocation
polynomials). :func:`check` replays a plan densely (1 s output by default) and measures it
against its problem: the violation of every path band on the dense replay, of every terminal
constraint at its end, and the problem's objective on the replayed nodes — the same measures for
every transcription, so plans of different transcriptions compare on equal terms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model import AirshipModel
from ..settings import IntegratorOptions
from ..simulation import simulate
from ..trajectory import Trajectory
from ..wind import WindProfile
from .result import Plan
from .terms import profile_values

__all__ = ["replay", "check", "ReplayCheck", "BAND_TOLERANCE"]

#: A path band counts as held on the replay when no sample leaves it by more than this fraction
#: of its width (one-sided bands: of the bound's magnitude, at least 1 in its unit); a terminal
#: constraint is met within this fraction of its target's magnitude (at least 1 in its unit).
BAND_TOLERANCE = 1e-4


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
    per control interval; ``tol`` the CVODES relative and absolute tolerance."""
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


@dataclass(frozen=True)
class ReplayCheck:
    """A plan measured on its dense replay.

    Parameters
    ----------
    objective : float
        The problem's objective on the replayed node states (with the plan's controls).
    path : dict
        Per path constraint (``"theta"``, ``"altitude"`` …; repeated names get ``#2`` …): the
        largest excursion outside its band on the replay (SI, >= 0).
    final : dict
        Per terminal constraint: its violation at the replay's end (SI, >= 0).
    tolerance : dict
        What each path band and terminal constraint allows (keys of ``path`` and ``final``;
        see ``BAND_TOLERANCE``).
    trajectory : Trajectory
        The dense replay.
    """

    objective: float
    path: dict[str, float]
    final: dict[str, float]
    tolerance: dict[str, float]
    trajectory: Trajectory = field(repr=False)

    @property
    def bands_held(self) -> bool:
        """Every path band held and every terminal constraint met within its tolerance."""
        return all(v <= self.tolerance[k] for k, v in {**self.path, **self.final}.items())

    def as_dict(self) -> dict:
        """JSON-ready: objective, path and final violations, tolerances, ``bands_held``."""
        return {
            "objective": self.objective,
            "path_violation": dict(self.path),
            "final_violation": dict(self.final),
            "tolerance": dict(self.tolerance),
            "bands_held": self.bands_held,
        }


def _tolerance(lo: np.ndarray, hi: np.ndarray) -> float:
    width = hi - lo
    if np.all(np.isfinite(width)):
        return BAND_TOLERANCE * float(width.min())
    finite = np.abs(np.r_[lo[np.isfinite(lo)], hi[np.isfinite(hi)]])
    return BAND_TOLERANCE * max(1.0, float(finite.max(initial=0.0)))


def check(solver, plan: Plan, output_step: float = 1.0) -> ReplayCheck:
    """Replay ``plan`` (from its first node state, at its node times) with outputs every
    ``output_step`` s or finer, and measure it against the problem of ``solver`` (an
    :class:`~airship_casadi.ocp.solver.OcpSolver`, which also gives the objective).

    Parameters
    ----------
    solver : OcpSolver
        The solver whose problem the plan solves.
    plan : Plan
        The plan.
    output_step : float
        Largest spacing of the replay's output samples (s).

    Returns
    -------
    ReplayCheck
    """
    prob = solver.problem
    dt = float(np.max(np.diff(plan.t)))
    n = max(1, math.ceil(dt / output_step - 1e-9))
    rep = replay(prob.model, plan, plan.x[0], wind=prob.wind, samples_per_interval=n)
    x_nodes = rep.matrix(prob.model.state_names)[::n]
    objective = solver.objective(plan.t, x_nodes, plan.u)
    after = rep.t > plan.t[0]
    t = rep.t[after]
    path, tolerance = {}, {}
    seen: dict[str, int] = {}
    for b in prob.path_constraints:
        seen[b.name] = seen.get(b.name, 0) + 1
        key = b.name if seen[b.name] == 1 else f"{b.name}#{seen[b.name]}"
        lo = profile_values(b.lower, t, f"lower path bound of {b.name}")
        hi = profile_values(b.upper, t, f"upper path bound of {b.name}")
        v = rep[b.name][after]
        path[key] = float(np.maximum(np.maximum(lo - v, v - hi), 0.0).max(initial=0.0))
        tolerance[key] = _tolerance(lo, hi)
    final = {}
    for b in prob.final_constraints:
        key = f"final {b.name}"
        v = float(rep[b.name][-1])
        final[key] = max(b.lower - v, v - b.upper, 0.0)
        target = max(abs(x) for x in (b.lower, b.upper) if np.isfinite(x))
        tolerance[key] = BAND_TOLERANCE * max(1.0, target)
    return ReplayCheck(objective, path, final, tolerance, rep)
