"""Studies on local processes: the table does not depend on the executor, the chunking, a lost
worker or an interruption; rows are kept as they finish and resuming runs only what is missing."""

from __future__ import annotations

import csv
import json
import os
import signal
from pathlib import Path

import pytest
from study_map import MAP, N

from airship_casadi.errors import InputError
from airship_casadi.outputs import read_manifest
from airship_casadi.studies import Field, Job, read_table, register_job, run_study
from airship_casadi.studies.jobs import JOBS
from airship_casadi.studies.table import journal_folder


@pytest.fixture(scope="module")
def reference(map_reference) -> Path:
    """The map run in this process (no pool), default chunks (the session's)."""
    return map_reference


def table_bytes(out: Path) -> bytes:
    return (out / "table.csv").read_bytes()


def timings(out: Path) -> list[dict]:
    with (out / "timings.csv").open() as fh:
        return list(csv.DictReader(fh))


def test_the_reference_table_is_complete_and_tidy(reference):
    records = read_table(reference)
    assert [r["case"] for r in records] == list(range(N))
    assert list(records[0])[:5] == ["case", "tank.x", "fuel_fraction", "status", "error"]
    by_status = {s: [r for r in records if r["status"] == s] for s in ("ok", "failed")}
    assert len(by_status["ok"]) + len(by_status["failed"]) == N
    assert by_status["ok"] and by_status["failed"]  # failures are rows, never dropped
    assert all(r["error"].startswith("SolverError: no trim") for r in by_status["failed"])
    assert all(r["pitch_pendulum.damping"] is None for r in by_status["failed"])
    fwd = [r for r in by_status["ok"] if r["tank.x"] == 0.95]
    assert len(fwd) == 2 and all(0 < r["pitch_pendulum.damping"] < 1 for r in fwd)
    info = json.loads((reference / "study.json").read_text())
    assert info["counts"] == {
        "ok": len(by_status["ok"]),
        "failed": len(by_status["failed"]),
        "lost": 0,
    }
    assert info["columns"]["trim.theta"] == {"unit": "rad", "role": "output"}
    assert info["columns"]["tank.x"] == {"unit": "m", "role": "input"}
    assert set(read_manifest(reference)["files"]) >= {"table.csv", "timings.csv", "study.png"}
    assert not journal_folder(reference).exists()


def test_parquet_holds_the_same_table(reference):
    pq = pytest.importorskip("pyarrow.parquet")
    table = pq.read_table(reference / "table.parquet")
    assert table.to_pylist() == read_table(reference)
    assert json.loads(table.schema.metadata[b"units"])["pitch_pendulum.frequency"] == "rad/s"


def test_processes_and_chunking_do_not_change_the_table(reference, tmp_path, no_figure):
    result = run_study(MAP, tmp_path / "map", workers=2, chunk_size=1, progress=False)
    assert table_bytes(tmp_path / "map") == table_bytes(reference)
    assert len({t["worker"] for t in timings(tmp_path / "map")}) == 2
    assert result.counts == json.loads((reference / "study.json").read_text())["counts"]


def test_a_killed_worker_gets_its_cases_rerun(reference, tmp_path, no_figure):
    killed: list[int] = []

    def kill_first_worker(row):
        if not killed:
            killed.append(int(row["worker"].rsplit(":", 1)[1]))
            assert killed[0] != os.getpid()
            os.kill(killed[0], signal.SIGKILL)

    out = tmp_path / "map"
    result = run_study(MAP, out, workers=2, chunk_size=1, progress=False, on_row=kill_first_worker)
    assert killed and result.complete and result.ran == N
    assert table_bytes(out) == table_bytes(reference)
    later = [t for t in timings(out) if int(t["worker"].rsplit(":", 1)[1]) != killed[0]]
    assert len(later) < N  # the killed worker did run some cases, the new ones the rest


def test_interrupt_then_resume_runs_each_case_once(reference, tmp_path, capsys, no_figure):
    out = tmp_path / "map"

    def interrupt_after_five(row, seen=[]):  # noqa: B006 - counts rows across calls
        seen.append(row["case"])
        if len(seen) == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(MAP, out, workers=2, chunk_size=1, progress=False, on_row=interrupt_after_five)
    journal = journal_folder(out) / "journal.jsonl"
    assert f" of {N} cases kept in " in capsys.readouterr().err and not out.exists()
    kept = [json.loads(line) for line in journal.read_text().splitlines() if '"case"' in line]
    assert len(kept) >= 5
    with journal.open("a") as fh:  # the line a kill cut short is dropped on resume
        fh.write(f'{{"case": {N - 1}, "status": "o')
    with pytest.raises(InputError, match="holds the rows of an interrupted study"):
        run_study(MAP, out, workers=2, progress=False)
    other = {**MAP, "grid": {**MAP["grid"], "fuel_fraction": [1.0]}}
    with pytest.raises(InputError, match="holds the rows of a different study"):
        run_study(other, out, resume=True, workers=2, progress=False)
    result = run_study(MAP, out, resume=True, workers=2, progress=False)
    assert result.ran == N - len(kept)
    rows = timings(out)
    assert sorted(int(t["case"]) for t in rows) == list(range(N))  # each case exactly once
    assert sum(t["session"] == "1" for t in rows) == len(kept)
    assert sum(t["session"] == "2" for t in rows) == N - len(kept)
    assert table_bytes(out) == table_bytes(reference)
    assert not journal_folder(out).exists()
    again = run_study(MAP, out, resume=True, progress=False)
    assert again.ran == 0 and again.records == read_table(reference)


class FlakyJob(Job):
    """A job whose worker process dies on case x == 2 while the file ``settings["marker"]``
    exists."""

    name = "test_flaky"
    fields = {"x": Field("x", float)}  # noqa: RUF012

    def settings(self, table, where, params):
        return dict(table)

    def run(self, prepared, settings, values):
        if values["x"] == 2.0 and os.path.exists(settings["marker"]):
            os._exit(1)
        return {"y": 2 * values["x"]}


def test_a_case_that_kills_its_worker_every_time_is_lost_and_resumable(tmp_path):
    register_job(FlakyJob())
    try:
        marker = tmp_path / "crash"
        marker.write_text("")
        spec = {
            "job": "test_flaky",
            "test_flaky": {"marker": str(marker)},
            "grid": {"x": [0, 1, 2, 3, 4, 5]},
        }
        out = tmp_path / "flaky"
        result = run_study(spec, out, workers=2, chunk_size=1, progress=False)
        assert result.counts == {"ok": 5, "failed": 0, "lost": 1} and not result.complete
        lost = read_table(out)[2]
        assert lost["status"] == "lost" and "died 3 times" in lost["error"]
        assert journal_folder(out).exists()  # kept, so that the lost case can be run again
        marker.unlink()
        again = run_study(spec, out, resume=True, workers=2, progress=False)
        assert again.ran == 1 and again.complete
        assert [r["y"] for r in read_table(out)] == [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
    finally:
        JOBS.unregister("test_flaky")
