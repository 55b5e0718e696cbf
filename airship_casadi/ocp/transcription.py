"""What a transcription is: how an optimal-control problem's dynamics become NLP constraints.

The problem (:class:`~airship_casadi.ocp.problem.OptimalControlProblem`) says *what*: controls,
bounds, rate limits, path and terminal constraints, objective terms. A transcription says *how*
the dynamics between the N+1 nodes are enforced. Two are implemented, one module each:

* :class:`~airship_casadi.ocp.multiple_shooting.MultipleShooting` — an integrator (RK4 sub-steps
  or CVODES) from node to node;
* :class:`~airship_casadi.ocp.collocation.Collocation` — Radau IIA or Gauss–Legendre collocation
  polynomials on sub-intervals of each control interval.

Both give the NLP the same shape, which :class:`~airship_casadi.ocp.solver.OcpSolver` assembles:
per control interval k one column of decision variables ``[x_{k+1}; u_k; internal_k]`` (node
state, free controls, the transcription's internal states, all scaled to order one) and one
column of constraints; the objective and every other constraint are written on the nodes and
controls, identically for every transcription.

An :class:`Intervals` is a transcription applied to one problem: the SX Function of one interval
(scaled node state, controls and internal states in; scaled end state and the transcription's own
residuals out), mapped over the N intervals.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["Transcription", "Intervals", "TRANSCRIPTIONS"]

#: Names of the transcriptions (``--transcription`` on the command line).
TRANSCRIPTIONS: tuple[str, ...] = ("shooting", "collocation")


class Transcription(ABC):
    """How the dynamics are enforced between the nodes (a frozen set of options).

    Subclasses: :class:`~airship_casadi.ocp.multiple_shooting.MultipleShooting` and
    :class:`~airship_casadi.ocp.collocation.Collocation`.
    """

    #: Short name (one of :data:`TRANSCRIPTIONS`).
    name: str = ""

    @abstractmethod
    def describe(self) -> str:
        """One line naming the transcription and its options (for summaries and plans)."""

    #: Rounds of defect correction against :meth:`reference` (0: none).
    refine: int = 0

    def reference(self, problem):
        """The integrator whose intervals this transcription's plans are corrected to (an
        :class:`~airship_casadi.ocp.multiple_shooting.IntervalIntegrator` of ``problem``), or
        None (the default: the transcription is its own reference)."""
        return None

    @abstractmethod
    def discretize(self, problem, codegen: bool = False) -> Intervals:
        """The intervals of ``problem`` (an
        :class:`~airship_casadi.ocp.problem.OptimalControlProblem`) in this transcription;
        ``codegen`` says whether the NLP will be compiled (a transcription may pick the form of
        its Functions for it)."""


@dataclass
class Intervals:
    """A transcription applied to one problem: the interval Function and what surrounds it.

    Parameters
    ----------
    function : casadi.Function
        One interval: inputs ``x`` (scaled node state, na), ``u`` (scaled free controls, nf),
        ``internal`` (scaled internal states, n_internal), then ``dt`` (s) if the final time is
        free, then ``wind`` (nw x len(wind_fractions), NED) if the problem has a wind; outputs
        ``x_end`` (scaled state at the interval's end) and ``residual`` (the transcription's own
        equality constraints, scaled, n_residual).
    internal_fractions : numpy.ndarray
        Times of the internal states as fractions of the interval (one per block of na rows).
    wind_fractions : numpy.ndarray
        Times at which the interval Function takes the wind, as fractions of the interval.
    residual_labels : list of str
        What each residual row is (for failure messages), ``{k}`` standing for the interval.
    residual_units : list of (float, str)
        Factor to SI and unit of each residual row.
    """

    function: ca.Function
    internal_fractions: np.ndarray
    wind_fractions: np.ndarray
    residual_labels: list[str]
    residual_units: list[tuple[float, str]]

    @property
    def n_internal(self) -> int:
        """Internal decision variables per interval."""
        return int(self.function.size1_in(2))

    @property
    def n_residual(self) -> int:
        """Residual rows per interval."""
        return int(self.function.size1_out(1))

    def mapped(self, n_intervals: int) -> ca.Function:
        """``function`` mapped over ``n_intervals`` (inputs and outputs as columns)."""
        return self.function.map(int(n_intervals))
