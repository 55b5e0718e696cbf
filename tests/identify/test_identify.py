"""Identification: the symbolic-parameter model, flight logs, the output-error fit, its
uncertainty and identifiability report, failures, and the command line."""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest
from inprocess import run_cli

from airship_casadi import AirshipModel, AirshipParams, simulate
from airship_casadi.errors import InputError, SolverError
from airship_casadi.identify import (
    FlightLog,
    OutputErrorProblem,
    free_parameters,
    identify,
    load_log,
    log_from_trajectory,
    with_values,
)
from airship_casadi.identify.report import FITTED, NOT_CONVERGED, write_report
from airship_casadi.identify.uncertainty import identifiability
from airship_casadi.model import parameter_value
from airship_casadi.schedules import Table

PARAMS = AirshipParams.as500()


# ----------------------------------------------------------------------------- the model
def test_default_model_is_unchanged_by_the_symbolic_mechanism():
    model = AirshipModel(PARAMS)
    # the SX graph of the AS500 with the unbiased burn law (no symbol added by the mechanism)
    assert model.f.n_instructions() == 714 and model.outputs.n_instructions() == 179
    assert model.f.n_in() == 3 and model.parameter_names == ()


PATHS = [
    "aero.CM1",
    "aero.CZ4",
    "rigid_cm.0",
    "rigid_cm.2",
    "tanks.0.full_cm.0",
    "engines.0.burn_rate",
    "added_mass.M1.1.1",
    "added_mass.A1.2.2",
]


@pytest.fixture(scope="module")
def moving_state(airship):
    model = airship(PARAMS)
    x = model.hover_state()
    x[model.index("u")], x[model.index("w")], x[model.index("q")] = 15.0, 1.0, 0.05
    return x, model.controls(T_main=20.0, delta_e=0.1)


def test_symbolic_model_equals_the_numeric_one_at_the_values(airship, moving_state):
    x, u = moving_state
    sym = AirshipModel(PARAMS, symbolic=PATHS)
    assert sym.f.n_in() == 4 and sym.f.name_in(3) == "p"
    np.testing.assert_array_equal(sym.xdot(x, u), airship(PARAMS).xdot(x, u))
    np.testing.assert_array_equal(sym.parameter_values, [parameter_value(PARAMS, p) for p in PATHS])


def test_with_symbolic_keeps_the_term_switches(airship, moving_state):
    """The variant the FMU export builds its Functions from: same airship and switches, the
    given paths symbolic (top-level scalars too); ``()`` gives back the numeric model."""
    x, u = moving_state
    base = airship(PARAMS, with_aerodynamics=False, time_varying_mass=False)
    sym = base.with_symbolic(["rigid_mass", "air_density", "engines.0.burn_rate"])
    assert (sym.with_aerodynamics, sym.time_varying_mass) == (False, False)
    assert sym.parameter_names == ("rigid_mass", "air_density", "engines.0.burn_rate")
    np.testing.assert_allclose(sym.xdot(x, u), base.xdot(x, u), rtol=1e-13, atol=1e-15)
    heavier = sym.f(x, u, np.zeros(sym.nw), sym.parameter_values * [1.1, 1.0, 1.0])
    assert not np.allclose(np.asarray(heavier).ravel(), base.xdot(x, u))  # the symbol is read
    numeric = sym.with_symbolic(())
    assert numeric.f.n_in() == 3 and numeric.f.n_instructions() == base.f.n_instructions()


@pytest.mark.parametrize("name", ["CM4", "rigid_cm_z", "added_mass_q", "burn_rate_main"])
def test_symbolic_parameter_derivative_matches_a_rebuilt_model(moving_state, name):
    """d xdot / d p by AD of the symbolic model against a finite difference of numeric models
    rebuilt with the parameter changed (with_values)."""
    x, u = moving_state
    (fp,) = free_parameters(PARAMS, [name])
    sym = AirshipModel(PARAMS, symbolic=[fp.path])
    p = ca.MX.sym("p")
    jac = ca.Function("j", [p], [ca.jacobian(sym.f(x, u, np.zeros(6), p), p)])
    ad = np.asarray(jac(fp.value)).ravel()
    h = 1e-6 * max(abs(fp.value), 1e-3)
    up = AirshipModel(with_values(PARAMS, {name: fp.value + h})).xdot(x, u)
    dn = AirshipModel(with_values(PARAMS, {name: fp.value - h})).xdot(x, u)
    fd = (up - dn) / (2 * h)
    assert np.max(np.abs(ad)) > 0
    np.testing.assert_allclose(ad, fd, rtol=1e-5, atol=1e-7 * np.max(np.abs(fd)))


