"""Root-locus style figure of the modes of a family of linearisations (e.g. vs fuel fraction)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..linearize import LinearModel
from ..modes import modes_of

__all__ = ["root_locus"]


def root_locus(lm: LinearModel, path: str | Path) -> Path:
    """Eigenvalues of every linearisation of ``lm`` (a LinearModel) in the complex plane, coloured
    by fuel fraction (or index), one marker per mode name: how the modes move as the fuel burns.
    Saved as PNG at ``path`` (returned)."""
    from . import figure, save

    fig = figure(7.5, 5.5, constrained=True)
    ax = fig.subplots()
    colour = lm.fuel_fraction if lm.fuel_fraction is not None else np.arange(len(lm), dtype=float)
    markers = "os^vD<>ph*xP"
    all_modes = modes_of(lm)
    names = sorted({m.name for ms in all_modes for m in ms})
    sc = None
    for k, name in enumerate(names):
        pts = [
            (m.eigenvalue, colour[i])
            for i, ms in enumerate(all_modes)
            for m in ms
            if m.name == name
        ]
        ev = np.array([p[0] for p in pts])
        c = np.array([p[1] for p in pts])
        re = np.concatenate([ev.real, ev.real[ev.imag > 0]])
        im = np.concatenate([ev.imag, -ev.imag[ev.imag > 0]])
        cc = np.concatenate([c, c[ev.imag > 0]])
        sc = ax.scatter(
            re,
            im,
            c=cc,
            cmap="viridis",
            marker=markers[k % len(markers)],
            s=22,
            vmin=float(np.min(colour)),
            vmax=float(np.max(colour)),
            label=name,
        )
    ax.axvline(0.0, color="k", lw=0.8)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("Re(λ) (1/s)")
    ax.set_ylabel("Im(λ) (rad/s)")
    ax.set_title("Modes vs fuel fraction" if lm.fuel_fraction is not None else "Modes")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    if sc is not None:
        fig.colorbar(
            sc, ax=ax, label="fuel fraction (-)" if lm.fuel_fraction is not None else "index"
        )
    return save(fig, path)
