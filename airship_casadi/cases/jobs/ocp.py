"""The ``ocp`` job: solve one of the named optimal-control problems, replay the plan.

The settings table ``[ocp]`` names the ``problem`` (``cruise``, ``climb`` or ``gust``,
:mod:`airship_casadi.cases.problems`) and any of its keyword arguments (``n_intervals``,
``horizon``, ``controls``, ``bounds`` …; SI units, rad), ``replay`` (default true) and, for a
problem that takes a previewed wind (``gust``), ``wind_field``: the wind as a field, which
replaces the problem's (the inline form, a TOML file name or a list of part tables,
:mod:`airship_casadi.wind.spec`; a time profile is a uniform field). Each case
starts from the steady flight of its own airship
(:func:`~airship_casadi.cases.problems.steady_start`,
cached per airship in the worker), solves with Ipopt and replays the plan open loop in the
independent simulator (CVODES, :func:`~airship_casadi.ocp.replay.replay`), as ``airship-casadi
ocp`` does; the replay's maxima are taken on its dense samples (at least one a second).

Axis fields: every numeric keyword argument of the problem (e.g. ``horizon``, ``effort_weight``,
``altitude_gain``) and, for the ``gust`` problem, ``gust.amplitude`` (m/s, north),
``gust.length`` (s) and ``gust.start`` (s) of its 1-cosine gust (added to the ``wind_field``
if one is given).

Outputs: ``plan.status``, ``plan.iterations``, ``plan.objective``, ``plan.horizon`` (s),
``plan.fuel_used`` (kg), ``plan.max_constraint_violation``, ``plan.<control>.min|max`` of the free
controls; with the replay ``replay.max_pitch_deviation`` (rad, from the start's pitch),
``replay.max_altitude_deviation`` (m, from the reference path), ``replay.final_altitude`` (m).
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

import numpy as np

from ...errors import InputError
from ...layout import CONTROL_NAMES, unit
from ...ocp.replay import replay
from ...params import AirshipParams
from ...settings import CodegenLike
from ...studies.fields import Field
from ...studies.job import Job, names_list, settings_table, wind_field_of, wind_field_setting
from ...wind.profiles import OneMinusCosineGust
from .. import problems

__all__ = ["OcpPlans"]

#: Keyword arguments of the problems that a spec does not set (the job sets them).
_SET_BY_JOB = ("model", "start", "wind")
_REPLAY_OUTPUTS = (
    "replay.max_pitch_deviation",
    "replay.max_altitude_deviation",
    "replay.final_altitude",
)
_GUST = {
    "gust.amplitude": ("amplitude", "m/s"),
    "gust.length": ("length", "s"),
    "gust.start": ("start", "s"),
}


def _bounds(table: Any, where: str) -> dict[str, list[float]]:
    """The ``bounds`` table (control -> [lo, hi]) as plain floats, or an error naming the key."""
    if not isinstance(table, Mapping):
        raise InputError(f"{where} must be a table control -> [lo, hi], got {table!r}")
    out = {}
    for key, pair in table.items():
        if not (
            isinstance(pair, (list, tuple))
            and len(pair) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in pair)
        ):
            raise InputError(f"{where}.{key} must be [lo, hi] (two numbers), got {pair!r}")
        out[key] = [float(pair[0]), float(pair[1])]
    return out


def _keywords(problem: str) -> dict[str, Any]:
    """The settable keyword arguments of the problem and their defaults."""
    sig = inspect.signature(problems.PROBLEMS[problem])
    return {n: p.default for n, p in sig.parameters.items() if n not in _SET_BY_JOB}


class OcpPlans(Job):
    """A named optimal-control problem per case, with its replay (module docstring)."""

    name = "ocp"
    description = "solve a named optimal-control problem and replay the plan in the simulator"
    outputs = (
        "plan.status",
        "plan.iterations",
        "plan.objective",
        "plan.horizon",
        "plan.fuel_used",
        "plan.max_constraint_violation",
    )
    default_plot = "plan.objective"

    def field(self, name: str, settings: Mapping) -> Field | None:
        """The field ``name``: a numeric keyword argument of the problem, or a ``gust.*`` field
        of the ``gust`` problem; ``settings`` as for :meth:`Job.field`."""
        if name in _GUST and settings["problem"] == "gust":
            return Field(name, float, _GUST[name][1], f"the gust problem's 1-cosine gust {name}")
        default = _keywords(settings["problem"]).get(name)
        if isinstance(default, bool) or not isinstance(default, (int, float)):
            return None
        return Field(name, type(default), unit(name), f"{settings['problem']} argument {name}")

    def default_settings(self, table: Any) -> dict:
        """The problem's keyword arguments and their defaults, and ``replay = true``, for the
        ``problem`` the settings ``table`` names (default ``gust``)."""
        problem = table.get("problem", "gust") if isinstance(table, Mapping) else "gust"
        return {"problem": problem, "replay": True, "wind_field": None, **_keywords(problem)}

    def settings(self, table: Any, where: str, params: AirshipParams) -> dict:
        """The problem and its keyword arguments from the table ``where`` (module docstring);
        ``table`` and ``params`` as for :meth:`Job.settings`."""
        problem = table.get("problem", "gust") if isinstance(table, Mapping) else "gust"
        if problem not in problems.PROBLEMS:
            raise InputError(
                f"{where}.problem must be one of {list(problems.PROBLEMS)}, got {problem!r}"
            )
        s = settings_table(table, where, self.default_settings(table))
        if not isinstance(s["replay"], bool):
            raise InputError(f"{where}.replay must be true or false, got {s['replay']!r}")
        if s["controls"] is not None:  # None: the problem's own free controls
            s["controls"] = names_list(s["controls"], f"{where}.controls", CONTROL_NAMES)
        if s.get("bounds") is not None:
            s["bounds"] = _bounds(s["bounds"], f"{where}.bounds")
        s["wind_field"] = wind_field_setting(s["wind_field"], f"{where}.wind_field")
        takes_wind = "wind" in inspect.signature(problems.PROBLEMS[problem]).parameters
        if s["wind_field"] is not None and not takes_wind:
            raise InputError(f"{where}.wind_field: the {problem} problem takes no wind")
        try:
            model = problems.normal_model(params)
            self._problem(model, problems.steady_start(model), s, {})
        except (InputError, TypeError, ValueError) as exc:
            raise InputError(f"{where}: {exc}") from None
        return s

    def check_values(self, settings: Mapping, values: Mapping[str, Any]) -> None:
        """Gust lengths must be > 0; ``settings`` and ``values`` as for :meth:`Job.check_values`."""
        if values.get("gust.length", 1.0) <= 0:
            raise InputError(f"gust.length must be > 0 s, got {values['gust.length']}")

    def prepare(
        self, params: AirshipParams, settings: Mapping, codegen: CodegenLike, context: Mapping
    ) -> dict:
        """The burning model of ``params`` and its steady start; ``settings``, ``codegen`` and
        ``context`` as for :meth:`Job.prepare`."""
        model = problems.normal_model(params)
        return {"model": model, "start": problems.steady_start(model), "codegen": codegen}

    @staticmethod
    def _problem(model, start, settings: Mapping, values: Mapping):
        kwargs = {k: v for k, v in settings.items() if k not in ("problem", "replay", "wind_field")}
        kwargs.update({k: v for k, v in values.items() if k not in _GUST})
        field = wind_field_of(settings["wind_field"])
        if field is not None:
            kwargs["wind"] = field
        if any(k in values for k in _GUST):
            g = problems.fig7_gust()
            gust = {"amplitude": g.amplitude[0], "start": g.start, "length": g.length}
            gust.update({_GUST[k][0]: v for k, v in values.items() if k in _GUST})
            gust = OneMinusCosineGust([gust["amplitude"], 0.0, 0.0], gust["start"], gust["length"])
            kwargs["wind"] = gust if field is None else field + gust
        return problems.PROBLEMS[settings["problem"]](model, start=start, **kwargs)

    def run(self, prepared: Any, settings: Mapping, values: Mapping[str, Any]) -> dict:
        """Solve, summarise and replay (module docstring); ``prepared``, ``settings`` and
        ``values`` as for :meth:`Job.run`."""
        model = prepared["model"]
        prob = self._problem(model, prepared["start"], settings, values)
        guess = problems.reference_guess(prob) if settings["problem"] == "cruise" else None
        plan = prob.solve(guess=guess, codegen=prepared["codegen"])
        out: dict[str, Any] = {
            "plan.status": plan.stats.status,
            "plan.iterations": plan.stats.iterations,
            "plan.objective": plan.stats.objective,
            "plan.horizon": plan.horizon,
            "plan.fuel_used": plan.fuel_used(),
            "plan.max_constraint_violation": plan.max_constraint_violation,
        }
        for c in plan.free_controls:
            u = plan.control(c)
            out[f"plan.{c}.min"], out[f"plan.{c}.max"] = float(u.min()), float(u.max())
        if settings["replay"]:
            rep = replay(model, plan, prob.x0, wind=prob.wind)
            _, ref_alt = problems.reference_path(model, prob.x0)
            theta0 = float(prob.x0[model.index("theta")])
            out["replay.max_pitch_deviation"] = float(np.abs(rep["theta"] - theta0).max())
            out["replay.max_altitude_deviation"] = float(np.abs(-rep["z"] - ref_alt(rep.t)).max())
            out["replay.final_altitude"] = float(-rep["z"][-1])
        return out

    def has_output(self, name: str, settings: Mapping) -> bool:
        """Whether ``name`` is an output: the plan's outputs, ``plan.<control>.min|max`` and, with
        the replay, the replay's (module docstring); ``settings`` as for :meth:`Job.has_output`."""
        parts = name.split(".")
        return (
            name in self.outputs
            or (settings["replay"] and name in _REPLAY_OUTPUTS)
            or (
                len(parts) == 3
                and parts[:1] == ["plan"]
                and parts[1] in CONTROL_NAMES
                and parts[2] in ("min", "max")
            )
        )

    def unit(self, output: str) -> str:
        """SI unit of ``output`` (module docstring)."""
        units = {
            "plan.horizon": "s",
            "plan.fuel_used": "kg",
            "replay.max_pitch_deviation": "rad",
            "replay.max_altitude_deviation": "m",
            "replay.final_altitude": "m",
        }
        parts = output.split(".")
        if len(parts) == 3 and parts[1] in CONTROL_NAMES:
            return unit(parts[1])
        return units.get(output, "")
