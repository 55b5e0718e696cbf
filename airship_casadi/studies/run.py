"""Run a study: its cases in chunks on an executor, rows journaled as they finish, one table.

:func:`run_study` takes a spec (a :class:`~airship_casadi.studies.spec.StudySpec`, a dict or a
TOML file) and an output folder ``DIR``:

1. The cases are grouped by airship (cases that differ only in job fields share one set-up in a
   worker) and cut into chunks, a few per worker, so that the per-task cost of a cluster is
   shared by several cases.
2. The chunks run on the executor (:func:`~airship_casadi.parallel.run_unordered`: local
   processes by default, or a Dask cluster); each finished chunk's rows go to the journal
   ``DIR.partial`` at once (:mod:`.table`), and the progress bar (done, failed, remaining, rate,
   ETA) is redrawn on stderr.
3. When every case has a row, ``DIR`` is written as one
   :class:`~airship_casadi.outputs.OutputFolder` (replaced as a whole, manifest last):
   ``table.csv``, ``table.parquet`` (with pyarrow), ``timings.csv``, ``study.json`` (the spec
   with its defaults, the fingerprint, the counts and every column's unit) and, for a two-axis
   study, ``study.png``. The journal is then removed — unless some case was lost with its
   workers, so that ``resume`` can run it again.

Interrupted (Ctrl-C, a killed process), the journal keeps every finished row; ``resume=True``
(``--resume``) runs only the cases without one — found in one pass over a set of the cases done,
after every journal line was checked (a bad one is an :class:`~airship_casadi.errors.InputError`
naming the file and line); a complete study already in ``DIR`` is checked against its manifest
before it is returned. An executor that goes away (a Dask scheduler killed mid-study: its
running tasks are cancelled) stops the study with an
:class:`~airship_casadi.errors.AirshipError` saying so and how many cases were kept — those
cases are not counted as failed or lost, and a resume runs them. On a local pool, worker
processes started during the study and still running when it ends are stopped
(:func:`~airship_casadi.studies.executors.reap_children`). A worker lost mid-study costs
nothing but time: its cases are run again, and since no case depends on another (each starts
from its own initial guess) the table ends identical to a run without the fault.
"""

from __future__ import annotations

import functools
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import interrupts
from ..errors import AirshipError, InputError
from ..outputs import MANIFEST, OutputFolder, read_manifest, write_text
from ..parallel import ExecutorLike, Finished, ProgressBar, run_unordered
from .executors import children, local_pool, reap_children
from .jobs import Chunk, run_chunk
from .spec import RESERVED_COLUMNS, StudySpec
from .table import (
    STATUSES,
    Journal,
    journal_folder,
    read_table,
    table_columns,
    table_records,
    write_csv,
    write_parquet,
)

__all__ = [
    "StudyResult",
    "run_study",
    "chunk_cases",
    "CHUNKS_PER_WORKER",
    "MAX_CHUNK",
    "IN_FLIGHT_PER_WORKER",
]

#: Chunks per worker the automatic chunk size aims at (load balance vs per-task cost).
CHUNKS_PER_WORKER = 8
#: Largest automatic chunk (cases).
MAX_CHUNK = 50
#: Chunks submitted and not finished per worker on an executor (Dask): the rest wait, so that
#: rows arrive from the start and a large study does not sit in the scheduler's memory.
IN_FLIGHT_PER_WORKER = 4


@dataclass(frozen=True)
class StudyResult:
    """A finished study.

    Parameters
    ----------
    out : Path
        The output folder.
    spec : StudySpec
        The study.
    columns : list of str
        The table's columns.
    records : list of dict
        The table, one record per case.
    counts : dict
        Rows per status (``ok``, ``failed``, ``lost``).
    ran : int
        Cases run by this call (0 if the folder already held the complete study).
    """

    out: Path
    spec: StudySpec
    columns: list[str]
    records: list[dict]
    counts: dict[str, int]
    ran: int

    @property
    def complete(self) -> bool:
        """Whether every case has a result (none lost)."""
        return self.counts.get("lost", 0) == 0

    def column(self, name: str) -> list:
        """The values of the column ``name``, in case order."""
        if name not in self.columns:
            raise InputError(f"no column {name!r}; columns are {self.columns}")
        return [r.get(name) for r in self.records]


