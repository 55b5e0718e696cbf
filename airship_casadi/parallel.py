"""Run many independent calls on an executor — local processes by default — with a progress bar.

The batch layer of the package. :func:`run_unordered` calls ``fn(item)`` for every item on any
:class:`concurrent.futures.Executor` and yields the outcomes as they finish; it is what
:func:`run_scenarios` and the studies (:mod:`airship_casadi.studies`) run on. The executor is

* ``None`` (default): local worker processes (``workers``, default every core; ``workers=1`` runs
  in this process, without a pool). No extra dependency.
* an ``Executor`` instance, e.g. a Dask cluster's ``distributed.Client(...).get_executor()`` or a
  ``ThreadPoolExecutor``: used as it is and never shut down here.
* a callable returning a new ``Executor`` (a factory): the executor is built here, rebuilt if it
  breaks, and shut down at the end.

``fn`` and the items must be picklable for process and cluster executors (``fn`` a module-level
function); ``fn`` should build or cache what it needs inside the worker (e.g. with
``functools.lru_cache``): CasADi Functions are rebuilt per process, so send parameters, not
Functions.

**Lost workers.** An exception that ``fn`` raises is the item's outcome (its ``error``); an
exception from the *executor* means the item was lost, not that it failed. A pool whose worker
process died (``BrokenExecutor``) is rebuilt when it was built here (``None`` or a factory) and
the items it was running are submitted again, each on its own (nothing else runs beside it), so
that an item which kills its worker every time is singled out: lost :data:`MAX_LOSSES` times, it
is reported lost (``Finished.lost``) instead of being retried forever, and the others finish.
Other executors recover on their own (a Dask scheduler reruns the tasks of a dead worker); an
item they give up on (Dask's ``KilledWorker``) is reported lost.

``run_scenarios(run, grid={"fuel_fraction": [0, 0.5, 1], "gust": [-10, -5, 0]})`` calls
``run(fuel_fraction=..., gust=...)`` for every combination (the Cartesian product, in the order of
the keys) and returns one :class:`ScenarioResult` per scenario, in scenario order.
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import itertools
import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, TextIO

from . import interrupts
from .errors import AirshipError, InputError
from .interrupts import interrupted

__all__ = [
    "ON_ERROR",
    "MAX_LOSSES",
    "POLL",
    "ExecutorLike",
    "Finished",
    "ScenarioResult",
    "ScenarioError",
    "ProgressBar",
    "grid_scenarios",
    "process_pool",
    "interrupted",
    "run_unordered",
    "run_scenarios",
]

ON_ERROR = ("raise", "record")
#: How many times an item may be lost with its worker before it is reported lost.
MAX_LOSSES = 3
#: Longest wait (s) for a result before Ctrl-C is looked at again.
POLL = 0.1

#: What an ``executor=`` argument accepts: None (local processes), an Executor, or a factory.
ExecutorLike = cf.Executor | Callable[[], cf.Executor] | None


class Finished(NamedTuple):
    """The outcome of one item of :func:`run_unordered`.

    Parameters
    ----------
    index : int
        Position of the item in the input.
    value : object
        What ``fn`` returned (None if it raised or the item was lost).
    error : str or None
        ``"Type: message"`` of the exception ``fn`` raised (or of the loss), else None.
    seconds : float
        Wall time of the call in the worker (s); 0 for a lost item.
    lost : bool
        True if the executor lost the item (its worker died :data:`MAX_LOSSES` times, or the
        executor gave up on it) rather than ``fn`` failing.
    """

    index: int
    value: Any
    error: str | None
    seconds: float
    lost: bool = False


@dataclass(frozen=True)
class ScenarioResult:
    """One scenario: ``scenario`` (its keyword arguments), ``value`` (what ``run`` returned, or
    None), ``error`` (``"Type: message"`` of the exception it raised, or None) and ``seconds``
    (its wall time in the worker, s)."""

    scenario: dict
    value: Any
    error: str | None
    seconds: float

    @property
    def ok(self) -> bool:
        """True when the scenario returned without raising."""
        return self.error is None


class ScenarioError(AirshipError, RuntimeError):
    """Some scenarios raised: ``message`` says how many and the first; ``results`` holds every
    scenario's :class:`ScenarioResult`. An :class:`~airship_casadi.errors.AirshipError` and a
    ``RuntimeError`` (the inputs were accepted, some runs failed)."""

    def __init__(self, message: str, results: list[ScenarioResult]):
        super().__init__(message)
        self.results = results


def grid_scenarios(grid: Mapping[str, Iterable]) -> list[dict]:
    """The Cartesian product of ``grid``'s value lists (name -> values) as a list of keyword
    dicts, the last key varying fastest."""
    if not isinstance(grid, Mapping) or not grid:
        raise InputError("grid must be a non-empty mapping of parameter name -> list of values")
    names = list(grid)
    values = []
    for name in names:
        vals = list(grid[name]) if not isinstance(grid[name], (str, bytes)) else None
        if not vals:
            raise InputError(
                f"grid[{name!r}] must be a non-empty list of values, got {grid[name]!r}"
            )
        values.append(vals)
    return [dict(zip(names, combo)) for combo in itertools.product(*values)]


class ProgressBar:
    """``label [#####-----] 12/40 30%, 1 failed, 28 left, 3.7/s, 3.2 s, eta 7.4 s`` on ``stream``.

    Parameters
    ----------
    total : int
        Number of steps.
    label : str
        Title of the bar.
    stream : file, optional
        Where to draw (default stderr); redrawn in place on a terminal, otherwise printed at each
        10 % step.
    width : int
        Characters of bar.
    initial : int
        Steps already done before this bar started (a resumed run); the rate and the ETA count
        only the steps done since.
    """

    def __init__(
        self,
        total: int,
        label: str = "scenarios",
        stream: TextIO | None = None,
        width: int = 30,
        initial: int = 0,
    ):
        self.total, self.label, self.width = total, label, width
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.initial = self.done = int(initial)
        self.failed = 0
        self.start = time.perf_counter()
        self._last_decile = -1

    def update(self, n: int = 1, failed: int = 0) -> None:
        """Count ``n`` more finished steps, ``failed`` of them failed, and redraw."""
        self.done += n
        self.failed += failed
        decile = 10 * self.done // max(self.total, 1)
        if not self.tty and decile == self._last_decile and self.done < self.total:
            return
        self._last_decile = decile
        elapsed = time.perf_counter() - self.start
        frac = self.done / max(self.total, 1)
        rate = (self.done - self.initial) / elapsed if elapsed > 0 else float("nan")
        left = self.total - self.done
        eta = left / rate if rate > 0 else float("nan")
        filled = round(self.width * frac)
        line = (
            f"{self.label} [{'#' * filled}{'-' * (self.width - filled)}] {self.done}/{self.total} "
            f"{100 * frac:3.0f}%, {self.failed} failed, {left} left, {rate:.3g}/s, "
            f"{elapsed:.1f} s, eta {eta:.1f} s"
        )
        end = "\n" if (not self.tty or self.done >= self.total) else ""
        self.stream.write(("\r" if self.tty else "") + line + end)
        self.stream.flush()


def _timed(fn: Callable[[Any], Any], item: Any) -> tuple[Any, str | None, float]:
    t0 = time.perf_counter()
    try:
        return fn(item), None, time.perf_counter() - t0
    except Exception as exc:  # the item's outcome; KeyboardInterrupt goes through
        return None, f"{type(exc).__name__}: {exc}", time.perf_counter() - t0


def _ignore_sigint() -> None:
    """Worker initializer: Ctrl-C is the parent's to handle (it stops the workers)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def process_pool(workers: int | None = None, mp_context: str | None = None) -> cf.Executor:
    """A new pool of ``workers`` local processes (default every core) that leave Ctrl-C to the
    parent; ``mp_context`` is the ``multiprocessing`` start method (default the platform's).

    Parameters
    ----------
    workers : int, optional
        Number of processes (>= 1).
    mp_context : str, optional
        ``"fork"``, ``"spawn"`` or ``"forkserver"``.

    Returns
    -------
    concurrent.futures.ProcessPoolExecutor
    """
    workers = _workers(workers)
    ctx = multiprocessing.get_context(mp_context) if mp_context else None
    return cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_ignore_sigint)


