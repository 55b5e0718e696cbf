"""Fixtures of the closed-loop tests, built once per session: the cruise task and its scheduled
LQR (a module that flies another task, e.g. a shorter one, defines its own ``task``)."""

import pytest

from airship_casadi.cases.cruise import cruise_task
from airship_casadi.control import scheduled_lqr


@pytest.fixture(scope="session")
def task():
    """The paper's cruise as a closed-loop task (its default duration)."""
    return cruise_task()


@pytest.fixture(scope="session")
def scheduled(task):
    """The scheduled LQR of :func:`task` (gains designed along the burn)."""
    return scheduled_lqr(task)
