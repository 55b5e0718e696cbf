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


#: The line ``figures`` prints before its imports, so a user sees it started (not an error).
_FIGURES_BANNER = "airship-casadi figures: the paper's scenarios, then"


def _error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    err = [line for line in err if not line.startswith(_FIGURES_BANNER)]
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


_DRYDEN = "dryden(sigma=[1, 1, 1], length=[100, 100, 100], airspeed=20, n_modes=100000000)"


@pytest.mark.parametrize(
    "argv, match",
    [
        # options that do not apply, or that would be counted twice or silently replaced
        (
            ["control", "fixed-lqr", "--horizon", "100"],
            "--horizon: the prediction horizon; no nmpc or rti is flown",
        ),
        (["control", "scheduled-lqr", "--seeds", "3"], "--seeds: turbulence realisations"),
        (["control", "compare", "--turbulence", "", "--seeds", "3"], "--turbulence gives none"),
        (["control", "compare", "--controllers", "fixed-lqr", "--horizon", "9"], "no nmpc or rti"),
        (["control", "compare", "--controllers", "nmpc,nmpc"], "nmpc given twice"),
        (["control", "compare", "--controllers", ""], "--controllers: empty"),
        (["control", "compare", "--turbulence", "5,5"], "--turbulence: 5 given twice"),
        (["ocp", "cruise", "--controls", ""], "--controls must be distinct names"),
        (["ocp", "cruise", "--controls", "T_main,T_main"], "--controls must be distinct names"),
        (["ocp", "mass-trim", "--controls", ""], "--controls: mass-trim frees T_main"),
        (["simulate", "--flow", "pump_1=1e-3", "--flow", "pump_1=5e-4"], "pump_1 given twice"),
        (["simulate", "--mass", "m_fuel_1=1", "--mass", "m_fuel_1=0.5"], "m_fuel_1 given twice"),
        (["trim", "--free", "T_main,T_main", "--airspeed", "10"], "--free: T_main given twice"),
        (["trim", "--bound", "T_main=0:9", "--bound", "T_main=0:5"], "--bound: T_main given"),
        (["modes", "--fuel-fraction", "0.5,1,0.50"], "--fuel-fraction: 0.5 given twice"),
        (["trim", "--params", ""], "--params: empty; give a TOML file or a built-in airship"),
        # times outside the flight or the horizon
        (
            ["control", "fixed-lqr", "--gust=-10,6000,20", "--duration", "100"],
            "--gust: the gust's start (6000 s) lies outside the run [0, 100) s (--duration)",
        ),
        (
            ["control", "fixed-lqr", "--gust", "--duration", "100"],
            "the start of the paper's gust (500 s) lies outside the run [0, 100) s",
        ),
        (["control", "compare", "--duration", "100"], "the start of the paper's gust (500 s)"),
        (
            ["ocp", "gust", "--gust-start", "500"],
            "--gust-start: the gust's start (500 s) lies outside the run [0, 120) s (--horizon)",
        ),
        (
            ["simulate", "--params", "as500_two_tanks", "--flow", "pump_1=1e-3@-5"],
            "--flow: the start of pump_1 (-5 s) lies outside the run [0, 100] s (--duration)",
        ),
        (
            ["simulate", "--params", "as500_two_tanks", "--flow", "pump_1=1e-3@1e9"],
            "the start of pump_1 (1e+09 s) lies outside the run",
        ),
        (["simulate", "--gust=-10,0,0,500,20"], "--gust: the gust's start (500 s) lies outside"),
        (
            ["simulate", "--elevator", "5", "--elevator-time", "500"],
            "--elevator-time: the elevator's step (500 s)",
        ),
        (["simulate", "--elevator-time", "50"], "--elevator-time: the time of the --elevator"),
        (["simulate", "--seed", "3"], "--seed: the seed of --turbulence, which is not given"),
        (["simulate", "--method", "rk4", "--rtol", "1e-6"], "--rtol: CVODES tolerances"),
        (["simulate", "--rk4-step", "0.01"], "--rk4-step: the RK4 step; only with --method rk4"),
        # sizes estimated and refused before anything is allocated
        (["ocp", "gust", "--intervals", "10000000"], "gust: 10000000 intervals: "),
        (["ocp", "cruise", "--horizon", "1e9"], "wind samples to check"),
        (["control", "nmpc", "--horizon", "1e9"], "--horizon 1e+09 s at --ts 10 s: nmpc: "),
        (["control", "fixed-lqr", "--duration", "1e12"], "shorten --duration"),
        (["control", "compare", "--duration", "1e7"], "20 flights kept"),
        (["control", "compare", "--seeds", "10000000"], "--seeds 10000000, 100000010 runs: "),
        (["control", "compare", "--workers", "100000"], "--workers needs an integer in [1, "),
        (["simulate", "--scenario", "thrust", "--dt", "1e-6"], "scenario thrust: dt = 1e-06 s"),
        (["figures", "--dt", "1e-6"], "raise dt (--dt)"),
        (["simulate", "--wind-field", _DRYDEN.replace("100000000", "10**8")], "--wind-field"),
        (["simulate", "--wind-field", _DRYDEN], "dryden n_modes must be an integer in [2, 4096]"),
        # a sample time the flight cannot hold
        (["control", "fixed-lqr", "--ts", "1e9"], "--ts 1e+09 s: ts (s) must lie in (0, 5000] s"),
        (["control", "fixed-lqr", "--ts", "1e-9"], "ts (1e-09 s) must be a whole number >= 1 of 1"),
        (
            ["control", "scheduled-lqr", "--duration", "105"],
            "--duration 105 s, --ts 10 s: duration (105 s) must be a whole number >= 1 of 10 s",
        ),
        (
            ["control", "nmpc", "--ts", "20", "--horizon", "30"],
            "horizon (30 s) must be a whole number >= 2 of the sample time 20 s",
        ),
        # unclear before
        (["demo", "--params", "AS5OO"], "no such file, nor a built-in airship (AS500, "),
        (["simulate", "--altitude", "-1e3"], "write a value that starts with '-' as --altitude="),
        (
            ["linearize", "--trajectory", "nosuch.npz"],
            "cannot read trajectory 'nosuch.npz': no such",
        ),
    ],
)
def test_bad_inputs_are_refused_in_one_line_before_any_work(argv, match, tmp_path, capsys):
    out = tmp_path / "out"
    if argv[0] in ("simulate", "linearize"):
        argv = argv + ["--out", str(out) + (".csv" if argv[0] == "simulate" else ".npz")]
    elif argv[0] in ("control", "ocp", "figures"):
        argv = argv + ["--out", str(out)]
    assert _code(argv) == 2
    assert match in _error(capsys)
    assert list(tmp_path.iterdir()) == []  # nothing written, not even a staging folder