@pytest.mark.parametrize(
    "path, match",
    [("aero.CQ1", "no field 'CQ1'"), ("tanks.3.capacity", "index below 1"), ("aero", "not a")],
)
def test_bad_symbolic_paths_name_the_path(path, match):
    with pytest.raises(InputError, match=match):
        AirshipModel(PARAMS, symbolic=[path])


def test_unknown_free_parameter_lists_the_names():
    with pytest.raises(InputError, match=r"unknown parameter 'CM9'.*'CM1'"):
        free_parameters(PARAMS, ["CM9"])


# ----------------------------------------------------------------------------- logs
@pytest.fixture(scope="module")
def cruise(airship):
    """20 s of cruise with an elevator and a rudder doublet (10 Hz)."""
    model = airship(PARAMS)
    x0 = model.hover_state()
    x0[model.index("u")] = 20.0
    t = np.linspace(0.0, 20.0, 201)
    controls = {
        "T_main": 20.0,
        "delta_e": Table([0, 2, 4], [0.1, -0.1, 0.0], "previous"),
        "delta_r": Table([8, 10, 12], [0.1, -0.1, 0.0], "previous"),
    }
    return model, simulate(model, x0, t, controls)


def test_log_from_trajectory_adds_seeded_noise_of_the_stated_std(cruise):
    model, traj = cruise
    a = log_from_trajectory(traj, model, seed=3)
    b = log_from_trajectory(traj, model, seed=3)
    np.testing.assert_array_equal(a.measured["q"], b.measured["q"])
    err = a.measured["u"] - traj["u"]
    assert 0.8 * 0.05 < np.std(err) < 1.2 * 0.05
    np.testing.assert_array_equal(a.commands["delta_e"], traj["delta_e"])
    assert a.meta["initial_state"]["m_fuel_1"] == pytest.approx(1.97)


@pytest.mark.parametrize("suffix", [".csv", ".npz", ".parquet"])
def test_log_files_round_trip(cruise, tmp_path, suffix):
    if suffix == ".parquet":
        pytest.importorskip("pyarrow")
    model, traj = cruise
    log = log_from_trajectory(traj, model, channels=("theta", "q", "alpha"), seed=1)
    back = load_log(log.write(tmp_path / f"f{suffix}"))
    np.testing.assert_array_equal(back.t, log.t)
    np.testing.assert_array_equal(back.measured["alpha"], log.measured["alpha"])
    assert back.noise_std == log.noise_std and back.commands.keys() == log.commands.keys()
    assert back.meta["initial_state"] == log.meta["initial_state"]


def test_csv_header_states_units(cruise, tmp_path):
    model, traj = cruise
    path = log_from_trajectory(traj, model, channels=("theta",)).write(tmp_path / "f.csv")
    header = path.read_text().splitlines()[1]
    assert header.startswith("t [s],T_main [N],") and header.endswith("theta [rad]")


def _edit_csv(path, edit):
    lines = path.read_text().splitlines()
    edit(lines)
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    "edit, match",
    [
        (lambda ls: ls.__setitem__(1, ls[1].replace("theta [rad]", "theta")), "'theta' has no"),
        (lambda ls: ls.__setitem__(1, ls[1].replace("theta [rad]", "theta [deg]")), "in 'deg'"),
        (lambda ls: ls.__setitem__(20, ",".join(ls[20].split(",")[:-1] + ["nan"])), "nan at"),
        (lambda ls: ls.__setitem__(12, ls[11]), "time must increase"),
        (lambda ls: ls.__delitem__(slice(30, 35)), "gap in time after t = 2.7"),
    ],
    ids=["unit missing", "wrong unit", "NaN", "time not increasing", "gap"],
)
def test_bad_log_files_are_one_line_errors(cruise, tmp_path, edit, match):
    model, traj = cruise
    path = log_from_trajectory(traj, model, channels=("theta",)).write(tmp_path / "f.csv")
    _edit_csv(path, edit)
    with pytest.raises(InputError, match=match) as exc:
        load_log(path)
    assert "\n" not in str(exc.value) and "f.csv" in str(exc.value)


