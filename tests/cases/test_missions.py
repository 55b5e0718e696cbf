"""The missions at altitude (``airship_casadi.cases.missions``): their physics, options, wind,
envelope rule and OCP; the full-duration targets are ``slow``."""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import pytest
from doc_numbers import DOCS, mismatches, numbers, table

from airship_casadi.atmosphere import EARTH_RADIUS, G0, R_AIR, StandardAtmosphere
from airship_casadi.cases import missions
from airship_casadi.cases.cruise import PAPER_GUST
from airship_casadi.cases.envelope import EnvelopeRule
from airship_casadi.cases.level_flight import level_start
from airship_casadi.cases.mission_problems import (
    climb_problem,
    level_cruise_problem,
    mission_measures,
)
from airship_casadi.cases.missions import (
    MissionCondition,
    Ramp,
    climb_task,
    in_mission_wind,
    level_cruise_task,
    station_distance,
    station_keeping_task,
)
from airship_casadi.cases.problems import normal_model
from airship_casadi.cases.tasks import TASKS, parse_task_options, task_options
from airship_casadi.control import build_controller, fixed_gain_lqr, scheduled_lqr
from airship_casadi.control.conditions import Condition
from airship_casadi.control.loop import replay_commands, run_closed_loop
from airship_casadi.control.metrics import run_metrics
from airship_casadi.control.nmpc import nmpc_problem
from airship_casadi.conventions import rotation_body_from_ned
from airship_casadi.errors import InputError
from airship_casadi.ocp.bounds import planning_bounds
from airship_casadi.ocp.replay import replay
from airship_casadi.params import AirshipParams
from airship_casadi.wind.fields import as_field

DEG = math.pi / 180


@pytest.fixture(scope="module")
def cruise():
    return level_cruise_task(duration=100.0)


@pytest.fixture(scope="module")
def station():
    return station_keeping_task(duration=100.0)


def _level_trim(model, task, altitude):
    return level_start(model, task.limits, task.start_airspeed, altitude)


def test_level_cruise_starts_in_the_isa_density_at_its_altitude(cruise):
    rho = float(cruise.model.derived(cruise.x0, cruise.u0)["air_density"])
    assert rho == pytest.approx(float(StandardAtmosphere().density_at(1000.0)), rel=1e-12)
    assert rho == pytest.approx(1.1117, abs=5e-5)  # US 1976 Table I at 1000 m
    assert cruise.start_altitude == 1000.0 and cruise.start_airspeed == pytest.approx(20.0)


def test_trim_at_altitude_is_the_constant_density_trim_in_that_air(cruise):
    # below the pressure height (1500 m) the net lift is the weight, so the ISA airship at
    # 1000 m is the paper's airship in air of density rho(1000 m): the same trim, and not the
    # sea-level one
    rho = float(StandardAtmosphere().density_at(1000.0))
    thin = normal_model(AirshipParams.as500().replace(air_density=rho))
    x, u = _level_trim(thin, cruise, 1000.0)
    np.testing.assert_allclose(cruise.x0, x, atol=1e-8)
    np.testing.assert_allclose(cruise.u0, u, atol=1e-8)
    sea = normal_model(AirshipParams.as500())
    _, u_sea = _level_trim(sea, cruise, 1000.0)
    assert abs(u_sea[0] - cruise.u0[0]) > 0.5  # thrust, N: the drag follows the density


def test_level_cruise_is_steady_at_its_start(cruise):
    frozen = cruise.model.with_frozen_fuel()
    xdot = frozen.xdot(cruise.x0, cruise.u0, np.zeros(6))
    lay = frozen.layout.state
    assert np.abs(xdot[lay.indices("velocity", "rates")]).max() < 1e-8
    assert abs(xdot[lay.index("z")]) < 1e-8  # level
    assert cruise.hold == ("altitude", "airspeed")
    assert cruise.channels["pitch"].band == pytest.approx(0.5 * DEG)
    assert cruise.channels["altitude"].band == 5.0


