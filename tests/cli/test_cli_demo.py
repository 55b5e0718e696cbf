from inprocess import run_cli

from airship_casadi.cli import main


def test_demo_prints_state_derivative(capsys):
    assert main(["demo", "--thrust", "20"]) == 0
    out = capsys.readouterr().out
    assert "dm_fuel_1/dt = -1.9" in out and "du/dt" in out


def test_bad_option_is_one_line_error(tmp_path, capsys):
    missing = tmp_path / "nope.toml"
    r = run_cli(capsys, "demo", "--params", str(missing))
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and "parameter file not found" in r.stderr
    r = run_cli(capsys, "demo", "--thrust", "lots")
    assert r.returncode == 2 and "--thrust: must be a number, got 'lots'" in r.stderr
    assert r.stderr.strip().count("\n") == 0  # one line, no usage dump
