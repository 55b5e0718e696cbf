"""Identification: the fit's time, the coverage of its 95% intervals, and the sign experiment.

* **time** — 8 coefficients (:data:`FREE`) fitted to three flights (an elevator 3-2-1-1, a rudder
  doublet, both of them) of ``--duration`` seconds (600 s by default) at 10 Hz; target: <= 10 s.
  Reported: the problem build and the Ipopt solve, separately, wall-clock and CPU time of this
  process (on a shared machine the CPU time is the figure to compare with the target).
* **coverage** — ``--seeds`` hidden truths, each free coefficient of the AS500 scaled by
  ``1 + U(−0.3, 0.3)`` (seeded), flown (the ``combined`` manoeuvre, ``--coverage-duration``
  seconds) with the default sensor noise, fitted from the nominal AS500; counted: the truth
  inside the estimate's 95% interval, per parameter the report calls determined; target >= 90%.
  Also the replay: the RMS weighted residual of each channel (1 = the noise level).
* **sign** — :func:`~airship_casadi.identify.sign.sign_experiment` for both readings and every
  seed; target: the generating reading recovered every time.

Run: ``python bench/bench_identify.py`` (``--quick``: 60 s flights, 3 seeds). The machine may be
shared: times are wall-clock of this one process.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import REPO  # noqa: F401  (puts the repository on sys.path)

from airship_casadi import AirshipParams
from airship_casadi.identify import free_parameters, identify, with_values
from airship_casadi.identify.design import manoeuvre_flight
from airship_casadi.identify.problem import OutputErrorProblem
from airship_casadi.identify.sign import sign_experiment

FREE = ("CX1", "CZ1", "CZ4", "CM1", "CM4", "CY4", "CN1", "CN4")
FLIGHTS = ("elevator_3211", "rudder_doublet", "combined")


def perturbed(params: AirshipParams, seed: int, spread: float = 0.3) -> AirshipParams:
    """``params`` with every free coefficient scaled by ``1 + U(−spread, spread)``."""
    rng = np.random.default_rng(1000 + seed)
    return with_values(
        params,
        {
            p.name: p.value * (1 + rng.uniform(-spread, spread))
            for p in free_parameters(params, FREE)
        },
    )


def bench_time(duration: float) -> dict:
    nominal = AirshipParams.as500()
    truth = perturbed(nominal, 0)
    logs = [manoeuvre_flight(truth, name, duration, seed=k) for k, name in enumerate(FLIGHTS)]
    t0, c0 = time.perf_counter(), time.process_time()
    prob = OutputErrorProblem(nominal, logs, FREE)
    build, build_cpu = time.perf_counter() - t0, time.process_time() - c0
    c0 = time.process_time()
    sol = prob.solve()
    return {
        "samples": sum(lg.t.size for lg in logs),
        "build_s": build,
        "build_cpu": build_cpu,
        "solve_cpu": time.process_time() - c0,
        "solve_s": sol["seconds"],
        "iterations": sol["iterations"],
        "status": sol["status"],
    }


def bench_coverage(seeds: int, duration: float) -> dict:
    nominal = AirshipParams.as500()
    inside = total = 0
    rms = []
    misses: dict[str, int] = {}
    for seed in range(seeds):
        truth = perturbed(nominal, seed)
        log = manoeuvre_flight(truth, "combined", duration, seed=seed)
        fit = identify([log], nominal, FREE)
        values = {p.name: p.value for p in free_parameters(truth, FREE)}
        for name in fit.identifiability.identifiable:
            lo, hi = fit.interval(name)
            ok = lo <= values[name] <= hi
            inside += ok
            total += 1
            if not ok:
                misses[name] = misses.get(name, 0) + 1
        rms.append(max(fit.rms[0].values()))
        print(f"coverage: seed {seed}: {inside}/{total} so far ({fit.status})", flush=True)
    return {"inside": inside, "total": total, "misses": misses, "worst_rms": max(rms)}


def bench_sign(seeds: int, duration: float) -> dict:
    rows = []
    for gen in ("figures", "printed"):
        for seed in range(seeds):
            out = sign_experiment(gen, seed=seed, duration=duration)
            rows.append(
                (
                    gen,
                    seed,
                    out.recovered,
                    out.log10_odds,
                    out.elevator_cp,
                    out.rudder_cp,
                    out.fit.status,
                )
            )
    return {"rows": rows, "all": all(r[0] == r[2] for r in rows)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="60 s flights, 3 seeds")
    ap.add_argument("--duration", type=float, default=600.0, help="time benchmark flights (s)")
    ap.add_argument("--seeds", type=int, default=50, help="coverage and sign seeds")
    ap.add_argument("--coverage-duration", type=float, default=60.0, help="coverage flights (s)")
    ap.add_argument("--only", choices=("time", "coverage", "sign"), default=None)
    args = ap.parse_args()
    if args.quick:
        args.duration, args.seeds = 60.0, 3
    if args.only in (None, "time"):
        r = bench_time(args.duration)
        print(
            f"time: 8 coefficients, 3 x {args.duration:g} s at 10 Hz ({r['samples']} samples): "
            f"build {r['build_s']:.1f} s wall ({r['build_cpu']:.1f} s CPU), solve "
            f"{r['solve_s']:.1f} s wall ({r['solve_cpu']:.1f} s CPU; {r['iterations']} "
            f"iterations, {r['status']}); target solve <= 10 s: "
            f"{'met' if r['solve_cpu'] <= 10 else 'NOT met'} (CPU time: the machine is shared)",
            flush=True,
        )
    if args.only in (None, "coverage"):
        r = bench_coverage(args.seeds, args.coverage_duration)
        frac = r["inside"] / max(r["total"], 1)
        print(
            f"coverage: {args.seeds} seeds, {r['inside']}/{r['total']} = {frac:.1%} of the "
            f"determined parameters' truths inside their 95% intervals (target >= 90%: "
            f"{'met' if frac >= 0.9 else 'NOT met'}); misses {r['misses']}; worst channel RMS "
            f"weighted residual {r['worst_rms']:.3f}",
            flush=True,
        )
    if args.only in (None, "sign"):
        r = bench_sign(args.seeds, 40.0)
        for gen, seed, rec, odds, e, ru, status in r["rows"]:
            print(
                f"sign: {gen} seed {seed}: recovered {rec}, log10 odds {odds:.4g}, elevator cp "
                f"{e[0]:+.3f} ± {e[1]:.3f} m, rudder cp {ru[0]:+.3f} ± {ru[1]:.3f} m ({status})"
            )
        print(f"sign: generating reading recovered in every seed: {r['all']}", flush=True)


if __name__ == "__main__":
    main()
