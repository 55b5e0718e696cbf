"""Transfer lines and ballonets: their parameters, rules, TOML sections, layout entries and the
example parameter files."""

import dataclasses

import numpy as np
import pytest

from airship_casadi import AirshipModel, AirshipParams, Ballonet, ParameterError, TransferLine
from airship_casadi.layout import CONTROL_LAYOUT, state_group, state_layout, system_layout, unit
from airship_casadi.params import EXAMPLES


def test_examples_load_and_keep_app_a_readings():
    two = AirshipParams.example("as500_two_tanks")
    assert [t.name for t in two.tanks] == ["fore", "aft"] and two.nominal_fuel().sum() == 1.97
    np.testing.assert_allclose(two.system_cm(), [0.0, 0.0, 0.4032], atol=1e-6)
    assert two.transfer_lines[0].bounds == (-1e-3, 1e-3)
    bal = AirshipParams.example("as500_ballonets")
    base = AirshipParams.as500()
    assert bal.replace(ballonets=(), name=base.name) == base  # the AS500 plus two ballonets
    np.testing.assert_allclose(bal.air_capacities(), [1.8375, 1.8375])
    assert sum(b.volume for b in bal.ballonets) == pytest.approx(0.2 * bal.volume)
    with pytest.raises(ParameterError, match="example must be one of"):
        AirshipParams.example("zeppelin")
    assert set(EXAMPLES) == {"as500_two_tanks", "as500_ballonets", "as500_twin"}


@pytest.mark.parametrize("name", EXAMPLES)
def test_toml_round_trip_with_channels(tmp_path, name):
    p = AirshipParams.example(name)
    p.save_toml(tmp_path / "p.toml")
    assert AirshipParams.load_toml(tmp_path / "p.toml") == p


