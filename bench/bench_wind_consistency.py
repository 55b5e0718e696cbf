"""Filter consistency with the wind estimated: NEES and NIS of the EKF or UKF with wind states
over Monte Carlo runs, in calm air and in Dryden turbulence (W20 = 5 m/s).

The flight is the AS500's open-loop thrust run (20 N from 20 m/s, RK4 every 0.1 s) with the
default sensors, gauge failed; each seed its own sensor noise, its own start drawn from the
prior around the truth and (in turbulence) its own Dryden realisation
(``DrydenTurbulence.low_altitude(20 m, W20, 20 m/s, seed)``). The filter's wind states:
calm, a random walk of 0.01 m/s/sqrt(s) (``--calm-walk``; ``--calm-rate-std 0``: the IMU's
variance not inflated by the walk's rate), the default ``PROCESS_NOISE`` floor; turbulence,
``WindStates.dryden(20 m, W20, 20 m/s)``, its noise from the spectra read at the flight's RK4
stages (``turbulence_steps``: the simulator's steps per interval), with the default floor
(``--floor default``, the default) or the tuned ``TURBULENCE_PROCESS_NOISE``
(``--floor turbulence``). ``--q-scale`` multiplies the floor of the model states. ``--channels``
also prints the NIS per channel (the batch innovation at each prediction over its variance;
a fix one step old, the GNSS's, at the step's start where the filters update it) and every
run's mean squared error over variance per state.

    python bench/bench_wind_consistency.py --condition turbulence --filter ekf --seeds 50 \
        --t-end 60
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np
from common import REPO  # noqa: F401  (puts the repository on the path)

from airship_casadi import AirshipModel, AirshipParams, simulate
from airship_casadi.estimation import EKF, UKF, FilterModel, SensorSuite, consistency_summary
from airship_casadi.estimation.filter_model import (
    PROCESS_NOISE,
    TURBULENCE_PROCESS_NOISE,
    WindStates,
)
from airship_casadi.settings import IntegratorOptions
from airship_casadi.wind.profiles import DrydenTurbulence

ALTITUDE, AIRSPEED = 20.0, 20.0


def filter_model(model, condition: str, args):
    suite = SensorSuite.default().without("fuel_gauge")
    turbulent = condition == "turbulence" and args.floor == "turbulence"
    floor = TURBULENCE_PROCESS_NOISE if turbulent else PROCESS_NOISE
    noise = {k: v * args.q_scale for k, v in (PROCESS_NOISE | floor).items()}
    if args.no_wind_states:
        return FilterModel(model, suite, process_noise=noise)
    if condition == "calm":
        ws = WindStates((args.calm_walk,) * 3, rate_std=args.calm_rate_std)
    else:
        ws = WindStates.dryden(ALTITUDE, args.w20, AIRSPEED)
        return FilterModel(
            model, suite, wind_states=ws, process_noise=noise, turbulence_steps=flight_steps()
        )
    return FilterModel(model, suite, wind_states=ws, process_noise=noise)


def grid(t_end: float) -> np.ndarray:
    """The flight's output grid (s)."""
    return np.arange(0.0, t_end + 0.05, 0.1)


def flight_steps(t_end: float = 60.0) -> int:
    """The RK4 steps per output interval of the flight, as the simulator splits them
    (``ceil(max interval / rk4_max_step)``): 2, the grid's intervals exceeding 0.1 s by
    rounding."""
    return int(np.ceil(np.max(np.diff(grid(t_end))) / IntegratorOptions().rk4_max_step))


def flight(model, t_end: float, wind):
    return simulate(
        model,
        model.hover_state(AIRSPEED),
        grid(t_end),
        controls={"T_main": 20.0},
        integrator={"method": "rk4"},
        wind=wind,
    )


