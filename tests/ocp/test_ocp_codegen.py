"""The OCP with its NLP functions compiled (codegen=True) gives the same plan, from the cache
too."""

import shutil

import numpy as np
import pytest

from airship_casadi.cases import problems
from airship_casadi.codegen import CACHE_ENV, find_compiler
from airship_casadi.ocp import MultipleShooting

pytestmark = pytest.mark.skipif(
    find_compiler() is None or shutil.which(find_compiler() or "") is None, reason="no C compiler"
)


def test_compiled_nlp_gives_the_same_plan(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    ref = problems.cruise(horizon=20.0, n_intervals=10).solve()
    first = problems.cruise(horizon=20.0, n_intervals=10).solve(codegen=True)
    assert "compiling" in capsys.readouterr().err  # the first use says it is compiling
    again = problems.cruise(horizon=20.0, n_intervals=10).solve(codegen=True)
    assert "compiling" not in capsys.readouterr().err  # ... and the second loads the cache
    for plan in (first, again):
        assert plan.stats.iterations == ref.stats.iterations
        np.testing.assert_allclose(plan.decision, ref.decision, rtol=1e-8, atol=1e-10)
    assert any(tmp_path.iterdir())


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