def test_above_the_pressure_height_the_cruise_carries_the_buoyancy_deficit(cruise):
    # gas filling the envelope at sea level: at 1000 m the airship is m g (1 - 0.9075) heavy
    # and the trim pitches up by a degree to carry it by lift
    low = level_cruise_task(duration=100.0, pressure_height=0.0)
    assert low.model.params.atmosphere.pressure_height == 0.0
    assert low.x0[low.model.index("theta")] > cruise.x0[cruise.model.index("theta")] + DEG
    frozen = low.model.with_frozen_fuel()
    xdot = frozen.xdot(low.x0, low.u0, np.zeros(6))
    assert np.abs(xdot[frozen.layout.state.indices("velocity", "rates")]).max() < 1e-8


def test_station_keeping_starts_at_rest_over_its_point_in_its_wind(station):
    lay = station.model.layout.state
    W = station.wind(station.x0[lay.slice("position")], 0.0)[0]
    # power law: 5 m/s at 10 m, exponent 1/7, at 50 m, from the north
    np.testing.assert_allclose(W, [-5.0 * 5.0 ** (1 / 7), 0.0, 0.0], atol=1e-12)
    s = lay.split(station.x0)
    R = np.asarray(rotation_body_from_ned(s["phi"], s["theta"], s["psi"]), dtype=float)
    ground = R.T @ station.x0[lay.slice("velocity")] + W  # NED, m/s
    np.testing.assert_allclose(ground, 0.0, atol=1e-9)
    for name in ("north", "east", "altitude"):
        ref = station.channels[name].reference
        assert ref.rate == 0.0
    assert station.channels["north"].reference.value == 0.0
    assert station.channels["altitude"].reference.value == 50.0
    assert station.start_altitude == 50.0


def test_station_keeping_holds_its_point_in_its_wind_for_a_short_flight(station):
    res = run_closed_loop(
        station, fixed_gain_lqr(station), in_mission_wind(station, Condition("calm"))
    )
    d = station_distance(station, res.trajectory)
    assert d.max() < 0.05  # m: the trim flies at ground speed 0 in the mean wind
    # without the mission's wind the same airship flies off north at its airspeed
    calm = run_closed_loop(station, fixed_gain_lqr(station), Condition("calm"))
    assert station_distance(station, calm.trajectory)[-1] > 300.0
    np.testing.assert_allclose(
        replay_commands(res).matrix(station.model.state_names),
        res.trajectory.matrix(station.model.state_names),
        atol=1e-6,
    )


@pytest.fixture(scope="module")
def station_hold():
    return station_keeping_task(duration=400.0, hold_position=1.0)


def test_the_position_hold_designs_the_lqrs_on_the_north_position(station, station_hold):
    assert station.hold == ("altitude", "airspeed")  # the default: the airspeed of the wind
    assert station_hold.hold == ("altitude", "north")
    sch = fixed_gain_lqr(station_hold).schedule
    assert sch.states == ("x", "z", "theta", "u", "w", "q")
    assert sch.outputs == ("altitude", "north")
    assert sch.x_op[0, 0] == 0.0  # over the point
    # the operating point is the start: the trim at the wind's airspeed over the point
    u = station_hold.model.index("u")
    assert sch.x_op[0, sch.states.index("u")] == pytest.approx(station_hold.x0[u], rel=1e-9)
    assert sch.weights["states"]["x"] == station_hold.options["radius"]  # its channel's scale
    assert sch.weights["integrals"]["north"] == pytest.approx(100.0 * 10.0)  # m s
    assert sch.spectral_radius()[0] < 1.0
    K = sch.K[0]
    assert abs(K[0, 0]) > 0.0 and abs(K[0, -1]) > 0.0  # thrust on north and its integral
    with pytest.raises(InputError, match="hold_position must be 0 or 1"):
        station_keeping_task(duration=100.0, hold_position=0.5)
    assert parse_task_options("station-keeping", ["hold_position=1"]) == (("hold_position", 1.0),)


