"""Does it reproduce the paper? Figs. 2–12 and a table of the statements of Sec. VI beside the
simulation.

:func:`reproduce` runs the scenarios of :mod:`airship_casadi.cases.scenarios`, draws the figures and
writes ``comparison.md`` / ``comparison.csv``. Each :class:`Check` states its criterion; the
verdict is ``holds``, ``partly`` (right sign/direction, but the number misses the criterion) or
``does not hold``. "About X" is read as within ±20 % of X (``partly`` within ±50 %).
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..outputs import OutputFolder, atomic_file, write_text
from ..params import AirshipParams
from ..plotting.paper import FIGURES, draw_all, shown
from ..plotting.render import Renderer, plot_workers
from ..settings import CodegenLike, IntegratorLike
from ..trajectory import DENSE_STEP, Trajectory
from .scenarios import GUST_START, SCENARIO_NAMES, Scenario, half_tank_time, scenario

__all__ = [
    "reproduce",
    "comparison",
    "Check",
    "table_markdown",
    "write_table",
    "draw_figures",
    "HOLDS",
    "PARTLY",
    "FAILS",
    "MAX_OUTPUT_STEP",
]

Runs = Mapping[str, Mapping[str, Trajectory]]  # scenario -> case -> trajectory

HOLDS, PARTLY, FAILS = "holds", "partly", "does not hold"

#: Coarsest output step (s) of :func:`reproduce`. The verdicts were checked to be the same as at
#: 1 s for steps up to 1000 s (the tank's dry time comes from the fuel flow, not the sampling);
#: this limit keeps a margin of ten. The documented numbers are measured at the default 1 s
#: (:data:`~airship_casadi.trajectory.DENSE_STEP`); a coarser table says so.
MAX_OUTPUT_STEP = 100.0


@dataclass(frozen=True)
class Check:
    """One statement of the paper beside the simulated value.

    Parameters
    ----------
    source : str
        Where the paper says it (``"Fig. 2"``, ``"Sec. VI.A"`` …).
    statement : str
        What the paper says.
    simulated : str
        What the simulation gives (numbers with units).
    criterion : str
        How the verdict is decided.
    verdict : str
        :data:`HOLDS`, :data:`PARTLY` or :data:`FAILS`.
    """

    source: str  # where the paper says it
    statement: str  # what the paper says
    simulated: str  # what the simulation gives
    criterion: str  # how the verdict is decided
    verdict: str  # HOLDS / PARTLY / FAILS


def _at(tr: Trajectory, name: str, t: float) -> float:
    return float(np.interp(t, tr.t, tr[name]))


def _deg(tr: Trajectory, t: float) -> float:
    return float(np.degrees(_at(tr, "theta", t)))


def _about(value: float, target: float) -> str:
    err = abs(value / target - 1)
    return HOLDS if err <= 0.2 else PARTLY if err <= 0.5 and value * target > 0 else FAILS


def _window(tr: Trajectory, t0: float, t1: float) -> np.ndarray:
    return (tr.t >= t0) & (tr.t <= t1)


def comparison(runs: Runs, params: AirshipParams | None = None) -> list[Check]:
    """The checks of Sec. VI.A–B against the runs of every scenario (see the module docstring).

    ``runs``: scenario name -> case name -> Trajectory, for every scenario of
    :data:`~airship_casadi.cases.scenarios.SCENARIO_NAMES`; ``params``: the airship they were
    run with
    (default AS500). Returns a list of :class:`Check`."""
    params = params or AirshipParams.as500()
    t_half = half_tank_time(params)
    thrust, elev, gust = runs["thrust"], runs["elevator"], runs["gust"]
    N, NB, A = (thrust[c] for c in ("Normal", "No burn", "Aft tank"))
    checks: list[Check] = []

    def add(source, statement, simulated, criterion, verdict):
        checks.append(Check(source, statement, simulated, criterion, verdict))

    # --- Sec. VI.A: endurance
    e = runs["empty"]["Normal"]
    dry = next((ev["t"] for ev in e.meta.get("events", []) if ev["event"] == "tank dry"), np.nan)
    add(
        "Sec. VI.A",
        "at full thrust (20 N) the tank empties in 10300 s",
        f"tank below {params.dry_threshold:g} kg at t = {dry:.0f} s; afterwards fuel flow "
        f"{abs(e['fuel_flow_1'][-1]):.1e} kg/s, u = {e['u'][-1]:.2f} m/s at {e.t[-1]:.0f} s",
        "within ±2 %",
        HOLDS if abs(dry / 10300 - 1) <= 0.02 else FAILS,
    )

    # --- Figs. 2-4
    dth = _deg(N, t_half) - _deg(NB, t_half)
    add(
        "Fig. 2",
        "Normal pitches up by more than 10 deg as the tank loses half its mass",
        f"theta {_deg(N, 300):.2f} deg (300 s) -> {_deg(N, t_half):.2f} deg ({t_half:.0f} s, half "
        f"tank); +{dth:.2f} deg vs No burn ({_deg(NB, t_half):.2f} deg)",
        "> 10 deg vs No burn (partly: > 9 deg)",
        HOLDS if dth > 10 else PARTLY if dth > 9 else FAILS,
    )
    dalt = _at(N, "altitude", 5000) - _at(NB, "altitude", 5000)
    add(
        "Fig. 3",
        "about 1e4 m more altitude than No burn over 5000 s",
        f"{dalt:.3g} m more at 5000 s ({_at(N, 'altitude', 5000):.3g} m vs "
        f"{_at(NB, 'altitude', 5000):.3g} m)",
        "about = ±20 %",
        _about(dalt, 1e4),
    )
    d = _deg(A, t_half) - _deg(NB, t_half)
    drift = _deg(A, t_half) - _deg(A, 300)
    add(
        "Fig. 2",
        "Aft tank: the attitude impact of fuel burn has the opposite direction to Normal",
        f"theta {_deg(A, 300):.2f} -> {_deg(A, t_half):.2f} deg (drift {drift:+.2f} deg); "
        f"{d:+.2f} deg vs No burn at half tank (Normal {dth:+.2f})",
        "pitch vs No burn of opposite sign to Normal's",
        HOLDS if d * dth < 0 else FAILS,
    )
    alt_gain = _at(A, "altitude", t_half) - _at(NB, "altitude", t_half)
    add(
        "Fig. 3",
        "Aft tank: accompanying reduction in altitude increase (vs No burn)",
        f"{alt_gain:+.3g} m vs No burn at half tank",
        "altitude below No burn's",
        HOLDS if alt_gain < 0 else FAILS,
    )
    drifts = {
        c: abs(_deg(thrust[c], t_half) - _deg(thrust[c], t_half - 500))
        for c in ("Normal", "No burn", "Aft tank")
    }
    ok = all(drifts[c] > 1e-3 for c in ("Normal", "Aft tank")) and drifts["No burn"] < 1e-6
    add(
        "Figs. 2-3",
        "Normal and Aft tank never reach a trimmed steady state; No burn does",
        "pitch change over the last 500 s: "
        + ", ".join(f"{c} {v:.3g} deg" for c, v in drifts.items()),
        "> 1e-3 deg with fuel burn, < 1e-6 deg for No burn",
        HOLDS if ok else FAILS,
    )
    late = _window(N, 300, t_half)
    du = max(np.max(np.abs(thrust[c]["u"][late] - NB["u"][late])) for c in thrust)
    dw = max(np.max(np.abs(thrust[c]["w"][late] - NB["w"][late])) for c in thrust)
    add(
        "Fig. 4",
        "velocity components similar in all cases; u ~ 20 m/s",
        f"u (No burn) = {_at(NB, 'u', t_half):.2f} m/s; largest difference to No burn after 300 s: "
        f"u {du:.3f} m/s, w {dw:.3f} m/s",
        "u differences < 5 % of u, and u within ±5 % of 20 m/s",
        HOLDS
        if du < 0.05 * _at(NB, "u", t_half) and abs(_at(NB, "u", t_half) / 20 - 1) < 0.05
        else FAILS,
    )

    # --- Figs. 5-6
    EN, EF = elev["Normal"], elev["No fuel"]
    gap = _deg(EF, 1000) - _deg(EN, 1000)
    add(
        "Fig. 5",
        "significant pitch difference: No fuel (empty forward tank) pitches higher",
        f"at 1000 s: No fuel {_deg(EF, 1000):.1f} deg, Normal {_deg(EN, 1000):.1f} deg ({gap:+.1f} "
        "deg)",
        "No fuel higher by > 5 deg",
        HOLDS if gap > 5 else FAILS,
    )
    top = float(np.degrees(np.max(EF["theta"])))
    add(
        "Fig. 5 (axis)",
        "pitch stays within the figure's 0-40 deg axis (No fuel included)",
        f"max pitch: No fuel {top:.1f} deg, Normal {np.degrees(np.max(EN['theta'])):.1f} deg",
        "max <= 45 deg",
        HOLDS if top <= 45 else FAILS,
    )
    dx = _at(EN, "x", 5000) - _at(EF, "x", 5000)
    add(
        "Fig. 6",
        "Normal: x-displacement longer by 3e4 m than No fuel",
        f"{dx:.3g} m longer at 5000 s ({_at(EN, 'x', 5000):.3g} vs {_at(EF, 'x', 5000):.3g} m)",
        "about = ±20 %",
        _about(dx, 3e4),
    )
    add(
        "Fig. 6",
        "Normal: much lower altitude climb than No fuel",
        f"altitude at 5000 s: Normal {_at(EN, 'altitude', 5000):.3g} m, No fuel "
        f"{_at(EF, 'altitude', 5000):.3g} m",
        "Normal below No fuel",
        HOLDS if _at(EN, "altitude", 5000) < _at(EF, "altitude", 5000) else FAILS,
    )
    settle_f = abs(_deg(EF, 5000) - _deg(EF, 1000))
    settle_n = abs(_deg(EN, 5000) - _deg(EN, 1000))
    add(
        "Fig. 5",
        "after the elevator step No fuel settles quickly; Normal keeps drifting",
        f"pitch change 1000 -> 5000 s: No fuel {settle_f:.3g} deg, Normal {settle_n:.3g} deg",
        "No fuel < 0.1 deg, Normal > 1 deg",
        HOLDS if settle_f < 0.1 and settle_n > 1 else FAILS,
    )

    # --- Figs. 8-12 (the gust window)
    GN, GF = gust["Normal"], gust["No fuel"]
    t0, t1 = GUST_START, GUST_START + 50.0

    def peak(tr, name, transform=lambda v: v):
        w = _window(tr, t0, t1)
        return float(np.max(np.abs(transform(tr[name][w]) - transform(_at(tr, name, t0)))))

    def dip(tr):
        w = _window(tr, t0, t1)
        return _deg(tr, t0) - float(np.degrees(np.min(tr["theta"][w])))

    dn, df = dip(GN), dip(GF)
    add(
        "Fig. 8",
        "the dip in pitch due to the gust is slightly greater in the No fuel case",
        f"dip: No fuel {df:.2f} deg, Normal {dn:.2f} deg",
        "No fuel greater, by less than 50 %",
        HOLDS if dn < df < 1.5 * dn else PARTLY if df > dn else FAILS,
    )
    rel = (
        _deg(GF, t1) > _deg(GN, t1),
        _at(GF, "altitude", t1) > _at(GN, "altitude", t1),
        _at(GF, "x", t1) < _at(GN, "x", t1),
    )
    add(
        "Figs. 8-9",
        "the mass-distribution effect of Figs. 5-6: No fuel pitches higher, climbs more, goes "
        "less far",
        f"at window end: pitch {_deg(GF, t1):.1f} vs {_deg(GN, t1):.1f} deg, altitude "
        f"{_at(GF, 'altitude', t1):.3g} vs {_at(GN, 'altitude', t1):.3g} m, x "
        f"{_at(GF, 'x', t1):.3g} vs {_at(GN, 'x', t1):.3g} m (No fuel vs Normal)",
        "all three relations",
        HOLDS if all(rel) else PARTLY if any(rel) else FAILS,
    )
    va_n, va_f = peak(GN, "airspeed"), peak(GF, "airspeed")
    add(
        "Fig. 10",
        "the gust has a much greater effect on the Normal airspeed than on No fuel",
        f"peak airspeed change: Normal {va_n:.2f} m/s, No fuel {va_f:.2f} m/s (ratio "
        f"{va_n / va_f:.2f})",
        "ratio >= 1.5 (partly: > 1)",
        HOLDS if va_n >= 1.5 * va_f else PARTLY if va_n > va_f else FAILS,
    )
    du_n, dw_n = peak(GN, "u"), peak(GN, "w")
    add(
        "Fig. 11",
        "both u and w are affected by the gust",
        f"peak change (Normal): u {du_n:.2f} m/s, w {dw_n:.2f} m/s",
        "both > 0.1 m/s",
        HOLDS if du_n > 0.1 and dw_n > 0.1 else FAILS,
    )
    q_n, q_f = peak(GN, "q"), peak(GF, "q")
    add(
        "Fig. 12",
        "the pitch rate due to the gust is more pronounced in the No fuel case",
        f"peak change of q: No fuel {q_f:.4f} rad/s, Normal {q_n:.4f} rad/s",
        "No fuel greater",
        HOLDS if q_f > q_n else FAILS,
    )
    return checks


def table_markdown(checks: list[Check]) -> str:
    """The ``checks`` (a list of :class:`Check`) as a Markdown table."""
    lines = ["| Source | Paper says | Simulated | Criterion | Verdict |", "|---|---|---|---|---|"]
    lines += [
        f"| {c.source} | {c.statement} | {c.simulated} | {c.criterion} | **{c.verdict}** |"
        for c in checks
    ]
    return "\n".join(lines) + "\n"


def write_table(
    checks: list[Check], out_dir: str | Path, output_step: float = DENSE_STEP
) -> tuple[Path, Path]:
    """Write the ``checks`` as ``comparison.md`` and ``comparison.csv`` into ``out_dir`` (created);
    returns both paths. ``output_step`` (s) is the runs' output step: coarser than
    :data:`~airship_casadi.trajectory.DENSE_STEP`, the Markdown file says that its maxima and
    windows were read off coarse samples."""
    out = Path(out_dir)
    note = (
        f"Measured on an output every {output_step:g} s, coarser than the {DENSE_STEP:g} s on "
        "which the documented verdicts are measured: peaks between samples may be missed.\n\n"
        if output_step > DENSE_STEP
        else ""
    )
    md = write_text(
        out / "comparison.md",
        "# Sec. VI of AIAA 2009-735 against the simulation\n\n" + note + table_markdown(checks),
    )
    path = out / "comparison.csv"
    with atomic_file(path) as tmp, tmp.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["source", "statement", "simulated", "criterion", "verdict"])
        writer.writerows(
            [c.source, c.statement, c.simulated, c.criterion, c.verdict] for c in checks
        )
    return md, path


#: Most figures handed to a plot worker at once: drawn on one Matplotlib figure
#: (:func:`~airship_casadi.plotting.paper.draw_all`), the gust's six in two parts.
_CHUNK = 3


#: The scenarios in the order :func:`reproduce` runs them: most figures first.
_ORDER = sorted(SCENARIO_NAMES, key=lambda name: -sum(s.scenario == name for s in FIGURES))


def _workers(workers: int | None) -> int:
    """Plot workers for Figs. 2-12: ``workers``, default the cores, at most one per chunk."""
    chunks = sum(
        -(-sum(s.scenario == name for s in FIGURES) // _CHUNK)
        for name in dict.fromkeys(s.scenario for s in FIGURES)
    )
    return min(plot_workers() if workers is None else workers, chunks)


def _submit(renderer: Renderer, scenarios, runs, name: str, out_dir: Path) -> list:
    """Hand the figures of scenario ``name`` to ``renderer``, at most :data:`_CHUNK` at a time:
    ``[(specs, drawing), ...]``."""
    specs = [spec for spec in FIGURES if spec.scenario == name]
    sc = scenarios[name]
    chunks = [specs[i : i + _CHUNK] for i in range(0, len(specs), _CHUNK)]
    return [
        (
            chunk,
            renderer.submit(
                draw_all,
                [
                    (
                        s,
                        sc.title,
                        shown(s, runs[name]),
                        sc.window,
                        out_dir / s.filename,
                        name == "gust",
                    )
                    for s in chunk
                ],
            ),
        )
        for chunk in chunks
    ]


def _collect(drawings: list, progress: Callable[[str], object] | None) -> list[Path]:
    """The paths of the submitted figures, in the order of :data:`FIGURES`, as they are done."""
    paths: dict[int, Path] = {}
    total = sum(len(specs) for specs, _ in drawings)
    for specs, drawing in drawings:
        for spec, path in zip(specs, drawing.result()):
            paths[spec.number] = path
            if progress is not None:
                progress(f"figure {len(paths)}/{total} drawn ({spec.filename})")
    return [paths[spec.number] for spec in FIGURES if spec.number in paths]


def draw_figures(
    scenarios: Mapping[str, Scenario],
    runs: Runs,
    out_dir: str | Path,
    progress: Callable[[str], object] | None = None,
    workers: int | None = None,
) -> list[Path]:
    """Figs. 2–12 as PNG files in ``out_dir`` (titles and time windows from the ``scenarios``, name
    -> Scenario; curves from ``runs``, scenario -> case -> Trajectory). Returns the file paths.
    ``progress``, if given, is called with a one-line message after each figure. ``workers``:
    plot worker processes (default the cores, 0: in this process;
    :class:`~airship_casadi.plotting.render.Renderer`)."""
    with Renderer(_workers(workers)) as renderer:
        drawings = [
            d
            for name in dict.fromkeys(s.scenario for s in FIGURES)
            for d in _submit(renderer, scenarios, runs, name, Path(out_dir))
        ]
        return _collect(drawings, progress)


def reproduce(
    out_dir: str | Path,
    params: AirshipParams | None = None,
    dt: float = 1.0,
    integrator: IntegratorLike = None,
    codegen: CodegenLike = False,
    plots: bool = True,
    progress: Callable[[str], object] | None = None,
    workers: int | None = None,
) -> tuple[list[Path], list[Check], dict[str, float]]:
    """Run every scenario for ``params`` (default AS500; output every ``dt`` s, at most
    :data:`MAX_OUTPUT_STEP`; ``integrator`` and ``codegen`` as for
    :func:`~airship_casadi.simulation.simulate`), draw Figs. 2–12 (unless ``plots`` is false:
    the numbers only, no figure and no Matplotlib) and write the comparison table into the
    folder ``out_dir``; returns (figure paths, checks, wall times in s: ``simulate`` until the
    last scenario is run, ``figures`` from then until the figures and the table are written).
    ``progress``, if given, is called with a one-line message at each step (each scenario, each
    figure).

    The figures are drawn by ``workers`` plot worker processes (default the cores; 0: in this
    process; :class:`~airship_casadi.plotting.render.Renderer`), each scenario's as soon as it
    is run, while the next one is simulated: the scenario of the most figures first, so that
    what is left to draw when the last one is run is least.

    The folder is written as a whole (:class:`~airship_casadi.outputs.OutputFolder`): an
    interrupted run leaves an older set of figures untouched, never a mix of two runs."""
    if not (np.isfinite(dt) and 0 < dt <= MAX_OUTPUT_STEP):
        raise InputError(
            f"dt must be in (0, {MAX_OUTPUT_STEP:g}] s: the comparison reads the runs at 300 s, "
            f"1000 s and over 500 s windows, which a coarser output step would blur; got {dt!r}"
        )
    timings: dict[str, float] = {}
    start = time.perf_counter()
    say = progress or (lambda message: None)
    scenarios, runs, drawings, models = {}, {}, [], {}
    with (
        OutputFolder(out_dir) as out,
        Renderer(_workers(workers) if plots else 0) as renderer,
    ):
        for k, name in enumerate(_ORDER, 1):
            scenarios[name] = scenario(name, params, dt, models)  # cases share their models
            say(
                f"simulating the {name} scenario ({k}/{len(SCENARIO_NAMES)}, "
                f"{len(scenarios[name].cases)} cases)"
            )
            runs[name] = scenarios[name].run(integrator, codegen)
            if plots:
                drawings += _submit(renderer, scenarios, runs, name, out.path)
        timings["simulate"] = time.perf_counter() - start
        say(
            f"drawing {len(FIGURES)} figures, writing the comparison table"
            if plots
            else "writing the comparison table"
        )
        start = time.perf_counter()
        checks = comparison(runs, params)
        write_table(checks, out.path, dt)
        figures = _collect(drawings, progress)
    timings["figures"] = time.perf_counter() - start
    return [Path(out_dir) / p.name for p in figures], checks, timings
