"""Wind fields in the closed loop: a uniform field is the time profile (bit for bit, calm and
gust), a field that varies in space is met at the airship's position, and ``airship-casadi
control --wind-field`` flies in one."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from inprocess import run_cli

from airship_casadi.cases.cruise import cruise_task
from airship_casadi.control import Condition, fixed_gain_lqr, replay_commands, run_closed_loop
from airship_casadi.errors import InputError
from airship_casadi.wind.fields import as_field
from airship_casadi.wind.profiles import OneMinusCosineGust
from airship_casadi.wind.spec import load_field

ROOT = Path(__file__).resolve().parents[2]
GUST = (-10.0, 40.0, 20.0)  # m/s north, start s, length s
#: A wind towards north growing by 0.01 m/s per metre of height.
SHEAR = "linear_shear(gradient=[[0, 0, -0.01], [0, 0, 0], [0, 0, 0]])"


@pytest.fixture(scope="module")
def task():
    return cruise_task(duration=100.0)


@pytest.fixture(scope="module")
def lqr(task):
    return fixed_gain_lqr(task)


def _same(a, b) -> None:
    assert a.trajectory.names == b.trajectory.names
    for name in a.trajectory.names:
        assert np.array_equal(a.trajectory[name], b.trajectory[name]), name
    assert np.array_equal(a.log.applied, b.log.applied)


@pytest.mark.parametrize("kind", ["calm", "gust"])
def test_a_uniform_field_is_the_time_profile_bit_for_bit(task, lqr, kind):
    profile = OneMinusCosineGust([GUST[0], 0.0, 0.0], GUST[1], GUST[2]) if kind == "gust" else None
    today = run_closed_loop(task, lqr, Condition(kind, gust=GUST if kind == "gust" else None))
    field = run_closed_loop(task, lqr, Condition("field", field=as_field(profile)))
    _same(today, field)
    if kind == "gust":  # the gust did act
        assert np.abs(today.trajectory["Wx"]).max() == pytest.approx(10.0)


def test_a_field_varying_in_space_is_met_at_the_airships_position(task, lqr):
    shear = load_field(SHEAR)
    res = run_closed_loop(task, lqr, Condition("field", field=shear, name="shear"))
    traj = res.trajectory
    # the wind is the field at the airship: 0.01 1/s times its altitude (the cruise climbs)
    np.testing.assert_allclose(traj["Wx"], 0.01 * traj["altitude"], rtol=1e-9, atol=1e-12)
    assert traj["Wx"].max() > 5.0
    assert res.condition.key == "shear" and res.condition.label == "wind field shear"
    replay = replay_commands(res)
    assert np.abs(replay["theta"] - traj["theta"]).max() < 1e-8


def test_a_field_condition_needs_a_field_and_a_gust_a_gust():
    with pytest.raises(InputError, match="field"):
        Condition("field")
    with pytest.raises(InputError, match="gust must be"):
        Condition("gust")
    with pytest.raises(InputError, match="for the gust condition"):
        Condition("calm", gust=GUST)


def test_the_cli_flies_in_a_wind_field(tmp_path, capsys):
    out = tmp_path / "shear"
    run = run_cli(
        capsys, "control", "fixed-lqr", "--duration", "100", "--wind-field", SHEAR, "--no-plots",
        "--out", str(out),
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["condition"]["kind"] == "field"
    bad = run_cli(
        capsys,
        "control",
        "fixed-lqr",
        "--gust",
        "--wind-field",
        SHEAR,
        "--out",
        str(tmp_path / "x"),
    )
    assert bad.returncode == 2
    assert (
        bad.stderr.strip()
        .splitlines()[-1]
        .endswith("--gust and --wind-field: choose one condition")
    )
