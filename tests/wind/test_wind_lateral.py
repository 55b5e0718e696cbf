"""The lateral response to an asymmetric burn (the twin-engine airship): a symmetric burn stays
symmetric, mirrored asymmetric cases mirror, the lateral trim follows the CM sideways, named
lateral modes against the fuel state, and the crosswind gust response."""

import numpy as np
import pytest

from airship_casadi import AirshipModel, AirshipParams, Trimmer, TrimSpec, simulate
from airship_casadi.cases.asymmetric_burn import (
    engine_out,
    feeding_faster,
    lateral_modes,
    trims_along,
)
from airship_casadi.errors import InputError
from airship_casadi.wind import OneMinusCosineGust

TWIN = AirshipParams.example("as500_twin")
AS500 = AirshipParams.as500()
LATERAL = ("y", "phi", "psi", "v", "p", "r")
LONGITUDINAL = ("x", "z", "theta", "u", "w", "q")
STRAIGHT = TrimSpec(
    airspeed=12.0, flight_path_angle=0.0, sideslip=0.0, free=("T_main", "delta_e", "delta_r")
)


@pytest.fixture(scope="module")
def start():
    """The symmetric steady flight at 20 N with full tanks (both engines)."""
    return Trimmer(TWIN).steady_state({"T_main": 20.0})


def test_twin_is_the_as500_split_left_and_right(start):
    assert [t.name for t in TWIN.tanks] == ["port", "starboard"]
    assert sum(t.capacity for t in TWIN.tanks) == pytest.approx(AS500.tanks[0].capacity)
    np.testing.assert_allclose(TWIN.fueled_cm, AS500.fueled_cm, atol=1e-12)
    assert TWIN.system_cm([0.2, 0.9])[1] > 0  # towards the fuller (starboard) tank
    ref = Trimmer(AS500).steady_state({"T_main": 20.0})
    assert start.state["theta"] == pytest.approx(ref.state["theta"], abs=1e-9)
    assert start.state["u"] == pytest.approx(ref.state["u"], abs=1e-9)
    model = AirshipModel(TWIN)
    flow = model.derived(start.x, start.u)["fuel_flow"]
    # App. A's burn rate times |T| exactly (10 N per engine, far above the rounding at 0.01 N)
    assert flow[0] == pytest.approx(flow[1], rel=1e-12)
    assert flow.sum() == pytest.approx(-20.0 * 9.563e-6, rel=1e-9)


def run(params, start, t_end=600.0, **kw):
    model = AirshipModel(params)
    t = np.linspace(0.0, t_end, 121)
    return model, simulate(model, start.x, t, controls=start.u, **kw)


def test_symmetric_burn_stays_symmetric(start):
    _, tr = run(TWIN, start)
    assert tr["m_fuel_1"][-1] < 0.98  # it burns
    np.testing.assert_array_equal(tr["m_fuel_1"], tr["m_fuel_2"])
    np.testing.assert_allclose(tr.matrix(LATERAL), 0.0, atol=1e-9)


@pytest.mark.parametrize(
    "variant",
    [
        lambda side: engine_out(TWIN, side),
        lambda side: feeding_faster(TWIN, side, 3.0),
    ],
    ids=["engine out", "feeding faster"],
)
def test_the_mirrored_asymmetric_case_mirrors(start, variant):
    _, port = run(variant("port"), start)
    _, starboard = run(variant("starboard"), start)
    assert np.abs(port["phi"]).max() > 1e-3  # an asymmetric response ...
    np.testing.assert_allclose(starboard.matrix(LATERAL), -port.matrix(LATERAL), atol=1e-8)
    np.testing.assert_allclose(
        starboard.matrix(LONGITUDINAL), port.matrix(LONGITUDINAL), rtol=1e-9, atol=1e-8
    )
    np.testing.assert_allclose(starboard["m_fuel_1"], port["m_fuel_2"], atol=1e-12)
    np.testing.assert_allclose(starboard["cm_y"], -port["cm_y"], atol=1e-12)


