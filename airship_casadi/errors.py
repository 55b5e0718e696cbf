"""Exception types. Every one is a ``ValueError`` subclass so callers can catch bad input uniformly."""

from __future__ import annotations

__all__ = ["AirshipError", "ParameterError", "StateError", "SolverError"]


class AirshipError(ValueError):
    """Base class of the errors raised by airship_casadi for bad input or failed solves."""


class ParameterError(AirshipError):
    """An airship parameter (or parameter file) is invalid; the message names the field and the rule."""


class StateError(AirshipError):
    """A state, control or wind vector is malformed or outside its allowed range."""


class SolverError(AirshipError):
    """A numerical solver failed.

    Parameters
    ----------
    message : str
        What failed, where, and what was tried.
    status : str
        The solver's own status string (e.g. ``"Infeasible_Problem_Detected"``), also the attribute ``status``.
    details : dict, optional
        Machine-readable context (failure time, last state, needed control values …), the attribute
        ``details`` (``{}`` if not given).
    """

    def __init__(self, message: str, status: str = "", details: dict | None = None):
        super().__init__(message)
        self.status = status
        self.details = details or {}
