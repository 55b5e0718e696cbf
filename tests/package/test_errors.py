"""One error hierarchy: everything the package raises is an ``AirshipError`` (bad input a
ValueError, a failed solve or compilation not), ``ParameterError`` only for airship parameters.

The raise-site checks read the source: every ``raise`` statement of the package is resolved, by
name, to the class it raises (through imports, local variables, ``type[...]`` parameters,
conditional expressions and the return annotation of a helper that builds the exception) and
must be an ``AirshipError`` subclass, a re-raise, or on :data:`ALLOWED` with its reason.
"""

from __future__ import annotations

import ast
import builtins
import fnmatch
import functools
import importlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from sources import parse, walk

from airship_casadi import AirshipParams, simulate
from airship_casadi.errors import (
    AirshipError,
    CompilationError,
    InputError,
    ParameterError,
    SolverError,
    StateError,
)
from airship_casadi.parallel import ScenarioError

PACKAGE = Path(__file__).resolve().parents[2] / "airship_casadi"
BASE = "airship_casadi.errors:AirshipError"
PARAMETER_ERROR = "airship_casadi.errors:ParameterError"
RERAISE = "<re-raise>"

#: The raises that are not ``AirshipError``s: class -> (reason, where: ``module:qualname``
#: patterns). Each is a Python protocol the caller relies on, not an error of the package's own.
ALLOWED: dict[str, tuple[str, tuple[str, ...]]] = {
    "builtins:AttributeError": (
        "a module __getattr__ (PEP 562) must raise AttributeError: hasattr() and getattr(m, n, "
        "default) rely on it",
        ("airship_casadi.lazy:lazy_names.__getattr__",),
    ),
    "builtins:KeyError": (
        "the mapping protocol of Trajectory[name]: `in`, .get-style code and dict(...) expect "
        "KeyError for an unknown key",
        ("airship_casadi.trajectory:Trajectory.__getitem__",),
    ),
    "builtins:KeyboardInterrupt": (
        "Ctrl-C: the SIGINT handler and its checks raise it, and a worker turns a failure caused "
        "by Ctrl-C back into it, so that the one-line 'interrupted' report and exit 130 follow",
        (
            "airship_casadi.interrupts:_handler",
            "airship_casadi.interrupts:check",
            "airship_casadi.studies.jobs:run_chunk",
        ),
    ),
    "builtins:NotImplementedError": (
        "the abstract method a study job must override",
        ("airship_casadi.studies.job:Job.run",),
    ),
    "argparse:ArgumentTypeError": (
        "argparse's protocol for type= converters: argparse prints it as the one-line usage "
        "error with exit 2 (a ValueError would lose the message)",
        ("airship_casadi.cli.*:*",),
    ),
    "builtins:TypeError": (
        "an argument of the wrong class where the API needs a specific object (a programming "
        "error, Python's convention), and the json default= hook, whose protocol is TypeError",
        (
            "airship_casadi.batch:BatchEvaluator.__init__",
            "airship_casadi.codegen:*",
            "airship_casadi.cases.controller_comparison:_json",
            "airship_casadi.linearize:Linearizer.__init__",
            "airship_casadi.model:AirshipModel.__init__",
            "airship_casadi.parallel:run_scenarios",
            "airship_casadi.simulation:Simulator.__init__",
            "airship_casadi.studies.table:_plain",
            "airship_casadi.trim.solver:Trimmer.__init__",
            "airship_casadi.trim.solver:Trimmer.bind",
        ),
    ),
    "builtins:BaseException": (
        "the CLI's report re-raises, unchanged, what a command raised when it is neither an "
        "interrupt nor a user error (a bug keeps its traceback)",
        ("airship_casadi.cli:_report",),
    ),
    "builtins:ImportError": (
        "a missing optional dependency stays an ImportError (Python's convention), re-raised "
        "with the pip extra that installs it",
        ("airship_casadi.linearize:LinearModel.to_statespace",),
    ),
}

