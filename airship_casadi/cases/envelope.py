"""The envelope rule of a fixed-volume envelope with ballonets: how fast it may climb and how high
its pressure height can be (``docs/model.md``, "The envelope rule"; ``docs/control.md``,
"Missions").

Below the pressure height ``h_p`` the ballonets hold the air ``(rho(h) - rho(h_p)) V``: climbing,
the expanding gas pushes it out through their valves, descending the blowers fill them.
:class:`EnvelopeRule` turns the ballonets' volume and flows into the fastest climb and descent and
the highest pressure height. The AS500 of the paper has no ballonets; the missions
(:mod:`airship_casadi.cases.missions`) evaluate the rule with those of the example airship
:data:`ENVELOPE_AIRSHIP` (:func:`mission_envelope`).

Examples
--------
>>> from airship_casadi.atmosphere import StandardAtmosphere
>>> round(mission_envelope().max_climb_rate(StandardAtmosphere(), 20.0, 1000.0), 1)  # m/s
34.1
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import InputError
from ..params import AirshipParams

__all__ = ["EnvelopeRule", "mission_envelope", "ENVELOPE_AIRSHIP"]

#: The example airship whose ballonets set the envelope rule of the missions.
ENVELOPE_AIRSHIP = "as500_ballonets"


@dataclass(frozen=True)
class EnvelopeRule:
    """What the envelope's ballonets allow (``docs/model.md``, "The envelope rule"): below the
    pressure height ``h_p`` the ballonets hold the air ``(rho(h) - rho(h_p)) V`` (kg), so

    * ``h_p`` can be at most where ``rho(h_p) = (1 - V_b / V) rho(h)`` (the ballonets, of total
      volume ``V_b``, full at the altitude ``h``): :meth:`highest_pressure_height`;
    * climbing at ``dh/dt`` the valves must let out ``|rho'(h)| V dh/dt`` (kg/s), at most their
      capacity: the climb rate is at most ``valve_capacity / (V |rho'(h)|)``
      (:meth:`max_climb_rate`; a descent likewise with the blowers, :meth:`max_descent_rate`).

    Parameters
    ----------
    volume : float
        Envelope volume V (m^3).
    ballonet_volume : float
        Total volume of the ballonets V_b (m^3).
    valve_capacity : float
        Largest total air flow out of the ballonets (kg/s).
    blower_capacity : float
        Largest total air flow into them (kg/s).

    Examples
    --------
    >>> rule = EnvelopeRule.of(AirshipParams.example("as500_ballonets"))
    >>> rule.volume, rule.ballonet_volume, rule.valve_capacity
    (15.0, 3.0, 0.06)
    """

    volume: float
    ballonet_volume: float
    valve_capacity: float
    blower_capacity: float

    @classmethod
    def of(cls, params: AirshipParams) -> EnvelopeRule:
        """The rule of the airship ``params`` from its ballonets (it must have some)."""
        if not params.ballonets:
            raise InputError(f"the envelope rule needs ballonets; {params.name!r} has none")
        return cls(
            float(params.volume),
            float(sum(b.volume for b in params.ballonets)),
            float(sum(b.valve_max for b in params.ballonets)),
            float(sum(b.blower_max for b in params.ballonets)),
        )

    @staticmethod
    def _density(atmosphere) -> Callable:
        """``h -> (rho, rho')`` of ``atmosphere`` (kg/m^3, kg/m^4) by CasADi's AD."""
        h = ca.SX.sym("h")
        rho = atmosphere.density_at(h)
        f = ca.Function("density", [h], [rho, ca.jacobian(rho, h)])
        return lambda a: tuple(np.asarray(v, dtype=float).ravel() for v in f.map(a.size)(a))

    def _steepest(self, atmosphere, low: float, high: float) -> float:
        """The largest ``|rho'(h)|`` over [low, high] (m), on 201 altitudes."""
        _, slope = self._density(atmosphere)(np.linspace(low, high, 201)[None, :])
        return float(np.abs(slope).max())

    def max_climb_rate(self, atmosphere, low: float, high: float) -> float:
        """The fastest climb (m/s) the valves allow everywhere between the altitudes ``low``
        and ``high`` (m) in ``atmosphere`` (its ``density_at``)."""
        return self.valve_capacity / (self.volume * self._steepest(atmosphere, low, high))

    def max_descent_rate(self, atmosphere, low: float, high: float) -> float:
        """The fastest descent (m/s) the blowers allow between the altitudes ``low`` and
        ``high`` (m) in ``atmosphere``."""
        return self.blower_capacity / (self.volume * self._steepest(atmosphere, low, high))

    def highest_pressure_height(self, atmosphere, altitude: float) -> float:
        """The highest pressure height (m) that full ballonets give at ``altitude`` (m) in
        ``atmosphere``."""
        target = (1.0 - self.ballonet_volume / self.volume) * float(atmosphere.density_at(altitude))
        lo, hi = float(altitude), float(atmosphere.altitude_range[1])
        if float(atmosphere.density_at(hi)) > target:
            return hi
        for _ in range(80):  # bisection: the density falls with altitude
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if float(atmosphere.density_at(mid)) > target else (lo, mid)
        return lo


def mission_envelope() -> EnvelopeRule:
    """The envelope rule of the missions: that of :data:`ENVELOPE_AIRSHIP`'s ballonets."""
    return EnvelopeRule.of(AirshipParams.example(ENVELOPE_AIRSHIP))
