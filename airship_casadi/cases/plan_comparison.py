"""Pitch trim by moving mass against pitch trim by elevator, on the same airship and flight.

:func:`compare_mass_trim` solves the named problems ``mass-trim`` (elevator held at 0, the pitch
held by pumping fuel or moving ballonet air) and ``cruise`` (thrust and elevator free) from the
same start, replays both plans and the uncompensated flight (controls held) in the simulator
(:func:`~airship_casadi.ocp.replay.replay`: CVODES, outputs at least every second), and measures
each replay the same way (:func:`flight_metrics`) on those dense samples: fuel burnt, control
effort and how well the no-burn path is held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..layout import state_group
from ..model import AirshipModel
from ..ocp.replay import replay
from ..ocp.result import Plan
from ..ocp.transcription import Transcription
from ..trajectory import Trajectory
from . import problems

__all__ = ["compare_mass_trim", "flight_metrics", "MassTrimComparison", "METRICS"]

#: The measures of :func:`flight_metrics`, name -> (unit, what).
METRICS: dict[str, tuple[str, str]] = {
    "fuel_used": ("kg", "fuel burnt (all tanks)"),
    "max_pitch_deviation": ("deg", "largest pitch deviation from the start"),
    "rms_pitch_deviation": ("deg", "RMS pitch deviation from the start"),
    "max_altitude_deviation": ("m", "largest altitude deviation from the reference path"),
    "final_north_deviation": ("m", "north position minus the reference path's at the end"),
    "rms_elevator": ("deg", "RMS elevator deflection"),
    "rms_thrust_change": ("N", "RMS change of T_main from the start"),
    "mass_moved": ("kg", "fuel pumped plus air blown in and let out"),
}


def flight_metrics(model: AirshipModel, flight: Trajectory, x0: np.ndarray, u0) -> dict:
    """The measures of :data:`METRICS` on the replayed ``flight`` of ``model`` from ``x0`` with
    the start controls ``u0`` (SI; angles in degrees, as labelled). Averages and the moved mass
    are over the flight's samples (trapezoidal in time)."""
    north, alt = problems.reference_path(model, x0)
    t = flight.t
    theta0 = float(x0[model.index("theta")])
    T0 = float(u0[model.layout.control.index("T_main")])
    fuel = state_group("fuel", flight.names)

    def integral(v: np.ndarray) -> float:  # trapezoidal, over the samples
        return float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t)))

    def rms(v: np.ndarray) -> float:
        return math.sqrt(integral(v * v) / (t[-1] - t[0]))

    flows = sum((np.abs(flight[n]) for n in model.layout.control.group("flows")), np.zeros(t.size))
    return {
        "fuel_used": float(sum(flight[n][0] - flight[n][-1] for n in fuel)),
        "max_pitch_deviation": float(np.degrees(np.abs(flight["theta"] - theta0).max())),
        "rms_pitch_deviation": math.degrees(rms(flight["theta"] - theta0)),
        "max_altitude_deviation": float(np.abs(flight["altitude"] - alt(t)).max()),
        "final_north_deviation": float(flight["x"][-1] - north(t[-1])),
        "rms_elevator": math.degrees(rms(flight["delta_e"])),
        "rms_thrust_change": rms(flight["T_main"] - T0),
        "mass_moved": integral(flows),
    }


@dataclass(frozen=True)
class MassTrimComparison:
    """The two plans, their replays and the uncompensated flight, with their measures.

    Parameters
    ----------
    model : AirshipModel
        The airship (burning model).
    x0, u0 : numpy.ndarray
        The common start (SI, rad) and its controls.
    plans : dict
        ``"mass-trim"`` and ``"elevator"`` -> :class:`~airship_casadi.ocp.Plan`.
    flights : dict
        ``"mass-trim"``, ``"elevator"`` and ``"uncompensated"`` -> replayed
        :class:`~airship_casadi.trajectory.Trajectory`.
    metrics : dict
        The same keys -> :func:`flight_metrics`.
    """

    model: AirshipModel
    x0: np.ndarray
    u0: np.ndarray
    plans: dict[str, Plan]
    flights: dict[str, Trajectory] = field(repr=False)
    metrics: dict[str, dict]

    def reference(self):
        """The no-burn path of the start: ``(north(t), altitude(t))`` in m, functions of t (s)."""
        return problems.reference_path(self.model, self.x0)

    def table(self) -> str:
        """The measures as a Markdown table, one column per flight."""
        keys = list(self.metrics)
        lines = ["| measure | " + " | ".join(keys) + " |", "|---" * (len(keys) + 1) + "|"]
        for name, (unit_, what) in METRICS.items():
            cells = " | ".join(f"{self.metrics[k][name]:.4g}" for k in keys)
            lines.append(f"| {what} ({unit_}) | {cells} |")
        return "\n".join(lines) + "\n"

    def as_dict(self) -> dict:
        """JSON-ready: the airship's name, the plans' summaries and the measures."""
        return {
            "airship": self.model.params.name,
            "plans": {k: p.summary() for k, p in self.plans.items()},
            "metrics": self.metrics,
        }


def compare_mass_trim(
    model: AirshipModel | None = None,
    horizon: float = 5000.0,
    n_intervals: int = 50,
    flow_limit: float = problems.FLOW_LIMIT,
    pitch_tolerance: float = 0.45 * problems.DEG,
    altitude_tolerance: float = 5.0,
    effort_weight: float = 1e-3,
    transcription: Transcription | None = None,
    codegen=False,
) -> MassTrimComparison:
    """Solve ``mass-trim`` and the elevator ``cruise`` for ``model`` (default
    :func:`~airship_casadi.cases.problems.mass_trim_model`) over ``horizon`` s with ``n_intervals``
    intervals from the same start (:func:`~airship_casadi.cases.problems.steady_start`), replay
    both and the uncompensated flight, and measure them.

    Parameters
    ----------
    model : AirshipModel or None
        A burning model of an airship with transfer lines or ballonets.
    horizon : float
        Horizon (s).
    n_intervals : int
        Control intervals of both plans.
    flow_limit : float
        Largest mass flow of the mass-trim plan (kg/s).
    pitch_tolerance, altitude_tolerance : float
        The bands of both plans (rad, m), as for :func:`~airship_casadi.cases.problems.cruise`.
    effort_weight : float
        Weight of the control-effort terms of both plans.
    transcription : Transcription or None
        The transcription of both plans; ``None``: each problem's default.
    codegen : CodegenOptions, bool or "auto"
        Compile the NLPs (:mod:`airship_casadi.codegen`).

    Returns
    -------
    MassTrimComparison
    """
    model = model or problems.mass_trim_model()
    start = problems.steady_start(model)
    x0, u0 = start
    common = {
        "start": start,
        "horizon": horizon,
        "n_intervals": n_intervals,
        "pitch_tolerance": pitch_tolerance,
        "altitude_tolerance": altitude_tolerance,
        "effort_weight": effort_weight,
        "transcription": transcription,
    }
    plans = {
        "mass-trim": problems.mass_trim(model, flow_limit=flow_limit, **common).solve(
            codegen=codegen
        ),
        "elevator": problems.cruise(model, **common).solve(codegen=codegen),
    }
    flights = {k: replay(model, p, x0) for k, p in plans.items()}
    t = plans["elevator"].t
    flights["uncompensated"] = replay(model, (t, np.tile(u0, (len(t) - 1, 1))), x0)
    metrics = {k: flight_metrics(model, f, x0, u0) for k, f in flights.items()}
    return MassTrimComparison(model, x0, u0, plans, flights, metrics)
