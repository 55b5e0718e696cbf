"""Uncertainty and identifiability of a fit: covariance from the Gauss–Newton Jacobian,
correlations, the rank and condition of the sensitivity matrix, and profile likelihoods.

At the optimum the continuity constraints hold, so every node state is a function of the
independent variables ``z = (θ, the estimated initial states of each flight)``: with the
constraint Jacobian ``G = [G_ind, G_dep]`` (``G_dep`` square, one block row per node),
``dw/dz = Z = [I; −G_dep⁻¹ G_ind]``. The sensitivity of the weighted residuals to ``z`` is
``S = J Z`` and the Fisher information ``F = Sᵀ S = Zᵀ (JᵀJ) Z`` (per unit residual variance;
``JᵀJ`` assembled from each shooting interval's block). The initial states are nuisance
parameters: the information on ``θ`` is the Schur complement
``F_θ = F_θθ − F_θx F_xx⁻¹ F_xθ`` and the covariance ``Σ_θ = σ² F_θ⁻¹``, with ``σ² = 1`` when
the logged noise levels are taken as known (the residuals are already divided by them) or
``σ² = 2 cost / (n_residuals − n_z)`` when estimated.

Identifiability is read from ``F_θ`` in relative units (each parameter divided by the magnitude of
its start value, a bias by its channel's noise standard deviation): its eigenvalues are the
squared singular values of the noise-weighted sensitivity matrix. The report gives the numerical
rank, the condition number, and every direction whose relative standard deviation ``1/√λ``
exceeds ``rel_tol`` — the combinations of parameters the data does not determine — with the
parameters that make it up.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from ..errors import InputError
from .gauss_newton import Linearization
from .problem import OutputErrorProblem

__all__ = [
    "fisher_information",
    "Identifiability",
    "identifiability",
    "covariance",
    "Profile",
    "profile",
    "CHI2_95",
]

#: The 95% quantile of the chi-square distribution with one degree of freedom.
CHI2_95 = 3.841458820694124


def _independent(problem: OutputErrorProblem) -> tuple[np.ndarray, list[str]]:
    """Indices of the independent decision variables and their names."""
    idx, names = list(range(problem.n_free)), list(problem.names)
    lay = problem.model.layout.state
    for fl in problem.flights:
        for name in lay.names:
            if name not in fl.fixed:
                idx.append(fl.var.start + lay.index(name))
                names.append(f"{fl.log.name}:{name}(t0)")
    return np.array(idx), names


def fisher_information(
    problem: OutputErrorProblem, w: np.ndarray, linearization: Linearization | None = None
) -> tuple[np.ndarray, int]:
    """The Fisher information ``F_θ`` of the free parameters (scaled by :attr:`problem.scale`,
    initial states eliminated) at the decision vector ``w``, per unit residual variance, and the
    number of independent variables.

    Parameters
    ----------
    problem : OutputErrorProblem
        The problem.
    w : numpy.ndarray
        A decision vector (the optimum, or a simulated truth for experiment design).
    linearization : Linearization, optional
        The problem already linearized at ``w`` (the solver's last one), else computed.
    """
    lin = problem.linearize(w) if linearization is None else linearization
    H, G = lin.H, lin.G
    ind, _ = _independent(problem)
    # held initial states are neither independent nor dependent: constant (zero rows of Z)
    held = [
        fl.var.start + problem.model.layout.state.index(n)
        for fl in problem.flights
        for n in fl.fixed
    ]
    dep = np.setdiff1d(np.arange(problem.n_free, problem.w.numel()), np.r_[ind, held])
    Z = np.zeros((problem.w.numel(), ind.size))
    Z[ind, np.arange(ind.size)] = 1.0
    Z[dep] = -spla.splu(sps.csc_matrix(G[:, dep])).solve(G[:, ind].toarray())
    F = Z.T @ (H @ Z)
    n = problem.n_free
    Fxx = F[n:, n:]
    # an initial state no channel sees has no information: pseudo-inverse
    Fth = F[:n, :n] - F[:n, n:] @ np.linalg.pinv(Fxx, hermitian=True) @ F[n:, :n]
    return 0.5 * (Fth + Fth.T), ind.size


def covariance(Fth: np.ndarray, sigma2: float, scale: np.ndarray) -> np.ndarray:
    """The covariance of the parameters (their units) from the scaled information ``Fth`` and the
    residual variance ``sigma2``: ``σ² D F⁺ D`` (pseudo-inverse below ``1e-14`` of the largest
    eigenvalue; a direction without information makes the variances of the parameters with a
    component above 0.05 in it infinite).

    Parameters
    ----------
    Fth : numpy.ndarray
        Scaled Fisher information (:func:`fisher_information`).
    sigma2 : float
        Residual variance (1 for known noise).
    scale : numpy.ndarray
        The parameters' scales.
    """
    lam, V = np.linalg.eigh(Fth)
    keep = lam > 1e-14 * max(lam.max(), 1e-300)  # below: round-off of the information
    C = (V[:, keep] / lam[keep]) @ V[:, keep].T
    C = sigma2 * C * np.outer(scale, scale)
    for v in V[:, ~keep].T:  # no information along v: the parameters in it are undetermined
        big = np.abs(v) > 0.05
        C[np.ix_(big, big)] = np.inf
    return C


@dataclass(frozen=True)
class Identifiability:
    """What the data determines, from the noise-weighted sensitivity matrix (relative units).

    Parameters
    ----------
    names : tuple of str
        The free parameters.
    singular_values : numpy.ndarray
        Singular values of the sensitivity matrix, largest first (1 per relative unit).
    rank : int
        Numerical rank (singular values above ``1e-8`` of the largest).
    condition : float
        Largest over smallest singular value (``inf`` if rank-deficient).
    poorly_determined : tuple of (float, dict)
        Each direction whose relative standard deviation exceeds ``rel_tol``: that deviation and
        the parameters in it (name -> component, components of magnitude >= 0.2).
    rel_tol : float
        The threshold used.
    """

    names: tuple[str, ...]
    singular_values: np.ndarray
    rank: int
    condition: float
    poorly_determined: tuple[tuple[float, dict], ...]
    rel_tol: float

    @property
    def identifiable(self) -> tuple[str, ...]:
        """The parameters in no poorly determined direction."""
        bad = {n for _, d in self.poorly_determined for n in d}
        return tuple(n for n in self.names if n not in bad)

    def report(self) -> str:
        """The report as Markdown text."""
        lines = [
            "# Identifiability",
            "",
            f"- parameters: {len(self.names)}; numerical rank {self.rank}; condition number "
            f"{self.condition:.3g} (noise-weighted sensitivities, relative units)",
            f"- singular values: {', '.join(f'{s:.3g}' for s in self.singular_values)}",
        ]
        if not self.poorly_determined:
            lines.append(
                f"- every direction is determined to better than {self.rel_tol:.0%} (relative "
                "standard deviation)"
            )
        else:
            lines.append(
                f"- directions the data does not determine (relative std > {self.rel_tol:.0%}):"
            )
            for std, comp in self.poorly_determined:
                terms = " ".join(f"{c:+.2f}·{n}" for n, c in comp.items())
                lines.append(f"  - relative std {std:.3g}: {terms}")
        lines.append(f"- determined: {', '.join(self.identifiable) or 'none'}")
        return "\n".join(lines) + "\n"


def identifiability(names: Sequence[str], Fth: np.ndarray, rel_tol: float = 0.1) -> Identifiability:
    """The :class:`Identifiability` of the parameters ``names`` from their scaled information
    ``Fth`` (:func:`fisher_information`).

    Parameters
    ----------
    names : sequence of str
        The free parameters.
    Fth : numpy.ndarray
        Their Fisher information in relative units.
    rel_tol : float
        Relative standard deviation (> 0) above which a direction is reported as not determined.
    """
    if not rel_tol > 0:
        raise InputError(f"rel_tol must be > 0, got {rel_tol}")
    lam, V = np.linalg.eigh(Fth)
    lam = np.clip(lam, 0.0, None)
    order = np.argsort(lam)[::-1]
    lam, V = lam[order], V[:, order]
    sv = np.sqrt(lam)
    rank = int(np.sum(sv > 1e-8 * sv[0])) if sv[0] > 0 else 0
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else np.inf
    poor = []
    for s, v in zip(sv[::-1], V[:, ::-1].T):
        std = 1.0 / s if s > 0 else np.inf
        if std <= rel_tol:
            break
        comp = {n: float(c) for n, c in zip(names, v) if abs(c) >= 0.2}
        poor.append((float(std), dict(sorted(comp.items(), key=lambda kv: -abs(kv[1])))))
    return Identifiability(tuple(names), sv, rank, cond, tuple(poor), float(rel_tol))


@dataclass(frozen=True)
class Profile:
    """The profile likelihood of one parameter.

    Parameters
    ----------
    name : str
        The parameter.
    values : numpy.ndarray
        The values it was held at (its unit).
    delta_chi2 : numpy.ndarray
        ``2 (cost − cost at the optimum) / σ²`` at each (the others re-fitted).
    interval : (float, float)
        Where ``delta_chi2`` crosses :data:`CHI2_95` on either side (linear interpolation);
        ``nan`` on a side the grid does not reach.
    statuses : tuple of str
        The solver's status at each value.
    """

    name: str
    values: np.ndarray
    delta_chi2: np.ndarray
    interval: tuple[float, float]
    statuses: tuple[str, ...]


def _crossing(x: np.ndarray, d: np.ndarray, centre: int, step: int) -> float:
    i = centre
    while 0 <= i + step < x.size:
        j = i + step
        if d[j] >= CHI2_95 > d[i]:
            return float(x[i] + (CHI2_95 - d[i]) * (x[j] - x[i]) / (d[j] - d[i]))
        i = j
    return float("nan")


def profile(
    problem: OutputErrorProblem,
    w_opt: np.ndarray,
    cost_opt: float,
    name: str,
    std: float,
    sigma2: float = 1.0,
    points: int = 9,
    span: float = 3.0,
    solver: str = "gauss-newton",
) -> Profile:
    """The profile likelihood of the free parameter ``name`` around the optimum.

    The parameter is held at ``points`` values evenly over ``estimate ± span·std`` and the others
    (and the initial states) re-fitted from the optimum each time.

    Parameters
    ----------
    problem : OutputErrorProblem
        The problem that was solved.
    w_opt : numpy.ndarray
        The optimal decision vector.
    cost_opt : float
        The cost there.
    name : str
        A free parameter.
    std : float
        Its standard deviation (sets the grid; > 0, finite).
    sigma2 : float
        The residual variance used (1 for known noise).
    points : int
        Number of values (odd, >= 3).
    span : float
        Half-width of the grid in standard deviations (> 0).
    solver : str
        The solver of the re-fits (:data:`~airship_casadi.identify.problem.SOLVERS`).
    """
    if name not in problem.names:
        raise InputError(f"no free parameter {name!r} to profile; free are {list(problem.names)}")
    if not (np.isfinite(std) and std > 0):
        raise InputError(f"cannot profile {name!r}: its standard deviation is {std}")
    if points < 3 or points % 2 == 0:
        raise InputError(f"points must be odd and >= 3, got {points}")
    j = problem.names.index(name)
    centre = problem.values(w_opt)[j]
    values = centre + std * np.linspace(-span, span, points)
    d, statuses = np.zeros(points), []
    for k, v in enumerate(values):
        if k == points // 2:
            statuses.append("optimum")
            continue
        sol = problem.solve(start=w_opt, fix={name: v}, solver=solver)
        d[k] = 2.0 * (sol["cost"] - cost_opt) / sigma2
        statuses.append(sol["status"])
    mid = points // 2
    lo, hi = _crossing(values, d, mid, -1), _crossing(values, d, mid, 1)
    return Profile(name, values, d, (lo, hi), tuple(statuses))
