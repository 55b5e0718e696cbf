"""Parameter studies: many cases of one job over a grid or a seeded random sample, on local
processes or a Dask cluster, into one tidy table.

A study is a spec (:mod:`.spec`: a TOML file, or the same as a dict) naming a job (:mod:`.jobs`:
``modes`` — trim and modes, ``scenario`` — a scenario's metrics, ``ocp`` — an optimal-control
plan, ``closed_loop`` — a controller flying the cruise), the base airship and the axes;
:func:`run_study` runs it (:mod:`.run`) on an executor (:mod:`.executors`) into a folder holding
the table (:mod:`.table`). The command line is ``airship-casadi study SPEC.toml --out DIR``;
``docs/studies.md`` is the guide.

Examples
--------
>>> spec = StudySpec.from_dict(
...     {"job": "modes", "grid": {"tank.x": [0.95, -0.95], "fuel_fraction": [1.0, 0.5, 0.0]}}
... )
>>> spec.n_cases, spec.plot["value"]
(6, 'pitch_pendulum.damping')
"""

from .executors import StudyExecutor, study_executor
from .fields import Field
from .job import Job
from .jobs import JOBS, get_job, register_job
from .run import StudyResult, run_study
from .spec import StudySpec, load_spec
from .table import read_table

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
