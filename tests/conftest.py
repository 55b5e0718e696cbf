"""Shared fixtures: the models and start states several test modules use, built once per session.

The models are immutable once built (their CasADi Functions are shared read-only), so one
instance serves every module that asks for it.
"""

import sys
from pathlib import Path

import pytest

from airship_casadi import AirshipModel, AirshipParams
from airship_casadi.cases import problems

# the helper modules of the tests (reference_physics) import as top-level modules
sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture(scope="session")
def model():
    """The AS500 (default aero reading) with the time-varying-mass (burning) model."""
    return AirshipModel(AirshipParams.as500())


@pytest.fixture(scope="session")
def burning_model():
    """The Normal case's burning model of the OCP problems (:func:`problems.normal_model`)."""
    return problems.normal_model()


@pytest.fixture(scope="session")
def normal_start(burning_model):
    """The Normal case's frozen-fuel steady flight at 20 N, full tank, 20 m altitude (from trim)."""
    return problems.steady_start(burning_model)
