"""Trim and linearisation in a steady wind field: level flight in a boundary layer is the trim in
the wind at its height, a climb through the shear is not steady, and the state matrix includes
the field's gradient (against finite differences of f(x, u, wind(x)))."""

import numpy as np
import pytest

from airship_casadi import AirshipModel, AirshipParams, Linearizer, Trimmer, TrimSpec
from airship_casadi.errors import InputError
from airship_casadi.field_trim import FieldLinearizer, hold_station, trim_in_field
from airship_casadi.linearize import linearize_trims
from airship_casadi.wind import SteadyWind
from airship_casadi.wind.fields import BoundaryLayer, Downburst
from airship_casadi.wind_input import evaluate_wind_input, field_dynamics

P = AirshipParams.as500()
LAYER = BoundaryLayer(5.0, 10.0, np.pi, exponent=0.2)  # a north wind, 5 m/s at 10 m
LEVEL = TrimSpec(airspeed=12.0, flight_path_angle=0.0, free=("T_main", "delta_e"), altitude=30.0)


@pytest.fixture(scope="module")
def trimmers():
    return Trimmer(P), Trimmer(AirshipModel(P, hull_gradient=True))


def test_level_flight_in_a_boundary_layer_is_the_trim_in_its_wind(trimmers):
    plain, _ = trimmers
    trim = trim_in_field(plain, LEVEL, LAYER, north=100.0, east=-20.0)
    W = LAYER([0.0, 0.0, -30.0], 0.0)[0]
    assert trim.spec.wind == pytest.approx(tuple(W)) and W[0] == pytest.approx(-5 * 3**0.2)
    ref = plain.solve(TrimSpec(**{**LEVEL.__dict__, "wind": tuple(W)}))
    np.testing.assert_allclose(trim.u, ref.u, atol=1e-10)
    lay = plain.model.layout.state
    np.testing.assert_allclose(trim.x[lay.slice("position")], [100.0, -20.0, -30.0])
    np.testing.assert_allclose(
        trim.x[lay.indices("rigid")][3:], ref.x[lay.indices("rigid")][3:], atol=1e-10
    )
    G = np.array(trim.spec.wind_gradient)
    assert G[0, 2] == pytest.approx(-0.2 * W[0] / 30.0)  # dWx/dz = -dWx/dh at 30 m


def test_a_climb_through_the_shear_is_not_steady(trimmers):
    plain, _ = trimmers
    climb = TrimSpec(**{**LEVEL.__dict__, "flight_path_angle": 0.05})
    with pytest.raises(InputError, match=r"not a steady state in this wind field.*dW/dt"):
        trim_in_field(plain, climb, LAYER)
    trim_in_field(plain, climb, SteadyWind([-5.0, 0.0, 0.0]))  # steady in a uniform wind


def test_holding_station_in_the_outflow_of_a_downburst(trimmers):
    """Ground speed zero at the edge of a downburst, facing its outflow: the downflow grows
    towards the core along the hull, and the hull-gradient model trims with another elevator."""
    plain, hull = trimmers
    burst = Downburst((0.0, 0.0), radius=300.0, core_speed=15.0, outflow_depth=150.0)
    free = ("T_main", "gamma", "delta_e")
    a, b = (hold_station(tr, burst, 250.0, 0.0, 60.0, free) for tr in (plain, hull))
    for trim, model in ((a, plain.model), (b, hull.model)):
        wind = evaluate_wind_input(model, burst, trim.x, 0.0)[0]
        xdot = model.xdot(trim.x, trim.u, wind)
        np.testing.assert_allclose(xdot[model.layout.state.slice("position")], 0, atol=1e-7)
        assert abs(trim.state["psi"]) == pytest.approx(np.pi)  # facing the outflow: to the core
    G = np.array(a.spec.wind_gradient)
    assert G[2, 0] < 0  # down: the downflow grows towards the core (-x)
    shift = np.degrees(b.control["delta_e"] - a.control["delta_e"])
    assert 0.05 < abs(shift) < 5.0
    # the gradient enters the linearisation of the hull-gradient model's trims
    lm = linearize_trims([b], Linearizer(hull.model))
    assert lm.w0[0, hull.model.layout.wind.index("dWz_dx")] == pytest.approx(G[2, 0])


