"""Execute notebooks/08_output_feedback.ipynb (outputs are stored cleared)."""

from __future__ import annotations

import re

from notebooks import MARKS, execute

pytestmark = MARKS


def test_notebook_runs(monkeypatch, tmp_path):
    run = execute("08_output_feedback.ipynb", monkeypatch, tmp_path, timeout=300)
    assert run.images == 2  # the estimates, the NEES
    assert re.search(r"EKF, gauge failed *: max \|pitch error\|", run.text)
    assert "partial: True" not in run.text
    assert re.search(r"fuel estimate after 30 s: .* inside 3 sigma", run.text)
    gap = float(re.search(r"largest state difference (\S+)", run.text).group(1))
    assert gap < 1e-6
