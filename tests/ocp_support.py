"""Fixtures of the OCP tests (imported by tests/test_ocp_*.py)."""

import pytest

from airship_casadi.ocp import problems


@pytest.fixture(scope="session")
def burning_model():
    return problems.normal_model()


@pytest.fixture(scope="session")
def normal_start(burning_model):
    """The Normal case's frozen-fuel steady flight at 20 N, full tank, 20 m altitude (from trim)."""
    return problems.steady_start(burning_model)