def test_channels_a_parameter_needs_must_be_measured(cruise):
    model, traj = cruise
    log = log_from_trajectory(traj, model, channels=("theta", "q"))
    with pytest.raises(InputError, match="'CN4' needs a measured channel among"):
        OutputErrorProblem(PARAMS, [log], ["CN4"])
    with pytest.raises(InputError, match="'bias_r' needs a measured channel among \\['r'\\]"):
        OutputErrorProblem(PARAMS, [log], ["bias_r"])
    no_rudder = FlightLog(log.t, {"T_main": log.commands["T_main"]}, log.measured, log.noise_std)
    with pytest.raises(InputError, match="lacks the command 'T_tail'"):
        OutputErrorProblem(PARAMS, [no_rudder], ["CM4"])


# ----------------------------------------------------------------------------- the fit
@pytest.fixture(scope="module")
def fit(cruise):
    model, traj = cruise
    log = log_from_trajectory(traj, model, seed=5)
    start = with_values(PARAMS, {"CZ4": -0.07, "CM4": 0.16, "CN4": -0.1})
    return identify([log], start, ["CZ4", "CM4", "CN4", "bias_q"])


def test_fit_recovers_the_truth_within_its_intervals(fit):
    assert fit.converged and fit.status == "converged"
    truth = {"CZ4": PARAMS.aero.CZ4, "CM4": PARAMS.aero.CM4, "CN4": PARAMS.aero.CN4, "bias_q": 0}
    for name, value in truth.items():  # one seed: within 3 σ (99.7%); coverage: bench/
        assert abs(fit.value(name) - value) < 3 * fit.std[fit.names.index(name)], name
    assert fit.value("CM4") == fit.params.aero.CM4
    # the replay is within the noise: every channel's weighted RMS residual is about 1
    assert all(0.85 < v < 1.15 for v in fit.rms[0].values())
    np.testing.assert_allclose(np.diag(fit.corr), 1.0)


@pytest.fixture(scope="module")
def ipopt_fit(cruise):
    """The fit of :func:`fit` by Ipopt (the Gauss–Newton Hessian, the same sensitivities)."""
    model, traj = cruise
    log = log_from_trajectory(traj, model, seed=5)
    start = with_values(PARAMS, {"CZ4": -0.07, "CM4": 0.16, "CN4": -0.1})
    return identify([log], start, ["CZ4", "CM4", "CN4", "bias_q"], solver="ipopt")


def test_ipopt_and_gauss_newton_give_the_same_fit(fit, ipopt_fit):
    """Every solver, the same answer: Ipopt with the Gauss–Newton Hessian (nlpsol, the same
    sensitivities) and the constrained Gauss–Newton method reach the same optimum. Gauss–Newton
    stops when its remaining step is below 1e-5 σ (decrement 1e-10), Ipopt at a scaled dual
    infeasibility of 1e-8 (steps of about 1e-8 relative), so 1e-4 σ and 1e-6 relative are
    bounds far below the statistical precision that a wrong optimum or a wrong derivative would
    break (measured: 1e-8 σ, 6e-9 relative)."""
    from airship_casadi.cli.identify import SOLVERS as CLI_SOLVERS
    from airship_casadi.identify.problem import SOLVERS

    assert CLI_SOLVERS == SOLVERS == ("gauss-newton", "ipopt")
    ip = ipopt_fit
    assert ip.names == fit.names
    assert ip.converged and ip.status == "converged" and ip.solver == "ipopt"
    assert fit.solver == "gauss-newton"
    assert np.all(np.abs(ip.estimate - fit.estimate) < 1e-4 * fit.std)
    np.testing.assert_allclose(ip.estimate, fit.estimate, rtol=1e-6)
    np.testing.assert_allclose(ip.cov, fit.cov, rtol=1e-6)
    assert ip.cost == pytest.approx(fit.cost, rel=1e-9)