@pytest.mark.parametrize("hull_gradient", [False, True])
def test_state_matrix_includes_the_field_gradient(trimmers, hull_gradient):
    trimmer = trimmers[hull_gradient]
    model = AirshipModel(P, hull_gradient=hull_gradient)  # burning: fuel states move too
    field = LAYER + Downburst((150.0, 0.0), 200.0, 4.0)
    trim = trim_in_field(trimmer, LEVEL, LAYER)
    x, u = trim.x.copy(), trim.u
    lm = FieldLinearizer(model, field).at(x, u, t=0.0)
    f = field_dynamics(model, field)
    h = 1e-6
    fd = np.column_stack(
        [
            (
                np.asarray(f(x + h * e, u, 0.0, 0.0, field.params()))
                - np.asarray(f(x - h * e, u, 0.0, 0.0, field.params()))
            ).ravel()
            / (2 * h)
            for e in np.eye(model.nx)
        ]
    )
    np.testing.assert_allclose(lm.A[0], fd, atol=1e-6)
    plain = Linearizer(model).at(x, u, lm.w0[0])
    np.testing.assert_allclose(lm.B[0], plain.B[0], atol=1e-12)
    np.testing.assert_allclose(lm.E[0], plain.E[0], atol=1e-12)
    coupling = lm.A[0] - plain.A[0]
    st = model.layout.state
    assert abs(coupling[st.index("x"), st.index("z")]) > 1e-3  # the north wind changes with z
    assert abs(coupling[st.index("u"), st.index("w")]) > 1e-3  # a sink meets a weaker wind
    uniform = FieldLinearizer(model, SteadyWind(lm.w0[0, :3])).at(x, u)
    np.testing.assert_allclose(
        uniform.A[0], Linearizer(model).at(x, u, uniform.w0[0]).A[0], atol=1e-12
    )


def test_the_plain_api_takes_a_field_and_a_uniform_one_is_the_plain_route(trimmers):
    """Trimmer.solve, sweep and Linearizer take the wind as a field; in a uniform steady field
    the trims, their linearisations and modes equal (every bit) the plain ones in its wind."""
    from airship_casadi.modes import mode_table
    from airship_casadi.trim.sweep import sweep

    plain, _ = trimmers
    W = (3.0, 0.0, -0.5)
    calm_spec = TrimSpec(**{**LEVEL.__dict__, "wind": W})
    steady = SteadyWind(list(W))
    a, b = plain.solve(calm_spec), plain.solve(LEVEL, wind=steady)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u) and b.spec.wind == W
    fractions = [1.0, 0.5]
    swept = [sweep(calm_spec, fractions, plain), sweep(LEVEL, fractions, plain, wind=steady)]
    model = AirshipModel(P)
    lms = [
        linearize_trims(swept[0].results, Linearizer(model)),
        linearize_trims(swept[1].results, Linearizer(model, wind=steady)),
    ]
    for key in ("A", "B", "E", "w0", "xdot0"):
        assert np.array_equal(getattr(lms[0], key), getattr(lms[1], key)), key
    drop = ("position", "heading", "fuel")
    assert mode_table(lms[0].reduce(drop)) == mode_table(lms[1].reduce(drop))
    # a field that varies in space: the trim is the field's at the point, A has its gradient
    layered = plain.solve(LEVEL, wind=LAYER, north=100.0)
    assert layered.x[model.index("x")] == 100.0
    assert layered.spec.wind == pytest.approx(tuple(LAYER([100.0, 0.0, -30.0], 0.0)[0]))
    lm = Linearizer(model, wind=LAYER).at(layered.x, layered.u)
    flat = Linearizer(model).at(layered.x, layered.u, lm.w0[0])
    assert abs(lm.A[0, model.index("x"), model.index("z")] - flat.A[0, 0, 2]) > 1e-3
    with pytest.raises(InputError, match="W: this Linearizer takes the wind from its field"):
        Linearizer(model, wind=LAYER).at(layered.x, layered.u, lm.w0[0])
