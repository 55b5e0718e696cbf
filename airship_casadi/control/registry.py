"""The controllers by name: :data:`CONTROLLERS`, a :class:`~airship_casadi.registry.Registry`
of factories ``factory(task, settings) -> Controller`` (a
:class:`~.task.TrackingTask` and :class:`ControllerSettings` in, a :class:`~.loop.Controller`
out), filled with the built-ins by path and by plug-ins.

The built-ins (:mod:`.controllers`, imported on first use, so that listing the names — the command
line's choices and ``--help`` — imports nothing heavy): ``uncontrolled`` (the start controls
held), ``fixed-lqr``, ``scheduled-lqr``, ``nmpc``, ``rti`` and ``lqr-scheduled-ff`` (the
fixed gain with the scheduled trim feedforward). A plug-in adds one with
``CONTROLLERS.register("name", factory, help="...")`` (:mod:`airship_casadi.registry`).

Examples
--------
>>> CONTROLLERS.names()[:4]
('uncontrolled', 'fixed-lqr', 'scheduled-lqr', 'nmpc')
>>> ControllerSettings().horizon
600.0
"""

from __future__ import annotations

from dataclasses import dataclass

from ..registry import Registry
from .defaults import DEFAULT_HORIZON, DEFAULT_TS

__all__ = ["CONTROLLERS", "ControllerSettings", "build_controller"]

#: The controllers: name -> ``factory(task, settings) -> Controller``.
CONTROLLERS = Registry("controller")

_BUILT_INS = {
    "uncontrolled": ("uncontrolled", "no control: the start controls held (the drift)"),
    "fixed-lqr": (
        "fixed_lqr",
        "LQR with integral action designed once at the start's trim, held while the fuel burns",
    ),
    "scheduled-lqr": (
        "scheduled_lqr",
        "LQR gains and trim feedforward at operating points along the fuel burn, interpolated "
        "in the measured fuel fraction",
    ),
    "nmpc": (
        "nmpc",
        "NMPC: an optimal-control problem (Ipopt) over the horizon on the burning model, "
        "re-solved every sample",
    ),
    "rti": ("rti", "real-time-iteration NMPC: one Gauss-Newton SQP step per sample"),
    "lqr-scheduled-ff": (
        "lqr_scheduled_ff",
        "the fixed (full-tank) LQR gain with the scheduled trim feedforward over fuel fraction",
    ),
}
for _name, (_attr, _help) in _BUILT_INS.items():
    CONTROLLERS.register_lazy(_name, f"airship_casadi.control.controllers:{_attr}", help=_help)


@dataclass(frozen=True)
class ControllerSettings:
    """What a controller factory is given besides the task (hashable: controllers are cached by
    it).

    Parameters
    ----------
    ts : float
        Sample time (s).
    horizon : float
        Prediction horizon of the predictive controllers (s).
    """

    ts: float = DEFAULT_TS
    horizon: float = DEFAULT_HORIZON

    def __post_init__(self) -> None:
        from ..validation import positive  # NumPy: not at the import of the registry

        object.__setattr__(self, "ts", positive("ts", self.ts, "s"))
        object.__setattr__(self, "horizon", positive("horizon", self.horizon, "s"))


def build_controller(name: str, task, settings: ControllerSettings | None = None):
    """The controller ``name`` of :data:`CONTROLLERS` for ``task`` (a
    :class:`~.task.TrackingTask`) and ``settings`` (default :class:`ControllerSettings`).

    Parameters
    ----------
    name : str
        A registered controller name.
    task : TrackingTask
        The task it will fly.
    settings : ControllerSettings, optional
        Sample time and horizon.

    Returns
    -------
    Controller
    """
    return CONTROLLERS.get(name)(task, settings or ControllerSettings())
