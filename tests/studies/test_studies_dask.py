"""Studies on a Dask cluster (``distributed.LocalCluster``, 2 worker processes): the same table
as on local processes, also when a worker is killed mid-study. Skipped without the dask extra."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")

from study_map import MAP, N
from test_studies_local import table_bytes

from airship_casadi.errors import AirshipError
from airship_casadi.studies import run_study, study_executor
from airship_casadi.studies.table import journal_folder


@pytest.fixture(scope="module")
def cluster():
    """One local Dask cluster of 2 worker processes for this module's tests (a test about
    starting a cluster starts its own). Module-scoped, not session-scoped: the cluster's threads
    must be gone before the tests of local pools, whose workers are forked (a fork taken while
    another thread holds a lock deadlocks the child). It serves its dashboard: the only cluster of
    the module, it is also the one whose dashboard is checked (the default's switch is checked
    without starting another)."""
    with study_executor(local_cluster=2, dashboard=True) as ex:
        yield ex


@pytest.fixture(scope="module")
def local_table(map_reference) -> bytes:
    """The table of the map on local processes (the session's reference)."""
    return table_bytes(map_reference)


def test_a_dask_cluster_gives_the_table_of_local_processes(
    cluster, local_table, tmp_path, no_figure
):
    assert cluster.workers == 2 and "local Dask cluster of 2" in cluster.description
    result = run_study(
        MAP, tmp_path / "map", executor=cluster.executor, workers=cluster.workers, progress=False
    )
    assert result.ran == N and result.complete
    assert table_bytes(tmp_path / "map") == local_table


def test_a_killed_dask_worker_gets_its_cases_rerun(cluster, local_table, tmp_path, no_figure):
    killed: list[int] = []

    def kill_first_worker(row):
        if not killed:
            killed.append(int(row["worker"].rsplit(":", 1)[1]))
            assert killed[0] != os.getpid()
            os.kill(killed[0], signal.SIGKILL)

    result = run_study(
        MAP,
        tmp_path / "map",
        executor=cluster.executor,
        workers=cluster.workers,
        chunk_size=1,
        progress=False,
        on_row=kill_first_worker,
    )
    assert killed and result.complete and result.ran == N
    assert table_bytes(tmp_path / "map") == local_table


def _start(args: list[str], env: dict) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", *args], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )


@pytest.mark.slow
def test_a_scheduler_killed_mid_study_stops_it_resumably(tmp_path):
    """The scheduler dies after the first row: the study stops saying so, the finished rows
    stay in the journal (none counted as failed or lost), and ``resume`` completes it."""
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    info = tmp_path / "scheduler.json"
    scheduler = _start(
        [
            "distributed.cli.dask_scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--dashboard-address",
            "127.0.0.1:0",
            "--scheduler-file",
            str(info),
        ],
        env,
    )
    procs = [scheduler]
    try:
        deadline = time.monotonic() + 60
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(info.read_text())["address"]
        procs.append(
            _start(
                [
                    "distributed.cli.dask_worker",
                    address,
                    "--nworkers",
                    "1",
                    "--nthreads",
                    "1",
                    "--host",
                    "127.0.0.1",
                ],
                env,
            )
        )
        out = tmp_path / "map"

        def kill_scheduler(row):
            if scheduler.poll() is None:
                scheduler.kill()
                scheduler.wait(10)

        t0 = time.monotonic()
        with (
            study_executor(scheduler=address, connect_timeout=20.0) as ex,
            pytest.raises(AirshipError) as exc,
        ):
            run_study(
                MAP,
                out,
                executor=ex.executor,
                workers=ex.workers,
                chunk_size=1,
                progress=False,
                on_row=kill_scheduler,
            )
        assert time.monotonic() - t0 < 120
        text = str(exc.value)
        assert "its Dask scheduler stopped or cannot be reached" in text, text
        assert f"of {N} cases kept in {journal_folder(out)}; resume" in text
        rows = [
            json.loads(x) for x in (journal_folder(out) / "journal.jsonl").read_text().splitlines()
        ]
        cases = [r for r in rows if "case" in r]
        assert cases and all(
            r["status"] != "lost" and "Cancelled" not in (r["error"] or "") for r in cases
        )
    finally:
        for p in reversed(procs):
            p.kill()
            p.wait(30)
    result = run_study(MAP, out, resume=True, workers=2, progress=False)
    assert result.complete and result.ran == N - len(cases)


def test_a_local_cluster_keeps_off_the_dashboard_port_and_the_network(cluster):
    client = cluster.executor._client  # started as study_executor(local_cluster=2, dashboard=True)
    info = client.scheduler_info()
    assert client.scheduler.address.startswith("tcp://127.0.0.1:")
    port = info["services"]["dashboard"]
    assert port != 8787  # on a random port, on the loopback interface
    assert f"dashboard http://127.0.0.1:{port}/" in cluster.description


class _Started(Exception):
    """Raised by the spy of :func:`test_the_dashboard_is_off_unless_asked` once it has seen the
    cluster's arguments: no second cluster is started for them."""


def test_the_dashboard_is_off_unless_asked(monkeypatch):
    import distributed

    seen = []

    def spy(**kwargs):
        seen.append(kwargs)
        raise _Started

    monkeypatch.setattr(distributed, "LocalCluster", spy)
    for asked in ({}, {"dashboard": True}):
        with pytest.raises(_Started), study_executor(local_cluster=1, **asked):
            pass
    assert [k["scheduler_kwargs"] for k in seen] == [{"dashboard": False}, {"dashboard": True}]
    assert {k["dashboard_address"] for k in seen} == {"127.0.0.1:0"}
    assert {k["host"] for k in seen} == {"127.0.0.1"}
