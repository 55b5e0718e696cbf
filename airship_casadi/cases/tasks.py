"""The named tracking tasks (:class:`~airship_casadi.control.task.TrackingTask`) by name:
:data:`TASKS`, a :class:`~airship_casadi.registry.Registry` of builders
``builder(controls, duration) -> TrackingTask``, registered by path (listing the names — the
command line's ``--task`` choices — imports nothing heavy).

* ``cruise`` — the paper's cruise, :func:`airship_casadi.cases.cruise.cruise_task`;
* ``level-flight`` — level flight through the burn,
  :func:`airship_casadi.cases.level_flight.level_task`;
* ``heading-hold``, ``crosswind-track``, ``uneven-burn`` — level flight in all axes with the
  rudder and the tail thrust free: the heading held, the ground track held (for a crosswind), and
  the heading of the twin-engine airship with an uneven burn held
  (:mod:`airship_casadi.cases.full_flight`).

Examples
--------
>>> TASKS.names()
('cruise', 'level-flight', 'heading-hold', 'crosswind-track', 'uneven-burn')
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
TASKS.register_lazy(
    "heading-hold",
    "airship_casadi.cases.full_flight:heading_hold",
    help="level flight in all axes: altitude, airspeed, heading (north) and zero sideslip held "
    "with T_main, delta_e, delta_r and T_tail",
)
TASKS.register_lazy(
    "crosswind-track",
    "airship_casadi.cases.full_flight:crosswind_track",
    help="level flight in all axes holding the ground track along north (the airship crabs "
    "into a crosswind) and zero sideslip",
)
TASKS.register_lazy(
    "uneven-burn",
    "airship_casadi.cases.full_flight:uneven_burn",
    help="the twin-engine airship, port engine burning twice its fuel per newton: heading and "
    "zero sideslip held as the CM moves to starboard",
)
