"""The public API is explicit and documented: every module below has ``__all__``, every name in it
exists, and every public function, class (its ``__init__`` parameters, in the class docstring),
method and property has a docstring that names each of its parameters.

A parameter counts as documented when the docstring has a numpydoc entry for it (a line
``name : ...`` or ``name1, name2 : ...``) or mentions it as a literal (````name````, also
````name=...````). ``self``/``cls`` and ``*args``/``**kwargs`` are exempt.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import re
import subprocess
import sys

import pytest
from sources import parse_file

# Modules whose public API is checked (listed explicitly; ocp, cli, codegen, batch and bench are
# still being written and are added by the lead later).
PUBLIC_MODULES = (
    "airship_casadi",
    "airship_casadi.conventions",
    "airship_casadi.errors",
    "airship_casadi.layout",
    "airship_casadi.settings",
    "airship_casadi.outputs",
    "airship_casadi.interrupts",
    "airship_casadi.array_files",
    "airship_casadi.params",
    "airship_casadi.mass_channels",
    "airship_casadi.model",
    "airship_casadi.validation",
    "airship_casadi.simulation",
    "airship_casadi.trajectory",
    "airship_casadi.profiles",
    "airship_casadi.wind",
    "airship_casadi.wind.fields",
    "airship_casadi.wind.spec",
    "airship_casadi.wind_input",
    "airship_casadi.wind.hull_gradient",
    "airship_casadi.field_trim",
    "airship_casadi.cases.asymmetric_burn",
    "airship_casadi.schedules",
    "airship_casadi.cases.scenarios",
    "airship_casadi.cases.paper",
    "airship_casadi.cases.sign_study",
    "airship_casadi.linearize",
    "airship_casadi.modes",
    "airship_casadi.trim",
    "airship_casadi.trim.spec",
    "airship_casadi.trim.solver",
    "airship_casadi.trim.sweep",
    "airship_casadi.plotting",
    "airship_casadi.plotting.paper",
    "airship_casadi.plotting.trim",
    "airship_casadi.plotting.modes",
    "airship_casadi.estimation",
    "airship_casadi.estimation.sensors",
    "airship_casadi.estimation.filter_model",
    "airship_casadi.estimation.ekf",
    "airship_casadi.estimation.ukf",
    "airship_casadi.estimation.mhe",
    "airship_casadi.estimation.consistency",
    "airship_casadi.codegen",
    "airship_casadi.batch",
    "airship_casadi.parallel",
    "airship_casadi.ocp",
    "airship_casadi.ocp.problem",
    "airship_casadi.ocp.terms",
    "airship_casadi.ocp.transcription",
    "airship_casadi.ocp.multiple_shooting",
    "airship_casadi.ocp.collocation",
    "airship_casadi.ocp.solver",
    "airship_casadi.ocp.reduction",
    "airship_casadi.cases.problems",
    "airship_casadi.cases.plan_comparison",
    "airship_casadi.cases.jobs",
    "airship_casadi.cases.jobs.modes",
    "airship_casadi.cases.jobs.scenario",
    "airship_casadi.cases.jobs.ocp",
    "airship_casadi.ocp.result",
    "airship_casadi.ocp.replay",
    "airship_casadi.plotting.ocp",
    "airship_casadi.control",
    "airship_casadi.control.defaults",
    "airship_casadi.control.task",
    "airship_casadi.control.actuators",
    "airship_casadi.control.conditions",
    "airship_casadi.control.log",
    "airship_casadi.control.loop",
    "airship_casadi.control.operating_points",
    "airship_casadi.control.gains",
    "airship_casadi.control.lqr",
    "airship_casadi.control.nmpc",
    "airship_casadi.control.metrics",
    "airship_casadi.control.registry",
    "airship_casadi.control.controllers",
    "airship_casadi.cases.cruise",
    "airship_casadi.cases.level_flight",
    "airship_casadi.cases.full_flight",
    "airship_casadi.cases.tasks",
    "airship_casadi.cases.missions",
    "airship_casadi.cases.envelope",
    "airship_casadi.cases.mission_problems",
    "airship_casadi.cases.controller_comparison",
    "airship_casadi.plotting.control",
    "airship_casadi.plotting.study",
    "airship_casadi.plotting.render",
    "airship_casadi.studies",
    "airship_casadi.studies.fields",
    "airship_casadi.studies.job",
    "airship_casadi.cases.jobs.closed_loop",
    "airship_casadi.studies.jobs",
    "airship_casadi.studies.spec",
    "airship_casadi.studies.table",
    "airship_casadi.studies.executors",
    "airship_casadi.studies.run",
    "airship_casadi.identify",
    "airship_casadi.identify.log",
    "airship_casadi.identify.parameters",
    "airship_casadi.identify.problem",
    "airship_casadi.identify.fit",
    "airship_casadi.identify.uncertainty",
    "airship_casadi.identify.design",
    "airship_casadi.identify.sign",
    "airship_casadi.identify.report",
)

#: Special methods that are part of a class's public interface and so must be documented.
DOCUMENTED_DUNDERS = ("__call__",)

_SKIPPED_KINDS = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)


# ----------------------------------------------------------------------------- the checker
def documents(doc: str, name: str) -> bool:
    """Whether ``doc`` documents the parameter ``name`` (numpydoc entry or ````name```` literal)."""
    word = re.escape(name)
    entry = rf"^\s*(?:\w+\s*,\s*)*{word}(?:\s*,\s*\w+)*\s*:"
    literal = rf"``{word}(?!\w)"
    return bool(re.search(entry, doc, re.MULTILINE) or re.search(literal, doc))


def parameter_names(func) -> list[str]:
    """Names of the parameters of ``func`` that must be documented."""
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):  # builtins without a signature
        return []
    return [
        p.name
        for p in sig.parameters.values()
        if p.name not in ("self", "cls") and p.kind not in _SKIPPED_KINDS
    ]


def problems_of_callable(label: str, func, doc: str | None = None) -> list[str]:
    """Missing docstring or undocumented parameters of ``func`` (documented in ``doc`` if given)."""
    doc = inspect.getdoc(func) if doc is None else doc
    if not doc:
        return [f"{label}: no docstring"]
    return [
        f"{label}: parameter {name!r} is not documented"
        for name in parameter_names(func)
        if not documents(doc, name)
    ]


def _defined_in(obj, package: str) -> bool:
    module = getattr(obj, "__module__", "") or ""
    return module == package or module.startswith(package + ".")


def class_docstring(cls: type) -> str:
    """The class's own docstring: not inherited, and not the signature a dataclass puts there."""
    doc = vars(cls).get("__doc__") or ""
    if dataclasses.is_dataclass(cls) and doc.startswith(f"{cls.__name__}("):
        return ""
    return inspect.cleandoc(doc)


