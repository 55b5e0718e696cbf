"""Metrics of a closed-loop run: tracking errors, control effort, time on the limits, fuel, solve
times.

Every metric is a number in a flat dict whose key carries its unit (``max_pitch_error_deg``,
``rms_altitude_error_m`` …): the errors are those of :meth:`~.task.TrackingTask.errors` over the
trajectory's samples — the maximum and RMS of each tracked channel, the final error of the others
(``final_north_error_m``), angles in degrees, ``m/s`` written ``m_s``; the control effort of each
free control is the RMS of its deviation from the start value and its total variation (sum of
``|steps|``), in N or deg; time on a bound or at a rate limit counts the samples of the controller
log times the sample time; the solve times are the controller calls' wall times (ms), the first
(cold) call included, with the count of fallbacks.
``within_band`` tells whether every banded channel stayed within its band
(:meth:`~.task.TrackingTask.within_band`) and the run is complete.
"""

from __future__ import annotations

import math

import numpy as np

from ..layout import unit
from .loop import ClosedLoopResult

__all__ = ["run_metrics", "metric_label"]


def metric_label(name: str) -> tuple[str, float]:
    """The unit label of the quantity ``name`` (a state, control or output) in metric names and
    the factor from SI to it: rad -> ``deg``, ``m/s`` -> ``m_s``, else the SI unit."""
    u = unit(name)
    if u == "rad":
        return "deg", 180.0 / math.pi
    return u.replace("/", "_"), 1.0


def run_metrics(result: ClosedLoopResult) -> dict:
    """The metrics of ``result`` (see the module docstring).

    Parameters
    ----------
    result : ClosedLoopResult
        A closed-loop run.

    Returns
    -------
    dict
        Metric name -> value (numbers, booleans and a few labels).
    """
    task, log, traj = result.task, result.log, result.trajectory
    errors = result.errors()
    out: dict = {
        "controller": result.controller,
        "condition": result.condition.key,
        "seed": result.seed,
        "ts_s": result.ts,
        "duration_s": float(traj.t[-1] - traj.t[0]),
        "partial": result.partial,
    }
    for name, c in task.channels.items():
        if c.tracked:
            label, factor = metric_label(c.channel)
            e = errors[name] * factor
            out[f"max_{name}_error_{label}"] = float(np.abs(e).max())
            out[f"rms_{name}_error_{label}"] = float(np.sqrt(np.mean(e**2)))
    for name, c in task.channels.items():
        if not c.tracked:
            label, factor = metric_label(c.channel)
            out[f"final_{name}_error_{label}"] = float(errors[name][-1] * factor)
    out["within_band"] = bool(task.within_band(errors) and not result.partial)
    u0 = task.free_part(task.u0)
    for i, c in enumerate(task.controls):
        label, factor = metric_label(c)
        applied = log.applied[:, i]
        out[f"rms_{c}_effort_{label}"] = float(np.sqrt(np.mean((applied - u0[i]) ** 2)) * factor)
        out[f"{c}_variation_{label}"] = float(np.abs(np.diff(np.r_[u0[i], applied])).sum() * factor)
        out[f"{c}_time_on_bounds_s"] = float(log.at_bound[:, i].sum() * result.ts)
        out[f"{c}_time_rate_limited_s"] = float(log.rate_limited[:, i].sum() * result.ts)
    fuel = task.model.layout.state.group("fuel")
    out["fuel_used_kg"] = float(sum(traj[f][0] - traj[f][-1] for f in fuel))
    st = log.solve_time_percentiles((50.0, 99.0))
    out["solve_time_median_ms"] = st.get("p50", float("nan"))
    out["solve_time_p99_ms"] = st.get("p99", float("nan"))
    out["solve_time_max_ms"] = st.get("max", float("nan"))
    out["iterations_median"] = float(np.median(log.iterations)) if len(log) else float("nan")
    out["fallbacks"] = log.fallbacks
    out["steps"] = len(log)
    out["wall_time_s"] = result.wall_time
    return out
