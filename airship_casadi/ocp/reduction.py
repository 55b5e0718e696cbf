"""The states an optimal-control problem keeps: the longitudinal reduction, checked on the model.

When the flight stays symmetric (no lateral motion at the start, no lateral control free or
non-zero, no east wind, a mirror-symmetric airship), the six lateral states stay at zero and are
left out of the NLP; :func:`reduced_dynamics` is then ``model.f`` on the kept states and free
controls with the others held. Both transcriptions (:mod:`.multiple_shooting`,
:mod:`.collocation`) discretise this reduced function.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from ..layout import CONTROL_LAYOUT, state_layout
from ..model import AirshipModel

__all__ = ["LATERAL_STATES", "LATERAL_CONTROLS", "longitudinal_states", "reduced_dynamics"]

#: Lateral states and controls: they stay zero in symmetric (longitudinal) flight.
LATERAL_STATES: tuple[str, ...] = state_layout(1).group("lateral")
LATERAL_CONTROLS: tuple[str, ...] = CONTROL_LAYOUT.group("lateral")


def longitudinal_states(
    model: AirshipModel,
    x0,
    u0,
    free_controls: Sequence[str],
    wind_samples: np.ndarray,
    n_checks: int = 8,
    seed: int = 0,
    tol: float = 1e-12,
) -> tuple[str, ...]:
    """Names of the states to keep: the longitudinal ones when the flight stays symmetric, else
    all.

    The lateral states may be held at their start values when these are zero (``|.| <= tol``, e.g.
    a trim's round-off), no lateral control is free or non-zero, the wind has no east component,
    and the airship is mirror-symmetric; the last is verified on the model itself: the lateral
    derivatives must vanish (< 1e-10) at random longitudinal states and controls.

    Parameters
    ----------
    model : AirshipModel
        The dynamics.
    x0, u0 : array
        Start state and held controls (SI, rad).
    free_controls : sequence of str
        The controls the plan may change.
    wind_samples : array (..., nw, samples)
        The wind the planner will see (NED, m/s and m/s^2), wind entries on the second-to-last
        axis.
    n_checks : int
        Random longitudinal points at which the symmetry is verified.
    seed : int
        Seed of those points.
    tol : float
        Largest lateral start value treated as zero.
    """
    lay = model.layout
    lat_x = lay.state.indices("lateral")
    lat_u = lay.control.indices("lateral")
    every = tuple(model.state_names)
    wind = np.asarray(wind_samples, dtype=float)
    if (
        np.abs(np.asarray(x0)[lat_x]).max() > tol
        or np.abs(np.asarray(u0)[lat_u]).max() > tol
        or set(free_controls) & set(lay.control.group("lateral"))
        or np.abs(np.take(wind, lay.wind.indices("lateral"), axis=-2)).max(initial=0.0) > tol
    ):
        return every
    rng = np.random.default_rng(seed)
    lon_x = lay.state.indices("longitudinal")
    lon_u, lon_w = lay.control.indices("longitudinal"), lay.wind.indices("longitudinal")
    for _ in range(n_checks):
        x = np.asarray(x0, dtype=float).copy()
        x[lon_x] += rng.normal(scale=0.3, size=len(lon_x))
        u = np.asarray(u0, dtype=float).copy()
        u[lon_u] += rng.normal(scale=0.3, size=len(lon_u))
        w = lay.wind.zeros()
        w[lon_w] = rng.normal(size=len(lon_w))
        if np.abs(np.asarray(model.f(x, u, w)).ravel()[lat_x]).max() > 1e-10:
            return every
    return tuple(n for n in every if n not in lay.state.group("lateral"))


def reduced_dynamics(
    model: AirshipModel,
    states: Sequence[str],
    free_controls: Sequence[str],
    x_fixed,
    u_fixed,
) -> ca.Function:
    """``model.f`` on the kept states and free controls, the others held at fixed values.

    Holding states is exact only on an invariant subspace (the lateral states of a symmetric
    airship in longitudinal flight, see :func:`longitudinal_states`); the output ``xdot_held``
    (the held states' derivatives) lets a caller check that they vanish.

    Parameters
    ----------
    model : AirshipModel
        The dynamics.
    states : sequence of str
        Names of the kept states (the Function's ``x``, in this order).
    free_controls : sequence of str
        Names of the free controls (the Function's ``u``, in this order).
    x_fixed, u_fixed : array (nx,), (nu,)
        Values of the held states and controls (SI, rad).

    Returns
    -------
    casadi.Function
        ``dynamics_reduced(x, u, wind) -> xdot, xdot_held`` (SX).
    """
    states = [model.layout.state.index(n) for n in states]
    free = [model.layout.control.index(n) for n in free_controls]
    xa, ua = ca.SX.sym("x", len(states)), ca.SX.sym("u", len(free))
    wind = ca.SX.sym("wind", model.nw)
    x = ca.SX(ca.DM(np.asarray(x_fixed, dtype=float)))
    u = ca.SX(ca.DM(np.asarray(u_fixed, dtype=float)))
    for j, i in enumerate(states):
        x[i] = xa[j]
    for j, i in enumerate(free):
        u[i] = ua[j]
    xdot = model.f(x, u, wind)
    held = [i for i in range(model.nx) if i not in states]
    return ca.Function(
        "dynamics_reduced",
        [xa, ua, wind],
        [xdot[states], xdot[held]],
        ["x", "u", "wind"],
        ["xdot", "xdot_held"],
    )
