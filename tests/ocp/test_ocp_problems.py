"""The named problems at small N: cruise (CM-drift compensation), climb, gust; the infeasible
request; continuity of the solution; warm start; exports."""

import json
import re

import numpy as np
import pytest

from airship_casadi import InputError, SolverError
from airship_casadi.cases import problems
from airship_casadi.ocp import Collocation
from airship_casadi.ocp.replay import replay

DEG = np.pi / 180


@pytest.fixture(scope="module")
def cruise_plan(burning_model, normal_start):
    prob = problems.cruise(burning_model, start=normal_start, horizon=800.0, n_intervals=16)
    return prob, prob.solve(guess=problems.reference_guess(prob))


def test_replay_is_dense_and_restarts_only_where_the_controls_jump(burning_model, cruise_plan):
    """A replay samples every node and at least every second between them; CVODES is restarted
    where the controls change, not at nodes where they stay the same; `check` replays once, at
    the density its bands need, and refuses a coarser one."""
    from airship_casadi.errors import InputError
    from airship_casadi.ocp.replay import check

    prob, plan = cruise_plan
    rep = replay(burning_model, plan, plan.x[0])
    assert np.diff(rep.t).max() <= 1.0 + 1e-9 and set(plan.t) <= set(rep.t)
    assert rep.meta["segments"] == len(plan.u)  # a plan changes its controls at every node
    u = np.repeat(plan.u[::4], 4, axis=0)  # each control held over four intervals
    assert replay(burning_model, (plan.t, u), plan.x[0]).meta["segments"] == len(plan.u) // 4
    solver = prob.solver()
    checked = check(solver, plan)
    np.testing.assert_array_equal(checked.trajectory.t, rep.t)
    np.testing.assert_allclose(
        checked.trajectory.matrix(burning_model.state_names),
        rep.matrix(burning_model.state_names),
        rtol=0,
        atol=1e-12,
    )
    with pytest.raises(InputError, match=r"output_step must be in \(0, 1\] s"):
        check(solver, plan, output_step=50.0)


def test_cruise_holds_pitch_and_path_in_replay(burning_model, normal_start, cruise_plan):
    _prob, plan = cruise_plan
    x0, u0 = normal_start
    _north, alt = problems.reference_path(burning_model, x0)
    rep = replay(burning_model, plan, x0)
    held = replay(burning_model, (plan.t, np.tile(u0, (len(plan.u), 1))), x0)

    theta0 = x0[burning_model.index("theta")]

    def dev(r):
        return (np.abs(r["theta"] - theta0).max(), np.abs(-r["z"] - alt(r.t)).max())

    pitch, height = dev(rep)
    pitch_held, height_held = dev(held)
    assert pitch < 0.5 * DEG and height < 5.0
    assert (
        pitch_held > 2 * pitch and height_held > 2 * height
    )  # the uncompensated flight drifts more
    assert plan.fuel_used() > 0.1  # fuel really burnt (~0.15 kg)
    assert plan.control("delta_e")[-1] < -0.01  # nose-down elevator as the CM moves aft-up


def test_cruise_solution_is_continuous(cruise_plan):
    """The plan's nodes are a trajectory of the planner's own integrator under the plan's
    controls."""
    from airship_casadi.ocp import MultipleShooting

    prob, plan = cruise_plan
    free = plan.u[:, [plan.control_names.index(c) for c in plan.free_controls]]
    x_roll = MultipleShooting().rollout(prob, free)
    theta, z = plan.state_names.index("theta"), plan.state_names.index("z")
    assert np.max(np.abs(x_roll[:, theta] - plan.x[:, theta])) < 1e-6
    assert np.max(np.abs(x_roll[:, z] - plan.x[:, z])) < 1e-3
    assert plan.max_constraint_violation < 1e-6


def test_warm_start_from_previous_plan(cruise_plan):
    prob, plan = cruise_plan
    again = prob.solve(guess=plan)
    assert again.stats.success and again.stats.iterations <= 3 < plan.stats.iterations
    np.testing.assert_allclose(again.u, plan.u, atol=1e-6)


def test_too_tight_elevator_raises_with_status_and_location(burning_model, normal_start):
    prob = problems.cruise(
        burning_model,
        start=normal_start,
        horizon=200.0,
        n_intervals=4,
        pitch_tolerance=0.02 * DEG,
        bounds={"delta_e": (-0.01 * DEG, 0.01 * DEG), "T_main": (19.9, 20.1)},
    )
    with pytest.raises(SolverError) as err:
        prob.solve(guess=problems.reference_guess(prob))
    msg = str(err.value)
    assert err.value.status in ("Infeasible_Problem_Detected", "Restoration_Failed")
    assert "largest violation" in msg and "delta_e" in msg and "hint" in msg
    assert re.search(r"largest violation [0-9.e+-]+ (kg|rad|m|m/s|rad/s) at ", msg)  # in SI units


