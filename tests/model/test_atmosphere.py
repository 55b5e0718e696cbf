"""The atmosphere (airship_casadi/atmosphere.py) and what the model does with it (docs/model.md,
"Atmosphere"): the standard's numbers, tables refused by row, the envelope rule's buoyancy by
hand, the density-rate choice, the AD Jacobians of the new terms, and the constant atmosphere
leaving the paper's model exactly as it was."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest
from reference_physics import aero_loads, r_ib
from scipy.integrate import solve_ivp

from airship_casadi import AirshipModel, AirshipParams, simulate
from airship_casadi.atmosphere import (
    G0,
    ISA_LAYERS,
    R_AIR,
    AtmosphereSpec,
    StandardAtmosphere,
    TableAtmosphere,
    geometric_altitude,
    geopotential_altitude,
)
from airship_casadi.errors import ParameterError, StateError
from airship_casadi.params import Buoyancy
from airship_casadi.settings import IntegratorOptions
from airship_casadi.trim import Trimmer, TrimSpec

ISA = StandardAtmosphere()

#: U.S. Standard Atmosphere, 1976 (NOAA/NASA/USAF, U.S. Government Printing Office, 1976),
#: Table I, SI units, by *geometric* altitude Z: temperature (K, 3 decimals), pressure (Pa) and
#: density (kg/m^3) as printed, five significant figures. Identical to ISO 2533:1975 below 32 km
#: at this precision.
US1976_TABLE_I = (
    # Z (m), T (K), p (Pa), rho (kg/m^3)
    (0.0, 288.150, 1.01325e5, 1.2250e0),
    (1000.0, 281.651, 8.9876e4, 1.1117e0),
    (2000.0, 275.154, 7.9501e4, 1.0066e0),
    (3000.0, 268.659, 7.0121e4, 9.0925e-1),
    (5000.0, 255.676, 5.4048e4, 7.3643e-1),
    (10000.0, 223.252, 2.6500e4, 4.1351e-1),
    (11000.0, 216.774, 2.2700e4, 3.6480e-1),
    (15000.0, 216.650, 1.2112e4, 1.9475e-1),
    (20000.0, 216.650, 5.5293e3, 8.8910e-2),
)


def _half_unit(value: float, digits: int = 5) -> float:
    """Half a unit in the last of ``digits`` significant figures of ``value``."""
    return 0.5 * 10 ** (math.floor(math.log10(abs(value))) - digits + 1)


@pytest.mark.parametrize("row", US1976_TABLE_I, ids=lambda r: f"{r[0]:g}m")
def test_isa_is_the_standards_table(row):
    z, T, p, rho = row
    assert abs(ISA.temperature_at(z) - T) <= 0.0005 + 1e-9
    assert abs(ISA.pressure_at(z) - p) <= _half_unit(p) * (1 + 1e-9)
    assert abs(ISA.density_at(z) - rho) <= _half_unit(rho) * (1 + 1e-9)


def test_isa_layer_bases_and_speed_of_sound():
    """The layer bases of the U.S. Standard Atmosphere 1976 (its Table 4, by geopotential
    altitude: 22632.06 Pa at 11 km, 5474.889 Pa at 20 km, 868.0187 Pa at 32 km) are computed
    with the gas constant R*/M0 = 287.05307 J/(kg K); ISO 2533 defines R = 287.05287, which this
    module uses: the two standards differ by 1.1e-6 at 11 km, 2.1e-6 at 20 km and 3.4e-6 at
    32 km, a measure of what "identical" means between them."""
    for H, p, gap in (
        (11000.0, 22632.06, 1.2e-6),
        (20000.0, 5474.889, 2.2e-6),
        (32000.0, 868.0187, 3.5e-6),
    ):
        assert ISA.pressure(H) == pytest.approx(p, rel=gap)
        assert ISA.pressure(H) != pytest.approx(p, rel=1e-7)  # ISO's R, not US 1976's
    assert ISA.speed_of_sound(0.0) == pytest.approx(340.294, abs=5e-4)  # both standards
    assert ISA.speed_of_sound(11000.0) == pytest.approx(295.069, abs=5e-4)
    assert ISA.density(0.0) == pytest.approx(1.225, rel=1e-7)


@pytest.mark.parametrize("offset", [-20.0, 0.0, 15.0])
def test_isa_is_the_hydrostatic_equation_to_1e_9(offset):
    """dp/dH = -g0 p / (R T(H)) integrated numerically from 101325 Pa with the standard's
    temperature profile shifted by the day's offset: the closed forms hold to 1e-9 (the 1e-6
    target) over -2 km to 32 km, and the density is p / (R T)."""
    atm = StandardAtmosphere(offset)

    def T(H):  # the standard's profile: the last layer whose base is below H (the first below 0)
        H_b, T_b, L = [layer for layer in ISA_LAYERS if layer[0] <= max(H, 0.0)][-1]
        return T_b + offset + L * (H - H_b)

    grid = np.linspace(0.0, 32000.0, 65)
    for span in ((0.0, 32000.0), (0.0, -2000.0)):
        sol = solve_ivp(
            lambda H, lp: [-G0 / (R_AIR * T(H))],
            span,
            [math.log(101325.0)],
            rtol=1e-13,
            atol=1e-13,
            dense_output=True,
            max_step=250.0,
        )
        hs = grid if span[1] > 0 else np.linspace(0.0, -2000.0, 9)
        p_ref = np.exp(sol.sol(hs)[0])
        T_ref = np.array([T(h) for h in hs])
        np.testing.assert_allclose(atm.pressure(hs), p_ref, rtol=1e-9)
        np.testing.assert_allclose(atm.temperature(hs), T_ref, rtol=1e-14)
        np.testing.assert_allclose(atm.density(hs), p_ref / (R_AIR * T_ref), rtol=1e-9)
    if offset > 0:
        assert atm.density(5000.0) < ISA.density(5000.0)  # a hot day is thinner aloft
        assert atm.pressure(5000.0) > ISA.pressure(5000.0)  # ... and the pressure falls slower


def test_geopotential_conversion():
    # US 1976 Table I: Z = 20000 m is H = 19937 m; 11019 m geometric is the tropopause
    assert geopotential_altitude(20000.0) == pytest.approx(19937.0, abs=0.5)
    assert geometric_altitude(11000.0) == pytest.approx(11019.1, abs=0.05)
    h = np.linspace(-2000.0, 32000.0, 7)
    np.testing.assert_allclose(geometric_altitude(geopotential_altitude(h)), h, atol=1e-8)
    assert ISA.altitude_range[1] == pytest.approx(geometric_altitude(32000.0))


def test_casadi_and_numpy_agree_and_ad_matches_finite_differences():
    H = ca.SX.sym("H")
    fns = {
        name: ca.Function(name, [H], [getattr(ISA, name)(H)])
        for name in ("temperature", "pressure", "density", "speed_of_sound")
    }
    for h in (-1500.0, 500.0, 10999.0, 15000.0, 25000.0):
        for name, fn in fns.items():
            assert float(fn(h)) == pytest.approx(getattr(ISA, name)(h), rel=1e-14)
        drho = float(ca.Function("d", [H], [ca.jacobian(ISA.density(H), H)])(h))
        fd = (ISA.density(h + 1e-2) - ISA.density(h - 1e-2)) / 2e-2
        assert drho == pytest.approx(fd, rel=1e-7)
    # the density's slope is -rho (g0/(R T) + T'/T): the hydrostatic equation and the gas law
    h = 3000.0
    slope = float(ca.Function("d", [H], [ca.jacobian(ISA.density(H), H)])(h))
    T = ISA.temperature(h)
    assert slope == pytest.approx(-ISA.density(h) * (G0 / (R_AIR * T) - 0.0065 / T), rel=1e-12)


# ----------------------------------------------------------------------------- tables
def test_table_interpolates_monotone_and_exactly_at_rows():
    z = np.arange(0.0, 20001.0, 1000.0)
    table = TableAtmosphere(z, ISA.density_at(z), ISA.pressure_at(z), ISA.temperature_at(z))
    np.testing.assert_allclose(table.density_at(z), ISA.density_at(z), rtol=1e-14)
    fine = np.linspace(0.0, 20000.0, 4001)
    rho = table.density_at(fine)
    assert np.all(np.diff(rho) < 0)  # monotone like the table
    # a smooth interpolant of a smooth profile: 2e-4 off the tropopause's kink, 3e-3 across it
    smooth = (fine < 10000.0) | (fine > 12000.0)
    np.testing.assert_allclose(rho[smooth], ISA.density_at(fine[smooth]), rtol=2e-4)
    np.testing.assert_allclose(rho, ISA.density_at(fine), rtol=3e-3)
    np.testing.assert_allclose(table.pressure_at(fine), ISA.pressure_at(fine), rtol=3e-4)
    # an isothermal layer is flat between its rows: PCHIP does not overshoot
    T = table.temperature_at(np.linspace(12000.0, 20000.0, 81))
    assert np.all(np.abs(T - 216.65) < 1e-9)
    # C1: the slopes from both sides of a row agree
    h = ca.SX.sym("h")
    d = ca.Function("d", [h], [ca.jacobian(table.density_at(h), h)])
    assert float(d(5000.0 - 1e-6)) == pytest.approx(float(d(5000.0 + 1e-6)), rel=1e-6)


@pytest.mark.parametrize(
    "columns, match",
    [
        (((0, 1000, 500), (1.2, 1.1, 1.0)), r"row 3: altitudes must increase"),
        (((0, 1000, 2000), (1.2, -1.1, 1.0)), r"row 2: density must be > 0"),
        (((0, 1000, 2000), (1.2, 1.1, 1.15)), r"row 3: density must not increase"),
        (((0, 1000, 2000), (1.2, 1.1, 1.0), (1e5, 9e4, 9.5e4)), r"row 3: pressure must decrease"),
        (((0, 1000, 2000), (1.2, 1.1, 1.0), None, (288, 0, 270)), r"row 2: temperature must be"),
        (((0,), (1.2,)), r"at least 2 rows"),
        (((0, 1000), (1.2, 1.1, 1.0)), r"density has 3 rows"),
    ],
)
def test_bad_tables_are_refused_naming_the_row(columns, match):
    with pytest.raises(ParameterError, match=match):
        TableAtmosphere(*columns)


def test_table_files(tmp_path):
    good = tmp_path / "air.csv"
    good.write_text("# sounding\naltitude_m,density_kg_m3\n0,1.225\n1000,1.112\n2000,1.007\n")
    assert TableAtmosphere.from_csv(good).altitude_range == (0.0, 2000.0)
    bad = tmp_path / "bad.csv"
    bad.write_text("altitude_m,density_kg_m3\n0,1.225\n1000,1.3\n")
    with pytest.raises(ParameterError, match=r"bad.csv: row 2: density must not increase"):
        TableAtmosphere.from_csv(bad)
    bad.write_text("altitude_m,density_kg_m3\n0,1.225\n1000,x\n")
    with pytest.raises(ParameterError, match=r"row 2: density_kg_m3 must be a number"):
        TableAtmosphere.from_csv(bad)
    bad.write_text("altitude_m,rho\n0,1.225\n")
    with pytest.raises(ParameterError, match=r"unknown column"):
        TableAtmosphere.from_csv(bad)
    # in a parameter file, a relative table path is relative to that file
    params = AirshipParams.as500().replace(
        atmosphere=AtmosphereSpec("table", table=str(good), pressure_height=500.0)
    )
    (tmp_path / "sub").mkdir()
    toml = tmp_path / "sub" / "p.toml"
    params.save_toml(toml)
    toml.write_text(toml.read_text().replace(str(good), "../air.csv"))
    loaded = AirshipParams.load_toml(toml)
    assert loaded.atmosphere.model == "table"
    assert AirshipModel(loaded).altitude_range == (0.0, 2000.0)


def test_the_atmosphere_section_round_trips_and_refuses(tmp_path):
    p = AirshipParams.as500().replace(atmosphere=AtmosphereSpec("isa", isa_offset=-10.0))
    p.save_toml(tmp_path / "a.toml")
    assert "[atmosphere]" in (tmp_path / "a.toml").read_text()
    assert AirshipParams.load_toml(tmp_path / "a.toml") == p
    data = AirshipParams.as500().to_dict()
    del data["atmosphere"]
    assert AirshipParams.from_dict(data).atmosphere.is_constant  # the paper's, by default
    for section, match in (
        ({"model": "constant", "isa_offset": 5.0}, "applies to model 'isa' only"),
        ({"model": "isa", "isa_offset": 150.0}, r"within \[-100, 100\] K"),
        ({"model": "isa", "pressure_height": 40000.0}, "pressure_height must lie within"),
        ({"model": "table"}, "give the CSV file"),
        ({"model": "standard"}, "atmosphere.model"),
        ({"isa_offset": 1.0}, "missing required key 'model'"),
        ({"model": "isa", "offset": 1.0}, "unknown key"),
    ):
        data["atmosphere"] = section
        with pytest.raises(ParameterError, match=match):
            AirshipParams.from_dict(data)


# ----------------------------------------------------------------------------- the model
def _isa(params, pressure_height=0.0, offset=0.0, mode=None):
    if mode is not None:
        params = params.replace(buoyancy=dataclasses.replace(params.buoyancy, mode=mode))
    return params.replace(
        atmosphere=AtmosphereSpec("isa", isa_offset=offset, pressure_height=pressure_height)
    )


def _random_points(model, n, rng, altitudes=(100.0, 9000.0)):
    X = rng.normal(size=(model.nx, n))
    X[model.index("theta")] *= 0.3
    X[model.index("z")] = -rng.uniform(*altitudes, size=n)
    lay = model.layout.state
    for name, (lo, hi) in model.params.channel_bounds().items():
        if name in lay.names:
            X[lay.index(name)] = rng.uniform(lo, hi, size=n)
    U = rng.normal(size=(model.nu, n))
    for name in model.layout.control.group("flows"):
        U[model.layout.control.index(name)] = np.abs(U[model.layout.control.index(name)]) * 1e-3
    W = rng.normal(size=(model.nw, n))
    return X, U, W


def test_the_constant_atmosphere_is_the_paper_model_exactly():
    """Default constant: no new instruction (714 in f for the AS500), no new output, the same
    numbers bit for bit as a model whose atmosphere spec is given explicitly; with the ISA the
    altitude enters and the numbers differ."""
    p = AirshipParams.as500()
    m = AirshipModel(p)
    assert m.f.n_instructions() == 714
    assert "air_density" not in m.output_names and m.altitude_range == (-math.inf, math.inf)
    x = ca.SX.sym("x", m.nx)
    assert not ca.depends_on(m.f(x, np.zeros(m.nu), np.zeros(m.nw)), x[m.index("z")])
    explicit = AirshipModel(p.replace(atmosphere=AtmosphereSpec("constant")))
    rng = np.random.default_rng(3)
    X, U, W = _random_points(m, 40, rng)
    a = np.asarray(m.f.map(40)(X, U, W))
    assert np.array_equal(a, np.asarray(explicit.f.map(40)(X, U, W)))
    isa = AirshipModel(_isa(p))
    assert ca.depends_on(isa.f(x, np.zeros(isa.nu), np.zeros(isa.nw)), x[isa.index("z")])
    assert not np.allclose(np.asarray(isa.f.map(40)(X, U, W)), a)


@pytest.mark.parametrize("mode", ["neutral", "fixed_volume"])
@pytest.mark.parametrize("altitude", [20.0, 1000.0, 4000.0])
def test_buoyancy_at_altitude_by_hand(mode, altitude):
    """At rest, no aerodynamics, no thrust: the CM accelerates at (W - B)/m, with by hand
    B = m g min(1, rho/rho_p) (neutral below the pressure height, the gas valved above it) or
    B = (rho V - m_gas) g, m_gas = (rho_gas/rho_0) V min(rho, rho_p) (fixed volume). Pressure
    height 1000 m: 20 m is below it, 4000 m above."""
    p = _isa(AirshipParams.as500(), pressure_height=1000.0, mode=mode)
    m = AirshipModel(p, with_aerodynamics=False, with_added_mass=False)
    x = m.hover_state(altitude)
    xdot = m.xdot(x, m.controls())
    mass = p.rigid_mass + 1.97
    rho, rho_p = ISA.density_at(altitude), ISA.density_at(1000.0)
    if mode == "neutral":
        B = mass * p.gravity * min(1.0, rho / rho_p)
    else:
        gas = p.buoyancy.gas_density / p.air_density * p.volume * min(rho, rho_p)
        B = (rho * p.volume - gas) * p.gravity
    cm = p.system_cm()
    acc = xdot[m.layout.state.slice("velocity")] + np.cross(xdot[m.layout.state.slice("rates")], cm)
    np.testing.assert_allclose(acc, [0.0, 0.0, (mass * p.gravity - B) / mass], atol=1e-12)
    assert float(m.derived(x, m.controls())["air_density"]) == pytest.approx(rho, rel=1e-14)


def test_hover_at_1000m_needs_the_buoyancy_deficit_in_thrust():
    """Hand calculation: at 1000 m (ISA, gas filling the envelope at sea level) the AS500 is
    m g (1 - rho(1000)/rho(0)) = 18.47 N heavy; the main propeller pointed straight up with that
    thrust holds it, at the pitch where the moments balance."""
    from scipy.optimize import brentq

    p = _isa(AirshipParams.as500())
    m = AirshipModel(p, time_varying_mass=False)
    mass = p.rigid_mass + 1.97
    deficit = mass * p.gravity * (1 - 1.111660 / 1.225000)  # US 1976 at 1000 m, 7 figures
    assert deficit == pytest.approx(18.47, abs=0.01)

    def xdot(theta):  # thrust vertical in NED: gamma = theta - 90 deg
        x = m.hover_state(1000.0)
        x[m.index("theta")] = theta
        return m.xdot(x, m.controls(T_main=deficit, gamma=theta - np.pi / 2))

    theta = brentq(lambda t: xdot(t)[m.index("q")], -0.5, 0.5, xtol=1e-14)
    np.testing.assert_allclose(xdot(theta), 0.0, atol=2e-6)  # 7-figure density: 2e-6 m/s^2


def test_level_trim_at_1000m_carries_the_deficit_aerodynamically():
    """A level trim at 15 m/s and 1000 m (T_main and delta_e free): the aerodynamic and thrust
    forces, recomputed independently (NumPy aerodynamics at the ISA density, rotations by hand),
    hold up exactly the buoyancy deficit m g (1 - rho(1000)/rho(0)) and balance the moments with
    the weight's about the CV; at 20 m with the constant atmosphere the deficit is zero."""
    for atm, h in (("isa", 1000.0), ("constant", 20.0)):
        p = AirshipParams.as500().replace(atmosphere=AtmosphereSpec(atm))
        spec = TrimSpec(free=("T_main", "delta_e"), airspeed=15.0, flight_path_angle=0.0)
        r = Trimmer(p).solve(dataclasses.replace(spec, altitude=h, fuel_fraction=0.8))
        st, u = r.state, r.control
        fuel = 0.8 * 1.97
        mass = p.rigid_mass + fuel
        rho = ISA.density_at(h) if atm == "isa" else p.air_density
        deficit = mass * p.gravity * (1 - rho / ISA.density_at(0.0)) if atm == "isa" else 0.0
        U = np.array([st["u"], st["v"], st["w"]])
        A0, M0 = aero_loads(p.replace(air_density=rho), U, u["delta_e"], u["delta_r"])
        thrust = u["T_main"] * np.array([np.cos(u["gamma"]), 0.0, np.sin(u["gamma"])])
        R = r_ib(st["phi"], st["theta"], st["psi"])  # body to NED
        F_ned = R @ (A0 + thrust)
        np.testing.assert_allclose(F_ned, [0.0, 0.0, -deficit], atol=1e-8)
        s = mass * p.system_cm(fuel=[fuel])
        g_b = R.T @ np.array([0.0, 0.0, p.gravity])
        moment = M0 + np.cross(p.engines[0].position, thrust) + np.cross(s, g_b)
        moment += np.cross(p.buoyancy.center, -(mass * p.gravity - deficit) * R.T[:, 2])
        np.testing.assert_allclose(moment, 0.0, atol=1e-7)
        if atm == "isa":
            assert deficit == pytest.approx(18.11, abs=0.01)


