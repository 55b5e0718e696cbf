"""``identify``: fit the free parameters to flight logs and say how well the data determines them.

The result holds the estimates with their standard deviations, covariance and correlations
(:mod:`airship_casadi.identify.uncertainty`), the identifiability report, the fitted initial
states, the residuals per log and channel, and the fitted
:class:`~airship_casadi.params.AirshipParams`.
A fit the solver does not finish raises :class:`~airship_casadi.errors.SolverError` with its status;
with ``allow_partial=True`` the result is returned instead, ``converged = False``, and its
parameters are labelled as not converged wherever they are written.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..params import AirshipParams
from ..settings import CodegenLike
from .log import FlightLog
from .parameters import with_values
from .problem import SOLVERS, OutputErrorProblem, _solver_error
from .uncertainty import (
    Identifiability,
    Profile,
    covariance,
    fisher_information,
    identifiability,
    profile,
)

__all__ = ["identify", "IdentificationResult", "NOISE_MODES"]

#: How the residual variance is taken: from the logged sensor noise, or from the residuals.
NOISE_MODES = ("known", "estimated")
_Z95 = 1.959963984540054


@dataclass
class IdentificationResult:
    """The outcome of :func:`identify`.

    Parameters
    ----------
    names : tuple of str
        The free parameters.
    start, estimate, std : numpy.ndarray
        Start values, estimates and standard deviations (their units).
    cov, corr : numpy.ndarray
        Covariance and correlation matrices of the estimates.
    information : numpy.ndarray
        Fisher information of the estimates (their units, initial states eliminated, divided by
        ``sigma2``): the inverse of ``cov`` where the data determines the parameters.
    units : tuple of str
        The parameters' units.
    sigma2 : float
        Residual variance used for the covariance (1: the logged noise taken as known).
    status : str
        The solver's status (:data:`~airship_casadi.identify.gauss_newton.STATUSES`; Ipopt's
        mapped to them by :data:`~airship_casadi.identify.ipopt.STATUS`).
    converged : bool
        Whether the solver converged.
    cost : float
        ``½ Σ r²`` at the end (weighted residuals).
    n_residuals : int
        Number of residuals.
    iterations : int
        Solver iterations.
    seconds : float
        Solve time (s, problem build excluded).
    params : AirshipParams
        The airship with the estimates in it.
    initial_states : list of dict
        Fitted state at the start of each log, by name.
    rms : list of dict
        Root-mean-square weighted residual of each channel of each log (≈ 1: within the noise).
    identifiability : Identifiability
        What the data determines.
    problem : OutputErrorProblem
        The problem solved (for profiles and replays).
    w : numpy.ndarray
        The final decision vector.
    solver : str
        The solver used (:data:`~airship_casadi.identify.problem.SOLVERS`); profiles re-fit with
        it.
    """

    names: tuple[str, ...]
    start: np.ndarray
    estimate: np.ndarray
    std: np.ndarray
    cov: np.ndarray
    corr: np.ndarray
    information: np.ndarray
    units: tuple[str, ...]
    sigma2: float
    status: str
    converged: bool
    cost: float
    n_residuals: int
    iterations: int
    seconds: float
    params: AirshipParams
    initial_states: list[dict]
    rms: list[dict]
    identifiability: Identifiability
    problem: OutputErrorProblem = field(repr=False)
    w: np.ndarray = field(repr=False)
    solver: str = "gauss-newton"

    def value(self, name: str) -> float:
        """The estimate of ``name``."""
        return float(self.estimate[self._index(name)])

    def _index(self, name: str) -> int:
        if name not in self.names:
            raise InputError(f"no free parameter {name!r}; free are {list(self.names)}")
        return self.names.index(name)

    def interval(self, name: str) -> tuple[float, float]:
        """The 95% confidence interval ``estimate ± 1.96 σ`` of ``name`` (its unit)."""
        i = self._index(name)
        return (
            float(self.estimate[i] - _Z95 * self.std[i]),
            float(self.estimate[i] + _Z95 * self.std[i]),
        )

    def profile(self, name: str, points: int = 9, span: float = 3.0) -> Profile:
        """The profile likelihood of ``name`` (:func:`~airship_casadi.identify.uncertainty.profile`;
        ``points`` values over ``span`` standard deviations either side)."""
        i = self._index(name)
        return profile(
            self.problem,
            self.w,
            self.cost,
            name,
            float(self.std[i]),
            self.sigma2,
            points,
            span,
            self.solver,
        )

    def table(self) -> str:
        """The estimates as a Markdown table: start, estimate ± σ, 95% interval, unit."""
        label = "" if self.converged else f" — NOT CONVERGED ({self.status}): partial result"
        lines = [
            f"Estimates ({self.n_residuals} residuals, cost {self.cost:.6g}, "
            f"{self.iterations} iterations, {self.status}){label}",
            "",
            "| parameter | start | estimate | σ | 95% interval | unit |",
            "|---|---|---|---|---|---|",
        ]
        for i, n in enumerate(self.names):
            lo, hi = self.interval(n)
            lines.append(
                f"| {n} | {self.start[i]:.6g} | {self.estimate[i]:.6g} | {self.std[i]:.3g} | "
                f"[{lo:.6g}, {hi:.6g}] | {self.units[i]} |"
            )
        return "\n".join(lines) + "\n"


def identify(
    logs: Sequence[FlightLog],
    params: AirshipParams,
    free: Sequence[str],
    *,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    fixed_initial: Sequence[str] | str | None = None,
    noise: str = "known",
    interval: float = 5.0,
    substeps: int = 1,
    rel_tol: float = 0.1,
    options: Mapping | None = None,
    allow_partial: bool = False,
    model_options: Mapping | None = None,
    codegen: CodegenLike = False,
    solver: str = "gauss-newton",
) -> IdentificationResult:
    """Fit the parameters ``free`` of ``params`` to the flight ``logs`` (output error, multiple
    shooting, constrained Gauss–Newton or Ipopt; ``docs/identification.md``).

    Parameters
    ----------
    logs : sequence of FlightLog
        One or several flights.
    params : AirshipParams
        The airship; the free parameters start from its values.
    free : sequence of str
        Parameter names (:mod:`airship_casadi.identify.parameters`).
    bounds : mapping, optional
        ``{name: (lower, upper)}`` (their units).
    fixed_initial : sequence of str or "all", optional
        Initial states held at the logs' ``meta["initial_state"]`` (default the masses and the
        states a log does not measure;
        :class:`~airship_casadi.identify.problem.OutputErrorProblem`).
    noise : str
        ``"known"``: the logged noise levels are the truth (σ² = 1); ``"estimated"``: σ² from
        the residuals.
    interval : float
        Shooting interval (s).
    substeps : int
        RK4 steps per sample.
    rel_tol : float
        Relative standard deviation above which the report calls a direction undetermined.
    options : mapping, optional
        Solver options (:data:`~airship_casadi.identify.gauss_newton.DEFAULTS`; for Ipopt any
        Ipopt option, :data:`~airship_casadi.identify.ipopt.DEFAULTS`).
    allow_partial : bool
        Return an unconverged fit (``converged = False``) instead of raising.
    model_options : mapping, optional
        :class:`~airship_casadi.model.AirshipModel` switches.
    codegen : CodegenOptions, bool or "auto"
        Compile the model's sample step and its sensitivities to C
        (:mod:`airship_casadi.codegen`; about 2 s once per airship and free-parameter set).
    solver : str
        ``"gauss-newton"`` (default, the faster: ``docs/identification.md``) or ``"ipopt"``
        (:mod:`~airship_casadi.identify.ipopt`: Ipopt with the Gauss–Newton Hessian from the same
        sensitivities; the same optimum).

    Returns
    -------
    IdentificationResult

    Raises
    ------
    InputError
        Bad logs, names or options
        (:class:`~airship_casadi.identify.problem.OutputErrorProblem`).
    SolverError
        The solver did not converge (its status in ``status``), unless ``allow_partial``.

    Examples
    --------
    >>> import numpy as np
    >>> from airship_casadi import AirshipModel, AirshipParams, simulate
    >>> from airship_casadi.identify import log_from_trajectory, with_values
    >>> truth = AirshipParams.as500()
    >>> model = AirshipModel(truth)
    >>> x0 = model.hover_state()
    >>> x0[model.index("u")] = 20.0
    >>> t = np.arange(0.0, 20.05, 0.1)
    >>> log = log_from_trajectory(simulate(model, x0, t, {"T_main": 20.0}), model, seed=0)
    >>> fit = identify([log], with_values(truth, {"CX1": -0.1}), ["CX1"])
    >>> fit.converged, bool(abs(fit.value("CX1") - truth.aero.CX1) < 3 * fit.std[0])
    (True, True)
    """
    if noise not in NOISE_MODES:
        raise InputError(f"noise must be one of {list(NOISE_MODES)}, got {noise!r}")
    if solver not in SOLVERS:
        raise InputError(f"solver must be one of {list(SOLVERS)}, got {solver!r}")
    problem = OutputErrorProblem(
        params, logs, free, bounds, fixed_initial, interval, substeps, model_options, codegen
    )
    sol = problem.solve(options=options, solver=solver)
    if not sol["success"] and not allow_partial:
        raise _solver_error(sol, solver)
    return _result(problem, sol, noise, rel_tol, solver)


def _result(problem: OutputErrorProblem, sol: dict, noise: str, rel_tol: float, solver: str):
    w = sol["w"]
    Fth, n_ind = fisher_information(problem, w, sol["linearization"])
    n_res = problem.n_residuals
    sigma2 = 1.0 if noise == "known" else 2.0 * sol["cost"] / max(n_res - n_ind, 1)
    cov = covariance(Fth, sigma2, problem.scale)
    std = np.sqrt(np.diag(cov))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(std, std)
    estimate = problem.values(w)
    values = dict(zip(problem.names, estimate))
    lay = problem.model.layout.state
    initial, rms = [], []
    for f, fl in enumerate(problem.flights):
        initial.append(dict(zip(lay.names, problem.node_states(w, f)[:, 0])))
        r = problem.weighted_residuals(w, f)
        rms.append({c: float(np.sqrt(np.mean(r[i] ** 2))) for i, c in enumerate(fl.channels)})
    return IdentificationResult(
        names=problem.names,
        start=problem.start,
        estimate=estimate,
        std=std,
        cov=cov,
        corr=corr,
        information=Fth / (sigma2 * np.outer(problem.scale, problem.scale)),
        units=tuple(p.unit for p in problem.free),
        sigma2=float(sigma2),
        status=sol["status"],
        converged=bool(sol["success"]),
        cost=sol["cost"],
        n_residuals=n_res,
        iterations=sol["iterations"],
        seconds=sol["seconds"],
        params=with_values(problem.params, values),
        initial_states=initial,
        rms=rms,
        identifiability=identifiability(problem.names, Fth, rel_tol),
        problem=problem,
        w=w,
        solver=solver,
    )
