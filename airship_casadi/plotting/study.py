"""The picture of a two-axis study: one output over two inputs (e.g. pitch-mode damping over tank
position and fuel fraction)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["study_map"]

_DEGREES = {"rad": "deg", "rad/s": "deg/s"}


def _shown(values, unit: str) -> tuple[np.ndarray, str]:
    """``values`` as floats (None and non-numbers -> NaN) in the unit they are shown in (angles in
    degrees), and that unit."""
    arr = np.array(
        [
            float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan
            for v in values
        ]
    )
    if unit in _DEGREES:
        return np.degrees(arr), _DEGREES[unit]
    return arr, unit


def _axis(values, unit: str) -> tuple[np.ndarray, str, list[str]]:
    """An input axis as positions: numbers as shown by :func:`_shown`, names (a controller, a
    buoyancy mode …) as 0, 1, … in the order they first appear, with those names as tick labels.
    """
    values = list(values)
    if values and all(isinstance(v, str) for v in values):
        names = list(dict.fromkeys(values))
        return np.array([names.index(v) for v in values], dtype=float), "", names
    shown, unit = _shown(values, unit)
    return shown, unit, []


def _label(name: str, unit: str) -> str:
    return f"{name} ({unit})" if unit else name


def study_map(
    x: Sequence,
    y: Sequence,
    value: Sequence,
    path: str | Path,
    labels: tuple[str, str, str] = ("x", "y", "value"),
    units: tuple[str, str, str] = ("", "", ""),
    title: str = "",
) -> Path:
    """``value`` over (``x``, ``y``), one entry per case, saved as PNG at ``path`` (returned).

    A full grid (every pair of the distinct x and y values once) is drawn as coloured cells with
    the zero contour (a stability boundary, for a damping or a real part) when the values change
    sign; other layouts (random samples) as coloured points. Cases without a value (failed, or
    no such output) are left blank. Angles are shown in degrees.

    Parameters
    ----------
    x, y : sequence of float or str
        The two inputs of every case (names, such as controllers, are drawn as categories).
    value : sequence of float or None
        The output of every case (None where it has none).
    path : str or Path
        The PNG file.
    labels : (str, str, str)
        Names of x, y and the value.
    units : (str, str, str)
        Their SI units (``"rad"`` is shown in degrees).
    title : str
        Figure title.

    Returns
    -------
    Path
    """
    from . import figure, save

    xs, ux, x_names = _axis(x, units[0])
    ys, uy, y_names = _axis(y, units[1])
    vs, uv = _shown(value, units[2])
    fig = figure(7.0, 5.2, constrained=True)
    ax = fig.subplots()
    gx, gy = np.unique(xs), np.unique(ys)
    cells = len(gx) * len(gy) == len(vs) and len(set(zip(xs, ys))) == len(vs)
    if cells and len(gx) > 1 and len(gy) > 1:
        grid = np.full((len(gy), len(gx)), np.nan)
        grid[np.searchsorted(gy, ys), np.searchsorted(gx, xs)] = vs
        mesh = ax.pcolormesh(gx, gy, np.ma.masked_invalid(grid), shading="nearest", cmap="viridis")
        finite = grid[np.isfinite(grid)]
        if finite.size and finite.min() < 0 < finite.max():
            ax.contour(gx, gy, grid, levels=[0.0], colors="w", linewidths=1.5)
    else:
        mesh = ax.scatter(xs, ys, c=vs, cmap="viridis", s=28, plotnonfinite=False)
    fig.colorbar(mesh, ax=ax, label=_label(labels[2], uv))
    ax.set_xlabel(_label(labels[0], ux))
    ax.set_ylabel(_label(labels[1], uy))
    if x_names:
        ax.set_xticks(range(len(x_names)), x_names)
    if y_names:
        ax.set_yticks(range(len(y_names)), y_names)
    blank = int(np.count_nonzero(~np.isfinite(vs)))
    ax.set_title(
        title + (f"\n({blank} of {len(vs)} cases without a value: blank)" if blank else "")
    )
    return save(fig, path)
