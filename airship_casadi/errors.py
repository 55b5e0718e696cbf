"""The exceptions of airship_casadi, in one hierarchy.

``AirshipError`` is the base of everything the package raises on purpose. Bad input is a
``ValueError`` (``InputError`` and its subclasses): a caller's ``except ValueError`` catches a
wrong argument, never a failed solve. A solver that fails (``SolverError``) or code that cannot
be compiled (``CompilationError``) is a ``RuntimeError``: the input was acceptable, the
computation did not succeed, and the exception says with what status.

::

    AirshipError
    ├── InputError (ValueError)         a value outside its allowed range or of the wrong shape
    │   ├── ParameterError              an airship parameter (AirshipParams or its parts) or a
    │   │                               parameter file; raised by params and mass_channels only
    │   └── StateError                  a state vector (length, finiteness, fuel, pitch)
    ├── SolverError (RuntimeError)      a numerical solver failed; carries its status
    ├── CompilationError (RuntimeError) C code generation or compilation failed
    └── ScenarioError (RuntimeError)    some runs of airship_casadi.parallel.run_scenarios failed

Outside it only Python's protocols: ``AttributeError`` from a module ``__getattr__``,
``KeyError`` from ``Trajectory[name]``, ``TypeError`` for an argument of the wrong class,
``ImportError`` for a missing optional dependency, ``KeyboardInterrupt`` for Ctrl-C,
``NotImplementedError`` from an abstract method and argparse's ``ArgumentTypeError`` in the CLI
(the list, with the reasons, is checked by ``tests/package/test_errors.py``).
"""

from __future__ import annotations

__all__ = [
    "AirshipError",
    "InputError",
    "ParameterError",
    "StateError",
    "SolverError",
    "CompilationError",
]


class AirshipError(Exception):
    """Base class of every error airship_casadi raises on purpose."""


class InputError(AirshipError, ValueError):
    """An input is malformed or outside its allowed range; the message names it and the range.

    Raised for controls, wind, time grids, options, settings and files (everything that is not
    an airship parameter or a state vector, which the subclasses below single out).
    """


class ParameterError(InputError):
    """An airship parameter (a field of ``AirshipParams`` or of its tanks, engines, aerodynamics,
    buoyancy, transfer lines, ballonets) or a parameter file is invalid; the message names the
    field and the rule. A request that does not fit a valid airship is an :class:`InputError`."""


class StateError(InputError):
    """A state vector is malformed or outside its range (length, finiteness, fuel, pitch)."""


class SolverError(AirshipError, RuntimeError):
    """A numerical solver failed.

    Parameters
    ----------
    message : str
        What failed, where, and what was tried.
    status : str
        The solver's own status string (e.g. ``"Infeasible_Problem_Detected"``), also the
        attribute ``status``.
    details : dict, optional
        Machine-readable context (failure time, last state, needed control values …), the
        attribute ``details`` (``{}`` if not given).
    """

    def __init__(self, message: str, status: str = "", details: dict | None = None):
        super().__init__(message)
        self.status = status
        self.details = details or {}


class CompilationError(AirshipError, RuntimeError):
    """C code generation or compilation failed (or no compiler was found) while it was required."""
