"""airship_casadi: the time-varying-mass airship model of Waishek, Dogan & Bestaoui (AIAA 2009-735)
as one CasADi SX function, with simulation, trim, linearisation and optimal control.

Conventions (SI units, NED, body axes x fwd / y right / z down from the CV, ZYX Euler angles,
radians inside) are documented once in :mod:`airship_casadi.conventions`.

The main entry points are re-exported here:

* parameters: :class:`AirshipParams` and its parts (:class:`FuelTank`, :class:`Engine`,
  :class:`AeroCoefficients`, :class:`AddedMass`, :class:`Buoyancy`, and the mass channels
  :class:`TransferLine` and :class:`Ballonet`);
* the model: :class:`AirshipModel`; errors: :class:`AirshipError` and its subclasses;
* simulation: :func:`simulate`, :class:`Simulator`, :class:`Trajectory`, :func:`load_trajectory`;
* inputs: wind profiles (:class:`SteadyWind`, :class:`OneMinusCosineGust`, …), wind fields
  (:class:`BoundaryLayer`, :class:`LinearShear`, :class:`ShearLine`, :class:`Downburst`,
  :class:`ThermalColumn`, :class:`UniformWind`, :func:`load_field`) and control schedules
  (:class:`ControlSchedule`, :class:`Step`, …); the wind gradient over the hull
  (:class:`HullGradient`);
* the paper's scenarios: :func:`scenario`, :func:`run_scenario`, :func:`half_tank_time`,
  :func:`aft_tank`;
* trim: :class:`TrimSpec`, :class:`Trimmer`, :func:`sweep`; in a wind field
  :func:`trim_in_field`, :func:`hold_station`;
* linearisation and modes: :class:`Linearizer`, :class:`LinearModel`, :func:`modes_of`,
  :func:`mode_table`; in a wind field :class:`FieldLinearizer`.

Plotting (:mod:`airship_casadi.plotting`) and optimal control (:mod:`airship_casadi.ocp`) are
imported on demand; ``import airship_casadi`` does not import matplotlib.
"""

__all__ = [
    # parameters and model
    "AirshipParams",
    "FuelTank",
    "Engine",
    "AeroCoefficients",
    "AddedMass",
    "Buoyancy",
    "TransferLine",
    "Ballonet",
    "AirshipModel",
    # layouts and settings
    "Layout",
    "SystemLayout",
    "system_layout",
    "CONTROL_LAYOUT",
    "WIND_LAYOUT",
    "IntegratorOptions",
    "CodegenOptions",
    # errors
    "AirshipError",
    "InputError",
    "ParameterError",
    "StateError",
    "SolverError",
    "CompilationError",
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
    "WindField",
    "UniformWind",
    "BoundaryLayer",
    "LinearShear",
    "ShearLine",
    "Downburst",
    "ThermalColumn",
    "load_field",
    "HullGradient",
    "ControlSchedule",
    "Schedule",
    "Constant",
    "Step",
    "Ramp",
    "Table",
    # the paper's scenarios
    "scenario",
    "run_scenario",
    "linearize_case",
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
    "trim_in_field",
    "hold_station",
    # linearisation and modes
    "Linearizer",
    "LinearModel",
    "linearize_trims",
    "Mode",
    "modes_of",
    "mode_table",
    "FieldLinearizer",
    "__version__",
]


from .errors import (
    AirshipError,
    CompilationError,
    InputError,
    ParameterError,
    SolverError,
    StateError,
)
from .field_trim import FieldLinearizer, hold_station, trim_in_field
from .hull_gradient import HullGradient
from .layout import CONTROL_LAYOUT, WIND_LAYOUT, Layout, SystemLayout, system_layout
from .linearize import Linearizer, LinearModel, linearize_trims
from .mass_channels import Ballonet, TransferLine
from .model import AirshipModel
from .modes import Mode, mode_table, modes_of
from .params import AddedMass, AeroCoefficients, AirshipParams, Buoyancy, Engine, FuelTank
from .scenarios import (
    SCENARIO_NAMES,
    Scenario,
    aft_tank,
    half_tank_time,
    linearize_case,
    run_scenario,
    scenario,
)
from .schedules import Constant, ControlSchedule, Ramp, Schedule, Step, Table
from .settings import CodegenOptions, IntegratorOptions
from .simulation import Simulator, simulate
from .trajectory import Trajectory, load_trajectory
from .trim.solver import Trimmer, TrimResult
from .trim.spec import TrimSpec
from .trim.sweep import TrimSweep, fuel_grid, sweep
from .version import __version__
from .wind import DrydenTurbulence, OneMinusCosineGust, RampWind, SteadyWind, StepWind, WindProfile
from .wind_field import (
    BoundaryLayer,
    Downburst,
    LinearShear,
    ShearLine,
    ThermalColumn,
    UniformWind,
    WindField,
)
from .wind_spec import load_field
