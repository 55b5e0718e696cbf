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

**Transient and steady state.** A maximum over the whole flight mixes the start-up transient
with what the controller holds afterwards, so each tracked channel is also measured on two
windows split at the **settling time** ``T_s`` (``settling_time``, the same for every
controller of a comparison, default :data:`DEFAULT_SETTLING_TIME` = 1000 s: five time constants
of the slowest closed-loop mode of the LQRs, spectral radius 0.951 per 10 s sample, τ = −ts /
ln 0.951 = 199 s, so that e^-5 < 1 % of a start-up error is left):
``transient_max_<name>_error_<unit>`` is the peak over ``t <= T_s``,
``steady_max_<name>_error_<unit>`` and ``steady_rms_<name>_error_<unit>`` the worst and the RMS
over ``t > T_s`` (NaN when the flight ends before ``T_s``). Beside it, the measured
``settled_<name>_s`` is the first time after which the error stays within a tenth of the
channel's scale (its band by default: 0.05 deg of pitch, 0.5 m of altitude for the cruise) to
the end — 0 if it always does, NaN if it never settles (turbulence, mostly).
"""

from __future__ import annotations

import math

import numpy as np

from ..layout import unit
from ..validation import nonnegative
from .loop import ClosedLoopResult

__all__ = [
    "run_metrics",
    "metric_label",
    "settling_time",
    "DEFAULT_SETTLING_TIME",
    "SETTLED_FRACTION",
]

#: The settling time splitting the transient from the steady state (s; module docstring).
DEFAULT_SETTLING_TIME = 1000.0
#: A channel has settled once its error stays within this fraction of its scale.
SETTLED_FRACTION = 0.1


def metric_label(name: str) -> tuple[str, float]:
    """The unit label of the quantity ``name`` (a state, control or output) in metric names and
    the factor from SI to it: rad -> ``deg``, ``m/s`` -> ``m_s``, else the SI unit."""
    u = unit(name)
    if u == "rad":
        return "deg", 180.0 / math.pi
    return u.replace("/", "_"), 1.0


def settling_time(t: np.ndarray, error: np.ndarray, tolerance: float) -> float:
    """The first time of ``t`` after which ``|error|`` stays within ``tolerance`` to the end.

    Parameters
    ----------
    t : numpy.ndarray
        Sample times (s), increasing.
    error : numpy.ndarray
        The error at those times (any unit).
    tolerance : float
        The settled band, in the error's unit.

    Returns
    -------
    float
        That time (s): ``t[0]`` if the error is always within, NaN if its last sample is outside.

    Examples
    --------
    >>> settling_time(np.arange(5.0), np.array([3.0, -2.0, 0.5, 0.1, -0.2]), 1.0)
    2.0
    """
    outside = np.flatnonzero(np.abs(error) > tolerance)
    if outside.size == 0:
        return float(t[0])
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < len(t) else float("nan")


def _peak(e: np.ndarray) -> float:
    return float(np.abs(e).max()) if e.size else float("nan")


def run_metrics(result: ClosedLoopResult, settling: float = DEFAULT_SETTLING_TIME) -> dict:
    """The metrics of ``result`` (see the module docstring).

    Parameters
    ----------
    result : ClosedLoopResult
        A closed-loop run.
    settling : float
        The settling time T_s splitting the transient from the steady-state metrics (s, >= 0).

    Returns
    -------
    dict
        Metric name -> value (numbers, booleans and a few labels).
    """
    settling = nonnegative("settling time", settling, "s")
    task, log, traj = result.task, result.log, result.trajectory
    errors = result.errors()
    steady = traj.t > traj.t[0] + settling
    out: dict = {
        "controller": result.controller,
        "condition": result.condition.key,
        "seed": result.seed,
        "ts_s": result.ts,
        "duration_s": float(traj.t[-1] - traj.t[0]),
        "partial": result.partial,
        "settling_time_s": settling,
    }
    for name, c in task.channels.items():
        if c.tracked:
            label, factor = metric_label(c.channel)
            e = errors[name] * factor
            out[f"max_{name}_error_{label}"] = float(np.abs(e).max())
            out[f"rms_{name}_error_{label}"] = float(np.sqrt(np.mean(e**2)))
            out[f"transient_max_{name}_error_{label}"] = _peak(e[~steady])
            out[f"steady_max_{name}_error_{label}"] = _peak(e[steady])
            out[f"steady_rms_{name}_error_{label}"] = (
                float(np.sqrt(np.mean(e[steady] ** 2))) if steady.any() else float("nan")
            )
            out[f"settled_{name}_s"] = settling_time(
                traj.t - traj.t[0], e, SETTLED_FRACTION * c.scale * factor
            )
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
