"""Execute notebooks/07_identification.ipynb (outputs are stored cleared)."""

from __future__ import annotations

import re

from notebooks import MARKS, execute

pytestmark = MARKS


def test_notebook_runs(monkeypatch, tmp_path):
    run = execute("07_identification.ipynb", monkeypatch, tmp_path, timeout=300)
    assert run.images == 2  # the replay, the profile
    assert "| CM4 |" in run.text and "converged" in run.text
    assert "# Identifiability" in run.text
    # the hidden truths of the rudder and elevator moments lie inside their 95% intervals
    for name in ("CM4", "CN4"):
        assert re.search(rf"^{name}: truth .* inside$", run.text, re.M), name
