"""Closed-loop flight control through the fuel burn: fixed-gain LQR, gain-scheduled LQR and NMPC on
the paper's cruise, in calm air, the paper's gust and Dryden turbulence.

* :mod:`.task` — :class:`CruiseTask`: the start, the no-burn path to hold, the free controls.
* :mod:`.actuators` — :class:`ActuatorLimits`: bounds and rate limits, applied to every controller.
* :mod:`.conditions` — :class:`Condition`: calm, gust, turbulence.
* :mod:`.loop` — :func:`run_closed_loop`: sampled controller, zero-order hold, CVODES plant.
* :mod:`.log` — :class:`ControllerLog`: one record per sample.
* :mod:`.operating_points` — the trims that hold the task along the fuel burn.
* :mod:`.gains` — :class:`GainSchedule`: gains and feedforward over fuel, exports.
* :mod:`.lqr` — :func:`fixed_gain_lqr`, :func:`scheduled_lqr`, :class:`LQRController`.
* :mod:`.nmpc` — :class:`NMPC`: the project's re-solvable OCP in a receding horizon.
* :mod:`.rti` — :class:`RTI`: the real-time iteration (one Gauss-Newton SQP step per sample,
  preparation and feedback apart).
* :mod:`.c_export` — :func:`export_controller`: a controller as dependency-free C with the plant.
* :mod:`.metrics` — :func:`run_metrics`.
* :mod:`.compare` — :func:`compare`: every controller on every condition, Monte Carlo.
"""

from .actuators import ActuatorLimits
from .c_export import export_controller
from .compare import CONTROLLERS, Comparison, ControllerSettings, compare
from .conditions import Condition, standard_conditions
from .gains import GainSchedule
from .log import Command, ControllerLog
from .loop import ClosedLoopResult, Controller, HeldControls, replay_commands, run_closed_loop
from .lqr import LQRController, LQRWeights, fixed_gain_lqr, scheduled_lqr
from .metrics import run_metrics
from .nmpc import NMPC, NMPCWeights
from .operating_points import OperatingPoints, operating_points
from .rti import RTI
from .task import CruiseTask, cruise_task

__all__ = [
    "CruiseTask",
    "cruise_task",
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
    "OperatingPoints",
    "operating_points",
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
    "Comparison",
    "compare",
]
