"""What a transcription is: how an optimal-control problem's dynamics become NLP constraints.

The problem (:class:`~airship_casadi.ocp.problem.OptimalControlProblem`) says *what*: controls,
bounds, rate limits, path and terminal constraints, objective terms. A transcription says *how*
the dynamics between the N+1 nodes are enforced. Two are built in, one module each:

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

**The registry.** :data:`TRANSCRIPTIONS` holds the transcriptions by name (the command line's
``--transcription`` choices): each entry is a class (or factory) that builds the transcription from
keyword options, :func:`make_transcription` builds one by name. A plug-in adds its own
(:mod:`airship_casadi.registry`)::

    from airship_casadi.ocp.transcription import TRANSCRIPTIONS

    TRANSCRIPTIONS.register("euler", EulerShooting, help="explicit Euler multiple shooting")

Listing the names imports no transcription module (nor CasADi): the built-ins are registered by
their paths.

Examples
--------
>>> TRANSCRIPTIONS.names()[:2]
('shooting', 'collocation')
>>> make_transcription("collocation", degree=2).describe()
'collocation, Radau IIA degree 2, 1 sub-interval per control interval'
>>> make_transcription("shooting", degree=2)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
airship_casadi.errors.InputError: transcription 'shooting' has no option 'degree'; its options ...
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..errors import InputError
from ..registry import Registry

if TYPE_CHECKING:
    import casadi as ca
    import numpy as np

__all__ = [
    "Transcription",
    "Intervals",
    "TRANSCRIPTIONS",
    "make_transcription",
    "transcription_options",
]

#: The transcriptions by name (``--transcription`` on the command line): classes or factories
#: that build a :class:`Transcription` from keyword options.
TRANSCRIPTIONS = Registry("transcription")
TRANSCRIPTIONS.register_lazy(
    "shooting",
    "airship_casadi.ocp.multiple_shooting:MultipleShooting",
    help="direct multiple shooting: RK4 steps (or CVODES) from node to node",
)
TRANSCRIPTIONS.register_lazy(
    "collocation",
    "airship_casadi.ocp.collocation:Collocation",
    help="direct collocation: Radau IIA or Gauss-Legendre polynomials on sub-intervals",
)


def transcription_options(name: str) -> tuple[str, ...]:
    """The keyword options the transcription ``name`` takes (its builder's keyword
    parameters).

    Parameters
    ----------
    name : str
        One of :data:`TRANSCRIPTIONS`.

    Returns
    -------
    tuple of str
    """
    kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    parameters = inspect.signature(TRANSCRIPTIONS.get(name)).parameters.values()
    return tuple(p.name for p in parameters if p.kind in kinds)


def make_transcription(name: str, **options: Any) -> Transcription:
    """The transcription ``name`` (one of :data:`TRANSCRIPTIONS`) built with the keyword
    ``options``.

    Raises
    ------
    InputError
        If ``name`` is not registered, or it takes no option of that name (the message lists
        its options).
    """
    known = transcription_options(name)
    unknown = [key for key in options if key not in known]
    if unknown:
        raise InputError(
            f"transcription {name!r} has no option {unknown[0]!r}; its options are {list(known)}"
        )
    made = TRANSCRIPTIONS.get(name)(**options)
    if not isinstance(made, Transcription):
        raise InputError(f"transcription {name!r} built {made!r}, not a Transcription")
    return made


class Transcription(ABC):
    """How the dynamics are enforced between the nodes (a frozen set of options).

    Subclasses: :class:`~airship_casadi.ocp.multiple_shooting.MultipleShooting` and
    :class:`~airship_casadi.ocp.collocation.Collocation`.
    """

    #: Short name (its name in :data:`TRANSCRIPTIONS`).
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
