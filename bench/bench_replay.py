"""The replay that proves a plan: its cost at the tolerance the acceptance needs.

For each named problem at its defaults (cruise 5000 s N = 100, climb, gust, and mass-trim on both
mass-moving airships) the plan is solved once and checked twice in the same process
(``ocp.replay.check``: one dense replay, outputs every ``DENSE_STEP`` = 1 s, CVODES restarted
only where the controls change): at 1e-10 (the tolerance the replays used before) and at
``REPLAY_TOL``. Rows: best-of-3 wall time of the check at each tolerance; notes: how far the
acceptance measures move (largest change of a band or terminal violation as a fraction of its
tolerance, relative change of the replayed objective) and the CVODES segments against the
number of control intervals. Target: every violation moves by less than 1e-3 of its tolerance
and the objective by less than 1e-5 of itself.

Run: ``python bench/bench_replay.py [--quick]`` (quick: cruise and mass-trim only).
"""

from __future__ import annotations

from common import Row, best_time, cli

OLD_TOL = 1e-10


def _problems(quick: bool):
    from airship_casadi.cases import problems
    from airship_casadi.params import AirshipParams

    model = problems.normal_model()
    start = problems.steady_start(model)
    out = {"cruise": problems.cruise(model, start=start)}
    if not quick:
        out["climb"] = problems.climb(model, start=start)
        out["gust"] = problems.gust(model, wind=problems.fig7_gust(), start=start)
    for name in ("as500_two_tanks",) if quick else ("as500_two_tanks", "as500_ballonets"):
        trim = problems.mass_trim_model(AirshipParams.example(name))
        out[f"mass-trim ({name})"] = problems.mass_trim(trim, start=problems.steady_start(trim))
    return out


def _moved(old, new) -> float:
    """Largest change of a violation between two checks, as a fraction of its tolerance."""
    keys = list(old.tolerance)
    both = {**old.path, **old.final}, {**new.path, **new.final}
    return max((abs(both[1][k] - both[0][k]) / old.tolerance[k] for k in keys), default=0.0)


def run(quick: bool = False) -> list[Row]:
    from airship_casadi.cases import problems
    from airship_casadi.ocp.replay import REPLAY_TOL, check

    rows = []
    for name, prob in _problems(quick).items():
        solver = prob.solver()
        plan = solver.solve(guess=problems.reference_guess(prob) if name == "cruise" else None)
        old, new = check(solver, plan, tol=OLD_TOL), check(solver, plan, tol=REPLAY_TOL)
        t_old, t_new = (
            best_time(lambda s=solver, p=plan, t=tol: check(s, p, tol=t), repeat=3)
            for tol in (OLD_TOL, REPLAY_TOL)
        )
        moved = _moved(old, new)
        rel = abs(new.objective / old.objective - 1)
        segments = new.trajectory.meta.get("segments")
        rows.append(
            Row(
                "replay",
                f"{name}: check",
                f"rtol=atol={REPLAY_TOL:g}",
                t_new,
                f"rtol=atol={OLD_TOL:g}",
                t_old,
                "s",
                "moved < 1e-3, objective < 1e-5",
                moved < 1e-3 and rel < 1e-5,
                f"moved {moved:.1e} of tolerance, objective {rel:.1e}, {segments} segments for "
                f"{len(plan.u)} intervals, {len(new.trajectory.t)} samples, held "
                f"{new.bands_held}/{old.bands_held}",
            )
        )
        if name == "cruise":
            rows.append(_cli_replays(solver, plan, prob))
    return rows


def _cli_replays(solver, plan, prob) -> Row:
    """The two replays ``airship-casadi ocp cruise --out DIR`` runs after its solve: the check
    of the plan and the flight with the start controls held."""
    import numpy as np

    from airship_casadi.ocp.replay import REPLAY_TOL, check, replay

    held = (plan.t, np.tile(prob.u0, (len(plan.u), 1)))

    def both(tol):
        check(solver, plan, tol=tol)
        replay(prob.model, held, prob.x0, prob.wind, tol=tol)

    old, new = (best_time(lambda t=tol: both(t), repeat=3) for tol in (OLD_TOL, REPLAY_TOL))
    return Row(
        "replay",
        "ocp cruise --out DIR: its replays (plan check + controls held)",
        f"rtol=atol={REPLAY_TOL:g}",
        new,
        f"rtol=atol={OLD_TOL:g} (before)",
        old,
        "s",
        note="5001 samples each",
    )


if __name__ == "__main__":
    cli(run, "OCP replay check: tolerance and cost", "cruise and one mass-trim airship only")
