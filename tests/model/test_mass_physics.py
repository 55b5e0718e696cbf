"""Physics of the mass channels: fuel transfer lines and air ballonets (docs/model.md).

Every term is checked against an independent account written here from first principles: the
airship is a rigid part plus point masses (fuel at the tank's fuel CM, ballonet air at the
ballonet's centre); mass crossing the boundary carries the momentum it has there.
"""

import dataclasses

import numpy as np
import pytest
from reference_physics import cross, fuel_cm, fuel_cm_rate, r_ib
from scipy.integrate import solve_ivp

from airship_casadi import AirshipModel, AirshipParams, Ballonet
from airship_casadi.layout import system_layout

RNG = np.random.default_rng(14)


def free_space(params, **kw):
    return AirshipModel(
        params, with_gravity=False, with_aerodynamics=False, with_added_mass=False, **kw
    )


def two_tanks(max_flow=0.1, dry_threshold=1e-4, reversible=True):
    """The two-tank example with narrow, roomy tanks and a fast pump: every term is O(1)."""
    base = AirshipParams.example("as500_two_tanks")
    tanks = tuple(
        dataclasses.replace(t, capacity=2.0, footprint=(0.1, 0.08), fuel=0.985) for t in base.tanks
    )
    line = dataclasses.replace(base.transfer_lines[0], max_flow=max_flow, reversible=reversible)
    return base.replace(tanks=tanks, transfer_lines=(line,), dry_threshold=dry_threshold)


def ballonets(blower=0.2, valve=0.3, **changes):
    base = AirshipParams.example("as500_ballonets")
    bal = tuple(dataclasses.replace(b, blower_max=blower, valve_max=valve) for b in base.ballonets)
    return base.replace(ballonets=bal, **changes)


def lumps(params, x, mdot_fuel=None):
    """(mass, body position, body-frame velocity) of every lumped mass: fuel, then air."""
    lay = system_layout(params).state
    mdot_fuel = np.zeros(params.n_tanks) if mdot_fuel is None else mdot_fuel
    out = []
    for j, t in enumerate(params.tanks):
        m = x[lay.index(f"m_fuel_{j + 1}")]
        out.append((m, fuel_cm(t, m), fuel_cm_rate(t, mdot_fuel[j])))
    for b, bal in enumerate(params.ballonets):
        out.append((x[lay.index(f"m_air_{b + 1}")], np.array(bal.center), np.zeros(3)))
    return out


def momenta(params, x, wind_ned, mdot_fuel=None):
    """Total mass, first moment about the NED origin, linear momentum and angular momentum about
    the NED origin of the rigid part and the lumps (NED axes)."""
    lay = system_layout(params).state
    R = r_ib(*x[lay.slice("attitude")])
    r_o = x[lay.slice("position")]
    V = x[lay.slice("velocity")] + R.T @ wind_ned
    w = x[lay.slice("rates")]
    M, c, I_M = params.rigid_mass, np.array(params.rigid_cm), np.array(params.rigid_inertia)
    mass, first_b = M, M * c
    p_b = M * (V + cross(w, c))
    h_b = I_M @ w + M * cross(c, V)
    for m, rho, rho_d in lumps(params, x, mdot_fuel):
        v = V + cross(w, rho) + rho_d
        mass, first_b = mass + m, first_b + m * rho
        p_b, h_b = p_b + m * v, h_b + m * cross(rho, v)
    p = R @ p_b
    return mass, mass * r_o + R @ first_b, p, R @ h_b + cross(r_o, p)


def integrate(model, x0, u, t_end, wind, extra, n_extra):
    def rhs(t, y):
        x = y[: model.nx]
        xd = np.asarray(model.f(x, u, wind(t))).ravel()
        return np.concatenate([xd, extra(t, x)])

    sol = solve_ivp(
        rhs, (0, t_end), np.r_[x0, np.zeros(n_extra)], method="DOP853", rtol=1e-11, atol=1e-11
    )
    assert sol.success, sol.message
    return sol.y[: model.nx, -1], sol.y[model.nx :, -1]


def tumbling(model, rng=RNG):
    x = model.hover_state()
    lay = model.layout.state
    x[lay.slice("position")] = rng.normal(0, 50, 3)
    x[lay.slice("attitude")] = rng.uniform(-0.5, 0.5, 3)
    x[lay.slice("velocity")] = rng.normal(0, 3, 3)
    x[lay.slice("rates")] = rng.normal(0, 0.3, 3)
    return x


