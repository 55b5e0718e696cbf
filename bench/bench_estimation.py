"""Estimation: the EKF step (one fused Function, sequential scalar updates, the step's Jacobian
by RK4 on the variational equations, one call through its pre-allocated buffers) beside the
previous routes (the same step through the generic wrapper; the fused step with the Jacobian
by AD through the RK4 step; the batch update in the Joseph form), compiled and in the CasADi
VM, wall and CPU time; the MHE window solve (10 s window) by Gauss–Newton beside Ipopt on the
same problem; and the fuel mass from motion alone (gauge failed) over seeds with
NEES/NIS.

The filters run on the AS500's open-loop thrust run (20 N from hover, RK4 every 0.1 s) with the
default sensors (``airship_casadi.estimation.SensorSuite.default()``). Timings are per step, the
best of several rounds, measured side by side in one process; the load average is printed, and
the wall/CPU ratio of a single-threaded NumPy probe says how much of a wall time the load
adds (on an idle machine it is 1).

    python bench/bench_estimation.py [--quick] [--seeds N] [--t-end S] [--q-scale S]

``--seeds 0`` skips the Monte Carlo, ``--no-timing`` the timings (default 50 seeds over 1000 s;
``--quick``: 5 over 200 s); ``--q-scale`` multiplies the model states' process noise.
"""

from __future__ import annotations

import argparse
import itertools
import os
import time

import casadi as ca
import numpy as np
from common import Row, best_time, rows_table

import airship_casadi.estimation.ekf as ekf_module
from airship_casadi import AirshipModel, AirshipParams, simulate
from airship_casadi.estimation import (
    EKF,
    MHE,
    PROCESS_NOISE,
    UKF,
    FilterModel,
    SensorSuite,
    consistency_summary,
)
from airship_casadi.estimation.filter_model import NumericFunction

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


class BatchEKF(EKF):
    """The previous route, the baseline: the same predict, then one batch update of all channels
    in the Joseph form multiplied out, ``P⁻ − K H P⁻ − (K H P⁻)ᵀ + K S Kᵀ``, on a dense
    symbolic ``P`` (``S⁻¹`` by CasADi's symbolic solve)."""

    def _build(self, kinds):
        fm = self.fm
        xa, u, wind = fm.symbols()
        P = ca.SX.sym("P", fm.n, fm.n)
        x_next = fm.step_expression(xa, u, wind, self.dt)
        Phi = ca.jacobian(x_next, xa)
        P_pred = Phi @ P @ Phi.T + ca.DM(self.Q)
        xp = ca.SX.sym("xp", fm.n)
        hp = fm.measurement_expression(kinds, xp, u, wind)
        y = ca.SX.sym("y", hp.numel())
        h, H = ca.Function("h", [xp, u, wind], [hp, ca.jacobian(hp, xp)])(x_next, u, wind)
        nu = y - h
        angle = fm.angle_mask(kinds)
        nu = ca.vertcat(
            *(ca.atan2(ca.sin(nu[i]), ca.cos(nu[i])) if a else nu[i] for i, a in enumerate(angle))
        )
        R = ca.diag(ca.DM(fm.measurement_variance(kinds)))
        PHt = P_pred @ H.T
        S = H @ PHt + R
        K = ca.solve(S, PHt.T).T
        KHP = K @ PHt.T
        P_new = P_pred - KHP - KHP.T + K @ S @ K.T
        return ca.Function(
            "ekf_batch_step",
            [xa, P, u, wind, y],
            [x_next + K @ nu, 0.5 * (P_new + P_new.T), ca.dot(nu, ca.solve(S, nu))],
        )


def _ad_step_and_jacobian(fm, xa, u, wind, dt):
    x_next = fm.step_expression(xa, u, wind, dt)
    return x_next, ca.jacobian(x_next, xa)


class ADFusedEKF(EKF):
    """The previous fused step: the same Function, its Jacobian by AD through the RK4 step."""

    def _build(self, kinds, masked=False):
        saved = ekf_module._step_and_jacobian
        ekf_module._step_and_jacobian = _ad_step_and_jacobian
        try:
            return super()._build(kinds, masked)
        finally:
            ekf_module._step_and_jacobian = saved


class PreviousStepEKF(EKF):
    """The previous single step: the same fused Function evaluated through the generic buffer
    wrapper (every input reordered column-major by ``numpy.ravel``, the outputs reshaped and
    copied)."""

    def step(self, mean, cov, u, kinds, y):
        kinds = tuple(kinds)
        if kinds not in self._buffers:
            self._buffers[kinds] = NumericFunction(self.step_function(kinds))
        x, P, nis = self._buffers[kinds](mean, cov, u, self.wind, y)
        n = self.fm.n
        return x.copy(), P.reshape(n, n, order="F").copy(), float(nis[0])


