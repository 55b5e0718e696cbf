"""Parameter files are never silently wrong: every key is given or has a documented default, values
are type-checked, and any damage to a valid file is a one-line ParameterError naming the field.
Property-based (hypothesis): random mutations of the AS500 file and of its parsed tables."""

from __future__ import annotations

import copy
import math
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from airship_casadi import AirshipParams, ParameterError
from airship_casadi.params import AERO_NAMES, FILE_DEFAULTS, _dumps_toml

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

BASE = AirshipParams.as500()
BASE_DICT = tomllib.loads(_dumps_toml(BASE.to_dict()))  # the file's own form (lists, not tuples)


@pytest.fixture(scope="module")
def base_text(tmp_path_factory):
    path = tmp_path_factory.mktemp("params") / "as500.toml"
    BASE.save_toml(path)
    return path.read_text()


def _leaves(data, prefix=()):
    """(path, value) of every scalar or vector leaf of the parsed file (tables recursed)."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _leaves(v, prefix + (k,))
    elif isinstance(data, list) and data and isinstance(data[0], dict):
        for i, v in enumerate(data):
            yield from _leaves(v, prefix + (i,))
    else:
        yield prefix, data


LEAF_PATHS = [p for p, _ in _leaves(BASE_DICT)]


def _get(data, path):
    for k in path:
        data = data[k]
    return data


def _set(data, path, value):
    for k in path[:-1]:
        data = data[k]
    data[path[-1]] = value


def _delete(data, path):
    for k in path[:-1]:
        data = data[k]
    del data[path[-1]]


def _same(a, b) -> bool:
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return a == b or (math.isnan(a) and math.isnan(b))
    return a == b


def _loaded_matches_file(data: dict, params: AirshipParams) -> None:
    """Every value the file gives is the value loaded (nothing silently replaced)."""
    loaded = params.to_dict()
    for path, value in _leaves(data):
        if path[0] == "aero" and path[-1] == "reading":
            continue
        assert _same(_get(loaded, path), value), (
            f"{path}: file {value!r}, loaded {_get(loaded, path)!r}"
        )


def test_the_written_file_loads_back_exactly(tmp_path):
    path = tmp_path / "a.toml"
    BASE.save_toml(path)
    assert AirshipParams.load_toml(path) == BASE


def test_a_named_aero_reading_is_explicit():
    data = copy.deepcopy(BASE_DICT)
    data["aero"] = {"reading": "printed"}
    assert AirshipParams.from_dict(data).aero == AirshipParams.as500("printed").aero
    data["aero"] = {"reading": "printed", "CM1": 1.0}
    with pytest.raises(ParameterError, match="either reading"):
        AirshipParams.from_dict(data)


@pytest.mark.parametrize("name", AERO_NAMES)
def test_a_partial_aero_table_names_the_missing_coefficient(name):
    data = copy.deepcopy(BASE_DICT)
    del data["aero"][name]
    with pytest.raises(ParameterError, match=rf"missing required key '{name}' in aero"):
        AirshipParams.from_dict(data)


def test_only_the_documented_defaults_may_be_left_out():
    for path in LEAF_PATHS:
        data = copy.deepcopy(BASE_DICT)
        _delete(data, path)
        table = {
            "tanks": "tanks",
            "engines": "engines",
            "buoyancy": "buoyancy",
            "limits": "limits",
        }.get(path[0], "airship")
        optional = path[-1] in FILE_DEFAULTS.get(table, {}) and (
            table != "airship" or len(path) == 1
        )
        if optional and not (
            path[-1] == "gas_density" and data["buoyancy"]["mode"] == "fixed_volume"
        ):
            AirshipParams.from_dict(data)
        else:
            with pytest.raises(ParameterError, match=rf"missing required key '{path[-1]}'"):
                AirshipParams.from_dict(data)


def test_fixed_volume_buoyancy_needs_the_gas_density():
    data = copy.deepcopy(BASE_DICT)
    data["buoyancy"] = {"mode": "fixed_volume", "center": [0.0, 0.0, 0.0]}
    with pytest.raises(ParameterError, match="gas_density"):
        AirshipParams.from_dict(data)


@pytest.mark.parametrize(
    "value, match",
    [(True, "real number"), ("18.375", "real number"), ([18.375], "real number"), (-1.0, "> 0")],
)
def test_numbers_are_type_checked(value, match):
    data = copy.deepcopy(BASE_DICT)
    data["rigid_mass"] = value
    with pytest.raises(
        ParameterError, match=rf"rigid_mass must be .*{match}|rigid_mass must be > 0"
    ):
        AirshipParams.from_dict(data)


def test_structural_damage_is_named(tmp_path):
    for change, match in (
        (lambda d: d.update(tanks=5), "tanks must be a non-empty array of tables"),
        (lambda d: d.update(tanks=[]), "tanks must be a non-empty array of tables"),
        (lambda d: d["engines"].__setitem__(0, 3), r"engines\[0\] must be a table"),
        (lambda d: d.update(aero=[1, 2]), "aero must be a table"),
        (lambda d: d.update(rigid_cm=[0, 0]), "rigid_cm must have 3 components"),
        (lambda d: d.update(rigid_cm=[True, 0, 0]), "rigid_cm must be a list of 3 real numbers"),
    ):
        data = copy.deepcopy(BASE_DICT)
        change(data)
        with pytest.raises(ParameterError, match=match):
            AirshipParams.from_dict(data)
    binary = tmp_path / "binary.toml"
    binary.write_bytes(bytes(range(256)))
    with pytest.raises(ParameterError, match=r"binary\.toml: not a text"):
        AirshipParams.load_toml(binary)


# ----------------------------------------------------------------------------- properties
toml_values = st.one_of(
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=False, allow_infinity=True, width=64),
    st.text(max_size=8),
    st.lists(st.floats(-1e3, 1e3), max_size=4),
    st.lists(st.text(max_size=3), max_size=3),
    st.dictionaries(st.text(min_size=1, max_size=4), st.integers(), max_size=2),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(LEAF_PATHS), value=toml_values, drop=st.booleans())
def test_a_mutated_table_loads_exactly_or_fails_with_a_parameter_error(path, value, drop):
    data = copy.deepcopy(BASE_DICT)
    if drop:
        _delete(data, path)
    else:
        _set(data, path, value)
    try:
        params = AirshipParams.from_dict(data)
    except ParameterError as exc:
        text = str(exc)
        assert "\n" not in text and text
        return
    _loaded_matches_file(data, params)


@settings(
    max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_a_damaged_file_loads_exactly_or_fails_with_a_parameter_error(tmp_path, base_text, data):
    lines = base_text.splitlines()
    i = data.draw(st.integers(0, len(lines) - 1))
    how = data.draw(st.sampled_from(["delete", "truncate", "garble", "duplicate"]))
    if how == "delete":
        del lines[i]
    elif how == "truncate":
        lines[i] = lines[i][: data.draw(st.integers(0, max(0, len(lines[i]) - 1)))]
    elif how == "garble":
        lines[i] = lines[i].replace(
            "=", data.draw(st.sampled_from(["==", ":", "= true", "= [", "="]))
        )
    else:
        lines.insert(i, lines[i])
    path = tmp_path / "damaged.toml"
    text = "\n".join(lines) + "\n"
    path.write_text(text)
    try:
        parsed = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        parsed = None
    try:
        params = AirshipParams.load_toml(path)
    except ParameterError as exc:
        assert "\n" not in str(exc) and "damaged.toml" in str(exc)
        return
    assert parsed is not None
    _loaded_matches_file(parsed, params)


def test_a_byte_order_mark_is_accepted(tmp_path):
    """Editors on Windows write UTF-8 with a byte-order mark; the file loads as without it."""
    plain, bom = tmp_path / "plain.toml", tmp_path / "bom.toml"
    AirshipParams.example("as500_two_tanks").save_toml(plain)
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    assert AirshipParams.load_toml(bom) == AirshipParams.load_toml(plain)


def test_a_folder_is_not_a_parameter_file(tmp_path):
    with pytest.raises(ParameterError, match="is a folder, not a TOML file"):
        AirshipParams.load_toml(tmp_path)
