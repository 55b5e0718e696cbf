"""The OCP with its NLP functions compiled (codegen=True) gives the same plan, from the cache
too; with codegen off, libraries already in the cache are looked up (never compiled)."""

import shutil

import casadi as ca
import numpy as np
import pytest

from airship_casadi.cases import problems
from airship_casadi.codegen import CACHE_ENV, compiled, find_compiler
from airship_casadi.ocp import MultipleShooting
from airship_casadi.settings import CodegenOptions

pytestmark = pytest.mark.skipif(
    find_compiler() is None or shutil.which(find_compiler() or "") is None, reason="no C compiler"
)


#: Unoptimised C: half the compiling time of the default -O1 (the flags are part of the cache
#: key, test_lookup_only_reads_the_cache; the default flags compile in test_codegen).
FAST_COMPILE = ("-O0",)


def test_compiled_nlp_gives_the_same_plan(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    on = CodegenOptions(enabled=True, flags=FAST_COMPILE)
    ref = problems.cruise(horizon=20.0, n_intervals=10).solve()
    first = problems.cruise(horizon=20.0, n_intervals=10).solve(codegen=on)
    assert "compiling" in capsys.readouterr().err  # the first use says it is compiling
    again = problems.cruise(horizon=20.0, n_intervals=10).solve(codegen=on)
    assert "compiling" not in capsys.readouterr().err  # ... and the second loads the cache
    files = sorted(tmp_path.iterdir())
    # codegen off, the same cache: the NLP functions and the correction's RK4 step are looked
    # up and run compiled, nothing is compiled or written
    off = CodegenOptions(enabled=False, flags=FAST_COMPILE)
    solver = problems.cruise(horizon=20.0, n_intervals=10).solver(codegen=off)
    looked_up = solver.solve()
    assert "compiling" not in capsys.readouterr().err
    assert solver._base.get_function("nlp_jac_g").is_a("External")
    assert solver._ends[1].get_function("f").is_a("External")  # the mapped reference step
    assert sorted(tmp_path.iterdir()) == files
    for plan in (first, again, looked_up):
        assert plan.stats.iterations == ref.stats.iterations
        np.testing.assert_allclose(plan.decision, ref.decision, rtol=1e-8, atol=1e-10)
    assert files


def test_lookup_only_reads_the_cache(tmp_path):
    """``lookup=True`` with codegen off: the Function itself while the cache has no entry
    (nothing written), the checked library once a compiling run left one, and the Function
    again when the entry fails its check or was built with other flags."""
    a = ca.SX.sym("a", 2)
    f = ca.Function("f_lookup", [a], [ca.sin(a) * a[0]])
    off = CodegenOptions(enabled=False, cache_dir=tmp_path / "cache")
    assert compiled(f, off, lookup=True) is f
    assert not (tmp_path / "cache").exists()  # not even the folder
    assert compiled(f, off) is f  # without lookup the cache is not read
    on = CodegenOptions(enabled=True, cache_dir=tmp_path / "cache", verbose=False)
    assert compiled(f, on).is_a("External")
    files = sorted((tmp_path / "cache").iterdir())
    found = compiled(f, off, lookup=True)
    assert found.is_a("External")
    np.testing.assert_allclose(np.array(found([0.3, -2.0])), np.array(f([0.3, -2.0])), rtol=1e-12)
    other = CodegenOptions(enabled=False, cache_dir=tmp_path / "cache", flags=("-O2",))
    assert compiled(f, other, lookup=True) is f  # the key holds the flags
    (lib,) = [p for p in files if p.suffix == ".so"]
    changed = tmp_path / "changed.so"  # replaced, not rewritten: the old one is loaded
    changed.write_bytes(lib.read_bytes() + b"\0")
    changed.replace(lib)  # no longer the library the entry names
    assert compiled(f, off, lookup=True) is f
    assert sorted((tmp_path / "cache").iterdir()) == files  # nothing rebuilt


def test_codegen_picks_the_calling_interval_form():
    """Shooting's default interval under codegen is the MX-calling form (the form to compile),
    in the virtual machine the inlined SX one; the compiled run is the slow test below."""
    prob = problems.cruise(horizon=40.0, n_intervals=10, transcription=MultipleShooting())
    assert MultipleShooting().discretize(prob, True).function.is_a("MXFunction")
    assert MultipleShooting().discretize(prob, False).function.is_a("SXFunction")


@pytest.mark.slow  # minutes of compiling; the form is checked above, the VM iterates of the
# calling form by test_ocp_interval_forms, a compiled plan by test_compiled_nlp_gives_the_same_plan
def test_codegen_defaults_to_the_calling_interval(tmp_path, monkeypatch, capsys):
    """codegen=True compiles the MX-calling interval by default; same iterates as the VM."""
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    prob = problems.cruise(horizon=40.0, n_intervals=10, transcription=MultipleShooting())
    ref = prob.solve()
    solver = prob.solver(codegen=True)
    plan = solver.solve()
    assert solver.intervals.function.is_a("MXFunction")  # the calling form, default under codegen
    assert plan.stats.iterations == ref.stats.iterations
    np.testing.assert_allclose(plan.decision, ref.decision, rtol=1e-8, atol=1e-10)


def test_a_replay_takes_the_compiled_rk4_step_where_the_cache_has_it(tmp_path):
    """``check(codegen=...)``: CVODES (the replay of ``check()`` itself) while the cache holds
    no compiled RK4 step; RK4 steps of ``REPLAY_RK4_STEP``, compiled, once a run with code
    generation on left the step there (looked up with code generation off, nothing written);
    the compiled RK4 replay agrees with CVODES at 1e-11 far inside the bands' tolerance."""
    from airship_casadi.ocp.replay import REPLAY_RK4_STEP, check

    prob = problems.cruise(horizon=300.0, n_intervals=6)
    solver = prob.solver()
    plan = solver.solve(guess=problems.reference_guess(prob))
    off = CodegenOptions(enabled=False, cache_dir=tmp_path / "cache")
    cvodes = check(solver, plan)
    nothing = check(solver, plan, codegen=off)
    assert nothing.trajectory.meta["method"] == cvodes.trajectory.meta["method"]
    assert "CVODES" in cvodes.trajectory.meta["method"].upper()
    np.testing.assert_array_equal(nothing.trajectory["theta"], cvodes.trajectory["theta"])
    assert not (tmp_path / "cache").exists()
    on = CodegenOptions(enabled=True, cache_dir=tmp_path / "cache", verbose=False)
    built = check(solver, plan, codegen=on)
    files = sorted((tmp_path / "cache").iterdir())
    found = check(solver, plan, codegen=off)
    assert sorted((tmp_path / "cache").iterdir()) == files  # looked up: nothing written
    for rk4 in (built, found):
        assert f"RK4 with steps <= {REPLAY_RK4_STEP:g} s" in rk4.trajectory.meta["method"]
    np.testing.assert_allclose(found.trajectory["theta"], built.trajectory["theta"], rtol=1e-12)
    exact = check(solver, plan, tol=1e-11)
    pitch = np.max(np.abs(found.trajectory["theta"] - exact.trajectory["theta"]))
    assert pitch < 0.05 * found.tolerance["theta"]
    assert abs(found.objective / exact.objective - 1.0) < 1e-6
    assert found.bands_held == exact.bands_held
