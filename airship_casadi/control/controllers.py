"""The built-in controller factories of :data:`~.registry.CONTROLLERS`: each builds a controller
from a :class:`~.task.TrackingTask` and :class:`~.registry.ControllerSettings` alone, with its own
defaults (none is tuned on another's conditions)."""

from __future__ import annotations

from .loop import Controller, HeldControls
from .lqr import fixed_gain_lqr, fixed_gain_scheduled_feedforward
from .lqr import scheduled_lqr as _scheduled_lqr
from .nmpc import NMPC
from .registry import ControllerSettings
from .rti import RTI
from .task import TrackingTask

__all__ = ["uncontrolled", "fixed_lqr", "scheduled_lqr", "nmpc", "rti", "lqr_scheduled_ff"]


def uncontrolled(task: TrackingTask, settings: ControllerSettings) -> Controller:
    """The start controls held (``task`` and ``settings`` are not needed)."""
    return HeldControls()


def fixed_lqr(task: TrackingTask, settings: ControllerSettings) -> Controller:
    """:func:`~.lqr.fixed_gain_lqr` of ``task`` at ``settings.ts``."""
    return fixed_gain_lqr(task, settings.ts)


def scheduled_lqr(task: TrackingTask, settings: ControllerSettings) -> Controller:
    """:func:`~.lqr.scheduled_lqr` of ``task`` at ``settings.ts``."""
    return _scheduled_lqr(task, settings.ts)


def nmpc(task: TrackingTask, settings: ControllerSettings) -> Controller:
    """:class:`~.nmpc.NMPC` of ``task`` at ``settings.ts`` over ``settings.horizon``."""
    return NMPC(task, settings.ts, settings.horizon)


def rti(task: TrackingTask, settings: ControllerSettings) -> Controller:
    """:class:`~.rti.RTI` of ``task`` at ``settings.ts`` over ``settings.horizon``."""
    return RTI(task, settings.ts, settings.horizon)


def lqr_scheduled_ff(task: TrackingTask, settings: ControllerSettings) -> Controller:
    """:func:`~.lqr.fixed_gain_scheduled_feedforward` of ``task`` at ``settings.ts``."""
    return fixed_gain_scheduled_feedforward(task, settings.ts)