def wall_per_cpu() -> float:
    """Wall over CPU time of a single-threaded NumPy loop (1 on an idle core; the factor the
    machine's load puts on every wall time measured now)."""
    a = np.random.default_rng(0).standard_normal(2000)
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(20000):
        a = np.sin(a)
    return (time.perf_counter() - t0) / max(time.process_time() - c0, 1e-9)


def load() -> str:
    return "load average {:.1f} / {:.1f} / {:.1f} (1 / 5 / 15 min), {} cores".format(
        *os.getloadavg(), os.cpu_count()
    )


def timings(model: AirshipModel, quick: bool) -> list[Row]:
    fm = FilterModel(model, SensorSuite.default())
    meas = fm.suite.measure(model, flight(model, 20.0), seed=0)
    mean, cov = start(fm, meas, 1)
    kinds = fm.suite.kinds
    k = 10  # every sensor gives a sample at t = 1 s
    y = np.concatenate([meas.values[q][k] for q in kinds])
    u = meas.controls[k - 1]
    routes = (
        ("fused", EKF),
        ("previous", PreviousStepEKF),
        ("fused AD", ADFusedEKF),
        ("batch", BatchEKF),
    )
    filters = {
        (route, label): cls(fm, codegen=cg)
        for route, cls in routes
        for label, cg in (("VM", False), ("compiled", True))
    }
    build = {}
    for key, ekf in filters.items():
        t0 = time.perf_counter()
        ekf.step(mean, cov, u, kinds, y)
        build[key] = time.perf_counter() - t0
    same = filters["fused", "VM"].step(mean, cov, u, kinds, y)
    ref = filters["batch", "VM"].step(mean, cov, u, kinds, y)

    def rel(a, b):
        return max(float(np.max(np.abs(p - q)) / np.max(np.abs(q))) for p, q in zip(a[:2], b[:2]))

    diff = rel(same, ref)
    # the step against the previous one, compiled: the same numbers to rounding
    to_previous = rel(
        filters["fused", "compiled"].step(mean, cov, u, kinds, y),
        filters["previous", "compiled"].step(mean, cov, u, kinds, y),
    )
    per = {key: float("inf") for key in filters}
    cpu = dict(per)  # the process's CPU time per step: what the load's waiting leaves out
    for _ in range(10):  # interleaved rounds: the load hits every variant alike
        for key, ekf in filters.items():
            n = 50 if key[1] == "compiled" else 10
            c0 = time.process_time()
            per[key] = min(per[key], best_time(lambda e=ekf: e.step(mean, cov, u, kinds, y), 1, n))
            cpu[key] = min(cpu[key], (time.process_time() - c0) / (n + 1))
    instr = {r: cls(fm).step_function(kinds).n_instructions() for r, cls in routes}
    probe = wall_per_cpu()
    # the output-feedback loop's route: 100 steps in one call (every channel present)
    rows_y, mask = np.tile(y, (100, 1)), np.ones((100, y.size))
    batched = filters["fused", "compiled"]

    def hundred():
        return batched.steps(mean, cov, np.tile(u, (100, 1)), rows_y, mask)

    hundred()  # built and compiled (cached) first
    c0 = time.process_time()
    per_row = best_time(hundred, 3)
    per_row_cpu = (time.process_time() - c0) / 4
    in_one = (
        f"; EKF.steps (the loop's route), 100 in one call: {per_row * 1e4:.0f} us wall, "
        f"{per_row_cpu * 1e4:.0f} us CPU per step"
    )
    rows = []
    for label, target, limit in (("compiled", "<= 50 us", 50e-6), ("VM", "<= 500 us", 500e-6)):
        new, old = ("fused", label), ("previous", label)
        rows.append(
            Row(
                "estimation",
                f"EKF step, all sensors (20 states, 16 channels), {label}",
                "one call through its buffers",
                per[new] * 1e6,
                "previous (generic wrapper)",
                per[old] * 1e6,
                "us",
                target,
                per[new] <= limit,
                f"CPU time {cpu[new] * 1e6:.0f} vs {cpu[old] * 1e6:.0f} us; fused step with the "
                f"AD Jacobian {per['fused AD', label] * 1e6:.0f} us, batch Joseph update "
                f"{per['batch', label] * 1e6:.0f} us; {instr['fused']} SX instructions "
                f"({instr['fused AD']} AD Jacobian, {instr['batch']} batch); "
                f"build {build[new]:.1f} s vs {build[old]:.1f} s; "
                f"wall/CPU of a single-threaded probe {probe:.1f}"
                + (
                    f"; largest relative difference to the batch {diff:.1e}"
                    if label == "VM"
                    else f"; to the previous step {to_previous:.1e}" + in_one
                ),
            )
        )
    no_gauge = FilterModel(model, SensorSuite.default().without("fuel_gauge"))
    meas = no_gauge.suite.measure(model, flight(model, 20.0), seed=0)
    prior = start(no_gauge, meas, 2)
    solvers, steps = {}, {}
    for method in ("gauss-newton", "ipopt"):
        mhe = MHE(no_gauge, window=10.0, codegen=True, method=method)
        counts: list[int] = []
        solve = mhe.solve

        def counted(*a, solve=solve, counts=counts):
            out = solve(*a)
            counts.append(out["iterations"])
            return out

        mhe.solve = counted
        mhe.run(meas, *prior)  # warm-up (and compilation, cached)
        solvers[method], steps[method] = mhe, counts
    mhe_times = {method: float("inf") for method in solvers}
    mhe_cpu = dict(mhe_times)
    for _ in range(3):  # interleaved rounds, the best of each
        for method, mhe in solvers.items():
            steps[method].clear()
            run_t0, c0 = time.perf_counter(), time.process_time()
            res = mhe.run(meas, *prior)
            per = (time.perf_counter() - run_t0) / max(res.t.size, 1)
            mhe_times[method] = min(mhe_times[method], per)
            mhe_cpu[method] = min(mhe_cpu[method], (time.process_time() - c0) / res.t.size)
    iters = {m: f"{np.mean(c):.1f} ({min(c)}-{max(c)})" for m, c in steps.items()}
    rows.append(
        Row(
            "estimation",
            "MHE window solve, 10 s window (20 nodes, 19 states), compiled",
            "Gauss-Newton",
            mhe_times["gauss-newton"] * 1e3,
            "Ipopt",
            mhe_times["ipopt"] * 1e3,
            "ms",
            "<= 10 ms",
            mhe_times["gauss-newton"] <= 10e-3,
            f"CPU time {mhe_cpu['gauss-newton'] * 1e3:.1f} vs {mhe_cpu['ipopt'] * 1e3:.1f} ms "
            f"(wall/CPU of a single-threaded probe {wall_per_cpu():.1f}: the gap is the load); "
            f"mean over the 21 windows of a 20 s run (warm start, covariance included); steps "
            f"per window {iters['gauss-newton']} vs Ipopt iterations {iters['ipopt']}",
        )
    )
    return rows