def problems_of_class(label: str, cls: type, package: str = "airship_casadi") -> list[str]:
    """Class docstring, ``__init__`` parameters (in the class docstring), public methods and
    properties; members inherited from outside ``package`` (object, ValueError, ABC …) are
    skipped."""
    doc = class_docstring(cls)
    out = [] if doc else [f"{label}: no class docstring"]
    init_owner = next(b for b in cls.__mro__ if "__init__" in vars(b))
    if doc and _defined_in(init_owner, package):  # dataclass-generated __init__ included
        out += problems_of_callable(f"{label}.__init__", cls.__init__, doc)
    for name, raw in inspect.getmembers_static(cls):
        if name.startswith("_") and name not in DOCUMENTED_DUNDERS:
            continue
        owner = next((b for b in cls.__mro__ if name in vars(b)), None)
        if owner is None or not _defined_in(owner, package):
            continue
        where = f"{label}.{name}"
        if isinstance(raw, property):
            if not inspect.getdoc(raw):
                out.append(f"{where}: property without a docstring")
        elif isinstance(raw, (staticmethod, classmethod)) or inspect.isfunction(raw):
            out += problems_of_callable(where, getattr(cls, name))
    return out


def problems_of_module(module_name: str) -> list[str]:
    """Every problem of the public API of one module."""
    module = importlib.import_module(module_name)
    names = getattr(module, "__all__", None)
    if names is None:
        return [f"{module_name}: no __all__"]
    out = []
    for name in names:
        if not hasattr(module, name):
            out.append(f"{module_name}.__all__ lists {name!r}, which does not exist")
            continue
        obj = getattr(module, name)
        label = f"{module_name}.{name}"
        if inspect.isclass(obj):
            out += problems_of_class(label, obj)
        elif inspect.isfunction(obj):
            out += problems_of_callable(label, obj)
    return out


