"""Output feedback on the full 6-DOF tasks: the scheduled LQR flying the heading hold and the
crosswind track on the true state and on the EKF with wind states, in calm air, a crosswind step
and Dryden turbulence (W20 = 5 m/s).

The EKF (CasADi VM: for a short flight compiling its steps costs more than it saves) reads
the default sensors (the fuel gauge included) and estimates the NED wind: in calm air and the
crosswind step a random walk ``WindStates.gust(3 m/s, 10 s)`` (the step's amplitude over its
rise time); in turbulence ``WindStates.dryden(20 m, W20, 20 m/s)`` with
``TURBULENCE_PROCESS_NOISE``. Medians over the seeds, the worst seed in brackets.

    python bench/bench_full_flight_feedback.py --duration 600 --seeds 5
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import REPO  # noqa: F401  (puts the repository on the path)

from airship_casadi.cases import full_flight
from airship_casadi.control import Condition, OutputFeedback, run_closed_loop, scheduled_lqr
from airship_casadi.control.metrics import run_metrics
from airship_casadi.control.output_feedback import estimation_metrics
from airship_casadi.estimation import EKF, FilterModel, SensorSuite
from airship_casadi.estimation.filter_model import TURBULENCE_PROCESS_NOISE, WindStates
from airship_casadi.wind.spec import parse_field

STEP = "step(change=[0, 3, 0], time=100, rise_time=10)"
TASKS = {
    "heading-hold": full_flight.heading_hold_task,
    "crosswind-track": full_flight.track_hold_task,
}
CONDITIONS = {
    "calm": Condition("calm"),
    "crosswind step": Condition("field", field=parse_field(STEP), name="crosswind step"),
    "turbulence-5": Condition("turbulence", w20=5.0),
}


def feedback(task, condition: str) -> OutputFeedback:
    """The EKF with the wind states of ``condition`` (see the module docstring)."""
    suite = SensorSuite.default(task.model.params.n_tanks)
    if condition == "turbulence-5":
        ws = WindStates.dryden(20.0, 5.0, 20.0)
        fm = FilterModel(task.model, suite, wind_states=ws, process_noise=TURBULENCE_PROCESS_NOISE)
    else:
        fm = FilterModel(task.model, suite, wind_states=WindStates.gust(3.0, 10.0))
    return OutputFeedback(EKF(fm))


def fly(name: str, condition: str, seed: int, duration: float, estimated: bool) -> dict:
    task = TASKS[name](duration)
    fb = feedback(task, condition) if estimated else None
    t0 = time.perf_counter()
    res = run_closed_loop(task, scheduled_lqr(task), CONDITIONS[condition], seed=seed, estimator=fb)
    m = run_metrics(res)
    m["wall"] = time.perf_counter() - t0
    if estimated:
        est = res.estimation
        m |= estimation_metrics(est, res.trajectory, task.fuel_capacity)
        late = est.t > 60.0
        m["max_wind_error_m_s"] = max(
            float(
                np.abs(est.estimate(w) - np.interp(est.t, res.trajectory.t, res.trajectory[w]))[
                    late
                ].max()
            )
            for w in ("Wx", "Wy", "Wz")
        )
    return m


COLUMNS = (
    ("max_heading_error_deg", "max heading error [deg]"),
    ("max_cross_track_error_m", "max cross-track error [m]"),
    ("max_roll_error_deg", "max roll [deg]"),
    ("max_pitch_error_deg", "max pitch error [deg]"),
    ("max_altitude_error_m", "max altitude error [m]"),
    ("max_wind_error_m_s", "max wind estimate error after 60 s [m/s]"),
    ("mean_nees_per_state", "mean NEES / n"),
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--tasks", nargs="*", default=list(TASKS))
    ap.add_argument("--conditions", nargs="*", default=list(CONDITIONS))
    args = ap.parse_args()
    print(
        "| task | condition | feedback | seeds | "
        + " | ".join(c[1] for c in COLUMNS)
        + " | stopped | run wall [s] |"
    )
    print("|---" * (len(COLUMNS) + 6) + "|")
    for name in args.tasks:
        for cond in args.conditions:
            for estimated in (False, True):
                seeds = args.seeds if (estimated or cond.startswith("turbulence")) else 1
                runs = [fly(name, cond, s, args.duration, estimated) for s in range(seeds)]
                cells = []
                for key, _ in COLUMNS:
                    v = np.array([r.get(key, np.nan) for r in runs], dtype=float)
                    cells.append(
                        "–" if np.all(np.isnan(v)) else f"{np.median(v):.3g} ({np.max(v):.3g})"
                    )
                stopped = sum(bool(r.get("estimator_stopped")) for r in runs)
                wall = np.median([r["wall"] for r in runs])
                label = "EKF, wind states" if estimated else "true state"
                print(
                    f"| {name} | {cond} | {label} | {seeds} | "
                    + " | ".join(cells)
                    + f" | {stopped} | {wall:.0f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
