"""The estimation figures: estimate ± 3 sigma against the truth, NEES with its bounds."""

import numpy as np

from airship_casadi.estimation import FilterResult
from airship_casadi.plotting.estimation import estimate_figure, nees_figure
from airship_casadi.trajectory import Trajectory

NAMES = ("z", "theta", "u", "w", "m_fuel_1")


def _result(n_t=50):
    t = np.linspace(0.0, 5.0, n_t)
    mean = np.column_stack([-20 - t, 0.1 + 0 * t, 20 + 0 * t, 0 * t, 1.9 - 0.01 * t])
    std = np.full_like(mean, 0.1)
    nees = np.where(np.arange(n_t) % 5 == 0, np.nan, 5.0)  # NaN: no value at some times
    return FilterResult(t, NAMES, mean, std, nees, np.ones(n_t, int), nees, "ekf")


def test_the_figures_are_written(tmp_path):
    res = _result()
    truth = Trajectory(res.t, {n: res.mean[:, i] + 0.05 for i, n in enumerate(NAMES)})
    path = estimate_figure(res, truth, tmp_path / "est.png", "estimates")
    assert path.stat().st_size > 10_000
    path = nees_figure(res.t, res.nees, len(NAMES), tmp_path / "nees.png", "NEES")
    assert path.stat().st_size > 5_000
    runs = np.vstack([res.nees, res.nees * 1.1])
    assert nees_figure(res.t, runs, len(NAMES), tmp_path / "mc.png", "NEES").exists()


def test_the_estimate_figure_draws_the_altitude_and_degrees(tmp_path, monkeypatch):
    drawn = {}
    monkeypatch.setattr(
        "airship_casadi.plotting.estimation.save", lambda fig, path: drawn.setdefault("f", fig)
    )
    res = _result()
    truth = Trajectory(res.t, {n: res.mean[:, i] for i, n in enumerate(NAMES)})
    estimate_figure(res, truth, tmp_path / "x.png", "t", channels=("altitude", "theta"))
    ax_alt, ax_theta = drawn["f"].axes
    assert ax_alt.get_ylabel() == "altitude [m]" and ax_theta.get_ylabel() == "theta [deg]"
    est_line = ax_alt.get_lines()[0].get_ydata()
    assert np.allclose(est_line, 20 + res.t)  # -z
    assert np.allclose(ax_theta.get_lines()[0].get_ydata(), np.degrees(0.1))
