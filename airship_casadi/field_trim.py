"""Operating points in a steady wind field: the trim at a point of the field, and the
linearisation with the field's gradient included.

**Trim** (:func:`trim_in_field`). In a field that varies in space a flight condition is steady
only if the wind the airship meets does not change along its path: ``dW/dt = ∂W/∂t + G V_g = 0``
(e.g. level flight in a boundary layer, whose wind varies with height only). The trim is then the
ordinary trim (:class:`~airship_casadi.trim.Trimmer`) in the wind ``W(p)`` at the trim point, with
the gradient ``G(p)`` for a model with the hull-gradient term; :func:`trim_in_field` solves it
and checks that condition.

**Linearisation** (:class:`FieldLinearizer`). The wind input depends on the state through the
position and, by ``dW/dt = ∂W/∂t + G V_g``, the velocity, so the state matrix of the flight in
the field is the total derivative

    A = ∂f/∂x + ∂f/∂wind · ∂wind/∂x

(CasADi's AD of ``f(x, u, wind(x, t))``, :func:`~airship_casadi.wind_input.field_dynamics`): a
climb or a descent in a shear feels the wind change with altitude. ``B`` is ``∂f/∂u`` and ``E``
the response to the wind input itself, ``∂f/∂wind``, as for :class:`~airship_casadi.linearize.
Linearizer`.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from .batch import BatchEvaluator
from .codegen import compiled
from .errors import InputError, StateError
from .linearize import LinearModel
from .model import AirshipModel
from .settings import CodegenLike, CodegenOptions
from .trim import Trimmer, TrimResult, TrimSpec
from .wind.fields import WindField, as_field
from .wind_input import evaluate_wind_input, field_dynamics, wind_input

__all__ = ["trim_in_field", "hold_station", "FieldLinearizer", "STEADY_TOLERANCE"]

#: Largest wind rate along the trim's path (m/s^2) for it to count as steady.
STEADY_TOLERANCE = 1e-6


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
    field = as_field(field)
    point = np.array([north, east, -spec.altitude], dtype=float)
    W, _, G = field.evaluate(point, t)
    spec = dataclasses.replace(spec, wind=tuple(W[0]), wind_gradient=tuple(map(tuple, G[0])))
    result = trimmer.solve(spec, guess)
    model = trimmer.model
    x = result.x.copy()
    x[model.layout.state.slice("position")] = point
    wind = evaluate_wind_input(model, field, x, t)[0]
    rate = wind[model.layout.wind.slice("rate")]
    if np.max(np.abs(rate)) > STEADY_TOLERANCE:
        raise InputError(
            f"not a steady state in this wind field: along the trimmed path the wind changes at "
            f"dW/dt = {np.round(rate, 6).tolist()} m/s^2 (NED) at {point.tolist()} m; fly along "
            "the field's level sets (e.g. level flight in a boundary layer)"
        )
    return dataclasses.replace(result, x=x)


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


class FieldLinearizer:
    """A, B, E of ``f(x, u, wind(x, t))`` in the wind field ``field`` (module docstring), batched.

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
        if not isinstance(model, AirshipModel):
            raise TypeError(f"FieldLinearizer needs an AirshipModel, got {type(model).__name__}")
        self.model = model
        self.field = as_field(field)
        self.codegen = CodegenOptions.of(codegen)
        self._evaluator: BatchEvaluator | None = None

    def _function(self) -> ca.Function:
        m, field = self.model, self.field
        x, u, t = ca.SX.sym("x", m.nx), ca.SX.sym("u", m.nu), ca.SX.sym("t")
        p = ca.SX.sym("p", field.params().size)
        xdot = field_dynamics(m, field)(x, u, t, t, p)
        w = wind_input(m, field)(x, t, t, p)
        _, _, _, E = m.jacobians(x, u, w)
        return ca.Function(
            "field_linearization",
            [x, u, t, p],
            [xdot, ca.jacobian(xdot, x), ca.jacobian(xdot, u), E, w],
            ["x", "u", "t", "p"],
            ["xdot", "A", "B", "E", "wind"],
        )

    def at(self, X, U, t=0.0, fuel_fraction=None, description: str = "") -> LinearModel:
        """Linearise at N points ``X (N, nx)``, ``U (N, nu)`` at times ``t`` (N or one, s); single
        vectors count as N = 1 (SI, rad). ``fuel_fraction`` (N values) and ``description`` label
        the result.

        Returns
        -------
        LinearModel
            ``A`` with the field's gradient included; ``w0`` is the wind input at each point.
        """
        m = self.model
        X = np.atleast_2d(np.asarray(X, dtype=float))
        N = X.shape[0]
        if X.shape[1] != m.nx:
            raise StateError(f"X must have {m.nx} columns {list(m.state_names)}, got {X.shape[1]}")
        U = np.atleast_2d(np.asarray(U, dtype=float))
        U = np.broadcast_to(U, (N, m.nu)) if U.shape == (1, m.nu) else U
        if U.shape != (N, m.nu):
            raise InputError(f"U must have shape ({N}, {m.nu}) or ({m.nu},), got {U.shape}")
        times = np.broadcast_to(np.asarray(t, dtype=float).ravel(), (N,))
        for name, arr in (("X", X), ("U", U), ("t", times)):
            if not np.all(np.isfinite(arr)):
                raise (StateError if name == "X" else InputError)(f"{name} must be finite")
        if self._evaluator is None:
            self._evaluator = BatchEvaluator(compiled(self._function(), self.codegen))
        xdot, A, B, E, w = self._evaluator(X, U, times[:, None], self.field.params())
        return LinearModel(
            A=A.reshape(N, m.nx, m.nx),
            B=B.reshape(N, m.nx, m.nu),
            E=E.reshape(N, m.nx, m.nw),
            x0=X,
            u0=np.array(U),
            w0=w,
            xdot0=xdot,
            state_names=m.state_names,
            control_names=m.control_names,
            wind_names=m.wind_names,
            t=times.copy(),
            fuel_fraction=None if fuel_fraction is None else np.ravel(fuel_fraction),
            description=description or "points in a wind field",
        )
