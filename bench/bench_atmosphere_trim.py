"""Trim versus fuel fraction at five altitudes in the standard atmosphere: the batched grid vs the
point-by-point sweep.

The AS500 in the ISA (gas filling the envelope at sea level), the paper's "steady state for fixed
controls" (T_main = 20 N), 101 fuel fractions from full to empty at 0, 500, 1000, 1500 and
2000 m. Project: ``trim.grid.altitude_sweep`` (one batched Newton step for the five altitudes per
iteration, continuation along fuel). Baseline: ``trim.sweep`` at each altitude (the Trimmer's
Newton rootfinder point by point, warm-started). Both on the CasADi SX virtual machine and, with
a C compiler (not with --quick), compiled. Target (the atmosphere's issue, §Targets): the 505
trims in <= 1 s. The two must agree point by point. Run: ``python bench/bench_atmosphere_trim.py``.
"""

from __future__ import annotations

import tempfile
import time

import numpy as np
from common import Row, cli

from airship_casadi import AirshipParams
from airship_casadi.atmosphere import AtmosphereSpec
from airship_casadi.codegen import find_compiler
from airship_casadi.settings import CodegenOptions
from airship_casadi.trim import Trimmer, TrimSpec
from airship_casadi.trim.grid import altitude_sweep
from airship_casadi.trim.sweep import fuel_grid, sweep

ALTITUDES = (0.0, 500.0, 1000.0, 1500.0, 2000.0)


def run(quick: bool = False) -> list[Row]:
    params = AirshipParams.as500().replace(atmosphere=AtmosphereSpec("isa"))
    spec = TrimSpec(controls={"T_main": 20.0})
    fractions = fuel_grid(101)
    switches = [False] + ([True] if find_compiler() is not None and not quick else [])
    rows = []
    with tempfile.TemporaryDirectory() as cache:
        for cg in switches:
            trimmer = Trimmer(params, codegen=CodegenOptions(cg, cache_dir=cache, verbose=False))
            altitude_sweep(spec, fractions[:2], ALTITUDES, trimmer)  # builds (compiles) once
            sweep(spec, fractions[:2], trimmer)
            t0 = time.perf_counter()
            grid = altitude_sweep(spec, fractions, ALTITUDES, trimmer)
            t_grid = time.perf_counter() - t0
            t0 = time.perf_counter()
            plain = {
                h: sweep(TrimSpec(controls={"T_main": 20.0}, altitude=h), fractions, trimmer)
                for h in ALTITUDES
            }
            t_plain = time.perf_counter() - t0
            solved = sum(len(s.results) for s in grid.values())
            failed = sum(len(s.failures) for s in grid.values())
            worst = max(
                np.max(np.abs(np.degrees(grid[h].column("theta") - plain[h].column("theta"))))
                for h in ALTITUDES
            )
            rows.append(
                Row(
                    "trim",
                    "trim vs fuel (101 points) at 5 altitudes, ISA, T_main = 20 N",
                    f"trim.grid.altitude_sweep{' (codegen)' if cg else ''}",
                    t_grid,
                    "trim.sweep per altitude",
                    t_plain,
                    "s",
                    "<= 1 s",
                    t_grid <= 1.0,
                    note=f"{solved} solved, {failed} failed; max theta difference {worst:.1e} deg",
                )
            )
    return rows


def main() -> None:
    cli(run, __doc__, "no compiled variant")


if __name__ == "__main__":
    main()