def test_engine_out_yaws_away_from_the_running_engine(start):
    _, tr = run(engine_out(TWIN, "port"), start, t_end=60.0)
    assert tr["r"][-1] < 0 and tr["psi"][-1] < -0.1  # the starboard engine turns it to port
    assert tr["m_fuel_1"][-1] == pytest.approx(0.985)  # the port tank is not drawn on
    assert tr["cm_y"][-1] < 0  # the CM moves to the port tank, which keeps its fuel


def test_lateral_trim_follows_the_cm_sideways(start):
    """Port engine fed 3x: the port tank empties first, the CM moves to starboard; straight
    flight needs a bank to starboard that grows with it, and a little rudder."""
    model, tr = run(feeding_faster(TWIN, "port", 3.0), start, t_end=3000.0)
    trims = trims_along(Trimmer(model), tr, STRAIGHT, [0.0, 1500.0, 3000.0])
    cm_y = [t.derived["cm"][1] for t in trims]
    phi = [t.state["phi"] for t in trims]
    assert cm_y[0] == pytest.approx(0.0, abs=1e-12) and 0 < cm_y[1] < cm_y[2]
    assert phi[0] == pytest.approx(0.0, abs=1e-9) and 0 < phi[1] < phi[2]
    assert np.degrees(phi[2]) > 1.0
    assert all(t.state["v"] == pytest.approx(0.0, abs=1e-9) for t in trims)  # no sideslip
    fuel = ("m_fuel_1", "m_fuel_2")
    np.testing.assert_allclose([trims[-1].state[n] for n in fuel], [tr[n][-1] for n in fuel])
    out = Trimmer(engine_out(TWIN, "port"))
    rudder = out.solve(STRAIGHT)
    tail = out.solve(TrimSpec(**{**STRAIGHT.__dict__, "free": ("T_main", "delta_e", "T_tail")}))
    mirror = Trimmer(engine_out(TWIN, "starboard")).solve(STRAIGHT)
    assert rudder.control["delta_r"] < 0 and tail.control["T_tail"] < 0
    assert mirror.control["delta_r"] == pytest.approx(-rudder.control["delta_r"], abs=1e-8)
    assert mirror.state["phi"] == pytest.approx(-rudder.state["phi"], abs=1e-8)


def test_lateral_modes_against_the_fuel_state(start):
    model, tr = run(feeding_faster(TWIN, "port", 3.0), start, t_end=3000.0)
    trims = trims_along(Trimmer(model), tr, STRAIGHT, [0.0, 1500.0, 3000.0])
    rows = lateral_modes(trims, model)
    pendulum = [r for r in rows if r["name"] == "roll pendulum"]
    assert len(pendulum) == 3 and {r["name"] for r in rows} >= {"roll pendulum", "yaw subsidence"}
    assert [r["index"] for r in pendulum] == [0, 1, 2]
    assert pendulum[0]["m_fuel_1"] > pendulum[2]["m_fuel_1"] and pendulum[2]["cm_y"] > 0
    wn = [r["natural_frequency"] for r in pendulum]
    assert wn[0] > wn[1] > wn[2]  # the CM rises as the fuel burns: a weaker pendulum
    assert all(r["real"] < 0 for r in rows)
    shares = [r["shares"]["roll"] + r["shares"]["yaw"] + r["shares"]["sway"] for r in rows]
    assert min(shares) >= 0.5


def test_crosswind_gust_response_mirrors(start):
    gust = {s: OneMinusCosineGust([0.0, s * 3.0, 0.0], 20.0, 10.0) for s in (1, -1)}
    (_, right), (_, left) = (run(TWIN, start, t_end=120.0, wind=gust[s]) for s in (1, -1))
    assert np.abs(right["phi"]).max() > np.radians(0.5) and np.abs(right["r"]).max() > 1e-3
    np.testing.assert_allclose(left.matrix(LATERAL), -right.matrix(LATERAL), atol=1e-8)


def test_variant_errors():
    with pytest.raises(InputError, match=r"no engine named 'left'.*'port'"):
        engine_out(TWIN, "left")
    with pytest.raises(InputError, match="factor must be > 0"):
        feeding_faster(TWIN, "port", 0.0)
    assert feeding_faster(TWIN, "port", 2.0).engines[0].burn_rate == pytest.approx(2 * 9.563e-6)
