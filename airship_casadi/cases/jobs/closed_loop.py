"""The ``closed_loop`` job: one controller flying a tracking task through the fuel burn.

The settings table ``[closed_loop]`` names the ``task`` (a name of
:data:`airship_casadi.cases.tasks.TASKS`, default ``cruise``), the ``controller`` (a name of
:data:`airship_casadi.control.registry.CONTROLLERS`: ``uncontrolled``, ``fixed-lqr``,
``scheduled-lqr``, ``nmpc``, ``rti`` or a plug-in's; default ``scheduled-lqr``), the
``condition`` (``calm``, ``gust`` or ``turbulence``, :class:`~airship_casadi.control.Condition`,
with ``w20`` in m/s and ``gust`` as [amplitude m/s, start s, length s], default the paper's; the
turbulence's ``scales``, ``"start"`` or ``"altitude"``, and for the latter ``altitudes``, the band
[low m, high m] whose scales are followed, default ``[]``: the band of the start altitude), the
task's ``duration``, ``controls`` and the controller's
sample time ``ts`` and NMPC ``horizon`` (s), the trajectory's ``output_step`` (s), the
turbulence ``seed`` and the ``settling_time`` (s) splitting the transient from the
steady-state metrics. Each case builds the task of its own airship (the cruise,
:func:`~airship_casadi.cases.cruise.cruise_task`: its steady start, its no-burn path; another
task through its builder, given the airship's model when the builder takes a ``model``; a
builder without one flies its own airship, and a job that changes the airship is refused for
it), cached in the worker with the controllers built for it, flies it — in the task's own wind
added to the condition where it has one (a mission's boundary layer,
:func:`~airship_casadi.cases.missions.in_mission_wind`) — with
:func:`~airship_casadi.control.run_closed_loop` and reports
:func:`~airship_casadi.control.run_metrics`. A controller is reset at the start of every run,
so no case depends on another — except where the NMPC misses its real-time deadline and falls
back (``loop.fallbacks`` counts it): that depends on the machine's speed, not on the inputs.

Axis fields: ``controller`` (a name), ``turbulence.seed`` and ``turbulence.w20`` (m/s; the
``turbulence`` condition), ``gust.amplitude`` (m/s, north), ``gust.start`` and ``gust.length``
(s; the ``gust`` condition), and the parameter paths (the airship, hence the task and the
controllers' designs).

Outputs: the metrics as ``loop.<name>``, their units in their names (``loop.max_pitch_error_deg``,
``loop.rms_altitude_error_m``, ``loop.fuel_used_kg``, ``loop.within_band`` …), without the
wall-clock ones (the controller's solve times, the run time): they measure the machine, not the
flight.
"""

from __future__ import annotations

import inspect
import json
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

from ...control.conditions import DRYDEN_SCALES, Condition
from ...control.defaults import (
    DEFAULT_CONTROLLER,
    DEFAULT_HORIZON,
    DEFAULT_OUTPUT_STEP,
    DEFAULT_TS,
)
from ...control.loop import run_closed_loop
from ...control.metrics import DEFAULT_SETTLING_TIME, run_metrics
from ...control.registry import CONTROLLERS, ControllerSettings, build_controller
from ...errors import InputError
from ...params import AirshipParams
from ...settings import CodegenLike
from ...studies.fields import Field
from ...studies.job import Job, names_list, settings_table
from ...trajectory import DENSE_STEP
from ...validation import is_number
from ..cruise import CRUISE_DURATION, HEADLINE_METRICS, PAPER_GUST, TASK_CONTROLS
from ..missions import in_mission_wind
from ..problems import normal_model
from ..tasks import TASKS

__all__ = [
    "ClosedLoop",
    "WALL_CLOCK_METRICS",
    "MAX_SAMPLES",
    "CONDITION_KINDS",
    "job_task",
    "case_condition",
]

#: Most controller steps or trajectory samples of one case (duration / ts, duration /
#: output_step).
MAX_SAMPLES = 1_000_000