def monte_carlo(
    model: AirshipModel, seeds: int, t_end: float, kind: str = "ekf", q_scale: float = 1.0
) -> tuple[list[Row], str]:
    noise = {group: q * q_scale for group, q in PROCESS_NOISE.items()}
    fm = FilterModel(model, SensorSuite.default().without("fuel_gauge"), process_noise=noise)
    truth = flight(model, t_end)
    dt = fm.suite.dt
    ekf = EKF(fm, codegen=True) if kind == "ekf" else UKF(fm, codegen=True)
    label = kind.upper()
    cap = model.params.tanks[0].capacity
    errs, sds, nees_runs, nis_runs, dof, stopped = [], [], [], [], None, []
    t0 = time.perf_counter()
    for seed in range(seeds):
        meas = fm.suite.measure(model, truth, seed=seed)
        res = ekf.run(meas, *start(fm, meas, 1000 + seed))
        if res.partial:  # reported, not averaged
            stopped.append(res.message)
            continue
        true = fm.truth(meas)[-1, fm.index(FUEL)]
        errs.append(res.estimate(FUEL)[-1] - true)
        sds.append(res.sigma(FUEL)[-1])
        nees_runs.append(res.nees[1:])
        nis_runs.append(res.nis[1:])
        dof = res.nis_dof[1:]
    wall = time.perf_counter() - t0
    if not errs:
        return [], f"Monte Carlo: all {seeds} runs stopped (first: {stopped[0]})"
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
    how = "compiled EKF" if kind == "ekf" else "compiled UKF"
    runs = np.asarray(nees_runs) / fm.n
    edges = np.round(np.array([0.0, 0.05, 0.25, 0.5, 1.0]) * runs.shape[1]).astype(int)
    by_time = ", ".join(
        f"{a * dt:g}-{b * dt:g} s: {runs[:, a:b].mean():.2f}"
        for a, b in itertools.pairwise(edges)
        if b > a
    )
    note = (
        f"Monte Carlo: {seeds} seeds x {t_end:g} s in {wall:.0f} s ({how}, process noise of the "
        f"model states x {q_scale:g}); seed-averaged NEES / n by time, {by_time}; "
        f"{len(stopped)} runs stopped" + (f" (first: {stopped[0]})" if stopped else "")
    )
    return rows, note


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
    ap.add_argument(
        "--q-scale", type=float, default=1.0, help="factor on the model states' process noise"
    )
    args = ap.parse_args()
    seeds = args.seeds if args.seeds is not None else (5 if args.quick else 50)
    t_end = args.t_end if args.t_end is not None else (200.0 if args.quick else 1000.0)
    model = AirshipModel(AirshipParams.as500())
    rows = [] if args.no_timing else timings(model, args.quick)
    note = ""
    if seeds:
        mc, note = monte_carlo(model, seeds, t_end, args.filter, args.q_scale)
        rows += mc
    print(rows_table(rows))
    print(load())
    if note:
        print(note)


if __name__ == "__main__":
    main()
