"""Actuator bounds and rate limits, applied to every controller's command alike.

A controller returns a *command* for its free controls once per sample; the closed loop
(:mod:`.loop`) passes it through :meth:`ActuatorLimits.apply` before the plant sees it: first the
rate limit (the change from the previously applied value is at most ``rate * ts`` per sample of
``ts`` seconds), then the bounds. What was limited is reported per control, so the controller log
shows every step at a bound or at a rate limit.

Bounds (SI, rad): given for every free control, or the airship's own ranges
(:meth:`ActuatorLimits.of`: :meth:`~airship_casadi.params.AirshipParams.channel_bounds`, its
:class:`~airship_casadi.params.ControlLimits`). Rates: :data:`~.defaults.DEFAULT_RATES`
(T_main 0.5 N/s, delta_e and gamma 1 deg/s) unless given: a slow autopilot loop, 5 N and 10 deg
per 10 s sample.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..layout import CONTROL_LAYOUT
from ..validation import positive
from .defaults import DEFAULT_RATES

__all__ = ["ActuatorLimits", "LimitedCommand", "DEFAULT_RATES"]


@dataclass(frozen=True)
class LimitedCommand:
    """A command after the actuator limits.

    Parameters
    ----------
    applied : numpy.ndarray
        The values the plant receives, one per free control (SI, rad).
    at_bound : numpy.ndarray of bool
        Which controls the bounds clipped (or that sit exactly on a bound).
    rate_limited : numpy.ndarray of bool
        Which controls the rate limit clipped.
    """

    applied: np.ndarray
    at_bound: np.ndarray
    rate_limited: np.ndarray

    @property
    def limited(self) -> bool:
        """Whether any control was clipped by a bound or a rate limit."""
        return bool(self.at_bound.any() or self.rate_limited.any())


@dataclass(frozen=True)
class ActuatorLimits:
    """Bounds and rate limits of the free controls ``controls`` (SI units, rad).

    Parameters
    ----------
    controls : sequence of str
        The free controls, in the order of the command vectors.
    bounds : mapping name -> (lo, hi)
        Bounds of every free control (N, rad); :meth:`of` takes the airship's where not given.
    rates : mapping name -> float
        Rate limits overriding :data:`DEFAULT_RATES` (N/s, rad/s, > 0); ``math.inf`` for none.

    Examples
    --------
    >>> import numpy as np
    >>> lim = ActuatorLimits(("T_main", "delta_e"), {"T_main": (0.0, 25.0), "delta_e": (-0.5, 0.5)})
    >>> out = lim.apply(np.array([30.0, 0.01]), np.array([20.0, 0.0]), ts=10.0)
    >>> out.applied.tolist(), out.rate_limited.tolist(), out.at_bound.tolist()
    ([25.0, 0.01], [True, False], [True, False])
    """

    controls: Sequence[str]
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    rates: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        controls = tuple(self.controls)
        for c in controls:
            CONTROL_LAYOUT.index(c)
        if not controls or len(set(controls)) != len(controls):
            raise InputError(f"controls must be distinct control names, got {list(controls)}")
        object.__setattr__(self, "controls", controls)
        for what, given in (("bounds", self.bounds), ("rates", self.rates)):
            unknown = sorted(set(given) - set(controls))
            if unknown:
                raise InputError(
                    f"{what}: {unknown} are not free controls; free controls are {list(controls)}"
                )
        missing = [c for c in controls if c not in self.bounds]
        if missing:
            raise InputError(
                f"bounds: none given for {missing}; give them, or take the airship's with "
                "ActuatorLimits.of(params, controls)"
            )
        bounds = {}
        for c in controls:
            lo, hi = (float(v) for v in self.bounds[c])
            if not lo <= hi:
                raise InputError(f"bounds of {c} must satisfy lo <= hi, got ({lo}, {hi})")
            bounds[c] = (lo, hi)
        object.__setattr__(self, "bounds", bounds)
        rates = {}
        for c in controls:
            r = self.rates.get(c, DEFAULT_RATES[c])
            rates[c] = math.inf if r == math.inf else positive(f"rate limit of {c}", r)
        object.__setattr__(self, "rates", rates)

    @classmethod
    def of(
        cls,
        params,
        controls: Sequence[str],
        bounds: Mapping[str, tuple[float, float]] | None = None,
        rates: Mapping[str, float] | None = None,
    ) -> ActuatorLimits:
        """The limits of the free ``controls`` of the airship ``params`` (an
        :class:`~airship_casadi.params.AirshipParams`): its ranges
        (:meth:`~airship_casadi.params.AirshipParams.channel_bounds`) where ``bounds`` gives none,
        the ``rates`` over :data:`~.defaults.DEFAULT_RATES`.

        Parameters
        ----------
        params : AirshipParams
            The airship.
        controls : sequence of str
            The free controls.
        bounds : mapping name -> (lo, hi), optional
            Bounds overriding the airship's (N, rad).
        rates : mapping name -> float, optional
            Rate limits (N/s, rad/s).

        Returns
        -------
        ActuatorLimits

        Examples
        --------
        >>> from airship_casadi.params import AirshipParams
        >>> ActuatorLimits.of(AirshipParams.as500(), ("T_main",)).bounds
        {'T_main': (0.0, 20.0)}
        """
        ranges = params.channel_bounds()
        given = dict(bounds or {})
        merged = {c: given.pop(c) if c in given else ranges[c] for c in controls}
        return cls(controls, {**merged, **given}, rates or {})

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds, one per free control (SI, rad)."""
        return np.array([self.bounds[c][0] for c in self.controls])

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds, one per free control (SI, rad)."""
        return np.array([self.bounds[c][1] for c in self.controls])

    @property
    def rate(self) -> np.ndarray:
        """Rate limits, one per free control (N/s, rad/s; ``inf`` for none)."""
        return np.array([self.rates[c] for c in self.controls])

    def apply(self, command, previous, ts: float) -> LimitedCommand:
        """The command ``command`` after the rate limit from ``previous`` over one sample ``ts``
        (s), then the bounds.

        Parameters
        ----------
        command : array_like
            What the controller asks for, one value per free control (SI, rad).
        previous : array_like
            What was applied over the previous sample.
        ts : float
            Sample time (s, > 0).

        Returns
        -------
        LimitedCommand
        """
        cmd = np.asarray(command, dtype=float).ravel()
        prev = np.asarray(previous, dtype=float).ravel()
        n = len(self.controls)
        if cmd.size != n or prev.size != n:
            raise InputError(
                f"command and previous must have {n} entries {list(self.controls)}, got "
                f"{cmd.size} and {prev.size}"
            )
        if not np.all(np.isfinite(cmd)):
            raise InputError(f"command must be finite, got {cmd.tolist()}")
        step = self.rate * positive("ts", ts, "s")
        rated = np.clip(cmd, prev - step, prev + step)
        applied = np.clip(rated, self.lower, self.upper)
        return LimitedCommand(
            applied=applied,
            at_bound=(applied <= self.lower) | (applied >= self.upper),
            rate_limited=rated != cmd,
        )

    def contains(self, values, previous, ts: float, tol: float = 1e-9) -> bool:
        """Whether ``values`` (one per free control) lie within the bounds and within one rate
        step ``ts`` (s) of ``previous``, to the tolerance ``tol`` (relative to each limit)."""
        v = np.asarray(values, dtype=float).ravel()
        prev = np.asarray(previous, dtype=float).ravel()
        span = np.maximum(self.upper - self.lower, 1.0)
        step = self.rate * ts
        return bool(
            np.all(v >= self.lower - tol * span)
            and np.all(v <= self.upper + tol * span)
            and np.all(np.abs(v - prev) <= step * (1 + tol) + tol)
        )
