"""State and fuel estimation on the one CasADi model: sensors, EKF, UKF, MHE, consistency.

The sensors (:mod:`~airship_casadi.estimation.sensors`) are CasADi expressions of the model's
state; the filters (:mod:`~airship_casadi.estimation.ekf`, :mod:`~airship_casadi.estimation.ukf`,
:mod:`~airship_casadi.estimation.mhe`) run on the augmented model of
:mod:`~airship_casadi.estimation.filter_model` (the fuel masses, the sensor biases and chosen
parameters as states); :mod:`~airship_casadi.estimation.consistency` measures NEES and NIS
against their chi-square bounds; :mod:`~airship_casadi.estimation.online` runs the sensors and
the filters sample by sample (a closed loop's flight computer). See ``docs/estimation.md``.
"""

from .consistency import chi2_bounds, consistency_summary, nees, nis, observability
from .ekf import EKF
from .filter_model import (
    PROCESS_NOISE,
    TURBULENCE_PROCESS_NOISE,
    FilterModel,
    FilterResult,
    WindStates,
)
from .mhe import MHE
from .online import OnlineEstimator, SensorStream
from .sensors import SENSOR_FIELDS, SENSOR_KINDS, Measurements, Sensor, SensorSuite
from .ukf import UKF

__all__ = [
    "Sensor",
    "SensorSuite",
    "Measurements",
    "SENSOR_FIELDS",
    "SENSOR_KINDS",
    "FilterModel",
    "FilterResult",
    "PROCESS_NOISE",
    "TURBULENCE_PROCESS_NOISE",
    "WindStates",
    "EKF",
    "UKF",
    "MHE",
    "SensorStream",
    "OnlineEstimator",
    "nees",
    "nis",
    "chi2_bounds",
    "consistency_summary",
    "observability",
]
