"""The registry of study jobs, and what a worker runs: :func:`run_chunk`.

:data:`JOBS` (a :class:`~airship_casadi.registry.Registry`) maps a job's name to its
:class:`~airship_casadi.studies.job.Job` instance. This package has none of its own: the
package's cases register theirs (``modes``, ``scenario``, ``ocp``, ``closed_loop``:
:mod:`airship_casadi.cases.jobs`), and a plug-in adds its own the same way, with
:func:`register_job` or ``JOBS.register(name, job, help=...)`` (:mod:`airship_casadi.registry`).
A new job is one file: a :class:`Job` subclass and its registration.

**What a worker is sent.** A :class:`Chunk` is plain data: the job (a small picklable object),
its settings, the base parameter set as a dict, the codegen switch and a few cases that share one
airship. The worker rebuilds the airship from the parameters, runs :meth:`Job.prepare` once per
airship — its models, trimmers, integrators and, with code generation, the compiled libraries in
the worker machine's own cache (``$AIRSHIP_CASADI_CACHE``) — and keeps the last
:data:`PREPARED_CACHE` of them for the chunks that follow. A case that raises becomes a row with
its error; ``KeyboardInterrupt`` is never caught, nor a failure that an interrupt caused inside
CasADi (:func:`~airship_casadi.parallel.interrupted`).
"""

from __future__ import annotations

import json
import os
import socket
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..errors import InputError
from ..interrupts import interrupted
from ..registry import Registry

if TYPE_CHECKING:
    from .job import Job

__all__ = [
    "JOBS",
    "PREPARED_CACHE",
    "Chunk",
    "CaseOutcome",
    "register_job",
    "get_job",
    "run_chunk",
    "clear_prepared",
]

#: The study jobs by name: :class:`Job` instances, or ``"module:attribute"`` paths of a
#: :class:`Job` subclass (imported and instantiated on first use by :func:`get_job`).
#: Importing this module imports neither CasADi nor NumPy: a plug-in registers its jobs cheaply.
JOBS = Registry("study job")
#: How many prepared airships a worker keeps (least recently used dropped first).
PREPARED_CACHE = 8

_prepared: OrderedDict[str, Any] = OrderedDict()


def register_job(job: Job, *, replace: bool = False) -> Job:
    """Add ``job`` (a :class:`Job` instance with a new ``name``) to :data:`JOBS`, its
    ``description`` as the help. Workers get the job object with every chunk, so its class must
    be importable there (a module, or a plug-in file the workers load:
    :mod:`airship_casadi.registry`).

    Parameters
    ----------
    job : Job
        The job.
    replace : bool
        Allow replacing a job of the same name.

    Returns
    -------
    Job
        ``job``.
    """
    from .job import Job

    if not isinstance(job, Job) or not job.name:
        raise InputError(f"a study job must be a named Job instance, got {job!r}")
    return JOBS.register(job.name, job, help=job.description, replace=replace)


def get_job(name: str) -> Job:
    """The job called ``name``; :class:`~airship_casadi.errors.InputError` listing the jobs if
    there is none.

    Parameters
    ----------
    name : str
        The job's name.

    Returns
    -------
    Job
    """
    from .job import Job

    job = JOBS.get(name)
    if isinstance(job, type) and issubclass(job, Job):  # a class registered by its path
        job = JOBS.register(name, job(), help=JOBS.help(name), replace=True)
    if not isinstance(job, Job):
        raise InputError(f"the study job {name!r} is {job!r}, not a Job instance")
    return job


@dataclass(frozen=True)
class Chunk:
    """Cases of one airship, sent to a worker as one task.

    Parameters
    ----------
    job : Job
        The job that runs the cases.
    settings : dict
        The job's checked settings.
    params : dict
        The base parameter set (:meth:`AirshipParams.to_dict` form).
    codegen : bool or str
        The code-generation switch (``False``, ``True`` or ``"auto"``).
    context : dict
        Values shared by the chunk's cases: parameter paths and the job's ``context_fields``.
    cases : tuple of (int, dict)
        The cases: index and the values of the job's other fields.
    """

    job: Job
    settings: dict
    params: dict
    codegen: bool | str
    context: dict
    cases: tuple[tuple[int, dict], ...]


@dataclass(frozen=True)
class CaseOutcome:
    """What one case gave.

    Parameters
    ----------
    index : int
        The case's number in the study.
    status : str
        ``"ok"`` or ``"failed"``.
    error : str or None
        ``"Type: message"`` (one line) of a failure.
    outputs : dict
        The job's outputs (empty on failure).
    seconds : float
        Wall time of the case, its share of the airship's set-up included (s).
    worker : str
        ``host:pid`` of the process that ran it.
    """

    index: int
    status: str
    error: str | None
    outputs: dict
    seconds: float
    worker: str


def _one_line(exc: BaseException) -> str:
    return " ".join(f"{type(exc).__name__}: {exc}".split())


def _prepared_for(chunk: Chunk) -> Any:
    from .fields import with_parameters

    job = chunk.job
    key = json.dumps(
        [
            type(job).__qualname__,
            job.name,
            chunk.settings,
            chunk.params,
            chunk.codegen,
            chunk.context,
        ],
        sort_keys=True,
    )
    if key in _prepared:
        _prepared.move_to_end(key)
        return _prepared[key]
    paths = {k: v for k, v in chunk.context.items() if k not in job.context_fields}
    own = {k: v for k, v in chunk.context.items() if k in job.context_fields}
    params = with_parameters(chunk.params, paths)
    prepared = job.prepare(params, chunk.settings, chunk.codegen, own)
    _prepared[key] = prepared
    while len(_prepared) > PREPARED_CACHE:
        _prepared.popitem(last=False)
    return prepared


def clear_prepared() -> None:
    """Forget the airships this process has prepared (the next chunk of each sets it up again):
    frees their models and solvers, and makes timings start cold."""
    _prepared.clear()


def run_chunk(chunk: Chunk) -> list[CaseOutcome]:
    """Run the cases of ``chunk`` in this process (a worker); one :class:`CaseOutcome` per case,
    in the chunk's order.

    Parameters
    ----------
    chunk : Chunk
        The cases, their job and airship.

    Returns
    -------
    list of CaseOutcome
    """
    worker = f"{socket.gethostname()}:{os.getpid()}"
    out = []
    t0 = time.perf_counter()
    try:
        prepared = _prepared_for(chunk)
        failure = None
    except Exception as exc:  # the airship itself is invalid: every case of it fails
        prepared, failure = None, _one_line(exc)
    for index, values in chunk.cases:
        if failure is not None:
            out.append(CaseOutcome(index, "failed", failure, {}, 0.0, worker))
            continue
        try:
            outputs = chunk.job.run(prepared, chunk.settings, values)
            status, error = "ok", None
        except Exception as exc:  # recorded as the case's row, unless it was Ctrl-C in disguise
            if interrupted():
                raise KeyboardInterrupt from exc
            outputs, status, error = {}, "failed", _one_line(exc)
        t1 = time.perf_counter()
        out.append(CaseOutcome(index, status, error, outputs, t1 - t0, worker))
        t0 = t1
    return out
