"""Control schedules: values, breakpoints, the control vector they make, and errors."""

import numpy as np
import pytest

from airship_casadi.errors import InputError
from airship_casadi.layout import CONTROL_LAYOUT
from airship_casadi.schedules import Constant, ControlSchedule, Ramp, Step, Table


def test_values():
    t = np.array([0.0, 5.0, 10.0, 15.0, 20.0, 30.0])
    np.testing.assert_allclose(Constant(2.5)(t)[:, 0], 2.5)
    np.testing.assert_allclose(Step(10.0, after=1.0, before=-1.0)(t)[:, 0], [-1, -1, 1, 1, 1, 1])
    np.testing.assert_allclose(Ramp(10.0, 20.0, 0.0, 4.0)(t)[:, 0], [0, 0, 0, 2, 4, 4])
    np.testing.assert_allclose(
        Table([5.0, 15.0, 30.0], [1.0, 3.0, 0.0])(t)[:, 0], [1, 1, 2, 3, 2, 0]
    )
    np.testing.assert_allclose(
        Table([5.0, 15.0, 30.0], [1.0, 3.0, 0.0], "previous")(t)[:, 0], [1, 1, 1, 3, 3, 0]
    )
    assert Ramp(10.0, 20.0, 0.0, 4.0).evaluate([15.0])[1][0, 0] == pytest.approx(0.4)


def test_control_schedule_vector_and_breakpoints():
    cs = ControlSchedule(
        T_main=20.0, delta_e=Step(500.0, np.radians(10)), gamma=Ramp(0, 100, 0, 0.1)
    )
    u = cs.evaluate([0.0, 50.0, 600.0])
    np.testing.assert_allclose(u[:, CONTROL_LAYOUT.index("T_main")], 20.0)
    np.testing.assert_allclose(u[:, CONTROL_LAYOUT.index("gamma")], [0.0, 0.05, 0.1])
    np.testing.assert_allclose(u[:, CONTROL_LAYOUT.index("delta_e")], [0, 0, np.radians(10)])
    assert cs.breakpoints() == (0.0, 100.0, 500.0)
    assert (
        cs.structure()
        == ControlSchedule(T_main=5.0, delta_e=Step(1.0, 2.0), gamma=Ramp(1, 2, 3, 4)).structure()
    )


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: ControlSchedule(thrust=20.0), "unknown control"),
        (lambda: ControlSchedule(T_main="a lot"), "T_main"),
        (lambda: Ramp(10.0, 10.0, 0.0, 1.0), "end"),
        (lambda: Table([0.0, 0.0], [1.0, 2.0]), "increase"),
        (lambda: Table([0.0, 1.0], [1.0]), "values"),
        (lambda: Table([0.0, 1.0], [1.0, 2.0], "cubic"), "interpolation"),
    ],
)
def test_bad_schedules(make, match):
    with pytest.raises(InputError, match=match):
        make()
