"""The paper's scenarios: definitions, and the physics each is meant to show."""

import numpy as np
import pytest

from airship_casadi import AirshipParams
from airship_casadi.cases.scenarios import (
    AFT_RIGID,
    GUST_START,
    GUST_WINDOW,
    SCENARIO_NAMES,
    aft_tank,
    half_tank_time,
    main_burn_rate,
    run_scenario,
    scenario,
)
from airship_casadi.errors import InputError
from airship_casadi.layout import CONTROL_LAYOUT, WIND_LAYOUT

P = AirshipParams.as500()


def test_half_tank_time_matches_burn_rate():
    # 1.97 kg at 9.563e-6 kg/(N s) x 20 N: empty after ~10300 s (Sec. VI.A), half after ~5150 s
    assert main_burn_rate(P) == pytest.approx(9.563e-6 * 20.0, rel=1e-3)
    assert 2 * half_tank_time(P) == pytest.approx(10300.0, rel=0.01)


def test_aft_tank_readings():
    rigid = aft_tank(P, keep_fueled_cm=False)
    kept = aft_tank(P)  # the paper's case
    assert rigid.tanks[0].full_cm == (-0.95, 0.0, 1.17)
    assert rigid.rigid_cm == P.rigid_cm and rigid.rigid_mass == P.rigid_mass
    np.testing.assert_allclose(kept.fueled_cm, P.fueled_cm, atol=1e-12)
    assert rigid.fueled_cm[0] < -0.15  # the full-tank CM moves aft


def test_cases_and_models():
    th = scenario("thrust")
    assert [c.name for c in th.cases] == ["Normal", "No burn", "Aft tank"]
    assert [c.name for c in th.variants] == [AFT_RIGID]  # run on request only
    np.testing.assert_allclose(th.case("Aft tank").model.params.fueled_cm, P.fueled_cm, atol=1e-12)
    assert th.case(AFT_RIGID).model.params.rigid_cm == P.rigid_cm
    assert (
        not th.case("No burn").model.time_varying_mass and th.case("Normal").model.time_varying_mass
    )
    assert th.t_grid[-1] == pytest.approx(half_tank_time(P))
    el = scenario("elevator")
    nf = el.case("No fuel")
    assert nf.x0[nf.model.index("m_fuel_1")] == 0.0 and not nf.model.time_varying_mass
    u = nf.controls.evaluate([499.0, 500.0])
    de, thrust = CONTROL_LAYOUT.index("delta_e"), CONTROL_LAYOUT.index("T_main")
    assert u[0, de] == 0.0 and u[1, de] == pytest.approx(np.radians(10))
    assert np.all(u[:, thrust] == 20.0)
    g = scenario("gust")
    w = g.case("Normal").wind(np.array([GUST_START, GUST_START + 10.0]))  # velocity [Wx, Wy, Wz]
    wx = WIND_LAYOUT.group("velocity").index("Wx")
    assert w[0, wx] == 0.0 and w[1, wx] == pytest.approx(-10.0)
    assert (
        g.window == GUST_WINDOW
        and np.isclose(np.diff(g.t_grid[g.t_grid >= GUST_WINDOW[0]]), 0.1).all()
    )
    for sc in SCENARIO_NAMES:
        for c in scenario(sc).cases + scenario(sc).variants:
            moving = c.model.layout.state.indices("attitude", "velocity", "rates")
            assert c.x0[c.model.index("z")] == -20.0 and np.all(c.x0[moving] == 0.0)  # hover


def test_scenarios_given_one_dict_share_the_models_of_their_cases():
    models = {}
    scenarios = {name: scenario(name, models=models) for name in SCENARIO_NAMES}
    normals = {id(sc.case("Normal").model) for sc in scenarios.values()}
    no_fuel = {id(scenarios[n].case("No fuel").model) for n in ("elevator", "gust")}
    assert len(normals) == 1 and len(no_fuel) == 1
    # Normal, No fuel, No burn, Aft tank and the variant: five, each built for its own airship
    assert len(models) == 5
    assert scenarios["thrust"].case("Aft tank").model.params == aft_tank(P)
    other = AirshipParams.as500().replace(rigid_mass=P.rigid_mass + 1.0)
    assert scenario("thrust", other, models=models).case("Normal").model.params == other
    # without a dict, each call builds its own
    assert scenario("gust").case("Normal").model is not scenario("gust").case("Normal").model


def test_thrust_scenario_physics():
    runs = run_scenario("thrust", dt=10.0)
    n, nb = runs["Normal"], runs["No burn"]
    assert n["m_fuel_1"][-1] == pytest.approx(0.985, rel=1e-3)  # run until half empty
    assert nb["m_fuel_1"][-1] == pytest.approx(1.97)
    assert np.degrees(nb["theta"][-1]) == pytest.approx(15.87, abs=0.01)  # frozen-fuel steady state
    assert nb["u"][-1] == pytest.approx(20.34, abs=0.01)
    assert np.degrees(n["theta"][-1] - nb["theta"][-1]) == pytest.approx(9.98, abs=0.05)
    assert np.degrees(runs["Aft tank"]["theta"][-1]) < np.degrees(nb["theta"][-1]) - 4
    assert AFT_RIGID not in runs


def test_bad_scenario_options():
    with pytest.raises(InputError, match="scenario must be one of"):
        scenario("hover")
    with pytest.raises(InputError, match="dt"):
        scenario("thrust", dt=0.0)
    with pytest.raises(InputError, match="no case"):
        scenario("gust").case("Aft tank")