def test_no_density_rate_force_on_a_steady_climb_in_free_space():
    """The density-rate choice (docs/model.md): the added mass enters as the paper's acceleration
    reaction -rho(h) A nu_dot, with no rho_dot A nu term. In free space (no weight, no
    aerodynamics) an airship translating vertically and forward through the ISA at constant
    velocity keeps it, however fast the density changes along the path; and the added mass
    scales with rho(h)/rho_0 (the response to a force at altitude is that of the heavier /
    lighter fluid)."""
    p = _isa(AirshipParams.as500())
    m = AirshipModel(p, with_gravity=False, with_aerodynamics=False, time_varying_mass=False)
    x = m.hover_state(3000.0)
    x[m.index("u")], x[m.index("w")] = 12.0, -8.0  # climbing at 8 m/s
    xdot = m.xdot(x, m.controls())
    assert xdot[m.index("z")] == pytest.approx(-8.0)
    np.testing.assert_allclose(xdot[m.layout.state.slice("velocity")], 0.0, atol=1e-15)
    np.testing.assert_allclose(xdot[m.layout.state.slice("rates")], 0.0, atol=1e-15)
    # a thrust on the frozen, free-space airship: (M + rho(h) A) [U_dot; w_dot] = F
    u = m.controls(T_main=10.0)
    rhs = np.zeros(6)
    rhs[:3] = 10.0 * np.array([1.0, 0.0, 0.0])
    rhs[3:] = np.cross(p.engines[0].position, rhs[:3])
    from reference_physics import rigid_mass_matrix

    M6 = rigid_mass_matrix(p, [1.97])[0] + ISA.density_at(3000.0) * p.added_mass.matrix6()
    acc = m.xdot(m.hover_state(3000.0), u)
    lay = m.layout.state
    got = np.r_[acc[lay.slice("velocity")], acc[lay.slice("rates")]]
    np.testing.assert_allclose(got, np.linalg.solve(M6, rhs), rtol=1e-12, atol=1e-15)


