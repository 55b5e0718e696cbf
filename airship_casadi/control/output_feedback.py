"""Output feedback: the controller flies on what the sensors say, through an estimator.

:class:`OutputFeedback` is what :func:`~.loop.run_closed_loop` takes to fly a task on an
estimate instead of the true state: an :class:`~airship_casadi.estimation.EKF`,
:class:`~airship_casadi.estimation.UKF` or :class:`~airship_casadi.estimation.MHE` on its
:class:`~airship_casadi.estimation.FilterModel` (whose sensor suite is what the airship
carries) and the doubt of the start. In the loop
(:mod:`~airship_casadi.estimation.online`):

* the plant is sampled every IMU period (the sensors' grid; no sensor may be faster than the
  plant's dense step, the integrator's ``rk4_max_step``);
* each sensor reads the true flight at its own rate, with its noise, biases and latency
  (:class:`~airship_casadi.estimation.online.SensorStream`, seeded by the run's seed);
* the estimator steps at the IMU's rate with the controls applied
  (:class:`~airship_casadi.estimation.online.OnlineEstimator`);
* at each controller sample the controller is given the estimate's model state (fuel masses
  clipped to their tanks, as a flight computer would): the scheduled LQR is scheduled on the
  *estimated* fuel fraction, the NMPC starts from the estimate;
* the estimator diverging (covariance not positive definite, NEES far beyond its bounds) stops
  the run, labelled partial.

The start: the estimate's model states are drawn from the prior around the true start
(:meth:`~airship_casadi.estimation.FilterModel.prior`: ``fuel_std`` of doubt on the fuel,
:data:`ALIGNED_START_STD` for the rest), the biases at 0 with their take-off spread — unless a
``prior`` ``(mean, cov)`` is given. :class:`FeedbackSettings` builds the whole by names
(picklable, for worker processes); :func:`fly_output_feedback` is one run of a comparison.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import InputError
from ..estimation.ekf import EKF
from ..estimation.filter_model import FilterModel, FilterResult
from ..estimation.mhe import MHE
from ..estimation.online import OnlineEstimator, SensorStream, filter_name
from ..estimation.sensors import SensorSuite
from ..estimation.ukf import UKF
from ..settings import CodegenLike
from ..trajectory import Trajectory
from ..validation import positive
from .defaults import DEFAULT_FUEL_STD, ESTIMATOR_NAMES
from .log import ControllerLog
from .task import TrackingTask

__all__ = [
    "ESTIMATORS",
    "DEFAULT_FUEL_STD",
    "ALIGNED_START_STD",
    "OutputFeedback",
    "FeedbackRun",
    "FeedbackSettings",
    "FeedbackOutcome",
    "estimation_metrics",
    "fly_output_feedback",
]

#: The estimators by name (:data:`.defaults.ESTIMATOR_NAMES`).
ESTIMATORS: dict[str, type] = dict(zip(ESTIMATOR_NAMES, (EKF, UKF, MHE), strict=True))
#: Default doubt of the other model states at the start (SI, rad, 1 sigma): an estimate aligned
#: before the autopilot engages — position to the GNSS's 1 m, altitude to the barometer's
#: 0.5 m, roll and pitch to 0.2 deg, heading to the magnetometer's 2 deg, velocities to
#: 0.05 m/s (the filter model's own defaults, :meth:`FilterModel.prior`, for the body rates).
ALIGNED_START_STD: dict[str, float] = {
    "x": 1.0,
    "y": 1.0,
    "z": 0.5,
    "phi": 3.5e-3,
    "theta": 3.5e-3,
    "psi": 0.035,
    "u": 0.05,
    "v": 0.05,
    "w": 0.05,
}


@dataclass(frozen=True, eq=False)
class OutputFeedback:
    """An estimator and its start, for :func:`~.loop.run_closed_loop`.

    Parameters
    ----------
    estimator : EKF, UKF or MHE
        The filter; its ``fm.suite`` holds the sensors read.
    fuel_std : float
        Doubt of the fuel at the start (kg, 1 sigma, > 0), when no ``prior`` is given.
    state_std : mapping, optional
        Doubt of other model states at the start by name (SI, rad, 1 sigma), when no ``prior``
        is given; default :data:`ALIGNED_START_STD`.
    prior : (mean, cov), optional
        The start estimate and its covariance (``fm.n``); default drawn around the true start.
    batched : bool
        Step an EKF over a controller sample's sensor readings in one call
        (:meth:`~airship_casadi.estimation.EKF.steps`); ``False``: one call per IMU period
        (the same numbers to rounding, slower; UKF and MHE always so).

    Examples
    --------
    >>> from airship_casadi import AirshipModel, AirshipParams
    >>> from airship_casadi.estimation import FilterModel, SensorSuite
    >>> model = AirshipModel(AirshipParams.as500(), time_varying_mass=True)
    >>> fm = FilterModel(model, SensorSuite.default().without("fuel_gauge"))
    >>> OutputFeedback(EKF(fm)).name, fm.n
    ('ekf', 19)
    """

    estimator: EKF | UKF | MHE
    fuel_std: float = DEFAULT_FUEL_STD
    state_std: dict | None = None
    prior: tuple | None = None
    batched: bool = True

    def __post_init__(self) -> None:
        filter_name(self.estimator)
        object.__setattr__(self, "fuel_std", positive("fuel_std", self.fuel_std, "kg"))

    @property
    def name(self) -> str:
        """``"ekf"``, ``"ukf"`` or ``"mhe"``."""
        return filter_name(self.estimator)

    @property
    def fm(self) -> FilterModel:
        """The filter's augmented model."""
        return self.estimator.fm

    @property
    def suite(self) -> SensorSuite:
        """The sensors read."""
        return self.fm.suite

    def start(self, task: TrackingTask, step: float, seed: int) -> FeedbackRun:
        """A run of ``task`` whose plant is sampled every ``step`` seconds, noise and start
        drawn with ``seed``."""
        return FeedbackRun(self, task, step, seed)


