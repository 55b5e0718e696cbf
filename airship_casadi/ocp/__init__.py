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

The names below are loaded from their modules on first use, so that importing
:mod:`.transcription` (the registry the command line lists) does not import CasADi.
"""

from ..lazy import lazy_names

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
    "make_transcription",
]

#: Where each public name is defined (imported on first use).
_WHERE = {
    "OptimalControlProblem": "problem",
    "OcpSolver": "solver",
    "Transcription": "transcription",
    "MultipleShooting": "multiple_shooting",
    "Collocation": "collocation",
    "IntervalIntegrator": "multiple_shooting",
    "Plan": "result",
    "SolveStats": "result",
    "FREE_CONTROL_CHOICES": "problem",
    "TRANSCRIPTIONS": "transcription",
    "make_transcription": "transcription",
}

__getattr__, __dir__ = lazy_names(__name__, _WHERE, __all__)
