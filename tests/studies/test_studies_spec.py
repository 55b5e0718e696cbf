"""Study specs: cases in a fixed order, seeded samples, parameter paths, one-line errors."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pytest

from airship_casadi import AirshipParams, FuelTank
from airship_casadi.errors import InputError
from airship_casadi.studies import StudySpec, load_spec
from airship_casadi.studies.fields import parameter_field, with_parameters

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DOCS = Path(__file__).resolve().parents[2] / "docs" / "studies.md"
DATA = Path(__file__).resolve().parents[2] / "airship_casadi" / "data"
MAP = {
    "job": "modes",
    "modes": {"controls": {"T_main": 20.0}},
    "grid": {"tank.x": {"start": -0.95, "stop": 0.95, "num": 3}, "fuel_fraction": [1.0, 0.0]},
}


def test_grid_cases_are_the_product_last_axis_fastest():
    spec = StudySpec.from_dict(MAP)
    assert spec.cases() == [
        {"tank.x": x, "fuel_fraction": f} for x in (-0.95, 0.0, 0.95) for f in (1.0, 0.0)
    ]
    assert spec.n_cases == 6 and [a.name for a in spec.axes] == ["tank.x", "fuel_fraction"]
    assert spec.plot == {"x": "tank.x", "y": "fuel_fraction", "value": "pitch_pendulum.damping"}
    # TOML dotted keys (nested tables) name the same axes as quoted dotted names
    nested = {**MAP, "grid": {"tank": {"x": MAP["grid"]["tank.x"]}, "fuel_fraction": [1.0, 0.0]}}
    assert StudySpec.from_dict(nested).cases() == spec.cases()
    assert StudySpec.from_dict(nested).fingerprint == spec.fingerprint


def test_samples_are_seeded_and_crossed_with_the_grid():
    data = {
        "job": "scenario",
        "grid": {"fuel_fraction": [1.0, 0.5]},
        "sample": {
            "n": 4,
            "seed": 7,
            "axes": {
                "turbulence.seed": {"integers": [0, 1000]},
                "gust.amplitude": {"uniform": [-12.0, -8.0]},
            },
        },
    }
    spec = StudySpec.from_dict(data)
    cases = spec.cases()
    assert spec.n_cases == len(cases) == 8
    assert all(isinstance(c["turbulence.seed"], int) for c in cases)
    assert all(-12.0 <= c["gust.amplitude"] < -8.0 for c in cases)
    # every grid point sees the same draws, and the same seed gives the same draws
    draws = [{k: v for k, v in c.items() if k != "fuel_fraction"} for c in cases]
    assert draws[:4] == draws[4:] and len({d["turbulence.seed"] for d in draws[:4]}) == 4
    assert StudySpec.from_dict(data).cases() == cases
    other = StudySpec.from_dict({**data, "sample": {**data["sample"], "seed": 8}})
    assert other.cases() != cases and other.fingerprint != spec.fingerprint
    assert spec.plot is None  # no default picture of a random sample


def test_fingerprint_covers_what_decides_the_rows():
    spec = StudySpec.from_dict(MAP)
    assert StudySpec.from_dict({**MAP, "title": "another title"}).fingerprint == spec.fingerprint
    changed = {**MAP, "modes": {"controls": {"T_main": 19.0}}}
    assert StudySpec.from_dict(changed).fingerprint != spec.fingerprint
    assert StudySpec.from_dict(spec.to_dict()).cases() == spec.cases()
    assert StudySpec.from_dict(spec.to_dict()).fingerprint == spec.fingerprint


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"jbo": 1}, r"^jbo: unknown key"),
        (
            {"job": "nope"},
            r"^study job must be one of \['modes', 'scenario', 'ocp', 'closed_loop'",
        ),
        ({"grid": {"tank.q": [1.0]}}, r"^grid\.tank\.q: unknown field"),
        ({"grid": {"fuel_fracton": [1.0]}}, r"^grid\.fuel_fracton: unknown field"),
        ({"grid": {"fuel_fraction": []}}, r"^grid\.fuel_fraction: empty axis"),
        (
            {"grid": {"fuel_fraction": {"start": 0, "stop": 1, "num": 0}}},
            r"^grid\.fuel_fraction: empty axis \(num = 0\)",
        ),
        (
            {"grid": {"fuel_fraction": [1.0, "half"]}},
            r"^grid\.fuel_fraction\[1\] must be a number \(-\), got 'half'",
        ),
        ({"grid": {"fuel_fraction": [True]}}, r"^grid\.fuel_fraction\[0\] must be a number"),
        ({"grid": {"fuel_fraction": 0.5}}, r"^grid\.fuel_fraction must be a list of values"),
        ({"grid": {"fuel_fraction": [1.5]}}, r"^grid\.fuel_fraction\[0\] = 1\.5: fuel_fraction"),
        ({"grid": {"tank.x": [20.0]}}, r"^grid\.tank\.x\[0\] = 20\.0: tanks\['main'\] box"),
        ({"modes": {"airpseed": 20.0}}, r"^modes\.airpseed: unknown key"),
        ({"modes": {"free": ["T_main", "thrust"]}}, r"^modes: unknown free control"),
        ({"sample": {"n": 3, "seed": 1}}, r"^sample\.axes: missing"),
        (
            {"sample": {"n": 0, "seed": 1, "axes": {"airspeed": {"uniform": [5, 10]}}}},
            r"^sample\.n must be >= 1",
        ),
        (
            {"sample": {"n": 2, "seed": 1, "axes": {"airspeed": {"gauss": [5, 1]}}}},
            r"^sample\.axes\.airspeed must be one distribution of",
        ),
        (
            {"sample": {"n": 2, "seed": 1.5, "axes": {"airspeed": {"uniform": [5, 10]}}}},
            r"^sample\.seed must be an integer",
        ),
        (
            {"sample": {"n": 2, "seed": 1, "axes": {"fuel_fraction": {"uniform": [0, 1]}}}},
            r"^sample\.axes\.fuel_fraction: also a grid axis",
        ),
        ({"plot": {"x": "tank.x", "y": "airspeed"}}, r"^plot\.y must be one of the axes"),
        ({"codegen": "yes"}, r"^codegen: codegen must be True, False or 'auto'"),
    ],
)
def test_a_bad_spec_is_one_line_naming_the_key(change, message):
    with pytest.raises(InputError) as exc:
        StudySpec.from_dict({**MAP, **change})
    text = str(exc.value)
    assert "\n" not in text and re.search(message, text), text


def test_job_settings_are_checked_with_the_key():
    with pytest.raises(InputError, match=r"^scenario\.channels: 'pitch' is not one of"):
        StudySpec.from_dict({"job": "scenario", "scenario": {"channels": ["pitch"]}})
    with pytest.raises(InputError, match=r"^scenario\.turbulence\.sigma must be a number"):
        StudySpec.from_dict({"job": "scenario", "scenario": {"turbulence": {"sigma": "x"}}})
    with pytest.raises(InputError, match=r"^ocp\.problem must be one of"):
        StudySpec.from_dict({"job": "ocp", "ocp": {"problem": "hover"}})
    with pytest.raises(InputError, match=r"^ocp\.n_intervalls: unknown key"):
        StudySpec.from_dict({"job": "ocp", "ocp": {"n_intervalls": 10}})
    ocp = StudySpec.from_dict({"job": "ocp", "grid": {"horizon": [60, 90], "gust.length": [10]}})
    assert ocp.cases()[0] == {"horizon": 60.0, "gust.length": 10.0}


def test_a_spec_file_names_itself_in_errors_and_finds_its_params(tmp_path):
    heavy = AirshipParams.as500().replace(rigid_mass=20.0)
    heavy.save_toml(tmp_path / "heavy.toml")
    (tmp_path / "study.toml").write_text(
        'job = "modes"\nparams = "heavy.toml"\n[grid]\nfuel_fraction = [1.0, 0.5]\n'
    )
    spec = load_spec(tmp_path / "study.toml")
    assert spec.params["rigid_mass"] == 20.0 and spec.n_cases == 2
    (tmp_path / "bad.toml").write_text('job = "modes"\n[grid]\nfuel_fraction = []\n')
    with pytest.raises(InputError, match=r"bad\.toml: grid\.fuel_fraction: empty axis"):
        load_spec(tmp_path / "bad.toml")
    with pytest.raises(InputError, match="study spec not found"):
        load_spec(tmp_path / "none.toml")


def _doc_specs() -> list[str]:
    return re.findall(r"```toml\n(.*?)```", DOCS.read_text(), re.DOTALL)


def test_the_examples_of_the_docs_are_valid_specs():
    specs = [tomllib.loads(text) for text in _doc_specs()]
    jobs = [s["job"] for s in specs if "job" in s]
    assert "modes" in jobs and "scenario" in jobs  # a stability map and a Monte Carlo
    for data in specs:
        if "job" in data:
            StudySpec.from_dict(data, base_dir=DOCS.parent)


def test_parameter_paths_set_one_number():
    data = json.loads(json.dumps(AirshipParams.as500().to_dict()))
    moved = with_parameters(data, {"tank.x": -0.5, "tank.capacity": 1.0})
    base = AirshipParams.as500()
    assert moved.tanks[0].full_cm == (-0.5, 0.0, 1.17)
    assert moved.rigid_cm == base.rigid_cm  # only the tank moves
    assert moved.tanks[0].capacity == 1.0 and moved.tanks[0].fuel == 1.0  # still full
    tail = with_parameters(data, {"engines.tail.x": -3.0, "rigid_cm.z": 0.2})
    assert tail.engines[1].position == (-3.0, 0.0, 0.25) and tail.rigid_cm[2] == 0.2
    assert data["tanks"][0]["full_cm"][0] == 0.95  # the base data is not touched
    assert parameter_field("tanks.main.capacity", data).unit == "kg"
    assert parameter_field("buoyancy.mode", data).kind is str
    two = base.replace(tanks=(*base.tanks, FuelTank("aux", 1.0, (0.0, 0.0, 1.0))))
    data2 = json.loads(json.dumps(two.to_dict()))
    with pytest.raises(InputError, match=r"the tanks \['main', 'aux'\]: write tanks\.<name>\.x"):
        parameter_field("tank.x", data2)
    assert with_parameters(data2, {"tanks.aux.x": 0.5}).tanks[1].full_cm[0] == 0.5
    with pytest.raises(InputError, match="not one number"):
        parameter_field("rigid_cm", data)
    ballonets = AirshipParams.load_toml(DATA / "as500_ballonets.toml")
    data3 = json.loads(json.dumps(ballonets.to_dict()))
    assert with_parameters(data3, {"ballonets.fore.x": 1.5}).ballonets[0].center[0] == 1.5
    assert parameter_field("ballonets.aft.volume", data3).unit == "m^3"


def test_the_plot_draws_names_as_categories_and_angles_in_degrees():
    from airship_casadi.plotting.study import _axis, _shown

    positions, unit, names = _axis(["nmpc", "fixed-lqr", "nmpc"], "")
    assert positions.tolist() == [0.0, 1.0, 0.0] and names == ["nmpc", "fixed-lqr"]
    degrees, unit = _shown([0.5, None, "x"], "rad")
    assert unit == "deg" and degrees[0] == pytest.approx(28.6479, abs=1e-4)
    assert all(d != d for d in degrees[1:])  # no value: blank (NaN)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        # two names of one parameter: the table would show one varying while the other acted
        (
            {"job": "modes", "grid": {"tank.x": [0.1, 0.2], "tanks.main.full_cm.x": [0.3]}},
            r"^grid\.tanks\.main\.full_cm\.x: sets the same parameter as the axis 'tank\.x' "
            r"\(tanks\.main\.full_cm\.0\)",
        ),
        (
            {
                "job": "modes",
                "grid": {"tank.x": [0.1, 0.2]},
                "sample": {
                    "n": 2,
                    "seed": 0,
                    "axes": {"tanks.main.full_cm.x": {"uniform": [0, 1]}},
                },
            },
            r"^sample\.axes\.tanks\.main\.full_cm\.x: sets the same parameter",
        ),
        # a quoted dotted name and a TOML dotted key for one axis
        (
            {"job": "modes", "grid": {"tank.x": [0.1], "tank": {"x": [0.2]}}},
            r"^grid\.tank\.x: given twice",
        ),
        (
            {"job": "closed_loop", "grid": {"controller": ["fixed-lqr", "fixed-lqr"]}},
            r"^grid\.controller\[1\] = 'fixed-lqr' repeats grid\.controller\[0\]",
        ),
        (
            {"job": "modes", "grid": {"fuel_fraction": {"start": 1, "stop": 1, "num": 2}}},
            r"^grid\.fuel_fraction\[1\] = 1\.0 repeats",
        ),
        (
            {"job": "modes", "grid": {"fuel_fraction": {"start": 0, "stop": 1, "num": 10**9}}},
            r"^grid\.fuel_fraction: the study would have 1,000,000,000 cases, more than "
            r"max_cases = 1,000,000; .* max_cases = N",
        ),
        (
            {
                "job": "modes",
                "max_cases": 999,
                "grid": {  # the third axis crosses the limit (each value is checked: keep few)
                    "fuel_fraction": {"start": 0, "stop": 1, "num": 10},
                    "tank.x": {"start": -0.9, "stop": 0.9, "num": 10},
                    "rigid_cm.z": {"start": 0.0, "stop": 0.1, "num": 10},
                },
            },
            r"^grid\.rigid_cm\.z: the study would have 1,000 cases, more than max_cases = 999",
        ),
        (
            {
                "job": "scenario",
                "sample": {
                    "n": 10**9,
                    "seed": 0,
                    "axes": {"turbulence.seed": {"integers": [0, 9]}},
                },
            },
            r"^sample\.n: the study would have 1,000,000,000 cases",
        ),
        (
            {"job": "modes", "max_cases": 3, "grid": {"fuel_fraction": [0.0, 0.5, 0.75, 1.0]}},
            r"^grid\.fuel_fraction: the study would have 4 cases, more than max_cases = 3",
        ),
        (
            {"job": "closed_loop", "closed_loop": {"ts": 0}},
            r"^closed_loop\.ts must be > 0 s, got 0",
        ),
        (
            {"job": "closed_loop", "closed_loop": {"output_step": 1e-6}},
            r"^closed_loop: duration / output_step = 5e\+09 samples per case, more than 1e\+06",
        ),
        (
            {"job": "closed_loop", "closed_loop": {"condition": "gust", "gust": ["a", 1, 2]}},
            r"^closed_loop\.gust\[0\] must be a number, got 'a'",
        ),
        (
            {"job": "closed_loop", "closed_loop": {"condition": "gust", "gust": [-10, 6000, 20]}},
            r"^closed_loop\.gust: gust\.start = 6000 s is after the end of the flight",
        ),
        (
            {
                "job": "closed_loop",
                "closed_loop": {"condition": "gust"},
                "grid": {"gust.start": [100.0, 5000.0]},
            },
            r"^grid\.gust\.start\[1\] = 5000\.0: gust\.start = 5000 s is after the end",
        ),
        (
            {
                "job": "scenario",
                "scenario": {"turbulence": {"seed": 3}},
                "sample": {"n": 2, "seed": 0, "axes": {"turbulence.seed": {"integers": [0, 9]}}},
            },
            r"^scenario\.turbulence\.seed: no case uses it \(the axis turbulence\.seed sets",
        ),
        (
            {"job": "closed_loop", "closed_loop": {"horizon": 300.0}},
            r"^closed_loop\.horizon: no case uses it \(only the predictive controllers nmpc and "
            r"rti have a horizon\)",
        ),
        (
            {"job": "closed_loop", "closed_loop": {"seed": 4}},
            r"^closed_loop\.seed: no case uses it \(only the turbulence condition has a seed\)",
        ),
        (
            {
                "job": "closed_loop",
                "closed_loop": {"controller": "nmpc"},
                "grid": {"controller": ["nmpc"]},
            },
            r"^closed_loop\.controller: also the axis grid\.controller",
        ),
        (
            {"job": "ocp", "ocp": {"horizon": 90.0}, "grid": {"horizon": [60.0, 120.0]}},
            r"^ocp\.horizon: also the axis grid\.horizon",
        ),
        (
            {"job": "ocp", "ocp": {"problem": "mass-trim"}},
            r"^ocp: mass-trim needs an airship that can move mass",
        ),
        (
            {"job": "ocp", "ocp": {"bounds": {"T_main": [0]}}},
            r"^ocp\.bounds\.T_main must be \[lo, hi\]",
        ),
        (
            {**MAP, "plot": {"x": "tank.x", "y": "fuel_fraction", "value": "pitch.dampin"}},
            r"^plot\.value must be an output column of the modes job .* got 'pitch\.dampin'",
        ),
        ({"job": "modes", "params": 500}, r"^params must be \"AS500\", an example name"),
    ],
)
def test_a_spec_that_would_be_silently_wrong_or_unbounded_is_refused(data, message):
    with pytest.raises(InputError) as exc:
        StudySpec.from_dict(data)
    text = str(exc.value)
    assert "\n" not in text and re.search(message, text), text


def test_the_right_spellings_of_those_specs_are_accepted(tmp_path):
    # the horizon with an NMPC among the controllers, a seed with turbulence
    StudySpec.from_dict(
        {
            "job": "closed_loop",
            "closed_loop": {"horizon": 300.0},
            "grid": {"controller": ["nmpc", "fixed-lqr"]},
        }
    )
    StudySpec.from_dict(
        {"job": "closed_loop", "closed_loop": {"condition": "turbulence", "seed": 4}}
    )
    # the limit is raised in the spec; a valid plot value of each job
    spec = StudySpec.from_dict(
        {"job": "modes", "max_cases": 4, "grid": {"fuel_fraction": [0, 0.5, 0.75, 1]}}
    )
    assert spec.n_cases == 4 and StudySpec.from_dict(spec.to_dict()).fingerprint == spec.fingerprint
    for job, value in (
        ("modes", "heave.real"),
        ("scenario", "airspeed.std"),
        ("ocp", "plan.T_main.max"),
        ("ocp", "replay.final_altitude"),
        ("closed_loop", "loop.rms_T_main_effort_N"),
    ):
        data = {
            "job": job,
            "grid": {"tank.x": [0.5, 0.9], "rigid_cm.z": [0.1, 0.2]},
            "plot": {"x": "tank.x", "y": "rigid_cm.z", "value": value},
        }
        assert StudySpec.from_dict(data).plot["value"] == value
    # an example airship by name, as --params takes it; a spec written with a UTF-8 BOM
    two = StudySpec.from_dict({"job": "modes", "params": "as500_two_tanks"})
    assert [t["name"] for t in two.params["tanks"]] == [
        t.name for t in AirshipParams.example("as500_two_tanks").tanks
    ]
    (tmp_path / "bom.toml").write_bytes(
        'job = "modes"\n[grid]\nfuel_fraction = [1.0, 0.5]\n'.encode("utf-8-sig")
    )
    assert load_spec(tmp_path / "bom.toml").n_cases == 2


@pytest.mark.parametrize("name", ["AS500", "as500", "as500_two_tanks", "as500_ballonets"])
def test_the_command_line_and_a_spec_take_the_same_airship_names(name):
    from argparse import Namespace

    from airship_casadi.cli.options import params_from_args

    from_cli = params_from_args(Namespace(params=name, aero_reading=None))
    from_spec = StudySpec.from_dict({"job": "modes", "params": name}).params
    assert json.loads(json.dumps(from_cli.to_dict())) == from_spec
