"""Closed-loop flight control through the fuel burn: fixed-gain LQR, gain-scheduled LQR, NMPC and
real-time-iteration NMPC on any tracking task, in calm air, a gust, Dryden turbulence or any wind
field.

* :mod:`.defaults` — every default of control, written once (sample time, NMPC horizon, rates).
* :mod:`.task` — :class:`TrackingTask`: the start, the references over named channels, the bands,
  the free controls.
* :mod:`.actuators` — :class:`ActuatorLimits`: bounds and rate limits, applied to every controller.
* :mod:`.conditions` — :class:`Condition`: calm, gust, turbulence, a wind field.
* :mod:`.loop` — :func:`run_closed_loop`: sampled controller, zero-order hold, CVODES plant.
* :mod:`.output_feedback` — :class:`OutputFeedback`: the loop flown on an estimator's
  estimate of the sensors (EKF, UKF, MHE).
* :mod:`.log` — :class:`ControllerLog`: one record per sample.
* :mod:`.operating_points` — the trims that hold the task along the fuel burn.
* :mod:`.gains` — :class:`GainSchedule`: gains and feedforward over fuel, exports.
* :mod:`.lqr` — :func:`fixed_gain_lqr`, :func:`scheduled_lqr`, :class:`LQRController`.
* :mod:`.nmpc` — :class:`NMPC`: the project's re-solvable OCP in a receding horizon.
* :mod:`.rti` — :class:`RTI`: the real-time iteration (one Gauss-Newton SQP step per sample,
  preparation and feedback apart).
* :mod:`.c_export` — :func:`export_controller`: a controller as dependency-free C with the plant.
* :mod:`.metrics` — :func:`run_metrics`.
* :mod:`.registry` — :data:`CONTROLLERS`: the controllers by name (built-ins and plug-ins);
  :mod:`.controllers` — the built-in factories.

The names below are imported on first use (:func:`.operating_points.operating_points` from its
module: the module has its name), so that ``import airship_casadi.control.registry``
(the command line's choices) imports nothing heavy. The paper's cruise and the controller
comparison are cases (:mod:`airship_casadi.cases.cruise`,
:mod:`airship_casadi.cases.controller_comparison`).
"""

from __future__ import annotations

from ..lazy import lazy_names

__all__ = [
    "TrackingTask",
    "Channel",
    "Reference",
    "ActuatorLimits",
    "Condition",
    "standard_conditions",
    "Controller",
    "HeldControls",
    "Command",
    "ControllerLog",
    "ClosedLoopResult",
    "run_closed_loop",
    "replay_commands",
    "OutputFeedback",
    "FeedbackSettings",
    "OperatingPoints",
    "GainSchedule",
    "LQRWeights",
    "LQRController",
    "fixed_gain_lqr",
    "scheduled_lqr",
    "NMPC",
    "NMPCWeights",
    "RTI",
    "export_controller",
    "run_metrics",
    "CONTROLLERS",
    "ControllerSettings",
    "build_controller",
]

#: Where each public name is defined (imported on first use).
_WHERE = {
    "TrackingTask": "task",
    "Channel": "task",
    "Reference": "task",
    "ActuatorLimits": "actuators",
    "Condition": "conditions",
    "standard_conditions": "conditions",
    "Controller": "loop",
    "HeldControls": "loop",
    "ClosedLoopResult": "loop",
    "run_closed_loop": "loop",
    "replay_commands": "loop",
    "OutputFeedback": "output_feedback",
    "FeedbackSettings": "output_feedback",
    "Command": "log",
    "ControllerLog": "log",
    "OperatingPoints": "operating_points",
    "GainSchedule": "gains",
    "LQRWeights": "lqr",
    "LQRController": "lqr",
    "fixed_gain_lqr": "lqr",
    "scheduled_lqr": "lqr",
    "NMPC": "nmpc",
    "NMPCWeights": "nmpc",
    "RTI": "rti",
    "export_controller": "c_export",
    "run_metrics": "metrics",
    "CONTROLLERS": "registry",
    "ControllerSettings": "registry",
    "build_controller": "registry",
}

__getattr__, __dir__ = lazy_names(__name__, _WHERE, __all__)
