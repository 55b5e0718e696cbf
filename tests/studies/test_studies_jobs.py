"""The study jobs compute what the library computes directly, case by case."""

from __future__ import annotations

import numpy as np
import pytest

from airship_casadi import AirshipModel, AirshipParams, Linearizer, Trimmer, TrimSpec, simulate
from airship_casadi.cases import problems
from airship_casadi.cases.scenarios import scenario
from airship_casadi.linearize import linearize_trims
from airship_casadi.modes import modes_of
from airship_casadi.studies import StudySpec
from airship_casadi.studies.fields import with_parameters
from airship_casadi.studies.jobs import run_chunk
from airship_casadi.studies.run import chunk_cases
from airship_casadi.wind import DrydenTurbulence, OneMinusCosineGust, SteadyWind


def outcomes(spec: StudySpec, size: int = 50) -> dict[int, object]:
    return {
        o.index: o for c in chunk_cases(spec, list(range(spec.n_cases)), size) for o in run_chunk(c)
    }


def test_modes_case_is_trim_then_modes_of_the_burning_model():
    spec = StudySpec.from_dict(
        {
            "job": "modes",
            "modes": {"airspeed": 15.0, "flight_path_angle": 0.0, "free": ["T_main", "delta_e"]},
            "grid": {"tank.x": [0.9], "fuel_fraction": [0.8, 0.0]},
        }
    )
    got = outcomes(spec)
    assert got[0].status == "ok" and got[0].error is None
    # the same case, computed directly
    params = with_parameters(spec.params, {"tank.x": 0.9})
    trim = Trimmer(params).solve(
        TrimSpec(0.8, airspeed=15.0, flight_path_angle=0.0, free=("T_main", "delta_e"))
    )
    lm = linearize_trims([trim], Linearizer(AirshipModel(params))).reduce(
        ("position", "heading", "fuel")
    )
    modes = modes_of(lm)[0]
    pendulum = next(m for m in modes if m.name == "pitch pendulum")
    out = got[0].outputs
    assert (
        out["trim.theta"] == trim.state["theta"] and out["trim.delta_e"] == trim.control["delta_e"]
    )
    assert out["pitch_pendulum.damping"] == pendulum.damping
    assert out["pitch_pendulum.frequency"] == pendulum.natural_frequency
    assert out["modes.max_real"] == max(m.eigenvalue.real for m in modes)
    assert out["modes.stable"] is (out["modes.max_real"] < 0)
    # an empty tank cannot be trimmed at 15 m/s within the elevator's bounds: a row with the error
    assert got[1].status == "failed" and got[1].outputs == {}
    assert (
        got[1].error.startswith("SolverError: no trim for fuel fraction 0")
        and "\n" not in got[1].error
    )


def test_scenario_case_flies_the_window_in_shifted_turbulence():
    spec = StudySpec.from_dict(
        {
            "job": "scenario",
            "scenario": {
                "integrator": {"method": "rk4", "rk4_max_step": 0.1},
                "turbulence": {"n_modes": 8},
            },
            "grid": {"turbulence.seed": [3, 4], "gust.amplitude": [-6.0]},
        }
    )
    got = outcomes(spec)
    assert [got[i].status for i in (0, 1)] == ["ok", "ok"]
    # directly: the gust case to the window start, then the window in gust + turbulence
    sc = scenario("gust", AirshipParams.as500())
    case = sc.case("Normal")
    rk4 = {"method": "rk4", "rk4_max_step": 0.1}
    before = sc.t_grid[sc.t_grid <= 450.0]
    pre = simulate(case.model, case.x0, before, controls=case.controls, integrator=rk4)
    window = sc.t_grid[(sc.t_grid >= 450.0) & (sc.t_grid <= 550.0)]
    dryden = DrydenTurbulence([1.0] * 3, [533.4] * 3, 20.0, seed=3, n_modes=8)
    shift = SteadyWind(-dryden.evaluate([450.0])[0][0])
    gust = OneMinusCosineGust([-6.0, 0.0, 0.0], 500.0, 20.0)
    traj = simulate(
        case.model,
        pre.matrix(case.model.state_names)[-1],
        window,
        controls=case.controls,
        wind=gust + dryden + shift,
        integrator=rk4,
    )
    out = got[0].outputs
    assert out["theta.max"] == traj["theta"].max() and out["airspeed.std"] == traj["airspeed"].std()
    assert out["altitude.final"] == traj["altitude"][-1]
    assert traj["Wx"][0] == pytest.approx(0.0, abs=1e-12)  # calm at the window start
    assert got[1].outputs["theta.max"] != out["theta.max"]  # another seed, another flight


