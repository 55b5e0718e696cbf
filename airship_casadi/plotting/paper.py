"""The paper's Figs. 2–12: the same panels, axes, units and legends (angles in deg, time in s)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..trajectory import Trajectory
from . import save, stacked_axes
from .render import kept

__all__ = ["draw", "draw_all", "shown", "FigureSpec", "FIGURES", "PANELS"]

_SI = lambda v: v  # noqa: E731
_DEG = np.degrees

#: Panel sets: (channel, axis label, transform) per axis, top to bottom, as in the paper.
PANELS: dict[str, tuple[tuple[str, str, Callable], ...]] = {
    "attitude": (
        ("psi", "Yaw [deg]", _DEG),
        ("theta", "Pitch [deg]", _DEG),
        ("phi", "Bank [deg]", _DEG),
    ),
    "position": (("x", "x [m]", _SI), ("y", "y [m]", _SI), ("z", "z [m]", _SI)),
    "velocity": (("u", "u [m/s]", _SI), ("v", "v [m/s]", _SI), ("w", "w [m/s]", _SI)),
    "rates": (("p", "p [rad/sec]", _SI), ("q", "q [rad/sec]", _SI), ("r", "r [rad/sec]", _SI)),
    "airspeed": (("airspeed", "Velocity Magnitude (m/s)", _SI),),
    "wind": (("Wx", "Wind [m/s]", _SI),),
}


@dataclass(frozen=True)
class FigureSpec:
    """One of the paper's figures: which scenario, which panels, its caption.

    Parameters
    ----------
    number : int
        Figure number in the paper.
    scenario : str
        Scenario name (:data:`~airship_casadi.cases.scenarios.SCENARIO_NAMES`).
    panels : str
        Key of :data:`PANELS`.
    caption : str
        The paper's caption.
    cases : tuple of str or None
        Cases drawn; ``None``: every case of the scenario.
    """

    number: int
    scenario: str
    panels: str
    caption: str
    cases: tuple[str, ...] | None = None  # None: every case of the scenario

    @property
    def filename(self) -> str:
        """PNG file name, e.g. ``fig02_thrust_attitude.png``."""
        return f"fig{self.number:02d}_{self.scenario}_{self.panels}.png"


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec(
        2, "thrust", "attitude", "Time history of the airship orientation during sustained thrust"
    ),
    FigureSpec(
        3, "thrust", "position", "Time history of the airship trajectory during sustained thrust"
    ),
    FigureSpec(
        4,
        "thrust",
        "velocity",
        "Time history of the airship velocity components during sustained thrust",
    ),
    FigureSpec(
        5,
        "elevator",
        "attitude",
        "Time history of airship orientation during sustained thrust with elevator deflection",
    ),
    FigureSpec(
        6,
        "elevator",
        "position",
        "Time history of airship trajectory during sustained thrust with elevator deflection",
    ),
    FigureSpec(
        7, "gust", "wind", "Time history of airship x-direction wind gust", cases=("Normal",)
    ),
    FigureSpec(
        8,
        "gust",
        "attitude",
        "Time history of airship orientation during sustained thrust with x-direction wind gust",
    ),
    FigureSpec(
        9,
        "gust",
        "position",
        "Time history of airship trajectory during sustained thrust with x-direction wind gust",
    ),
    FigureSpec(
        10,
        "gust",
        "airspeed",
        "Time history of airship velocity magnitude during sustained thrust with x-direction wind "
        "gust",
    ),
    FigureSpec(
        11,
        "gust",
        "velocity",
        "Time history of airship velocity components during sustained thrust with x-direction "
        "wind gust",
    ),
    FigureSpec(
        12,
        "gust",
        "rates",
        "Time history of airship angular velocity components during sustained thrust with "
        "x-direction wind gust",
    ),
)

_STYLES = ("-", "--", "-.", ":")


def shown(spec: FigureSpec, runs: Mapping[str, Trajectory]) -> dict[str, Trajectory]:
    """The runs ``spec`` draws of ``runs`` (case name -> trajectory), each with only the
    channels its panels show: what :func:`draw` needs, small enough to hand to a plot worker
    (:class:`~airship_casadi.plotting.render.Renderer`)."""
    channels = [channel for channel, *_ in PANELS[spec.panels]]
    return {
        case: Trajectory(runs[case].t, {c: runs[case][c] for c in channels})
        for case in spec.cases or tuple(runs)
    }


def draw(
    spec: FigureSpec,
    title: str,
    runs: Mapping[str, Trajectory],
    window: tuple[float, float],
    path: str | Path,
    relative_time: bool = False,
) -> Path:
    """Draw ``spec`` from ``runs`` (case name -> trajectory) over ``window`` (s) and save it as PNG
    at ``path`` (returned); ``title`` follows "Fig. N: " in the figure title.

    ``relative_time``: the time axis starts at the window's start (Figs. 7–12 show a 100 s window).
    """
    return draw_all([(spec, title, runs, window, path, relative_time)])[0]


def draw_all(figures: Sequence[tuple]) -> list[Path]:
    """Draw several figures: ``figures`` holds for each ``(spec, title, runs, window, path,
    relative_time)``, the arguments of :func:`draw`; returns their paths.

    Figures with the same number of panels are drawn on one Matplotlib figure, its curves,
    legend, labels and limits replaced between them: the axes and their ticks are made once
    (a third of the drawing time of a figure made anew), the pictures are those :func:`draw`
    makes one by one. In a plot worker the figures are kept for its next call
    (:func:`~airship_casadi.plotting.render.kept`): made once per worker."""
    made: dict[int, tuple] = kept("paper.draw_all")
    paths = []
    for spec, title, runs, window, path, relative_time in figures:
        panels = PANELS[spec.panels]
        full_title = f"Fig. {spec.number}: {title}"
        if len(panels) in made:
            fig, axes = made[len(panels)]
            fig.suptitle(full_title)
            for ax in axes:
                for artist in (*ax.lines, ax.get_legend()):
                    if artist is not None:
                        artist.remove()
                ax.set_prop_cycle(None)  # the colours start again
                ax.ignore_existing_data_limits = True  # the limits of the new curves only
                ax.autoscale(True)
        else:
            fig, axes = made[len(panels)] = stacked_axes(len(panels), full_title, "time [sec]")
        names = spec.cases or tuple(runs)
        for k, case in enumerate(names):
            tr = runs[case]
            keep = (tr.t >= window[0]) & (tr.t <= window[1])
            t = tr.t[keep] - (window[0] if relative_time else 0.0)
            for ax, (channel, label, transform) in zip(axes, panels):
                values = transform(tr[channel][keep])
                ax.plot(t, values, _STYLES[k % len(_STYLES)], label=case, lw=1.3)
                ax.set_ylabel(label)
        for ax, (channel, *_) in zip(axes, panels):
            if max(float(np.max(np.abs(runs[c][channel]))) for c in names) < 1e-6:
                # identically zero up to round-off: the paper's [-1, 1] axis
                ax.set_ylim(-1.0, 1.0)
        axes[0].legend(loc="best", fontsize=8)
        span = (0.0, window[1] - window[0]) if relative_time else window
        axes[-1].set_xlim(*span)
        paths.append(save(fig, path))
    return paths
