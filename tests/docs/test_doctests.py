"""The ``Examples`` in the docstrings run as written (python-control's habit), and the main entry
points have one."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import airship_casadi

#: Entry points whose docstring must carry a runnable ``Examples`` section.
ENTRY_POINTS = (
    "airship_casadi.model.AirshipModel",
    "airship_casadi.simulation.simulate",
    "airship_casadi.trim.solver.Trimmer",
    "airship_casadi.linearize.Linearizer",
    "airship_casadi.ocp.problem.OptimalControlProblem",
    "airship_casadi.cli.main",
    "airship_casadi.layout.Layout",
    "airship_casadi.settings.IntegratorOptions",
)


def _modules() -> list[str]:
    names = [airship_casadi.__name__]
    for info in pkgutil.walk_packages(airship_casadi.__path__, prefix="airship_casadi."):
        if not info.name.endswith("__main__"):
            names.append(info.name)
    return sorted(names)


@pytest.mark.parametrize("name", _modules())
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"


@pytest.mark.parametrize("path", ENTRY_POINTS)
def test_main_entry_points_have_examples(path):
    module_name, attr = path.rsplit(".", 1)
    obj = getattr(importlib.import_module(module_name), attr)
    doc = obj.__doc__ or ""
    assert "Examples\n" in doc and ">>> " in doc, f"{path} has no Examples section"
