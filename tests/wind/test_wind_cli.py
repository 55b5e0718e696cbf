"""``simulate --wind-field`` (inline and TOML) and ``--hull-gradient``: the run meets the field at
its position, bad specifications are one-line errors naming the key, and ``--help`` lists every
field type with its keys."""

import re
import subprocess
import sys

import numpy as np
import pytest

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


def test_help_lists_every_field_type_and_key():
    text = subprocess.run(
        [sys.executable, "-m", "airship_casadi", "simulate", "--help"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    block = text[text.index("Types and keys") :]
    for kind in FIELD_TYPES:
        required, optional = FIELD_TYPES.get(kind).required, FIELD_TYPES.get(kind).optional
        line = re.search(rf"^  {kind} +(.*(?:\n {{18}}.*)*)", block, re.M)
        assert line, kind
        for key in required + optional:
            assert re.search(rf"\b{key}\b", line.group(1)), (kind, key)
