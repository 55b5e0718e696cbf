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
imported on demand; ``import airship_casadi`` imports nothing heavy: each name is loaded from its
module on first use (so ``from airship_casadi import simulate`` imports CasADi, not matplotlib).
"""

from .lazy import lazy_names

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

#: Where each public name is defined: the modules are imported on first use of a name, so that
#: ``import airship_casadi`` (and the command line's ``--help``) does not import CasADi or NumPy.
_WHERE = {
    "AirshipError": "errors",
    "CompilationError": "errors",
    "InputError": "errors",
    "ParameterError": "errors",
    "SolverError": "errors",
    "StateError": "errors",
    "FieldLinearizer": "field_trim",
    "hold_station": "field_trim",
    "trim_in_field": "field_trim",
    "HullGradient": "wind.hull_gradient",
    "CONTROL_LAYOUT": "layout",
    "WIND_LAYOUT": "layout",
    "Layout": "layout",
    "SystemLayout": "layout",
    "system_layout": "layout",
    "Linearizer": "linearize",
    "LinearModel": "linearize",
    "linearize_trims": "linearize",
    "Ballonet": "mass_channels",
    "TransferLine": "mass_channels",
    "AirshipModel": "model",
    "Mode": "modes",
    "mode_table": "modes",
    "modes_of": "modes",
    "AddedMass": "params",
    "AeroCoefficients": "params",
    "AirshipParams": "params",
    "Buoyancy": "params",
    "Engine": "params",
    "FuelTank": "params",
    "SCENARIO_NAMES": "cases.scenarios",
    "Scenario": "cases.scenarios",
    "aft_tank": "cases.scenarios",
    "half_tank_time": "cases.scenarios",
    "linearize_case": "cases.scenarios",
    "run_scenario": "cases.scenarios",
    "scenario": "cases.scenarios",
    "Constant": "schedules",
    "ControlSchedule": "schedules",
    "Ramp": "schedules",
    "Schedule": "schedules",
    "Step": "schedules",
    "Table": "schedules",
    "CodegenOptions": "settings",
    "IntegratorOptions": "settings",
    "Simulator": "simulation",
    "simulate": "simulation",
    "Trajectory": "trajectory",
    "load_trajectory": "trajectory",
    "Trimmer": "trim.solver",
    "TrimResult": "trim.solver",
    "TrimSpec": "trim.spec",
    "TrimSweep": "trim.sweep",
    "fuel_grid": "trim.sweep",
    "sweep": "trim.sweep",
    "__version__": "version",
    "DrydenTurbulence": "wind.profiles",
    "OneMinusCosineGust": "wind.profiles",
    "RampWind": "wind.profiles",
    "SteadyWind": "wind.profiles",
    "StepWind": "wind.profiles",
    "WindProfile": "wind.profiles",
    "BoundaryLayer": "wind.fields",
    "Downburst": "wind.fields",
    "LinearShear": "wind.fields",
    "ShearLine": "wind.fields",
    "ThermalColumn": "wind.fields",
    "UniformWind": "wind.fields",
    "WindField": "wind.fields",
    "load_field": "wind.spec",
}

__getattr__, __dir__ = lazy_names(__name__, _WHERE, __all__)
