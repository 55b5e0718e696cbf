"""Wind fields through the OCP: a uniform field (or a profile) plans bit for bit as the time
profile does; a field that varies in space is evaluated at the nodes' and stages' positions in
every transcription, and its plan holds when replayed in the simulator in the same field."""

import numpy as np
import pytest

from airship_casadi.cases import problems
from airship_casadi.errors import InputError
from airship_casadi.ocp import Collocation, MultipleShooting
from airship_casadi.ocp.replay import check, replay
from airship_casadi.wind.fields import BoundaryLayer, LinearShear, UniformWind, as_field
from airship_casadi.wind.profiles import SteadyWind
from airship_casadi.wind_input import evaluate_wind_input

#: A headwind growing by 0.1 m/s per km north (zero at the start): along the 500 s cruise the
#: airship meets up to about 0.5 m/s, and dW/dt = G V_g = 1e-3 m/s^2 all along.
SHEAR = LinearShear([[1e-4, 0, 0], [0, 0, 0], [0, 0, 0]])


def _same_plan(a, b):
    for key in ("t", "x", "u"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
    assert np.array_equal(a.decision, b.decision)


def test_a_uniform_field_plans_the_gust_bit_for_bit_as_its_profile(burning_model, normal_start):
    """The gust problem with the Fig. 7 gust as a profile and as a UniformWind: the same plan,
    every bit, in multiple shooting and in collocation."""
    for transcription in (MultipleShooting(), Collocation(degree=2)):
        plans = [
            problems.gust(
                burning_model,
                normal_start,
                wind=w,
                horizon=60.0,
                n_intervals=12,
                transcription=transcription,
            ).solve()
            for w in (problems.fig7_gust(20.0), UniformWind(problems.fig7_gust(20.0)))
        ]
        _same_plan(*plans)
        assert plans[0].stats.status == "Solve_Succeeded"


def test_the_cruise_in_a_calm_uniform_field_is_the_calm_cruise(burning_model, normal_start):
    """The named cruise (its own transcription) calm and in the calm field ``as_field(None)``
    (and in a zero steady profile): the same plan and objective, every bit."""
    kwargs = dict(start=normal_start, horizon=400.0, n_intervals=8)
    calm = problems.cruise(burning_model, **kwargs)
    reference = calm.solve(guess=problems.reference_guess(calm))
    for wind in (as_field(None), SteadyWind([0.0, 0.0, 0.0])):
        prob = problems.cruise(burning_model, wind=wind, **kwargs)
        assert not prob.spatial_wind
        plan = prob.solve(guess=problems.reference_guess(prob))
        _same_plan(reference, plan)
        assert prob.solver().objective(plan.t, plan.x, plan.u) == calm.solver().objective(
            reference.t, reference.x, reference.u
        )


def test_the_paper_gust_figure_in_a_uniform_field_is_bit_identical():
    """The paper's gust scenario (Figs. 7-8) simulated with its profile and with the profile as
    a UniformWind: every sample equal."""
    from airship_casadi.cases.scenarios import scenario
    from airship_casadi.simulation import simulate

    sc = scenario("gust", dt=5.0)
    case = sc.cases[0]
    runs = [
        simulate(case.model, case.x0, sc.t_grid, controls=case.controls, wind=w)
        for w in (case.wind, UniformWind(case.wind))
    ]
    names = case.model.state_names
    assert np.array_equal(runs[0].matrix(names), runs[1].matrix(names))
    assert np.ptp(runs[0]["u"]) > 1.0  # the gust is felt


def test_a_field_is_evaluated_at_the_state_inside_the_dynamics(burning_model, normal_start):
    """The problem's reduced dynamics in a field that varies in space equal the model's
    derivative with the field's wind input at the full state (position, and dW/dt along the
    ground velocity), at a state away from the start."""
    prob = problems.cruise(burning_model, normal_start, horizon=400.0, n_intervals=8, wind=SHEAR)
    assert prob.spatial_wind and prob.wind_rows == 1
    assert "y" not in prob.states  # the field has no east wind: longitudinal reduction kept
    x = prob.x0.copy()
    x[burning_model.index("x")] = 2000.0
    x[burning_model.index("w")] = 0.3
    t = 100.0
    wind = evaluate_wind_input(burning_model, SHEAR, x, t)[0]
    assert wind[burning_model.wind_names.index("Wx")] == pytest.approx(0.2, rel=1e-12)
    assert wind[burning_model.wind_names.index("dWx")] != 0.0
    expected = np.asarray(burning_model.f(x, prob.u0, wind)).ravel()[prob.state_indices]
    got = np.asarray(prob.dynamics(x[prob.state_indices], prob.u0[prob.free_indices], t)[0])
    np.testing.assert_allclose(got.ravel(), expected, rtol=1e-12, atol=1e-15)
    with pytest.raises(InputError, match="depends on the position"):
        prob.wind_at([0.0])


def test_uniform_fields_that_are_not_one_profile_are_sampled_in_time(burning_model, normal_start):
    """A sum of profiles as a field (uniform, not a UniformWind) is sampled like the profile of
    the sum (to round-off); a hull-gradient model gets the full wind input (gradient zero)."""
    from airship_casadi import AirshipModel
    from airship_casadi.ocp import OptimalControlProblem

    gust, steady = problems.fig7_gust(10.0), SteadyWind([1.0, 0.0, 0.5])
    x0, u0 = normal_start
    t = np.linspace(0.0, 40.0, 81)
    summed = OptimalControlProblem(burning_model, x0, u0, 40.0, 4, wind=UniformWind(gust) + steady)
    single = OptimalControlProblem(burning_model, x0, u0, 40.0, 4, wind=gust + steady)
    assert not summed.spatial_wind and summed.wind_rows == burning_model.nw
    np.testing.assert_allclose(summed.wind_at(t), single.wind_at(t), rtol=0, atol=1e-14)
    hull = AirshipModel(burning_model.params, time_varying_mass=True, hull_gradient=True)
    prob = OptimalControlProblem(hull, x0, u0, 40.0, 4, wind=gust)
    w = prob.wind_at(t)
    lay = hull.layout.wind
    assert w.shape == (t.size, hull.nw) and not w[:, lay.slice("gradient")].any()
    np.testing.assert_array_equal(w[:, lay.slice("velocity")], gust.wind(t)[:, :3])


def test_an_east_wind_field_keeps_the_lateral_states(burning_model, normal_start):
    """A boundary layer blowing towards east pushes the flight sideways: all states kept; one
    towards north keeps the longitudinal reduction."""
    kw = dict(start=normal_start, horizon=400.0, n_intervals=8)
    east = problems.cruise(burning_model, wind=BoundaryLayer(3.0, direction=np.pi / 2), **kw)
    north = problems.cruise(burning_model, wind=BoundaryLayer(3.0, direction=0.0), **kw)
    assert "y" in east.states and "v" in east.states
    assert "y" not in north.states


def test_the_ocp_refuses_a_wind_of_another_type(burning_model, normal_start):
    with pytest.raises(InputError, match="wind must be a WindProfile or a WindField"):
        problems.cruise(burning_model, normal_start, horizon=400.0, n_intervals=8, wind=3.0)


def _plan_through_the_shear(model, start, transcription):
    prob = problems.cruise(
        model, start, horizon=500.0, n_intervals=10, wind=SHEAR, transcription=transcription
    )
    solver = prob.solver()
    plan = solver.solve()
    assert plan.stats.status == "Solve_Succeeded"
    return prob, solver, plan


@pytest.mark.parametrize(
    "transcription",
    [
        None,
        pytest.param(MultipleShooting(), marks=pytest.mark.slow),
        Collocation(scheme="legendre"),
    ],
    ids=["cruise-default", "rk4", "legendre"],
)
def test_a_plan_through_a_linear_shear_holds_on_its_replay(
    burning_model, normal_start, transcription
):
    """The cruise planned through a horizontal shear and replayed densely (CVODES at
    REPLAY_TOL) in the same field: the replay follows the plan's nodes and holds the bands; the
    same controls replayed in calm air end hundreds of metres away (the field was planned for)."""
    _, solver, plan = _plan_through_the_shear(burning_model, normal_start, transcription)
    checked = check(solver, plan)
    assert checked.bands_held, checked.as_dict()
    names = burning_model.state_names
    nodes = checked.trajectory.matrix(names)[np.isin(checked.trajectory.t, plan.t)]
    # metres over 10 km: the transcriptions' own error (Gauss-Legendre uncorrected: 1.2 cm)
    assert np.abs(nodes[:, burning_model.index("x")] - plan["x"]).max() < 0.05
    assert np.abs(nodes[:, burning_model.index("z")] - plan["z"]).max() < 0.05
    calm = replay(burning_model, plan, plan.x[0]).matrix(names)[-1]
    assert abs(calm[burning_model.index("x")] - nodes[-1, burning_model.index("x")]) > 100.0


@pytest.mark.slow
def test_a_plan_through_a_linear_shear_with_cvodes_shooting(burning_model, normal_start):
    """CVODES shooting integrates the field in time and space (no 'constant wind' limit) and
    agrees with RK4 shooting on the objective."""
    transcription = MultipleShooting(integrator={"method": "cvodes"})
    _, solver, plan = _plan_through_the_shear(burning_model, normal_start, transcription)
    _, rk4_solver, rk4 = _plan_through_the_shear(burning_model, normal_start, MultipleShooting())
    checked = check(solver, plan)
    assert checked.bands_held
    assert checked.objective == pytest.approx(check(rk4_solver, rk4).objective, rel=1e-6)
