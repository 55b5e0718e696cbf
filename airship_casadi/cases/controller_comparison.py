"""The controller comparison on a named task: every controller on the same conditions, Monte
Carlo over turbulence seeds.

:func:`compare` flies each controller (by name, of :data:`~airship_casadi.control.registry.
CONTROLLERS`; default :data:`COMPARED`: the uncontrolled drift, the fixed-gain LQR, the fixed
gain with the scheduled trim feedforward, the gain-scheduled LQR and the NMPC) in each
:class:`~airship_casadi.control.conditions.Condition` (default :func:`comparison_conditions`:
calm, the paper's gust, Dryden turbulence at W20 = 5 and 10 m/s with ``seeds`` realisations,
seeds 0 … seeds − 1, the same for every controller) on a task of
:data:`~airship_casadi.cases.tasks.TASKS` (:attr:`ComparisonSettings.task_name`, default the
paper's cruise, :func:`~airship_casadi.cases.cruise.cruise_task`) through the project's
parallel runner (:func:`airship_casadi.parallel.run_scenarios`, one process per core). Every
controller is built from the task alone, with its own defaults: none is tuned on another's
conditions.

The :class:`Comparison` holds one metric record per run
(:func:`~airship_casadi.control.metrics.run_metrics`), the summary per condition and controller
(the median over the seeds, and the worst seed), and the answer to *does scheduling beat the fixed
gain?* per condition: the relative change of the median of each headline metric and, seed by
seed, how often the scheduled LQR is the better one — whatever the answer. Exports:
``comparison.md``/``.csv``/``.json`` and the per-run table ``runs.csv`` (and ``runs.parquet``
with pyarrow; :mod:`.comparison_results`, from which ``docs/control.md``'s results are made).
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..control.conditions import Condition, standard_conditions
from ..control.defaults import DEFAULT_HORIZON, DEFAULT_OUTPUT_STEP, DEFAULT_TS
from ..control.log import ControllerLog
from ..control.loop import Controller, run_closed_loop
from ..control.metrics import DEFAULT_SETTLING_TIME, metric_label, run_metrics
from ..control.registry import CONTROLLERS, ControllerSettings, build_controller
from ..control.task import TrackingTask
from ..errors import InputError
from ..outputs import write_text
from ..parallel import run_scenarios
from ..settings import CodegenLike
from ..trajectory import Trajectory
from ..validation import nonnegative
from .comparison_results import write_csv, write_runs_table
from .cruise import CRUISE_DURATION, HEADLINE_METRICS, PAPER_GUST
from .tasks import TASKS

__all__ = [
    "COMPARED",
    "ComparisonSettings",
    "comparison_conditions",
    "make_controller",
    "RunOutcome",
    "Comparison",
    "compare",
    "fly",
]

#: The controllers a comparison flies by default.
COMPARED: tuple[str, ...] = (
    "uncontrolled",
    "fixed-lqr",
    "lqr-scheduled-ff",
    "scheduled-lqr",
    "nmpc",
)


@dataclass(frozen=True)
class ComparisonSettings:
    """How the controllers and the cruise task of a comparison are set up (picklable, for the
    workers).

    Parameters
    ----------
    ts : float
        Sample time of every controller (s).
    duration : float
        Length of the flight (s).
    controls : tuple of str
        Free controls of the task.
    horizon : float
        Prediction horizon of the predictive controllers (s).
    codegen : CodegenOptions, bool or "auto"
        Compile the plant's functions (:class:`~airship_casadi.settings.CodegenOptions`).
    output_step : float
        Spacing of the trajectories' samples (s).
    task_name : str
        The task (a name of :data:`~airship_casadi.cases.tasks.TASKS`; default the cruise).
    task_options : tuple of (str, float)
        Options of the task's builder (:func:`~airship_casadi.cases.tasks.parse_task_options`);
        default none.
    settling_time : float
        The settling time splitting the transient from the steady-state metrics (s;
        :func:`~airship_casadi.control.metrics.run_metrics`).
    """

    ts: float = DEFAULT_TS
    duration: float = CRUISE_DURATION
    controls: tuple[str, ...] = ("T_main", "delta_e")
    horizon: float = DEFAULT_HORIZON
    codegen: CodegenLike = False
    output_step: float = DEFAULT_OUTPUT_STEP
    task_name: str = "cruise"
    task_options: tuple[tuple[str, float], ...] = ()
    settling_time: float = DEFAULT_SETTLING_TIME

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "settling_time", nonnegative("settling time", self.settling_time, "s")
        )
        if self.task_name not in TASKS:
            raise InputError(f"task must be one of {list(TASKS.names())}, got {self.task_name!r}")

    def task(self) -> TrackingTask:
        """The task of these settings."""
        return _task(self.task_name, self.controls, self.duration, self.task_options)

    def controller(self) -> ControllerSettings:
        """What the controller factories are given."""
        return ControllerSettings(ts=self.ts, horizon=self.horizon)


@lru_cache(maxsize=4)
def _task(name: str, controls: tuple[str, ...], duration: float, options=()) -> TrackingTask:
    return TASKS.get(name)(controls, duration, **dict(options))


def comparison_conditions(w20s=(5.0, 10.0), gust=None, scales="start") -> tuple[Condition, ...]:
    """Calm, a gust (``gust``: amplitude m/s, start s, length s; default the paper's,
    :data:`~airship_casadi.cases.cruise.PAPER_GUST`) and Dryden turbulence at each W20 of ``w20s``
    (m/s) with the scales ``scales`` (of the ``start`` altitude or the current ``altitude``,
    :data:`~airship_casadi.control.conditions.DRYDEN_SCALES`)."""
    return standard_conditions(PAPER_GUST if gust is None else tuple(gust), w20s, scales)


@lru_cache(maxsize=8)
def make_controller(key: str, settings: ComparisonSettings) -> Controller:
    """The controller ``key`` (a name of :data:`~airship_casadi.control.registry.CONTROLLERS`)
    for ``settings`` (a :class:`ComparisonSettings`), built once per process."""
    return build_controller(key, settings.task(), settings.controller())


@dataclass(frozen=True)
class RunOutcome:
    """What one run of a comparison keeps (picklable).

    Parameters
    ----------
    controller : str
        Controller name (of :data:`~airship_casadi.control.registry.CONTROLLERS`).
    metrics : dict
        :func:`~airship_casadi.control.metrics.run_metrics` of the run.
    trajectory : Trajectory or None
        The flight, kept for the deterministic conditions and the first seed.
    log : ControllerLog or None
        Its controller log, kept with the trajectory.
    solve_time : numpy.ndarray
        The controller call times of every sample (s).
    """

    controller: str
    metrics: dict
    trajectory: Trajectory | None
    log: ControllerLog | None
    solve_time: np.ndarray


def fly(
    controller: str,
    condition: Condition,
    seed: int = 0,
    settings: ComparisonSettings | None = None,
    keep: bool = True,
) -> RunOutcome:
    """One run of a comparison (module level, so that worker processes can call it).

    Parameters
    ----------
    controller : str
        Controller name (of :data:`~airship_casadi.control.registry.CONTROLLERS`).
    condition : Condition
        The atmospheric condition.
    seed : int
        Turbulence realisation.
    settings : ComparisonSettings, optional
        Task and controller settings (default :class:`ComparisonSettings`).
    keep : bool
        Keep the trajectory and the log in the outcome.

    Returns
    -------
    RunOutcome
    """
    settings = settings or ComparisonSettings()
    ctrl = make_controller(controller, settings)
    res = run_closed_loop(
        settings.task(),
        ctrl,
        condition,
        seed=seed,
        ts=settings.ts,
        output_step=settings.output_step,
        codegen=settings.codegen,
    )
    metrics = {
        **run_metrics(res, settings.settling_time),
        "controller_key": controller,
        "task": settings.task_name,
        "task_duration_s": settings.duration,
    }
    return RunOutcome(
        controller,
        metrics,
        res.trajectory if keep else None,
        res.log if keep else None,
        res.log.solve_time,
    )


_TIMING = ("solve_time_median_ms", "solve_time_p99_ms", "fallbacks")


def _summary_metrics(records: Sequence[dict]) -> tuple[str, ...]:
    """The summary's metrics: the headline ones the runs have (a task without an airspeed
    channel has no airspeed metrics), the transient and steady-state split, the timing."""
    have = {k for r in records for k in r}
    split = [
        k
        for k in dict.fromkeys(k for r in records for k in r)
        if k.startswith(("transient_max_", "steady_max_"))
    ]
    return (*(m for m in HEADLINE_METRICS if m in have), *split, *_TIMING)


@dataclass
class Comparison:
    """Results of :func:`compare`.

    Parameters
    ----------
    settings : ComparisonSettings
        How the task and the controllers were set up.
    conditions : tuple of Condition
        The conditions flown.
    controllers : tuple of str
        The controller keys flown.
    seeds : int
        Realisations per stochastic condition.
    outcomes : list of RunOutcome
        One per run.
    wall_time : float
        Wall time of all runs (s).
    cpu_time : float
        Sum of the runs' own wall times in their workers (s).
    workers : int
        Processes used.
    errors : list of str
        Runs that raised (``"controller / condition / seed: error"``).
    """

    settings: ComparisonSettings
    conditions: tuple[Condition, ...]
    controllers: tuple[str, ...]
    seeds: int
    outcomes: list[RunOutcome]
    wall_time: float
    cpu_time: float
    workers: int
    errors: list[str] = field(default_factory=list)

    @property
    def records(self) -> list[dict]:
        """The metric records of every run."""
        return [o.metrics for o in self.outcomes]

    @property
    def speedup(self) -> float:
        """Parallel speed-up: the runs' summed time over the wall time."""
        return self.cpu_time / self.wall_time if self.wall_time > 0 else float("nan")

    def runs(self, controller: str, condition: Condition) -> list[RunOutcome]:
        """The outcomes of ``controller`` (key) in ``condition``, by seed."""
        return [
            o
            for o in self.outcomes
            if o.controller == controller and o.metrics["condition"] == condition.key
        ]

    def summary(self) -> list[dict]:
        """One row per condition and controller: run count, the median over the seeds and the
        worst seed of each summary metric, and the fraction of runs within the band."""
        rows = []
        names = _summary_metrics(self.records)
        for cond in self.conditions:
            for key in self.controllers:
                ms = [o.metrics for o in self.runs(key, cond)]
                if not ms:
                    continue
                row = {
                    "condition": cond.key,
                    "controller": ms[0]["controller"],
                    "runs": len(ms),
                    "within_band": float(np.mean([m["within_band"] for m in ms])),
                    "partial": int(sum(m["partial"] for m in ms)),
                }
                for name in names:
                    values = np.array([m.get(name, np.nan) for m in ms], dtype=float)
                    row[name] = float(np.median(values))
                    if name.startswith("max_"):
                        row[f"worst_{name}"] = float(values.max())
                rows.append(row)
        return rows

    def scheduling_gain(self) -> list[dict]:
        """Per condition and headline metric: the fixed gain's and the scheduled LQR's medians,
        the relative change ``(scheduled - fixed) / fixed`` (negative: scheduling is better) and
        the fraction of seeds on which the scheduled LQR is better."""
        out = []
        if not {"fixed-lqr", "scheduled-lqr"} <= set(self.controllers):
            return out
        for cond in self.conditions:
            fixed = {o.metrics["seed"]: o.metrics for o in self.runs("fixed-lqr", cond)}
            sched = {o.metrics["seed"]: o.metrics for o in self.runs("scheduled-lqr", cond)}
            seeds = sorted(set(fixed) & set(sched))
            if not seeds:
                continue
            for name in HEADLINE_METRICS:
                if name == "fuel_used_kg" or name not in fixed[seeds[0]]:
                    continue
                f = np.array([fixed[s][name] for s in seeds])
                g = np.array([sched[s][name] for s in seeds])
                mf, mg = float(np.median(f)), float(np.median(g))
                out.append(
                    {
                        "condition": cond.key,
                        "metric": name,
                        "fixed": mf,
                        "scheduled": mg,
                        "change": (mg - mf) / mf if mf else float("nan"),
                        "scheduled_better_fraction": float(np.mean(g < f)),
                        "seeds": len(seeds),
                    }
                )
        return out

    # ------------------------------------------------------------------ exports
    def markdown(self) -> str:
        """The comparison as Markdown: the summary table, the scheduling verdict, the runner."""
        rows = self.summary()
        cols = ["condition", "controller", "runs", "within_band", *_summary_metrics(self.records)]
        lines = [
            "# Closed-loop control through the fuel burn",
            "",
            f"Task: {self.settings.task().name}, {self.settings.duration:g} s, free controls "
            f"{', '.join(self.settings.controls)}; every controller sampled every "
            f"{self.settings.ts:g} s. Medians over the runs of each condition "
            f"({self.seeds} seeds in turbulence); within_band: fraction of runs with "
            f"{_bands(self.settings.task())} of their references throughout.",
            "",
            "| " + " | ".join(cols) + " |",
            "|" + "---|" * len(cols),
        ]
        for r in rows:
            lines.append("| " + " | ".join(_cell(r[c]) for c in cols) + " |")
        gain = self.scheduling_gain()
        if gain:
            lines += [
                "",
                "## Does scheduling beat the fixed gain?",
                "",
                "change = (scheduled − fixed) / fixed of the medians (negative: scheduling is "
                "better); better on: fraction of the runs (seed by seed) where the scheduled LQR "
                "has the smaller value.",
                "",
                "| condition | metric | fixed | scheduled | change | better on |",
                "|---|---|---|---|---|---|",
            ]
            for g in gain:
                lines.append(
                    f"| {g['condition']} | {g['metric']} | {_cell(g['fixed'])} | "
                    f"{_cell(g['scheduled'])} | {100 * g['change']:+.1f} % | "
                    f"{100 * g['scheduled_better_fraction']:.0f} % of {g['seeds']} |"
                )
            lines += ["", *self.verdict()]
        lines += [
            "",
            f"Runs: {len(self.outcomes)} on {self.workers} processes, wall {self.wall_time:.1f} s, "
            f"summed run time {self.cpu_time:.1f} s (speed-up {self.speedup:.2f}).",
        ]
        if self.errors:
            lines += ["", "Runs that failed:", *(f"- {e}" for e in self.errors)]
        return "\n".join(lines) + "\n"

    def verdict(self) -> list[str]:
        """One sentence per condition: does scheduling beat the fixed gain on the max pitch and
        altitude errors, and by how much."""
        out = []
        by = {(g["condition"], g["metric"]): g for g in self.scheduling_gain()}
        for cond in self.conditions:
            parts = []
            for metric, what in (
                ("max_pitch_error_deg", "max pitch error"),
                ("max_altitude_error_m", "max altitude error"),
            ):
                g = by.get((cond.key, metric))
                if g is None:
                    continue
                word = "better" if g["change"] < 0 else "worse"
                parts.append(
                    f"{what} {_cell(g['scheduled'])} vs {_cell(g['fixed'])} "
                    f"({abs(100 * g['change']):.1f} % {word})"
                )
            if parts:
                out.append(f"- {cond.label}: scheduled vs fixed — " + "; ".join(parts) + ".")
        return out

    def command(self) -> str:
        """The ``airship-casadi control compare`` command line that flies this comparison's
        runs (its task, settings, conditions and controllers)."""
        s, default = self.settings, ComparisonSettings()
        parts = ["airship-casadi control compare", f"--task {s.task_name}"]
        parts.append(f"--duration {s.duration:g}")
        if s.ts != default.ts:
            parts.append(f"--ts {s.ts:g}")
        if "gamma" in s.controls:
            parts.append("--gamma")
        if s.settling_time != default.settling_time:
            parts.append(f"--settling-time {s.settling_time:g}")
        gusts = [c.gust for c in self.conditions if c.kind == "gust"]
        if gusts and tuple(gusts[0]) != tuple(PAPER_GUST):
            parts.append("--gust=" + ",".join(f"{v:g}" for v in gusts[0]))
        turbulence = [c for c in self.conditions if c.kind == "turbulence"]
        parts.append("--turbulence " + (",".join(f"{c.w20:g}" for c in turbulence) or "''"))
        if any(c.scales == "altitude" for c in turbulence):
            parts.append("--dryden-scales altitude")
        if turbulence:
            parts.append(f"--seeds {self.seeds}")
        if any(k in ("nmpc", "rti") for k in self.controllers) and s.horizon != default.horizon:
            parts.append(f"--horizon {s.horizon:g}")
        parts.append("--controllers " + ",".join(self.controllers))
        if s.codegen:
            parts.append(f"--codegen {'auto' if s.codegen == 'auto' else 'on'}")
        return " ".join(parts) + " --out DIR"

    def save(self, directory: str | Path) -> list[Path]:
        """Write ``comparison.md``, ``comparison.csv`` (the summary), ``comparison.json``
        (the command, settings, summary, scheduling gain, every run's metrics, the runner's
        timing) and the per-run table ``runs.csv`` (and ``runs.parquet`` with pyarrow,
        :func:`~.comparison_results.write_runs_table`) into ``directory``. Returns the paths."""
        d = Path(directory)
        paths = [write_text(d / "comparison.md", self.markdown())]
        paths.append(write_csv(d / "comparison.csv", self.summary()))
        paths += write_runs_table(d, self.records)
        data = {
            "command": self.command(),
            "settings": {
                "task": self.settings.task_name,
                "settling_time_s": self.settings.settling_time,
                "ts_s": self.settings.ts,
                "duration_s": self.settings.duration,
                "controls": list(self.settings.controls),
                "nmpc_horizon_s": self.settings.horizon,
            },
            "conditions": [c.describe() for c in self.conditions],
            "seeds": self.seeds,
            "summary": self.summary(),
            "scheduling_gain": self.scheduling_gain(),
            "runs": self.records,
            "runner": {
                "workers": self.workers,
                "wall_time_s": self.wall_time,
                "summed_run_time_s": self.cpu_time,
                "speedup": self.speedup,
            },
            "errors": self.errors,
        }
        paths.append(write_text(d / "comparison.json", json.dumps(data, indent=1, default=_json)))
        return paths


