"""The FMU export, checked with FMPy as the independent FMI importer, validator and simulator.

The FMUs are built once per session (FMI 2.0 and 3.0, model exchange and co-simulation in one
each). FMPy validates them, simulates the paper's Normal thrust case and the elevator step with
its own CVODE (model exchange) and through the FMU's RK4 (co-simulation), calls the directional
derivatives and the FMU-state functions; the results are held against the project's simulator
and linearisation.
"""

from __future__ import annotations

import dataclasses
import functools
import re
import shutil
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

from fmpy.validation import validate_fmu  # noqa: E402

from airship_casadi import AirshipModel, AirshipParams, Linearizer, simulate  # noqa: E402
from airship_casadi.cases.scenarios import ELEVATOR, ELEVATOR_TIME, THRUST, scenario  # noqa: E402
from airship_casadi.cli import main  # noqa: E402
from airship_casadi.errors import CompilationError, InputError  # noqa: E402
from airship_casadi.fmi import FmuInterface, export_fmu  # noqa: E402
from airship_casadi.fmi.variables import STEP_NAME  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")

T_END = 5000.0  # s: pitch and altitude are compared here


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """{2: path, 3: path}: the AS500's FMI 2.0 and FMI 3.0 FMUs (both kinds)."""
    folder = tmp_path_factory.mktemp("fmu")
    params = AirshipParams.as500()
    return {v: export_fmu(params, folder / f"as500_fmi{v}.fmu", fmi_version=v) for v in (2, 3)}


@pytest.fixture(scope="session")
def interface(airship):
    return FmuInterface(airship(AirshipParams.as500()))


def _start(case) -> dict[str, float]:
    """Start values of a scenario case by name: the states and its main thrust."""
    names = case.model.state_names
    return {**dict(zip(names, map(float, case.x0))), "T_main": THRUST}


def _run(path, fmi_type, case, **kw):
    return fmpy.simulate_fmu(
        str(path),
        fmi_type=fmi_type,
        stop_time=T_END,
        start_values={**_start(case), **kw.pop("start_values", {})},
        output=["theta", "z"],
        **kw,
    )


#: The project's integrators the FMU is held against: CVODES at tight tolerances, and its RK4
#: (default step, as the FMU's co-simulation).
INTEGRATORS = {"exact": {"rtol": 1e-11, "atol": 1e-11}, "rk4": {"method": "rk4"}}


@functools.cache
def _reference(scenario_name: str, integrator: str):
    """The Normal case of a scenario simulated by the project on a 5 s grid to T_END."""
    case = scenario(scenario_name).case("Normal")
    grid = np.linspace(0.0, T_END, 1001)
    return simulate(
        case.model, case.x0, grid, controls=case.controls, integrator=INTEGRATORS[integrator]
    )


def _rel(a, b):
    return abs(a / b - 1.0)


# ----------------------------------------------------------------------------- the archive
@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_validator_reports_nothing(fmus, version):
    assert validate_fmu(str(fmus[version])) == []


@pytest.mark.parametrize("version", [2, 3])
def test_the_binary_needs_only_libc_and_libm_and_exports_only_fmi(fmus, version, tmp_path):
    if shutil.which("readelf") is None:
        pytest.skip("needs readelf")
    with zipfile.ZipFile(fmus[version]) as zf:
        (name,) = [n for n in zf.namelist() if n.startswith("binaries/")]
        assert name == (
            "binaries/linux64/AS500.so" if version == 2 else "binaries/x86_64-linux/AS500.so"
        )
        lib = Path(zf.extract(name, tmp_path))
    dynamic = subprocess.run(["readelf", "-d", str(lib)], capture_output=True, text=True).stdout
    needed = {line.split("[")[1].rstrip("]") for line in dynamic.splitlines() if "NEEDED" in line}
    assert needed and needed <= {"libc.so.6", "libm.so.6"}, needed
    symbols = subprocess.run(
        ["readelf", "--dyn-syms", "-W", str(lib)], capture_output=True, text=True
    ).stdout
    exported = {
        row.split()[-1]
        for row in symbols.splitlines()
        if " GLOBAL " in row and " DEFAULT " in row and " UND " not in row
    }
    assert exported and all(s.startswith(f"fmi{version}") for s in exported), exported
    assert f"fmi{version}GetDirectionalDerivative" in exported


