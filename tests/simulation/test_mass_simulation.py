"""The mass-flow controls in simulation and on the command line: schedules, ranges, channels."""

import numpy as np
import pytest
from inprocess import run_cli

from airship_casadi import AirshipParams, ControlSchedule, InputError, Ramp, Step
from airship_casadi.cases.scenarios import main_burn_rate
from airship_casadi.simulation import simulate
from airship_casadi.trajectory import load_trajectory


@pytest.fixture(scope="module")
def two_tanks(airship):
    return airship(AirshipParams.example("as500_two_tanks"))


@pytest.fixture(scope="module")
def ballonets(airship):
    return airship(AirshipParams.example("as500_ballonets"))


@pytest.mark.parametrize("method", ["cvodes", "rk4"])
def test_pump_schedule_moves_the_fuel(two_tanks, method):
    m = two_tanks
    t = np.linspace(0.0, 60.0, 13)
    ctrl = ControlSchedule(T_main=20.0, pump_1=Step(10.0, 1e-3), layout=m.layout.control)
    tr = simulate(m, m.hover_state(), t, controls=ctrl, integrator={"method": method})
    burn = main_burn_rate(m.params, 20.0)  # kg/s from the fore tank
    fore, aft = tr["m_fuel_1"], tr["m_fuel_2"]
    np.testing.assert_allclose(aft[-1], 0.985 - 50e-3, rtol=1e-9)
    np.testing.assert_allclose(fore[-1], 0.985 + 50e-3 - burn * 60.0, rtol=1e-9)
    np.testing.assert_allclose(tr["pump_1"], np.where(t >= 10.0, 1e-3, 0.0))
    np.testing.assert_allclose(tr["fuel_flow_2"][t > 10], -1e-3, rtol=1e-9)
    # the same run from a dict, and from a piecewise-constant array
    by_dict = simulate(m, m.hover_state(), t, controls={"T_main": 20.0, "pump_1": Step(10.0, 1e-3)})
    np.testing.assert_allclose(by_dict["m_fuel_2"], aft, rtol=1e-12)
    arr = np.tile(m.controls(T_main=20.0), (t.size - 1, 1))
    arr[t[:-1] >= 10.0, m.layout.control.index("pump_1")] = 1e-3
    np.testing.assert_allclose(simulate(m, m.hover_state(), t, controls=arr)["m_fuel_2"], aft)


def test_flow_ranges_are_checked_over_the_run(two_tanks, ballonets):
    t = np.linspace(0.0, 100.0, 11)
    lay = two_tanks.layout.control
    with pytest.raises(
        InputError, match=r"pump_1 must lie in \[-0.001, 0.001\] kg/s, got 0.00125 at t = 50 s"
    ):
        simulate(
            two_tanks, two_tanks.hover_state(), t, controls={"pump_1": Ramp(0, 100, 0, 2.5e-3)}
        )
    with pytest.raises(InputError, match=r"pump_1 must lie in"):
        simulate(two_tanks, two_tanks.hover_state(), t, controls=lay.vector(pump_1=-0.01))
    with pytest.raises(
        InputError, match=r"valve_2 must lie in \[0, 0.03\] kg/s, got -0.01 at t = 45 s"
    ):
        simulate(
            ballonets,
            ballonets.hover_state(),
            t,
            controls=ControlSchedule(valve_2=Step(45.0, -0.01), layout=ballonets.layout.control),
        )
    with pytest.raises(InputError, match=r"unknown control\(s\) \['pump_1'\]"):
        ControlSchedule(pump_1=1e-3)  # the standard layout has no pump


def test_ballonet_channels_in_the_trajectory(ballonets, tmp_path):
    m = ballonets
    t = np.linspace(0.0, 30.0, 7)
    tr = simulate(m, m.hover_state(), t, controls={"blower_1": 0.01, "valve_2": 0.02})
    for name in ("m_air_1", "m_air_2", "blower_1", "valve_2", "air_flow_1", "air_flow_2"):
        assert name in tr.names
    np.testing.assert_allclose(tr["air_flow_1"], 0.01)
    np.testing.assert_allclose(tr["m_air_2"], 0.91875 - 0.02 * t, rtol=1e-9)
    tr.to_csv(tmp_path / "run.csv")
    back = load_trajectory(tmp_path / "run.csv")
    np.testing.assert_allclose(back["m_air_1"], tr["m_air_1"])


def _cli(capsys, *args):
    return run_cli(capsys, "simulate", *args)


def test_cli_flows_and_masses(tmp_path, capsys):
    out = tmp_path / "run.csv"
    res = _cli(
        capsys,
        "--params",
        "as500_ballonets",
        "--thrust",
        "0",
        "--duration",
        "20",
        "--dt",
        "5",
        "--flow",
        "blower_1=0.01@10",
        "--mass",
        "m_air_1=0.5",
        "--out",
        str(out),
    )
    assert res.returncode == 0, res.stderr
    tr = load_trajectory(out)
    np.testing.assert_allclose(tr["m_air_1"], [0.5, 0.5, 0.5, 0.55, 0.6], rtol=1e-9)
    np.testing.assert_allclose(tr["blower_1"], [0, 0, 0.01, 0.01, 0.01])
    for args, message in (
        (("--flow", "pump_1=1e-3"), "--flow: unknown mass-flow control 'pump_1'"),
        (("--flow", "blower_1"), "expected NAME=KG/S[@T]"),
        (("--mass", "m_air_9=1"), "--mass: unknown tank or ballonet 'm_air_9'"),
        (("--flow", "valve_1=1"), "valve_1 must lie in [0, 0.03] kg/s"),
    ):
        res = _cli(capsys, "--params", "as500_ballonets", *args, "--out", str(out))
        assert res.returncode == 2 and message in res.stderr, res.stderr
        assert len(res.stderr.strip().splitlines()) == 1
