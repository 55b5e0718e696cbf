"""Wind profiles: shapes, analytic rates against finite differences, Dryden statistics and
seeding."""

import numpy as np
import pytest

from airship_casadi.errors import InputError
from airship_casadi.layout import WIND_LAYOUT
from airship_casadi.wind import (
    DRYDEN_MAX_MODES,
    DrydenTurbulence,
    OneMinusCosineGust,
    RampWind,
    SteadyWind,
    StepWind,
    SumWind,
    as_wind,
    dryden_psd,
)

PROFILES = {
    "steady": SteadyWind([1.0, -2.0, 0.5]),
    "gust": OneMinusCosineGust([-10.0, 2.0, 1.0], start=50.0, length=20.0),
    "step": StepWind([3.0, 0.0, -1.0], time=40.0, rise_time=5.0),
    "ramp": RampWind([0.0, 4.0, 0.0], start=30.0, end=70.0),
    "sum": OneMinusCosineGust([-10.0, 0, 0], 50.0, 20.0)
    + SteadyWind([2.0, 0, 0])
    + RampWind([0, 1, 0], 10, 90),
    "dryden": DrydenTurbulence(
        sigma=(1.0, 0.8, 0.5), length=(200.0, 200.0, 20.0), airspeed=20.0, seed=3
    ),
}


@pytest.mark.parametrize("name", sorted(PROFILES))
def test_rate_matches_finite_difference(name):
    prof = PROFILES[name]
    t = np.linspace(0.3, 99.7, 997)
    t = t[
        np.min(np.abs(t[:, None] - np.array(prof.breakpoints() or [-1e9])[None, :]), axis=1) > 1e-3
    ]
    h = 1e-5
    _, rate = prof.evaluate(t)
    fd = (prof(t + h) - prof(t - h)) / (2 * h)
    scale = max(1.0, np.max(np.abs(rate)))
    np.testing.assert_allclose(rate, fd, atol=1e-6 * scale)


def test_gust_shape():
    g = PROFILES["gust"]
    vel = g([0.0, 49.9, 50.0, 60.0, 70.0, 80.0])  # one row per time: [Wx, Wy, Wz]
    wx = WIND_LAYOUT.group("velocity").index("Wx")
    np.testing.assert_allclose(vel[:, wx], [0, 0, 0, -10.0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(vel[3], [-10.0, 2.0, 1.0])
    assert g.breakpoints() == (50.0, 70.0)
    # wind input vector [W, dW]: rate is zero at the ends and extreme at the quarter points
    full = g.wind([55.0])[0]
    assert full.shape == (WIND_LAYOUT.size,)
    assert full[WIND_LAYOUT.index("dWx")] == pytest.approx(-10 * np.pi / 20)


def test_step_and_ramp_end_values():
    np.testing.assert_allclose(
        PROFILES["step"]([0.0, 45.0, 100.0]), [[0, 0, 0], [3, 0, -1], [3, 0, -1]]
    )
    np.testing.assert_allclose(PROFILES["ramp"]([0.0, 50.0, 80.0])[:, 1], [0.0, 2.0, 4.0])
    np.testing.assert_allclose(PROFILES["ramp"].evaluate([50.0])[1][0], [0, 0.1, 0])


def test_sum_adds_and_flattens():
    s = PROFILES["sum"]
    assert isinstance(s, SumWind) and len(s.parts) == 3
    t = np.array([10.0, 60.0, 95.0])
    expect = sum(p(t) for p in s.parts)
    np.testing.assert_allclose(s(t), expect)
    assert s.breakpoints() == (10.0, 50.0, 70.0, 90.0)


def test_dryden_reproducible_and_seeded():
    kw = dict(sigma=(1.0, 1.0, 1.0), length=(100.0, 100.0, 50.0), airspeed=20.0)
    t = np.linspace(0, 100, 50)
    np.testing.assert_array_equal(
        DrydenTurbulence(**kw, seed=7)(t), DrydenTurbulence(**kw, seed=7)(t)
    )
    assert not np.allclose(DrydenTurbulence(**kw, seed=7)(t), DrydenTurbulence(**kw, seed=8)(t))


def test_dryden_variance_matches_sigma():
    sigma = np.array([1.5, 1.0, 0.5])
    d = DrydenTurbulence(sigma=sigma, length=(60.0, 60.0, 20.0), airspeed=20.0, seed=1, n_modes=128)
    # the realisation's long-run variance is sum(a_k^2)/2, which approximates sigma^2 up to the
    # truncated spectrum tails (< 1% outside [1e-3, 1e2] V/L) and the binning
    np.testing.assert_allclose((d._amp**2).sum(axis=1) / 2, sigma**2, rtol=0.03)
    t = np.linspace(0, 2e4, 20001)
    np.testing.assert_allclose(d(t).var(axis=0), sigma**2, rtol=0.35)
    # and the discrete spectrum integrates to sigma^2 to within 2%
    om = np.geomspace(1e-3, 1e2, 20001) * 20.0 / 60.0
    assert np.trapezoid(dryden_psd(om, 1.5, 60.0, 20.0, "u"), om) == pytest.approx(1.5**2, rel=0.02)
    assert np.trapezoid(dryden_psd(om, 1.0, 60.0, 20.0, "v"), om) == pytest.approx(1.0, rel=0.02)


def test_dryden_low_altitude_scales():
    d = DrydenTurbulence.low_altitude(altitude=20.0, wind_speed_20ft=10.0, airspeed=20.0)
    h_ft = 20.0 / 0.3048
    assert d.length[2] == pytest.approx(20.0)
    assert d.sigma[2] == pytest.approx(1.0)
    assert d.sigma[0] == pytest.approx(1.0 / (0.177 + 0.000823 * h_ft) ** 0.4)
    with pytest.raises(InputError, match="altitude"):
        DrydenTurbulence.low_altitude(altitude=1000.0, wind_speed_20ft=10.0, airspeed=20.0)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: OneMinusCosineGust([1, 0, 0], 0.0, 0.0), "length"),
        (lambda: OneMinusCosineGust([1, 0], 0.0, 1.0), "amplitude"),
        (lambda: StepWind([1, 0, 0], 1.0, rise_time=0.0), "rise_time"),
        (lambda: RampWind([1, 0, 0], 5.0, 5.0), "end"),
        (lambda: SteadyWind([np.nan, 0, 0]), "finite"),
        (lambda: DrydenTurbulence((1, 1, -1), (1, 1, 1), 20.0), "sigma"),
        (lambda: DrydenTurbulence((1, 1, 1), (1, 1, 1), 0.0), "airspeed"),
        (lambda: DrydenTurbulence((1, 1, 1), (1, 1, 1), 20.0, n_modes=10**8), r"\[2, 4096\]"),
        (lambda: DrydenTurbulence((1, 1, 1), (1, 1, 1), 20.0, n_modes=np.inf), "n_modes"),
        (lambda: DrydenTurbulence((1, 1, 1), (1, 1, 1), 20.0, n_modes="64"), "n_modes"),
        (lambda: DrydenTurbulence((1, 1, 1), (1, 1, 1), 20.0, seed=-1), "seed must be"),
        (lambda: as_wind("north"), "wind must be"),
    ],
)
def test_bad_wind_parameters(make, match):
    with pytest.raises(InputError, match=match):
        make()


def test_dryden_takes_as_many_modes_as_its_bound():
    assert DrydenTurbulence((1, 1, 1), (1, 1, 1), 20.0, n_modes=DRYDEN_MAX_MODES).n_modes == 4096