def _bands(task: TrackingTask) -> str:
    """``pitch within ±0.5 deg and altitude within ±5 m``: the banded channels of ``task``."""
    parts = []
    for name, c in task.channels.items():
        if c.band is not None:
            label, factor = metric_label(c.channel)
            parts.append(f"{name} within ±{c.band * factor:.3g} {label.replace('_', '/')}")
    return " and ".join(parts)


def _json(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON: {type(value).__name__}")


def _cell(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, float):
        if math.isnan(v):
            return "–"
        return f"{v:.4g}"
    return str(v)


def compare(
    settings: ComparisonSettings | None = None,
    conditions: Sequence[Condition] | None = None,
    controllers: Sequence[str] | None = None,
    seeds: int = 20,
    workers: int | None = None,
    progress: bool = True,
) -> Comparison:
    """Fly every controller in every condition (see the module docstring).

    Parameters
    ----------
    settings : ComparisonSettings, optional
        Task and controller settings (default :class:`ComparisonSettings`).
    conditions : sequence of Condition, optional
        Default :func:`comparison_conditions` (calm, the paper's gust, W20 = 5 and 10 m/s).
    controllers : sequence of str, optional
        Names of :data:`~airship_casadi.control.registry.CONTROLLERS` (default
        :data:`COMPARED`).
    seeds : int
        Realisations of each stochastic condition (>= 1).
    workers : int, optional
        Processes (default: every core; 1 runs in this process).
    progress : bool
        Draw a progress bar on stderr.

    Returns
    -------
    Comparison
    """
    settings = settings or ComparisonSettings()
    conditions = tuple(conditions or comparison_conditions())
    controllers = tuple(controllers or COMPARED)
    unknown = [c for c in controllers if c not in CONTROLLERS]
    if unknown:
        raise InputError(
            f"unknown controllers {unknown}; controllers are {list(CONTROLLERS.names())}"
        )
    if int(seeds) != seeds or seeds < 1:
        raise InputError(f"seeds must be an integer >= 1, got {seeds!r}")
    scenarios = [
        {
            "controller": key,
            "condition": cond,
            "seed": seed,
            "settings": settings,
            "keep": seed == 0,
        }
        for cond in conditions
        for seed in (range(int(seeds)) if cond.stochastic else (0,))
        for key in controllers
    ]
    workers = min(workers or os.cpu_count() or 1, len(scenarios))
    start = time.perf_counter()
    results = run_scenarios(
        fly,
        scenarios=scenarios,
        workers=workers,
        progress=progress,
        on_error="record",
        label="closed loop",
    )
    wall = time.perf_counter() - start
    failed = [
        f"{r.scenario['controller']} / {r.scenario['condition'].key} / {r.scenario['seed']}: "
        f"{r.error}"
        for r in results
        if not r.ok
    ]
    return Comparison(
        settings,
        conditions,
        controllers,
        int(seeds),
        [r.value for r in results if r.ok],
        wall,
        float(sum(r.seconds for r in results)),
        workers,
        failed,
    )
