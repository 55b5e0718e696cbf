"""The shooting-interval integrator: RK4 against an adaptive integrator, the longitudinal
reduction against the full state, CVODES option against RK4, and the builder's input checks."""

import numpy as np
import pytest

from airship_casadi import InputError
from airship_casadi.layout import WIND_LAYOUT
from airship_casadi.ocp import IntervalIntegrator, MultipleShooting, OptimalControlProblem
from airship_casadi.ocp.reduction import LATERAL_STATES, longitudinal_states
from airship_casadi.ocp.replay import replay
from airship_casadi.wind import OneMinusCosineGust


def test_rk4_interval_converges_to_dop853_at_fourth_order(burning_model, normal_start):
    m = burning_model
    x0, _u0 = normal_start
    u = m.controls(T_main=22.0, delta_e=np.radians(5))
    ref = replay(m, (np.array([0.0, 20.0]), u[None, :]), x0, tol=1e-10).matrix(m.state_names)[-1]
    err = []
    for n in (20, 40):
        xf = np.asarray(
            IntervalIntegrator(m, substeps=n).step(x0, u, np.zeros((6, 2 * n + 1)), 20.0)
        ).ravel()
        err.append(np.max(np.abs(xf - ref)))
    assert err[0] < 1e-2  # 1 s steps: sub-centimetre over 20 s
    assert err[1] < err[0] / 12  # 4th order: halving h divides the error by ~16
    theta = m.index("theta")
    assert abs(ref[theta] - x0[theta]) > 1e-3  # the elevator really moved the pitch


def test_longitudinal_reduction_is_exact(burning_model, normal_start):
    m = burning_model
    x0, u0 = normal_start
    keep = longitudinal_states(m, x0, u0, ("T_main", "delta_e"), np.zeros((2, 6, 3)))
    assert [n for n in m.state_names if n not in keep] == list(LATERAL_STATES)
    full = IntervalIntegrator(m, 5).step
    free = ("T_main", "delta_e")
    red = IntervalIntegrator(m, 5, free_controls=free, u_fixed=u0, states=keep, x_fixed=x0).step
    kept = m.layout.state.indices(*keep)
    u = m.controls(T_main=18.0, delta_e=-0.1)
    wind = np.zeros((6, 11))
    wind[WIND_LAYOUT.index("Wx")], wind[WIND_LAYOUT.index("dWx")] = -3.0, 0.2
    xf = np.asarray(full(x0, u, wind, 5.0)).ravel()
    xr = np.asarray(red(x0[kept], [18.0, -0.1], wind, 5.0)).ravel()
    np.testing.assert_allclose(xr, xf[kept], rtol=0, atol=1e-12)
    # a lateral control or a sideslip start keeps every state
    assert len(longitudinal_states(m, x0, u0, ("T_main", "delta_r"), np.zeros((2, 6, 3)))) == m.nx
    x_side = x0.copy()
    x_side[m.index("v")] = 0.5
    assert len(longitudinal_states(m, x_side, u0, ("T_main",), np.zeros((2, 6, 3)))) == m.nx


def _small_cruise(m, x0, u0, integrator, N):
    prob = OptimalControlProblem(m, x0, u0, 60.0, N, ("T_main", "delta_e"))
    prob.bound_control("delta_e", -0.5, 0.5).bound_control("T_main", 0, 30)
    theta0 = float(x0[m.index("theta")])
    prob.track("theta", theta0 + np.radians(1), scale=0.01).effort("delta_e", 1e-3, 0.1)
    return prob.solve(transcription=MultipleShooting(integrator={"method": integrator}))


def test_rk4_and_cvodes_transcriptions_agree(burning_model, normal_start):
    """Rockit-style check: the same OCP with two integrators gives the same plan."""
    m = burning_model
    x0, u0 = normal_start
    a = _small_cruise(m, x0, u0, "rk4", 6)
    b = _small_cruise(m, x0, u0, "cvodes", 6)
    assert a.stats.success and b.stats.success
    np.testing.assert_allclose(a.control("delta_e"), b.control("delta_e"), atol=2e-4)
    np.testing.assert_allclose(a["theta"], b["theta"], atol=1e-5)
    assert abs(a["theta"][-1] - x0[m.index("theta")] - np.radians(1)) < np.radians(0.2)


def test_builder_rejects_bad_input(burning_model, normal_start):
    m = burning_model
    x0, u0 = normal_start
    with pytest.raises(InputError, match="controls must be"):
        OptimalControlProblem(m, x0, u0, 100.0, 10, ("thrust",))
    with pytest.raises(InputError, match="n_intervals"):
        OptimalControlProblem(m, x0, u0, 100.0, 1)
    with pytest.raises(InputError, match="horizon_bounds"):
        OptimalControlProblem(m, x0, u0, 100.0, 10, free_final_time=True)
    prob = OptimalControlProblem(m, x0, u0, 100.0, 10)
    with pytest.raises(InputError, match="must contain its start value"):
        prob.bound_control("T_main", 0.0, 10.0)
    with pytest.raises(InputError, match="not a free control"):
        prob.bound_control("gamma", -1, 1)
    with pytest.raises(InputError, match="unknown quantity"):
        prob.path("pitch", -1, 1)
    with pytest.raises(InputError, match="free_final_time"):
        prob.minimize_time()
    gusty = OptimalControlProblem(
        m, x0, u0, 100.0, 10, wind=OneMinusCosineGust([-5, 0, 0], 10, 20)
    ).track("theta", float(x0[m.index("theta")]))
    with pytest.raises(InputError, match="cvodes"):
        gusty.solver(MultipleShooting(integrator={"method": "cvodes"}))
    with pytest.raises(InputError, match="WindProfile"):
        OptimalControlProblem(m, x0, u0, 100.0, 10, wind=lambda t: [0, 0, 0, 0, 0, 0])


def test_dense_times_split_every_interval_and_keep_the_nodes():
    from airship_casadi.errors import InputError
    from airship_casadi.trajectory import dense_times

    times, nodes = dense_times([0.0, 2.5, 3.0, 10.0], step=1.0)
    np.testing.assert_allclose(times[nodes], [0.0, 2.5, 3.0, 10.0])
    assert np.diff(times).max() <= 1.0 and np.diff(times).min() > 0
    assert len(times) == 1 + 3 + 1 + 7  # ceil(2.5) + ceil(0.5) + ceil(7) parts, plus the end
    for bad in ([0.0], [0.0, 0.0], [0.0, np.nan]):
        with pytest.raises(InputError, match="t_nodes must be"):
            dense_times(bad)
    with pytest.raises(InputError, match="step must be"):
        dense_times([0.0, 1.0], step=0.0)
