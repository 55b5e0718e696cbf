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


#: The test files of the default set that take longest (measured with ``--durations=0``, the
#: longest first): ``-n`` hands these to the workers first, so that the two workers end together
#: instead of one running the longest file while the other is done. A file not listed follows
#: them in collection order; the list orders, it does not select.
LONGEST_FIRST = (
    "tests/control/test_control_cli.py",
    "tests/package/",  # one scope, see SHARED_SCOPES
    "tests/fmi/test_fmi.py",
    "tests/docs/test_plotting.py",
    "tests/studies/test_studies_jobs.py",
    "tests/model/test_codegen_switch.py",
    "tests/docs/test_doctests.py",
    "tests/control/test_export_controller.py",
    "tests/ocp/test_ocp_codegen.py",
    "tests/studies/test_studies_dask.py",
    "tests/studies/test_studies_cli.py",
    "tests/identify/test_identify.py",
    "tests/package/test_plugins.py",
    "tests/cli/test_cli_inputs.py",
    "tests/control/test_control_nmpc.py",
    "tests/studies/test_studies_spec.py",
    "tests/cases/test_missions.py",
    "tests/ocp/test_ocp_parity.py",
    "tests/estimation/test_filters.py",
    "tests/model/test_mass_physics.py",
    "tests/cli/test_cli_missions.py",
    "tests/ocp/test_ocp_problems.py",
    "tests/model/test_model_physics.py",
    "tests/model/test_atmosphere.py",
)
#: Files that run as one unit on one worker: the source scans, which share the syntax trees of
#: the package parsed once per process (``tests/sources.py``).
SHARED_SCOPES = dict.fromkeys(
    (
        "tests/package/test_architecture.py",
        "tests/package/test_errors.py",
        "tests/package/test_layout.py",
        "tests/package/test_public_api.py",
    ),
    "tests/package/",
)


def _scope(nodeid: str) -> str:
    """The unit of work of the test ``nodeid`` under ``-n``: its file, or its shared scope."""
    path = nodeid.split("::", 1)[0]
    return SHARED_SCOPES.get(path, path)


def pytest_collection_modifyitems(config, items):
    """Under ``-n`` (in each worker, alike): the units of :data:`LONGEST_FIRST` first, in its
    order; the rest as collected."""
    if not hasattr(config, "workerinput"):
        return
    rank = {scope: k for k, scope in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(_scope(item.nodeid), len(rank)))


@pytest.hookimpl(optionalhook=True)  # a hook of pytest-xdist (the README's test command: -n auto)
def pytest_xdist_make_scheduler(config, log):
    """``-n`` sends whole files to the workers (unless ``--dist`` names another mode): a module's
    shared build (a module-scoped fixture: a Dask cluster, the figures, an FMU) is made once, not
    once per worker that runs one of its tests. The files go in the order of the collection
    (:func:`pytest_collection_modifyitems`: the longest first), not by their number of tests."""
    if config.getoption("dist") != "load":
        return None
    from xdist.scheduler import LoadFileScheduling

    class LongestFirst(LoadFileScheduling):
        def _split_scope(self, nodeid: str) -> str:
            return _scope(nodeid)

    config.option.loadscopereorder = False
    return LongestFirst(config, log)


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


TOY_PLUGIN = Path(__file__).resolve().parent / "plugins" / "toy_plugin.py"


@pytest.fixture(scope="module")
def toy_plugin():
    """``tests/plugins/toy_plugin.py`` loaded in this process (its module); afterwards what it
    adds is removed and the file forgotten, so that no later test module of this worker sees its
    entries (a command's listing, a registry's names) and one that needs it loads it afresh."""
    from airship_casadi import registry
    from airship_casadi.control.registry import CONTROLLERS
    from airship_casadi.ocp.transcription import TRANSCRIPTIONS
    from airship_casadi.studies.jobs import JOBS
    from airship_casadi.wind.spec import FIELD_TYPES

    name = registry.load_plugin(TOY_PLUGIN)
    yield sys.modules[name]
    for entries, entry in (
        (TRANSCRIPTIONS, "toy"),
        (FIELD_TYPES, "toy_vertical"),
        (JOBS, "toy_cm"),
        (CONTROLLERS, "toy"),
    ):
        if entry in entries.names():
            entries.unregister(entry)
    registry._files.pop(TOY_PLUGIN, None)  # a later load_plugin executes the file again
    sys.modules.pop(name, None)
