"""Figures of state estimation: the estimate with its 3-sigma band against the truth, and the NEES
with its chi-square bounds.

Angles in degrees, the altitude (−z) in m, time in s. The functions take a
:class:`~airship_casadi.estimation.FilterResult` (or plain arrays) and a true
:class:`~airship_casadi.trajectory.Trajectory`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..layout import unit
from . import save, stacked_axes

__all__ = ["ESTIMATE_CHANNELS", "estimate_figure", "nees_figure"]

#: The channels :func:`estimate_figure` draws by default (the fuel masses are added, one per
#: tank): pitch, altitude, forward and vertical body velocity.
ESTIMATE_CHANNELS: tuple[str, ...] = ("theta", "altitude", "u", "w")


def _axis(name: str) -> tuple[str, str, float, float]:
    """``(label, state, factor, sign)`` of a channel: ``altitude`` is −z."""
    if name == "altitude":
        return "altitude [m]", "z", 1.0, -1.0
    if unit(name) == "rad":
        return f"{name} [deg]", name, 180.0 / math.pi, 1.0
    return f"{name} [{unit(name)}]", name, 1.0, 1.0


def estimate_figure(
    estimation,
    truth,
    path: str | Path,
    title: str,
    channels: Sequence[str] | None = None,
) -> Path:
    """Estimate ± 3 sigma and the truth of each channel, one panel each.

    Parameters
    ----------
    estimation : FilterResult
        The estimates (its ``t``, ``estimate(name)``, ``sigma(name)``).
    truth : Trajectory
        The true flight (the channels' states).
    path : str or Path
        The PNG file to write (returned).
    title : str
        Figure title.
    channels : sequence of str, optional
        Model states (or ``altitude``); default the fuel masses and :data:`ESTIMATE_CHANNELS`.
    """
    if channels is None:
        fuel = [n for n in estimation.names if n.startswith("m_fuel_")]
        channels = (*fuel, *ESTIMATE_CHANNELS)
    fig, axes = stacked_axes(len(channels), title, "time [s]", width=8.0, height_per_axis=1.6)
    t = estimation.t
    for ax, name in zip(axes, channels):
        label, state, factor, sign = _axis(name)
        mean = sign * estimation.estimate(state) * factor
        band = 3.0 * estimation.sigma(state) * factor
        ax.fill_between(t, mean - band, mean + band, color="C0", alpha=0.25, lw=0, label="±3σ")
        ax.plot(t, mean, color="C0", lw=0.9, label="estimate")
        ax.plot(truth.t, sign * truth[state] * factor, "k--", lw=0.9, label="truth")
        ax.set_ylabel(label, fontsize=8)
        ax.ticklabel_format(axis="y", useOffset=False)
    axes[0].legend(fontsize=7, loc="best")
    return save(fig, path)


def nees_figure(t, nees, dof: int, path: str | Path, title: str) -> Path:
    """The NEES over time (averaged over the runs if several) with its two-sided 95 % chi-square
    bounds.

    Parameters
    ----------
    t : array_like
        Times (s).
    nees : array_like
        ``(times,)`` or ``(runs, times)`` NEES values (``NaN`` where none).
    dof : int
        Degrees of freedom (the number of estimated states).
    path : str or Path
        The PNG file to write (returned).
    title : str
        Figure title.
    """
    from ..estimation.consistency import chi2_bounds

    values = np.atleast_2d(np.asarray(nees, dtype=float))
    runs = values.shape[0]
    lo, hi = chi2_bounds(int(dof), runs)
    fig, axes = stacked_axes(1, title, "time [s]", width=8.0, height_per_axis=2.6)
    ax = axes[0]
    what = "NEES" if runs == 1 else f"NEES, mean of {runs} runs"
    ok = np.all(np.isfinite(values), axis=0)  # the times with a value in every run
    ax.plot(np.asarray(t, dtype=float)[ok], values[:, ok].mean(axis=0), lw=0.8, label=what)
    for v in (lo, hi):
        ax.axhline(v, color="k", ls=":", lw=0.9)
    ax.axhline(dof, color="k", lw=0.6, alpha=0.5, label=f"{dof} (its mean if consistent)")
    ax.set_yscale("log")
    ax.set_ylabel("NEES [-]")
    ax.legend(fontsize=7, loc="best", title=f"95 % bounds {lo:.3g} … {hi:.3g}", title_fontsize=7)
    return save(fig, path)
