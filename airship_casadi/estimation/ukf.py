"""Unscented Kalman filter on the one CasADi model: sigma points through the model's RK4 step.

Scaled unscented transform with ``alpha = 1``, ``beta = 2``, ``kappa = 0`` (``2n + 1`` points at
``mean ± sqrt(n) · columns of chol(P)``, all mean weights ``1 / 2n`` but the centre's 0, its
covariance weight 2). Predict: every point through the model's step
(:meth:`~airship_casadi.estimation.filter_model.FilterModel.step_function`, mapped over the
points in one call), ``P⁻ = Σ Wc (χ − x⁻)(χ − x⁻)ᵀ + Q`` (with wind states ``Q`` is
evaluated at the mean: the wind's noise through the step,
:meth:`~airship_casadi.estimation.filter_model.FilterModel.process_covariance_expression`).
Update: fresh points from ``(x⁻, P⁻)`` through the sensors' expressions (a fix of the step's
start, :meth:`~airship_casadi.estimation.filter_model.FilterModel.delayed`: from the step's
start ``(x, P)``, before the predict), angles' residuals
wrapped, ``K = C S⁻¹``, ``P = P⁻ − K S Kᵀ`` symmetrised; the run stops, labelled partial,
when it is not positive definite (:func:`~airship_casadi.estimation.filter_model.run_steps`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..codegen import compiled
from ..errors import InputError
from ..settings import CodegenLike, CodegenOptions
from .filter_model import FilterModel, FilterResult, NumericFunction, run_steps
from .sensors import Measurements, wrap_angle

__all__ = ["UKF"]


class UKF:
    """Discrete unscented Kalman filter at the sensors' rate.

    Parameters
    ----------
    fm : FilterModel
        The augmented model.
    dt : float, optional
        The step (s); default the suite's.
    wind : array_like, optional
        The wind input the filter assumes (default calm).
    codegen : CodegenOptions, bool or "auto"
        Compile the mapped step and measurement Functions to C.
    """

    def __init__(
        self, fm: FilterModel, dt: float | None = None, wind=None, codegen: CodegenLike = False
    ):
        self.fm = fm
        self.dt = fm.suite.dt if dt is None else float(dt)
        lay = fm.model.layout
        self.wind = lay.wind.zeros() if wind is None else lay.wind.check(wind)
        self.codegen = CodegenOptions.of(codegen)
        n = fm.n
        self.points = 2 * n + 1
        self.spread = np.sqrt(n)
        self.wm = np.r_[0.0, np.full(2 * n, 1.0 / (2 * n))]
        self.wc = self.wm.copy()
        self.wc[0] = 2.0
        self.Q = fm.process_covariance(self.dt)
        self._step = NumericFunction(
            compiled(_over_points(fm.step_function(self.dt), self.points), self.codegen)
        )
        self._h: dict[tuple[tuple[str, ...], bool], NumericFunction] = {}
        self._Q = None
        self._r: dict[tuple[tuple[str, ...], bool], NumericFunction] = {}
        if fm.wind_states is not None:  # the wind's noise through the step, at the mean
            q = fm.process_covariance_function(self.dt)
            self._Q = NumericFunction(compiled(q, self.codegen))

    def _sigma(self, mean: np.ndarray, cov: np.ndarray) -> np.ndarray:
        L = np.linalg.cholesky(cov) * self.spread
        return np.column_stack([mean, mean[:, None] + L, mean[:, None] - L])

    def _measurement(self, kinds: Sequence[str], compensate: bool = True) -> NumericFunction:
        key = (tuple(kinds), compensate)
        if key not in self._h:
            h = _over_points(self.fm.measurement_function(kinds, compensate), self.points)
            self._h[key] = NumericFunction(compiled(h, self.codegen))
        return self._h[key]

    def _variance(self, kinds: tuple[str, ...], x, u, compensate: bool = True) -> np.ndarray:
        """The measurement-noise variances at ``x`` (state dependent with wind states)."""
        if self.fm.wind_states is None:
            return self.fm.measurement_variance(kinds)
        key = (tuple(kinds), compensate)
        if key not in self._r:
            fn = self.fm.measurement_variance_function(kinds, self.dt, compensate)
            self._r[key] = NumericFunction(compiled(fn, self.codegen))
        return self._r[key](x, u, self.wind)[0].copy()

    def step(self, mean, cov, u, kinds: Sequence[str], y) -> tuple[np.ndarray, np.ndarray, float]:
        """One predict from ``mean`` and ``cov`` (controls ``u`` over the step) and update
        (sensors ``kinds``, samples ``y``); returns ``(mean, covariance, NIS)``. The fixes of
        the step's start
        (:meth:`~airship_casadi.estimation.filter_model.FilterModel.delayed`) update ``mean``
        and ``cov`` before the predict."""
        n, fm = self.fm.n, self.fm
        kinds = tuple(kinds)
        y = np.asarray(y, dtype=float)
        delayed = fm.delayed(kinds, self.dt)
        nis = 0.0 if kinds else float("nan")
        if delayed:
            ends = np.cumsum([0] + [len(fm.suite[k].channels) for k in kinds])
            rows = {k: range(a, b) for k, a, b in zip(kinds, ends[:-1], ends[1:], strict=True)}
            first = np.concatenate([np.asarray(rows[k]) for k in delayed])
            mean, cov, nis = self._update(mean, cov, u, delayed, y[first], False)
            kinds = tuple(k for k in kinds if k not in delayed)
            y = np.delete(y, first)
        chi = self._step(self._sigma(mean, cov), u, self.wind)[0].reshape(n, -1, order="F")
        x_pred = chi @ self.wm
        d = chi - x_pred[:, None]
        Q = self.Q if self._Q is None else self._Q(mean, u, self.wind)[0].reshape(n, n)
        P_pred = (d * self.wc) @ d.T + Q
        P_pred = 0.5 * (P_pred + P_pred.T)
        if not kinds:
            return x_pred, P_pred, nis
        x, P, nis_now = self._update(x_pred, P_pred, u, kinds, y, True)
        return x, P, nis + nis_now

    def _update(self, x_pred, P_pred, u, kinds, y, compensate):
        """The unscented update of ``(x_pred, P_pred)`` with the sensors ``kinds``, samples
        ``y`` (``compensate``: :meth:`FilterModel.measurement_expression`)."""
        chi = self._sigma(x_pred, P_pred)
        Y = self._measurement(kinds, compensate)(chi, u, self.wind)[0]
        Y = Y.reshape(-1, self.points, order="F")
        angle = self.fm.angle_mask(kinds)
        y_pred = Y @ self.wm
        dy = Y - y_pred[:, None]
        dy[angle] = wrap_angle(dy[angle])
        dx = chi - x_pred[:, None]
        S = (dy * self.wc) @ dy.T + np.diag(self._variance(kinds, x_pred, u, compensate))
        C = (dx * self.wc) @ dy.T
        nu = np.asarray(y, dtype=float) - y_pred
        nu[angle] = wrap_angle(nu[angle])
        K = np.linalg.solve(S, C.T).T
        return x_pred + K @ nu, P_pred - K @ S @ K.T, float(nu @ np.linalg.solve(S, nu))

    def run(self, meas: Measurements, mean0, cov0) -> FilterResult:
        """Filter ``meas`` from the prior mean ``mean0`` and covariance ``cov0``; returns a
        :class:`~airship_casadi.estimation.filter_model.FilterResult`."""
        if abs(meas.dt - self.dt) > 1e-9 * self.dt:
            raise InputError(f"measurements: step {meas.dt:g} s, the filter's is {self.dt:g} s")

        def step(k, mean, cov, kinds, y):
            try:
                return self.step(mean, cov, meas.controls[k - 1], kinds, y)
            except np.linalg.LinAlgError:
                return mean, np.full_like(cov, np.nan), float("nan")

        return run_steps(self.fm, meas, mean0, cov0, step, "ukf")


def _over_points(fn, points: int):
    """``fn(x, u, wind)`` mapped over ``points`` columns of ``x``, ``u`` and ``wind`` shared."""
    return fn.map(f"{fn.name()}_points", "serial", points, [1, 2], [])
