"""Plotting. Each submodule draws one family of figures; this module holds the shared style.

Figures are drawn with Matplotlib's object-oriented API on the Agg canvas
(:class:`matplotlib.figure.Figure` and ``FigureCanvasAgg``, never ``pyplot``): no display is
needed, no GUI backend or ``pyplot`` state is imported, and a figure drawn here never appears in a
user's open ``pyplot`` figures. Matplotlib is imported lazily, when the first figure is drawn.

The stacked time-history panels (the paper's figures, plans, closed loops, trim sweeps) have a
fixed layout, margins in inches set at creation, so ``savefig`` renders them once; the other
figures (colour bars, grids of box plots, whose margins depend on their labels) take
Matplotlib's constrained layout, which ``savefig`` solves in one pass that lays out the text
without rasterising it. Nothing calls ``tight_layout`` (a full extra pass). The stacked panels
carry at most :data:`Y_TICKS` intervals of major ticks on y and :data:`X_TICKS` on the shared x.
Symmetric-log axes (:func:`symlog`) label their decades as plain numbers and carry no minor
ticks. Angles are plotted in degrees, and every axis label carries its unit.

The commands draw their figures in plot worker processes beside the work
(:class:`~airship_casadi.plotting.render.Renderer`): forked at the start, they import Matplotlib
while the command simulates or solves, so the command itself never imports it.
"""

from __future__ import annotations

from pathlib import Path

from ..outputs import atomic_file

__all__ = ["X_TICKS", "Y_TICKS", "figure", "stacked_axes", "symlog", "save"]

#: Largest number of intervals between the major ticks of a stacked panel's y axis.
Y_TICKS = 5
#: Largest number of intervals between the major ticks of the stacked panels' shared x axis.
X_TICKS = 6
_STEPS = (1, 2, 2.5, 5, 10)  # tick spacings (times a power of ten), those of Matplotlib's default
# zlib level of the PNG files: 1 encodes twice as fast as PIL's default 6 (a figure: 31 ms
# instead of 61 ms), files 1.2x larger
_PNG_COMPRESSION = 1
# fixed margins of the stacked panels (inches): left (tick labels and the axis label), right,
# top (the figure title), bottom (tick labels and the time label), and the gap between panels
_MARGINS = {"left": 1.0, "right": 0.35, "top": 0.5, "bottom": 0.55, "gap": 0.2}


def figure(width: float, height: float, constrained: bool = False):
    """A new :class:`matplotlib.figure.Figure` of ``width`` x ``height`` inches on an Agg canvas
    (no ``pyplot``); ``constrained``: Matplotlib's constrained layout (solved when saved)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained" if constrained else None)
    FigureCanvasAgg(fig)
    return fig


def stacked_axes(n: int, title: str, xlabel: str, width: float = 7.0, height_per_axis: float = 1.9):
    """A figure with ``n`` vertically stacked axes sharing x, the paper's panel layout.

    ``title`` is the figure title, ``xlabel`` the label of the bottom axis (with its unit);
    ``width`` and ``height_per_axis`` are in inches. The layout is fixed (margins in inches), so
    saving renders the figure once. Returns ``(figure, array of axes)``."""
    from matplotlib.ticker import MaxNLocator

    height = height_per_axis * n + 0.8
    fig = figure(width, height)
    m = _MARGINS
    fig.subplots_adjust(
        left=m["left"] / width,
        right=1.0 - m["right"] / width,
        top=1.0 - m["top"] / height,
        bottom=m["bottom"] / height,
        hspace=m["gap"] * n / (height - m["top"] - m["bottom"] - (n - 1) * m["gap"]),
    )
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    fig.suptitle(title)
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.yaxis.set_major_locator(MaxNLocator(nbins=Y_TICKS, steps=_STEPS))
    # the x axis is shared by the panels: one locator
    axes[-1].xaxis.set_major_locator(MaxNLocator(nbins=X_TICKS, steps=_STEPS))
    axes[-1].set_xlabel(xlabel)
    return fig, axes


def symlog(ax, linthresh: float) -> None:
    """Put the y axis of ``ax`` on a symmetric log scale, linear within +-``linthresh`` (in the
    axis unit): major ticks at the decades labelled as plain numbers (``1000``, not the
    mathtext ``10^3``, whose parsing was a fifth of a plan figure's drawing), no minor ticks (up
    to eight per decade, each one drawn)."""
    from matplotlib.ticker import FormatStrFormatter, NullLocator

    ax.set_yscale("symlog", linthresh=linthresh)
    ax.yaxis.set_major_formatter(FormatStrFormatter("%g"))
    ax.yaxis.set_minor_locator(NullLocator())


def save(fig, path: str | Path, dpi: int = 120) -> Path:
    """Save ``fig`` at ``path`` (PNG, or the format its suffix names, e.g. ``.pdf``) with ``dpi``
    dots per inch (parent folders created, the file replaced atomically); returns the path. The
    figure is rendered once, here."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    extra = {"pil_kwargs": {"compress_level": _PNG_COMPRESSION}} if fmt == "png" else {}
    with atomic_file(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=fmt, **extra)
    return path
