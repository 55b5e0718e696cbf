"""Solve a :class:`TrimSpec`: the quasi-steady trim and the steady state for fixed controls.

**Quasi-steady, masses held.** A trim is computed with the model built with
``time_varying_mass=False`` (the paper's "No burn" equations) at the given masses (fuel in each
tank, air in each ballonet): they are parameters, or unknowns where the spec frees them, and
every mass-rate term is absent — so the mass-flow controls (pumps, blowers, valves) have no
effect on a trim and cannot be freed. With fuel burning the
airship has no equilibrium at all (paper, Sec. VI.B: it "never reach[es] a trimmed steady-state");
the frozen-fuel equilibrium is the limit of slow burn, and the terms it leaves out are
O(ṁ V) ≈ 2e-4 kg/s × 20 m/s ≈ 4e-3 N against ~20 N of thrust and drag.

**Unknowns** ``z = [phi, theta, u, v, w, p, q, r, free controls…, free masses…]`` (psi,
position and the other masses are given). **Equations** (all zero at a trim): ``u̇, v̇, ẇ, ṗ, q̇,
ṙ, φ̇, θ̇`` and one per target (:mod:`airship_casadi.trim.spec`). At ``airspeed == 0`` (hover) u,
v, w are not unknowns but 0.

**Solvers**, each built once per :attr:`TrimSpec.structure` (the numbers — fuel, fixed controls,
targets, wind, heading — are parameters, so a sweep reuses one solver):

* equations = unknowns and no free control (the paper's "steady state for fixed controls"):
  CasADi ``rootfinder`` (Newton), falling back to Ipopt if Newton does not converge;
* equations <= unknowns: Ipopt with the equations as equality constraints, the free controls
  and masses inside their bounds, minimising the squared free controls scaled by their default
  ranges and the squared moves of the free masses from their given values scaled by their
  capacities (this only matters when the trim is not unique);
* equations > unknowns (e.g. a zero turn rate requested of a symmetric airship, or hover, whose
  force balance is implied by neutral buoyancy): Ipopt minimising the squared residual; the
  result is accepted only if the residual vanishes.

**Code generation** (``Trimmer(..., codegen=True | "auto")``): Ipopt is built with
:func:`~airship_casadi.codegen.compiled_nlpsol` (objective, constraints and their derivatives as
compiled C) and Newton iterates on the compiled residual with its compiled Jacobian; the
libraries are cached on disk per spec structure.

**In a wind field** (``Trimmer.solve(spec, wind=field, north=, east=, t=)``): a flight in a field
that varies in space is steady only if the wind it meets does not change along its path,
``dW/dt = ∂W/∂t + G V_g = 0`` (e.g. level flight in a boundary layer, whose wind varies with
height only). The trim is then the ordinary one in the wind ``W(p)`` at the trim point
``p = (north, east, -altitude)``, with the gradient ``G(p)`` for a model with the hull-gradient
term; the condition is checked (:data:`STEADY_TOLERANCE`). A uniform steady field gives the
plain trim in its wind, bit for bit.

A solution is returned only if every equation holds to :data:`RESIDUAL_TOL`. Otherwise
:class:`SolverError` names what cannot be met; when the control bounds are to blame, the problem
is solved once more with them removed, *only to report* the control values it would need.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from ..codegen import compiled, compiled_nlpsol
from ..conventions import rotation_body_from_ned
from ..errors import InputError, SolverError
from ..layout import Layout, unit
from ..model import AirshipModel
from ..params import AirshipParams
from ..settings import CodegenLike, CodegenOptions
from ..wind.fields import as_field
from ..wind_input import evaluate_wind_input
from .spec import _TARGET_UNITS, MAX_ATTITUDE, TARGET_NAMES, TrimSpec

__all__ = [
    "Trimmer",
    "TrimResult",
    "TrimProblem",
    "parameter_layout",
    "RESIDUAL_TOL",
    "STEADY_TOLERANCE",
]

#: Largest equation residual (max norm, SI: m/s^2, rad/s^2, rad/s, m/s) accepted as a trim.
RESIDUAL_TOL = 1e-7
#: Largest wind rate along a trim's path in a wind field (m/s^2) for it to count as steady.
STEADY_TOLERANCE = 1e-6

#: The state derivatives that vanish at a trim, in the order of its equations (Euler rates last).
_DYNAMIC = ("u", "v", "w", "p", "q", "r", "phi", "theta")
_STATE_UNKNOWNS = ("phi", "theta", "u", "v", "w", "p", "q", "r")
_IPOPT = {
    "expand": True,
    "print_time": False,
    "error_on_fail": False,
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "ipopt.max_iter": 200,
}


def _fmt(name: str, value: float) -> str:
    """A control or state value for a message, angles in degrees."""
    if unit(name) == "rad":
        return f"{math.degrees(value):.4g} deg"
    return f"{value:.4g} {unit(name)}"


def _fmt_bounds(name: str, lo: float, hi: float) -> str:
    if unit(name) == "rad":
        return f"[{math.degrees(lo):.4g}, {math.degrees(hi):.4g}] deg"
    return f"[{lo:.4g}, {hi:.4g}] {unit(name)}"


@dataclass(frozen=True)
class TrimResult:
    """A trim: the full state ``x`` and control ``u`` (SI, radians; names in ``state_names`` and
    ``control_names``), the largest equation residual, the solver, its status and iteration count,
    the bounds that are active, and derived flight quantities (airspeed m/s, alpha, beta and
    flight_path_angle rad, cm m in body axes, total_mass kg).

    Parameters
    ----------
    spec : TrimSpec
        The request that was solved.
    x : numpy.ndarray
        Full state (``nx``; SI, rad); position (0, 0, -altitude), psi = heading.
    u : numpy.ndarray
        Controls (``nu``; N, rad).
    state_names, control_names : tuple of str
        Names of the entries of ``x`` and ``u``.
    residual : float
        Largest equation residual (max norm, SI), at most :data:`RESIDUAL_TOL`.
    solver : str
        ``"newton"`` or ``"ipopt"``.
    status : str
        The solver's return status.
    iterations : int
        The solver's iteration count.
    active_bounds : tuple of str
        Unknowns (free controls, phi, theta) that sit on a bound.
    derived : dict
        ``airspeed``, ``alpha``, ``beta``, ``flight_path_angle``, ``cm`` (3,), ``total_mass`` (units
        above).
    """

    spec: TrimSpec
    x: np.ndarray
    u: np.ndarray
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]
    residual: float
    solver: str
    status: str
    iterations: int
    active_bounds: tuple[str, ...]
    derived: dict = field(default_factory=dict)

    @property
    def fuel_fraction(self) -> float:
        """Fuel as a fraction of capacity in every tank (from :attr:`spec`)."""
        return self.spec.fuel_fraction

    @property
    def state(self) -> dict[str, float]:
        """State by name (SI, rad)."""
        return dict(zip(self.state_names, map(float, self.x)))

    @property
    def control(self) -> dict[str, float]:
        """Control by name (SI, rad)."""
        return dict(zip(self.control_names, map(float, self.u)))

    def to_record(self) -> dict:
        """Plain-data record (JSON-ready): fuel_fraction, x and u as name->value maps, residual,
        status, solver, iterations, active_bounds, derived; SI units, radians."""
        return {
            "fuel_fraction": self.fuel_fraction,
            "x": self.state,
            "u": self.control,
            "residual": self.residual,
            "status": self.status,
            "solver": self.solver,
            "iterations": self.iterations,
            "active_bounds": list(self.active_bounds),
            "derived": {
                k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.derived.items()
            },
        }


def parameter_layout(model: AirshipModel) -> Layout:
    """The parameter vector of the trim problems of ``model``: the masses (fuel per tank, air per
    ballonet; kg: held values, or the values free ones stay closest to), every control (fixed
    values and guesses; N, rad, kg/s), the targets (SI), the steady wind (NED, m/s), its gradient
    for a model with the hull-gradient term (1/s) and the heading psi (rad)."""
    lay = model.layout
    entries = [(n, "kg", "mass") for n in lay.state.group("mass")]
    entries += [(n, lay.control.units[n], "control") for n in lay.control]
    entries += [(n, _TARGET_UNITS[n], "target") for n in TARGET_NAMES]
    entries += [(n, "m/s", "steady wind") for n in lay.wind.group("velocity")]
    entries += [(n, "1/s", "steady wind gradient") for n in lay.wind.group("gradient")]
    entries += [("psi", "rad", "heading")]
    return Layout(
        "trim parameter",
        entries,
        {
            "fuel": lay.state.group("fuel"),
            "air": lay.state.group("air"),
            "mass": lay.state.group("mass"),
            "controls": lay.control.names,
            "targets": TARGET_NAMES,
            "wind": lay.wind.group("velocity"),
            "wind_gradient": lay.wind.group("gradient"),
        },
    )


class TrimProblem:
    """The symbolic trim problem of one spec structure: unknowns, parameters, equations, solvers.

    Built by :meth:`Trimmer.problem`; a sweep over fuel fractions reuses one.

    Parameters
    ----------
    model : AirshipModel
        The frozen-fuel model.
    structure : tuple
        :attr:`TrimSpec.structure` (free controls and masses, targets, hover).
    codegen : CodegenOptions, bool or "auto"
        Compile the residual and the NLP functions (:mod:`airship_casadi.codegen`).

    Attributes
    ----------
    z_names : tuple of str
        The unknowns, in order.
    eq_names : tuple of str
        The equations, in order.
    parameters : Layout
        The parameter vector (:func:`parameter_layout`).
    residual, assemble : casadi.Function
        ``residual(z, p) -> g`` and ``assemble(z, p) -> (x, u)``.
    nlp, newton : casadi.Function
        The Ipopt solver and (square problems without free controls) the Newton rootfinder.
    """

    def __init__(self, model: AirshipModel, structure: tuple, codegen: CodegenLike = False):
        free, targets, hover = structure
        self.free, self.targets, self.hover = free, targets, hover
        lay = model.layout
        self.parameters = parameter_layout(model)
        self.z_names = (
            tuple(n for n in _STATE_UNKNOWNS if not (hover and n in ("u", "v", "w"))) + free
        )
        z = ca.SX.sym("z", len(self.z_names))
        p = ca.SX.sym("p", self.parameters.size)
        par = self.parameters.split(p)
        val = dict(zip(self.z_names, ca.vertsplit(z)))
        state = {n: val.get(n, 0) for n in _STATE_UNKNOWNS}
        masses = {n: val.get(n, par[n]) for n in lay.state.group("mass")}
        x = lay.state.compose(
            {
                **dict.fromkeys(lay.state.group("position"), 0),
                **state,
                "psi": par["psi"],
                **masses,
            }
        )
        uc = lay.control.compose({n: val.get(n, par[n]) for n in lay.control})
        wind = lay.wind.compose(
            {
                "velocity": p[self.parameters.slice("wind")],
                "rate": ca.DM.zeros(3),
                **{n: par[n] for n in lay.wind.group("gradient")},
            }
        )
        xdot = model.f(x, uc, wind)
        eqs = [xdot[i] for i in lay.state.indices(*_DYNAMIC)]
        u, v, w = state["u"], state["v"], state["w"]
        speed = ca.sqrt(u * u + v * v + w * w)
        ned_velocity = rotation_body_from_ned(
            state["phi"], state["theta"], par["psi"]
        ).T @ ca.vertcat(u, v, w)
        climb = -ned_velocity[2]  # NED down component, negated
        target_eq = {
            "airspeed": speed - par["airspeed"],
            "flight_path_angle": climb - speed * ca.sin(par["flight_path_angle"]),
            "sideslip": v - speed * ca.sin(par["sideslip"]),
            "turn_rate": xdot[lay.state.index("psi")] - par["turn_rate"],
            "total_fuel": sum((masses[n] for n in lay.state.group("fuel")), ca.SX(0))
            - par["total_fuel"],
        }
        self.eq_names = tuple(f"{n}_dot" for n in _DYNAMIC) + tuple(
            n for n in targets if not (hover and n == "airspeed")
        )
        eqs += [target_eq[n] for n in self.eq_names[len(_DYNAMIC) :]]
        g = ca.vertcat(*eqs)
        self.n_eq, self.n_z = g.numel(), z.numel()
        self.residual = ca.Function("trim_residual", [z, p], [g])
        self.assemble = ca.Function("trim_point", [z, p], [x, uc])
        self.square = self.n_eq == self.n_z
        self.mode = "least_squares" if self.n_eq > self.n_z else "constrained"
        if self.mode == "least_squares":
            nlp = {"x": z, "p": p, "f": 0.5 * ca.sumsqr(g)}
            opts = dict(_IPOPT, **{"ipopt.tol": 1e-14, "ipopt.acceptable_tol": 1e-12})
        else:
            ranges = model.params.channel_bounds()
            effort = ca.SX(0)
            for n in free:
                if n in masses:  # the move from the given mass, per capacity
                    effort += ((val[n] - par[n]) / ranges[n][1]) ** 2
                else:  # the control, per half its default range
                    effort += (val[n] / (0.5 * (ranges[n][1] - ranges[n][0]))) ** 2
            nlp = {"x": z, "p": p, "f": 0.5 * effort, "g": g}
            opts = dict(_IPOPT, **{"ipopt.tol": 1e-10, "ipopt.constr_viol_tol": 1e-10})
        self.nlp = compiled_nlpsol("trim_ipopt", "ipopt", nlp, opts, codegen)
        self.newton = None
        if self.square and not free:
            self.newton = ca.rootfinder(
                "trim_newton",
                "newton",
                compiled(self.residual, codegen, with_jacobian=True),
                {
                    "error_on_fail": False,
                    "max_iter": 50,
                    "abstol": 1e-12,
                    "show_eval_warnings": False,
                },
            )

    def parameter_vector(self, spec: TrimSpec, params: AirshipParams) -> np.ndarray:
        """The numbers of ``spec`` (bound to the layout of ``params``) as this problem's parameter
        vector; ``params`` supplies the capacities and nominal fills."""
        fuel = dict(zip(self.parameters.group("fuel"), spec.fuel_masses(params.capacities())))
        air = spec.air_masses(params.air_capacities(), params.nominal_air())
        air = dict(zip(self.parameters.group("air"), air))
        targets = dict(zip(TARGET_NAMES, spec.target_vector()))
        wind = dict(zip(self.parameters.group("wind"), spec.wind))
        gradient = np.ravel(spec.wind_gradient)  # row by row, as the layout
        wind.update(zip(self.parameters.group("wind_gradient"), gradient))
        return self.parameters.vector(
            {**fuel, **air, **spec.controls, **targets, **wind, "psi": spec.heading}
        )


class Trimmer:
    """Trims one airship. Builds the frozen-fuel model once and one solver per spec structure.

    ``Trimmer(AirshipParams.as500())`` or ``Trimmer(model)`` (a time-varying model is replaced by
    :meth:`~airship_casadi.model.AirshipModel.with_frozen_fuel`, with the same term switches).

    Parameters
    ----------
    airship : AirshipParams or AirshipModel
        The airship to trim; the frozen-fuel model is kept as ``model``.
    codegen : CodegenOptions, bool or "auto"
        Compile the trim functions (:class:`~airship_casadi.settings.CodegenOptions`; default
        off); see the module docstring.

    Examples
    --------
    >>> import numpy as np
    >>> from airship_casadi import AirshipParams, Trimmer, TrimSpec
    >>> trimmer = Trimmer(AirshipParams.as500())
    >>> steady = trimmer.steady_state({"T_main": 20.0}, fuel_fraction=1.0)
    >>> round(float(np.degrees(steady.state["theta"])), 2), round(steady.state["u"], 2)
    (15.87, 20.34)
    >>> level = trimmer.solve(
    ...     TrimSpec(airspeed=20.0, flight_path_angle=0.0, free=("T_main", "delta_e"))
    ... )
    >>> round(float(np.degrees(level.control["delta_e"])), 1)
    -12.7
    """

    def __init__(self, airship: AirshipParams | AirshipModel, codegen: CodegenLike = False):
        self.codegen = CodegenOptions.of(codegen)
        if isinstance(airship, AirshipParams):
            airship = AirshipModel(airship, time_varying_mass=False)
        elif not isinstance(airship, AirshipModel):
            raise TypeError(
                f"Trimmer needs AirshipParams or AirshipModel, got {type(airship).__name__}"
            )
        self.model = airship.with_frozen_fuel()
        self.params = self.model.params
        self._problems: dict[tuple, TrimProblem] = {}

    def bind(self, spec: TrimSpec) -> TrimSpec:
        """``spec`` on this airship's layouts (:meth:`TrimSpec.bind`); its names are checked
        against them, and mass flows cannot be free (a trim holds the masses)."""
        if not isinstance(spec, TrimSpec):
            raise TypeError(f"spec must be a TrimSpec, got {type(spec).__name__}")
        lay = self.model.layout
        unknown = [
            n
            for n in (*spec.free, *spec.controls, *spec.bounds)
            if n not in lay.control and n not in lay.state.group("mass")
        ]
        if unknown:
            raise InputError(
                f"unknown control(s) {sorted(set(unknown))} for this airship; controls are "
                f"{list(self.model.control_names)}, masses are {list(lay.state.group('mass'))}"
            )
        spec = spec.bind(lay)
        flows = [n for n in spec.free if n in lay.control.group("flows")]
        if flows:
            raise InputError(
                f"free {flows}: a trim holds every mass (frozen-mass model), so mass flows have "
                f"no effect on it; free the masses {list(lay.state.group('mass'))} instead"
            )
        for n, v in spec.masses.items():
            lo, hi = self.params.channel_bounds()[n]
            if not lo <= v <= hi:
                raise InputError(f"masses[{n!r}] must lie in [{lo:g}, {hi:g}] kg, got {v:g}")
        return spec

    def problem(self, spec: TrimSpec) -> TrimProblem:
        """The (cached) symbolic problem for the structure of ``spec`` (a TrimSpec, bound to this
        airship by :meth:`bind`): its unknowns ``z_names``, equations ``eq_names`` and solvers."""
        spec = self.bind(spec)
        key = spec.structure
        if key not in self._problems:
            self._problems[key] = TrimProblem(self.model, key, self.codegen)
        return self._problems[key]

    # ------------------------------------------------------------------ numbers
    def _bounds(self, prob: TrimProblem, spec: TrimSpec, relax_controls: bool = False):
        lo, hi = [], []
        channels = self.params.channel_bounds()
        for n in prob.z_names:
            if n in ("phi", "theta"):
                b = (-MAX_ATTITUDE, MAX_ATTITUDE)
            elif n in self.model.layout.control:
                b = (-np.inf, np.inf) if relax_controls else spec.bound(n, channels)
            elif n in channels:  # a free mass: never outside [0, capacity]
                b = spec.bound(n, channels)
            else:
                b = (-np.inf, np.inf)
            lo.append(b[0])
            hi.append(b[1])
        return np.array(lo), np.array(hi)

    def initial_guess(self, spec: TrimSpec, prob: TrimProblem) -> np.ndarray:
        """A starting point for ``spec`` in the unknowns of ``prob`` (:meth:`problem`): the targets
        where given, speed from the thrust-drag balance otherwise. Returns the unknown vector (SI,
        rad)."""
        spec = self.bind(spec)
        drag = 0.5 * self.params.air_density * abs(self.params.aero.CX1)  # N per (m/s)^2
        ctl = dict(zip(self.model.control_names, spec.control_vector()))
        numbers = prob.parameters.split(prob.parameter_vector(spec, self.params))
        given = {n: numbers[n] for n in prob.parameters.group("mass")}
        if "T_main" in spec.free and "T_main" not in spec.controls:
            lo, hi = spec.bound("T_main", self.params.channel_bounds())
            ctl["T_main"] = float(np.clip(drag * (spec.airspeed or 0.0) ** 2, lo, hi))
        for n in spec.free:
            lo, hi = spec.bound(n, self.params.channel_bounds())
            if n in ctl:
                ctl[n] = float(np.clip(ctl[n], lo, hi))
            else:
                given[n] = float(np.clip(given[n], lo, hi))
        speed = spec.airspeed if spec.airspeed is not None else math.sqrt(abs(ctl["T_main"]) / drag)
        theta = spec.flight_path_angle or 0.0
        beta = spec.sideslip or 0.0
        turn = spec.turn_rate or 0.0
        guess = {
            "phi": 0.0,
            "theta": theta,
            "u": speed * math.cos(beta),
            "v": speed * math.sin(beta),
            "w": 0.0,
            "p": -turn * math.sin(theta),
            "q": 0.0,
            "r": turn * math.cos(theta),
            **ctl,
            **given,
        }
        return np.array([guess[n] for n in prob.z_names])

    # ------------------------------------------------------------------ solving
    def solve(
        self,
        spec: TrimSpec,
        guess: TrimResult | np.ndarray | None = None,
        wind=None,
        north: float = 0.0,
        east: float = 0.0,
        t: float = 0.0,
    ) -> TrimResult:
        """Trim ``spec`` (a :class:`TrimSpec`); ``guess`` (a previous :class:`TrimResult` or an
        unknown vector ``z``) warm-starts the solver. Returns a :class:`TrimResult`.

        ``wind``: None (the spec's own steady ``wind`` and ``wind_gradient``), or a wind field
        or time profile (anything :func:`~airship_casadi.wind.fields.as_field` takes), taken at
        the trim point (``north``, ``east`` in m, NED, and ``-spec.altitude``) at the time ``t``
        (s): its wind and gradient there replace the spec's, the result's state is at that point
        and its ``spec`` holds them (module docstring, "In a wind field").

        Raises ``SolverError`` if no trim satisfies the equations within the bounds (the message
        names the bounds or equations that cannot be met and, where the control bounds are the
        reason, the values the controls would need); ``InputError`` if the trim is not steady in
        the field ``wind`` (the message gives the wind's rate along the path)."""
        if wind is not None:
            return self._solve_in_field(spec, guess, as_field(wind), north, east, t)
        spec = self.bind(spec)
        prob = self.problem(spec)
        par = prob.parameter_vector(spec, self.params)
        lbz, ubz = self._bounds(prob, spec)
        if isinstance(guess, TrimResult):
            guess = self._unknowns_from(prob, guess)
        z0 = (
            self.initial_guess(spec, prob)
            if guess is None
            else np.clip(np.asarray(guess, float), lbz, ubz)
        )
        tried = []
        if prob.newton is not None:
            z = np.asarray(prob.newton(z0, par)).ravel()
            st = prob.newton.stats()
            res = self._residual(prob, z, par)
            tried.append(
                f"Newton: {st['return_status']} after {st['iter_count']} iterations, residual "
                f"{res:.3g}"
            )
            if st["success"] and res <= RESIDUAL_TOL and np.all(z >= lbz) and np.all(z <= ubz):
                return self._result(
                    spec, prob, z, par, lbz, ubz, "newton", st["return_status"], st["iter_count"]
                )
        z, status, iters, res = self._ipopt(prob, z0, par, lbz, ubz)
        if res <= RESIDUAL_TOL and status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"):
            return self._result(spec, prob, z, par, lbz, ubz, "ipopt", status, iters)
        tried.append(f"Ipopt ({prob.mode}): {status} after {iters} iterations, residual {res:.3g}")
        raise self._infeasible(spec, prob, z0, z, par, lbz, ubz, tried)

    def _solve_in_field(self, spec, guess, wind, north, east, t) -> TrimResult:
        point = np.array([north, east, -spec.altitude], dtype=float)
        W, _, G = wind.evaluate(point, t)
        spec = replace(spec, wind=tuple(W[0]), wind_gradient=tuple(map(tuple, G[0])))
        result = self.solve(spec, guess)
        x = result.x.copy()
        x[self.model.layout.state.slice("position")] = point
        rate = evaluate_wind_input(self.model, wind, x, t)[0][self.model.layout.wind.slice("rate")]
        if np.max(np.abs(rate)) > STEADY_TOLERANCE:
            raise InputError(
                "not a steady state in this wind field: along the trimmed path the wind changes "
                f"at dW/dt = {np.round(rate, 6).tolist()} m/s^2 (NED) at {point.tolist()} m; fly "
                "along the field's level sets (e.g. level flight in a boundary layer)"
            )
        return replace(result, x=x)

    def steady_state(
        self,
        controls: dict[str, float],
        fuel_fraction: float = 1.0,
        wind=(0.0, 0.0, 0.0),
        guess=None,
    ) -> TrimResult:
        """The paper's "steady state for fixed controls": the equilibrium for ``controls`` (name ->
        value, N, rad or kg/s; unnamed ones 0) at ``fuel_fraction`` (ballonets at their nominal
        fill), with the masses frozen, in the steady
        ``wind`` (NED, m/s). ``guess`` warm-starts as in :meth:`solve`. Returns a
        :class:`TrimResult`."""
        spec = TrimSpec(
            fuel_fraction=fuel_fraction, controls=controls, wind=wind, layout=self.model.layout
        )
        return self.solve(spec, guess)

    def _residual(self, prob: TrimProblem, z, par) -> float:
        g = np.asarray(prob.residual(z, par)).ravel()
        return float(np.max(np.abs(g))) if np.all(np.isfinite(g)) else math.inf

    def _ipopt(self, prob: TrimProblem, z0, par, lbz, ubz):
        kw = {"x0": z0, "p": par, "lbx": lbz, "ubx": ubz}
        if prob.mode == "constrained":
            kw.update(lbg=0.0, ubg=0.0)
        sol = prob.nlp(**kw)
        st = prob.nlp.stats()
        z = np.asarray(sol["x"]).ravel()
        return z, st["return_status"], int(st.get("iter_count", 0)), self._residual(prob, z, par)

    def _unknowns_from(self, prob: TrimProblem, result: TrimResult) -> np.ndarray:
        values = {**result.state, **result.control}
        return np.array([values[n] for n in prob.z_names])

    def _result(self, spec, prob, z, par, lbz, ubz, solver, status, iters) -> TrimResult:
        x, u = (np.asarray(a).ravel() for a in prob.assemble(z, par))
        st = self.model.layout.state
        x[st.index("z")] = -spec.altitude
        active = tuple(
            n
            for n, zi, lo, hi in zip(prob.z_names, z, lbz, ubz)
            if lo < hi
            and (
                (np.isfinite(lo) and abs(zi - lo) <= 1e-6 * max(1.0, abs(lo)))
                or (np.isfinite(hi) and abs(zi - hi) <= 1e-6 * max(1.0, abs(hi)))
            )
        )
        wl = self.model.layout.wind
        wind = dict(zip(wl.group("velocity"), spec.wind))
        wind.update(zip(wl.group("gradient"), np.ravel(spec.wind_gradient)))
        out = self.model.derived(x, u, wl.vector(wind))
        speed = float(out["airspeed"])
        R_BI = np.asarray(rotation_body_from_ned(*x[st.slice("attitude")]))
        climb = -float((R_BI.T @ x[st.slice("velocity")])[2])  # minus the NED down speed
        derived = {
            "airspeed": speed,
            "alpha": float(out["alpha"]),
            "beta": float(out["beta"]),
            "flight_path_angle": math.asin(max(-1.0, min(1.0, climb / speed)))
            if speed > 0
            else 0.0,
            "cm": np.asarray(out["cm"], float),
            "total_mass": float(out["total_mass"]),
        }
        return TrimResult(
            spec,
            x,
            u,
            self.model.state_names,
            self.model.control_names,
            self._residual(prob, z, par),
            solver,
            status,
            iters,
            active,
            derived,
        )

    def _infeasible(self, spec, prob, z0, z, par, lbz, ubz, tried) -> SolverError:
        what = f"no trim for {spec.describe()}"
        attitude = [
            n
            for n, zi in zip(prob.z_names, z)
            if n in ("phi", "theta") and abs(abs(zi) - MAX_ATTITUDE) < 1e-3
        ]
        free_controls = [n for n in spec.free if n in self.model.layout.control]
        if free_controls:
            channels = self.params.channel_bounds()
            lbr, ubr = self._bounds(prob, spec, relax_controls=True)
            zr, st_r, it_r, res_r = self._ipopt(prob, z0, par, lbr, ubr)
            if res_r <= RESIDUAL_TOL:
                needed = {n: float(v) for n, v in zip(prob.z_names, zr) if n in free_controls}
                violated = [
                    n
                    for n in free_controls
                    if not spec.bound(n, channels)[0] - 1e-9
                    <= needed[n]
                    <= spec.bound(n, channels)[1] + 1e-9
                ]
                if violated:
                    reasons = "; ".join(
                        f"{n} would need {_fmt(n, needed[n])}, outside its bound "
                        f"{_fmt_bounds(n, *spec.bound(n, channels))}"
                        for n in violated
                    )
                    return SolverError(
                        f"{what}: the control bounds cannot be met: {reasons} (found by re-solving "
                        "with the control bounds removed, for information only; not a trim)",
                        status="infeasible_bounds",
                        details={"needed": needed, "violated": violated, "tried": tried},
                    )
            tried.append(
                f"Ipopt without control bounds: {st_r} after {it_r} iterations, residual "
                f"{res_r:.3g}"
            )
        g = np.asarray(prob.residual(z, par)).ravel()
        worst = prob.eq_names[int(np.argmax(np.abs(g)))] if np.all(np.isfinite(g)) else "non-finite"
        extra = (
            f"; {', '.join(attitude)} at its limit +-{math.degrees(MAX_ATTITUDE):g} deg"
            if attitude
            else ""
        )
        return SolverError(
            f"{what}: the equations cannot all be met (largest residual in {worst}{extra}); "
            f"tried: {'; '.join(tried)}",
            status="infeasible",
            details={"tried": tried, "worst_equation": worst},
        )
