"""Studies on a Dask cluster (``distributed.LocalCluster``, 2 worker processes): the same table
as on local processes, also when a worker is killed mid-study. Skipped without the dask extra."""

from __future__ import annotations

import os
import signal

import pytest

pytest.importorskip("distributed")

from test_studies_local import MAP, N, table_bytes

from airship_casadi.studies import run_study, study_executor


@pytest.fixture(scope="module")
def cluster():
    with study_executor(local_cluster=2) as ex:
        yield ex


@pytest.fixture(scope="module")
def local_table(tmp_path_factory) -> bytes:
    out = tmp_path_factory.mktemp("local") / "map"
    run_study(MAP, out, workers=2, progress=False)
    return table_bytes(out)


def test_a_dask_cluster_gives_the_table_of_local_processes(cluster, local_table, tmp_path):
    assert cluster.workers == 2 and "local Dask cluster of 2" in cluster.description
    result = run_study(
        MAP, tmp_path / "map", executor=cluster.executor, workers=cluster.workers, progress=False
    )
    assert result.ran == N and result.complete
    assert table_bytes(tmp_path / "map") == local_table


def test_a_killed_dask_worker_gets_its_cases_rerun(cluster, local_table, tmp_path):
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