def test_climb_reaches_target_min_time_faster_than_min_fuel(burning_model, normal_start):
    x0, _ = normal_start
    plans = {}
    for objective in ("time", "fuel"):
        prob = problems.climb(
            burning_model,
            start=normal_start,
            altitude_gain=100.0,
            distance=800.0,
            objective=objective,
            n_intervals=12,
            max_horizon=200.0,
        )
        plans[objective] = plan = prob.solve()
        assert abs(-plan["z"][-1] - (-x0[burning_model.index("z")] + 100.0)) < 1e-3
        assert abs(plan.state("x")[-1] - 800.0) < 1e-2
        assert np.all(np.abs(plan["theta"]) <= 30 * DEG + 1e-6)
        assert np.all(plan.control("T_main") <= 25.0 + 1e-6)
    assert plans["time"].horizon < plans["fuel"].horizon
    assert plans["fuel"].fuel_used() < plans["time"].fuel_used()


def test_gust_plan_beats_held_controls(burning_model, normal_start):
    x0, u0 = normal_start
    wind = problems.fig7_gust(start=20.0)
    prob = problems.gust(burning_model, start=normal_start, wind=wind, horizon=60.0, n_intervals=30)
    plan = prob.solve()
    rep = replay(burning_model, plan, x0, wind=wind)
    held = replay(burning_model, (plan.t, np.tile(u0, (len(plan.u), 1))), x0, wind=wind)

    def pitch(r):
        return np.abs(r["theta"] - x0[burning_model.index("theta")]).max()

    assert pitch(held) > 1 * DEG  # the gust upsets the uncompensated flight
    assert pitch(rep) < 0.5 * pitch(held)
    assert np.ptp(plan.control("T_main")) > 0.5  # thrust used to reject the gust


def test_exports_round_trip(cruise_plan, tmp_path):
    _, plan = cruise_plan
    csv = plan.to_csv(tmp_path / "plan.csv")
    assert csv.read_text().splitlines()[0] == ",".join(
        ("t",) + plan.state_names + plan.control_names
    )
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data[:, 0], plan.t)  # full precision
    delta_e = 1 + len(plan.state_names) + plan.control_names.index("delta_e")
    np.testing.assert_allclose(data[:-1, delta_e], plan.control("delta_e"))
    npz = np.load(plan.to_npz(tmp_path / "plan.npz"))
    np.testing.assert_array_equal(npz["x"], plan.x)
    assert tuple(npz["state_names"]) == plan.state_names
    js = json.loads(plan.to_json(tmp_path / "plan.json").read_text())
    assert (
        js["solver"]["status"] == plan.stats.status
        and js["solver"]["iterations"] == plan.stats.iterations
    )
    np.testing.assert_allclose(js["nodes"]["theta"], plan["theta"])
    assert js["units"]["theta"] == "rad"


def test_rate_limit_and_alpha_path_constraint_hold(burning_model, normal_start):
    """A 20 s pull-up: the elevator may move at most 0.5 deg/s (from its start value) and alpha
    must stay within ±1 deg, although the tracking term asks for a fast 3 deg pitch-up."""
    from airship_casadi.ocp import OptimalControlProblem

    x0, u0 = normal_start
    prob = OptimalControlProblem(burning_model, x0, u0, 20.0, 20, ("T_main", "delta_e"))
    prob.bound_control("delta_e", -0.5, 0.5).bound_control("T_main", 0.0, 25.0)
    prob.limit_rate("delta_e", 0.5 * DEG).path("alpha", -1 * DEG, 1 * DEG)
    prob.track("theta", float(x0[burning_model.index("theta")]) + 3 * DEG, scale=0.1 * DEG)
    plan = prob.solve()
    de = np.r_[u0[burning_model.layout.control.index("delta_e")], plan.control("delta_e")]
    assert np.all(np.abs(np.diff(de)) <= 0.5 * DEG * 1.0 * (1 + 1e-6))  # dt = 1 s
    assert np.isclose(np.abs(np.diff(de)).max(), 0.5 * DEG, rtol=1e-3)  # the limit is active
    alpha = np.arctan2(plan.state("w"), plan.state("u"))
    assert np.all(np.abs(alpha) <= 1 * DEG + 1e-7)


