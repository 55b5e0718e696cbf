"""The named tracking tasks (:class:`~airship_casadi.control.task.TrackingTask`) by name:
:data:`TASKS`, a :class:`~airship_casadi.registry.Registry` of builders
``builder(controls, duration) -> TrackingTask``, registered by path (listing the names — the
command line's ``--task`` choices — imports nothing heavy).

* ``cruise`` — the paper's cruise, :func:`airship_casadi.cases.cruise.cruise_task`;
* ``level-flight`` — level flight through the burn,
  :func:`airship_casadi.cases.level_flight.level_task`.

Examples
--------
>>> TASKS.names()
('cruise', 'level-flight')
"""

from __future__ import annotations

from ..registry import Registry

__all__ = ["TASKS"]

#: The named tracking tasks: name -> ``builder(controls, duration)``.
TASKS = Registry("task")
TASKS.register_lazy(
    "cruise",
    "airship_casadi.cases.cruise:cruise_task",
    help="the paper's cruise: hold the no-burn path (pitch, altitude, airspeed)",
)
TASKS.register_lazy(
    "level-flight",
    "airship_casadi.cases.level_flight:level_task",
    help="level flight at the start's altitude and airspeed, the pitch free within 1 deg",
)
