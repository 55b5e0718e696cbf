"""Trims on a grid of fuel fractions and altitudes, solved together by a batched Newton method.

With an atmosphere that varies (:mod:`airship_casadi.atmosphere`) a trim depends on the
altitude through the air density: buoyancy, dynamic pressure and added mass change with it.
:func:`altitude_sweep` solves one :class:`~airship_casadi.trim.spec.TrimSpec` at every
(altitude, fuel fraction) of a grid. The altitudes are solved side by side: one call of the trim
residual and its Jacobian, mapped over the altitudes, per Newton step, and one batched linear
solve (both compiled to C with the trimmer's ``codegen``); along the fuel fractions each point
starts from a linear extrapolation of the two before (continuation, from the first fraction
given). A point where Newton does not converge to the trim tolerance within the
bounds is solved again by :meth:`~airship_casadi.trim.solver.Trimmer.solve` (Newton, then
Ipopt), so the results are those of :func:`~airship_casadi.trim.sweep.sweep` point by point;
only square requests (as many unknowns as equations) are batched, the others go through
``Trimmer.solve`` directly.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Iterable

import casadi as ca
import numpy as np

from ..codegen import compiled
from ..conventions import rotation_body_from_ned
from ..errors import InputError, SolverError
from .solver import RESIDUAL_TOL, Trimmer
from .spec import TrimSpec
from .sweep import TrimSweep, sweep

__all__ = ["altitude_sweep"]

_MAX_NEWTON = 30


def _at_altitude(spec: TrimSpec, altitude: float) -> TrimSpec:
    """``spec`` at ``altitude`` (m; checked against the atmosphere's range by the caller): a copy
    with that one number changed, without validating the rest again."""
    out = copy.copy(spec)
    object.__setattr__(out, "altitude", altitude)
    return out


def _numbers(model, prob) -> ca.Function:
    """``(z, p, wind) -> (x, u, airspeed, alpha, beta, climb rate, cm, total mass)``: the trim's
    state and controls and what a :class:`~airship_casadi.trim.solver.TrimResult` reports
    besides them."""
    z = ca.SX.sym("z", prob.n_z)
    p = ca.SX.sym("p", prob.parameters.size)
    w = ca.SX.sym("w", model.nw)
    x, u = prob.assemble(z, p)
    out = dict(zip(model.output_names, model.outputs(x, u, w)))
    st = model.layout.state
    R_BI = rotation_body_from_ned(*ca.vertsplit(x[st.slice("attitude")]))
    climb = -(R_BI.T @ x[st.slice("velocity")])[2]  # minus the NED down speed
    names = ("airspeed", "alpha", "beta")
    return ca.Function(
        "trim_numbers",
        [z, p, w],
        [x, u, *(out[n] for n in names), climb, out["cm"], out["total_mass"]],
    )


def _batched(prob, n: int) -> ca.Function:
    """``(z, p) -> (g, dg/dz)`` of the trim residual, mapped over ``n`` columns."""
    z = ca.SX.sym("z", prob.n_z)
    p = ca.SX.sym("p", prob.parameters.size)
    g = prob.residual(z, p)
    return ca.Function("trim_newton_step", [z, p], [g, ca.jacobian(g, z)]).map(n)


def altitude_sweep(
    spec: TrimSpec,
    fuel_fractions: Iterable[float],
    altitudes: Iterable[float],
    trimmer: Trimmer,
) -> dict[float, TrimSweep]:
    """Solve ``spec`` at every fuel fraction of ``fuel_fractions`` and altitude of ``altitudes``.

    Parameters
    ----------
    spec : TrimSpec
        The request; its own fuel fraction and altitude are replaced by the grid's.
    fuel_fractions : iterable of float
        Fuel fractions (of capacity, in [0, 1]), solved in this order with warm starts.
    altitudes : iterable of float
        Altitudes ``-z`` (m, within the atmosphere's range), solved side by side.
    trimmer : Trimmer
        The airship's trimmer (its solvers are reused).

    Returns
    -------
    dict of float to TrimSweep
        Per altitude, the trims along fuel fraction (points without a trim in ``failures``).

    Examples
    --------
    >>> from airship_casadi import AirshipParams
    >>> from airship_casadi.atmosphere import AtmosphereSpec
    >>> p = AirshipParams.as500().replace(atmosphere=AtmosphereSpec("isa"))
    >>> grid = altitude_sweep(
    ...     TrimSpec(controls={"T_main": 20.0}), [1.0, 0.5], [0.0, 1000.0], Trimmer(p)
    ... )
    >>> [round(float(s.column("u")[0]), 2) for s in grid.values()]  # slower in thinner air
    [20.34, 19.85]
    """
    fractions = [float(f) for f in fuel_fractions]
    heights = [float(h) for h in altitudes]
    if not fractions or not heights:
        raise InputError("altitude_sweep needs at least one fuel fraction and one altitude")
    lo, hi = trimmer.model.altitude_range
    for h in heights:
        if not lo <= h <= hi:
            raise InputError(
                f"altitude {h:g} m is outside the atmosphere's range [{lo:g}, {hi:g}] m"
            )
    base = trimmer.bind(spec)
    by_fraction = [base.with_fuel_fraction(f) for f in fractions]
    specs = [[_at_altitude(s, h) for h in heights] for s in by_fraction]
    prob = trimmer.problem(specs[0][0])
    out = {h: TrimSweep(specs[0][i]) for i, h in enumerate(heights)}
    if not prob.square:  # least squares or an optimisation: the solver does it point by point
        return {
            h: sweep(dataclasses.replace(spec, altitude=h), fractions, trimmer) for h in heights
        }
    n = len(heights)
    step = compiled(_batched(prob, n), trimmer.codegen)
    numbers_of = compiled(_numbers(trimmer.model, prob).map(n), trimmer.codegen)
    wl = trimmer.model.layout.wind
    wind = dict(zip(wl.group("velocity"), spec.wind))
    wind.update(zip(wl.group("gradient"), np.ravel(spec.wind_gradient)))
    winds = np.repeat(wl.vector(wind)[:, None], n, axis=1)
    lbz, ubz = trimmer._bounds(prob, specs[0][0])
    z = np.column_stack([trimmer.initial_guess(s, prob) for s in specs[0]])
    z_before = None  # the trims of the fraction before last: a linear predictor
    last: list = [None] * len(heights)
    for row in specs:
        par = np.repeat(prob.parameter_vector(row[0], trimmer.params)[:, None], n, axis=1)
        par[prob.parameters.index("altitude")] = heights  # the one number that differs
        zk, iters = (z.copy() if z_before is None else 2 * z - z_before), 0
        while True:
            g, J = step(zk, par)
            g = np.asarray(g)
            if iters == _MAX_NEWTON or (
                np.all(np.isfinite(g)) and np.max(np.abs(g)) <= RESIDUAL_TOL
            ):
                break
            J = np.asarray(J).reshape(prob.n_eq, len(heights), prob.n_z).transpose(1, 0, 2)
            try:
                dz = np.linalg.solve(J, -g.T[..., None])[..., 0].T
            except np.linalg.LinAlgError:
                break
            zk, iters = zk + dz, iters + 1
        X, U, *numbers = (np.asarray(a) for a in numbers_of(zk, par, winds))
        for i, s in enumerate(row):
            zi = zk[:, i]
            res = float(np.max(np.abs(g[:, i]))) if np.all(np.isfinite(g[:, i])) else np.inf
            ok = res <= RESIDUAL_TOL and np.all(zi >= lbz) and np.all(zi <= ubz)
            known = (
                X[:, i],
                U[:, i],
                [a[:, i] if a.shape[0] > 1 else a[0, i] for a in numbers],
                res,
            )
            try:
                result = (
                    trimmer._result(
                        s, prob, zi, par[:, i], lbz, ubz, "batched newton", "success", iters, known
                    )
                    if ok
                    else trimmer.solve(s, last[i])
                )
            except SolverError as exc:
                out[heights[i]].failures.append((s.fuel_fraction, str(exc)))
                zk[:, i] = z[:, i]  # the next point starts from the last trim
                continue
            out[heights[i]].results.append(result)
            last[i] = result
            if not ok:
                zk[:, i] = trimmer._unknowns_from(prob, result)
        z_before, z = z, zk
    return out
