"""Resuming a study: linear in the cases, and a journal or table edited by hand is refused with
the file and the line, never taken as it is."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import pytest

from airship_casadi.errors import InputError
from airship_casadi.studies import Field, Job, register_job, run_study
from airship_casadi.studies.jobs import JOBS
from airship_casadi.studies.table import journal_folder


class Square(Job):
    """A case costs nothing: y = x**2 (for the bookkeeping of many cases)."""

    name = "test_square"
    fields = {"x": Field("x", float)}  # noqa: RUF012
    outputs = ("y",)

    def run(self, prepared, settings, values):
        return {"y": values["x"] ** 2}


@pytest.fixture(autouse=True)
def square_job():
    register_job(Square())
    yield
    JOBS.unregister("test_square")


def spec(n: int) -> dict:
    return {"job": "test_square", "grid": {"x": {"start": 0, "stop": n - 1, "num": n}}}


def interrupted_study(tmp_path: Path, n: int, stop_after: int) -> Path:
    out = tmp_path / "sq"

    def stop(row, seen=[]):  # noqa: B006 - counts rows across calls
        seen.append(row)
        if len(seen) == stop_after:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(spec(n), out, workers=1, chunk_size=1, progress=False, on_row=stop)
    return out


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda rows: rows + ["[1, 2]"],
            r"journal\.jsonl:\d+: a journal line is a table, got list",
        ),
        (lambda rows: rows + ["{nope"], r"journal\.jsonl:\d+: not a journal line \(not JSON\)"),
        (
            lambda rows: [*rows[:-1], rows[-1].replace('"case": 2', '"case": 999')],
            r"journal\.jsonl:\d+: case 999 is not a case of this study \(0 to 9\)",
        ),
        (
            lambda rows: [*rows[:-1], rows[-1].replace('"status": "ok"', '"status": "great"')],
            r"journal\.jsonl:\d+: status must be one of",
        ),
        (
            lambda rows: [*rows[:-1], rows[-1].replace('"outputs"', '"outputz"')],
            r"journal\.jsonl:\d+: 'outputs' is missing",
        ),
        (
            lambda rows: [*rows[:-1], rows[-1].replace('"case": 2', '"case": "2"')],
            r"journal\.jsonl:\d+: 'case' must be a int, got '2'",
        ),
        (lambda rows: rows + ['{"session": "x"}'], r"journal\.jsonl:\d+: neither a row"),
        (lambda rows: ["[]", *rows[1:]], r"is not a study journal"),
    ],
)
def test_an_edited_journal_is_refused_naming_its_line(tmp_path, edit, message):
    out = interrupted_study(tmp_path, 10, 3)
    journal = journal_folder(out) / "journal.jsonl"
    journal.write_text("\n".join(edit(journal.read_text().splitlines())) + "\n")
    with pytest.raises(InputError) as exc:
        run_study(spec(10), out, resume=True, workers=1, progress=False)
    text = str(exc.value)
    assert "\n" not in text and re.search(message, text), text


def test_an_edited_table_is_not_returned_as_the_study(tmp_path):
    out = tmp_path / "sq"
    run_study(spec(5), out, workers=1, progress=False)
    assert run_study(spec(5), out, resume=True, progress=False).ran == 0  # the intact table
    table = out / "table.csv"
    table.write_text(table.read_text().replace("16.0", "17.0"))
    with pytest.raises(InputError, match=r"table\.csv' does not match MANIFEST\.json"):
        run_study(spec(5), out, resume=True, workers=1, progress=False)
    table.write_text("case,x\n0,1,2\n")
    from airship_casadi.studies import read_table

    with pytest.raises(InputError, match=r"table\.csv:2: 3 cells where the header has 2"):
        read_table(out)


def test_resuming_many_cases_gives_its_first_row_in_seconds(tmp_path):
    n = 30_000  # enough to tell linear (a second) from quadratic (many minutes)
    out = tmp_path / "sq"
    folder = journal_folder(out)
    run = interrupted_study(tmp_path, n, 2)  # writes the journal's header for this spec
    assert run == out
    journal = folder / "journal.jsonl"
    lines = journal.read_text().splitlines()
    rows = [  # half the cases done, as a long interrupted run leaves them
        json.dumps(
            {
                "case": i,
                "status": "ok",
                "error": None,
                "outputs": {"y": float(i * i)},
                "seconds": 0.0,
                "worker": "w",
                "session": 1,
            }
        )
        for i in range(2, n, 2)
    ]
    journal.write_text("\n".join([*lines, *rows]) + "\n")
    first: list[float] = []
    t0 = time.perf_counter()

    def on_row(row):
        if not first:
            first.append(time.perf_counter() - t0)
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(spec(n), out, resume=True, workers=1, progress=False, on_row=on_row)
    print(f"resume of {n} cases: first row after {first[0]:.2f} s")
    assert first and first[0] < 60.0, first  # 1 s on an idle machine; quadratic: many minutes


def test_an_executor_gets_a_bounded_window_of_tasks(tmp_path):
    """On an executor (a Dask cluster's), tasks are submitted a few per worker ahead of the
    rows, not all at once: rows come from the start, the scheduler holds a window."""
    from concurrent.futures import ThreadPoolExecutor

    from airship_casadi.studies.run import IN_FLIGHT_PER_WORKER

    class Counting(ThreadPoolExecutor):
        submitted = 0

        def submit(self, *args, **kwargs):
            Counting.submitted += 1
            return super().submit(*args, **kwargs)

    at_rows: list[int] = []
    with Counting(2) as pool:
        result = run_study(
            spec(200),
            tmp_path / "sq",
            executor=pool,
            workers=2,
            chunk_size=1,
            progress=False,
            on_row=lambda row: at_rows.append(Counting.submitted - len(at_rows)),
        )
    assert result.complete and Counting.submitted == 200
    assert max(at_rows) <= IN_FLIGHT_PER_WORKER * 2  # never more in flight than the window
