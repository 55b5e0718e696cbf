"""Run many scenarios in parallel processes, with a progress bar on stderr.

``run_scenarios(run, grid={"fuel_fraction": [0, 0.5, 1], "gust": [-10, -5, 0]})`` calls
``run(fuel_fraction=..., gust=...)`` for every combination (the Cartesian product, in the order of
the keys) on ``workers`` processes (default: every core) and returns one :class:`ScenarioResult` per
scenario, in scenario order. ``run`` must be picklable (a module-level function); it should build
or cache its own model inside the worker (e.g. with ``functools.lru_cache``), since CasADi Functions
are rebuilt per process. ``workers=1`` runs in this process, without a pool.
"""

from __future__ import annotations

import concurrent.futures as cf
import itertools
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TextIO

from .errors import InputError

__all__ = [
    "ON_ERROR",
    "ScenarioResult",
    "ScenarioError",
    "ProgressBar",
    "grid_scenarios",
    "run_scenarios",
]

ON_ERROR = ("raise", "record")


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


class ScenarioError(RuntimeError):
    """Some scenarios raised: ``message`` says how many and the first; ``results`` holds every
    scenario's :class:`ScenarioResult`."""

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
    """``label [#####-----] 12/40 30% 3.2 s, eta 7.4 s`` on ``stream`` (default stderr), ``width``
    characters of bar for ``total`` steps; redrawn in place on a terminal, otherwise printed at each
    10 % step."""

    def __init__(
        self, total: int, label: str = "scenarios", stream: TextIO | None = None, width: int = 30
    ):
        self.total, self.label, self.width = total, label, width
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.done = 0
        self.start = time.perf_counter()
        self._last_decile = -1

    def update(self, n: int = 1) -> None:
        """Count ``n`` more finished steps and redraw."""
        self.done += n
        decile = 10 * self.done // max(self.total, 1)
        if not self.tty and decile == self._last_decile and self.done < self.total:
            return
        self._last_decile = decile
        elapsed = time.perf_counter() - self.start
        frac = self.done / max(self.total, 1)
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        filled = round(self.width * frac)
        line = (
            f"{self.label} [{'#' * filled}{'-' * (self.width - filled)}] {self.done}/{self.total} "
            f"{100 * frac:3.0f}% {elapsed:.1f} s, eta {eta:.1f} s"
        )
        end = "\n" if (not self.tty or self.done >= self.total) else ""
        self.stream.write(("\r" if self.tty else "") + line + end)
        self.stream.flush()


def _timed(run: Callable[..., Any], scenario: dict) -> tuple[Any, str | None, float]:
    t0 = time.perf_counter()
    try:
        return run(**scenario), None, time.perf_counter() - t0
    except Exception as exc:  # recorded per scenario; run_scenarios() decides whether to raise
        return None, f"{type(exc).__name__}: {exc}", time.perf_counter() - t0


def run_scenarios(
    run: Callable[..., Any],
    grid: Mapping[str, Iterable] | None = None,
    scenarios: Sequence[Mapping] | None = None,
    *,
    workers: int | None = None,
    progress: bool = True,
    on_error: str = "raise",
    label: str = "scenarios",
    mp_context: str | None = None,
) -> list[ScenarioResult]:
    """Run ``run(**scenario)`` for every scenario of ``grid`` (a Cartesian product) or
    ``scenarios``.

    ``workers``: number of processes (default ``os.cpu_count()``; 1 = in this process).
    ``progress``: draw a progress bar on stderr. ``on_error``: ``"raise"`` (default) raises
    :class:`ScenarioError` after every scenario ran if any failed (``exc.results`` keeps them all);
    ``"record"`` returns the failures with their ``error`` text. ``label``: the progress bar's
    title. ``mp_context``: the ``multiprocessing`` start method (default: the platform's).
    """
    if (grid is None) == (scenarios is None):
        raise InputError("give exactly one of grid= or scenarios=")
    if on_error not in ON_ERROR:
        raise InputError(f"on_error must be one of {list(ON_ERROR)}, got {on_error!r}")
    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise InputError(f"workers must be a positive integer, got {workers!r}")
    if not callable(run):
        raise TypeError("run must be callable")
    todo = grid_scenarios(grid) if grid is not None else [dict(s) for s in scenarios]
    if not todo:
        raise InputError("scenarios must not be empty")
    workers = min(workers or os.cpu_count() or 1, len(todo))
    bar = ProgressBar(len(todo), label) if progress else None
    outcomes: list[tuple[Any, str | None, float] | None] = [None] * len(todo)
    if workers == 1:
        for i, scenario in enumerate(todo):
            outcomes[i] = _timed(run, scenario)
            if bar:
                bar.update()
    else:
        ctx = multiprocessing.get_context(mp_context) if mp_context else None
        with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = {pool.submit(_timed, run, s): i for i, s in enumerate(todo)}
            for fut in cf.as_completed(futures):
                outcomes[futures[fut]] = fut.result()
                if bar:
                    bar.update()
    results = [ScenarioResult(s, *o) for s, o in zip(todo, outcomes)]
    failed = [r for r in results if not r.ok]
    if failed and on_error == "raise":
        raise ScenarioError(
            f"{len(failed)} of {len(results)} scenarios failed; first: {failed[0].scenario} -> "
            f"{failed[0].error}",
            results,
        )
    return results
