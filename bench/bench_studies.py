"""Parameter studies (``airship_casadi.studies``): a 1000-case stability map and a 200-run
turbulence Monte Carlo, on local processes and on a local Dask cluster.

* **Map**: the ``modes`` job (steady flight at 20 N, linearised, modes named) over 25 tank
  positions x 40 fuel fractions. The project's figure is ``run_study`` on 2 local processes
  (pool start, the per-worker set-up and writing the table and plot included; best of 3, each
  from cold caches); beside it the same cases in a plain loop in one process, the previous route
  ``parallel.run_scenarios`` (one task per case) on 2 processes, and ``run_study`` on 1 process
  (the speed-up).
* **Dask overhead**: the map on a ``distributed.LocalCluster`` of 2 worker processes (started and
  warmed up on another study first; the start-up time is reported apart), per case, against the
  map on 2 local processes; with the default chunks (cases of one airship per task) and with one
  case per task.
* **Monte Carlo**: the ``scenario`` job, the gust case's 100 s window in Dryden turbulence
  (CVODES at its default 1e-9 tolerances, 32 sinusoids per axis), 200 seeds, on 2 local
  processes, beside 1 process; and with ``codegen = true`` (compiled once by a warm-up run, then
  loaded from the disk cache by each worker).

Every variant's table is compared with the others (``tables identical``). Run:
``python bench/bench_studies.py [--quick]``.
"""

from __future__ import annotations

import os
import tempfile
import time
from functools import cache
from pathlib import Path

import numpy as np
from common import Row, cli

from airship_casadi import AirshipModel, Linearizer, Trimmer
from airship_casadi.linearize import linearize_trims
from airship_casadi.modes import modes_of
from airship_casadi.parallel import run_scenarios
from airship_casadi.studies import StudySpec, run_study, study_executor
from airship_casadi.studies.fields import with_parameters
from airship_casadi.studies.jobs import clear_prepared


def map_spec(quick: bool) -> dict:
    return {
        "job": "modes",
        "title": "Pitch damping over tank position and fuel fraction",
        "modes": {"controls": {"T_main": 20.0}},
        "grid": {
            "tank.x": {"start": -0.95, "stop": 0.95, "num": 5 if quick else 25},
            "fuel_fraction": {"start": 0.0, "stop": 1.0, "num": 8 if quick else 40},
        },
    }


def mc_spec(quick: bool, codegen: bool = False) -> dict:
    return {
        "job": "scenario",
        "codegen": codegen,
        "scenario": {"turbulence": {"sigma": 1.0, "length": 533.4}},
        "sample": {
            "n": 16 if quick else 200,
            "seed": 2024,
            "axes": {"turbulence.seed": {"integers": [0, 1_000_000]}},
        },
    }


@cache
def _airship(tank_x: float):
    params = with_parameters(StudySpec.from_dict(map_spec(True)).params, {"tank.x": tank_x})
    return Trimmer(params), Linearizer(AirshipModel(params))


def map_case(tank_x: float, fuel_fraction: float) -> float:
    """One case of the map without the study machinery: pitch-pendulum damping (or NaN)."""
    trimmer, linearizer = _airship(tank_x)
    trim = trimmer.steady_state({"T_main": 20.0}, fuel_fraction=fuel_fraction)
    lm = linearize_trims([trim], linearizer).reduce(("position", "heading", "fuel"))
    return next((m.damping for m in modes_of(lm)[0] if m.name == "pitch pendulum"), np.nan)


def _timed_study(spec, out: Path, repeat: int = 1, **kw) -> tuple[float, bytes]:
    """Best wall time of ``repeat`` runs of the study, each from cold caches (no airship prepared
    in this process, so forked workers start cold too), and its table."""
    best = float("inf")
    for _ in range(repeat):
        clear_prepared()
        t0 = time.perf_counter()
        run_study(spec, out, progress=False, **kw)
        best = min(best, time.perf_counter() - t0)
    return best, (out / "table.csv").read_bytes()


