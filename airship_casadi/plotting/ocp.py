"""Figures of optimal-control plans: the plan (replayed) against the uncompensated flight.

Angles in degrees, altitude deviation in m from the reference path, time in s.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..layout import unit
from ..trajectory import Trajectory
from . import save, stacked_axes, symlog
from .render import kept

__all__ = ["plan_vs_uncompensated", "prepare_plan_figure", "mass_trim_vs_elevator", "shown"]

#: The channels :func:`plan_vs_uncompensated` draws of a replay.
_PLAN_CHANNELS = ("theta", "z")
#: Major ticks made per axis of a prepared figure: more than its locators give (at most
#: :data:`~airship_casadi.plotting.Y_TICKS` + 3 on a linear axis; the decades of the symlog
#: altitude), so that drawing the curves makes none.
_TICKS = 12


def _plan_axes(n_controls: int, title: str):
    return stacked_axes(2 + n_controls, title, "time [s]")


def prepare_plan_figure(n_controls: int, title: str) -> None:
    """Make the figure of :func:`plan_vs_uncompensated` for ``n_controls`` free controls and
    the figure title ``title`` ahead of its data, in a plot worker while the caller solves:
    its axes and their ticks, and one rendering of the empty figure (the fonts loaded). The
    figure then drawn is the same, pixel for pixel; only its curves are left to draw. Kept in
    the worker (:func:`~airship_casadi.plotting.render.kept`); nothing is kept elsewhere."""
    ready = kept("ocp.plan_vs_uncompensated")
    fig, axes = ready[(n_controls, title)] = _plan_axes(n_controls, title)
    for ax in axes:
        for axis in (ax.xaxis, ax.yaxis):
            axis.get_major_ticks(_TICKS)
    fig.canvas.draw()


def shown(replayed: Trajectory) -> Trajectory:
    """``replayed`` with only the channels :func:`plan_vs_uncompensated` draws: small enough to
    hand to a plot worker (:class:`~airship_casadi.plotting.render.Renderer`)."""
    return Trajectory(replayed.t, {c: replayed[c] for c in _PLAN_CHANNELS})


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
    figure title. A figure made ahead by :func:`prepare_plan_figure` is used if there is one.
    """
    key = (len(plan.free_controls), title)
    made = kept("ocp.plan_vs_uncompensated").pop(key, None)
    fig, axes = made or _plan_axes(*key)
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
        symlog(axes[1], 1.0)
    for ax, name in zip(axes[2:], plan.free_controls):
        values = plan.control(name)
        deg = name in ("gamma", "delta_e", "delta_r")
        axes_vals = np.degrees(values) if deg else values
        ax.step(plan.t[:-1], axes_vals, where="post")
        ax.set_ylabel(f"{name} [{'deg' if deg else unit(name)}]")
        ax.ticklabel_format(axis="y", useOffset=False)
    axes[0].legend(fontsize=8)
    return save(fig, path)


def mass_trim_vs_elevator(comparison, path: str | Path, title: str | None = None) -> Path:
    """Pitch and altitude deviations of the mass-trim plan, the elevator plan and the
    uncompensated flight (all replayed), the elevator of the one and the mass flows and masses of
    the other, against time.

    ``comparison``: a :class:`~airship_casadi.cases.plan_comparison.MassTrimComparison`;
    ``path``: the
    PNG file to write (returned); ``title``: the figure title (default names the airship).
    """
    model, flights = comparison.model, comparison.flights
    flows = model.layout.control.group("flows")
    masses = model.layout.state.group("mass")
    fig, axes = stacked_axes(
        5, title or f"{model.params.name}: pitch held by moving mass vs by elevator", "time [s]"
    )
    _, alt = comparison.reference()
    theta0 = float(comparison.x0[model.index("theta")])
    styles = {"uncompensated": ":", "elevator": "--", "mass-trim": "-"}
    for key, style in styles.items():
        r = flights[key]
        label = {"uncompensated": "controls held", "elevator": "elevator plan"}.get(
            key, "mass-trim plan"
        )
        axes[0].plot(r.t, np.degrees(r["theta"] - theta0), style, label=label)
        axes[1].plot(r.t, r["altitude"] - alt(r.t), style, label=label)
    axes[0].set_ylabel("pitch - start [deg]")
    symlog(axes[0], 0.01)
    axes[1].set_ylabel("altitude - reference [m]")
    symlog(axes[1], 0.1)
    elev = flights["elevator"]
    axes[2].plot(elev.t, np.degrees(elev["delta_e"]), "--", label="elevator plan")
    axes[2].set_ylabel("delta_e [deg]")
    trim = flights["mass-trim"]
    for name in flows:
        axes[3].plot(trim.t, trim[name], label=name)
    axes[3].set_ylabel("flows [kg/s]")
    axes[3].ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
    for name in masses:
        axes[4].plot(trim.t, trim[name], label=name)
    axes[4].set_ylabel("masses [kg]")
    for ax in (axes[0], axes[3], axes[4]):
        ax.legend(fontsize=8)
    return save(fig, path)
