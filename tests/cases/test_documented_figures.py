"""The documented figures of runs and replays, held to their measurement on a dense output.

Each test reads the numbers from the Markdown file itself (``doc_numbers``), measures them as the
docs say (simulator replays sampled at least every ``DENSE_STEP`` = 1 s, the paper's runs at 1 s)
and compares them to their printed precision: a stale number, or one measured at coarse samples,
fails here. Held: the paper comparison (docs/scenarios.md), the mass-trim table (docs/model.md),
the cruise and gust results (docs/ocp.md), the deterministic closed-loop rows (docs/control.md).
Not held here: medians over turbulence seeds, the transcription parity tables, timings.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from doc_numbers import DOCS, agrees, mismatches, numbers, table

from airship_casadi.trajectory import DENSE_STEP

#: Values printed from integrator round-off (a frozen case's pitch drift, 1e-15 … 1e-8 deg) agree
#: with any other round-off below this.
ROUND_OFF = 1e-6


def _dense(traj) -> None:
    assert np.diff(traj.t).max() <= DENSE_STEP * (1 + 1e-9)


def test_paper_comparison_table_and_its_counts():
    """docs/scenarios.md's table is `airship-casadi figures`' comparison of the 1 s runs: the same
    statements, every number of the Simulated column and every verdict, and the counts above it."""
    from airship_casadi.cases.paper import FAILS, HOLDS, PARTLY, comparison
    from airship_casadi.cases.scenarios import SCENARIO_NAMES, scenario

    runs = {}
    for name in SCENARIO_NAMES:
        runs[name] = scenario(name, dt=DENSE_STEP).run()
        for traj in runs[name].values():
            _dense(traj)
    checks = comparison(runs)
    doc = DOCS / "scenarios.md"
    _, *rows = table(doc, "| Source | Paper says |")
    assert len(rows) == len(checks)
    pairs = []
    for row, c in zip(rows, checks):
        assert (row[0], row[1], row[3]) == (c.source, c.statement, c.criterion)
        assert row[4] == f"**{c.verdict}**", c.statement
        printed, measured = numbers(row[2]), numbers(c.simulated)
        assert len(printed) == len(measured), (row[2], c.simulated)
        pairs += [(c.statement, p, float(m), ROUND_OFF) for p, m in zip(printed, measured)]
    assert mismatches(pairs) == []
    counts = re.search(
        r"Of the (\d+) statements, (\d+) hold, (\d+) partly and (\d+) does not", doc.read_text()
    )
    verdicts = [c.verdict for c in checks]
    assert [int(g) for g in counts.groups()] == [
        len(checks),
        verdicts.count(HOLDS),
        verdicts.count(PARTLY),
        verdicts.count(FAILS),
    ]


@pytest.mark.slow
def test_mass_trim_table_of_the_model_docs():
    """docs/model.md's mass-trim table: both airships at 5000 s, N = 50, replayed every second."""
    from airship_casadi.cases import problems
    from airship_casadi.cases.plan_comparison import METRICS, compare_mass_trim
    from airship_casadi.params import AirshipParams

    header, *rows = table(DOCS / "model.md", "| 5000 s, N = 50, replayed |")
    measured = {}
    for airship, label in (("as500_ballonets", "ballonets"), ("as500_two_tanks", "two tanks")):
        cmp = compare_mass_trim(problems.mass_trim_model(AirshipParams.example(airship)))
        for flight in cmp.flights.values():
            _dense(flight)
        for key in ("mass-trim", "elevator", "uncompensated"):
            measured[f"{label}: {key}"] = cmp.metrics[key]
    by_label = {f"{what} ({unit})": name for name, (unit, what) in METRICS.items()}
    pairs, seen = [], set()
    for row in rows:
        if row[0] not in by_label:
            continue  # the Ipopt iterations and solve times: not a measure of the replay
        name = by_label[row[0]]
        seen.add(name)
        for column, cell in zip(header[1:], row[1:]):
            if column.startswith("uncompensated"):
                keys = ["ballonets: uncompensated", "two tanks: uncompensated"]
            else:
                keys = [column]
            tokens = numbers(cell)
            if len(tokens) == 1 and len(keys) == 2:  # one number for both airships
                tokens = tokens * 2
            assert len(tokens) == len(keys), (row[0], column, cell)
            pairs += [(f"{row[0]}, {k}", t, measured[k][name]) for t, k in zip(tokens, keys)]
    assert seen == set(METRICS)
    assert mismatches(pairs) == []


