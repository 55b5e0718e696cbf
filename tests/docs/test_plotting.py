"""The plotting layer: one rendering per figure, no pyplot, bounded ticks, no plots on request."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from inprocess import run_cli

pytest.importorskip("matplotlib")

from matplotlib.backends.backend_agg import FigureCanvasAgg

from airship_casadi.outputs import read_manifest
from airship_casadi.plotting import X_TICKS, Y_TICKS, figure, save, stacked_axes

ROOT = Path(__file__).resolve().parents[2]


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


#: The checks that need a fresh interpreter (what a command or a drawing imports), run in ONE
#: subprocess in this order (Matplotlib-free ones first, pyplot's last: it imports Matplotlib).
#: Each reports its own outcome; one that finds Matplotlib already imported by an earlier one
#: says so instead of passing or failing on the other's defect.
_FRESH = """
import contextlib, io, json, os, sys, traceback
import numpy as np

out, checks = sys.argv[1], {}

def check(name, mpl_free=True):
    def run(fn):
        buf = io.StringIO()
        if mpl_free and "matplotlib" in sys.modules:
            checks[name] = {"ok": False, "error": "matplotlib already imported by an earlier check"}
            return fn
        try:
            with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
                value = fn()
            checks[name] = {"ok": True, "value": value, "output": buf.getvalue()}
        except BaseException:  # SystemExit of argparse included
            checks[name] = {"ok": False, "error": buf.getvalue() + traceback.format_exc()}
        return fn
    return run

ARGV = {
    "ocp": ["ocp", "cruise", "--horizon", "400", "--intervals", "8"],
    "control": ["control", "fixed-lqr", "--duration", "100"],
}
for key, argv in ARGV.items():
    @check("no-plots-" + key)
    def no_plots(argv=argv, key=key):
        from airship_casadi.cli import main

        rc = main([*argv, "--out", os.path.join(out, key), "--no-plots"])
        assert rc == 0, f"exit code {rc}"
        assert "matplotlib" not in sys.modules, "matplotlib imported"
        return rc

@check("worker")
def worker():
    from airship_casadi.plotting.paper import FIGURES, draw
    from airship_casadi.plotting.render import Renderer
    from airship_casadi.trajectory import Trajectory

    t = np.linspace(0, 5000, 51)
    runs = {"Normal": Trajectory(t, {c: np.sin(t) for c in ("psi", "theta", "phi")})}
    with Renderer(workers=1) as r:
        d = r.submit(draw, FIGURES[0], "T", runs, (0, 5000), os.path.join(out, "f.png"))
        return [d.result().name, "matplotlib" in sys.modules]

@check("pyplot", mpl_free=False)
def pyplot():
    from airship_casadi.plotting import save, stacked_axes

    fig, axes = stacked_axes(2, "t", "x")
    axes[0].plot(np.arange(3), np.arange(3))
    save(fig, os.path.join(out, "c.png"))
    return ["matplotlib.pyplot" in sys.modules, type(fig.canvas).__name__]

