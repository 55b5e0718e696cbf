"""The sensors and the estimators sample by sample, as a flight computer runs them.

A closed loop integrates its plant one controller sample at a time, so the measurements cannot
be drawn from the whole flight at once (:meth:`~.sensors.SensorSuite.measure`) and the filter
cannot run over a finished log (``EKF.run`` …). Here:

* :class:`SensorStream` reads the suite's sensors along the flight as it is given, piece by
  piece (dense states every ``step`` seconds): the same sensor expressions, noise, biases (drawn
  at take-off, walking every IMU period), quantisation, angle wrapping and GNSS latency as
  :meth:`~.sensors.SensorSuite.measure` (the fix at ``t`` is the flight at ``t − latency``,
  interpolated, none before the start). One ``numpy.random.Generator(seed)`` draws everything:
  a seed gives the same stream every time (not the batch's numbers: the draws come in
  another order).
* :class:`OnlineEstimator` steps an :class:`~.ekf.EKF`, :class:`~.ukf.UKF` or :class:`~.mhe.MHE`
  one IMU period at a time through their public steps (``step``, ``MHE.solve``) and records
  every estimate, its standard deviations, the NIS and, given the truth, the NEES — a
  :class:`~.filter_model.FilterResult`. As in a batch run, a covariance that is not positive
  definite, a non-finite estimate, or a NEES beyond the ``1 − 1e-9`` quantile of ``χ²(n)`` for
  :data:`~.filter_model.DIVERGED_STEPS` steps in a row stops it (``stopped``, the reason in
  ``message``): its user must stop too and label the result partial. The MHE's NEES is
  recorded but does not stop it: its covariance is optimistic by construction (the window's
  data reused in the next prior, ``docs/estimation.md``), its estimates are what is checked;
  a failed solve or a covariance that is not positive definite stops it. The MHE solves a window at
  each of its nodes once the first window is full; between the nodes (and before) its estimate
  is the last one carried forward by the filter model's step, its covariance grown by the
  process noise.
"""

from __future__ import annotations

import math

import numpy as np

from ..codegen import compiled
from ..errors import InputError, SolverError
from ..model import AirshipModel
from ..settings import CodegenLike, CodegenOptions
from ..trajectory import Trajectory
from .ekf import EKF
from .filter_model import (
    DIVERGED_STEPS,
    FilterModel,
    FilterResult,
    NumericFunction,
    _nees_limit,
    _problem,
)
from .mhe import MHE
from .sensors import Measurements, SensorSuite
from .ukf import UKF

__all__ = ["SensorStream", "OnlineEstimator", "filter_name"]


def filter_name(estimator) -> str:
    """``"ekf"``, ``"ukf"`` or ``"mhe"`` for an estimator of this package (:class:`InputError`
    for anything else)."""
    for cls, name in ((EKF, "ekf"), (UKF, "ukf"), (MHE, "mhe")):
        if isinstance(estimator, cls):
            return name
    raise InputError(f"estimator must be an EKF, UKF or MHE, got {type(estimator).__name__}")


