"""Wind: everything the airship flies through, in one package (NED, m/s).

* :mod:`.profiles` — time profiles W(t) with analytic rates: steady, 1-cosine gust, step, ramp,
  Dryden turbulence, sums;
* :mod:`.fields` — fields W(p, t) over the NED position: uniform (a profile that does not depend
  on position), boundary layer, shear, front, downburst, thermal, sums;
* :mod:`.spec` — fields from a TOML file or the command line's inline form;
* :mod:`.hull_gradient` — the wind gradient over the hull (two-station loads).

The names of :mod:`.profiles`, :mod:`.fields` and :mod:`.spec` are re-exported here, so
``from airship_casadi.wind import SteadyWind, BoundaryLayer, load_field`` works.
"""

from .fields import (
    BOUNDARY_LAWS,
    BoundaryLayer,
    Downburst,
    DrydenField,
    LinearShear,
    ShearLine,
    SumField,
    ThermalColumn,
    UniformWind,
    WindField,
    as_field,
)
from .hull_gradient import HullGradient
from .profiles import (
    DRYDEN_MAX_MODES,
    DRYDEN_MAX_W20,
    FT,
    LOW_ALTITUDE_RANGE,
    DrydenTurbulence,
    OneMinusCosineGust,
    RampWind,
    SteadyWind,
    StepWind,
    SumWind,
    WindProfile,
    as_wind,
    dryden_psd,
    dryden_psd_of,
    low_altitude_scales,
)
from .spec import FIELD_TYPES, FieldType, field_from_parts, load_field, parse_field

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
    "WindField",
    "UniformWind",
    "BoundaryLayer",
    "LinearShear",
    "ShearLine",
    "DrydenField",
    "Downburst",
    "ThermalColumn",
    "SumField",
    "as_field",
    "BOUNDARY_LAWS",
    "HullGradient",
    "FIELD_TYPES",
    "FieldType",
    "field_from_parts",
    "parse_field",
    "load_field",
]
