"""Figures drawn beside the work: worker processes that import Matplotlib while the caller
computes, then draw the figures it hands them.

A command that simulates or solves and then draws pays Matplotlib's import (about as long as a
solve of the default cruise) and the drawing after the work. A :class:`Renderer` forks its
workers when it is entered, so they import Matplotlib while the caller still computes, and
:meth:`Renderer.submit` hands a figure to them as soon as its data exist: on two cores the
caller's work, the import and the drawing overlap, and the caller never imports Matplotlib.

The drawing functions and their arguments cross to the workers by pickling: module-level
functions, and arrays or :class:`~airship_casadi.trajectory.Trajectory` objects reduced to the
channels the figure shows. Without the ``fork`` start method (Windows, macOS), on one core, in
a worker process already (a study) or with ``workers=0`` the figures are drawn in this process,
when submitted. A worker that dies makes its figure be drawn here instead. Ctrl-C is the caller's:
the workers ignore SIGINT, and leaving the renderer on an exception ends them.

"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import sys
import warnings
from collections.abc import Callable
from typing import Any

from ..errors import InputError

__all__ = ["Renderer", "Drawing", "plot_workers", "kept"]


def plot_workers() -> int:
    """Worker processes a :class:`Renderer` uses by default: the cores this process may run on;
    0 (draw here) on one core, without ``fork`` (Windows; macOS, where forking a process that
    loaded system frameworks is unsafe), or inside a worker process."""
    if multiprocessing.parent_process() is not None:
        return 0
    if sys.platform == "darwin" or "fork" not in multiprocessing.get_all_start_methods():
        return 0
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return cores if (cores or 1) > 1 else 0


#: In a plot worker, what drawing functions keep between the figures it draws (see
#: :func:`kept`); ``None`` elsewhere.
_KEPT: dict | None = None


def kept(name: str) -> dict:
    """A dict in which the drawing function ``name`` may keep Matplotlib objects from one figure
    to the next, when this process is a plot worker (one thread, ended with its renderer):
    e.g. a figure and its axes, made once per worker and redrawn. Elsewhere (a figure drawn in
    the caller's process, perhaps in several threads) a new, empty dict each call."""
    return {} if _KEPT is None else _KEPT.setdefault(name, {})


#: What a worker imports before it draws: Matplotlib's figure, Agg canvas and tick locators.
_MATPLOTLIB = ("matplotlib.figure", "matplotlib.backends.backend_agg", "matplotlib.ticker")
#: What Matplotlib would import in a worker and no drawing function of the package uses: the 3-D
#: axes (``mpl_toolkits.mplot3d``, which ``matplotlib.projections`` registers if it can; a tenth
#: of the worker's import of Matplotlib, measured by ``bench/bench_commands.py``).
_UNUSED = ("mpl_toolkits.mplot3d",)


def _prepare() -> None:
    """Worker initializer: Ctrl-C is the parent's; Matplotlib's figure and Agg canvas imported
    now, while the parent computes, without the 3-D axes (:data:`_UNUSED`)."""
    global _KEPT
    _KEPT = {}
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for module in _UNUSED:
        sys.modules.setdefault(module, None)  # an import of it fails: Matplotlib goes without
    with warnings.catch_warnings():  # "Unable to import Axes3D": none is wanted
        warnings.simplefilter("ignore")
        for module in _MATPLOTLIB:
            __import__(module)


def _ready() -> bool:
    return True


class Drawing:
    """A figure handed to a :class:`Renderer`: :meth:`result` waits for it and returns what the
    drawing function returned (drawing it in this process if its worker died).

    Made by :meth:`Renderer.submit` from the worker's ``future`` and the call it runs: ``fn``
    with the positional ``args`` (a tuple) and the keyword ``kwargs`` (a dict)."""

    def __init__(self, future: cf.Future, fn: Callable[..., Any], args: tuple, kwargs: dict):
        self._future, self._call = future, (fn, args, kwargs)

    def result(self) -> Any:
        """The drawing function's return value (e.g. the path written); its exception if it
        raised."""
        try:
            return self._future.result()
        except cf.process.BrokenProcessPool:
            fn, args, kwargs = self._call
            return fn(*args, **kwargs)


class Renderer:
    """Draw figures in ``workers`` processes forked on entering (default :func:`plot_workers`;
    0: in this process, when submitted).

    Use as a context manager; leaving it waits for the figures
    still drawn (on an exception, e.g. Ctrl-C, it ends the workers instead).

    Examples
    --------
    >>> import operator
    >>> with Renderer(workers=0) as r:
    ...     drawing = r.submit(operator.add, 1, 2)
    >>> drawing.result()
    3
    """

    def __init__(self, workers: int | None = None):
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)):
            raise InputError(f"workers must be an integer >= 0 or None, got {workers!r}")
        self.workers = plot_workers() if workers is None else max(0, workers)
        self._pool: cf.ProcessPoolExecutor | None = None

    def __enter__(self) -> Renderer:
        if self.workers:
            self._pool = cf.ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("fork"),
                initializer=_prepare,
            )
            self._pool.submit(_ready)  # forks the workers now: they import while we compute
        return self

    def submit(self, fn: Callable[..., Any], *args, **kwargs) -> Drawing:
        """Hand ``fn(*args, **kwargs)`` (a module-level function, picklable arguments) to a
        worker; returns a :class:`Drawing`."""
        if self._pool is None:
            done: cf.Future = cf.Future()
            done.set_result(fn(*args, **kwargs))
            return Drawing(done, fn, args, kwargs)
        try:
            future = self._pool.submit(fn, *args, **kwargs)
        except cf.process.BrokenProcessPool:
            future = cf.Future()
            future.set_exception(cf.process.BrokenProcessPool("a plot worker died"))
        return Drawing(future, fn, args, kwargs)

    def __exit__(self, exc_type, exc, tb) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        running = _processes(pool)
        try:
            if exc_type is None:
                pool.shutdown(wait=True)
                return
        except BaseException:  # Ctrl-C while waiting: end the workers, then go on
            _end(pool, running or _processes(pool))
            raise
        _end(pool, running)


def _processes(pool: cf.ProcessPoolExecutor) -> list:
    """The worker processes ``pool`` has started."""
    return list((getattr(pool, "_processes", None) or {}).values())


#: Seconds to wait for a terminated worker to be gone (so that it writes nothing afterwards).
_JOIN = 2.0


def _end(pool: cf.ProcessPoolExecutor, processes: list) -> None:
    """Cancel what ``pool`` has not started and end its worker ``processes`` now."""
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        proc.terminate()
    for proc in processes:
        proc.join(_JOIN)