def test_cases_of_one_airship_share_a_chunk():
    spec = StudySpec.from_dict(
        {"job": "scenario", "grid": {"fuel_fraction": [1.0, 0.5], "gust.amplitude": [-5.0, -10.0]}}
    )
    chunks = chunk_cases(spec, list(range(4)), 10)
    assert [c.context for c in chunks] == [{"fuel_fraction": 1.0}, {"fuel_fraction": 0.5}]
    assert [[i for i, _ in c.cases] for c in chunks] == [[0, 1], [2, 3]]
    assert chunks[0].cases[1][1] == {"gust.amplitude": -10.0}
    smaller = chunk_cases(spec, [0, 1, 3], 1)
    assert [c.cases[0][0] for c in smaller] == [0, 1, 3]


def test_an_airship_that_cannot_be_built_fails_every_case_of_it():
    spec = StudySpec.from_dict(
        {"job": "modes", "grid": {"tank.z": [1.17, 7.0], "tank.capacity": [1.97, 40.0]}}
    )
    got = outcomes(spec)
    # each value alone is valid (the spec checks that), but a 40 kg tank at z = 7 m is too tall
    assert [got[i].status for i in range(4)] == ["ok", "ok", "ok", "failed"]
    assert got[3].error.startswith("ParameterError: tanks['main'] box")


def test_ocp_case_is_the_named_problem_solved_and_replayed():
    spec = StudySpec.from_dict(
        {
            "job": "ocp",
            "ocp": {"problem": "gust", "n_intervals": 12, "horizon": 60.0},
            "grid": {"gust.start": [20.0]},
        }
    )
    out = outcomes(spec)[0].outputs
    model = problems.normal_model()
    prob = problems.gust(
        model,
        start=problems.steady_start(model),
        n_intervals=12,
        horizon=60.0,
        wind=OneMinusCosineGust([-10.0, 0.0, 0.0], 20.0, 20.0),
    )
    plan = prob.solve()
    assert out["plan.status"] == "Solve_Succeeded"
    assert out["plan.objective"] == plan.stats.objective
    assert out["plan.iterations"] == plan.stats.iterations
    assert out["plan.delta_e.max"] == plan.control("delta_e").max()
    # the plan holds in the independent simulator: the pitch stays near the start's
    assert 0 < out["replay.max_pitch_deviation"] < np.radians(5.0)


def test_ocp_case_plans_through_a_wind_field():
    """A study's ocp job takes a wind field: the plan is the named problem solved in that field
    (a linear shear, which depends on position), and it holds on the replay in the same field."""
    from airship_casadi.wind import load_field

    shear = "linear_shear(gradient=[[1e-4, 0, 0], [0, 0, 0], [0, 0, 0]])"
    spec = StudySpec.from_dict(
        {
            "job": "ocp",
            "ocp": {"problem": "cruise", "n_intervals": 8, "horizon": 200.0, "wind_field": shear},
            "grid": {"effort_weight": [1.0]},
        }
    )
    out = outcomes(spec)[0].outputs
    model = problems.normal_model()
    field = load_field(shear)
    prob = problems.cruise(
        model,
        start=problems.steady_start(model),
        n_intervals=8,
        horizon=200.0,
        effort_weight=1.0,
        wind=field,
    )
    plan = prob.solve()
    calm = problems.cruise(
        model, start=problems.steady_start(model), n_intervals=8, horizon=200.0, effort_weight=1.0
    ).solve()
    assert out["plan.status"] == "Solve_Succeeded"
    # the worker's NLP is built in its own process order: equal to round-off, not bit for bit
    assert out["plan.objective"] == pytest.approx(plan.stats.objective, rel=1e-9)
    # the field changed the plan
    assert abs(plan.stats.objective - calm.stats.objective) > 1e-3 * calm.stats.objective
    assert 0 < out["replay.max_pitch_deviation"] < np.radians(5.0)


