"""The filters' model: the airship's state augmented with the sensor biases and chosen parameters,
its discrete step on the one CasADi model, the process noise, and the result of a filter run.

Augmented state ``xa = [model state, sensor biases, parameters]``: the model's states
(:mod:`airship_casadi.layout` names, the fuel masses included, so the CM follows from them
through the model's tank geometry), the bias states of the suite's sensors
(:attr:`~airship_casadi.estimation.sensors.Sensor.bias_names`: IMU biases walk, gauge offsets are
constant) and, optionally, model parameters left symbolic by path (``"engines.0.burn_rate"``:
constant, estimated) and, optionally, the NED wind (:class:`WindStates`: ``Wx, Wy, Wz``, a
first-order Gauss–Markov process or a random walk, off by default). The step over ``dt`` is the
package's RK4 formula (:func:`~airship_casadi.settings.rk4_step`) on the model's
:attr:`~airship_casadi.model.AirshipModel.f` in sub-steps of at most ``rk4_max_step``; biases and
parameters are held; the wind states, when there, are integrated with the model in the same RK4
step and feed its wind input.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..errors import InputError
from ..model import AirshipModel
from ..settings import IntegratorLike, IntegratorOptions, rk4_step
from ..trajectory import Trajectory
from .sensors import Measurements, SensorSuite

__all__ = [
    "FilterModel",
    "FilterResult",
    "WindStates",
    "PROCESS_NOISE",
    "TURBULENCE_PROCESS_NOISE",
    "DIVERGED_STEPS",
    "run_steps",
    "NumericFunction",
]

#: Steps in a row with the NEES beyond its ``1 − 1e-9`` chi-square quantile after which a run
#: with a known truth stops as diverged (:func:`run_steps`).
DIVERGED_STEPS = 50

#: Default process-noise intensities of the model's state groups (unit of the state per
#: sqrt(s)): what the model may miss between two steps. A calm flight integrated like the
#: filter's step has none, but with 0 the EKF's covariance collapses in the damped lateral
#: directions within about 20 s (the run stops); these small values are a floor against that,
#: and they make the filter conservative over long runs (NEES below its bounds, measured in
#: ``docs/estimation.md``). Raise them for wind and turbulence the filter does not model. The
#: discrete covariance over ``dt`` is ``q² dt``.
PROCESS_NOISE: dict[str, float] = {
    "position": 1e-5,
    "attitude": 1e-6,
    "velocity": 1e-5,
    "rates": 1e-6,
    "mass": 1e-8,
}

#: Process-noise floor of the model states (unit per sqrt(s)) for a filter whose wind states
#: carry a held white rate (``q``) in turbulence: what the turbulence's sinusoids (up to
#: ``100 V / L``, far above the filter's 5 Hz Nyquist frequency) do within a step is not that
#: rate, and with the default floor such a filter's roll error left 3σ within 15-35 s. Tuned,
#: not derived. Not needed with :meth:`WindStates.dryden`'s spectra, whose process noise is
#: the turbulence's at the flight's RK4 stages (measured, ``docs/estimation.md``).
TURBULENCE_PROCESS_NOISE: dict[str, float] = {"attitude": 1e-4, "velocity": 1e-2, "rates": 3e-3}


@dataclass(frozen=True)
class WindStates:
    """The NED wind ``W = (Wx, Wy, Wz)`` (m/s) as three filter states: per axis
    ``Ẇ = −W / τ + q ξ`` (``ξ`` unit white noise), a first-order Gauss–Markov process, or a random
    walk where ``τ`` is infinite.

    The model's wind input in the filter is the filter's assumed wind plus ``W`` and the
    expected rate ``−W / τ``; the white part ``q ξ`` of the rate enters the step through the
    model's dependence on the wind and its rate, so its process noise is
    ``Γ diag(q² / dt) Γᵀ`` with ``Γ`` the RK4 step's sensitivity to a rate held over the step
    (AD, :meth:`FilterModel.process_covariance_expression`) — or, with :attr:`spectra`, that
    of the wind and its rate at the RK4 stages (:meth:`stage_covariance`).

    Parameters
    ----------
    intensity : 3 floats
        ``q`` per axis (m/s per sqrt(s), >= 0): the driving noise's intensity.
    tau : 3 floats
        Correlation times (s, > 0; ``math.inf``: random walk).
    start_std : 3 floats
        Standard deviation of the wind at the start (m/s, > 0): the prior's.
    rate_std : 3 floats, optional
        Standard deviation of the wind's rate as the sensors read it at an instant (m/s², >= 0);
        default ``q / sqrt(dt)``, the white part held over a filter step ``dt``.
    spectra : 3 tuples ``(sigma, length, airspeed, component)``, optional
        The Dryden spectrum of each axis (:func:`~airship_casadi.wind.profiles.dryden_psd`,
        over the band ``[1e-3, 1e2] V / L`` the package's
        :class:`~airship_casadi.wind.profiles.DrydenTurbulence` holds): when given, the wind's
        change within a filter step (:meth:`stage_covariance`) and over a sensor's latency
        (:meth:`increment_variance`) take their variances from it instead of from ``q``. Set
        by :meth:`dryden`.

    Examples
    --------
    >>> ws = WindStates.dryden(altitude=20.0, wind_speed_20ft=5.0, airspeed=5.0)
    >>> [round(v, 2) for v in ws.tau], [round(v, 3) for v in ws.start_std]
    ([23.21, 23.21, 4.0], [0.899, 0.899, 0.5])
    >>> WindStates.gust(10.0, 20.0).intensity
    (2.23606797749979, 2.23606797749979, 2.23606797749979)
    """

    intensity: tuple[float, float, float]
    tau: tuple[float, float, float] = (math.inf, math.inf, math.inf)
    start_std: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rate_std: tuple[float, float, float] | None = None
    spectra: tuple[tuple[float, float, float, str], ...] | None = None

    def __post_init__(self) -> None:
        checks = (
            ("intensity", lambda v: math.isfinite(v) and v >= 0, "finite numbers >= 0 m/s/sqrt(s)"),
            ("tau", lambda v: v > 0 and not math.isnan(v), "numbers > 0 s (inf: random walk)"),
            ("start_std", lambda v: math.isfinite(v) and v > 0, "finite numbers > 0 m/s"),
        )
        for name, ok, allowed in checks:
            value = tuple(float(v) for v in np.broadcast_to(getattr(self, name), (3,)))
            if not all(ok(v) for v in value):
                raise InputError(f"wind_states.{name} must be 3 {allowed}, got {list(value)}")
            object.__setattr__(self, name, value)
        if self.rate_std is not None:
            value = tuple(float(v) for v in np.broadcast_to(self.rate_std, (3,)))
            if not all(math.isfinite(v) and v >= 0 for v in value):
                raise InputError(
                    f"wind_states.rate_std must be 3 finite numbers >= 0 m/s², got {list(value)}"
                )
            object.__setattr__(self, "rate_std", value)

    def stage_covariance(self, dt: float, n_sub: int) -> np.ndarray:
        """With :attr:`spectra`: per axis, the covariance of the wind and its rate at the
        stage times of ``n_sub`` RK4 sub-steps over ``dt`` s, given the wind at the start —
        ``[W(τ₁), …, W(τ_m), Ẇ(τ₀), …, Ẇ(τ_m)]``, ``τ_j = j dt / (2 n_sub)``, ``m = 2 n_sub``
        (``(3, 2m + 1, 2m + 1)``, m/s and m/s²): what the simulator's RK4 reads of the
        turbulence within a step beyond the filter's prediction. From the band-limited spectra
        ``Φ``: ``Cov(W(a), W(b)) = ∫ Φ cos ω(a − b)``, ``Cov(Ẇ(a), Ẇ(b)) = ∫ ω² Φ cos ω(a − b)``,
        ``Cov(W(a), Ẇ(b)) = ∫ ω Φ sin ω(a − b)``, conditioned on ``W(τ₀)``."""
        from ..wind.profiles import dryden_psd

        if self.spectra is None:
            raise InputError("wind_states: no spectra (WindStates.dryden gives them)")
        tau = np.arange(2 * n_sub + 1) * dt / (2 * n_sub)
        lag = tau[:, None] - tau[None, :]
        out = []
        for sigma, length, airspeed, comp in self.spectra:
            omega = np.geomspace(1e-3, 1e2, 20001) * airspeed / length
            phi = dryden_psd(omega, sigma, length, airspeed, comp)
            arg = np.multiply.outer(lag, omega)
            ww = np.trapezoid(phi * np.cos(arg), omega)
            rr = np.trapezoid(phi * omega**2 * np.cos(arg), omega)
            wr = np.trapezoid(phi * omega * np.sin(arg), omega)
            joint = np.block([[ww, wr], [wr.T, rr]])
            rest = np.r_[1 : tau.size, tau.size : 2 * tau.size]
            cond = joint[np.ix_(rest, rest)] - np.outer(joint[rest, 0], joint[0, rest]) / ww[0, 0]
            out.append(0.5 * (cond + cond.T))
        return np.asarray(out)

    def increment_variance(self, lag: float) -> np.ndarray:
        """The variance of the wind's change over ``lag`` s, ``E[(W(t) − W(t − lag))²]``
        (m²/s², per axis; ``lag`` > 0): of the model, ``q² τ (1 − exp(−lag / τ))`` (``q² lag``
        for a random walk); from the band-limited spectra, ``2 (σ_b² − R(lag))``."""
        if self.spectra is not None:
            var, corr = _band_moments(self.spectra, float(lag))
            return 2 * (var - corr)
        q2, tau = np.asarray(self.intensity) ** 2, np.asarray(self.tau)
        finite = np.isfinite(tau)
        out = q2 * lag
        out[finite] = q2[finite] * tau[finite] * -np.expm1(-lag / tau[finite])
        return out

    def rate_variance(self, dt: float) -> np.ndarray:
        """The variance of the wind's rate the sensors read (m²/s⁴): ``rate_std²``, by default
        ``q² / dt`` for a filter step of ``dt`` s."""
        if self.rate_std is None:
            return np.asarray(self.intensity) ** 2 / dt
        return np.asarray(self.rate_std) ** 2

    @classmethod
    def gauss_markov(cls, sigma, tau) -> WindStates:
        """The first-order Gauss–Markov process of stationary standard deviation ``sigma``
        (m/s, 1 or 3 numbers > 0) and correlation time ``tau`` (s): ``q = σ sqrt(2 / τ)``, the
        prior's spread ``σ``."""
        sigma = np.broadcast_to(np.asarray(sigma, dtype=float), (3,))
        tau = np.broadcast_to(np.asarray(tau, dtype=float), (3,))
        if not (np.all(sigma > 0) and np.all(np.isfinite(tau)) and np.all(tau > 0)):
            raise InputError(
                f"wind_states: sigma must be > 0 m/s and tau finite and > 0 s, got "
                f"{sigma.tolist()}, {tau.tolist()}"
            )
        return cls(tuple(sigma * np.sqrt(2.0 / tau)), tuple(tau), tuple(sigma))

    @classmethod
    def dryden(cls, altitude: float, wind_speed_20ft: float, airspeed: float) -> WindStates:
        """The Gauss–Markov process matching the MIL-F-8785C low-altitude Dryden turbulence at
        ``altitude`` (m) for ``wind_speed_20ft`` (W20, m/s) flown at ``airspeed`` (m/s):
        ``σ`` and ``τ = L / V`` per axis from
        :func:`~airship_casadi.wind.profiles.low_altitude_scales` (north and east the
        longitudinal ``σ_u, L_u``, down ``σ_w, L_w``). The longitudinal Dryden spectrum is this
        process exactly; the vertical one is second order, here approximated by the first
        order of the same ``σ`` and ``τ``. The variances of the wind's change over a filter
        step and over a latency, and of its rate read by the IMU, are the spectra's over the
        band the package's turbulence holds (:attr:`spectra`)."""
        from ..wind.profiles import FT, low_altitude_scales

        if not (math.isfinite(airspeed) and airspeed > 0):
            raise InputError(f"wind_states: airspeed must be > 0 m/s, got {airspeed!r}")
        su, sw, lu, lw = low_altitude_scales(float(altitude) / FT, float(wind_speed_20ft))
        sigma, length = (su, su, sw), (lu, lu, lw)
        gm = cls.gauss_markov(sigma, np.asarray(length) / airspeed)
        rate = [
            _dryden_rate_std(s, ln, airspeed, comp)
            for s, ln, comp in zip(sigma, length, ("u", "v", "w"), strict=True)
        ]
        spectra = tuple(
            (float(sg), float(ln), float(airspeed), comp)
            for sg, ln, comp in zip(sigma, length, ("u", "v", "w"), strict=True)
        )
        return cls(gm.intensity, gm.tau, gm.start_std, tuple(rate), spectra)

    @classmethod
    def gust(cls, amplitude: float, length: float) -> WindStates:
        """A random walk for a discrete gust of ``amplitude`` (m/s) over ``length`` (s), of
        unknown direction: ``q = |amplitude| / sqrt(length)`` on every axis (the walk's 1σ
        spread over the gust's length is its amplitude), the prior's spread 1 m/s."""
        if not (math.isfinite(length) and length > 0 and math.isfinite(amplitude)):
            raise InputError(
                f"wind_states: gust amplitude must be finite and length > 0 s, got "
                f"{amplitude!r}, {length!r}"
            )
        q = abs(float(amplitude)) / math.sqrt(float(length))
        return cls((q, q, q))

    @property
    def decay(self) -> np.ndarray:
        """``1 / τ`` per axis (1/s; 0 for a random walk)."""
        return 1.0 / np.asarray(self.tau)

    def variance(self, dt: float) -> np.ndarray:
        """The wind's own variance added over ``dt`` s per axis, ``q² dt`` (m²/s²)."""
        return np.asarray(self.intensity) ** 2 * dt


