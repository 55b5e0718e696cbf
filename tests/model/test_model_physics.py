"""Physics of AirshipModel: conservation laws, limiting cases, symmetry, force terms, AD vs FD."""

import dataclasses

import casadi as ca
import numpy as np
import pytest
from reference_physics import (
    burn,
    cross,
    kinetic_energy,
    momenta_inertial,
    r_ib,
    rigid_mass_matrix,
)
from scipy.integrate import solve_ivp

from airship_casadi import AirshipModel, AirshipParams, InputError, StateError
from airship_casadi.layout import CONTROL_LAYOUT, WIND_LAYOUT, state_layout
from airship_casadi.model import smooth_abs

RNG = np.random.default_rng(20090105)
#: The rigid-body states and the entries of xdot that are the body accelerations u' v' w' p' q' r'.
RIGID = state_layout(1).slice("rigid")
ACC = state_layout(1).indices("velocity", "rates")


def random_state(model, rng=RNG, speed=3.0, rate=0.3, fuel=None):
    lay = model.layout.state
    x = np.zeros(model.nx)
    x[lay.slice("position")] = rng.normal(0, 50, 3)
    x[lay.slice("attitude")] = rng.uniform(-0.5, 0.5, 3)
    x[lay.slice("velocity")] = rng.normal(0, speed, 3)
    x[lay.slice("rates")] = rng.normal(0, rate, 3)
    x[lay.slice("fuel")] = model.params.capacities() * (
        rng.uniform(0.2, 0.9, model.params.n_tanks) if fuel is None else fuel
    )
    return x


def integrate(model, x0, u, t_end, wind=lambda t: np.zeros(6), extra=None, n_extra=0):
    """Tight DOP853 integration of model.f with optional extra integrands extra(t, x) -> array."""
    f = model.f

    def rhs(t, y):
        x = y[: model.nx]
        xd = np.asarray(f(x, u, wind(t))).ravel()
        return np.concatenate([xd, extra(t, x) if extra else []])

    y0 = np.concatenate([x0, np.zeros(n_extra)])
    sol = solve_ivp(
        rhs, (0, t_end), y0, method="DOP853", rtol=1e-11, atol=1e-11, dense_output=False
    )
    assert sol.success, sol.message
    return sol


def free_space(params, **kw):
    return AirshipModel(
        params, with_gravity=False, with_aerodynamics=False, with_added_mass=False, **kw
    )


