"""Parameter studies: many cases of one job over a grid or a seeded random sample, on local
processes or a Dask cluster, into one tidy table.

A study is a spec (:mod:`.spec`: a TOML file, or the same as a dict) naming a job (the registry
:mod:`.jobs`; the package's cases register ``modes`` — trim and modes, ``scenario`` — a
scenario's metrics, ``ocp`` — an optimal-control plan, ``closed_loop`` — a controller flying the
cruise: :mod:`airship_casadi.cases.jobs`), the base airship and the axes;
:func:`run_study` runs it (:mod:`.run`) on an executor (:mod:`.executors`) into a folder holding
the table (:mod:`.table`). The command line is ``airship-casadi study SPEC.toml --out DIR``;
``docs/studies.md`` is the guide. The names below are loaded from their modules on first use
(registering a job imports nothing heavy).

Examples
--------
>>> from airship_casadi.studies import StudySpec
>>> spec = StudySpec.from_dict(
...     {"job": "modes", "grid": {"tank.x": [0.95, -0.95], "fuel_fraction": [1.0, 0.5, 0.0]}}
... )
>>> spec.n_cases, spec.plot["value"]
(6, 'pitch_pendulum.damping')
"""

from ..lazy import lazy_names

__all__ = [
    "StudySpec",
    "load_spec",
    "run_study",
    "StudyResult",
    "study_executor",
    "StudyExecutor",
    "read_table",
    "Job",
    "Field",
    "JOBS",
    "get_job",
    "register_job",
]

#: Where each public name is defined (imported on first use).
_WHERE = {
    "StudySpec": "spec",
    "load_spec": "spec",
    "run_study": "run",
    "StudyResult": "run",
    "study_executor": "executors",
    "StudyExecutor": "executors",
    "read_table": "table",
    "Job": "job",
    "Field": "fields",
    "JOBS": "jobs",
    "get_job": "jobs",
    "register_job": "jobs",
}

__getattr__, __dir__ = lazy_names(__name__, _WHERE, __all__)
