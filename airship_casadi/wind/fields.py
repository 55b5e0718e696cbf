"""Wind fields: the wind velocity W(p, t) (NED, m/s) as a CasADi expression of the NED position
``p`` (m) and time ``t`` (s).

A field gives its value; the derivatives the equations of motion need are CasADi's own (AD of the
expression): the time partial ∂W/∂t and the gradient ``G = ∂W/∂p`` (3x3, ``G[i, j] = ∂W_i/∂p_j``,
1/s). Along a flight with ground velocity ``V_g`` (NED) the wind rate the airship meets is

    dW/dt = ∂W/∂t + G V_g

which the simulation layer forms from the state (:mod:`airship_casadi.wind_input`). A time
profile of :mod:`airship_casadi.wind` is the field that does not depend on position
(:class:`UniformWind`; its analytic rate is used for ∂W/∂t, so it gives the profile's numbers
exactly). Fields add (``+``), with each other and with profiles.

* :class:`UniformWind` — a time profile (steady, 1-cosine gust, step, ramp, Dryden, sums)
  everywhere.
* :class:`BoundaryLayer` — the atmospheric boundary layer: a horizontal wind of ``speed`` at
  ``height`` blowing towards the azimuth ``direction``, scaled with altitude ``h`` by the power
  law ``(h / height)^exponent`` or the logarithmic law ``ln(h / z0) / ln(height / z0)``; held
  at its value at ``floor`` below that height.
* :class:`LinearShear` — ``W = velocity + gradient (p - origin)`` with a constant gradient.
* :class:`ShearLine` — a front: ``before`` on one side of a vertical plane, ``after`` on the
  other, blended by ``(1 + tanh(d / width)) / 2`` over the signed distance ``d`` from the plane
  (which may move along its normal).
* :class:`Downburst` — the axisymmetric stagnation-flow downburst of Oseguera & Bowles
  (NASA TM-100632, 1988): a downflow core spreading into a radial outflow near the ground;
  divergence-free.
* :class:`ThermalColumn` — a vertical Gaussian updraft, uniform in height; divergence-free.
* :class:`DrydenField` — MIL-F-8785C low-altitude Dryden turbulence whose intensities and scale
  lengths follow the current altitude (the time profile
  :class:`~airship_casadi.wind.DrydenTurbulence` holds those of one altitude).

Every field keeps its numbers out of the expression as a parameter vector (as the time
profiles do, :mod:`airship_casadi.profiles`): fields with equal :meth:`~WindField.structure` share
one expression graph and so one integrator. Non-smooth times (:meth:`~WindField.breakpoints`) and
the piece-selecting time ``tb`` are those of the time profiles inside; the spatial fields are
smooth except where a boundary layer meets its ``floor``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Hashable, Sequence
from functools import cached_property

import casadi as ca
import numpy as np

from ..errors import InputError
from ..validation import choice, finite, nonnegative, positive, vector
from .profiles import (
    DRYDEN_MAX_MODES,
    DRYDEN_MAX_W20,
    FT,
    LOW_ALTITUDE_RANGE,
    WindProfile,
    as_wind,
    dryden_psd_of,
    low_altitude_scales,
)

__all__ = [
    "WindField",
    "UniformWind",
    "BoundaryLayer",
    "LinearShear",
    "ShearLine",
    "Downburst",
    "ThermalColumn",
    "DrydenField",
    "SumField",
    "as_field",
    "BOUNDARY_LAWS",
]

#: Laws of :class:`BoundaryLayer`.
BOUNDARY_LAWS = ("power", "log")


def _horizontal(direction):
    """Unit NED vector of the horizontal azimuth ``direction`` (rad, clockwise from north)."""
    return ca.vertcat(ca.cos(direction), ca.sin(direction), 0)


def _altitude(pos):
    return -pos[2]


class WindField(ABC):
    """A wind velocity field W(p, t) (NED, m/s) of the NED position ``p`` (m) and time ``t`` (s),
    usable inside CasADi integrators; fields (and time profiles) add with ``+``."""

    @abstractmethod
    def params(self) -> np.ndarray:
        """The numbers of this field, in the order :meth:`velocity` reads them."""

    @abstractmethod
    def structure(self) -> Hashable:
        """A hashable key: fields with equal keys share one expression graph (and integrator)."""

    @abstractmethod
    def velocity(self, pos, t, p, tb):
        """W (3 x 1, NED, m/s) as a CasADi expression of the position ``pos`` (3 x 1, NED, m), the
        time ``t`` (s), the parameters ``p`` and the piece-selecting time ``tb`` (s; see
        :class:`~airship_casadi.profiles.TimeProfile`)."""

    def rates(self, pos, t, p, tb):
        """``(W, ∂W/∂t)`` (NED; m/s, m/s^2); the time partial is CasADi's derivative of
        :meth:`velocity` (``t`` must be a symbol). ``pos``, ``t``, ``p``, ``tb`` as there."""
        value = self.velocity(pos, t, p, tb)
        return value, ca.jacobian(value, t)

    def breakpoints(self) -> tuple[float, ...]:
        """Times (s) at which the field is not smooth in time (default: none)."""
        return ()

    @property
    def uniform(self) -> bool:
        """Whether the field is the same everywhere (its gradient is structurally zero)."""
        return self.function.sparsity_out(2).nnz() == 0

    @cached_property
    def function(self) -> ca.Function:
        """``wind_field(pos, t, tb, p) -> (W, W_t, G)``: the velocity (NED, m/s), its time partial
        (m/s^2) and its gradient ``G[i, j] = ∂W_i/∂p_j`` (1/s), by CasADi's AD; built once."""
        pos, t, tb = ca.SX.sym("pos", 3), ca.SX.sym("t"), ca.SX.sym("tb")
        p = ca.SX.sym("p", self.params().size)
        value, rate = self.rates(pos, t, p, tb)
        return ca.Function(
            "wind_field",
            [pos, t, tb, p],
            [value, rate, ca.jacobian(value, pos)],
            ["pos", "t", "tb", "p"],
            ["W", "W_t", "G"],
        )

    def evaluate(self, positions, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The field at ``positions`` (``(N, 3)`` or ``(3,)``, NED, m) and times ``t`` (``N`` or
        one, s).

        Returns
        -------
        (W, W_t, G)
            Arrays ``(N, 3)`` (m/s), ``(N, 3)`` (m/s^2) and ``(N, 3, 3)`` (1/s, ``G[k, i, j] =
            ∂W_i/∂p_j``).
        """
        pos = np.atleast_2d(np.asarray(positions, dtype=float))
        if pos.shape[1] != 3:
            raise InputError(f"positions must have 3 columns (north, east, down), got {pos.shape}")
        t = np.broadcast_to(np.asarray(t, dtype=float).ravel(), (pos.shape[0],))
        n = pos.shape[0]
        W, Wt, G = self.function.map(n)(pos.T, t[None, :], t[None, :], self.params())
        G = np.asarray(G).reshape(3, n, 3)  # G (3, 3n): block k holds the gradient at point k
        return np.asarray(W).T, np.asarray(Wt).T, np.transpose(G, (1, 0, 2))

    def __call__(self, positions, t) -> np.ndarray:
        """Velocity (NED, m/s) at ``positions`` (``(N, 3)``, m) and times ``t`` (s), ``(N, 3)``."""
        return self.evaluate(positions, t)[0]

    def __add__(self, other) -> SumField:
        if not isinstance(other, (WindField, WindProfile)):
            return NotImplemented
        return SumField([self, other])

    def __radd__(self, other) -> SumField:
        if not isinstance(other, WindProfile):
            return NotImplemented
        return SumField([other, self])


class UniformWind(WindField):
    """The time profile ``profile`` (a :class:`~airship_casadi.wind.WindProfile`) everywhere; its
    analytic rate is the time partial, so the field reproduces the profile exactly."""

    def __init__(self, profile: WindProfile):
        if not isinstance(profile, WindProfile):
            raise InputError(f"UniformWind needs a WindProfile, got {type(profile).__name__}")
        self.profile = profile

    def params(self) -> np.ndarray:
        return self.profile.params()

    def structure(self) -> Hashable:
        return ("uniform", self.profile.structure())

    def velocity(self, pos, t, p, tb):
        return self.profile.expr(t, p, tb)[0]

    def rates(self, pos, t, p, tb):
        return self.profile.expr(t, p, tb)

    def breakpoints(self) -> tuple[float, ...]:
        return self.profile.breakpoints()


class BoundaryLayer(WindField):
    """The atmospheric boundary layer: a horizontal wind whose speed grows with altitude.

    ``W(h) = speed * shape(h) * [cos(direction), sin(direction), 0]`` (NED) at altitude
    ``h = -z`` with ``shape = (h_e / height)^exponent`` (``law="power"``) or
    ``ln(h_e / roughness) / ln(height / roughness)`` (``law="log"``), ``h_e = max(h, floor)``.

    Parameters
    ----------
    speed : float
        Wind speed at the reference height (m/s, >= 0).
    height : float
        Reference height (m, > 0), e.g. 10 m.
    direction : float
        Azimuth the wind blows **towards** (rad, clockwise from north: 0 towards north, pi/2
        towards east); a wind from the north has ``direction = pi``.
    law : str
        ``"power"`` or ``"log"``.
    exponent : float
        Power-law exponent (>= 0; 1/7 over open terrain), used by ``law="power"``.
    roughness : float
        Roughness length z0 (m, > 0; 0.03 m over open terrain), used by ``law="log"``.
    floor : float
        Altitude (m, > 0; above ``roughness`` for the log law) below which the wind keeps its
        value there: the profiles are singular at the ground.
    """

    def __init__(
        self,
        speed: float,
        height: float = 10.0,
        direction: float = 0.0,
        law: str = "power",
        exponent: float = 1.0 / 7.0,
        roughness: float = 0.03,
        floor: float = 1.0,
    ):
        self.speed = nonnegative("boundary_layer speed", speed, "m/s")
        self.height = positive("boundary_layer height", height, "m")
        self.direction = finite("boundary_layer direction", direction, "rad")
        self.law = choice("boundary_layer law", law, BOUNDARY_LAWS)
        self.exponent = nonnegative("boundary_layer exponent", exponent)
        self.roughness = positive("boundary_layer roughness", roughness, "m")
        self.floor = positive("boundary_layer floor", floor, "m")
        if self.law == "log" and not (self.floor > self.roughness and self.height > self.roughness):
            raise InputError(
                f"boundary_layer floor ({self.floor} m) and height ({self.height} m) must exceed "
                f"the roughness length ({self.roughness} m) for the log law"
            )

    def params(self) -> np.ndarray:
        shape = self.exponent if self.law == "power" else self.roughness
        return np.array([self.speed, self.height, self.direction, shape, self.floor])

    def structure(self) -> Hashable:
        return ("boundary layer", self.law)

    def velocity(self, pos, t, p, tb):
        speed, height, direction, shape, floor = (p[i] for i in range(5))
        h = ca.fmax(_altitude(pos), floor)
        if self.law == "power":
            scale = (h / height) ** shape
        else:
            scale = ca.log(h / shape) / ca.log(height / shape)
        return speed * scale * _horizontal(direction)


class LinearShear(WindField):
    """A wind that varies linearly in space: ``W = velocity + gradient (p - origin)``.

    Parameters
    ----------
    gradient : 3x3 nested sequence
        ``gradient[i][j] = ∂W_i/∂p_j`` (1/s; NED: i, j over north, east, down). E.g. a wind
        towards north growing by 0.05 m/s per metre of height is ``[[0, 0, -0.05], [0, 0, 0],
        [0, 0, 0]]`` (height is -z).
    velocity : 3 floats
        Wind at ``origin`` (NED, m/s).
    origin : 3 floats
        Reference point (NED, m).
    """

    def __init__(
        self,
        gradient: Sequence[Sequence[float]],
        velocity: Sequence[float] = (0.0, 0.0, 0.0),
        origin: Sequence[float] = (0.0, 0.0, 0.0),
    ):
        try:
            rows = [vector(f"linear_shear gradient[{i}]", r, 3) for i, r in enumerate(gradient)]
        except TypeError:
            raise InputError(
                f"linear_shear gradient must be a 3x3 list of numbers (1/s), got {gradient!r}"
            ) from None
        if len(rows) != 3:
            raise InputError(f"linear_shear gradient must have 3 rows, got {len(rows)}")
        self.gradient = np.array(rows)
        self.velocity0 = vector("linear_shear velocity", velocity, 3)
        self.origin = vector("linear_shear origin", origin, 3)

    def params(self) -> np.ndarray:
        return np.r_[self.gradient.ravel(), self.velocity0, self.origin]

    def structure(self) -> Hashable:
        return ("linear shear",)

    def velocity(self, pos, t, p, tb):
        G = ca.reshape(p[0:9], 3, 3).T  # row-major from the flat parameters
        return p[9:12] + G @ (pos - p[12:15])


class ShearLine(WindField):
    """A horizontal shear line (a front): the wind changes from ``before`` to ``after`` across a
    vertical plane.

    ``W = before + (after - before) (1 + tanh(d / width)) / 2`` with the signed distance
    ``d = n . (north, east) - offset - speed t`` from the plane of horizontal unit normal
    ``n = (cos normal, sin normal)``: ``after`` holds on the side ``n`` points to.

    Parameters
    ----------
    before, after : 3 floats
        Wind behind and ahead of the plane (NED, m/s).
    normal : float
        Azimuth of the plane's normal (rad, clockwise from north).
    offset : float
        Distance of the plane from the NED origin along the normal at ``t = 0`` (m).
    width : float
        Thickness scale of the transition (m, > 0): 76 % of the change within ``±width``.
    speed : float
        Speed of the plane along its normal (m/s; a moving front).
    """

    def __init__(
        self,
        before: Sequence[float],
        after: Sequence[float],
        normal: float = 0.0,
        offset: float = 0.0,
        width: float = 50.0,
        speed: float = 0.0,
    ):
        self.before = vector("shear_line before", before, 3)
        self.after = vector("shear_line after", after, 3)
        self.normal = finite("shear_line normal", normal, "rad")
        self.offset = finite("shear_line offset", offset, "m")
        self.width = positive("shear_line width", width, "m")
        self.speed = finite("shear_line speed", speed, "m/s")

    def params(self) -> np.ndarray:
        return np.r_[self.before, self.after, self.normal, self.offset, self.width, self.speed]

    def structure(self) -> Hashable:
        return ("shear line",)

    def velocity(self, pos, t, p, tb):
        before, after = p[0:3], p[3:6]
        normal, offset, width, speed = p[6], p[7], p[8], p[9]
        d = ca.cos(normal) * pos[0] + ca.sin(normal) * pos[1] - offset - speed * t
        return before + (after - before) * 0.5 * (1 + ca.tanh(d / width))


def _radial(pos, p):
    """Horizontal offset (north, east) from the centre ``p[0:2]`` and ``s = r^2 / R^2``."""
    offset = ca.vertcat(pos[0] - p[0], pos[1] - p[1])
    return offset, ca.sumsqr(offset) / p[2] ** 2


class Downburst(WindField):
    """An axisymmetric downburst: a downflow core that spreads into a radial outflow near the
    ground (the stagnation-flow model of Oseguera & Bowles, NASA TM-100632, 1988).

    With ``r`` the horizontal distance from ``center``, ``s = r^2 / radius^2``, altitude ``h``
    and ``g(h) = exp(-h / outflow_depth) - exp(-h / ground_layer)``::

        radial outflow   u_r = (lambda radius^2 / (2 r)) (1 - exp(-s)) g(h)
        downflow         w   = lambda exp(-s) [outflow_depth (1 - exp(-h/outflow_depth))
                                               - ground_layer (1 - exp(-h/ground_layer))]

    (NED ``Wz = w``, down positive), which satisfies continuity exactly; ``lambda =
    core_speed / (outflow_depth - ground_layer)`` makes the downflow at the centre tend to
    ``core_speed`` high above the ground. The field is 0 at the ground (``h = 0``).

    Parameters
    ----------
    center : 2 floats
        Horizontal position of the axis (north, east; m).
    radius : float
        Core radius R (m, > 0).
    core_speed : float
        Downflow at the centre far above the ground (m/s; > 0 down, < 0 gives an updraft).
    outflow_depth : float
        Height scale z* of the outflow (m, > ``ground_layer``).
    ground_layer : float
        Thickness scale of the ground layer (m, > 0).
    """

    def __init__(
        self,
        center: Sequence[float] = (0.0, 0.0),
        radius: float = 500.0,
        core_speed: float = 10.0,
        outflow_depth: float = 200.0,
        ground_layer: float = 20.0,
    ):
        self.center = vector("downburst center", center, 2)
        self.radius = positive("downburst radius", radius, "m")
        self.core_speed = finite("downburst core_speed", core_speed, "m/s")
        self.outflow_depth = positive("downburst outflow_depth", outflow_depth, "m")
        self.ground_layer = positive("downburst ground_layer", ground_layer, "m")
        if self.outflow_depth <= self.ground_layer:
            raise InputError(
                f"downburst outflow_depth must be > ground_layer ({self.ground_layer} m), got "
                f"{self.outflow_depth}"
            )

    def params(self) -> np.ndarray:
        return np.r_[
            self.center, self.radius, self.core_speed, self.outflow_depth, self.ground_layer
        ]

    def structure(self) -> Hashable:
        return ("downburst",)

    def velocity(self, pos, t, p, tb):
        offset, s = _radial(pos, p)
        core, zs, eps = p[3], p[4], p[5]
        lam = core / (zs - eps)
        h = _altitude(pos)
        g = ca.exp(-h / zs) - ca.exp(-h / eps)
        # (1 - exp(-s)) / s, smooth through the axis (series below s = 1e-6: error ~ s^2 / 6)
        phi = ca.if_else(s > 1e-6, -ca.expm1(-s) / ca.fmax(s, 1e-6), 1 - s / 2)
        horizontal = 0.5 * lam * phi * g * offset  # u_r / r times the offset
        down = lam * ca.exp(-s) * (-zs * ca.expm1(-h / zs) + eps * ca.expm1(-h / eps))
        return ca.vertcat(horizontal, down)


class ThermalColumn(WindField):
    """A thermal: the vertical updraft ``updraft exp(-r^2 / radius^2)`` (NED ``Wz`` = minus
    that), uniform in height, at horizontal distance ``r`` from ``center``; divergence-free.

    Parameters
    ----------
    center : 2 floats
        Horizontal position of the axis (north, east; m).
    radius : float
        Radius R (m, > 0).
    updraft : float
        Upward speed on the axis (m/s; < 0 for a sinking column).
    """

    def __init__(
        self, center: Sequence[float] = (0.0, 0.0), radius: float = 100.0, updraft: float = 2.0
    ):
        self.center = vector("thermal center", center, 2)
        self.radius = positive("thermal radius", radius, "m")
        self.updraft = finite("thermal updraft", updraft, "m/s")

    def params(self) -> np.ndarray:
        return np.r_[self.center, self.radius, self.updraft]

    def structure(self) -> Hashable:
        return ("thermal",)

    def velocity(self, pos, t, p, tb):
        _, s = _radial(pos, p)
        return ca.vertcat(0, 0, -p[3] * ca.exp(-s))


#: Sinusoids per decade of frequency of the frozen Dryden model (64 over its 5 decades), kept by
#: :class:`DrydenField` over its wider range.
_MODES_PER_DECADE = 64 / 5


class DrydenField(WindField):
    """MIL-F-8785C low-altitude Dryden turbulence whose intensities and scale lengths follow the
    current altitude ``h = -z`` of the airship.

    Per NED axis i (north: the longitudinal spectrum ``u``; east, down: ``v``, ``w``)::

        W_i(p, t) = sum_k A_ik(h) cos(w_ik t + phi_ik)
        A_ik(h)^2 = 2 Phi_i(w_ik; sigma_i(h), L_i(h), V) dw_ik

    with ``sigma_i(h)``, ``L_i(h)`` of :func:`~airship_casadi.wind.profiles.low_altitude_scales`
    and ``Phi_i`` the Dryden PSD (:func:`~airship_casadi.wind.dryden_psd`), frozen turbulence
    flown through at ``airspeed`` V. The frequencies ``w_ik`` (log-spaced midpoints of bins of
    width ``dw_ik``) and the seeded phases ``phi_ik`` are fixed; only the amplitudes depend on
    the altitude. So at every altitude the wind is a realisation of the Dryden spectrum of that
    altitude, and a change of altitude changes the spectrum's shape without a jump of phase (a
    frequency that followed ``V / L(h)`` would turn its phase ``w(h) t`` by ever larger angles
    per metre as ``t`` grows). The grid of axis i covers ``[1e-3 V / L_i(high), 1e2 V /
    L_i(centre)]``, ``centre`` the band's geometric centre (the start altitude for the band of
    :func:`~airship_casadi.control.conditions.altitude_band`): there and above it the frozen
    model's normalised range ``[1e-3, 1e2] V / L``, below it up to ``1e2 L(h) / L(centre)`` —
    so the highest frequency, which sets the integrator's step, is the frozen model's at the
    centre (a grid up to ``1e2 V / L(low)`` doubled it and the run time for the default band).

    The altitude is held within ``altitudes`` (the band, inside the low-altitude model's
    :data:`~airship_casadi.wind.profiles.LOW_ALTITUDE_RANGE`, 10–1000 ft): outside it the
    scales of its nearer end are used (the model is not defined outside 10–1000 ft, and the
    grid would not cover the spectrum). The gradient ``∂W/∂z`` is CasADi's derivative of the
    amplitudes in ``h`` (zero outside the band).

    Parameters
    ----------
    wind_speed_20ft : float
        W20, the wind speed at 20 ft (m/s, in (0, :data:`~airship_casadi.wind.DRYDEN_MAX_W20`]).
    airspeed : float
        Speed through the frozen turbulence (m/s, > 0).
    altitudes : (float, float)
        The altitude band (m) whose scales the field follows, ``low <= high``.
    seed : int
        Seed of the random phases (>= 0).
    n_modes : int, optional
        Sinusoids per axis (default: the frozen model's 12.8 per decade over the grid's range,
        at most :data:`~airship_casadi.wind.DRYDEN_MAX_MODES`).

    Examples
    --------
    >>> f = DrydenField(5.0, 20.0, (10.0, 40.0), seed=1)
    >>> f.n_modes, [round(float(s), 3) for s in f.scales(20.0)[:2]]
    (68, [0.899, 0.5])
    """

    def __init__(
        self,
        wind_speed_20ft: float,
        airspeed: float,
        altitudes: tuple[float, float],
        seed: int = 0,
        n_modes: int | None = None,
    ):
        self.w20 = positive("dryden wind_speed_20ft (W20)", wind_speed_20ft, "m/s")
        if self.w20 > DRYDEN_MAX_W20:
            raise InputError(
                f"dryden wind_speed_20ft (W20) must be in (0, {DRYDEN_MAX_W20:g}] m/s, got "
                f"{self.w20}"
            )
        self.airspeed = positive("dryden airspeed", airspeed, "m/s")
        lo, hi = vector("dryden altitudes", altitudes, 2)
        bottom, top = LOW_ALTITUDE_RANGE
        if not bottom * (1 - 1e-12) <= lo <= hi <= top * (1 + 1e-12):
            raise InputError(
                f"dryden altitudes must be (low, high) with {bottom:.2f} m <= low <= high <= "
                f"{top:.1f} m (the low-altitude model's 10-1000 ft), got {[lo, hi]}"
            )
        self.altitudes = (float(lo), float(hi))
        if not (isinstance(seed, (int, np.integer)) and seed >= 0):
            raise InputError(f"dryden seed must be an integer >= 0, got {seed!r}")
        self.seed = int(seed)
        centre = math.sqrt(lo * hi)
        lengths = np.array([self.scales(h)[2:] for h in (centre, hi)])  # rows: centre, high
        length = np.array([lengths[:, 0], lengths[:, 0], lengths[:, 1]])  # axes x (centre, high)
        start = 1e-3 * self.airspeed / length[:, 1]
        stop = 1e2 * self.airspeed / length[:, 0]
        if n_modes is None:
            decades = float(np.log10(stop / start).max())
            n_modes = min(DRYDEN_MAX_MODES, math.ceil(_MODES_PER_DECADE * decades))
        if not (isinstance(n_modes, (int, np.integer)) and 2 <= n_modes <= DRYDEN_MAX_MODES):
            raise InputError(
                f"dryden n_modes must be an integer in [2, {DRYDEN_MAX_MODES}], got {n_modes!r}"
            )
        self.n_modes = int(n_modes)
        edges = np.array([np.geomspace(a, b, self.n_modes + 1) for a, b in zip(start, stop)])
        self.frequencies = np.sqrt(edges[:, :-1] * edges[:, 1:])
        self.widths = np.diff(edges, axis=1)
        self.phases = np.random.default_rng(self.seed).uniform(0, 2 * np.pi, (3, self.n_modes))

    def scales(self, altitude):
        """``(sigma_u, sigma_w, L_u, L_w)`` (m/s, m) at ``altitude`` (m; a number or a CasADi
        expression), held within the band."""
        lo, hi = self.altitudes
        if isinstance(altitude, (ca.SX, ca.MX)):
            h = ca.fmin(ca.fmax(altitude, lo), hi)
        else:
            h = min(max(float(altitude), lo), hi)
        return low_altitude_scales(h / FT, self.w20)

    def amplitudes(self, altitude: float) -> np.ndarray:
        """The amplitudes ``A_ik`` (m/s, ``(3, n_modes)``) at ``altitude`` (m)."""
        su, sw, lu, lw = self.scales(altitude)
        return np.array(
            [
                np.sqrt(2 * self._psd(i, self.frequencies[i], su, sw, lu, lw) * self.widths[i])
                for i in range(3)
            ]
        )

    def _psd(self, i, freq, su, sw, lu, lw):
        sigma, length = (su, lu) if i < 2 else (sw, lw)
        return dryden_psd_of(length * freq / self.airspeed, sigma, length, self.airspeed, "uvw"[i])

    def params(self) -> np.ndarray:
        return np.r_[
            self.w20,
            self.airspeed,
            self.altitudes,
            self.frequencies.ravel(),
            self.widths.ravel(),
            self.phases.ravel(),
        ]

    def structure(self) -> Hashable:
        return ("dryden field", self.n_modes)

    def velocity(self, pos, t, p, tb):
        n = self.n_modes
        w20, airspeed, lo, hi = p[0], p[1], p[2], p[3]
        grid = [ca.reshape(p[4 + j * 3 * n : 4 + (j + 1) * 3 * n], n, 3).T for j in range(3)]
        freq, width, phase = grid  # (3, n) each, row-major from the flat parameters
        h = ca.fmin(ca.fmax(_altitude(pos), lo), hi)
        su, sw, lu, lw = low_altitude_scales(h / FT, w20)
        axes = []
        for i, comp in enumerate("uvw"):
            sigma, length = (su, lu) if i < 2 else (sw, lw)
            f = freq[i, :]
            psd = dryden_psd_of(length * f / airspeed, sigma, length, airspeed, comp)
            amp = ca.sqrt(2 * psd * width[i, :])
            axes.append(ca.sum2(amp * ca.cos(f * t + phase[i, :])))
        return ca.vertcat(*axes)


class SumField(WindField):
    """The sum of several fields: ``parts`` (WindField or WindProfile objects; profiles become
    :class:`UniformWind`, nested sums are flattened)."""

    def __init__(self, parts: Sequence[WindField | WindProfile]):
        flat: list[WindField] = []
        for part in parts:
            if isinstance(part, WindProfile):
                part = UniformWind(part)
            if not isinstance(part, WindField):
                raise InputError(
                    f"wind field parts must be WindField or WindProfile objects, got "
                    f"{type(part).__name__}"
                )
            flat += part.parts if isinstance(part, SumField) else [part]
        if not flat:
            raise InputError("a sum of wind fields needs at least one part")
        self.parts = flat

    def params(self) -> np.ndarray:
        return np.concatenate([p.params() for p in self.parts])

    def structure(self) -> Hashable:
        return ("sum",) + tuple((p.structure(), p.params().size) for p in self.parts)

    def _pieces(self, p):
        i = 0
        for part in self.parts:
            n = part.params().size
            yield part, p[i : i + n]
            i += n

    def velocity(self, pos, t, p, tb):
        return sum((part.velocity(pos, t, q, tb) for part, q in self._pieces(p)), ca.SX.zeros(3))

    def rates(self, pos, t, p, tb):
        value, rate = ca.SX.zeros(3), ca.SX.zeros(3)
        for part, q in self._pieces(p):
            v, r = part.rates(pos, t, q, tb)
            value, rate = value + v, rate + r
        return value, rate

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(sorted({b for p in self.parts for b in p.breakpoints()}))


def as_field(wind) -> WindField:
    """``wind`` as a :class:`WindField`: a field (returned as is), or anything
    :func:`~airship_casadi.wind.as_wind` takes (``None``: calm, a profile, a steady NED velocity
    of 3 numbers, m/s) as a :class:`UniformWind`; anything else raises ``InputError``."""
    if isinstance(wind, WindField):
        return wind
    try:
        return UniformWind(as_wind(wind))
    except InputError as exc:
        raise InputError(f"{exc}; or a WindField") from None
