"""The stored per-run table of a comparison and the results section generated from it."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

from airship_casadi.cases.comparison_results import (
    NOT_RUN,
    RESULTS_BEGIN,
    RESULTS_END,
    read_folders,
    read_runs_table,
    results_markdown,
    results_summary,
    study_records,
    update_results,
    write_runs_table,
)
from airship_casadi.errors import InputError

ROOT = Path(__file__).resolve().parents[2]


def _record(controller, condition, seed, steady, transient=1.0, key=None):
    return {
        "controller": controller,
        "condition": condition,
        "seed": seed,
        "task": "level-flight",
        "task_duration_s": 600.0,
        "duration_s": 600.0,
        "partial": False,
        "settling_time_s": 200.0,
        "within_band": steady < 5,
        "transient_max_altitude_error_m": transient,
        "steady_max_altitude_error_m": steady,
        "steady_rms_altitude_error_m": steady / 3,
        "transient_max_airspeed_error_m_s": 0.1 * transient,
        "steady_max_airspeed_error_m_s": math.nan,
        "steady_rms_airspeed_error_m_s": math.nan,
        "rms_T_main_effort_N": 0.25,
        "fuel_used_kg": 0.1 + 1e-17 * seed,
        "controller_key": key or controller,
    }


@pytest.fixture
def records():
    out = []
    for seed, (f, s) in enumerate([(4.0, 2.0), (6.0, 3.0)]):
        out.append(_record("fixed-gain LQR", "turbulence-5-altitude", seed, f, key="fixed-lqr"))
        out.append(_record("scheduled LQR", "turbulence-5-altitude", seed, s, key="scheduled-lqr"))
    out.append(_record("scheduled LQR", "calm", 0, 0.01, key="scheduled-lqr"))
    return out


def test_runs_table_round_trips_bit_for_bit(tmp_path, records):
    paths = write_runs_table(tmp_path, records)
    back = read_runs_table(tmp_path)
    assert len(back) == len(records)
    for a, b in zip(records, back):
        assert a.keys() == b.keys()
        for k in a:
            if isinstance(a[k], float) and math.isnan(a[k]):
                assert math.isnan(b[k])
            else:
                assert a[k] == b[k] and type(a[k]) is type(b[k]), k
    if any(p.suffix == ".parquet" for p in paths):  # with pyarrow
        parquet = read_runs_table(tmp_path / "runs.parquet")
        assert [r["fuel_used_kg"] for r in parquet] == [r["fuel_used_kg"] for r in records]
    with pytest.raises(InputError, match="runs table"):
        read_runs_table(tmp_path / "nothing")


def test_summary_medians_and_worst_seed(records):
    rows = {(r["condition"], r["controller_key"]): r for r in results_summary(records)}
    sched = rows[("turbulence-5-altitude", "scheduled-lqr")]
    assert sched["runs"] == 2 and sched["steady_max_altitude_error_m"] == 2.5
    assert sched["worst_steady_max_altitude_error_m"] == 3.0
    assert (
        sched["within_band"] == 1.0
        and rows[("turbulence-5-altitude", "fixed-lqr")]["within_band"] == 0.5
    )
    assert math.isnan(sched["steady_max_airspeed_error_m_s"])


def test_markdown_against_the_fixed_gain(records):
    md = results_markdown([{**r, "command": "airship-casadi control compare X"} for r in records])
    assert "    airship-casadi control compare X" in md
    assert "### Task `level-flight`, 600 s" in md and "T_s = 200 s" in md
    # scheduled: median 2.5 vs 5.0 m, better on both seeds
    assert "| turbulence-5-altitude | scheduled LQR | -50 % (100 % of 2) | – |" in md
    assert "| calm | scheduled LQR | 1 | 1 / 0.01 | 0.00333 |" in md
    with pytest.raises(InputError, match="empty"):
        results_markdown([])


def test_document_block_is_regenerated_and_the_rest_kept(tmp_path, records):
    doc = tmp_path / "doc.md"
    doc.write_text(f"# Title\n\nhand text\n\n{RESULTS_BEGIN}\nold\n{RESULTS_END}\n\nafter\n")
    update_results(doc, "new block")
    text = doc.read_text()
    block = f"{RESULTS_BEGIN}\n\nnew block\n\n{RESULTS_END}"
    assert text == f"# Title\n\nhand text\n\n{block}\n\nafter\n"
    update_results(doc, "new block")
    assert doc.read_text() == text  # idempotent
    doc.write_text("no markers\n")
    with pytest.raises(InputError, match="markers"):
        update_results(doc, "x")
    doc.write_text(f"{RESULTS_END}\n{RESULTS_BEGIN}\n")
    with pytest.raises(InputError, match="before"):
        update_results(doc, "x")


def _tool():
    """tools/control_doc.py as a module (run in this process: no interpreter start-up)."""
    spec = importlib.util.spec_from_file_location("control_doc", ROOT / "tools" / "control_doc.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_tool_regenerates_the_block_from_folders_and_from_its_table(tmp_path, records, capsys):
    folder = tmp_path / "cmp"
    write_runs_table(folder, records)
    (folder / "comparison.json").write_text('{"command": "airship-casadi control compare Y"}')
    doc = tmp_path / "control.md"
    doc.write_text(f"intro\n{RESULTS_BEGIN}\n{RESULTS_END}\n")
    table = tmp_path / "runs.csv"
    tool = _tool()
    assert tool.main([str(folder), "--doc", str(doc), "--table", str(table)]) == 0
    assert "5 runs" in capsys.readouterr().out
    first = doc.read_text()
    assert first.startswith("intro\n") and "compare Y" in first and "scheduled LQR" in first
    # the stored table carries the command: the same block again from it alone
    doc.write_text(f"intro\n{RESULTS_BEGIN}\n{RESULTS_END}\n")
    assert tool.main([str(table), "--doc", str(doc)]) == 0
    assert doc.read_text() == first
    assert read_folders([table])[0]["command"] == "airship-casadi control compare Y"
    assert tool.main([str(tmp_path / "none"), "--doc", str(doc)]) == 2
    assert "no runs table" in capsys.readouterr().err


def test_each_task_table_has_its_own_channels(records):
    station = [
        {
            **r,
            "task": "station",
            "transient_max_north_error_m": 2.0,
            "steady_max_north_error_m": 1.0,
        }
        for r in records
    ]
    text = results_markdown(records + station)
    level, rest = text.split("### Task `station`")
    assert "north" not in level and "north: transient / steady max (m)" in rest


# ----------------------------------------------------------------------------- studies
_STUDY = """job = "closed_loop"
[closed_loop]
duration = 20.0
settling_time = 10.0
[grid]
controller = ["uncontrolled", "fixed-lqr"]
"""


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """A closed_loop study of two short runs in calm air: its spec and its table."""
    from airship_casadi.studies import run_study

    folder = tmp_path_factory.mktemp("study")
    spec = folder / "turb.toml"
    spec.write_text(_STUDY)
    result = run_study(spec, folder / "turb", workers=1, progress=False)
    return spec, result.records


def test_a_complete_study_gives_the_records_of_a_comparison(study):
    spec, table = study
    got = study_records(spec)
    assert [r["status"] for r in got] == ["ok", "ok"] and [r["seed"] for r in got] == [0, 0]
    assert [r["controller_key"] for r in got] == ["uncontrolled", "fixed-lqr"]
    assert {r["condition"] for r in got} == {"calm"} and got[0]["task"] == "cruise"
    assert got[1]["max_pitch_error_deg"] == table[1]["loop.max_pitch_error_deg"]
    assert got[0]["study_cases"] == 2 and "--resume" in got[0]["command"]
    assert got[1]["max_pitch_error_deg"] < got[0]["max_pitch_error_deg"]  # the LQR holds it
    rows = results_summary(got)
    assert [(r["runs"], r["planned"], r["failed"]) for r in rows] == [(1, 1, 0)] * 2
    assert "Partial" not in results_markdown(got)


def test_a_partial_study_is_labelled_with_what_ran_of_what_was_planned(study, tmp_path):
    """The journal of an interrupted study: its first case ran, the second not yet."""
    import json
    import shutil

    from airship_casadi.studies import load_spec

    spec, table = study
    shutil.copy(spec, tmp_path / "turb.toml")
    journal = tmp_path / "turb.partial" / "journal.jsonl"
    journal.parent.mkdir()
    row = {k.removeprefix("loop."): v for k, v in table[0].items()}
    outputs = {f"loop.{k}": v for k, v in row.items() if f"loop.{k}" in table[0]}
    lines = [
        {"format": "airship_casadi-study-journal-1", "fingerprint": load_spec(spec).fingerprint},
        {"session": 1, "started": "2026-01-01T00:00:00"},
        {
            "case": 0,
            "status": "ok",
            "error": None,
            "outputs": outputs,
            "seconds": 1.0,
            "worker": "w",
            "session": 1,
        },
    ]
    journal.write_text("\n".join(json.dumps(x) for x in lines) + '\n{"case": 1, "sta')  # killed
    got = study_records(tmp_path / "turb.toml")
    assert [r["status"] for r in got] == ["ok", NOT_RUN]
    text = results_markdown(got)
    assert "**Partial: 1 of the 2 planned runs have finished**" in text
    assert "| calm | uncontrolled | 1 |" in text and "| calm | fixed-lqr | 0 of 1 |" in text
    # stored and read back, the block is the same: the label stays with the table
    write_runs_table(tmp_path / "stored", got)
    assert results_markdown(read_runs_table(tmp_path / "stored")) == text
    (tmp_path / "turb.toml").write_text(_STUDY.replace("20.0", "30.0"))  # another study
    with pytest.raises(InputError, match="not the journal of this study"):
        study_records(tmp_path / "turb.toml")


def test_a_study_not_started_is_all_planned_and_another_job_is_refused(tmp_path):
    spec = tmp_path / "none.toml"
    spec.write_text(_STUDY)
    assert {r["status"] for r in study_records(spec)} == {NOT_RUN}  # not started: planned only
    spec.write_text('job = "modes"\n[grid]\nfuel_fraction = [1.0]\n')
    with pytest.raises(InputError, match="a study of the closed_loop job"):
        study_records(spec)
    with pytest.raises(InputError, match="no finished runs"):
        results_markdown([{**_record("x", "calm", 0, 1.0), "status": NOT_RUN}])


def test_tool_reads_studies_and_stores_their_table_only(study, tmp_path, capsys):
    spec, _ = study
    doc = tmp_path / "control.md"
    doc.write_text(f"intro\n{RESULTS_BEGIN}\n{RESULTS_END}\n")
    table = tmp_path / "runs.csv"
    tool = _tool()
    assert (
        tool.main(["--study", str(spec), "--table", str(table), "--table-only", "--doc", str(doc)])
        == 0
    )
    assert doc.read_text() == f"intro\n{RESULTS_BEGIN}\n{RESULTS_END}\n"  # left as it was
    assert tool.main([str(table), "--doc", str(doc)]) == 0
    assert "| calm | fixed-lqr | 1 |" in doc.read_text()


# ----------------------------------------------------------------------------- the stored runs
RESULTS = ROOT / "docs" / "results"
STORED = [RESULTS / "level_flight_runs.csv", RESULTS / "mission_runs.csv"]


def test_the_results_block_of_the_control_docs_is_the_stored_tables():
    """docs/control.md's generated block is what tools/control_doc.py makes of the stored
    tables, as its "Results" section says."""
    text = (ROOT / "docs" / "control.md").read_text()
    block = text.split(RESULTS_BEGIN)[1].split(RESULTS_END)[0].strip()
    assert block == results_markdown(read_folders(STORED)).strip()


@pytest.mark.slow
def test_the_stored_mission_runs_are_those_of_the_study_specs():
    """docs/results/mission_runs.csv holds every planned run of the studies it names, finished
    or not, as their tables and journals say (regenerate it after resuming a study)."""
    stored = read_runs_table(RESULTS / "mission_runs.csv")
    names = list(dict.fromkeys(r["study"] for r in stored))
    expected = [r for name in names for r in study_records(RESULTS / "missions" / f"{name}.toml")]
    clean = [{k: v for k, v in r.items() if v is not None} for r in expected]
    assert len(stored) == len(clean)
    for got, want in zip(stored, clean):
        assert set(got) == set(want)
        assert got["command"].startswith("nice -n 19 airship-casadi study docs/results/missions/")
        for key, value in want.items():
            if key == "command":  # the spec's path as it was given
                continue
            same = value == got[key] or (value != value and got[key] != got[key])  # NaN
            assert same, (want["study"], key)
