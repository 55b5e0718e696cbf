"""Ipopt on the output-error problem, with the Gauss–Newton Hessian of the Lagrangian from the
same one-call sensitivities the Gauss–Newton solver uses.

The NLP is the one of :class:`~airship_casadi.identify.problem.OutputErrorProblem`: the decision
vector ``w`` (scaled parameters and node states), the objective ``½‖r(w)‖²``, the continuity
defects ``g(w) = 0`` as equality constraints and the bounds on ``w``. CasADi's ``nlpsol("ipopt")``
evaluates the objective and the defects by one residual sweep
(:meth:`~airship_casadi.identify.problem.OutputErrorProblem.evaluate`: the shooting intervals
without sensitivities); its derivatives are given by the ``grad_f``, ``jac_g`` and ``hess_lag``
options, three Functions that read one
:meth:`~airship_casadi.identify.problem.OutputErrorProblem.linearize` (one call of the
sensitivities Function, the blocks assembled sparse):

* ``grad_f = Jᵀr``;
* ``jac_g = ∂g/∂w``, sparse: each interval's defect depends on its own node state, the next node
  and the parameters;
* ``hess_lag = σ_f JᵀJ`` (upper triangle): the Gauss–Newton Hessian of the objective, the
  defects' second derivatives dropped.

Ipopt asks for the three at the same accepted iterate, so the linearization at the last point
asked is kept: one sensitivity sweep per iteration, as for Gauss–Newton; the objective and the
defects at a trial point share one residual sweep. These are CasADi callbacks (Python), so
nlpsol never differentiates the model's graph (``no_nlp_grad``; compiled intervals have no
derivatives). No second derivation: the Jacobians are those
:meth:`~airship_casadi.identify.problem.OutputErrorProblem.linearize` gives (a test checks them
against CasADi's AD of the residual graph).

Ipopt's return status is mapped to the fit's status (:data:`STATUS`): ``Solve_Succeeded`` →
``"converged"``, ``Solved_To_Acceptable_Level`` → ``"acceptable"``,
``Maximum_Iterations_Exceeded`` → ``"max_iterations"``, ``Invalid_Number_Detected`` →
``"not_finite"``; any other is kept as Ipopt's string (not a success).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
import scipy.sparse as sps

from ..errors import InputError
from .gauss_newton import Linearization

if TYPE_CHECKING:
    from .problem import OutputErrorProblem

__all__ = ["ipopt_solver", "ipopt_solve", "STATUS", "DEFAULTS"]

#: Ipopt's return statuses and the fit's statuses they map to (others are kept as they are).
STATUS = {
    "Solve_Succeeded": "converged",
    "Solved_To_Acceptable_Level": "acceptable",
    "Maximum_Iterations_Exceeded": "max_iterations",
    "Invalid_Number_Detected": "not_finite",
}
#: Default Ipopt options (any Ipopt option may be given; these are overridden by name): Ipopt's
#: own ``tol`` (its scaled dual infeasibility; at 1e-8 the remaining step is about 1e-8 of each
#: parameter's magnitude, measured), 100 iterations, silent.
DEFAULTS = {"tol": 1e-8, "acceptable_tol": 1e-6, "acceptable_iter": 5, "max_iter": 100}


class _Last:
    """The problem's linearization and residuals at the last point asked: Ipopt asks the
    gradient, the constraint Jacobian and the Hessian at the same iterate (one sensitivity sweep
    serves all), and the objective and the defects at the same trial point (one residual sweep
    serves both)."""

    def __init__(self, problem: OutputErrorProblem):
        self.problem = problem
        self.lin: Linearization | None = None
        self._rg: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.evaluations = 0
        self.callbacks: tuple = ()

    def at(self, w: np.ndarray) -> Linearization:
        if self.lin is None or not np.array_equal(self.lin.w, w):
            self.lin = self.problem.linearize(w)
            self.evaluations += 1
        return self.lin

    def residuals(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.lin is not None and np.array_equal(self.lin.w, w):
            return self.lin.r, self.lin.g
        if self._rg is None or not np.array_equal(self._rg[0], w):
            self._rg = (w.copy(), *self.problem.evaluate(w))
        return self._rg[1], self._rg[2]


def _pattern(rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]) -> ca.Sparsity:
    """The CasADi sparsity of the entries at ``(rows, cols)`` (duplicates summed)."""
    M = sps.csc_matrix((np.ones(rows.size), (rows, cols)), shape=shape)
    M.sum_duplicates()
    return ca.Sparsity(shape[0], shape[1], M.indptr.tolist(), M.indices.tolist())


def _values(M: sps.spmatrix, sp: ca.Sparsity) -> ca.DM:
    """``M`` as a DM of sparsity ``sp``, which :func:`_pattern` built from the coordinates ``M``
    was built from: the canonical CSC form (sorted, duplicates summed, zeros kept) of the same
    coordinates has the same pattern."""
    M = sps.csc_matrix(M)
    M.sum_duplicates()
    return ca.DM(sp, M.data)


class _Derivative(ca.Callback):
    """The objective and defects, or one of ``grad_f``, ``jac_g``, ``hess_lag``, for nlpsol:
    ``out(w, arg)`` reads them off the kept residuals or linearization."""

    def __init__(self, name: str, last: _Last, n_in: int, out, outs: list[ca.Sparsity]):
        ca.Callback.__init__(self)
        self._last, self._n_in, self._outfn, self._outs = last, n_in, out, outs
        p = last.problem
        self._ins = [
            ca.Sparsity.dense(p.w.numel(), 1),
            ca.Sparsity.dense(0, 1),
            ca.Sparsity.dense(1, 1),
            ca.Sparsity.dense(p.g.numel(), 1),
        ][:n_in]
        self.construct(name, {})

    def get_n_in(self):
        return self._n_in

    def get_n_out(self):
        return len(self._outs)

    def get_sparsity_in(self, i):
        return self._ins[i]

    def get_sparsity_out(self, i):
        return self._outs[i]

    def eval(self, arg):
        return self._outfn(np.asarray(arg[0].full()).ravel(), arg)


def ipopt_solver(problem: OutputErrorProblem, options: Mapping | None = None):
    """The ``nlpsol("ipopt")`` Function of ``problem`` with the Gauss–Newton derivatives
    (module docstring) and the kept linearization, ``(solver, last)``.

    Parameters
    ----------
    problem : OutputErrorProblem
        The problem.
    options : mapping, optional
        Ipopt options (:data:`DEFAULTS` overridden by name).

    Raises
    ------
    InputError
        An option Ipopt does not know, or a value it refuses.
    """
    last = _Last(problem)
    nw, ng = problem.w.numel(), problem.g.numel()
    Hr, Hc = problem._H_index
    up = Hr <= Hc
    Hsp = _pattern(Hr[up], Hc[up], (nw, nw))
    Gsp = _pattern(*problem._G_index, (ng, nw))
    dense = ca.Sparsity.dense

    def fg(w, arg):
        r, g = last.residuals(w)
        return [0.5 * float(r @ r), g]

    def grad_f(w, arg):
        lin = last.at(w)
        return [lin.cost, lin.grad]

    def jac_g(w, arg):
        lin = last.at(w)
        return [lin.g, _values(lin.G, Gsp)]

    def hess_lag(w, arg):
        return [float(arg[2]) * _values(sps.triu(last.at(w).H), Hsp)]

    residuals = _Derivative("nlp_fg", last, 1, fg, [dense(1, 1), dense(ng, 1)])
    grad = _Derivative("nlp_grad_f", last, 2, grad_f, [dense(1, 1), dense(nw, 1)])
    jac = _Derivative("nlp_jac_g", last, 2, jac_g, [dense(ng, 1), Gsp])
    hess = _Derivative("nlp_hess_l", last, 4, hess_lag, [Hsp])
    ipopt = {"print_level": 0, "sb": "yes", **DEFAULTS, **dict(options or {})}
    w = ca.MX.sym("w", nw)
    f, g = residuals(w)
    nlp = {"x": w, "f": f, "g": g}
    opts = {"grad_f": grad, "jac_g": jac, "hess_lag": hess, "print_time": False, "ipopt": ipopt}
    # no AD of the residual graph at all (compiled intervals have none): the multipliers are
    # Ipopt's, not recomputed from a Lagrangian gradient
    opts.update(no_nlp_grad=True, calc_lam_p=False)
    try:
        solver = ca.nlpsol("identify_ipopt", "ipopt", nlp, opts)
    except RuntimeError as exc:  # CasADi's message ends with Ipopt's reason
        reason = str(exc).strip().splitlines()[-1].split(": ", 1)[-1]
        raise InputError(f"Ipopt refused the options {dict(options or {})}: {reason}") from None
    last.callbacks = (residuals, grad, jac, hess)  # the callbacks live as long as the solver
    return solver, last


def ipopt_solve(
    problem: OutputErrorProblem,
    w0: np.ndarray,
    lbw: np.ndarray,
    ubw: np.ndarray,
    options: Mapping | None = None,
) -> dict:
    """Solve ``problem`` by Ipopt from ``w0`` within ``lbw <= w <= ubw`` (``lbw == ubw`` holds a
    variable); the solver is built once per problem and options.

    Returns
    -------
    dict
        ``{"w", "cost", "status", "success", "iterations", "evaluations", "seconds",
        "linearization", "ipopt_status", "residual_evaluations"}`` (``evaluations``: sensitivity
        sweeps; ``residual_evaluations``: Ipopt's evaluations of the objective).
    """
    cache = problem.__dict__.setdefault("_ipopt_cache", {})
    key = tuple(sorted((k, repr(v)) for k, v in dict(options or {}).items()))
    if key not in cache:
        cache[key] = ipopt_solver(problem, options)
    solver, last = cache[key]
    before = last.evaluations
    tic = time.perf_counter()
    sol = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=0.0, ubg=0.0)
    seconds = time.perf_counter() - tic
    stats = solver.stats()
    w = np.asarray(sol["x"]).ravel()
    lin = last.at(w)
    raw = stats["return_status"]
    status = STATUS.get(raw, raw)
    return {
        "w": w,
        "cost": lin.cost,
        "status": status,
        "success": status in ("converged", "acceptable"),
        "iterations": int(stats["iter_count"]),
        "evaluations": last.evaluations - before,
        "seconds": seconds,
        "linearization": lin,
        "ipopt_status": raw,
        "residual_evaluations": int(stats.get("n_call_nlp_f", 0)),
    }
