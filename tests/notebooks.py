"""Running the project's notebooks in the tests: one helper for every notebook test."""

from __future__ import annotations

import os
from pathlib import Path
from typing import NamedTuple

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


class Executed(NamedTuple):
    """An executed notebook: its text output and its number of PNG images."""

    text: str
    images: int


def execute(name: str, monkeypatch, workdir: Path, timeout: int = 300, **env: str) -> Executed:
    """Execute ``notebooks/<name>`` in ``workdir`` with the project on the path, the Agg backend
    and the environment ``env``."""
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
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    text = "\n".join(o.get("text", "") for o in outputs)
    images = sum("image/png" in o.get("data", {}) for o in outputs)
    return Executed(text, images)