def test_momentum_balance_unchanged_in_free_space():
    """Free space, frozen masses, no added mass: whatever the atmosphere, nothing acts, so the
    linear and angular momentum of a tumbling, climbing airship stay constant (as in
    tests/model/test_model_physics.py); the ISA model's f equals the constant one's there."""
    from reference_physics import momenta_inertial

    p = _isa(AirshipParams.as500())
    kw = dict(with_gravity=False, with_aerodynamics=False, with_added_mass=False)
    m, m0 = AirshipModel(p, **kw), AirshipModel(AirshipParams.as500(), **kw)
    x0 = m.hover_state(500.0)
    x0[m.layout.state.slice("velocity")] = [3.0, 0.5, -6.0]
    x0[m.layout.state.slice("rates")] = [0.05, -0.03, 0.02]
    u = m.controls()
    sol = solve_ivp(
        lambda t, x: m.xdot(x, u),
        (0.0, 60.0),
        x0,
        method="DOP853",
        rtol=1e-11,
        atol=1e-11,
        t_eval=np.linspace(0.0, 60.0, 31),
    )
    X = sol.y.T
    assert -X[-1, m.index("z")] > 800.0  # it climbed through 300 m of thinning air
    p_ref, h_ref = momenta_inertial(p, X[0])
    for row in X[1:]:
        assert np.array_equal(m.xdot(row, u), m0.xdot(row, m0.controls()))
        pm, hm = momenta_inertial(p, row)
        np.testing.assert_allclose(pm, p_ref, rtol=0, atol=1e-8 * np.linalg.norm(p_ref))
        np.testing.assert_allclose(hm, h_ref, rtol=0, atol=1e-8 * np.linalg.norm(h_ref))