#: The modules that may raise (or pass on as the class to raise) ParameterError: they define,
#: validate, load and write ``AirshipParams`` and its parts (tanks, engines, aerodynamics,
#: buoyancy, transfer lines, ballonets). Every other module receives a valid AirshipParams: a
#: bad value there is that function's input (an option, a choice, a combination that does not
#: fit the airship), an ``InputError``.
PARAMETER_MODULES = {
    "airship_casadi.params": "AirshipParams and its parts, the parameter files (TOML)",
    "airship_casadi.mass_channels": "the transfer lines and ballonets of AirshipParams",
    "airship_casadi.atmosphere": "the [atmosphere] of AirshipParams and its table files",
}


# ----------------------------------------------------------------------------- the resolver
@dataclass
class Module:
    """One parsed module: its imports (local name -> ``module:name``), classes and functions."""

    name: str
    tree: ast.Module
    imports: dict[str, str] = field(default_factory=dict)
    classes: dict[str, ast.ClassDef] = field(default_factory=dict)
    functions: dict[str, ast.FunctionDef] = field(default_factory=dict)  # by qualname

    @classmethod
    def parse(cls, name: str, source: str, is_package: bool = False) -> Module:
        mod = cls(name, parse(source))
        package = name if is_package else name.rpartition(".")[0]
        for node in walk(mod.tree):
            if isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(parts + ([node.module] if node.module else []))
                for alias in node.names:
                    mod.imports[alias.asname or alias.name] = f"{base}:{alias.name}"
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    mod.imports[alias.asname or alias.name.split(".")[0]] = f"{alias.name}:"
        for node in mod.tree.body:
            if isinstance(node, ast.ClassDef):
                mod.classes[node.name] = node
                for item in node.body:
                    if isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef)):
                        mod.functions[f"{node.name}.{item.name}"] = item
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                mod.functions[node.name] = node
        return mod


def package_modules() -> dict[str, Module]:
    """The package's modules by dotted name (a new dict of the modules parsed once)."""
    return dict(_parsed(PACKAGE))


@functools.lru_cache(maxsize=1)
def _parsed(root: Path) -> dict[str, Module]:
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root.parent).with_suffix("").parts
        is_package = parts[-1] == "__init__"
        name = ".".join(parts[:-1] if is_package else parts)
        out[name] = Module.parse(name, path.read_text(), is_package)
    return out


@dataclass(frozen=True)
class Site:
    """One raise statement and the classes it can raise (``module:Class`` references)."""

    where: str  # module:qualname
    line: int
    raised: frozenset[str]


