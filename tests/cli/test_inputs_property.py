"""State, control and wind inputs (property-based): any value either is used exactly as given or
is refused with a one-line InputError that names the vector."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from airship_casadi import AirshipModel, AirshipParams
from airship_casadi.errors import InputError

MODEL = AirshipModel(AirshipParams.as500())

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.integers(-(10**9), 10**9),
)
entries = st.one_of(numbers, st.booleans(), st.text(max_size=3), st.none())
vectors = st.one_of(
    st.lists(numbers, min_size=0, max_size=16),
    st.lists(entries, min_size=0, max_size=16),
    st.lists(st.lists(numbers, max_size=3), max_size=5),
    numbers,
    st.text(max_size=5),
)

SETTINGS = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _used_exactly(given_value, used: np.ndarray) -> None:
    arr = np.asarray(given_value, dtype=float).ravel()
    np.testing.assert_array_equal(arr, used)


@SETTINGS
@given(value=vectors)
def test_controls_are_used_exactly_or_refused(value):
    try:
        used = MODEL.check_control(value)
    except InputError as exc:
        assert "\n" not in str(exc) and "control" in str(exc)
        return
    assert used.shape == (MODEL.nu,) and np.all(np.isfinite(used))
    _used_exactly(value, used)


@SETTINGS
@given(value=vectors)
def test_winds_are_used_exactly_or_refused(value):
    try:
        used = MODEL.check_wind(value)
    except InputError as exc:
        assert "\n" not in str(exc) and "wind" in str(exc)
        return
    assert used.shape == (MODEL.nw,)
    _used_exactly(value, used)


@SETTINGS
@given(
    value=st.one_of(
        vectors,
        st.lists(st.floats(-2.0, 2.0), min_size=13, max_size=13),
    )
)
def test_states_are_used_exactly_or_refused(value):
    try:
        used = MODEL.check_state(value)
    except InputError as exc:
        text = str(exc)
        assert "\n" not in text
        assert any(k in text for k in ("state", "theta", "m_fuel_1")), text
        return
    _used_exactly(value, used)
    assert abs(used[MODEL.index("theta")]) < np.pi / 2


@SETTINGS
@given(value=vectors)
def test_xdot_never_raises_anything_but_an_input_error(value):
    x, u = MODEL.hover_state(), MODEL.controls(T_main=10.0)
    for args in ((value, u, None), (x, value, None), (x, u, value)):
        try:
            out = MODEL.xdot(*args)
        except InputError:
            continue
        assert out.shape == (MODEL.nx,)


@pytest.mark.parametrize("bad", [True, "20", None, [20.0]])
def test_a_named_control_must_be_a_number(bad):
    with pytest.raises(InputError, match="control"):
        MODEL.controls(T_main=bad)
