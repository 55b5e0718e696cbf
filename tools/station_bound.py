"""The least largest distance from its point at which any controller can keep the
station-keeping airship through the paper's gust (``airship_casadi.cases.station_bound``),
under the mission's control limits or others; prints one JSON line per bound.

    python tools/station_bound.py                                  # foresight, 400-700 s
    python tools/station_bound.py --start 480 --free-from 500      # learnt at the gust's onset
    python tools/station_bound.py --start 490 --end 640 --free-from 500 --thrust-rate 2
    python tools/station_bound.py --thrust-max 7.53                # the constructor's top speed
    python tools/station_bound.py --guess-lqr      # Ipopt from the position-hold LQR's flight

Run it under ``nice``: a 300 s window on the 1 s grid takes minutes.
"""

from __future__ import annotations

import argparse
import json
import math
import time

from airship_casadi.cases.cruise import PAPER_GUST
from airship_casadi.cases.missions import station_keeping_task
from airship_casadi.cases.station_bound import BOUND_STEP, station_bound
from airship_casadi.control.actuators import ActuatorLimits


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--start", type=float, default=400.0, help="window start (s)")
    ap.add_argument("--end", type=float, default=700.0, help="window end (s)")
    ap.add_argument("--step", type=float, default=BOUND_STEP, help="control grid (s)")
    ap.add_argument("--free-from", type=float, help="controls held before this time (s)")
    ap.add_argument("--thrust-max", type=float, help="T_main upper bound (N)")
    ap.add_argument("--thrust-rate", type=float, help="T_main rate limit (N/s; inf: none)")
    ap.add_argument("--elevator-rate", type=float, help="delta_e rate limit (deg/s)")
    ap.add_argument(
        "--guess-lqr",
        action="store_true",
        help="start Ipopt from the flight of the position-hold scheduled LQR (another local start)",
    )
    args = ap.parse_args()
    task = station_keeping_task()
    bounds, rates = dict(task.limits.bounds), dict(task.limits.rates)
    if args.thrust_max is not None:
        bounds["T_main"] = (bounds["T_main"][0], args.thrust_max)
    if args.thrust_rate is not None:
        rates["T_main"] = args.thrust_rate
    if args.elevator_rate is not None:
        rates["delta_e"] = math.radians(args.elevator_rate)
    limits = ActuatorLimits(task.controls, bounds, rates)
    clock = time.perf_counter()
    window = {"start": args.start, "end": args.end, "step": args.step}
    guess = _lqr_flight(args.end) if args.guess_lqr else None
    bound = station_bound(task, limits=limits, free_from=args.free_from, guess=guess, **window)
    out = {**bound.describe(), "free_from_s": args.free_from, "wall_s": time.perf_counter() - clock}
    print(json.dumps(out))


def _lqr_flight(end: float):
    """The position-hold scheduled LQR flown in the paper's gust until ``end`` (s)."""
    from airship_casadi.cases.missions import in_mission_wind
    from airship_casadi.control import scheduled_lqr
    from airship_casadi.control.conditions import Condition
    from airship_casadi.control.loop import run_closed_loop

    task = station_keeping_task(duration=math.ceil(end / 10.0) * 10.0, hold_position=1.0)
    cond = in_mission_wind(task, Condition("gust", gust=PAPER_GUST))
    return run_closed_loop(task, scheduled_lqr(task), cond, output_step=1.0).trajectory


if __name__ == "__main__":
    main()
