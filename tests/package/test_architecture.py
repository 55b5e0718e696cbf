"""The package's layers (docs/architecture.md): every import of every module is one its row of
the table allows, no module imports one above it, nothing below the cases imports them, and the
imports have no cycle.

The imports are read from the ``ast`` of every module, function-level imports included, so a
lazy ``from ..cases import scenarios`` inside a function counts like one at the top; so does a
string naming a module by its full path (``"airship_casadi.ocp.problem:OCP"``, the form a lazy
registry entry takes).

The "may import" column has a fixed grammar (see :func:`parse_may_import`): ``—``, ``everything``
or a comma-separated list of ``layer k``, ``layers j–k`` and module names (``model``, a package
``ocp.*`` with its submodules). A package row (``pkg.*``) also allows its own modules.
"""

from __future__ import annotations

import ast
import re
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from sources import parse_file, walk

ROOT = Path(__file__).resolve().parents[2]
PACKAGE_NAME = "airship_casadi"
ARCHITECTURE = ROOT / "docs" / "architecture.md"

#: The package of the paper's cases and who may import it (with its own modules).
CASES = f"{PACKAGE_NAME}.cases"
CASES_IMPORTERS = (f"{PACKAGE_NAME}.cli", PACKAGE_NAME, f"{PACKAGE_NAME}.__main__")


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path, root: Path, modules: set[str], strings: bool = True) -> set[str]:
    """Every package module that ``path`` imports (absolute names; ``from . import x`` counts as
    importing the submodule ``x`` when it is one; with ``strings``, a string constant that is a
    module's full path, optionally ``:attribute``, counts too); ``modules``: the package's
    modules. Without ``strings`` (the imports that run: the graph of cycles), an import under
    ``if TYPE_CHECKING:`` does not count either: it is read by type checkers only."""
    name = module_name(path, root)
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found: set[str] = set()
    module = parse_file(path)
    typing_only = {
        id(inner)
        for node in walk(module)
        if isinstance(node, ast.If) and ast.unparse(node.test).endswith("TYPE_CHECKING")
        for stmt in node.body
        for inner in ast.walk(stmt)
    }
    for node in walk(module):
        if not strings and id(node) in typing_only:
            continue
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not _in_package(target):
                continue
            subs = [f"{target}.{a.name}" for a in node.names]
            found |= {s for s in subs if s in modules} or {target}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if _in_package(a.name)}
        elif strings and isinstance(node, ast.Constant) and isinstance(node.value, str):
            m = re.fullmatch(rf"({PACKAGE_NAME}(?:\.\w+)+)(?::[\w.]+)?", node.value)
            if m and _owner(m.group(1), modules) != PACKAGE_NAME:
                found.add(m.group(1))
    return {_owner(m, modules) for m in found} - {name}


def _in_package(name: str) -> bool:
    return name == PACKAGE_NAME or name.startswith(PACKAGE_NAME + ".")


def _owner(name: str, modules: set[str]) -> str:
    """The module ``name`` refers to (an attribute import resolves to its module)."""
    while name not in modules and "." in name:
        name = name.rsplit(".", 1)[0]
    return name


# ---------------------------------------------------------------- the table


class TableError(ValueError):
    """A row of the table that does not follow its grammar."""


@dataclass(frozen=True)
class Row:
    """One row of the table: ``| layer | `module` | holds | may import |``."""

    layer: int
    key: str  # full name; a package row ends in ".*"
    may_import: str
    line: int

    @property
    def package(self) -> str | None:
        return self.key[:-2] if self.key.endswith(".*") else None

    def covers(self, module: str) -> bool:
        if self.package is None:
            return module == self.key
        return module == self.package or module.startswith(self.package + ".")


@dataclass(frozen=True)
class Allowed:
    """A parsed "may import" cell: layer ranges and module names (``pkg.*`` for packages)."""

    everything: bool = False
    ranges: tuple[tuple[int, int], ...] = ()
    names: tuple[str, ...] = ()


_ROW = re.compile(r"\|\s*(\d+)\s*\|\s*`([\w.*]+)`\s*\|(.*)\|\s*(.*?)\s*\|\s*$")


