"""Command-line inputs are never ignored or mislabelled, and every refusal is one line."""

from __future__ import annotations

import pytest

from airship_casadi.cli import main
from airship_casadi.linearize import LinearModel
from airship_casadi.trajectory import load_trajectory


def _code(argv) -> int:
    """The exit status of the command (argparse errors exit, library errors return)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def _error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


@pytest.mark.parametrize(
    "argv, match",
    [
        (
            ["simulate", "--scenario", "thrust", "--duration", "9", "--thrust", "3"],
            "--duration, --thrust: only for a user-given run",
        ),
        (["simulate", "--seed", "-1"], "--seed needs an integer >= 0"),
        (["simulate", "--duration", "1", "--dt", "1e-9"], "raise --dt or shorten --duration"),
        (["simulate", "--case", "Normal"], "--case needs --scenario"),
        (["trim", "--bound", "T_tail=0:1", "--T-main", "20"], "not free"),
        (["trim", "--sweep", "100000000"], "at most 100000"),
        (["linearize", "--every", "3"], "--every: only with --scenario"),
        (["linearize", "--scenario", "thrust", "--T-main", "3"], "--T-main: states a trim"),
        (["linearize", "--scenario", "thrust", "--frozen"], "--frozen: not with --scenario"),
        (["trim", "--params", "x.toml", "--aero-reading", "printed"], "--aero-reading applies"),
    ],
)
def test_options_that_do_not_apply_are_refused(argv, match, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = ["--out", str(tmp_path / "o.csv")] if argv[0] == "simulate" else []
    out = ["--out", str(tmp_path / "o.npz")] if argv[0] == "linearize" else out
    assert _code(argv + out) == 2
    assert match in _error(capsys)


def test_upper_case_extensions_write_the_path_printed(tmp_path, capsys):
    npz = tmp_path / "S.NPZ"
    assert main(["simulate", "--duration", "5", "--out", str(npz)]) == 0
    assert str(npz) in capsys.readouterr().out and npz.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["S.NPZ"]
    lin = tmp_path / "L.MAT"
    assert main(["linearize", "--T-main", "20", "--out", str(lin)]) == 0
    assert str(lin) in capsys.readouterr().out and len(LinearModel.load(lin)) == 1


def test_the_partial_label_survives_csv(tmp_path, capsys):
    part = tmp_path / "part.csv"
    assert (
        main(
            [
                "simulate",
                "--thrust",
                "-5",
                "--duration",
                "400",
                "--params",
                _printed(tmp_path),
                "--allow-partial",
                "--out",
                str(part),
            ]
        )
        == 1
    )
    capsys.readouterr()
    tr = load_trajectory(part)
    assert tr.partial and "failed" in tr.message


def _printed(tmp_path) -> str:
    """A parameter file with Eq. (42) as printed (its steady flight is unstable and fails)."""
    from airship_casadi import AirshipParams

    path = tmp_path / "printed.toml"
    AirshipParams.as500("printed").save_toml(path)
    return str(path)


def test_a_dry_tank_is_reported_and_the_thrust_recorded(tmp_path, capsys):
    out = tmp_path / "dry.csv"
    assert main(["simulate", "--fuel", "0.05", "--duration", "1000", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "tank 'main' ran dry at t = 26" in err
    tr = load_trajectory(out)
    (event,) = tr.meta["events"]
    assert event["tank"] == "main" and 255 < event["t"] < 270
    assert tr["T_main"][-1] == 20.0 and tr["thrust_main"][-1] == 0.0
    assert tr["thrust_main"][0] == pytest.approx(20.0)


def test_linearize_takes_what_simulate_writes(tmp_path, capsys):
    for name in ("run.npz", "run.csv"):
        run = tmp_path / name
        assert main(["simulate", "--duration", "10", "--out", str(run)]) == 0
        out = tmp_path / f"{name}.json"
        assert main(["linearize", "--trajectory", str(run), "--out", str(out)]) == 0
        assert len(LinearModel.load(out)) == 11
    capsys.readouterr()


@pytest.mark.parametrize("content", [b"not a zip archive\n", b"PK\x03\x04 truncated"])
def test_damaged_npz_inputs_are_one_line_errors(tmp_path, capsys, content):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(content)
    assert main(["linearize", "--trajectory", str(bad), "--out", str(tmp_path / "l.mat")]) == 2
    assert "cannot read trajectory" in _error(capsys)


def test_version_and_module_entry(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    from airship_casadi import __version__

    assert capsys.readouterr().out.strip() == f"airship-casadi {__version__}"
    import subprocess
    import sys

    run = subprocess.run(
        [sys.executable, "-m", "airship_casadi", "--version"], capture_output=True, text=True
    )
    assert run.returncode == 0 and __version__ in run.stdout