@pytest.mark.slow
def test_cruise_acceptance_5000s(burning_model, normal_start):
    """Issue 5 §5: over 5000 s the replayed plan keeps pitch within ±0.5 deg of the start and
    altitude within ±5 m of the reference path; the uncompensated flight drifts > 5 deg and km."""
    x0, u0 = normal_start
    prob = problems.cruise(burning_model, start=normal_start)
    plan = prob.solve(guess=problems.reference_guess(prob))
    _, alt = problems.reference_path(burning_model, x0)
    rep = replay(burning_model, plan, x0)
    held = replay(burning_model, (plan.t, np.tile(u0, (len(plan.u), 1))), x0)
    theta0 = x0[burning_model.index("theta")]
    assert np.abs(rep["theta"] - theta0).max() < 0.5 * DEG
    assert np.abs(-rep["z"] - alt(rep.t)).max() < 5.0
    assert np.abs(held["theta"] - theta0).max() > 5 * DEG
    assert np.abs(-held["z"] - alt(held.t)).max() > 1000.0


def test_warm_start_from_a_simulation(burning_model, normal_start):
    """A simulated Trajectory (here: the gust flight with held controls) is a valid initial
    guess."""
    from airship_casadi.simulation import simulate

    x0, u0 = normal_start
    wind = problems.fig7_gust(start=20.0)
    prob = problems.gust(burning_model, start=normal_start, wind=wind, horizon=60.0, n_intervals=30)
    sim = simulate(burning_model, x0, prob.node_times, controls=u0, wind=wind)
    plan = prob.solve(guess=sim)
    cold = prob.solve()
    np.testing.assert_allclose(plan.u, cold.u, atol=1e-4)
    with pytest.raises(InputError, match="guess must be"):
        prob.solve(guess=[1, 2, 3])


def test_smoothing_term_reduces_control_steps(burning_model, normal_start):
    from airship_casadi.ocp import OptimalControlProblem

    x0, u0 = normal_start
    steps = []
    for weight in (None, 10.0):
        prob = OptimalControlProblem(burning_model, x0, u0, 20.0, 20, ("T_main", "delta_e"))
        prob.bound_control("delta_e", -0.5, 0.5).bound_control("T_main", 0.0, 25.0)
        prob.track("theta", float(x0[burning_model.index("theta")]) + 3 * DEG, scale=0.1 * DEG)
        if weight:
            prob.smooth("delta_e", weight=weight, scale=1 * DEG)
        de = np.r_[
            u0[burning_model.layout.control.index("delta_e")], prob.solve().control("delta_e")
        ]
        steps.append(np.sum(np.diff(de) ** 2))
    assert steps[1] < 0.5 * steps[0]


def test_exact_and_objective_hessians_find_the_same_plan(cruise_plan):
    """The objective-only Hessian changes Ipopt's path, not the optimum (same KKT point)."""
    prob, plan = cruise_plan  # default for this tracking problem: "objective"
    exact = prob.solve(guess=problems.reference_guess(prob), hessian="exact")
    np.testing.assert_allclose(exact.u, plan.u, atol=1e-5)
    theta = plan.state_names.index("theta")
    np.testing.assert_allclose(exact.x[:, theta], plan.x[:, theta], atol=1e-7)
    with pytest.raises(InputError, match="hessian must be"):
        prob.solve(hessian="bfgs")


def test_iteration_limit_with_controls_on_bounds_says_probably_infeasible(
    burning_model, normal_start
):
    from airship_casadi.ocp import MultipleShooting

    prob = problems.cruise(
        burning_model,
        start=normal_start,
        horizon=200.0,
        n_intervals=4,
        pitch_tolerance=0.02 * DEG,
        bounds={"delta_e": (-0.01 * DEG, 0.01 * DEG), "T_main": (19.9, 20.1)},
        transcription=MultipleShooting(),
    )
    with pytest.raises(SolverError) as err:
        prob.solve(guess=problems.reference_guess(prob), ipopt={"max_iter": 3})
    assert err.value.status == "Maximum_Iterations_Exceeded"
    assert "probably infeasible within the bounds" in str(err.value)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(n_intervals=10**7), "10000000 intervals: .* NLP unknowns"),
        (dict(transcription=Collocation(degree=2, subintervals=10**6)), "NLP unknowns"),
        (dict(horizon=1e9), "a horizon of 1e\\+09 s: .* wind samples"),
    ],
)
def test_a_problem_too_large_for_memory_is_refused_before_it_is_built(
    burning_model, normal_start, kw, match
):
    """Estimated and refused in well under a second (building 10^7 intervals took minutes, then
    std::bad_alloc)."""
    import time

    t0 = time.perf_counter()
    with pytest.raises(InputError, match=match) as err:
        problems.gust(burning_model, start=normal_start, **kw)
    assert "GiB in memory (limit 2 GiB)" in str(err.value)
    assert time.perf_counter() - t0 < 5.0


def test_a_solver_too_large_for_memory_is_refused(burning_model, normal_start):
    prob = problems.gust(burning_model, start=normal_start, n_intervals=2000)
    with pytest.raises(InputError, match="NLP unknowns"):
        prob.solver(Collocation(degree=9, subintervals=20))
