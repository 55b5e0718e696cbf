"""The wind gradient over the hull (two-station loads): off is the paper's model, on it matches
an independent NumPy reference, the pitch and yaw moments follow the sign of the shear, mirror
symmetry, and the equivalence of an air-mass rotation with a body rotation."""

import casadi as ca
import numpy as np
import pytest
from reference_physics import aero_loads, r_ib, rigid_mass_matrix

from airship_casadi import AirshipModel, AirshipParams
from airship_casadi.errors import InputError
from airship_casadi.layout import WIND_LAYOUT, state_layout, wind_layout
from airship_casadi.wind.hull_gradient import HullGradient

P = AirshipParams.as500()
RNG = np.random.default_rng(11)
ACC = state_layout(1).indices("velocity", "rates")
PITCH, YAW = 4, 5  # rows of the loads [force; moment] (N, N m)


@pytest.fixture(scope="module")
def bare():
    """Aerodynamics only (no gravity, no added mass, frozen fuel): M6 xdot = the loads."""
    kw = dict(with_gravity=False, with_added_mass=False, time_varying_mass=False)
    return AirshipModel(P, **kw), AirshipModel(P, hull_gradient=True, **kw)


def level_state(model, speed=10.0, alpha=0.05, theta=0.0):
    x = model.hover_state(30.0)
    st = model.layout.state
    x[st.slice("velocity")] = speed * np.array([np.cos(alpha), 0.0, np.sin(alpha)])
    x[st.index("theta")] = theta
    return x


def wind_input(model, **gradient):
    return model.layout.wind.vector(gradient)


def loads(model, x, wind, u=None):
    """[force; moment] about the CV from M6 xdot (bare models: only aerodynamics act)."""
    st = model.layout.state
    M6, *_ = rigid_mass_matrix(P, x[st.slice("fuel")])
    u = np.zeros(model.nu) if u is None else u
    return M6 @ model.xdot(x, u, wind)[ACC]


def test_off_is_the_papers_model_and_on_adds_only_the_gradient_inputs():
    paper, off, on = (
        AirshipModel(P),
        AirshipModel(P, hull_gradient=False),
        AirshipModel(P, hull_gradient=True),
    )
    assert off.f.n_instructions() == paper.f.n_instructions() and off.layout.wind == WIND_LAYOUT
    assert on.layout.wind == wind_layout(gradient=True) and on.nw == 15
    assert on.wind_names[6:] == tuple(f"dW{i}_d{j}" for i in "xyz" for j in "xyz")
    assert on.hull_gradient == HullGradient.default(P) and on.with_frozen_fuel().hull_gradient
    for _ in range(5):
        x = level_state(paper, speed=RNG.uniform(2, 15), alpha=RNG.uniform(-0.3, 0.3))
        x[paper.layout.state.slice("rates")] = RNG.normal(scale=0.1, size=3)
        u = paper.controls(T_main=8.0, delta_e=0.1, delta_r=-0.05)
        w = np.r_[RNG.normal(size=3), RNG.normal(scale=0.1, size=3)]
        ref = paper.xdot(x, u, w)
        np.testing.assert_array_equal(off.xdot(x, u, w), ref)
        np.testing.assert_allclose(on.xdot(x, u, np.r_[w, np.zeros(9)]), ref, atol=1e-13)


def reference_correction(x, gradient, de=0.0, dr=0.0):
    """The two-station correction, independently: the station shares from a 2x2 solve."""
    stations = HullGradient.default(P)
    lay = AirshipModel(P).layout.state
    U = x[lay.slice("velocity")]
    R_ib = r_ib(*x[lay.slice("attitude")])  # body -> NED
    g = (R_ib.T @ gradient @ R_ib)[:, 0]
    split = np.array([[1.0, 1.0], [stations.nose, stations.tail]])

    def shares(V):
        F, M = aero_loads(P, V, de, dr)
        Z = np.linalg.solve(split * [[1], [-1]], [F[2], M[1]])  # sum Z = Z, -sum x Z = M
        Y = np.linalg.solve(split, [F[1], M[2]])  # sum Y = Y, sum x Y = N
        return Y, Z

    Y0, Z0 = shares(U)
    out = np.zeros(6)
    for k, xk in enumerate((stations.nose, stations.tail)):
        Y, Z = shares(U - xk * g)
        dY, dZ = Y[k] - Y0[k], Z[k] - Z0[k]
        out += [0, dY, dZ, 0, -xk * dZ, xk * dY]
    return out


def test_loads_match_the_independent_two_station_reference(bare):
    off, on = bare
    for _ in range(6):
        x = level_state(off, speed=RNG.uniform(4, 15), alpha=RNG.uniform(-0.4, 0.4))
        x[off.layout.state.slice("velocity")] += RNG.normal(scale=1.0, size=3)
        x[off.layout.state.slice("attitude")] = RNG.uniform(-0.6, 0.6, size=3)
        G = RNG.normal(scale=0.05, size=(3, 3))
        de, dr = RNG.uniform(-0.2, 0.2, size=2)
        u = off.controls(delta_e=de, delta_r=dr)
        w_on = on.layout.wind.vector(dict(zip(on.layout.wind.group("gradient"), G.ravel())))
        delta = loads(on, x, w_on, u) - loads(off, x, np.zeros(6), u)
        np.testing.assert_allclose(delta, reference_correction(x, G, de, dr), atol=1e-9)
        assert np.abs(delta).max() > 1e-3