def test_the_position_hold_brings_the_airship_back_after_a_gust(station_hold):
    # the paper's gust from 50 s on a 400 s flight: the airspeed hold is blown back and stays
    # there; the position hold comes back to the point
    gust = (PAPER_GUST[0], 50.0, PAPER_GUST[2])

    def flight(task):
        res = run_closed_loop(
            task, fixed_gain_lqr(task), in_mission_wind(task, Condition("gust", gust=gust))
        )
        return res.trajectory.t, station_distance(task, res.trajectory)

    t, held = flight(station_hold)
    assert held[t < 50.0].max() < 0.05  # m: over the point before the gust
    assert held.max() > station_hold.options["radius"]  # the gust blows it out of the radius
    assert held[t >= 300.0].max() < 3.0 and held[-1] < 1.0  # m: back over the point
    t, airspeed = flight(station_keeping_task(duration=400.0))
    assert airspeed[-1] > 40.0  # m: holding the airspeed, it stays where the gust left it


def test_the_predictive_controllers_know_the_mean_wind_not_the_gust(station):
    assert station.forecast is station.wind
    assert nmpc_problem(station, 10.0, 100.0).wind is station.wind
    blind = station_keeping_task(duration=100.0, forecast=0.0)
    assert blind.forecast is None and blind.wind is not None
    assert nmpc_problem(blind, 10.0, 100.0).wind is None
    assert level_cruise_task(duration=100.0).forecast is None
    with pytest.raises(InputError, match="forecast must be 0 or 1"):
        station_keeping_task(duration=100.0, forecast=0.5)
    with pytest.raises(InputError, match="forecast must be a WindField or a WindProfile"):
        dataclasses.replace(station, forecast=3.0)


def test_mission_condition_adds_the_ambient_wind_to_the_gust(station):
    gust = in_mission_wind(station, Condition("gust", gust=PAPER_GUST))
    assert isinstance(gust, MissionCondition) and gust.key == "mission-wind+gust"
    pos = [0.0, 0.0, -50.0]
    ambient = station.wind(pos, 510.0)[0]
    W = as_field(gust.wind(50.0, 6.0))(pos, 510.0)[0]
    assert W[0] == pytest.approx(ambient[0] - 10.0, abs=1e-12)  # the gust's peak at 510 s
    calm = in_mission_wind(station, Condition("calm"))
    assert calm.wind(50.0, 6.0) is station.wind and calm.key == "mission-wind"
    plain = Condition("calm")
    assert in_mission_wind(level_cruise_task(duration=100.0), plain) is plain


def _rho_slope(h):
    """dρ/dh of the ISA troposphere by hand: ρ' = −ρ (g0/(R T) + L/T) (dH/dh)."""
    isa = StandardAtmosphere()
    H = EARTH_RADIUS * h / (EARTH_RADIUS + h)
    T = 288.15 - 0.0065 * H
    rho = float(isa.density(H))
    return -rho * (G0 / (R_AIR * T) - 0.0065 / T) * (EARTH_RADIUS / (EARTH_RADIUS + h)) ** 2


def test_the_envelope_allows_the_climb_rate_its_valves_can_vent():
    rule = EnvelopeRule.of(AirshipParams.example("as500_ballonets"))
    isa = StandardAtmosphere()
    limit = rule.max_climb_rate(isa, 20.0, 1000.0)
    assert limit == pytest.approx(0.06 / (15.0 * abs(_rho_slope(20.0))), rel=1e-9)
    assert rule.max_descent_rate(isa, 20.0, 1000.0) == pytest.approx(limit * 0.04 / 0.06)
    hp = rule.highest_pressure_height(isa, 20.0)  # full ballonets: the gas fills 80 %
    assert float(isa.density_at(hp)) == pytest.approx(0.8 * float(isa.density_at(20.0)))
    task = climb_task(duration=100.0)
    ref = task.channels["altitude"].reference
    assert isinstance(ref, Ramp) and 0 < ref.rate <= task.options["max_climb_rate"]
    assert task.options["max_climb_rate"] == pytest.approx(limit, rel=1e-12)
    assert ref([0.0, ref.end, 4000.0]).tolist() == pytest.approx([20.0, 1000.0, 1000.0])
    out = task.model.derived(task.x0, task.u0)
    climb = out["airspeed"] * math.sin(float(task.x0[task.model.index("theta")] - out["alpha"]))
    assert float(climb) == pytest.approx(2.0, rel=1e-8)  # the start is the steady climb
    # valves of 2 g/s in all allow 0.002 / (15 |rho'(20 m)|) = 1.14 m/s: 2 m/s is refused
    slow = EnvelopeRule(15.0, 3.0, 0.002, 0.002)
    with pytest.raises(InputError, match=r"climb_rate \(m/s\) must lie in \(0, 1.14\]"):
        climb_task(duration=100.0, envelope=slow)
    assert climb_task(duration=100.0, envelope=slow, climb_rate=1.0).options["climb_rate"] == 1.0


