"""Shared fixtures: the models several test folders use, built once per session.

The models are immutable once built (their CasADi Functions are shared read-only), so one
instance serves every test that asks for it. A test about the constructor itself builds its
own. Fixtures of one domain live in that folder's ``conftest.py``.
"""

import sys
from pathlib import Path

import pytest

from airship_casadi import AirshipModel, AirshipParams

# the helper modules of the tests (reference_physics) import as top-level modules
sys.path.insert(0, str(Path(__file__).parent))


@pytest.hookimpl(optionalhook=True)  # a hook of pytest-xdist (the README's test command: -n auto)
def pytest_xdist_make_scheduler(config, log):
    """``-n`` sends whole files to the workers (unless ``--dist`` names another mode): a module's
    shared build (a module-scoped fixture: a Dask cluster, the figures, an FMU) is made once, not
    once per worker that runs one of its tests."""
    if config.getoption("dist") != "load":
        return None
    from xdist.scheduler import LoadFileScheduling

    return LoadFileScheduling(config, log)


@pytest.fixture(scope="session")
def airship():
    """A factory of shared models, cached by its arguments: ``airship()`` is the AS500 (figures
    reading) with the burning model, ``airship(AirshipParams.example("as500_twin"),
    time_varying_mass=False)`` a frozen-fuel twin; the keywords are :class:`AirshipModel`'s
    switches. Equal parameters give the same model."""
    built: dict = {}

    def build(params: AirshipParams | None = None, **switches) -> AirshipModel:
        params = AirshipParams.as500() if params is None else params
        key = (params, tuple(sorted(switches.items())))
        if key not in built:
            built[key] = AirshipModel(params, **switches)
        return built[key]

    return build


@pytest.fixture(scope="session")
def model(airship):
    """The AS500 (default aero reading) with the time-varying-mass (burning) model."""
    return airship()


@pytest.fixture(scope="session")
def burning_model():
    """The Normal case's burning model of the OCP problems (:func:`problems.normal_model`)."""
    from airship_casadi.cases import problems

    return problems.normal_model()


@pytest.fixture(scope="session")
def normal_start(burning_model):
    """The Normal case's frozen-fuel steady flight at 20 N, full tank, 20 m altitude (from trim)."""
    from airship_casadi.cases import problems

    return problems.steady_start(burning_model)
