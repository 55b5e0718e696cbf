"""Fly the missions (``airship_casadi.cases.missions``) in closed loop, replay the logged commands
in the simulator and print the numbers of docs/control.md, "Missions".

    python tools/measure_missions.py [--duration S] [--only NAME ...] [--controllers K ...]
    python tools/measure_missions.py --gust-scale    # held controls, NMPC knowing the gust
    python tools/measure_missions.py --ocp           # the level cruise planned, replayed
    python tools/measure_missions.py --cost [--duration S]  # one run's cost per controller

Every run is sampled every 1 s (the loop's dense output); the replay re-simulates the applied
commands open loop from the start in the same wind and must give the same states.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from airship_casadi.cases.cruise import PAPER_GUST
from airship_casadi.cases.mission_problems import climb_problem, level_cruise_problem
from airship_casadi.cases.missions import in_mission_wind, station_distance
from airship_casadi.cases.tasks import TASKS
from airship_casadi.control.conditions import Condition
from airship_casadi.control.loop import HeldControls, replay_commands, run_closed_loop
from airship_casadi.control.registry import ControllerSettings, build_controller
from airship_casadi.ocp.replay import replay
from airship_casadi.wind.profiles import OneMinusCosineGust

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


def gust_scale(duration: float = 1000.0) -> None:
    """The station keeping's gust for scale: the controls held, and an NMPC whose forecast is
    the mean wind plus the gust (it knows the gust in advance)."""
    task = TASKS.get("station-keeping")(("T_main", "delta_e"), duration)
    cond = in_mission_wind(task, RUNS["station-keeping"])
    held = station_distance(task, run_closed_loop(task, HeldControls(), cond).trajectory)
    print(f"held controls: max distance {held.max():.4g} m, at 600 s {held[600]:.4g} m")
    a, start, length = PAPER_GUST
    known = dataclasses.replace(
        task, forecast=task.wind + OneMinusCosineGust([a, 0.0, 0.0], start, length)
    )
    ctrl = build_controller("nmpc", known, ControllerSettings())
    d = station_distance(task, run_closed_loop(known, ctrl, cond).trajectory)
    print(f"NMPC knowing the gust: max distance {d.max():.4g} m", flush=True)


def ocp() -> None:
    """The level cruise at 1000 m and the climb to 1000 m planned over 5000 s (their default
    intervals: 100 and 250) and replayed every 1 s."""
    for name, build in (("level cruise", level_cruise_problem), ("climb", climb_problem)):
        prob = build()
        ref = prob.tracking_terms[0].reference  # the altitude's
        start = time.perf_counter()
        plan = prob.solve()
        wall = time.perf_counter() - start
        flown = replay(prob.model, plan, prob.x0, output_step=1.0)
        target = ref(flown.t) if callable(ref) else ref
        theta0 = prob.x0[prob.model.index("theta")]
        print(
            f"OCP {name}: {plan.stats.status}, {plan.stats.iterations} iterations, {wall:.1f} s; "
            f"replay: max altitude error {np.abs(-flown['z'] - target).max():.4g} m, highest "
            f"{(-flown['z']).max():.5g} m, max pitch from the start's "
            f"{np.degrees(np.abs(flown['theta'] - theta0)).max():.4g} deg, max airspeed error "
            f"{np.abs(flown['airspeed'] - 20.0).max():.4g} m/s, "
            f"fuel {flown['m_fuel_1'][0] - flown['m_fuel_1'][-1]:.4g} kg",
            flush=True,
        )


#: The cost study's controllers (docs/results/missions/*.toml).
STUDY_CONTROLLERS = ("fixed-lqr", "lqr-scheduled-ff", "scheduled-lqr", "nmpc")


def cost(duration: float) -> None:
    """One level-cruise run's cost per controller of the cost study, in calm air and in the
    study's turbulence (W20 = 5 m/s, the scales of the low-altitude model's top, 1000 ft): the
    controller's build and the run's wall time (a 5000 s study case costs about
    5000 / ``duration`` times the run)."""
    task = TASKS.get("level-cruise")(("T_main", "delta_e"), duration)
    turbulence = Condition("turbulence", w20=5.0, scales="altitude", altitudes=(152.4, 304.8))
    for key in STUDY_CONTROLLERS:
        for cond in (Condition("calm"), turbulence):
            start = time.perf_counter()
            ctrl = build_controller(key, task, ControllerSettings())
            built = time.perf_counter() - start
            res = run_closed_loop(task, ctrl, cond, output_step=1.0)
            ran = time.perf_counter() - start - built
            print(
                f"{key} / {cond.key}: build {built:.1f} s, run {ran:.1f} s for {duration:g} s "
                f"(partial: {res.trajectory.partial})",
                flush=True,
            )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--duration", type=float, default=5000.0)
    p.add_argument("--only", nargs="*", default=list(RUNS))
    p.add_argument("--controllers", nargs="*", default=["scheduled-lqr"])
    p.add_argument("--gust-scale", action="store_true", help="the station keeping's gust scale")
    p.add_argument("--ocp", action="store_true", help="the level cruise as a plan")
    p.add_argument("--cost", action="store_true", help="one run's cost per study controller")
    args = p.parse_args()
    if args.cost:
        cost(args.duration)
        return
    if args.ocp:
        ocp()
        return
    if args.gust_scale:
        gust_scale()
        return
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
