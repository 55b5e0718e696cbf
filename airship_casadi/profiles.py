"""Time profiles: the common base of wind profiles (``wind.py``) and control schedules
(``schedules.py``).

A profile is a function of time ``t`` (s) with ``size`` components that the simulator evaluates
*inside* the integrator, as a CasADi expression of the integration time, so that gusts, steps and
ramps are resolved by the step-size control instead of being sampled. Its numbers (amplitudes,
times, ...) are kept out of the expression as a parameter vector ``p``: two profiles with the same
:meth:`structure` give the same expression graph, so one built integrator serves both.

Every profile gives its value and its analytic time derivative (the equations of motion need the
wind acceleration), and the times at which it is not smooth (:meth:`breakpoints`). The simulator
puts those times on its integration grid and passes, per grid interval, a time ``tb`` inside it
that selects the smooth piece (every ``if_else`` of a profile tests ``tb``, never ``t``): within an
interval the right-hand side is then smooth, also where CVODES steps slightly past the interval's
end, so a step or a gust edge costs no failed error tests.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Hashable
from functools import cached_property

import casadi as ca
import numpy as np

__all__ = ["TimeProfile", "bump", "smooth_rise", "linear_rise"]


class TimeProfile(ABC):
    """A vector function of time with an analytic derivative, usable inside CasADi integrators."""

    #: number of components of the value
    size: int = 1

    @abstractmethod
    def params(self) -> np.ndarray:
        """The numbers of this profile, in the order :meth:`expr` reads them."""

    @abstractmethod
    def structure(self) -> Hashable:
        """A hashable key: profiles with equal keys share one expression graph (and integrator)."""

    @abstractmethod
    def expr(self, t, p, tb=None) -> tuple[ca.SX, ca.SX]:
        """``(value, rate)``, each ``size x 1``, as CasADi expressions of time ``t`` (s) and ``p``.

        ``tb`` (s, default ``t``) selects the smooth piece: the piece that holds at time ``tb``,
        extended smoothly to ``t``.
        """

    def breakpoints(self) -> tuple[float, ...]:
        """Times (s) at which the value or its rate is not smooth (default: none)."""
        return ()

    @cached_property
    def _function(self) -> ca.Function:
        """``profile(t, p) -> (value, rate)`` for NumPy evaluation, built once per profile."""
        t = ca.SX.sym("t")
        p = ca.SX.sym("p", self.params().size)
        value, rate = self.expr(t, p)
        return ca.Function("profile", [t, p], [value, rate], ["t", "p"], ["value", "rate"])

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Value and rate at the times ``t`` (s), NumPy arrays of shape ``(len(t), size)``."""
        t = np.atleast_1d(np.asarray(t, dtype=float)).ravel()
        value, rate = self._function(t[None, :], self.params())
        return np.asarray(value).T.reshape(t.size, self.size), np.asarray(rate).T.reshape(
            t.size, self.size
        )

    def __call__(self, t) -> np.ndarray:
        """Value at the times ``t`` (s), shape ``(len(t), size)``."""
        return self.evaluate(t)[0]


def bump(t, tb, start, length):
    """Normalised 1-cosine pulse and its rate: ``(1 - cos(2 pi s)) / 2`` for
    ``s = (t-start)/length`` in [0, 1].

    Parameters
    ----------
    t : CasADi expression
        Time (s).
    tb : CasADi expression
        Time (s) that selects the piece (see :meth:`TimeProfile.expr`); the same holds for the
        helpers below.
    start, length : float or CasADi expression
        Start (s) and duration (s, > 0) of the pulse.

    Returns
    -------
    (value, rate)
        The pulse (dimensionless, peak 1 at ``start + length/2``) and its time derivative (1/s).
    """
    s = (t - start) / length
    inside = ca.logic_and(tb >= start, tb <= start + length)
    value = ca.if_else(inside, 0.5 * (1 - ca.cos(2 * np.pi * s)), 0)
    rate = ca.if_else(inside, np.pi / length * ca.sin(2 * np.pi * s), 0)
    return value, rate


def smooth_rise(t, tb, start, length):
    """Half 1-cosine rise from 0 (``t <= start``) to 1 (``t >= start + length``), and its rate
    (1/s); ``t``, ``tb``, ``start`` and ``length`` (s) as in :func:`bump`."""
    s = (t - start) / length
    inside = ca.logic_and(tb >= start, tb <= start + length)
    value = ca.if_else(
        tb <= start, 0, ca.if_else(tb >= start + length, 1, 0.5 * (1 - ca.cos(np.pi * s)))
    )
    rate = ca.if_else(inside, 0.5 * np.pi / length * ca.sin(np.pi * s), 0)
    return value, rate


def linear_rise(t, tb, start, end):
    """0 before ``start``, 1 after ``end``, linear between; and its rate (1/s, right-continuous at
    the corners). ``t``, ``tb`` as in :func:`bump`; ``start`` < ``end`` (s)."""
    inside = ca.logic_and(tb >= start, tb < end)
    value = ca.if_else(tb < start, 0, ca.if_else(tb >= end, 1, (t - start) / (end - start)))
    rate = ca.if_else(inside, 1 / (end - start), 0)
    return value, rate