class FilterModel:
    """The augmented model the EKF, UKF and MHE run on.

    Parameters
    ----------
    model : AirshipModel
        The airship (numeric: without symbolic parameters).
    suite : SensorSuite
        The sensors read; their bias states are appended to the model's.
    parameters : sequence of str
        Model parameters estimated as constant states, by path
        (:func:`~airship_casadi.model.parameter_value`, e.g. ``"engines.0.burn_rate"``).
    process_noise : mapping, optional
        Intensities by state group or state name, overriding :data:`PROCESS_NOISE`
        (unit per sqrt(s), >= 0).
    integrator : IntegratorOptions or mapping, optional
        Its ``rk4_max_step`` bounds the RK4 sub-steps of one filter step.
    wind_states : WindStates, optional
        Estimate the NED wind as the states ``Wx, Wy, Wz``, appended last; ``None`` (default):
        no wind states, the filter assumes the wind input it is given.
    turbulence_steps : int, optional
        With the wind's spectra (:meth:`WindStates.dryden`): the RK4 steps per filter step of
        the flight's integration, whose stages read the turbulence (the process noise,
        :meth:`process_covariance_expression`); default the filter's own sub-steps.

    Examples
    --------
    >>> from airship_casadi import AirshipModel, AirshipParams
    >>> from airship_casadi.estimation import SensorSuite
    >>> fm = FilterModel(AirshipModel(AirshipParams.as500()), SensorSuite.default())
    >>> fm.names[12:15], fm.names[-1], fm.n
    (('m_fuel_1', 'bias_imu_fx', 'bias_imu_fy'), 'bias_gauge_1', 20)
    """

    def __init__(
        self,
        model: AirshipModel,
        suite: SensorSuite,
        parameters: Sequence[str] = (),
        process_noise: Mapping[str, float] | None = None,
        integrator: IntegratorLike = None,
        wind_states: WindStates | None = None,
        turbulence_steps: int | None = None,
    ):
        if model.parameter_names:
            raise InputError("model: give the numeric model; name estimated parameters instead")
        self.truth_model = model
        self.model = model.with_symbolic(parameters) if parameters else model
        self.suite = suite
        self.parameters = tuple(parameters)
        self.integrator = IntegratorOptions.of(integrator)
        if wind_states is not None and not isinstance(wind_states, WindStates):
            raise InputError(f"wind_states must be a WindStates or None, got {wind_states!r}")
        self.wind_states = wind_states
        if turbulence_steps is not None and not (
            isinstance(turbulence_steps, int) and turbulence_steps >= 1
        ):
            raise InputError(f"turbulence_steps must be an integer >= 1, got {turbulence_steps!r}")
        #: RK4 steps per filter step in which the flight reads the turbulence
        #: (:meth:`process_covariance_expression` with the wind's spectra).
        self.turbulence_steps = turbulence_steps
        lay = model.layout.state
        bias_names = [b for s in suite.sensors for b in s.bias_names]
        wind_names = model.layout.wind.group("velocity") if wind_states is not None else ()
        self.names: tuple[str, ...] = (
            tuple(lay.names) + tuple(bias_names) + self.parameters + tuple(wind_names)
        )
        self.n = len(self.names)
        self._index = {name: i for i, name in enumerate(self.names)}
        self.model_slice = slice(0, model.nx)
        offsets, start = {}, model.nx
        for s in suite.sensors:
            offsets[s.kind] = slice(start, start + len(s.bias_names))
            start += len(s.bias_names)
        self.bias_slices = offsets
        self.parameter_slice = slice(start, start + len(self.parameters))
        #: The wind states' slice (empty without them).
        self.wind_slice = slice(self.parameter_slice.stop, self.n)
        noise = dict(PROCESS_NOISE)
        for key, value in (process_noise or {}).items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise InputError(
                    f"process_noise[{key!r}] must be a finite number >= 0, got {value!r}"
                )
            if key not in noise and key not in lay.names:
                raise InputError(
                    f"process_noise: {key!r} is neither a state group {list(PROCESS_NOISE)} "
                    "nor a state name"
                )
            noise[key] = float(value)
        q = np.zeros(self.n)
        for group in PROCESS_NOISE:
            q[lay.indices(*lay.group(group))] = noise[group]
        for key, value in noise.items():
            if key in lay.names:
                q[lay.index(key)] = value
        for s in suite.sensors:
            q[self.bias_slices[s.kind]] = s.bias_walk
        if wind_states is not None:
            q[self.wind_slice] = wind_states.intensity
        self.process_intensity = q

    def index(self, name: str) -> int:
        """Index of the augmented state ``name``; :class:`InputError` naming the states if none."""
        if name not in self._index:
            raise InputError(f"no augmented state {name!r}; states are {list(self.names)}")
        return self._index[name]

    # ------------------------------------------------------------------ symbolic pieces
    def split(self, xa):
        """``(model state, {kind: bias}, parameters)`` of the augmented state ``xa`` (SX or
        array)."""
        biases = {k: xa[sl] for k, sl in self.bias_slices.items()}
        return xa[self.model_slice], biases, xa[self.parameter_slice]

    def _args(self, xm, u, wind, p):
        return (xm, u, wind) + ((p,) if self.parameters else ())

    def _wind_input(self, wind, w, rate):
        """``wind`` plus the wind velocity ``w`` and its ``rate`` (default ``−w / τ``) in the
        wind layout's velocity and rate entries."""
        lay = self.model.layout.wind
        if rate is None:
            rate = -ca.DM(self.wind_states.decay) * w
        return (
            wind
            + _scatter(lay.size, lay.indices("velocity"), w)
            + _scatter(lay.size, lay.indices("rate"), rate)
        )

    def step_expression(self, xa, u, wind, dt: float, max_step: float | None = None):
        """The augmented state after one step of ``dt`` s from ``xa`` with controls ``u`` and
        wind input ``wind`` (SX): RK4 sub-steps of the model of
        at most ``max_step`` s (default the integrator's ``rk4_max_step``), biases and
        parameters held."""
        return self._step(xa, u, wind, dt, max_step, None)

    def _step(self, xa, u, wind, dt, max_step, noise, stages=None):
        """The step of :meth:`step_expression`; ``noise``: the wind rate's white part held over
        the step (3, SX; ``None``: none); ``stages``: perturbations of the wind and its rate at
        the RK4 stage times (``(2m + 1, 3)`` SX, rows as in
        :meth:`WindStates.stage_covariance`; ``None``: none), added to the model's wind input
        there and, for the wind at the step's end, to the wind states."""
        xm, _, p = self.split(xa)
        max_step = self.integrator.rk4_max_step if max_step is None else max_step
        n_sub = max(1, math.ceil(dt / max_step - 1e-9))
        h = dt / n_sub
        if self.wind_states is None:
            for _ in range(n_sub):
                xm = rk4_step(lambda xs, s: self.model.f(*self._args(xs, u, wind, p)), xm, h)
            return ca.vertcat(xm, xa[self.model_slice.stop :])
        nx, decay = self.model.nx, ca.DM(self.wind_states.decay)
        noise = ca.DM.zeros(3) if noise is None else noise
        m = 2 * n_sub

        def rhs(z, s, i):
            xs, w = z[:nx], z[nx:]
            rate = -decay * w + noise
            w_model, r_model = w, rate
            if stages is not None:  # the turbulence at this stage time beyond the prediction
                j = round((i + s) * 2)
                w_model = w + (stages[j - 1, :].T if j else 0)
                r_model = rate + stages[m + j, :].T
            w_in = self._wind_input(wind, w_model, r_model)
            return ca.vertcat(self.model.f(*self._args(xs, u, w_in, p)), rate)

        z = ca.vertcat(xm, xa[self.wind_slice])
        for i in range(n_sub):
            z = rk4_step(lambda zs, s, i=i: rhs(zs, s, i), z, h)
        w_end = z[nx:] if stages is None else z[nx:] + stages[m - 1, :].T
        return ca.vertcat(z[:nx], xa[nx : self.wind_slice.start], w_end)

    def measurement_expression(
        self, kinds: Sequence[str], xa, u, wind, rate_noise=None, compensate: bool = True
    ):
        """The stacked noiseless outputs of the sensors ``kinds`` at ``xa``, ``u``, ``wind``
        (SX), latency compensated (``compensate=False``: the outputs at ``xa``'s instant, for
        a fix measured against the state of its own time, :meth:`delayed`); with wind states,
        ``rate_noise`` (3, SX) is added to the wind's expected rate (default none)."""
        xm, biases, p = self.split(xa)
        if self.wind_states is not None:
            w = xa[self.wind_slice]
            rate = -ca.DM(self.wind_states.decay) * w + (0 if rate_noise is None else rate_noise)
            wind = self._wind_input(wind, w, rate)
        parts = []
        for kind in kinds:
            s = self.suite[kind]
            h = self.suite.function(self.model, s, latency=compensate)
            extra = (p,) if self.parameters else ()
            parts.append(h(xm, u, wind, biases[kind], *extra))
        return ca.vertcat(*parts)

    def step_function(self, dt: float) -> ca.Function:
        """``step(xa, u, wind) -> xa_next`` over ``dt`` s."""
        xa, u, wind = self.symbols()
        return ca.Function("filter_step", [xa, u, wind], [self.step_expression(xa, u, wind, dt)])

    def measurement_function(self, kinds: Sequence[str], compensate: bool = True) -> ca.Function:
        """``h(xa, u, wind) -> y`` of the sensors ``kinds``, stacked in that order
        (``compensate``: :meth:`measurement_expression`)."""
        xa, u, wind = self.symbols()
        y = self.measurement_expression(kinds, xa, u, wind, compensate=compensate)
        return ca.Function("filter_h_" + "_".join(kinds), [xa, u, wind], [y])

    def delayed(self, kinds: Sequence[str], dt: float) -> tuple[str, ...]:
        """The sensors of ``kinds`` whose fix a filter of step ``dt`` s measures against the
        state at the step's start: with wind states, those whose latency is the step (to
        1e-9 relative) — their sample at ``t`` is the flight at ``t − dt``, the state the
        step starts from. Updated there, before the predict, the fix is exact (no latency
        compensation) and its error independent of the step's process noise; compensated to
        the step's end instead, the wind's change over the latency would enter both the
        fix's variance and the prediction's ``Q`` (measured, ``docs/estimation.md``).
        Without wind states (their floor's ``H Q Hᵀ`` ~1e-11 against the GNSS's ~1e-2) and for
        other latencies: none, the first-order compensation
        (:meth:`measurement_expression`)."""
        if self.wind_states is None:
            return ()
        return tuple(k for k in kinds if abs(self.suite[k].latency - dt) <= 1e-9 * dt)

    def symbols(self):
        """Fresh SX symbols ``(xa, u, wind)``."""
        m = self.model
        return ca.SX.sym("xa", self.n), ca.SX.sym("u", m.nu), ca.SX.sym("wind", m.nw)

    # ------------------------------------------------------------------ numbers
    def process_covariance(self, dt: float) -> np.ndarray:
        """Discrete process-noise covariance over ``dt`` s: ``diag(q² dt)`` (the wind states'
        own variance included, their coupling into the model states not:
        :meth:`process_covariance_expression`)."""
        return np.diag(self.process_intensity**2 * dt)

    def process_covariance_expression(self, xa, u, wind, dt: float):
        """The process-noise covariance of the step of ``dt`` s from ``xa`` with controls ``u``
        and wind input ``wind`` (SX, ``n x n``): without wind
        states ``diag(q² dt)`` (:meth:`process_covariance`); with them the model states' and
        biases' ``diag(q² dt)`` plus ``Γ diag(q_W² / dt) Γᵀ``, ``Γ`` the step's sensitivity
        (AD) to the wind rate's white part held over the step — which moves the wind states
        by ``dt`` per unit and the model states through the model's wind input. With the
        wind's spectra (:meth:`WindStates.dryden`) the wind's part is instead that of the wind
        and its rate at the RK4 stages (:meth:`WindStates.stage_covariance`), the turbulence
        as the simulator's RK4 reads it within the step."""
        if self.wind_states is None:
            return ca.DM(self.process_covariance(dt))
        q = self.process_intensity.copy()
        q[self.wind_slice] = 0.0
        if self.wind_states.spectra is not None:
            return ca.DM(np.diag(q**2 * dt)) + self._stage_noise(xa, u, wind, dt)
        noise = ca.SX.sym("wind_noise", 3)
        gamma = ca.jacobian(self._step(xa, u, wind, dt, None, noise), noise)
        gamma = ca.substitute(gamma, noise, ca.DM.zeros(3))
        held = ca.DM(np.asarray(self.wind_states.intensity) ** 2 / dt)
        return ca.DM(np.diag(q**2 * dt)) + gamma @ ca.diag(held) @ gamma.T

    def _stage_noise(self, xa, u, wind, dt: float):
        """``Γ C Γᵀ``: the process noise of the step from the turbulence's wind and rate at the
        RK4 stages beyond the filter's prediction (:meth:`WindStates.stage_covariance`, ``C``),
        ``Γ`` the step's sensitivity to them (AD; the wind states' end value moves with the
        wind at the step's end)."""
        ws = self.wind_states
        n_sub = self.turbulence_steps
        if n_sub is None:
            n_sub = max(1, math.ceil(dt / self.integrator.rk4_max_step - 1e-9))
        m = 2 * n_sub
        pert = ca.SX.sym("stage_wind", 2 * m + 1, 3)
        step = self._step(xa, u, wind, dt, dt / n_sub, None, pert)
        flat = ca.vec(pert)
        gamma = ca.substitute(ca.jacobian(step, flat), flat, ca.DM.zeros(flat.numel()))
        blocks = ws.stage_covariance(dt, n_sub)
        C = np.zeros((flat.numel(), flat.numel()))
        size = 2 * m + 1
        for axis in range(3):  # ca.vec stacks the columns: axis by axis
            sl = slice(axis * size, (axis + 1) * size)
            C[sl, sl] = blocks[axis]
        return gamma @ ca.DM(C) @ gamma.T

    def process_covariance_function(self, dt: float) -> ca.Function:
        """``Q(xa, u, wind)`` over ``dt`` s (:meth:`process_covariance_expression`)."""
        xa, u, wind = self.symbols()
        q = self.process_covariance_expression(xa, u, wind, dt)
        return ca.Function("filter_Q", [xa, u, wind], [ca.densify(q)])

    def measurement_variance(self, kinds: Sequence[str]) -> np.ndarray:
        """Stacked measurement-noise variances of the sensors ``kinds``."""
        return np.concatenate([np.zeros(0)] + [self.suite[k].variance for k in kinds])

    def measurement_variance_expression(
        self, kinds: Sequence[str], xa, u, wind, dt: float, compensate: bool = True
    ):
        """The measurement-noise variances of the sensors ``kinds`` at ``xa``, ``u``, ``wind``
        (SX) for a filter step of ``dt`` s: without wind states :meth:`measurement_variance`;
        with them plus what the wind's unpredicted change does to each channel,
        ``Σⱼ (∂hᵢ/∂ηⱼ)² σⱼ²``:

        * a sensor read at an instant (the IMU reads the wind's acceleration through the
          model's added mass): ``η`` the white part of the rate,
          ``σ² =`` :meth:`WindStates.rate_variance` ``(dt)``;
        * a sensor with a latency ``L`` (the GNSS): ``η`` the wind's mean rate over the
          latency, ``σ² =`` :meth:`WindStates.increment_variance` ``(L) / L²``, through the
          model's state rate in the latency compensation and through the wind's own change,
          which the compensation leaves out: ``∂h/∂η = ∂h_L/∂η − L ∂h₀/∂W`` (``h_L`` the
          compensated output, ``h₀`` the output at the instant); ``compensate=False`` (a fix
          measured at its own time, :meth:`delayed`): none.

        The channels' correlation through it, and with the step's process noise, is left out
        (the update is channel by channel)."""
        r = ca.DM(self.measurement_variance(kinds))
        if self.wind_states is None:
            return r
        ws = self.wind_states
        noise = ca.SX.sym("rate_noise", 3)
        extra = []
        for kind in kinds:
            sensor = self.suite[kind]
            y = self.measurement_expression((kind,), xa, u, wind, noise, compensate)
            jac = ca.substitute(ca.jacobian(y, noise), noise, ca.DM.zeros(3))
            if compensate and sensor.latency > 0:
                xm, biases, p = self.split(xa)
                w, shift = xa[self.wind_slice], ca.SX.sym("wind_shift", 3)
                w_in = self._wind_input(wind, w + shift, -ca.DM(ws.decay) * w)
                raw = self.suite.function(self.model, sensor)
                h0 = raw(xm, u, w_in, biases[kind], *((p,) if self.parameters else ()))
                direct = ca.substitute(ca.jacobian(h0, shift), shift, ca.DM.zeros(3))
                jac = jac - sensor.latency * direct
                variance = ws.increment_variance(sensor.latency) / sensor.latency**2
            else:
                variance = ws.rate_variance(dt)
            extra.append((jac * jac) @ ca.DM(variance))
        return r + ca.vertcat(*extra)

    def measurement_variance_function(
        self, kinds: Sequence[str], dt: float, compensate: bool = True
    ) -> ca.Function:
        """``r(xa, u, wind)`` of the sensors ``kinds``, filter step ``dt`` s, ``compensate``:
        latency compensated outputs or not (:meth:`measurement_variance_expression`)."""
        xa, u, wind = self.symbols()
        r = self.measurement_variance_expression(kinds, xa, u, wind, dt, compensate)
        return ca.Function("filter_r", [xa, u, wind], [ca.densify(r)])

    def angle_mask(self, kinds: Sequence[str]) -> np.ndarray:
        """Stacked over the sensors ``kinds``: whether each channel is an angle (its innovation
        wraps)."""
        parts = [np.asarray(self.suite[k].angles, dtype=bool) for k in kinds]
        return np.concatenate([np.zeros(0, dtype=bool)] + parts)

    def prior(
        self, x0, fuel_std: float | Sequence[float], state_std: Mapping[str, float] | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """A starting mean and covariance: the model state ``x0`` (fuel masses as guessed),
        biases 0 with their take-off spread, parameters at their values (2 % spread).

        ``fuel_std``: the fuel guess's standard deviation (kg, one or per tank); ``state_std``:
        standard deviations of other model states by name (default: small, the start is
        known from GNSS and a level hover)."""
        lay = self.truth_model.layout.state
        mean = np.zeros(self.n)
        mean[self.model_slice] = lay.check(x0)
        std = np.full(self.n, 0.0)
        base = {"position": 3.0, "attitude": 0.02, "velocity": 0.1, "rates": 0.005}
        for group, value in base.items():
            std[lay.indices(*lay.group(group))] = value
        std[lay.slice("fuel")] = fuel_std
        for name, value in (state_std or {}).items():
            std[self.index(name)] = value
        for s in self.suite.sensors:
            std[self.bias_slices[s.kind]] = s.bias_std
        values = self.model.parameter_values
        mean[self.parameter_slice] = values
        std[self.parameter_slice] = 0.02 * np.abs(values)
        if self.wind_states is not None:
            std[self.wind_slice] = self.wind_states.start_std
        std[self.model_slice] = np.maximum(std[self.model_slice], 1e-6)
        return mean, np.diag(std**2)

    def draw(self, mean, cov, seed: int) -> np.ndarray:
        """A start drawn from ``N(mean, cov)`` (``cov``: covariance) with ``seed``: a Monte
        Carlo run's initial estimate around the truth ``mean``. Not clipped to the tanks (a
        clipped draw would be closer to a full tank's truth than its covariance says)."""
        rng = np.random.default_rng(seed)
        return np.asarray(mean, float) + np.linalg.cholesky(cov) @ rng.standard_normal(self.n)

    def truth(self, meas: Measurements) -> np.ndarray:
        """The true augmented state on ``meas.t`` (``(len(t), n)``), from the flight and the
        biases the measurements were drawn with."""
        if meas.truth is None:
            raise InputError("measurements: no true flight (a recorded log has none)")
        lay = self.truth_model.layout.state
        dense = meas.truth
        cols = [np.interp(meas.t, dense.t, dense[name]) for name in lay.names]
        out = np.column_stack(cols)
        parts = [out] + [meas.biases[s.kind] for s in self.suite.sensors]
        if self.parameters:
            parts.append(np.tile(self.model.parameter_values, (meas.t.size, 1)))
        if self.wind_states is not None:
            zero = np.zeros(meas.t.size)
            names = self.truth_model.layout.wind.group("velocity")
            parts.append(
                np.column_stack(
                    [np.interp(meas.t, dense.t, dense[w]) if w in dense else zero for w in names]
                )
            )
        return np.hstack(parts)


@dataclass
class FilterResult:
    """A filter run: estimates and their standard deviations on the filter's grid.

    Parameters
    ----------
    t : numpy.ndarray
        Times (s).
    names : tuple of str
        The augmented states (:attr:`FilterModel.names`).
    mean : numpy.ndarray
        ``(len(t), n)`` estimates (state units).
    std : numpy.ndarray
        ``(len(t), n)`` their standard deviations (square roots of the covariance's diagonal).
    nis : numpy.ndarray
        Normalised innovation squared of each step's update (``NaN``: no update).
    nis_dof : numpy.ndarray
        Its degrees of freedom (channels in the update).
    nees : numpy.ndarray or None
        Normalised estimation error squared against the truth (``n`` degrees of freedom), when
        the measurements came with a truth.
    filter : str
        ``"ekf"``, ``"ukf"`` or ``"mhe"``.
    partial : bool
        The run stopped early (:attr:`message` says why); the arrays end there.
    message : str
        Why it stopped, or ``""``.
    covariance : numpy.ndarray or None
        The last covariance (``n x n``).
    """

    t: np.ndarray
    names: tuple[str, ...]
    mean: np.ndarray
    std: np.ndarray
    nis: np.ndarray
    nis_dof: np.ndarray
    nees: np.ndarray | None = None
    filter: str = ""
    partial: bool = False
    message: str = ""
    covariance: np.ndarray | None = field(default=None, repr=False)

    def estimate(self, name: str) -> np.ndarray:
        """The estimate of the augmented state ``name`` over time."""
        return self.mean[:, self._col(name)]

    def sigma(self, name: str) -> np.ndarray:
        """The standard deviation of the augmented state ``name`` over time."""
        return self.std[:, self._col(name)]

    def _col(self, name: str) -> int:
        if name not in self.names:
            raise InputError(f"no estimated state {name!r}; states are {list(self.names)}")
        return self.names.index(name)

    def to_trajectory(self) -> Trajectory:
        """The estimates as a :class:`~airship_casadi.trajectory.Trajectory`: channels
        ``<name>`` and ``std_<name>``, and ``nis``; labelled partial when the run was."""
        channels = {n: self.mean[:, i] for i, n in enumerate(self.names)}
        channels |= {f"std_{n}": self.std[:, i] for i, n in enumerate(self.names)}
        channels["nis"] = self.nis
        meta = {"filter": self.filter}
        return Trajectory(self.t, channels, self.partial, self.message, meta)


def run_steps(
    fm: FilterModel,
    meas: Measurements,
    mean0,
    cov0,
    step,
    name: str,
) -> FilterResult:
    """The loop every recursive filter ``name`` on ``fm`` shares: from the prior mean ``mean0``
    and covariance ``cov0`` at ``meas.t[0]``, one
    ``step(k, mean, cov, kinds, y) -> (mean, cov, nis)`` per later time (predict over the step,
    update with the sensors ``kinds`` that gave a sample at ``t[k]``, stacked in ``y``).

    The covariance is checked positive definite (Cholesky) after every step; when it is not, or
    the estimate turns non-finite, the run stops there, labelled partial. With a truth in
    ``meas`` the NEES is recorded, and a run whose NEES stays beyond the ``1 − 1e-9`` quantile
    of ``χ²(n)`` for :data:`DIVERGED_STEPS` steps in a row stops too (diverged), labelled."""
    mean = np.asarray(mean0, dtype=float).copy()
    cov = np.asarray(cov0, dtype=float).copy()
    if mean.shape != (fm.n,) or cov.shape != (fm.n, fm.n):
        raise InputError(f"prior: mean must have {fm.n} entries and covariance be {fm.n}x{fm.n}")
    _require_pd(cov, "prior covariance")
    n_t = meas.t.size
    truth = fm.truth(meas) if meas.truth is not None else None
    means, stds = np.full((n_t, fm.n), np.nan), np.full((n_t, fm.n), np.nan)
    nis, dof = np.full(n_t, np.nan), np.zeros(n_t, dtype=int)
    nees = np.full(n_t, np.nan) if truth is not None else None
    kinds_all = fm.suite.kinds
    partial, message, last, beyond = False, "", 0, 0
    limit = _nees_limit(fm.n) if truth is not None else np.inf
    for k in range(n_t):
        if k:
            kinds = tuple(q for q in kinds_all if np.all(np.isfinite(meas.values[q][k])))
            y = np.concatenate([meas.values[q][k] for q in kinds]) if kinds else np.zeros(0)
            mean, cov, nis[k] = step(k, mean, cov, kinds, y)
            dof[k] = y.size
            cov = 0.5 * (cov + cov.T)
            problem = _problem(mean, cov)
            if problem:
                partial = True
                message = f"{name}: {problem} at t = {meas.t[k]:g} s; the run stops there (partial)"
                break
        means[k], stds[k] = mean, np.sqrt(np.diag(cov))
        if truth is not None:
            err = mean - truth[k]
            nees[k] = float(err @ np.linalg.solve(cov, err))
            beyond = beyond + 1 if nees[k] > limit else 0
            if beyond >= DIVERGED_STEPS:
                partial = True
                message = (
                    f"{name}: diverged, NEES above {limit:.0f} (chi-square {fm.n} dof, 1 - 1e-9) "
                    f"for {DIVERGED_STEPS} steps up to t = {meas.t[k]:g} s; stopped (partial)"
                )
                last = k
                break
        last = k
    keep = slice(0, last + 1)
    return FilterResult(
        meas.t[keep],
        fm.names,
        means[keep],
        stds[keep],
        nis[keep],
        dof[keep],
        None if nees is None else nees[keep],
        name,
        partial,
        message,
        cov,
    )


def _dryden_rate_std(sigma: float, length: float, airspeed: float, component: str) -> float:
    """Standard deviation of the rate of a Dryden component (m/s²) over the band
    :class:`~airship_casadi.wind.profiles.DrydenTurbulence` holds, ``[1e-3, 1e2] V / L``:
    ``sqrt(∫ ω² Φ(ω) dω)``."""
    from ..wind.profiles import dryden_psd

    omega = np.geomspace(1e-3, 1e2, 4001) * airspeed / length
    density = omega**2 * dryden_psd(omega, sigma, length, airspeed, component)
    return float(np.sqrt(np.trapezoid(density, omega)))


def _band_moments(spectra, lag: float) -> tuple[np.ndarray, np.ndarray]:
    """Per axis of ``spectra`` (``(sigma, length, airspeed, component)``): the variance
    ``∫ Φ dω`` and the autocorrelation ``∫ Φ cos(ω lag) dω`` at ``lag`` (s) of the Dryden
    spectrum over the band :class:`~airship_casadi.wind.profiles.DrydenTurbulence` holds,
    ``[1e-3, 1e2] V / L`` (m²/s²)."""
    from ..wind.profiles import dryden_psd

    var, corr = np.zeros(len(spectra)), np.zeros(len(spectra))
    for i, (sigma, length, airspeed, comp) in enumerate(spectra):
        omega = np.geomspace(1e-3, 1e2, 20001) * airspeed / length
        density = dryden_psd(omega, sigma, length, airspeed, comp)
        var[i] = np.trapezoid(density, omega)
        corr[i] = np.trapezoid(density * np.cos(omega * lag), omega)
    return var, corr


def _scatter(size: int, rows: Sequence[int], values):
    """A ``size`` vector (SX) holding ``values`` at ``rows``, 0 elsewhere."""
    e = np.zeros((size, len(rows)))
    e[list(rows), np.arange(len(rows))] = 1.0
    return ca.mtimes(ca.sparsify(ca.DM(e)), values)


def _nees_limit(n: int) -> float:
    from scipy.stats import chi2

    return float(chi2.ppf(1 - 1e-9, n))


def _problem(mean: np.ndarray, cov: np.ndarray) -> str:
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))):
        return "the estimate or its covariance is not finite"
    try:
        np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        return "the covariance is not positive definite"
    return ""