# --------------------------------------------------------------------------- fuel transfer
@pytest.mark.parametrize("dry_threshold", [1e-4, 0.6])
def test_transfer_keeps_momenta_and_moves_the_cm_as_the_masses_say(dry_threshold):
    """Free space, no thrust, a tumbling airship pumping fuel aft -> fore: the linear and angular
    momentum of airship + fuel stay constant; the fuel masses change by the pumped mass; the CM
    moves in the body as the masses say, and in space only by the pipe's neglected momentum,
    d(m r_cm)/dt = P + q (r_to - r_from) (docs/model.md).

    With a large ``dry_threshold`` the source tank is in its fade-out the whole run, so the flow
    varies with time and the fuel CM's second rate is pinned too."""
    params = two_tanks(dry_threshold=dry_threshold)
    model = free_space(params)
    lay = model.layout.state
    q = 0.05  # kg/s from "aft" (tank 2) to "fore" (tank 1)
    u = model.controls(pump_1=q)
    fore, aft = params.tank_index("fore"), params.tank_index("aft")
    x0 = tumbling(model)
    wind = lambda t: np.zeros(6)  # noqa: E731

    def flows(x):
        return np.asarray(model.outputs(x=x, u=u, wind=np.zeros(6))["fuel_flow"]).ravel()

    def extra(t, x):
        R = r_ib(*x[lay.slice("attitude")])
        moved = flows(x)[fore]
        (_, r_fore, _), (_, r_aft, _) = lumps(params, x)[fore], lumps(params, x)[aft]
        return moved * (R @ (r_fore - r_aft))

    t_end = 12.0
    x1, pipe = integrate(model, x0, u, t_end, wind, extra, 3)
    m0, first0, p0, h0 = momenta(params, x0, np.zeros(3), flows(x0))
    m1, first1, p1, h1 = momenta(params, x1, np.zeros(3), flows(x1))
    np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-9 * np.linalg.norm(p0))
    np.testing.assert_allclose(h1, h0, rtol=0, atol=1e-9 * np.linalg.norm(h0))
    assert m1 == pytest.approx(m0, rel=1e-12)
    np.testing.assert_allclose(first1 - first0, p0 * t_end + pipe, rtol=1e-8, atol=1e-9)
    fuel = lay.slice("fuel")
    if dry_threshold < 0.1:
        np.testing.assert_allclose(x1[fuel] - x0[fuel], [q * t_end, -q * t_end], rtol=1e-9)
    else:
        assert 0 < x1[lay.index("m_fuel_1")] - x0[lay.index("m_fuel_1")] < q * t_end
        assert abs(model.derived(x1, u)["fuel_cm_ddot"][2, aft]) > 1e-6
    # the CM the model reports is the masses' CM, and it moved forward by the pumped fuel
    out0, out1 = model.derived(x0, u), model.derived(x1, u)
    for x, out in ((x0, out0), (x1, out1)):
        mass = params.rigid_mass + sum(m for m, _, _ in lumps(params, x))
        cm = params.rigid_mass * np.array(params.rigid_cm) + sum(
            m * r for m, r, _ in lumps(params, x)
        )
        np.testing.assert_allclose(out["cm"], cm / mass, rtol=1e-12, atol=1e-14)
        assert out["total_mass"] == pytest.approx(mass, rel=1e-14)
    assert out1["cm"][0] - out0["cm"][0] > 0.02  # a visible forward shift
    assert np.linalg.norm(pipe) > 1e-3 * np.linalg.norm(first1 - first0 - p0 * t_end) + 0.1


def test_transfer_is_reversible_and_signed(airship):
    """A negative pump flow moves fuel back (to -> from); a one-way pump is refused it."""
    model = airship(two_tanks())
    x = model.hover_state()
    fwd = model.derived(x, model.controls(pump_1=0.02))["fuel_flow"]
    back = model.derived(x, model.controls(pump_1=-0.02))["fuel_flow"]
    fore, aft = model.params.tank_index("fore"), model.params.tank_index("aft")
    assert fwd[fore] == pytest.approx(0.02) and fwd[aft] == pytest.approx(-0.02)
    np.testing.assert_allclose(back, -fwd)
    one_way = airship(two_tanks(reversible=False))
    with pytest.raises(ValueError, match=r"control pump_1 must lie in \[0, 0.1\] kg/s"):
        one_way.check_control(one_way.controls(pump_1=-0.02))
    with pytest.raises(ValueError, match=r"pump_1 must lie in \[-0.1, 0.1\] kg/s, got 0.2"):
        model.check_control(model.controls(pump_1=0.2))


