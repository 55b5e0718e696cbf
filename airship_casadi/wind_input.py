"""The model's wind input from a wind field at the state: the wind at the CV, its rate along the
flight and, for a model with the hull-gradient term, its gradient.

The model's equations take the wind ``W`` at the CV and its rate ``dW/dt`` (the paper's W and Ẇ,
Eqs. 26, 28) as the input ``wind`` of ``f(x, u, wind)``; a field W(p, t)
(:mod:`airship_casadi.wind.fields`) is evaluated around the model, at the CV position ``p`` of
the state:

    W     = W(p, t)
    dW/dt = ∂W/∂t + G V_g,     G = ∂W/∂p,   V_g = ṗ = R_BIᵀ U + W   (Eq. 6)

with ``V_g`` the ground velocity of the CV, taken from the model's own position equation. A
model with the hull-gradient term (``AirshipModel(..., hull_gradient=True)``) also receives
``G``. For a field that does not depend on position, ``G`` is structurally zero and the input is
the time profile's ``[W(t), dW(t)]`` exactly (the same expression graph).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .model import AirshipModel
from .wind.fields import WindField, as_field

__all__ = [
    "wind_input",
    "field_dynamics",
    "evaluate_wind_input",
    "lateral_wind_free",
    "held_wind_input",
]


def _compose(model: AirshipModel, W, dW, G):
    lay = model.layout.wind
    parts = {"velocity": W, "rate": dW}
    if lay.group("gradient"):
        parts["gradient"] = ca.reshape(G.T, 9, 1)  # row by row
    return lay.compose(parts)


def wind_input(model: AirshipModel, field: WindField) -> ca.Function:
    """``wind_input(x, t, tb, p) -> wind``: the wind input of ``model`` (its
    ``layout.wind``) from ``field`` at the state ``x``, time ``t`` (s), piece-selecting time
    ``tb`` (s) and field parameters ``p`` (``field.params()``).

    Parameters
    ----------
    model : AirshipModel
        The model that takes the input.
    field : WindField
        The wind field (or anything :func:`~airship_casadi.wind.fields.as_field` takes).

    Returns
    -------
    casadi.Function
    """
    field = as_field(field)
    lay = model.layout
    x, t, tb = ca.SX.sym("x", model.nx), ca.SX.sym("t"), ca.SX.sym("tb")
    p = ca.SX.sym("p", field.params().size)
    W, W_t, G = field.function(x[lay.state.slice("position")], t, tb, p)
    still = _compose(model, W, ca.DM.zeros(3), ca.DM.zeros(3, 3))
    ground = model.f(x, ca.DM.zeros(model.nu), still)[lay.state.slice("position")]  # Eq. (6)
    wind = _compose(model, W, W_t + G @ ground, G)
    return ca.Function("wind_input", [x, t, tb, p], [wind], ["x", "t", "tb", "p"], ["wind"])


def field_dynamics(model: AirshipModel, field: WindField) -> ca.Function:
    """``field_dynamics(x, u, t, tb, p) -> xdot``: ``model.f`` with its wind input from ``field``
    at the state (:func:`wind_input`); ``t``, ``tb`` (s) and ``p`` (``field.params()``) as there.

    Parameters
    ----------
    model : AirshipModel
        The model.
    field : WindField
        The wind field.

    Returns
    -------
    casadi.Function
    """
    field = as_field(field)
    w_in = wind_input(model, field)
    x, u = ca.SX.sym("x", model.nx), ca.SX.sym("u", model.nu)
    t, tb = ca.SX.sym("t"), ca.SX.sym("tb")
    p = ca.SX.sym("p", field.params().size)
    xdot = model.f(x, u, w_in(x, t, tb, p))
    return ca.Function(
        "field_dynamics", [x, u, t, tb, p], [xdot], ["x", "u", "t", "tb", "p"], ["xdot"]
    )


def evaluate_wind_input(model: AirshipModel, field: WindField, X, t) -> np.ndarray:
    """The wind input of ``model`` from ``field`` at the states ``X`` (``(N, nx)``) and times
    ``t`` (``N`` or one, s), shape ``(N, nw)`` (``model.wind_names``; SI units, NED).

    Parameters
    ----------
    model : AirshipModel
        The model.
    field : WindField
        The wind field.
    X : array_like
        States, one per row (``model.state_names``; SI, rad).
    t : array_like
        Times (s); at a non-smooth time of the field the piece that starts there is used.
    """
    field = as_field(field)
    X = np.atleast_2d(np.asarray(X, dtype=float))
    n = X.shape[0]
    t = np.broadcast_to(np.asarray(t, dtype=float).ravel(), (n,))
    out = wind_input(model, field).map(n)(X.T, t[None, :], t[None, :], field.params())
    return np.asarray(out).T


def held_wind_input(model: AirshipModel, field: WindField, states, x_fixed) -> ca.Function:
    """``held_wind_input(x, t) -> wind``: :func:`wind_input` of ``field`` (its own parameters
    built in, ``tb = t``) as a function of the states ``states`` (names, the Function's ``x`` in
    this order; SI, rad) with the others held at ``x_fixed`` (nx,) and of the time ``t`` (s).

    This is the wind a planner meets at a node or collocation point whose position is a decision
    variable (:mod:`airship_casadi.ocp`).

    Parameters
    ----------
    model : AirshipModel
        The model that takes the input.
    field : WindField
        The wind field (or anything :func:`~airship_casadi.wind.fields.as_field` takes).
    states : sequence of str
        The states the Function takes.
    x_fixed : array (nx,)
        Values of the other states.

    Returns
    -------
    casadi.Function
        SX, inputs ``x`` (len(states)) and ``t``, output ``wind`` (``model.nw``).
    """
    field = as_field(field)
    kept = [model.layout.state.index(n) for n in states]
    xa, t = ca.SX.sym("x", len(kept)), ca.SX.sym("t")
    x = ca.SX(ca.DM(np.asarray(x_fixed, dtype=float)))
    for j, i in enumerate(kept):
        x[i] = xa[j]
    wind = wind_input(model, field)(x, t, t, ca.DM(field.params()))
    return ca.Function("held_wind_input", [xa, t], [wind], ["x", "t"], ["wind"])


def lateral_wind_free(model: AirshipModel, field: WindField) -> bool:
    """Whether the lateral entries of ``model``'s wind input (``layout.wind`` group
    ``lateral``: the east wind and its rate) from ``field`` are structurally zero in symmetric
    flight (lateral states zero, the others and the time free), with the field's numbers built
    in: e.g. a boundary layer blowing towards north (``direction=0``) passes, one towards east
    does not (nor one towards south, whose ``sin(pi)`` is not exactly zero).

    Parameters
    ----------
    model : AirshipModel
        The model.
    field : WindField
        The wind field.
    """
    lay = model.layout
    lateral_states = lay.state.group("lateral")
    kept = [n for n in model.state_names if n not in lateral_states]
    wind = held_wind_input(model, field, kept, np.zeros(model.nx))
    lateral = wind(ca.SX.sym("x", len(kept)), ca.SX.sym("t"))[lay.wind.indices("lateral")]
    return all(e.is_zero() for e in lateral.nonzeros())
