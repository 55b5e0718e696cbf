"""The one ``codegen`` switch of simulate, trim and linearize (and ``--codegen`` of the CLI):
compiled results equal the SX ones, the value is validated, ``"auto"`` falls back without a
compiler."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from airship_casadi import AirshipModel, AirshipParams, codegen
from airship_casadi.cli import main
from airship_casadi.codegen import CompilationError
from airship_casadi.errors import InputError
from airship_casadi.linearize import Linearizer
from airship_casadi.schedules import ControlSchedule, Step
from airship_casadi.settings import CodegenOptions
from airship_casadi.simulation import Simulator, simulate
from airship_casadi.trim import Trimmer, TrimSpec
from airship_casadi.wind import OneMinusCosineGust

needs_cc = pytest.mark.skipif(
    codegen.find_compiler() is None, reason="no C compiler on this machine"
)

#: a run whose inputs are functions of time (elevator step, gust) so that the compiled
#: right-hand side carries schedule and wind parameters
CONTROLS = ControlSchedule(T_main=20.0, delta_e=Step(40.0, np.radians(8.0)))
GUST = OneMinusCosineGust([-6.0, 0.0, 2.0], 60.0, 20.0)
T_GRID = np.linspace(0.0, 150.0, 301)
#: Compiled unoptimised: -O0 compiles in about half the time of the default flags (which
#: test_batch and test_identify compile with); the flags only key the cache, the code is the same.
QUICK = CodegenOptions(True, flags=("-O0",))


@pytest.fixture(scope="module")
def cache():
    """The user's code cache (as the library uses it): compiled once, loaded on later runs. Its
    keys hash the generated code and the flags, so a changed model is compiled anew; the cache's
    own behaviour (hits, damage, permissions) is tested in fresh folders by test_codegen."""
    return codegen.default_cache_dir()


@pytest.fixture(autouse=True)
def _isolated(cache, monkeypatch):
    monkeypatch.setenv(codegen.CACHE_ENV, str(cache))
    codegen.clear_warnings()
    yield
    codegen.clear_warnings()


def _run(method: str, cg) -> np.ndarray:
    """Every channel (states, controls, wind, derived outputs) of the run, one column each; theta is
    column 4."""
    model = AirshipModel(
        AirshipParams.as500()
    )  # a fresh model: no simulator reused across switches
    tr = simulate(
        model,
        model.hover_state(20.0),
        T_GRID,
        controls=CONTROLS,
        wind=GUST,
        integrator={"method": method},
        codegen=cg,
    )
    assert tr.names[: model.nx] == tuple(model.state_names)
    return tr.matrix(tr.names)


def _assert_same(a, b, rtol=1e-9):
    scale = np.maximum(np.max(np.abs(b), axis=0), 1e-3)  # per channel
    assert np.max(np.abs(a - b) / scale) <= rtol


@pytest.mark.parametrize("bad", ["on", "yes", 1, 0, None, "AUTO"])
def test_switch_rejects_anything_but_true_false_auto(airship, bad):
    model = airship(AirshipParams.as500())
    for make in (
        lambda: Simulator(model, codegen=bad),
        lambda: Trimmer(model, codegen=bad),
        lambda: Linearizer(model, codegen=bad),
    ):
        with pytest.raises(InputError, match=r"codegen must be True, False or 'auto'"):
            make()
    with pytest.raises(InputError, match="codegen"):
        simulate(model, model.hover_state(20.0), [0.0, 1.0], codegen=bad)


@needs_cc
@pytest.mark.parametrize("method", ["cvodes", "rk4"])
def test_compiled_simulation_equals_sx(method):
    sim = Simulator(AirshipModel(AirshipParams.as500()), {"method": method}, codegen=QUICK)
    assert "codegen=True" in sim.describe()
    compiled_states = _run(method, QUICK)
    _assert_same(compiled_states, _run(method, False))
    assert np.ptp(compiled_states[:, 4]) > 0.05  # the run does move (theta changes)


@needs_cc
def test_compiled_trim_equals_sx(cache):
    """Newton and Ipopt, compiled (:data:`QUICK`)."""
    params = AirshipParams.as500()
    specs = [
        TrimSpec(fuel_fraction=0.5, controls={"T_main": 20.0}),  # Newton
        TrimSpec(fuel_fraction=0.3, airspeed=15.0, free=("T_main", "delta_e")),
    ]  # Ipopt
    sx = Trimmer(params)
    cg = Trimmer(params, codegen=QUICK)
    for spec in specs:
        a, b = cg.solve(spec), sx.solve(spec)
        assert a.solver == b.solver
        np.testing.assert_allclose(a.x, b.x, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(a.u, b.u, rtol=1e-9, atol=1e-10)
    built = {p.name.split("-")[0] for p in cache.glob("*.json")}
    assert {"trim_residual", "trim_ipopt_nlp"} <= built  # Newton and Ipopt ran compiled code


@needs_cc
def test_compiled_linearization_equals_sx():
    model = AirshipModel(AirshipParams.as500())
    rng = np.random.default_rng(3)
    X = np.tile(model.hover_state(20.0), (40, 1))
    X[:, model.layout.state.indices("attitude", "velocity", "rates")] += rng.normal(
        scale=0.3, size=(40, 9)
    )
    X[:, model.index("m_fuel_1")] = rng.uniform(0.0, model.params.capacities()[0], 40)
    U = rng.uniform(-10, 20, (40, model.nu))
    W = rng.normal(size=(40, model.nw))
    a, b = Linearizer(model, codegen=QUICK).at(X, U, W), Linearizer(model).at(X, U, W)
    for name in ("A", "B", "E", "xdot0"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-10, atol=1e-12)
    # and the batched path equals the Jacobian Function point by point
    xdot, A, _B, E = (np.asarray(v) for v in Linearizer(model).jacobians(X[7], U[7], W[7]))
    np.testing.assert_allclose(b.A[7], A, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(b.E[7], E, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(b.xdot0[7], xdot.ravel(), rtol=1e-13, atol=1e-13)


def test_auto_without_compiler_falls_back_and_true_raises(monkeypatch):
    monkeypatch.setattr(codegen, "find_compiler", lambda: None)
    model = AirshipModel(AirshipParams.as500())
    X = model.hover_state(20.0)
    U = model.controls(T_main=20.0)
    with pytest.warns(RuntimeWarning, match="no C compiler found"):
        lin = Linearizer(model, codegen="auto").at(X, U)
    np.testing.assert_array_equal(lin.A, Linearizer(model).at(X, U).A)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # warned once per process already
        fell_back = _run("rk4", "auto")
    np.testing.assert_array_equal(fell_back, _run("rk4", False))
    spec = TrimSpec(controls={"T_main": 20.0})
    np.testing.assert_array_equal(
        Trimmer(model, codegen="auto").solve(spec).x, Trimmer(model).solve(spec).x
    )
    with pytest.raises(CompilationError, match="no C compiler"):
        Linearizer(model, codegen=True).at(X, U)
    with pytest.raises(CompilationError):
        Trimmer(model, codegen=True).solve(spec)


def test_cli_codegen_option(monkeypatch, capsys):
    monkeypatch.setattr(codegen, "find_compiler", lambda: None)
    argv = ["trim", "--T-main", "20", "--json"]
    assert main(argv) == 0
    off = json.loads(capsys.readouterr().out)
    assert main(argv + ["--codegen", "auto"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out) == off
    # the fallback warning is one line on stderr, without Python's source line
    warning = [ln for ln in captured.err.splitlines() if "no C compiler" in ln]
    assert len(warning) == 1 and warning[0].startswith("airship-casadi trim: warning: ")
    assert main(argv + ["--codegen", "on"]) == 2  # required but impossible: one-line error
    err = capsys.readouterr().err
    assert "error: no C compiler found" in err and "Traceback" not in err
    with pytest.raises(SystemExit) as exc:
        main(argv + ["--codegen", "yes"])
    assert exc.value.code == 2
    assert "invalid choice: 'yes'" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["simulate", "figures", "trim", "linearize", "modes", "ocp"])
def test_every_consumer_subcommand_documents_codegen(command, capsys):
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert (
        "--codegen {off,on,auto}" in text and "auto (compile if possible, else fall back)" in text
    )


def test_cli_simulate_codegen_on_without_compiler_is_one_line_error(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(codegen, "find_compiler", lambda: None)
    out = tmp_path / "run.csv"
    assert main(["simulate", "--duration", "5", "--out", str(out), "--codegen", "on"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no C compiler found" in err[0] and not out.exists()
