"""CLI: ``trim``, ``linearize`` and ``modes``."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from inprocess import run_cli

from airship_casadi.cli import main
from airship_casadi.linearize import LinearModel


def run_json(capsys, argv):
    code = main(argv)
    return code, json.loads(capsys.readouterr().out)


def test_trim_steady_state_json(capsys):
    code, records = run_json(capsys, ["trim", "--T-main", "20", "--elevator-deg", "10", "--json"])
    assert code == 0 and len(records) == 1
    rec = records[0]
    assert rec["fuel_fraction"] == 1.0 and rec["status"] == "success" and rec["residual"] < 1e-7
    assert math.degrees(rec["x"]["theta"]) == pytest.approx(28.4, abs=0.05)
    assert rec["u"]["delta_e"] == pytest.approx(math.radians(10))
    assert list(rec["x"])[:3] == ["x", "y", "z"] and "m_fuel_1" in rec["x"]


def test_trim_sweep_json_and_csv(capsys, tmp_path):
    out = tmp_path / "sweep.csv"
    code, records = run_json(
        capsys,
        [
            "trim",
            "--airspeed",
            "20",
            "--flight-path-deg",
            "0",
            "--sweep",
            "5",
            "--json",
            "--csv",
            str(out),
            "--plot",
            str(tmp_path / "trim.png"),
        ],
    )
    assert code == 0
    assert [r["fuel_fraction"] for r in records] == [1.0, 0.75, 0.5, 0.25, 0.0]
    assert all(
        r["status"] == "Solve_Succeeded" and abs(r["u"]["delta_e"]) <= math.radians(30)
        for r in records
    )
    with out.open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 5 and float(rows[2]["delta_e [rad]"]) == records[2]["u"]["delta_e"]
    assert (tmp_path / "trim.png").stat().st_size > 10_000


def test_trim_text_table_and_infeasible_point(capsys):
    assert main(["trim", "--airspeed", "20", "--flight-path-deg", "0"]) == 0
    assert "Solve_Succeeded" in capsys.readouterr().out
    code, records = run_json(
        capsys,
        ["trim", "--airspeed", "5", "--flight-path-deg", "0", "--fuel-fraction", "1,0.5", "--json"],
    )
    assert code == 1
    assert records[0]["status"] == "Solve_Succeeded"
    assert records[1]["status"] == "infeasible" and records[1]["x"] is None
    assert "delta_e would need -56.89 deg" in records[1]["error"]


def test_bounds_in_degrees_on_the_command_line(capsys):
    code, records = run_json(
        capsys,
        [
            "trim",
            "--airspeed",
            "5",
            "--flight-path-deg",
            "0",
            "--fuel-fraction",
            "0.5",
            "--bound",
            "delta_e=-60:60",
            "--json",
        ],
    )
    assert code == 0 and math.degrees(records[0]["u"]["delta_e"]) == pytest.approx(-56.89, abs=0.01)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["trim", "--bound", "foo=1:2"], "unknown control 'foo'"),
        (["trim", "--fuel-fraction", "2"], "fuel fractions must lie in [0, 1]"),
        (["trim", "--airspeed", "5", "--flight-path-deg", "100"], "within +-85 deg"),
        (["trim", "--free", "T_main,thrust"], "unknown control(s) ['thrust']"),
        (["linearize", "--out", "a.txt"], "--out must end in one of"),
    ],
)
def test_bad_options_exit_2_without_traceback(argv, message, capsys):
    r = run_cli(capsys, *argv)
    assert r.returncode == 2 and message in r.stderr
    assert "Traceback" not in r.stderr and r.stderr.strip().count("\n") <= 1


def test_linearize_at_trims(tmp_path, capsys):
    out = tmp_path / "lin.mat"
    assert (
        main(
            [
                "linearize",
                "--T-main",
                "20",
                "--sweep",
                "3",
                "--drop",
                "position,heading,fuel",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert "wrote 3 linearisation(s), 8 states" in capsys.readouterr().out
    lm = LinearModel.load(out)
    assert lm.state_names == ("phi", "theta", "u", "v", "w", "p", "q", "r")
    np.testing.assert_allclose(lm.fuel_fraction, [1.0, 0.5, 0.0])
    assert np.sort(np.linalg.eigvals(lm.A[0]).real)[-1] < 0  # stable trims


def test_linearize_along_a_trajectory_file(airship, tmp_path, capsys):
    from airship_casadi import AirshipParams

    model = airship(AirshipParams.as500())
    X = np.tile(model.hover_state(), (4, 1))
    X[:, model.index("u")] = [0.0, 5.0, 10.0, 15.0]
    traj = tmp_path / "traj.npz"
    np.savez(traj, t=np.arange(4.0), X=X, U=np.tile(model.controls(T_main=20.0), (4, 1)))
    out = tmp_path / "lin.json"
    assert main(["linearize", "--trajectory", str(traj), "--out", str(out)]) == 0
    lm = LinearModel.load(out)
    assert len(lm) == 4 and lm.state_names == model.state_names
    np.testing.assert_array_equal(lm.t, np.arange(4.0))
    np.savez(traj, t=np.arange(4.0), X=X)
    assert main(["linearize", "--trajectory", str(traj), "--out", str(out)]) == 2
    assert "lacks array(s) ['U']" in capsys.readouterr().err


def test_modes_json_and_plot(tmp_path, capsys):
    png = tmp_path / "modes.png"
    code, rows = run_json(
        capsys, ["modes", "--T-main", "20", "--sweep", "2", "--json", "--plot", str(png)]
    )
    assert code == 0 and len(rows) == 12
    names = {r["name"] for r in rows}
    assert {"roll pendulum", "pitch pendulum", "surge", "spiral"} <= names
    pendulum = next(r for r in rows if r["name"] == "pitch pendulum" and r["fuel_fraction"] == 1.0)
    assert pendulum["real"] == pytest.approx(-0.129, abs=0.001) and pendulum[
        "imag"
    ] == pytest.approx(0.210, abs=0.001)
    assert png.stat().st_size > 10_000


def test_linearize_along_a_scenario(tmp_path, capsys):
    out = tmp_path / "thrust.npz"
    assert (
        main(
            [
                "linearize",
                "--scenario",
                "thrust",
                "--case",
                "Aft tank",
                "--every",
                "100",
                "--drop",
                "position,heading",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert "9 states" in capsys.readouterr().out
    lm = LinearModel.load(out)
    assert lm.description == "trajectory thrust / Aft tank" and len(lm) == 52
    assert np.all(np.diff(lm.fuel_fraction) < 0)
    assert main(["linearize", "--scenario", "thrust", "--case", "Sideways", "--out", str(out)]) == 2
    assert "has no case 'Sideways'" in capsys.readouterr().err
