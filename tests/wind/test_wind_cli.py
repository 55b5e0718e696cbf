"""``simulate --wind-field`` (inline and TOML) and ``--hull-gradient``: the run meets the field at
its position, bad specifications are one-line errors naming the key, and ``--help`` lists every
field type with its keys."""

import re

import numpy as np
import pytest
from inprocess import run_cli

from airship_casadi.cli import main
from airship_casadi.trajectory import load_trajectory
from airship_casadi.wind.spec import FIELD_TYPES, load_field

INLINE = (
    "boundary_layer(speed=5, direction_deg=180) + gust(amplitude=[0, 3, 0], start=20, length=10)"
)


def simulate(*options):
    return main(["simulate", "--duration", "40", "--elevator", "-10", *options])


def test_inline_field_and_hull_gradient(tmp_path):
    out = tmp_path / "run.csv"
    assert simulate("--wind-field", INLINE, "--hull-gradient", "--out", str(out)) == 0
    tr = load_trajectory(out)
    field = load_field(INLINE)
    pos = tr.matrix(["x", "y", "z"])
    np.testing.assert_allclose(tr.matrix(["Wx", "Wy", "Wz"]), field(pos, tr.t), atol=1e-9)
    gradient = field.evaluate(pos, tr.t)[2].reshape(-1, 9)
    names = [f"dW{i}_d{j}" for i in "xyz" for j in "xyz"]
    np.testing.assert_allclose(tr.matrix(names), gradient, atol=1e-9)
    assert tr["Wy"].max() > 2.9  # the gust


def test_toml_field_adds_to_the_other_winds(tmp_path):
    spec = tmp_path / "wind.toml"
    spec.write_text(
        "[[field]]\ntype = 'linear_shear'\ngradient = [[0, 0, -0.05], [0, 0, 0], [0, 0, 0]]\n"
    )
    out = tmp_path / "run.npz"
    assert simulate("--wind-field", str(spec), "--wind", "1,0,0", "--out", str(out)) == 0
    tr = load_trajectory(out)
    np.testing.assert_allclose(tr["Wx"], 1.0 + 0.05 * tr["altitude"], atol=1e-9)
    assert "dWx_dz" not in tr.names  # the paper's model takes no gradient


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("boundary_layer(sped=5)", r"part 1 \(boundary_layer\): unknown key\(s\) \['sped'\]"),
        ("thermal() + downburst(radius=-1)", r"part 2 \(downburst\): downburst radius must be > 0"),
        ("missing.toml", r"wind field file not found"),
    ],
)
def test_bad_specifications_are_one_line_errors(tmp_path, capsys, spec, message):
    with pytest.raises(SystemExit) as exit_:  # argparse rejects the option value
        simulate("--wind-field", spec, "--out", str(tmp_path / "x.csv"))
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and re.search(message, err) and "--wind-field" in err


def test_refused_with_a_scenario(tmp_path, capsys):
    args = ["simulate", "--scenario", "thrust", "--hull-gradient", "--out", str(tmp_path / "x.csv")]
    assert main(args) == 2
    assert "--hull-gradient: only for a user-given run" in capsys.readouterr().err


def test_help_lists_every_field_type_and_key(capsys):
    run = run_cli(capsys, "simulate", "--help")
    assert run.returncode == 0
    text = run.stdout
    block = text[text.index("Types and keys") :]
    for kind in FIELD_TYPES:
        required, optional = FIELD_TYPES.get(kind).required, FIELD_TYPES.get(kind).optional
        line = re.search(rf"^  {kind} +(.*(?:\n {{18}}.*)*)", block, re.M)
        assert line, kind
        for key in required + optional:
            assert re.search(rf"\b{key}\b", line.group(1)), (kind, key)


LEVEL = ["--airspeed", "12", "--flight-path-deg", "0", "--free", "T_main,delta_e"]


def _run(capsys, *args):
    assert main(list(args)) == 0
    return capsys.readouterr().out


def test_trim_and_modes_take_a_wind_field(capsys):
    """``trim`` and ``modes`` in a uniform steady field print what they print with ``--wind``
    (the same numbers); in a boundary layer the trim meets the layer's wind at --altitude."""
    import json

    steady = ("--wind-field", "steady(velocity=[3, 0, 0])")
    for command in ("trim", "modes"):
        args = (command, *LEVEL, "--json")
        assert _run(capsys, *args, *steady) == _run(capsys, *args, "--wind", "3,0,0")
    # in a boundary layer: the trim in the layer's wind at --altitude, as --wind gives it
    layer = "boundary_layer(speed=4)"
    north, east, down = load_field(layer)([0.0, 0.0, -40.0], 0.0)[0]
    assert north > 4.8 and east == down == 0.0
    layered = _run(capsys, "trim", *LEVEL, "--altitude", "40", "--json", "--wind-field", layer)
    given = _run(
        capsys, "trim", *LEVEL, "--altitude", "40", "--json", "--wind", f"{float(north)!r},0,0"
    )
    assert layered == given
    assert json.loads(layered)[0]["x"]["z"] == -40.0


def test_linearize_in_a_wind_field_has_the_gradient(tmp_path, capsys):
    from airship_casadi.linearize import LinearModel

    outs = []
    for extra in (("--wind-field", "boundary_layer(speed=4)"), ("--wind", "4.876131944,0,0")):
        out = tmp_path / f"lin{len(outs)}.npz"
        _run(capsys, "linearize", *LEVEL, "--altitude", "40", *extra, "--out", str(out))
        outs.append(LinearModel.load(out))
    field, flat = outs
    names = list(field.state_names)
    coupling = field.A[0] - flat.A[0]
    assert abs(coupling[names.index("x"), names.index("z")]) > 1e-3  # dW/dz enters A


@pytest.mark.parametrize("command", ["trim", "linearize", "modes", "ocp"])
def test_bad_field_specifications_are_one_line_errors_everywhere(tmp_path, capsys, command):
    args = [command] + (["cruise"] if command == "ocp" else [])
    args += ["--wind-field", "boundary_layer(sped=4)"]
    if command == "linearize":
        args += ["--out", str(tmp_path / "x.npz")]
    with pytest.raises(SystemExit) as exit_:
        main(args)
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--wind-field" in err and "boundary_layer" in err
    assert "unknown key(s) ['sped']" in err


def test_a_trim_not_steady_in_the_field_is_a_one_line_error(capsys):
    """The steady state at 20 N climbs: in a boundary layer the wind it meets changes."""
    assert main(["trim", "--T-main", "20", "--wind-field", "boundary_layer(speed=4)"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "not a steady state in this wind field" in err


def test_ocp_climb_refuses_a_wind_field(capsys):
    with pytest.raises(SystemExit):
        main(["ocp", "climb", "--wind-field", "boundary_layer(speed=4)"])
    assert "--wind-field is an option of 'ocp cruise' or 'ocp gust'" in capsys.readouterr().err


def test_ocp_cruise_through_a_wind_field(tmp_path, capsys):
    """``ocp cruise --wind-field``: planned through a shear, the replay in the same field holds
    the bands."""
    import json

    out = tmp_path / "plan"
    field = "linear_shear(gradient=[[1e-4, 0, 0], [0, 0, 0], [0, 0, 0]])"
    text = _run(
        capsys,
        "ocp",
        "cruise",
        "--horizon",
        "500",
        "--intervals",
        "10",
        "--wind-field",
        field,
        "--out",
        str(out),
        "--no-plots",
    )
    assert "bands held" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["replay_check"]["bands_held"]
