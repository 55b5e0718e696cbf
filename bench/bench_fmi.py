"""The 5000 s Normal case through the exported FMU in FMPy, beside the project's simulator.

The AS500's FMI 2.0 FMU (model exchange and co-simulation) is exported once (the export time is
reported), then FMPy simulates the Normal case (20 N main thrust from level hover at 20 m, full
tank, no wind) with model exchange (FMPy's CVODE at rtol 1e-8 and 1e-10) and co-simulation (the
FMU's RK4, 0.1 s sub-steps, a 5 s communication step), each timed as a user calls it
(``fmpy.simulate_fmu`` with its defaults: it unpacks and reads the FMU on every call). The
baselines are the project's ``simulate`` (CVODES at the same rtol, atol 1e-10; its RK4) on the
same 5 s output grid, in the same process. Target: model exchange <= 0.5 s.
Run: ``python bench/bench_fmi.py [--quick]``.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
from common import Row, best_time, cli, normal_case

from airship_casadi import AirshipModel, AirshipParams
from airship_casadi.codegen import find_compiler
from airship_casadi.simulation import Simulator

TARGET = 0.5  # s, model exchange in FMPy


def run(quick: bool = False) -> list[Row]:
    try:
        import fmpy
    except ImportError:
        return [
            Row(
                "fmi",
                "FMU in FMPy",
                "fmpy not installed (pip install '.[fmi]')",
                0.0,
                "–",
                None,
                "s",
            )
        ]
    if find_compiler() is None:
        return [Row("fmi", "FMU in FMPy", "no C compiler", 0.0, "–", None, "s")]
    from airship_casadi.fmi import export_fmu

    model = AirshipModel(AirshipParams.as500())
    x0, u, _, T = normal_case(model)
    rep = 2 if quick else 5
    folder = Path(tempfile.mkdtemp(prefix="bench_fmi_"))
    try:
        t0 = time.perf_counter()
        path = str(export_fmu(model, folder / "as500.fmu"))
        t_export = time.perf_counter() - t0
        grid = np.linspace(0.0, T, 1001)
        start = {"T_main": float(u[model.layout.control.index("T_main")])}
        rows = [
            Row(
                "fmi",
                "export fmu (FMI 2.0, both kinds: generate and compile)",
                "export_fmu",
                t_export,
                "–",
                None,
                "s",
            )
        ]

        def fmpy_run(fmi_type, **kw):
            return fmpy.simulate_fmu(
                path,
                fmi_type=fmi_type,
                stop_time=T,
                start_values=start,
                output=["theta", "z"],
                output_interval=5.0,
                **kw,
            )

        for rtol in (1e-8, 1e-10):
            sim = Simulator(model, {"rtol": rtol, "atol": 1e-10})
            sim.run(x0, grid, controls=u)
            t_sim = best_time(lambda sim=sim: sim.run(x0, grid, controls=u), repeat=rep)
            t_fmu = best_time(
                lambda rtol=rtol: fmpy_run("ModelExchange", relative_tolerance=rtol), repeat=rep
            )
            res, ref = (
                fmpy_run("ModelExchange", relative_tolerance=rtol),
                sim.run(x0, grid, controls=u),
            )
            rows.append(
                Row(
                    "fmi",
                    f"5000 s Normal case, model exchange, rtol {rtol:g}, 1001 outputs",
                    "FMU in FMPy (CVODE)",
                    t_fmu,
                    "project simulate() (CVODES)",
                    t_sim,
                    "s",
                    f"<= {TARGET:g} s",
                    t_fmu <= TARGET,
                    note=f"theta(T) rel. diff {abs(res['theta'][-1] / ref['theta'][-1] - 1):.1e}",
                )
            )
        sim = Simulator(model, {"method": "rk4"})
        sim.run(x0, grid, controls=u)
        t_sim = best_time(lambda: sim.run(x0, grid, controls=u), repeat=max(1, rep - 2))
        t_fmu = best_time(lambda: fmpy_run("CoSimulation"), repeat=max(1, rep - 2))
        res, ref = fmpy_run("CoSimulation"), sim.run(x0, grid, controls=u)
        rows.append(
            Row(
                "fmi",
                "5000 s Normal case, co-simulation, RK4 0.1 s, 1001 outputs",
                "FMU in FMPy (RK4 in the FMU)",
                t_fmu,
                "project simulate() (RK4)",
                t_sim,
                "s",
                note=f"theta(T) rel. diff {abs(res['theta'][-1] / ref['theta'][-1] - 1):.1e}",
            )
        )
        return rows
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def main() -> None:
    cli(run, __doc__, "fewer repeats")


if __name__ == "__main__":
    main()
