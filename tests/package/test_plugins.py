"""Plug-ins from one file outside the package (``tests/plugins/toy_plugin.py``): a transcription,
a wind-field type and a study job, each run through the command line (``--plugin FILE``) and
the API, and checked against what the package computes without them."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from inprocess import run_cli

from airship_casadi.errors import InputError
from airship_casadi.registry import PLUGIN_VARIABLE, load_plugin

ROOT = Path(__file__).resolve().parents[2]
PLUGIN = ROOT / "tests" / "plugins" / "toy_plugin.py"
CM_SPEC = 'job = "toy_cm"\n[grid]\nfuel_fraction = [1.0, 0.5, 0.0]\n"tank.x" = [0.95, -0.95]\n'


def cli(*args: str, plugin: bool = True, **kw) -> subprocess.CompletedProcess:
    """``airship-casadi [--plugin toy_plugin.py] ARGS`` in a fresh process."""
    pre = ["--plugin", str(PLUGIN)] if plugin else []
    return subprocess.run(
        [sys.executable, "-m", "airship_casadi", *pre, *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        **kw,
    )


def run_main(capsys, *args: str) -> tuple[int, str]:
    """``airship-casadi --plugin toy_plugin.py ARGS`` in this process (the ``toy`` fixture
    unregisters what the plug-in adds): the exit code and stderr."""
    run = run_cli(capsys, "--plugin", str(PLUGIN), *args)
    return run.returncode, run.stderr


@pytest.fixture(scope="module")
def toy(toy_plugin):
    """The plug-in loaded in this process (``toy_plugin`` in conftest: its entries removed
    afterwards)."""
    return toy_plugin


def test_the_command_line_lists_what_the_plugin_adds():
    plain = cli("ocp", "cruise", "--help", plugin=False)
    added = cli("ocp", "cruise", "--help")
    assert plain.returncode == added.returncode == 0
    assert "{shooting,collocation}" in plain.stdout and "toy" not in plain.stdout
    assert "{shooting,collocation,toy}" in added.stdout and "fixed number of RK4" in added.stdout
    missing = cli("--plugin", "no/such.py", "demo", plugin=False)
    assert missing.returncode == 2
    assert missing.stderr.strip() == (
        "airship-casadi: error: plugin must be an existing .py file, got 'no/such.py'"
    )


def _ocp(capsys, tmp_path: Path, name: str, *transcription: str) -> dict:
    code, err = run_main(
        capsys, "ocp", "cruise", "--horizon", "40", "--intervals", "4", "--no-plots",
        "--out", str(tmp_path / name), *transcription,
    )  # fmt: skip
    assert code == 0, err
    return json.loads((tmp_path / name / "summary.json").read_text())


def test_a_plugin_transcription_through_the_command_line(toy, tmp_path, capsys):
    """Ten fixed RK4 steps on 10 s intervals are the built-in shooting's steps (<= 1 s): the
    same plan, under the plug-in's name."""
    fixed = _ocp(
        capsys, tmp_path, "toy", "--transcription", "toy", "--transcription-option", "steps=10"
    )
    shooting = _ocp(capsys, tmp_path, "shooting", "--transcription", "shooting")
    assert fixed["transcription"] == "toy shooting, 10 RK4 steps per interval"
    assert fixed["solver"]["status"] == "Solve_Succeeded"
    assert fixed["solver"]["objective"] == pytest.approx(shooting["solver"]["objective"], rel=1e-8)
    fine = _ocp(
        capsys, tmp_path, "fine", "--transcription", "toy", "--transcription-option", "steps=20"
    )
    assert fine["transcription"] == "toy shooting, 20 RK4 steps per interval"
    assert fine["solver"]["objective"] != pytest.approx(fixed["solver"]["objective"], rel=1e-8)
    code, err = run_main(capsys, "ocp", "cruise", "--transcription", "toy", "--degree", "2")
    assert code == 2 and "--degree: not an option of --transcription toy" in err


def test_a_plugin_transcription_through_the_api(toy):
    from airship_casadi.cases import problems
    from airship_casadi.ocp import MultipleShooting, make_transcription

    transcription = make_transcription("toy", steps=4)
    assert isinstance(transcription, toy.FixedStepShooting)
    model = problems.normal_model()
    prob = problems.cruise(model, horizon=16.0, n_intervals=4, start=problems.steady_start(model))
    plan = prob.solve(transcription=transcription)
    same = prob.solve(transcription=MultipleShooting(integrator={"rk4_max_step": 1.0}))
    assert plan.stats.status == "Solve_Succeeded"
    assert plan.transcription == "toy shooting, 4 RK4 steps per interval"
    np.testing.assert_allclose(plan.x, same.x, rtol=1e-7, atol=1e-9)


