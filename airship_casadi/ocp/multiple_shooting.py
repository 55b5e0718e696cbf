"""Direct multiple shooting: the integrator of one shooting interval, mapped over the intervals.

One interval of length ``dt`` (s) is integrated from ``x`` with the control ``u`` held constant
(zero-order hold), either by ``substeps`` fixed steps of the classical Runge–Kutta scheme (RK4)
or by CVODES (an option, about 45x slower per Ipopt iteration). ``Function.map(N)`` evaluates all
intervals at once, so building the NLP costs the same for any N.

The RK4 interval comes in two equivalent forms (same arithmetic, results equal to round-off),
both built from ONE SX Function ``rk4_step`` (one RK4 step):

* ``inline=True`` (default): the ``substeps`` steps inlined into one SX Function
  (``expand``-able; fastest in CasADi's virtual machine), whose size, and the size of the C code
  generated from its derivatives, grows with ``substeps``;
* ``inline=False``: an MX Function calling ``rk4_step`` ``substeps`` times
  (``rk4_step.mapaccum``), so its derivatives call the derivatives of one step and the generated
  C code (and its compile time) no longer grows with ``substeps``: the form to compile.

The wind (NED, ``[Wx, Wy, Wz, dWx, dWy, dWz]``, m/s and m/s^2) is given per interval as its
samples at the RK4 stage times ``t0 + j dt / (2 substeps)``, j = 0 … 2 substeps (a matrix
``nw x (2 substeps + 1)``), so a previewed gust enters the plan exactly where the integrator
looks at it.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from ..errors import ParameterError
from ..layout import CONTROL_LAYOUT, state_layout
from ..model import AirshipModel

__all__ = [
    "INTEGRATORS",
    "LATERAL_STATES",
    "LATERAL_CONTROLS",
    "stage_times",
    "IntervalIntegrator",
    "longitudinal_states",
]

INTEGRATORS: tuple[str, ...] = ("rk4", "cvodes")


def stage_times(t0: np.ndarray, dt: float, substeps: int) -> np.ndarray:
    """RK4 stage times of intervals of length ``dt`` (s) starting at ``t0`` (s), with ``substeps``
    RK4 steps each: shape ``(len(t0), 2 substeps + 1)`` (step ends and midpoints)."""
    return np.asarray(t0, dtype=float)[:, None] + dt * np.arange(2 * substeps + 1) / (2 * substeps)


class IntervalIntegrator:
    """The map ``(x, u, wind, dt) -> x(t0 + dt)`` of one shooting interval, and its N-fold map.

    Parameters
    ----------
    model : AirshipModel
        The dynamics ``model.f(x, u, wind)``.
    substeps : int
        RK4 steps per interval (>= 1). Ignored by CVODES except for the wind sample count.
    integrator : str
        ``"rk4"`` (default) or ``"cvodes"``. CVODES holds the wind at the interval's first sample
        and supports only wind that is constant within each interval.
    free_controls, u_fixed : indices of the control inputs of ``step``; the others are the
        constants ``u_fixed`` (nu,) built into the Function.
    states, x_fixed : indices of the states integrated; the others are held at ``x_fixed`` (nx,).
    inline : bool
        RK4 only: ``True`` (default) inlines the ``substeps`` RK4 steps into one SX Function;
        ``False`` builds an MX Function calling the one-step SX Function ``rk4_step``
        ``substeps`` times (compiles in a time independent of ``substeps``; see the module doc).

    Attributes: ``step`` (the interval Function ``(x0, u, wind, dt) -> xf``), ``rk4_step`` (RK4
    only: the one-step SX Function both forms are built from), ``f`` (the reduced dynamics).
    """

    def __init__(
        self,
        model: AirshipModel,
        substeps: int,
        integrator: str = "rk4",
        free_controls: Sequence[int] | None = None,
        u_fixed=None,
        states: Sequence[int] | None = None,
        x_fixed=None,
        inline: bool = True,
    ):
        if integrator not in INTEGRATORS:
            raise ParameterError(
                f"integrator must be one of {list(INTEGRATORS)}, got {integrator!r}"
            )
        if int(substeps) != substeps or substeps < 1:
            raise ParameterError(f"substeps must be an integer >= 1, got {substeps!r}")
        if not isinstance(inline, (bool, np.bool_)):
            raise ParameterError(f"inline must be True or False, got {inline!r}")
        self.inline = bool(inline)
        self.model = model
        self.substeps = int(substeps)
        self.integrator = integrator
        self.n_wind_samples = 2 * self.substeps + 1
        self.free_controls = list(range(model.nu)) if free_controls is None else list(free_controls)
        self.states = list(range(model.nx)) if states is None else list(states)
        self.f = self._reduced_dynamics(
            np.zeros(model.nu) if u_fixed is None else np.asarray(u_fixed, float),
            np.zeros(model.nx) if x_fixed is None else np.asarray(x_fixed, float),
        )
        sym = ca.SX if integrator == "cvodes" or self.inline else ca.MX
        x = sym.sym("x", len(self.states))
        u = sym.sym("u", len(self.free_controls))
        wind = sym.sym("wind", model.nw, self.n_wind_samples)
        dt = sym.sym("dt")
        if integrator == "rk4":
            self.rk4_step = self._rk4_step()
            self.step = ca.Function(
                "rk4_interval",
                [x, u, wind, dt],
                [self._rk4(x, u, wind, dt)],
                ["x0", "u", "wind", "dt"],
                ["xf"],
            )
        else:
            self.step = self._cvodes(x, u, wind, dt)

    def _reduced_dynamics(self, u_fixed: np.ndarray, x_fixed: np.ndarray) -> ca.Function:
        """``model.f`` on the kept states and free controls, the others held at fixed values.

        Holding states is exact only on an invariant subspace (e.g. the lateral states of a
        symmetric airship in longitudinal flight, see :func:`longitudinal_states`); the caller
        checks that their derivatives vanish.
        """
        m = self.model
        xa, ua, wind = (
            ca.SX.sym("x", len(self.states)),
            ca.SX.sym("u", len(self.free_controls)),
            ca.SX.sym("wind", m.nw),
        )
        x = ca.SX(ca.DM(x_fixed))
        u = ca.SX(ca.DM(u_fixed))
        for j, i in enumerate(self.states):
            x[i] = xa[j]
        for j, i in enumerate(self.free_controls):
            u[i] = ua[j]
        xdot = m.f(x, u, wind)
        held = [i for i in range(m.nx) if i not in self.states]
        return ca.Function(
            "dynamics_reduced",
            [xa, ua, wind],
            [xdot[self.states], xdot[held]],
            ["x", "u", "wind"],
            ["xdot", "xdot_held"],
        )

    def _rk4_step(self) -> ca.Function:
        """One classical RK4 step ``(x, u, w0, wm, w1, h) -> x(t + h)`` as an SX Function; ``w0``,
        ``wm``, ``w1``: the wind (nw,) at the step's start, midpoint and end; ``h`` (s)."""
        nw = self.model.nw
        x, u = ca.SX.sym("x", len(self.states)), ca.SX.sym("u", len(self.free_controls))
        w0, wm, w1, h = (
            ca.SX.sym("w0", nw),
            ca.SX.sym("wm", nw),
            ca.SX.sym("w1", nw),
            ca.SX.sym("h"),
        )

        def f(x, w):
            return self.f(x, u, w)[0]

        k1 = f(x, w0)
        k2 = f(x + h / 2 * k1, wm)
        k3 = f(x + h / 2 * k2, wm)
        k4 = f(x + h * k3, w1)
        return ca.Function(
            "rk4_step",
            [x, u, w0, wm, w1, h],
            [x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)],
            ["x", "u", "w0", "wm", "w1", "h"],
            ["xf"],
        )

    def _rk4(self, x, u, wind, dt):
        """``substeps`` RK4 steps: inlined (SX symbols) or as ``rk4_step.mapaccum`` calls (MX)."""
        n, h = self.substeps, dt / self.substeps
        ends, mids = slice(0, 2 * n + 1, 2), slice(1, 2 * n, 2)  # samples at step ends, midpoints
        w_ends, wm = wind[:, ends], wind[:, mids]
        w0, w1 = w_ends[:, :n], w_ends[:, 1:]
        if not self.inline:
            steps = self.rk4_step.mapaccum("rk4_substeps", n)
            return steps(x, ca.repmat(u, 1, n), w0, wm, w1, ca.repmat(h, 1, n))[:, -1]
        for i in range(n):
            x = self.rk4_step(x, u, w0[:, i], wm[:, i], w1[:, i], h)
        return x

    def _cvodes(self, x, u, samples, dt):
        # normalised time tau in [0, 1]: dx/dtau = dt f(x, u, wind)
        first = samples[:, :1]  # the wind sample at the interval's start (held by CVODES)
        p = ca.vertcat(u, first, dt)
        ode = {"x": x, "p": p, "ode": dt * self.f(x, u, first)[0]}
        integ = ca.integrator(
            "cvodes_interval",
            "cvodes",
            ode,
            0.0,
            1.0,
            {"abstol": 1e-10, "reltol": 1e-10, "max_num_steps": 100000},
        )
        xm = ca.MX.sym("x", x.numel())
        um = ca.MX.sym("u", u.numel())
        wm = ca.MX.sym("wind", self.model.nw, self.n_wind_samples)
        dtm = ca.MX.sym("dt")
        xf = integ(x0=xm, p=ca.vertcat(um, wm[:, 0], dtm))["xf"]
        return ca.Function(
            "cvodes_interval", [xm, um, wm, dtm], [xf], ["x0", "u", "wind", "dt"], ["xf"]
        )

    def mapped(self, n_intervals: int) -> ca.Function:
        """``step`` mapped over ``n_intervals`` (inputs as columns; serial evaluation)."""
        return self.step.map(int(n_intervals))

    def rollout(self, x0, controls, wind_samples, dt) -> np.ndarray:
        """Integrate interval by interval: kept states at the N+1 nodes, shape
        ``(N+1, len(states))``.

        ``x0``: kept states; ``controls``: free controls ``(N, n_free)``;
        ``wind_samples``: ``(N, nw, 2 substeps + 1)``; ``dt`` (s).
        """
        xs = [np.asarray(x0, dtype=float).ravel()]
        for k in range(len(controls)):
            xs.append(np.asarray(self.step(xs[-1], controls[k], wind_samples[k], dt)).ravel())
        return np.array(xs)


