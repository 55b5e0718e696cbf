"""Operating points in a steady wind field: the trim at a point of the field, holding station,
and the linearisation with the field's gradient included.

These are the wind-field forms of the plain API, which takes any field itself:
:func:`trim_in_field` is :meth:`Trimmer.solve(spec, wind=field, north=, east=, t=)
<airship_casadi.trim.Trimmer.solve>` (the trim in the wind at the point, checked steady along
its path: ``dW/dt = ∂W/∂t + G V_g = 0``), and :class:`FieldLinearizer` is
:class:`Linearizer(model, wind=field) <airship_casadi.linearize.Linearizer>` (the state matrix
``A = ∂f/∂x + ∂f/∂wind · ∂wind/∂x`` of ``f(x, u, wind(x, t))``). :func:`hold_station` builds
the request of a zero ground velocity in the field.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError
from .linearize import Linearizer, LinearModel
from .model import AirshipModel
from .settings import CodegenLike
from .trim import Trimmer, TrimResult, TrimSpec
from .trim.solver import STEADY_TOLERANCE
from .wind.fields import WindField, as_field

__all__ = ["trim_in_field", "hold_station", "FieldLinearizer", "STEADY_TOLERANCE"]


def trim_in_field(
    trimmer: Trimmer,
    spec: TrimSpec,
    field: WindField,
    north: float = 0.0,
    east: float = 0.0,
    t: float = 0.0,
    guess: TrimResult | None = None,
) -> TrimResult:
    """Trim ``spec`` at the point ``(north, east, -spec.altitude)`` of the steady field ``field``.

    Parameters
    ----------
    trimmer : Trimmer
        The trimmer of the airship (its model decides whether the hull-gradient term is on).
    spec : TrimSpec
        The request; its ``wind`` and ``wind_gradient`` are replaced by the field's at the point.
    field : WindField
        The wind field (or a profile or steady velocity:
        :func:`~airship_casadi.wind.fields.as_field`
        takes them).
    north, east : float
        Horizontal position of the trim point (NED, m); the altitude is ``spec.altitude``.
    t : float
        Time at which the field is taken (s).
    guess : TrimResult, optional
        Warm start (:meth:`~airship_casadi.trim.Trimmer.solve`).

    Returns
    -------
    TrimResult
        The trim, its state at the trim point; ``spec`` holds the field's wind and gradient there.

    Raises
    ------
    InputError
        If the trimmed flight is not steady in the field: the wind along its path changes faster
        than :data:`STEADY_TOLERANCE` (the message gives the rate).

    Examples
    --------
    >>> from airship_casadi import AirshipParams, Trimmer, TrimSpec
    >>> from airship_casadi.wind.fields import BoundaryLayer
    >>> layer = BoundaryLayer(speed=4.0, height=10.0, direction=0.0)  # towards north
    >>> spec = TrimSpec(
    ...     airspeed=12.0, flight_path_angle=0.0, free=("T_main", "delta_e"), altitude=40.0
    ... )
    >>> trim = trim_in_field(Trimmer(AirshipParams.as500()), spec, layer)
    >>> round(trim.spec.wind[0], 3)  # the boundary layer's wind at 40 m (m/s)
    4.876
    """
    return trimmer.solve(spec, guess, wind=field, north=north, east=east, t=t)


def hold_station(
    trimmer: Trimmer,
    field: WindField,
    north: float = 0.0,
    east: float = 0.0,
    altitude: float = 20.0,
    free: tuple[str, ...] = ("T_main", "delta_e"),
    t: float = 0.0,
    **spec,
) -> TrimResult:
    """Trim for holding station (ground velocity zero) at a point of the steady field ``field``.

    The airship faces the wind there: airspeed ``|W|``, heading against its horizontal part,
    air-path angle ``asin(Wz / |W|)`` (the air passes it at the wind's slope), so its ground
    velocity vanishes and the wind it meets does not change (``dW/dt = ∂W/∂t = 0``).

    Parameters
    ----------
    trimmer : Trimmer
        The trimmer of the airship.
    field : WindField
        The wind field, steady at ``t``; it must blow at the point.
    north, east, altitude : float
        The point (m; NED north and east, altitude = -z).
    free : tuple of str
        Controls (and masses) the trim chooses (:class:`~airship_casadi.trim.TrimSpec`).
    t : float
        Time at which the field is taken (s).
    **spec
        Further :class:`~airship_casadi.trim.TrimSpec` fields (``fuel_fraction``, ``controls``,
        ``bounds``, ``masses`` …).

    Returns
    -------
    TrimResult
        As :func:`trim_in_field`.
    """
    field = as_field(field)
    W = field([north, east, -altitude], t)[0]
    speed = float(np.linalg.norm(W))
    if speed < 1e-3 or np.hypot(W[0], W[1]) < 1e-3:
        raise InputError(
            f"holding station needs a horizontal wind at the point, got W = {W.tolist()} m/s"
        )
    request = TrimSpec(
        airspeed=speed,
        flight_path_angle=float(np.arcsin(W[2] / speed)),
        heading=float(np.arctan2(-W[1], -W[0])),
        free=free,
        altitude=altitude,
        **spec,
    )
    return trim_in_field(trimmer, request, field, north, east, t)


class FieldLinearizer(Linearizer):
    """A, B, E of ``f(x, u, wind(x, t))`` in the wind field ``field``, batched:
    :class:`~airship_casadi.linearize.Linearizer` with ``wind=field``, whose :meth:`at` takes the
    times of the points in third place.

    Parameters
    ----------
    model : AirshipModel
        The model to linearise.
    field : WindField
        The wind field (or a profile or steady velocity).
    codegen : CodegenOptions, bool or "auto"
        Compile the Jacobians (:class:`~airship_casadi.settings.CodegenOptions`; default off).

    Examples
    --------
    >>> import numpy as np
    >>> from airship_casadi import AirshipModel, AirshipParams
    >>> from airship_casadi.wind.fields import BoundaryLayer
    >>> model = AirshipModel(AirshipParams.as500())
    >>> x = model.hover_state(40.0)
    >>> x[model.index("u")] = 10.0
    >>> lm = FieldLinearizer(model, BoundaryLayer(4.0)).at(x, model.controls(T_main=10.0))
    >>> bool(lm.A[0, model.index("u"), model.index("z")] != 0)  # the wind changes with height
    True
    """

    def __init__(self, model: AirshipModel, field: WindField, codegen: CodegenLike = False):
        super().__init__(model, codegen, wind=as_field(field))

    def at(self, X, U, t=0.0, fuel_fraction=None, description: str = "") -> LinearModel:
        """Linearise at N points ``X (N, nx)``, ``U (N, nu)`` at times ``t`` (N or one, s); single
        vectors count as N = 1 (SI, rad). ``fuel_fraction`` (N values) and ``description`` label
        the result.

        Returns
        -------
        LinearModel
            ``A`` with the field's gradient included; ``w0`` is the wind input at each point.
        """
        return super().at(
            X,
            U,
            t=t,
            fuel_fraction=fuel_fraction,
            description=description or "points in a wind field",
        )
