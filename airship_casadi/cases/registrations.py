"""The cases' entries in the registries (:mod:`airship_casadi.registry`): the package's own
plug-in, declared in ``pyproject.toml`` under the entry-point group ``airship_casadi.plugins``
and loaded by the registries on their first lookup.

Every entry is declared by its ``"module:attribute"`` path and its registry's kind
(:func:`~airship_casadi.registry.declare`), so loading this module imports neither the entries
nor the registries they go to: the study jobs of :mod:`airship_casadi.cases.jobs` join
:data:`airship_casadi.studies.jobs.JOBS` when a study first looks a job up, and listing the
transcriptions or the controllers imports no study.
"""

from ..registry import declare

__all__: list[str] = []

#: The kind of the registry of study jobs (:data:`airship_casadi.studies.jobs.JOBS`).
_JOB = "study job"

declare(
    _JOB,
    "modes",
    "airship_casadi.cases.jobs.modes:TrimModes",
    help="trim, linearise the burning model there and name its modes",
)
declare(
    _JOB,
    "scenario",
    "airship_casadi.cases.jobs.scenario:ScenarioMetrics",
    help="fly a case of one of the paper's scenarios; summarise channels over the window",
)
declare(
    _JOB,
    "ocp",
    "airship_casadi.cases.jobs.ocp:OcpPlans",
    help="solve a named optimal-control problem and replay the plan in the simulator",
)
declare(
    _JOB,
    "closed_loop",
    "airship_casadi.cases.jobs.closed_loop:ClosedLoop",
    help="fly the cruise task with a controller through the fuel burn; its metrics",
)
declare(
    "controller",
    "station-lqr",
    "airship_casadi.cases.station_control:station_lqr",
    help="station keeping: the position-hold LQR on the velocity relative to the mean wind (from "
    "the ground velocity) with the gust's drag fed forward (--task station-keeping --task-option "
    "hold_position=1)",
)
