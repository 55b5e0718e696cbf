"""Execute notebooks/09_missions.ipynb (outputs are stored cleared)."""

from __future__ import annotations

import re

from notebooks import MARKS, execute

pytestmark = MARKS


def test_notebook_runs(monkeypatch, tmp_path):
    run = execute("09_missions.ipynb", monkeypatch, tmp_path, timeout=300)
    assert "level-cruise    : start at 1000.0 m, 20.00 m/s, air density 1.1117" in run.text
    diffs = re.findall(r"replay: largest state difference (\S+)", run.text)
    assert len(diffs) == 3 and all(float(d) == 0.0 for d in diffs)
    assert "Solve_Succeeded" in run.text and "plan replayed: max altitude error" in run.text
    assert re.search(r"turbulence-5-altitude\s+fixed-lqr\s+runs 20 +steady", run.text)  # complete
    assert run.images >= 1