#: Metrics that measure the machine, not the flight (left out of the table), and labels that
#: repeat the inputs.
WALL_CLOCK_METRICS = (
    "solve_time_median_ms",
    "solve_time_p99_ms",
    "solve_time_max_ms",
    "wall_time_s",
    "controller",
    "controller_key",
    "condition",
    "seed",
)
#: The conditions a case may fly (a wind field is for the command line and the API).
CONDITION_KINDS = ("calm", "gust", "turbulence")
_DEFAULTS = {
    "controller": DEFAULT_CONTROLLER,
    "condition": "calm",
    "w20": 5.0,
    "gust": list(PAPER_GUST),
    "duration": CRUISE_DURATION,
    "controls": ["T_main", "delta_e"],
    "ts": DEFAULT_TS,
    "horizon": DEFAULT_HORIZON,
    "output_step": DEFAULT_OUTPUT_STEP,
    "seed": 0,
    "task": "cruise",
    "settling_time": DEFAULT_SETTLING_TIME,
    "scales": "start",
    "altitudes": [],
}
_GUST = ("gust.amplitude", "gust.start", "gust.length")
#: The metric names of :func:`~airship_casadi.control.run_metrics`.
_METRIC = re.compile(
    r"((transient|steady)_)?(max|rms)_\w+_error_\w+|final_\w+_error_\w+|within_band|"
    r"settled_\w+_s|settling_time_s|"
    r"fuel_used_kg|iterations_median|fallbacks|steps|ts_s|duration_s|partial|"
    r"rms_\w+_effort_\w+|\w+_variation_\w+|\w+_time_(on_bounds|rate_limited)_s"
)


@dataclass(frozen=True)
class _ControllerField(Field):
    """The ``controller`` field: a name of the controller registry, read when a value is checked
    (so that a plug-in's controllers count)."""

    def coerce(self, value: Any, where: str) -> str:
        """``value`` checked as a registered controller's name (``where``: the spec key)."""
        value = super().coerce(value, where)
        if value not in CONTROLLERS:
            raise InputError(f"{where} must be one of {list(CONTROLLERS.names())}, got {value!r}")
        return value


def job_task(settings: Mapping, params: AirshipParams):
    """The task the job's checked ``settings`` fly with the airship ``params`` (module
    docstring: a builder without a ``model`` flies its own airship, which must be ``params``).

    Parameters
    ----------
    settings : mapping
        The job's settings (:meth:`ClosedLoop.settings`).
    params : AirshipParams
        The study's airship.

    Returns
    -------
    TrackingTask
    """
    name = settings["task"]
    builder = TASKS.get(name)
    model = normal_model(params)
    if "model" in inspect.signature(builder).parameters:
        return builder(settings["controls"], settings["duration"], model=model)
    task = builder(settings["controls"], settings["duration"])
    if task.model.params != model.params:
        raise InputError(
            f"the task {name!r} flies its own airship (its builder takes no model): the job "
            "cannot change the airship's parameters for it"
        )
    return task


def _condition(settings: Mapping, values: Mapping[str, Any]) -> Condition:
    kind = settings["condition"]
    if kind == "turbulence":
        band = tuple(settings["altitudes"]) or None
        w20 = values.get("turbulence.w20", settings["w20"])
        return Condition(kind, w20=w20, scales=settings["scales"], altitudes=band)
    if kind == "gust":
        gust = [values.get(k, v) for k, v in zip(_GUST, settings["gust"])]
        return Condition(kind, gust=tuple(gust))
    return Condition(kind)


def case_condition(settings: Mapping, values: Mapping[str, Any], task) -> Condition:
    """The condition a case flies: the job's ``settings`` with the case's ``values`` (its axis
    fields), in the ambient wind of ``task`` where it has one
    (:func:`~airship_casadi.cases.missions.in_mission_wind`).

    Parameters
    ----------
    settings : mapping
        The job's settings (:meth:`ClosedLoop.settings`).
    values : mapping
        The case's values (axis name -> value).
    task : TrackingTask
        The task flown (:func:`job_task`).

    Returns
    -------
    Condition
    """
    return in_mission_wind(task, _condition(settings, values))


