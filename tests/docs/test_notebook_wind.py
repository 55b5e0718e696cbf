"""Execute notebooks/05_wind_and_lateral.ipynb (outputs are stored cleared)."""

from __future__ import annotations

from notebooks import MARKS, execute

pytestmark = MARKS


def test_notebook_runs(monkeypatch, tmp_path):
    run = execute("05_wind_and_lateral.ipynb", monkeypatch, tmp_path, timeout=300)
    assert run.images == 5  # boundary layer, climb, engine out, asymmetric burn, crosswind gust
    assert "at    10 m: wind 5.00 m/s from the north" in run.text
    assert "InputError: not a steady state in this wind field" in run.text
    assert "boundary layer        : altitude at 120 s" in run.text
    assert "roll pendulum" in run.text and "port out: turn rate" in run.text