#: Lateral states and controls: they stay zero in symmetric (longitudinal) flight.
LATERAL_STATES: tuple[str, ...] = state_layout(1).group("lateral")
LATERAL_CONTROLS: tuple[str, ...] = CONTROL_LAYOUT.group("lateral")


def longitudinal_states(
    model: AirshipModel,
    x0,
    u0,
    free_controls: Sequence[str],
    wind_samples: np.ndarray,
    n_checks: int = 8,
    seed: int = 0,
    tol: float = 1e-12,
) -> list[int]:
    """Indices of the states to keep: the longitudinal ones when the flight stays symmetric, else
    all.

    The lateral states may be held at their start values when these are zero (``|.| <= tol``, e.g.
    a trim's round-off), no lateral control is free or non-zero, the wind has no east component,
    and the airship is mirror-symmetric; the last
    is verified on the model itself: the lateral derivatives must vanish (< 1e-10) at random
    longitudinal states and controls.

    Parameters
    ----------
    model : AirshipModel
        The dynamics.
    x0, u0 : array
        Start state and held controls (SI, rad).
    free_controls : sequence of str
        The controls the plan may change.
    wind_samples : array (N, nw, stages)
        The wind the planner will see (see :meth:`OptimalControlProblem.wind_samples`).
    n_checks : int
        Random longitudinal points at which the symmetry is verified; ``seed`` seeds them.
    seed : int
        Seed of those points.
    tol : float
        Largest lateral start value treated as zero.
    """
    lay = model.layout
    lat_x = lay.state.indices("lateral")
    lat_u = lay.control.indices("lateral")
    every = list(range(model.nx))
    if (
        np.abs(np.asarray(x0)[lat_x]).max() > tol
        or np.abs(np.asarray(u0)[lat_u]).max() > tol
        or set(free_controls) & set(lay.control.group("lateral"))
        or np.abs(wind_samples[:, lay.wind.indices("lateral"), :]).max() > tol
    ):
        return every
    rng = np.random.default_rng(seed)
    lon_x = lay.state.indices("longitudinal")
    lon_u, lon_w = lay.control.indices("longitudinal"), lay.wind.indices("longitudinal")
    for _ in range(n_checks):
        x = np.asarray(x0, dtype=float).copy()
        x[lon_x] += rng.normal(scale=0.3, size=len(lon_x))
        u = np.asarray(u0, dtype=float).copy()
        u[lon_u] += rng.normal(scale=0.3, size=len(lon_u))
        w = lay.wind.zeros()
        w[lon_w] = rng.normal(size=len(lon_w))
        if np.abs(np.asarray(model.f(x, u, w)).ravel()[lat_x]).max() > 1e-10:
            return every
    return [i for i in every if i not in lat_x]
