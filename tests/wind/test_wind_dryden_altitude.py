"""Dryden turbulence whose scales follow the current altitude (``DrydenField``), the MIL-F-8785C
low-altitude scale formulas, and the frozen model kept bit for bit."""

import math

import numpy as np
import pytest

from airship_casadi.control import Condition
from airship_casadi.errors import InputError
from airship_casadi.wind import (
    FT,
    DrydenField,
    DrydenTurbulence,
    dryden_psd,
    low_altitude_scales,
)


def test_low_altitude_scale_formulas_by_hand():
    # at 1000 ft the model's c = 0.177 + 0.000823 * 1000 = 1: every scale is h, every sigma 0.1 W20
    su, sw, lu, lw = low_altitude_scales(1000.0, 10.0)
    assert (su, sw) == pytest.approx((1.0, 1.0), rel=1e-12)
    assert (lu, lw) == pytest.approx((1000 * FT, 1000 * FT), rel=1e-12)
    # at 100 ft: c = 0.2593, L_u = 100 / c^1.2 ft = 505.17 ft, sigma_u = 0.1 W20 / c^0.4
    su, sw, lu, lw = low_altitude_scales(100.0, 5.0)
    assert sw == 0.5 and lw == pytest.approx(30.48)
    assert lu / FT == pytest.approx(505.17, rel=1e-4)
    assert su == pytest.approx(0.5 / 0.2593**0.4, rel=1e-12)


def test_frozen_default_is_the_old_formula_bit_for_bit():
    # the formula the frozen model had before the scales were shared with the field
    h = 20.0 / FT
    c = 0.177 + 0.000823 * h
    sw = 0.1 * 5.0
    su = sw / c**0.4
    lu = h / c**1.2 * FT
    old = DrydenTurbulence(sigma=(su, su, sw), length=(lu, lu, h * FT), airspeed=20.34, seed=3)
    new = Condition("turbulence", w20=5.0).wind(20.0, 20.34, seed=3)
    assert isinstance(new, DrydenTurbulence)
    assert np.array_equal(new.params(), old.params())
    assert Condition("turbulence", w20=5.0).key == "turbulence-5"


def test_field_amplitudes_give_the_dryden_spectrum_of_each_altitude():
    f = DrydenField(5.0, 20.0, (10.0, 80.0), seed=2)
    for h in (10.0, 25.0, 80.0):
        su, sw, lu, lw = low_altitude_scales(h / FT, 5.0)
        amp = f.amplitudes(h)
        for i, (sigma, length) in enumerate([(su, lu), (su, lu), (sw, lw)]):
            psd = dryden_psd(f.frequencies[i], sigma, length, 20.0, "uvw"[i])
            np.testing.assert_allclose(amp[i] ** 2 / (2 * f.widths[i]), psd, rtol=1e-12)
        # the grid holds the variance (within the truncation of the spectrum's tails)
        var = (amp**2 / 2).sum(axis=1)
        np.testing.assert_allclose(var, [su**2, su**2, sw**2], rtol=0.05)
    # outside the band the scales of its nearer end
    assert f.scales(2.0) == f.scales(10.0) and f.scales(500.0) == f.scales(80.0)


def test_field_in_casadi_matches_the_amplitudes_and_depends_on_altitude():
    f = DrydenField(10.0, 20.0, (10.0, 40.0), seed=4)
    t = 123.4
    for h in (12.0, 30.0):
        W, Wt, G = f.evaluate([0.0, 0.0, -h], t)
        amp = f.amplitudes(h)
        arg = f.frequencies * t + f.phases
        np.testing.assert_allclose(W[0], (amp * np.cos(arg)).sum(axis=1), rtol=1e-10)
        np.testing.assert_allclose(Wt[0], -(amp * f.frequencies * np.sin(arg)).sum(axis=1))
        # the gradient in altitude is the finite difference of the amplitudes'
        up = f.evaluate([0.0, 0.0, -h - 1e-4], t)[0][0]
        down = f.evaluate([0.0, 0.0, -h + 1e-4], t)[0][0]
        np.testing.assert_allclose(G[0][:, 2], (down - up) / 2e-4, rtol=1e-5, atol=1e-9)
        assert np.all(G[0][:, :2] == 0)
    assert not f.uniform


def test_field_seeded_and_checked():
    a, b = DrydenField(5.0, 20.0, (10.0, 40.0), seed=1), DrydenField(5.0, 20.0, (10.0, 40.0), 1)
    assert np.array_equal(a.params(), b.params())
    assert not np.array_equal(a.params(), DrydenField(5.0, 20.0, (10.0, 40.0), seed=2).params())
    for args, match in [
        ((5.0, 20.0, (1.0, 40.0)), "altitudes"),
        ((5.0, 20.0, (40.0, 10.0)), "altitudes"),
        ((5.0, 20.0, (10.0, 400.0)), "altitudes"),
        ((0.0, 20.0, (10.0, 40.0)), "W20"),
        ((5.0, -1.0, (10.0, 40.0)), "airspeed"),
    ]:
        with pytest.raises(InputError, match=match):
            DrydenField(*args)


def test_condition_with_the_current_altitude_scales():
    cond = Condition("turbulence", w20=5.0, scales="altitude")
    wind = cond.wind(20.0, 20.34, seed=1)
    assert isinstance(wind, DrydenField) and wind.altitudes == (10.0, 40.0)
    assert cond.key == "turbulence-5-altitude" and "current altitude" in cond.label
    assert cond.describe()["scales"] == "altitude"
    # at the band's centre the grid reaches the frozen model's top frequency 1e2 V / L
    assert wind.frequencies[2].max() < 1e2 * 20.34 / 20.0
    assert wind.frequencies[2].max() > 1e2 * 20.34 / 20.0 * math.exp(-0.1)
    band = Condition("turbulence", w20=5.0, scales="altitude", altitudes=(15.0, 30.0))
    assert band.wind(20.0, 20.34).altitudes == (15.0, 30.0)
    with pytest.raises(InputError, match="scales"):
        Condition("calm", scales="altitude")
    with pytest.raises(InputError, match="scales"):
        Condition("turbulence", w20=5.0, scales="now")
    with pytest.raises(InputError, match="altitudes"):
        Condition("turbulence", w20=5.0, altitudes=(10.0, 40.0))
