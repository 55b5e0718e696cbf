"""Trim-versus-fuel-fraction figure: pitch, elevator, thrust, angle of attack and CM position."""

from __future__ import annotations

import math
from pathlib import Path

from ..trim.sweep import TrimSweep
from . import save, stacked_axes

__all__ = ["trim_sweep"]


def trim_sweep(result: TrimSweep, path: str | Path, title: str | None = None) -> Path:
    """Plot ``result`` (a :class:`TrimSweep`) against fuel fraction (angles in degrees) and save it
    as PNG at ``path`` (returned). ``title``: figure title (default from the spec)."""
    if not result.results:
        from ..errors import InputError

        raise InputError("nothing to plot: the sweep has no solved point")
    ff = result.fuel_fractions
    fig, axes = stacked_axes(
        5,
        title or f"Trim vs fuel fraction ({result.spec.describe().split(', ', 1)[-1]})",
        "fuel fraction (-)",
    )
    deg = 180.0 / math.pi
    axes[0].plot(ff, result.column("theta") * deg, "o-", ms=3)
    axes[0].set_ylabel("pitch θ (deg)")
    axes[1].plot(ff, result.column("delta_e") * deg, "o-", ms=3)
    axes[1].set_ylabel("elevator δe (deg)")
    axes[2].plot(ff, result.column("T_main"), "o-", ms=3)
    axes[2].set_ylabel("thrust T_main (N)")
    axes[3].plot(ff, result.column("alpha") * deg, "o-", ms=3)
    axes[3].set_ylabel("angle of attack α (deg)")
    axes[4].plot(ff, result.column("cm_x"), "o-", ms=3, label="x (fwd)")
    axes[4].plot(ff, result.column("cm_z"), "s-", ms=3, label="z (down)")
    axes[4].set_ylabel("CM from CV (m)")
    axes[4].legend(fontsize=8)
    if result.failures:
        for ax in axes:
            for f, _ in result.failures:
                ax.axvline(f, color="r", alpha=0.15, lw=2)
        axes[0].plot([], [], color="r", alpha=0.3, lw=2, label="no trim")
        axes[0].legend(fontsize=8)
    return save(fig, path)
