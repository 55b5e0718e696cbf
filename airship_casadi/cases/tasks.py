"""The named tracking tasks (:class:`~airship_casadi.control.task.TrackingTask`) by name:
:data:`TASKS`, a :class:`~airship_casadi.registry.Registry` of builders
``builder(controls, duration, **options) -> TrackingTask``, registered by path (listing the
names — the command line's ``--task`` choices — imports nothing heavy).

* ``cruise`` (also ``no-burn-path``) — the paper's cruise (the no-burn path),
  :func:`airship_casadi.cases.cruise.cruise_task`;
* ``level-flight`` — level flight through the burn at 20 m,
  :func:`airship_casadi.cases.level_flight.level_task`;
* ``heading-hold``, ``crosswind-track``, ``uneven-burn`` — level flight in all axes with the
  rudder and the tail thrust free: the heading held, the ground track held (for a crosswind), and
  the heading of the twin-engine airship with an uneven burn held
  (:mod:`airship_casadi.cases.full_flight`);
* ``level-cruise``, ``station-keeping``, ``climb`` — the missions in the standard atmosphere,
  :mod:`airship_casadi.cases.missions`.

A builder may take **options** (numbers by keyword, each with a default and a range): its
``options`` attribute maps each name to a :class:`TaskOption`. :func:`task_options` lists them,
:func:`parse_task_options` reads the command line's ``--task-option NAME=VALUE``; a builder
without the attribute takes none.

Examples
--------
>>> TASKS.names()
('cruise', 'no-burn-path', 'level-flight', 'heading-hold', 'crosswind-track', 'uneven-burn',
 'level-cruise', 'station-keeping', 'climb')
>>> task_options("level-cruise")["altitude"].default
1000.0
>>> parse_task_options("level-cruise", ["altitude=500"])
(('altitude', 500.0),)
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from ..errors import InputError
from ..registry import Registry

__all__ = ["TASKS", "TaskOption", "task_options", "parse_task_options"]

#: The named tracking tasks: name -> ``builder(controls, duration, **options)``.
TASKS = Registry("task")
TASKS.register_lazy(
    "cruise",
    "airship_casadi.cases.cruise:cruise_task",
    help="the paper's cruise: hold the no-burn path (pitch, altitude, airspeed)",
)
TASKS.register_lazy(
    "no-burn-path",
    "airship_casadi.cases.cruise:cruise_task",
    help="the paper's cruise by the name of its reference: the same task as cruise",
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
TASKS.register_lazy(
    "level-cruise",
    "airship_casadi.cases.missions:level_cruise_task",
    help="level cruise at an altitude (default 1000 m) and airspeed in the standard atmosphere",
)
TASKS.register_lazy(
    "station-keeping",
    "airship_casadi.cases.missions:station_keeping_task",
    help="hold a point in a boundary-layer wind (5 m/s at 10 m by default)",
)
TASKS.register_lazy(
    "climb",
    "airship_casadi.cases.missions:climb_task",
    help="climb to a ceiling below the pressure height at a rate the envelope allows, then hold",
)


@dataclass(frozen=True)
class TaskOption:
    """One option of a task builder: a number with a default and a closed range (SI units).

    Parameters
    ----------
    default : float
        Its value when not given.
    low, high : float
        The range it must lie in (inclusive).
    unit : str
        Its unit (SI; ``""`` for a pure number).
    help : str
        What it sets, in a few words.
    """

    default: float
    low: float
    high: float
    unit: str
    help: str

    def check(self, task: str, name: str, value) -> float:
        """``value`` as a float within the range, else :class:`~airship_casadi.errors.
        InputError` naming the task, the option and the range.

        Parameters
        ----------
        task : str
            The task's name (for the message).
        name : str
            The option's name.
        value : float or str
            The value given.

        Returns
        -------
        float
        """
        unit = f" ({self.unit})" if self.unit else ""
        try:
            v = float(value)
        except (TypeError, ValueError):
            v = math.nan
        if not self.low <= v <= self.high:
            raise InputError(
                f"{task} option {name}{unit} must lie in [{self.low:g}, {self.high:g}], got "
                f"{value!r}"
            )
        return v


def task_options(name: str) -> Mapping[str, TaskOption]:
    """The options of the task ``name`` of :data:`TASKS` (empty if it takes none)."""
    return dict(getattr(TASKS.get(name), "options", {}))


def parse_task_options(name: str, texts: Iterable[str]) -> tuple[tuple[str, float], ...]:
    """The ``NAME=VALUE`` texts (the command line's ``--task-option``) as checked ``(name,
    value)`` pairs for the task ``name``: each option known, given once and within its range.

    Parameters
    ----------
    name : str
        A name of :data:`TASKS`.
    texts : iterable of str
        ``NAME=VALUE`` each.

    Returns
    -------
    tuple of (str, float)
    """
    known = task_options(name)
    out: dict[str, float] = {}
    for text in texts:
        key, sep, value = str(text).partition("=")
        key = key.strip()
        if not sep or not key:
            raise InputError(f"--task-option must be NAME=VALUE, got {text!r}")
        if not known:
            raise InputError(f"--task-option: the task {name} takes no options")
        if key not in known:
            raise InputError(
                f"--task-option: {name} has no option {key!r}; choose among {sorted(known)}"
            )
        if key in out:
            raise InputError(f"--task-option: {key} given twice")
        out[key] = known[key].check(name, key, value.strip())
    return tuple(out.items())
