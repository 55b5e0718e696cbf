"""Direct collocation: polynomials on sub-intervals of each control interval.

:class:`Collocation` (the transcription) splits each control interval of length ``dt`` into
``subintervals`` equal parts and represents the state on each by the polynomial of degree
``degree`` through its start and ``degree`` collocation points, whose states are NLP variables.
The dynamics hold at the collocation points (``h x'(t_j) = h f(x_j, u, wind(t_j))``, h the
sub-interval length), and the polynomial's end value starts the next sub-interval, or, after the
last, must equal the next node state.

Schemes: ``"radau"`` (Radau IIA: the last point is the sub-interval's end; order 2d-1, L-stable,
so the AS500's fast heave mode, -2.27 1/s, needs no small steps) and ``"legendre"``
(Gauss–Legendre: interior points; order 2d, A-stable but not L-stable). Implicit, so a step of
50 s is stable; its accuracy is limited by the 30 s pendulum oscillation of the AS500, which a
control step excites (see docs/ocp.md for the measured node errors).

All sub-intervals of one control interval are one SX Function, mapped over the N intervals; a
calm preview and a fixed interval length are constants in it.

Defect correction (``refine``): the polynomial's end state differs from the true flow by a small
error that a plan riding a band turns into a band violation when replayed. With ``refine`` > 0
the solver integrates every interval of the plan from its node with the shooting integrator
(``integrator``, RK4 steps <= 1 s by default), adds the difference to the continuity constraint
as a parameter and re-solves warm, until the difference stops changing: the plan's nodes are then
a trajectory of the shooting integrator, as a multiple-shooting plan's are, while every Ipopt
iteration still costs a collocation iteration. The correction needs Radau: Gauss–Legendre is not
L-stable, so on long intervals its polynomial keeps the fast heave mode undamped (its stability
function tends to 1 in magnitude, not 0), its derivatives then differ from the true flow's in
that mode by order one, and the rounds do not converge (measured on the cruise: 379 iterations,
no convergence).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import InputError
from ..settings import IntegratorLike
from .multiple_shooting import MultipleShooting
from .terms import quantity_unit
from .transcription import Intervals, Transcription

__all__ = ["SCHEMES", "Collocation", "collocation_coefficients"]

#: Collocation schemes (``casadi.collocation_points``).
SCHEMES: tuple[str, ...] = ("radau", "legendre")
_MAX_DEGREE = 9


def collocation_coefficients(degree: int, scheme: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points and coefficients of the collocation polynomial on [0, 1].

    Parameters
    ----------
    degree : int
        Number of collocation points d (the polynomial's degree).
    scheme : str
        ``"radau"`` or ``"legendre"``.

    Returns
    -------
    tau : numpy.ndarray (d+1,)
        0 followed by the collocation points.
    C : numpy.ndarray (d+1, d+1)
        ``C[r, j]``: the derivative at ``tau[j]`` of the Lagrange basis polynomial of
        ``tau[r]``, so ``x'(tau_j) = sum_r C[r, j] x_r`` (per unit length).
    D : numpy.ndarray (d+1,)
        ``D[r]``: the basis polynomial of ``tau[r]`` at 1, so ``x(1) = sum_r D[r] x_r``.

    Examples
    --------
    >>> tau, C, D = collocation_coefficients(1, "radau")  # implicit Euler
    >>> tau.tolist(), D.tolist()
    ([0.0, 1.0], [0.0, 1.0])
    """
    tau = np.append(0.0, ca.collocation_points(int(degree), scheme))
    n = tau.size
    C, D = np.zeros((n, n)), np.zeros(n)
    for r in range(n):
        basis = np.poly1d([1.0])
        for s in range(n):
            if s != r:
                basis *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
        D[r] = basis(1.0)
        C[r] = np.polyder(basis)(tau)
    return tau, C, D