def test_pump_stops_at_an_empty_source_and_a_full_destination():
    params = two_tanks()
    model = free_space(params)
    fore, aft = params.tank_index("fore"), params.tank_index("aft")
    lay = model.layout.state
    x = model.hover_state()
    for src, dst, q in ((aft, fore, 0.05), (fore, aft, -0.05)):  # forwards, then backwards
        u = model.controls(pump_1=q)
        empty = x.copy()
        empty[lay.index(f"m_fuel_{src + 1}")] = 0.0
        full = x.copy()
        full[lay.index(f"m_fuel_{dst + 1}")] = params.tanks[dst].capacity
        for state in (empty, full):
            np.testing.assert_allclose(model.derived(state, u)["fuel_flow"], 0.0, atol=1e-15)
            np.testing.assert_allclose(model.xdot(state, u), model.xdot(state, 0 * u), atol=1e-15)
        assert np.abs(model.derived(x, u)["fuel_flow"]).min() == pytest.approx(0.05)
    u = model.controls(pump_1=0.05)
    half = x.copy()
    half[lay.index(f"m_fuel_{aft + 1}")] = 0.5 * params.dry_threshold  # inside the fade-out
    assert model.derived(half, u)["fuel_flow"][fore] == pytest.approx(0.025)


def test_zero_pump_flow_is_the_airship_without_the_line(airship):
    """Frozen transfer: with the pump at zero the model is the same airship without the line,
    burning fuel or not, at random states."""
    params = two_tanks()
    without = params.replace(transfer_lines=())
    for tvm in (True, False):
        a, b = (
            airship(params, time_varying_mass=tvm),
            airship(without, time_varying_mass=tvm),
        )
        for _ in range(5):
            x = tumbling(a)
            x[a.layout.state.slice("fuel")] = RNG.uniform(0.1, 1.9, 2)
            u = a.controls(T_main=RNG.uniform(5, 20), gamma=0.2, delta_e=0.1)
            wind = RNG.normal(0, 1, 6)
            np.testing.assert_allclose(
                a.xdot(x, u, wind), b.xdot(x, u[: b.nu], wind), rtol=1e-13, atol=1e-13
            )
    # and the frozen model ignores the pump
    frozen = airship(params, time_varying_mass=False)
    x = frozen.hover_state()
    np.testing.assert_array_equal(
        frozen.xdot(x, frozen.controls(pump_1=0.05)), frozen.xdot(x, frozen.controls())
    )


