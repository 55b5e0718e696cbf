"""The missions (:mod:`airship_casadi.cases.missions`) as optimal-control problems: the level
cruise at altitude and the climb to a ceiling, their altitude bands as path constraints
(:func:`~airship_casadi.cases.missions.mission_bounds`, i.e.
:func:`~airship_casadi.ocp.bounds.planning_bounds` with ``altitude``; ``docs/control.md``,
"Missions").

Examples
--------
>>> prob = level_cruise_problem(horizon=300.0, n_intervals=10)
>>> [(b.name, b.lower, b.upper) for b in prob.path_constraints]
[('altitude', 995.0, 1005.0)]
"""

from __future__ import annotations

import math

from ..ocp.problem import OptimalControlProblem
from .missions import (
    CLIMB_ALTITUDE_BAND,
    LEVEL_CRUISE_ALTITUDE_BAND,
    MISSION_CONTROLS,
    MISSION_DURATION,
    climb_task,
    level_cruise_task,
    mission_bounds,
)
from .problems import _finish, cruise_transcription

__all__ = ["level_cruise_problem", "climb_problem"]

_DEG = math.pi / 180.0


def level_cruise_problem(
    horizon: float = MISSION_DURATION,
    n_intervals: int = 100,
    altitude_band: float = LEVEL_CRUISE_ALTITUDE_BAND,
    effort_weight: float = 1e-3,
    transcription=None,
    **options,
) -> OptimalControlProblem:
    """The level cruise (:func:`level_cruise_task`, its options) as an optimal-control problem:
    from its start, track the altitude (scale 5 m), the airspeed (0.1 m/s) and the start's pitch
    (0.5 deg, weight 0.1) plus the control effort, with the altitude within ``altitude_band``
    (m) of the cruise's as a path constraint (:func:`mission_bounds`), over ``horizon`` (s) in
    ``n_intervals`` intervals, by the cruise's transcription unless ``transcription`` says
    otherwise.

    Parameters
    ----------
    horizon : float
        Length of the plan (s).
    n_intervals : int
        Control intervals.
    altitude_band : float
        The altitude band (m), see above.
    effort_weight : float
        Weight of the control-effort terms (scales :data:`~airship_casadi.control.defaults.
        EFFORT_SCALES`).
    transcription : Transcription, optional
        How to solve it.
    **options : float
        The mission's options.

    Returns
    -------
    OptimalControlProblem
    """
    task = level_cruise_task(MISSION_CONTROLS, horizon, **options)
    h = task.start_altitude
    bounds = mission_bounds(task.model.params, (h - altitude_band, h + altitude_band))
    prob = OptimalControlProblem(
        task.model,
        task.x0,
        task.u0,
        horizon,
        n_intervals,
        task.controls,
        name="level_cruise",
        transcription=transcription or cruise_transcription(horizon / n_intervals),
    )
    theta0 = float(task.x0[task.model.index("theta")])
    prob.track("altitude", h, scale=5.0).track("airspeed", task.start_airspeed, scale=0.1)
    prob.track("theta", theta0, weight=0.1, scale=0.5 * _DEG)
    prob.path("altitude", *bounds["altitude"])
    return _finish(prob, bounds, effort_weight)


def climb_problem(
    horizon: float = MISSION_DURATION,
    n_intervals: int = 250,
    altitude_band: float = CLIMB_ALTITUDE_BAND,
    effort_weight: float = 1e-3,
    transcription=None,
    **options,
) -> OptimalControlProblem:
    """The climb (:func:`climb_task`, its options) as an optimal-control problem: from its start
    (the steady climb), track its altitude reference (the ramp to the ceiling, scale 5 m) and
    the airspeed (0.1 m/s) plus the control effort, the altitude never more than
    ``altitude_band`` (m) above the ceiling nor below the start (:func:`mission_bounds`: the
    ceiling as a path constraint), over ``horizon`` (s) in ``n_intervals`` intervals (default
    250: with 50 s intervals the replay overshot the ceiling's bound by 1.2 m between the
    nodes, measured), by the cruise's transcription unless ``transcription`` says otherwise.

    Parameters
    ----------
    horizon : float
        Length of the plan (s).
    n_intervals : int
        Control intervals.
    altitude_band : float
        The altitude band (m), see above.
    effort_weight : float
        Weight of the control-effort terms (scales :data:`~airship_casadi.control.defaults.
        EFFORT_SCALES`).
    transcription : Transcription, optional
        How to solve it.
    **options : float
        The mission's options.

    Returns
    -------
    OptimalControlProblem
    """
    task = climb_task(MISSION_CONTROLS, horizon, **options)
    ref = task.channels["altitude"].reference
    ceiling = float(ref(ref.end))
    bounds = mission_bounds(
        task.model.params, (task.start_altitude - altitude_band, ceiling + altitude_band)
    )
    prob = OptimalControlProblem(
        task.model,
        task.x0,
        task.u0,
        horizon,
        n_intervals,
        task.controls,
        name="climb_to_ceiling",
        transcription=transcription or cruise_transcription(horizon / n_intervals),
    )
    prob.track("altitude", ref, scale=5.0).track("airspeed", task.start_airspeed, scale=0.1)
    prob.path("altitude", *bounds["altitude"])
    return _finish(prob, bounds, effort_weight)
