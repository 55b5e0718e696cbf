"""Figures of optimal-control plans: the plan (replayed) against the uncompensated flight.

Angles in degrees, altitude deviation in m from the reference path, time in s.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from . import save, stacked_axes

__all__ = ["plan_vs_uncompensated"]


def plan_vs_uncompensated(
    replayed,
    held,
    plan,
    reference_altitude: Callable[[np.ndarray], np.ndarray] | None,
    theta0: float,
    path: str | Path,
    title: str,
) -> Path:
    """Pitch, altitude (deviation from ``reference_altitude(t)`` if given) and the free controls
    against time.

    ``replayed``/``held``: :class:`~airship_casadi.trajectory.Trajectory` replays of the plan and of
    the held controls; ``plan``: the :class:`~airship_casadi.ocp.Plan` (for the control schedule);
    ``theta0`` (rad): the start pitch; ``path``: the PNG file to write (returned); ``title``: the
    figure title.
    """
    fig, axes = stacked_axes(2 + len(plan.free_controls), title, "time [s]")
    for r, label, style in (
        (held, "uncompensated (controls held)", "--"),
        (replayed, "plan (replayed)", "-"),
    ):
        axes[0].plot(r.t, np.degrees(r["theta"]), style, label=label)
        ref = 0.0 if reference_altitude is None else reference_altitude(r.t)
        axes[1].plot(r.t, -r["z"] - ref, style, label=label)
    axes[0].axhline(np.degrees(theta0), color="k", lw=0.6, label="start pitch")
    axes[0].set_ylabel("pitch [deg]")
    if reference_altitude is None:
        axes[1].set_ylabel("altitude [m]")
    else:
        axes[1].set_ylabel("altitude - reference [m]")
        axes[1].set_yscale("symlog", linthresh=1.0)
    for ax, name in zip(axes[2:], plan.free_controls):
        values = plan.control(name)
        deg = name in ("gamma", "delta_e", "delta_r")
        axes_vals = np.degrees(values) if deg else values
        ax.step(plan.t[:-1], axes_vals, where="post")
        ax.set_ylabel(f"{name} [{'deg' if deg else 'N'}]")
        ax.ticklabel_format(axis="y", useOffset=False)
    axes[0].legend(fontsize=8)
    return save(fig, path)
