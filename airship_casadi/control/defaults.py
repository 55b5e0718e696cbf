"""The defaults of closed-loop control, written once: sample time, NMPC horizon, trajectory
spacing, actuator rate limits and the control-effort scales.

Every function, class and command-line option of :mod:`airship_casadi.control` (and the closed-loop
study job, the controller comparison, ``airship-casadi control``) takes its default from here.
This module imports nothing, so the command line's ``--help`` reads it without NumPy or CasADi.

* :data:`DEFAULT_TS` — 10 s: the sample time of every controller (a slow autopilot loop).
* :data:`DEFAULT_HORIZON` — 600 s: the NMPC's prediction horizon, 60 intervals of 10 s, chosen by
  measurement (docs/control.md).
* :data:`DEFAULT_OUTPUT_STEP` — 1 s: the closed-loop trajectories' sample spacing.
* :data:`DEFAULT_RATES` — the actuators' rate limits: T_main and T_tail 0.5 N/s, the angles 1 deg/s
  (5 N and 10 deg per 10 s sample).
* :data:`EFFORT_SCALES` — the control-effort scales (SI): 1 N of thrust weighs like 0.1 rad of a
  surface.
* :data:`EXPORT_KINDS`, :data:`PLANT_STEP` — the controllers :mod:`.c_export` writes as C, and the
  largest RK4 step of the exported plant (0.5 s).
"""

from __future__ import annotations

import math

__all__ = [
    "DEFAULT_TS",
    "DEFAULT_HORIZON",
    "DEFAULT_OUTPUT_STEP",
    "DEFAULT_RATES",
    "EFFORT_SCALES",
    "DEFAULT_CONTROLLER",
    "EXPORT_KINDS",
    "PLANT_STEP",
    "ESTIMATOR_NAMES",
    "DEFAULT_FUEL_STD",
]

_DEG = math.pi / 180.0

#: Default sample time (s) of every controller.
DEFAULT_TS = 10.0
#: Default NMPC prediction horizon (s).
DEFAULT_HORIZON = 600.0
#: Default spacing of a closed-loop trajectory's samples (s).
DEFAULT_OUTPUT_STEP = 1.0
#: The controller a closed-loop study flies when its table names none.
DEFAULT_CONTROLLER = "scheduled-lqr"
#: Default rate limits ``|du/dt|`` (N/s, rad/s) by control name.
DEFAULT_RATES: dict[str, float] = {
    "T_main": 0.5,
    "T_tail": 0.5,
    "gamma": 1.0 * _DEG,
    "delta_e": 1.0 * _DEG,
    "delta_r": 1.0 * _DEG,
}
#: Scales of the control-effort terms (SI): 1 N of thrust weighs like 0.1 rad of a surface.
EFFORT_SCALES: dict[str, float] = {
    "T_main": 1.0,
    "T_tail": 1.0,
    "gamma": 0.1,
    "delta_e": 0.1,
    "delta_r": 0.1,
}
#: The controllers :func:`~.c_export.export_controller` writes as C.
EXPORT_KINDS: tuple[str, ...] = ("scheduled-lqr", "nmpc-rti")
#: Largest RK4 step (s) of the exported plant.
PLANT_STEP = 0.5
#: The estimators output feedback flies on (:data:`~.output_feedback.ESTIMATORS`), by name.
ESTIMATOR_NAMES: tuple[str, ...] = ("ekf", "ukf", "mhe")
#: Default doubt of the fuel at the start (kg, 1 sigma): a coarse reading before take-off.
DEFAULT_FUEL_STD = 0.3