def _trajectory(path: Path) -> dict[str, np.ndarray]:
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def test_a_plugin_wind_field_through_the_command_line(toy, tmp_path, capsys):
    """The toy's vertical wind flies as the built-in steady wind of the same velocity: the
    airship rises with the air, 1.5 m/s above the calm flight."""
    common = ["simulate", "--duration", "30", "--thrust", "10", "--altitude", "50"]
    runs = {
        "t": [*common, "--wind-field", "toy_vertical(up=1.5)"],
        "s": [*common, "--wind-field", "steady(velocity=[0, 0, -1.5])"],
        "c": common,
    }
    for name, argv in runs.items():
        code, err = run_main(capsys, *argv, "--out", str(tmp_path / f"{name}.csv"))
        assert code == 0, err
    a, b = _trajectory(tmp_path / "t.csv"), _trajectory(tmp_path / "s.csv")
    assert np.all(a["Wz"] == -1.5) and np.all(a["Wx"] == 0.0)
    risen = _trajectory(tmp_path / "c.csv")["z"][-1] - a["z"][-1]
    assert risen == pytest.approx(1.5 * 30.0, rel=0.01)
    for key in a:
        np.testing.assert_allclose(a[key], b[key], rtol=1e-9, atol=1e-9, err_msg=key)
    code, err = run_main(
        capsys, *common, "--wind-field", "toy_vertical(down=1)", "--out", str(tmp_path / "x.csv")
    )
    assert code == 2 and "unknown key(s) ['down']; keys are ['up']" in err


def test_a_plugin_wind_field_through_the_api(toy, tmp_path):
    from airship_casadi.wind import load_field

    (tmp_path / "up.toml").write_text('[[field]]\ntype = "toy_vertical"\nup = 2.0\n')
    for field in (load_field(tmp_path / "up.toml"), load_field("toy_vertical(up=2)")):
        assert isinstance(field, toy.VerticalWind)
        np.testing.assert_array_equal(field([[0.0, 0.0, -30.0], [500.0, 9.0, -2.0]], 7.0), [
            [0.0, 0.0, -2.0], [0.0, 0.0, -2.0]
        ])  # fmt: skip
        assert field.uniform


def _expected_cm(fuel_fraction: float, tank_x: float) -> tuple[float, float]:
    from airship_casadi.params import AirshipParams
    from airship_casadi.studies.fields import with_parameters

    data = json.loads(json.dumps(AirshipParams.as500().to_dict()))  # as a spec holds it
    params = with_parameters(data, {"tank.x": tank_x})
    fuel = fuel_fraction * params.capacities()
    mass = params.rigid_mass + fuel.sum() + params.nominal_air().sum()
    return float(params.system_cm(fuel)[0]), float(mass)


def _check_cm_table(folder: Path) -> None:
    from airship_casadi.studies import read_table

    rows = read_table(folder)
    assert len(rows) == 6 and all(r["status"] == "ok" for r in rows)
    for r in rows:
        cm_x, mass = _expected_cm(r["fuel_fraction"], r["tank.x"])
        assert r["cm_x"] == pytest.approx(cm_x, rel=1e-12)
        assert r["mass"] == pytest.approx(mass, rel=1e-12)
    assert len({r["cm_x"] for r in rows}) == 5  # the empty tanks' two cases share their CM


def test_a_plugin_study_job_through_the_command_line_on_worker_processes(toy, tmp_path, capsys):
    (tmp_path / "cm.toml").write_text(CM_SPEC)
    code, err = run_main(
        capsys, "study", str(tmp_path / "cm.toml"), "--out", str(tmp_path / "cm"),
        "--workers", "2", "--no-progress",
    )  # fmt: skip
    assert code == 0, err
    assert "study toy_cm: 6 cases (6 ok" in err and "2 local processes" in err
    _check_cm_table(tmp_path / "cm")
    workers = {r["worker"] for r in csv.DictReader((tmp_path / "cm" / "timings.csv").open())}
    assert workers  # the rows came from the workers


def test_a_plugin_study_job_on_spawned_workers(toy, tmp_path, monkeypatch):
    """Spawned workers import nothing of the parent: they find the plug-in's job class by its
    module name in the files of AIRSHIP_CASADI_PLUGINS."""
    from airship_casadi.parallel import process_pool
    from airship_casadi.studies import run_study

    monkeypatch.setenv(PLUGIN_VARIABLE, str(PLUGIN))
    with process_pool(2, mp_context="spawn") as pool:
        run_study(CM_SPEC_DICT, tmp_path / "cm", executor=pool, workers=2, progress=False)
    _check_cm_table(tmp_path / "cm")


CM_SPEC_DICT = {
    "job": "toy_cm",
    "grid": {"fuel_fraction": [1.0, 0.5, 0.0], "tank.x": [0.95, -0.95]},
}


def test_plugin_files_load_once_under_a_stable_name(toy, tmp_path):
    """The variable's files load in a fresh process on the first lookup; a second file of the
    same module name is refused, naming both; a plug-in that fails is one line naming it."""
    import os

    env = {**os.environ, PLUGIN_VARIABLE: str(PLUGIN)}
    probe = (
        "from airship_casadi.ocp.transcription import TRANSCRIPTIONS\n"
        "import sys\n"
        "print(TRANSCRIPTIONS.names(), 'airship_casadi_plugin_toy_plugin' in sys.modules)\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", probe], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert run.stdout.strip() == "('shooting', 'collocation', 'toy') True", run.stderr
    (tmp_path / "toy_plugin.py").write_text("raise ZeroDivisionError('on purpose')\n")
    assert load_plugin(PLUGIN) == toy.__name__  # loaded here by the fixture: the same module
    with pytest.raises(InputError, match="has its module name 'airship_casadi_plugin_toy_plugin'"):
        load_plugin(tmp_path / "toy_plugin.py")
    broken = cli("--plugin", str(tmp_path / "toy_plugin.py"), "demo", plugin=False)
    assert broken.returncode == 2
    assert broken.stderr.strip().endswith("toy_plugin.py: ZeroDivisionError: on purpose")
    assert len(broken.stderr.strip().splitlines()) == 1