def unlisted_definitions(module_name: str) -> list[str]:
    """Public functions and classes defined in the module but missing from its ``__all__``
    (each should be listed, or renamed with a leading underscore)."""
    module = importlib.import_module(module_name)
    listed = set(getattr(module, "__all__", ()))
    return [
        f"{module_name}.{name}"
        for name, obj in vars(module).items()
        if not name.startswith("_")
        and (inspect.isfunction(obj) or inspect.isclass(obj))
        and obj.__module__ == module_name
        and name not in listed
    ]


# ----------------------------------------------------------------------------- the checks
@pytest.mark.parametrize("module_name", PUBLIC_MODULES)
def test_public_api_is_documented(module_name):
    problems = problems_of_module(module_name)
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("module_name", PUBLIC_MODULES)
def test_public_definitions_are_listed_in_all(module_name):
    missing = unlisted_definitions(module_name)
    assert not missing, (
        f"public but not in __all__ (list them or add a leading underscore): {missing}"
    )


def test_all_has_no_duplicates():
    for module_name in PUBLIC_MODULES:
        names = importlib.import_module(module_name).__all__
        assert len(names) == len(set(names)), module_name


def test_top_level_reexports_the_main_entry_points():
    import airship_casadi as ac
    from airship_casadi import linearize, modes, schedules, simulation, trajectory, wind
    from airship_casadi.cases import scenarios
    from airship_casadi.trim import solver, spec, sweep

    expected = {
        "AirshipParams": ac.params,
        "FuelTank": ac.params,
        "Engine": ac.params,
        "AeroCoefficients": ac.params,
        "AddedMass": ac.params,
        "Buoyancy": ac.params,
        "AirshipModel": ac.model,
        "ParameterError": ac.errors,
        "StateError": ac.errors,
        "SolverError": ac.errors,
        "simulate": simulation,
        "Simulator": simulation,
        "Trajectory": trajectory,
        "load_trajectory": trajectory,
        "SteadyWind": wind,
        "OneMinusCosineGust": wind,
        "StepWind": wind,
        "RampWind": wind,
        "DrydenTurbulence": wind,
        "ControlSchedule": schedules,
        "Step": schedules,
        "Ramp": schedules,
        "Table": schedules,
        "Constant": schedules,
        "scenario": scenarios,
        "run_scenario": scenarios,
        "half_tank_time": scenarios,
        "Trimmer": solver,
        "TrimResult": solver,
        "TrimSpec": spec,
        "sweep": sweep,
        "TrimSweep": sweep,
        "Linearizer": linearize,
        "LinearModel": linearize,
        "modes_of": modes,
        "Mode": modes,
    }
    for name, module in expected.items():
        assert name in ac.__all__, name
        assert getattr(ac, name) is getattr(module, name), name


