"""The plotting layer: one rendering per figure, no pyplot, bounded ticks, no plots on request."""

import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from matplotlib.backends.backend_agg import FigureCanvasAgg

from airship_casadi.outputs import read_manifest
from airship_casadi.plotting import X_TICKS, Y_TICKS, figure, save, stacked_axes


def _count_draws(monkeypatch) -> list:
    calls = []
    draw = FigureCanvasAgg.draw

    def counted(self, *args, **kwargs):
        calls.append(self.figure)
        return draw(self, *args, **kwargs)

    monkeypatch.setattr(FigureCanvasAgg, "draw", counted)
    return calls


def test_stacked_figure_is_rendered_once_with_a_fixed_layout(tmp_path, monkeypatch):
    calls = _count_draws(monkeypatch)
    fig, axes = stacked_axes(3, "title", "time [s]")
    assert fig.get_layout_engine() is None  # the margins are fixed at creation
    t = np.linspace(0.0, 5000.0, 5001)
    for k, ax in enumerate(axes):
        ax.plot(t, np.sin(t / 300.0) * 10.0**k)
        ax.set_ylabel("y [m]")
    path = save(fig, tmp_path / "a.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert calls == [fig]
    # the panels keep their own y range; the labels sit inside the figure
    box = fig.bbox
    for ax in axes:
        assert len(ax.yaxis.get_major_locator()()) <= Y_TICKS + 3  # locator may reach past limits
        label = ax.yaxis.label.get_window_extent()
        assert label.x0 >= box.x0 and label.x1 <= box.x1
    assert len(axes[-1].xaxis.get_major_locator()()) <= X_TICKS + 3


def test_other_figures_use_the_constrained_layout_without_tight_layout(tmp_path, monkeypatch):
    from matplotlib.figure import Figure
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    def refused(*args, **kwargs):
        raise AssertionError("tight_layout renders the text once more")

    monkeypatch.setattr(Figure, "tight_layout", refused)
    fig = figure(5.0, 3.0, constrained=True)
    fig.subplots().plot([0, 1], [0, 1])
    save(fig, tmp_path / "b.png")
    assert isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine)


def test_drawing_never_imports_pyplot(tmp_path):
    code = (
        "import sys, numpy as np\n"
        "from airship_casadi.plotting import save, stacked_axes\n"
        "fig, axes = stacked_axes(2, 't', 'x')\n"
        "axes[0].plot(np.arange(3), np.arange(3))\n"
        f"save(fig, {str(tmp_path / 'c.png')!r})\n"
        "print('matplotlib.pyplot' in sys.modules, type(fig.canvas).__name__)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["False", "FigureCanvasAgg"]


def test_figures_no_plots_writes_the_table_only(tmp_path):
    out = tmp_path / "numbers"
    res = subprocess.run(
        [sys.executable, "-m", "airship_casadi.cli", "figures", "--out", str(out), "--no-plots"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in out.iterdir()) == [
        "MANIFEST.json",
        "comparison.csv",
        "comparison.md",
    ]
    assert "| Source | Paper says |" in res.stdout
    assert "figures and" not in res.stderr


@pytest.mark.parametrize(
    "argv",
    [
        ["ocp", "cruise", "--horizon", "400", "--intervals", "8"],
        ["control", "scheduled-lqr", "--duration", "100"],
    ],
    ids=["ocp", "control"],
)
def test_no_plots_writes_every_number_and_no_figure(argv, tmp_path):
    """``--no-plots``: the same folder as with figures, less the PNG files, and no Matplotlib."""
    code = (
        "import sys; from airship_casadi.cli import main; rc = main(sys.argv[1:]); "
        "assert 'matplotlib' not in sys.modules, 'matplotlib imported'; sys.exit(rc)"
    )
    out = tmp_path / "out"
    res = subprocess.run(
        [sys.executable, "-c", code, *argv, "--out", str(out), "--no-plots"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    files = set(read_manifest(out)["files"])
    assert files and not any(f.endswith(".png") for f in files)
    assert any(f.endswith(".npz") for f in files) and ".png" not in res.stdout
