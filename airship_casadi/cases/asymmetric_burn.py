"""The lateral response to an asymmetric burn: the twin-engine airship
(``AirshipParams.example("as500_twin")``, described in ``docs/model.md``, "Example airships")
with one engine out or one engine fed faster, its lateral trim as the CM moves sideways, and its
lateral modes against the fuel state.

* :func:`engine_out` and :func:`feeding_faster` — the asymmetric variants of an airship: an
  engine that gives no thrust (and burns nothing), or one that burns more fuel per newton (a rich
  mixture or a leak), so that its tank empties first.
* :func:`trims_along` — the trims (straight flight, e.g. with the rudder or the tail thrust free)
  at the fuel masses a run passes through: the lateral trim as the CM moves sideways.
* :func:`lateral_modes` — the named modes (:mod:`airship_casadi.modes`) of the rigid-body motion
  at those trims whose motion is mostly lateral (roll, yaw, sway), one record per mode and trim
  with the fuel masses and the lateral CM.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from ..errors import InputError
from ..linearize import Linearizer, linearize_trims
from ..model import AirshipModel
from ..modes import modes_of
from ..params import AirshipParams
from ..trajectory import Trajectory
from ..trim import Trimmer, TrimResult, TrimSpec
from ..validation import positive

__all__ = ["engine_out", "feeding_faster", "trims_along", "lateral_modes", "LATERAL_SHARE"]

#: A mode counts as lateral when roll, yaw and sway make up at least this share of it.
LATERAL_SHARE = 0.5


def _with_engine(params: AirshipParams, engine: str, label: str, **changes) -> AirshipParams:
    """``params`` with the fields ``changes`` of the engine ``engine`` replaced, named
    ``"<name>, <engine> <label>"``."""
    names = [e.name for e in params.engines]
    if engine not in names:
        raise InputError(f"no engine named {engine!r}; engines are {names}")
    engines = tuple(
        dataclasses.replace(e, **changes) if e.name == engine else e for e in params.engines
    )
    return params.replace(engines=engines, name=f"{params.name}, {engine} {label}")


def engine_out(params: AirshipParams, engine: str) -> AirshipParams:
    """``params`` with the engine ``engine`` out: it gives no thrust and burns no fuel.

    Parameters
    ----------
    params : AirshipParams
        The airship.
    engine : str
        Name of the engine (e.g. ``"port"`` of ``as500_twin``).

    Returns
    -------
    AirshipParams
        A copy with that engine's ``share`` 0, named ``"<name>, <engine> out"``.

    Examples
    --------
    >>> twin = AirshipParams.example("as500_twin")
    >>> [e.share for e in engine_out(twin, "port").engines][:2]
    [0.0, 0.5]
    """
    return _with_engine(params, engine, "out", share=0.0)


def feeding_faster(params: AirshipParams, engine: str, factor: float) -> AirshipParams:
    """``params`` with the engine ``engine`` burning ``factor`` times its fuel per newton: its
    tank empties first while the thrust stays symmetric.

    Parameters
    ----------
    params : AirshipParams
        The airship.
    engine : str
        Name of the engine.
    factor : float
        Multiplier of its ``burn_rate`` (> 0).

    Returns
    -------
    AirshipParams
        A copy named ``"<name>, <engine> burn x<factor>"``.
    """
    factor = positive("factor", factor)
    rates = {e.name: e.burn_rate for e in params.engines}
    rate = rates.get(engine, 0.0) * factor
    return _with_engine(params, engine, f"burn x{factor:g}", burn_rate=rate)


def trims_along(
    trimmer: Trimmer, trajectory: Trajectory, spec: TrimSpec, times: Sequence[float]
) -> list[TrimResult]:
    """The trims of ``spec`` at the fuel masses of ``trajectory`` at ``times``.

    Parameters
    ----------
    trimmer : Trimmer
        The trimmer of the airship that flew the run (or of a variant with the same tanks).
    trajectory : Trajectory
        The run; its fuel channels (``m_fuel_j``, kg) give the masses.
    spec : TrimSpec
        The request (targets, free controls …); its ``masses`` are replaced by the run's.
    times : sequence of float
        Times of the run (s), within it; each trim starts from the previous one.

    Returns
    -------
    list of TrimResult
        One per time; :class:`~airship_casadi.errors.SolverError` if one has no trim.
    """
    fuel = trimmer.model.layout.state.group("fuel")
    missing = [n for n in fuel if n not in trajectory.names]
    if missing:
        raise InputError(f"trajectory lacks the fuel channel(s) {missing} of this airship")
    times = np.asarray(times, dtype=float).ravel()
    if times.size and (times.min() < trajectory.t[0] or times.max() > trajectory.t[-1]):
        raise InputError(
            f"times must lie within the run [{trajectory.t[0]:g}, {trajectory.t[-1]:g}] s"
        )
    spec = dataclasses.replace(spec, layout=trimmer.model.layout)
    results: list[TrimResult] = []
    for when in times:
        masses = {n: float(np.interp(when, trajectory.t, trajectory[n])) for n in fuel}
        request = dataclasses.replace(spec, masses={**spec.masses, **masses})
        results.append(trimmer.solve(request, results[-1] if results else None))
    return results


def lateral_modes(results: Sequence[TrimResult], model: AirshipModel) -> list[dict]:
    """The lateral modes of ``model`` linearised at the trims ``results`` (rigid-body motion:
    position, heading and fuel dropped), named by :mod:`airship_casadi.modes`.

    Parameters
    ----------
    results : sequence of TrimResult
        The trims (e.g. :func:`trims_along`).
    model : AirshipModel
        The model linearised (the time-varying one is the plant a simulation integrates).

    Returns
    -------
    list of dict
        One record per trim and mode with roll, yaw and sway together at least
        :data:`LATERAL_SHARE` of it: ``index``, the fuel masses (kg), ``cm_y`` (m), then
        :meth:`~airship_casadi.modes.Mode.to_record` (SI units).
    """
    lm = linearize_trims(results, Linearizer(model)).reduce(("position", "heading", "fuel"))
    fuel = model.layout.state.group("fuel")
    rows = []
    for i, (trim, modes) in enumerate(zip(results, modes_of(lm))):
        head = {
            "index": i,
            **{n: trim.state[n] for n in fuel},
            "cm_y": float(trim.derived["cm"][1]),
        }
        for mode in modes:
            if sum(mode.shares[k] for k in ("roll", "yaw", "sway")) >= LATERAL_SHARE:
                rows.append({**head, **mode.to_record()})
    return rows