def _workers(workers: int | None) -> int:
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"workers must be a positive integer, got {workers!r}")
    return workers


def _stop(pool: cf.Executor) -> None:
    """Shut an executor built here down now: pending calls cancelled, worker processes ended."""
    terminate = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if terminate is not None:
        terminate()
        return
    # the spelling before 3.14: the pool's own process table, taken before shutdown() drops it
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        proc.terminate()


def run_unordered(
    fn: Callable[[Any], Any],
    items: Sequence,
    executor: ExecutorLike = None,
    *,
    workers: int | None = None,
    mp_context: str | None = None,
    max_pending: int | None = None,
) -> Iterator[Finished]:
    """Call ``fn(item)`` for every item of ``items`` on ``executor``; yield a :class:`Finished` per
    item as it finishes (in no particular order).

    Parameters
    ----------
    fn : callable
        Called with one item; picklable for process and cluster executors.
    items : sequence
        The items.
    executor : None, Executor or callable
        Where to run (module docstring): ``None`` local processes, an ``Executor`` used as is, or
        a factory of executors (built, rebuilt when broken and shut down here).
    workers : int, optional
        With ``executor=None``: number of processes (default every core; 1 = in this process).
    mp_context : str, optional
        With ``executor=None``: the ``multiprocessing`` start method.
    max_pending : int, optional
        Most items submitted and not finished at a time (default: twice ``workers`` for the local
        pool, all items otherwise). A broken pool charges a loss to each of them.

    Yields
    ------
    Finished
        ``index, value, error, seconds, lost``.

    Examples
    --------
    >>> from concurrent.futures import ThreadPoolExecutor
    >>> with ThreadPoolExecutor(2) as pool:
    ...     done = sorted(run_unordered(abs, [-1, 2, -3], pool))
    >>> [(f.index, f.value, f.error) for f in done]
    [(0, 1, None), (1, 2, None), (2, 3, None)]
    """
    items = list(items)
    if executor is not None and (workers is not None or mp_context is not None):
        raise InputError("give either executor= or workers=/mp_context=, not both")
    if max_pending is not None and (
        isinstance(max_pending, bool) or not isinstance(max_pending, int) or max_pending < 1
    ):
        raise InputError(f"max_pending must be a positive integer, got {max_pending!r}")
    if executor is None:
        n = min(_workers(workers), max(len(items), 1))
        if n == 1:
            with interrupts.handling():
                for i, item in enumerate(items):
                    outcome = _timed(fn, item)
                    interrupts.check()  # an interrupt CasADi turned into a failure
                    yield Finished(i, *outcome)
            return
        max_pending = max_pending or 2 * n
        factory: Callable[[], cf.Executor] | None = lambda: process_pool(n, mp_context)  # noqa: E731
    elif isinstance(executor, cf.Executor):
        factory = None
    elif callable(executor):
        factory = executor
    else:
        raise InputError(
            f"executor must be None, a concurrent.futures.Executor or a callable returning one, "
            f"got {type(executor).__name__}"
        )
    with interrupts.handling():
        yield from _drive(
            fn, items, executor if factory is None else factory(), factory, max_pending
        )


