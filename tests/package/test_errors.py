"""One error hierarchy: bad input is a ValueError, a failed solve or compilation is not."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from airship_casadi import AirshipParams, simulate
from airship_casadi.errors import (
    AirshipError,
    CompilationError,
    InputError,
    ParameterError,
    SolverError,
    StateError,
)

PACKAGE = Path(__file__).resolve().parents[2] / "airship_casadi"


def test_the_hierarchy():
    for cls in (InputError, ParameterError, StateError, SolverError, CompilationError):
        assert issubclass(cls, AirshipError)
    for cls in (InputError, ParameterError, StateError):
        assert issubclass(cls, ValueError)
    for cls in (SolverError, CompilationError):
        assert not issubclass(cls, ValueError) and issubclass(cls, RuntimeError)
    assert not issubclass(AirshipError, ValueError)


def test_except_valueerror_does_not_swallow_a_failed_solve(airship):
    """A run that fails numerically (too few CVODES steps) is not reported as bad input."""
    model = airship(AirshipParams.as500())
    with pytest.raises(SolverError) as info:
        try:
            simulate(
                model,
                model.hover_state(),
                [0.0, 100.0],
                {"T_main": 20.0},
                integrator={"max_steps": 2},
            )
        except ValueError:  # pragma: no cover - the failure this test guards against
            pytest.fail("a solver failure was caught as bad input")
    assert info.value.status == "CV_TOO_MUCH_WORK"


def test_bad_control_is_an_input_error_not_a_state_error(airship):
    model = airship(AirshipParams.as500())
    with pytest.raises(InputError) as info:
        model.xdot(model.hover_state(), [np.nan, 0, 0, 0, 0])
    assert not isinstance(info.value, StateError)


def test_the_package_raises_no_bare_builtin_value_errors():
    """Every ``raise ValueError``/``raise OSError`` of the library is one of its own classes."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call):
                func = node.exc.func
                if isinstance(func, ast.Name) and func.id in ("ValueError", "OSError"):
                    found.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno}")
    assert not found, "raise the package's own errors (airship_casadi.errors): " + ", ".join(found)
