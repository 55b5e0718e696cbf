"""Execute notebooks/06_atmosphere.ipynb (outputs are stored cleared)."""

from __future__ import annotations

from notebooks import MARKS, execute

pytestmark = MARKS


def test_notebook_runs(monkeypatch, tmp_path):
    run = execute("06_atmosphere.ipynb", monkeypatch, tmp_path, timeout=300)
    assert "11000 m: T =  216.77 K" in run.text  # geometric 11 km, above the tropopause's 11019
    assert "buoyancy deficit at   1000 m:  18.47 N" in run.text
    assert "1000 m: 101 trims, full tank: theta =   7.83 deg, path =   5.86 deg" in run.text
    assert "partial: True" in run.text and "left the atmosphere's range" in run.text
    assert run.images == 2
