"""The wind gradient over the hull: the first-order effect of a non-uniform wind on the
aerodynamic loads (the choice and its range of validity: ``docs/model.md``, "Wind gradient over
the hull").

The paper's aerodynamic force ``A0`` and moment ``M0`` (Eqs. 22, 29) are functions of the air
velocity at the CV alone. In a wind that varies in space the air velocity differs along the
hull; for a slender hull along body x, to first order in the gradient, what matters is the
derivative of the wind along the hull axis (Etkin's equivalent air-mass rotation ``q_g =
-∂w_g/∂x``, ``r_g = ∂v_g/∂x``). The loads are therefore lumped at two stations on the hull axis,
the *nose* at ``x_n`` and the *tail* (fins) at ``x_t``: the side and normal forces ``Y``, ``Z``
of the paper split exactly into shares at the two stations that reproduce ``Y``, ``Z`` and the
yawing and pitching moments ``N``, ``M`` about the CV,

    Z_n = (-M - x_t Z) / (x_n - x_t),   Z_t = (M + x_n Z) / (x_n - x_t)
    Y_n = ( N - x_t Y) / (x_n - x_t),   Y_t = (x_n Y - N) / (x_n - x_t)

and each share is evaluated with the air velocity at its station,

    U_k = U - x_k g      (g = R G R^T e_x: body components of ∂W/∂(body x))

(plus ``ω × r_k`` with ``body_rates=True``). The correction added to ``A0``, ``M0`` is the
difference of the station loads from their values at ``U``; it vanishes in a uniform wind. The
axial force ``X`` and the rolling moment ``L`` stay at the CV, unchanged.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca

from ..errors import InputError
from ..validation import finite

__all__ = ["HullGradient", "NOSE_FRACTION", "TAIL_FRACTION"]

#: Default nose station, as a fraction of the hull length ``ref_length`` ahead of the CV: the
#: centroid of the forward (positive) slender-body load, ahead of the maximum section.
NOSE_FRACTION = 0.3
#: Default tail station, as a fraction of ``ref_length`` behind the CV: the fins (the AS500's tail
#: propeller sits at -0.42 ``ref_length``).
TAIL_FRACTION = 0.4


@dataclass(frozen=True)
class HullGradient:
    """The two-station model of the wind gradient over the hull (module docstring).

    Parameters
    ----------
    nose : float
        Body-x of the nose station (m), ahead of ``tail``.
    tail : float
        Body-x of the tail (fin) station (m).
    body_rates : bool
        Also add the body's own rotation to the station velocities (``U_k = U + ω × r_k - x_k
        g``). This gives the paper's model a pitch and yaw damping it does not have, so it
        changes the dynamics in a uniform wind too; off by default.

    Examples
    --------
    >>> from airship_casadi import AirshipParams
    >>> HullGradient.default(AirshipParams.as500())
    HullGradient(nose=2.34, tail=-3.12, body_rates=False)
    """

    nose: float
    tail: float
    body_rates: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "nose", finite("hull_gradient nose", self.nose, "m"))
        object.__setattr__(self, "tail", finite("hull_gradient tail", self.tail, "m"))
        if not self.nose > self.tail:
            raise InputError(
                f"hull_gradient nose must lie ahead of tail ({self.tail} m), got {self.nose}"
            )
        if not isinstance(self.body_rates, bool):
            raise InputError(f"hull_gradient body_rates must be a bool, got {self.body_rates!r}")

    @classmethod
    def default(cls, params) -> HullGradient:
        """The default stations of the airship ``params`` (an
        :class:`~airship_casadi.params.AirshipParams`): ``nose = NOSE_FRACTION * ref_length``,
        ``tail = -TAIL_FRACTION * ref_length`` (m)."""
        length = params.ref_length
        return cls(round(NOSE_FRACTION * length, 12), round(-TAIL_FRACTION * length, 12))

    @classmethod
    def of(cls, value, params) -> HullGradient | None:
        """The switch ``value`` as a model: ``None``/``False`` (off), ``True`` (the
        :meth:`default` stations of ``params``) or a :class:`HullGradient`."""
        if value is None or value is False:
            return None
        if value is True:
            return cls.default(params)
        if isinstance(value, cls):
            return value
        raise InputError(
            f"hull_gradient must be None, True, False or a HullGradient, got {value!r}"
        )

    def _shares(self, force, moment):
        """``(Y, Z)`` at the nose and at the tail from the loads about the CV (module
        docstring)."""
        xn, xt = self.nose, self.tail
        d = xn - xt
        nose = ((moment[2] - xt * force[1]) / d, (-moment[1] - xt * force[2]) / d)
        tail = ((xn * force[1] - moment[2]) / d, (moment[1] + xn * force[2]) / d)
        return nose, tail

    def loads(
        self,
        aero: Callable,
        U,
        omega,
        gradient_body,
    ):
        """The correction of the aerodynamic force and moment about the CV for the wind gradient.

        Parameters
        ----------
        aero : callable
            ``aero(U) -> (force, moment)``: the paper's aerodynamic force (N) and moment about
            the CV (N m), body axes, for the air velocity ``U`` (m/s, body axes), the control
            surfaces held.
        U : casadi 3-vector
            Velocity of the CV relative to the air, body axes (m/s).
        omega : casadi 3-vector
            Body rates (rad/s); used with ``body_rates``.
        gradient_body : casadi 3x3
            Wind gradient in body axes, ``R G R^T`` (1/s).

        Returns
        -------
        (dF, dM) : two casadi 3-vectors
            Force (N) and moment about the CV (N m), body axes, to add to ``A0``, ``M0``.
        """
        g = gradient_body[:, 0]  # the wind's derivative along the hull axis, body axes
        at_cv = self._shares(*aero(U))
        dF, dM = ca.SX.zeros(3), ca.SX.zeros(3)
        for k, x in enumerate((self.nose, self.tail)):
            Uk = U - x * g
            if self.body_rates:
                Uk = Uk + ca.cross(omega, ca.vertcat(x, 0, 0))
            Y, Z = self._shares(*aero(Uk))[k]
            dY, dZ = Y - at_cv[k][0], Z - at_cv[k][1]
            dF = dF + ca.vertcat(0, dY, dZ)
            dM = dM + ca.vertcat(0, -x * dZ, x * dY)  # r_k x (0, dY, dZ), r_k = (x, 0, 0)
        return dF, dM