def test_pitch_moment_changes_sign_with_the_shear(bare):
    off, on = bare
    x = level_state(off)
    base = loads(off, x, np.zeros(6))
    M = {k: (loads(on, x, wind_input(on, dWz_dx=k)) - base)[PITCH] for k in (0.02, -0.02, 0.01)}
    # downwind growing towards the nose is an air mass pitching the nose up relative to the hull:
    # the stations answer with a nose-down moment, and the opposite shear with a nose-up one
    assert M[0.02] < 0 < M[-0.02]
    assert M[0.02] + M[-0.02] == pytest.approx(0.0, abs=1e-3 * abs(M[0.02]))  # odd to 1st order
    assert M[0.02] == pytest.approx(2 * M[0.01], rel=1e-3)  # linear in the gradient
    # a boundary-layer shear (Wx growing with height) does not vary along a level hull ...
    level = loads(on, x, wind_input(on, dWx_dz=-0.05)) - base
    np.testing.assert_allclose(level, 0.0, atol=1e-12)
    # ... but along a pitched one, with the sign of the shear
    pitched = level_state(off, theta=0.3)
    base = loads(off, pitched, np.zeros(6))
    up, down = ((loads(on, pitched, wind_input(on, dWx_dz=k)) - base)[PITCH] for k in (-0.05, 0.05))
    assert up * down < 0 and abs(up) > 1e-4


def test_lateral_shear_yaws_and_the_mirrored_case_mirrors(bare):
    off, on = bare
    x = level_state(off)
    base = loads(off, x, np.zeros(6))
    N = {k: (loads(on, x, wind_input(on, dWy_dx=k)) - base)[YAW] for k in (0.02, -0.02)}
    assert N[0.02] > 0 > N[-0.02]  # relative yaw to the left: the hull turns into it
    lay = off.layout.state
    x = level_state(off, speed=9.0, alpha=0.1)
    x[lay.slice("velocity")] += [0.0, 1.5, 0.0]
    x[lay.slice("attitude")] = [0.2, 0.1, -0.4]
    G = RNG.normal(scale=0.05, size=(3, 3))
    S = np.diag([1.0, -1.0, 1.0])  # the mirror y -> -y
    mirror = x.copy()
    for n in ("y", "v", "phi", "psi", "p", "r"):
        mirror[lay.index(n)] *= -1
    gl = on.layout.wind
    a = loads(on, x, gl.vector(dict(zip(gl.group("gradient"), G.ravel()))))
    b = loads(on, mirror, gl.vector(dict(zip(gl.group("gradient"), (S @ G @ S).ravel()))))
    np.testing.assert_allclose(b, a * [1, -1, 1, -1, 1, -1], atol=1e-10)


def test_air_mass_rotation_equals_body_rotation_with_body_rates():
    """Etkin's equivalence: a wind ∂w/∂x = q over the hull acts as a body pitch rate q."""
    stations = HullGradient(2.0, -3.0, body_rates=True)
    U, omega, G = ca.SX.sym("U", 3), ca.SX.sym("w", 3), ca.SX.sym("G", 3, 3)

    def aero(V):  # loads of a simple shape, enough for the kinematic equivalence
        return ca.vertcat(-0.1 * V[0] ** 2, 0.3 * V[0] * V[1], -0.8 * V[0] * V[2]), ca.vertcat(
            0, 0.5 * V[0] * V[2], -0.4 * V[0] * V[1]
        )

    fn = ca.Function("dl", [U, omega, G], list(stations.loads(aero, U, omega, G)))
    q, r = 0.03, -0.02
    U0 = [10.0, 0.5, 0.4]
    by_body = np.vstack([np.asarray(v) for v in fn(U0, [0, q, r], np.zeros((3, 3)))])
    air = np.zeros((3, 3))
    air[2, 0], air[1, 0] = q, -r  # ∂w/∂x = q, ∂v/∂x = -r (body axes, level)
    by_air = np.vstack([np.asarray(v) for v in fn(U0, [0, 0, 0], air)])
    np.testing.assert_allclose(by_air, by_body, atol=1e-14)
    assert np.abs(by_body).max() > 1e-3
    still = HullGradient(2.0, -3.0)
    np.testing.assert_array_equal(
        np.vstack(
            [
                np.asarray(v)
                for v in ca.Function("d0", [U, omega, G], list(still.loads(aero, U, omega, G)))(
                    U0, [0, q, r], np.zeros((3, 3))
                )
            ]
        ),
        0.0,
    )


def test_switch_values():
    assert HullGradient.of(None, P) is None and HullGradient.of(False, P) is None
    custom = HullGradient(1.0, -2.0)
    assert (
        HullGradient.of(custom, P) is custom
        and AirshipModel(P, hull_gradient=custom).hull_gradient is custom
    )
    with pytest.raises(InputError, match="nose must lie ahead of tail"):
        HullGradient(-1.0, 1.0)
    with pytest.raises(InputError, match="hull_gradient must be"):
        HullGradient.of("on", P)
