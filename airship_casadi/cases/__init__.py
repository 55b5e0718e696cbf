"""The paper's cases and the named examples, built on the library below.

Nothing in the library imports this package (``tests/package/test_architecture.py`` checks it); the
command line and the user do.

* :mod:`.scenarios` — the paper's scenarios (Figs. 2–12) and their linearisation;
* :mod:`.paper` — Figs. 2–12 and the comparison table;
* :mod:`.sign_study` — the evidence for the sign reading of Eq. (42);
* :mod:`.asymmetric_burn` — the twin-engine airship's asymmetric burn;
* :mod:`.problems` — the named optimal-control problems ``cruise``, ``climb``, ``gust`` and
  ``mass-trim``;
* :mod:`.plan_comparison` — the mass-trim plan against the elevator plan, replayed and measured;
* :mod:`.missions` — level cruise, station keeping and a climb in the standard atmosphere;
  :mod:`.envelope` — the envelope rule of their climb rate; :mod:`.mission_problems` — the
  missions as optimal-control problems; :mod:`.station_bound` — the least distance any
  controller can keep the station-keeping airship at through a gust;
  :mod:`.station_control` — a station keeper that sees the gust (``station-lqr``).
"""

__all__: list[str] = []