print(json.dumps(checks))
"""


@pytest.fixture(scope="module")
def fresh(tmp_path_factory) -> tuple[Path, dict]:
    """The folder and the outcome of each check of :data:`_FRESH` (one interpreter start)."""
    out = tmp_path_factory.mktemp("fresh")
    res = subprocess.run(
        [sys.executable, "-c", _FRESH, str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr
    return out, json.loads(res.stdout.splitlines()[-1])


def _outcome(fresh, name: str):
    check = fresh[1][name]
    assert check["ok"], check["error"]
    return check["value"]


def test_drawing_never_imports_pyplot(fresh):
    out, _ = fresh
    assert _outcome(fresh, "pyplot") == [False, "FigureCanvasAgg"]
    assert (out / "c.png").read_bytes()[:4] == b"\x89PNG"


def test_figures_no_plots_writes_the_table_only(tmp_path, capsys):
    out = tmp_path / "numbers"
    res = run_cli(capsys, "figures", "--out", str(out), "--no-plots")
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in out.iterdir()) == [
        "MANIFEST.json",
        "comparison.csv",
        "comparison.md",
    ]
    assert "| Source | Paper says |" in res.stdout
    assert "figures and" not in res.stderr


@pytest.mark.parametrize("command", ["ocp", "control"])
def test_no_plots_writes_every_number_and_no_figure(command, fresh):
    """``--no-plots`` (``ocp cruise``, ``control fixed-lqr``): the same folder as with figures,
    less the PNG files, and no Matplotlib imported (checked in a fresh interpreter)."""
    _outcome(fresh, "no-plots-" + command)
    files = set(read_manifest(fresh[0] / command)["files"])
    assert files and not any(f.endswith(".png") for f in files)
    assert any(f.endswith(".npz") for f in files)
    assert ".png" not in fresh[1]["no-plots-" + command]["output"]


def _synthetic_runs(scale: float) -> dict:
    """Two cases of every channel Figs. 2-4 draw (psi, phi identically zero: the [-1, 1] axis)."""
    from airship_casadi.trajectory import Trajectory

    t = np.linspace(0.0, 5000.0, 501)
    runs = {}
    for k, case in enumerate(("Normal", "No burn")):
        wave = scale * (k + 1) * np.sin(t / 700.0)
        channels = {c: wave * (i + 1) for i, c in enumerate(("theta", "x", "z", "u", "v", "w"))}
        channels.update(psi=np.zeros_like(t), phi=np.zeros_like(t), y=np.zeros_like(t))
        runs[case] = Trajectory(t, channels)
    return runs


def test_draw_all_on_one_figure_draws_what_draw_draws_one_by_one(tmp_path):
    """Reusing the figure (curves, legend, labels and limits replaced) changes no pixel, and the
    second figure's limits come from its own curves, not from the first's."""
    from matplotlib.image import imread

    from airship_casadi.plotting.paper import FIGURES, draw, draw_all, shown

    specs = [s for s in FIGURES if s.number in (2, 3)]  # three panels each: one figure
    args = [
        (s, "Thrust", shown(s, _synthetic_runs(10.0**s.number)), (0.0, 5000.0), s.filename)
        for s in specs
    ]
    (tmp_path / "one").mkdir()
    (tmp_path / "all").mkdir()
    for spec, title, runs, window, name in args:
        draw(spec, title, runs, window, tmp_path / "one" / name)
    draw_all([(s, t, r, w, tmp_path / "all" / n, False) for s, t, r, w, n in args])
    for *_, name in args:
        assert np.array_equal(imread(tmp_path / "one" / name), imread(tmp_path / "all" / name))


def _pid(parent: int) -> int:
    return os.getpid()


def _dies_in_a_worker(parent: int) -> str:
    if os.getpid() != parent:
        os._exit(3)  # a worker that dies: the drawing is made in the parent instead
    return "drawn here"


def test_renderer_draws_in_a_worker_or_here():
    from airship_casadi.errors import InputError
    from airship_casadi.plotting.render import Renderer

    me = os.getpid()
    with Renderer(workers=1) as r:
        elsewhere = r.submit(_pid, me)
        assert elsewhere.result() != me
    with Renderer(workers=1) as r:
        assert r.submit(_dies_in_a_worker, me).result() == "drawn here"
    with Renderer(workers=0) as r:
        assert r.submit(_pid, me).result() == me
    with pytest.raises(InputError, match="workers"):
        Renderer(workers=1.5)


def test_a_worker_draws_without_matplotlib_in_the_parent(fresh):
    """The parent hands the figure over and never imports Matplotlib; the PNG is written."""
    assert _outcome(fresh, "worker") == ["f.png", False]
    assert (fresh[0] / "f.png").read_bytes()[:4] == b"\x89PNG"


_SERVER = """
import os, sys
import numpy as np
from airship_casadi.plotting.paper import FIGURES, draw_all, shown
from airship_casadi.plotting.render import Renderer, kept
from airship_casadi.trajectory import Trajectory