# --------------------------------------------------------------------------- conservation laws
@pytest.mark.parametrize("with_wind", [False, True])
def test_frozen_free_space_conserves_energy_and_momenta(with_wind):
    """No forces, frozen fuel: kinetic energy, linear and angular momentum (NED) are constant.

    With a time-varying wind and no aerodynamics the motion relative to the ground must not
    feel the wind at all, which pins the wind and wind-derivative terms.
    """
    params = AirshipParams.as500()
    model = free_space(params, time_varying_mass=False)
    x0 = random_state(model)
    W0, dW = np.array([3.0, -2.0, 0.5]), np.array([0.05, 0.02, -0.01])
    wind = (lambda t: np.concatenate([W0 + dW * t, dW])) if with_wind else (lambda t: np.zeros(6))
    sol = integrate(model, x0, np.zeros(5), 40.0, wind)  # a few turns of the tumble
    xs = sol.y[: model.nx]
    for i in (0, xs.shape[1] // 2, -1):
        Wi = wind(sol.t[i])[WIND_LAYOUT.slice("velocity")]
        ke = kinetic_energy(params, xs[:, i], Wi)
        p, h = momenta_inertial(params, xs[:, i], Wi)
        if i == 0:
            ke0, p0, h0 = ke, p, h
        assert ke == pytest.approx(ke0, rel=1e-8)
        np.testing.assert_allclose(p, p0, rtol=0, atol=1e-8 * np.linalg.norm(p0))
        np.testing.assert_allclose(h, h0, rtol=0, atol=1e-8 * np.linalg.norm(h0))
    assert np.ptp(xs[model.layout.state.slice("rates")], axis=1).max() > 1e-3  # it really tumbles


@pytest.mark.parametrize("dry_threshold", [1e-4, 1.5])
def test_burning_free_space_momentum_balance(dry_threshold):
    """Fuel burning fast: change of momentum of airship + remaining fuel equals the thrust impulse
    minus the momentum carried away by the ejected fuel (linear and angular, NED, about the origin).

    With a large ``dry_threshold`` the whole run is in the tank's fade-out zone, where the flow
    varies with time, so the fuel CM's second rate (rho_ddot) is non-zero and pinned as well."""
    base = AirshipParams.as500()
    engines = tuple(dataclasses.replace(e, burn_rate=2e-3) for e in base.engines)
    params = base.replace(engines=engines, dry_threshold=dry_threshold)
    model = free_space(params)
    lay = model.layout.state
    T_main, T_tail, gamma = 20.0, -5.0, 0.3
    u = model.controls(T_main=T_main, T_tail=T_tail, gamma=gamma)
    engines = [
        (
            np.array(params.engines[0].position),
            T_main * np.array([np.cos(gamma), 0, np.sin(gamma)]),
            burn(2e-3, T_main),
        ),
        (
            np.array(params.engines[1].position),
            T_tail * np.array([0.0, 1.0, 0.0]),
            burn(2e-3, T_tail),
        ),
    ]

    def extra(t, x):
        part = model.layout.state.split(x)
        R = r_ib(part["phi"], part["theta"], part["psi"])
        r_o, V, w = (x[lay.slice(g)] for g in ("position", "velocity", "rates"))
        supply = min(max(part["m_fuel_1"] / dry_threshold, 0.0), 1.0)
        out = np.zeros(12)  # d/dt [ejected p, ejected h, impulse, angular impulse]
        for pos, F_full, mu_full in engines:
            F, mu = supply * F_full, supply * mu_full
            r_e = r_o + R @ pos
            v_e = R @ (V + cross(w, pos))
            out[0:3] += mu * v_e
            out[3:6] += mu * cross(r_e, v_e)
            out[6:9] += R @ F
            out[9:12] += cross(r_e, R @ F)
        return out

    x0 = random_state(model, fuel=np.array([1.0]))
    t_end = 15.0  # 0.75 kg of the 1.97 kg burnt (below 1.5 kg for the last 5.6 s)
    sol = integrate(model, x0, u, t_end, extra=extra, n_extra=12)
    x_end, aux = sol.y[: model.nx, -1], sol.y[model.nx :, -1]
    fuel = model.index("m_fuel_1")
    if dry_threshold < x_end[fuel]:
        assert x0[fuel] - x_end[fuel] == pytest.approx(
            t_end * (burn(2e-3, T_main) + burn(2e-3, T_tail)), rel=1e-9
        )
    else:
        assert (
            abs(np.asarray(model.outputs(x_end, u, np.zeros(6))[9])[2, 0]) > 1e-6
        )  # rho_ddot active

    def mdot(x):
        return np.asarray(model.outputs(x, u, np.zeros(6))[10]).ravel()

    p0, h0 = momenta_inertial(params, x0, mdot=mdot(x0))
    p1, h1 = momenta_inertial(params, x_end, mdot=mdot(x_end))
    np.testing.assert_allclose(p1 + aux[0:3] - p0, aux[6:9], rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(h1 + aux[3:6] - h0, aux[9:12], rtol=1e-8, atol=1e-7)
    # the ejected fuel's momentum is a sizeable part of the balance, so the test can see it
    assert np.linalg.norm(aux[0:3]) > 0.1 * np.linalg.norm(aux[6:9] - (p1 - p0)) + 1.0


# --------------------------------------------------------------------------- limiting cases
def test_frozen_model_equals_time_varying_model_without_fuel_flow(airship):
    params = AirshipParams.as500()
    tvm, frozen = airship(params), airship(params, time_varying_mass=False)
    for _ in range(20):
        x = random_state(tvm)
        u = np.array([0.0, 0.0, RNG.uniform(-1, 1), RNG.uniform(-0.3, 0.3), RNG.uniform(-0.3, 0.3)])
        wind = RNG.normal(0, 2, 6)
        np.testing.assert_allclose(
            tvm.xdot(x, u, wind), frozen.xdot(x, u, wind), rtol=1e-12, atol=1e-12
        )
    # and with thrust they differ (the mass-rate terms are there)
    x, u = random_state(tvm), np.array([20.0, 3.0, 0.2, 0, 0])
    assert np.abs(tvm.xdot(x, u)[RIGID] - frozen.xdot(x, u)[RIGID]).max() > 1e-7


def test_hover_is_an_equilibrium_and_gravity_restores(airship):
    params = AirshipParams.as500()
    model = airship(params, time_varying_mass=False)
    x = model.hover_state()
    np.testing.assert_allclose(model.xdot(x, np.zeros(5)), 0.0, atol=1e-14)
    # nose up -> restoring nose-down pitch acceleration; right roll -> restoring roll
    # (pendulum, Eq. 20)
    xp = x.copy()
    xp[model.index("theta")] = 0.1
    xr = x.copy()
    xr[model.index("phi")] = 0.1
    assert model.xdot(xp, np.zeros(5))[model.index("q")] < 0
    assert model.xdot(xr, np.zeros(5))[model.index("p")] < 0


def test_fixed_volume_buoyancy():
    base = AirshipParams.as500()
    params = base.replace(
        buoyancy=dataclasses.replace(base.buoyancy, mode="fixed_volume", gas_density=0.1786)
    )
    model = AirshipModel(
        params, with_aerodynamics=False, with_added_mass=False, time_varying_mass=False
    )
    x = model.hover_state()
    mt = params.rigid_mass + params.tanks[0].fuel
    B = (params.air_density - 0.1786) * params.volume * params.gravity
    # at hover the net vertical force accelerates the CV: solve M6 acc = [F; M]
    M6, _, s, _ = rigid_mass_matrix(params, params.nominal_fuel())
    F = np.array([0, 0, mt * params.gravity - B])
    rhs = np.concatenate([F, np.cross(s, [0, 0, params.gravity])])
    np.testing.assert_allclose(
        model.xdot(x, np.zeros(5))[ACC], np.linalg.solve(M6, rhs), atol=1e-12
    )
    assert model.xdot(x, np.zeros(5))[model.index("w")] > 0  # heavier than air: sinks


def test_thrust_and_added_mass_terms_from_rest(airship):
    """At rest without gravity/aero: (M_rb + rho K) [u', w'] = [F; r x F] (Eqs. 21, 25, 27, 30, 40,
    41)."""
    params = AirshipParams.as500()
    u = np.array([20.0, 4.0, 0.4, 0.0, 0.0])
    F_main = 20.0 * np.array([np.cos(0.4), 0, np.sin(0.4)])
    F_tail = np.array([0.0, 4.0, 0.0])
    F = F_main + F_tail
    Mo = np.cross(params.engines[0].position, F_main) + np.cross(params.engines[1].position, F_tail)
    M6, *_ = rigid_mass_matrix(params, params.nominal_fuel())
    K = params.air_density * params.added_mass.matrix6()
    for added, mass in ((False, M6), (True, M6 + K)):
        model = airship(
            params,
            with_gravity=False,
            with_aerodynamics=False,
            with_added_mass=added,
            time_varying_mass=False,
        )
        acc = model.xdot(model.hover_state(), u)[ACC]
        np.testing.assert_allclose(mass @ acc, np.concatenate([F, Mo]), rtol=1e-12, atol=1e-12)


def test_aerodynamic_force_and_moment_eqs_22_29(airship):
    params = AirshipParams.as500()
    model = airship(params, with_gravity=False, with_added_mass=False, time_varying_mass=False)
    a, b, Va, de, dr = 0.12, -0.07, 15.0, 0.1, -0.05
    # body velocity with alpha = atan(w/u), beta = atan(v cos(alpha)/u) (Eq. 24)
    uu = Va * np.cos(a) * np.cos(b)
    x = model.hover_state()
    x[model.layout.state.slice("velocity")] = [uu, Va * np.sin(b), uu * np.tan(a)]
    out = model.derived(x, np.zeros(5))
    assert (
        out["alpha"] == pytest.approx(a)
        and out["beta"] == pytest.approx(b)
        and out["airspeed"] == pytest.approx(Va)
    )
    c, qbar = params.aero, 0.5 * params.air_density * Va**2
    A0 = qbar * np.array(
        [
            c.CX1 * np.cos(a) ** 2 * np.cos(b) ** 2 + c.CX2 * np.sin(2 * a) * np.sin(a / 2),
            c.CY1 * np.cos(b / 2) * np.sin(2 * b)
            + c.CY2 * np.sin(2 * b)
            + c.CY3 * np.sin(b) * abs(np.sin(b))
            + 2 * c.CY4 * dr,
            c.CZ1 * np.cos(a / 2) * np.sin(2 * a)
            + c.CZ2 * np.sin(2 * a)
            + c.CZ3 * np.sin(a) * abs(np.sin(a))
            + 2 * c.CZ4 * de,
        ]
    )
    M0 = qbar * np.array(
        [
            c.CL2 * np.sin(b) * abs(np.sin(b)),
            c.CM1 * np.cos(a / 2) * np.sin(2 * a)
            + c.CM2 * np.sin(2 * a)
            + c.CM3 * np.sin(a) * abs(np.sin(a))
            + 2 * c.CM4 * de,
            c.CN1 * np.cos(b / 2) * np.sin(2 * b)
            + c.CN2 * np.sin(2 * b)
            + c.CN3 * np.sin(b) * abs(np.sin(b))
            + 2 * c.CN4 * dr,
        ]
    )
    M6, *_ = rigid_mass_matrix(params, params.nominal_fuel())
    acc = model.xdot(x, model.controls(delta_e=de, delta_r=dr))[ACC]
    np.testing.assert_allclose(M6 @ acc, np.concatenate([A0, M0]), rtol=1e-10, atol=1e-10)
    assert A0[2] < 0 and A0[0] < 0  # lift is up (-z) for alpha > 0; drag opposes u


# --------------------------------------------------------------------------- fuel
def test_fuel_flow_and_endurance(airship):
    params = AirshipParams.as500()
    model = airship(params)
    x = model.hover_state()
    flow = model.derived(x, model.controls(T_main=20.0))["fuel_flow"]
    assert flow == pytest.approx(-burn(9.563e-6, 20.0), rel=1e-12)
    assert params.tanks[0].capacity / -flow == pytest.approx(10300, rel=1e-3)  # paper Sec. VI.A
    # both engines draw on the tank, and reverse thrust burns fuel too
    f2 = model.derived(x, model.controls(T_main=-20.0, T_tail=10.0))["fuel_flow"]
    assert f2 == pytest.approx(flow * 1.5, rel=1e-12)
    assert model.derived(x, np.zeros(5))["fuel_flow"] == 0.0


def test_burn_is_exactly_proportional_to_thrust_where_engines_run():
    """The fuel flow is b |T| with no bias for |T| >= 0.5 N (a smooth magnitude such as
    sqrt(T² + eps²) − eps would burn eps/|T| less: 2e-2 at 0.5 N for eps = 1e-2 N), for either
    engine and sign, and for a larger smoothing width as long as it stays below |T|."""
    for delta in (1e-2, 0.5):
        params = AirshipParams.as500().replace(thrust_smoothing=delta)
        model = AirshipModel(params)
        x = model.hover_state()
        b = [e.burn_rate for e in params.engines]
        for T in np.r_[0.5, np.geomspace(0.5, 200.0, 25), 1e4] * RNG.choice([-1, 1], 27):
            main = -model.derived(x, model.controls(T_main=T))["fuel_flow"]
            tail = -model.derived(x, model.controls(T_tail=T))["fuel_flow"]
            assert main == pytest.approx(burn(b[0], T), rel=1e-9, abs=0)
            assert tail == pytest.approx(burn(b[1], T), rel=1e-9, abs=0)


def test_smoothed_magnitude_is_even_monotone_and_c2_at_its_joint():
    """Inside |T| < delta the rounding is 0 at 0, even, below |T|, increasing in |T| and joins
    |T| at ±delta with equal value, slope and curvature (one-sided, from CasADi's derivatives)."""
    delta = 0.3
    t = ca.SX.sym("t")
    p = smooth_abs(t, delta)
    dp = ca.jacobian(p, t)
    fn = ca.Function("p", [t], [p, dp, ca.jacobian(dp, t)])
    half = np.linspace(0.0, 1.5, 1501)[1:] * delta
    s = np.r_[-half[::-1], 0.0, half]
    v, d1, d2 = (np.asarray(a).ravel() for a in fn.map(s.size)(s))
    assert v[s.size // 2] == 0.0 and d1[s.size // 2] == 0.0
    np.testing.assert_array_equal(v, v[::-1])
    assert np.all(v <= np.abs(s) + 1e-15)
    assert np.all(np.sign(s) * d1 >= 0) and np.all(np.diff(v[s.size // 2 :]) > 0)
    outside = np.abs(s) >= delta
    np.testing.assert_array_equal(v[outside], np.abs(s[outside]))
    assert np.all(d2[outside] == 0.0) and np.abs(d2).max() == pytest.approx(3.75 / delta)
    for edge in (-delta, delta):
        for side in (-1e-9, 1e-9):
            val, slope, curv = (float(a) for a in fn(edge + side))
            assert val == pytest.approx(abs(edge), abs=2e-9)
            assert slope == pytest.approx(np.sign(edge), abs=1e-7)
            assert curv == pytest.approx(0.0, abs=1e-6)


def test_fuel_cm_rates_follow_the_geometry(airship):
    params = AirshipParams.as500()
    model = airship(params)
    x = model.hover_state(fuel=[1.0])
    u = model.controls(T_main=20.0)
    d = model.derived(x, u)
    area = 0.20 * 0.15
    np.testing.assert_allclose(
        d["fuel_cm"], [0.95, 0, params.tanks[0].floor_z - 0.5 * 1.0 / (720 * area)]
    )
    np.testing.assert_allclose(
        d["fuel_cm_dot"], [0, 0, -d["fuel_flow"] / (2 * 720 * area)], rtol=1e-12
    )
    np.testing.assert_allclose(d["fuel_cm_ddot"], 0.0, atol=1e-15)  # linear in m, constant flow
    assert d["total_mass"] == pytest.approx(19.375)


def test_empty_tank_stops_flow_and_thrust():
    base = AirshipParams.as500()
    params = base.replace(
        engines=tuple(dataclasses.replace(e, burn_rate=0.01) for e in base.engines)
    )
    model = AirshipModel(params, with_gravity=False, with_aerodynamics=False)
    x0 = model.hover_state(fuel=[0.1])
    u = model.controls(T_main=5.0)  # 0.05 kg/s: dry after 2 s
    X = ca.SX.sym("x", model.nx)
    integ = ca.integrator(
        "I",
        "cvodes",
        {"x": X, "ode": model.f(X, u, np.zeros(6))},
        0,
        np.linspace(0, 10, 11),
        {"abstol": 1e-12, "reltol": 1e-10},
    )
    xs = np.array(integ(x0=x0)["xf"]).T
    assert (
        xs[:, model.index("m_fuel_1")].min() >= -1e-9
    )  # exact solution stays > 0; the integrator may dip by its tolerance
    assert xs[-1, model.index("m_fuel_1")] < 1e-6
    # thrust gone: no more acceleration, no more flow
    np.testing.assert_allclose(model.xdot(xs[-1], u), model.xdot(xs[-1], np.zeros(5)), atol=1e-12)
    # a frozen model with an empty tank still has thrust (the paper's "No fuel" case)
    frozen = AirshipModel(
        params, with_gravity=False, with_aerodynamics=False, time_varying_mass=False
    )
    assert frozen.xdot(model.hover_state(fuel=[0.0]), u)[model.index("u")] > 0.1


# --------------------------------------------------------------------------- symmetry
def test_symmetric_flight_stays_symmetric(airship):
    params = AirshipParams.as500()
    model = airship(params)
    u = model.controls(T_main=20.0, delta_e=np.radians(5), gamma=0.1)
    sol = integrate(model, model.hover_state(), u, 200.0)
    lateral = [model.index(n) for n in ("y", "phi", "psi", "v", "p", "r")]
    assert np.abs(sol.y[lateral]).max() < 1e-12
    assert np.abs(sol.y[model.index("theta")]).max() > 0.1


def test_mirror_symmetry_of_lateral_motion(airship):
    """Reflecting y -> -y maps a trajectory onto its mirror: v, p, r, phi, psi, T_tail, delta_r
    change sign."""
    params = AirshipParams.as500()
    model = airship(params)
    x = random_state(model)
    u = np.array([20.0, 2.0, 0.1, 0.05, 0.08])
    wind = RNG.normal(0, 1, 6)
    flip_x = np.ones(model.nx)
    flip_x[model.layout.state.indices("lateral")] = -1
    flip_u = np.ones(model.nu)
    flip_u[CONTROL_LAYOUT.indices("lateral")] = -1
    flip_w = np.ones(model.nw)
    flip_w[WIND_LAYOUT.indices("lateral")] = -1
    np.testing.assert_allclose(
        model.xdot(flip_x * x, flip_u * u, flip_w * wind),
        flip_x * model.xdot(x, u, wind),
        rtol=1e-11,
        atol=1e-11,
    )


# --------------------------------------------------------------------------- derivatives
def _jacobians(model):
    X, U, W = ca.SX.sym("x", model.nx), ca.SX.sym("u", model.nu), ca.SX.sym("w", model.nw)
    f = model.f(X, U, W)
    return ca.Function("jacs", [X, U, W], [ca.jacobian(f, X), ca.jacobian(f, U), ca.jacobian(f, W)])


@pytest.mark.parametrize("tvm", [True, False])
def test_ad_jacobians_match_central_differences(airship, tvm):
    model = airship(AirshipParams.as500(), time_varying_mass=tvm)
    jac = _jacobians(model)
    for _ in range(5):
        x = random_state(model, speed=8.0)
        u = np.array(
            [
                RNG.uniform(5, 25),
                RNG.uniform(-3, 3),
                RNG.uniform(-0.5, 0.5),
                RNG.uniform(-0.3, 0.3),
                RNG.uniform(-0.3, 0.3),
            ]
        )
        wind = RNG.normal(0, 2, 6)
        A, B, E = (np.array(J) for J in jac(x, u, wind))
        for J, arg in ((A, 0), (B, 1), (E, 2)):
            args = [x, u, wind]
            base = args[arg]
            fd = np.zeros_like(J)
            for i in range(base.size):
                h = 1e-6 * max(1.0, abs(base[i]))
                plus, minus = [a.copy() for a in args], [a.copy() for a in args]
                plus[arg][i] += h
                minus[arg][i] -= h
                fd[:, i] = (
                    np.asarray(model.f(*plus)).ravel() - np.asarray(model.f(*minus)).ravel()
                ) / (2 * h)
            np.testing.assert_allclose(J, fd, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("tvm", [True, False])
def test_hover_values_and_jacobians_are_finite(airship, tvm):
    model = airship(AirshipParams.as500(), time_varying_mass=tvm)
    x = model.hover_state()
    for u in (np.zeros(5), model.controls(T_main=20.0, delta_e=0.1)):
        for wind in (np.zeros(6), np.array([0, 0, 0, 0.1, 0, 0])):
            assert np.all(np.isfinite(model.xdot(x, u, wind)))
            for J in _jacobians(model)(x, u, wind):
                assert np.all(np.isfinite(np.array(J)))


# --------------------------------------------------------------------------- interface
def test_names_and_outputs(airship):
    model = airship(AirshipParams.as500())
    assert model.state_names[-1] == "m_fuel_1" and model.nx == 13
    assert model.control_names == ("T_main", "T_tail", "gamma", "delta_e", "delta_r")
    assert model.wind_names == ("Wx", "Wy", "Wz", "dWx", "dWy", "dWz")
    assert (
        model.f.name() == "dynamics"
        and model.f.name_in() == ["x", "u", "wind"]
        and model.f.name_out() == ["xdot"]
    )
    assert list(model.outputs.name_out()) == list(model.output_names)
    x = random_state(model)
    d = model.derived(x, np.zeros(5))
    _M6, mt, s, J = rigid_mass_matrix(model.params, x[model.layout.state.slice("fuel")])
    assert d["total_mass"] == pytest.approx(mt)
    np.testing.assert_allclose(d["cm"], s / mt)
    np.testing.assert_allclose(d["inertia"], J)
    assert d["altitude"] == -x[model.index("z")]
    # batched evaluation gives the same as one-by-one
    points = np.stack([random_state(model) for _ in range(7)], axis=1)  # one column per point
    batch = np.array(model.f.map(7)(points, np.zeros(5), np.zeros(6)))
    np.testing.assert_allclose(batch[:, 3], model.xdot(points[:, 3], np.zeros(5)))


def test_bad_inputs_raise_clear_errors(airship):
    model = airship(AirshipParams.as500())
    x = model.hover_state()
    with pytest.raises(StateError, match="13 entries"):
        model.xdot(x[model.layout.state.indices("position", "phi", "theta")], np.zeros(5))
    bad = x.copy()
    bad[model.index("m_fuel_1")] = 3.0
    with pytest.raises(StateError, match=r"m_fuel_1 must lie in \[0, 1.97\] kg"):
        model.check_state(bad)
    bad = x.copy()
    bad[model.index("u")] = np.nan
    with pytest.raises(StateError, match=r"non-finite: \['u'\]"):
        model.check_state(bad)
    bad = x.copy()
    bad[model.index("theta")] = 2.0
    with pytest.raises(StateError, match="theta must lie in"):
        model.check_state(bad)
    with pytest.raises(InputError, match="unknown control"):
        model.controls(thrust=3)
    with pytest.raises(InputError, match="wind must have 6 entries"):
        model.xdot(x, np.zeros(5), np.zeros(3))
    with pytest.raises(TypeError):
        AirshipModel({"rigid_mass": 1})


@pytest.mark.parametrize("mode", ["neutral", "fixed_volume"])
def test_buoyancy_acts_at_its_centre(mode):
    """Buoyancy off the CV adds the moment rho_B x B (Eq. 19); at hover, level, full tank."""
    base = AirshipParams.as500()
    centre = np.array([0.3, -0.2, -0.1])
    params = base.replace(
        buoyancy=dataclasses.replace(base.buoyancy, mode=mode, center=tuple(centre))
    )
    model = AirshipModel(
        params, with_aerodynamics=False, with_added_mass=False, time_varying_mass=False
    )
    mt = params.rigid_mass + params.tanks[0].fuel
    B = (
        mt * params.gravity
        if mode == "neutral"
        else (params.air_density - params.buoyancy.gas_density) * params.volume * params.gravity
    )
    M6, _, s, _ = rigid_mass_matrix(params, params.nominal_fuel())
    g = np.array([0, 0, params.gravity])
    buoy = np.array([0, 0, -B])
    rhs = np.concatenate([mt * g + buoy, np.cross(s, g) + np.cross(centre, buoy)])
    acc = model.xdot(model.hover_state(), np.zeros(5))[ACC]
    np.testing.assert_allclose(M6 @ acc, rhs, rtol=1e-12, atol=1e-12)
    assert abs(acc[3]) > 1e-3 and abs(acc[4]) > 1e-3  # the offset really rolls and pitches it
