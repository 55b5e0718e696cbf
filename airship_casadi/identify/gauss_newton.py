"""The constrained Gauss–Newton method that solves the output-error problem, one residual and
Jacobian evaluation per iteration.

The problem (:class:`~airship_casadi.identify.problem.OutputErrorProblem`) is
``min ½‖r(w)‖²`` subject to the continuity defects ``g(w) = 0`` and bounds on ``w``. At an
iterate ``w`` one call gives ``r``, ``g``, the Gauss–Newton Hessian ``H = JᵀJ``, the gradient
``Jᵀr`` and the constraint Jacobian ``G``
(:meth:`~airship_casadi.identify.problem.OutputErrorProblem.linearize`); the step solves the
equality-constrained quadratic model

    [H + εI  Gᵀ] [Δ]   [−Jᵀr]
    [G       0 ] [λ] = [−g  ],

sparse (each shooting interval's block touches only its own node states and the parameters):
banded LU after a reverse Cuthill–McKee ordering, the parameters by their Schur complement.
``ε = 1e-8`` keeps a direction no residual sees (an initial state no channel measures)
from making the system singular. Variables held (``lower = upper``) are left out; a step that
would cross a bound holds that variable at the bound and is solved again, and a variable at a
bound whose gradient pushes it outwards stays there. The step length comes from a backtracking
(Armijo) line search on the exact-penalty merit ``½‖r‖² + ν‖g‖₁`` (``ν`` above the multipliers'
largest magnitude); the full step is tried with the complete evaluation, so an accepted full step
costs one call, and shorter ones are tried with residuals only. A trial where the model overflows
(an unstable reading within an interval) counts as rejected.

Stop: the defects below ``constraint_tol`` and the step's Gauss–Newton decrement ``ΔᵀHΔ`` (its
``Δχ²`` size) below ``tol`` — ``"converged"``; or below ``acceptable_tol`` in
``acceptable_iter`` iterations in a row — ``"acceptable"`` (a crawl along a direction the data
hardly determines, e.g. CM1 against CM2, where each step moves the estimate by less than 0.3%
of its σ); else ``"max_iterations"``, or ``"line_search_failed"`` when no step length down to
``1e-8`` decreases the merit.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import scipy.sparse as sps
from scipy.linalg import solve_banded
from scipy.sparse.csgraph import reverse_cuthill_mckee

from ..errors import InputError

__all__ = ["Linearization", "GaussNewtonResult", "gauss_newton", "STATUSES", "DEFAULTS"]

#: The statuses :func:`gauss_newton` returns; ``"converged"`` and ``"acceptable"`` are successes.
STATUSES = ("converged", "acceptable", "max_iterations", "line_search_failed", "not_finite")
#: Default options: iteration limit, decrement and defect tolerances, the acceptable decrement
#: and how many iterations in a row it must hold.
DEFAULTS = {
    "max_iter": 50,
    "tol": 1e-10,
    "constraint_tol": 1e-8,
    "acceptable_tol": 1e-5,
    "acceptable_iter": 5,
}
_FLOOR = 1e-8
_ARMIJO = 1e-4
_MIN_STEP = 1e-8


@dataclass(frozen=True)
class Linearization:
    """The problem at one decision vector: residuals, defects and their derivatives.

    Parameters
    ----------
    w : numpy.ndarray
        The decision vector.
    r, g : numpy.ndarray
        Weighted residuals and continuity defects.
    grad : numpy.ndarray
        ``Jᵀr``.
    H : scipy.sparse.csc_matrix
        ``JᵀJ``, the Gauss–Newton Hessian of ``½‖r‖²``.
    G : scipy.sparse.csc_matrix
        ``∂g/∂w``.
    """

    w: np.ndarray
    r: np.ndarray
    g: np.ndarray
    grad: np.ndarray
    H: sps.csc_matrix
    G: sps.csc_matrix

    @property
    def cost(self) -> float:
        """``½‖r‖²``."""
        return 0.5 * float(np.dot(self.r, self.r))

    @property
    def finite(self) -> bool:
        """Whether the residuals and defects are finite (the model did not overflow)."""
        return bool(np.all(np.isfinite(self.r)) and np.all(np.isfinite(self.g)))


class _Problem(Protocol):
    def linearize(self, w: np.ndarray) -> Linearization: ...

    def evaluate(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class GaussNewtonResult:
    """What :func:`gauss_newton` returns.

    Parameters
    ----------
    w : numpy.ndarray
        The final decision vector.
    cost : float
        ``½‖r‖²`` there.
    status : str
        One of :data:`STATUSES`.
    iterations : int
        Steps taken.
    evaluations : int
        Calls of the residual-and-Jacobian function.
    seconds : float
        Wall-clock time.
    linearization : Linearization
        The problem at ``w``.
    """

    w: np.ndarray
    cost: float
    status: str
    iterations: int
    evaluations: int
    seconds: float
    linearization: Linearization

    @property
    def success(self) -> bool:
        """Whether the method converged."""
        return self.status in ("converged", "acceptable")


def _options(options) -> dict:
    opts = dict(DEFAULTS)
    unknown = sorted(set(options or {}) - set(DEFAULTS))
    if unknown:
        raise InputError(f"unknown solver option(s) {unknown}; options are {list(DEFAULTS)}")
    opts.update(options or {})
    for name in ("max_iter", "acceptable_iter"):
        if int(opts[name]) != opts[name] or opts[name] < 0:
            raise InputError(f"{name} must be an integer >= 0, got {opts[name]!r}")
    for name in ("tol", "constraint_tol", "acceptable_tol"):
        if not opts[name] > 0:
            raise InputError(f"{name} must be > 0, got {opts[name]!r}")
    return opts


def _kkt_solve(K: sps.csc_matrix, rhs: np.ndarray, border: np.ndarray) -> np.ndarray:
    """Solve ``K x = rhs`` where ``K`` is banded after a reordering except for the few
    ``border`` rows and columns (the parameters, coupled to every interval): the rest reordered
    by reverse Cuthill–McKee into a band (each shooting interval touches only its node states,
    its defects and the next node), solved by banded LU with partial pivoting for the right-hand
    side and the border columns, then the border from its small Schur complement. Sparse LU of
    the whole system fills in far more (measured: 10⁷ factor entries for 9404 unknowns)."""
    n = K.shape[0]
    inner = np.setdiff1d(np.arange(n), border)
    Kb = K[inner][:, inner].tocsr()
    perm = inner[reverse_cuthill_mckee(Kb, symmetric_mode=True)]
    Kp = K[perm][:, perm].tocoo()
    lower = int(max(np.max(Kp.row - Kp.col, initial=0), 0))
    upper = int(max(np.max(Kp.col - Kp.row, initial=0), 0))
    ab = np.zeros((lower + upper + 1, perm.size))
    ab[upper + Kp.row - Kp.col, Kp.col] = Kp.data
    C = K[perm][:, border].toarray()
    sol = solve_banded((lower, upper), ab, np.column_stack([rhs[perm], C]), check_finite=False)
    x = np.zeros(n)
    if border.size:
        Ct = K[border][:, perm].toarray()
        D = K[border][:, border].toarray()
        xb = np.linalg.solve(D - Ct @ sol[:, 1:], rhs[border] - Ct @ sol[:, 0])
        x[border] = xb
        x[perm] = sol[:, 0] - sol[:, 1:] @ xb
    else:
        x[perm] = sol[:, 0]
    return x


def _step(lin: Linearization, w, lbw, ubw, held, border):
    """The Gauss–Newton step (bounds respected) and the multipliers."""
    n = w.size
    at_lo = (w <= lbw) & (lin.grad > 0)
    at_hi = (w >= ubw) & (lin.grad < 0)
    hold = held | at_lo | at_hi
    target = np.zeros(n)  # the step of held variables
    H = (lin.H + _FLOOR * sps.identity(n, format="csc")).tocsc()
    for _ in range(n + 1):
        free = np.flatnonzero(~hold)
        fixed = np.flatnonzero(hold)
        Gf = lin.G[:, free]
        K = sps.bmat([[H[free][:, free], Gf.T], [Gf, None]], format="csc")
        rhs = np.r_[
            -lin.grad[free] - H[free][:, fixed] @ target[fixed],
            -lin.g - lin.G[:, fixed] @ target[fixed],
        ]
        sol = _kkt_solve(K, rhs, np.flatnonzero(np.isin(free, border)))
        step = target.copy()
        step[free] = sol[: free.size]
        lam = sol[free.size :]
        new = w + step
        over = ~hold & ((new < lbw) | (new > ubw))
        if not over.any():
            return step, lam
        hold |= over
        target[over] = np.clip(new[over], lbw[over], ubw[over]) - w[over]
    raise AssertionError("unreachable: every variable held")


def gauss_newton(
    problem: _Problem,
    w0: np.ndarray,
    lbw: np.ndarray,
    ubw: np.ndarray,
    options: dict | None = None,
    border: np.ndarray | None = None,
) -> GaussNewtonResult:
    """Solve ``min ½‖r‖²`` s.t. ``g = 0``, ``lbw <= w <= ubw`` from ``w0`` (module docstring).

    Parameters
    ----------
    problem : OutputErrorProblem
        Gives :meth:`linearize` (residuals, defects and derivatives, one call) and
        :meth:`evaluate` (residuals and defects only).
    w0, lbw, ubw : numpy.ndarray
        Start and bounds (``lbw == ubw`` holds a variable).
    options : mapping, optional
        ``max_iter`` (default 50), ``tol`` (the decrement ``ΔᵀHΔ``, default 1e-10),
        ``constraint_tol`` (largest defect, default 1e-8), ``acceptable_tol`` (default 1e-5)
        and ``acceptable_iter`` (default 5).
    border : numpy.ndarray, optional
        Indices of the variables coupled to all others (the parameters): the rest of the step's
        system is solved as a band.

    Returns
    -------
    GaussNewtonResult
    """
    opts = _options(options)
    tic = time.perf_counter()
    held = lbw >= ubw
    border = np.zeros(0, int) if border is None else np.asarray(border, dtype=int)
    w = np.clip(np.asarray(w0, dtype=float), lbw, ubw)
    lin = problem.linearize(w)
    evaluations, nu, status, it, small = 1, 0.0, "max_iterations", 0, 0
    if not lin.finite:
        status = "not_finite"
    while lin.finite:
        step, lam = _step(lin, w, lbw, ubw, held, border)
        decrement = float(step @ (lin.H @ step))
        feasible = np.max(np.abs(lin.g), initial=0.0) <= opts["constraint_tol"]
        small = small + 1 if feasible and decrement <= opts["acceptable_tol"] else 0
        if feasible and decrement <= opts["tol"]:
            status = "converged"
            break
        if small >= opts["acceptable_iter"]:
            status = "acceptable"
            break
        if it >= opts["max_iter"]:
            break
        nu = max(nu, 2.0 * np.max(np.abs(lam), initial=0.0))
        infeas = float(np.sum(np.abs(lin.g)))
        merit = lin.cost + nu * infeas
        slope = float(lin.grad @ step) - nu * infeas
        alpha, accepted = 1.0, None
        while alpha >= _MIN_STEP:
            trial = w + alpha * step
            if alpha == 1.0:
                cand = problem.linearize(trial)
                evaluations += 1
                r, g = cand.r, cand.g
            else:
                cand = None
                r, g = problem.evaluate(trial)
            phi = 0.5 * float(r @ r) + nu * float(np.sum(np.abs(g)))
            if np.isfinite(phi) and phi <= merit + _ARMIJO * alpha * slope:
                accepted = cand
                break
            alpha *= 0.5
        if alpha < _MIN_STEP:
            status = "line_search_failed"
            break
        w = trial
        it += 1
        if accepted is None:
            accepted = problem.linearize(w)
            evaluations += 1
        lin = accepted
    return GaussNewtonResult(
        w=w,
        cost=lin.cost,
        status=status,
        iterations=it,
        evaluations=evaluations,
        seconds=time.perf_counter() - tic,
        linearization=lin,
    )
