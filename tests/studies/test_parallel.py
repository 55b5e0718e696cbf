"""Parallel scenario sweeps: same results as a serial loop, grid order, errors, progress bar."""

from __future__ import annotations

import io
import os
from concurrent.futures import BrokenExecutor, ProcessPoolExecutor, ThreadPoolExecutor
from functools import cache

import casadi as ca
import numpy as np
import pytest

from airship_casadi import AirshipModel, AirshipParams
from airship_casadi.parallel import (
    MAX_LOSSES,
    ProgressBar,
    ScenarioError,
    grid_scenarios,
    run_scenarios,
    run_unordered,
)


@cache
def _integrator(fuel_fraction: float):
    model = AirshipModel(AirshipParams.as500())
    x, w = ca.SX.sym("x", model.nx), ca.SX.sym("w", model.nw)
    u = ca.DM(model.controls(T_main=20.0))
    return model, ca.integrator("I", "cvodes", {"x": x, "p": w, "ode": model.f(x, u, w)}, 0.0, 20.0)


def flight(fuel_fraction: float, wind_x: float) -> np.ndarray:
    """20 s of flight from hover at 20 N thrust in a steady north wind (m/s); final state."""
    model, integ = _integrator(fuel_fraction)
    x0 = model.hover_state(20.0, fuel=[fuel_fraction * 1.97])
    return np.array(integ(x0=x0, p=[wind_x, 0, 0, 0, 0, 0])["xf"]).ravel()


def boom(a: int) -> int:
    if a == 2:
        raise ValueError("a == 2 is not allowed")
    return 10 * a


def test_grid_order_is_the_cartesian_product():
    assert grid_scenarios({"a": [1, 2], "b": ["x", "y", "z"]}) == [
        {"a": 1, "b": "x"},
        {"a": 1, "b": "y"},
        {"a": 1, "b": "z"},
        {"a": 2, "b": "x"},
        {"a": 2, "b": "y"},
        {"a": 2, "b": "z"},
    ]
    with pytest.raises(ValueError, match=r"grid\['b'\] must be a non-empty list"):
        grid_scenarios({"a": [1], "b": []})


def test_parallel_sweep_equals_serial_loop():
    grid = {"fuel_fraction": [0.2, 1.0], "wind_x": [-3.0, 0.0]}
    par = run_scenarios(flight, grid, workers=2, progress=False)
    assert [r.scenario for r in par] == grid_scenarios(grid)
    for r in par:
        assert r.ok and r.seconds >= 0
        np.testing.assert_array_equal(r.value, flight(**r.scenario))
    # the scenarios really differ (the sweep is not returning one result four times)
    assert np.ptp([r.value[0] for r in par]) > 1.0


def test_errors_are_raised_after_all_or_recorded():
    with pytest.raises(
        ScenarioError, match=r"1 of 3 scenarios failed; first: \{'a': 2\} -> ValueError"
    ) as exc:
        run_scenarios(boom, {"a": [1, 2, 3]}, workers=2, progress=False)
    assert [r.value for r in exc.value.results] == [10, None, 30]
    rec = run_scenarios(
        boom, scenarios=[{"a": 2}, {"a": 5}], workers=1, progress=False, on_error="record"
    )
    assert rec[0].error == "ValueError: a == 2 is not allowed" and rec[1].value == 50


def test_bad_options():
    with pytest.raises(ValueError, match="exactly one of grid= or scenarios="):
        run_scenarios(boom)
    with pytest.raises(ValueError, match="workers must be a positive integer"):
        run_scenarios(boom, {"a": [1]}, workers=0)
    with pytest.raises(ValueError, match="on_error must be one of"):
        run_scenarios(boom, {"a": [1]}, on_error="ignore")


def test_progress_bar_reaches_total(capsys):
    run_scenarios(boom, {"a": [1, 3, 4]}, workers=1, label="demo")
    err = capsys.readouterr().err
    assert "demo [" in err and "3/3 100%" in err
    stream = io.StringIO()
    bar = ProgressBar(20, "x", stream=stream)
    for _ in range(20):
        bar.update()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 11 and lines[-1].startswith(
        "x [" + "#" * 30 + "] 20/20"
    )  # one per 10 %, not a tty


def crash_once(args: tuple[str, int]) -> int:
    """Kill the worker process the first time item 1 runs (a marker file remembers it)."""
    marker, i = args
    if i == 1 and not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(1)
    return 10 * i


def crash_always(i: int) -> int:
    if i == 0:
        os._exit(1)
    return 10 * i


def test_a_lost_worker_gets_its_items_rerun(tmp_path):
    marker = str(tmp_path / "crashed")
    items = [(marker, i) for i in range(6)]
    done = sorted(run_unordered(crash_once, items, workers=2))
    assert os.path.exists(marker)  # the worker did die
    assert [(f.index, f.value, f.error, f.lost) for f in done] == [
        (i, 10 * i, None, False) for i in range(6)
    ]


def test_an_item_that_kills_every_worker_is_reported_lost():
    done = sorted(run_unordered(crash_always, range(6), workers=2))
    assert done[0].lost and done[0].value is None
    assert f"died {MAX_LOSSES} times" in done[0].error
    assert [(f.value, f.lost) for f in done[1:]] == [(10 * i, False) for i in range(1, 6)]


def test_any_executor_runs_the_scenarios():
    with ThreadPoolExecutor(2) as pool:
        rec = run_scenarios(
            boom, {"a": [1, 2, 3]}, executor=pool, progress=False, on_error="record"
        )
    assert [r.value for r in rec] == [10, None, 30]
    assert rec[1].error == "ValueError: a == 2 is not allowed"
    with pytest.raises(ValueError, match="either executor= or workers="):
        list(run_unordered(abs, [1], ThreadPoolExecutor(1), workers=2))
    with pytest.raises(ValueError, match=r"executor must be None, a concurrent\.futures\.Executor"):
        list(run_unordered(abs, [1], executor=3))


def test_a_broken_executor_that_is_not_ours_is_raised():
    with ProcessPoolExecutor(1) as pool, pytest.raises(BrokenExecutor):
        list(run_unordered(crash_always, [1, 0], pool))


def test_progress_bar_counts_failures_and_a_resumed_start():
    stream = io.StringIO()
    bar = ProgressBar(10, "study", stream=stream, initial=6)
    bar.update(2, failed=1)
    bar.update(2)
    first, last = stream.getvalue().splitlines()
    assert "8/10  80%, 1 failed, 2 left" in first
    assert last.startswith("study [" + "#" * 30 + "] 10/10 100%, 1 failed, 0 left, ")
    assert last.endswith("eta 0.0 s")