@pytest.mark.parametrize("example", ["as500", "as500_ballonets"])
@pytest.mark.parametrize("mode", ["neutral", "fixed_volume"])
def test_ad_jacobians_of_the_new_terms_match_finite_differences(example, mode):
    """A = df/dx (z: the density's altitude), with ballonets (capacity, gas shift) and the gas
    valved above the pressure height (2000 m): CasADi's AD against central differences."""
    base = AirshipParams.as500() if example == "as500" else AirshipParams.example(example)
    m = AirshipModel(_isa(base, pressure_height=2000.0, mode=mode))
    rng = np.random.default_rng(11)
    X, U, W = _random_points(m, 6, rng, altitudes=(300.0, 8000.0))
    for k in range(6):
        x, u, w = X[:, k], U[:, k], W[:, k]
        A = np.asarray(m.jacobians(x, u, w)[1])
        for i in range(m.nx):
            step = 1e-3 if m.state_names[i] == "z" else 1e-6
            dx = np.zeros(m.nx)
            dx[i] = step
            fd = (np.asarray(m.f(x + dx, u, w)) - np.asarray(m.f(x - dx, u, w))).ravel() / (
                2 * step
            )
            np.testing.assert_allclose(A[:, i], fd, rtol=1e-5, atol=1e-7)
        assert np.any(A[:, m.index("z")] != 0)  # the altitude acts


