"""Sign study: the printed reading diverges and pitches down with elevator; 'figures' reproduces the
paper."""

import pytest

from airship_casadi import AirshipParams
from airship_casadi.cases.sign_study import READINGS, markdown, study


@pytest.fixture(scope="module")
def results():
    return {name: study(name) for name in ("printed", "figures")}


def _pair(eig):
    return [e for e in eig if abs(e.imag) > 1e-6]


def test_printed_reading_is_unstable_and_elevator_pitches_down(results):
    r = results["printed"]
    pair = _pair(r.eigenvalues)
    assert (
        pair
        and pair[0].real == pytest.approx(0.057, abs=0.002)
        and abs(pair[0].imag) == pytest.approx(0.215, abs=0.003)
    )
    assert not r.stable and r.elevator_theta < r.theta
    assert r.thrust_run.startswith("fails") and "theta reached" in r.thrust_run
    assert not any(v for k, v in r.reproduces().items() if "u ~ 20" not in k)


def test_figures_reading_reproduces_every_observation(results):
    r = results["figures"]
    pair = _pair(r.eigenvalues)
    assert pair[0].real == pytest.approx(-0.129, abs=0.002) and abs(pair[0].imag) == pytest.approx(
        0.210, abs=0.003
    )
    assert r.stable and r.elevator_theta == pytest.approx(28.41, abs=0.05)
    assert r.theta == pytest.approx(15.87, abs=0.01) and r.u == pytest.approx(20.34, abs=0.01)
    assert all(r.reproduces().values())
    text = markdown([results["printed"], r])
    assert "| figures |" in text and "0.057±0.215j" in text


def test_default_params_use_the_figures_reading():
    assert AirshipParams.as500().aero == READINGS["figures"][1](AirshipParams.as500("printed").aero)
