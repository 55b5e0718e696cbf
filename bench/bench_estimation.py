"""Estimation: the EKF step compiled vs the CasADi VM, the MHE step (10 s window) compiled vs the
VM, and the fuel mass from motion alone (gauge failed) over seeds with NEES/NIS.

The filters run on the AS500's open-loop thrust run (20 N from hover, RK4 every 0.1 s) with the
default sensors (``airship_casadi.estimation.SensorSuite.default()``). Timings are per step, the
best of several rounds, measured side by side in one process.

    python bench/bench_estimation.py [--quick] [--seeds N] [--t-end S]

``--seeds 0`` skips the Monte Carlo, ``--no-timing`` the timings (default 50 seeds over 1000 s;
``--quick``: 5 over 200 s).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import Row, best_time, rows_table

from airship_casadi import AirshipModel, AirshipParams, simulate
from airship_casadi.estimation import EKF, MHE, UKF, FilterModel, SensorSuite, consistency_summary

FUEL = "m_fuel_1"


def flight(model: AirshipModel, t_end: float):
    return simulate(
        model,
        model.hover_state(20.0),
        np.arange(0.0, t_end + 0.05, 0.1),
        controls={"T_main": 20.0},
        integrator={"method": "rk4"},
    )


def start(fm: FilterModel, meas, seed: int, fuel_std: float = 0.3):
    truth0 = fm.truth(meas)[0]
    _, cov = fm.prior(truth0[fm.model_slice], fuel_std)
    return fm.draw(truth0, cov, seed), cov


def timings(model: AirshipModel, quick: bool) -> list[Row]:
    fm = FilterModel(model, SensorSuite.default())
    meas = fm.suite.measure(model, flight(model, 20.0), seed=0)
    mean, cov = start(fm, meas, 1)
    kinds = fm.suite.kinds
    k = 10  # every sensor gives a sample at t = 1 s
    y = np.concatenate([meas.values[q][k] for q in kinds])
    u = meas.controls[k - 1]
    per = {}
    for label, cg in (("VM", False), ("compiled", True)):
        ekf = EKF(fm, codegen=cg)
        t0 = time.perf_counter()
        ekf.step(mean, cov, u, kinds, y)
        build = time.perf_counter() - t0
        per[label] = (best_time(lambda e=ekf: e.step(mean, cov, u, kinds, y), 5, 20), build)
    n_instr = EKF(fm).step_function(kinds).n_instructions()
    rows = [
        Row(
            "estimation",
            "EKF step, all sensors (20 states, 16 channels)",
            "compiled",
            per["compiled"][0] * 1e6,
            "VM",
            per["VM"][0] * 1e6,
            "us",
            "<= 50 us compiled",
            per["compiled"][0] <= 50e-6,
            f"{n_instr} SX instructions; compile {per['compiled'][1]:.0f} s (cached after)",
        ),
        Row(
            "estimation",
            "EKF step in the VM",
            "VM",
            per["VM"][0] * 1e6,
            "",
            None,
            "us",
            "<= 500 us VM",
            per["VM"][0] <= 500e-6,
        ),
    ]
    no_gauge = FilterModel(model, SensorSuite.default().without("fuel_gauge"))
    meas = no_gauge.suite.measure(model, flight(model, 20.0), seed=0)
    mhe_times = {}
    for label, cg in (("VM", False), ("compiled", True)):
        try:
            mhe = MHE(no_gauge, window=10.0, codegen=cg)
        except Exception as exc:  # reported in the table, not hidden
            mhe_times[label] = (float("nan"), f"{type(exc).__name__}: {exc}"[:80])
            continue
        run_t0 = time.perf_counter()
        res = mhe.run(meas, *start(no_gauge, meas, 2))
        mhe_times[label] = ((time.perf_counter() - run_t0) / max(res.t.size, 1), "")
    rows.append(
        Row(
            "estimation",
            "MHE step, 10 s window (20 nodes, 19 states; warm)",
            "compiled",
            mhe_times["compiled"][0] * 1e3,
            "VM",
            mhe_times["VM"][0] * 1e3,
            "ms",
            "<= 10 ms",
            mhe_times["compiled"][0] <= 10e-3,
            "per window solve incl. covariance; " + mhe_times["compiled"][1],
        )
    )
    return rows


def monte_carlo(
    model: AirshipModel, seeds: int, t_end: float, kind: str = "ekf"
) -> tuple[list[Row], str]:
    fm = FilterModel(model, SensorSuite.default().without("fuel_gauge"))
    truth = flight(model, t_end)
    ekf = EKF(fm, codegen=True) if kind == "ekf" else UKF(fm)
    label = kind.upper()
    cap = model.params.tanks[0].capacity
    errs, sds, nees_runs, nis_runs, dof = [], [], [], [], None
    t0 = time.perf_counter()
    for seed in range(seeds):
        meas = fm.suite.measure(model, truth, seed=seed)
        res = ekf.run(meas, *start(fm, meas, 1000 + seed))
        true = fm.truth(meas)[-1, fm.index(FUEL)]
        errs.append(res.estimate(FUEL)[-1] - true)
        sds.append(res.sigma(FUEL)[-1])
        nees_runs.append(res.nees[1:])
        nis_runs.append(res.nis[1:])
        dof = res.nis_dof[1:]
    wall = time.perf_counter() - t0
    errs, sds = np.abs(errs), np.asarray(sds)
    within = float(np.mean(errs < 0.02 * cap))
    in3 = float(np.mean(errs <= 3 * sds))
    n = consistency_summary(nees_runs, fm.n)
    s = consistency_summary(nis_runs, dof)
    rows = [
        Row(
            "estimation",
            f"fuel error after {t_end:g} s, gauge failed (max over {seeds} seeds)",
            label,
            float(errs.max()),
            "2 % of tank",
            0.02 * cap,
            "kg",
            "<= 2 % of tank",
            within == 1.0,
            f"{within:.0%} of seeds within 2 %",
        ),
        Row(
            "estimation",
            "seeds with |error| <= 3 sigma",
            label,
            in3 * 100,
            "",
            None,
            "%",
            ">= 95 %",
            in3 >= 0.95,
        ),
        Row(
            "estimation",
            "times with the seed-averaged NEES inside 95 % bounds",
            label,
            n["inside"] * 100,
            "",
            None,
            "%",
            "~95 %",
            None,
            f"mean NEES / n = {n['mean_normalised']:.2f}",
        ),
        Row(
            "estimation",
            "times with the seed-averaged NIS inside 95 % bounds",
            label,
            s["inside"] * 100,
            "",
            None,
            "%",
            "~95 %",
            None,
            f"mean NIS / dof = {s['mean_normalised']:.2f}",
        ),
    ]
    how = "compiled EKF" if kind == "ekf" else "UKF in the VM"
    return rows, f"Monte Carlo: {seeds} seeds x {t_end:g} s in {wall:.0f} s ({how})"


def run(quick: bool) -> list[Row]:
    """The rows for ``bench/run_all.py``: the timings and the Monte Carlo (50 seeds over 1000 s;
    ``quick``: 5 over 200 s)."""
    model = AirshipModel(AirshipParams.as500())
    seeds, t_end = (5, 200.0) if quick else (50, 1000.0)
    return timings(model, quick) + monte_carlo(model, seeds, t_end)[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="5 seeds over 200 s")
    ap.add_argument("--seeds", type=int, default=None, help="Monte Carlo seeds (0: skip)")
    ap.add_argument("--t-end", type=float, default=None, help="flight length (s)")
    ap.add_argument("--no-timing", action="store_true", help="only the Monte Carlo")
    ap.add_argument("--filter", choices=("ekf", "ukf"), default="ekf", help="Monte Carlo filter")
    args = ap.parse_args()
    seeds = args.seeds if args.seeds is not None else (5 if args.quick else 50)
    t_end = args.t_end if args.t_end is not None else (200.0 if args.quick else 1000.0)
    model = AirshipModel(AirshipParams.as500())
    rows = [] if args.no_timing else timings(model, args.quick)
    note = ""
    if seeds:
        mc, note = monte_carlo(model, seeds, t_end, args.filter)
        rows += mc
    print(rows_table(rows))
    if note:
        print(note)


if __name__ == "__main__":
    main()
