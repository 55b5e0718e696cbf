"""Wind profiles: the wind velocity W(t) (NED, m/s) and its analytic rate dW/dt (m/s^2).

The model's wind input is ``[Wx, Wy, Wz, dWx, dWy, dWz]`` (NED, the paper's W and Ẇ of
Eqs. 26, 28); every profile here gives both, as CasADi expressions of time for the integrator
and as NumPy arrays (``profile.evaluate(t)``). Profiles add: ``gust + SteadyWind(...)``.

* :class:`SteadyWind` — constant velocity.
* :class:`OneMinusCosineGust` — the discrete gust ``W = A (1 - cos(2 pi (t - t0)/L)) / 2`` on
  ``[t0, t0 + L]`` (MIL-F-8785C discrete gust; peak ``A`` at ``t0 + L/2``).
* :class:`StepWind` — a change ``dW`` reached with a half-cosine rise of ``rise_time`` > 0. An
  ideal step would need a Dirac wind acceleration, which the model's input cannot carry.
* :class:`RampWind` — linear change between two times.
* :class:`DrydenTurbulence` — MIL-F-8785C Dryden spectra realised as a seeded sum of sinusoids,
  so its derivative is exact and consistent with the wind.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence

import casadi as ca
import numpy as np

from ..errors import InputError
from ..profiles import TimeProfile, bump, linear_rise, smooth_rise
from ..validation import finite, is_number, vector

__all__ = [
    "WindProfile",
    "SteadyWind",
    "OneMinusCosineGust",
    "StepWind",
    "RampWind",
    "SumWind",
    "DrydenTurbulence",
    "dryden_psd",
    "dryden_psd_of",
    "low_altitude_scales",
    "LOW_ALTITUDE_RANGE",
    "as_wind",
    "FT",
    "DRYDEN_MAX_MODES",
    "DRYDEN_MAX_W20",
]

FT = 0.3048  # m per ft (MIL-F-8785C gives its scales in feet)


class WindProfile(TimeProfile):
    """A wind velocity profile (3 NED components, m/s) with its rate (m/s^2). Profiles add with
    ``+``."""

    size = 3

    def __add__(self, other: WindProfile) -> SumWind:
        if not isinstance(other, WindProfile):
            return NotImplemented
        return SumWind([self, other])

    def wind(self, t) -> np.ndarray:
        """The model's wind input ``[W, dW]`` at the times ``t`` (s), shape ``(len(t), 6)``."""
        value, rate = self.evaluate(t)
        return np.hstack([value, rate])


class SteadyWind(WindProfile):
    """Constant wind ``velocity`` (NED, m/s; default calm)."""

    def __init__(self, velocity: Sequence[float] = (0.0, 0.0, 0.0)):
        self.velocity = vector("wind velocity", velocity, 3)

    def params(self) -> np.ndarray:
        return self.velocity.copy()

    def structure(self) -> Hashable:
        return ("steady",)

    def expr(self, t, p, tb=None):
        return p[0:3], ca.SX.zeros(3)


class OneMinusCosineGust(WindProfile):
    """1-cosine discrete gust: amplitude vector ``amplitude`` (NED, m/s), from ``start`` (s) for
    ``length`` (s)."""

    def __init__(self, amplitude: Sequence[float], start: float, length: float):
        self.amplitude = vector("gust amplitude", amplitude, 3)
        self.start = finite("gust start", start)
        self.length = finite("gust length", length)
        if self.length <= 0:
            raise InputError(f"gust length must be > 0 s, got {self.length}")

    def params(self) -> np.ndarray:
        return np.r_[self.amplitude, self.start, self.length]

    def structure(self) -> Hashable:
        return ("1-cos",)

    def expr(self, t, p, tb=None):
        tb = t if tb is None else tb
        shape, rate = bump(t, tb, p[3], p[4])
        return p[0:3] * shape, p[0:3] * rate

    def breakpoints(self) -> tuple[float, ...]:
        return (self.start, self.start + self.length)