def chunk_cases(spec: StudySpec, todo: list[int], size: int) -> list[Chunk]:
    """The cases ``todo`` (numbers) of ``spec`` as chunks of at most ``size`` cases of one
    airship each, ordered by their first case.

    Parameters
    ----------
    spec : StudySpec
        The study.
    todo : list of int
        The cases to run.
    size : int
        Largest chunk (>= 1).

    Returns
    -------
    list of Chunk
    """
    cases = spec.cases()
    groups: dict[tuple, list[int]] = {}
    for i in todo:
        groups.setdefault(spec.context_key(cases[i]), []).append(i)
    chunks = []
    for key, members in groups.items():
        context = dict(key)
        for k in range(0, len(members), size):
            part = members[k : k + size]
            chunks.append(
                Chunk(
                    spec.job,
                    spec.settings,
                    spec.params,
                    spec.codegen,
                    context,
                    tuple(
                        (i, {n: v for n, v in cases[i].items() if n not in context}) for i in part
                    ),
                )
            )
    return sorted(chunks, key=lambda c: c.cases[0][0])


def _auto_chunk(n: int, workers: int) -> int:
    return max(1, min(MAX_CHUNK, math.ceil(n / (CHUNKS_PER_WORKER * workers))))


def _units(spec: StudySpec, columns: list[str]) -> dict[str, str]:
    fields = {a.name: a.field for a in spec.axes}
    return {
        c: fields[c].unit if c in fields else ("" if c in RESERVED_COLUMNS else spec.job.unit(c))
        for c in columns
    }