class SensorStream:
    """The sensors of ``suite`` read along a flight of ``model`` given piece by piece.

    Parameters
    ----------
    suite : SensorSuite
        The sensors.
    model : AirshipModel
        The airship flown (numeric).
    step : float
        Spacing of the dense states of every piece (s): the IMU's period must be a whole number
        of it and no sensor faster than ``1 / step`` (one-line :class:`InputError` naming the
        sensor's rate otherwise, :meth:`~.sensors.SensorSuite.check_step`).
    seed : int or sequence of int
        Seed of the noise and the biases.
    codegen : CodegenOptions, bool or "auto"
        Compile the sensors' Functions to C (they are evaluated on all of a piece's samples at
        once, through their buffers, either way).

    Examples
    --------
    >>> import numpy as np
    >>> from airship_casadi import AirshipModel, AirshipParams, simulate
    >>> model = AirshipModel(AirshipParams.as500())
    >>> stream = SensorStream(SensorSuite.default(), model, step=0.1, seed=0)
    >>> piece = simulate(model, model.hover_state(20.0), np.linspace(0, 1, 11))
    >>> meas = stream.read(piece)
    >>> meas.t.size, int(np.isfinite(meas.values["gnss"][:, 0]).sum())  # 0.1 s latency: none at 0
    (11, 5)
    """

    def __init__(
        self,
        suite: SensorSuite,
        model: AirshipModel,
        step: float,
        seed=0,
        codegen: CodegenLike = False,
    ):
        suite.check_step(float(step))
        self.suite, self.model = suite, model
        self.stride = round(suite.dt / step)
        self.rng = np.random.default_rng(seed)
        lay = model.layout
        self._names = (lay.state.names, lay.control.names, lay.wind.names)
        self._every = {s.kind: suite.every(s) for s in suite.sensors}
        options = CodegenOptions.of(codegen)
        self._h = {s.kind: compiled(suite.function(model, s), options) for s in suite.sensors}
        self._mapped: dict[tuple[str, int], NumericFunction] = {}
        self._bias = {
            s.kind: s.bias_std * self.rng.standard_normal(len(s.bias_names)) for s in suite.sensors
        }
        self._steps = 0  # IMU steps read so far (the next row's index, after the first piece)
        self._previous: tuple | None = None  # (t, states, controls, winds) of the last piece

    @property
    def dt(self) -> float:
        """The IMU's period (s): the grid of the readings."""
        return self.suite.dt

    def read(self, piece: Trajectory) -> Measurements:
        """The readings along ``piece`` (states, controls and wind channels every ``step``
        seconds, from the end of the previous piece; the first piece from the flight's start).

        Returns
        -------
        Measurements
            On the piece's IMU times, its first time included (already read with the previous
            piece: ``NaN`` there but at the flight's start); ``controls[j]`` is held over
            ``(t[j], t[j+1])``; ``biases`` the true biases at those times.
        """
        names_x, names_u, names_w = self._names
        t_all = np.asarray(piece.t, dtype=float)
        states, controls = piece.matrix(names_x), piece.matrix(names_u)
        winds = (
            piece.matrix(names_w)
            if all(n in piece for n in names_w)
            else np.zeros((t_all.size, len(names_w)))
        )
        first = self._previous is None
        t = t_all[:: self.stride]
        rows = np.arange(t.size)
        index = self._steps - (0 if first else 1) + rows  # global IMU step of each row
        fresh = rows if first else rows[1:]
        prev = self._previous
        dense = (
            (t_all, states, controls, winds)
            if prev is None
            else tuple(
                np.concatenate([a[:-1], b]) for a, b in zip(prev, (t_all, states, controls, winds))
            )
        )
        values, biases = {}, {}
        dt = self.dt
        for s in self.suite.sensors:
            n_b = len(s.bias_names)
            bias = np.tile(self._bias[s.kind], (t.size, 1))
            if n_b and fresh.size:
                walk = s.bias_walk * math.sqrt(dt) * self.rng.standard_normal((fresh.size, n_b))
                if first:  # the first row is the take-off bias itself
                    walk[0] = 0.0
                bias[fresh] = self._bias[s.kind] + np.cumsum(walk, axis=0)
                self._bias[s.kind] = bias[-1].copy()
            out = np.full((t.size, len(s.channels)), np.nan)
            take = fresh[index[fresh] % self._every[s.kind] == 0]
            t_s = t[take] - s.latency
            keep = t_s >= dense[0][0] - 1e-12
            if not first and not keep.all():
                raise InputError(
                    f"sensors.{s.kind}.latency = {s.latency:g} s is longer than a piece of the "
                    f"flight ({t_all[-1] - t_all[0]:g} s)"
                )
            take, t_s = take[keep], t_s[keep]
            if take.size:
                ts_all = dense[0]
                held = np.searchsorted(ts_all, t_s + 1e-9 * dt, side="right") - 1
                ctl = dense[2][np.minimum(held, ts_all.size - 2)]
                x_s = _interp(t_s, ts_all, dense[1])
                w_s = _interp(t_s, ts_all, dense[3])
                (clean,) = self._along(s.kind, take.size)(x_s.T, ctl.T, w_s.T, bias[take].T)
                out[take] = s.add_noise(clean.reshape(take.size, -1), self.rng)
            values[s.kind] = out
            biases[s.kind] = bias
        self._steps = int(index[-1]) + 1
        self._previous = (t_all, states, controls, winds)
        return Measurements(t, values, controls[:: self.stride], biases, piece, None)

    def _along(self, kind: str, size: int) -> NumericFunction:
        """The sensor's Function mapped over ``size`` samples (built once per size)."""
        key = (kind, size)
        if key not in self._mapped:
            self._mapped[key] = NumericFunction(self._h[kind].map(size))
        return self._mapped[key]