def test_the_envelope_refuses_a_ceiling_or_pressure_height_it_cannot_give():
    with pytest.raises(InputError, match=r"ceiling .* below pressure_height"):
        climb_task(duration=100.0, ceiling=1600.0)
    with pytest.raises(InputError, match=r"pressure_height \(m\) must lie in \[0, 2"):
        climb_task(duration=100.0, pressure_height=3000.0, ceiling=2500.0)
    with pytest.raises(InputError, match="needs ballonets"):
        EnvelopeRule.of(AirshipParams.as500())


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: level_cruise_task(altitude=5000.0), r"level-cruise option altitude \(m\) must "),
        (lambda: level_cruise_task(speed=3.0), r"unknown option\(s\) \['speed'\]"),
        (lambda: station_keeping_task(wind_speed=-1.0), r"wind_speed \(m/s\) must lie in \[1, 10"),
        (lambda: level_cruise_task(("T_main", "delta_e", "gamma")), "no --gamma"),
        (lambda: parse_task_options("cruise", ["altitude=3"]), "takes no options"),
        (lambda: parse_task_options("climb", ["ceiling"]), "NAME=VALUE"),
        (lambda: parse_task_options("climb", ["ceiling=a"]), r"ceiling \(m\) must lie in"),
        (lambda: parse_task_options("climb", ["ceiling=5", "ceiling=6"]), "given twice"),
        (lambda: parse_task_options("climb", ["roof=5"]), "no option 'roof'"),
    ],
)
def test_bad_task_options_are_one_line_input_errors(call, message):
    with pytest.raises(InputError, match=message) as info:
        call()
    assert "\n" not in str(info.value)


def test_every_named_task_builds_with_the_registry_signature():
    for name in TASKS.names():
        task = TASKS.get(name)(("T_main", "delta_e"), 100.0)
        assert task.duration == 100.0 and {"pitch", "altitude", "airspeed"} <= set(task.channels)
    assert set(task_options("station-keeping")) >= {"altitude", "wind_speed", "radius"}
    assert parse_task_options("level-cruise", ["altitude=500", "airspeed=15"]) == (
        ("altitude", 500.0),
        ("airspeed", 15.0),
    )


def test_planning_bounds_take_an_altitude_band_and_keep_their_default():
    params = missions.mission_params()
    plain = planning_bounds(params, thrust_headroom=1.25)
    assert "altitude" not in plain
    banded = planning_bounds(params, thrust_headroom=1.25, altitude=(995.0, 1005.0))
    assert banded.pop("altitude") == (995.0, 1005.0) and banded == plain
    with pytest.raises(InputError, match="atmosphere's range"):
        planning_bounds(params, altitude=(0.0, 40000.0))
    with pytest.raises(InputError, match="low < high"):
        planning_bounds(params, altitude=(1005.0, 995.0))


def test_the_level_cruise_plan_holds_its_altitude_band_in_the_simulator():
    prob = level_cruise_problem(horizon=300.0, n_intervals=10)
    assert [(p.name, p.lower, p.upper) for p in prob.path_constraints] == [
        ("altitude", 995.0, 1005.0)
    ]
    plan = prob.solve()
    assert plan.stats.success
    flown = replay(prob.model, plan, prob.x0, output_step=1.0)
    assert np.abs(-flown["z"] - 1000.0).max() < 5.0
    assert np.abs(flown["airspeed"] - 20.0).max() < 0.5


