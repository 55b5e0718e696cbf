"""A plug-in from outside the package: one file that adds a transcription, a wind-field type, a
study job and a controller (``tests/package/test_plugins.py`` and
``tests/control/test_control_plugins.py`` run each through the command line and the API).

Loaded with ``airship-casadi --plugin tests/plugins/toy_plugin.py ...``, through the variable
``AIRSHIP_CASADI_PLUGINS`` or with :func:`airship_casadi.registry.load_plugin`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from airship_casadi.control.log import Command
from airship_casadi.control.loop import Controller
from airship_casadi.control.registry import CONTROLLERS
from airship_casadi.errors import InputError, ParameterError
from airship_casadi.ocp.multiple_shooting import MultipleShooting
from airship_casadi.ocp.transcription import TRANSCRIPTIONS
from airship_casadi.params import AirshipParams
from airship_casadi.studies import Field, Job, register_job
from airship_casadi.wind.fields import WindField
from airship_casadi.wind.spec import FIELD_TYPES, FieldType


@dataclass(frozen=True)
class FixedStepShooting(MultipleShooting):
    """Multiple shooting with a fixed number of RK4 steps per control interval, whatever its
    length (the built-in bounds the step length instead)."""

    steps: int = 10
    name = "toy"

    def __post_init__(self) -> None:
        super().__post_init__()
        if isinstance(self.steps, bool) or not isinstance(self.steps, int) or self.steps < 1:
            raise ParameterError(f"steps must be an integer >= 1, got {self.steps!r}")

    def describe(self) -> str:
        return f"toy shooting, {self.steps} RK4 steps per interval"

    def substeps(self, problem) -> int:
        return self.steps


TRANSCRIPTIONS.register(
    "toy", FixedStepShooting, help="toy: multiple shooting with a fixed number of RK4 steps"
)


class VerticalWind(WindField):
    """The same vertical wind everywhere and always: ``up`` m/s upwards (NED: W_D = -up)."""

    def __init__(self, up: float):
        self.up = float(up)

    def params(self) -> np.ndarray:
        return np.array([self.up])

    def structure(self):
        return ("toy_vertical",)

    def velocity(self, pos, t, p, tb):
        return ca.vertcat(0, 0, -p[0])


FIELD_TYPES.register(
    "toy_vertical", FieldType(VerticalWind, ("up",)), help="toy: a constant vertical wind (m/s up)"
)


class CentreOfMass(Job):
    """The airship's centre of mass and mass at a fuel fraction."""

    name = "toy_cm"
    description = "toy: the centre of mass (body x, m) and the mass at a fuel fraction"
    fields: ClassVar[dict[str, Field]] = {
        "fuel_fraction": Field("fuel_fraction", float, "-", "fill of every tank"),
    }
    outputs = ("cm_x", "mass")
    default_plot = "cm_x"

    def check_values(self, settings: Mapping, values: Mapping[str, Any]) -> None:
        ff = values.get("fuel_fraction", 0.0)
        if not 0 <= ff <= 1:
            raise InputError(f"fuel_fraction must lie in [0, 1], got {ff}")

    def run(self, prepared: AirshipParams, settings: Mapping, values: Mapping[str, Any]) -> dict:
        fuel = values.get("fuel_fraction", 1.0) * prepared.capacities()
        mass = prepared.rigid_mass + float(np.sum(fuel)) + float(np.sum(prepared.nominal_air()))
        return {"cm_x": float(prepared.system_cm(fuel)[0]), "mass": mass}

    def unit(self, output: str) -> str:
        return {"cm_x": "m", "mass": "kg"}.get(output, "")


register_job(CentreOfMass())


# ----------------------------------------------------------------------------- a controller
# The toy law is a proportional one on the task's first held channel, acting on the first free
# control: u = u0 - GAIN * error (the others held at the start's). It knows nothing of the
# cruise: it reads the task.
#: Thrust per metre of the held channel's error (N/m for an altitude).
GAIN = 0.05


class ToyController(Controller):
    """``u = u0 - GAIN * error`` of the task's first held channel on its first free control."""

    name = "toy"

    def start(self, task, ts):
        """Remember ``task`` (``ts`` is not needed)."""
        self.task = task
        self.channel = task.hold[0]
        self.acting = task.model.layout.control.index(task.controls[0])

    def __call__(self, t, x, applied):
        """The law at time ``t`` (s) and state ``x``; ``applied`` is not needed."""
        full = self.task.u0.copy()
        full[self.acting] -= GAIN * self.task.error_at(self.channel, t, x)
        return Command(self.task.free_part(full))


def toy(task, settings):
    """The factory of the registry: a :class:`ToyController` (``task`` and ``settings`` unused)."""
    return ToyController()


CONTROLLERS.register("toy", toy, help="a toy proportional law from a plug-in file")
