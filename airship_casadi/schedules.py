"""Control schedules: scalar time profiles for one control each (units of that control, SI,
radians).

* :class:`Constant` — a fixed value.
* :class:`Step` — ``before`` until ``time`` (s), ``after`` from then on (a true discontinuity:
  the simulator restarts the integrator there).
* :class:`Ramp` — ``start_value`` until ``start``, linear to ``end_value`` at ``end``, constant
  after.
* :class:`Table` — values at times, interpolated linearly (``"linear"``) or held (``"previous"``);
  constant beyond the first and last times.

:class:`ControlSchedule` puts them together: a schedule (or a number) per control name, the
others zero; the simulator evaluates it inside the integrator as a function of time.
"""

from __future__ import annotations

from collections.abc import Hashable, Mapping, Sequence

import casadi as ca
import numpy as np

from .errors import InputError
from .layout import CONTROL_LAYOUT, Layout
from .profiles import TimeProfile, linear_rise
from .validation import finite, vector

__all__ = ["Schedule", "Constant", "Step", "Ramp", "Table", "ControlSchedule"]


class Schedule(TimeProfile):
    """A scalar control schedule."""

    size = 1


class Constant(Schedule):
    """A constant control ``value`` (units of the control: N or rad)."""

    def __init__(self, value: float):
        self.value = finite("constant value", value)

    def params(self) -> np.ndarray:
        return np.array([self.value])

    def structure(self) -> Hashable:
        return ("constant",)

    def expr(self, t, p, tb=None):
        return p[0], ca.SX(0)


class Step(Schedule):
    """``before`` for t < ``time`` (s), ``after`` for t >= ``time`` (units of the control: N or
    rad)."""

    def __init__(self, time: float, after: float, before: float = 0.0):
        self.time = finite("step time", time)
        self.after = finite("step after", after)
        self.before = finite("step before", before)

    def params(self) -> np.ndarray:
        return np.array([self.time, self.before, self.after])

    def structure(self) -> Hashable:
        return ("step",)

    def expr(self, t, p, tb=None):
        tb = t if tb is None else tb
        return ca.if_else(tb >= p[0], p[2], p[1]), ca.SX(0)

    def breakpoints(self) -> tuple[float, ...]:
        return (self.time,)


class Ramp(Schedule):
    """Linear change from ``start_value`` at ``start`` (s) to ``end_value`` at ``end`` (s), constant
    outside (values in the units of the control: N or rad)."""

    def __init__(self, start: float, end: float, start_value: float, end_value: float):
        self.start = finite("ramp start", start)
        self.end = finite("ramp end", end)
        if self.end <= self.start:
            raise InputError(f"ramp end must be > start ({self.start} s), got {self.end}")
        self.start_value = finite("ramp start_value", start_value)
        self.end_value = finite("ramp end_value", end_value)

    def params(self) -> np.ndarray:
        return np.array([self.start, self.end, self.start_value, self.end_value])

    def structure(self) -> Hashable:
        return ("ramp",)

    def expr(self, t, p, tb=None):
        tb = t if tb is None else tb
        shape, rate = linear_rise(t, tb, p[0], p[1])
        return p[2] + (p[3] - p[2]) * shape, (p[3] - p[2]) * rate

    def breakpoints(self) -> tuple[float, ...]:
        return (self.start, self.end)


class Table(Schedule):
    """Tabulated ``values`` (units of the control) at strictly increasing ``times`` (s), constant
    beyond the ends; ``interpolation`` is ``"linear"`` or ``"previous"`` (each value held until the
    next
    time)."""

    def __init__(
        self, times: Sequence[float], values: Sequence[float], interpolation: str = "linear"
    ):
        times = np.asarray(times, dtype=float).ravel()
        if times.size < 1:
            raise InputError("table times must hold at least one time")
        self.times = vector("table times", times, times.size)
        self.values = vector("table values", values, times.size)
        if np.any(np.diff(self.times) <= 0):
            raise InputError(f"table times must increase strictly, got {self.times.tolist()}")
        if interpolation not in ("linear", "previous"):
            raise InputError(
                f"table interpolation must be 'linear' or 'previous', got {interpolation!r}"
            )
        self.interpolation = interpolation

    def params(self) -> np.ndarray:
        return np.r_[self.times, self.values]

    def structure(self) -> Hashable:
        return ("table", self.interpolation, self.times.size)

    def expr(self, t, p, tb=None):
        tb = t if tb is None else tb
        n = self.times.size
        times, values = p[0:n], p[n : 2 * n]
        value, rate = values[0], ca.SX(0)
        for k in range(n - 1):
            jump = values[k + 1] - values[k]
            if self.interpolation == "previous":
                value = value + ca.if_else(tb >= times[k + 1], jump, 0)
            else:
                shape, r = linear_rise(t, tb, times[k], times[k + 1])
                value, rate = value + jump * shape, rate + jump * r
        return value, rate

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(self.times)


