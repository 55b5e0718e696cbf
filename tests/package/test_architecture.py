"""The package's layers (docs/architecture.md): no module imports one above it, lazily or not,
and the imports have no cycle.

The imports are read from the ``ast`` of every module, function-level imports included, so a
lazy ``from ..scenarios import scenario`` inside a function counts like one at the top.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "airship_casadi"
ARCHITECTURE = ROOT / "docs" / "architecture.md"


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path, root: Path = ROOT, modules: set[str] | None = None) -> set[str]:
    """Every airship_casadi module that ``path`` imports (absolute names; ``from . import x``
    counts as importing the submodule ``x`` when it is one); ``modules``: the package's modules."""
    modules = MODULES if modules is None else modules
    name = module_name(path, root)
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("airship_casadi"):
                continue
            subs = [f"{target}.{a.name}" for a in node.names]
            found |= {s for s in subs if s in modules} or {target}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("airship_casadi")}
    return {_owner(m, modules) for m in found} - {name}


def _owner(name: str, modules: set[str]) -> str:
    """The module ``name`` refers to (an attribute import resolves to its module)."""
    while name not in modules and "." in name:
        name = name.rsplit(".", 1)[0]
    return name


MODULES = {module_name(p) for p in PACKAGE.rglob("*.py")}


def declared_layers() -> dict[str, int]:
    """Module -> layer number, from the table of docs/architecture.md (rows ``| N | module | …``;
    a module ``pkg.*`` covers the package and its submodules)."""
    layers: dict[str, int] = {}
    for line in ARCHITECTURE.read_text().splitlines():
        m = re.match(r"\|\s*(\d+)\s*\|\s*`([\w.*]+)`\s*\|", line)
        if m:
            key = m.group(2)
            key = key if key == "airship_casadi" else f"airship_casadi.{key}"
            layers[key] = int(m.group(1))
    return layers


def layer_of(module: str, layers: dict[str, int]) -> int:
    if module in layers:
        return layers[module]
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        key = ".".join(parts[:k]) + ".*"
        if key in layers:
            return layers[key]
    raise KeyError(module)


def test_every_module_has_a_layer():
    layers = declared_layers()
    missing = []
    for m in sorted(MODULES):
        try:
            layer_of(m, layers)
        except KeyError:
            missing.append(m)
    assert not missing, f"docs/architecture.md gives no layer for {missing}"


def test_no_module_imports_a_layer_above_it():
    layers = declared_layers()
    upward = []
    for path in sorted(PACKAGE.rglob("*.py")):
        me = module_name(path)
        for dep in sorted(imports_of(path)):
            if layer_of(dep, layers) > layer_of(me, layers):
                upward.append(
                    f"{me} (layer {layer_of(me, layers)}) imports {dep} "
                    f"(layer {layer_of(dep, layers)})"
                )
    assert not upward, "upward imports:\n" + "\n".join(upward)


def test_imports_have_no_cycle():
    graph = {module_name(p): imports_of(p) for p in PACKAGE.rglob("*.py")}
    # a package imports its submodules to re-export them: that edge is not a dependency cycle
    # as long as no submodule imports its own package's __init__ back
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                cycles.append(stack[stack.index(dep) :] + [dep] if dep in stack else [node, dep])
            elif dep not in state:
                visit(dep, stack + [dep])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_the_walker_sees_lazy_and_attribute_imports(tmp_path):
    """A function-level import counts, and ``from .pkg import name`` resolves to its module."""
    pkg = tmp_path / "airship_casadi"
    (pkg / "sub").mkdir(parents=True)
    for f in ("__init__.py", "low.py", "high.py", "sub/__init__.py", "sub/leaf.py"):
        (pkg / f).write_text("")
    (pkg / "low.py").write_text(
        "def f():\n    from .high import thing\n    from .sub import leaf\n    return thing\n"
    )
    modules = {module_name(p, tmp_path) for p in pkg.rglob("*.py")}
    found = imports_of(pkg / "low.py", tmp_path, modules)
    assert found == {"airship_casadi.high", "airship_casadi.sub.leaf"}