def test_the_climb_plan_stays_under_its_ceiling_in_the_simulator():
    prob = climb_problem(horizon=300.0, n_intervals=15, ceiling=200.0)
    assert [(p.name, p.lower, p.upper) for p in prob.path_constraints] == [
        ("altitude", 15.0, 205.0)
    ]
    plan = prob.solve()
    assert plan.stats.success
    flown = replay(prob.model, plan, prob.x0, output_step=1.0)
    h = -flown["z"]
    assert h.max() < 205.0 and h[-1] == pytest.approx(200.0, abs=5.0)
    measured = mission_measures(prob, flown)  # what ocp climb-to-ceiling reports
    ramp = np.minimum(20.0 + 2.0 * flown.t, 200.0)  # the climb's reference: 2 m/s from 20 m
    assert measured["max_altitude_error"] == (pytest.approx(np.abs(h - ramp).max()), "m")
    assert measured["highest_altitude"] == (h.max(), "m")
    fuel = flown["m_fuel_1"][0] - flown["m_fuel_1"][-1]
    assert measured["fuel_used"] == (pytest.approx(fuel), "kg") and fuel > 0


def test_scheduled_lqr_designs_on_the_climb_trims():
    task = climb_task(duration=100.0)
    lqr = scheduled_lqr(task, fuel_fractions=[1.0, 0.9])
    assert lqr.schedule.reference["altitude"] == [20.0, 2.0]
    assert (lqr.schedule.spectral_radius() < 1).all()


# ----------------------------------------------------------------------------- the targets
@functools.cache
def _flight(task_name: str, controller: str, condition: str, **options):
    """A full-duration closed loop of a mission (its ``options``) on 1 s samples, checked
    against the replay of its logged commands: ``(task, result)``."""
    task = TASKS.get(task_name)(("T_main", "delta_e"), 5000.0, **options)
    gust = PAPER_GUST if condition == "gust" else None
    cond = in_mission_wind(task, Condition(condition, gust=gust))
    res = run_closed_loop(task, build_controller(controller, task), cond, output_step=1.0)
    assert np.diff(res.trajectory.t).max() <= 1.0 + 1e-9
    states = task.model.state_names
    np.testing.assert_allclose(
        replay_commands(res).matrix(states), res.trajectory.matrix(states), atol=1e-6
    )
    return task, res


#: The rows of the Missions table of docs/control.md: (mission, controller) -> the flight.
_ROWS = {
    ("level cruise at 1000 m", "scheduled LQR"): ("level-cruise", "scheduled-lqr", "calm"),
    ("level cruise at 1000 m", "NMPC"): ("level-cruise", "nmpc", "calm"),
    ("station keeping, mean wind", "scheduled LQR"): ("station-keeping", "scheduled-lqr", "calm"),
    ("station keeping, mean wind + the paper's gust", "scheduled LQR"): (
        "station-keeping",
        "scheduled-lqr",
        "gust",
    ),
    ("station keeping, mean wind + the paper's gust", "NMPC"): ("station-keeping", "nmpc", "gust"),
    ("station keeping, mean wind, position held", "scheduled LQR"): (
        "station-keeping",
        "scheduled-lqr",
        "calm",
        {"hold_position": 1.0},
    ),
    ("station keeping, mean wind + the paper's gust, position held", "scheduled LQR"): (
        "station-keeping",
        "scheduled-lqr",
        "gust",
        {"hold_position": 1.0},
    ),
    ("climb to 1000 m", "scheduled LQR"): ("climb", "scheduled-lqr", "calm"),
    ("climb to 1000 m", "NMPC"): ("climb", "nmpc", "calm"),
}


@pytest.mark.slow
def test_the_missions_table_of_the_control_docs():
    """Every number of docs/control.md's Missions table, measured on the 1 s samples."""
    _, *rows = table(DOCS / "control.md", "| mission, condition | controller | max pitch error |")
    assert {(r[0], r[1]) for r in rows} == set(_ROWS)
    pairs = []
    for row in rows:
        task_name, controller, condition, *options = _ROWS[(row[0], row[1])]
        task, res = _flight(task_name, controller, condition, **(options[0] if options else {}))
        traj, e = res.trajectory, task.errors(res.trajectory)
        late = traj.t >= 1000.0
        pitch, alt = np.degrees(np.abs(e["pitch"])), np.abs(e["altitude"])
        fuel = traj["m_fuel_1"][0] - traj["m_fuel_1"][-1]
        measured = [(row[2], pitch.max()), (row[3], alt.max()), (row[6], fuel)]
        if "east" in e:
            d = station_distance(task, traj)
            measured += [(row[4], d.max()), (row[5], d[late].max())]
        else:
            after = numbers(row[5])
            pairs.append((f"{row[:2]} late pitch", after[0], pitch[late].max(), 1e-3))
            pairs.append((f"{row[:2]} late altitude", after[1], alt[late].max(), 1e-3))
        pairs += [(f"{row[:2]} {c}", numbers(c)[0], v, 1e-3) for c, v in measured]
        assert (row[7] == "yes") == task.within_band(e), row
    assert mismatches(pairs) == []


