"""airship_casadi: the time-varying-mass airship model of Waishek, Dogan & Bestaoui (AIAA 2009-735)
as one CasADi SX function, with simulation, trim, linearisation and optimal control.

Conventions (SI units, NED, body axes x fwd / y right / z down from the CV, ZYX Euler angles,
radians inside) are documented once in :mod:`airship_casadi.conventions`.
"""
from .errors import AirshipError, ParameterError, SolverError, StateError
from .model import AirshipModel
from .params import AddedMass, AeroCoefficients, AirshipParams, Buoyancy, Engine, FuelTank

__version__ = "0.1.0"

__all__ = [
    "AirshipModel", "AirshipParams", "FuelTank", "Engine", "AeroCoefficients", "AddedMass",
    "Buoyancy", "AirshipError", "ParameterError", "StateError", "SolverError", "__version__",
]