def _drive(fn, items, pool, factory, max_pending) -> Iterator[Finished]:
    queue = collections.deque(range(len(items)))
    pending: dict[cf.Future, int] = {}
    losses: collections.Counter[int] = collections.Counter()
    try:
        while queue or pending:
            broken: cf.BrokenExecutor | None = None
            refused = []  # an item the broken pool would not take counts as lost with it
            while queue and (max_pending is None or len(pending) < max_pending):
                suspect = losses[queue[0]] > 0
                if suspect and pending:
                    break  # an item that was running when a worker died runs alone
                try:
                    fut = pool.submit(_timed, fn, items[queue[0]])
                except cf.BrokenExecutor as exc:  # it broke since the last results
                    broken = exc
                    refused.append(queue.popleft())
                    break
                pending[fut] = queue.popleft()
                if suspect:
                    break
            done = ()
            if not broken:  # a short wait, so that Ctrl-C is seen within POLL s
                done = cf.wait(pending, timeout=POLL, return_when=cf.FIRST_COMPLETED)[0]
            interrupts.check()
            for fut in sorted(done, key=pending.__getitem__):
                i = pending.pop(fut)
                try:
                    value, error, seconds = fut.result()
                except cf.BrokenExecutor as exc:
                    broken = exc
                    pending[fut] = i  # charged with the others below
                    continue
                except Exception as exc:  # the executor gave up on the item (its worker died)
                    yield Finished(i, None, f"{type(exc).__name__}: {exc}", 0.0, lost=True)
                    continue
                yield Finished(i, value, error, seconds)
            if broken is None:
                continue
            if factory is None:
                raise broken  # not ours to rebuild
            lost_now = sorted([*pending.values(), *refused])
            pending.clear()
            _stop(pool)
            for i in reversed(lost_now):
                losses[i] += 1
                if losses[i] < MAX_LOSSES:
                    queue.appendleft(i)
            for i in lost_now:
                if losses[i] >= MAX_LOSSES:
                    yield Finished(
                        i, None, f"lost: its worker process died {MAX_LOSSES} times", 0.0, True
                    )
            pool = factory()
    finally:
        with interrupts.deferred():  # the workers are ended even if Ctrl-C comes again
            for fut in pending:
                fut.cancel()
            if factory is not None:
                _stop(pool)