@pytest.mark.slow
def test_scheduled_lqr_holds_the_level_cruise_at_1000_m_through_the_burn():
    task, res = _flight("level-cruise", "scheduled-lqr", "calm")
    e = task.errors(res.trajectory)
    late = res.trajectory.t >= 1000.0
    assert np.abs(e["pitch"][late]).max() <= 0.5 * DEG
    assert np.abs(e["altitude"][late]).max() <= 5.0
    assert task.within_band(e)  # from the start
    fuel = res.trajectory["m_fuel_1"]
    assert fuel[0] - fuel[-1] > 0.8  # kg: through the burn


@pytest.mark.slow
def test_station_keeping_nmpc_returns_to_its_point_after_the_paper_gust():
    task, res = _flight("station-keeping", "nmpc", "gust")
    d = station_distance(task, res.trajectory)
    t = res.trajectory.t
    assert d[t < 500.0].max() < 0.01  # at rest over the point in the mean wind
    assert d[t >= 600.0].max() < task.options["radius"]
    assert d[t >= 1000.0].max() < 0.01


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="the paper's gust blows the airship 50 m back (NMPC; 76 m with the scheduled LQR): "
    "a controller that learns of the gust at its onset stays no closer than 12.95 m with the "
    "thrust's 0.5 N/s (cases.station_bound), docs/control.md, Missions",
)
def test_station_keeping_within_its_radius_through_the_paper_gust():
    task, res = _flight("station-keeping", "nmpc", "gust")
    assert station_distance(task, res.trajectory).max() <= task.options["radius"]


@pytest.mark.slow
def test_scheduled_lqr_keeps_the_station_in_the_mean_wind_and_loses_it_in_the_gust():
    task, calm = _flight("station-keeping", "scheduled-lqr", "calm")
    assert station_distance(task, calm.trajectory).max() < 0.05
    _, gust = _flight("station-keeping", "scheduled-lqr", "gust")
    d = station_distance(task, gust.trajectory)
    assert d.max() > 50.0 and d[-1] > 40.0  # no position feedback: it does not come back
    held, back = _flight("station-keeping", "scheduled-lqr", "gust", hold_position=1.0)
    d, t = station_distance(held, back.trajectory), back.trajectory.t
    assert d.max() > held.options["radius"]  # the gust still blows it out of the radius
    assert d[t >= 600.0].max() < held.options["radius"] and d[t >= 1000.0].max() < 0.1


@pytest.mark.slow
def test_the_climb_reaches_its_ceiling_and_holds_it():
    task, nmpc = _flight("climb", "nmpc", "calm")
    assert task.within_band(task.errors(nmpc.trajectory))  # within ±5 m throughout
    _, lqr = _flight("climb", "scheduled-lqr", "calm")
    e = task.errors(lqr.trajectory)["altitude"]
    t = lqr.trajectory.t
    assert np.abs(e[t < 480.0]).max() < 1.5  # on the ramp
    assert 30.0 < np.abs(e).max() < 80.0  # the level-off overshoot (docs/control.md)
    assert np.abs(e[t >= 1000.0]).max() < 1.0
    assert -lqr.trajectory["z"][-1] == pytest.approx(1000.0, abs=1.0)


# ----------------------------------------------------------------------------- the study job
RESULTS = DOCS / "results" / "missions"


def _job_case(task, condition, values, duration=40.0, **table):
    """One case of the ``closed_loop`` job on the mission airship: its outputs."""
    from airship_casadi.studies.jobs import get_job

    job = get_job("closed_loop")
    params = missions.mission_params()
    settings = job.settings(
        {"task": task, "duration": duration, "condition": condition, **table}, "t", params
    )
    job.check_values(settings, values)
    return job.run(job.prepare(params, settings, False, {}), settings, values)


