"""Moving-horizon estimation: a short-window least-squares problem on the one CasADi model,
built once and re-solved with new data as parameters.

Over a window of ``N`` intervals (``window`` seconds, nodes ``every`` filter steps apart) the
unknown is the augmented state at the window's start, ``z``; the states at the nodes follow by
the model's RK4 step (:class:`~airship_casadi.estimation.filter_model.FilterModel`, the
"strong-constraint" MHE: no process noise inside the short window). The cost is

    ½ ‖L (z − x̄)‖² + ½ Σₖ Σᵢ mₖᵢ ((yₖᵢ − hᵢ(xₖ)) / σᵢ)²

with the arrival prior ``(x̄, P)`` (``Lᵀ L = P⁻¹``), the samples ``y`` at the nodes, their mask
``m`` (0 where a sensor gave none) and the sensors' noise ``σ``; angle residuals wrap. The
residual ``r(z)`` and its exact Jacobian ``J`` (each step's Jacobian by AD, multiplied along the
window) are one CasADi Function of ``z`` and the parameters (the prior, the samples, the mask and
the controls), built once and, with ``codegen``, compiled. The default solver is Gauss–Newton on
that least-squares structure: ``(JᵀJ) Δz = −Jᵀr``, a backtracking line search on ``½‖r‖²``,
warm-started from the previous window, stopped when the Newton decrement ``−Jᵀr · Δz`` is below
``tol``; a full step from a point whose decrement is already below ``tol_step`` is accepted with
the residual's evaluation alone (once warm: one evaluation with the Jacobian, one without).
``method="ipopt"`` solves the same problem with ``casadi.nlpsol`` (Ipopt, the Gauss–Newton
Hessian and gradient given), built once like the OCP's re-solvable NLP
(:mod:`airship_casadi.ocp.solver`). After each solve the
window moves one node: the new prior is the solution's state at the next node, its covariance
the Gauss–Newton covariance ``(JᵀJ)⁻¹`` carried there plus the process noise.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..codegen import compiled, compiled_nlpsol
from ..errors import InputError, SolverError
from ..settings import CodegenLike, CodegenOptions
from .filter_model import FilterModel, FilterResult, NumericFunction, _problem
from .sensors import Measurements

__all__ = ["MHE", "METHODS"]

#: The MHE's solvers.
METHODS: tuple[str, ...] = ("gauss-newton", "ipopt")


class MHE:
    """Moving-horizon estimator (least squares, Gauss–Newton or Ipopt, built once).

    Parameters
    ----------
    fm : FilterModel
        The augmented model.
    window : float
        Window length (s, > 0).
    every : int
        Filter steps between two nodes (>= 1): the node spacing is ``every · dt``.
    wind : array_like, optional
        The wind input assumed (default calm).
    max_step : float
        Largest RK4 sub-step inside the window (s; the default 0.5 s, one RK4 step per node,
        is within 1e-5 rad of CVODES on the AS500's motions, ``docs/estimation.md``).
    ipopt : dict, optional
        Extra Ipopt options (``method="ipopt"``).
    codegen : CodegenOptions, bool or "auto"
        Compile the residual and its Jacobian (and, with Ipopt, the NLP's functions:
        :func:`airship_casadi.codegen.compiled_nlpsol`) to C.
    method : {"gauss-newton", "ipopt"}
        The solver: Gauss–Newton on the least squares (default) or Ipopt.
    max_iter : int
        Gauss–Newton steps allowed per window (>= 1); more is a
        :class:`~airship_casadi.errors.SolverError`.
    tol : float
        Gauss–Newton stops when the Newton decrement (the cost decrease the step predicts, in
        units of the normalised residual squared) is below ``tol`` (> 0).
    tol_step : float
        A full Gauss–Newton step taken from a point whose decrement is below ``tol_step`` (> 0)
        is accepted without evaluating the Jacobian at the new point (the states come from the
        residual's evaluation there, the covariance from the step's start; the error left is
        the step's next correction, the contraction rate times a step of at most
        ``sqrt(tol_step)`` standard deviations). ``tol_step = tol`` always confirms.
    """

    def __init__(
        self,
        fm: FilterModel,
        window: float = 10.0,
        every: int = 5,
        wind=None,
        max_step: float = 0.5,
        ipopt: dict | None = None,
        codegen: CodegenLike = False,
        method: str = "gauss-newton",
        max_iter: int = 20,
        tol: float = 1e-6,
        tol_step: float = 1e-2,
    ):
        if method not in METHODS:
            raise InputError(f"method must be one of {list(METHODS)}, got {method!r}")
        if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
            raise InputError(f"max_iter must be an integer >= 1, got {max_iter!r}")
        for name, value in (("tol", tol), ("tol_step", tol_step)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError(f"{name} must be a finite number > 0, got {value!r}")
        if not (isinstance(window, (int, float)) and math.isfinite(window) and window > 0):
            raise InputError(f"window must be a finite number > 0 s, got {window!r}")
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise InputError(f"every must be an integer >= 1, got {every!r}")
        if not (isinstance(max_step, (int, float)) and math.isfinite(max_step) and max_step > 0):
            raise InputError(f"max_step must be a finite number > 0 s, got {max_step!r}")
        self.fm = fm
        self.max_step = float(max_step)
        self.every = every
        self.h = every * fm.suite.dt
        self.N = max(1, round(window / self.h))
        lay = fm.model.layout
        self.wind = lay.wind.zeros() if wind is None else lay.wind.check(wind)
        self.kinds = fm.suite.kinds
        self.sigma = np.sqrt(fm.measurement_variance(self.kinds))
        self.angle = fm.angle_mask(self.kinds)
        self.codegen = CodegenOptions.of(codegen)
        self.method, self.max_iter = method, max_iter
        self.tol, self.tol_step = float(tol), float(tol_step)
        self._build(ipopt or {})
        self._warm: np.ndarray | None = None

    def _build(self, extra: dict) -> None:
        fm, N = self.fm, self.N
        n, nu, m = fm.n, fm.model.nu, self.sigma.size
        xs_, us_, ws_ = fm.symbols()
        nxt = fm.step_expression(xs_, us_, ws_, self.h, self.max_step)
        step = ca.Function("mhe_step", [xs_, us_, ws_], [nxt, ca.jacobian(nxt, xs_)])
        step_only = ca.Function("mhe_step_x", [xs_, us_, ws_], [nxt])
        hy = fm.measurement_expression(self.kinds, xs_, us_, ws_)
        h = ca.Function("mhe_h", [xs_, us_, ws_], [hy, ca.jacobian(hy, xs_)])
        h_only = ca.Function("mhe_h_y", [xs_, us_, ws_], [hy])
        z = ca.MX.sym("z", n)
        prior = ca.MX.sym("prior", n)
        L = ca.MX.sym("L", n, n)
        Y = ca.MX.sym("Y", m, N + 1)
        M = ca.MX.sym("M", m, N + 1)
        U = ca.MX.sym("U", nu, N)
        wind = ca.DM(self.wind)
        scale = ca.DM(1.0 / self.sigma)

        def residual(e, k):
            e = ca.vertcat(
                *(ca.atan2(ca.sin(e[i]), ca.cos(e[i])) if self.angle[i] else e[i] for i in range(m))
            )
            return M[:, k] * scale * e

        # the residual alone (what the line search evaluates) ...
        x_k, res_light, nodes = z, [L @ (z - prior)], [z]
        for k in range(N + 1):
            res_light.append(residual(Y[:, k] - h_only(x_k, U[:, min(k, N - 1)], wind), k))
            if k < N:
                x_k = step_only(x_k, U[:, k], wind)
                nodes.append(x_k)
        # ... and with its Jacobian: the nodes' sensitivities to z by the chain rule (exact: each
        # step's Jacobian by AD, multiplied along the window)
        xs, sens = [z], [ca.MX.eye(n)]
        for k in range(N):
            x_next, Phi = step(xs[-1], U[:, k], wind)
            xs.append(x_next)
            sens.append(Phi @ sens[-1])
        res, jac = [L @ (z - prior)], [L]
        for k in range(N + 1):
            hk, Hk = h(xs[k], U[:, min(k, N - 1)], wind)
            res.append(residual(Y[:, k] - hk, k))
            jac.append(-ca.diag(M[:, k] * scale) @ Hk @ sens[k])
        r = ca.vertcat(*res)
        p = ca.vertcat(prior, ca.vec(L), ca.vec(Y), ca.vec(M), ca.vec(U))
        Jr = ca.vertcat(*jac)
        r_light = ca.vertcat(*res_light)
        # at z: the residual and its Jacobian, the next node's state and sensitivity (the next
        # prior), the last node's (the estimate)
        outs = [r, Jr, xs[1], sens[1], xs[-1], sens[-1]]
        self._eval = NumericFunction(compiled(ca.Function("mhe_eval", [z, p], outs), self.codegen))
        self._shapes = [o.shape for o in outs]
        # the residual with the next and the last node's states, without derivatives
        self._residual = NumericFunction(
            compiled(
                ca.Function("mhe_residual", [z, p], [r_light, nodes[1], nodes[-1]]), self.codegen
            )
        )
        self.solver = None
        if self.method == "ipopt":
            self.solver = self._ipopt(z, p, r, Jr, r_light, extra)

    def _ipopt(self, z, p, r, Jr, r_light, extra: dict) -> ca.Function:
        opts = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.tol": 1e-4,
            "ipopt.acceptable_tol": 1e-2,
            "ipopt.acceptable_iter": 2,
            "ipopt.max_iter": 100,
        }
        opts.update({k if k.startswith("ipopt.") else f"ipopt.{k}": v for k, v in extra.items()})
        # Gauss-Newton Hessian J^T J of the least squares (positive semi-definite, no second
        # derivatives of the model through the window)
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", 0)
        opts["hess_lag"] = ca.Function(
            "mhe_gauss_newton",
            [z, p, lam_f, lam_g],
            [ca.triu(lam_f * (Jr.T @ Jr))],
            ["x", "p", "lam_f", "lam_g"],
            ["triu_hess_gamma_x_x"],
        )
        fval = 0.5 * ca.dot(r, r)
        opts["grad_f"] = ca.Function(
            "mhe_grad_f", [z, p], [fval, Jr.T @ r], ["x", "p"], ["f", "grad_f_x"]
        )
        nlp = {"x": z, "p": p, "f": 0.5 * ca.dot(r_light, r_light)}
        return compiled_nlpsol("mhe", "ipopt", nlp, opts, self.codegen)

    def _gauss_newton(self, z: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, tuple, str, int]:
        """Gauss–Newton from ``z``: the solution, the evaluation there (residual, Jacobian, the
        next and the last node's states and sensitivities), the status and the steps taken."""
        out = self._evaluate(z, p)
        for it in range(self.max_iter + 1):
            r, J = out[0].ravel(), out[1]
            g = J.T @ r
            dz = -np.linalg.solve(J.T @ J, g)
            decrement = -float(g @ dz)
            if not np.isfinite(decrement):
                raise SolverError("mhe: Gauss-Newton step is not finite")
            if decrement < self.tol:
                return z, out, "converged", it
            if it == self.max_iter:
                break
            cost, t = 0.5 * float(r @ r), 1.0
            while True:  # backtracking (Armijo) on the cost, the residual alone
                light = [v.copy() for v in self._residual(z + t * dz, p)]
                res = light[0]
                if 0.5 * float(res @ res) <= cost - 1e-4 * t * decrement:
                    break
                t *= 0.5
                if t < 1e-8:
                    raise SolverError("mhe: Gauss-Newton line search failed (no decrease)")
            z = z + t * dz
            if t == 1.0 and decrement < self.tol_step:
                # a full step from this close to the solution: accepted, its states from the
                # residual's evaluation, the Jacobian and sensitivities (the covariance) from
                # the step's start
                return z, (res, J, light[1], out[3], light[2], out[5]), "converged", it + 1
            out = self._evaluate(z, p)
        raise SolverError(
            f"mhe: Gauss-Newton did not converge in {self.max_iter} steps "
            f"(Newton decrement {decrement:.3g} > tol {self.tol:g})"
        )

    def _evaluate(self, z, p) -> tuple:
        """``(r, J, x_1, S_1, x_N, S_N)`` at ``z`` (arrays of their own)."""
        outs = self._eval(z, p)
        return tuple(v.reshape(shape, order="F").copy() for v, shape in zip(outs, self._shapes))

    def solve(self, prior, prior_cov, Y, M, U) -> dict:
        """Solve one window.

        Parameters
        ----------
        prior, prior_cov : array_like
            Arrival prior: mean (``n``) and covariance (``n x n``) of the window's first state.
        Y, M : array_like
            ``(channels, N + 1)`` samples at the nodes and their 0/1 mask.
        U : array_like
            ``(nu, N)`` controls over the intervals.

        Returns
        -------
        dict
            ``start`` (the window's first state), ``end`` (its last), ``end_cov``, ``next``
            and ``next_cov`` (the state one node in and its covariance, the next prior), ``status``,
            ``iterations``.
        """
        prior_cov = np.asarray(prior_cov, dtype=float)
        L = np.linalg.cholesky(np.linalg.inv(prior_cov)).T
        Y = np.where(np.asarray(M) > 0, np.nan_to_num(np.asarray(Y, dtype=float)), 0.0)
        p = np.concatenate(
            [
                np.asarray(prior, float),
                L.ravel("F"),
                Y.ravel("F"),
                np.asarray(M, float).ravel("F"),
                np.asarray(U, float).ravel("F"),
            ]
        )
        x0 = np.asarray(prior, float) if self._warm is None else self._warm
        if self.solver is None:
            z, out, status, iterations = self._gauss_newton(x0, p)
        else:
            sol = self.solver(x0=x0, p=p)
            st = self.solver.stats()
            if not st["success"]:
                raise SolverError(f"mhe: Ipopt failed ({st['return_status']})")
            z = np.asarray(sol["x"]).ravel()
            out, status, iterations = self._evaluate(z, p), st["return_status"], st["iter_count"]
        _, Jr, x1, J1, xe, Je = out
        C = np.linalg.inv(Jr.T @ Jr)
        Q = self.fm.process_covariance(self.h)
        return {
            "start": z,
            "end": xe.ravel(),
            "end_cov": Je @ C @ Je.T + Q * self.N,
            "next": x1.ravel(),
            "next_cov": J1 @ C @ J1.T + Q,
            "status": status,
            "iterations": int(iterations),
        }

    def run(self, meas: Measurements, mean0, cov0) -> FilterResult:
        """Run over ``meas`` from the arrival prior mean ``mean0`` and covariance ``cov0`` at
        ``meas.t[0]``: one solve
        per node once the first window is full; the estimate is each window's last state.
        A failed solve or a covariance that is not positive definite stops the run, labelled
        partial."""
        fm, N, e = self.fm, self.N, self.every
        nodes = np.arange(0, meas.t.size, e)
        if nodes.size < N + 1:
            raise InputError(
                f"measurements: {meas.t[-1] - meas.t[0]:g} s are shorter than the window "
                f"({N * self.h:g} s)"
            )
        Yall = np.vstack([meas.values[k][nodes].T for k in self.kinds])
        Mall = np.isfinite(Yall).astype(float)
        Uall = meas.controls[nodes].T
        truth = fm.truth(meas) if meas.truth is not None else None
        prior, cov = np.asarray(mean0, float), np.asarray(cov0, float)
        out_t, means, stds, nees = [], [], [], []
        partial, message = False, ""
        self._warm = None
        for j in range(N, nodes.size):
            sl = slice(j - N, j + 1)
            try:
                sol = self.solve(prior, cov, Yall[:, sl], Mall[:, sl], Uall[:, j - N : j])
            except (SolverError, np.linalg.LinAlgError) as exc:
                partial, message = True, f"mhe: {exc} at t = {meas.t[nodes[j]]:g} s (partial)"
                break
            prior, cov = sol["next"], 0.5 * (sol["next_cov"] + sol["next_cov"].T)
            self._warm = sol["next"]
            end_cov = 0.5 * (sol["end_cov"] + sol["end_cov"].T)
            problem = _problem(sol["end"], end_cov) or _problem(prior, cov)
            if problem:
                partial = True
                message = f"mhe: {problem} at t = {meas.t[nodes[j]]:g} s; stopped (partial)"
                break
            out_t.append(meas.t[nodes[j]])
            means.append(sol["end"])
            stds.append(np.sqrt(np.diag(end_cov)))
            if truth is not None:
                err = sol["end"] - truth[nodes[j]]
                nees.append(float(err @ np.linalg.solve(end_cov, err)))
        k = len(out_t)
        return FilterResult(
            np.asarray(out_t),
            fm.names,
            np.asarray(means).reshape(k, fm.n),
            np.asarray(stds).reshape(k, fm.n),
            np.full(k, np.nan),
            np.zeros(k, dtype=int),
            np.asarray(nees) if truth is not None else None,
            "mhe",
            partial,
            message,
            cov,
        )
