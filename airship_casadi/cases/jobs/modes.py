"""The ``modes`` job: trim, linearise there and name the modes — one point of a stability map.

Each case solves a :class:`~airship_casadi.trim.TrimSpec` (the settings table ``[modes]`` holds
its fields: targets, free and fixed controls, bounds, wind, masses; the axes may set
``fuel_fraction``, ``air_fraction``, the targets and ``controls.<name>``), linearises the burning
model at the trim, drops position, heading and fuel, and names the modes
(:mod:`airship_casadi.modes`), exactly as ``airship-casadi modes`` does. Every case starts from
the trimmer's own initial guess, never from another case, so a case's row does not depend on
which worker ran it or in what order.

A ``wind_field`` setting (the inline form, a TOML file name or a list of part tables,
:mod:`airship_casadi.wind.spec`) trims in that steady field instead of the constant ``wind``
(:func:`~airship_casadi.field_trim.trim_in_field`, at north = east = 0 and t = 0) and
linearises with the field's gradient (:class:`~airship_casadi.field_trim.FieldLinearizer`).

Outputs: ``trim.<state>`` (phi … r and the masses), ``trim.<control>``, ``trim.airspeed``,
``trim.alpha``, ``trim.beta``, ``trim.flight_path_angle``, ``trim.total_mass``, ``trim.cm_x|y|z``,
``trim.solver``, ``trim.iterations``, ``trim.residual``; ``modes.stable`` (every eigenvalue in
the left half-plane), ``modes.max_real`` (the largest real part, 1/s); and per mode name (spaces
as underscores, e.g. ``pitch_pendulum``) its ``.damping``, ``.frequency`` (natural, rad/s),
``.real`` (1/s) and ``.imag`` (rad/s). Where a name occurs twice in one case the least stable of
them (largest real part) is reported.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from typing import Any, ClassVar

from ...errors import InputError
from ...field_trim import FieldLinearizer, trim_in_field
from ...layout import CONTROL_NAMES, SystemLayout, system_layout, unit
from ...linearize import Linearizer, linearize_trims
from ...model import AirshipModel
from ...modes import modes_of
from ...params import AirshipParams
from ...settings import CodegenLike
from ...studies.fields import Field
from ...studies.job import Job, settings_table, wind_field_of, wind_field_setting
from ...trim import Trimmer, TrimSpec
from ...trim.sweep import DERIVED_COLUMNS

__all__ = ["TrimModes", "DROPPED", "MODE_ATTRIBUTES"]

#: States dropped before the modal analysis (as ``airship-casadi modes``).
DROPPED = ("position", "heading", "fuel")
#: The outputs of each mode and their units.
MODE_ATTRIBUTES = {
    "damping": "",
    "frequency": "rad/s",
    "real": "1/s",
    "imag": "rad/s",
}
_TRIM_STATES = ("phi", "theta", "u", "v", "w", "p", "q", "r")
#: The states a trim is given, not solved for (not reported).
_GIVEN = ("x", "y", "z", "psi")
#: The settings: every field of TrimSpec but its layout (the airship's), as plain data.
_DEFAULTS = {
    f.name: json.loads(
        json.dumps(f.default_factory() if callable(f.default_factory) else f.default)
    )
    for f in dataclasses.fields(TrimSpec)
    if f.name != "layout"
}
_DEFAULTS["wind_field"] = None
_DERIVED_UNITS = {
    "airspeed": "m/s",
    "alpha": "rad",
    "beta": "rad",
    "flight_path_angle": "rad",
    "total_mass": "kg",
    "cm_x": "m",
    "cm_y": "m",
    "cm_z": "m",
}


def _trim_spec(settings: Mapping, values: Mapping[str, Any], layout: SystemLayout) -> TrimSpec:
    request = {k: v for k, v in settings.items() if k not in ("controls", "wind_field")}
    controls = dict(settings["controls"])
    for name, value in values.items():
        if name.startswith("controls."):
            controls[name.split(".", 1)[1]] = value
        else:
            request[name] = value
    return TrimSpec(**request, controls=controls, layout=layout)


class TrimModes(Job):
    """Trim + modes of one airship and request per case (module docstring)."""

    name = "modes"
    description = "trim, linearise the burning model there and name its modes"
    fields: ClassVar[dict[str, Field]] = {
        "fuel_fraction": Field("fuel_fraction", float, "-", "fuel in every tank / capacity"),
        "airspeed": Field("airspeed", float, "m/s", "trim target airspeed"),
        "flight_path_angle": Field("flight_path_angle", float, "rad", "trim target, climb > 0"),
        "sideslip": Field("sideslip", float, "rad", "trim target sideslip"),
        "turn_rate": Field("turn_rate", float, "rad/s", "trim target turn rate"),
        "heading": Field("heading", float, "rad", "yaw angle of the trim (matters with wind)"),
        "air_fraction": Field("air_fraction", float, "-", "air in every ballonet / capacity"),
        "total_fuel": Field("total_fuel", float, "kg", "trim target: total fuel mass"),
    }
    outputs = (
        *(f"trim.{n}" for n in _TRIM_STATES + CONTROL_NAMES + DERIVED_COLUMNS),
        "trim.solver",
        "trim.iterations",
        "trim.residual",
        "modes.stable",
        "modes.max_real",
    )
    default_plot = "pitch_pendulum.damping"

    def field(self, name: str, settings: Mapping) -> Field | None:
        """The field ``name``: a fixed control ``controls.<control>`` (N or rad) or one of
        ``fields``; ``settings`` as for :meth:`Job.field`."""
        if name.startswith("controls.") and name.split(".", 1)[1] in CONTROL_NAMES:
            control = name.split(".", 1)[1]
            return Field(name, float, unit(control), f"fixed value of the control {control}")
        return self.fields.get(name)

    def default_settings(self, table: Any) -> dict:
        """The defaults of the settings table (module docstring), whatever the ``table``."""
        return json.loads(json.dumps(_DEFAULTS))

    def settings(self, table: Any, where: str, params: AirshipParams) -> dict:
        """The trim request of the table ``where`` (the fields of
        :class:`~airship_casadi.trim.TrimSpec`, SI units, rad), checked; ``table`` and
        ``params`` as for :meth:`Job.settings`."""
        s = settings_table(table, where, self.default_settings(table))
        field = wind_field_setting(s.pop("wind_field"), f"{where}.wind_field")
        if field is not None and "wind" in (table or {}):
            raise InputError(f"{where}: give the wind or the wind_field, not both")
        try:
            spec = Trimmer(params).bind(TrimSpec(**s, layout=system_layout(params)))
        except (InputError, TypeError) as exc:
            raise InputError(f"{where}: {exc}") from None
        return {
            **s,
            "wind_field": field,
            "free": list(spec.free),
            "controls": dict(spec.controls),
            "bounds": {k: list(v) for k, v in spec.bounds.items()},
            "wind": list(spec.wind),
            "masses": dict(spec.masses),
        }

    def check_values(self, settings: Mapping, values: Mapping[str, Any]) -> None:
        """Each of ``values`` must be a valid trim field (the fuel fraction in [0, 1], the
        targets in range); ``settings`` as for :meth:`Job.check_values`."""
        TrimSpec(**{k: v for k, v in values.items() if not k.startswith("controls.")})

    def prepare(
        self, params: AirshipParams, settings: Mapping, codegen: CodegenLike, context: Mapping
    ) -> tuple[Trimmer, Linearizer | FieldLinearizer]:
        """A :class:`~airship_casadi.trim.Trimmer` and a linearizer of the burning model of
        ``params`` (in the ``wind_field`` if one is set); ``settings``, ``codegen`` and
        ``context`` as for :meth:`Job.prepare`."""
        model = AirshipModel(params)
        field = wind_field_of(settings["wind_field"])
        if field is None:
            return Trimmer(params, codegen=codegen), Linearizer(model, codegen=codegen)
        return Trimmer(params, codegen=codegen), FieldLinearizer(model, field, codegen=codegen)

    def run(self, prepared: Any, settings: Mapping, values: Mapping[str, Any]) -> dict:
        """Trim, linearise and name the modes (module docstring); ``prepared``, ``settings`` and
        ``values`` as for :meth:`Job.run`."""
        trimmer, linearizer = prepared
        spec = _trim_spec(settings, values, trimmer.model.layout)
        if isinstance(linearizer, FieldLinearizer):
            trim = trim_in_field(trimmer, spec, linearizer.field)
            lm = linearizer.at(trim.x, trim.u, fuel_fraction=[trim.fuel_fraction])
        else:
            trim = trimmer.solve(spec)
            lm = linearize_trims([trim], linearizer)
        lm = lm.reduce(DROPPED)
        out: dict[str, Any] = {f"trim.{n}": v for n, v in trim.state.items() if n not in _GIVEN}
        out.update({f"trim.{n}": v for n, v in trim.control.items()})
        cm = trim.derived["cm"]
        out.update(
            {f"trim.{n}": float(trim.derived[n]) for n in DERIVED_COLUMNS if n in trim.derived}
        )
        out.update({f"trim.cm_{a}": float(c) for a, c in zip("xyz", cm)})
        out.update(
            {
                "trim.solver": trim.solver,
                "trim.iterations": trim.iterations,
                "trim.residual": trim.residual,
            }
        )
        modes = modes_of(lm)[0]
        out["modes.max_real"] = max(m.eigenvalue.real for m in modes)
        out["modes.stable"] = out["modes.max_real"] < 0
        for m in sorted(modes, key=lambda m: m.eigenvalue.real):  # the least stable one last
            key = m.name.replace(" ", "_")
            out[f"{key}.damping"] = m.damping
            out[f"{key}.frequency"] = m.natural_frequency
            out[f"{key}.real"] = m.eigenvalue.real
            out[f"{key}.imag"] = m.eigenvalue.imag
        return out

    def has_output(self, name: str, settings: Mapping) -> bool:
        """Whether ``name`` is an output: the declared outputs, any ``trim.<name>`` (every trimmed
        state and control) and ``<mode>.<attribute>`` of a named mode (``pitch_pendulum.damping``);
        ``settings`` as for :meth:`Job.has_output`."""
        group, _, attribute = name.rpartition(".")
        return (
            name in self.outputs
            or (group == "trim" and bool(attribute))
            or (bool(group) and group != "trim" and attribute in MODE_ATTRIBUTES)
        )

    def unit(self, output: str) -> str:
        """SI unit of ``output`` (module docstring)."""
        group, _, name = output.partition(".")
        if group == "trim":
            return _DERIVED_UNITS.get(name) or unit(name)
        if group == "modes":
            return "1/s" if name == "max_real" else ""
        return MODE_ATTRIBUTES.get(name, "")