def run(quick: bool = False) -> list[Row]:
    tmp = Path(tempfile.mkdtemp(prefix="bench_studies_"))
    spec = StudySpec.from_dict(map_spec(quick))
    n = spec.n_cases
    cases = spec.cases()
    rows: list[Row] = []
    # warm-up (imports, solver plugins, pyarrow, matplotlib) on other settings, so that no run
    # below finds its airships prepared (the local runs also start from cleared caches; the Dask
    # workers, which keep theirs, run each study once)
    warm = {**map_spec(True), "modes": {"controls": {"T_main": 19.0}}}
    run_study(warm, tmp / "warm", workers=1, progress=False)
    warm_mc = mc_spec(True, codegen=True)  # compiles the turbulent flight once (disk cache)
    warm_mc["scenario"] = {**warm_mc["scenario"], "channels": ["theta"]}
    warm_mc["sample"] = {**warm_mc["sample"], "n": 2}
    run_study(warm_mc, tmp / "warm_mc", workers=1, progress=False)
    t_two, table_two = _timed_study(spec, tmp / "map2", repeat=3, workers=2)
    t0 = time.perf_counter()
    run_scenarios(map_case, scenarios=cases_as_kwargs(cases), workers=2, progress=False)
    t_rs = time.perf_counter() - t0
    t0 = time.perf_counter()
    with study_executor(local_cluster=2) as ex:
        t_start = time.perf_counter() - t0
        run_study(warm, tmp / "warmd", executor=ex.executor, workers=2, progress=False)
        t_dask, table_dask = _timed_study(spec, tmp / "mapd", executor=ex.executor, workers=2)
        t_dask1, _ = _timed_study(
            spec, tmp / "mapd1", executor=ex.executor, workers=2, chunk_size=1
        )
    t_two1, _ = _timed_study(spec, tmp / "map21", repeat=3, workers=2, chunk_size=1)
    t_one, table_one = _timed_study(spec, tmp / "map1", repeat=3, workers=1)
    _airship.cache_clear()
    t0 = time.perf_counter()
    for c in cases:
        map_case(c["tank.x"], c["fuel_fraction"])
    t_loop = time.perf_counter() - t0
    same = table_one == table_two == table_dask
    rows += [
        Row(
            "studies",
            f"{n}-case stability map (trim + modes), {len(spec.grid[0].values)} airships",
            "run_study, 2 local processes",
            t_two,
            "plain loop, 1 process",
            t_loop,
            "s",
            target="<= 10 s" if not quick else "",
            met=(t_two <= 10.0) if not quick else None,
            note=f"tables identical (1, 2 processes, Dask): {same}",
        ),
        Row(
            "studies",
            "same map: previous route",
            "run_study, 2 local processes",
            t_two,
            "run_scenarios, 2 processes",
            t_rs,
            "s",
        ),
        Row(
            "studies",
            "same map: speed-up with 2 workers",
            "run_study, 2 local processes",
            t_two,
            "run_study, 1 process",
            t_one,
            "s",
            target=">= 1.7x",
            met=t_one / t_two >= 1.7,
        ),
        Row(
            "studies",
            "same map: Dask per-case overhead",
            "local processes, per case",
            1e3 * t_two / n,
            "LocalCluster(2), per case",
            1e3 * t_dask / n,
            "ms",
            target="dask - local <= 5 ms",
            met=(t_dask - t_two) / n <= 5e-3,
            note=f"dask - local = {1e3 * (t_dask - t_two) / n:.2f} ms/case; cluster start "
            f"{t_start:.1f} s not included",
        ),
        Row(
            "studies",
            "same map, one case per task",
            "local processes, per case",
            1e3 * t_two1 / n,
            "LocalCluster(2), per case",
            1e3 * t_dask1 / n,
            "ms",
            note=f"dask - local = {1e3 * (t_dask1 - t_two1) / n:.2f} ms/case",
        ),
    ]
    mc = StudySpec.from_dict(mc_spec(quick))
    t_mcc, mc_compiled = _timed_study(mc_spec(quick, codegen=True), tmp / "mcc", workers=2)
    t_mc2, mc_two = _timed_study(mc, tmp / "mc2", workers=2)
    t_mc1, mc_one = _timed_study(mc, tmp / "mc1", workers=1)
    rows += [
        Row(
            "studies",
            f"{mc.n_cases}-run turbulence Monte Carlo of the 100 s gust window",
            "run_study, 2 local processes",
            t_mc2,
            "run_study, 1 process",
            t_mc1,
            "s",
            target="<= 20 s" if not quick else "",
            met=(t_mc2 <= 20.0) if not quick else None,
            note=f"tables identical: {mc_one == mc_two}; {os.cpu_count()} cores",
        ),
        Row(
            "studies",
            "same Monte Carlo, codegen = true (library cached)",
            "run_study, 2 local processes",
            t_mcc,
            "the same, SX virtual machine",
            t_mc2,
            "s",
            target="<= 20 s" if not quick else "",
            met=(t_mcc <= 20.0) if not quick else None,
            note=f"tables identical to SX: {mc_compiled == mc_two}",
        ),
    ]
    return rows


def cases_as_kwargs(cases: list[dict]) -> list[dict]:
    """The map's cases as keyword arguments of :func:`map_case`."""
    return [{"tank_x": c["tank.x"], "fuel_fraction": c["fuel_fraction"]} for c in cases]


def main() -> None:
    cli(run, __doc__, "40 map cases and 16 Monte Carlo runs instead of 1000 and 200")


if __name__ == "__main__":
    main()