@pytest.mark.slow
def test_cruise_and_gust_results_of_the_ocp_docs():
    """docs/ocp.md's results: the cruise table (plans with and without the thrust tilt, controls
    held) and the gust's replayed and held deviations, as `airship-casadi ocp` measures them."""
    from airship_casadi.cases import problems
    from airship_casadi.ocp.replay import check, replay

    model = problems.normal_model()
    start = problems.steady_start(model)
    text = (DOCS / "ocp.md").read_text()

    def flights(prob, guess=None):
        solver = prob.solver()
        plan = solver.solve(guess=guess)
        checked = check(solver, plan)
        held = replay(model, (plan.t, np.tile(prob.u0, (len(plan.u), 1))), prob.x0, prob.wind)
        for traj in (checked.trajectory, held):
            _dense(traj)
        assert checked.bands_held
        return plan, problems.measures(prob, checked.trajectory), problems.measures(prob, held)

    def deg(m, key):
        v, unit = m[key]
        return math.degrees(v) if unit == "rad" else v

    _, *rows = table(DOCS / "ocp.md", "| flight | max \\|pitch − start\\|")
    cells = {r[0]: r[1:] for r in rows}
    pairs = []
    for controls, label in (
        (("T_main", "delta_e"), "plan T_main + delta_e (default band 0.45 deg)"),
        (("T_main", "delta_e", "gamma"), "plan T_main + delta_e + gamma"),
    ):
        prob = problems.cruise(model, start=start, controls=controls)
        plan, rep, held = flights(prob, problems.reference_guess(prob))
        pitch, alt, fuel = (numbers(c)[0] for c in cells[label])
        pairs += [
            (label, pitch, deg(rep, "max_pitch_deviation")),
            (label, alt, rep["max_altitude_deviation"][0]),
            (label, fuel, plan.fuel_used()),
        ]
    pitch, alt = (numbers(c)[0] for c in cells["controls held at 20 N, 0"][:2])
    pairs += [
        ("controls held", pitch, deg(held, "max_pitch_deviation")),
        ("controls held", alt, held["max_altitude_deviation"][0]),
    ]
    gust = problems.gust(model, wind=problems.fig7_gust(), start=start)
    _, rep, held = flights(gust)
    sentence = re.search(
        r"replayed pitch deviation (\S+) deg, altitude (\S+) m, airspeed\s+(\S+) m/s, against "
        r"(\S+) deg, (\S+) m and (\S+) m/s with the controls held",
        text,
    ).groups()
    keys = ("max_pitch_deviation", "max_altitude_deviation", "max_airspeed_deviation")
    for flight, tokens in ((rep, sentence[:3]), (held, sentence[3:])):
        pairs += [(f"gust {k}", t, deg(flight, k)) for t, k in zip(tokens, keys)]
    assert mismatches(pairs) == []


@pytest.mark.slow
def test_closed_loop_rows_of_the_control_docs():
    """docs/control.md's calm and gust rows of the uncontrolled flight and the two LQRs (the
    deterministic runs; the NMPC and turbulence rows are medians of a 168-run comparison): max
    pitch, altitude and airspeed errors and fuel, measured on the runs' 1 s output."""
    from airship_casadi.cases.cruise import PAPER_GUST, cruise_task
    from airship_casadi.control import Condition, build_controller, run_closed_loop, run_metrics

    _, *rows = table(DOCS / "control.md", "| condition | controller | max pitch error |")
    cells = {(r[0], r[1]): r[2:6] for r in rows}
    task = cruise_task()
    keys = ("max_pitch_error_deg", "max_altitude_error_m", "max_airspeed_error_m_s", "fuel_used_kg")
    pairs = []
    for key, label in (
        ("uncontrolled", "uncontrolled"),
        ("fixed-lqr", "fixed-gain LQR"),
        ("scheduled-lqr", "scheduled LQR"),
    ):
        ctrl = build_controller(key, task)
        for condition in ("calm",) if key == "uncontrolled" else ("calm", "gust"):
            gust = PAPER_GUST if condition == "gust" else None
            res = run_closed_loop(task, ctrl, Condition(condition, gust=gust))
            _dense(res.trajectory)
            metrics = run_metrics(res)
            for cell, k in zip(cells[(condition, label)], keys):
                pairs.append((f"{condition} {label} {k}", numbers(cell)[0], metrics[k]))
    assert mismatches(pairs) == []


def test_a_coarse_paper_table_says_so(tmp_path):
    from airship_casadi.cases.paper import write_table

    md, _ = write_table([], tmp_path / "coarse", output_step=10.0)
    assert "Measured on an output every 10 s, coarser than the 1 s" in md.read_text()
    md, _ = write_table([], tmp_path / "dense")
    assert "coarser" not in md.read_text()


def test_printed_precision_reading():
    """The comparison rule itself: a number holds what rounds to it, not its neighbours."""
    assert agrees("2.3", 2.34) and not agrees("2.3", 2.36)
    assert agrees("6.80e3", 6804.0) and not agrees("6.80e3", 6807.0)
    assert agrees("−0.0003", -0.00031) and not agrees("0.0003", -0.0003)
    assert agrees("3.55e-15", 8e-9, ROUND_OFF) and not agrees("1.09", 1.2, ROUND_OFF)
    assert numbers("at t = 10300 s; u = 0.39 m/s (Fig. 2, −4.83 deg, 7.74e+03 m)") == [
        "10300",
        "0.39",
        "2",
        "−4.83",
        "7.74e+03",
    ]