t = np.linspace(0.0, 100.0, 101)
runs = {"Normal": Trajectory(t, {"Wx": np.sin(t / 10.0), "airspeed": 20.0 + np.cos(t)})}
figures = [
    [(s, "Gust", shown(s, runs), (0.0, 100.0), os.path.join(sys.argv[1], name), False)]
    for s in FIGURES
    if s.number in (7, 10)  # one panel each: quick to draw
    for name in (f"worker{s.number}.png",)
]
with Renderer(workers=2) as r:
    parents = {r.submit(os.getppid).result() for _ in range(4)}
    drawn = [r.submit(draw_all, f) for f in figures]
    paths = [d.result()[0] for d in drawn]
drawn_here = "matplotlib" in sys.modules
for f, p in zip(figures, paths):
    draw_all([(*f[0][:4], p.with_name(p.name.replace("worker", "here")), False)])
print(os.getpid() in parents, len(parents), drawn_here, kept("paper.draw_all"))
"""


@pytest.mark.slow  # three Matplotlib imports (the two workers', the figures here)
def test_plot_workers_draw_and_keep_their_figures(tmp_path):
    """Two workers forked from the caller keep their figures between drawings (nothing kept in
    the caller, which never imports Matplotlib); their pictures are those drawn here."""
    from matplotlib.image import imread

    res = subprocess.run(
        [sys.executable, "-c", _SERVER, str(tmp_path)], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    # forked from the caller; Matplotlib not imported by the caller, nothing kept there
    assert res.stdout.split() == ["True", "1", "False", "{}"]
    for n in (7, 10):
        assert np.array_equal(
            imread(tmp_path / f"worker{n}.png"), imread(tmp_path / f"here{n}.png")
        )


class _Plan:
    """What the plan figure reads of a plan: node times, free controls and their values."""

    free_controls = ("T_main", "delta_e")
    t = np.linspace(0.0, 5000.0, 11)

    def control(self, name: str) -> np.ndarray:
        return np.linspace(20.0, 22.0, 10) if name == "T_main" else np.full(10, 0.01)


def test_a_plan_figure_made_ahead_draws_the_same_picture(tmp_path, monkeypatch):
    """The figure made in the worker before the plan exists (axes, ticks, one rendering of the
    empty figure) gives the picture made from scratch, pixel for pixel."""
    from matplotlib.image import imread

    from airship_casadi.plotting import render
    from airship_casadi.plotting.ocp import plan_vs_uncompensated, prepare_plan_figure
    from airship_casadi.trajectory import Trajectory

    t = np.linspace(0.0, 5000.0, 101)
    held = Trajectory(t, {"theta": 0.1 + t / 3e4, "z": -20.0 - t / 10.0})
    replayed = Trajectory(t, {"theta": 0.1 + 0.001 * np.sin(t / 500.0), "z": -20.0 - t / 1e3})
    ref = lambda tt: 20.0 + 0.0 * tt  # noqa: E731
    args = (replayed, held, _Plan(), ref, 0.1)
    plan_vs_uncompensated(*args, tmp_path / "fresh.png", "ocp cruise")
    monkeypatch.setattr(render, "_KEPT", {})  # as in a plot worker
    prepare_plan_figure(2, "ocp cruise")
    assert (2, "ocp cruise") in render.kept("ocp.plan_vs_uncompensated")
    plan_vs_uncompensated(*args, tmp_path / "ahead.png", "ocp cruise")
    assert render.kept("ocp.plan_vs_uncompensated") == {}  # used once
    assert np.array_equal(imread(tmp_path / "fresh.png"), imread(tmp_path / "ahead.png"))
