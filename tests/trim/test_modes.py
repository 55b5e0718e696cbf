"""Modal analysis: known eigenvalues of the AS500, the mode measures, naming, tables and the
plot."""

from __future__ import annotations

import math

import numpy as np
import pytest

from airship_casadi import AirshipParams
from airship_casadi.linearize import Linearizer, linearize_trims
from airship_casadi.modes import eigenmodes, format_table, mode_table, modes_of
from airship_casadi.plotting.modes import root_locus
from airship_casadi.trim import Trimmer, TrimSpec
from airship_casadi.trim.sweep import fuel_grid, sweep

NAMES = ["yaw subsidence", "pitch subsidence", "roll pendulum", "pitch pendulum", "spiral", "surge"]


@pytest.fixture(scope="module")
def family(airship):
    params = AirshipParams.as500()
    result = sweep(TrimSpec(controls={"T_main": 20.0}), fuel_grid(11), Trimmer(params))
    return linearize_trims(result.results, Linearizer(airship(params))).reduce()


def test_known_longitudinal_eigenvalues(family):
    lon = family[0].reduce(["phi", "v", "p", "r"])
    ms = eigenmodes(lon.A[0], lon.state_names, reference_speed=20.34)
    ev = sorted((m.eigenvalue for m in ms), key=lambda z: z.real)
    assert ev[0] == pytest.approx(-2.27, abs=0.01)
    assert ev[1] == pytest.approx(complex(-0.129, 0.210), abs=0.002)
    assert ev[2] == pytest.approx(-0.090, abs=0.001)
    assert {m.name for m in ms} == {"pitch subsidence", "pitch pendulum", "surge"}


def test_mode_names_along_the_fuel_burn(family):
    for i, ms in enumerate(modes_of(family)):
        assert [m.name for m in ms] == NAMES, family.fuel_fraction[i]
        assert all(m.stable for m in ms)
    # the roll pendulum slows as the fuel (low, forward) leaves: less pendulum stiffness
    wn = [
        next(m for m in ms if m.name == "roll pendulum").natural_frequency
        for ms in modes_of(family)
    ]
    assert np.all(np.diff(wn) < 0)


def test_second_order_measures():
    wn, zeta = 0.8, 0.3
    A = np.array([[0.0, 1.0], [-(wn**2), -2 * zeta * wn]])
    (m,) = eigenmodes(A, ["theta", "q"], reference_speed=10.0)
    assert m.name == "pitch pendulum" and m.oscillatory
    assert m.natural_frequency == pytest.approx(wn) and m.damping == pytest.approx(zeta)
    assert m.time_constant == pytest.approx(1 / (zeta * wn))
    assert m.period == pytest.approx(2 * math.pi / (wn * math.sqrt(1 - zeta**2)))
    (r,) = eigenmodes(np.array([[-0.25]]), ["u"], reference_speed=10.0)
    assert r.name == "surge" and r.time_constant == pytest.approx(4.0) and r.damping == 1.0
    assert math.isinf(r.period)
    (unstable,) = eigenmodes(np.array([[0.5]]), ["phi"], reference_speed=0.0)
    assert unstable.name == "roll subsidence" and not unstable.stable and unstable.time_constant < 0


def test_integrators_are_named_by_their_state():
    A = np.diag([0.0, 0.0, 0.0, -0.5])  # x, psi, m_fuel_1 integrators; u a surge lag
    A[0, 3] = 1.0  # x_dot = u
    ms = eigenmodes(A, ["x", "psi", "m_fuel_1", "u"], reference_speed=1.0)
    assert sorted(m.name for m in ms) == ["fuel", "heading", "position", "surge"]
    assert all(math.isinf(m.time_constant) for m in ms if m.name != "surge")


def test_table_and_root_locus(family, tmp_path):
    rows = mode_table(family)
    assert len(rows) == 11 * 6
    assert {
        "fuel_fraction",
        "name",
        "real",
        "imag",
        "natural_frequency",
        "damping",
        "time_constant",
        "period",
        "shares",
    } <= set(rows[0])
    text = format_table(rows)
    assert text.count("\n") == len(rows) and "roll pendulum" in text
    png = root_locus(family, tmp_path / "modes.png")
    assert png.stat().st_size > 10_000
