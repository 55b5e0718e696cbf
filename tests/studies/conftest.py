"""Fixtures of the study tests: the small stability map's reference table, run once per session
(the local-process and the Dask tests compare their tables with it), one local Dask cluster, and
a switch that leaves out the map's figure where a test compares tables only."""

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


@pytest.fixture(scope="session")
def dask_cluster():
    """One local Dask cluster of 2 worker processes for the session's tests that need one
    (skipped without the dask extra); a test about starting a cluster starts its own."""
    pytest.importorskip("distributed")
    from airship_casadi.studies import study_executor

    with study_executor(local_cluster=2) as ex:
        yield ex


@pytest.fixture
def no_figure(monkeypatch):
    """Studies of this test complete without drawing ``study.png`` (a second of Matplotlib per
    study; the figure is checked with the reference map and by the plotting tests)."""
    from airship_casadi.studies import run

    monkeypatch.setattr(run, "_plot", lambda *args, **kwargs: None)