def test_model_description_names_every_variable_with_units(fmus, interface):
    md = fmpy.read_model_description(str(fmus[2]))
    by_name = {v.name: v for v in md.modelVariables}
    lay = interface.model.layout
    for name in lay.state.names:
        assert by_name[name].causality == "output" and by_name[f"der({name})"].derivative
    for name in lay.control.names + lay.wind.names:
        assert by_name[name].causality == "input"
        assert by_name[name].description
    assert by_name["theta"].unit == "rad" and by_name["der(u)"].unit == "m/s2"
    assert by_name["dWx"].unit == "m/s2" and by_name["T_main"].unit == "N"
    for name in ("airspeed", "alpha", "beta", "total_mass", "cm[1]", "cm[3]", "inertia[2,2]"):
        assert by_name[name].causality == "output", name
    assert by_name["aero.CM4"].causality == "parameter"
    assert by_name["aero.CM4"].variability == "tunable"
    assert by_name["engines[1].burn_rate"].unit == "kg/(N.s)"
    assert md.modelExchange.providesDirectionalDerivative
    assert md.coSimulation.providesDirectionalDerivative
    md3 = fmpy.read_model_description(str(fmus[3]))
    root = ElementTree.fromstring(zipfile.ZipFile(fmus[3]).read("modelDescription.xml"))
    for kind in ("ModelExchange", "CoSimulation"):
        assert root.find(kind).get("providesDirectionalDerivatives") == "true"
    assert {v.name for v in md3.modelVariables} == set(by_name) | {"time"}


@pytest.mark.parametrize(
    "model",
    [
        AirshipModel(AirshipParams.as500()),
        AirshipModel(AirshipParams.as500(), time_varying_mass=False),
        AirshipModel(AirshipParams.as500(), hull_gradient=True),
        AirshipModel(AirshipParams.example("as500_two_tanks")),
        AirshipModel(AirshipParams.example("as500_ballonets")),
        AirshipModel(AirshipParams.example("as500_twin")),
    ],
    ids=["as500", "frozen-fuel", "hull-gradient", "two-tanks", "ballonets", "twin"],
)
def test_the_generated_functions_are_the_models(model):
    """At the nominal parameters fmu_eval is model.f and model.outputs at random points, to
    round-off (its graph merges their common terms), and it reads the parameters."""
    interface = FmuInterface(model)
    fmu_eval, _ = interface.functions
    rng = np.random.default_rng(7)
    for _ in range(5):
        x = model.hover_state() + rng.normal(0.0, 0.3, model.nx)
        u, w = rng.normal(0.0, 1.0, model.nu), rng.normal(0.0, 1.0, model.nw)
        xdot, y = fmu_eval(x, np.r_[u, w], interface.parameter_values)
        exact = np.asarray(model.f(x, u, w)).ravel()
        np.testing.assert_allclose(np.asarray(xdot).ravel(), exact, rtol=1e-14, atol=1e-16)
        out = model.outputs(x, u, w)
        flat = np.concatenate([np.asarray(o).ravel(order="F") for o in out])
        np.testing.assert_allclose(np.asarray(y).ravel(), flat, rtol=1e-14, atol=1e-16)
    heavier = interface.parameter_values.copy()
    heavier[[v.name for v in interface.of_kind("parameter")].index("rigid_mass")] *= 1.1
    xdot, y = fmu_eval(x, np.r_[u, w], heavier)
    assert not np.allclose(np.asarray(xdot).ravel(), exact)


# ----------------------------------------------------------------------------- simulation
@pytest.mark.parametrize("version", [2, 3])
def test_model_exchange_normal_case_matches_the_simulator(fmus, version):
    case = scenario("thrust").case("Normal")
    ref = _reference("thrust", "exact")
    res = _run(fmus[version], "ModelExchange", case, relative_tolerance=1e-10, output_interval=5.0)
    assert res["time"][-1] == pytest.approx(T_END)
    assert _rel(res["theta"][-1], ref["theta"][-1]) < 1e-6
    assert _rel(res["z"][-1], ref["z"][-1]) < 1e-6
    # the burn pitches the airship up, as in the paper's Fig. 2: the check has something to see
    assert np.degrees(res["theta"][-1]) > 5.0


@pytest.mark.parametrize("version", [2, 3])
def test_co_simulation_is_the_simulators_rk4_and_within_its_step_error(fmus, version):
    case = scenario("thrust").case("Normal")
    rk4, exact = _reference("thrust", "rk4"), _reference("thrust", "exact")
    res = _run(fmus[version], "CoSimulation", case, output_interval=5.0)
    for name in ("theta", "z"):
        assert _rel(res[name][-1], rk4[name][-1]) < 1e-12
        assert _rel(res[name][-1], exact[name][-1]) < 1e-6


