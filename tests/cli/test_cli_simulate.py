"""The ``simulate`` and ``figures`` subcommands."""

import contextlib
import io

import numpy as np
import pytest
from inprocess import run_cli

from airship_casadi.cases.paper import FAILS, HOLDS
from airship_casadi.cli import main
from airship_casadi.plotting.paper import FIGURES
from airship_casadi.trajectory import load_trajectory


def test_simulate_user_run(tmp_path):
    out = tmp_path / "run.csv"
    assert (
        main(
            [
                "simulate",
                "--duration",
                "60",
                "--dt",
                "2",
                "--thrust",
                "20",
                "--elevator",
                "10",
                "--elevator-time",
                "20",
                "--gust=-5,0,0,30,10",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    tr = load_trajectory(out)
    assert tr.t[-1] == 60.0 and tr.t[1] == 2.0
    assert tr["delta_e"][9] == 0.0 and tr["delta_e"][10] == pytest.approx(np.radians(10))
    assert tr["Wx"][17] == pytest.approx(-5.0 * 0.5 * (1 - np.cos(2 * np.pi * 4 / 10)))
    assert tr["T_main"][0] == 20.0


def test_simulate_scenario_case(tmp_path):
    out = tmp_path / "nf.npz"
    assert main(["simulate", "--scenario", "gust", "--case", "No fuel", "--out", str(out)]) == 0
    tr = load_trajectory(out)
    assert tr.meta["case"] == "No fuel" and tr["m_fuel_1"][0] == 0.0


def test_simulate_partial_is_labelled(tmp_path):
    out = tmp_path / "p.npz"
    assert (
        main(
            [
                "simulate",
                "--aero-reading",
                "printed",
                "--duration",
                "150",
                "--out",
                str(out),
                "--allow-partial",
            ]
        )
        == 1
    )
    tr = load_trajectory(out)
    assert tr.partial and "Euler singularity" in tr.message and tr.t[-1] < 150


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--thrust", "abc"], "--thrust: must be a number"),
        (["--gust", "1,2"], "--gust: must be 5 comma-separated"),
        (["--dt", "-1"], "--dt: must be > 0"),
        (["--fuel", "5"], "fuel must be within"),
        (["--scenario", "hover"], "invalid choice"),
        (["--scenario", "gust", "--case", "Aft tank"], "no case"),
        (["--case", "Normal"], "--case needs --scenario"),
        (["--method", "euler"], "invalid choice"),
    ],
)
def test_simulate_bad_options_one_line_exit_2(tmp_path, argv, match, capsys):
    res = run_cli(capsys, "simulate", "--out", str(tmp_path / "x.csv"), *argv)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and match in lines[0] and "Traceback" not in res.stderr


def test_simulate_help_explains_units(capsys):
    res = run_cli(capsys, "simulate", "--help")
    assert res.returncode == 0
    for text in ("(N)", "(deg)", "(m/s)", "(s)", "(kg)", "--scenario", "radians"):
        assert text in res.stdout


@pytest.fixture(scope="module")
def figures_dir(tmp_path_factory):
    """``figures`` run once in this process (its own process is checked by the start-up and
    interrupt tests): the folder and what it printed."""
    out = tmp_path_factory.mktemp("figures")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["figures", "--out", str(out)]) == 0
    return out, printed.getvalue()


def test_figures_writes_every_png_and_the_table(figures_dir):
    out, stdout = figures_dir
    for spec in FIGURES:
        path = out / spec.filename
        assert path.exists() and path.stat().st_size > 10_000
    assert sorted(s.number for s in FIGURES) == list(range(2, 13))
    md = (out / "comparison.md").read_text()
    assert "| Source | Paper says | Simulated | Criterion | Verdict |" in md
    assert "10300 s" in md and "Fig. 12" in md
    assert md.split("\n", 2)[2] in stdout  # the printed table is the written one
    rows = (out / "comparison.csv").read_text().strip().splitlines()
    assert rows[0] == "source,statement,simulated,criterion,verdict" and len(rows) >= 18


def test_figures_table_verdicts(figures_dir):
    import csv

    out, _ = figures_dir
    with (out / "comparison.csv").open() as fh:
        rows = {(r["source"], r["statement"]): r for r in csv.DictReader(fh)}
    verdict = {k[1]: v["verdict"] for k, v in rows.items()}
    assert verdict["at full thrust (20 N) the tank empties in 10300 s"] == HOLDS
    assert (
        verdict["Aft tank: the attitude impact of fuel burn has the opposite direction to Normal"]
        == HOLDS
    )
    assert not any("rigid part unchanged" in s for s in verdict)  # a variant, not the paper's
    assert all(v in (HOLDS, "partly", FAILS) for v in verdict.values())


def test_figures_bad_option(capsys):
    res = run_cli(capsys, "figures", "--out", "x", "--dt", "0")
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