def test_ballonet_capacity_follows_the_density():
    """The blower stops when the ballonet holds rho(h) * volume: a ballonet that is full at sea
    level is over-full at 2000 m (its blower does nothing), one just below the density-scaled
    capacity still fills."""
    p = _isa(AirshipParams.example("as500_ballonets"), pressure_height=2000.0)
    m = AirshipModel(p)
    cap = ISA.density_at(2000.0) * p.ballonets[0].volume
    u = m.controls(blower_1=0.01)
    for air, flowing in ((cap + 1e-3, 0.0), (cap - 1e-3, 0.01)):
        x = m.hover_state(2000.0, air=[air, 0.5])
        assert m.xdot(x, u)[m.index("m_air_1")] == pytest.approx(flowing, abs=1e-15)


def test_altitude_outside_the_range_stops_the_run_labelled_partial(tmp_path):
    """A table from 0 to 1000 m: descending through 0 m is an event, the run stops at the last
    output inside, labelled partial (without allow_partial), both integrators; a state outside
    the range is refused."""
    table = tmp_path / "air.csv"
    table.write_text("altitude_m,density_kg_m3\n0,1.225\n500,1.167\n1000,1.112\n")
    p = AirshipParams.as500().replace(
        atmosphere=AtmosphereSpec("table", table=str(table), pressure_height=500.0)
    )
    m = AirshipModel(p)
    x0 = m.hover_state(30.0)
    x0[m.index("w")] = 5.0  # sinking at 5 m/s
    for method in ("cvodes", "rk4"):
        tr = simulate(
            m, x0, np.linspace(0.0, 60.0, 61), integrator=IntegratorOptions(method=method)
        )
        assert tr.partial and "left the atmosphere's range" in tr.message
        assert np.all(-tr["z"] >= 0.0) and tr.t[-1] == 7.0
        (event,) = [e for e in tr.meta["events"] if e["event"] == "altitude out of range"]
        assert event["t"] == 7.0 and event["t_next"] == 8.0
        assert np.all(np.diff(tr["air_density"]) > 0)  # the table's density, never beyond it
        path = tr.to_csv(tmp_path / f"{method}.csv")
        assert "altitude out of range" in path.read_text().splitlines()[0]
    with pytest.raises(StateError, match=r"altitude -z = 1200 m is outside"):
        m.hover_state(1200.0)
    with pytest.raises(StateError, match="outside the atmosphere's range"):
        AirshipModel(_isa(AirshipParams.as500())).hover_state(40000.0)