class StepWind(WindProfile):
    """Wind changing by ``change`` (NED, m/s) at ``time`` (s), with a half-cosine rise over
    ``rise_time`` (s)."""

    def __init__(self, change: Sequence[float], time: float, rise_time: float = 1.0):
        self.change = vector("step change", change, 3)
        self.time = finite("step time", time)
        self.rise_time = finite("step rise_time", rise_time)
        if self.rise_time <= 0:
            raise InputError(
                f"step rise_time must be > 0 s (an ideal step needs an infinite dW/dt), "
                f"got {self.rise_time}"
            )

    def params(self) -> np.ndarray:
        return np.r_[self.change, self.time, self.rise_time]

    def structure(self) -> Hashable:
        return ("wind-step",)

    def expr(self, t, p, tb=None):
        tb = t if tb is None else tb
        shape, rate = smooth_rise(t, tb, p[3], p[4])
        return p[0:3] * shape, p[0:3] * rate

    def breakpoints(self) -> tuple[float, ...]:
        return (self.time, self.time + self.rise_time)


class RampWind(WindProfile):
    """Wind changing linearly by ``change`` (NED, m/s) from ``start`` to ``end`` (s), constant
    after."""

    def __init__(self, change: Sequence[float], start: float, end: float):
        self.change = vector("ramp change", change, 3)
        self.start = finite("ramp start", start)
        self.end = finite("ramp end", end)
        if self.end <= self.start:
            raise InputError(f"ramp end must be > start ({self.start} s), got {self.end}")

    def params(self) -> np.ndarray:
        return np.r_[self.change, self.start, self.end]

    def structure(self) -> Hashable:
        return ("wind-ramp",)

    def expr(self, t, p, tb=None):
        tb = t if tb is None else tb
        shape, rate = linear_rise(t, tb, p[3], p[4])
        return p[0:3] * shape, p[0:3] * rate

    def breakpoints(self) -> tuple[float, ...]:
        return (self.start, self.end)


class SumWind(WindProfile):
    """The sum of several wind profiles: ``parts`` (WindProfile objects; nested sums are
    flattened)."""

    def __init__(self, parts: Sequence[WindProfile]):
        flat: list[WindProfile] = []
        for part in parts:
            if not isinstance(part, WindProfile):
                raise InputError(
                    f"wind parts must be WindProfile objects, got {type(part).__name__}"
                )
            flat += part.parts if isinstance(part, SumWind) else [part]
        if not flat:
            raise InputError("a sum of winds needs at least one profile")
        self.parts = flat

    def params(self) -> np.ndarray:
        return np.concatenate([p.params() for p in self.parts])

    def structure(self) -> Hashable:
        return ("sum",) + tuple((p.structure(), p.params().size) for p in self.parts)

    def expr(self, t, p, tb=None):
        tb = t if tb is None else tb
        value, rate, i = ca.SX.zeros(3), ca.SX.zeros(3), 0
        for part in self.parts:
            n = part.params().size
            v, r = part.expr(t, p[i : i + n], tb)
            value, rate, i = value + v, rate + r, i + n
        return value, rate

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(sorted({b for p in self.parts for b in p.breakpoints()}))


def dryden_psd(omega, sigma: float, length: float, airspeed: float, component: str) -> np.ndarray:
    """One-sided Dryden PSD (MIL-F-8785C) in (m/s)^2 per rad/s at temporal frequency ``omega``
    (rad/s).

    ``sigma`` (m/s) is the turbulence intensity, ``length`` (m) its scale, ``airspeed`` (m/s) the
    speed at which the frozen field is flown through. ``component = "u"``:
    ``sigma^2 2L/(pi V) / (1 + (L w / V)^2)``; ``"v"`` or ``"w"``:
    ``sigma^2 L/(pi V) (1 + 3 (L w/V)^2) / (1 + (L w/V)^2)^2``. Each integrates to ``sigma^2`` over
    [0, inf).
    """
    return dryden_psd_of(
        length * np.asarray(omega, dtype=float) / airspeed, sigma, length, airspeed, component
    )


def dryden_psd_of(a, sigma, length, airspeed, component: str):
    """The Dryden PSD of :func:`dryden_psd` at the normalised frequency ``a = length omega /
    airspeed`` (NumPy arrays or CasADi expressions alike; ``sigma`` m/s, ``length`` m,
    ``airspeed`` m/s) of the ``component`` ``"u"``, ``"v"`` or ``"w"``, in (m/s)^2 per
    rad/s."""
    if component == "u":
        return sigma**2 * 2 * length / (np.pi * airspeed) / (1 + a**2)
    return sigma**2 * length / (np.pi * airspeed) * (1 + 3 * a**2) / (1 + a**2) ** 2


