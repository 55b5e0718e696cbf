"""The 6-DOF time-varying-mass airship model as one CasADi SX ``Function``.

The equations are derived from Newton–Euler for the system "rigid airship + fuel in the
tanks", about the centre of volume (CV), with fuel leaving at the engines with zero velocity
relative to the body (paper Sec. II–V; the derivation is in ``docs/model.md``).

Notation (body axes, usual skew ``a × b``): ``V = U + R W`` is the ground velocity of the CV,
``s = M c + Σ m_j ρ_j`` the first mass moment about the CV,
``J = I_M + Σ m_j (ρ_jᵀρ_j I − ρ_j ρ_jᵀ)`` the total inertia about the CV (Eq. 17). Linear and
angular momentum about the CV are

    P = m V + ω × s + Σ m_j ρ̇_j
    H = s × V + J ω + Σ m_j ρ_j × ρ̇_j

and the balance laws for a body losing mass at the ports ρ_l at rates ṁ_l < 0 are

    dP/dt + ω × P           = F + Σ ṁ_l (V + ω × ρ_l)                (Eqs. 5, 9)
    dH/dt + ω × H + V × P   = M_CV + Σ ṁ_l ρ_l × (V + ω × ρ_l)       (Eq. 15)

(d/dt: rate of the body-axes components). With the added-mass forces ``A1 U̇ + A2 ω̇`` and
moments ``M1 ω̇ + M2 U̇`` (Eqs. 21, 27) the accelerations solve a symmetric 6x6 system
(equivalent to Eqs. 31–38).

Mass moved on purpose (:mod:`airship_casadi.mass_channels`) enters the same laws: the air in a
ballonet is one more lump (at its centre, ``ρ̇ = 0``); a transfer line moves fuel from one tank's
lump to another's (no port); a ballonet's valve is a port like an engine's, and its blower a port
with inflow, ``ṁ > 0``, whose air brings the atmosphere's velocity ``R W`` instead of the body's.
The derivation and the modelling choices are in ``docs/model.md``.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from functools import cached_property

import casadi as ca
import numpy as np

from .conventions import euler_rates, rotation_body_from_ned, skew
from .errors import InputError, StateError
from .layout import SystemLayout, family_name, system_layout
from .params import AirshipParams
from .wind.hull_gradient import HullGradient

__all__ = [
    "AirshipModel",
    "aerodynamics",
    "flow_angles",
    "smooth_abs",
    "parameter_value",
    "OUTPUT_DESCRIPTIONS",
    "FUEL_ROUNDOFF",
    "FLOW_ROUNDOFF",
]

#: What each derived output is (``AirshipModel.outputs``), with its unit and shape, in the
#: order of :attr:`AirshipModel.output_names` (``air_flow`` only with ballonets; k tanks);
#: their units alone are :data:`~airship_casadi.layout.OUTPUT_UNITS`.
OUTPUT_DESCRIPTIONS: dict[str, str] = {
    "airspeed": "V_a = |U_A| (m/s)",
    "alpha": "angle of attack atan2(w, u) (rad)",
    "beta": "sideslip atan2(v, sqrt(u^2 + w^2)) (rad)",
    "altitude": "-z (m)",
    "total_mass": "rigid mass + fuel (kg)",
    "cm": "system CM, body axes from the CV (m)",
    "inertia": "total inertia about the CV, body axes (kg m^2, 3x3)",
    "fuel_cm": "fuel CM of each tank, body axes (m, 3 x k)",
    "fuel_cm_dot": "its rate in the body frame (m/s, 3 x k)",
    "fuel_cm_ddot": "its second rate in the body frame (m/s^2, 3 x k)",
    "fuel_flow": "fuel mass rate of each tank: burn (< 0) and transfers (kg/s, 1 x k)",
    "thrust": "thrust each engine produces along its axis (N, 1 x engines; 0 once its tank is dry)",
    "air_flow": "air mass rate of each ballonet (kg/s, 1 x b; only with ballonets)",
    "air_density": "air density at the altitude (kg/m^3; only with an atmosphere that varies)",
}

FUEL_ROUNDOFF = 1e-9  # kg: tolerated overshoot of masses past [0, capacity] (integrator round-off)
#: Relative overshoot of a mass flow past its range tolerated by ``check_control`` (a solver's
#: bound relaxation).
FLOW_ROUNDOFF = 1e-8
_SPEED_FLOOR = 1e-12  # (m/s)^2: below this the flow direction is undefined and aero forces vanish


def smooth_abs(x, delta: float):
    """Differentiable magnitude: exactly ``|x|`` for ``|x| >= delta``, a C² even polynomial inside.

    Inside the zone, with ``s = x / delta``, ``p = delta (15/8 s² − 5/4 s⁴ + 3/8 s⁶)``:
    ``p(0) = 0``, and value, slope and curvature meet those of ``|x|`` at ``|s| = 1``
    (``p = delta``, ``p' = ±1``, ``p'' = 0``); ``p`` increases with ``|x|``
    (``p'(s)/s = 15/4 − 5 s² + 9/4 s⁴ > 0``).
    The fuel flow ``burn_rate · smooth_abs(T, delta)`` is therefore the exact ``burn_rate · |T|``
    wherever an engine gives at least ``delta`` newtons, with no bias (docs/model.md).

    Parameters
    ----------
    x : float or CasADi expression
        The signed quantity (here a thrust, N).
    delta : float
        Half-width of the smoothed zone, in the units of ``x`` (> 0;
        ``AirshipParams.thrust_smoothing``).

    Returns
    -------
    Same type as ``x`` (a float gives a ``casadi.DM``): ``|x|`` outside ``(-delta, delta)``.

    Examples
    --------
    >>> float(smooth_abs(-3.0, 0.01)), float(smooth_abs(0.0, 0.01)), float(smooth_abs(0.01, 0.01))
    (3.0, 0.0, 0.01)
    """
    s2 = (x / delta) ** 2
    inside = delta * s2 * (15.0 / 8.0 - s2 * (5.0 / 4.0 - 3.0 / 8.0 * s2))
    return ca.if_else(s2 < 1.0, inside, ca.fabs(x))


def flow_angles(u, v, w):
    """Airspeed, angle of attack and sideslip (Eqs. 23–24) with a hover-safe guard.

    ``u``, ``v``, ``w`` (m/s) are the body-axis components of the CV's velocity relative to the air.
    Returns ``(airspeed (m/s), alpha (rad), beta (rad), airspeed^2 ((m/s)^2))`` as CasADi
    expressions.

    ``alpha = atan2(w, u)`` and ``beta = atan2(v, sqrt(u^2+w^2))`` (equal to the paper's
    ``atan(v cos(alpha)/u)`` for u > 0). At zero airspeed the angles are set to 0 through an
    ``if_else`` so that values and Jacobians stay finite (the forces, ∝ V_a^2, vanish there).
    """
    uw2 = u * u + w * w
    v2 = uw2 + v * v
    uw = ca.sqrt(ca.if_else(uw2 > _SPEED_FLOOR, uw2, 1.0))
    u_safe = ca.if_else(uw2 > _SPEED_FLOOR, u, 1.0)
    w_safe = ca.if_else(uw2 > _SPEED_FLOOR, w, 0.0)
    alpha = ca.atan2(w_safe, u_safe)
    beta = ca.if_else(v2 > _SPEED_FLOOR, ca.atan2(v, ca.if_else(uw2 > _SPEED_FLOOR, uw, 0.0)), 0.0)
    airspeed = ca.sqrt(ca.if_else(v2 > _SPEED_FLOOR, v2, 0.0))
    return airspeed, alpha, beta, v2


def aerodynamics(params: AirshipParams, u, v, w, delta_e, delta_r, air_density=None):
    """Aerodynamic force A0 (N) and moment M0 (N m) about the CV, body axes (Eqs. 22, 29).

    Parameters
    ----------
    params : AirshipParams
        Supplies ``aero`` (the dimensional coefficients) and ``air_density``.
    u, v, w : CasADi expression
        Body-axis velocity of the CV relative to the air (m/s).
    delta_e, delta_r : CasADi expression
        Elevator and rudder deflections (rad).
    air_density : float or CasADi expression, optional
        The density of the dynamic pressure (kg/m^3; the atmosphere's at the altitude);
        default ``params.air_density``.

    Returns
    -------
    (A0, M0) : two casadi 3-vectors
        Force (N) and moment about the CV (N m), body axes.
    """
    c = params.aero
    _, a, b, v2 = flow_angles(u, v, w)
    rho = params.air_density if air_density is None else air_density
    qbar = 0.5 * rho * v2
    AX = qbar * (c.CX1 * ca.cos(a) ** 2 * ca.cos(b) ** 2 + c.CX2 * ca.sin(2 * a) * ca.sin(a / 2))
    AY = qbar * (
        c.CY1 * ca.cos(b / 2) * ca.sin(2 * b)
        + c.CY2 * ca.sin(2 * b)
        + c.CY3 * ca.sin(b) * ca.fabs(ca.sin(b))
        + 2 * c.CY4 * delta_r
    )
    AZ = qbar * (
        c.CZ1 * ca.cos(a / 2) * ca.sin(2 * a)
        + c.CZ2 * ca.sin(2 * a)
        + c.CZ3 * ca.sin(a) * ca.fabs(ca.sin(a))
        + 2 * c.CZ4 * delta_e
    )
    ML = qbar * c.CL2 * ca.sin(b) * ca.fabs(ca.sin(b))
    MM = qbar * (
        c.CM1 * ca.cos(a / 2) * ca.sin(2 * a)
        + c.CM2 * ca.sin(2 * a)
        + c.CM3 * ca.sin(a) * ca.fabs(ca.sin(a))
        + 2 * c.CM4 * delta_e
    )
    MN = qbar * (
        c.CN1 * ca.cos(b / 2) * ca.sin(2 * b)
        + c.CN2 * ca.sin(2 * b)
        + c.CN3 * ca.sin(b) * ca.fabs(ca.sin(b))
        + 2 * c.CN4 * delta_r
    )
    return ca.vertcat(AX, AY, AZ), ca.vertcat(ML, MM, MN)


def _solve_block_symmetric(M6, rhs):
    """Solve the 6x6 system ``M6 a = rhs`` by 3x3 blocks (Schur complement on the rotational block).

    ``M6 = [[A, B], [Bᵀ, D]]`` is symmetric positive definite, so ``A`` and the Schur complement
    ``D − Bᵀ A⁻¹ B`` are too and both 3x3 solves are safe; this is the paper's Eqs. (37)–(38) in
    a cheaper form (about a third of the SX operations of a generic 6x6 symbolic solve).
    """
    A, B, D = M6[0:3, 0:3], M6[0:3, 3:6], M6[3:6, 3:6]
    r1, r2 = rhs[0:3], rhs[3:6]
    Ainv_B = ca.solve(A, B)
    Ainv_r1 = ca.solve(A, r1)
    omega_dot = ca.solve(D - B.T @ Ainv_B, r2 - B.T @ Ainv_r1)
    return ca.vertcat(Ainv_r1 - Ainv_B @ omega_dot, omega_dot)


def _path_keys(path: str) -> list[str]:
    keys = path.split(".")
    if not path or not all(keys):
        raise InputError(f"parameter path must be dot-separated keys, got {path!r}")
    return keys


def _child(obj, key: str, path: str):
    """``obj``'s field ``key`` (an index for a tuple); :class:`InputError` naming ``path``."""
    if isinstance(obj, tuple):
        if not key.isdigit() or int(key) >= len(obj):
            raise InputError(f"parameter path {path!r}: {key!r} is not an index below {len(obj)}")
        return obj[int(key)]
    if key.startswith("_") or not hasattr(obj, "__dataclass_fields__") or not hasattr(obj, key):
        raise InputError(f"parameter path {path!r}: {type(obj).__name__} has no field {key!r}")
    return getattr(obj, key)


def parameter_value(params: AirshipParams, path: str) -> float:
    """The number at ``path`` in ``params``: dot-separated field names and tuple indices, e.g.
    ``"aero.CM1"``, ``"rigid_cm.0"``, ``"tanks.0.full_cm.2"``, ``"engines.1.burn_rate"``,
    ``"added_mass.M1.1.1"`` (SI units of that field).

    Raises :class:`~airship_casadi.errors.InputError` naming the path if it does not lead to a
    number.

    Examples
    --------
    >>> parameter_value(AirshipParams.as500(), "aero.CM4")
    0.1291
    """
    obj = params
    for key in _path_keys(path):
        obj = _child(obj, key, path)
    if isinstance(obj, bool) or not isinstance(obj, (int, float)):
        raise InputError(f"parameter path {path!r} leads to a {type(obj).__name__}, not a number")
    return float(obj)


def _with_symbols(params: AirshipParams, paths: Sequence[str], p) -> AirshipParams:
    """A stand-in copy of ``params`` whose numbers at ``paths`` are the entries of the SX vector
    ``p`` (not validated: only the model's build reads it)."""

    def put(obj, keys, value, path):
        if not keys:
            return value
        old = _child(obj, keys[0], path)
        new = put(old, keys[1:], value, path)
        if isinstance(obj, tuple):
            return obj[: int(keys[0])] + (new,) + obj[int(keys[0]) + 1 :]
        clone = copy.copy(obj)
        object.__setattr__(clone, keys[0], new)
        return clone

    out = params
    for i, path in enumerate(paths):
        parameter_value(params, path)  # a number is there
        out = put(out, _path_keys(path), p[i], path)
    return out


def _constant(value):
    """``ca.DM(value)`` for numbers; an SX matrix where some entries are symbols (a model built
    with ``symbolic=``)."""
    arr = np.asarray(value, dtype=object)
    if all(isinstance(v, (int, float, np.number)) for v in arr.flat):
        return ca.DM(value)
    arr = arr.reshape(arr.shape[0], -1)
    return ca.vertcat(*(ca.horzcat(*row) for row in arr))


class AirshipModel:
    """The airship's equations of motion, built once as ``casadi.Function`` objects.

    Parameters
    ----------
    params : AirshipParams
        The airship (``AirshipParams.as500()`` for the paper's).
    time_varying_mass : bool
        ``True``: fuel burns, its mass and CM (with their rates) enter the equations. ``False``:
        the paper's "No burn" model — fuel masses are frozen at their state values (their
        derivatives are zero) and no mass-rate terms appear; engines then always give thrust.
    with_gravity : bool
        ``False`` removes weight and buoyancy (force and moment).
    with_aerodynamics : bool
        ``False`` removes A0 and M0 (Eqs. 22, 29), including the control surfaces.
    with_added_mass : bool
        ``False`` removes A1, A2, M1, M2 (Eqs. 25, 30).
    hull_gradient : bool or HullGradient or None
        The wind gradient over the hull (:mod:`airship_casadi.wind.hull_gradient`,
        ``docs/model.md``):
        ``None``/``False`` (default, the paper's model), ``True`` (the default stations of
        ``params``) or a :class:`~airship_casadi.wind.hull_gradient.HullGradient`. When on, the wind
        input also holds the gradient ``dWx_dx … dWz_dz`` (1/s,
        :func:`~airship_casadi.layout.wind_layout`).
    symbolic : sequence of str
        Parameters left symbolic, by path (:func:`parameter_value`: ``"aero.CM1"``,
        ``"rigid_cm.0"``, ``"tanks.0.full_cm.0"``, ``"engines.0.burn_rate"``,
        ``"added_mass.A1.0.0"``, …). Then :attr:`f` and :attr:`outputs` take a fourth input ``p``
        (their values, in this order; :attr:`parameter_values` holds those of ``params``) — the
        form parameter estimation differentiates. Empty (default): the Functions are exactly
        those of the numeric model.

    Attributes
    ----------
    layout : SystemLayout
        The state, control and wind layouts (:mod:`airship_casadi.layout`).
    f : casadi.Function
        ``dynamics(x, u, wind) -> xdot``; see :attr:`layout` for the vectors (SI units,
        radians; NED; body axes).
    outputs : casadi.Function
        ``outputs(x, u, wind) -> airspeed, alpha, beta, altitude, total_mass, cm, inertia,
        fuel_cm, fuel_cm_dot, fuel_cm_ddot, fuel_flow`` and, with ballonets, ``air_flow`` (see
        :attr:`output_names`).
    parameter_names : tuple of str
        The symbolic parameters' paths (``symbolic``; empty for the numeric model).
    parameter_values : numpy.ndarray
        Their values in ``params``.

    Examples
    --------
    >>> import numpy as np
    >>> from airship_casadi import AirshipModel, AirshipParams
    >>> model = AirshipModel(AirshipParams.as500())
    >>> model.state_names[model.layout.state.slice("fuel")]
    ('m_fuel_1',)
    >>> x0 = model.hover_state(altitude=20.0)
    >>> xdot = model.xdot(x0, model.controls(T_main=20.0))
    >>> bool(xdot[model.index("u")] > 0)  # the thrust accelerates it forward
    True
    >>> float(np.round(-xdot[model.index("m_fuel_1")] * 1e6, 2))  # fuel flow b T, mg/s
    191.26
    """

    def __init__(
        self,
        params: AirshipParams,
        time_varying_mass: bool = True,
        with_gravity: bool = True,
        with_aerodynamics: bool = True,
        with_added_mass: bool = True,
        hull_gradient: bool | HullGradient | None = None,
        symbolic: Sequence[str] = (),
    ):
        if not isinstance(params, AirshipParams):
            raise TypeError(f"params must be an AirshipParams, got {type(params).__name__}")
        self.params = params
        self.time_varying_mass = bool(time_varying_mass)
        self.with_gravity = bool(with_gravity)
        self.with_aerodynamics = bool(with_aerodynamics)
        self.with_added_mass = bool(with_added_mass)
        self.hull_gradient = HullGradient.of(hull_gradient, params)
        self.atmosphere = params.atmosphere.build(params.air_density)
        self.layout: SystemLayout = system_layout(params, self.hull_gradient is not None)
        self.output_names: tuple[str, ...] = tuple(
            n
            for n in OUTPUT_DESCRIPTIONS
            if (n != "air_flow" or params.n_ballonets)
            and (n != "air_density" or not params.atmosphere.is_constant)
        )
        self.parameter_names: tuple[str, ...] = tuple(symbolic)
        if len(set(self.parameter_names)) != len(self.parameter_names):
            raise InputError(f"symbolic parameters must be distinct, got {list(symbolic)}")
        fixed = [n for n in self.parameter_names if n.split(".")[0] == "atmosphere"]
        if fixed:
            raise InputError(
                f"symbolic parameters {fixed}: the atmosphere's numbers are built into the model "
                "and cannot be symbolic"
            )
        self.parameter_values = np.array(
            [parameter_value(params, n) for n in self.parameter_names], dtype=float
        )
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        wind = ca.SX.sym("wind", self.nw)
        ins, names = [x, u, wind], ["x", "u", "wind"]
        self._prm = params  # what the build reads: params, or a stand-in with symbols in it
        if self.parameter_names:
            p = ca.SX.sym("p", len(self.parameter_names))
            self._prm = _with_symbols(params, self.parameter_names, p)
            ins, names = ins + [p], names + ["p"]
        xdot, out = self._build(x, u, wind)
        self.f = ca.Function("dynamics", ins, [xdot], names, ["xdot"])
        self.outputs = ca.Function(
            "outputs", ins, [out[n] for n in self.output_names], names, list(self.output_names)
        )

    # ------------------------------------------------------------------ names and sizes
    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the state entries, in order (``layout.state``)."""
        return self.layout.state.names

    @property
    def control_names(self) -> tuple[str, ...]:
        """Names of the control entries, in order (``layout.control``)."""
        return self.layout.control.names

    @property
    def wind_names(self) -> tuple[str, ...]:
        """Names of the wind entries, in order (``layout.wind``)."""
        return self.layout.wind.names

    @property
    def nx(self) -> int:
        """Number of states."""
        return self.layout.state.size

    @property
    def nu(self) -> int:
        """Number of controls."""
        return self.layout.control.size

    @property
    def nw(self) -> int:
        """Number of wind inputs."""
        return self.layout.wind.size

    @cached_property
    def jacobians(self) -> ca.Function:
        """``linearization(x, u, wind) -> xdot, A, B, E``: ``f`` and its Jacobians
        ``A = ∂f/∂x``, ``B = ∂f/∂u``, ``E = ∂f/∂wind`` (CasADi's AD of :attr:`f`; built on first
        use)."""
        x, u, w = (ca.SX.sym(n, self.f.size1_in(i)) for i, n in enumerate(("x", "u", "wind")))
        xdot = self.f(x, u, w)
        return ca.Function(
            "linearization",
            [x, u, w],
            [xdot, ca.jacobian(xdot, x), ca.jacobian(xdot, u), ca.jacobian(xdot, w)],
            ["x", "u", "wind"],
            ["xdot", "A", "B", "E"],
        )

    def with_frozen_fuel(self) -> AirshipModel:
        """The same airship and term switches with the fuel frozen (``time_varying_mass=False``);
        ``self`` if it already is."""
        if not self.time_varying_mass:
            return self
        return self._variant(time_varying_mass=False)

    def with_symbolic(self, symbolic: Sequence[str]) -> AirshipModel:
        """The same airship and term switches with the parameters at the paths ``symbolic``
        left symbolic (see the ``symbolic`` parameter of the class; ``()``: the numeric
        model)."""
        return self._variant(symbolic=tuple(symbolic))

    def _variant(self, **changes) -> AirshipModel:
        """A model with this one's parameters and options, ``changes`` applied."""
        options = dict(
            time_varying_mass=self.time_varying_mass,
            with_gravity=self.with_gravity,
            with_aerodynamics=self.with_aerodynamics,
            with_added_mass=self.with_added_mass,
            hull_gradient=self.hull_gradient,
            symbolic=self.parameter_names,
        )
        return AirshipModel(self.params, **{**options, **changes})

    # ------------------------------------------------------------------ building blocks
    def _air_density(self, z):
        """The air density (kg/m^3) at the altitude ``-z`` (m): ``params.air_density`` itself (a
        number or the symbol of a symbolic model) with the constant atmosphere."""
        if self._prm.atmosphere.is_constant:
            return self._prm.air_density
        return self.atmosphere.density_at(-z)

    def _buoyancy_at_altitude(self, mt, rho_air):
        """Buoyancy (N) and lifting-gas mass (kg) at the air density ``rho_air`` by the envelope
        rule (docs/model.md, "Atmosphere"): the gas keeps its mass below the pressure height,
        where it fills the envelope (density ``rho_p``); above it the gas is valved and what stays
        fills the envelope at the ambient density."""
        prm = self._prm
        rho_p = float(self.atmosphere.density_at(prm.atmosphere.pressure_height))
        kept = ca.fmin(1.0, rho_air / rho_p)  # fraction of the gas kept (1 below the height)
        ratio = prm.buoyancy.gas_density / prm.air_density  # gas to air, same p and T
        gas_mass = ratio * prm.volume * rho_p * kept
        if prm.buoyancy.mode == "neutral":  # neutral below the pressure height (the paper's)
            return mt * prm.gravity * kept, gas_mass
        return (rho_air * prm.volume - gas_mass) * prm.gravity, gas_mass

    @property
    def altitude_range(self) -> tuple[float, float]:
        """Geometric altitudes ``-z`` (m) where the model's atmosphere is defined (all for the
        constant one); :meth:`check_state` and the simulator refuse to leave it."""
        return tuple(float(v) for v in self.atmosphere.altitude_range)  # type: ignore[return-value]

    def _gate(self, level):
        """``clip(level / dry_threshold, 0, 1)``: 1 away from an end, fading to 0 over the last
        ``dry_threshold`` kg (``level``: mass left before the end, kg)."""
        return ca.fmin(ca.fmax(level / self._prm.dry_threshold, 0.0), 1.0)

    def _fuel(self, m, controls):
        """Per-tank fuel rate ṁ_j (kg/s: burn and transfers), the engine ports (position, flow
        ṁ_l <= 0), the thrust forces (position, N in body axes) and the thrust each engine
        produces (N, 1 x engines)."""
        prm = self._prm
        T = self.layout.control.split(controls)
        gamma = T["gamma"]
        mdot_tank = [0] * prm.n_tanks
        ports, forces, produced = [], [], []
        for e in prm.engines:
            j = prm.tank_index(e.tank)
            thrust = e.share * T[e.thrust_input]
            if self.time_varying_mass:
                # An empty tank stops flowing and the engines it feeds fade out: thrust and flow
                # scale with m_j over the last `dry_threshold` kg, so fuel never goes negative.
                supply = self._gate(m[j])
                flow = -e.burn_rate * smooth_abs(thrust, prm.thrust_smoothing) * supply
                thrust = thrust * supply
                mdot_tank[j] = mdot_tank[j] + flow
                ports.append((_constant(e.position), flow))
            direction = (
                ca.vertcat(ca.cos(gamma), 0, ca.sin(gamma))
                if e.axis == "tilt"
                else ca.DM([0, 1, 0])
            )
            forces.append((_constant(e.position), thrust * direction))  # Eqs. (39)-(41)
            produced.append(thrust)
        for i, line in enumerate(prm.transfer_lines if self.time_varying_mass else ()):
            # fuel moved from one lump to the other: no port, no momentum leaves the airship. The
            # flow fades out as the tank it empties runs dry and as the one it fills gets full.
            a, b = prm.tank_index(line.from_tank), prm.tank_index(line.to_tank)
            room_a, room_b = (self._gate(prm.tanks[j].capacity - m[j]) for j in (a, b))
            q = T[family_name("pumps", i)]
            moved = (
                ca.fmax(q, 0) * self._gate(m[a]) * room_b
                + ca.fmin(q, 0) * self._gate(m[b]) * room_a
            )
            mdot_tank[a] = mdot_tank[a] - moved
            mdot_tank[b] = mdot_tank[b] + moved
        produced = ca.horzcat(*produced) if produced else ca.DM.zeros(1, 0)
        return mdot_tank, ports, forces, produced

    def _air(self, air, controls, rho):
        """Per-ballonet air rate (kg/s), the valve ports (position, rate <= 0; the air leaves with
        the body's velocity there) and the blower intakes (position, rate >= 0; the air comes in
        with the atmosphere's velocity)."""
        prm = self._prm
        T = self.layout.control.split(controls)
        rates, valves, intakes = [], [], []
        for b, bal in enumerate(prm.ballonets):
            if not self.time_varying_mass:
                rates.append(0)
                continue
            cap = bal.capacity(rho)  # the full ballonet's air at the ambient density
            blown = T[family_name("blowers", b)] * self._gate(cap - air[b])
            vented = -T[family_name("valves", b)] * self._gate(air[b])
            rates.append(blown + vented)
            valves.append((ca.DM(bal.center), vented))
            intakes.append((ca.DM(bal.center), blown))
        return rates, valves, intakes

    def _build(self, x, controls, wind):
        prm = self._prm
        k = prm.n_tanks
        lay = self.layout
        st, ctl = lay.state.split(x), lay.control.split(controls)
        phi, theta, psi = st["phi"], st["theta"], st["psi"]
        U, omega = x[lay.state.slice("velocity")], x[lay.state.slice("rates")]
        nb = prm.n_ballonets
        m = x[lay.state.slice("mass")]  # fuel masses, then ballonet air masses
        W, dW = wind[lay.wind.slice("velocity")], wind[lay.wind.slice("rate")]
        R = rotation_body_from_ned(phi, theta, psi)
        RW = R @ W
        V = U + RW  # ground velocity of the CV, body axes
        Vdot_wind = R @ dW - ca.cross(omega, RW)  # d/dt(R W) in body axes: V̇ = U̇ + this

        # --- lumped masses (fuel in the tanks, then air in the ballonets): masses, flows, CM
        # positions and their body-frame rates from the tank geometry (ballonet air: fixed CM)
        mdot_fuel, ports, thrusts, produced = self._fuel(m, controls)
        rho_air = self._air_density(st["z"])  # at the altitude -z (a float if constant)
        mdot_air, valves, intakes = self._air(m[k:], controls, rho_air)
        mdot = ca.vertcat(*mdot_fuel, *mdot_air)
        n = k + nb
        rho = [prm.tanks[j].fuel_cm(m[j]) for j in range(k)]
        rho += [ca.SX(ca.DM(bal.center)) for bal in prm.ballonets]
        rho_d = [ca.jtimes(rho[j], m, mdot) for j in range(n)]  # ρ̇_j = ∂ρ/∂m ṁ
        rho_dd = [ca.jtimes(rho_d[j], m, mdot) for j in range(n)]  # ρ̈_j = ∂ρ̇/∂m ṁ (controls held)

        # --- mass properties about the CV (Eqs. 16-17)
        M, c = prm.rigid_mass, _constant(prm.rigid_cm)
        I3 = ca.DM.eye(3)
        mt = M + ca.sum1(m)
        s = M * c
        J = ca.DM(prm.rigid_inertia)
        for j in range(n):
            s = s + m[j] * rho[j]
            J = J + m[j] * (ca.dot(rho[j], rho[j]) * I3 - rho[j] @ rho[j].T)

        # --- momenta about the CV and the known (acceleration-free) parts of their rates
        P = mt * V + ca.cross(omega, s)
        H = ca.cross(s, V) + J @ omega
        Pdot0 = mt * Vdot_wind
        Hdot0 = ca.cross(s, Vdot_wind)
        for j in range(n):
            P = P + m[j] * rho_d[j]
            H = H + m[j] * ca.cross(rho[j], rho_d[j])
            s_dot_j = mdot[j] * rho[j] + m[j] * rho_d[j]  # this tank's ṡ
            Jdot_j_omega = mdot[j] * (
                ca.dot(rho[j], rho[j]) * omega - rho[j] * ca.dot(rho[j], omega)
            ) + m[j] * (
                2 * ca.dot(rho[j], rho_d[j]) * omega
                - rho_d[j] * ca.dot(rho[j], omega)
                - rho[j] * ca.dot(rho_d[j], omega)
            )
            Pdot0 = (
                Pdot0
                + mdot[j] * V
                + ca.cross(omega, s_dot_j)
                + mdot[j] * rho_d[j]
                + m[j] * rho_dd[j]
            )
            Hdot0 = (
                Hdot0
                + ca.cross(s_dot_j, V)
                + Jdot_j_omega
                + mdot[j] * ca.cross(rho[j], rho_d[j])
                + m[j] * ca.cross(rho[j], rho_dd[j])
            )

        # --- external forces and moments about the CV, body axes
        F = ca.DM.zeros(3)
        Mo = ca.DM.zeros(3)
        for pos, force in thrusts:  # Eq. (41)
            F = F + force
            Mo = Mo + ca.cross(pos, force)
        if self.with_gravity:  # Eqs. (12), (19)
            g_b = R @ ca.DM([0, 0, prm.gravity])
            gas_mass = prm.buoyancy.gas_density * prm.volume  # the lifting gas (fixed volume)
            if prm.buoyancy.mode == "neutral":
                B = mt * prm.gravity
            else:
                B = (prm.air_density - prm.buoyancy.gas_density) * prm.volume * prm.gravity
            if not prm.atmosphere.is_constant:  # the envelope rule (docs/model.md, Atmosphere)
                B, gas_mass = self._buoyancy_at_altitude(mt, rho_air)
            buoy_b = -B * (R @ ca.DM([0, 0, 1]))
            F = F + mt * g_b + buoy_b
            Mo = Mo + ca.cross(s, g_b) + ca.cross(ca.DM(prm.buoyancy.center), buoy_b)
            if nb and prm.buoyancy.mode == "fixed_volume":
                # the lifting gas (mass rho_gas V, part of B) fills the envelope less the
                # ballonets' air: its CM moves away from them by `shift` (docs/model.md)
                c_b = ca.DM(prm.buoyancy.center)
                air_volume = ca.sum1(m[k:]) / rho_air
                shift = sum(
                    (m[k + b] / rho_air * (c_b - rho[k + b]) for b in range(nb)),
                    ca.DM.zeros(3),
                ) / (prm.volume - air_volume)
                Mo = Mo + gas_mass * ca.cross(shift, g_b)
        if self.with_aerodynamics:
            A0, M0 = aerodynamics(
                prm, st["u"], st["v"], st["w"], ctl["delta_e"], ctl["delta_r"], rho_air
            )
            if self.hull_gradient is not None:  # the wind gradient over the hull (docs/model.md)
                G = ca.reshape(wind[lay.wind.slice("gradient")], 3, 3).T  # row by row
                dA, dM = self.hull_gradient.loads(
                    lambda Uk: aerodynamics(
                        prm, *ca.vertsplit(Uk), ctl["delta_e"], ctl["delta_r"], rho_air
                    ),
                    U,
                    omega,
                    R @ G @ R.T,
                )
                A0, M0 = A0 + dA, M0 + dM
            F = F + A0
            Mo = Mo + M0
        # fuel and air leaving at the ports carry their momentum away (zero velocity relative to
        # the body there); air drawn in brings the momentum it had in the atmosphere (velocity W)
        for pos, flow in ports + valves:
            v_port = V + ca.cross(omega, pos)
            F = F + flow * v_port
            Mo = Mo + flow * ca.cross(pos, v_port)
        for pos, flow in intakes:
            F = F + flow * RW
            Mo = Mo + flow * ca.cross(pos, RW)

        # --- the 6x6 system  M6 [U̇; ω̇] = rhs   (equivalent to Eqs. 26, 28, 31-38)
        S = skew(s)
        M6 = ca.vertcat(ca.horzcat(mt * I3, -S), ca.horzcat(S, J))
        if self.with_added_mass:
            # the paper's acceleration reaction -rho A [U̇; ω̇] at the local density; no
            # rhȯ A [U; ω] term (docs/model.md, "Atmosphere": the density rate)
            M6 = M6 + rho_air * _constant(prm.added_mass.matrix6())
        rhs = ca.vertcat(
            F - ca.cross(omega, P) - Pdot0, Mo - ca.cross(omega, H) - ca.cross(V, P) - Hdot0
        )
        acc = _solve_block_symmetric(ca.sparsify(M6), rhs)

        pos_dot = R.T @ U + W  # Eq. (6)
        att_dot = euler_rates(phi, theta, st["p"], st["q"], st["r"])
        mass_dot = mdot if self.time_varying_mass else ca.DM.zeros(n)
        xdot = lay.state.compose(
            {
                "position": pos_dot,
                "attitude": att_dot,
                "velocity": acc[0:3],
                "rates": acc[3:6],
                "mass": mass_dot,
            }
        )

        airspeed, alpha, beta, _ = flow_angles(st["u"], st["v"], st["w"])
        out = {
            "airspeed": airspeed,
            "alpha": alpha,
            "beta": beta,
            "altitude": -st["z"],
            "total_mass": mt,
            "cm": s / mt,
            "inertia": J,
            "fuel_cm": ca.horzcat(*rho[:k]),
            "fuel_cm_dot": ca.horzcat(*rho_d[:k]),
            "fuel_cm_ddot": ca.horzcat(*rho_dd[:k]),
            "fuel_flow": mass_dot[:k].T,
            "thrust": produced,
            "air_flow": mass_dot[k:].T,
            "air_density": rho_air,
        }
        return xdot, out

    # ------------------------------------------------------------------ conveniences
    def index(self, name: str) -> int:
        """Index in the state vector of the state called ``name`` (one of :attr:`state_names`);
        :class:`~airship_casadi.errors.StateError` if there is none."""
        return self.layout.state.index(name)

    def hover_state(
        self,
        altitude: float = 20.0,
        fuel: Sequence[float] | None = None,
        air: Sequence[float] | None = None,
    ) -> np.ndarray:
        """Level hover at rest: state with ``altitude`` (m, ``z = -altitude``) and zero attitude and
        rates.

        ``fuel``: fuel mass per tank (kg), default the nominal ``params.nominal_fuel()``; ``air``:
        air mass per ballonet (kg), default ``params.nominal_air()``. Returns the validated state
        vector (``nx``,)."""
        x = self.layout.state.vector(z=-float(altitude))
        fuel = self.params.nominal_fuel() if fuel is None else np.asarray(fuel, dtype=float)
        air = self.params.nominal_air() if air is None else np.asarray(air, dtype=float)
        x[self.layout.state.slice("fuel")] = fuel
        x[self.layout.state.indices("air")] = air
        return self.check_state(x)

    def check_state(self, x) -> np.ndarray:
        """Validate a state vector ``x``: length, finiteness, the altitude ``-z`` within the
        atmosphere's range, fuel and ballonet air within [0, capacity], ``|theta| < 90°``.

        Returns ``x`` as a flat float array; raises :class:`~airship_casadi.errors.StateError`
        naming the entry otherwise.

        Masses may overshoot the bounds by ``FUEL_ROUNDOFF`` kg (integration round-off near an
        empty or full tank or ballonet); the model treats a negative mass as empty."""
        lay = self.layout.state
        x = lay.check(x)
        theta = x[lay.index("theta")]
        if abs(theta) >= np.pi / 2:
            raise StateError(
                f"theta must lie in (-pi/2, pi/2) rad (ZYX Euler singularity), got {theta}"
            )
        lo, hi = self.altitude_range
        altitude = -x[lay.index("z")]
        if not lo <= altitude <= hi:
            raise StateError(
                f"altitude -z = {altitude:g} m is outside the atmosphere's range [{lo:g}, {hi:g}] m"
            )
        bounds = self.params.channel_bounds()
        for name in lay.group("mass"):
            mj, (lo, hi) = x[lay.index(name)], bounds[name]
            if not (lo - FUEL_ROUNDOFF <= mj <= hi + FUEL_ROUNDOFF):
                raise StateError(f"{name} must lie in [{lo:g}, {hi:.6g}] kg, got {mj}")
        return x

    def check_control(self, u) -> np.ndarray:
        """Validate a control vector ``u`` (``control_names``; N, rad, kg/s): length, finiteness,
        and the mass flows within their ranges (``params.channel_bounds()``). Returns it as a
        flat float array; :class:`~airship_casadi.errors.InputError` otherwise."""
        lay = self.layout.control
        u = lay.check(u)
        bounds = self.params.channel_bounds()
        for name in lay.group("flows"):
            (lo, hi), v = bounds[name], u[lay.index(name)]
            slack = FLOW_ROUNDOFF * (1.0 + max(abs(lo), abs(hi)))
            if not lo - slack <= v <= hi + slack:
                raise InputError(f"control {name} must lie in [{lo:g}, {hi:g}] kg/s, got {v}")
        return u

    def check_wind(self, wind) -> np.ndarray:
        """Validate a wind vector ``wind = [Wx, Wy, Wz, dWx, dWy, dWz]`` (NED, m/s and m/s^2);
        ``None`` means calm. Returns a flat float array; :class:`~airship_casadi.errors.InputError`
        otherwise."""
        return self.layout.wind.zeros() if wind is None else self.layout.wind.check(wind)

    def xdot(self, x, u, wind=None) -> np.ndarray:
        """Evaluate the dynamics at one point after validating the inputs (NumPy in, NumPy out).

        Parameters
        ----------
        x : array_like
            State (:attr:`state_names`; SI, rad).
        u : array_like
            Controls (:attr:`control_names`; N, rad).
        wind : array_like, optional
            ``[Wx, Wy, Wz, dWx, dWy, dWz]`` (NED; m/s, m/s^2); ``None``: calm.

        Returns
        -------
        numpy.ndarray
            ``xdot``, shape ``(nx,)``.
        """
        args = (self.check_state(x), self.check_control(u), self.check_wind(wind))
        return np.asarray(self.f(*args, *self._nominal())).ravel()

    def derived(self, x, u, wind=None) -> dict[str, np.ndarray]:
        """Derived outputs at one point, by name (:attr:`output_names`: airspeed, alpha, beta,
        altitude, total_mass, cm, inertia, fuel_cm, fuel_cm_dot, fuel_cm_ddot, fuel_flow, with
        ballonets air_flow; SI units, rad, body axes).

        ``x``, ``u`` and ``wind`` as in :meth:`xdot`. Returns ``{name: numpy array}``."""
        args = (self.check_state(x), self.check_control(u), self.check_wind(wind))
        res = dict(zip(self.output_names, self.outputs(*args, *self._nominal())))
        return {n: np.asarray(res[n]).squeeze() for n in self.output_names}

    def _nominal(self) -> tuple:
        """The fourth input of :attr:`f` and :attr:`outputs` at ``params`` (none if numeric)."""
        return (self.parameter_values,) if self.parameter_names else ()

    def controls(self, **values: float) -> np.ndarray:
        """A control vector from keyword values (others zero), e.g. ``controls(T_main=20)``;
        an unknown name raises :class:`~airship_casadi.errors.InputError`."""
        return self.check_control(self.layout.control.vector(values))