class ControlSchedule:
    """A schedule per control name (a :class:`Schedule` or a number); controls not named are zero.

    ``ControlSchedule(T_main=20.0, delta_e=Step(500.0, np.radians(10)))`` (SI units, radians).

    Parameters
    ----------
    schedules : mapping name -> Schedule or float, optional
        Entries by control name (names of ``layout``).
    layout : Layout, keyword-only
        The control layout the names refer to (default
        :data:`~airship_casadi.layout.CONTROL_LAYOUT`); :meth:`bind` moves the schedule to
        another one, e.g. a model's ``layout.control``.
    **kwargs
        More entries, by keyword.
    """

    def __init__(
        self,
        schedules: Mapping[str, Schedule | float] | None = None,
        *,
        layout: Layout = CONTROL_LAYOUT,
        **kwargs: Schedule | float,
    ):
        self.entries: dict[str, Schedule | float] = dict(schedules or {}, **kwargs)
        self.layout = layout
        unknown = sorted(n for n in self.entries if n not in layout)
        if unknown:
            raise InputError(f"unknown control(s) {unknown}; controls are {list(layout.names)}")
        self.constant = layout.zeros()
        self.schedules: dict[int, Schedule] = {}
        for name, item in self.entries.items():
            i = layout.index(name)
            if isinstance(item, Schedule):
                self.schedules[i] = item
            elif isinstance(item, TimeProfile):
                raise InputError(
                    f"control {name!r} needs a scalar Schedule, got {type(item).__name__}"
                )
            else:
                self.constant[i] = finite(f"control {name}", item)

    def bind(self, layout: Layout) -> ControlSchedule:
        """The same entries on the control layout ``layout`` (``self`` if it is already)."""
        if layout == self.layout:
            return self
        return ControlSchedule(self.entries, layout=layout)

    def params(self) -> np.ndarray:
        """The numbers of the scheduled controls, in control order (see
        :meth:`TimeProfile.params`)."""
        parts = [self.schedules[i].params() for i in sorted(self.schedules)]
        return np.concatenate(parts) if parts else np.zeros(0)

    def structure(self) -> Hashable:
        """Hashable key: schedules with equal keys share one expression graph (and integrator)."""
        return (self.layout.names,) + tuple(
            (i, self.schedules[i].structure()) for i in sorted(self.schedules)
        )

    def expr(self, t, p, tb=None) -> ca.SX:
        """The scheduled part of the control vector (the constants are passed separately), a CasADi
        ``nu``-vector of time ``t`` (s) and the numbers ``p`` (:meth:`params`); ``tb`` as in
        :meth:`TimeProfile.expr`."""
        out, j = [ca.SX(0)] * self.layout.size, 0
        for i in sorted(self.schedules):
            n = self.schedules[i].params().size
            out[i] = self.schedules[i].expr(t, p[j : j + n], tb)[0]
            j += n
        return ca.vertcat(*out)

    def breakpoints(self) -> tuple[float, ...]:
        """Times (s) at which a scheduled control is not smooth, sorted."""
        return tuple(sorted({b for s in self.schedules.values() for b in s.breakpoints()}))

    def scheduled(self, t) -> np.ndarray:
        """The scheduled part of the control vectors at the times ``t`` (s), shape
        ``(len(t), nu)``."""
        t = np.atleast_1d(np.asarray(t, dtype=float)).ravel()
        out = np.zeros((t.size, self.layout.size))
        for i, s in self.schedules.items():
            out[:, i] = s(t)[:, 0]
        return out

    def evaluate(self, t) -> np.ndarray:
        """The control vectors at the times ``t`` (s), shape ``(len(t), nu)``."""
        return self.constant + self.scheduled(t)