def monte_carlo(args) -> str:
    model = AirshipModel(AirshipParams.as500())
    fm = filter_model(model, args.condition, args)
    est = (EKF if args.filter == "ekf" else UKF)(fm, codegen=True)
    calm = flight(model, args.t_end, None) if args.condition == "calm" else None
    nees_runs, nis_runs, stopped, dof = [], [], [], None
    start_nees = []  # per run: the NEES of the drawn start against the prior covariance
    channel_runs: list[dict] = []  # per run: channel -> normalised innovations squared
    state_runs: list[np.ndarray] = []  # per run: (times, n) error squared over variance
    t0 = time.perf_counter()
    for seed in range(args.seeds):
        truth = calm
        if truth is None:
            wind = DrydenTurbulence.low_altitude(ALTITUDE, args.w20, AIRSPEED, seed=seed)
            truth = flight(model, args.t_end, wind)
        meas = fm.suite.measure(model, truth, seed=seed)
        x0 = fm.truth(meas)[0]
        _, cov = fm.prior(x0[fm.model_slice], 0.3)
        if args.channels:
            res = channel_run(fm, est, meas, fm.draw(x0, cov, 1000 + seed), cov, channel_runs)
        else:
            res = est.run(meas, fm.draw(x0, cov, 1000 + seed), cov)
        if res.partial:
            stopped.append(f"seed {seed}: {res.message}")
            continue
        start_nees.append(res.nees[0])
        nees_runs.append(res.nees[1:])
        state_runs.append(((res.mean - fm.truth(meas)) / res.std)[1:] ** 2)
        nis_runs.append(res.nis[1:])
        dof = res.nis_dof[1:]
        if (seed + 1) % 10 == 0 and seed + 1 < args.seeds:  # progress: the numbers so far
            print(report(args, fm, seed + 1, t0, nees_runs, nis_runs, dof, stopped), flush=True)
    out = report(args, fm, args.seeds, t0, nees_runs, nis_runs, dof, stopped)
    if nees_runs:  # the prior against the draw, and the first seconds step by step
        spread = np.sqrt(2.0 / (fm.n * len(start_nees)))
        early = np.mean(nees_runs, axis=0)[:30] / fm.n
        out += (
            f"\n  NEES / n of the drawn start {np.mean(start_nees) / fm.n:.3f} (chi-square: 1 "
            f"+- {spread:.3f}); first 3 s per 0.5 s: "
            + ", ".join(f"{v:.2f}" for v in early.reshape(6, 5).mean(axis=1))
        )
    if state_runs:
        per_state = np.mean(state_runs, axis=(0, 1))
        out += "\n  mean e^2 / P per state: " + ", ".join(
            f"{name} {v:.2f}" for name, v in zip(fm.names, per_state, strict=True)
        )
    if channel_runs:
        names = [c for s in fm.suite.sensors for c in s.channels]
        means = {c: np.mean(np.concatenate([r[c] for r in channel_runs])) for c in names}
        out += "\n  mean nu^2 / S per channel (the batch innovation at the prediction): " + (
            ", ".join(f"{c} {v:.2f}" for c, v in means.items())
        )
    return out


def channel_run(fm, est, meas, mean0, cov0, channel_runs):
    """The filter run with every channel's normalised innovation squared recorded: ``ν_c² /
    S_cc`` of the batch innovation at the prediction (``S = H P⁻ Hᵀ + R``, ``H`` at ``x⁻``;
    a fix of the step's start, ``FilterModel.delayed``: at the step's start ``x``, ``P``),
    appended to ``channel_runs`` as one dict per run."""
    import casadi as ca

    from airship_casadi.estimation.filter_model import run_steps
    from airship_casadi.estimation.sensors import wrap_angle

    record = {c: [] for s in fm.suite.sensors for c in s.channels}
    jac: dict = {}

    def parts(kinds, compensate):
        if (kinds, compensate) not in jac:
            xs, us, ws = fm.symbols()
            h = fm.measurement_expression(kinds, xs, us, ws, compensate=compensate)
            r = fm.measurement_variance_expression(kinds, xs, us, ws, fm.suite.dt, compensate)
            fn = ca.Function("hHr", [xs, us, ws], [h, ca.jacobian(h, xs), r])
            jac[kinds, compensate] = fn
        return jac[kinds, compensate]

    def normalised(kinds, y, compensate, x, P, u):
        h, H, r = (np.asarray(a) for a in parts(kinds, compensate)(x, u, est.wind))
        nu = y - h.ravel()
        angle = fm.angle_mask(kinds)
        nu[angle] = wrap_angle(nu[angle])
        S = np.einsum("ij,jk,ik->i", H, P, H) + r.ravel()
        names = [c for q in kinds for c in fm.suite[q].channels]
        for c, v in zip(names, nu**2 / S, strict=True):
            record[c].append(v)

    def step(k, mean, cov, kinds, y):
        u = meas.controls[k - 1]
        delayed = fm.delayed(kinds, est.dt)  # fixes of the step's start: at the prior
        if delayed:
            normalised(
                delayed, np.concatenate([meas.values[q][k] for q in delayed]), False, mean, cov, u
            )
        now = tuple(q for q in kinds if q not in delayed)
        if now:
            x_pred, P_pred, _ = est.step(mean, cov, u, (), np.zeros(0))
            normalised(
                now, np.concatenate([meas.values[q][k] for q in now]), True, x_pred, P_pred, u
            )
        return est.step(mean, cov, u, kinds, y)

    res = run_steps(fm, meas, mean0, cov0, step, "ekf")
    channel_runs.append({c: np.asarray(v) for c, v in record.items()})
    return res