def test_package_import_does_not_import_matplotlib():
    code = (
        "import airship_casadi, sys; assert 'matplotlib' not in sys.modules, 'matplotlib imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# ----------------------------------------------------------------------------- the checker checks
def _documented(speed: float, heading: float = 0.0) -> float:
    """A documented function.

    Parameters
    ----------
    speed : float
        Airspeed (m/s).
    heading : float
        Heading (rad).
    """
    return speed + heading


def _half_documented(speed: float, heading: float = 0.0) -> float:
    """Speed plus heading: ``speed`` in m/s (the other parameter is not mentioned)."""
    return speed + heading


def _mentions_name_without_markup(speed: float, heading: float = 0.0) -> float:
    """The speed plus the heading: names in prose do not count as documentation."""
    return speed + heading


class _Undocumented:
    """A class whose ``a`` is documented, but not its other constructor argument."""

    def __init__(self, a: float, b: float):
        self.a, self.b = a, b

    @property
    def total(self) -> float:
        return self.a + self.b

    def scaled(self, factor: float) -> float:
        """Scaled by ``factor``."""
        return factor * self.total

    def shifted(self, offset: float) -> float:
        return offset + self.total


def test_checker_accepts_numpydoc_and_literal_mentions():
    assert problems_of_callable("f", _documented) == []
    assert documents("x : float\n    the x", "x")
    assert documents("u, v, w : float\n    components", "v")
    assert documents("with ``rtol=1e-9``", "rtol")
    assert not documents("``rtol_max`` only", "rtol")


def test_checker_flags_an_undocumented_parameter():
    assert problems_of_callable("f", _half_documented) == [
        "f: parameter 'heading' is not documented"
    ]
    assert len(problems_of_callable("f", _mentions_name_without_markup)) == 2
    assert problems_of_callable("f", lambda x: x) == ["f: no docstring"]


def test_checker_flags_class_init_methods_and_properties():
    problems = problems_of_class("C", _Undocumented, package=_Undocumented.__module__)
    assert "C.__init__: parameter 'b' is not documented" in problems
    assert "C.total: property without a docstring" in problems
    assert "C.shifted: no docstring" in problems
    assert not any(p.startswith("C.scaled") for p in problems)
    assert not any("'a'" in p for p in problems)
    assert len(problems) == 3


@dataclasses.dataclass
class _DataclassWithoutDocstring:
    speed: float


class _SubclassWithoutDocstring(_Undocumented):
    pass


def test_checker_wants_each_class_its_own_docstring():
    package = _Undocumented.__module__
    assert problems_of_class("D", _DataclassWithoutDocstring, package) == ["D: no class docstring"]
    assert "S: no class docstring" in problems_of_class("S", _SubclassWithoutDocstring, package)


def test_checker_flags_missing_all_names_and_unlisted_definitions(monkeypatch):
    import types

    module = types.ModuleType("fake_public_module")
    exec(
        "def listed(a):\n    '''Uses ``a``.'''\n\ndef unlisted(b):\n    '''Uses ``b``.'''\n\n"
        "def _private(c):\n    pass\n",
        module.__dict__,
    )
    module.__all__ = ["listed", "vanished"]
    monkeypatch.setitem(sys.modules, module.__name__, module)
    assert problems_of_module(module.__name__) == [
        "fake_public_module.__all__ lists 'vanished', which does not exist"
    ]
    assert unlisted_definitions(module.__name__) == ["fake_public_module.unlisted"]
    del module.__all__
    assert problems_of_module(module.__name__) == ["fake_public_module: no __all__"]


def test_every_module_declares_all_before_its_first_definition():
    """``__all__`` stands at the top of every module of the package (after the imports), so a
    reader sees the module's public names first."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "airship_casadi"
    late = []
    for path in sorted(root.rglob("*.py")):
        body = parse_file(path).body
        names = [
            n.targets[0].id if isinstance(n, ast.Assign) else n.target.id
            for n in body
            if isinstance(n, (ast.Assign, ast.AnnAssign))
            and isinstance(n.targets[0] if isinstance(n, ast.Assign) else n.target, ast.Name)
        ]
        if "__all__" not in names:
            late.append(f"{path.relative_to(root)}: no __all__")
            continue
        for node in body:
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                late.append(f"{path.relative_to(root)}: __all__ after {node.name}")
                break
            target = node.targets[0] if isinstance(node, ast.Assign) else None
            if isinstance(target, ast.Name) and target.id == "__all__":
                break
    assert not late, late
