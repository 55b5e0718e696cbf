"""Running the project's notebooks in the tests: one helper for every notebook test.

The documentation's build executes every notebook (``docs/conf.py``) and keeps each executed copy
(myst-nb writes it to ``jupyter_execute/notebooks/`` beside the HTML folder). Where that folder is
given in :data:`SHARED_ENV` (``.ci/run`` builds the docs first, then runs the tests), the tests
check the numbers of that very execution, after checking it ran every code cell of the notebook
as it is now; the notebooks are then executed once, not twice, and the tests are instant. Without
it, a test executes its notebook itself (seconds to a minute each): the notebook tests are then
``slow`` (``python -m pytest -m slow`` runs them).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import NamedTuple

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
#: The folder of the notebooks the documentation's build executed (``.ci/run`` sets it).
SHARED_ENV = "AIRSHIP_CASADI_EXECUTED_NOTEBOOKS"
#: The marks of a test that executes a notebook: ``slow`` unless the docs' executions are given.
MARKS = [pytest.mark.notebook] + ([] if os.environ.get(SHARED_ENV) else [pytest.mark.slow])


def notebook_test(test):
    """``test`` (one that executes a notebook) with :data:`MARKS`."""
    for mark in MARKS:
        test = mark(test)
    return test


class Executed(NamedTuple):
    """An executed notebook: its text output, its number of PNG images, and whether it ran in
    this test (its files are then in the test's working directory) or in the docs' build."""

    text: str
    images: int
    here: bool


def execute(name: str, monkeypatch, workdir: Path, timeout: int = 300, **env: str) -> Executed:
    """``notebooks/<name>`` executed: the docs' execution if :data:`SHARED_ENV` is set, else
    executed here in ``workdir`` with the project on the path, the Agg backend and the
    environment ``env``."""
    shared = os.environ.get(SHARED_ENV)
    if shared:
        return _shared(Path(shared) / name)
    from nbclient import NotebookClient

    monkeypatch.setenv(
        "PYTHONPATH", os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
    )
    monkeypatch.setenv("MPLBACKEND", "Agg")
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    nb = nbformat.read(ROOT / "notebooks" / name, as_version=4)
    NotebookClient(
        nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(workdir)}}
    ).execute()
    return _outputs(nb, here=True)


def _code(nb) -> list:
    return [c for c in nb.cells if c.cell_type == "code"]


def _shared(path: Path) -> Executed:
    """The docs' execution of the notebook ``path.name``, checked to be of its current code and
    complete."""
    assert path.is_file(), f"{SHARED_ENV} is set, but the docs' build left no {path}"
    executed = nbformat.read(path, as_version=4)
    current = nbformat.read(ROOT / "notebooks" / path.name, as_version=4)
    assert [c.source for c in _code(executed)] == [c.source for c in _code(current)], (
        f"{path} was executed from another version of notebooks/{path.name}"
    )
    assert all(c.execution_count is not None for c in _code(executed)), f"{path}: cells not run"
    return _outputs(executed, here=False)


def _outputs(nb, here: bool) -> Executed:
    outputs = [o for c in _code(nb) for o in c.outputs]
    text = "\n".join(o.get("text", "") for o in outputs)
    images = sum("image/png" in o.get("data", {}) for o in outputs)
    return Executed(text, images, here)