def test_the_study_airship_is_the_missions_airship():
    assert AirshipParams.load_toml(RESULTS / "mission_airship.toml") == missions.mission_params()


def test_the_study_job_flies_station_keeping_in_its_own_wind(station):
    got = _job_case("station-keeping", "calm", {"controller": "fixed-lqr"})
    task = station_keeping_task(duration=40.0)
    res = run_closed_loop(task, fixed_gain_lqr(task), in_mission_wind(task, Condition("calm")))
    assert res.condition.key == "mission-wind"
    assert got["loop.max_north_error_m"] == run_metrics(res)["max_north_error_m"]
    assert got["loop.max_north_error_m"] < 0.05  # at rest over the point in the mean wind
    still = run_closed_loop(task, fixed_gain_lqr(task), Condition("calm"))  # no wind: it drifts
    assert run_metrics(still)["max_north_error_m"] > 10 * got["loop.max_north_error_m"]


def test_the_study_job_takes_the_turbulence_scales_of_the_current_altitude():
    values = {"controller": "fixed-lqr", "turbulence.seed": 3, "turbulence.w20": 5.0}
    table = {"scales": "altitude", "altitudes": [25.0, 100.0]}
    got = _job_case("station-keeping", "turbulence", values, duration=10.0, **table)
    task = station_keeping_task(duration=10.0)
    cond = Condition("turbulence", w20=5.0, scales="altitude", altitudes=(25.0, 100.0))
    res = run_closed_loop(task, fixed_gain_lqr(task), in_mission_wind(task, cond), seed=3)
    assert got["loop.max_altitude_error_m"] == run_metrics(res)["max_altitude_error_m"]
    start = _job_case("station-keeping", "turbulence", values, duration=10.0)  # the start's scales
    assert start["loop.max_altitude_error_m"] != got["loop.max_altitude_error_m"]


@pytest.mark.parametrize(
    "table, message",
    [
        ({"scales": "current"}, r"t\.scales must be one of \['start', 'altitude'\]"),
        ({"scales": "altitude", "altitudes": [100.0]}, r"t\.altitudes must be \[\] or \[low"),
        ({"altitudes": [25.0, 100.0]}, r"t\.altitudes needs scales = 'altitude'"),
        ({"scales": "altitude", "altitudes": [25.0, 9000.0]}, r"dryden altitudes must be"),
    ],
)
def test_the_study_job_refuses_bad_turbulence_scales(table, message):
    from airship_casadi.studies.jobs import get_job

    table = {"task": "station-keeping", "condition": "turbulence", "duration": 40.0, **table}
    with pytest.raises(InputError, match=message):
        get_job("closed_loop").settings(table, "t", missions.mission_params())


@pytest.mark.slow
@pytest.mark.parametrize("mission", ["level_cruise", "station_keeping", "climb"])
def test_the_cost_study_specs_fly_what_docs_control_says(mission):
    """docs/control.md, "What the fuel burn costs on the missions": four controllers, 5000 s,
    T_s = 1000 s, calm, the paper's gust, and turbulence at W20 = 5 and 10 m/s with 20 seeds,
    the scales of the current altitude."""
    from airship_casadi.studies import load_spec

    controllers = ["fixed-lqr", "lqr-scheduled-ff", "scheduled-lqr", "nmpc"]
    for condition in ("calm", "gust", "turbulence"):
        spec = load_spec(RESULTS / f"{mission}_{condition}.toml")
        s = spec.settings
        assert (s["task"], s["duration"], s["settling_time"]) == (
            mission.replace("_", "-"),
            5000.0,
            1000.0,
        )
        assert s["condition"] == condition and list(s["gust"]) == list(PAPER_GUST)
        cases = spec.cases()
        assert sorted({c["controller"] for c in cases}) == sorted(controllers)
        if condition == "turbulence":
            assert s["scales"] == "altitude"
            assert {c["turbulence.w20"] for c in cases} == {5.0, 10.0}
            assert {c["turbulence.seed"] for c in cases} == set(range(20)) and len(cases) == 160
