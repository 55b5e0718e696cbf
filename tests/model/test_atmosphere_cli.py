"""The atmosphere on the trim grid and the command line: ``trim.grid.altitude_sweep`` gives the
point-by-point sweep's trims; ``--atmosphere``/``--isa-offset`` on simulate, trim and linearize;
an altitude leaving the atmosphere is one PARTIAL line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from airship_casadi import AirshipParams
from airship_casadi.atmosphere import AtmosphereSpec
from airship_casadi.cli import main
from airship_casadi.errors import InputError
from airship_casadi.linearize import LinearModel
from airship_casadi.trim import Trimmer, TrimSpec
from airship_casadi.trim.grid import altitude_sweep
from airship_casadi.trim.sweep import sweep

ISA = AirshipParams.as500().replace(atmosphere=AtmosphereSpec("isa"))


def _code(argv) -> int:
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def test_the_grid_is_the_sweep_at_every_altitude():
    trimmer = Trimmer(ISA)
    spec = TrimSpec(controls={"T_main": 20.0})
    fractions = np.linspace(1.0, 0.0, 11)
    heights = (0.0, 1000.0, 2000.0)
    grid = altitude_sweep(spec, fractions, heights, trimmer)
    for h in heights:
        plain = sweep(TrimSpec(controls={"T_main": 20.0}, altitude=h), fractions, trimmer)
        assert not grid[h].failures and len(grid[h].results) == len(plain.results) == 11
        got, ref = grid[h].table()[:, :-2], plain.table()[:, :-2]  # not residual, iterations
        np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-8)
        assert np.all(grid[h].column("z") == -h)
        assert {r.solver for r in grid[h].results} == {"batched newton"}
    # the altitude matters: thinner air, flatter path at full tank (docs/model.md table)
    paths = [math.degrees(grid[h].column("flight_path_angle")[0]) for h in heights]
    assert paths == pytest.approx([15.87, 5.86, -2.75], abs=0.01)


def test_the_grid_refuses_altitudes_outside_and_solves_other_requests_point_by_point():
    trimmer = Trimmer(ISA)
    with pytest.raises(InputError, match="outside the atmosphere's range"):
        altitude_sweep(TrimSpec(controls={"T_main": 20.0}), [1.0], [40000.0], trimmer)
    level = TrimSpec(free=("T_main", "delta_e"), airspeed=15.0, flight_path_angle=0.0)
    grid = altitude_sweep(level, [1.0, 0.9], [0.0, 1000.0], trimmer)  # Ipopt: not batched
    for h, s in grid.items():
        ref = sweep(TrimSpec(**{**level.__dict__, "altitude": h}), [1.0, 0.9], trimmer)
        np.testing.assert_allclose(s.column("delta_e"), ref.column("delta_e"), atol=1e-9)


def test_trim_and_linearize_take_the_atmosphere(tmp_path, capsys):
    assert (
        main(["trim", "--atmosphere", "isa", "--altitude", "1000", "--T-main", "20", "--json"]) == 0
    )
    (record,) = json.loads(capsys.readouterr().out)
    ref = Trimmer(ISA).solve(TrimSpec(controls={"T_main": 20.0}, altitude=1000.0))
    assert record["x"]["theta"] == pytest.approx(ref.state["theta"], abs=1e-9)
    assert math.degrees(record["x"]["theta"]) == pytest.approx(7.83, abs=0.01)
    hot = ["trim", "--atmosphere", "isa", "--isa-offset", "20", "--altitude", "1000"]
    assert main([*hot, "--T-main", "20", "--json"]) == 0
    (warm,) = json.loads(capsys.readouterr().out)
    # the gas fills the envelope at sea level: the lift at 1000 m is m g rho(1000)/rho(0), and on
    # a hot day the density falls more slowly with height (a larger scale height) -> a smaller
    # deficit, a trim nearer the sea-level one (15.87 deg)
    assert record["x"]["theta"] < warm["x"]["theta"] < math.radians(15.87)
    out = tmp_path / "lin.npz"
    args = ["--T-main", "20", "--out", str(out)]
    assert main(["linearize", "--atmosphere", "isa", "--altitude", "1000", *args]) == 0
    A = LinearModel.load(out).A[0]
    z = LinearModel.load(out).state_names.index("z")
    assert np.any(A[:, z] != 0)  # the density's altitude enters the linearisation
    assert main(["linearize", "--altitude", "1000", *args]) == 0
    assert np.all(LinearModel.load(out).A[0][:, z] == 0)  # the paper's constant air


def test_isa_offset_needs_the_isa(capsys):
    assert _code(["trim", "--isa-offset", "10", "--T-main", "20"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--isa-offset applies to --atmosphere isa" in err[0]


def test_simulate_stops_at_the_atmospheres_edge_in_one_line(tmp_path, capsys):
    table = tmp_path / "air.csv"
    table.write_text("altitude_m,density_kg_m3\n0,1.225\n100,1.213\n")
    params = ISA.replace(atmosphere=AtmosphereSpec("table", table=str(table)))
    params.save_toml(tmp_path / "p.toml")
    run = tmp_path / "run.csv"
    argv = ["simulate", "--params", str(tmp_path / "p.toml"), "--altitude", "90"]
    code = _code([*argv, "--thrust", "20", "--tilt", "-90", "--duration", "60", "--out", str(run)])
    out, err = capsys.readouterr()
    assert code == 1
    lines = [line for line in out.splitlines() if "PARTIAL" in line]
    assert len(lines) == 1 and "left the atmosphere's range" in lines[0]
    assert "Traceback" not in err
    text = run.read_text().splitlines()
    assert "altitude out of range" in text[0]
    assert main([*argv, "--atmosphere", "isa", "--duration", "5", "--out", str(run)]) == 0


def test_trim_at_several_altitudes_is_one_table(tmp_path, capsys):
    out = tmp_path / "t.csv"
    argv = ["trim", "--atmosphere", "isa", "--altitude", "0,1000,2000", "--T-main", "20"]
    assert main([*argv, "--sweep", "3", "--csv", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:2] == ["alt", "m"] and len(lines) == 1 + 9
    table = np.genfromtxt(out, delimiter=",", names=True)
    assert sorted(set(-table["z_m"])) == [0.0, 1000.0, 2000.0] and table.size == 9
    theta = {
        h: table["theta_rad"][(-table["z_m"] == h) & (table["fuel_fraction"] == 1.0)]
        for h in (0, 1000, 2000)
    }
    assert [round(math.degrees(float(v[0])), 2) for v in theta.values()] == [15.87, 7.83, 0.72]
    assert _code(["trim", "--altitude", "10,10"]) == 2
    assert "given twice" in capsys.readouterr().err
