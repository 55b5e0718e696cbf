"""The study jobs of the package's cases (:mod:`airship_casadi.studies`), registered by
:mod:`airship_casadi.cases.registrations`: each module holds one
:class:`~airship_casadi.studies.job.Job`.

* :mod:`.modes` — ``modes``: trim, linearise and name the modes;
* :mod:`.scenario` — ``scenario``: a case of one of the paper's scenarios, summarised over its
  window;
* :mod:`.ocp` — ``ocp``: a named optimal-control problem solved and replayed;
* :mod:`.closed_loop` — ``closed_loop``: a controller flying the cruise through the fuel burn.
"""

__all__: list[str] = []
