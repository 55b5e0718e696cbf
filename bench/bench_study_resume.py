"""Studies at scale: the time to the first row of a resumed 10^5-case study, and of a fresh one on
a Dask ``LocalCluster``, with a job that costs nothing (the bookkeeping alone).

* **Resume**: a journal holding every other case of 10^5; ``run_study(..., resume=True)`` until
  its first new row (spec checked, journal read and checked line by line, the rest chunked).
  Beside it the plain alternative the package used before: the cases left found with
  ``i not in journal.done()`` per case (a set built per case), timed on the first 2000 cases and
  extrapolated linearly (it is quadratic: the full count would take hours).
* **Dask**: 10^5 cases (2000 chunks) on a ``LocalCluster`` of 2 processes: seconds from the call
  to the first row, with the bounded window of tasks in flight (4 per worker).

Run: ``python bench/bench_study_resume.py [--no-dask]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from common import REPO  # noqa: F401 - puts the repository on sys.path

from airship_casadi.studies import Field, Job, register_job, run_study, study_executor
from airship_casadi.studies.table import Journal, journal_folder

N = 100_000


class Square(Job):
    """y = x**2: a case that costs nothing."""

    name = "bench_square"
    fields = {"x": Field("x", float)}  # noqa: RUF012
    outputs = ("y",)

    def run(self, prepared, settings, values):
        return {"y": values["x"] ** 2}


SPEC = {"job": "bench_square", "grid": {"x": {"start": 0, "stop": N - 1, "num": N}}}


class _First(Exception):
    pass


def _until_first_row(**kwargs) -> float:
    t0 = time.perf_counter()

    def stop(row):
        raise _First

    try:
        run_study(SPEC, on_row=stop, progress=False, **kwargs)
    except _First:
        return time.perf_counter() - t0
    raise RuntimeError("the study gave no row")


def _half_done(out: Path) -> str:
    """A journal of ``out`` holding every other case; returns the spec's fingerprint."""
    from airship_casadi.studies import StudySpec

    spec = StudySpec.from_dict(SPEC)
    journal = Journal(journal_folder(out), spec.fingerprint, resume=False, n_cases=N)
    journal.append(
        {
            "case": i,
            "status": "ok",
            "error": None,
            "outputs": {"y": float(i * i)},
            "seconds": 0.0,
            "worker": "bench",
        }
        for i in range(0, N, 2)
    )
    journal.close()
    return spec.fingerprint


def resume() -> None:
    out = Path(tempfile.mkdtemp(prefix="bench_resume_")) / "sq"
    fingerprint = _half_done(out)
    journal = Journal(journal_folder(out), fingerprint, resume=True, n_cases=N)
    journal.close()
    m = 2000
    t0 = time.perf_counter()
    left = [i for i in range(m) if i not in journal.done()]
    per_case = (time.perf_counter() - t0) / m
    assert len(left) == m // 2
    first = _until_first_row(out=out, resume=True, workers=1)
    print(f"resume of {N} cases, half done: first new row after {first:.2f} s")
    print(
        f"  plain alternative (i not in journal.done() per case): {per_case * 1e3:.2f} ms per "
        f"case -> {per_case * N:.0f} s to find the cases left ({per_case * N / first:.0f}x)"
    )


def dask() -> None:
    out = Path(tempfile.mkdtemp(prefix="bench_dask_")) / "sq"
    t0 = time.perf_counter()
    with study_executor(local_cluster=2) as ex:
        started = time.perf_counter() - t0
        first = _until_first_row(out=out, executor=ex.executor, workers=ex.workers)
    print(
        f"{N} cases on a Dask LocalCluster of 2 (started in {started:.1f} s): first row after "
        f"{first:.2f} s"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-dask", action="store_true", help="skip the Dask measurement")
    args = parser.parse_args()
    register_job(Square())
    resume()
    if not args.no_dask:
        dask()
    sys.stdout.flush()


if __name__ == "__main__":
    main()
