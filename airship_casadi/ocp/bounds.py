"""The control bounds of a plan: the airship's limits, with an explicit planning headroom.

A plan's controls stay inside the airship's ranges
(:meth:`~airship_casadi.params.AirshipParams.channel_bounds`: its
:class:`~airship_casadi.params.ControlLimits` and its mass-flow ranges) unless the problem says
otherwise, in the open: ``thrust_headroom`` scales the main thrust's upper limit (a plan that may
add thrust above the rated value, not only take it away) and ``tilt_limit`` narrows the thrust
tilt. ``altitude`` adds an altitude band (or, with the atmosphere's lower end as its low, a
ceiling) under the name ``"altitude"``, for a plan's path constraint: within the atmosphere's
range, so a plan never asks for a density the atmosphere does not define.

Examples
--------
>>> from airship_casadi.params import AirshipParams
>>> from airship_casadi.ocp.bounds import planning_bounds
>>> b = planning_bounds(AirshipParams.as500(), thrust_headroom=1.25)
>>> b["T_main"]
(0.0, 25.0)
>>> planning_bounds(AirshipParams.as500(), altitude=(995.0, 1005.0))["altitude"]
(995.0, 1005.0)
"""

from __future__ import annotations

from ..errors import InputError
from ..params import AirshipParams
from ..validation import finite, positive

__all__ = ["planning_bounds"]


def planning_bounds(
    params: AirshipParams,
    *,
    thrust_headroom: float = 1.0,
    tilt_limit: float | None = None,
    altitude: tuple[float, float] | None = None,
) -> dict[str, tuple[float, float]]:
    """The bounds of every control of ``params`` (SI, rad), by layout name.

    Parameters
    ----------
    params : AirshipParams
        The airship; its :meth:`~airship_casadi.params.AirshipParams.channel_bounds` are the
        starting point.
    thrust_headroom : float
        Factor (>= 1) on the upper limit of ``T_main`` (default 1: the airship's).
    tilt_limit : float or None
        Largest ``|gamma|`` (rad, > 0, within the airship's range); None keeps the airship's.
    altitude : (float, float) or None
        An altitude band (low < high, m, within the range of the airship's atmosphere), returned
        under ``"altitude"``; None (default) adds none.

    Returns
    -------
    dict
        name -> (low, high): every control, and ``"altitude"`` if asked for.
    """
    headroom = positive("thrust_headroom", thrust_headroom)
    if headroom < 1.0:
        raise InputError(f"thrust_headroom must be >= 1 (a factor on the limit), got {headroom}")
    bounds = params.channel_bounds()
    lo, hi = bounds["T_main"]
    bounds["T_main"] = (lo, hi * headroom)
    if tilt_limit is not None:
        limit = positive("tilt_limit", tilt_limit, "rad")
        glo, ghi = bounds["gamma"]
        if limit > min(-glo, ghi):
            raise InputError(
                f"tilt_limit must be within the airship's gamma range ({glo}, {ghi}) rad, got "
                f"{limit}"
            )
        bounds["gamma"] = (-limit, limit)
    if altitude is not None:
        bounds["altitude"] = _altitude_band(params, altitude)
    return bounds


def _altitude_band(params: AirshipParams, band) -> tuple[float, float]:
    """The altitude band ``band`` (m) checked: two numbers, low < high, within the range of the
    atmosphere of ``params``."""
    try:
        lo, hi = (finite("altitude band", v, "m") for v in band)
    except (TypeError, ValueError):
        raise InputError(f"altitude must be a band (low, high) in m, got {band!r}") from None
    bottom, top = params.atmosphere.build(params.air_density).altitude_range
    if not bottom <= lo < hi <= top:
        raise InputError(
            f"altitude band (m) must satisfy {bottom:g} <= low < high <= {top:g} (the "
            f"atmosphere's range), got ({lo:g}, {hi:g})"
        )
    return (lo, hi)