class ClosedLoop(Job):
    """A closed-loop cruise per case (module docstring)."""

    name = "closed_loop"
    description = "fly a tracking task with a controller through the fuel burn; its metrics"
    fields: ClassVar[dict[str, Field]] = {
        "controller": _ControllerField("controller", str, "", "controller name"),
        "turbulence.seed": Field("turbulence.seed", int, "", "seed of the Dryden turbulence"),
        "turbulence.w20": Field("turbulence.w20", float, "m/s", "wind speed at 20 ft, W20"),
        "gust.amplitude": Field("gust.amplitude", float, "m/s", "1-cosine gust, north (NED)"),
        "gust.start": Field("gust.start", float, "s", "start time of the 1-cosine gust"),
        "gust.length": Field("gust.length", float, "s", "duration of the 1-cosine gust"),
    }
    outputs = tuple(f"loop.{m}" for m in HEADLINE_METRICS) + ("loop.within_band",)
    default_plot = "loop.max_pitch_error_deg"

    def default_settings(self, table: Any) -> dict:
        """The defaults of the settings table (module docstring), whatever the ``table``."""
        return json.loads(json.dumps(_DEFAULTS))

    def settings(self, table: Any, where: str, params: AirshipParams) -> dict:
        """The controller, condition, task and sample times of the table ``where`` (module
        docstring), checked; ``table`` and ``params`` as for :meth:`Job.settings`."""
        s = settings_table(table, where, self.default_settings(table))
        if s["controller"] not in CONTROLLERS:
            raise InputError(
                f"{where}.controller must be one of {list(CONTROLLERS.names())}, got "
                f"{s['controller']!r}"
            )
        if s["task"] not in TASKS:
            raise InputError(
                f"{where}.task must be one of {list(TASKS.names())}, got {s['task']!r}"
            )
        if s["condition"] not in CONDITION_KINDS:
            raise InputError(
                f"{where}.condition must be one of {list(CONDITION_KINDS)}, got {s['condition']!r}"
            )
        s["controls"] = names_list(s["controls"], f"{where}.controls", TASK_CONTROLS)
        step = s["output_step"]
        if not (is_number(step) and 0 < step <= DENSE_STEP):
            raise InputError(
                f"{where}.output_step must be a number in (0, {DENSE_STEP:g}] s: the run's "
                f"metrics are measured on its samples; got {step!r}"
            )
        if not isinstance(s["gust"], list) or len(s["gust"]) != 3:
            raise InputError(
                f"{where}.gust must be [amplitude m/s, start s, length s], got {s['gust']!r}"
            )
        s["gust"] = [
            Field(f"{where}.gust").coerce(v, f"{where}.gust[{i}]") for i, v in enumerate(s["gust"])
        ]
        for key in ("ts", "duration", "horizon", "output_step"):
            s[key] = Field(key, float, "s").coerce(s[key], f"{where}.{key}")
            if s[key] <= 0:
                raise InputError(f"{where}.{key} must be > 0 s, got {s[key]!r}")
        if s["ts"] > s["duration"]:
            raise InputError(
                f"{where}.ts must be at most the duration ({s['duration']:g} s), got {s['ts']!r}"
            )
        for key in ("ts", "output_step"):
            if s["duration"] / s[key] > MAX_SAMPLES:
                raise InputError(
                    f"{where}: duration / {key} = {s['duration'] / s[key]:.3g} samples per case, "
                    f"more than {MAX_SAMPLES:g}: shorten the duration or lengthen {key}"
                )
        s["w20"] = Field("w20", float, "m/s").coerce(s["w20"], f"{where}.w20")
        s["seed"] = Field("seed", int).coerce(s["seed"], f"{where}.seed")
        s["settling_time"] = Field("settling_time", float, "s").coerce(
            s["settling_time"], f"{where}.settling_time"
        )
        if s["settling_time"] < 0:
            raise InputError(f"{where}.settling_time must be >= 0 s, got {s['settling_time']!r}")
        if s["scales"] not in DRYDEN_SCALES:
            raise InputError(
                f"{where}.scales must be one of {list(DRYDEN_SCALES)}, got {s['scales']!r}"
            )
        if not isinstance(s["altitudes"], list) or len(s["altitudes"]) not in (0, 2):
            raise InputError(
                f"{where}.altitudes must be [] or [low m, high m], got {s['altitudes']!r}"
            )
        if s["altitudes"] and s["scales"] != "altitude":
            raise InputError(f"{where}.altitudes needs scales = 'altitude'")
        s["altitudes"] = [
            Field(f"{where}.altitudes", float, "m").coerce(v, f"{where}.altitudes[{i}]")
            for i, v in enumerate(s["altitudes"])
        ]
        if s["condition"] == "gust":
            try:
                self.check_values(s, {})
            except InputError as exc:
                raise InputError(f"{where}.gust: {exc}") from None
        try:
            condition = _condition(s, {})
            ControllerSettings(ts=s["ts"], horizon=s["horizon"])
            task = job_task(s, params)
            if condition.kind == "turbulence":  # its scales' band within the model's range
                condition.wind(task.start_altitude, task.start_airspeed)
        except (InputError, TypeError, ValueError) as exc:
            raise InputError(f"{where}: {exc}") from None
        return s

    def unused_settings(
        self, settings: Mapping, given: Iterable[str], axes: Mapping[str, Sequence]
    ) -> dict[str, str]:
        """The settings in ``given`` that no case uses and why: ``horizon`` without a predictive
        controller (nmpc, rti), ``seed`` and ``w20`` without turbulence, ``gust`` without the gust
        condition (``settings`` and ``axes`` as for :meth:`Job.unused_settings`)."""
        controllers = set(axes.get("controller", [settings["controller"]]))
        kind = settings["condition"]
        rules = {
            "horizon": (
                bool({"nmpc", "rti"} & controllers),
                "only the predictive controllers nmpc and rti have a horizon",
            ),
            "seed": (kind == "turbulence", "only the turbulence condition has a seed"),
            "w20": (kind == "turbulence", "only the turbulence condition has w20"),
            "gust": (kind == "gust", "only the gust condition has a gust"),
            "scales": (kind == "turbulence", "only the turbulence condition has scales"),
            "altitudes": (kind == "turbulence", "only the turbulence condition has altitudes"),
        }
        return {k: why for k, (used, why) in rules.items() if k in given and not used}

    def has_output(self, name: str, settings: Mapping) -> bool:
        """Whether ``name`` is an output: ``loop.<metric>`` of a metric the table keeps (module
        docstring); ``settings`` as for :meth:`Job.has_output`."""
        metric = name.removeprefix("loop.")
        return (
            name != metric and metric not in WALL_CLOCK_METRICS and bool(_METRIC.fullmatch(metric))
        )

    def check_values(self, settings: Mapping, values: Mapping[str, Any]) -> None:
        """Turbulence fields need the ``turbulence`` condition and gust fields the ``gust``
        condition; the values must make a valid condition, with the gust starting within the
        flight (``settings`` and ``values`` as for :meth:`Job.check_values`)."""
        for name in values:
            needs = name.split(".")[0] if name.split(".")[0] in ("turbulence", "gust") else None
            if needs and settings["condition"] != needs:
                raise InputError(
                    f"{name} needs condition = {needs!r} in the job's table, not "
                    f"{settings['condition']!r}"
                )
        _condition(settings, values)
        start = values.get("gust.start", settings["gust"][1])
        if settings["condition"] == "gust" and start >= settings["duration"]:
            raise InputError(
                f"gust.start = {start:g} s is after the end of the flight (duration "
                f"{settings['duration']:g} s): the gust would never act"
            )

    def prepare(
        self, params: AirshipParams, settings: Mapping, codegen: CodegenLike, context: Mapping
    ) -> dict:
        """The task of ``params`` (module docstring) and an empty cache of controllers built
        for it; ``settings``, ``codegen`` and ``context`` as for :meth:`Job.prepare`."""
        task = job_task(settings, params)
        control = ControllerSettings(ts=settings["ts"], horizon=settings["horizon"])
        return {"task": task, "settings": control, "codegen": codegen, "controllers": {}}

    def run(self, prepared: Any, settings: Mapping, values: Mapping[str, Any]) -> dict:
        """Fly the case and report its metrics (module docstring); ``prepared``, ``settings``
        and ``values`` as for :meth:`Job.run`."""
        key = values.get("controller", settings["controller"])
        task, control = prepared["task"], prepared["settings"]
        if key not in prepared["controllers"]:
            prepared["controllers"][key] = build_controller(key, task, control)
        result = run_closed_loop(
            task,
            prepared["controllers"][key],
            case_condition(settings, values, task),
            seed=values.get("turbulence.seed", settings["seed"]),
            ts=control.ts,
            output_step=settings["output_step"],
            codegen=prepared["codegen"],
        )
        metrics = run_metrics(result, settings["settling_time"])
        return {f"loop.{k}": v for k, v in metrics.items() if k not in WALL_CLOCK_METRICS}

    def unit(self, output: str) -> str:
        """SI unit of ``output``, read off its name (``…_deg``, ``…_m``, ``…_m_s``, ``…_kg``,
        ``…_s``, ``…_N``)."""
        for suffix, unit in (("_m_s", "m/s"), ("_deg", "deg"), ("_kg", "kg"), ("_N", "N")):
            if output.endswith(suffix):
                return unit
        for suffix, unit in (("_m", "m"), ("_s", "s")):
            if output.endswith(suffix):
                return unit
        return ""