def _good_steps(means: np.ndarray, covs: np.ndarray) -> int:
    """The number of leading steps whose estimate and covariance pass :func:`_problem`
    (finite, positive definite), with one batched Cholesky factorisation when all do."""
    finite = np.isfinite(means).all(axis=1) & np.isfinite(covs).all(axis=(1, 2))
    ok = int(np.argmin(finite)) if not finite.all() else finite.size
    try:
        np.linalg.cholesky(covs[:ok])
    except np.linalg.LinAlgError:
        ok = next(j for j in range(ok) if _problem(means[j], covs[j]))
    return ok


def _interp(t_s: np.ndarray, t_all: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``rows`` (one per time of ``t_all``, increasing) linearly interpolated at ``t_s`` (inside
    ``t_all``; outside, the end's row), every column at once: ``numpy.interp``'s formula, its
    value at a node exact."""
    node = np.clip(np.searchsorted(t_all, t_s, side="right") - 1, 0, t_all.size - 1)
    if np.all(t_s == t_all[node]):  # every time a node's (the sensors without latency)
        return rows[node]
    j = np.minimum(node, t_all.size - 2)
    at = t_s == t_all[j]
    slope = (rows[j + 1] - rows[j]) / (t_all[j + 1] - t_all[j])[:, None]
    out = slope * (t_s - t_all[j])[:, None] + rows[j]
    out[at] = rows[j[at]]
    out[t_s <= t_all[0]] = rows[0]
    out[t_s >= t_all[-1]] = rows[-1]
    return out


class OnlineEstimator:
    """An EKF, UKF or MHE stepped one IMU period at a time (see the module docstring).

    Parameters
    ----------
    estimator : EKF, UKF or MHE
        The filter, on its :class:`~.filter_model.FilterModel` (its ``fm``).
    mean0, cov0 : array_like
        The estimate at the start and its covariance (``fm.n``; positive definite).
    t0 : float
        The start's time (s).
    batched : bool
        An EKF steps over all the rows given to :meth:`advance` in one call
        (:meth:`~airship_casadi.estimation.ekf.EKF.steps`), the checks and records vectorised;
        ``False``: one :meth:`~airship_casadi.estimation.ekf.EKF.step` per row (the same numbers
        to rounding). A UKF and an MHE always step row by row.
    """

    def __init__(self, estimator, mean0, cov0, t0: float = 0.0, batched: bool = True):
        self.name = filter_name(estimator)
        self.estimator = estimator
        self.fm: FilterModel = estimator.fm
        fm = self.fm
        mean = np.asarray(mean0, dtype=float).copy()
        cov = np.asarray(cov0, dtype=float).copy()
        if mean.shape != (fm.n,) or cov.shape != (fm.n, fm.n):
            raise InputError(
                f"prior: mean must have {fm.n} entries and covariance be {fm.n}x{fm.n}"
            )
        if _problem(mean, cov):
            raise InputError("prior covariance must be finite, symmetric and positive definite")
        self.mean, self.cov = mean, cov
        self.stopped, self.message = False, ""
        self._limit = _nees_limit(fm.n)
        self._beyond = 0
        self._rows: list[tuple] = []  # chunks of records: (t, mean, std, nis, dof, nees) arrays
        self.batched = bool(batched) and self.name == "ekf"
        self._kinds = fm.suite.kinds
        self._step_index = 0
        self._t = float(t0)
        if self.name == "mhe":
            mhe: MHE = estimator
            self._predict = fm.step_function(fm.suite.dt)
            self._Q = fm.process_covariance(fm.suite.dt)
            self._prior = (mean.copy(), cov.copy())
            self._Y: list[np.ndarray] = []
            self._U: list[np.ndarray] = []
            mhe._warm = None  # a new run: no warm start from an earlier one
        self._record(np.nan, 0, None)

    # ------------------------------------------------------------------ records
    def _record(self, nis: float, dof: int, truth) -> None:
        nees = np.nan
        if truth is not None and (self.name != "mhe" or dof < 0):
            err = self.mean - truth
            nees = float(err @ np.linalg.solve(self.cov, err))
            self._beyond = self._beyond + 1 if nees > self._limit else 0
            if self._beyond >= DIVERGED_STEPS and self.name != "mhe":
                self._stop_diverged()
        self._rows.append(
            (
                np.array([self._t]),
                self.mean[None, :].copy(),
                np.sqrt(np.diag(self.cov))[None, :],
                np.array([nis], dtype=float),
                np.array([abs(dof)]),
                np.array([nees]),
            )
        )

    def _stop_diverged(self) -> None:
        self._stop(
            f"diverged, NEES above {self._limit:.0f} (chi-square {self.fm.n} dof, "
            f"1 - 1e-9) for {DIVERGED_STEPS} steps up to t = {self._t:g} s; stopped"
        )

    def _stop(self, why: str) -> None:
        self.stopped = True
        self.message = f"{self.name}: {why} (partial)"

    @property
    def variance(self) -> np.ndarray:
        """The diagonal of the current covariance (state units squared)."""
        return np.diag(self.cov).copy()

    # ------------------------------------------------------------------ stepping
    def advance(self, meas: Measurements, truth: np.ndarray | None = None) -> bool:
        """Step through the rows of ``meas`` after its first (its first time is the current
        one); ``truth``: the true augmented state on ``meas.t`` (``(len(t), n)``) for the NEES.
        Returns ``False`` once the estimator has stopped (then :attr:`message` says why)."""
        if self.stopped:
            return False
        if abs(meas.t[0] - self._t) > 1e-9 * max(1.0, abs(self._t)):
            raise InputError(
                f"measurements start at t = {meas.t[0]:g} s, the estimate is at {self._t:g} s"
            )
        if self.name == "mhe" and not self._Y:  # the start's node
            self._Y.append(np.concatenate([meas.values[k][0] for k in self.estimator.kinds]))
        present = {q: np.all(np.isfinite(meas.values[q]), axis=1) for q in self._kinds}
        if self.batched:
            return self._advance_batched(meas, present, truth)
        for j in range(1, meas.t.size):
            kinds = tuple(q for q in self._kinds if present[q][j])
            y = np.concatenate([meas.values[q][j] for q in kinds]) if kinds else np.zeros(0)
            u = meas.controls[j - 1]
            self._t = float(meas.t[j])
            if self.name == "mhe":
                nis, dof = self._mhe_step(meas, j, u)
            else:
                nis, dof = self._filter_step(u, kinds, y)
            if self.stopped:
                return False
            problem = _problem(self.mean, self.cov)
            if problem:
                self._stop(f"{problem} at t = {self._t:g} s; the run stops there")
                return False
            self._record(nis, dof, None if truth is None else truth[j])
            if self.stopped:
                return False
        return True

    def _advance_batched(self, meas: Measurements, present: dict, truth) -> bool:
        """:meth:`advance` for the EKF in one call of
        :meth:`~airship_casadi.estimation.ekf.EKF.steps` over the rows, then the same checks and
        records as step by step, vectorised."""
        k = meas.t.size - 1
        if k < 1:
            return True
        kinds = self._kinds
        mask = np.hstack(
            [np.repeat(present[q][1:, None], meas.values[q].shape[1], axis=1) for q in kinds]
        )
        y = np.where(mask, np.hstack([meas.values[q][1:] for q in kinds]), 0.0)
        means, covs, nis = self.estimator.steps(
            self.mean, self.cov, meas.controls[:-1], y, mask.astype(float)
        )
        covs = 0.5 * (covs + covs.transpose(0, 2, 1))
        dof = mask.sum(axis=1)
        nis[dof == 0] = np.nan
        ok = _good_steps(means, covs)  # steps before the first with a problem
        keep, diverged = ok, False
        nees = np.full(k, np.nan)
        if truth is not None and ok:
            err = means[:ok] - truth[1 : ok + 1]
            nees[:ok] = np.einsum(
                "ij,ij->i", err, np.linalg.solve(covs[:ok], err[..., None])[..., 0]
            )
            for j in range(ok):  # the steps in a row beyond the limit, as step by step
                self._beyond = self._beyond + 1 if nees[j] > self._limit else 0
                if self._beyond >= DIVERGED_STEPS:
                    keep, diverged = j + 1, True
                    break
        if keep:
            self._rows.append(
                (
                    meas.t[1 : keep + 1].astype(float),
                    means[:keep],
                    np.sqrt(np.einsum("kii->ki", covs[:keep])),
                    nis[:keep],
                    dof[:keep],
                    nees[:keep],
                )
            )
        last = keep - 1 if diverged or ok == k else ok  # the step the run is at
        self.mean, self.cov = means[last].copy(), covs[last].copy()
        self._t = float(meas.t[last + 1])
        if diverged:
            self._stop_diverged()
            return False
        if ok < k:
            self._stop(f"{_problem(means[ok], covs[ok])} at t = {self._t:g} s; the run stops there")
            return False
        return True

    def _filter_step(self, u, kinds, y) -> tuple[float, int]:
        try:
            mean, cov, nis = self.estimator.step(self.mean, self.cov, u, kinds, y)
        except np.linalg.LinAlgError:
            mean, cov, nis = self.mean, np.full_like(self.cov, np.nan), np.nan
        self.mean, self.cov = mean, 0.5 * (cov + cov.T)
        return nis, y.size

    def _mhe_step(self, meas: Measurements, j: int, u) -> tuple[float, int]:
        """One IMU step of the MHE: carry the estimate; at a node, store its samples and, once
        a window is full, solve it. Returns ``(NaN, dof)``, ``dof < 0`` after a solve."""
        mhe: MHE = self.estimator
        if (self._step_index % mhe.every) == 0:
            self._U.append(np.asarray(u, dtype=float))
        self._step_index += 1
        self.mean = np.asarray(self._predict(self.mean, u, mhe.wind)).ravel()
        self.cov = self.cov + self._Q
        if self._step_index % mhe.every:
            return np.nan, 0
        self._Y.append(np.concatenate([meas.values[k][j] for k in mhe.kinds]))
        N = mhe.N
        if len(self._Y) < N + 1:
            return np.nan, 0
        Y = np.column_stack(self._Y[-(N + 1) :])
        U = np.column_stack(self._U[-N:])
        try:
            sol = mhe.solve(*self._prior, Y, np.isfinite(Y).astype(float), U)
        except (SolverError, np.linalg.LinAlgError) as exc:
            self._stop(f"{exc} at t = {self._t:g} s")
            return np.nan, 0
        self._prior = (sol["next"], 0.5 * (sol["next_cov"] + sol["next_cov"].T))
        mhe._warm = sol["next"]
        self.mean, self.cov = sol["end"], 0.5 * (sol["end_cov"] + sol["end_cov"].T)
        del self._Y[0], self._U[0]
        return np.nan, -int(np.isfinite(Y).sum())

    # ------------------------------------------------------------------ the result
    def result(self) -> FilterResult:
        """Every estimate so far (from the start), labelled partial when stopped."""
        t, mean, std, nis, dof, nees = (np.concatenate(c) for c in zip(*self._rows))
        fm = self.fm
        return FilterResult(
            t,
            fm.names,
            mean.reshape(-1, fm.n),
            std.reshape(-1, fm.n),
            nis.astype(float),
            dof.astype(int),
            nees.astype(float),
            self.name,
            self.stopped,
            self.message,
            self.cov.copy(),
        )