def test_a_coarser_co_simulation_step_is_less_accurate(fmus):
    """rk4_max_step is the FMU's sub-step: 1 s steps are off by more than 0.1 s steps."""
    case = scenario("thrust").case("Normal")
    exact = _reference("thrust", "exact")
    fine = _run(fmus[2], "CoSimulation", case, output_interval=5.0)
    coarse = _run(fmus[2], "CoSimulation", case, output_interval=5.0, start_values={STEP_NAME: 1.0})
    err_fine = _rel(fine["z"][-1], exact["z"][-1])
    err_coarse = _rel(coarse["z"][-1], exact["z"][-1])
    assert err_coarse > 10 * err_fine


@pytest.mark.slow
@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
def test_elevator_step_matches_the_simulator(fmus, fmi_type):
    case = scenario("elevator").case("Normal")
    ref = _reference("elevator", "exact")
    steps = np.array(
        [(0.0, 0.0), (ELEVATOR_TIME, 0.0), (ELEVATOR_TIME, ELEVATOR), (T_END, ELEVATOR)],
        dtype=[("time", float), ("delta_e", float)],
    )
    res = _run(fmus[2], fmi_type, case, input=steps, relative_tolerance=1e-10, output_interval=1.0)
    tol = 1e-6
    assert _rel(res["theta"][-1], ref["theta"][-1]) < tol
    assert _rel(res["z"][-1], ref["z"][-1]) < tol
    # the elevator pitches it up by tens of degrees (Fig. 5): not the thrust case's 10 deg
    assert np.degrees(res["theta"][-1]) > 20.0


def test_a_parameter_set_through_fmi_acts_as_in_the_params(fmus):
    """Doubling the burn rate and changing CM4 through FMI moves pitch and altitude as the same
    change in AirshipParams does in the simulator."""
    params = AirshipParams.as500()
    e = params.engines[0]
    changed = params.replace(
        engines=(dataclasses.replace(e, burn_rate=2 * e.burn_rate), *params.engines[1:]),
        aero=dataclasses.replace(params.aero, CM4=1.2 * params.aero.CM4),
    )
    case = scenario("thrust").case("Normal")
    grid = np.linspace(0.0, T_END, 101)
    nominal = simulate(case.model, case.x0, grid, controls=case.controls)
    moved = simulate(AirshipModel(changed), case.x0, grid, controls=case.controls)
    res = _run(
        fmus[2],
        "ModelExchange",
        case,
        relative_tolerance=1e-10,
        output_interval=50.0,
        start_values={
            "engines[1].burn_rate": 2 * e.burn_rate,
            "aero.CM4": 1.2 * params.aero.CM4,
        },
    )
    assert abs(moved["theta"][-1] - nominal["theta"][-1]) > 0.05  # the change matters
    assert _rel(res["theta"][-1], moved["theta"][-1]) < 1e-6
    assert _rel(res["z"][-1], moved["z"][-1]) < 1e-6


# ----------------------------------------------------------------------------- derivatives
def _instance(path, tmp_path, version):
    unzipped = fmpy.extract(str(path), str(tmp_path / "unzipped"))
    md = fmpy.read_model_description(unzipped)
    if version == 2:
        from fmpy.fmi2 import FMU2Model

        fmu = FMU2Model(
            guid=md.guid,
            unzipDirectory=unzipped,
            modelIdentifier=md.modelExchange.modelIdentifier,
            instanceName="check",
        )
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    else:
        from fmpy.fmi3 import FMU3Model

        fmu = FMU3Model(
            guid=md.guid,
            unzipDirectory=unzipped,
            modelIdentifier=md.modelExchange.modelIdentifier,
            instanceName="check",
        )
        fmu.instantiate()
        fmu.enterInitializationMode(startTime=0.0)
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


@pytest.mark.parametrize("version", [2, 3])
def test_directional_derivatives_match_the_linearizer(fmus, interface, tmp_path, version):
    model = interface.model
    fmu, vr = _instance(fmus[version], tmp_path, version)
    set_real = fmu.setReal if version == 2 else fmu.setFloat64
    rng = np.random.default_rng(3)
    x = model.hover_state() + rng.normal(0.0, 0.2, model.nx)
    x[model.index("u")] = 18.0
    u = model.controls(T_main=20.0, delta_e=0.1, delta_r=-0.05, gamma=0.2)
    w = np.array([1.0, -2.0, 0.3, 0.01, 0.02, -0.01])
    names = model.state_names + model.control_names + model.wind_names
    set_real([vr[n] for n in names], list(np.r_[x, u, w]))
    fmu.exitInitializationMode()
    lm = Linearizer(model).at(x, u, w)
    jac = np.hstack([lm.A[0], lm.B[0], lm.E[0]])
    derivs = [vr[f"der({n})"] for n in model.state_names]
    for j, known in enumerate(names):
        column = fmu.getDirectionalDerivative(derivs, [vr[known]], [1.0])
        np.testing.assert_allclose(column, jac[:, j], rtol=1e-9, atol=1e-9 * np.abs(jac).max())
    # an output: d(airspeed)/du = u / V_a, d(alpha)/dw = u / (u^2 + w^2)
    uu, ww, vv = x[model.index("u")], x[model.index("w")], x[model.index("v")]
    speed = np.sqrt(uu**2 + vv**2 + ww**2)
    got = fmu.getDirectionalDerivative(
        [vr["airspeed"], vr["alpha"]], [vr["u"], vr["w"]], [1.0, 0.0]
    )
    assert got[0] == pytest.approx(uu / speed, rel=1e-12)
    assert got[1] == pytest.approx(-ww / (uu**2 + ww**2), rel=1e-12)
    fmu.terminate()
    fmu.freeInstance()