def test_sigma_matches_the_curvature_of_the_profile_cost(fit):
    """σ from the Gauss–Newton information agrees with the curvature of the cost re-minimised
    with CM4 held either side of its estimate — an independent path to the same number."""
    prob = fit.problem
    w = fit.w
    j = fit.names.index("CM4")
    h = 1e-4
    wp = w.copy()
    wp[j] += h
    wm = w.copy()
    wm[j] -= h
    # everything else (other parameters, initial and node states) re-fitted at each value
    sp = prob.solve(start=wp, fix={"CM4": (w[j] + h) * prob.scale[j]})
    sm = prob.solve(start=wm, fix={"CM4": (w[j] - h) * prob.scale[j]})
    curvature = (sp["cost"] + sm["cost"] - 2 * fit.cost) / (h * prob.scale[j]) ** 2
    # profile curvature of the cost (½χ²) = 1/σ² of the parameter
    assert curvature == pytest.approx(1 / fit.std[j] ** 2, rel=0.05)


def test_ipopt_profile_agrees_with_the_gauss_newton_profile(fit, ipopt_fit):
    """The profile likelihood of CM4 re-fitted by Ipopt (each point its own ``nlpsol`` solve
    with CM4 held) is the Gauss–Newton one: the same grid, the same Δχ² at every point, the same
    95% interval. The model is nearly linear in CM4 over ±2σ, so both are also the parabola
    ``(Δ/σ)²`` of the Gauss–Newton σ, and the profile interval is the ±1.96σ one."""
    gn = fit.profile("CM4", points=5, span=2.0)
    ip = ipopt_fit.profile("CM4", points=5, span=2.0)
    assert gn.statuses == ip.statuses == ("converged", "converged", "optimum") + ("converged",) * 2
    np.testing.assert_allclose(ip.values, gn.values, rtol=1e-6)
    np.testing.assert_allclose(ip.delta_chi2, gn.delta_chi2, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(ip.interval, gn.interval, rtol=1e-6)
    np.testing.assert_allclose(gn.delta_chi2, [4.0, 1.0, 0.0, 1.0, 4.0], rtol=0.01, atol=1e-9)
    np.testing.assert_allclose(gn.interval, fit.interval("CM4"), rtol=0.01)


def test_parameter_the_flight_does_not_excite_is_reported(cruise):
    """CL2 multiplies sin(beta)|sin(beta)|, a second-order term: with a small sideslip the data
    cannot determine it, and the report says so."""
    model, traj = cruise
    log = log_from_trajectory(traj, model, seed=2)
    res = identify([log], PARAMS, ["CM4", "CL2"])
    rep = res.identifiability
    assert "CL2" not in rep.identifiable and "CM4" in rep.identifiable
    assert any("CL2" in comp for _, comp in rep.poorly_determined)
    assert "CL2" in rep.report() and "does not determine" in rep.report()


def test_sensitivities_equal_casadi_ad_of_the_residual_graph(cruise):
    """The one-call sensitivities (RK4 on the variational equation, constant position
    directions, blocks assembled per interval) against CasADi's AD Jacobian of the plain
    residual and defect graph, at a point off the optimum."""
    model, traj = cruise
    log = log_from_trajectory(traj, model, seed=5)
    prob = OutputErrorProblem(PARAMS, [log], ["CZ4", "CM4", "CN4", "bias_q"], interval=3.0)
    rng = np.random.default_rng(0)
    w = prob.w0 * (1 + 0.01 * rng.standard_normal(prob.w0.size))
    lin = prob.linearize(w)
    jac = ca.Function("j", [prob.w], [ca.jacobian(prob.r, prob.w), ca.jacobian(prob.g, prob.w)])
    J, G = (np.asarray(m) for m in jac(w))
    r, g = prob.evaluate(w)
    np.testing.assert_allclose(lin.r, r, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(lin.g, g, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(lin.G.toarray(), G, rtol=1e-9, atol=1e-9 * np.abs(G).max())
    JtJ = J.T @ J
    np.testing.assert_allclose(lin.H.toarray(), JtJ, rtol=1e-8, atol=1e-9 * np.abs(JtJ).max())
    np.testing.assert_allclose(lin.grad, J.T @ r, rtol=1e-8, atol=1e-9 * np.abs(J.T @ r).max())


def test_a_bound_holds_the_estimate_at_it(fit, cruise):
    """CM4's upper bound set below its estimate: the fit ends on the bound, converged, and the
    others re-fit (the bound is an active constraint, not a clipped result)."""
    model, traj = cruise
    log = log_from_trajectory(traj, model, seed=5)
    top = fit.value("CM4") - 5 * fit.std[fit.names.index("CM4")]
    start = with_values(PARAMS, {"CZ4": -0.07, "CM4": 0.9 * top, "CN4": -0.1})
    held = identify([log], start, fit.names, bounds={"CM4": (0.0, top)})
    assert held.converged and held.value("CM4") == pytest.approx(top, rel=1e-12)
    assert held.cost > fit.cost + 10  # 5 σ off: Δχ² ≈ 25 less what the others take up
    assert held.value("CZ4") != pytest.approx(fit.value("CZ4"), rel=1e-6)


@pytest.mark.slow
def test_compiled_fit_equals_the_uncompiled_one(cruise, tmp_path):
    from airship_casadi.settings import CodegenOptions

    model, traj = cruise
    log = log_from_trajectory(traj, model, seed=5)
    start = with_values(PARAMS, {"CM4": 0.16})
    plain = identify([log], start, ["CM4"])
    cg = identify([log], start, ["CM4"], codegen=CodegenOptions(True, cache_dir=tmp_path))
    assert cg.converged and cg.iterations == plain.iterations
    np.testing.assert_allclose(cg.estimate, plain.estimate, rtol=1e-10)
    np.testing.assert_allclose(cg.std, plain.std, rtol=1e-8)
    # Ipopt on the compiled intervals (which have no AD derivatives: nlpsol must not ask them)
    ip = identify(
        [log], start, ["CM4"], codegen=CodegenOptions(True, cache_dir=tmp_path), solver="ipopt"
    )
    assert ip.converged
    np.testing.assert_allclose(ip.estimate, plain.estimate, rtol=1e-6)
    # what is compiled is the model's sample step, keyed by the airship and the free
    # parameters: a log of another layout (other channels, another period) compiles nothing
    built = sorted(tmp_path.glob("*.so"))
    assert {p.name.split("-")[0] for p in built} == {"flow", "flow_sens"}
    keep = ("theta", "q", "u", "w", "psi", "r")
    other = FlightLog(
        log.t[::2],
        {n: v[::2] for n, v in log.commands.items()},
        {c: log.measured[c][::2] for c in keep},
        {c: log.noise_std[c] for c in keep},
        meta=log.meta,
    )
    prob = OutputErrorProblem(
        start, [other], ["CM4"], codegen=CodegenOptions(True, cache_dir=tmp_path)
    )
    assert sorted(tmp_path.glob("*.so")) == built
    assert prob._flows()[1].class_name() == "External"


def test_bad_solver_choices_are_one_line_errors(cruise):
    model, traj = cruise
    log = log_from_trajectory(traj, model, channels=("theta", "q"), seed=5)
    with pytest.raises(InputError, match=r"solver must be one of \['gauss-newton', 'ipopt'\]"):
        identify([log], PARAMS, ["CM4"], solver="bfgs")
    with pytest.raises(InputError, match="No such IPOPT option: no_such_option") as exc:
        identify([log], PARAMS, ["CM4"], solver="ipopt", options={"no_such_option": 1})
    assert "\n" not in str(exc.value)


def test_identifiability_of_a_known_information_matrix():
    F = np.diag([1e6, 1e4, 1.0])  # relative std 1e-3, 1e-2, 1
    rep = identifiability(["a", "b", "c"], F, rel_tol=0.1)
    assert rep.rank == 3 and rep.condition == pytest.approx(1e3)
    assert rep.identifiable == ("a", "b") and rep.poorly_determined[0][0] == pytest.approx(1.0)
    with pytest.raises(InputError, match="rel_tol"):
        identifiability(["a"], np.eye(1), rel_tol=0)


@pytest.mark.parametrize("solver", ["gauss-newton", "ipopt"])
def test_a_fit_that_does_not_converge_raises_with_the_status(cruise, tmp_path, solver):
    model, traj = cruise
    log = log_from_trajectory(traj, model, seed=5)
    start = with_values(PARAMS, {"CM4": 0.2})
    name = {"gauss-newton": "Gauss-Newton", "ipopt": "Ipopt"}[solver]
    with pytest.raises(SolverError, match=f"{name} max_iterations") as exc:
        identify([log], start, ["CM4"], options={"max_iter": 1}, solver=solver)
    assert exc.value.status == "max_iterations"
    res = identify(
        [log], start, ["CM4"], options={"max_iter": 1}, allow_partial=True, solver=solver
    )
    assert not res.converged and "NOT CONVERGED" in res.table()
    write_report(res, tmp_path, plots=False)
    assert (tmp_path / NOT_CONVERGED).exists() and not (tmp_path / FITTED).exists()
    assert json.loads((tmp_path / "summary.json").read_text())["converged"] is False


# ----------------------------------------------------------------------------- CLI
def _cli(capsys, *args):
    return run_cli(capsys, "identify", *args)


def test_cli_fits_and_writes_the_report(cruise, tmp_path, capsys):
    model, traj = cruise
    log = log_from_trajectory(traj, model, channels=("theta", "q", "u", "w", "z"), seed=4)
    path = log.write(tmp_path / "flight.npz")
    out = tmp_path / "fit"
    run = _cli(
        capsys, str(path), "--free", "CM4,CZ4", "--out", str(out), "--no-plots", "--solver", "ipopt"
    )
    assert run.returncode == 0, run.stderr
    assert json.loads((out / "summary.json").read_text())["solver"] == "ipopt"
    assert "| CM4 |" in run.stdout and "Identifiability" in run.stdout
    fitted = AirshipParams.load_toml(out / FITTED)
    assert abs(fitted.aero.CM4 / PARAMS.aero.CM4 - 1) < 0.05
    assert {"estimates.csv", "identifiability.md", "MANIFEST.json"} <= {
        p.name for p in out.iterdir()
    }


def test_cli_bad_input_is_one_line(tmp_path, capsys):
    bad = tmp_path / "x.csv"
    bad.write_text("t,theta\n0,1\n")
    run = _cli(capsys, str(bad), "--free", "CM4", "--out", str(tmp_path / "o"))
    assert run.returncode == 2 and run.stderr.count("\n") == 1, run.stderr
    assert "not a flight log" in run.stderr
    run = _cli(capsys, str(bad), "--free", "CM4,XX", "--out", str(tmp_path / "o"))
    assert run.returncode == 2 and run.stderr.count("\n") == 1
    run = _cli(capsys, str(bad), "--free", "CM4", "--out", str(tmp_path / "o"), "--solver", "bfgs")
    assert run.returncode == 2 and run.stderr.count("\n") == 1 and "--solver" in run.stderr


# ----------------------------------------------------------------------------- experiments
def test_rudder_doublet_is_the_manoeuvre_that_determines_the_rudder_moment():
    from airship_casadi.identify.design import compare_manoeuvres, format_design

    rows = compare_manoeuvres(PARAMS, ["CN4"], ("elevator_doublet", "rudder_doublet"), 20.0)
    assert [r.manoeuvre for r in rows] == ["rudder_doublet", "elevator_doublet"]
    assert rows[0].rel_std["CN4"] < 0.05 < rows[1].rel_std["CN4"]
    assert "Fly: rudder_doublet" in format_design(rows)


@pytest.mark.slow
@pytest.mark.parametrize("generating", ["figures", "printed"])
def test_sign_experiment_recovers_the_generating_reading(generating):
    from airship_casadi.identify.sign import sign_experiment

    out = sign_experiment(generating, seed=1, duration=40.0)
    assert out.correct and out.log10_odds > 10
    # the rudder: 1.44 m ahead of the CV under "figures", aft under "printed"
    x, s = out.rudder_cp
    assert abs(abs(x) - 1.436) < 3 * s and (x > 0) == (generating == "figures")


@pytest.mark.slow
def test_intervals_cover_a_perturbed_truth():
    """A few seeds of the coverage study (bench/bench_identify.py runs 50): the hidden truth,
    every free coefficient scaled by 1 + U(-0.3, 0.3), inside the 95% intervals."""
    from airship_casadi.identify.design import manoeuvre_flight

    free = ("CZ4", "CM4", "CY4", "CN4")
    inside = total = 0
    for seed in range(4):
        rng = np.random.default_rng(seed)
        truth = with_values(
            PARAMS, {n: getattr(PARAMS.aero, n) * (1 + rng.uniform(-0.3, 0.3)) for n in free}
        )
        fit = identify([manoeuvre_flight(truth, "combined", 30.0, seed=seed)], PARAMS, free)
        for n in fit.identifiability.identifiable:
            lo, hi = fit.interval(n)
            inside += lo <= getattr(truth.aero, n) <= hi
            total += 1
    assert total == 16 and inside >= 14