#: Altitudes (m) of MIL-F-8785C's low-altitude Dryden model: 10 to 1000 ft.
LOW_ALTITUDE_RANGE = (10.0 * FT, 1000.0 * FT)


def low_altitude_scales(altitude_ft, wind_speed_20ft):
    """MIL-F-8785C low-altitude Dryden intensities and scale lengths at ``altitude_ft`` (h, ft)
    for the wind speed at 20 ft ``wind_speed_20ft`` (W20, m/s); NumPy numbers or CasADi
    expressions alike.

    ``sigma_w = 0.1 W20``, ``sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4``,
    ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2`` (MIL-HDBK-1797 writes the same
    spectra with ``2 L_w = h`` and ``2 L_v = L_u``).

    Returns
    -------
    (sigma_u, sigma_w, L_u, L_w)
        Intensities (m/s) and scale lengths (m).

    Examples
    --------
    >>> [round(float(v), 6) for v in low_altitude_scales(1000.0, 10.0)]  # c = 1 at 1000 ft
    [1.0, 1.0, 304.8, 304.8]
    """
    h = altitude_ft
    c = 0.177 + 0.000823 * h
    sw = 0.1 * wind_speed_20ft
    su = sw / c**0.4
    lu = h / c**1.2 * FT
    return su, sw, lu, h * FT


#: Most sinusoids per axis of :class:`DrydenTurbulence` (64 times the default): the wind is
#: evaluated as a sum over them at every step of a simulation.
DRYDEN_MAX_MODES = 4096
#: Largest W20 (m/s) of the low-altitude model: above MIL-F-8785C's severe 23.2 m/s (45 kt), with a
#: margin; beyond it the model's scales mean nothing and a run would grind to tiny steps.
DRYDEN_MAX_W20 = 30.0


def _integer(name: str, value, lowest: int, highest: int | None = None) -> int:
    """``value`` as an int in ``[lowest, highest]``, else :class:`InputError` naming it."""
    ok = is_number(value) and math.isfinite(value) and int(value) == value
    if not ok or value < lowest or (highest is not None and value > highest):
        rng = f">= {lowest}" if highest is None else f"in [{lowest}, {highest}]"
        raise InputError(f"{name} must be an integer {rng}, got {value!r}")
    return int(value)