def full_name(name: str) -> str:
    return name if name.split(".")[0] == PACKAGE_NAME else f"{PACKAGE_NAME}.{name}"


def read_table(text: str) -> list[Row]:
    """The rows of the table in ``text`` (lines ``| N | `module` | holds | may import |``)."""
    rows = []
    for number, line in enumerate(text.splitlines(), 1):
        m = _ROW.match(line)
        if m:
            rows.append(Row(int(m.group(1)), full_name(m.group(2)), m.group(4), number))
    return rows


def parse_may_import(cell: str) -> Allowed:
    """The "may import" cell: ``—`` (nothing), ``everything``, or items separated by commas, each
    ``layer k``, ``layers j–k`` (en dash or hyphen) or a module name in backticks or not
    (``model``, ``trim.spec``; ``ocp.*``: the package and its submodules)."""
    cell = cell.strip()
    if cell in ("—", "-"):
        return Allowed()
    if cell == "everything":
        return Allowed(everything=True)
    ranges, names = [], []
    for item in (i.strip().strip("`") for i in cell.split(",")):
        if m := re.fullmatch(r"layers (\d+)\s*[–-]\s*(\d+)", item):
            lo, hi = int(m.group(1)), int(m.group(2))
            if lo > hi:
                raise TableError(f"empty layer range {item!r}")
            ranges.append((lo, hi))
        elif m := re.fullmatch(r"layer (\d+)", item):
            ranges.append((int(m.group(1)), int(m.group(1))))
        elif re.fullmatch(r"\w+(\.\w+)*(\.\*)?", item):
            names.append(full_name(item))
        else:
            raise TableError(
                f"{item!r} is not 'layer k', 'layers j–k' or a module name "
                "(the cell: '—', 'everything' or such items separated by commas)"
            )
    return Allowed(ranges=tuple(ranges), names=tuple(names))


@dataclass
class Tree:
    """A package's modules, their imports and its table (the real one, or a planted one)."""

    root: Path
    table: str
    modules: set[str] = field(init=False)
    packages: set[str] = field(init=False)
    imports: dict[str, set[str]] = field(init=False)
    code_imports: dict[str, set[str]] = field(init=False)  # import statements only
    rows: list[Row] = field(init=False)

    def __post_init__(self) -> None:
        paths = sorted((self.root / PACKAGE_NAME).rglob("*.py"))
        self.modules = {module_name(p, self.root) for p in paths}
        self.packages = {module_name(p, self.root) for p in paths if p.name == "__init__.py"}
        self.imports = {
            module_name(p, self.root): imports_of(p, self.root, self.modules) for p in paths
        }
        self.code_imports = {
            module_name(p, self.root): imports_of(p, self.root, self.modules, strings=False)
            for p in paths
        }
        self.rows = read_table(self.table)

    def row_of(self, module: str) -> Row | None:
        """The row of ``module``: its own row, else the row of its innermost listed package."""
        covering = [r for r in self.rows if r.covers(module)]
        own = [r for r in covering if r.package is None]
        return (own or sorted(covering, key=lambda r: len(r.key)) or [None])[-1]

    def layer_of(self, module: str) -> int:
        row = self.row_of(module)
        if row is None:
            raise KeyError(module)
        return row.layer

    def names_a_module(self, name: str) -> bool:
        if name.endswith(".*"):
            return name[:-2] in self.packages
        return name in self.modules

    def allows(self, row: Row, dep: str) -> bool:
        if row.package is not None and row.covers(dep):
            return True  # a package's own modules
        allowed = parse_may_import(row.may_import)
        if allowed.everything:
            return True
        dep_row = self.row_of(dep)
        if dep_row is not None and any(lo <= dep_row.layer <= hi for lo, hi in allowed.ranges):
            return True
        return any(Row(0, n, "", 0).covers(dep) for n in allowed.names)


def suggested_row(tree: Tree, key: str) -> str:
    """A row for ``key`` (a module, or ``pkg.*``) that its imports fit: the highest layer it
    imports, its imports named (a listed package's modules by ``pkg.*``)."""
    row = Row(0, key, "", 0)
    deps = sorted({d for m in tree.modules if row.covers(m) for d in tree.imports[m]})
    deps = [d for d in deps if not row.covers(d)]
    layer = max((tree.layer_of(d) for d in deps if tree.row_of(d) is not None), default=0)
    names = []
    for d in deps:
        dep_row = tree.row_of(d)
        short = (dep_row.key if dep_row is not None else d).removeprefix(PACKAGE_NAME + ".")
        if short not in names:
            names.append(short)
    short = key.removeprefix(PACKAGE_NAME + ".")
    return f"| {layer} | `{short}` | <what it holds> | {', '.join(names) or '—'} |"