def test_the_fmu_refuses_parameters_out_of_range(fmus, tmp_path):
    """As AirshipParams: rigid_mass and air_density > 0, a burn rate >= 0, rk4_max_step > 0."""
    from fmpy.fmi1 import FMICallException

    fmu, vr = _instance(fmus[2], tmp_path, 2)
    for name, bad in (("rigid_mass", -1.0), ("air_density", 0.0), (STEP_NAME, 0.0)):
        with pytest.raises(FMICallException):
            fmu.setReal([vr[name]], [bad])
    with pytest.raises(FMICallException):
        fmu.setReal([vr["engines[1].burn_rate"]], [-1e-6])
    fmu.setReal([vr["engines[1].burn_rate"]], [0.0])  # no burn is allowed
    assert fmu.getReal([vr["rigid_mass"], vr["engines[1].burn_rate"]]) == [18.375, 0.0]
    md = fmpy.read_model_description(str(fmus[2]))
    assert {v.name: v.min for v in md.modelVariables}["rigid_mass"] == "0.0"
    fmu.freeInstance()


def test_fmu_state_round_trips_and_serializes(fmus, tmp_path):
    fmu, vr = _instance(fmus[2], tmp_path, 2)
    fmu.setReal([vr["T_main"]], [20.0])
    fmu.exitInitializationMode()
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    fmu.setReal([vr["theta"], vr["T_main"]], [0.3, 5.0])
    assert fmu.getReal([vr["theta"]]) == [0.3]
    fmu.setFMUstate(fmu.deSerializeFMUstate(blob))
    assert fmu.getReal([vr["theta"], vr["T_main"]]) == [0.0, 20.0]
    fmu.freeFMUstate(state)
    fmu.freeInstance()


# ----------------------------------------------------------------------------- other airships
@pytest.mark.parametrize(
    "example", ["as500_two_tanks", pytest.param("as500_ballonets", marks=pytest.mark.slow)]
)
def test_mass_flows_are_inputs_and_drive_the_masses(airship, example, tmp_path):
    params = AirshipParams.example(example)
    model = airship(params)
    path = export_fmu(params, tmp_path / f"{example}.fmu", kind="model-exchange")
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    assert inputs == list(model.control_names + model.wind_names)
    flow = model.layout.control.group("flows")[0]
    mass = model.layout.state.group("mass")
    fmu, vr = _instance(path, tmp_path, 2)
    u = model.controls(**{flow: 0.5 * params.channel_bounds()[flow][1]})
    fmu.setReal([vr[flow]], [u[model.layout.control.index(flow)]])
    fmu.exitInitializationMode()
    xdot = model.xdot(model.hover_state(), u)
    got = fmu.getReal([vr[f"der({m})"] for m in mass])
    want = [xdot[model.index(m)] for m in mass]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
    assert any(abs(g) > 1e-6 for g in got)
    fmu.freeInstance()