def _call(args: tuple[Callable[..., Any], dict]) -> Any:
    run, scenario = args
    return run(**scenario)


def run_scenarios(
    run: Callable[..., Any],
    grid: Mapping[str, Iterable] | None = None,
    scenarios: Sequence[Mapping] | None = None,
    *,
    workers: int | None = None,
    executor: ExecutorLike = None,
    progress: bool = True,
    on_error: str = "raise",
    label: str = "scenarios",
    mp_context: str | None = None,
) -> list[ScenarioResult]:
    """Run ``run(**scenario)`` for every scenario of ``grid`` (a Cartesian product) or
    ``scenarios``.

    ``workers``: number of local processes (default ``os.cpu_count()``; 1 = in this process).
    ``executor``: run on this executor instead (see :func:`run_unordered`: an ``Executor`` such as
    a Dask cluster's, or a factory of executors). ``progress``: draw a progress bar on stderr.
    ``on_error``: ``"raise"`` (default) raises :class:`ScenarioError` after every scenario ran if
    any failed (``exc.results`` keeps them all); ``"record"`` returns the failures with their
    ``error`` text. ``label``: the progress bar's title. ``mp_context``: the ``multiprocessing``
    start method of the local processes (default: the platform's).
    """
    if (grid is None) == (scenarios is None):
        raise InputError("give exactly one of grid= or scenarios=")
    if on_error not in ON_ERROR:
        raise InputError(f"on_error must be one of {list(ON_ERROR)}, got {on_error!r}")
    if workers is not None:
        _workers(workers)
    if not callable(run):
        raise TypeError("run must be callable")
    todo = grid_scenarios(grid) if grid is not None else [dict(s) for s in scenarios]
    if not todo:
        raise InputError("scenarios must not be empty")
    bar = ProgressBar(len(todo), label) if progress else None
    outcomes: list[Finished | None] = [None] * len(todo)
    for done in run_unordered(
        _call,
        [(run, s) for s in todo],
        executor,
        workers=workers,
        mp_context=mp_context,
    ):
        outcomes[done.index] = done
        if bar:
            bar.update(failed=done.error is not None)
    results = [ScenarioResult(s, o.value, o.error, o.seconds) for s, o in zip(todo, outcomes)]
    failed = [r for r in results if not r.ok]
    if failed and on_error == "raise":
        raise ScenarioError(
            f"{len(failed)} of {len(results)} scenarios failed; first: {failed[0].scenario} -> "
            f"{failed[0].error}",
            results,
        )
    return results
