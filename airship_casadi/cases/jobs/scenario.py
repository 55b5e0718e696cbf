"""The ``scenario`` job: one case of one of the paper's scenarios, summarised over its window.

The settings table ``[scenario]`` names the scenario and case (default ``"gust"``, ``"Normal"``:
:mod:`airship_casadi.cases.scenarios`), the ``channels`` to summarise (default theta, airspeed,
altitude), the ``integrator`` (:class:`~airship_casadi.settings.IntegratorOptions` fields) and
optionally the time ``window`` (s; default the scenario's, e.g. the 100 s gust window) and a
``[scenario.turbulence]`` table (Dryden turbulence, :class:`~airship_casadi.wind.DrydenTurbulence`:
``sigma`` m/s and ``length`` m, one number or three NED values, ``airspeed`` m/s of the flight
through the frozen field, ``n_modes`` sinusoids per axis (default 32), ``seed``) and a
``wind_field`` (a wind field that replaces the case's wind: the inline form, e.g.
``"boundary_layer(speed=5, direction_deg=90)"``, a TOML file name or a list of part tables,
:mod:`airship_casadi.wind.spec`; the airship meets it at its position).

A case flies the scenario's case up to the window start in the case's deterministic wind (that
part is cached in the worker: a Monte Carlo over turbulence seeds flies it once), then through the
window in that wind plus the turbulence. The turbulence is shifted to be calm at the window
start, ``W(t) - W(t_0)``, so the airship enters it without a jump of the wind.

Axis fields: ``fuel_fraction`` (the tanks' fill at the start; it changes the airship, and with it
the scenario's duration), ``gust.amplitude`` (m/s, north), ``gust.length`` (s) and
``gust.start`` (s) of a 1-cosine gust that replaces the case's wind (defaults: the paper's
-10 m/s, 20 s, 500 s; with a ``wind_field``, the gust adds to the field),
``turbulence.seed`` and ``turbulence.sigma`` (m/s, on all three axes).

Outputs per channel ``c`` over the window samples (output step ``dt`` at most 1 s, the gust window
every 0.1 s): ``c.min``, ``c.max``, ``c.mean``, ``c.std``,
``c.final`` (SI units, rad).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

from ...errors import InputError
from ...model import AirshipModel
from ...params import AirshipParams
from ...settings import CodegenLike, IntegratorOptions
from ...simulation import output_channels, simulate
from ...studies.fields import Field
from ...studies.job import Job, names_list, settings_table, wind_field_of, wind_field_setting
from ...trajectory import DENSE_STEP, channel_unit
from ...validation import is_number
from ...wind.profiles import DrydenTurbulence, OneMinusCosineGust, SteadyWind
from ..scenarios import GUST_AMPLITUDE, GUST_LENGTH, GUST_START, SCENARIO_NAMES, scenario

__all__ = ["ScenarioMetrics", "STATISTICS", "TURBULENCE_DEFAULTS"]

#: The summaries of each channel over the window.
STATISTICS = ("min", "max", "mean", "std", "final")
#: Defaults of the turbulence table: MIL-F-8785C's scale above 2000 ft (1750 ft) and light
#: intensity, at the paper's 20 m/s.
TURBULENCE_DEFAULTS = {"sigma": 1.0, "length": 533.4, "airspeed": 20.0, "n_modes": 32, "seed": 0}
_DEFAULTS = {
    "name": "gust",
    "case": "Normal",
    "dt": 1.0,
    "channels": ["theta", "airspeed", "altitude"],
    "integrator": {},
    "window": None,
    "turbulence": None,
    "wind_field": None,
}
_GUST = {"gust.amplitude": GUST_AMPLITUDE, "gust.length": GUST_LENGTH, "gust.start": GUST_START}


def _three(value: Any, where: str) -> list[float]:
    values = [value] * 3 if isinstance(value, (int, float)) else value
    if (
        not isinstance(values, (list, tuple))
        or len(values) != 3
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    ):
        raise InputError(f"{where} must be a number or three numbers (NED), got {value!r}")
    return [float(v) for v in values]


class ScenarioMetrics(Job):
    """A scenario case summarised over its window (module docstring)."""

    name = "scenario"
    description = "fly a case of one of the paper's scenarios; summarise channels over the window"
    fields: ClassVar[dict[str, Field]] = {
        "fuel_fraction": Field("fuel_fraction", float, "-", "fill of every tank at the start"),
        "gust.amplitude": Field("gust.amplitude", float, "m/s", "1-cosine gust, north (NED)"),
        "gust.length": Field("gust.length", float, "s", "duration of the 1-cosine gust"),
        "gust.start": Field("gust.start", float, "s", "start time of the 1-cosine gust"),
        "turbulence.seed": Field("turbulence.seed", int, "", "seed of the Dryden turbulence"),
        "turbulence.sigma": Field("turbulence.sigma", float, "m/s", "turbulence intensity"),
    }
    context_fields = ("fuel_fraction",)
    default_plot = "theta.max"

    def default_settings(self, table: Any) -> dict:
        """The defaults of the settings table (module docstring), whatever the ``table``."""
        return json.loads(json.dumps(_DEFAULTS))

    def settings(self, table: Any, where: str, params: AirshipParams) -> dict:
        """The scenario, case, channels, integrator, window and turbulence of the table
        ``where`` (module docstring), checked against the channels of the model of ``params``;
        ``table`` as for :meth:`Job.settings`."""
        s = settings_table(table, where, self.default_settings(table))
        if s["name"] not in SCENARIO_NAMES:
            raise InputError(
                f"{where}.name must be one of {list(SCENARIO_NAMES)}, got {s['name']!r}"
            )
        dt = s["dt"]
        if not (is_number(dt) and 0 < dt <= DENSE_STEP):
            raise InputError(
                f"{where}.dt must be a number in (0, {DENSE_STEP:g}] s: the window's extremes are "
                f"taken on the output samples; got {dt!r}"
            )
        try:
            sc = scenario(s["name"], params, dt=s["dt"])
            sc.case(s["case"])
            s["integrator"] = dict(IntegratorOptions.of(s["integrator"]).__dict__)
        except (InputError, TypeError) as exc:
            raise InputError(f"{where}: {exc}") from None
        known = ("t", *AirshipModel(params).state_names, *_channels(params))
        s["channels"] = names_list(s["channels"], f"{where}.channels", known)
        if s["window"] is not None:
            lo, hi = _two(s["window"], f"{where}.window")
            if np.count_nonzero((sc.t_grid >= lo) & (sc.t_grid <= hi)) < 2:
                raise InputError(
                    f"{where}.window must hold two output times of the scenario "
                    f"({sc.t_grid[0]:g} to {sc.t_grid[-1]:g} s), got [{lo}, {hi}]"
                )
            s["window"] = [lo, hi]
        if s["turbulence"] is not None:
            s["turbulence"] = _turbulence(s["turbulence"], f"{where}.turbulence")
        s["wind_field"] = wind_field_setting(s["wind_field"], f"{where}.wind_field")
        return s

    def unused_settings(
        self, settings: Mapping, given: Iterable[str], axes: Mapping[str, Sequence]
    ) -> dict[str, str]:
        """A ``turbulence`` table's ``seed`` or ``sigma`` that the axis of the same name sets in
        every case (``settings``, ``given`` and ``axes`` as for :meth:`Job.unused_settings`)."""
        table = settings["turbulence"] if "turbulence" in given else None
        if table is None:
            return {}
        defaults = _turbulence({}, "turbulence")
        return {
            f"turbulence.{key}": f"the axis turbulence.{key} sets it in every case"
            for key in ("seed", "sigma")
            if f"turbulence.{key}" in axes and table[key] != defaults[key]
        }

    def check_values(self, settings: Mapping, values: Mapping[str, Any]) -> None:
        """The fuel fraction must lie in [0, 1], gust lengths be > 0, intensities >= 0
        (``settings`` and ``values`` as for :meth:`Job.check_values`)."""
        rules = {
            "fuel_fraction": (lambda v: 0 <= v <= 1, "lie in [0, 1]"),
            "gust.length": (lambda v: v > 0, "be > 0 s"),
            "turbulence.sigma": (lambda v: v >= 0, "be >= 0 m/s"),
        }
        for name, value in values.items():
            ok, text = rules.get(name, (lambda v: True, ""))
            if not ok(value):
                raise InputError(f"{name} must {text}, got {value}")

    def prepare(
        self, params: AirshipParams, settings: Mapping, codegen: CodegenLike, context: Mapping
    ) -> dict:
        """The scenario of ``params`` filled to ``context["fuel_fraction"]`` (if given), and an
        empty cache of window-start states; ``settings``, ``codegen`` as for
        :meth:`Job.prepare`."""
        if "fuel_fraction" in context:
            ff = context["fuel_fraction"]
            params = params.with_fuel(ff * params.capacities())
        sc = scenario(settings["name"], params, dt=settings["dt"])
        return {
            "scenario": sc,
            "case": sc.case(settings["case"]),
            "codegen": codegen,
            "starts": {},
            "field": wind_field_of(settings["wind_field"]),
        }

    def run(self, prepared: Any, settings: Mapping, values: Mapping[str, Any]) -> dict:
        """Fly the case and summarise the window (module docstring); ``prepared``, ``settings``
        and ``values`` as for :meth:`Job.run`."""
        sc, case = prepared["scenario"], prepared["case"]
        lo, hi = settings["window"] or sc.window
        inside = (sc.t_grid >= lo) & (sc.t_grid <= hi)
        t_window = sc.t_grid[inside]
        field = prepared["field"]
        wind = case.wind if field is None else field
        if any(k in values for k in _GUST):
            g = {k: values.get(k, v) for k, v in _GUST.items()}
            gust = OneMinusCosineGust(
                [g["gust.amplitude"], 0.0, 0.0], g["gust.start"], g["gust.length"]
            )
            wind = gust if field is None else field + gust
        options = {"integrator": settings["integrator"], "codegen": prepared["codegen"]}
        x_start = self._window_start(prepared, wind, t_window[0], options)
        turbulence = settings["turbulence"]
        if turbulence is None and any(k.startswith("turbulence.") for k in values):
            turbulence = _turbulence({}, "turbulence")
        if turbulence is not None:
            t = dict(turbulence)
            if "turbulence.sigma" in values:
                t["sigma"] = [values["turbulence.sigma"]] * 3
            t["seed"] = values.get("turbulence.seed", t["seed"])
            dryden = DrydenTurbulence(
                t["sigma"], t["length"], t["airspeed"], t["seed"], t["n_modes"]
            )
            calm_start = SteadyWind(-dryden.evaluate(np.array([t_window[0]]))[0][0])
            wind = dryden + calm_start if wind is None else wind + dryden + calm_start
        traj = simulate(case.model, x_start, t_window, controls=case.controls, wind=wind, **options)
        out: dict[str, Any] = {}
        for ch in settings["channels"]:
            v = traj[ch]
            stats = (v.min(), v.max(), v.mean(), v.std(), v[-1])
            out.update({f"{ch}.{s}": float(x) for s, x in zip(STATISTICS, stats)})
        return out

    @staticmethod
    def _window_start(prepared: dict, wind, t0: float, options: dict) -> np.ndarray:
        """The case's state at the window start ``t0`` (its initial state if the window starts
        the run), flown in ``wind`` only if that acts before ``t0``; cached per wind."""
        sc, case = prepared["scenario"], prepared["case"]
        before = sc.t_grid[sc.t_grid <= t0]
        if before.size < 2:
            return case.x0
        calm_before = isinstance(wind, OneMinusCosineGust) and wind.start >= t0
        acts = wind is not None and not calm_before
        key = (wind.structure(), tuple(wind.params())) if acts else None
        if key not in prepared["starts"]:
            pre = simulate(
                case.model,
                case.x0,
                before,
                controls=case.controls,
                wind=wind if acts else None,
                **options,
            )
            prepared["starts"][key] = pre.matrix(case.model.state_names)[-1]
        return prepared["starts"][key]

    def has_output(self, name: str, settings: Mapping) -> bool:
        """Whether ``name`` is an output: ``<channel>.<statistic>`` of a summarised channel
        (``theta.max``); ``settings`` as for :meth:`Job.has_output`."""
        channel, _, statistic = name.rpartition(".")
        return channel in settings["channels"] and statistic in STATISTICS

    def unit(self, output: str) -> str:
        """SI unit of ``output``: the unit of its channel."""
        return channel_unit(output.rsplit(".", 1)[0])


def _turbulence(table: Any, where: str) -> dict:
    """The turbulence table ``table`` over :data:`TURBULENCE_DEFAULTS`, checked, with sigma and
    length as three NED values."""
    t = settings_table(table, where, TURBULENCE_DEFAULTS)
    t["sigma"] = _three(t["sigma"], f"{where}.sigma")
    t["length"] = _three(t["length"], f"{where}.length")
    try:
        DrydenTurbulence(t["sigma"], t["length"], t["airspeed"], t["seed"], t["n_modes"])
    except (InputError, TypeError) as exc:
        raise InputError(f"{where}: {exc}") from None
    return t


def _channels(params: AirshipParams) -> list[str]:
    model = AirshipModel(params)
    return [*model.control_names, *model.wind_names, *(c for c, *_ in output_channels(model))]


def _two(value: Any, where: str) -> tuple[float, float]:
    if (
        not isinstance(value, (list, tuple))
        or len(value) != 2
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        or not value[0] < value[1]
    ):
        raise InputError(f"{where} must be [start, end] in s with start < end, got {value!r}")
    return float(value[0]), float(value[1])
