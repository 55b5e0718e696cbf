"""The one layout of the state, control and wind vectors (airship_casadi.layout), and the rule
that nothing else indexes them by number."""

from __future__ import annotations

import ast
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from sources import parse, walk

from airship_casadi import AirshipModel, AirshipParams
from airship_casadi.errors import InputError, StateError
from airship_casadi.layout import (
    CONTROL_LAYOUT,
    WIND_LAYOUT,
    Layout,
    state_layout,
    system_layout,
    unit,
)
from airship_casadi.params import FuelTank

ROOT = Path(__file__).resolve().parents[2]


def test_state_layout_names_groups_and_slices():
    lay = state_layout(2)
    assert lay.names[:3] == ("x", "y", "z") and lay.names[-2:] == ("m_fuel_1", "m_fuel_2")
    assert lay.slice("fuel") == slice(12, 14)
    assert lay.slice("velocity") == slice(6, 9)
    assert lay.group("longitudinal") == ("x", "z", "theta", "u", "w", "q")
    assert lay.group("lateral") == ("y", "phi", "psi", "v", "p", "r")
    assert set(lay.group("longitudinal")) | set(lay.group("lateral")) == set(lay.group("rigid"))
    assert lay.indices("theta", "fuel") == [4, 12, 13]
    assert lay.unit("m_fuel_2") == "kg" and lay.unit("q") == "rad/s"
    with pytest.raises(InputError, match="not contiguous"):
        lay.slice("longitudinal")


def test_lookup_errors_name_the_entries():
    with pytest.raises(StateError, match=r"unknown state 'thetta'.*'theta'"):
        state_layout(1).index("thetta")
    with pytest.raises(InputError, match=r"unknown control 'thrust'.*'T_main'"):
        CONTROL_LAYOUT.vector(thrust=1.0)
    with pytest.raises(InputError, match="unknown wind group"):
        WIND_LAYOUT.group("gusts")


def test_vector_split_and_compose_round_trip():
    lay = state_layout(1)
    v = lay.vector(theta=0.3, m_fuel_1=1.5)
    assert v[lay.index("theta")] == 0.3 and v.sum() == pytest.approx(1.8)
    assert lay.split(v)["m_fuel_1"] == 1.5
    sym = ca.SX.sym("x", lay.size)
    parts = lay.split(sym)
    back = lay.compose(
        {"rigid": ca.vertcat(*[parts[n] for n in lay.group("rigid")]), "fuel": parts["m_fuel_1"]}
    )
    assert ca.is_equal(ca.simplify(back - sym), ca.SX.zeros(lay.size), 1)
    with pytest.raises(InputError, match="leave out"):
        lay.compose({"rigid": ca.DM.zeros(12)})
    with pytest.raises(InputError, match="given twice"):
        lay.compose({"rigid": ca.DM.zeros(12), "fuel": 0.0, "m_fuel_1": 0.0})


def test_check_names_the_vector_and_the_bad_entries():
    with pytest.raises(
        InputError, match=r"control entries must be finite; non-finite: \['gamma'\]"
    ):
        CONTROL_LAYOUT.check([1, 0, np.nan, 0, 0])
    with pytest.raises(StateError, match="state must have 13 entries"):
        state_layout(1).check(np.zeros(12))


def test_model_uses_the_layout_of_its_parameters():
    base = AirshipParams.as500()
    two = base.replace(
        tanks=base.tanks + (FuelTank("aft", capacity=1.0, full_cm=(-1.0, 0.0, 1.1)),)
    )
    m = AirshipModel(two)
    assert m.layout == system_layout(two)
    assert m.state_names == state_layout(2).names and m.nx == 14
    assert m.f.size1_in(0) == m.layout.state.size and m.f.size1_in(1) == m.layout.control.size
    x = m.hover_state(10.0)
    assert x[m.layout.state.slice("fuel")].tolist() == [1.97, 1.0]


