"""Execute notebooks/02_trim_and_linearisation.ipynb (outputs are stored cleared)."""

from __future__ import annotations

from notebooks import MARKS, ROOT, execute

pytestmark = MARKS


def test_notebook_runs(monkeypatch):
    run = execute("02_trim_and_linearisation.ipynb", monkeypatch, ROOT, timeout=120)
    assert "theta =  15.87 deg" in run.text and "theta =  28.41 deg" in run.text
    assert "21 trims" in run.text and "delta_e would need" in run.text
    assert (
        "roll pendulum" in run.text
        and "1000 A/B/E triples" in run.text
        and "fuel fraction 1.000 -> 0.500" in run.text
    )
