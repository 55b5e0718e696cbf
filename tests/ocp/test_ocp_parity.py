"""Every named problem with every transcription: the plans, replayed in the simulator, agree —
every band held as well as the multiple-shooting plan holds it, the replayed objective within
1 % of the shooting one's. Small problems in the default suite; the defaults (docs/ocp.md's
measurements) marked slow."""

import numpy as np
import pytest

from airship_casadi.cases import problems
from airship_casadi.ocp import Collocation
from airship_casadi.ocp.replay import check

PARITY = 0.01  # relative difference of the replayed objectives

#: Small versions of the named problems (seconds each).
SMALL = {
    "cruise": lambda m, s: problems.cruise(m, start=s, horizon=800.0, n_intervals=16),
    "climb": lambda m, s: problems.climb(
        m, start=s, altitude_gain=100.0, distance=800.0, n_intervals=12, max_horizon=200.0
    ),
    "gust": lambda m, s: problems.gust(
        m, start=s, wind=problems.fig7_gust(start=20.0), horizon=60.0, n_intervals=30
    ),
}


def _guess(prob):
    return problems.reference_guess(prob) if prob.name == "cruise" else None


def _reference(prob):
    """The multiple-shooting plan of ``prob``, replayed and checked."""
    reference = prob.solver(problems.SHOOTING[prob.name])
    return check(reference, reference.solve(guess=_guess(prob)))


def _agree(prob, transcription, ref=None):
    """Solve ``prob`` by ``transcription`` (None: its default); assert parity with the shooting
    plan ``ref`` (None: solved here)."""
    guess = _guess(prob)
    ref = _reference(prob) if ref is None else ref
    solver = prob.solver(transcription)
    plan = solver.solve(guess=guess)
    mine = check(solver, plan)
    assert abs(mine.objective / ref.objective - 1.0) <= PARITY, (mine.objective, ref.objective)
    limits = {**ref.path, **ref.final}
    for key, excursion in {**mine.path, **mine.final}.items():
        assert excursion <= max(mine.tolerance[key], 1.05 * limits[key]), (key, excursion)
    assert ref.bands_held or prob.name == "cruise"  # the reference itself holds them
    return plan


@pytest.fixture(scope="module")
def small(burning_model, normal_start):
    """``small(name)``: the small problem and its shooting reference, solved once for every
    transcription it is compared with."""
    solved = {}

    def get(name):
        if name not in solved:
            prob = SMALL[name](burning_model, normal_start)
            solved[name] = prob, _reference(prob)
        return solved[name]

    return get


@pytest.mark.parametrize(
    "name",
    # the climb's shooting reference alone is half a minute (free final time, 1 s RK4 steps): its
    # solve and replay are pinned fast by test_ocp_cli's climb, the parity code by the others
    [pytest.param(n, marks=pytest.mark.slow) if n == "climb" else n for n in SMALL],
)
@pytest.mark.parametrize(
    "transcription",
    [None, Collocation(degree=3, subintervals=2, refine=8)],
    ids=["default", "radau3x2-corrected"],
)
def test_small_problems_agree_across_transcriptions(small, name, transcription):
    prob, ref = small(name)
    plan = _agree(prob, transcription, ref)
    assert plan.transcription.startswith("collocation")


def test_uncorrected_collocation_is_worse_in_replay_than_the_corrected(burning_model, normal_start):
    """Why the cruise's collocation is corrected: plain Radau IIA of degree 3 on its 50 s
    intervals errs at the nodes by enough to converge to another plan, several per cent worse
    when replayed; corrected to the shooting integrator it is not."""
    prob = problems.cruise(burning_model, start=normal_start)
    guess = problems.reference_guess(prob)
    plain = prob.solver(Collocation(degree=3))
    loose = check(plain, plain.solve(guess=guess))
    corrected = prob.solver(Collocation(degree=3, refine=8))
    tight = check(corrected, corrected.solve(guess=guess))
    assert loose.objective > 1.05 * tight.objective
    assert tight.bands_held


@pytest.mark.slow
@pytest.mark.parametrize("name", ["cruise", "climb", "gust"])
def test_named_problems_at_their_defaults_agree(name):
    """The measurements of docs/ocp.md: each named problem at its defaults, its default
    transcription against multiple shooting."""
    plan = _agree(problems.PROBLEMS[name](), None)
    assert np.isfinite(plan.stats.objective)


def test_correction_needs_radau():
    from airship_casadi import InputError

    with pytest.raises(InputError, match="L-stable"):
        Collocation(scheme="legendre", refine=2)
    assert Collocation(scheme="legendre").refine == 0