def test_unit_of_every_name():
    assert unit("m_fuel_7") == "kg" and unit("dWz") == "m/s^2" and unit("alpha") == "rad"
    assert unit("nonsense") == ""


def test_layouts_are_values():
    assert state_layout(3) == state_layout(3) and hash(state_layout(3)) == hash(state_layout(3))
    assert Layout("wind", [("a", "m", "")]) != Layout("control", [("a", "m", "")])


# ----------------------------------------------------------------------------- no numeric offsets
#: Names that hold one state, control or wind vector: any integer subscript is an offset.
VECTOR_NAMES = {
    "x",
    "x0",
    "xdot",
    "x_next",
    "u",
    "u0",
    "wind",
    "w",
    "dW",
    "z",
    "z0",
    "ctl",
    "state",
    "control",
}
#: Names that hold arrays with one row per sample and one column per entry: ``A[:, k]`` is one.
ROW_NAMES = {"X", "U", "W", "xs", "states", "controls", "u_pc", "x", "u", "w", "wind"}


def _int_like(node: ast.AST) -> bool:
    """An integer literal, a slice with integer bounds, or a list of integer literals."""
    if isinstance(node, ast.Constant):
        return isinstance(node.value, int) and not isinstance(node.value, bool)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        return _int_like(node.operand)
    if isinstance(node, ast.Slice):
        bounds = [b for b in (node.lower, node.upper) if b is not None]
        return bool(bounds) and all(
            _int_like(b)
            or (isinstance(b, ast.BinOp) and any(_int_like(s) for s in (b.left, b.right)))
            for b in bounds
        )
    if isinstance(node, (ast.List, ast.Tuple)):
        return bool(node.elts) and all(_int_like(e) for e in node.elts)
    return False


def numeric_offsets(source: str) -> list[tuple[int, str]]:
    """Subscripts of vector-named variables by integer literals: ``x[4]``, ``x[12:]``,
    ``u[[0, 2]]`` (one vector), ``X[:, 3]`` (one column per entry); ``x[-1]`` (the last sample)
    is not an offset."""
    hits = []
    for node in walk(parse(source)):
        if not (isinstance(node, ast.Subscript) and isinstance(node.value, ast.Name)):
            continue
        name, sl = node.value.id, node.slice
        if isinstance(sl, ast.Tuple) and len(sl.elts) == 2:
            first, second = sl.elts
            full = isinstance(first, ast.Slice) and first.lower is None and first.upper is None
            if name in ROW_NAMES and full and _int_like(second):
                hits.append((node.lineno, ast.unparse(node)))
        elif name in VECTOR_NAMES and _int_like(sl) and ast.unparse(sl) != "-1":
            hits.append((node.lineno, ast.unparse(node)))
    return sorted(hits)


def test_the_scan_finds_offsets():
    src = (
        "x[4]\nx0[[0, 1]] = 0\nX[:, 12]\nm = x[12:12 + k]\nX[:, 12:13]\nres[0]\n"
        "x[lay.index('z')]\nstates[-1]\nX[0]\nX[:, lay.slice('fuel')]\n"
    )
    found = [h for _, h in numeric_offsets(src)]
    assert found == ["x[4]", "x0[[0, 1]]", "X[:, 12]", "x[12:12 + k]", "X[:, 12:13]"]


def test_no_numeric_state_control_or_wind_offsets_outside_the_layout():
    files = [p for p in sorted((ROOT / "airship_casadi").rglob("*.py")) if p.name != "layout.py"]
    files += sorted((ROOT / "tests").rglob("*.py")) + sorted((ROOT / "bench").glob("*.py"))
    found = [
        f"{p.relative_to(ROOT)}:{line}: {text}"
        for p in files
        for line, text in numeric_offsets(p.read_text())
    ]
    assert not found, "index by name (airship_casadi.layout), not by number:\n" + "\n".join(found)