def test_neutral_buoyancy_default_keeps_fixed_volume_numbers():
    """The fixed-volume constant case stays Eq. (12): (rho - rho_gas) V g."""
    p = AirshipParams.as500().replace(buoyancy=Buoyancy("fixed_volume"))
    m = AirshipModel(p, with_aerodynamics=False, with_added_mass=False)
    xdot = m.xdot(m.hover_state(), m.controls())
    mass = p.rigid_mass + 1.97
    B = (p.air_density - p.buoyancy.gas_density) * p.volume * p.gravity
    acc = xdot[m.layout.state.slice("velocity")] + np.cross(
        xdot[m.layout.state.slice("rates")], p.system_cm()
    )
    assert acc[2] == pytest.approx((mass * p.gravity - B) / mass, rel=1e-14)


@pytest.mark.parametrize("example", ["as500", "as500_ballonets"])
@pytest.mark.parametrize("mode", ["neutral", "fixed_volume"])
def test_at_the_pressure_height_the_model_is_the_paper_model_in_that_air(example, mode):
    """Limiting case: at its pressure height h_p the ISA airship is the constant-density airship
    in air of density rho(h_p) with the gas at r rho(h_p) — every term (dynamic pressure, added
    mass, buoyancy, the gas's moment, the ballonets' capacity) at once, at random states, controls
    and winds at that altitude, with the hull-gradient term on."""
    base = AirshipParams.as500() if example == "as500" else AirshipParams.example(example)
    base = base.replace(buoyancy=dataclasses.replace(base.buoyancy, mode=mode))
    h = 1500.0
    rho = ISA.density_at(h)
    isa = AirshipModel(_isa(base, pressure_height=h), hull_gradient=True)
    r = base.buoyancy.gas_density / base.air_density
    same = base.replace(
        air_density=rho,
        buoyancy=dataclasses.replace(base.buoyancy, gas_density=r * rho),
        ballonets=tuple(dataclasses.replace(b, air=0.0) for b in base.ballonets),
    )
    flat = AirshipModel(same, hull_gradient=True)
    X, U, W = _random_points(isa, 30, np.random.default_rng(5), altitudes=(h, h))
    for b in range(base.n_ballonets):  # keep the air within the capacity at h_p
        X[isa.index(f"m_air_{b + 1}")] *= rho / base.air_density
    np.testing.assert_allclose(
        np.asarray(isa.f.map(30)(X, U, W)),
        np.asarray(flat.f.map(30)(X, U, W)),
        rtol=1e-12,
        atol=1e-12,
    )


def test_the_atmospheres_numbers_cannot_be_symbolic():
    from airship_casadi.errors import InputError

    p = _isa(AirshipParams.as500(), offset=5.0)
    with pytest.raises(InputError, match="cannot be symbolic"):
        AirshipModel(p, symbolic=("atmosphere.isa_offset",))
    m = AirshipModel(p, symbolic=("aero.CM4",))  # others still can
    x = m.hover_state(1000.0)
    assert np.array_equal(m.xdot(x, m.controls()), AirshipModel(p).xdot(x, m.controls()))
