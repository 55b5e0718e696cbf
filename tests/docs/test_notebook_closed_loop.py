"""Execute notebooks/04_closed_loop.ipynb (outputs are stored cleared)."""

from __future__ import annotations

from notebooks import MARKS, ROOT, execute

pytestmark = MARKS


def test_notebook_runs(monkeypatch):
    run = execute("04_closed_loop.ipynb", monkeypatch, ROOT, timeout=180)
    assert "start: pitch 15.87 deg, airspeed 20.34 m/s" in run.text
    assert (
        "21 points" in run.text
        and "within band: True" in run.text
        and "within band: False" in run.text
    )
    assert "150 samples logged" in run.text
    assert run.text.count("(21, 2, 7)") == 3