class Resolver:
    def __init__(self, modules: dict[str, Module]):
        self.modules = modules
        self._locals: dict[int, tuple[set[str], dict[str, list[ast.expr]]]] = {}
        self._bases: dict[tuple, bool] = {}
        self._sites_found: list[Site] | None = None

    # a name at module level: a class, an import, a builtin
    def module_name(self, mod: Module, name: str, depth: int = 0) -> set[str]:
        if depth > 10:
            return {f"<unresolved: {name}>"}
        if name in mod.classes:
            return {f"{mod.name}:{name}"}
        if name in mod.functions:
            return self.returns(mod, mod.functions[name], None, depth + 1)
        if name in mod.imports:
            target, _, attr = mod.imports[name].partition(":")
            if target in self.modules and attr:
                return self.module_name(self.modules[target], attr, depth + 1)
            if f"{target}.{attr}" in self.modules:  # a submodule
                return {f"<module {target}.{attr}>"}
            return {f"{target}:{attr}" if attr else f"<module {target}>"}
        if hasattr(builtins, name):
            return {f"builtins:{name}"}
        return {f"<unresolved: {name}>"}

    def returns(self, mod: Module, fn: ast.FunctionDef, cls: str | None, depth: int) -> set[str]:
        """The classes a helper returns (by its return annotation), for ``raise helper(...)``."""
        if fn.returns is None:
            return {f"<unresolved: {fn.name}() has no return annotation>"}
        return self.expr(mod, fn.returns, [], cls, depth + 1)

    def expr(
        self, mod: Module, node: ast.expr, scopes: list[ast.AST], cls: str | None, depth: int = 0
    ) -> set[str]:
        """The classes ``node`` (the operand of a raise) can be, ``scopes`` the enclosing
        functions (innermost first), ``cls`` the enclosing class."""
        if depth > 10:
            return {f"<unresolved: {ast.unparse(node)}>"}
        if isinstance(node, ast.Call):
            func = node.func
            if (
                cls
                and isinstance(func, ast.Attribute)
                and isinstance(func.value, ast.Name)
                and func.value.id in ("self", "cls")
                and f"{cls}.{func.attr}" in mod.functions
            ):
                return self.returns(mod, mod.functions[f"{cls}.{func.attr}"], cls, depth)
            return self.expr(mod, func, scopes, cls, depth + 1)
        if isinstance(node, ast.IfExp):
            return self.expr(mod, node.body, scopes, cls, depth + 1) | self.expr(
                mod, node.orelse, scopes, cls, depth + 1
            )
        if isinstance(node, ast.Subscript) and ast.unparse(node.value) == "type":
            return self.expr(mod, node.slice, scopes, cls, depth + 1)
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
            owner = self.module_name(mod, node.value.id)
            (ref,) = owner if len(owner) == 1 else (None,)
            if ref and ref.startswith("<module "):
                target = ref[len("<module ") : -1]
                if target in self.modules:
                    return self.module_name(self.modules[target], node.attr, depth + 1)
                return {f"{target}:{node.attr}"}
        if isinstance(node, ast.Name):
            for scope in scopes:
                local = self.local(mod, node.id, scope, scopes, cls, depth)
                if local is not None:
                    return local
            return self.module_name(mod, node.id, depth + 1)
        return {f"<unresolved: {ast.unparse(node)}>"}

    def local(self, mod, name, scope, scopes, cls, depth) -> set[str] | None:
        """What the local ``name`` of the function ``scope`` holds, or None if it is not local:
        an ``except ... as name`` (a re-raise), assignments, a ``type[...]`` parameter."""
        if id(scope) not in self._locals:
            handlers, assigned = set(), {}
            for node in ast.walk(scope):
                if isinstance(node, ast.ExceptHandler) and node.name:
                    handlers.add(node.name)
                elif isinstance(node, ast.Assign):
                    for t in node.targets:
                        if isinstance(t, ast.Name):
                            assigned.setdefault(t.id, []).append(node.value)
            self._locals[id(scope)] = handlers, assigned
        handlers, assigned = self._locals[id(scope)]
        found: set[str] = {RERAISE} if name in handlers else set()
        for value in assigned.get(name, ()):
            found |= self.expr(mod, value, scopes, cls, depth + 1)
        args = scope.args
        for arg in [*args.posonlyargs, *args.args, *args.kwonlyargs]:
            if arg.arg == name:
                if arg.annotation is None:
                    found.add(f"<unresolved: parameter {name} has no type[...] annotation>")
                else:
                    found |= self.expr(mod, arg.annotation, scopes, cls, depth + 1)
        return found or None

    # the class hierarchy, read from the source
    def is_airship_error(self, ref: str) -> bool:
        """Whether the class ``ref`` derives from AirshipError."""
        return self._derives(ref, lambda r: r == BASE)

    def is_exception(self, ref: str) -> bool:
        """Whether the class ``ref`` derives from a builtin exception."""

        def builtin(r: str) -> bool:
            module, _, name = r.partition(":")
            obj = getattr(builtins, name, None) if module == "builtins" else None
            return isinstance(obj, type) and issubclass(obj, BaseException)

        return self._derives(ref, builtin)

    def _derives(self, ref: str, root, depth: int = 0) -> bool:
        key = (ref, root.__code__)
        if key not in self._bases:
            self._bases[key] = root(ref) or self._from_bases(ref, root, depth)
        return self._bases[key]

    def _from_bases(self, ref: str, root, depth: int) -> bool:
        module, _, name = ref.partition(":")
        if module not in self.modules or name not in self.modules[module].classes or depth > 20:
            return False
        mod = self.modules[module]
        return any(
            self._derives(r, root, depth + 1)
            for base in mod.classes[name].bases
            for r in self.expr(mod, base, [], None)
        )

    def sites(self) -> list[Site]:
        """Every raise statement of the modules."""
        if self._sites_found is None:
            self._sites_found = []
            for mod in self.modules.values():
                self._sites_found += self._sites(mod, mod.tree, [], None, [])
        return self._sites_found

    def _sites(self, mod, node, scopes, cls, qual) -> list[Site]:
        out = []
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                out += self._sites(mod, child, [child, *scopes], cls, [*qual, child.name])
            elif isinstance(child, ast.ClassDef):
                out += self._sites(mod, child, scopes, child.name, [*qual, child.name])
            else:
                if isinstance(child, ast.Raise):
                    raised = (
                        {RERAISE} if child.exc is None else self.expr(mod, child.exc, scopes, cls)
                    )
                    where = f"{mod.name}:{'.'.join(qual) or '<module>'}"
                    out.append(Site(where, child.lineno, frozenset(raised)))
                out += self._sites(mod, child, scopes, cls, qual)
        return out


