"""The operating points of a tracking task along the fuel burn: the trims that hold the task.

An operating point at fuel fraction f is the frozen-fuel trim (:class:`~airship_casadi.trim.
Trimmer`, frozen fuel at f, the task's actuator bounds, the start altitude) on which the task's
*held* channels (:attr:`~.task.TrackingTask.hold`, one per free control) have no error in steady
state — the steady state a controller with integral action on them settles to. The held channels
a trim can meet are

* ``altitude`` (required): its reference's rate is the climb rate ``V sin(gamma_a)`` (0 for
  level flight);
* ``airspeed``: the trim's airspeed is the reference (else the airspeed is free);
* ``theta`` (pitch): not a trim request, so it is met by a one-dimensional secant search on the
  free airspeed (airspeed not held) or on the thrust tilt gamma (a free control; airspeed held),
  warm-started from the previous point; the pitch is matched to 1e-10 rad.

The cruise (pitch and altitude held, T_main and delta_e free) cannot keep all of pitch theta_0,
airspeed V_0 and the no-burn path's climb rate as the CM moves: the trim at V_0 on the path pitches
up by alpha (0.52 deg at half tank), outside the ±0.5 deg band, so its operating point keeps the
pitch and the climb rate and lets the airspeed go (21.09 m/s at half tank, 20.34 at full); with
gamma free as well the trim at V_0 whose gamma keeps the pitch meets all three. Level flight
(altitude and airspeed held) is a trim at each fuel fraction: thrust and elevator hold the
altitude as the CM moves, and the pitch goes where the trim puts it.

With a lateral control free (T_tail, delta_r) the operating point is a straight flight (turn rate
0, :data:`LATERAL_HELD`): a held heading ``psi`` is the trim's heading, a held side velocity
``v`` its sideslip ``asin(v / V)``, a held east position ``y`` (a ground track along north) needs
no request of its own; the roll angle, the sideslip (unless held) and the lateral controls are the
trim's unknowns — the bank and the rudder or tail thrust that hold a CM moved sideways (the
twin-engine airship with an uneven burn). A longitudinal task's trims are unchanged. A held
north position ``x`` (a station) needs no request either: the trim flies at the start's airspeed,
which over a station is the wind's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, SolverError
from ..trim import Trimmer, TrimResult, TrimSpec
from .task import Reference, TrackingTask

__all__ = ["OperatingPoints", "operating_points", "PITCH_TOLERANCE", "LATERAL_HELD"]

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


#: The lateral channels an operating point can hold: the heading psi, the sideslip velocity v
#: and the east position y (a ground track along north).
LATERAL_HELD: tuple[str, ...] = ("psi", "v", "y")


@dataclass(frozen=True)
class _Request:
    """What the trims of a task hold: the climb rate (m/s), the airspeed (m/s, or ``None``: the
    search variable), the pitch (rad, or ``None``: no search) and the search variable; and,
    with a lateral control free or a lateral channel held, the lateral targets
    (``lateral``: straight flight at the heading ``heading`` (rad) with the body side velocity
    ``side`` (m/s, or ``None``: free))."""

    climb_rate: float
    airspeed: float | None
    pitch: float | None
    search: str | None  # "airspeed", "gamma" or None
    lateral: bool = False
    heading: float = 0.0
    side: float | None = None

    @classmethod
    def of(cls, task: TrackingTask) -> _Request:
        held = {task.channels[n].channel: task.channels[n].reference for n in task.hold}
        allowed = {"altitude", "airspeed", "theta", "x", *LATERAL_HELD}
        if len(held) != len(task.hold) or not set(held) <= allowed:
            raise InputError(
                "the operating points hold distinct altitude, airspeed and theta channels, a "
                f"station's x, and {list(LATERAL_HELD)} in straight flight; the task holds "
                f"{[task.channels[n].channel for n in task.hold]}"
            )
        if "altitude" not in held:
            raise InputError("the operating points need the altitude among the held channels")
        if len(task.hold) != len(task.controls):
            raise InputError(
                f"the task holds {len(task.hold)} channels {list(task.hold)} with "
                f"{len(task.controls)} free controls {list(task.controls)}: one per control"
            )
        for name, ref in held.items():
            if not isinstance(ref, Reference) or (name != "altitude" and not ref.constant):
                raise InputError(
                    f"the operating points need a constant reference of {name} (a constant rate "
                    "for the altitude)"
                )
        airspeed = held["airspeed"].value if "airspeed" in held else None
        pitch = held["theta"].value if "theta" in held else None
        search = None
        if pitch is not None:
            search = "airspeed" if airspeed is None else "gamma"
            if search == "gamma" and "gamma" not in task.controls:
                raise InputError("holding pitch and airspeed needs gamma among the controls")
        lateral = bool(
            set(held) & set(LATERAL_HELD)
            or set(task.controls) & set(task.model.layout.control.group("lateral"))
        )
        heading = held["psi"].value if "psi" in held else 0.0
        side = held["v"].value if "v" in held else None
        return cls(held["altitude"].rate, airspeed, pitch, search, lateral, heading, side)

    def lateral_targets(self, airspeed: float) -> dict:
        """The trim's lateral targets at ``airspeed`` (m/s): none for a longitudinal task;
        otherwise no turn, the heading, and the sideslip of the held side velocity."""
        if not self.lateral:
            return {}
        out = {"turn_rate": 0.0, "heading": self.heading}
        if self.side is not None:
            if not abs(self.side) < airspeed:
                raise InputError(
                    f"a side velocity of {self.side:g} m/s needs an airspeed above it, not "
                    f"{airspeed:g} m/s"
                )
            out["sideslip"] = math.asin(self.side / airspeed)
        return out


def _spec(
    task: TrackingTask, req: _Request, fuel_fraction: float, s: float, controls: dict
) -> TrimSpec:
    """The trim request of the search variable ``s``: the airspeed (m/s) or gamma (rad); without
    a search, the held airspeed."""
    if req.search == "gamma":
        free = tuple(c for c in task.controls if c != "gamma")
        return TrimSpec(
            fuel_fraction=fuel_fraction,
            airspeed=req.airspeed,
            flight_path_angle=math.asin(req.climb_rate / req.airspeed),
            free=free,
            controls={**controls, "gamma": s},
            bounds={c: task.limits.bounds[c] for c in free},
            altitude=task.start_altitude,
            **req.lateral_targets(req.airspeed),
        )
    ratio = req.climb_rate / s
    if not abs(ratio) < 1:
        raise SolverError(
            f"no operating point at fuel fraction {fuel_fraction:g}: airspeed {s:.4g} m/s cannot "
            f"climb at {req.climb_rate:.4g} m/s",
            status="airspeed too low",
        )
    return TrimSpec(
        fuel_fraction=fuel_fraction,
        airspeed=s,
        flight_path_angle=math.asin(ratio),
        free=task.controls,
        controls=controls,
        bounds=dict(task.limits.bounds),
        altitude=task.start_altitude,
        **req.lateral_targets(s),
    )


def operating_points(
    task: TrackingTask, fuel_fractions, trimmer: Trimmer | None = None
) -> OperatingPoints:
    """The operating points of ``task`` at ``fuel_fractions`` (see the module docstring).

    Parameters
    ----------
    task : TrackingTask
        The task: its held channels, free controls and actuator bounds.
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
    >>> from airship_casadi.cases.cruise import cruise_task
    >>> task = cruise_task()
    >>> ops = operating_points(task, [1.0, 0.5])
    >>> [round(float(v), 2) for v in ops.x[:, task.model.index("u")]]  # m/s: the airspeed goes up
    [20.34, 21.09]
    """
    fractions = [float(f) for f in fuel_fractions]
    if not fractions:
        raise InputError("fuel_fractions must not be empty")
    trimmer = trimmer or Trimmer(task.model)
    req = _Request.of(task)
    theta = task.model.index("theta")
    fixed = dict(zip(task.model.control_names, task.u0.tolist()))
    if req.search == "gamma":
        s, ds = 0.0, 1e-3
    else:
        s, ds = (task.start_airspeed if req.airspeed is None else req.airspeed), 0.05
    last: TrimResult | None = None
    trims = []
    for ff in fractions:
        last = _solve_point(task, req, trimmer, ff, s, ds, fixed, last, theta)
        _check_bounds(task, req, last)
        trims.append(last)
        if req.search is not None:
            s = last.control["gamma"] if req.search == "gamma" else last.derived["airspeed"]
    return OperatingPoints(
        np.array(fractions),
        np.array([r.x for r in trims]),
        np.array([r.u for r in trims]),
        tuple(trims),
    )


def _check_bounds(task: TrackingTask, req: _Request, trim: TrimResult) -> None:
    """The search variable gamma is a fixed control of the trim: check it against its bounds."""
    if req.search != "gamma":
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


def _solve_point(task, req, trimmer, ff, s, ds, fixed, guess, theta) -> TrimResult:
    """Secant search on ``s`` for the trim at fuel fraction ``ff`` with the held pitch (the trim
    itself when the pitch is not held)."""
    if req.search is None:
        return trimmer.solve(_spec(task, req, ff, s, fixed), guess)

    def mismatch(value, warm):
        res = trimmer.solve(_spec(task, req, ff, value, fixed), warm)
        return res, float(res.x[theta] - req.pitch)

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
        f"from {math.degrees(req.pitch):.4g} deg after {_MAX_SECANT} secant steps",
        status="pitch not matched",
    )
