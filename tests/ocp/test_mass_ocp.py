"""The ``mass-trim`` problem: the paper's cruise with the elevator held at 0 and the pitch held by
pumping fuel or moving ballonet air, proven by replay in the simulator (CVODES) and compared with
the elevator plan."""

import json
import math

import numpy as np
import pytest

from airship_casadi import AirshipParams, InputError
from airship_casadi.cases import problems
from airship_casadi.cases.plan_comparison import METRICS, compare_mass_trim
from airship_casadi.cli import main
from airship_casadi.ocp import OptimalControlProblem
from airship_casadi.outputs import read_manifest

DEG = math.pi / 180


def _model(name):
    return problems.normal_model(AirshipParams.example(name))


@pytest.fixture(scope="module", params=["as500_two_tanks", "as500_ballonets"])
def short(request):
    """Both plans over 500 s, 10 intervals, for each example airship."""
    return compare_mass_trim(_model(request.param), horizon=500.0, n_intervals=10)


def test_mass_trim_holds_the_pitch_with_the_elevator_at_zero(short):
    m, model = short.metrics, short.model
    trim = short.flights["mass-trim"]
    assert np.all(trim["delta_e"] == 0.0) and np.all(trim["gamma"] == 0.0)
    # the replay holds the pitch far inside the 0.45 deg band, better than the elevator plan,
    # and the uncompensated flight drifts by the CM's motion
    assert m["mass-trim"]["max_pitch_deviation"] < 0.01
    assert m["mass-trim"]["max_pitch_deviation"] < 0.1 * m["elevator"]["max_pitch_deviation"]
    assert m["uncompensated"]["max_pitch_deviation"] > 0.5
    assert m["mass-trim"]["max_altitude_deviation"] < 0.1
    # the flows stay within +-FLOW_LIMIT and their ranges, and they move mass forward
    flows = model.layout.control.group("flows")
    for name in flows:
        assert np.all(np.abs(trim[name]) <= problems.FLOW_LIMIT + 1e-12)
    for u in short.plans["mass-trim"].u:
        model.check_control(u)  # within the flows' ranges
    if model.params.transfer_lines:  # pump_1 moves fuel from the aft tank to the fore one
        assert trim["pump_1"].min() > 0 and trim["m_fuel_2"][-1] < trim["m_fuel_2"][0]
    else:  # air into the fore ballonet, out of the aft one
        assert trim["m_air_1"][-1] > trim["m_air_1"][0] and trim["m_air_2"][-1] < trim["m_air_2"][0]
    assert m["mass-trim"]["mass_moved"] > 0.02 and m["elevator"]["mass_moved"] == 0.0
    # moving mass costs no fuel: the burn is the thrust's (a transfer conserves the fuel)
    assert m["mass-trim"]["fuel_used"] == pytest.approx(m["uncompensated"]["fuel_used"], rel=1e-4)
    assert m["elevator"]["rms_elevator"] > 0.1 and m["mass-trim"]["rms_elevator"] == 0.0
    table = short.table()
    assert all(what in table for _, what in METRICS.values())
    assert set(short.as_dict()["metrics"]) == {"mass-trim", "elevator", "uncompensated"}


def test_mass_trim_requests_are_checked():
    with pytest.raises(InputError, match="needs an airship that can move mass"):
        problems.mass_trim(problems.normal_model())
    model = _model("as500_ballonets")
    with pytest.raises(InputError, match=r"\['delta_e'\] may not be free"):
        problems.mass_trim(model, controls=("T_main", "delta_e", "blower_1"))
    # a ballonet too full to be trimmed with the flows allowed
    x0, u0 = problems.steady_start(model)
    x0[model.index("m_air_1")] = 1.8
    with pytest.raises(InputError, match=r"m_air_1 = 1.8 kg at the start must be at least"):
        problems.mass_trim(model, start=(x0, u0))
    with pytest.raises(InputError, match="flow_limit must be > 0"):
        problems.mass_trim(model, flow_limit=0.0)


def test_problems_accept_the_airships_mass_flows():
    model = _model("as500_two_tanks")
    x0, u0 = problems.steady_start(model)
    assert x0[model.layout.state.slice("fuel")].tolist() == [0.985, 0.985]  # nominal masses
    prob = OptimalControlProblem(model, x0, u0, 100.0, 4, ("T_main", "pump_1"))
    assert prob.control_scales.tolist() == [10.0, 1e-3]  # a flow: its range's larger end
    lay = model.layout.state
    assert prob.mass_ranges == {
        lay.index("m_fuel_1"): (0.0, 1.2),
        lay.index("m_fuel_2"): (0.0, 1.2),
    }
    with pytest.raises(InputError, match=r"among \[.*'pump_1'\]"):
        OptimalControlProblem(model, x0, u0, 100.0, 4, ("T_main", "blower_1"))
    as500 = problems.normal_model()
    plain = OptimalControlProblem(as500, *problems.steady_start(as500), 100.0, 4)
    assert plain.mass_ranges == {as500.index("m_fuel_1"): (0.0, np.inf)}  # only burns: no cap
    with pytest.raises(InputError, match=r"bounds: unknown control 'pump_1'"):
        problems.cruise(as500, bounds={"pump_1": (0, 1)}, horizon=100.0, n_intervals=4)


def test_cli_mass_trim(tmp_path, capsys):
    out = tmp_path / "mt"
    argv = ["ocp", "mass-trim", "--params", "as500_two_tanks", "--horizon", "200", "--intervals"]
    assert main([*argv, "4", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| largest pitch deviation from the start (deg) |" in printed
    files = read_manifest(out)["files"]
    assert {"mass_trim_plan.csv", "elevator_plan.csv", "mass_trim_vs_elevator.png"} <= set(files)
    summary = json.loads((out / "summary.json").read_text())
    assert (
        summary["airship"] == "AS500 two tanks"
        and "pump_1" in summary["plans"]["mass-trim"]["free_controls"]
    )
    with pytest.raises(SystemExit) as info:
        main(["ocp", "cruise", "--params", "as500_ballonets"])
    assert info.value.code == 2
    assert (
        "--params is an option of 'ocp mass-trim', not of 'ocp cruise'" in capsys.readouterr().err
    )
    assert main(["ocp", "mass-trim", "--controls", "T_main,pump_1"]) == 2
    assert "--controls: mass-trim frees T_main and every mass flow" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("name", ["as500_two_tanks", "as500_ballonets"])
def test_mass_trim_over_the_papers_cruise(name):
    """The full 5000 s: pitch held within 0.01 deg by moving mass, fuel as the elevator plan's."""
    cmp = compare_mass_trim(_model(name))
    m = cmp.metrics
    assert m["mass-trim"]["max_pitch_deviation"] < 0.01
    assert m["elevator"]["max_pitch_deviation"] <= 0.45 + 1e-3
    assert m["mass-trim"]["fuel_used"] == pytest.approx(m["elevator"]["fuel_used"], rel=0.01)
