"""A controller from outside the package: a plug-in file that registers ``toy`` in the controller
registry (loaded with ``AIRSHIP_CASADI_PLUGINS`` or ``airship_casadi.registry.load_plugin``).

The toy law is a proportional one on the task's first held channel, acting on the first free
control: ``u = u0 - GAIN * error`` (the others held at the start's). It knows nothing of the
cruise: it reads the task.
"""

from __future__ import annotations

from airship_casadi.control.log import Command
from airship_casadi.control.loop import Controller
from airship_casadi.control.registry import CONTROLLERS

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
