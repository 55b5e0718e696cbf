"""The missions (:mod:`airship_casadi.cases.missions`) as optimal-control problems: the level
cruise at altitude and the climb to a ceiling, their altitude bands as path constraints
(:func:`~airship_casadi.cases.missions.mission_bounds`, i.e.
:func:`~airship_casadi.ocp.bounds.planning_bounds` with ``altitude``; ``docs/control.md``,
"Missions"), and :func:`mission_measures`, what a plan of either is judged by on its replay.

Examples
--------
>>> prob = level_cruise_problem(horizon=300.0, n_intervals=10)
>>> [(b.name, b.lower, b.upper) for b in prob.path_constraints]
[('altitude', 995.0, 1005.0)]
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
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

__all__ = ["level_cruise_problem", "climb_problem", "mission_measures", "altitude_reference"]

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


def altitude_reference(prob: OptimalControlProblem, t) -> np.ndarray:
    """The altitude (m) a mission problem ``prob`` tracks, at the times ``t`` (s from the start):
    the level cruise's constant altitude, the climb's ramp to the ceiling."""
    ref = next((term.reference for term in prob.tracking_terms if term.name == "altitude"), None)
    if ref is None:
        raise InputError(f"the problem {prob.name!r} tracks no altitude: not a mission problem")
    t = np.asarray(t, dtype=float)
    return np.asarray(ref(t), dtype=float) if callable(ref) else np.full(t.shape, float(ref))


def mission_measures(prob: OptimalControlProblem, traj) -> dict[str, tuple[float, str]]:
    """What a mission problem ``prob`` (:func:`level_cruise_problem`, :func:`climb_problem`) is
    judged by on the flight ``traj`` (a replay :class:`~airship_casadi.trajectory.Trajectory`):
    ``name -> (value, SI unit)`` — the largest altitude error from the tracked altitude
    (:func:`altitude_reference`), the highest altitude, the largest airspeed error, the largest
    pitch deviation from the start's, the final altitude and the fuel used.

    Examples
    --------
    >>> import numpy as np
    >>> from airship_casadi.ocp.replay import replay
    >>> prob = level_cruise_problem(horizon=100.0, n_intervals=4)
    >>> held = replay(prob.model, (np.linspace(0, 100, 5), np.tile(prob.u0, (4, 1))), prob.x0)
    >>> m = mission_measures(prob, held)  # the start's controls held: the burn lifts it
    >>> m["max_altitude_error"][1], round(m["final_altitude"][0])
    ('m', 1002)
    """
    model = prob.model
    tracked = {term.name: term.reference for term in prob.tracking_terms}
    if "altitude" not in tracked or "airspeed" not in tracked:
        raise InputError(
            f"mission measures are for the mission problems (level_cruise, climb_to_ceiling), "
            f"not {prob.name!r}"
        )
    altitude = -traj["z"]
    theta0 = float(prob.x0[model.index("theta")])
    fuel = model.layout.state.group("fuel")
    error = altitude - altitude_reference(prob, traj.t - traj.t[0])
    return {
        "max_altitude_error": (float(np.abs(error).max()), "m"),
        "highest_altitude": (float(altitude.max()), "m"),
        "max_airspeed_error": (float(np.abs(traj["airspeed"] - tracked["airspeed"]).max()), "m/s"),
        "max_pitch_deviation": (float(np.abs(traj["theta"] - theta0).max()), "rad"),
        "final_altitude": (float(altitude[-1]), "m"),
        "fuel_used": (float(sum(traj[n][0] - traj[n][-1] for n in fuel)), "kg"),
    }
