"""Fly the missions (``airship_casadi.cases.missions``) in closed loop, replay the logged commands
in the simulator and print the numbers of docs/control.md, "Missions".

    python tools/measure_missions.py [--duration S] [--only NAME ...] [--controllers K ...]

Every run is sampled every 1 s (the loop's dense output); the replay re-simulates the applied
commands open loop from the start in the same wind and must give the same states.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from airship_casadi.cases.cruise import PAPER_GUST
from airship_casadi.cases.missions import in_mission_wind, station_distance
from airship_casadi.cases.tasks import TASKS
from airship_casadi.control.conditions import Condition
from airship_casadi.control.loop import replay_commands, run_closed_loop
from airship_casadi.control.registry import ControllerSettings, build_controller

#: (task, condition) flown: the acceptance targets' conditions.
RUNS = {
    "level-cruise": Condition("calm"),
    "station-keeping": Condition("gust", gust=PAPER_GUST),
    "station-keeping-calm": Condition("calm"),
    "climb": Condition("calm"),
}
SETTLE = 1000.0  # s: the errors after it are the steady-state ones


def measure(name: str, controller: str, duration: float) -> dict:
    task_name = name.removesuffix("-calm")
    task = TASKS.get(task_name)(("T_main", "delta_e"), duration)
    cond = in_mission_wind(task, RUNS[name])
    start = time.perf_counter()
    ctrl = build_controller(controller, task, ControllerSettings())
    res = run_closed_loop(task, ctrl, cond, output_step=1.0)
    wall = time.perf_counter() - start
    traj = res.trajectory
    replay = replay_commands(res)
    states = task.model.state_names
    mismatch = np.abs(replay.matrix(states) - traj.matrix(states)).max()
    errors = task.errors(traj)
    late = traj.t >= min(SETTLE, 0.5 * duration)
    out = {
        "run": f"{controller} / {name} / {cond.label}",
        "samples": len(traj),
        "step_s": float(np.diff(traj.t).max()),
        "replay_max_state_diff": float(mismatch),
        "partial": traj.partial,
        "within_band": bool(task.within_band(errors)),
        "wall_s": wall,
    }
    for ch in ("pitch", "altitude", "airspeed", "north"):
        if ch in errors:
            scale = 180 / math.pi if ch == "pitch" else 1.0
            out[f"max_{ch}"] = float(np.abs(errors[ch]).max() * scale)
            out[f"max_{ch}_after_settle"] = float(np.abs(errors[ch][late]).max() * scale)
    if "east" in errors:
        d = station_distance(task, traj)
        out["max_distance_m"] = float(d.max())
        out["max_distance_after_settle_m"] = float(d[late].max())
        out["final_distance_m"] = float(d[-1])
        out["rms_distance_m"] = float(np.sqrt(np.mean(d**2)))
    fuel = task.model.layout.state.group("fuel")
    out["fuel_kg"] = float(sum(traj[f][0] - traj[f][-1] for f in fuel))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--duration", type=float, default=5000.0)
    p.add_argument("--only", nargs="*", default=list(RUNS))
    p.add_argument("--controllers", nargs="*", default=["scheduled-lqr"])
    args = p.parse_args()
    for name in args.only:
        for key in args.controllers:
            out = measure(name, key, args.duration)
            print(
                " ".join(
                    f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in out.items()
                ),
                flush=True,
            )


if __name__ == "__main__":
    main()
