"""airship_casadi: the time-varying-mass airship model of Waishek, Dogan & Bestaoui (AIAA 2009-735)
as one CasADi SX function, with simulation, trim, linearisation and optimal control.

Conventions (SI units, NED, body axes x fwd / y right / z down from the CV, ZYX Euler angles,
radians inside) are documented once in :mod:`airship_casadi.conventions`.

The main entry points are re-exported here:

* parameters: :class:`AirshipParams` and its parts (:class:`FuelTank`, :class:`Engine`,
  :class:`AeroCoefficients`, :class:`AddedMass`, :class:`Buoyancy`);
* the model: :class:`AirshipModel`; errors: :class:`AirshipError` and its subclasses;
* simulation: :func:`simulate`, :class:`Simulator`, :class:`Trajectory`, :func:`load_trajectory`;
* inputs: wind profiles (:class:`SteadyWind`, :class:`OneMinusCosineGust`, …) and control
  schedules (:class:`ControlSchedule`, :class:`Step`, …);
* the paper's scenarios: :func:`scenario`, :func:`run_scenario`, :func:`half_tank_time`,
  :func:`aft_tank`;
* trim: :class:`TrimSpec`, :class:`Trimmer`, :func:`sweep`;
* linearisation and modes: :class:`Linearizer`, :class:`LinearModel`, :func:`modes_of`,
  :func:`mode_table`.

Plotting (:mod:`airship_casadi.plotting`) and optimal control (:mod:`airship_casadi.ocp`) are
imported on demand; ``import airship_casadi`` does not import matplotlib.
"""

from .errors import AirshipError, ParameterError, SolverError, StateError
from .linearize import Linearizer, LinearModel, linearize_trims
from .model import AirshipModel
from .modes import Mode, mode_table, modes_of
from .params import AddedMass, AeroCoefficients, AirshipParams, Buoyancy, Engine, FuelTank
from .scenarios import SCENARIO_NAMES, Scenario, aft_tank, half_tank_time, run_scenario, scenario
from .schedules import Constant, ControlSchedule, Ramp, Schedule, Step, Table
from .simulation import Simulator, simulate
from .trajectory import Trajectory, load_trajectory
from .trim.solver import Trimmer, TrimResult
from .trim.spec import TrimSpec
from .trim.sweep import TrimSweep, fuel_grid, sweep
from .wind import DrydenTurbulence, OneMinusCosineGust, RampWind, SteadyWind, StepWind, WindProfile

__version__ = "0.1.0"

__all__ = [
    # parameters and model
    "AirshipParams",
    "FuelTank",
    "Engine",
    "AeroCoefficients",
    "AddedMass",
    "Buoyancy",
    "AirshipModel",
    # errors
    "AirshipError",
    "ParameterError",
    "StateError",
    "SolverError",
    # simulation and its inputs
    "simulate",
    "Simulator",
    "Trajectory",
    "load_trajectory",
    "WindProfile",
    "SteadyWind",
    "OneMinusCosineGust",
    "StepWind",
    "RampWind",
    "DrydenTurbulence",
    "ControlSchedule",
    "Schedule",
    "Constant",
    "Step",
    "Ramp",
    "Table",
    # the paper's scenarios
    "scenario",
    "run_scenario",
    "Scenario",
    "SCENARIO_NAMES",
    "half_tank_time",
    "aft_tank",
    # trim
    "TrimSpec",
    "Trimmer",
    "TrimResult",
    "sweep",
    "TrimSweep",
    "fuel_grid",
    # linearisation and modes
    "Linearizer",
    "LinearModel",
    "linearize_trims",
    "Mode",
    "modes_of",
    "mode_table",
    "__version__",
]
