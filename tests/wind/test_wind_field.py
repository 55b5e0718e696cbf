"""Wind fields W(p, t): shapes, the AD derivatives against finite differences, continuity of the
downburst and the thermal, sums, and the written specification (TOML and inline)."""

import numpy as np
import pytest

from airship_casadi.errors import InputError
from airship_casadi.layout import WIND_LAYOUT
from airship_casadi.wind import OneMinusCosineGust, SteadyWind, StepWind
from airship_casadi.wind.fields import (
    BoundaryLayer,
    Downburst,
    LinearShear,
    ShearLine,
    SumField,
    ThermalColumn,
    UniformWind,
    as_field,
)
from airship_casadi.wind.spec import load_field, parse_field

RNG = np.random.default_rng(7)
NORTH, DOWN = (WIND_LAYOUT.group("velocity").index(n) for n in ("Wx", "Wz"))  # columns of W
GRADIENT = [[0.01, -0.02, -0.05], [0.03, 0.0, 0.02], [0.0, 0.01, -0.01]]
FIELDS = {
    "power layer": BoundaryLayer(6.0, 10.0, 0.7, exponent=0.2),
    "log layer": BoundaryLayer(6.0, 10.0, -2.0, law="log", roughness=0.1),
    "linear shear": LinearShear(GRADIENT, velocity=(1.0, 2.0, 0.0), origin=(10.0, 0.0, -30.0)),
    "moving front": ShearLine((2.0, 0.0, 0.0), (-3.0, 4.0, 1.0), 0.4, 20.0, 60.0, speed=3.0),
    "downburst": Downburst((50.0, -40.0), radius=150.0, core_speed=8.0),
    "thermal": ThermalColumn((-30.0, 20.0), radius=80.0, updraft=3.0),
    "sum": BoundaryLayer(5.0) + OneMinusCosineGust([0.0, 3.0, -1.0], 10.0, 20.0) + Downburst(),
}


def random_points(n=12):
    pos = RNG.uniform([-200, -200, -150], [200, 200, -5], size=(n, 3))
    return pos, RNG.uniform(11.0, 29.0, n)  # inside the gust of "sum"


@pytest.mark.parametrize("name", sorted(FIELDS))
def test_ad_derivatives_match_finite_differences(name):
    field = FIELDS[name]
    pos, t = random_points()
    W, W_t, G = field.evaluate(pos, t)
    h = 1e-4
    for j in range(3):
        step = np.zeros(3)
        step[j] = h
        fd = (field(pos + step, t) - field(pos - step, t)) / (2 * h)
        np.testing.assert_allclose(G[:, :, j], fd, atol=1e-7, err_msg=f"d/dp{j}")
    fd_t = (field(pos, t + h) - field(pos, t - h)) / (2 * h)
    np.testing.assert_allclose(W_t, fd_t, atol=1e-7)
    assert W.shape == (12, 3) and G.shape == (12, 3, 3)


def test_boundary_layer_profiles():
    down = [[0.0, 0.0, -h] for h in (10.0, 40.0, 0.5, -3.0)]
    power = BoundaryLayer(5.0, 10.0, np.pi / 2, exponent=0.25, floor=2.0)
    W = power(down, 0.0)
    np.testing.assert_allclose(W[0], [0.0, 5.0, 0.0], atol=1e-12)  # towards east at the height
    assert W[1, 1] == pytest.approx(5.0 * 4.0**0.25)
    np.testing.assert_allclose(W[2:, 1], 5.0 * 0.2**0.25)  # held at the floor below it
    log = BoundaryLayer(5.0, 10.0, np.pi, law="log", roughness=0.05)  # a north wind
    W = log(down, 0.0)
    assert W[0, 0] == pytest.approx(-5.0) and W[1, 0] == pytest.approx(
        -5.0 * np.log(40 / 0.05) / np.log(10 / 0.05)
    )
    G = log.evaluate(down[1], 0.0)[2][0]
    assert G[0, 2] == pytest.approx(5.0 / (40.0 * np.log(10 / 0.05)))  # d/dz = -d/dh of -W
    with pytest.raises(InputError, match="roughness"):
        BoundaryLayer(5.0, law="log", roughness=2.0)


def test_downburst_and_thermal_are_divergence_free():
    pos, t = random_points(50)
    for field in (FIELDS["downburst"], FIELDS["thermal"]):
        G = field.evaluate(pos, t)[2]
        np.testing.assert_allclose(np.trace(G, axis1=1, axis2=2), 0.0, atol=1e-12)
    burst = Downburst((0.0, 0.0), radius=200.0, core_speed=10.0, outflow_depth=300.0)
    W = burst([[0.0, 0.0, 0.0], [0.0, 0.0, -5000.0], [150.0, 0.0, -20.0], [0.0, 0.0, -1e-9]], 0.0)
    np.testing.assert_allclose(W[0], 0.0, atol=1e-12)  # no wind at the ground
    assert W[1, 2] == pytest.approx(10.0, rel=1e-6)  # the core downflow high above it
    assert W[2, 0] > 0 and W[2, 1] == pytest.approx(0.0, abs=1e-12)  # radial outflow
    W = ThermalColumn((10.0, 0.0), radius=50.0, updraft=2.0)([[10.0, 0.0, -100], [60, 0, -5]], 0.0)
    np.testing.assert_allclose(W[:, DOWN], [-2.0, -2.0 * np.exp(-1.0)])


