"""Simulation in a wind field: a uniform field is today's W(t) exactly, the wind the airship meets
and its rate along the flight (against finite differences), and a shear that changes nothing
but the wind at the CV when the hull gradient is off."""

import casadi as ca
import numpy as np
import pytest
from reference_physics import r_ib

from airship_casadi import AirshipParams
from airship_casadi.schedules import ControlSchedule, Step
from airship_casadi.simulation import Simulator, simulate
from airship_casadi.wind import DrydenTurbulence, OneMinusCosineGust, SteadyWind, StepWind
from airship_casadi.wind.fields import (
    BoundaryLayer,
    Downburst,
    LinearShear,
    ShearLine,
    UniformWind,
)
from airship_casadi.wind_input import evaluate_wind_input, field_dynamics

P = AirshipParams.as500()
PROFILES = {
    "gust": OneMinusCosineGust([-10.0, 2.0, 1.0], 50.0, 20.0),
    "step + steady": StepWind([0.0, 3.0, 0.0], 30.0, 4.0) + SteadyWind([1.0, 0.0, 0.5]),
    "dryden": DrydenTurbulence((1.0, 0.8, 0.5), (200.0, 200.0, 20.0), 20.0, seed=2, n_modes=8),
}


@pytest.mark.parametrize("name", sorted(PROFILES))
def test_uniform_field_is_the_time_profile_exactly(model, name):
    """The simulator's right-hand side with a profile (as the uniform field) is the expression
    graph of f(x, u, [W(t), dW(t)]), operation for operation."""
    prof = PROFILES[name]
    control = ControlSchedule(T_main=20.0, delta_e=Step(100.0, 0.1), layout=model.layout.control)
    new = Simulator(model)._rhs(control, UniformWind(prof))
    x, t, tb = ca.SX.sym("x", model.nx), ca.SX.sym("t"), ca.SX.sym("tb")
    u_pc, p_c = ca.SX.sym("u_pc", model.nu), ca.SX.sym("p_c", control.params().size)
    p_w = ca.SX.sym("p_w", prof.params().size)
    W, dW = prof.expr(t, p_w, tb)
    xdot = model.f(x, u_pc + control.expr(t, p_c, tb), ca.vertcat(W, dW))
    old = ca.Function("rhs", [x, t, tb, u_pc, p_c, p_w], [xdot])
    assert new.n_instructions() == old.n_instructions()
    rng = np.random.default_rng(3)
    for when in (10.0, 55.0, 120.0):
        args = [rng.normal(size=model.nx), when, when, rng.normal(size=model.nu)]
        args += [control.params(), prof.params()]
        np.testing.assert_array_equal(np.asarray(new(*args)), np.asarray(old(*args)))


def test_uniform_field_run_reports_the_profile(model):
    gust = PROFILES["gust"]
    t = np.arange(0.0, 100.0, 0.5)
    tr = simulate(model, model.hover_state(20.0), t, controls={"T_main": 20.0}, wind=gust)
    np.testing.assert_array_equal(tr.matrix(model.wind_names), gust.wind(t))


CLIMB = BoundaryLayer(6.0, 10.0, np.pi, exponent=0.2) + Downburst((300.0, 40.0), 200.0, 6.0)
FRONT = ShearLine((0.0, 0.0, 0.0), (0.0, 4.0, 0.0), 0.3, 350.0, 40.0, speed=-2.0)


def climb(model, field, t):
    x0 = model.hover_state(15.0)
    controls = {"T_main": 20.0, "delta_e": np.radians(-10.0)}
    return simulate(model, x0, t, controls=controls, wind=field)


@pytest.mark.parametrize("hull_gradient", [False, True])
def test_wind_and_its_rate_along_the_flight(airship, hull_gradient):
    model = airship(P, hull_gradient=hull_gradient)
    field = CLIMB + FRONT
    t = np.arange(0.0, 60.0, 0.01)
    tr = climb(model, field, t)
    assert tr["altitude"][-1] > 40.0 and tr["x"][-1] > 300.0  # through the layer and the front
    pos = tr.matrix(model.layout.state.group("position"))
    W, _, G = field.evaluate(pos, t)
    np.testing.assert_allclose(tr.matrix(["Wx", "Wy", "Wz"]), W, atol=1e-12)
    # the rate the model is given is the time derivative of the wind along the computed path
    fd = np.gradient(W, t, axis=0)[1:-1]
    rate = tr.matrix(["dWx", "dWy", "dWz"])[1:-1]
    assert np.abs(rate).max() > 0.05
    np.testing.assert_allclose(rate, fd, atol=2e-5)
    if hull_gradient:
        names = model.layout.wind.group("gradient")
        np.testing.assert_allclose(tr.matrix(names), G.reshape(-1, 9), atol=1e-12)


def test_shear_with_hull_gradient_off_changes_only_the_cv_wind(model):
    """f in a shear = the paper's f at the CV wind and its rate, computed here independently."""
    shear = LinearShear(
        [[0.0, 0.01, -0.05], [0.02, 0.0, 0.03], [0.0, -0.01, 0.0]], velocity=(2.0, -1.0, 0.0)
    )
    f_field = field_dynamics(model, shear)
    lay = model.layout.state
    rng = np.random.default_rng(5)
    for _ in range(5):
        x = model.hover_state(rng.uniform(10, 100))
        x[lay.slice("position")] += rng.normal(scale=50.0, size=3)
        x[lay.slice("attitude")] = rng.uniform(-0.5, 0.5, 3)
        x[lay.slice("velocity")] = rng.normal(scale=5.0, size=3)
        x[lay.slice("rates")] = rng.normal(scale=0.1, size=3)
        u = model.controls(T_main=10.0, delta_e=0.1)
        p = x[lay.slice("position")]
        W = shear.velocity0 + shear.gradient @ p
        V_g = r_ib(*x[lay.slice("attitude")]) @ x[lay.slice("velocity")] + W
        wind = np.r_[W, shear.gradient @ V_g]
        expect = model.xdot(x, u, wind)
        got = np.asarray(f_field(x, u, 0.0, 0.0, shear.params())).ravel()
        np.testing.assert_allclose(got, expect, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(evaluate_wind_input(model, shear, x, 0.0)[0], wind, atol=1e-12)
