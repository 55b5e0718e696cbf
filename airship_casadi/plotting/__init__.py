"""Plotting. Each submodule draws one family of figures; this module holds the shared style.

Matplotlib is imported lazily with the non-interactive Agg backend, so importing the package
never needs a display. Angles are plotted in degrees, and every axis label carries its unit.
"""

from __future__ import annotations

from pathlib import Path

from ..outputs import atomic_file

__all__ = ["pyplot", "stacked_axes", "save"]


def pyplot():
    """``matplotlib.pyplot``; the non-interactive Agg backend (no display needed) unless the user
    chose one (``MPLBACKEND``, e.g. a Jupyter kernel's inline one) or imported pyplot first."""
    import os
    import sys

    import matplotlib

    if not os.environ.get("MPLBACKEND") and "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def stacked_axes(n: int, title: str, xlabel: str, width: float = 7.0, height_per_axis: float = 1.9):
    """A figure with ``n`` vertically stacked axes sharing x, the paper's panel layout.

    ``title`` is the figure title, ``xlabel`` the label of the bottom axis (with its unit);
    ``width`` and ``height_per_axis`` are in inches. Returns ``(figure, array of axes)``."""
    plt = pyplot()
    fig, axes = plt.subplots(
        n, 1, sharex=True, figsize=(width, height_per_axis * n + 0.8), squeeze=False
    )
    axes = axes[:, 0]
    fig.suptitle(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel(xlabel)
    return fig, axes


def save(fig, path: str | Path, dpi: int = 120) -> Path:
    """Save ``fig`` as PNG at ``path`` with ``dpi`` dots per inch (parent folders created) and close
    it; returns the path."""
    path = Path(path)
    fig.tight_layout()
    try:
        with atomic_file(path) as tmp:
            fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".").lower() or "png")
    finally:
        pyplot().close(fig)
    return path