def missing_key(tree: Tree, module: str) -> str:
    """The row ``module`` lacks: its outermost package without a row (``pkg.*``), else itself."""
    parts = module.split(".")
    for k in range(2, len(parts) + 1):
        pkg = ".".join(parts[:k])
        if pkg in tree.packages and tree.row_of(pkg) is None:
            return f"{pkg}.*"
    return module


# ---------------------------------------------------------------- the checks (messages, [] if fine)


def rows_without_module(tree: Tree) -> list[str]:
    """Rows that name no module (stale or misspelt) and modules listed twice."""
    problems = [
        f"line {r.line}: `{r.key}` names no module of the package"
        for r in tree.rows
        if not tree.names_a_module(r.key)
    ]
    seen: dict[str, int] = {}
    for r in tree.rows:
        if r.key in seen:
            problems.append(f"line {r.line}: `{r.key}` has a row already (line {seen[r.key]})")
        seen.setdefault(r.key, r.line)
    return problems


def modules_without_row(tree: Tree) -> list[str]:
    """Modules no row covers, each with the row to add (one per unlisted package)."""
    keys = sorted({missing_key(tree, m) for m in tree.modules if tree.row_of(m) is None})
    return [
        f"`{k}` has no row in docs/architecture.md; add one, e.g.  {suggested_row(tree, k)}"
        for k in keys
    ]


def cells_out_of_grammar(tree: Tree) -> list[str]:
    """'May import' cells that do not parse, name no module, or allow a layer above their row."""
    problems = []
    for r in tree.rows:
        try:
            allowed = parse_may_import(r.may_import)
        except TableError as e:
            problems.append(f"line {r.line} (`{r.key}`): {e}")
            continue
        problems += [
            f"line {r.line} (`{r.key}`, layer {r.layer}) may import layer {hi}, above it"
            for _, hi in allowed.ranges
            if hi > r.layer
        ]
        for n in allowed.names:
            if not tree.names_a_module(n):
                problems.append(f"line {r.line} (`{r.key}`): may import `{n}`, not a module")
            elif (dep := tree.row_of(n.removesuffix(".*"))) and dep.layer > r.layer:
                problems.append(
                    f"line {r.line} (`{r.key}`, layer {r.layer}) may import `{n}` "
                    f"(layer {dep.layer}), above it"
                )
    return problems


def imports_not_allowed(tree: Tree) -> list[str]:
    """Imports that the importer's row does not allow."""
    problems = []
    for m in sorted(tree.modules):
        row = tree.row_of(m)
        if row is None:
            continue
        try:
            parse_may_import(row.may_import)
        except TableError:
            continue  # reported by cells_out_of_grammar
        problems += [
            f"{m} imports {dep}: its row `{row.key}` (line {row.line}) may import only "
            f"'{row.may_import}'"
            for dep in sorted(tree.imports[m])
            if not tree.allows(row, dep)
        ]
    return problems


def upward_imports(tree: Tree) -> list[str]:
    problems = []
    for m in sorted(tree.modules):
        for dep in sorted(tree.imports[m]):
            me, them = tree.row_of(m), tree.row_of(dep)
            if me is not None and them is not None and them.layer > me.layer:
                problems.append(f"{m} (layer {me.layer}) imports {dep} (layer {them.layer})")
    return problems


def imports_of_cases(tree: Tree) -> list[str]:
    """Imports of the cases package by a module that is not the cases, the CLI or the top."""

    def inside(m: str, pkg: str) -> bool:
        return m == pkg or m.startswith(pkg + ".")

    def may(m: str) -> bool:
        return inside(m, CASES) or inside(m, CASES_IMPORTERS[0]) or m in CASES_IMPORTERS[1:]

    return [
        f"{m} imports {dep}"
        for m in sorted(tree.modules)
        if not may(m)
        for dep in sorted(tree.imports[m])
        if inside(dep, CASES)
    ]


