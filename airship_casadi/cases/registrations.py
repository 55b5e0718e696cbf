"""The cases' entries in the registries (:mod:`airship_casadi.registry`): the package's own
plug-in, declared in ``pyproject.toml`` under the entry-point group ``airship_casadi.plugins``
and loaded by the registries on their first lookup.

Every entry is registered by its ``"module:attribute"`` path, so loading this module imports
nothing heavy: the study jobs of :mod:`airship_casadi.cases.jobs`.
"""

from ..studies.jobs import JOBS

__all__: list[str] = []

JOBS.register_lazy(
    "modes",
    "airship_casadi.cases.jobs.modes:TrimModes",
    help="trim, linearise the burning model there and name its modes",
)
JOBS.register_lazy(
    "scenario",
    "airship_casadi.cases.jobs.scenario:ScenarioMetrics",
    help="fly a case of one of the paper's scenarios; summarise channels over the window",
)
JOBS.register_lazy(
    "ocp",
    "airship_casadi.cases.jobs.ocp:OcpPlans",
    help="solve a named optimal-control problem and replay the plan in the simulator",
)
JOBS.register_lazy(
    "closed_loop",
    "airship_casadi.cases.jobs.closed_loop:ClosedLoop",
    help="fly the cruise task with a controller through the fuel burn; its metrics",
)
