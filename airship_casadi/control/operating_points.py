"""The operating points of the cruise task along the fuel burn: the trims that hold the task.

With two free controls (T_main, delta_e) a frozen-fuel trim has two degrees of freedom, airspeed
and air-path angle; the task asks for three things (pitch theta_0, airspeed V_0, the no-burn
path's climb rate). At the start all three hold; as the CM moves they cannot: the trim at V_0 on
the no-burn path pitches up by alpha (0.52 deg at half tank), outside the ±0.5 deg band. The
operating point of fuel fraction f is therefore the trim that keeps the *pitch* and the *climb
rate* ``V sin(gamma_a) = V_0 sin(gamma_0)`` (the altitude of the path), and lets the airspeed
go (21.09 m/s at half tank, 20.34 at full) — the steady state a controller with integral action on
pitch and altitude settles to. With the thrust tilt gamma free as well, the three requests can
all be met: the operating point is the trim at V_0 on the no-burn path whose gamma keeps the
pitch.

Each point is a :class:`~airship_casadi.trim.Trimmer` trim (frozen fuel at fraction f, bounds of
the task's actuators) inside a one-dimensional secant search on the airspeed (two controls) or on
gamma (three), warm-started from the previous point; the pitch is matched to 1e-10 rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, SolverError
from ..trim import Trimmer, TrimResult, TrimSpec
from .task import CruiseTask

__all__ = ["OperatingPoints", "operating_points", "PITCH_TOLERANCE"]

#: Largest pitch mismatch (rad) of an operating point.
PITCH_TOLERANCE = 1e-10
_MAX_SECANT = 30


@dataclass(frozen=True)
class OperatingPoints:
    """Operating points of a task over fuel fractions (frozen-fuel trims, SI units, rad).

    Parameters
    ----------
    fuel_fraction : numpy.ndarray
        Fuel fractions, shape ``(n,)``.
    x : numpy.ndarray
        Trimmed states ``(n, nx)`` (position at the origin, start altitude).
    u : numpy.ndarray
        Trimmed controls ``(n, nu)``.
    trims : tuple of TrimResult
        The trims themselves.
    """

    fuel_fraction: np.ndarray
    x: np.ndarray
    u: np.ndarray
    trims: tuple[TrimResult, ...]

    def __len__(self) -> int:
        return len(self.fuel_fraction)


def _spec(task: CruiseTask, fuel_fraction: float, s: float, controls: dict) -> TrimSpec:
    """The trim request of the search variable ``s``: the airspeed (m/s) with two free controls,
    gamma (rad) with three."""
    if "gamma" in task.controls:
        free = tuple(c for c in task.controls if c != "gamma")
        return TrimSpec(
            fuel_fraction=fuel_fraction,
            airspeed=task.airspeed0,
            flight_path_angle=task.path_angle,
            free=free,
            controls={**controls, "gamma": s},
            bounds={c: task.limits.bounds[c] for c in free},
            altitude=float(-task.x0[task.model.index("z")]),
        )
    ratio = task.climb_rate / s
    if not abs(ratio) < 1:
        raise SolverError(
            f"no operating point at fuel fraction {fuel_fraction:g}: airspeed {s:.4g} m/s cannot "
            f"climb at {task.climb_rate:.4g} m/s",
            status="airspeed too low",
        )
    return TrimSpec(
        fuel_fraction=fuel_fraction,
        airspeed=s,
        flight_path_angle=math.asin(ratio),
        free=task.controls,
        controls=controls,
        bounds=dict(task.limits.bounds),
        altitude=float(-task.x0[task.model.index("z")]),
    )


def operating_points(
    task: CruiseTask, fuel_fractions, trimmer: Trimmer | None = None
) -> OperatingPoints:
    """The operating points of ``task`` at ``fuel_fractions`` (see the module docstring).

    Parameters
    ----------
    task : CruiseTask
        The task: its pitch, climb rate, free controls and actuator bounds.
    fuel_fractions : sequence of float
        Fuel fractions in [0, 1], solved in the order given (each warm-starts the next).
    trimmer : Trimmer, optional
        A trimmer of the task's airship to reuse (default: a new one).

    Returns
    -------
    OperatingPoints

    Raises
    ------
    SolverError
        If a trim fails or the search does not match the pitch.

    Examples
    --------
    >>> from airship_casadi.control import cruise_task
    >>> ops = operating_points(cruise_task(), [1.0, 0.5])
    >>> [round(float(v), 2) for v in ops.x[:, 6]]  # u (m/s): the airspeed goes up
    [20.34, 21.09]
    """
    fractions = [float(f) for f in fuel_fractions]
    if not fractions:
        raise InputError("fuel_fractions must not be empty")
    trimmer = trimmer or Trimmer(task.model)
    theta = task.model.index("theta")
    fixed = dict(zip(task.model.control_names, task.u0.tolist()))
    s = 0.0 if "gamma" in task.controls else task.airspeed0
    ds = 1e-3 if "gamma" in task.controls else 0.05
    last: TrimResult | None = None
    trims = []
    for ff in fractions:
        last = _solve_point(task, trimmer, ff, s, ds, fixed, last, theta)
        _check_bounds(task, last)
        trims.append(last)
        s = last.control["gamma"] if "gamma" in task.controls else last.derived["airspeed"]
    return OperatingPoints(
        np.array(fractions),
        np.array([r.x for r in trims]),
        np.array([r.u for r in trims]),
        tuple(trims),
    )


def _check_bounds(task: CruiseTask, trim: TrimResult) -> None:
    """The search variable gamma is a fixed control of the trim: check it against its bounds."""
    if "gamma" not in task.controls:
        return
    lo, hi = task.limits.bounds["gamma"]
    g = trim.control["gamma"]
    if not lo <= g <= hi:
        raise SolverError(
            f"no operating point at fuel fraction {trim.fuel_fraction:g}: it needs gamma = "
            f"{math.degrees(g):.4g} deg, outside its bounds [{math.degrees(lo):.4g}, "
            f"{math.degrees(hi):.4g}] deg",
            status="gamma out of bounds",
        )


def _solve_point(task, trimmer, ff, s, ds, fixed, guess, theta) -> TrimResult:
    """Secant search on ``s`` for the trim at fuel fraction ``ff`` with the task's pitch."""

    def mismatch(value, warm):
        res = trimmer.solve(_spec(task, ff, value, fixed), warm)
        return res, float(res.x[theta] - task.theta0)

    r0, e0 = mismatch(s, guess)
    if abs(e0) <= PITCH_TOLERANCE:
        return r0
    s1 = s + ds
    r1, e1 = mismatch(s1, r0)
    for _ in range(_MAX_SECANT):
        if abs(e1) <= PITCH_TOLERANCE:
            return r1
        if e1 == e0:
            break
        s, s1, e0 = s1, s1 - e1 * (s1 - s) / (e1 - e0), e1
        r1, e1 = mismatch(s1, r1)
    raise SolverError(
        f"no operating point at fuel fraction {ff:g}: the pitch stays {math.degrees(e1):.3g} deg "
        f"from {math.degrees(task.theta0):.4g} deg after {_MAX_SECANT} secant steps",
        status="pitch not matched",
    )
