"""Extended Kalman filter on the one CasADi model: one compiled-able Function per step.

Each step (filter period ``dt``, the IMU's) is a single CasADi SX Function of
``(xa, P, u, wind, y)``, predict and update together:

* predict: ``x⁻ = F(x)`` (RK4 on the model,
  :class:`~airship_casadi.estimation.filter_model.FilterModel`),
  ``P⁻ = Φ P Φᵀ + Q`` with ``Φ = ∂F/∂x`` the exact discrete Jacobian of the RK4 step (not
  finite differences): the same RK4 run on the variational equations ``J̇ = (∂f/∂x) J``
  alongside the state, which is the derivative of the RK4 step in about two thirds of the
  operations of AD through it;
* update with the sensors that gave a sample, one channel at a time (``R`` is diagonal), ``h``
  and ``H = ∂h/∂x`` (AD) linearised once at ``x⁻``: ``ν = y_c − h_c − H_c (x − x⁻)`` (angles
  wrapped), ``b = P H_cᵀ``, ``s = H_c b + r_c``, ``x += b ν / s``, ``P −= b bᵀ / s`` — the batch
  update ``K = P⁻Hᵀ S⁻¹`` without an inverse; for a scalar channel with this gain the Joseph
  form ``(I − k h) P (I − k h)ᵀ + k r kᵀ`` is exactly ``P − b bᵀ / s``. The NIS
  ``νᵀ S⁻¹ ν`` is the sum of the channels' ``ν² / s``;
* a fix of the step's start
  (:meth:`~airship_casadi.estimation.filter_model.FilterModel.delayed`: with wind states, a
  GNSS whose latency is the step) is updated the same way at the step's start, before the
  predict, its output uncompensated: the delayed-state update with the delayed state still at
  hand, so its error is independent of the step's process noise.

``P`` is symmetric: only its lower triangle is read and only lower triangles are formed (the
SX Function keeps just the operations its outputs need). One Function per set of sensors present
(IMU alone, IMU + GNSS, …), built on first use and, with ``codegen``, compiled to C
(:func:`airship_casadi.codegen.compiled`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import casadi as ca
import numpy as np

from ..codegen import compiled
from ..settings import CodegenLike, CodegenOptions, rk4_step
from .filter_model import FilterModel, FilterResult, NumericFunction, run_steps
from .sensors import Measurements

__all__ = ["EKF"]


class EKF:
    """Discrete extended Kalman filter at the sensors' rate.

    Parameters
    ----------
    fm : FilterModel
        The augmented model.
    dt : float, optional
        The step (s); default the suite's (the IMU's period).
    wind : array_like, optional
        The wind input the filter assumes (``model.layout.wind``; default calm).
    codegen : CodegenOptions, bool or "auto"
        Compile the step Functions to C.

    Examples
    --------
    >>> import numpy as np
    >>> from airship_casadi import AirshipModel, AirshipParams, simulate
    >>> from airship_casadi.estimation import FilterModel, SensorSuite
    >>> model = AirshipModel(AirshipParams.as500())
    >>> truth = simulate(
    ...     model,
    ...     model.hover_state(20.0),
    ...     np.arange(0, 20.05, 0.1),
    ...     controls={"T_main": 20.0},
    ...     integrator={"method": "rk4"},
    ... )
    >>> fm = FilterModel(model, SensorSuite.default())
    >>> meas = fm.suite.measure(model, truth, seed=1)
    >>> guess = model.hover_state(20.0, fuel=[1.5])
    >>> res = EKF(fm).run(meas, *fm.prior(guess, fuel_std=0.5))
    >>> bool(res.sigma("m_fuel_1")[-1] < 0.5), res.partial
    (True, False)
    """

    def __init__(
        self, fm: FilterModel, dt: float | None = None, wind=None, codegen: CodegenLike = False
    ):
        self.fm = fm
        self.dt = fm.suite.dt if dt is None else float(dt)
        model = fm.model
        self.wind = model.layout.wind.zeros() if wind is None else model.layout.wind.check(wind)
        self.codegen = CodegenOptions.of(codegen)
        self.Q = fm.process_covariance(self.dt)
        self._steps: dict[tuple[str, ...], ca.Function] = {}
        self._buffers: dict[tuple[str, ...], NumericFunction] = {}
        self._windows: dict[int, NumericFunction] = {}

    def step_function(self, kinds: Sequence[str]) -> ca.Function:
        """``ekf_step(xa, P, u, wind, y) -> (xa, P, nis)`` with the sensors ``kinds`` (in the
        suite's order; ``()``: predict only)."""
        kinds = tuple(kinds)
        if kinds not in self._steps:
            self._steps[kinds] = compiled(self._build(kinds), self.codegen)
        return self._steps[kinds]

    def masked_step_function(self) -> ca.Function:
        """``ekf_masked_step(xa, P, u, wind, y, present) -> (xa, P, nis)``: every sensor of the
        suite, channel ``c``'s update applied with weight ``present[c]`` — 1 where its sensor gave
        a sample, 0 where not (``y[c]`` then any finite number). With 0 or 1 the result is
        :meth:`step_function`'s for the sensors present, to rounding: a skipped update is
        multiplied by 0, a kept one by 1 (the expressions differ only in where exact zeros are
        added)."""
        if _MASKED not in self._steps:
            self._steps[_MASKED] = compiled(self._build(self.fm.suite.kinds, True), self.codegen)
        return self._steps[_MASKED]

    def _build(self, kinds: tuple[str, ...], masked: bool = False) -> ca.Function:
        fm, n = self.fm, self.fm.n
        xa, u, wind = fm.symbols()
        P = ca.SX.sym("P", n, n)
        rows, m = {}, 0  # each sensor's rows of y
        for kind in kinds:
            size = len(fm.suite[kind].channels)
            rows[kind], m = list(range(m, m + size)), m + size
        y = ca.SX.sym("y", m)
        present = ca.SX.sym("present", m) if masked else None
        delayed = fm.delayed(kinds, self.dt)
        x_start, P_start, nis = xa, P, ca.SX(0.0) if m else ca.SX(np.nan)
        if delayed:  # fixes of the step's start: updated there, before the predict
            x_start, P_start, nis = self._update(
                xa, _symmetric(P), delayed, rows, y, present, u, wind, nis, False
            )
        x_pred, Phi = _step_and_jacobian(fm, x_start, u, wind, self.dt)
        # P is symmetric: only its lower triangle is read, and only lower triangles are formed
        # (an SX Function holds just the operations its outputs need)
        Q = ca.DM(self.Q)
        if fm.wind_states is not None:  # the wind's noise through the step: depends on xa
            Q = fm.process_covariance_function(self.dt)(x_start, u, wind)
        P_pred = _symmetric(Phi @ _symmetric(P_start) @ Phi.T + Q)
        now = tuple(k for k in kinds if k not in delayed)
        x_next, P_next, nis = self._update(
            x_pred, P_pred, now, rows, y, present, u, wind, nis, True
        )
        ins, names = [xa, P, u, wind, y], ["xa", "P", "u", "wind", "y"]
        if masked:
            ins, names = [*ins, present], [*names, "present"]
        return ca.Function(
            "ekf_masked_step" if masked else "ekf_step",
            ins,
            [x_next, ca.densify(P_next), nis],
            names,
            ["xa_next", "P_next", "nis"],
        )

    def _update(self, x_lin, P, kinds, rows, y, present, u, wind, nis, compensate):
        """The sequential scalar update of ``(x_lin, P)`` (SX) with the sensors ``kinds``
        (their samples at ``rows`` of ``y``; ``present``: the masked step's weights or
        ``None``), ``h`` and ``H`` linearised once at ``x_lin``; ``compensate``: latency
        compensated outputs (:meth:`FilterModel.measurement_expression`). Returns the
        updated mean, covariance and ``nis`` plus the channels' NIS."""
        fm, n = self.fm, self.fm.n
        if not kinds:
            return x_lin, P, nis
        # h and H at x_lin: a fresh symbol's expression called there
        xp = ca.SX.sym("xp", n)
        hp = fm.measurement_expression(kinds, xp, u, wind, compensate=compensate)
        h, H = ca.Function("h", [xp, u, wind], [hp, ca.jacobian(hp, xp)])(x_lin, u, wind)
        r = fm.measurement_variance(kinds)
        if fm.wind_states is not None:  # the IMU reads the wind's rate: r depends on x_lin
            r_fn = fm.measurement_variance_function(kinds, self.dt, compensate)
            r = r_fn(x_lin, u, wind)
        angle = fm.angle_mask(kinds)
        idx = [i for k in kinds for i in rows[k]]
        dx = ca.SX(n, 1)
        for c, i in enumerate(idx):  # one scalar update per channel (R is diagonal)
            hc = H[c, :]
            b = P @ hc.T
            s = hc @ b + r[c]
            nu = y[i] - h[c] - hc @ dx
            if angle[c]:
                nu = ca.atan2(ca.sin(nu), ca.cos(nu))
            nis_c = nu * nu / s
            if present is not None:  # weight 0 or 1 on b: the gain and the drop of P vanish
                nis_c = nis_c * present[i]
                b_w = b * present[i]
            else:
                b_w = b
            dx = dx + b_w * (nu / s)
            nis = nis + nis_c
            P = _symmetric(P - b_w @ (b.T / s))
        return x_lin + dx, P, nis

    def step(self, mean, cov, u, kinds: Sequence[str], y) -> tuple[np.ndarray, np.ndarray, float]:
        """One predict from ``mean`` and ``cov`` (controls ``u``) and update (sensors
        ``kinds``, samples ``y``):
        ``(mean, covariance, NIS)`` as new arrays. One call of the step's Function through its
        pre-allocated buffers (the inputs copied in, no ``casadi.DM`` and no reordering copy of
        the covariance); the checks of a run (positive definite, finite, the NEES's divergence
        stop) are its caller's (:func:`~.filter_model.run_steps`,
        :class:`~.online.OnlineEstimator`)."""
        kinds = tuple(kinds)
        buf = self._buffers.get(kinds)
        if buf is None:
            buf = self._buffers[kinds] = _StepBuffer(self.step_function(kinds), self.fm.n)
        return buf(mean, cov, u, self.wind, y)

    def steps(self, mean, cov, controls, y, present) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``k`` steps in one call (:meth:`masked_step_function` accumulated over the steps,
        ``mapaccum``): from ``mean`` and ``cov``, step ``j`` with the controls ``controls[j]``
        (``(k, nu)``), the samples ``y[j]`` of every channel of the suite (``(k, m)``; any finite
        number where absent) and ``present[j]`` (``(k, m)``, 1 where the channel gave a sample,
        0 where not). Returns the means ``(k, n)``, the covariances ``(k, n, n)`` and the NIS
        ``(k,)`` (0 for a step without samples) after each step: :meth:`step`'s, step by step,
        to rounding (1e-13 relative, ``tests/estimation/test_filter_steps.py``)."""
        controls = np.atleast_2d(np.asarray(controls, dtype=float))
        k, n = controls.shape[0], self.fm.n
        if k not in self._windows:
            acc = self.masked_step_function().mapaccum("ekf_window", k, 2)
            self._windows[k] = NumericFunction(acc)
        x, P, nis = self._windows[k](
            mean, cov, controls.T, np.tile(self.wind, (k, 1)).T, np.asarray(y).T, present.T
        )
        means = x.reshape(k, n)
        covs = P.reshape(k, n, n).transpose(0, 2, 1)  # each column-major block
        return means.copy(), covs.copy(), nis.copy()

    def run(self, meas: Measurements, mean0, cov0) -> FilterResult:
        """Filter ``meas`` from the prior mean ``mean0`` and covariance ``cov0`` at ``meas.t[0]``
        (:meth:`FilterModel.prior` builds one); returns a :class:`FilterResult` (partial if the
        covariance stopped being positive definite)."""
        fm = self.fm
        if abs(meas.dt - self.dt) > 1e-9 * self.dt:
            from ..errors import InputError

            raise InputError(f"measurements: step {meas.dt:g} s, the filter's is {self.dt:g} s")

        def step(k, mean, cov, kinds, y):
            return self.step(mean, cov, meas.controls[k - 1], kinds, y)

        return run_steps(fm, meas, mean0, cov0, step, "ekf")


def _step_and_jacobian(fm: FilterModel, xa, u, wind, dt: float):
    """The filter model's step ``x⁻ = F(xa)`` over ``dt`` and its exact Jacobian
    ``Φ = ∂F/∂xa``: the package's RK4 (:func:`~airship_casadi.settings.rk4_step`, the filter
    model's sub-steps) on the moving states — the model's, its parameters and, where the filter
    has them, the wind states (their rate ``−w/τ`` fed to the model as the wind input) —
    together with their variational equations ``d/dt [z, J] = [f(z), (∂f/∂z) J]``, ``J(0) = I``:
    the same stages as :meth:`FilterModel.step_expression`, and the derivative of that step to
    rounding, in about two thirds of the operations of AD through it. The biases are held:
    their block of ``Φ`` is the identity."""
    nx, n_p = fm.model.nx, len(fm.parameters)
    wind_rows = range(fm.wind_slice.start, fm.wind_slice.stop) if fm.wind_states else range(0)
    moving = [*range(nx), *range(fm.parameter_slice.start, fm.parameter_slice.stop), *wind_rows]
    z = ca.SX.sym("z", len(moving))
    xs, p, w = z[:nx], z[nx : nx + n_p], z[nx + n_p :]
    if fm.wind_states is None:
        w_in, rate = wind, ca.SX(0, 1)
    else:
        rate = -ca.DM(fm.wind_states.decay) * w
        w_in = fm._wind_input(wind, w, rate)
    fz = ca.vertcat(fm.model.f(*fm._args(xs, u, w_in, p)), ca.SX(n_p, 1), rate)
    f_and_a = ca.Function("f_and_a", [z, u, wind], [fz, ca.jacobian(fz, z)])

    def rhs(zj, _s):
        f, a = f_and_a(zj[:, 0], u, wind)
        return ca.horzcat(f, a @ zj[:, 1:])

    n_sub = max(1, math.ceil(dt / fm.integrator.rk4_max_step - 1e-9))
    zj = ca.horzcat(xa[moving], ca.SX.eye(len(moving)))
    for _ in range(n_sub):
        zj = rk4_step(rhs, zj, dt / n_sub)
    x_next, Phi = ca.SX(xa), ca.SX.eye(fm.n)
    x_next[moving] = zj[:, 0]
    Phi[moving, moving] = zj[:, 1:]
    return x_next, Phi


class _StepBuffer:
    """``ekf_step`` evaluated on NumPy arrays through its buffer: the inputs copied into
    pre-allocated arrays (the covariance straight into a column-major view of its input, as
    :class:`~.filter_model.NumericFunction` would after a reordering copy), the outputs copied
    out of others."""

    def __init__(self, fn: ca.Function, n: int):
        self._fn = NumericFunction(fn)
        self._x, self._P, self._u, self._w, self._y = self._fn._ins
        self._P_in = self._P.reshape(n, n, order="F")  # a view: column-major, as CasADi reads
        self._x_out, P_out, self._nis = self._fn._outs
        self._P_out = P_out.reshape(n, n, order="F")

    def __call__(self, mean, cov, u, wind, y) -> tuple[np.ndarray, np.ndarray, float]:
        self._x[:] = mean
        self._P_in[:] = cov
        self._u[:] = u
        self._w[:] = wind
        self._y[:] = y
        self._fn._evaluate()
        return self._x_out.copy(), self._P_out.copy(), float(self._nis[0])


_MASKED = ("<masked>",)  # the key of the masked step among the per-sensor-set steps


def _symmetric(M):
    """The symmetric matrix of ``M``'s lower triangle (its upper one is never evaluated)."""
    return ca.tril2symm(ca.tril(M))
