"""Exception types. Every one is a ``ValueError`` subclass so callers can catch bad input uniformly."""
from __future__ import annotations


class AirshipError(ValueError):
    """Base class of the errors raised by airship_casadi for bad input or failed solves."""


class ParameterError(AirshipError):
    """An airship parameter (or parameter file) is invalid; the message names the field and the rule."""


class StateError(AirshipError):
    """A state, control or wind vector is malformed or outside its allowed range."""


class SolverError(AirshipError):
    """A numerical solver failed. ``status`` is the solver's own status string."""

    def __init__(self, message: str, status: str = "", details: dict | None = None):
        super().__init__(message)
        self.status = status
        self.details = details or {}
