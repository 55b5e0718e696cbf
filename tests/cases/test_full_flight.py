"""The full-flight tasks: registered by name, built right, flown from the command line in a
crosswind."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from airship_casadi.cases import full_flight
from airship_casadi.cases.tasks import TASKS
from airship_casadi.cli import main
from airship_casadi.control import GainSchedule
from airship_casadi.errors import InputError

NAMES = ("heading-hold", "crosswind-track", "uneven-burn")


def test_the_tasks_are_registered_by_name():
    assert set(NAMES) <= set(TASKS.names())
    for name in NAMES:
        assert "sideslip" in TASKS.help(name)


@pytest.mark.parametrize("name", NAMES)
def test_the_builders_free_the_lateral_controls(name):
    task = TASKS.get(name)(("T_main", "delta_e"), 100.0)
    assert task.controls == full_flight.FULL_CONTROLS and task.duration == 100.0
    lateral = "cross_track" if name == "crosswind-track" else "heading"
    assert task.hold == ("altitude", "airspeed", lateral, "sideslip")
    assert task.channels[lateral].band is not None and task.channels[lateral].weight == 1.0
    other = "heading" if lateral == "cross_track" else "cross_track"
    assert task.channels[other].band is None and task.channels[other].weight == 0.0
    # the start is the symmetric level trim: no bank, no sideslip, lateral controls at zero
    lay = task.model.layout
    assert np.abs(task.x0[lay.state.indices("lateral")]).max() == 0.0
    assert np.abs(task.u0[lay.control.indices("lateral")]).max() == 0.0
    with pytest.raises(InputError, match="no --gamma"):
        TASKS.get(name)(("T_main", "delta_e", "gamma"), 100.0)


def test_the_uneven_burn_drains_the_port_tank_first():
    task = full_flight.uneven_burn_task(duration=100.0)
    assert task.model.params.name.endswith("port burn x2")
    flow = task.model.derived(task.x0, task.u0)["fuel_flow"]
    assert flow[0] == pytest.approx(full_flight.UNEVEN_BURN_FACTOR * flow[1], rel=1e-12)


def test_the_cli_flies_the_track_hold_in_a_crosswind(tmp_path):
    out = tmp_path / "track"
    argv = ["control", "fixed-lqr", "--task", "crosswind-track", "--duration", "200",
            "--wind-field", "step(change=[0, 3, 0], time=20, rise_time=10)", "--no-plots",
            "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    run = metrics["runs"][0]
    assert metrics["task"]["hold"] == ["altitude", "airspeed", "cross_track", "sideslip"]
    assert run["max_cross_track_error_m"] > 10.0 and run["max_roll_error_deg"] > 0.0
    assert run["max_heading_error_deg"] > math.degrees(math.asin(3.0 / 20.0)) * 0.8  # the crab
    sch = GainSchedule.load(out / "schedule.json")
    assert sch.controls == full_flight.FULL_CONTROLS and sch.states[0] == "y"


def test_the_cli_refuses_gamma_with_a_full_flight_task(tmp_path, capsys):
    argv = ["control", "fixed-lqr", "--task", "heading-hold", "--gamma", "--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "no --gamma" in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
def test_the_deterministic_rows_of_the_full_flight_docs():
    """docs/control.md, "The full 6-DOF loop": the calm, crosswind-step, boundary-layer and
    uneven-burn rows (the turbulence rows are over seeds), measured on the runs' 1 s output."""
    from doc_numbers import DOCS, mismatches, numbers, table

    from airship_casadi.cases.level_flight import level_flight_task
    from airship_casadi.control import Condition, run_closed_loop, scheduled_lqr
    from airship_casadi.wind.spec import parse_field

    fields = {
        "crosswind step": "step(change=[0, 3, 0], time=500, rise_time=10)",
        "boundary layer": "boundary_layer(speed=5, direction_deg=90)",
    }
    _, *rows = table(DOCS / "control.md", "| task | condition | max heading error |")
    pairs = []
    for row in rows:
        name, condition = row[0], row[1]
        if condition not in ("calm", *fields):
            continue
        if name.endswith("longitudinal LQR only"):
            task = level_flight_task(model=full_flight.uneven_burn_task(100.0).model)
        else:
            task = TASKS.get(name)(("T_main", "delta_e"), 5000.0)
        cond = (
            Condition("calm")
            if condition == "calm"
            else Condition("field", field=parse_field(fields[condition]))
        )
        traj = run_closed_loop(task, scheduled_lqr(task), cond).trajectory
        e = task.errors(traj)
        measured = {
            2: np.degrees(np.abs(traj["psi"]).max()),
            3: np.abs(traj["y"]).max(),
            4: np.degrees(np.abs(traj["phi"]).max()),
            5: np.degrees(np.abs(e["pitch"]).max()),
            6: np.abs(e["altitude"]).max(),
        }
        for col, value in measured.items():
            pairs.append((f"{name} {condition} column {col}", numbers(row[col])[0], value))
        if numbers(row[7]):
            lateral = "cross_track" if name == "crosswind-track" else "heading"
            band = task.channels[lateral].band
            out = np.nonzero(np.abs(e[lateral]) > band)[0]
            pairs.append(
                (f"{name} {condition} back in band", numbers(row[7])[-1], traj.t[out[-1] + 1])
            )
    assert len(pairs) >= 30
    assert mismatches(pairs) == []