# --------------------------------------------------------------------------- ballonets
@pytest.mark.parametrize("dry_threshold", [1e-4, 0.8])
def test_ballonet_intake_and_exhaust_momentum_balance(dry_threshold):
    """Free space in a moving atmosphere (a wind that also accelerates): the momentum of airship
    + air now inside, less that of the air taken in (it had the atmosphere's velocity W), plus
    that of the air let out (it left with the body's velocity at the ballonet) is constant —
    linear and angular about the NED origin. The fore ballonet blows, the aft one vents; with a
    large ``dry_threshold`` both run in their fade-outs (near full and near empty)."""
    params = ballonets(dry_threshold=dry_threshold)
    model = free_space(params)
    lay = model.layout.state
    W0, dW = np.array([4.0, -3.0, 1.0]), np.array([0.1, 0.05, -0.02])

    def wind(t):
        return np.r_[W0 + dW * t, dW]

    u = model.controls(blower_1=0.05, valve_2=0.06)
    x0 = tumbling(model)
    fore, aft = (np.array(b.center) for b in params.ballonets)

    def extra(t, x):
        R = r_ib(*x[lay.slice("attitude")])
        r_o = x[lay.slice("position")]
        V = x[lay.slice("velocity")] + R.T @ wind(t)[:3]
        w = x[lay.slice("rates")]
        rate_in, rate_out = np.asarray(model.outputs(x=x, u=u, wind=wind(t))["air_flow"]).ravel()
        r_in, r_out = r_o + R @ fore, r_o + R @ aft
        v_in, v_out = wind(t)[:3], R @ (V + cross(w, aft))
        assert rate_in >= 0 and rate_out <= 0
        return np.r_[
            rate_in * v_in,
            rate_in * cross(r_in, v_in),
            rate_out * v_out,
            rate_out * cross(r_out, v_out),
        ]

    t_end = 15.0
    x1, aux = integrate(model, x0, u, t_end, wind, extra, 12)
    _, _, p0, h0 = momenta(params, x0, wind(0)[:3])
    _, _, p1, h1 = momenta(params, x1, wind(t_end)[:3])
    taken_p, taken_h, left_p, left_h = aux[0:3], aux[3:6], aux[6:9], aux[9:12]
    np.testing.assert_allclose(p1 - p0, taken_p + left_p, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(h1 - h0, taken_h + left_h, rtol=1e-8, atol=1e-7)
    # both fluxes are a sizeable part of the balance
    assert min(np.linalg.norm(taken_p), np.linalg.norm(left_p)) > 0.5
    air = x1[lay.indices("air")] - x0[lay.indices("air")]
    if dry_threshold < 0.1:
        np.testing.assert_allclose(air, [0.05 * t_end, -0.06 * t_end], rtol=1e-9)
    else:
        assert 0 < air[0] < 0.05 * t_end and -0.06 * t_end < air[1] < 0


def test_ballonet_at_the_cv_limiting_cases():
    """Ballonet at the CV, CM at the CV, free space, no rotation: the blower picks up air at
    rest in the atmosphere, d(m V)/dt = mdot W, so the airspeed decays as U' = -mdot U / m; the
    valve's air leaves with the airship's velocity, so U' = 0; no flow, no acceleration."""
    base = AirshipParams.as500()
    params = base.replace(
        rigid_cm=(0.0, 0.0, 0.0),
        tanks=(dataclasses.replace(base.tanks[0], fuel=0.0),),
        ballonets=(
            Ballonet("centre", (0, 0, 0), volume=2.0, blower_max=0.5, valve_max=0.5, air=1.0),
        ),
    )
    model = free_space(params)
    lay = model.layout.state
    x = model.hover_state()
    x[lay.slice("velocity")] = [5.0, -1.0, 2.0]
    x[lay.slice("attitude")] = [0.1, 0.2, 0.3]
    wind = np.r_[3.0, 1.0, -0.5, 0.0, 0.0, 0.0]  # steady
    m = params.rigid_mass + 1.0
    acc = model.layout.state.slice("velocity")
    blow = model.xdot(x, model.controls(blower_1=0.2), wind)
    np.testing.assert_allclose(blow[acc], -0.2 * x[acc] / m, rtol=1e-12, atol=1e-15)
    assert blow[lay.index("m_air_1")] == pytest.approx(0.2)
    vent = model.xdot(x, model.controls(valve_1=0.3), wind)
    np.testing.assert_allclose(vent[acc], 0.0, atol=1e-15)
    assert vent[lay.index("m_air_1")] == pytest.approx(-0.3)
    np.testing.assert_allclose(model.xdot(x, model.controls(), wind)[acc], 0.0, atol=1e-15)


def _folded(params: AirshipParams, air) -> AirshipParams:
    """The same airship without ballonets, their air (``air`` kg each) part of the rigid body."""
    M, first, inertia = params.rigid_mass, params.rigid_mass * np.array(params.rigid_cm), None
    inertia = np.array(params.rigid_inertia)
    for b, a in zip(params.ballonets, air):
        r = np.array(b.center)
        M, first = M + a, first + a * r
        inertia = inertia + a * (r @ r * np.eye(3) - np.outer(r, r))
    return params.replace(
        ballonets=(),
        rigid_mass=M,
        rigid_cm=tuple(first / M),
        rigid_inertia=tuple(map(tuple, inertia)),
    )


@pytest.mark.parametrize("mode", ["neutral", "fixed_volume"])
def test_frozen_ballonets_are_a_heavier_rigid_airship(airship, mode):
    """Frozen flows: with blowers and valves at zero the burning model equals the frozen one, and
    both equal the constant-mass airship whose rigid part holds the ballonets' air (with
    fixed-volume buoyancy: ballonets at the centre of buoyancy, so that the lifting gas does not
    move)."""
    base = ballonets()
    if mode == "fixed_volume":
        c = (0.0, 0.0, 0.5)
        base = base.replace(
            buoyancy=dataclasses.replace(base.buoyancy, mode=mode, center=c),
            ballonets=tuple(dataclasses.replace(b, center=c) for b in base.ballonets),
        )
    tvm, frozen = airship(base), airship(base, time_varying_mass=False)
    for _ in range(5):
        air = RNG.uniform(0.0, 1.8, 2)
        folded = AirshipModel(_folded(base, air), time_varying_mass=False)
        x = tumbling(tvm)
        x[tvm.layout.state.indices("air")] = air
        u = tvm.controls(T_main=0.0, gamma=0.3, delta_e=0.1, delta_r=-0.1)
        wind = RNG.normal(0, 1, 6)
        xd = frozen.xdot(x, u, wind)
        np.testing.assert_allclose(tvm.xdot(x, u, wind), xd, rtol=1e-12, atol=1e-12)
        keep = [i for i, n in enumerate(tvm.state_names) if n in folded.state_names]
        np.testing.assert_allclose(
            xd[keep], folded.xdot(x[keep], u[: folded.nu], wind), rtol=1e-11, atol=1e-12
        )


@pytest.mark.parametrize("mode", ["neutral", "fixed_volume"])
def test_ballonet_air_weight_and_lifting_gas(mode):
    """At hover, level: with fixed-volume buoyancy the gross lift is unchanged and the ballonet
    air adds weight at the ballonets, while the lifting gas (mass rho_gas V) moves away from the
    ballonets' air; with neutral buoyancy only the mass distribution changes (Eqs. 12, 19)."""
    base = ballonets()
    params = base.replace(buoyancy=dataclasses.replace(base.buoyancy, mode=mode))
    model = AirshipModel(params, with_aerodynamics=False, with_added_mass=False)
    air = np.array([1.5, 0.2])
    x = model.hover_state(air=air)
    g = np.array([0.0, 0.0, params.gravity])
    rho = [np.array(b.center) for b in params.ballonets]
    lump = lumps(params, x)
    mt = params.rigid_mass + sum(m for m, _, _ in lump)
    s = params.rigid_mass * np.array(params.rigid_cm) + sum(m * r for m, r, _ in lump)
    if mode == "neutral":
        F, Mo = np.zeros(3), cross(s, g)  # B = weight, at the CV
    else:
        B = (params.air_density - params.buoyancy.gas_density) * params.volume * params.gravity
        F = mt * g - np.array([0, 0, B])
        vol = air / params.air_density
        gas = params.buoyancy.gas_density * params.volume
        shift = -sum(v * r for v, r in zip(vol, rho)) / (params.volume - vol.sum())
        Mo = cross(s, g) + gas * cross(shift, g)
        assert F[2] == pytest.approx((params.rigid_mass + 1.97 + air.sum()) * 9.81 - B)
    S = np.array([[0, -s[2], s[1]], [s[2], 0, -s[0]], [-s[1], s[0], 0]])
    J = np.array(params.rigid_inertia) + sum(
        m * (r @ r * np.eye(3) - np.outer(r, r)) for m, r, _ in lump
    )
    M6 = np.block([[mt * np.eye(3), -S], [S, J]])
    acc = model.xdot(x, model.controls())[model.layout.state.indices("velocity", "rates")]
    np.testing.assert_allclose(M6 @ acc, np.r_[F, Mo], rtol=1e-12, atol=1e-12)
    assert acc[4] < -1e-3  # more air in the fore ballonet: nose down


def test_blower_stops_at_full_and_valve_at_empty():
    params = ballonets()
    model = free_space(params)
    cap = params.air_capacities()
    x = model.hover_state(air=[cap[0], 0.0])
    u = model.controls(blower_1=0.1, valve_2=0.1, blower_2=0.0, valve_1=0.0)
    np.testing.assert_allclose(model.derived(x, u)["air_flow"], 0.0, atol=1e-15)
    np.testing.assert_allclose(model.xdot(x, u), model.xdot(x, 0 * u), atol=1e-15)
    with pytest.raises(ValueError, match=r"blower_1 must lie in \[0, 0.2\] kg/s"):
        model.check_control(model.controls(blower_1=-0.01))
    over = model.hover_state()
    over[model.index("m_air_1")] = 2.0
    with pytest.raises(ValueError, match=r"m_air_1 must lie in \[0, 1.8375\] kg"):
        model.check_state(over)
