"""The study jobs of the package's cases (:mod:`airship_casadi.studies`): each module holds one
:class:`~airship_casadi.studies.job.Job`.

* :mod:`.closed_loop` — ``closed_loop``: a controller flying the cruise through the fuel burn.
"""

__all__: list[str] = []
