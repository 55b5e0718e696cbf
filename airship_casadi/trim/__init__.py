"""Trim: quasi-steady flight conditions of the airship, one point or a fuel-fraction sweep.

``TrimSpec`` states the request, ``Trimmer`` solves it (one CasADi solver per request
structure), ``sweep`` runs it over fuel fractions with warm starts. See :mod:`.solver` for the
equations and why fuel is held frozen.
"""

from .solver import RESIDUAL_TOL, Trimmer, TrimResult
from .spec import TARGET_NAMES, TrimSpec

__all__ = ["TrimSpec", "Trimmer", "TrimResult", "TARGET_NAMES", "RESIDUAL_TOL"]