@dataclass(frozen=True)
class Collocation(Transcription):
    """Direct collocation on ``subintervals`` equal parts of each control interval (module doc).

    Parameters
    ----------
    degree : int
        Collocation points per sub-interval (1 … 9).
    scheme : str
        ``"radau"`` (Radau IIA) or ``"legendre"`` (Gauss–Legendre), see :data:`SCHEMES`.
    subintervals : int
        Sub-intervals per control interval (>= 1); the controls stay constant over them.
    refine : int
        Most rounds of defect correction against ``integrator`` (0: none; see the module doc);
        Radau only.
    integrator : IntegratorOptions, mapping or None
        The reference of the correction, as for
        :class:`~airship_casadi.ocp.multiple_shooting.MultipleShooting` (default RK4, steps
        <= 1 s).

    Examples
    --------
    >>> Collocation(degree=2, subintervals=3).describe()
    'collocation, Radau IIA degree 2, 3 sub-intervals per control interval'
    """

    degree: int = 3
    scheme: str = "radau"
    subintervals: int = 1
    refine: int = 0
    integrator: IntegratorLike = None
    name = "collocation"

    def __post_init__(self) -> None:
        if self.scheme not in SCHEMES:
            raise InputError(f"scheme must be one of {list(SCHEMES)}, got {self.scheme!r}")
        for field, low, top in (
            ("degree", 1, _MAX_DEGREE),
            ("subintervals", 1, None),
            ("refine", 0, None),
        ):
            v = getattr(self, field)
            if isinstance(v, bool) or int(v) != v or v < low or (top is not None and v > top):
                upper = f" and <= {top}" if top else ""
                raise InputError(f"{field} must be an integer >= {low}{upper}, got {v!r}")
            object.__setattr__(self, field, int(v))
        if self.refine and self.scheme != "radau":
            raise InputError(
                "refine needs the L-stable scheme 'radau': Gauss-Legendre does not damp the fast "
                "modes on long intervals, so its derivatives cannot carry the correction"
            )
        object.__setattr__(self, "integrator", MultipleShooting(self.integrator).integrator)

    def describe(self) -> str:
        """One line naming the scheme, degree and sub-intervals."""
        scheme = "Radau IIA" if self.scheme == "radau" else "Gauss-Legendre"
        parts = "sub-interval" if self.subintervals == 1 else "sub-intervals"
        text = (
            f"collocation, {scheme} degree {self.degree}, {self.subintervals} {parts} per "
            "control interval"
        )
        if self.refine:
            reference = (
                MultipleShooting(self.integrator).describe().removeprefix("multiple shooting, ")
            )
            text += f", corrected to {reference} (<= {self.refine} rounds)"
        return text

    def reference(self, problem):
        """The shooting interval integrator of ``problem`` the plans are corrected to, or None
        without ``refine``."""
        if not self.refine:
            return None
        return MultipleShooting(self.integrator).interval_integrator(problem, "calls")

    def point_fractions(self) -> np.ndarray:
        """Times of the collocation points as fractions of a control interval, in the order of
        the internal states (sub-interval by sub-interval)."""
        tau = collocation_coefficients(self.degree, self.scheme)[0][1:]
        m = np.arange(self.subintervals)[:, None]
        return ((m + tau[None, :]) / self.subintervals).ravel()

    def discretize(self, problem, codegen: bool = False) -> Intervals:
        """The collocation intervals of ``problem`` (see
        :class:`~airship_casadi.ocp.transcription.Intervals`); ``codegen`` changes nothing
        here."""
        _, C, D = collocation_coefficients(self.degree, self.scheme)
        d, M = self.degree, self.subintervals
        na, nf = len(problem.states), len(problem.free_controls)
        nw = problem.wind_rows
        fractions = self.point_fractions()
        x, u = ca.SX.sym("x", na), ca.SX.sym("u", nf)
        internal = ca.SX.sym("internal", na * d * M)
        inputs, names = [x, u, internal], ["x", "u", "internal"]
        if problem.free_final_time:
            dt = ca.SX.sym("dt")
            inputs.append(dt)
            names.append("dt")
        else:
            dt = problem.horizon / problem.N
        if problem.wind is not None:
            wind = ca.SX.sym("wind", nw, fractions.size)
            inputs.append(wind)
            names.append("wind")
        else:
            wind = ca.SX.zeros(nw, fractions.size)
        sx, su = problem.state_scales, problem.control_scales
        f = problem.dynamics
        h = dt / M
        u_si = u * su
        start = x * sx
        points = ca.reshape(internal, na, d * M) * ca.repmat(ca.DM(sx), 1, d * M)
        defects = []
        for m in range(M):
            pts = [start] + [points[:, m * d + j] for j in range(d)]
            for j in range(1, d + 1):
                slope = sum(C[r, j] * pts[r] for r in range(d + 1))
                xdot = f(pts[j], u_si, wind[:, m * d + j - 1])[0]
                defects.append((h * xdot - slope) / sx)
            start = sum(D[r] * pts[r] for r in range(d + 1))
        function = ca.Function(
            "collocation_interval",
            inputs,
            [start / sx, ca.vertcat(*defects)],
            names,
            ["x_end", "residual"],
        )
        state_names = list(problem.states)
        labels = [
            f"collocation defect of {n}, interval {{k}}, sub-interval {m}, point {j}"
            for m in range(M)
            for j in range(1, d + 1)
            for n in state_names
        ]
        units = [(float(s), quantity_unit(n)) for s, n in zip(sx, state_names)] * (d * M)
        return Intervals(function, fractions, fractions, labels, units)