def _existing(spec: StudySpec, out: Path) -> StudyResult | None:
    """The complete study in ``out`` if it is this one, else None."""
    try:
        info = json.loads((out / "study.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(info, dict) or info.get("fingerprint") != spec.fingerprint:
        return None
    read_manifest(out)  # a table edited since it was written is not this study's
    counts = info.get("counts")
    if not (isinstance(counts, dict) and set(counts) == set(STATUSES)):
        raise InputError(f"{str(out / 'study.json')!r}: no counts of {list(STATUSES)}")
    if counts["lost"]:
        return None
    records = read_table(out)
    if [r.get("case") for r in records] != list(range(spec.n_cases)):
        raise InputError(
            f"{str(out / 'table.csv')!r} does not hold cases 0 to {spec.n_cases - 1} in order"
        )
    return StudyResult(out, spec, list(records[0]), records, counts, 0)


def run_study(
    spec: StudySpec | Mapping | str | Path,
    out: str | Path,
    *,
    executor: ExecutorLike = None,
    workers: int | None = None,
    resume: bool = False,
    chunk_size: int | None = None,
    progress: bool = True,
    on_row: Callable[[dict], Any] | None = None,
) -> StudyResult:
    """Run the study ``spec`` into the folder ``out`` (module docstring).

    Parameters
    ----------
    spec : StudySpec, dict, str or Path
        The study: a spec, its dict form, or a TOML file.
    out : str or Path
        The output folder (replaced as a whole when the study completes).
    executor : None, Executor or callable
        Where the chunks run (:func:`~airship_casadi.parallel.run_unordered`); None: local
        processes. :func:`~airship_casadi.studies.executors.study_executor` gives local, Dask
        and local-Dask executors.
    workers : int, optional
        Local processes (default every core; 1 = in this process); with an ``executor``, the
        number of workers it has (sizes the chunks only).
    resume : bool
        Continue the interrupted study whose journal is ``out`` + ``.partial``; if there is none
        and ``out`` already holds this complete study, nothing is run.
    chunk_size : int, optional
        Cases per task (default: about :data:`CHUNKS_PER_WORKER` chunks per worker, at most
        :data:`MAX_CHUNK` cases).
    progress : bool
        Draw the progress bar on stderr.
    on_row : callable, optional
        Called with every journal row (a dict) once it is written.

    Returns
    -------
    StudyResult

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "steady"
    >>> spec = {
    ...     "job": "modes",
    ...     "modes": {"controls": {"T_main": 20.0}},
    ...     "grid": {"fuel_fraction": [1.0, 0.0]},
    ... }
    >>> result = run_study(spec, out, workers=1, progress=False)
    >>> [round(t, 4) for t in result.column("trim.theta")]
    [0.2769, 0.6781]
    >>> sorted(p.name for p in out.iterdir() if p.suffix in (".csv", ".json"))
    ['MANIFEST.json', 'study.json', 'table.csv', 'timings.csv']
    """
    spec = StudySpec.of(spec)
    out = Path(out)
    if chunk_size is not None and (
        isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1
    ):
        raise InputError(f"chunk_size must be a positive integer, got {chunk_size!r}")
    _check_out(out)  # a target that cannot be the folder fails now, not after the cases
    n = spec.n_cases
    folder = journal_folder(out)
    if resume and not folder.exists():
        existing = _existing(spec, out)
        if existing is not None:
            return existing
    journal = Journal(folder, spec.fingerprint, resume, n)
    done = journal.done()  # once: a set, so that finding the rest is linear in the cases
    todo = [i for i in range(n) if i not in done]
    ran = 0
    before = children()
    try:
        size = chunk_size or _auto_chunk(len(todo), workers or os.cpu_count() or 1)
        chunks = chunk_cases(spec, todo, size)
        bar = ProgressBar(n, f"study {spec.job.name}", initial=n - len(todo)) if progress else None
        where, options = _where(executor, workers, len(chunks))
        for fin in _guarded(run_unordered(run_chunk, chunks, where, **options), n, folder):
            rows = _rows(fin, chunks[fin.index])
            journal.append(rows)
            ran += len(rows)
            if bar:
                bar.update(len(rows), failed=sum(r["status"] != "ok" for r in rows))
            for row in rows if on_row else ():
                on_row(row)
    except KeyboardInterrupt:
        with interrupts.deferred():  # not cut short by Ctrl-C again
            journal.close()
            print(f"study: {_kept(journal, n, folder)}", file=sys.stderr)
        raise
    except _ExecutorLost as lost:
        journal.close()
        raise AirshipError(f"{lost}; {_kept(journal, n, folder)}") from None
    except BaseException:
        journal.close()
        raise
    finally:
        if executor is None:  # a worker the pool lost track of is ended, not left behind
            reap_children(before)
    result = _write(spec, out, journal, ran)
    if result.complete:
        journal.remove()
    else:
        journal.close()
    return result


def _check_out(out: Path) -> None:
    """Refuse an output folder the study cannot (``/``, no name) or must not replace (a folder
    of other files: the study replaces its folder as a whole)."""
    resolved = out.resolve()
    if out.name in ("", ".", "..") or resolved == Path(resolved.anchor):
        raise InputError(
            f"output folder {str(out)!r}: name a folder of its own (e.g. runs/map), not "
            f"{str(resolved)!r}: the study replaces its folder as a whole"
        )
    OutputFolder(out)  # not a file
    if out.is_dir() and any(out.iterdir()) and not (out / MANIFEST).is_file():
        raise InputError(
            f"output folder {str(out)!r} holds files that are not an output set (no "
            f"{MANIFEST}); the study would replace them all: name a new folder, or empty it"
        )


def _where(executor: ExecutorLike, workers: int | None, n_chunks: int) -> tuple[Any, dict]:
    """The executor and options of :func:`run_unordered` for ``n_chunks`` tasks: local processes
    forked with Ctrl-C held back (:func:`~.executors.local_pool`), this process for one, or the
    given executor with :data:`IN_FLIGHT_PER_WORKER` tasks per worker in flight."""
    if executor is not None:
        return executor, {"max_pending": IN_FLIGHT_PER_WORKER * (workers or os.cpu_count() or 1)}
    n = min(workers or os.cpu_count() or 1, max(n_chunks, 1))
    if n == 1:
        return None, {"workers": 1}
    return functools.partial(local_pool, n), {"max_pending": 2 * n}


class _ExecutorLost(AirshipError):
    """The executor itself went away (a Dask scheduler killed or unreachable)."""


#: The errors of a task whose executor, not its worker, went away.
_EXECUTOR_GONE = ("CancelledError", "FutureCancelledError")


def _kept(journal: Journal, n: int, folder: Path) -> str:
    return (
        f"{len(journal.done())} of {n} cases kept in {folder}; resume (--resume, resume=True) "
        "runs the rest"
    )


def _guarded(finished: Iterator[Finished], n: int, folder: Path) -> Iterator[Finished]:
    """The outcomes of ``finished``; a task cancelled under it (its Dask scheduler is gone) or
    an executor that fails stops the study with :class:`_ExecutorLost` — its cases are not
    done, not failed, and a resume runs them."""
    while True:
        try:
            fin = next(finished)
        except StopIteration:
            return
        except Exception as exc:  # the executor broke (not a case: those are outcomes)
            finished.close()
            raise _ExecutorLost(f"the executor failed: {type(exc).__name__}: {exc}") from exc
        if fin.lost and (fin.error or "").split(":")[0] in _EXECUTOR_GONE:
            finished.close()
            raise _ExecutorLost(
                "the executor cancelled the running cases (its Dask scheduler stopped or "
                "cannot be reached)"
            )
        yield fin


def _rows(fin: Finished, chunk: Chunk) -> list[dict]:
    """The journal rows of a finished chunk: its cases' outcomes, or each case lost (or failed,
    if ``run_chunk`` itself raised) with the chunk's error."""
    if fin.error is None:
        return [
            {
                "case": o.index,
                "status": o.status,
                "error": o.error,
                "outputs": o.outputs,
                "seconds": o.seconds,
                "worker": o.worker,
            }
            for o in fin.value
        ]
    status = "lost" if fin.lost else "failed"
    return [
        {
            "case": i,
            "status": status,
            "error": fin.error,
            "outputs": {},
            "seconds": 0.0,
            "worker": "",
        }
        for i, _ in chunk.cases
    ]


def _write(spec: StudySpec, out: Path, journal: Journal, ran: int) -> StudyResult:
    cases = spec.cases()
    rows = journal.rows
    columns = table_columns([a.name for a in spec.axes], rows.values(), spec.job.outputs)
    records = table_records(cases, rows)
    units = _units(spec, columns)
    counts = {s: sum(r["status"] == s for r in rows.values()) for s in ("ok", "failed", "lost")}
    roles = {a.name: "input" for a in spec.axes}
    with OutputFolder(out) as folder:
        write_csv(folder / "table.csv", columns, records)
        write_parquet(folder / "table.parquet", columns, records, units)
        write_csv(
            folder / "timings.csv",
            ["case", "session", "seconds", "worker"],
            [
                {"case": i, **{k: rows[i][k] for k in ("session", "seconds", "worker")}}
                for i in sorted(rows)
            ],
        )
        info = {
            "format": "airship_casadi-study-1",
            "fingerprint": spec.fingerprint,
            "spec": spec.to_dict(),
            "cases": len(cases),
            "counts": counts,
            "sessions": journal.session,
            "columns": {
                c: {
                    "unit": units[c],
                    "role": roles.get(c, "row" if c in RESERVED_COLUMNS else "output"),
                }
                for c in columns
            },
            "written": time.strftime("%Y-%m-%dT%H:%M:%S"),
        }
        write_text(folder / "study.json", json.dumps(info, indent=1))
        if spec.plot is not None:
            _plot(spec, records, units, folder / "study.png")
    return StudyResult(out, spec, columns, records, counts, ran)


def _plot(spec: StudySpec, records: list[dict], units: dict, path: Path) -> None:
    from ..plotting.study import study_map

    p = spec.plot
    if p["value"] not in units:
        print(
            f"study: no plot: the table has no column {p['value']!r} (plot.value)",
            file=sys.stderr,
        )
        return
    study_map(
        [r[p["x"]] for r in records],
        [r[p["y"]] for r in records],
        [r.get(p["value"]) for r in records],
        path,
        labels=(p["x"], p["y"], p["value"]),
        units=(units[p["x"]], units[p["y"]], units[p["value"]]),
        title=spec.title or f"{spec.job.name} study",
    )