def test_closed_loop_case_is_the_controller_flying_the_task():
    from airship_casadi.cases.cruise import cruise_task
    from airship_casadi.control import Condition, build_controller, run_closed_loop, run_metrics

    spec = StudySpec.from_dict(
        {
            "job": "closed_loop",
            "closed_loop": {"condition": "gust", "duration": 100.0, "gust": [-8.0, 40.0, 20.0]},
            "grid": {"controller": ["fixed-lqr", "uncontrolled"], "gust.amplitude": [-10.0]},
        }
    )
    got = outcomes(spec)
    assert [got[i].status for i in (0, 1)] == ["ok", "ok"]
    task = cruise_task(duration=100.0)
    ctrl = build_controller("fixed-lqr", task)
    gust = Condition("gust", gust=(-10.0, 40.0, 20.0))
    metrics = run_metrics(run_closed_loop(task, ctrl, gust))
    out = got[0].outputs
    assert out["loop.max_pitch_error_deg"] == metrics["max_pitch_error_deg"]
    assert out["loop.fuel_used_kg"] == metrics["fuel_used_kg"]
    assert "loop.wall_time_s" not in out and "loop.solve_time_median_ms" not in out
    # the controller holds the pitch better than the held controls do
    assert out["loop.max_pitch_error_deg"] < got[1].outputs["loop.max_pitch_error_deg"]
    with pytest.raises(
        ValueError, match=r"^grid\.turbulence\.seed\[0\] = 1: turbulence\.seed needs"
    ):
        StudySpec.from_dict({"job": "closed_loop", "grid": {"turbulence.seed": [1]}})
    with pytest.raises(ValueError, match=r"^grid\.controller\[0\] must be one of"):
        StudySpec.from_dict({"job": "closed_loop", "grid": {"controller": ["pid"]}})


@pytest.mark.parametrize(
    ("job", "table", "message"),
    [
        ("scenario", {"dt": 5.0}, r"^scenario\.dt must be a number in \(0, 1\] s"),
        ("scenario", {"dt": True}, r"^scenario\.dt must be a number in \(0, 1\] s"),
        ("closed_loop", {"output_step": 2.0}, r"^closed_loop\.output_step must be a number in"),
    ],
)
def test_job_metrics_need_a_dense_output(job, table, message):
    """Extremes and errors are measured on the output samples: a step over 1 s is refused when
    the spec is read, before any case runs."""
    with pytest.raises(ValueError, match=message):
        StudySpec.from_dict({"job": job, job: table, "grid": {}})


