"""Filter consistency, measured: NEES and NIS against their chi-square bounds over Monte Carlo runs.

For ``N`` independent runs, the average NEES at one time, ``(1/N) Σ εᵢ``, is ``χ²(N n) / N``
distributed for a consistent filter (``n`` states); its two-sided ``1 − alpha`` interval is
:func:`chi2_bounds`. Same for the NIS with the update's channels as degrees of freedom.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["nees", "nis", "chi2_bounds", "consistency_summary", "observability"]


def nees(error, cov) -> float:
    """Normalised estimation error squared ``eᵀ P⁻¹ e`` (``error``: estimate − truth; ``cov``:
    its covariance ``P``).

    Examples
    --------
    >>> nees([1.0, 2.0], [[1.0, 0.0], [0.0, 4.0]])
    2.0
    """
    e = np.asarray(error, dtype=float)
    return float(e @ np.linalg.solve(np.asarray(cov, dtype=float), e))


def nis(innovation, cov) -> float:
    """Normalised innovation squared ``νᵀ S⁻¹ ν`` (``innovation``: ``ν``; ``cov``: its
    covariance ``S``)."""
    return nees(innovation, cov)


def chi2_bounds(dof: int, runs: int = 1, alpha: float = 0.05) -> tuple[float, float]:
    """Two-sided ``1 − alpha`` bounds of the average of ``runs`` independent ``χ²(dof)`` values
    (``dof`` >= 1 degrees of freedom, ``alpha`` in (0, 1)).

    Examples
    --------
    >>> lo, hi = chi2_bounds(3, runs=50)
    >>> round(lo, 2), round(hi, 2)
    (2.36, 3.72)
    """
    from scipy.stats import chi2

    if int(dof) < 1 or int(runs) < 1:
        raise InputError(f"dof and runs must be >= 1, got dof={dof!r}, runs={runs!r}")
    if not 0 < alpha < 1:
        raise InputError(f"alpha must lie in (0, 1), got {alpha!r}")
    k = int(dof) * int(runs)
    return float(chi2.ppf(alpha / 2, k) / runs), float(chi2.ppf(1 - alpha / 2, k) / runs)


def consistency_summary(values, dof, alpha: float = 0.05) -> dict[str, float]:
    """How often the run-averaged NEES (or NIS) lies inside its bounds.

    Parameters
    ----------
    values : array_like
        ``(runs, times)`` NEES or NIS values (``NaN`` where none, e.g. no update).
    dof : int or array_like
        Degrees of freedom: one number, or ``(times,)`` (the NIS of updates of different sizes;
        the same in every run).
    alpha : float
        ``1 − alpha`` is the bounds' probability.

    Returns
    -------
    dict
        ``inside`` (fraction of times inside the bounds), ``mean_normalised`` (the average of
        value / dof, 1 for a consistent filter), ``times`` (times compared) and ``runs``.
    """
    v = np.atleast_2d(np.asarray(values, dtype=float))
    runs, n_t = v.shape
    d = np.broadcast_to(np.asarray(dof), (n_t,)).astype(int)
    ok = np.all(np.isfinite(v), axis=0) & (d > 0)
    if not ok.any():
        raise InputError("consistency: no time with a value in every run")
    avg = v[:, ok].mean(axis=0)
    bounds = {k: chi2_bounds(k, runs, alpha) for k in np.unique(d[ok])}
    lo = np.array([bounds[k][0] for k in d[ok]])
    hi = np.array([bounds[k][1] for k in d[ok]])
    inside = (avg >= lo) & (avg <= hi)
    return {
        "inside": float(inside.mean()),
        "mean_normalised": float(np.mean(avg / d[ok])),
        "times": int(ok.sum()),
        "runs": int(runs),
    }


def observability(fm, xa, u, kinds, steps: int | None = None, wind=None) -> np.ndarray:
    """Singular values of the filter model's discrete observability matrix at ``xa``:
    ``[H; H Φ; H Φ²; …]`` over ``steps`` filter steps (default ``fm.n``), ``Φ`` the step's
    exact Jacobian and ``H`` the sensors ``kinds``' (AD), each row divided by its channel's
    noise standard deviation; the rank is the number of singular values above the largest
    times ``1e-9``.

    Parameters
    ----------
    fm : FilterModel
        The augmented model.
    xa : array_like
        The augmented state (e.g. a point of a steady flight: a trim).
    u : array_like
        The controls, held.
    kinds : sequence of str
        The sensors read every step.
    steps : int, optional
        Steps stacked (>= 1).
    wind : array_like, optional
        The wind input (``fm.model.layout.wind``, default calm).

    Returns
    -------
    numpy.ndarray
        The singular values, largest first (``fm.n`` of them).
    """
    import casadi as ca

    steps = fm.n if steps is None else int(steps)
    if steps < 1:
        raise InputError(f"steps must be >= 1, got {steps!r}")
    lay = fm.model.layout.wind
    w = lay.zeros() if wind is None else lay.check(wind)
    x, us, ws = fm.symbols()
    dt = fm.suite.dt
    step = ca.Function("phi", [x, us, ws], [ca.jacobian(fm.step_expression(x, us, ws, dt), x)])
    y = fm.measurement_expression(kinds, x, us, ws)
    meas = ca.Function("H", [x, us, ws], [ca.jacobian(y, x)])
    xa = np.asarray(xa, dtype=float)
    phi = np.asarray(step(xa, u, w))
    H = np.asarray(meas(xa, u, w)) / np.sqrt(fm.measurement_variance(kinds))[:, None]
    rows, power = [], np.eye(fm.n)
    for _ in range(steps):
        rows.append(H @ power)
        power = phi @ power
    return np.linalg.svd(np.vstack(rows), compute_uv=False)
