"""Where a study runs: local processes (default), a Dask cluster, or a local Dask cluster.

:func:`study_executor` yields a :class:`StudyExecutor`: what :func:`run_study
<airship_casadi.studies.run.run_study>` and :func:`~airship_casadi.parallel.run_unordered` take
as ``executor`` and ``workers``, and a description for messages.

* ``study_executor(workers=N)`` — ``N`` local worker processes (default every core), no extra
  dependency; a pool that loses a worker is rebuilt.
* ``study_executor(scheduler="tcp://host:8786")`` — the workers of a running Dask scheduler
  (``distributed.Client(address).get_executor()``); the scheduler reruns the tasks of a worker
  it loses.
* ``study_executor(local_cluster=N)`` — a ``distributed.LocalCluster`` of ``N`` worker processes
  (one thread each) on this machine, started and stopped here: the Dask path without a cluster.

Dask is the optional extra ``pip install "airship_casadi[dask]"``, imported only here and only
when asked for.
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator
from dataclasses import dataclass

from ..errors import InputError
from ..parallel import ExecutorLike

__all__ = [
    "StudyExecutor",
    "study_executor",
    "import_distributed",
    "DASK_EXTRA",
    "WAIT_FOR_WORKERS",
]

DASK_EXTRA = 'pip install "airship_casadi[dask]"'
#: How long to wait for a Dask scheduler's first worker (s).
WAIT_FOR_WORKERS = 60


@dataclass(frozen=True)
class StudyExecutor:
    """An executor for a study and what it has.

    Parameters
    ----------
    executor : None, Executor or callable
        As :func:`~airship_casadi.parallel.run_unordered` takes it (None: local processes).
    workers : int
        Worker processes (or Dask worker threads) it runs on.
    description : str
        One line for messages, e.g. ``"2 local processes"``.
    """

    executor: ExecutorLike
    workers: int
    description: str


def import_distributed():
    """The ``distributed`` package, or an :class:`~airship_casadi.errors.InputError` saying how to
    install it."""
    try:
        import distributed
    except ImportError:
        raise InputError(
            f"the Dask executor needs dask.distributed, which is not installed: {DASK_EXTRA}"
        ) from None
    return distributed


@contextlib.contextmanager
def study_executor(
    workers: int | None = None, scheduler: str | None = None, local_cluster: int | None = None
) -> Iterator[StudyExecutor]:
    """The executor of a study (module docstring); a Dask client or cluster started here is
    closed on leaving.

    Parameters
    ----------
    workers : int, optional
        Local worker processes (default every core); not with a Dask option.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``).
    local_cluster : int, optional
        Start a local Dask cluster of this many worker processes.

    Yields
    ------
    StudyExecutor

    Examples
    --------
    >>> with study_executor(workers=1) as ex:
    ...     ex.description
    '1 local process'
    """
    chosen = [n for n, v in (("workers", workers), ("scheduler", scheduler)) if v is not None]
    chosen += ["local_cluster"] if local_cluster is not None else []
    if len(chosen) > 1:
        raise InputError(f"give one of workers, scheduler and local_cluster, got {chosen}")
    for name, n in (("workers", workers), ("local_cluster", local_cluster)):
        if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
            raise InputError(f"{name} must be a positive integer, got {n!r}")
    if scheduler is None and local_cluster is None:
        n = workers or os.cpu_count() or 1
        yield StudyExecutor(None, n, f"{n} local process{'es' if n > 1 else ''}")
        return
    distributed = import_distributed()
    with contextlib.ExitStack() as stack:
        if local_cluster is not None:
            cluster = stack.enter_context(
                distributed.LocalCluster(
                    n_workers=local_cluster,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
            )
            client = stack.enter_context(distributed.Client(cluster))
            where = f"a local Dask cluster of {local_cluster} worker processes"
        else:
            if not isinstance(scheduler, str) or not scheduler:
                raise InputError(
                    f"scheduler must be an address such as tcp://host:8786, got {scheduler!r}"
                )
            try:
                client = stack.enter_context(distributed.Client(scheduler, timeout="20s"))
            except (OSError, ValueError) as exc:  # unreachable, or not an address
                raise InputError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
            where = f"the Dask scheduler at {scheduler}"
        try:
            client.wait_for_workers(1, timeout=WAIT_FOR_WORKERS)
        except TimeoutError:
            raise InputError(f"{where} has had no worker for {WAIT_FOR_WORKERS} s") from None
        threads = sum(client.nthreads().values())
        yield StudyExecutor(client.get_executor(), threads, f"{where} ({threads} worker threads)")