def _require_pd(cov: np.ndarray, what: str) -> None:
    if _problem(np.zeros(1), cov):
        raise InputError(f"{what} must be finite, symmetric and positive definite")


class NumericFunction:
    """A CasADi Function evaluated on NumPy arrays through its buffer: inputs copied into
    pre-allocated arrays, outputs written into others (no ``casadi.DM`` conversion, which costs
    more than a small Function's arithmetic).

    Parameters
    ----------
    fn : casadi.Function
        Its inputs are read in column-major order (a matrix input as
        ``numpy.ravel(a, order="F")``); sparse outputs are returned dense (an MX wrapper
        densifies them).

    Examples
    --------
    >>> import casadi as ca
    >>> x = ca.SX.sym("x", 2)
    >>> f = NumericFunction(ca.Function("f", [x], [2 * x, ca.dot(x, x)]))
    >>> [out.tolist() for out in f([1.0, 2.0])]
    [[2.0, 4.0], [5.0]]
    """

    def __init__(self, fn: ca.Function):
        if not all(fn.sparsity_out(i).is_dense() for i in range(fn.n_out())):
            args = fn.mx_in()
            fn = ca.Function(fn.name(), args, [ca.densify(o) for o in fn.call(args)])
        self.function = fn
        self._ins = [np.zeros(fn.numel_in(i)) for i in range(fn.n_in())]
        self._outs = [np.zeros(fn.numel_out(i)) for i in range(fn.n_out())]
        self._buffer, self._evaluate = fn.buffer()
        for i, a in enumerate(self._ins):
            self._buffer.set_arg(i, memoryview(a))
        for i, a in enumerate(self._outs):
            self._buffer.set_res(i, memoryview(a))

    def __call__(self, *args) -> list[np.ndarray]:
        """Evaluate at ``args`` (array-likes, one per input); returns the outputs, flat in
        column-major order, as views of the buffer that the next call overwrites."""
        for a, v in zip(self._ins, args, strict=True):
            a[:] = np.ravel(v, order="F")
        self._evaluate()
        return self._outs
