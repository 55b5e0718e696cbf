"""The named optimal-control problems: ``cruise``, ``climb``, ``gust`` and ``mass-trim``.

All start from the steady flight of the paper's Normal case: 20 N main thrust, the airship's
nominal masses (the AS500: a full tank), held frozen (the trim of :mod:`airship_casadi.trim`;
theta = 15.87 deg, u = 20.34 m/s, w = 0, alpha = 0 with the default aero reading), at 20 m
altitude. That flight climbs along its air-path angle gamma_0 = theta_0 - alpha_0 = 15.87 deg.
``mass-trim`` (:func:`mass_trim`) is the cruise with the elevator held at 0 and the pitch held by
moving mass: fuel between tanks, air between ballonets.

Parameters common to the three problems:

* ``model`` (AirshipModel or None): the burning model (default :func:`normal_model`);
* ``start`` ((x0, u0) or None): start state and held controls (SI, rad); default
  :func:`steady_start` of ``model``;
* ``n_intervals`` (int): shooting intervals N;
* ``controls`` (names): the free controls (among T_main, delta_e, gamma, T_tail, delta_r and the
  airship's mass flows pump_i, blower_b, valve_b); the others are held at ``u0``;
* ``bounds`` (dict name -> (lo, hi) or None): control bounds overriding the defaults below;
* ``effort_weight`` (float): weight of the control-effort terms (scales :data:`EFFORT_SCALES`);
* ``transcription`` (Transcription or None): how to solve it; default the problem's own
  (:data:`DEFAULT_TRANSCRIPTIONS`, chosen by measurement: the fastest at quality parity).

Default bounds (SI, rad): the airship's limits (:class:`~airship_casadi.params.ControlLimits`,
its mass-flow ranges) with the explicit planning headroom :data:`THRUST_HEADROOM` and
:data:`TILT_LIMIT` (:func:`~airship_casadi.ocp.bounds.planning_bounds`): for the AS500, T_main in
[0, 25] N (a little above the paper's 20 N so that thrust can also be added, not only taken
away), delta_e and gamma within ±30 deg. Bounds are never widened by the solver: an infeasible
request raises :class:`~airship_casadi.errors.SolverError`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..control.defaults import EFFORT_SCALES
from ..errors import AirshipError, InputError
from ..model import AirshipModel
from ..ocp.bounds import planning_bounds
from ..ocp.collocation import Collocation
from ..ocp.multiple_shooting import MultipleShooting
from ..ocp.problem import OptimalControlProblem
from ..ocp.transcription import Transcription
from ..params import AirshipParams
from ..validation import positive
from ..wind.fields import WindField, as_field
from ..wind.profiles import OneMinusCosineGust, WindProfile
from .scenarios import GUST_AMPLITUDE, GUST_LENGTH

__all__ = [
    "START_ALTITUDE",
    "NORMAL_THRUST",
    "THRUST_HEADROOM",
    "TILT_LIMIT",
    "EFFORT_SCALES",
    "PROBLEMS",
    "DEFAULT_TRANSCRIPTIONS",
    "SHOOTING",
    "cruise_transcription",
    "normal_model",
    "steady_start",
    "reference_path",
    "reference_guess",
    "cruise",
    "climb",
    "fig7_gust",
    "gust",
    "mass_trim",
    "mass_trim_model",
    "FLOW_LIMIT",
    "measures",
]

DEG = math.pi / 180.0
START_ALTITUDE = 20.0  # m, the paper's initial altitude
NORMAL_THRUST = 20.0  # N, the paper's Normal case
#: The named problems' planning headroom on the airship's limits
#: (:func:`~airship_casadi.ocp.bounds.planning_bounds`): the main thrust may rise 25 % above the
#: rated 20 N (so a plan can add thrust, not only take it away), the thrust tilt stays within
#: ±30 deg.
THRUST_HEADROOM = 1.25
TILT_LIMIT = 30 * DEG


#: The transcription each named problem uses unless told otherwise: the fastest at quality
#: parity with multiple shooting (docs/ocp.md: replayed in the simulator, every band held as well
#: as the shooting plan holds it, objective within 1 %), measured at the problems' defaults.
#: The cruise's long intervals (>= 25 s) take implicit-Euler collocation on 3 sub-intervals,
#: shorter ones Radau degree 2 (``cruise_transcription``); both are corrected to the shooting
#: integrator (RK4 steps <= 1 s). The gust needs no correction (no band rides a bound), nor does
#: mass-trim (its plans stay a thousand times inside their bands; Radau degree 2 solves the
#: 5000 s, N = 50 problem 30-60 times faster than shooting, objective within 0.02 %).
DEFAULT_TRANSCRIPTIONS: dict[str, Transcription] = {
    "cruise": Collocation(degree=1, subintervals=3, refine=8),
    "climb": Collocation(degree=2, refine=8),
    "gust": Collocation(degree=2),
    "mass-trim": Collocation(degree=2),
}
#: The shooting transcription of each named problem (the reference of the parity measurements).
SHOOTING: dict[str, MultipleShooting] = {
    "cruise": MultipleShooting(),
    "climb": MultipleShooting(),
    "gust": MultipleShooting(integrator={"rk4_max_step": 0.5}),
    "mass-trim": MultipleShooting(),
}
#: Default largest mass flow of ``mass-trim`` (kg/s): holding the pitch over the paper's cruise
#: needs about 1e-4 kg/s (docs/model.md), this leaves a factor of ten.
FLOW_LIMIT = 1e-3
_LONG_INTERVAL = 25.0  # s


def cruise_transcription(interval: float) -> Transcription:
    """The cruise's default transcription for control intervals of ``interval`` s (see
    :data:`DEFAULT_TRANSCRIPTIONS`)."""
    if interval >= _LONG_INTERVAL:
        return DEFAULT_TRANSCRIPTIONS["cruise"]
    return Collocation(degree=2, refine=8)


def normal_model(params: AirshipParams | None = None) -> AirshipModel:
    """The burning (time-varying-mass) model of ``params`` (default: the AS500, default aero
    reading)."""
    return AirshipModel(params or AirshipParams.as500(), time_varying_mass=True)


def steady_start(
    model: AirshipModel, T_main: float = NORMAL_THRUST, altitude: float = START_ALTITUDE
) -> tuple[np.ndarray, np.ndarray]:
    """Start state and control for ``model``: the frozen-mass steady flight at ``T_main`` (N) with
    the airship's nominal masses (fuel per tank, air per ballonet; the AS500: a full tank), from
    :class:`airship_casadi.trim.Trimmer`, placed at the origin at ``altitude`` (m)."""
    try:
        from ..trim import Trimmer, TrimSpec
    except ImportError as exc:
        raise AirshipError(
            "the start state needs the trim package airship_casadi.trim, which is not "
            "installed; pass start=(x0, u0) instead"
        ) from exc
    lay, prm = model.layout, model.params
    nominal = dict(zip(lay.state.group("mass"), [*prm.nominal_fuel(), *prm.nominal_air()]))
    spec = TrimSpec(controls={"T_main": float(T_main)}, masses=nominal, layout=lay)
    res = Trimmer(model).solve(spec)
    st = model.layout.state
    x0 = np.asarray(res.x, dtype=float).copy()
    x0[st.indices("x", "y")] = 0.0
    x0[st.index("z")] = -float(altitude)
    return x0, np.asarray(res.u, dtype=float)


def _setup(model, start, controls, bounds):
    model = model or normal_model()
    x0, u0 = start if start is not None else steady_start(model)
    x0, u0 = model.check_state(x0), model.check_control(u0)
    merged = planning_bounds(model.params, thrust_headroom=THRUST_HEADROOM, tilt_limit=TILT_LIMIT)
    merged = {n: merged[n] for n in model.layout.control.names}
    for name, b in (bounds or {}).items():
        if name not in merged:
            raise InputError(f"bounds: unknown control {name!r}; choose among {list(merged)}")
        merged[name] = (float(b[0]), float(b[1]))
    return model, x0, u0, merged


def _finish(prob: OptimalControlProblem, bounds, effort_weight: float) -> OptimalControlProblem:
    for c in prob.free_controls:
        prob.bound_control(c, *bounds[c])
        # a mass flow's effort is scaled by the larger end of its bounds (kg/s)
        scale = EFFORT_SCALES[c] if c in EFFORT_SCALES else max(map(abs, bounds[c]))
        prob.effort(c, weight=effort_weight, scale=scale)
    return prob


def reference_path(model: AirshipModel, x0: np.ndarray, wind=None):
    """The straight flight ``model`` would keep from state ``x0`` if its CM did not move, as
    functions of time: ``(north(t), altitude(t))`` in m, at the start's airspeed along its air-path
    angle, carried by the wind ``wind`` (a field or profile; default calm) as it blows at the
    start (0 s)."""
    out = model.derived(x0, np.zeros(model.nu))
    s = model.layout.state.split(x0)
    V, path = float(out["airspeed"]), float(s["theta"] - out["alpha"])
    x_start, h_start = s["x"], -s["z"]
    W = (
        np.zeros(3)
        if wind is None
        else as_field(wind)(x0[model.layout.state.slice("position")], 0.0)[0]
    )
    north_speed, climb_speed = V * math.cos(path) + W[0], V * math.sin(path) - W[2]
    return (
        lambda t: x_start + north_speed * np.asarray(t),
        lambda t: h_start + climb_speed * np.asarray(t),
    )


def reference_guess(prob: OptimalControlProblem) -> dict:
    """An initial guess for problem ``prob`` on the reference path: the start's attitude and
    velocities, fuel burnt at ``u0`` (a dict for :meth:`OptimalControlProblem.solve`)."""
    north, alt = reference_path(prob.model, prob.x0, prob.wind)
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
    wind=None,
) -> OptimalControlProblem:
    """CM-drift compensation: keep the start's pitch, air-path angle and airspeed while fuel burns.

    Objective: tracking of pitch (scale 0.5 deg), altitude (5 m) and airspeed (0.1 m/s) along the
    reference path, of the north position (50 m, weight 0.1), plus control effort. Path constraints:
    pitch within ``pitch_tolerance`` (rad; default 0.45 deg, a margin inside the ±0.5 deg that the
    replay must meet) of the start, altitude within ``altitude_tolerance`` (m) of the reference
    path, over ``horizon`` (s).

    ``model``, ``start``, ``n_intervals``, ``controls``, ``bounds``, ``effort_weight``,
    ``transcription``: the parameters common to the named problems (module docstring);
    ``wind``: a previewed wind, any profile or field (default calm).
    """
    model, x0, u0, b = _setup(model, start, controls, bounds)
    prob = OptimalControlProblem(
        model,
        x0,
        u0,
        horizon,
        n_intervals,
        controls,
        wind=wind,
        name="cruise",
        transcription=transcription or cruise_transcription(horizon / n_intervals),
    )
    _hold_the_path(prob, pitch_tolerance, altitude_tolerance)
    return _finish(prob, b, effort_weight)


def _hold_the_path(prob: OptimalControlProblem, pitch_tolerance: float, altitude_tolerance: float):
    """The cruise's terms: tracking of pitch (0.5 deg), altitude (5 m) and airspeed (0.1 m/s)
    along the reference path and of the north position (50 m, weight 0.1); pitch within
    ``pitch_tolerance`` (rad) of the start, altitude within ``altitude_tolerance`` (m) of the
    reference path."""
    model, x0, u0 = prob.model, prob.x0, prob.u0
    north, alt = reference_path(model, x0, prob.wind)
    V0 = float(model.derived(x0, u0)["airspeed"])
    theta0 = float(x0[model.index("theta")])
    prob.track("theta", theta0, scale=0.5 * DEG).track("altitude", alt, scale=5.0)
    prob.track("airspeed", V0, scale=0.1).track("x", north, weight=0.1, scale=50.0)
    prob.path("theta", theta0 - pitch_tolerance, theta0 + pitch_tolerance)
    prob.path(
        "altitude", lambda t: alt(t) - altitude_tolerance, lambda t: alt(t) + altitude_tolerance
    )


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
        raise InputError(f"climb objective must be 'fuel' or 'time', got {objective!r}")
    model, x0, u0, b = _setup(model, start, controls, bounds)
    V0 = float(model.derived(x0, u0)["airspeed"])
    guess_T = math.hypot(distance, altitude_gain) / V0
    if not 0 < guess_T < max_horizon:
        raise InputError(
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
    """The paper's Fig. 7 gust (amplitude and length of :mod:`airship_casadi.cases.scenarios`:
    -10 m/s
    along north, 1-cosine over 20 s), starting at ``start`` (s)."""
    return OneMinusCosineGust([GUST_AMPLITUDE, 0.0, 0.0], start, GUST_LENGTH)


def gust(
    model: AirshipModel | None = None,
    start=None,
    wind: WindProfile | WindField | None = None,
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
    :class:`~airship_casadi.wind.WindProfile` or :class:`~airship_casadi.wind.WindField`.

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
    _, alt = reference_path(model, x0, prob.wind)
    V0 = float(model.derived(x0, u0)["airspeed"])
    s = model.layout.state.split(x0)
    prob.track("theta", s["theta"], scale=0.5 * DEG).track("airspeed", V0, scale=1.0)
    prob.track("w", s["w"], scale=0.1).track("altitude", alt, scale=1.0)
    return _finish(prob, b, effort_weight)


def mass_trim_model(params: AirshipParams | None = None) -> AirshipModel:
    """The burning model of ``params`` (default: the AS500 with fore and aft ballonets,
    ``AirshipParams.example("as500_ballonets")``), for :func:`mass_trim`."""
    return normal_model(params or AirshipParams.example("as500_ballonets"))


def mass_trim(
    model: AirshipModel | None = None,
    start=None,
    horizon: float = 5000.0,
    n_intervals: int = 50,
    controls: Sequence[str] | None = None,
    bounds: dict | None = None,
    flow_limit: float = FLOW_LIMIT,
    pitch_tolerance: float = 0.45 * DEG,
    altitude_tolerance: float = 5.0,
    effort_weight: float = 1e-3,
    transcription: Transcription | None = None,
) -> OptimalControlProblem:
    """The paper's cruise (:func:`cruise`: hold the no-burn path while fuel burns) with the
    elevator held at its start value 0 and the pitch held by moving mass only: fuel pumped
    between tanks, air blown into and let out of ballonets.

    Objective and path constraints are the cruise's (``pitch_tolerance`` rad,
    ``altitude_tolerance`` m, over ``horizon`` s). Free (``controls``; default ``T_main`` and every
    mass flow of the airship, its ``flows`` group): ``delta_e`` and ``gamma`` may not be among
    them. Each flow is bounded by its range and by ``±flow_limit`` (kg/s), and the masses a flow
    can change are kept at least ``flow_limit`` times one interval away from empty and full:
    there the flows fade out over ``dry_threshold`` kg, a kink and a time constant of
    milliseconds that neither the planner's polynomials nor its RK4 steps resolve.

    ``model`` defaults to :func:`mass_trim_model` (the ballonet example; the two-tank example,
    ``normal_model(AirshipParams.example("as500_two_tanks"))``, trims by fuel transfer);
    ``start``, ``n_intervals``, ``bounds``, ``effort_weight``, ``transcription``: the parameters
    common to the named problems (module docstring).
    """
    model = model or mass_trim_model()
    flows = model.layout.control.group("flows")
    if not flows:
        raise InputError(
            f"mass-trim needs an airship that can move mass (transfer lines or ballonets); "
            f"{model.params.name!r} has none"
        )
    controls = ("T_main", *flows) if controls is None else tuple(controls)
    held = sorted({"delta_e", "gamma"} & set(controls))
    if held:
        raise InputError(f"mass-trim holds the elevator and the tilt: {held} may not be free")
    flow_limit = positive("flow_limit", flow_limit, "kg/s")
    model, x0, u0, b = _setup(model, start, controls, bounds)
    for c in set(controls) & set(flows):
        b[c] = (max(b[c][0], -flow_limit), min(b[c][1], flow_limit))
    prob = OptimalControlProblem(
        model,
        x0,
        u0,
        horizon,
        n_intervals,
        controls,
        name="mass_trim",
        transcription=transcription or DEFAULT_TRANSCRIPTIONS["mass-trim"],
    )
    _hold_the_path(prob, pitch_tolerance, altitude_tolerance)
    margin = flow_limit * prob.max_interval
    lay = model.layout.state
    for i, (lo, hi) in prob.mass_ranges.items():
        if np.isfinite(hi):  # a mass some flow fills and empties
            name = lay.names[i]
            if not lo + margin <= x0[i] <= hi - margin:
                raise InputError(
                    f"mass-trim: {name} = {x0[i]:.4g} kg at the start must be at least "
                    f"flow_limit x interval = {margin:.3g} kg from empty and full ([{lo:g}, "
                    f"{hi:.4g}] kg)"
                )
            prob.path(name, lo + margin, hi - margin)
    return _finish(prob, b, effort_weight)


PROBLEMS = {"cruise": cruise, "climb": climb, "gust": gust, "mass-trim": mass_trim}


# ----------------------------------------------------------------------------- measures
def _deviations(prob: OptimalControlProblem, traj) -> dict[str, tuple[float, str]]:
    """Largest pitch and altitude deviations of ``traj`` from the start's pitch and the reference
    path (rad, m)."""
    _, alt = reference_path(prob.model, prob.x0, prob.wind)
    theta0 = float(prob.x0[prob.model.index("theta")])
    return {
        "max_pitch_deviation": (float(np.abs(traj["theta"] - theta0).max()), "rad"),
        "max_altitude_deviation": (float(np.abs(-traj["z"] - alt(traj.t)).max()), "m"),
    }


def _cruise_measures(prob: OptimalControlProblem, traj) -> dict[str, tuple[float, str]]:
    return {
        **_deviations(prob, traj),
        "final_altitude": (float(-traj["z"][-1]), "m"),
        "final_north": (float(traj["x"][-1]), "m"),
    }


def _climb_measures(prob: OptimalControlProblem, traj) -> dict[str, tuple[float, str]]:
    targets = {b.name: b.lower for b in prob.final_constraints}
    fuel = prob.model.layout.state.group("fuel")
    return {
        "final_altitude_error": (float(-traj["z"][-1] - targets["altitude"]), "m"),
        "final_north_error": (float(traj["x"][-1] - targets["x"]), "m"),
        "final_time": (float(traj.t[-1] - traj.t[0]), "s"),
        "fuel_used": (float(sum(traj[n][0] - traj[n][-1] for n in fuel)), "kg"),
        "max_abs_pitch": (float(np.abs(traj["theta"]).max()), "rad"),
    }


def _gust_measures(prob: OptimalControlProblem, traj) -> dict[str, tuple[float, str]]:
    V0 = float(prob.model.derived(prob.x0, prob.u0)["airspeed"])
    return {
        **_deviations(prob, traj),
        "max_airspeed_deviation": (float(np.abs(traj["airspeed"] - V0).max()), "m/s"),
    }


_MEASURES = {
    "cruise": _cruise_measures,
    "climb": _climb_measures,
    "gust": _gust_measures,
    "mass_trim": _cruise_measures,
}


def measures(prob: OptimalControlProblem, traj) -> dict[str, tuple[float, str]]:
    """What the named problem ``prob`` is judged by, on the flight ``traj`` (a replay
    :class:`~airship_casadi.trajectory.Trajectory`): ``name -> (value, SI unit)``.

    * cruise and mass-trim: largest pitch deviation from the start and altitude deviation from
      the reference path, final altitude and north position;
    * climb: final altitude and north errors against the targets, final time, fuel used, largest
      absolute pitch;
    * gust: largest pitch, altitude (from the reference path) and airspeed deviations.
    """
    if prob.name not in _MEASURES:
        raise InputError(
            f"measures are defined for the named problems {list(_MEASURES)}, not {prob.name!r}"
        )
    return _MEASURES[prob.name](prob, traj)
