"""Metrics of a closed-loop run: tracking errors, control effort, time on the limits, fuel, solve
times.

Every metric is a number in a flat dict whose key carries its unit (``max_pitch_error_deg``,
``rms_altitude_error_m`` …): the errors are those of :meth:`~.task.CruiseTask.errors` over the
trajectory's samples; the control effort of each free control is the RMS of its deviation from the
start value and its total variation (sum of ``|steps|``), in N or deg; time on a bound or at a rate
limit counts the samples of the controller log times the sample time; the solve times are the
controller calls' wall times (ms), the first (cold) call included, with the count of fallbacks.
``within_band`` tells whether the pitch stayed within ±0.5 deg and the altitude within ±5 m.
"""

from __future__ import annotations

import math

import numpy as np

from ..layout import unit
from .loop import ClosedLoopResult
from .task import ALTITUDE_BAND, PITCH_BAND

__all__ = ["run_metrics", "METRIC_UNITS", "HEADLINE_METRICS"]

#: Units of the tracked errors in the metric names.
METRIC_UNITS: dict[str, tuple[str, float]] = {
    "pitch": ("deg", 180.0 / math.pi),
    "altitude": ("m", 1.0),
    "airspeed": ("m_s", 1.0),
}
#: The metrics the comparison tables show first.
HEADLINE_METRICS: tuple[str, ...] = (
    "max_pitch_error_deg",
    "rms_pitch_error_deg",
    "max_altitude_error_m",
    "rms_altitude_error_m",
    "max_airspeed_error_m_s",
    "rms_airspeed_error_m_s",
    "fuel_used_kg",
)


def _control_label(name: str) -> tuple[str, float]:
    return ("deg", 180.0 / math.pi) if unit(name) == "rad" else (unit(name), 1.0)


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
    for name, (label, factor) in METRIC_UNITS.items():
        e = errors[name] * factor
        out[f"max_{name}_error_{label}"] = float(np.abs(e).max())
        out[f"rms_{name}_error_{label}"] = float(np.sqrt(np.mean(e**2)))
    out["final_north_error_m"] = float(errors["north"][-1])
    out["within_band"] = bool(
        np.abs(errors["pitch"]).max() <= PITCH_BAND
        and np.abs(errors["altitude"]).max() <= ALTITUDE_BAND
        and not result.partial
    )
    u0 = task.free_part(task.u0)
    for i, c in enumerate(task.controls):
        label, factor = _control_label(c)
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