def test_scenario_case_in_a_wind_field():
    """A field replaces the case's wind (a gust axis adds to it); the case's own gust written as
    a uniform field flies as the case does."""
    from airship_casadi.wind import load_field

    rk4 = {"method": "rk4", "rk4_max_step": 0.2}
    layer = "boundary_layer(speed=4, height=10, direction_deg=90)"
    spec = StudySpec.from_dict(
        {
            "job": "scenario",
            "scenario": {"integrator": rk4, "wind_field": layer},
            "grid": {"gust.amplitude": [-6.0]},
        }
    )
    out = outcomes(spec)[0].outputs
    sc = scenario("gust", AirshipParams.as500())
    case = sc.case("Normal")
    wind = load_field(layer) + OneMinusCosineGust([-6.0, 0.0, 0.0], 500.0, 20.0)
    before = sc.t_grid[sc.t_grid <= 450.0]
    pre = simulate(case.model, case.x0, before, controls=case.controls, wind=wind, integrator=rk4)
    window = sc.t_grid[(sc.t_grid >= 450.0) & (sc.t_grid <= 550.0)]
    x_start = pre.matrix(case.model.state_names)[-1]
    traj = simulate(case.model, x_start, window, controls=case.controls, wind=wind, integrator=rk4)
    assert out["theta.max"] == traj["theta"].max() and out["altitude.final"] == traj["altitude"][-1]
    assert abs(traj["Wy"]).min() > 3.0  # the crosswind of the layer, at the airship's height

    def case_outputs(settings: dict) -> dict:
        return outcomes(StudySpec.from_dict({"job": "scenario", "scenario": settings}))[0].outputs

    uniform = "gust(amplitude=[-10, 0, 0], start=500, length=20)"
    own, as_field = (
        case_outputs({"integrator": rk4}),
        case_outputs({"integrator": rk4, "wind_field": uniform}),
    )
    assert set(own) == set(as_field)
    for key, value in own.items():
        assert as_field[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key


def test_modes_case_in_a_wind_field(airship):
    """The trim in the field's wind at the trim point, linearised with its gradient; a steady
    uniform field trims as the constant wind does."""
    from airship_casadi.field_trim import FieldLinearizer, trim_in_field
    from airship_casadi.wind import load_field

    request = {"airspeed": 12.0, "flight_path_angle": 0.0, "free": ["T_main", "delta_e"]}
    layer = "boundary_layer(speed=3, height=10)"

    def case_outputs(settings: dict) -> dict:
        spec = StudySpec.from_dict({"job": "modes", "modes": {**request, **settings}})
        got = outcomes(spec)[0]
        assert got.status == "ok", got.error
        return got.outputs

    out = case_outputs({"wind_field": layer})
    params = AirshipParams.as500()
    trim = trim_in_field(Trimmer(params), TrimSpec(**request), load_field(layer))
    lm = FieldLinearizer(airship(params), load_field(layer)).at(trim.x, trim.u)
    modes = modes_of(lm.reduce(("position", "heading", "fuel")))[0]
    assert out["trim.theta"] == trim.state["theta"] and out["trim.T_main"] == trim.control["T_main"]
    assert out["modes.max_real"] == max(m.eigenvalue.real for m in modes)
    steady = case_outputs({"wind": [-3.0, 0.0, 0.0]})
    as_field = case_outputs({"wind_field": "steady(velocity=[-3, 0, 0])"})
    assert out["trim.theta"] != steady["trim.theta"]  # the layer's wind at 20 m is not 3 m/s
    for key in ("trim.theta", "trim.T_main", "trim.delta_e", "modes.max_real"):
        assert as_field[key] == pytest.approx(steady[key], rel=1e-9, abs=1e-12), key


@pytest.mark.parametrize(
    ("job", "table", "message"),
    [
        (
            "modes",
            {"wind_field": "gale(speed=3)"},
            "modes.wind_field: wind field part 1: key 'type'",
        ),
        ("modes", {"wind_field": 3}, "modes.wind_field must be a wind field"),
        (
            "modes",
            {"wind_field": "steady(velocity=[1, 0, 0])", "wind": [1.0, 0.0, 0.0]},
            "modes: give the wind or the wind_field, not both",
        ),
        ("scenario", {"wind_field": "steady(speed=1)"}, "scenario.wind_field: wind field part 1"),
        (
            "ocp",
            {"problem": "climb", "wind_field": "steady(velocity=[1, 0, 0])"},
            "ocp.wind_field: the climb problem takes no wind",
        ),
    ],
)
def test_a_bad_wind_field_setting_is_refused_naming_the_key(job, table, message):
    from airship_casadi.errors import InputError

    with pytest.raises(InputError, match="^" + message.replace("(", r"\(").replace("[", r"\[")):
        StudySpec.from_dict({"job": job, job: table})


def test_closed_loop_flies_the_named_task():
    from airship_casadi.cases.level_flight import level_task
    from airship_casadi.control import build_controller, run_closed_loop, run_metrics

    table = {"task": "level-flight", "duration": 100.0, "settling_time": 50.0}
    spec = StudySpec.from_dict(
        {"job": "closed_loop", "closed_loop": table, "grid": {"controller": ["fixed-lqr"]}}
    )
    (got,) = outcomes(spec).values()
    task = level_task(duration=100.0)
    metrics = run_metrics(run_closed_loop(task, build_controller("fixed-lqr", task)), 50.0)
    assert got.status == "ok"
    assert got.outputs["loop.steady_max_altitude_error_m"] == metrics["steady_max_altitude_error_m"]
    assert got.outputs["loop.settling_time_s"] == 50.0
    with pytest.raises(ValueError, match=r"^closed_loop\.task must be one of"):
        StudySpec.from_dict({"job": "closed_loop", "closed_loop": {"task": "loop"}, "grid": {}})
    # a builder without a model flies its own airship: a case that changes it fails, saying so
    spec = StudySpec.from_dict(
        {
            "job": "closed_loop",
            "closed_loop": {"task": "level-flight", "duration": 100.0},
            "grid": {"tank.capacity": [3.0]},
        }
    )
    (bad,) = outcomes(spec).values()
    assert bad.status != "ok" and "flies its own airship" in bad.error