class FeedbackRun:
    """One run's sensors and estimator (built by :meth:`OutputFeedback.start`)."""

    def __init__(self, feedback: OutputFeedback, task: TrackingTask, step: float, seed: int):
        fm = feedback.fm
        if fm.truth_model.layout.state.names != task.model.layout.state.names:
            raise InputError("estimator: its model's states are not the task's")
        self.fm, self.task = fm, task
        codegen = feedback.estimator.codegen
        self.stream = SensorStream(fm.suite, task.model, step, (int(seed), 1), codegen)
        if feedback.prior is None:
            std = ALIGNED_START_STD if feedback.state_std is None else feedback.state_std
            mean, cov = fm.prior(task.x0, feedback.fuel_std, std)
            rng = np.random.default_rng((int(seed), 2))
            sl = fm.model_slice
            mean[sl] += np.linalg.cholesky(cov[sl, sl]) @ rng.standard_normal(fm.truth_model.nx)
        else:
            mean, cov = feedback.prior
        self.online = OnlineEstimator(feedback.estimator, mean, cov, batched=feedback.batched)
        caps = np.asarray(task.model.params.capacities(), dtype=float)
        self._fuel = task.model.layout.state.slice("fuel")
        self._caps = caps

    @property
    def dt(self) -> float:
        """The IMU's period (s)."""
        return self.stream.dt

    def state(self) -> np.ndarray:
        """What the controller is given: the estimate's model state, fuel in its tanks."""
        x = self.online.mean[self.fm.model_slice].copy()
        x[self._fuel] = np.clip(x[self._fuel], 0.0, self._caps)
        return x

    def record(self, x: np.ndarray) -> dict:
        """The log's extra fields at a controller sample with the true state ``x``."""
        return {"truth": x, "estimate": self.online.mean, "variance": self.online.variance}

    def advance(self, piece: Trajectory) -> bool:
        """Read the sensors along ``piece`` and step the estimator; ``False`` once stopped."""
        meas = self.stream.read(piece)
        return self.online.advance(meas, self.fm.truth(meas))

    @property
    def message(self) -> str:
        """Why the estimator stopped (``""`` if it did not)."""
        return self.online.message

    def result(self) -> FilterResult:
        """Every estimate of the run."""
        return self.online.result()


@dataclass(frozen=True)
class FeedbackSettings:
    """Output feedback by names (hashable and picklable: worker processes build it).

    Parameters
    ----------
    estimator : str
        ``"ekf"``, ``"ukf"`` or ``"mhe"``.
    sensors : str, optional
        Path of a sensor file (:meth:`~airship_casadi.estimation.SensorSuite.from_toml`);
        default every sensor with its defaults.
    gauge_failed : bool
        Leave the fuel gauge out: the fuel is estimated from the motion alone.
    fuel_std : float
        Doubt of the fuel at the start (kg, 1 sigma).
    codegen : CodegenOptions, bool or "auto"
        Compile the filter's Functions to C.
    batched : bool
        An EKF steps over a controller sample's readings in one call
        (:attr:`OutputFeedback.batched`).
    """

    estimator: str = "ekf"
    sensors: str | None = None
    gauge_failed: bool = False
    fuel_std: float = DEFAULT_FUEL_STD
    codegen: CodegenLike = False
    batched: bool = True

    def __post_init__(self) -> None:
        if self.estimator not in ESTIMATORS:
            raise InputError(f"estimator must be one of {list(ESTIMATORS)}, got {self.estimator!r}")
        positive("fuel_std", self.fuel_std, "kg")

    def suite(self, n_tanks: int = 1) -> SensorSuite:
        """The sensors (``n_tanks`` gauge channels), without the gauge if it failed."""
        if self.sensors is None:
            suite = SensorSuite.default(n_tanks)
        else:
            suite = SensorSuite.from_toml(self.sensors, n_tanks)
        return suite.without("fuel_gauge") if self.gauge_failed else suite

    @property
    def label(self) -> str:
        """``EKF``, ``EKF, gauge failed`` …"""
        return self.estimator.upper() + (", gauge failed" if self.gauge_failed else "")

    def build(self, task: TrackingTask) -> OutputFeedback:
        """The output feedback for ``task``'s model, built once per process."""
        return _built(self, task.model)