@pytest.mark.parametrize(
    "argv, match",
    [
        (["ocp", "cruise", "--out", "{file}"], "argument --out: output folder '{file}' exists and"),
        (["ocp", "cruise", "--out", "/"], "output folder '/' is the root folder"),
        (["control", "fixed-lqr", "--out", "{file}"], "exists and is not a folder"),
        (["figures", "--out", "{file}"], "exists and is not a folder"),
        (["figures", "--out", "{tmp}"], "holds the working directory"),
        (["simulate", "--out", "{dir}.csv"], "output file '{dir}.csv' is a folder"),
        (["simulate", "--out", "{file}/x.csv"], "is a file"),
        (["simulate", "--out", "/"], "must end in one of .csv, .npz"),
        (["linearize", "--out", "{dir}.npz"], "is a folder: give a file name"),
        (["trim", "--csv", "{dir}.csv"], "is a folder: give a file name"),
        (["trim", "--plot", "{tmp}/t.xyz"], "argument --plot: must end in one of .png, .pdf"),
        (["modes", "--plot", "{dir}.png"], "is a folder: give a file name"),
        (["export", "fmu", "--out", "{dir}.fmu"], "is a folder: give a file name"),
        (["export", "fmu", "--out", "{tmp}/as500.zip"], "argument --out: must end in one of .fmu"),
    ],
)
def test_an_output_that_cannot_be_written_fails_before_anything_runs(
    argv, match, tmp_path, capsys, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "taken").write_text("kept")
    for name in ("dir.csv", "dir.npz", "dir.png", "dir.fmu"):
        (tmp_path / name).mkdir()
    names = {"file": str(tmp_path / "taken"), "dir": str(tmp_path / "dir"), "tmp": str(tmp_path)}
    before = sorted(p.name for p in tmp_path.iterdir())
    assert _code([a.format(**names) for a in argv]) == 2
    assert match.format(**names) in _error(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert (tmp_path / "taken").read_text() == "kept"


@pytest.mark.parametrize(
    "given, name",
    [
        ("AS500", "AS500"),
        ("as500", "AS500"),
        ("As500_Twin", "AS500 twin"),
        ("AS500_BALLONETS", "AS500 ballonets"),
    ],
)
def test_params_takes_the_built_in_names_in_any_case(given, name):
    from argparse import Namespace

    from airship_casadi.cli.options import params_from_args

    assert params_from_args(Namespace(params=given, aero_reading=None)).name == name


def test_the_built_in_as500_by_name_takes_an_aero_reading(capsys):
    from argparse import Namespace

    from airship_casadi import AirshipParams
    from airship_casadi.cli.options import params_from_args

    printed = params_from_args(Namespace(params="as500", aero_reading="printed"))
    assert printed == AirshipParams.as500("printed") != AirshipParams.as500()
    assert main(["trim", "--params", "AS500", "--json"]) == 0
    capsys.readouterr()


def test_a_parameter_file_with_a_byte_order_mark_runs(tmp_path, capsys):
    from airship_casadi import AirshipParams

    path = tmp_path / "bom.toml"
    AirshipParams.example("as500_twin").save_toml(path)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    assert main(["demo", "--params", str(path)]) == 0
    assert capsys.readouterr().out.startswith("AS500 twin: state derivative")


def test_an_inline_wind_field_longer_than_a_file_name_is_parsed(tmp_path, capsys):
    field = " + ".join(["gust(amplitude=[0, 1, 0], start=0.5, length=2)"] * 8)
    assert len(field) > 255  # longer than a file name may be
    out = tmp_path / "w.csv"
    assert main(["simulate", "--duration", "2", "--wind-field", field, "--out", str(out)]) == 0
    capsys.readouterr()
    tr = load_trajectory(out)
    # eight 1-cosine gusts of 1 m/s over 2 s from 0.5 s, each half-way up at t = 1 s: 8 x 0.5
    assert tr.t[1] == 1.0 and tr["Wy"][1] == pytest.approx(4.0, abs=1e-12)


def _typed_options():
    """Every option of every (sub)command that converts its value (argparse ``type``)."""
    import argparse

    from airship_casadi.cli import build_parser

    found = []

    def walk(parser, prefix):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    walk(sub, prefix + [name])
            elif action.option_strings and action.type is not None:
                found.append((tuple(prefix), action.option_strings[-1]))

    walk(build_parser(), [])
    return sorted(set(found))


_TYPED = _typed_options()


#: Texts a user may type for a value: empty, blank, non-finite, huge, negative, zero, wrong type,
#: the separators of the structured values, a long word.
_NASTY = [
    "",
    " ",
    "nan",
    "inf",
    "-inf",
    "1e999",
    "-1",
    "0",
    "1.5",
    "1e9",
    "x",
    "a=b",
    "@",
    ",",
    "é" * 300,
]


def test_any_text_for_a_typed_option_is_taken_or_refused_in_one_line(tmp_path, capsys):
    """No value a user may type makes the parser raise: each is converted or refused (exit 2)
    in one line naming the option, for every option of every command that converts its value."""
    from airship_casadi.cli import build_parser

    parser = build_parser()
    required = {  # what each command needs besides the option under test
        "simulate": ["--out", str(tmp_path / "x.csv")],
        "linearize": ["--out", str(tmp_path / "x.npz")],
        "control": ["--out", str(tmp_path / "d")],
        "figures": ["--out", str(tmp_path / "d")],
        "export": ["--out", str(tmp_path / "x.fmu")],
        "study": [str(tmp_path / "s.toml"), "--out", str(tmp_path / "d")],
        "identify": [str(tmp_path / "log.csv"), "--free", "CM4", "--out", str(tmp_path / "d")],
        "estimate": [str(tmp_path / "log.csv"), "--out", str(tmp_path / "x.csv")],
    }
    refused = 0
    for command, option in _TYPED:
        for text in _NASTY:
            try:
                after = ["cruise"] if command == ("ocp",) else []  # options before the problem
                argv = [*command, *required.get(command[0], []), f"{option}={text}", *after]
                parser.parse_args(argv)
            except SystemExit as exc:
                refused += 1
                err = capsys.readouterr().err.strip().splitlines()
                assert exc.code == 2, (command, option, text)
                assert len(err) == 1 and option in err[0], (command, option, text, err)
    assert len(_TYPED) > 100 and refused > len(_TYPED) * 5  # the check saw many refusals
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "argv, match",
    [
        (["simulate", "--duration", "10", "--turbulence", "1e9"], "W20) must be in [0, 30]"),
        (
            ["simulate", "--duration", "10", "--method", "rk4", "--rk4-step", "1e-12"],
            "raise rk4_max_step (--rk4-step)",
        ),
    ],
    ids=["turbulence beyond the model", "an RK4 step that would never finish"],
)
def test_runs_that_would_not_end_are_refused_in_one_line(argv, match, capsys, tmp_path):
    assert _code([*argv, "--out", str(tmp_path / "run.csv")]) == 2
    assert match in _error(capsys)
    assert not (tmp_path / "run.csv").exists()
