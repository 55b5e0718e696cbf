"""Optimal control (Ipopt): plans of thrust, elevator, thrust tilt and mass flows that keep the
airship on its intended flight while fuel burns.

The problem says *what*, a transcription says *how*, the solver holds the NLP built from both:

* :mod:`.problem` — :class:`OptimalControlProblem`: free controls, bounds, rate limits, path and
  terminal constraints, objective terms, free final time (:mod:`.terms`: their pieces);
* :mod:`.transcription` — what a transcription is; :mod:`.multiple_shooting`
  (:class:`MultipleShooting`: RK4 sub-steps or CVODES from node to node) and
  :mod:`.collocation` (:class:`Collocation`: Radau IIA or Gauss–Legendre polynomials);
* :mod:`.solver` — :class:`OcpSolver`: the NLP built once with the start, the start time and
  the references as parameters; ``solve(x0=..., t0=..., guess=...)`` and ``shift(plan)`` for a
  receding horizon;
* :mod:`.reduction` — the longitudinal reduction of symmetric flight;
* :mod:`.result` — :class:`Plan` and :class:`SolveStats` (exports CSV, NPZ, JSON);
* :mod:`.replay` — plans replayed in the simulator, and checked there.

The named problems (``cruise``, ``climb``, ``gust``, ``mass-trim``) are cases built on this
package: :mod:`airship_casadi.cases.problems`.
"""

from .collocation import Collocation
from .multiple_shooting import IntervalIntegrator, MultipleShooting
from .problem import FREE_CONTROL_CHOICES, OptimalControlProblem
from .result import Plan, SolveStats
from .solver import OcpSolver
from .transcription import TRANSCRIPTIONS, Transcription

__all__ = [
    "OptimalControlProblem",
    "OcpSolver",
    "Transcription",
    "MultipleShooting",
    "Collocation",
    "IntervalIntegrator",
    "Plan",
    "SolveStats",
    "FREE_CONTROL_CHOICES",
    "TRANSCRIPTIONS",
]
