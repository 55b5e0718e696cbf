"""Experiment design: manoeuvres flown from a steady cruise, compared by the Fisher information
they give on a chosen parameter set.

Every manoeuvre starts from the steady 20 N cruise (``Trimmer.steady_state``, full tank) and holds
its inputs on the 10 Hz sample grid (so a log of it is exactly zero-order hold):

* ``elevator_doublet`` — ``delta_e`` +A for ``2Δ``, −A for ``2Δ``;
* ``elevator_3211`` — ``delta_e`` +A, −A, +A, −A for ``3Δ, 2Δ, Δ, Δ``;
* ``rudder_doublet`` — ``delta_r`` +A, −A for ``2Δ`` each;
* ``thrust_steps`` — ``T_main`` 20 → 25 → 15 → 20 N, ``4Δ`` each;
* ``combined`` — the 3-2-1-1 and, after it, the rudder doublet;
* ``paper_thrust`` — the paper's thrust scenario: 20 N from hover at rest;
* ``paper_elevator`` — the paper's elevator step: +10° from the cruise.

``A`` is ``amplitude`` (rad, default 0.1), ``Δ`` is ``pulse`` (s, default 1), the first input
at 2 s. For each manoeuvre the simulated flight (CVODES) gives a log with the default sensor
noise; the information is computed at the truth (:func:`~airship_casadi.identify.uncertainty.
fisher_information`: initial states eliminated, parameters relative to their values). The
D-criterion ``log10 det F`` (the volume of the confidence ellipsoid shrinks as it grows) and
the E-criterion (the smallest eigenvalue: the worst-determined direction) rank them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..model import AirshipModel
from ..params import AirshipParams
from ..schedules import Table
from ..simulation import simulate
from ..trim import Trimmer
from .log import DEFAULT_CHANNELS, FlightLog, log_from_trajectory
from .problem import OutputErrorProblem
from .uncertainty import covariance, fisher_information

__all__ = [
    "MANOEUVRES",
    "manoeuvre_flight",
    "simulate_nodes",
    "DesignRow",
    "compare_manoeuvres",
    "format_design",
]

#: The manoeuvres by name (module docstring).
MANOEUVRES = (
    "elevator_doublet",
    "elevator_3211",
    "rudder_doublet",
    "thrust_steps",
    "combined",
    "paper_thrust",
    "paper_elevator",
)
_CRUISE_THRUST = 20.0  # N
_T0 = 2.0  # s, first input


def _pulses(levels: Sequence[float], lengths: Sequence[float], start: float, rest: float):
    """A held table: ``levels[i]`` for ``lengths[i]`` seconds from ``start``, then ``rest``."""
    times, values, t = [0.0], [rest], start
    for v, d in zip(levels, lengths):
        times.append(t)
        values.append(v)
        t += d
    times.append(t)
    values.append(rest)
    return Table(np.round(times, 9), values, "previous")


def _controls(name: str, amplitude: float, pulse: float) -> dict:
    A, d, T = amplitude, pulse, _CRUISE_THRUST
    c: dict = {"T_main": T}
    e3211 = ([A, -A, A, -A], [3 * d, 2 * d, d, d])
    if name == "elevator_doublet":
        c["delta_e"] = _pulses([A, -A], [2 * d, 2 * d], _T0, 0.0)
    elif name == "elevator_3211":
        c["delta_e"] = _pulses(*e3211, _T0, 0.0)
    elif name == "rudder_doublet":
        c["delta_r"] = _pulses([A, -A], [2 * d, 2 * d], _T0, 0.0)
    elif name == "thrust_steps":
        c["T_main"] = _pulses([T + 5, T - 5], [4 * d, 4 * d], _T0, T)
    elif name == "combined":
        c["delta_e"] = _pulses(*e3211, _T0, 0.0)
        c["delta_r"] = _pulses([A, -A], [2 * d, 2 * d], _T0 + 10 * d, 0.0)
    elif name == "paper_elevator":
        c["delta_e"] = _pulses([np.radians(10.0)], [1e9], _T0, 0.0)
    return c


def manoeuvre_flight(
    params: AirshipParams,
    name: str,
    duration: float = 60.0,
    seed: int | None = 0,
    amplitude: float = 0.1,
    pulse: float = 1.0,
    channels: Sequence[str] = DEFAULT_CHANNELS,
    rate: float = 10.0,
) -> FlightLog:
    """Fly the manoeuvre ``name`` with the airship ``params`` and log it with sensor noise.

    Parameters
    ----------
    params : AirshipParams
        The airship flown (the truth of a simulated experiment).
    name : str
        One of :data:`MANOEUVRES`.
    duration : float
        Flight time (s, > 0).
    seed : int or None
        Seed of the sensor noise.
    amplitude : float
        Surface deflection of the pulses (rad).
    pulse : float
        The time unit ``Δ`` of the pulses (s, a multiple of the sample period).
    channels : sequence of str
        The channels measured.
    rate : float
        Sample rate (Hz).

    Returns
    -------
    FlightLog
        Named ``name`` (and the seed).
    """
    if name not in MANOEUVRES:
        raise InputError(f"manoeuvre must be one of {list(MANOEUVRES)}, got {name!r}")
    if not (duration > 0 and rate > 0):
        raise InputError(f"duration and rate must be > 0, got {duration} s, {rate} Hz")
    model = AirshipModel(params)
    if name == "paper_thrust":
        x0 = model.hover_state()
    else:
        trim = Trimmer(params).steady_state({"T_main": _CRUISE_THRUST}, fuel_fraction=1.0)
        x0 = np.asarray(trim.x, dtype=float)
    n = round(duration * rate)
    t = np.linspace(0.0, n / rate, n + 1)
    traj = simulate(model, x0, t, _controls(name, amplitude, pulse))
    return log_from_trajectory(traj, model, channels, seed=seed, name=f"{name}-{seed}")


@dataclass(frozen=True)
class DesignRow:
    """The information one manoeuvre gives.

    Parameters
    ----------
    manoeuvre : str
        Its name.
    log10_det : float
        ``log10 det F`` (D-criterion; parameters relative to their values).
    min_eig : float
        Smallest eigenvalue of ``F`` (E-criterion).
    rel_std : dict
        Relative standard deviation of each parameter (``sqrt(diag F⁻¹)``; ``inf`` where the
        manoeuvre gives no information on it).
    """

    manoeuvre: str
    log10_det: float
    min_eig: float
    rel_std: dict


def compare_manoeuvres(
    params: AirshipParams,
    free: Sequence[str],
    manoeuvres: Sequence[str] = MANOEUVRES,
    duration: float = 60.0,
    amplitude: float = 0.1,
    pulse: float = 1.0,
) -> list[DesignRow]:
    """The Fisher information each manoeuvre gives on ``free``, best (largest D) first.

    Parameters
    ----------
    params : AirshipParams
        The airship (its values are the truth the information is computed at).
    free : sequence of str
        The parameters to determine.
    manoeuvres : sequence of str
        Which of :data:`MANOEUVRES` to compare.
    duration, amplitude, pulse : float
        As for :func:`manoeuvre_flight`.

    Returns
    -------
    list of DesignRow
    """
    rows = []
    for name in manoeuvres:
        log = manoeuvre_flight(params, name, duration, 0, amplitude, pulse)
        prob = OutputErrorProblem(params, [log], free)
        w = prob.w0.copy()
        fl = prob.flights[0]
        # the true node states: the simulated flight at the nodes (not the noisy measurements)
        w[fl.var] = simulate_nodes(params, log, fl.nodes).ravel(order="F")
        F, _ = fisher_information(prob, w)
        lam = np.linalg.eigvalsh(F)
        with np.errstate(divide="ignore"):
            det = float(np.sum(np.log10(np.clip(lam, 1e-300, None))))
        rel = np.sqrt(np.diag(covariance(F, 1.0, np.ones(len(free)))))  # inf: no information
        rows.append(DesignRow(name, det, float(lam.min()), dict(zip(prob.names, rel))))
    rows.sort(key=lambda r: (r.log10_det, r.min_eig), reverse=True)
    return rows


def simulate_nodes(params: AirshipParams, log: FlightLog, nodes: np.ndarray) -> np.ndarray:
    """The states of the noise-free flight of ``log`` (its ``initial_state``, its commands held)
    at the sample indices ``nodes``, shape ``(nx, len(nodes))``.

    Parameters
    ----------
    params : AirshipParams
        The airship that flew it.
    log : FlightLog
        The log (with ``meta["initial_state"]``).
    nodes : numpy.ndarray
        Sample indices.
    """
    model = AirshipModel(params)
    x0 = np.array([log.meta["initial_state"][n] for n in model.state_names])
    U = np.column_stack([log.commands[n] for n in model.control_names])[:-1]
    traj = simulate(model, x0, log.t, U)
    return traj.matrix(model.state_names)[nodes].T


def format_design(rows: Sequence[DesignRow]) -> str:
    """The comparison as a Markdown table with the recommendation (the first row).

    Parameters
    ----------
    rows : sequence of DesignRow
        From :func:`compare_manoeuvres`.
    """
    names = list(rows[0].rel_std)
    lines = [
        "| manoeuvre | log10 det F | min eig F | " + " | ".join(names) + " |",
        "|---|---|---|" + "---|" * len(names),
    ]
    for r in rows:
        stds = " | ".join(f"{r.rel_std[n]:.2%}" for n in names)
        lines.append(f"| {r.manoeuvre} | {r.log10_det:.2f} | {r.min_eig:.3g} | {stds} |")
    lines += ["", f"Fly: {rows[0].manoeuvre} (largest D-criterion; relative σ per parameter)."]
    return "\n".join(lines) + "\n"
