"""The package's source read as syntax trees once per test process: the scans of the package
tests (layers, errors, layout, public API) walk the same ~150 modules, and parsing them is most
of what those tests cost. A tree is keyed by its source text, so an edited file is parsed anew;
the trees are shared read-only (the scans walk them, none changes them)."""

from __future__ import annotations

import ast
import functools
from pathlib import Path


@functools.cache
def parse(source: str) -> ast.Module:
    """``ast.parse(source)``, parsed once per distinct text in this process."""
    return ast.parse(source)


def parse_file(path: Path) -> ast.Module:
    """The syntax tree of the file ``path`` as it is now (see :func:`parse`)."""
    return parse(path.read_text())


_WALKED: dict[int, tuple[ast.AST, tuple[ast.AST, ...]]] = {}


def walk(tree: ast.AST) -> tuple[ast.AST, ...]:
    """Every node of ``tree`` in :func:`ast.walk`'s order, listed once per tree in this process
    (walking is the other half of the scans' cost; the trees of :func:`parse` are shared)."""
    entry = _WALKED.get(id(tree))
    if entry is None or entry[0] is not tree:
        entry = _WALKED[id(tree)] = (tree, tuple(ast.walk(tree)))
    return entry[1]