# ----------------------------------------------------------------------------- bad input, build
def test_invalid_parameters_are_refused_naming_the_field(tmp_path, capsys):
    data = Path(__file__).resolve().parents[2] / "airship_casadi" / "data"
    text = (data / "as500_twin.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("rigid_mass = ", "rigid_mass = -", 1))
    assert main(["export", "fmu", "--params", str(bad), "--out", str(tmp_path / "x.fmu")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "rigid_mass" in err
    assert not (tmp_path / "x.fmu").exists()


def test_missing_compiler_is_one_line_and_sources_only_still_works(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    out = tmp_path / "a.fmu"
    assert main(["export", "fmu", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "C compiler" in err and "--sources-only" in err
    assert not out.exists()
    assert main(["export", "fmu", "--out", str(out), "--sources-only", "--fmi-version", "3"]) == 0
    names = zipfile.ZipFile(out).namelist()
    assert "sources/airship_fmi3.c" in names and "sources/buildDescription.xml" in names
    assert not any(n.startswith("binaries/") for n in names)


def test_a_failed_compilation_leaves_the_old_file(tmp_path, monkeypatch):
    out = tmp_path / "a.fmu"
    out.write_bytes(b"old")
    monkeypatch.setenv("CC", shutil.which("false"))
    with pytest.raises(CompilationError, match="compiling the FMU failed"):
        export_fmu(AirshipParams.as500(), out)
    assert out.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.fmu"]


def test_the_sources_rebuild_the_fmu(tmp_path, fmus):
    """The build command written at the top of the interface source gives an FMU that
    simulates like the exported one."""
    path = export_fmu(AirshipParams.as500(), tmp_path / "src.fmu", sources_only=True)
    unzipped = Path(fmpy.extract(str(path), str(tmp_path / "src")))
    sources = unzipped / "sources"
    header = (sources / "airship_fmi2.c").read_text().split("*/")[0]
    (command,) = [line.strip(" *") for line in header.splitlines() if " cc " in line]
    binary = unzipped / "binaries" / "linux64" / "AS500.so"
    binary.parent.mkdir(parents=True)
    cmd = [str(binary) if a == "<modelIdentifier>.so" else a for a in command.split()]
    subprocess.run(cmd, cwd=sources, check=True, capture_output=True)
    case = scenario("thrust").case("Normal")
    a = _run(unzipped, "CoSimulation", case, output_interval=50.0)
    b = _run(fmus[2], "CoSimulation", case, output_interval=50.0)
    np.testing.assert_array_equal(a["theta"], b["theta"])


def test_a_model_exchange_fmu_has_no_co_simulation_or_its_step(tmp_path):
    path = export_fmu(
        AirshipParams.as500(), tmp_path / "me.fmu", kind="model-exchange", sources_only=True
    )
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    assert md.modelExchange is not None and md.coSimulation is None
    assert STEP_NAME not in {v.name for v in md.modelVariables}
    config = zipfile.ZipFile(path).read("sources/airship_config.h").decode()
    assert "#define AIRSHIP_ME 1" in config and "#define AIRSHIP_CS 0" in config


def test_bad_export_options_are_input_errors(tmp_path):
    with pytest.raises(InputError, match="kind"):
        export_fmu(AirshipParams.as500(), tmp_path / "a.fmu", kind="hybrid", sources_only=True)
    with pytest.raises(InputError, match="fmi_version"):
        export_fmu(AirshipParams.as500(), tmp_path / "a.fmu", fmi_version=1, sources_only=True)
    with pytest.raises(InputError, match="model_identifier"):
        export_fmu(
            AirshipParams.as500(), tmp_path / "a.fmu", model_identifier="a-b", sources_only=True
        )


# ----------------------------------------------------------------------------- the user guide
GUIDE = Path(__file__).resolve().parents[2] / "docs" / "fmi.md"


def test_the_guides_fmpy_example_runs(fmus, tmp_path, monkeypatch):
    (code,) = re.findall(r"```python\n(.*?)```", GUIDE.read_text(), flags=re.S)
    shutil.copy(fmus[2], tmp_path / "as500.fmu")
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(compile(code, str(GUIDE), "exec"), scope)
    assert np.degrees(scope["res"]["theta"][-1]) > 5.0  # the Normal case pitches up
    assert np.degrees(scope["cs"]["theta"][-1]) > 20.0  # the elevator step more


@pytest.mark.parametrize("example", [None, "as500_two_tanks", "as500_ballonets"])
def test_the_guide_names_every_variable_and_option(airship, example):
    params = AirshipParams.as500() if example is None else AirshipParams.example(example)
    text = GUIDE.read_text()
    for v in FmuInterface(airship(params)).variables:
        base = re.sub(r"\[\d+,\d+\]", "[i,j]", v.name)  # matrices: inertia[i,j] …
        base = re.sub(r"\[\d+\]", "[j]", base)  # channels: thrust[j], engines[j].burn_rate
        base = re.sub(r"_\d+$", "_1", base)  # families: m_fuel_1 … m_fuel_k
        if base.startswith("aero."):
            base = "aero.CX1"  # the coefficients are listed as a range
        if base.startswith("der("):
            base = "der(<name>)"
        assert f"`{v.name}`" in text or f"`{base}" in text, v.name
    for option in ("--params", "--out", "--fmi-version", "--kind", "--sources-only"):
        assert f"`{option}" in text
