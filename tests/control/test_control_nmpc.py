"""The NMPC: built on the project's re-solvable OCP, commands within the actuator limits at every
step, every step logged, failed and late solves fall back to the shifted previous plan."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from airship_casadi.cases.cruise import ALTITUDE_BAND, PAPER_GUST, PITCH_BAND, cruise_task
from airship_casadi.control import (
    NMPC,
    Condition,
    replay_commands,
    run_closed_loop,
    run_metrics,
)
from airship_casadi.control.nmpc import STATUS_LATE, horizon_intervals, nmpc_problem
from airship_casadi.errors import InputError, SolverError
from airship_casadi.ocp.solver import OcpSolver

HORIZON = 300.0  # s: shorter than the default 600 s, to keep the suite fast


@pytest.fixture(scope="module")
def task():
    return cruise_task(duration=600.0)


@pytest.fixture(scope="module")
def nmpc(task):
    return NMPC(task, horizon=HORIZON)


def test_the_nlp_is_the_projects_ocp(task, nmpc):
    assert isinstance(nmpc.solver, OcpSolver)
    prob = nmpc.problem
    assert prob.N == 30 and prob.horizon == HORIZON
    assert prob.control_bounds == task.limits.bounds and prob.rate_limits == task.limits.rates
    assert [t.name for t in prob.tracking_terms] == ["theta", "altitude", "airspeed"]


def test_the_nlp_starts_from_the_measured_longitudinal_state(task, nmpc):
    x = task.x0.copy()
    lay = task.model.layout.state
    x[lay.indices("longitudinal", "fuel")] += 0.01
    x[lay.indices("lateral")] = 0.02
    start = nmpc.measured(x)
    keep = lay.indices("longitudinal", "fuel")
    np.testing.assert_array_equal(start[keep], x[keep])
    np.testing.assert_array_equal(start[lay.indices("lateral")], task.x0[lay.indices("lateral")])


def test_commands_respect_bounds_and_rates_in_the_gust(task, nmpc):
    """The commands themselves, before the loop's limiter, stay within the bounds and within one
    rate step of what was applied; the gust makes the rates bind."""
    res = run_closed_loop(task, nmpc, Condition("gust", gust=PAPER_GUST))
    log = res.log
    log.check_complete(task.duration)
    assert log.fallbacks == 0 and set(log.status) == {"ok"}
    prev = task.free_part(task.u0)
    for commanded, applied in zip(log.commanded, log.applied):
        assert task.limits.contains(commanded, prev, res.ts, tol=1e-6)
        prev = applied
    # what the limiter clipped is the solver's tolerance, no more
    assert np.abs(log.applied - log.commanded).max() < 1e-6
    steps = np.abs(np.diff(log.applied[:, 0]))
    assert steps.max() == pytest.approx(task.limits.rates["T_main"] * res.ts, rel=1e-4)
    rep = replay_commands(res)
    names = task.model.state_names
    assert np.array_equal(rep.t, res.trajectory.t)
    np.testing.assert_allclose(
        rep.matrix(names), res.trajectory.matrix(names), rtol=1e-6, atol=1e-6
    )


def test_calm_air_600s_within_the_band(task, nmpc):
    m = run_metrics(run_closed_loop(task, nmpc))
    assert m["max_pitch_error_deg"] < 0.05 and m["max_altitude_error_m"] < 0.5
    assert m["within_band"] and m["fallbacks"] == 0 and m["iterations_median"] <= 5


def test_failed_solves_fly_the_shifted_previous_plan(task, nmpc, monkeypatch):
    solve = nmpc.solver.solve
    calls = {"n": 0}

    def flaky(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] % 3 == 0:
            raise SolverError("injected failure", status="Maximum_Iterations_Exceeded")
        return solve(*args, **kwargs)

    monkeypatch.setattr(nmpc.solver, "solve", flaky)
    short = task.with_duration(200.0)
    nmpc.start(short, nmpc.ts)
    u0 = short.free_part(short.u0)
    plans = []
    x = short.x0.copy()
    for k in range(6):
        command = nmpc(10.0 * k, x, u0)
        plans.append((command, nmpc.plan))
        x = nmpc.plan.x[1].copy()  # where the plan flown says the airship will be, a bit lower
        x[short.model.index("z")] += 0.1
    failed = [c for c, _ in plans if c.fallback]
    assert len(failed) == 2 and all(c.status == "Maximum_Iterations_Exceeded" for c in failed)
    # a fallback flies the previous plan's second interval
    for (_, prev_plan), (cmd, _) in itertools.pairwise(plans):
        if cmd.fallback:
            np.testing.assert_allclose(cmd.values, short.free_part(prev_plan.u[1]))
    res = run_closed_loop(short, nmpc)
    assert res.log.fallbacks == 6 and len(res.log) == 20
    assert "shifted previous plan" in res.log.messages[2]


def test_late_solves_fall_back_and_are_counted(task):
    late = NMPC(task, horizon=HORIZON, deadline=1e-9)
    res = run_closed_loop(task.with_duration(100.0), late)
    assert res.log.fallbacks == 10 and res.log.statuses == {STATUS_LATE: 10}
    assert "no previous plan" in res.log.messages[0]  # nothing to fall back on: held
    np.testing.assert_array_equal(res.log.applied, np.tile(task.free_part(task.u0), (10, 1)))


def test_the_horizon_must_be_whole_samples(task):
    with pytest.raises(InputError, match="whole number"):
        nmpc_problem(task, ts=10.0, horizon=95.0)
    with pytest.raises(InputError, match="ts = 10 s"):
        NMPC(task, horizon=HORIZON).start(task, 5.0)


@pytest.mark.slow
def test_calm_air_5000s_nmpc_holds_the_band():
    task = cruise_task()
    res = run_closed_loop(task, NMPC(task))
    e = res.errors()
    pitch, alt = np.abs(e["pitch"]).max(), np.abs(e["altitude"]).max()
    print(f"NMPC: max pitch error {math.degrees(pitch):.3f} deg, altitude {alt:.3f} m")
    assert pitch <= PITCH_BAND and alt <= ALTITUDE_BAND
    assert res.log.fallbacks == 0


def test_the_horizon_is_a_whole_number_of_samples():
    assert horizon_intervals(10.0, 600.0) == 60
    for ts, horizon in ((10.0, 5.0), (7.0, 600.0), (10.0, 10.0)):
        with pytest.raises(InputError, match="whole number >= 2 of the sample time"):
            horizon_intervals(ts, horizon)


def test_a_horizon_too_large_for_memory_is_refused_before_it_is_built():
    from airship_casadi.errors import InputError

    with pytest.raises(InputError, match=r"100000000 intervals: .* GiB in memory"):
        nmpc_problem(cruise_task(), 10.0, 1e9)
