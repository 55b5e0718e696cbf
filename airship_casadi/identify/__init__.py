"""Identification: fit the model's parameters to flight logs, with their uncertainty.

* :mod:`~airship_casadi.identify.log` — the flight-log format (CSV, NPZ, Parquet), reading with
  checks, and logs written from simulations with seeded sensor noise;
* :mod:`~airship_casadi.identify.parameters` — the parameters a fit may free, by name;
* :mod:`~airship_casadi.identify.problem` — the output-error problem by multiple shooting, its
  residuals and sensitivities in one call;
* :mod:`~airship_casadi.identify.gauss_newton` — the constrained Gauss–Newton solver;
* :mod:`~airship_casadi.identify.ipopt` — Ipopt on the same problem and sensitivities;
* :mod:`~airship_casadi.identify.fit` — :func:`identify` and its result;
* :mod:`~airship_casadi.identify.uncertainty` — covariance, identifiability, profiles;
* :mod:`~airship_casadi.identify.design` — manoeuvres compared by the information they give;
* :mod:`~airship_casadi.identify.sign` — the sign reading of App. A decided from data;
* :mod:`~airship_casadi.identify.report` — the output folder of a fit.

The method and the results are in ``docs/identification.md``.
"""

from .fit import IdentificationResult, identify
from .log import DEFAULT_CHANNELS, DEFAULT_NOISE, FlightLog, load_log, log_from_trajectory
from .parameters import FreeParameter, free_parameters, parameter_names, with_values
from .problem import OutputErrorProblem
from .uncertainty import Identifiability, Profile

__all__ = [
    "identify",
    "IdentificationResult",
    "FlightLog",
    "load_log",
    "log_from_trajectory",
    "DEFAULT_CHANNELS",
    "DEFAULT_NOISE",
    "FreeParameter",
    "free_parameters",
    "parameter_names",
    "with_values",
    "OutputErrorProblem",
    "Identifiability",
    "Profile",
]
