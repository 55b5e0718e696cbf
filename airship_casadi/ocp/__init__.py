"""Optimal control by direct multiple shooting (Ipopt): plans of thrust, elevator and thrust tilt
that keep the airship on its intended flight while fuel burns.

* :mod:`.multiple_shooting` — the interval integrator (RK4 sub-steps or CVODES), mapped over N.
* :mod:`.problem` — :class:`OptimalControlProblem`, the builder and solver.
* :mod:`.problems` — the named problems ``cruise``, ``climb`` and ``gust``.
* :mod:`.result` — :class:`Plan` and :class:`SolveStats` (exports CSV, NPZ, JSON).
"""

from .multiple_shooting import IntervalIntegrator
from .problem import FREE_CONTROL_CHOICES, OptimalControlProblem
from .result import Plan, SolveStats

__all__ = [
    "IntervalIntegrator",
    "OptimalControlProblem",
    "Plan",
    "SolveStats",
    "FREE_CONTROL_CHOICES",
]