@functools.lru_cache(maxsize=1)
def package_resolver() -> Resolver:
    """The resolver of the package as it is (shared by the tests: the parse is the slow part)."""
    return Resolver(package_modules())


def violations(resolver: Resolver) -> list[str]:
    """Every raise that is not an AirshipError, a re-raise or allowed; every ParameterError
    raised or passed on outside :data:`PARAMETER_MODULES`."""
    modules = resolver.modules
    found = []
    for site in resolver.sites():
        for ref in site.raised:
            if ref == RERAISE or resolver.is_airship_error(ref):
                continue
            places = ALLOWED.get(ref, ("", ()))[1]
            if not any(fnmatch.fnmatchcase(site.where, p) for p in places):
                found.append(f"{site.where} line {site.line}: raises {ref}")
        module = site.where.partition(":")[0]
        if PARAMETER_ERROR in site.raised and module not in PARAMETER_MODULES:
            found.append(
                f"{site.where} line {site.line}: raises ParameterError outside the parameter "
                "modules"
            )
    for mod in modules.values():  # passed on as the class to raise (error=ParameterError …)
        if mod.name in PARAMETER_MODULES or mod.name == "airship_casadi.errors":
            continue
        aliases = {n for n, ref in mod.imports.items() if ref.endswith(":ParameterError")}
        if not aliases:
            continue
        skip = set()  # caught (except ParameterError) or raised (checked above)
        for node in walk(mod.tree):
            if isinstance(node, ast.ExceptHandler) and node.type is not None:
                skip |= {id(n) for n in ast.walk(node.type)}
            elif isinstance(node, ast.Raise) and node.exc is not None:
                skip |= {id(n) for n in ast.walk(node.exc)}
            elif (
                isinstance(node, ast.Name)
                and node.id in aliases
                and id(node) not in skip
                and resolver.module_name(mod, node.id) == {PARAMETER_ERROR}
            ):
                found.append(f"{mod.name} line {node.lineno}: uses ParameterError")
    return sorted(set(found))


# ----------------------------------------------------------------------------- the tests
def test_the_hierarchy():
    for cls in (InputError, ParameterError, StateError, SolverError, CompilationError):
        assert issubclass(cls, AirshipError)
    for cls in (InputError, ParameterError, StateError):
        assert issubclass(cls, ValueError)
    for cls in (SolverError, CompilationError, ScenarioError):
        assert not issubclass(cls, ValueError) and issubclass(cls, RuntimeError)
    assert issubclass(ScenarioError, AirshipError)
    assert not issubclass(AirshipError, ValueError)


def test_every_raise_is_an_airship_error_or_allowed():
    found = violations(package_resolver())
    assert not found, (
        "raise an airship_casadi.errors class (ParameterError only in "
        f"{sorted(PARAMETER_MODULES)}), or add the site to ALLOWED with its reason:\n"
        + "\n".join(found)
    )


