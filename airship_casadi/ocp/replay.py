"""Plans replayed open loop in the simulator (CVODES), not in the planner's discretisation, and
checked there.

:func:`replay` feeds a plan's zero-order-hold controls to
:func:`airship_casadi.simulation.simulate` (CVODES at :data:`REPLAY_TOL`), sampled at least every
:data:`~airship_casadi.trajectory.DENSE_STEP` (1 s), so the replay shows whether the plan holds
without the transcription's approximation (RK4 steps, collocation polynomials) and between its
control samples. :func:`check` replays a plan once, densely, and measures it
against its problem: the violation of every path band on the dense replay, of every terminal
constraint at its end, and the problem's objective on the replayed nodes — the same measures for
every transcription, so plans of different transcriptions compare on equal terms.

Asked to (``codegen``, as ``airship-casadi ocp`` does), a replay takes compiled fixed RK4 steps
of :data:`REPLAY_RK4_STEP` instead, where its step is compiled code: code generation on, or its
library in the cache from an earlier such run. Accurate to the bands' tolerance with a margin
(measured against CVODES), it costs a sixth of the CVODES replay; in the virtual machine it
would cost as much, so a replay without the compiled step is CVODES's.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..model import AirshipModel
from ..settings import CodegenLike, IntegratorOptions
from ..simulation import Simulator, simulator_for
from ..trajectory import DENSE_STEP, Trajectory, dense_times
from ..wind.fields import WindField
from ..wind.profiles import WindProfile
from .result import Plan
from .terms import profile_values

__all__ = ["replay", "check", "ReplayCheck", "BAND_TOLERANCE", "REPLAY_TOL", "REPLAY_RK4_STEP"]

#: CVODES tolerance (relative and absolute) of the replays: against 1e-10 it moves no band or
#: terminal violation of the named problems by more than 1e-3 of its tolerance, nor a replayed
#: objective by more than 1e-5 of itself (1e-8 moves the mass-trim objectives, ~1e-5, by 2e-4);
#: measured by ``bench/bench_replay.py`` (docs/ocp.md).
REPLAY_TOL = 1e-9

#: Fixed step (s) of a replay by compiled RK4 (``replay(codegen=...)``): on the default cruise
#: plan its pitch is within 2.5e-8 rad of a CVODES replay at 1e-11 (CVODES at ``REPLAY_TOL``:
#: 1.1e-8), 60x inside the band's tolerance (1.6e-6 rad), its objective within 1.1e-8; 0.5 s
#: is only 2.3x inside (6.8e-7 rad), 1 s outside (2.9e-5 rad). Compiled, it costs a sixth of the
#: CVODES replay (0.12 s against 0.72 s); in the virtual machine as much (0.81 s), so it is
#: taken compiled only: ``replay_rk4`` in ``bench/bench_ocp.py`` (docs/ocp.md).
REPLAY_RK4_STEP = 0.25

#: A path band counts as held on the replay when no sample leaves it by more than this fraction
#: of its width (one-sided bands: of the bound's magnitude, at least 1 in its unit); a terminal
#: constraint is met within this fraction of its target's magnitude (at least 1 in its unit).
BAND_TOLERANCE = 1e-4


def replay(
    model: AirshipModel,
    plan_or_schedule,
    x0,
    wind: WindProfile | WindField | None = None,
    output_step: float = DENSE_STEP,
    tol: float = REPLAY_TOL,
    codegen: CodegenLike | None = None,
) -> Trajectory:
    """Simulate ``model`` from ``x0`` under ``plan_or_schedule``: a :class:`Plan`, or a schedule
    ``(t, u)`` of node times (N+1,) in s and full controls (N, nu) in SI/rad, held on each interval.

    Parameters
    ----------
    model : AirshipModel
        The airship.
    plan_or_schedule : Plan or tuple
        The controls, held on each interval (zero-order hold).
    x0 : array_like
        Start state (SI, rad).
    wind : WindProfile, WindField or None
        The (previewed) wind: a profile, or a field evaluated at the CV along the flight (as
        :func:`~airship_casadi.simulation.simulate` takes it; the problem's own wind in
        :func:`check`); None: calm.
    output_step : float
        Largest spacing of the output samples (s; default :data:`DENSE_STEP`); every node time
        is a sample.
    tol : float
        CVODES relative and absolute tolerance (default :data:`REPLAY_TOL`).
    codegen : CodegenOptions, bool, "auto" or None
        ``None`` (default): CVODES in the virtual machine. Otherwise the replay takes compiled
        fixed RK4 steps of :data:`REPLAY_RK4_STEP` where it can — code generation on (the step
        compiled, or taken from the cache), or off and the step found in the cache that such a
        run left — and is CVODES's where it cannot (no compiler, nothing in the cache).

    Returns
    -------
    Trajectory
        The replay; CVODES restarts only where the controls change (consecutive equal controls
        are one smooth segment, :class:`~airship_casadi.simulation.Simulator`).
    """
    if isinstance(plan_or_schedule, Plan):
        t_nodes, u = plan_or_schedule.t, plan_or_schedule.u
    else:
        t_nodes, u = (np.asarray(a, dtype=float) for a in plan_or_schedule)
    t_grid, nodes = dense_times(t_nodes, output_step)
    controls = np.repeat(u, np.diff(nodes), axis=0)
    sim = None
    if codegen is not None:  # the compiled RK4 if there is one (a fresh look in the cache)
        rk4 = IntegratorOptions(method="rk4", rk4_max_step=REPLAY_RK4_STEP)
        sim = Simulator(model, rk4, codegen, lookup=True)
        if not sim.compiled_rk4(controls, wind, t_grid):
            sim = None
    if sim is None:
        sim = simulator_for(model, IntegratorOptions(method="cvodes", rtol=tol, atol=tol))
    return sim.run(x0, t_grid, controls=controls, wind=wind, meta={"replay_of": "ocp plan"})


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


def check(
    solver,
    plan: Plan,
    output_step: float = DENSE_STEP,
    tol: float = REPLAY_TOL,
    codegen: CodegenLike | None = None,
) -> ReplayCheck:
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
        Largest spacing of the replay's output samples (s; at most :data:`DENSE_STEP`: the
        bands are measured on them).
    tol : float
        CVODES tolerance of the replay.
    codegen : CodegenOptions, bool, "auto" or None
        As for :func:`replay`: ``None``, CVODES; otherwise compiled RK4 steps where it can.

    Returns
    -------
    ReplayCheck
    """
    if not 0 < output_step <= DENSE_STEP:
        raise InputError(
            f"output_step must be in (0, {DENSE_STEP:g}] s: the bands are measured on the "
            f"replay's samples; got {output_step!r}"
        )
    prob = solver.problem
    rep = replay(
        prob.model, plan, plan.x[0], prob.wind, output_step=output_step, tol=tol, codegen=codegen
    )
    x_nodes = rep.matrix(prob.model.state_names)[dense_times(plan.t, output_step)[1]]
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
