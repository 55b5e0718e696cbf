"""Shared fixtures of the OCP tests."""
import casadi as ca
import numpy as np
import pytest

from airship_casadi import AirshipModel, AirshipParams


@pytest.fixture(scope="session")
def burning_model():
    return AirshipModel(AirshipParams.as500(), time_varying_mass=True)


@pytest.fixture(scope="session")
def normal_start(burning_model):
    """The Normal case's frozen-fuel steady flight at 20 N (test-only Newton solve on theta, u, w;
    the product takes it from airship_casadi.trim)."""
    m = burning_model
    frozen = AirshipModel(m.params, time_varying_mass=False)
    z = ca.SX.sym("z", 3)
    x = ca.vertcat(0, 0, -20.0, 0, z[0], 0, z[1], 0, z[2], 0, 0, 0, m.params.nominal_fuel())
    u0 = m.controls(T_main=20.0)
    xd = frozen.f(x, u0, np.zeros(6))
    rf = ca.rootfinder("trim", "newton", ca.Function("r", [z], [ca.vertcat(xd[6], xd[8], xd[10])]))
    zs = np.asarray(rf([0.2, 20.0, 0.0])).ravel()
    x0 = np.asarray(ca.Function("x", [z], [x])(zs)).ravel()
    return x0, u0