def test_every_exception_class_of_the_package_is_an_airship_error():
    """Read from the source, checked against the classes themselves."""
    resolver = package_resolver()
    classes = [
        (mod.name, name)
        for mod in resolver.modules.values()
        for name in mod.classes
        if resolver.is_exception(f"{mod.name}:{name}")
    ]
    assert ("airship_casadi.errors", "SolverError") in classes
    assert ("airship_casadi.parallel", "ScenarioError") in classes
    assert ("airship_casadi.studies.run", "_ExecutorLost") in classes
    for module, name in classes:
        real = issubclass(_load(f"{module}:{name}"), AirshipError)
        assert resolver.is_airship_error(f"{module}:{name}") == real, (module, name)
        assert real, f"{module}.{name} is not an AirshipError"


def _load(ref: str):
    module, _, name = ref.partition(":")
    return getattr(importlib.import_module(module), name)


def test_the_allow_list_is_used_and_reasoned():
    """Every allowed class has a reason and every place on it still raises it: the list does
    not outlive the code."""
    sites = package_resolver().sites()
    for ref, (reason, places) in ALLOWED.items():
        assert len(reason) > 40 and places, ref
        for place in places:
            assert any(ref in s.raised and fnmatch.fnmatchcase(s.where, place) for s in sites), (
                f"ALLOWED[{ref!r}] lists {place!r}, which raises no {ref}"
            )


def test_the_check_finds_planted_violations():
    """A module planted in the package: each bad raise is reported, the good ones are not."""
    source = """import argparse
from ..errors import InputError, ParameterError, SolverError
from ..validation import finite


class Own(Exception):
    pass


class Fine(InputError):
    pass


def bare(x):
    raise ValueError("bare builtin")


def own():
    raise Own("a class of its own outside AirshipError")


def not_a_parameter(n):
    raise ParameterError(f"n_intervals must be >= 2, got {n}")


def passed_on(x):
    return finite("x", x, error=ParameterError)


def wrong_type(x):
    raise TypeError("not on the allow-list here")


def argparse_outside_cli(text):
    raise argparse.ArgumentTypeError(text)


def good(x, error: type[InputError] = InputError):
    kind = Fine if x else SolverError
    try:
        finite("x", x)
    except ParameterError:
        raise
    except InputError as exc:
        raise InputError(f"x: {exc}") from None
    if x > 1:
        raise kind("fine")
    raise error("fine too")
"""
    where = "airship_casadi.control.planted"
    planted = Module.parse(where, source)
    modules = {"airship_casadi.errors": package_modules()["airship_casadi.errors"], where: planted}
    found = [v for v in violations(Resolver(modules)) if "planted" in v]

    def line(text: str) -> int:
        return next(i for i, t in enumerate(source.splitlines(), 1) if text in t)

    assert found == sorted(
        [
            f"{where}:argparse_outside_cli line {line('raise argparse')}: raises "
            "argparse:ArgumentTypeError",
            f"{where}:bare line {line('raise ValueError')}: raises builtins:ValueError",
            f"{where}:not_a_parameter line {line('n_intervals')}: raises ParameterError outside "
            "the parameter modules",
            f"{where}:own line {line('raise Own')}: raises {where}:Own",
            f"{where}:wrong_type line {line('raise TypeError')}: raises builtins:TypeError",
            f"{where} line {line('error=ParameterError')}: uses ParameterError",
        ]
    ), found


def test_the_parameter_modules_may_raise_parameter_error():
    """The same planted raise inside a parameter module is allowed."""
    planted = Module.parse(
        "airship_casadi.params",
        "from .errors import ParameterError\n\n"
        "def check(mass):\n    raise ParameterError(f'rigid_mass must be > 0 kg, got {mass}')\n",
    )
    modules = {"airship_casadi.errors": package_modules()["airship_casadi.errors"]}
    assert not violations(Resolver({**modules, planted.name: planted}))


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


def test_a_bad_airship_parameter_is_a_parameter_error_and_a_bad_option_is_not(airship):
    with pytest.raises(ParameterError, match="rigid_mass must be > 0"):
        AirshipParams.as500().replace(rigid_mass=-1.0)
    from airship_casadi.ocp import OptimalControlProblem

    model = airship(AirshipParams.as500())
    with pytest.raises(InputError, match="n_intervals") as info:
        OptimalControlProblem(model, model.hover_state(), np.zeros(5), 100.0, n_intervals=1)
    assert not isinstance(info.value, ParameterError)
