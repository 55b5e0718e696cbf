"""Fixtures of the study tests: the small stability map's reference table, run once per session
(the local-process and the Dask tests compare their tables with it) and a
switch that leaves out the map's figure where a test compares tables only."""

from __future__ import annotations

from pathlib import Path

import pytest
from study_map import MAP, N

from airship_casadi.studies import run_study


@pytest.fixture(scope="session")
def map_reference(tmp_path_factory) -> Path:
    """The map run in this process (no pool), default chunks, with its figure."""
    out = tmp_path_factory.mktemp("ref") / "map"
    result = run_study(MAP, out, workers=1, progress=False)
    assert result.ran == N and result.complete
    return out


@pytest.fixture
def no_figure(monkeypatch):
    """Studies of this test complete without drawing ``study.png`` (a second of Matplotlib per
    study; the figure is checked with the reference map and by the plotting tests)."""
    from airship_casadi.studies import run

    monkeypatch.setattr(run, "_plot", lambda *args, **kwargs: None)
