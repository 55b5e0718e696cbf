"""The named optimal-control problems: ``cruise``, ``climb`` and ``gust``.

All three start from the steady flight of the paper's Normal case: 20 N main thrust, full tank,
with the fuel frozen (the trim of :mod:`airship_casadi.trim`; theta = 15.87 deg, u = 20.34 m/s,
w = 0, alpha = 0 with the default aero reading), at 20 m altitude. That flight climbs along its
air-path angle gamma_0 = theta_0 - alpha_0 = 15.87 deg.

Parameters common to the three problems:

* ``model`` (AirshipModel or None): the burning model (default :func:`normal_model`);
* ``start`` ((x0, u0) or None): start state and held controls (SI, rad); default
  :func:`steady_start` of ``model``;
* ``n_intervals`` (int): shooting intervals N;
* ``controls`` (names): the free controls (among T_main, delta_e, gamma, T_tail, delta_r); the
  others are held at ``u0``;
* ``bounds`` (dict name -> (lo, hi) or None): control bounds overriding :data:`DEFAULT_BOUNDS`;
* ``effort_weight`` (float): weight of the control-effort terms (scales :data:`EFFORT_SCALES`);
* ``transcription`` (Transcription or None): how to solve it; default the problem's own
  (:data:`DEFAULT_TRANSCRIPTIONS`, chosen by measurement: the fastest at quality parity).

Default bounds (SI, rad): T_main in [0, 25] N (a little above the paper's 20 N so that thrust can
also be added, not only taken away), delta_e and gamma within ±30 deg. Bounds are never widened
by the solver: an infeasible request raises :class:`~airship_casadi.errors.SolverError`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..errors import AirshipError, ParameterError
from ..model import AirshipModel
from ..params import AirshipParams
from ..scenarios import GUST_AMPLITUDE, GUST_LENGTH
from ..wind import OneMinusCosineGust, WindProfile
from .multiple_shooting import MultipleShooting
from .problem import OptimalControlProblem
from .transcription import Transcription

__all__ = [
    "START_ALTITUDE",
    "NORMAL_THRUST",
    "DEFAULT_BOUNDS",
    "EFFORT_SCALES",
    "PROBLEMS",
    "DEFAULT_TRANSCRIPTIONS",
    "normal_model",
    "steady_start",
    "reference_path",
    "reference_guess",
    "cruise",
    "climb",
    "fig7_gust",
    "gust",
]

DEG = math.pi / 180.0
START_ALTITUDE = 20.0  # m, the paper's initial altitude
NORMAL_THRUST = 20.0  # N, the paper's Normal case
DEFAULT_BOUNDS: dict[str, tuple[float, float]] = {
    "T_main": (0.0, 25.0),
    "delta_e": (-30 * DEG, 30 * DEG),
    "gamma": (-30 * DEG, 30 * DEG),
    "T_tail": (-5.0, 5.0),
    "delta_r": (-30 * DEG, 30 * DEG),
}
#: Scales of the control-effort terms (SI): 1 N of thrust weighs like 0.1 rad of a surface.
EFFORT_SCALES: dict[str, float] = {
    "T_main": 1.0,
    "T_tail": 1.0,
    "gamma": 0.1,
    "delta_e": 0.1,
    "delta_r": 0.1,
}


#: The transcription each named problem uses unless told otherwise.
DEFAULT_TRANSCRIPTIONS: dict[str, Transcription] = {
    "cruise": MultipleShooting(),
    "climb": MultipleShooting(),
    "gust": MultipleShooting(integrator={"rk4_max_step": 0.5}),
}


def normal_model(params: AirshipParams | None = None) -> AirshipModel:
    """The burning (time-varying-mass) model of ``params`` (default: the AS500, default aero
    reading)."""
    return AirshipModel(params or AirshipParams.as500(), time_varying_mass=True)


def steady_start(
    model: AirshipModel, T_main: float = NORMAL_THRUST, altitude: float = START_ALTITUDE
) -> tuple[np.ndarray, np.ndarray]:
    """Start state and control for ``model``: the frozen-fuel steady flight at ``T_main`` (N), full
    tank, from :class:`airship_casadi.trim.Trimmer`, placed at the origin at ``altitude`` (m)."""
    try:
        from ..trim import Trimmer
    except ImportError as exc:
        raise AirshipError(
            "the start state needs the trim package airship_casadi.trim, which is not "
            "installed; pass start=(x0, u0) instead"
        ) from exc
    res = Trimmer(model).steady_state({"T_main": float(T_main)}, fuel_fraction=1.0)
    st = model.layout.state
    x0 = np.asarray(res.x, dtype=float).copy()
    x0[st.indices("x", "y")] = 0.0
    x0[st.index("z")] = -float(altitude)
    return x0, np.asarray(res.u, dtype=float)


def _setup(model, start, controls, bounds):
    model = model or normal_model()
    x0, u0 = start if start is not None else steady_start(model)
    x0, u0 = model.check_state(x0), model.check_control(u0)
    merged = dict(DEFAULT_BOUNDS)
    for name, b in (bounds or {}).items():
        if name not in DEFAULT_BOUNDS:
            raise ParameterError(
                f"bounds: unknown control {name!r}; choose among {list(DEFAULT_BOUNDS)}"
            )
        merged[name] = (float(b[0]), float(b[1]))
    return model, x0, u0, merged


def _finish(prob: OptimalControlProblem, bounds, effort_weight: float) -> OptimalControlProblem:
    for c in prob.free_controls:
        prob.bound_control(c, *bounds[c])
        prob.effort(c, weight=effort_weight, scale=EFFORT_SCALES[c])
    return prob


def reference_path(model: AirshipModel, x0: np.ndarray):
    """The straight flight ``model`` would keep from state ``x0`` if its CM did not move, as
    functions of time: ``(north(t), altitude(t))`` in m, at the start's airspeed along its air-path
    angle."""
    out = model.derived(x0, np.zeros(model.nu))
    s = model.layout.state.split(x0)
    V, path = float(out["airspeed"]), float(s["theta"] - out["alpha"])
    x_start, h_start = s["x"], -s["z"]
    return (
        lambda t: x_start + V * math.cos(path) * np.asarray(t),
        lambda t: h_start + V * math.sin(path) * np.asarray(t),
    )


def reference_guess(prob: OptimalControlProblem) -> dict:
    """An initial guess for problem ``prob`` on the reference path: the start's attitude and
    velocities, fuel burnt at ``u0`` (a dict for :meth:`OptimalControlProblem.solve`)."""
    north, alt = reference_path(prob.model, prob.x0)
    t = prob.node_times
    st = prob.model.layout.state
    x = np.tile(prob.x0, (t.size, 1))
    x[:, st.index("x")], x[:, st.index("z")] = north(t), -alt(t)
    flow = -np.asarray(prob.model.derived(prob.x0, prob.u0)["fuel_flow"]).ravel()
    fuel = st.slice("fuel")
    x[:, fuel] = np.maximum(prob.x0[fuel] - np.outer(t, flow), 0.0)
    return {"t": t, "x": x}


def cruise(
    model: AirshipModel | None = None,
    start=None,
    horizon: float = 5000.0,
    n_intervals: int = 100,
    controls: Sequence[str] = ("T_main", "delta_e"),
    bounds: dict | None = None,
    pitch_tolerance: float = 0.45 * DEG,
    altitude_tolerance: float = 5.0,
    effort_weight: float = 1e-3,
    transcription: Transcription | None = None,
) -> OptimalControlProblem:
    """CM-drift compensation: keep the start's pitch, air-path angle and airspeed while fuel burns.

    Objective: tracking of pitch (scale 0.5 deg), altitude (5 m) and airspeed (0.1 m/s) along the
    reference path, of the north position (50 m, weight 0.1), plus control effort. Path constraints:
    pitch within ``pitch_tolerance`` (rad; default 0.45 deg, a margin inside the ±0.5 deg that the
    replay must meet) of the start, altitude within ``altitude_tolerance`` (m) of the reference
    path, over ``horizon`` (s).

    ``model``, ``start``, ``n_intervals``, ``controls``, ``bounds``, ``effort_weight``,
    ``transcription``: the parameters common to the named problems (module docstring).
    """
    model, x0, u0, b = _setup(model, start, controls, bounds)
    prob = OptimalControlProblem(
        model,
        x0,
        u0,
        horizon,
        n_intervals,
        controls,
        name="cruise",
        transcription=transcription or DEFAULT_TRANSCRIPTIONS["cruise"],
    )
    north, alt = reference_path(model, x0)
    V0 = float(model.derived(x0, u0)["airspeed"])
    theta0 = float(x0[model.index("theta")])
    prob.track("theta", theta0, scale=0.5 * DEG).track("altitude", alt, scale=5.0)
    prob.track("airspeed", V0, scale=0.1).track("x", north, weight=0.1, scale=50.0)
    prob.path("theta", theta0 - pitch_tolerance, theta0 + pitch_tolerance)
    prob.path(
        "altitude", lambda t: alt(t) - altitude_tolerance, lambda t: alt(t) + altitude_tolerance
    )
    return _finish(prob, b, effort_weight)


def climb(
    model: AirshipModel | None = None,
    start=None,
    altitude_gain: float = 150.0,
    distance: float = 2000.0,
    objective: str = "fuel",
    n_intervals: int = 40,
    controls: Sequence[str] = ("T_main", "delta_e"),
    bounds: dict | None = None,
    pitch_limit: float = 30 * DEG,
    max_horizon: float = 1000.0,
    effort_weight: float = 1e-4,
    surface_rate: float = 2 * DEG,
    transcription: Transcription | None = None,
) -> OptimalControlProblem:
    """Reach ``altitude_gain`` (m) above the start and ``distance`` (m) north of it, at the free
    final time T <= ``max_horizon`` (s), with minimum fuel (``objective="fuel"``) or minimum time
    (``"time"``), pitch within ±``pitch_limit`` (rad) and the control bounds. The elevator and the
    thrust tilt move at most ``surface_rate`` (rad/s), and their steps between intervals are
    penalised (scale 1 deg): without both a minimum-time plan chatters between the elevator's
    bounds.

    ``model``, ``start``, ``n_intervals``, ``controls``, ``bounds``, ``effort_weight``,
    ``transcription``: the parameters common to the named problems (module docstring).
    """
    if objective not in ("fuel", "time"):
        raise ParameterError(f"climb objective must be 'fuel' or 'time', got {objective!r}")
    model, x0, u0, b = _setup(model, start, controls, bounds)
    V0 = float(model.derived(x0, u0)["airspeed"])
    guess_T = math.hypot(distance, altitude_gain) / V0
    if not 0 < guess_T < max_horizon:
        raise ParameterError(
            f"max_horizon ({max_horizon} s) must exceed the straight-line time {guess_T:.3g} s"
        )
    prob = OptimalControlProblem(
        model,
        x0,
        u0,
        guess_T,
        n_intervals,
        controls,
        free_final_time=True,
        horizon_bounds=(0.2 * guess_T, max_horizon),
        name="climb",
        transcription=transcription or DEFAULT_TRANSCRIPTIONS["climb"],
    )
    prob.path("theta", -pitch_limit, pitch_limit)
    for c in set(prob.free_controls) & {"delta_e", "gamma"}:
        prob.limit_rate(c, surface_rate).smooth(c, weight=0.01, scale=1 * DEG)
    s = model.layout.state.split(x0)
    prob.final("altitude", -s["z"] + altitude_gain).final("x", s["x"] + distance)
    if objective == "fuel":
        prob.minimize_fuel(1.0 / 1e-3)  # per gram
    else:
        prob.minimize_time(1.0)
    return _finish(prob, b, effort_weight)


def fig7_gust(start: float = 50.0) -> OneMinusCosineGust:
    """The paper's Fig. 7 gust (amplitude and length of :mod:`airship_casadi.scenarios`: -10 m/s
    along north, 1-cosine over 20 s), starting at ``start`` (s)."""
    return OneMinusCosineGust([GUST_AMPLITUDE, 0.0, 0.0], start, GUST_LENGTH)


def gust(
    model: AirshipModel | None = None,
    start=None,
    wind: WindProfile | None = None,
    horizon: float = 120.0,
    n_intervals: int = 60,
    controls: Sequence[str] = ("T_main", "delta_e"),
    bounds: dict | None = None,
    effort_weight: float = 1e-3,
    transcription: Transcription | None = None,
) -> OptimalControlProblem:
    """Reject a previewed gust (default :func:`fig7_gust`) with minimum deviation from the steady
    flight: tracking of pitch (0.5 deg), airspeed (1 m/s), w (0.1 m/s) and altitude along the
    reference path (1 m), plus control effort, over ``horizon`` (s); ``wind`` is any
    :class:`~airship_casadi.wind.WindProfile`.

    ``model``, ``start``, ``n_intervals``, ``controls``, ``bounds``, ``effort_weight``,
    ``transcription``: the parameters common to the named problems (module docstring).
    """
    model, x0, u0, b = _setup(model, start, controls, bounds)
    prob = OptimalControlProblem(
        model,
        x0,
        u0,
        horizon,
        n_intervals,
        controls,
        wind=wind or fig7_gust(),
        name="gust",
        transcription=transcription or DEFAULT_TRANSCRIPTIONS["gust"],
    )
    _, alt = reference_path(model, x0)
    V0 = float(model.derived(x0, u0)["airspeed"])
    s = model.layout.state.split(x0)
    prob.track("theta", s["theta"], scale=0.5 * DEG).track("airspeed", V0, scale=1.0)
    prob.track("w", s["w"], scale=0.1).track("altitude", alt, scale=1.0)
    return _finish(prob, b, effort_weight)


PROBLEMS = {"cruise": cruise, "climb": climb, "gust": gust}