def import_cycles(tree: Tree) -> list[str]:
    """Cycles of import statements. A registry entry by path (a module registering the modules
    that implement its entries, imported on first lookup) is a dependency for the layers, not
    an import cycle. A package importing its submodules to re-export them is not a cycle as
    long as no submodule imports its own package's ``__init__`` back."""
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for dep in sorted(tree.code_imports.get(node, ())):
            if state.get(dep) == 1:
                cycles.append(stack[stack.index(dep) :] + [dep] if dep in stack else [node, dep])
            elif dep not in state:
                visit(dep, stack + [dep])
        state[node] = 2

    for node in sorted(tree.code_imports):
        if node not in state:
            visit(node, [node])
    return [" -> ".join(c) for c in cycles]


# ---------------------------------------------------------------- the package


@pytest.fixture(scope="module")
def tree() -> Tree:
    return Tree(ROOT, ARCHITECTURE.read_text())


def test_every_module_has_a_row(tree):
    problems = modules_without_row(tree)
    assert not problems, "\n".join(problems)


def test_every_row_names_a_module_once(tree):
    problems = rows_without_module(tree)
    assert not problems, "\n".join(problems)


def test_every_may_import_cell_follows_the_grammar(tree):
    problems = cells_out_of_grammar(tree)
    assert not problems, "\n".join(problems)


def test_every_import_is_allowed_by_its_row(tree):
    problems = imports_not_allowed(tree)
    assert not problems, "\n".join(problems)


def test_no_module_imports_a_layer_above_it(tree):
    problems = upward_imports(tree)
    assert not problems, "upward imports:\n" + "\n".join(problems)


def test_nothing_below_the_cases_imports_them(tree):
    problems = imports_of_cases(tree)
    assert not problems, "only the cases, the CLI and the top package import cases:\n" + "\n".join(
        problems
    )


def test_imports_have_no_cycle(tree):
    problems = import_cycles(tree)
    assert not problems, "import cycles: " + "; ".join(problems)


# ---------------------------------------------------------------- the checks fail when they must


def test_the_walker_sees_lazy_attribute_and_path_imports(tmp_path):
    """A function-level import counts, ``from .pkg import name`` resolves to its module, and a
    string that is a module's full path (a lazy registry entry) counts as importing it."""
    pkg = tmp_path / PACKAGE_NAME
    (pkg / "sub").mkdir(parents=True)
    for f in ("__init__.py", "low.py", "high.py", "other.py", "sub/__init__.py", "sub/leaf.py"):
        (pkg / f).write_text("")
    (pkg / "low.py").write_text(
        "def f():\n    from .high import thing\n    from .sub import leaf\n    return thing\n"
        "LAZY = 'airship_casadi.other:name'\nDOC = 'airship_casadi'\n"
    )
    modules = {module_name(p, tmp_path) for p in pkg.rglob("*.py")}
    found = imports_of(pkg / "low.py", tmp_path, modules)
    assert found == {"airship_casadi.high", "airship_casadi.sub.leaf", "airship_casadi.other"}
    # an import for type checkers only counts for the layers, not for the cycles
    (pkg / "other.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .high import thing\n"
    )
    assert imports_of(pkg / "other.py", tmp_path, modules) == {"airship_casadi.high"}
    assert imports_of(pkg / "other.py", tmp_path, modules, strings=False) == set()


PLANTED_TABLE = """
| layer | module | holds | may import |
|---|---|---|---|
| 0 | `base` | the base | — |
| 1 | `mid` | above the base | base |
| 2 | `top` | above both | layers 0–1 |
| 3 | `cases.*` | the cases | layers 0–2 |
| 4 | `lib.*` | a library above the cases | layers 0–3 |
| 4 | `gone` | a module that no longer exists | — |
| 4 | `lib.*` | listed twice | layers 0–3 |
| 5 | `cli.*` | the command line | layers 0–4, cases.* |
| 6 | `airship_casadi` | the top | everything |
"""


