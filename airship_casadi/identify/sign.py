"""The sign question of App. A answered from data: which reading of Eq. (42) made a flight.

The two readings (:meth:`~airship_casadi.params.AeroCoefficients.reading`, ``docs/sign_study.md``)
differ by the sign of every moment coefficient, ``CM1…CM4`` and ``CN1…CN4``. A flight (the
``combined`` manoeuvre of :mod:`~airship_casadi.identify.design`: an elevator 3-2-1-1 then a rudder
doublet from the 20 N cruise) is simulated under one reading and the eight moment coefficients are
fitted starting from the *other* reading's values. With the fit's information matrix ``F``
(parameter units) the distance of reading ``R`` is ``χ²_R = (θ̂ − θ_R)ᵀ F (θ̂ − θ_R)``; the
reading recovered is the nearer one, and with equal prior odds its probability is
``1 / (1 + exp(−(χ²_other − χ²_recovered)/2))`` (reported as ``log10`` odds, which overflow any
probability printed to a few digits).

The fit also locates the control surfaces: the elevator's force ``2 CZ4 δ_e q̄`` and moment
``2 CM4 δ_e q̄`` act as a force at ``x_e = −CM4/CZ4`` on the body x axis (``M = −x F_z``), the
rudder's at ``x_r = CN4/CY4`` (``N = x F_y``); ``CZ4`` and ``CY4`` are held at their values (the
readings agree on them), so ``σ(x_e) = σ(CM4)/|CZ4|``. Under the ``figures`` reading both sit
1.44 m *ahead* of the centre of volume, under ``printed`` 1.44 m aft of it (at the tail).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..params import AERO_READINGS, AeroCoefficients, AirshipParams
from .design import manoeuvre_flight
from .fit import IdentificationResult, identify

__all__ = ["SIGN_FREE", "SignOutcome", "sign_experiment"]

#: The coefficients the readings disagree on, fitted by the experiment.
SIGN_FREE = ("CM1", "CM2", "CM3", "CM4", "CN1", "CN2", "CN3", "CN4")


@dataclass(frozen=True)
class SignOutcome:
    """What one sign experiment found.

    Parameters
    ----------
    generating : str
        The reading that made the data.
    recovered : str
        The reading the fit is nearer to.
    chi2 : dict
        ``χ²_R`` of each reading.
    log10_odds : float
        ``log10`` of the odds of the recovered reading against the other (equal priors).
    elevator_cp, rudder_cp : (float, float)
        Centre of pressure of the elevator and rudder on the body x axis and its σ (m, + ahead).
    fit : IdentificationResult
        The fit.
    """

    generating: str
    recovered: str
    chi2: dict
    log10_odds: float
    elevator_cp: tuple[float, float]
    rudder_cp: tuple[float, float]
    fit: IdentificationResult

    @property
    def converged(self) -> bool:
        """Whether the solver finished the fit (otherwise the verdict is read at its last
        iterate)."""
        return self.fit.converged

    @property
    def correct(self) -> bool:
        """Whether the reading that made the data was recovered."""
        return self.recovered == self.generating


def sign_experiment(
    generating: str = "figures",
    seed: int = 0,
    duration: float = 40.0,
    free: Sequence[str] = SIGN_FREE,
    interval: float = 2.0,
) -> SignOutcome:
    """Simulate a flight under the reading ``generating``, fit ``free`` from the other
    reading's values, and say which reading the fit recovers (module docstring).

    Parameters
    ----------
    generating : str
        ``"figures"`` or ``"printed"``.
    seed : int
        Seed of the sensor noise.
    duration : float
        Flight time (s). The ``printed`` reading's airship is unstable in pitch (its oscillation
        doubles in about 12 s): keep its flights short.
    free : sequence of str
        The coefficients fitted (must include CM4 and CN4).
    interval : float
        Shooting interval (s). Shorter than the fit's default: started from the stable reading,
        the unstable one's data left a 5 s-interval fit in a wrong minimum (measured with the
        Ipopt solver used before: printed data, seed 2, cost 4248 against 2397 with 2 s
        intervals).

    Returns
    -------
    SignOutcome
        Read even when the solver stops at its iteration limit (``converged`` is then
        ``False``): the near-null CM1 − CM2 and CN1 − CN2 directions can keep it crawling after
        the determined combinations have converged. Measured results:
        ``docs/identification.md``; run ``python bench/bench_identify.py --only sign``.
    """
    if generating not in AERO_READINGS:
        raise InputError(f"generating must be one of {list(AERO_READINGS)}, got {generating!r}")
    free = tuple(free)
    for name in ("CM4", "CN4"):
        if name not in free:
            raise InputError(f"the sign experiment must free {name}, got {list(free)}")
    other = next(r for r in AERO_READINGS if r != generating)
    truth = AirshipParams.as500(generating)
    log = manoeuvre_flight(truth, "combined", duration, seed, amplitude=0.05)
    # a fit that stops on the iteration limit while crawling along the undetermined
    # CM1 - CM2 valley is still read (its status is in fit.status and fit.converged)
    fit = identify([log], AirshipParams.as500(other), free, interval=interval, allow_partial=True)
    chi2 = {}
    for reading in AERO_READINGS:
        coeffs = AeroCoefficients.reading(reading)
        d = fit.estimate - np.array([getattr(coeffs, n) for n in free])
        chi2[reading] = float(d @ fit.information @ d)
    recovered = min(chi2, key=chi2.get)
    lost = max(chi2, key=chi2.get)
    log10_odds = (chi2[lost] - chi2[recovered]) / (2 * np.log(10))
    aero = truth.aero
    i_m, i_n = free.index("CM4"), free.index("CN4")
    elevator = (-fit.estimate[i_m] / aero.CZ4, fit.std[i_m] / abs(aero.CZ4))
    rudder = (fit.estimate[i_n] / aero.CY4, fit.std[i_n] / abs(aero.CY4))
    return SignOutcome(
        generating,
        recovered,
        chi2,
        float(log10_odds),
        tuple(map(float, elevator)),
        tuple(map(float, rudder)),
        fit,
    )