def test_shear_line_and_moving_front():
    front = ShearLine((1.0, 0.0, 0.0), (4.0, 0.0, 0.0), normal=0.0, offset=100.0, width=10.0)
    W = front([[-1000.0, 0, 0], [100.0, 0, 0], [1000.0, 0, 0]], 0.0)
    np.testing.assert_allclose(W[:, NORTH], [1.0, 2.5, 4.0])
    moving = ShearLine((1.0, 0.0, 0.0), (4.0, 0.0, 0.0), 0.0, 100.0, 10.0, speed=5.0)
    np.testing.assert_allclose(moving([[150.0, 0, 0]], 10.0), front([[100.0, 0, 0]], 0.0))
    _, W_t, G = moving.evaluate([[120.0, 0.0, 0.0]], 3.0)
    assert W_t[0, 0] == pytest.approx(-5.0 * G[0, 0, 0])  # frozen field carried at 5 m/s


def test_uniform_fields_and_sums():
    gust = OneMinusCosineGust([-10.0, 0.0, 0.0], 50.0, 20.0)
    field = as_field(gust)
    assert isinstance(field, UniformWind) and field.uniform
    assert not FIELDS["power layer"].uniform
    W, W_t, G = field.evaluate(np.zeros((3, 3)), [55.0, 60.0, 80.0])
    np.testing.assert_array_equal(W, gust([55.0, 60.0, 80.0]))
    np.testing.assert_array_equal(W_t, gust.evaluate([55.0, 60.0, 80.0])[1])  # analytic rate
    np.testing.assert_array_equal(G, 0.0)
    total = BoundaryLayer(5.0) + gust + StepWind([0, 1, 0], 30.0)
    assert isinstance(total, SumField) and len(total.parts) == 3
    assert total.breakpoints() == (30.0, 31.0, 50.0, 70.0)
    pos = [[0.0, 0.0, -10.0]]
    np.testing.assert_allclose(total(pos, 60.0), [[5.0 - 10.0, 1.0, 0.0]])
    assert isinstance(as_field(None), UniformWind) and as_field([1, 2, 3])(pos, 0.0)[0, 1] == 2
    with pytest.raises(InputError, match="WindField"):
        as_field("north")
    assert (gust + BoundaryLayer(5.0)).parts[0].profile is gust  # a profile plus a field


def test_inline_and_toml_specifications(tmp_path):
    text = (
        "boundary_layer(speed=5, height=10, direction_deg=90, law='log', roughness=0.1) "
        "+ gust(amplitude=[0, 3, 0], start=50, length=20) + steady(velocity=[1, 0, 0])"
    )
    inline = parse_field(text)
    expect = (
        BoundaryLayer(5.0, 10.0, np.pi / 2, law="log", roughness=0.1)
        + OneMinusCosineGust([0, 3, 0], 50, 20)
        + SteadyWind([1, 0, 0])
    )
    path = tmp_path / "wind.toml"
    path.write_text(
        "[[field]]\ntype = 'boundary_layer'\nspeed = 5\nheight = 10\ndirection_deg = 90\n"
        "law = 'log'\nroughness = 0.1\n\n[[field]]\ntype = 'gust'\namplitude = [0, 3, 0]\n"
        "start = 50\nlength = 20\n\n[[field]]\ntype = 'steady'\nvelocity = [1, 0, 0]\n"
    )
    pos, t = random_points(5)
    for field in (inline, load_field(path), load_field(text)):
        assert field.structure() == expect.structure()
        np.testing.assert_allclose(field(pos, t + 40.0), expect(pos, t + 40.0), atol=1e-12)
    shear = parse_field("linear_shear(gradient=[[0, 0, -0.05], [0, 0, 0], [0, 0, 0]])")
    assert shear([[0.0, 0.0, -10.0]], 0.0)[0, 0] == pytest.approx(0.5)
    assert isinstance(parse_field("downburst() + thermal(updraft=1e+0)"), SumField)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("boundary_layer(sped=5)", r"part 1 \(boundary_layer\): unknown key\(s\) \['sped'\]"),
        ("steady(velocity=[1, 0, 0]) + gust(start=1, length=2)", r"part 2.*missing.*amplitude"),
        ("gust(amplitude=[1, 0, 0], start=0, length=-2)", r"gust length must be > 0"),
        ("tornado(speed=5)", r"key 'type' must be one of"),
        ("boundary_layer(speed=5", r"expected TYPE\(key=value"),
        ("thermal(radius='wide')", r"key 'radius' must be numbers"),
        ("boundary_layer(speed=5, law='cubic')", r"boundary_layer law must be one of"),
        ("boundary_layer(speed=5 height=3)", r"key=value, \.\.\. with TOML"),
        ("dryden(sigma=[1, 1, 1], length=[100, 100, 50], airspeed=20, seed=1.5)", r"'seed'.*int"),
        ("shear_line(before=[1, 0], after=[0, 0, 0])", r"shear_line before must have 3"),
    ],
)
def test_specification_errors_are_one_line_naming_the_key(text, message):
    with pytest.raises(InputError, match=message) as err:
        parse_field(text)
    assert "\n" not in str(err.value)


def test_toml_file_errors(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_field(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[[fields]]\ntype = 'steady'\n")
    with pytest.raises(InputError, match=r"unknown key\(s\) \['fields'\]"):
        load_field(bad)
    bad.write_text("[[field]]\ntype = 'steady'\nvelocity = [1, 2]\n")
    with pytest.raises(InputError, match=r"bad.toml: wind field part 1 \(steady\)"):
        load_field(bad)
