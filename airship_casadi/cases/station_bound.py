"""The least distance from its point at which any controller can keep the station-keeping
airship through a gust: an optimal-control problem with perfect foresight of the wind that
minimises the largest distance from the point (epigraph form), under the airship's control
bounds and rate limits, on a fine control grid, replayed in the simulator.

The problem (:func:`station_bound`), for the station-keeping task
(:func:`~airship_casadi.cases.missions.station_keeping_task`) in a condition on top of its wind
(default: the paper's gust, :data:`~airship_casadi.cases.cruise.PAPER_GUST`, on the boundary
layer)::

    minimise    r2
    over        T_main(t), delta_e(t) held on intervals of ``step`` s (zero-order hold)
    subject to  the model (RK4, one step per interval) in the wind field at the state,
                x_N(t_k)^2 + y_E(t_k)^2 + (h(t_k) - h_0)^2 <= r2   at every node k = 1 ... N,
                the controls' bounds, and |u_k - u_{k-1}| <= rate * step (u_{-1} = the start's),
                the controls held at the start's before ``free_from`` (s; default the start),

from the frozen-fuel trim over the point at ``start`` (the task's start at 0, else its
operating point at the fuel the trim burns by then). ``sqrt(r2)`` is the least largest distance
on the grid; the plan replayed in the simulator (CVODES, every 0.1 s) is a flight the actuators
can fly, whose largest distance (:attr:`StationBound.replay_radius`) no controller with the same
limits can beat by more than the grid's effect. With ``free_from`` at the gust's start the
controls know nothing before it: the bound of a controller that is at rest over the point when
the gust begins and learns the whole gust then, a lower bound for every causal controller in that
state. Ipopt finds a local optimum: :func:`station_bound` takes a ``guess`` so that other starts
can be tried (``docs/control.md``, "Missions").

Examples
--------
The start of a window at 400 s: at rest over the point, with the fuel burnt by then (a solve of
:func:`station_bound` takes seconds to minutes; ``tests/cases/test_station_bound.py``):

>>> from airship_casadi.cases.missions import station_keeping_task
>>> task = station_keeping_task()
>>> x, u = bound_start(task, 400.0)
>>> round(float(x[task.model.index("x")]), 6), round(-float(x[task.model.index("z")]), 6)
(0.0, 50.0)
>>> bool(task.fuel_fraction(x) < task.fuel_fraction(task.x0))
True
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..control.actuators import ActuatorLimits
from ..control.conditions import Condition
from ..control.defaults import EFFORT_SCALES
from ..control.operating_points import operating_points
from ..errors import InputError, SolverError
from ..ocp.multiple_shooting import IntervalIntegrator, stage_times
from ..ocp.replay import replay
from ..trajectory import Trajectory
from ..validation import positive
from .cruise import PAPER_GUST
from .missions import MissionTask, in_mission_wind, station_distance, station_keeping_task

__all__ = ["StationBound", "station_bound", "bound_start", "BOUND_STEP", "REPLAY_STEP"]

#: The bound's control grid (s): 1 s, ten times finer than the controllers' sample.
BOUND_STEP = 1.0
#: Spacing (s) of the replay's samples.
REPLAY_STEP = 0.1
#: Weight of the regularising term (the squared control steps on the effort scales
#: :data:`~airship_casadi.control.defaults.EFFORT_SCALES`: 1 N, 0.1 rad) beside r2 (m^2): it
#: makes the optimum unique where the distance is not active.
_SMOOTHING = 1e-6
#: The largest RK4 step (s) of the bound's dynamics (stable on the AS500's fastest mode below
#: 1.2 s, :data:`~airship_casadi.ocp.multiple_shooting.SHOOTING_INTEGRATOR`).
_RK4_STEP = 1.0
_STATE_SCALES = {"x": 10.0, "z": 10.0, "theta": 0.1, "u": 10.0, "w": 1.0, "q": 0.01}
_CONTROL_SCALES = {"T_main": 10.0, "delta_e": 0.1}


@dataclass(frozen=True)
class StationBound:
    """The solved bound (SI units, rad; see the module docstring).

    Parameters
    ----------
    radius : float
        The least largest distance from the point over the nodes (m): ``sqrt(r2)``.
    replay_radius : float
        The largest distance of the replay (m), every :data:`REPLAY_STEP` s.
    t : numpy.ndarray
        Node times (s), ``(N + 1,)``.
    controls : numpy.ndarray
        The free controls on each interval ``(N, n_free)`` (N, rad), in ``names``.
    names : tuple of str
        The free controls.
    trajectory : Trajectory
        The replay.
    limits : ActuatorLimits
        The bounds and rate limits flown.
    status : str
        Ipopt's return status.
    iterations : int
        Ipopt's iterations.
    solve_time : float
        Wall time of building and solving the NLP (s).
    """

    radius: float
    replay_radius: float
    t: np.ndarray
    controls: np.ndarray
    names: tuple[str, ...]
    trajectory: Trajectory
    limits: ActuatorLimits
    status: str
    iterations: int
    solve_time: float

    def control(self, name: str) -> np.ndarray:
        """The free control ``name`` on each interval (N, rad)."""
        return self.controls[:, self.names.index(name)]

    def describe(self) -> dict:
        """The bound in JSON-ready numbers."""
        return {
            "radius_m": self.radius,
            "replay_radius_m": self.replay_radius,
            "start_s": float(self.t[0]),
            "end_s": float(self.t[-1]),
            "step_s": float(self.t[1] - self.t[0]),
            "bounds": {c: list(b) for c, b in self.limits.bounds.items()},
            "rates": dict(self.limits.rates),
            "max_controls": dict(zip(self.names, self.controls.max(axis=0).tolist())),
            "status": self.status,
            "iterations": self.iterations,
            "solve_time_s": self.solve_time,
        }


def bound_start(task: MissionTask, start: float) -> tuple[np.ndarray, np.ndarray]:
    """The state and controls over the point at the time ``start`` (s): the task's start at 0,
    else its operating point (frozen-fuel trim) at the fuel its start burns by then."""
    if start == 0.0:
        return task.x0, task.u0
    flow = -float(np.sum(task.model.derived(task.x0, task.u0)["fuel_flow"]))
    fraction = task.fuel_fraction(task.x0) - flow * start / task.fuel_capacity
    point = operating_points(task, [fraction])
    return point.x[0], point.u[0]


def station_bound(
    task: MissionTask | None = None,
    gust: tuple[float, float, float] = PAPER_GUST,
    start: float | None = None,
    end: float | None = None,
    step: float = BOUND_STEP,
    limits: ActuatorLimits | None = None,
    free_from: float | None = None,
    guess: Trajectory | None = None,
    max_iter: int = 3000,
) -> StationBound:
    """The least largest distance from the point through ``gust`` (module docstring).

    Parameters
    ----------
    task : MissionTask, optional
        A station-keeping task (default :func:`station_keeping_task` with its defaults).
    gust : (float, float, float)
        The 1-cosine gust along north on top of the task's wind: amplitude (m/s), start (s),
        length (s); default the paper's.
    start, end : float, optional
        The window (s): default from 100 s before the gust to 180 s after its end (within the
        task's duration).
    step : float
        The control grid (s; the dynamics in RK4 steps of at most 1 s).
    limits : ActuatorLimits, optional
        Bounds and rate limits of the free controls (default the task's).
    free_from : float, optional
        The controls are held at the start's before this time (s; default ``start``: free
        throughout, perfect foresight).
    guess : Trajectory, optional
        A flight over the window, with its controls (a closed loop's trajectory, or another
        bound's :attr:`StationBound.trajectory`), to start Ipopt from (sampled at the nodes;
        default: the start held).
    max_iter : int
        Ipopt's iteration limit.

    Returns
    -------
    StationBound

    Raises
    ------
    SolverError
        If Ipopt does not converge (its status named).
    """
    task = station_keeping_task() if task is None else task
    if not isinstance(task, MissionTask) or task.wind is None or "north" not in task.channels:
        raise InputError(
            "station_bound needs a station-keeping task (a MissionTask with a wind and a north "
            "channel)"
        )
    amplitude, onset, length = (float(v) for v in gust)
    start = max(0.0, onset - 100.0) if start is None else float(start)
    end = min(task.duration, onset + length + 180.0) if end is None else float(end)
    step = positive("step", step, "s")
    if not 0.0 <= start < end <= task.duration:
        raise InputError(
            f"the window [start, end] (s) must lie in [0, {task.duration:g}] with start < end, "
            f"got [{start:g}, {end:g}]"
        )
    n = round((end - start) / step)
    if n < 2 or not math.isclose(n * step, end - start, rel_tol=0, abs_tol=1e-9):
        raise InputError(
            f"the window {end - start:g} s must be a whole number >= 2 of step {step:g} s"
        )
    free_from = start if free_from is None else float(free_from)
    limits = task.limits if limits is None else limits
    if not isinstance(limits, ActuatorLimits) or tuple(limits.controls) != task.controls:
        raise InputError(f"limits must be ActuatorLimits of {list(task.controls)}")
    clock = time.perf_counter()
    model = task.model
    x0, u0 = bound_start(task, start)
    field = in_mission_wind(task, Condition("gust", gust=(amplitude, onset, length))).wind(
        task.start_altitude, task.start_airspeed
    )
    lateral = set(model.layout.state.group("lateral"))
    states = tuple(s for s in model.state_names if s not in lateral)
    names = task.controls
    substeps = math.ceil(step / _RK4_STEP - 1e-9)
    integrator = IntervalIntegrator(
        model, substeps, free_controls=names, u_fixed=u0, states=states, x_fixed=x0, field=field
    )
    sx = np.array([_STATE_SCALES.get(s, 1.0) for s in states])
    su = np.array([_CONTROL_SCALES[c] for c in names])
    ix = [model.index(s) for s in states]
    free0 = task.free_part(u0)

    X = ca.MX.sym("X", len(states), n + 1)
    U = ca.MX.sym("U", len(names), n)
    r2 = ca.MX.sym("r2")
    Xa, Ua = X * sx, U * su
    t_nodes = start + step * np.arange(n + 1)
    samples = stage_times(t_nodes[:-1], step, substeps).reshape(1, -1)  # each interval's times
    shoot = integrator.step.map(n)(Xa[:, :-1], Ua, samples, step)
    du = ca.horzcat(Ua[:, :1] - free0, ca.diff(Ua, 1, 1))
    point = {c: float(task.channels[c].reference_at(0.0)) for c in ("north", "altitude")}
    north, down = Xa[states.index("x"), 1:], Xa[states.index("z"), 1:]
    d2 = (north - point["north"]) ** 2 + (-down - point["altitude"]) ** 2
    rate = np.where(np.isinf(limits.rate), np.inf, limits.rate * step)
    g = ca.vertcat(ca.vec((shoot - Xa[:, 1:]) / sx), ca.vec(du), ca.vec(d2 - r2))
    lbg = np.r_[np.zeros(len(states) * n), np.tile(-rate, n), np.full(n, -np.inf)]
    ubg = np.r_[np.zeros(len(states) * n), np.tile(rate, n), np.zeros(n)]
    lo_u, hi_u = limits.lower / su, limits.upper / su
    held = t_nodes[:-1] < free_from - 1e-9
    lbu, ubu = np.tile(lo_u, (n, 1)), np.tile(hi_u, (n, 1))
    lbu[held], ubu[held] = free0 / su, free0 / su
    lbx = np.r_[np.tile(x0[ix] / sx, 1), np.full(len(states) * n, -np.inf), lbu.ravel(), 0.0]
    ubx = np.r_[np.tile(x0[ix] / sx, 1), np.full(len(states) * n, np.inf), ubu.ravel(), np.inf]
    effort = np.array([EFFORT_SCALES[c] for c in names])
    smooth = _SMOOTHING * ca.sumsqr(du / effort[:, None])
    nlp = {"x": ca.veccat(X, U, r2), "f": r2 + smooth, "g": g}
    opts = {
        "expand": False,
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.max_iter": int(max_iter),
        "ipopt.tol": 1e-8,
    }
    solver = ca.nlpsol("station_bound", "ipopt", nlp, opts)
    if guess is None:
        w0 = np.r_[np.tile(x0[ix] / sx, n + 1), np.tile(free0 / su, n), 1.0]
    else:
        w0 = _guess_vector(guess, t_nodes, states, names, sx, su, task.start_altitude)
    sol = solver(x0=w0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    status = stats["return_status"]
    if not stats["success"]:
        raise SolverError(
            f"station bound: Ipopt did not converge ({status}) after {stats['iter_count']} "
            "iterations",
            status,
        )
    w = np.asarray(sol["x"]).ravel()
    nx = len(states) * (n + 1)
    controls = w[nx : nx + len(names) * n].reshape(n, len(names)) * su
    full = np.tile(u0, (n, 1))
    full[:, task.free_index] = controls
    traj = replay(model, (t_nodes, full), x0, wind=field, output_step=REPLAY_STEP)
    distance = station_distance(task, traj)
    return StationBound(
        radius=math.sqrt(max(float(w[-1]), 0.0)),
        replay_radius=float(distance.max()),
        t=t_nodes,
        controls=controls,
        names=names,
        trajectory=traj,
        limits=limits,
        status=status,
        iterations=int(stats["iter_count"]),
        solve_time=time.perf_counter() - clock,
    )


def _guess_vector(guess, t_nodes, states, names, sx, su, altitude) -> np.ndarray:
    """The NLP's start from the flight ``guess`` (a Trajectory with states and controls)
    sampled at the nodes ``t_nodes`` (controls at each interval's start)."""
    if not isinstance(guess, Trajectory):
        raise InputError(f"guess must be a Trajectory, got {type(guess).__name__}")
    if guess.t[0] > t_nodes[0] + 1e-9 or guess.t[-1] < t_nodes[-1] - 1e-9:
        raise InputError(
            f"the guess covers [{guess.t[0]:g}, {guess.t[-1]:g}] s, not the window "
            f"[{t_nodes[0]:g}, {t_nodes[-1]:g}] s"
        )
    X = np.stack([np.interp(t_nodes, guess.t, guess[s]) for s in states])
    U = np.stack([np.interp(t_nodes[:-1], guess.t, guess[c]) for c in names])
    r2 = np.max(X[states.index("x")] ** 2 + (-X[states.index("z")] - altitude) ** 2)
    return np.r_[(X / sx[:, None]).T.ravel(), (U / su[:, None]).T.ravel(), r2]