def test_layout_families():
    p = AirshipParams.example("as500_ballonets").replace(
        tanks=AirshipParams.example("as500_two_tanks").tanks,
        engines=AirshipParams.example("as500_two_tanks").engines,
        transfer_lines=AirshipParams.example("as500_two_tanks").transfer_lines,
    )
    lay = system_layout(p)
    assert lay.state.names[12:] == ("m_fuel_1", "m_fuel_2", "m_air_1", "m_air_2")
    assert lay.state.group("mass") == lay.state.group("fuel") + lay.state.group("air")
    assert lay.control.names[5:] == ("pump_1", "blower_1", "valve_1", "blower_2", "valve_2")
    assert lay.control.group("standard") == CONTROL_LAYOUT.names
    assert lay.control.group("flows") == lay.control.names[5:]
    assert lay.control.group("valves") == ("valve_1", "valve_2")
    assert [unit(n) for n in ("m_air_2", "pump_1", "valve_2", "m_fuel_3")] == [
        "kg",
        "kg/s",
        "kg/s",
        "kg",
    ]
    assert unit("pump_01") == "" and unit("air_flow") == "kg/s"
    assert state_group("air", lay.state.names) == ("m_air_1", "m_air_2")
    assert state_group("mass", ("theta", "m_air_3")) == ("m_air_3",)
    # an airship without channels keeps the layouts it always had
    as500 = system_layout(AirshipParams.as500())
    assert as500.control is CONTROL_LAYOUT and as500.state == state_layout(1)
    assert as500.state.group("air") == () and as500.control.group("flows") == ()
    model = AirshipModel(p)
    assert model.params.channel_bounds()["pump_1"] == (-1e-3, 1e-3)
    assert set(model.params.channel_bounds()) == set(lay.state.group("mass") + lay.control.names)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: TransferLine("", "a", "b", 1e-3), "transfer line name must be a non-empty string"),
        (
            lambda: TransferLine("t", "a", "a", 1e-3),
            r"transfer_lines\['t'\]: from_tank and to_tank",
        ),
        (lambda: TransferLine("t", "a", "b", 0.0), r"transfer_lines\['t'\]\.max_flow must be > 0"),
        (lambda: TransferLine("t", "a", "b", True), r"max_flow must be a real number"),
        (
            lambda: TransferLine("t", "a", "b", 1e-3, reversible=1),
            r"reversible must be true or false",
        ),
        (lambda: TransferLine("t", 3, "b", 1e-3), r"from_tank must be a non-empty string"),
        (lambda: Ballonet("b", (0, 0), 1.0, 0.1, 0.1), r"ballonets\['b'\]\.center must have 3"),
        (
            lambda: Ballonet("b", (0, True, 0), 1.0, 0.1, 0.1),
            r"center must be a list of 3 real numbers",
        ),
        (lambda: Ballonet("b", (0, 0, 0), -1.0, 0.1, 0.1), r"volume must be > 0 \(m\^3\)"),
        (lambda: Ballonet("b", (0, 0, 0), 1.0, 0.0, 0.1), r"blower_max must be > 0 \(kg/s\)"),
        (lambda: Ballonet("b", (0, 0, 0), 1.0, 0.1, float("nan")), r"valve_max must be finite"),
        (lambda: Ballonet("b", (0, 0, 0), 1.0, 0.1, 0.1, air=-0.1), r"air must be >= 0 \(kg\)"),
        (lambda: Ballonet("b", (0, 0, 0), 1.0, 0.1, 0.1, air=False), r"air must be a real number"),
    ],
)
def test_part_rules(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


def test_airship_rules_for_channels():
    two = AirshipParams.example("as500_two_tanks")
    line = two.transfer_lines[0]
    with pytest.raises(
        ParameterError, match=r"to_tank must be one of \['fore', 'aft'\], got 'mid'"
    ):
        two.replace(transfer_lines=(dataclasses.replace(line, to_tank="mid"),))
    with pytest.raises(ParameterError, match="transfer_lines names must be unique"):
        two.replace(transfer_lines=(line, line))
    bal = AirshipParams.example("as500_ballonets")
    b = bal.ballonets[0]
    with pytest.raises(ParameterError, match=r"ballonets\['fore'\]\.air must be within \[0, "):
        bal.replace(ballonets=(dataclasses.replace(b, air=2.0),))
    with pytest.raises(ParameterError, match=r"center must lie within ref_length=7.8 m"):
        bal.replace(ballonets=(dataclasses.replace(b, center=(8.0, 0, 0)),))
    with pytest.raises(ParameterError, match="total volume 16 m\\^3 must be below the envelope"):
        bal.replace(ballonets=(dataclasses.replace(b, volume=16.0),))
    with pytest.raises(ParameterError, match="ballonets must be Ballonet objects"):
        bal.replace(ballonets=(line,))
    with pytest.raises(ParameterError, match="air must have 2 entries"):
        bal.with_air([0.1])
    assert bal.with_air([0.1, 0.2]).nominal_air().tolist() == [0.1, 0.2]


def _edited(tmp_path, name, old, new):
    path = tmp_path / "p.toml"
    AirshipParams.example(name).save_toml(path)
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize(
    "name, old, new, match",
    [
        (
            "as500_two_tanks",
            "max_flow = 0.001",
            "max_flow = 0.001\nspeed = 2.0",
            r"unknown key\(s\) in transfer_lines\[0\]: \['speed'\]",
        ),
        (
            "as500_two_tanks",
            "max_flow = 0.001\n",
            "",
            r"missing required key 'max_flow' in transfer_lines\[0\]",
        ),
        ("as500_two_tanks", "reversible = true", 'reversible = "yes"', "must be true or false"),
        (
            "as500_two_tanks",
            "max_flow = 0.001",
            "max_flow = true",
            r"transfer_lines\['aft to fore'\]\.max_flow must be a real number",
        ),
        (
            "as500_ballonets",
            "volume = 1.5\nblower_max",
            'volume = "big"\nblower_max',
            r"ballonets\['fore'\]\.volume must be a real number",
        ),
        (
            "as500_ballonets",
            'name = "aft"\n',
            'name = "aft"\ncolour = "red"\n',
            r"unknown key\(s\) in ballonets\[1\]: \['colour'\]",
        ),
    ],
)
def test_toml_sections_are_checked(tmp_path, name, old, new, match):
    path = _edited(tmp_path, name, old, new)
    with pytest.raises(ParameterError, match=match) as info:
        AirshipParams.load_toml(path)
    assert "\n" not in str(info.value)


def test_toml_sections_must_be_arrays_of_tables(tmp_path):
    path = tmp_path / "p.toml"
    AirshipParams.as500().save_toml(path)
    text = path.read_text()
    path.write_text(text.replace("ballonets = []", "ballonets = 3"))
    with pytest.raises(ParameterError, match=r"ballonets must be an array of tables"):
        AirshipParams.load_toml(path)
    path.write_text(text.replace("transfer_lines = []", "transfer_lines = [1]"))
    with pytest.raises(ParameterError, match=r"transfer_lines\[0\] must be a table"):
        AirshipParams.load_toml(path)