class DrydenTurbulence(WindProfile):
    """Dryden turbulence (MIL-F-8785C) as a seeded sum of ``n_modes`` sinusoids per NED axis.

    Frozen turbulence flown through at ``airspeed`` (m/s): axis x (north) takes the longitudinal
    spectrum ``u``, y and z the lateral/vertical ones (``v``, ``w``). ``sigma`` (m/s) and
    ``length`` (m) are per axis. Frequencies are log-spaced over ``[1e-3, 1e2] V/L`` with
    amplitudes ``sqrt(2 Phi(w_k) dw_k)`` and seeded random phases, so that
    ``W_i(t) = sum_k a_k cos(w_k t + phi_k)`` has variance ~``sigma_i^2`` and the exact derivative
    ``dW_i = -sum_k a_k w_k sin(w_k t + phi_k)``. The same ``seed`` gives the same wind.

    Parameters
    ----------
    sigma : 3 floats
        Intensities along north, east, down (m/s, >= 0).
    length : 3 floats
        Scale lengths along north, east, down (m, > 0).
    airspeed : float
        Speed through the frozen turbulence (m/s, > 0).
    seed : int
        Seed of the random phases (>= 0).
    n_modes : int
        Sinusoids per axis, in [2, :data:`DRYDEN_MAX_MODES`].
    """

    def __init__(
        self,
        sigma: Sequence[float],
        length: Sequence[float],
        airspeed: float,
        seed: int = 0,
        n_modes: int = 64,
    ):
        self.sigma = vector("dryden sigma", sigma, 3)
        self.length = vector("dryden length", length, 3)
        self.airspeed = finite("dryden airspeed", airspeed)
        if np.any(self.sigma < 0):
            raise InputError(f"dryden sigma must be >= 0 m/s, got {self.sigma.tolist()}")
        if np.any(self.length <= 0):
            raise InputError(f"dryden length must be > 0 m, got {self.length.tolist()}")
        if self.airspeed <= 0:
            raise InputError(f"dryden airspeed must be > 0 m/s, got {self.airspeed}")
        self.seed = _integer("dryden seed", seed, 0)
        self.n_modes = _integer("dryden n_modes", n_modes, 2, DRYDEN_MAX_MODES)
        rng = np.random.default_rng(self.seed)
        amp, freq = np.zeros((3, self.n_modes)), np.zeros((3, self.n_modes))
        for i, comp in enumerate("uvw"):
            scale = self.airspeed / self.length[i]
            edges = np.geomspace(1e-3 * scale, 1e2 * scale, self.n_modes + 1)
            freq[i] = np.sqrt(edges[:-1] * edges[1:])
            amp[i] = np.sqrt(
                2
                * dryden_psd(freq[i], self.sigma[i], self.length[i], self.airspeed, comp)
                * np.diff(edges)
            )
        self._amp, self._freq = amp, freq
        self._phase = rng.uniform(0, 2 * np.pi, (3, self.n_modes))

    @classmethod
    def low_altitude(
        cls,
        altitude: float,
        wind_speed_20ft: float,
        airspeed: float,
        seed: int = 0,
        n_modes: int = 64,
    ) -> DrydenTurbulence:
        """MIL-F-8785C low-altitude model (altitude < 1000 ft): scales from ``altitude`` (m, in
        [3.05, 304.8]) and ``wind_speed_20ft`` W20 (m/s, wind speed at 20 ft). ``airspeed`` (m/s),
        ``seed`` and ``n_modes`` as in the class; returns a :class:`DrydenTurbulence`.

        The intensities and scales are those of :func:`low_altitude_scales` at ``altitude``, held
        for the whole flight (:class:`~airship_casadi.wind.fields.DrydenField` follows the
        current altitude instead).
        """
        h = finite("altitude", altitude) / FT
        if not 10.0 <= h <= 1000.0:
            raise InputError(
                f"low-altitude Dryden needs altitude in [3.05, 304.8] m, got {altitude}"
            )
        w20 = finite("wind_speed_20ft", wind_speed_20ft)
        if not 0 <= w20 <= DRYDEN_MAX_W20:
            raise InputError(
                f"wind_speed_20ft (W20) must be in [0, {DRYDEN_MAX_W20:g}] m/s (MIL-F-8785C: light "
                f"7.7, moderate 15.4, severe 23.2 m/s), got {w20}"
            )
        su, sw, lu, lw = low_altitude_scales(h, w20)
        return cls(
            sigma=(su, su, sw),
            length=(lu, lu, lw),
            airspeed=airspeed,
            seed=seed,
            n_modes=n_modes,
        )

    def params(self) -> np.ndarray:
        return np.concatenate([self._amp.ravel(), self._freq.ravel(), self._phase.ravel()])

    def structure(self) -> Hashable:
        return ("dryden", self.n_modes)

    def expr(self, t, p, tb=None):
        n = 3 * self.n_modes
        amp = ca.reshape(p[0:n], self.n_modes, 3).T  # row-major (3, n) from the flat parameters
        freq = ca.reshape(p[n : 2 * n], self.n_modes, 3).T
        phase = ca.reshape(p[2 * n : 3 * n], self.n_modes, 3).T
        arg = freq * t + phase
        value = ca.sum2(amp * ca.cos(arg))
        rate = -ca.sum2(amp * freq * ca.sin(arg))
        return value, rate


def as_wind(wind) -> WindProfile:
    """``wind`` as a :class:`WindProfile`: ``None`` (calm), a profile (returned as is) or a steady
    velocity (3 NED numbers, m/s); anything else raises ``InputError``."""
    if wind is None:
        return SteadyWind()
    if isinstance(wind, WindProfile):
        return wind
    try:
        return SteadyWind(wind)
    except InputError as exc:
        raise InputError(
            f"wind must be None, a WindProfile or a steady NED velocity (3 numbers, m/s): {exc}"
        ) from None
