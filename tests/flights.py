"""The estimation tests' truth: the AS500 from hover at 20 m under 20 N of thrust, RK4,
sampled every 0.1 s (the sensors' period)."""

import numpy as np

from airship_casadi import simulate


def thrust_flight(model, t_end: float, wind=None):
    """The flight over ``t_end`` s (in ``wind``, default calm)."""
    return simulate(
        model,
        model.hover_state(20.0),
        np.arange(0.0, t_end + 0.05, 0.1),
        controls={"T_main": 20.0},
        integrator={"method": "rk4"},
        wind=wind,
    )