@lru_cache(maxsize=8)
def _built(settings: FeedbackSettings, model) -> OutputFeedback:
    fm = FilterModel(model, settings.suite(model.params.n_tanks))
    est = ESTIMATORS[settings.estimator](fm, codegen=settings.codegen)
    return OutputFeedback(est, settings.fuel_std, batched=settings.batched)


def estimation_metrics(estimation: FilterResult, truth: Trajectory, capacity: float) -> dict:
    """How well a run's estimator did: the final fuel error (kg, and in % of the ``capacity``,
    kg) and whether it lies within 3 sigma, the largest pitch (deg) and altitude (m) estimate
    errors, the mean NEES per state and whether the estimator stopped.

    Parameters
    ----------
    estimation : FilterResult
        The estimates (``ClosedLoopResult.estimation``).
    truth : Trajectory
        The true flight (``ClosedLoopResult.trajectory``).
    capacity : float
        Total fuel capacity (kg).
    """
    t = estimation.t
    fuel = [n for n in estimation.names if n.startswith("m_fuel_")]
    err = sum(estimation.estimate(n) - np.interp(t, truth.t, truth[n]) for n in fuel)
    var = sum(estimation.sigma(n) ** 2 for n in fuel)  # correlations between tanks left out
    pitch = estimation.estimate("theta") - np.interp(t, truth.t, truth["theta"])
    alt = estimation.estimate("z") - np.interp(t, truth.t, truth["z"])
    nees = estimation.nees[np.isfinite(estimation.nees)] if estimation.nees is not None else []
    return {
        "estimator": estimation.filter,
        "final_fuel_error_kg": float(err[-1]),
        "final_fuel_error_pct_tank": float(100 * abs(err[-1]) / capacity),
        "final_fuel_sigma_kg": float(np.sqrt(var[-1])),
        "fuel_within_3_sigma": bool(abs(err[-1]) <= 3 * np.sqrt(var[-1])),
        "max_pitch_estimate_error_deg": float(np.degrees(np.abs(pitch).max())),
        "max_altitude_estimate_error_m": float(np.abs(alt).max()),
        "mean_nees_per_state": float(np.mean(nees) / len(estimation.names))
        if len(nees)
        else np.nan,
        "estimator_stopped": bool(estimation.partial),
    }


@dataclass(frozen=True)
class FeedbackOutcome:
    """One run of :func:`fly_output_feedback` (picklable).

    Parameters
    ----------
    controller : str
        The controller's key.
    metrics : dict
        The control metrics (:func:`~.metrics.run_metrics`), the estimation metrics
        (:func:`estimation_metrics`, none with the true state) and ``feedback``.
    trajectory : Trajectory or None
        The true flight (when kept).
    estimation : FilterResult or None
        The estimates (when kept).
    log : ControllerLog or None
        The controller log (when kept).
    """

    controller: str
    metrics: dict
    trajectory: Trajectory | None
    estimation: FilterResult | None
    log: ControllerLog | None = None


def fly_output_feedback(
    controller: str, condition, seed: int, settings, feedback: FeedbackSettings | None, keep=False
) -> FeedbackOutcome:
    """One run on output feedback (module level, for worker processes).

    Parameters
    ----------
    controller : str
        A name of :data:`~.registry.CONTROLLERS`.
    condition : Condition
        The atmosphere.
    seed : int
        Turbulence realisation, sensor noise and start draw.
    settings
        The task and controller settings: an object with ``task()``, ``controller()``
        (:class:`~.registry.ControllerSettings`), ``ts``, ``output_step`` and ``codegen``, e.g.
        the comparison's settings (hashable).
    feedback : FeedbackSettings or None
        The estimator; ``None``: the true state (perfect measurement).
    keep : bool
        Keep the trajectory and the estimates in the outcome.
    """
    from .loop import run_closed_loop
    from .metrics import run_metrics

    task = settings.task()
    fb = None if feedback is None else feedback.build(task)
    res = run_closed_loop(
        task,
        _controller(controller, settings),
        condition,
        seed=seed,
        ts=settings.ts,
        output_step=settings.output_step,
        codegen=settings.codegen,
        estimator=fb,
    )
    metrics = {**run_metrics(res), "controller_key": controller}
    metrics["feedback"] = "true state" if feedback is None else feedback.label
    if res.estimation is not None:
        metrics.update(estimation_metrics(res.estimation, res.trajectory, task.fuel_capacity))
    return FeedbackOutcome(
        controller,
        metrics,
        res.trajectory if keep else None,
        res.estimation if keep else None,
        res.log if keep else None,
    )


@lru_cache(maxsize=8)
def _controller(key: str, settings):
    from .registry import build_controller

    return build_controller(key, settings.task(), settings.controller())