def report(args, fm, seeds, t0, nees_runs, nis_runs, dof, stopped) -> str:
    """The consistency over the runs so far."""
    wall = time.perf_counter() - t0
    head = (
        f"{args.filter.upper()} {args.condition}"
        + (f" W20 = {args.w20:g} m/s" if args.condition != "calm" else "")
        + (", no wind states" if args.no_wind_states else f", wind states ({fm.n} states)")
        + (", tuned floor" if args.floor == "turbulence" and args.condition != "calm" else "")
        + (f", model-state floor x {args.q_scale:g}" if args.q_scale != 1 else "")
        + (f", calm walk {args.calm_walk:g}" if args.condition == "calm" else "")
        + (f", calm rate std {args.calm_rate_std:g}" if args.calm_rate_std is not None else "")
        + f": {seeds} seeds x {args.t_end:g} s in {wall:.0f} s; {len(stopped)} stopped"
    )
    if not nees_runs:
        return head + f" (first: {stopped[0]})"
    n = consistency_summary(nees_runs, fm.n)
    s = consistency_summary(nis_runs, dof)
    runs = np.asarray(nees_runs) / fm.n
    edges = np.round(np.array([0.0, 0.05, 0.25, 0.5, 1.0]) * runs.shape[1]).astype(int)
    by_time = ", ".join(
        f"{a * 0.1:g}-{b * 0.1:g} s: {runs[:, a:b].mean():.2f}"
        for a, b in itertools.pairwise(edges)
        if b > a
    )
    return (
        f"{head}\n  NEES inside 95 % bounds {100 * n['inside']:.1f} % of times, mean NEES / n "
        f"{n['mean_normalised']:.2f} ({by_time})\n  NIS inside 95 % bounds "
        f"{100 * s['inside']:.1f} %, mean NIS / dof {s['mean_normalised']:.2f}"
        + (f"\n  stopped: {stopped[:3]}" if stopped else "")
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--condition", choices=("calm", "turbulence"), default="calm")
    ap.add_argument("--filter", choices=("ekf", "ukf"), default="ekf")
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--t-end", type=float, default=300.0, help="flight length (s)")
    ap.add_argument("--w20", type=float, default=5.0, help="W20 of the turbulence (m/s)")
    ap.add_argument("--calm-walk", type=float, default=0.01, help="calm wind walk (m/s/sqrt(s))")
    ap.add_argument("--no-wind-states", action="store_true", help="the filter without them")
    ap.add_argument(
        "--calm-rate-std", type=float, default=None, help="calm: the wind rate the IMU reads"
    )
    ap.add_argument("--q-scale", type=float, default=1.0, help="factor on the model-state floor")
    ap.add_argument(
        "--floor",
        choices=("turbulence", "default"),
        default="default",
        help="turbulence: the default PROCESS_NOISE or the tuned TURBULENCE_PROCESS_NOISE",
    )
    ap.add_argument(
        "--channels", action="store_true", help="also the NIS per channel (slower: per step)"
    )
    print(monte_carlo(ap.parse_args()), flush=True)


if __name__ == "__main__":
    main()
