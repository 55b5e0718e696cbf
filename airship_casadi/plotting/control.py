"""Figures of closed-loop flight control: controllers side by side, Monte Carlo distributions,
gain schedules and solve times.

Angles in degrees, errors from the no-burn path in their units, time in s. The functions take
trajectories, arrays and plain records (this layer does not know the controllers).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..layout import unit
from . import figure, save, stacked_axes, symlog

__all__ = [
    "closed_loop_comparison",
    "monte_carlo_distributions",
    "gain_schedule_figure",
    "solve_time_histogram",
]

_ERRORS = (
    ("pitch", "pitch error [deg]", 180.0 / math.pi),
    ("altitude", "altitude error [m]", 1.0),
    ("airspeed", "airspeed error [m/s]", 1.0),
)


def _control_axis(name: str) -> tuple[str, float]:
    if unit(name) == "rad":
        return f"{name} [deg]", 180.0 / math.pi
    return f"{name} [{unit(name)}]", 1.0


def closed_loop_comparison(
    runs: Mapping[str, object],
    errors: Mapping[str, Mapping[str, np.ndarray]],
    controls: Sequence[str],
    path: str | Path,
    title: str,
    pitch_band: float | None = None,
    altitude_band: float | None = None,
) -> Path:
    """Errors from the reference and the applied controls of several runs on one figure.

    Parameters
    ----------
    runs : mapping label -> Trajectory
        The flights (their control channels are plotted).
    errors : mapping label -> mapping
        Per run, the errors ``pitch`` (rad), ``altitude`` (m) and ``airspeed`` (m/s) per sample.
    controls : sequence of str
        The controls to plot.
    path : str or Path
        The PNG file to write (returned).
    title : str
        Figure title.
    pitch_band, altitude_band : float, optional
        Acceptance bands (rad, m) drawn as dotted lines.
    """
    fig, axes = stacked_axes(len(_ERRORS) + len(controls), title, "time [s]", width=8.0)
    for label, traj in runs.items():
        style = "--" if "uncontrolled" in label else "-"
        for ax, (name, _, factor) in zip(axes, _ERRORS):
            ax.plot(traj.t, errors[label][name] * factor, style, lw=1.0, label=label)
        for ax, c in zip(axes[len(_ERRORS) :], controls):
            ax.step(traj.t, traj[c] * _control_axis(c)[1], style, where="post", lw=1.0)
    for ax, (_, ylabel, _) in zip(axes, _ERRORS):
        ax.set_ylabel(ylabel)
    symlog(axes[1], max(altitude_band or 1.0, 1.0))
    symlog(axes[0], math.degrees(pitch_band or math.radians(0.5)))
    for ax, band, factor in ((axes[0], pitch_band, 180 / math.pi), (axes[1], altitude_band, 1.0)):
        if band is not None:
            for sign in (-1, 1):
                ax.axhline(sign * band * factor, color="k", ls=":", lw=0.8)
    for ax, c in zip(axes[len(_ERRORS) :], controls):
        ax.set_ylabel(_control_axis(c)[0])
        ax.ticklabel_format(axis="y", useOffset=False)
    axes[0].legend(fontsize=7, loc="best")
    return save(fig, path)


def monte_carlo_distributions(
    records: Sequence[Mapping[str, object]],
    metrics: Sequence[str],
    path: str | Path,
    title: str,
) -> Path:
    """Box plots of ``metrics`` over the seeds, one column per condition, one box per controller.

    Parameters
    ----------
    records : sequence of mapping
        One record per run with ``controller``, ``condition`` and the metrics.
    metrics : sequence of str
        Metric names (their units are in the names).
    path : str or Path
        The PNG file to write (returned).
    title : str
        Figure title.
    """
    conditions = list(dict.fromkeys(str(r["condition"]) for r in records))
    controllers = list(dict.fromkeys(str(r["controller"]) for r in records))
    fig = figure(3.2 * len(conditions) + 0.8, 2.4 * len(metrics) + 0.8, constrained=True)
    axes = fig.subplots(len(metrics), len(conditions), squeeze=False)
    fig.suptitle(title)
    for j, cond in enumerate(conditions):
        for i, metric in enumerate(metrics):
            ax = axes[i, j]
            data = [
                [
                    float(r[metric])
                    for r in records
                    if r["condition"] == cond and r["controller"] == c
                ]
                for c in controllers
            ]
            ax.boxplot(data, showfliers=True)
            ax.set_xticks(range(1, len(controllers) + 1))
            ax.set_xticklabels(controllers, rotation=20, fontsize=7)
            ax.grid(True, alpha=0.3)
            if j == 0:
                ax.set_ylabel(metric.replace("_", " "), fontsize=8)
            if i == 0:
                ax.set_title(cond, fontsize=9)
    return save(fig, path)


def gain_schedule_figure(schedule, path: str | Path, title: str) -> Path:
    """Gains, trim feedforward and closed-loop spectral radius against fuel fraction.

    Parameters
    ----------
    schedule : GainSchedule
        A :class:`~airship_casadi.control.gains.GainSchedule` (its ``fuel_fraction``, ``K``,
        ``u_op``, ``states``, ``outputs``, ``controls`` and ``spectral_radius()``).
    path : str or Path
        The PNG file to write (returned).
    title : str
        Figure title.
    """
    f = np.asarray(schedule.fuel_fraction)
    order = np.argsort(f)
    columns = [*schedule.states, *(f"int {o}" for o in schedule.outputs)]
    n_free = len(schedule.controls)
    fig, axes = stacked_axes(n_free + 2, title, "fuel fraction [-]", width=8.0)
    for i, c in enumerate(schedule.controls):
        for j, col in enumerate(columns):
            axes[i].plot(f[order], schedule.K[order, i, j], ".-", lw=1.0, label=col)
        axes[i].set_ylabel(f"K row {c}")
    axes[0].legend(fontsize=7, ncol=4)
    ax = axes[n_free]
    for i, c in enumerate(schedule.controls):
        label, factor = _control_axis(c)
        ax.plot(f[order], schedule.u_op[order, i] * factor, ".-", label=label)
    ax.set_ylabel("trim feedforward")
    ax.legend(fontsize=7)
    axes[-1].plot(f[order], schedule.spectral_radius()[order], ".-")
    axes[-1].axhline(1.0, color="k", ls=":", lw=0.8)
    axes[-1].set_ylabel("closed-loop |eig| max")
    return save(fig, path)


def solve_time_histogram(
    times: Mapping[str, np.ndarray], path: str | Path, title: str, target_ms: float | None = None
) -> Path:
    """Histogram of controller call times (ms), one series per label.

    Parameters
    ----------
    times : mapping label -> array
        Call times (s).
    path : str or Path
        The PNG file to write (returned).
    title : str
        Figure title.
    target_ms : float, optional
        A target drawn as a vertical line (ms).
    """
    fig = figure(7.0, 3.5, constrained=True)
    ax = fig.subplots()
    fig.suptitle(title)
    all_ms = np.concatenate([np.asarray(v) * 1e3 for v in times.values()])
    bins = np.geomspace(max(all_ms.min(), 1e-3), max(all_ms.max(), 1e-2), 40)
    for label, v in times.items():
        ax.hist(np.asarray(v) * 1e3, bins=bins, histtype="step", label=label)
    if target_ms is not None:
        ax.axvline(target_ms, color="k", ls=":", label=f"{target_ms:g} ms")
    ax.set_xscale("log")
    ax.set_xlabel("controller call [ms]")
    ax.set_ylabel("samples")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    return save(fig, path)