@pytest.fixture
def planted(tmp_path) -> Tree:
    files = {
        "__init__.py": "",
        "base.py": "LAZY = 'airship_casadi.mid:y'\n",  # by path: upward, not a cycle
        "mid.py": "from .base import x\n\ndef f():\n    from . import top\n",  # top: upward
        "top.py": "from .mid import y\n",
        "cases/__init__.py": "",
        "cases/c.py": "from ..top import y\n",
        "lib/__init__.py": "",
        "lib/a.py": "from ..cases.c import z\n",  # allowed by the table, not by the cases rule
        "lib/b.py": "from .a import z\nLAZY = 'airship_casadi.lib.c:C'\n",  # own package
        "lib/c.py": "from .b import z\n",  # b names c by path only: no cycle
        "cli/__init__.py": "from ..cases import c\nfrom ..lib import b\n",
        "new.py": "from .mid import y\n",  # no row
        "newpkg/__init__.py": "from .leaf import z\n",  # a package without a row
        "newpkg/leaf.py": "from ..top import y\nfrom ..cases import c\n",
    }
    for name, text in files.items():
        path = tmp_path / PACKAGE_NAME / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return Tree(tmp_path, PLANTED_TABLE)


def test_the_checks_find_planted_violations(planted):
    assert modules_without_row(planted) == [
        "`airship_casadi.new` has no row in docs/architecture.md; add one, e.g.  "
        "| 1 | `new` | <what it holds> | mid |",
        "`airship_casadi.newpkg.*` has no row in docs/architecture.md; add one, e.g.  "
        "| 3 | `newpkg.*` | <what it holds> | cases.*, top |",
    ]
    stale = rows_without_module(planted)
    assert len(stale) == 2 and "`airship_casadi.gone` names no module" in stale[0]
    assert "line 10: `airship_casadi.lib.*` has a row already (line 8)" in stale[1]
    assert imports_not_allowed(planted) == [
        "airship_casadi.base imports airship_casadi.mid: its row `airship_casadi.base` (line 4) "
        "may import only '—'",
        "airship_casadi.mid imports airship_casadi.top: its row `airship_casadi.mid` (line 5) "
        "may import only 'base'",
    ]
    assert upward_imports(planted) == [
        "airship_casadi.base (layer 0) imports airship_casadi.mid (layer 1)",
        "airship_casadi.mid (layer 1) imports airship_casadi.top (layer 2)",
    ]
    assert imports_of_cases(planted) == [
        "airship_casadi.lib.a imports airship_casadi.cases.c",
        "airship_casadi.newpkg.leaf imports airship_casadi.cases.c",
    ]
    (cycle,) = import_cycles(planted)
    assert set(cycle.split(" -> ")) == {"airship_casadi.mid", "airship_casadi.top"}
    assert cells_out_of_grammar(planted) == []


def test_the_grammar_rejects_bad_cells_and_upward_allowances(tmp_path):
    (tmp_path / PACKAGE_NAME).mkdir()
    for f in ("__init__.py", "a.py", "b.py", "c.py"):
        (tmp_path / PACKAGE_NAME / f).write_text("")
    table = (
        "| 0 | `a` | | layers 0–1 |\n"  # allows the layer above
        "| 0 | `b` | | c |\n"  # allows a module above
        "| 1 | `c` | | anything at all |\n"  # not the grammar
        "| 2 | `airship_casadi` | | a, nosuch |\n"  # not a module
    )
    problems = cells_out_of_grammar(Tree(tmp_path, table))
    assert len(problems) == 4, problems
    assert "(`airship_casadi.a`, layer 0) may import layer 1, above it" in problems[0]
    assert "(`airship_casadi.b`, layer 0) may import `airship_casadi.c` (layer 1)" in problems[1]
    assert "(`airship_casadi.c`): 'anything at all' is not 'layer k'" in problems[2]
    assert "may import `airship_casadi.nosuch`, not a module" in problems[3]
    assert parse_may_import("layers 0–3, layer 5, ocp.*, `model`") == Allowed(
        ranges=((0, 3), (5, 5)), names=("airship_casadi.ocp.*", "airship_casadi.model")
    )
    assert parse_may_import("—") == Allowed()
    assert parse_may_import("everything") == Allowed(everything=True)
    with pytest.raises(TableError, match="empty layer range"):
        parse_may_import("layers 3–1")
