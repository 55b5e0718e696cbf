"""The optimal-control problem: what is asked, independent of how it is transcribed.

:class:`OptimalControlProblem` holds the dynamics (the model, the start, a previewed wind), the
free controls, their bounds and rate limits, path and terminal constraints, the objective terms
and a free final time. How the dynamics become NLP constraints is a
:class:`~airship_casadi.ocp.transcription.Transcription` (multiple shooting or collocation); the
NLP itself, built once and solvable many times, is an
:class:`~airship_casadi.ocp.solver.OcpSolver` (:meth:`OptimalControlProblem.solver`).

Quantities that constraints and objectives can name (``quantities``): every state, plus
``airspeed`` (m/s), ``alpha`` and ``beta`` (rad) and ``altitude`` (m, = -z), at the nodes.
Angles are radians here; degrees only at the CLI.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import cached_property

import casadi as ca
import numpy as np

from ..errors import InputError
from ..layout import family_name
from ..model import AirshipModel
from ..validation import positive, within_memory
from ..wind.fields import UniformWind, WindField, as_field
from ..wind.profiles import WindProfile
from ..wind_input import evaluate_wind_input, held_wind_input, lateral_wind_free
from .collocation import Collocation
from .multiple_shooting import in_field
from .reduction import longitudinal_states, reduced_dynamics
from .result import Plan
from .solver import OcpSolver
from .terms import DERIVED_QUANTITIES, Bound, Profile, Term
from .transcription import Transcription

__all__ = ["FREE_CONTROL_CHOICES", "OptimalControlProblem"]

#: Controls an OCP may leave free (besides the airship's own mass flows, its ``flows`` group: pumps,
#: blowers, valves); the others are held at their fixed values.
FREE_CONTROL_CHOICES: tuple[str, ...] = ("T_main", "delta_e", "gamma", "T_tail", "delta_r")
#: Order-of-magnitude scales (SI) of states and controls, used to scale the decision variables.
_SCALES: dict[str, float] = {
    "x": 1e3,
    "y": 1e3,
    "z": 1e3,
    "phi": 0.1,
    "theta": 0.1,
    "psi": 0.1,
    "u": 10.0,
    "v": 1.0,
    "w": 1.0,
    "p": 0.01,
    "q": 0.01,
    "r": 0.01,
    "T_main": 10.0,
    "T_tail": 1.0,
    "gamma": 0.1,
    "delta_e": 0.1,
    "delta_r": 0.1,
}
_FUEL_SCALE = 1.0  # kg
#: Spacing (s) of the wind samples on which the longitudinal reduction is checked.
_WIND_CHECK_STEP = 0.5
#: Estimated memory (bytes) per unit of :func:`_nlp_units` while the NLP is built and solved:
#: measured 1.05 kB for ``ocp gust`` at 2000 intervals (90 000 units, 95 MB above the start).
_NLP_UNIT_BYTES = 1100
#: Estimated memory (bytes) per wind sample of the reduction's check (six components, copies).
_WIND_SAMPLE_BYTES = 200


def _nlp_units(problem, transcription) -> int:
    """An upper bound of the NLP's unknowns: per interval, every state (not only those the
    reduction keeps) and free control, at the node and at each collocation point."""
    points = 0
    if isinstance(transcription, Collocation):
        points = transcription.degree * transcription.subintervals
    per_interval = (problem.model.nx + len(problem.free_controls)) * (1 + points)
    return problem.N * per_interval


def _check_size(problem, transcription) -> None:
    """Refuse a problem whose NLP would not fit in memory, before it is built
    (:func:`~airship_casadi.validation.within_memory`)."""
    advice = "fewer intervals or collocation points"
    within_memory(
        f"{problem.name}: {problem.N} intervals",
        _nlp_units(problem, transcription),
        "NLP unknowns (at most)",
        _NLP_UNIT_BYTES,
        advice,
    )


class OptimalControlProblem:
    """An optimal-control problem for the airship (SI units, radians, NED).

    Parameters
    ----------
    model : AirshipModel
        The dynamics (usually ``time_varying_mass=True``).
    x0 : array (nx,)
        Start state, at the start time (0 unless a solver is given another ``t0``).
    u0 : array (nu,)
        Control before the start: the fixed controls keep these values, rate limits and
        smoothing terms start from them (unless a solve gives ``u_prev``) and control-effort
        terms penalise the deviation from them.
    horizon : float
        Horizon T (s); with ``free_final_time`` the initial guess of T.
    n_intervals : int
        Control intervals N (>= 2); the controls are held on each (zero-order hold).
    controls : names
        Free controls, among ``FREE_CONTROL_CHOICES`` and the model's mass flows
        (``model.layout.control.group("flows")``).
    wind : WindProfile, WindField or None
        A previewed wind (NED), known to the planner; fixed final time only. A field that
        depends on position is evaluated at the (symbolic) position of every node, RK4 stage
        and collocation point, with its rate along the flight
        (:func:`~airship_casadi.wind_input.wind_input`); a time profile, or a field that does
        not depend on position, is sampled at the transcription's times (the same numbers:
        a uniform field gives the profile's plan bit for bit).
    free_final_time : bool
        Let T be a decision variable within ``horizon_bounds``.
    horizon_bounds : (lo, hi) s
        Bounds of T with ``free_final_time``.
    name : str
        Name of the problem (labels the solver, the plan and messages).
    transcription : Transcription or None
        How :meth:`solve` and :meth:`solver` transcribe the problem when not told otherwise
        (default :class:`~airship_casadi.ocp.multiple_shooting.MultipleShooting` with its
        defaults); the named problems set theirs by measurement.

    Attributes
    ----------
    states : tuple of str
        Names of the states the NLP keeps (all, or the longitudinal ones in symmetric flight;
        the others are held at their start values).
    state_indices, free_indices : list of int
        Positions of ``states`` in the state vector and of ``free_controls`` in the control
        vector.
    quantities : tuple of str
        The names constraints and objective terms accept.
    control_bounds, rate_limits : dict
        ``name -> (lower, upper)`` and ``name -> max |du/dt|`` of the free controls.
    path_constraints, final_constraints : list of Bound
        The constraints, in the order given.
    tracking_terms, effort_terms, smoothing_terms : list of Term
        The objective terms, in the order given.
    fuel_weight, time_weight : float
        Weights of the fuel and time terms (0: absent).
    field : WindField or None
        ``wind`` as a field (:func:`~airship_casadi.wind.fields.as_field`).
    spatial_wind : bool
        Whether the wind depends on the position (then the transcriptions take the sample
        times as their ``wind`` input and evaluate the field at the state).

    Examples
    --------
    >>> import numpy as np
    >>> from airship_casadi.cases import problems
    >>> prob = problems.cruise(horizon=100.0, n_intervals=5)  # a short cruise, 5 intervals
    >>> plan = prob.solve()
    >>> plan.stats.status, plan.u.shape
    ('Solve_Succeeded', (5, 5))
    >>> bool(np.all(np.diff(plan["delta_e"]) < 0))  # the elevator follows the CM drift
    True
    """

    def __init__(
        self,
        model: AirshipModel,
        x0,
        u0,
        horizon: float,
        n_intervals: int,
        controls: Sequence[str] = ("T_main", "delta_e"),
        wind: WindProfile | None = None,
        free_final_time: bool = False,
        horizon_bounds: tuple[float, float] | None = None,
        name: str = "ocp",
        transcription: Transcription | None = None,
    ):
        self.model = model
        self.name = name
        self.x0 = model.check_state(x0)
        self.u0 = model.check_control(u0)
        self.horizon = positive("horizon", horizon, "s")
        if int(n_intervals) != n_intervals or n_intervals < 2:
            raise InputError(f"n_intervals must be an integer >= 2, got {n_intervals!r}")
        self.N = int(n_intervals)
        controls = tuple(controls)
        choices = FREE_CONTROL_CHOICES + model.layout.control.group("flows")
        bad = [c for c in controls if c not in choices]
        if bad or not controls or len(set(controls)) != len(controls):
            raise InputError(
                f"controls must be distinct names among {list(choices)}, got {list(controls)}"
            )
        self.free_controls: tuple[str, ...] = controls
        _check_size(self, transcription)
        within_memory(
            f"{name}: a horizon of {self.horizon:g} s",
            max(2 * self.N, math.ceil(self.horizon / _WIND_CHECK_STEP)) + 1,
            "wind samples to check",
            _WIND_SAMPLE_BYTES,
            "shorten the horizon",
        )
        self.free_indices = [model.layout.control.index(c) for c in controls]
        self.free_final_time = bool(free_final_time)
        self.horizon_bounds = (self.horizon, self.horizon)
        if self.free_final_time:
            if horizon_bounds is None:
                raise InputError("free_final_time needs horizon_bounds=(lower, upper) in s")
            lo, hi = (float(v) for v in horizon_bounds)
            if not (0 < lo <= self.horizon <= hi and math.isfinite(hi)):
                raise InputError(
                    f"horizon_bounds must satisfy 0 < lower <= horizon ({self.horizon}) <= upper < "
                    f"inf, got {horizon_bounds}"
                )
            self.horizon_bounds = (lo, hi)
            if wind is not None:
                raise InputError(
                    "a previewed wind needs a fixed final time (free_final_time=False)"
                )
        if wind is not None and not isinstance(wind, (WindProfile, WindField)):
            raise InputError(
                "wind must be a WindProfile or a WindField (airship_casadi.wind) or None, got "
                f"{type(wind).__name__}"
            )
        if transcription is not None and not isinstance(transcription, Transcription):
            raise InputError(
                "transcription must be a Transcription (MultipleShooting, Collocation) or None, "
                f"got {type(transcription).__name__}"
            )
        self.wind = wind
        self.field: WindField | None = None if wind is None else as_field(wind)
        self.spatial_wind = self.field is not None and not self.field.uniform
        self.transcription = transcription
        if self.spatial_wind:  # the lateral wind checked on the field's expression
            lateral_free = lateral_wind_free(model, self.field)
            wind = np.full((model.nw, 1), 0.0 if lateral_free else np.inf)
        else:
            t_check = np.linspace(
                0.0, self.horizon, max(2 * self.N, math.ceil(self.horizon / _WIND_CHECK_STEP)) + 1
            )
            wind = self.wind_at(t_check).T
        self.states: tuple[str, ...] = longitudinal_states(model, self.x0, self.u0, controls, wind)
        self.state_indices = [model.layout.state.index(n) for n in self.states]
        self.quantities: tuple[str, ...] = tuple(model.state_names) + DERIVED_QUANTITIES
        self.control_bounds: dict[str, tuple[float, float]] = {}
        self.rate_limits: dict[str, float] = {}
        self.path_constraints: list[Bound] = []
        self.final_constraints: list[Bound] = []
        self.tracking_terms: list[Term] = []
        self.effort_terms: list[Term] = []
        self.smoothing_terms: list[Term] = []
        self.fuel_weight = 0.0
        self.time_weight = 0.0

    # ------------------------------------------------------------------ specification
    def _quantity(self, name: str) -> str:
        if name not in self.quantities:
            raise InputError(f"unknown quantity {name!r}; choose among {list(self.quantities)}")
        return name

    def _free(self, name: str) -> str:
        if name not in self.free_controls:
            raise InputError(
                f"{name!r} is not a free control of this problem; free controls: "
                f"{list(self.free_controls)}"
            )
        return name

    def bound_control(self, name: str, lower: float, upper: float) -> OptimalControlProblem:
        """Bounds on the free control ``name``: ``lower`` <= ``name`` <= ``upper`` (SI, rad); they
        must contain the start value ``u0``."""
        self._free(name)
        lo, hi = float(lower), float(upper)
        if not lo <= hi:
            raise InputError(f"bounds of {name}: lower ({lo}) must be <= upper ({hi})")
        start = self.u0[self.model.layout.control.index(name)]
        if not lo <= start <= hi:
            raise InputError(
                f"bounds of {name} [{lo}, {hi}] must contain its start value u0 = {start}"
            )
        self.control_bounds[name] = (lo, hi)
        return self

    def limit_rate(self, name: str, max_rate: float) -> OptimalControlProblem:
        """Rate limit ``|du/dt|`` <= ``max_rate`` (unit/s) for the free control ``name`` between
        successive intervals, starting from ``u0``."""
        self.rate_limits[self._free(name)] = positive(f"rate limit of {name}", max_rate)
        return self

    def path(
        self, name: str, lower: Profile = -np.inf, upper: Profile = np.inf
    ) -> OptimalControlProblem:
        """Path constraint ``lower <= quantity <= upper`` at nodes 1 … N on the quantity ``name``;
        ``lower`` and ``upper`` are constants or functions of time (SI)."""
        self.path_constraints.append(Bound(self._quantity(name), lower, upper))
        return self

    def final(
        self, name: str, lower: float = -np.inf, upper: float | None = None
    ) -> OptimalControlProblem:
        """Terminal constraint ``lower <= name(T) <= upper`` at t = T; ``upper=None`` means the
        equality ``name(T) = lower`` (SI)."""
        upper = lower if upper is None else upper
        if not float(lower) <= float(upper):
            raise InputError(f"final bounds of {name}: lower ({lower}) must be <= upper ({upper})")
        self.final_constraints.append(Bound(self._quantity(name), float(lower), float(upper)))
        return self

    def track(
        self, name: str, reference: Profile, weight: float = 1.0, scale: float = 1.0
    ) -> OptimalControlProblem:
        """Add ``weight * mean_k ((name_k - reference_k) / scale)^2`` over nodes 1 … N, for the
        quantity ``name``; ``reference`` is a constant or a function of time, ``scale`` in its
        unit."""
        if self.free_final_time and callable(reference):
            raise InputError(
                f"tracking reference of {name} must be a constant with a free final time"
            )
        self.tracking_terms.append(
            Term(
                self._quantity(name),
                reference,
                positive("weight", weight),
                positive("scale", scale),
            )
        )
        return self

    def effort(self, name: str, weight: float = 1.0, scale: float = 1.0) -> OptimalControlProblem:
        """Add ``weight * mean_k ((u_k - u0) / scale)^2`` for the free control ``name`` (``scale``
        in its unit)."""
        self.effort_terms.append(
            Term(self._free(name), 0.0, positive("weight", weight), positive("scale", scale))
        )
        return self

    def smooth(self, name: str, weight: float = 1.0, scale: float = 1.0) -> OptimalControlProblem:
        """Add ``weight * mean_k ((u_k - u_{k-1}) / scale)^2`` (u_{-1} = u0) for the free control
        ``name`` (``scale`` in its unit)."""
        self.smoothing_terms.append(
            Term(self._free(name), 0.0, positive("weight", weight), positive("scale", scale))
        )
        return self

    def minimize_fuel(self, weight: float = 1.0) -> OptimalControlProblem:
        """Add ``weight * (fuel burnt, kg)``."""
        self.fuel_weight = positive("fuel weight", weight)
        return self

    def minimize_time(self, weight: float = 1.0) -> OptimalControlProblem:
        """Add ``weight * T / horizon`` (free final time only)."""
        if not self.free_final_time:
            raise InputError("minimize_time needs free_final_time=True")
        self.time_weight = positive("time weight", weight)
        return self

    # ------------------------------------------------------------------ what transcriptions use
    @property
    def node_times(self) -> np.ndarray:
        """Node times (s) from 0 for the nominal horizon, shape (N+1,)."""
        return np.linspace(0.0, self.horizon, self.N + 1)

    @property
    def max_interval(self) -> float:
        """The longest control interval the final time allows (s)."""
        return self.horizon_bounds[1] / self.N

    def wind_at(self, t) -> np.ndarray:
        """The previewed wind input (``model.wind_names``: ``[Wx, Wy, Wz, dWx, dWy, dWz]``, NED,
        m/s and m/s^2) at the times ``t`` (s), shape ``(len(t), nw)``; zeros when calm. Only for
        a wind that does not depend on position (else :meth:`wind_input`)."""
        t = np.asarray(t, dtype=float).ravel()
        if self.wind is None:
            return np.zeros((t.size, self.model.nw))
        if self.spatial_wind:
            raise InputError(
                f"{self.name}: the wind depends on the position; use wind_input(states, t)"
            )
        profile = self.field.profile if isinstance(self.field, UniformWind) else None
        if profile is not None and not self.model.layout.wind.group("gradient"):
            return profile.wind(t)  # the profile's own numbers
        return evaluate_wind_input(self.model, self.field, np.tile(self.x0, (t.size, 1)), t)

    def wind_input(self, states, t) -> np.ndarray:
        """The model's wind input at the full states ``states`` ``(n, nx)`` (SI, rad) and times
        ``t`` (``n`` or one, s), shape ``(n, nw)``: :meth:`wind_at` for a wind that does not
        depend on position, else the field at the states
        (:func:`~airship_casadi.wind_input.evaluate_wind_input`)."""
        states = np.atleast_2d(np.asarray(states, dtype=float))
        if not self.spatial_wind:
            return self.wind_at(np.broadcast_to(np.asarray(t, dtype=float).ravel(), len(states)))
        return evaluate_wind_input(self.model, self.field, states, t)

    @property
    def wind_rows(self) -> int:
        """Rows of the transcriptions' ``wind`` input per sample: the wind input (``nw``), or 1
        (the sample's time, s) for a wind that depends on position."""
        return 1 if self.spatial_wind else self.model.nw

    def wind_samples(self, t) -> np.ndarray:
        """The transcriptions' ``wind`` input at the times ``t`` (s), shape
        ``(len(t), wind_rows)``: :meth:`wind_at`, or the times themselves for a wind that
        depends on position (evaluated at the state inside the dynamics)."""
        t = np.asarray(t, dtype=float).ravel()
        return t[:, None] if self.spatial_wind else self.wind_at(t)

    @property
    def state_scales(self) -> np.ndarray:
        """Scales (SI) of the kept states (``states``) in the NLP."""
        return np.array([_SCALES.get(n, _FUEL_SCALE) for n in self.states])

    @property
    def control_scales(self) -> np.ndarray:
        """Scales (SI) of the free controls in the NLP (a mass flow: the larger end of its range,
        kg/s)."""
        ranges = self.model.params.channel_bounds()
        return np.array(
            [_SCALES[n] if n in _SCALES else max(map(abs, ranges[n])) for n in self.free_controls]
        )

    @property
    def mass_ranges(self) -> dict[int, tuple[float, float]]:
        """Bounds (kg) of the mass states, by state index: never below empty, and never above full
        where a flow can fill it (a tank at the end of a transfer line, a ballonet)."""
        prm, lay = self.model.params, self.model.layout.state
        ranges = prm.channel_bounds()
        filled = {
            family_name("fuel", prm.tank_index(t))
            for ln in prm.transfer_lines
            for t in (ln.from_tank, ln.to_tank)
        }
        filled |= set(lay.group("air"))
        return {
            lay.index(n): (0.0, ranges[n][1] if n in filled else np.inf) for n in lay.group("mass")
        }

    @cached_property
    def dynamics(self) -> ca.Function:
        """The reduced dynamics ``(x, u, wind) -> xdot, xdot_held`` on the kept states and free
        controls (SI; :func:`~airship_casadi.ocp.reduction.reduced_dynamics`); for a wind that
        depends on position ``(x, u, t) -> xdot, xdot_held`` with the field at the state
        (:meth:`held_wind`)."""
        f = reduced_dynamics(self.model, self.states, self.free_controls, self.x0, self.u0)
        return in_field(f, self.held_wind) if self.spatial_wind else f

    @cached_property
    def held_wind(self) -> ca.Function | None:
        """``(x, t) -> wind``: the wind input from the field at the kept states ``x`` (SI; the
        others at their start values) and time ``t`` (s)
        (:func:`~airship_casadi.wind_input.held_wind_input`); None unless the wind depends on
        position."""
        if not self.spatial_wind:
            return None
        return held_wind_input(self.model, self.field, self.states, self.x0)

    @cached_property
    def quantity_function(self) -> ca.Function:
        """``quantities(x, u) -> q``: every quantity of ``quantities`` (SI) from the scaled kept
        states and scaled free controls of one node (SX; the held entries are constants)."""
        m = self.model
        xs, us = ca.SX.sym("x", len(self.states)), ca.SX.sym("u", len(self.free_controls))
        x = ca.SX(ca.DM(self.x0))
        u = ca.SX(ca.DM(self.u0))
        xa, ua = xs * self.state_scales, us * self.control_scales
        for j, i in enumerate(self.state_indices):
            x[i] = xa[j]
        for j, i in enumerate(self.free_indices):
            u[i] = ua[j]
        out = m.outputs(x, u, ca.DM.zeros(m.nw))
        derived = [out[m.output_names.index(n)] for n in DERIVED_QUANTITIES]
        return ca.Function("quantities", [xs, us], [ca.vertcat(x, *derived)], ["x", "u"], ["q"])

    def embed(self, kept: np.ndarray) -> np.ndarray:
        """Full states ``(n, nx)`` from the kept ones ``kept`` ``(n, len(states))`` (held states
        at their start values)."""
        x = np.tile(self.x0, (len(kept), 1))
        x[:, self.state_indices] = kept
        return x

    def full_controls(self, free: np.ndarray) -> np.ndarray:
        """Full control schedule ``(N, nu)`` from the free controls ``free`` ``(N, n_free)``."""
        u = np.tile(self.u0, (len(free), 1))
        u[:, self.free_indices] = free
        return u

    # ------------------------------------------------------------------ solving
    def solver(self, transcription: Transcription | None = None, **options) -> OcpSolver:
        """The NLP of this problem, built once: an :class:`~airship_casadi.ocp.solver.OcpSolver`
        to solve (and re-solve from new starts) without rebuilding.

        ``transcription``: default the problem's own (``transcription`` of the constructor);
        ``options``: those of :class:`~airship_casadi.ocp.solver.OcpSolver` (``codegen``,
        ``hessian``, ``expand``, ``verbose``, ``ipopt``, ``jacobian``).
        """
        _check_size(self, transcription or self.transcription)
        return OcpSolver(self, transcription, **options)

    def solve(self, guess=None, transcription: Transcription | None = None, **options) -> Plan:
        """Build the NLP and solve it once from the problem's start; returns a :class:`Plan` or
        raises :class:`~airship_casadi.errors.SolverError`. The plan's ``stats.build_time``
        includes building the NLP.

        ``guess``: as :meth:`OcpSolver.solve <airship_casadi.ocp.solver.OcpSolver.solve>` (None,
        a previous :class:`Plan`, a simulated Trajectory or a dict); ``transcription`` and
        ``options`` as :meth:`solver`.
        """
        return self.solver(transcription, **options).solve(guess=guess)
