"""The optimal-control problem builder: free controls, bounds, rate limits, path and terminal
constraints and objective terms, transcribed by direct multiple shooting and solved by Ipopt.

Decision variables (all scaled to order one): the states at the N+1 nodes, the free controls on
the N intervals (zero-order hold), and the final time if it is free. Node 0 is fixed to the start
state. The NLP is built from MX symbols with the interval integrator mapped over the intervals
(see :mod:`.multiple_shooting`), so building costs the same for any N.

Quantities that constraints and objectives can name (``QUANTITIES``): every state, plus
``airspeed`` (m/s), ``alpha`` and ``beta`` (rad) and ``altitude`` (m, = -z), at the nodes.
Angles are radians here; degrees only at the CLI.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..codegen import compiled_nlpsol
from ..errors import ParameterError, SolverError
from ..layout import unit
from ..model import AirshipModel
from ..trajectory import Trajectory
from ..validation import positive
from ..wind import WindProfile
from .multiple_shooting import IntervalIntegrator, longitudinal_states, stage_times
from .result import Plan, SolveStats

__all__ = [
    "FREE_CONTROL_CHOICES",
    "DERIVED_QUANTITIES",
    "HESSIANS",
    "INTERVAL_FORMS",
    "OptimalControlProblem",
]

#: Controls an OCP may leave free; the others are held at their fixed values.
FREE_CONTROL_CHOICES: tuple[str, ...] = ("T_main", "delta_e", "gamma", "T_tail", "delta_r")
DERIVED_QUANTITIES: tuple[str, ...] = ("airspeed", "alpha", "beta", "altitude")
#: Scaled constraint violation above which a failed solve that ended with controls on their bounds
#: is reported as probably infeasible.
_STILL_INFEASIBLE = 1e-3
#: Hessian choices of :meth:`OptimalControlProblem.solve`.
HESSIANS: tuple[str, ...] = ("exact", "objective")
#: Forms of the RK4 interval Function (``solve(interval=...)``): the sub-steps inlined into one SX
#: Function, or an MX Function calling one SX RK4 step per sub-step (see :mod:`.multiple_shooting`).
INTERVAL_FORMS: tuple[str, ...] = ("inline", "calls")
_DERIVED_UNITS = {"airspeed": "m/s", "alpha": "rad", "beta": "rad", "altitude": "m"}

#: Order-of-magnitude scales (SI) of states and controls, used to scale the decision variables.
_SCALES: dict[str, float] = {
    "x": 1e3,
    "y": 1e3,
    "z": 1e3,
    "phi": 0.1,
    "theta": 0.1,
    "psi": 0.1,
    "u": 10.0,
    "v": 1.0,
    "w": 1.0,
    "p": 0.01,
    "q": 0.01,
    "r": 0.01,
    "T_main": 10.0,
    "T_tail": 1.0,
    "gamma": 0.1,
    "delta_e": 0.1,
    "delta_r": 0.1,
}
_FUEL_SCALE = 1.0  # kg

#: A value given per node: a constant or a function of time (s) evaluated on the node times.
Profile = float | Callable[[np.ndarray], np.ndarray]

_HINTS = {
    "Infeasible_Problem_Detected": "the constraints cannot all be met within the bounds; widen the "
    "bounds of the controls on a bound or the constraint named above, or "
    "free another control (e.g. gamma) - bounds are never widened automatically",
    "Restoration_Failed": "Ipopt could not reduce the constraint violation; the problem is "
    "probably infeasible within the bounds (widen the bounds of the controls on a bound or free "
    "another control), or start from a better guess",
    "Maximum_Iterations_Exceeded": "raise max_iter, or warm-start from a simulation or a previous "
    "plan",
    "Maximum_CpuTime_Exceeded": "raise max_cpu_time, or warm-start from a simulation or a "
    "previous plan",
    "Invalid_Option": "an Ipopt option is invalid (this casadi build has the MUMPS linear solver "
    "only)",
}


@dataclass(frozen=True)
class _Bound:
    name: str
    lower: Profile
    upper: Profile


@dataclass(frozen=True)
class _Track:
    name: str
    reference: Profile
    weight: float
    scale: float


def _profile(value: Profile, t: np.ndarray, what: str) -> np.ndarray:
    """Evaluate a constant or callable profile on the times ``t``; checks shape and finiteness."""
    out = np.broadcast_to(np.asarray(value(t) if callable(value) else value, dtype=float), t.shape)
    if np.isnan(out).any():
        raise ParameterError(f"{what} must not be NaN")
    return np.array(out)


def _unit(name: str) -> str:
    """SI unit of a state, control or derived quantity."""
    return unit(name) or _DERIVED_UNITS.get(name, "")


class OptimalControlProblem:
    """A multiple-shooting optimal-control problem for the airship (SI units, radians, NED).

    Parameters
    ----------
    model : AirshipModel
        The dynamics (usually ``time_varying_mass=True``).
    x0 : array (nx,)
        Start state, fixed at t = 0.
    u0 : array (nu,)
        Control before t = 0: the fixed controls keep these values, rate limits start from them
        and control-effort terms penalise the deviation from them.
    horizon : float
        Horizon T (s); with ``free_final_time`` the initial guess of T.
    n_intervals : int
        Shooting intervals N (>= 2).
    controls : names
        Free controls, among ``FREE_CONTROL_CHOICES``.
    max_step : float
        Largest RK4 step (s); ``substeps = ceil(dt / max_step)`` per interval. The default 1 s
        keeps RK4 stable on the AS500's fastest mode (eigenvalue about -2.4 1/s).
    integrator : ``"rk4"`` or ``"cvodes"``.
    wind : :class:`~airship_casadi.wind.WindProfile` or None
        A previewed wind (NED), known to the planner; fixed final time only.
    free_final_time : bool, horizon_bounds : (lo, hi) s
        Let T be a decision variable within ``horizon_bounds``.
    name : str
        Name of the problem (labels the solver, the plan and messages).

    Quantities that constraints and objective terms take by ``name``: any state name, or
    ``airspeed`` (m/s), ``alpha``, ``beta`` (rad) and ``altitude`` (m).

    Examples
    --------
    >>> import numpy as np
    >>> from airship_casadi.ocp import problems
    >>> prob = problems.cruise(horizon=100.0, n_intervals=5)  # a short cruise, 5 intervals
    >>> plan = prob.solve()
    >>> plan.stats.status, plan.u.shape
    ('Solve_Succeeded', (5, 5))
    >>> bool(np.all(np.diff(plan["delta_e"]) < 0))  # the elevator follows the CM drift
    True
    """

    def __init__(
        self,
        model: AirshipModel,
        x0,
        u0,
        horizon: float,
        n_intervals: int,
        controls: Sequence[str] = ("T_main", "delta_e"),
        max_step: float = 1.0,
        integrator: str = "rk4",
        wind: WindProfile | None = None,
        free_final_time: bool = False,
        horizon_bounds: tuple[float, float] | None = None,
        name: str = "ocp",
    ):
        self.model = model
        self.name = name
        self.x0 = model.check_state(x0)
        self.u0 = model.check_control(u0)
        self.horizon = positive("horizon", horizon, "s")
        if int(n_intervals) != n_intervals or n_intervals < 2:
            raise ParameterError(f"n_intervals must be an integer >= 2, got {n_intervals!r}")
        self.N = int(n_intervals)
        controls = tuple(controls)
        bad = [c for c in controls if c not in FREE_CONTROL_CHOICES]
        if bad or not controls or len(set(controls)) != len(controls):
            raise ParameterError(
                f"controls must be distinct names among {list(FREE_CONTROL_CHOICES)}, got "
                f"{list(controls)}"
            )
        self.free_controls = controls
        self.free_final_time = bool(free_final_time)
        if self.free_final_time:
            if horizon_bounds is None:
                raise ParameterError("free_final_time needs horizon_bounds=(lower, upper) in s")
            lo, hi = (float(v) for v in horizon_bounds)
            if not (0 < lo <= self.horizon <= hi and math.isfinite(hi)):
                raise ParameterError(
                    f"horizon_bounds must satisfy 0 < lower <= horizon ({self.horizon}) <= upper < "
                    f"inf, got {horizon_bounds}"
                )
            self.horizon_bounds = (lo, hi)
            if wind is not None:
                raise ParameterError(
                    "a previewed wind needs a fixed final time (free_final_time=False)"
                )
        if wind is not None and not isinstance(wind, WindProfile):
            raise ParameterError(
                "wind must be a WindProfile (airship_casadi.wind) or None, got "
                f"{type(wind).__name__}"
            )
        self.wind = wind
        self.max_step = positive("max_step", max_step, "s")
        hi = self.horizon_bounds[1] if self.free_final_time else self.horizon
        substeps = max(1, math.ceil(hi / self.N / self.max_step - 1e-9))
        self._free_idx = [model.control_names.index(c) for c in controls]
        self.substeps, self.integrator_name = substeps, integrator
        self.states = longitudinal_states(model, self.x0, self.u0, controls, self.wind_samples())
        self._integrators: dict[str, IntervalIntegrator] = {}
        self.integrator = self._interval_integrator("inline")
        self.quantities: tuple[str, ...] = tuple(model.state_names) + DERIVED_QUANTITIES
        self._control_bounds: dict[str, tuple[float, float]] = {}
        self._rates: dict[str, float] = {}
        self._path: list[_Bound] = []
        self._final: list[_Bound] = []
        self._tracks: list[_Track] = []
        self._efforts: list[_Track] = []
        self._smooths: list[_Track] = []
        self._fuel_weight = 0.0
        self._time_weight = 0.0

    # ------------------------------------------------------------------ specification
    def _quantity(self, name: str) -> str:
        if name not in self.quantities:
            raise ParameterError(f"unknown quantity {name!r}; choose among {list(self.quantities)}")
        return name

    def _free(self, name: str) -> str:
        if name not in self.free_controls:
            raise ParameterError(
                f"{name!r} is not a free control of this problem; free controls: "
                f"{list(self.free_controls)}"
            )
        return name

    def bound_control(self, name: str, lower: float, upper: float) -> OptimalControlProblem:
        """Bounds on the free control ``name``: ``lower`` <= ``name`` <= ``upper`` (SI, rad); they
        must contain the start value ``u0``."""
        self._free(name)
        lo, hi = float(lower), float(upper)
        if not lo <= hi:
            raise ParameterError(f"bounds of {name}: lower ({lo}) must be <= upper ({hi})")
        if not lo <= self.u0[self.model.control_names.index(name)] <= hi:
            raise ParameterError(
                f"bounds of {name} [{lo}, {hi}] must contain its start value u0 = "
                f"{self.u0[self.model.control_names.index(name)]}"
            )
        self._control_bounds[name] = (lo, hi)
        return self

    def limit_rate(self, name: str, max_rate: float) -> OptimalControlProblem:
        """Rate limit ``|du/dt|`` <= ``max_rate`` (unit/s) for the free control ``name`` between
        successive intervals, starting from ``u0``."""
        self._rates[self._free(name)] = positive(f"rate limit of {name}", max_rate)
        return self

    def path(
        self, name: str, lower: Profile = -np.inf, upper: Profile = np.inf
    ) -> OptimalControlProblem:
        """Path constraint ``lower <= quantity <= upper`` at nodes 1 … N on the quantity ``name``;
        ``lower`` and ``upper`` are constants or functions of time (SI)."""
        self._path.append(_Bound(self._quantity(name), lower, upper))
        return self

    def final(
        self, name: str, lower: float = -np.inf, upper: float | None = None
    ) -> OptimalControlProblem:
        """Terminal constraint ``lower <= name(T) <= upper`` at t = T; ``upper=None`` means the
        equality ``name(T) = lower`` (SI)."""
        upper = lower if upper is None else upper
        if not float(lower) <= float(upper):
            raise ParameterError(
                f"final bounds of {name}: lower ({lower}) must be <= upper ({upper})"
            )
        self._final.append(_Bound(self._quantity(name), float(lower), float(upper)))
        return self

    def track(
        self, name: str, reference: Profile, weight: float = 1.0, scale: float = 1.0
    ) -> OptimalControlProblem:
        """Add ``weight * mean_k ((name_k - reference_k) / scale)^2`` over nodes 1 … N, for the
        quantity ``name``; ``reference`` is a constant or a function of time, ``scale`` in its
        unit."""
        self._tracks.append(
            _Track(
                self._quantity(name),
                reference,
                positive("weight", weight),
                positive("scale", scale),
            )
        )
        return self

    def effort(self, name: str, weight: float = 1.0, scale: float = 1.0) -> OptimalControlProblem:
        """Add ``weight * mean_k ((u_k - u0) / scale)^2`` for the free control ``name`` (``scale``
        in its unit)."""
        self._efforts.append(
            _Track(self._free(name), 0.0, positive("weight", weight), positive("scale", scale))
        )
        return self

    def smooth(self, name: str, weight: float = 1.0, scale: float = 1.0) -> OptimalControlProblem:
        """Add ``weight * mean_k ((u_k - u_{k-1}) / scale)^2`` (u_{-1} = u0) for the free control
        ``name`` (``scale`` in its unit)."""
        self._smooths.append(
            _Track(self._free(name), 0.0, positive("weight", weight), positive("scale", scale))
        )
        return self

    def minimize_fuel(self, weight: float = 1.0) -> OptimalControlProblem:
        """Add ``weight * (fuel burnt, kg)``."""
        self._fuel_weight = positive("fuel weight", weight)
        return self

    def minimize_time(self, weight: float = 1.0) -> OptimalControlProblem:
        """Add ``weight * T / horizon`` (free final time only)."""
        if not self.free_final_time:
            raise ParameterError("minimize_time needs free_final_time=True")
        self._time_weight = positive("time weight", weight)
        return self

    # ------------------------------------------------------------------ helpers
    @property
    def node_times(self) -> np.ndarray:
        """Node times (s) for the nominal horizon, shape (N+1,)."""
        return np.linspace(0.0, self.horizon, self.N + 1)

    def wind_samples(self, horizon: float | None = None) -> np.ndarray:
        """Wind at the RK4 stage times of every interval, shape ``(N, nw, 2 substeps + 1)``, for the
        final time ``horizon`` (s; default the problem's)."""
        T = self.horizon if horizon is None else horizon
        dt = T / self.N
        ts = stage_times(np.arange(self.N) * dt, dt, self.substeps)
        if self.wind is None:
            return np.zeros((self.N, self.model.nw, ts.shape[1]))
        samples = self.wind.wind(ts.ravel()).reshape(ts.shape + (self.model.nw,))
        if self.integrator_name == "cvodes" and np.ptp(samples, axis=1).max() > 0:
            raise ParameterError(
                "integrator 'cvodes' holds the wind constant within an interval; "
                "use integrator='rk4' for a time-varying wind"
            )
        return samples.transpose(0, 2, 1)

    def full_controls(self, free: np.ndarray) -> np.ndarray:
        """Full control schedule ``(N, nu)`` from the free controls ``free`` ``(N, n_free)``."""
        u = np.tile(self.u0, (len(free), 1))
        for i, name in enumerate(self.free_controls):
            u[:, self.model.control_names.index(name)] = free[:, i]
        return u

    def _scales(self):
        sx = np.array([_SCALES.get(self.model.state_names[i], _FUEL_SCALE) for i in self.states])
        su = np.array([_SCALES[n] for n in self.free_controls])
        return sx, su

    def _embed(self, xa):
        """Full states from the kept ones (held states at their start values); works on DM/MX and
        arrays."""
        E = np.zeros((self.model.nx, len(self.states)))
        E[self.states, range(len(self.states))] = 1.0
        held = self.x0.copy()
        held[self.states] = 0.0
        if isinstance(xa, np.ndarray):
            return xa @ E.T + held
        return ca.DM(E) @ xa + ca.repmat(ca.DM(held), 1, xa.shape[1])

    def _interval_integrator(self, form: str) -> IntervalIntegrator:
        """The interval integrator of the given form (``INTERVAL_FORMS``), built once per form."""
        if form not in self._integrators:
            self._integrators[form] = IntervalIntegrator(
                self.model,
                self.substeps,
                self.integrator_name,
                self._free_idx,
                self.u0,
                self.states,
                self.x0,
                inline=form == "inline",
            )
        return self._integrators[form]

    # ------------------------------------------------------------------ transcription
    def _build(self, interval: str = "inline"):
        """Build the NLP once: the NLP dict, variable bounds, constraint bounds and constraint
        labels.

        ``interval``: the form of the RK4 interval Function, one of ``INTERVAL_FORMS``."""
        m, N, st = self.model, self.N, self.states
        na, nf = len(st), len(self.free_controls)
        names = [m.state_names[i] for i in st]
        sx, su = self._scales()
        Xs = ca.MX.sym("X", na, N + 1)
        Us = ca.MX.sym("U", nf, N)
        Ts = ca.MX.sym("T") if self.free_final_time else None
        T = Ts * self.horizon if self.free_final_time else self.horizon
        Xn = ca.diag(sx) @ Xs  # node states (SI), one column per node
        Uf = ca.diag(su) @ Us
        dt = T / N
        W = ca.DM(np.hstack(list(self.wind_samples())))  # nw x N(2s+1): interval k in its own block
        Xnext = self._interval_integrator(interval).mapped(N)(Xn[:, :N], Uf, W, ca.repmat(dt, 1, N))
        g = [ca.vec(ca.diag(1.0 / sx) @ (Xnext - Xn[:, 1:]))]  # continuity, scaled
        lbg, ubg = [np.zeros(na * N)], [np.zeros(na * N)]
        # constraint labels: (where, factor to SI, unit) per row, for the failure message
        labels = [
            (f"continuity of {n}, interval {k}", sx[j], _unit(n))
            for k in range(N)
            for j, n in enumerate(names)
        ]

        # named quantities at the nodes 1..N (node k uses the control of interval k-1)
        U = ca.DM(self._select()) @ Uf + ca.repmat(ca.DM(self._fixed()), 1, N)
        xq, uq = ca.SX.sym("x", m.nx), ca.SX.sym("u", m.nu)
        out = m.outputs(xq, uq, ca.DM.zeros(m.nw))
        derived = [out[m.output_names.index(n)] for n in DERIVED_QUANTITIES]
        qf = ca.Function("quantities", [xq, uq], [ca.vertcat(xq, *derived)])
        Q = qf.map(N)(self._embed(Xn[:, 1:]), U)
        t_nodes = self.node_times
        lbx_X = np.tile((self.x0[st] / sx)[:, None], (1, N + 1))
        ubx_X = lbx_X.copy()
        lbx_X[:, 1:], ubx_X[:, 1:] = -np.inf, np.inf
        fuel_states = set(m.layout.state.indices("fuel"))
        for j, i in enumerate(st):
            if i in fuel_states:  # fuel never below empty
                lbx_X[j, 1:] = 0.0
        for b in self._path:
            i = self.quantities.index(b.name)
            lo = _profile(b.lower, t_nodes[1:], f"lower path bound of {b.name}")
            hi = _profile(b.upper, t_nodes[1:], f"upper path bound of {b.name}")
            if np.any(lo > hi):
                raise ParameterError(f"path bounds of {b.name}: lower must be <= upper")
            if i in st:
                j = st.index(i)
                lbx_X[j, 1:] = np.maximum(lbx_X[j, 1:], lo / sx[j])
                ubx_X[j, 1:] = np.minimum(ubx_X[j, 1:], hi / sx[j])
            elif i < m.nx:
                if np.any(lo > self.x0[i]) or np.any(hi < self.x0[i]):
                    raise ParameterError(
                        f"path bounds of {b.name} exclude its value {self.x0[i]}, which "
                        "stays constant in this (symmetric) flight"
                    )
            else:
                g.append(Q[i, :].T)
                lbg.append(lo)
                ubg.append(hi)
                labels += [
                    (
                        f"path constraint on {b.name}, node {k} (t = {t_nodes[k]:.6g} s)",
                        1.0,
                        _unit(b.name),
                    )
                    for k in range(1, N + 1)
                ]
        for b in self._final:
            g.append(Q[self.quantities.index(b.name), N - 1])
            lbg.append([b.lower])
            ubg.append([b.upper])
            labels.append((f"final constraint on {b.name}", 1.0, _unit(b.name)))
        lbx_U = np.full((nf, N), -np.inf)
        ubx_U = np.full((nf, N), np.inf)
        for i, c in enumerate(self.free_controls):
            if c in self._control_bounds:
                lo, hi = self._control_bounds[c]
                lbx_U[i], ubx_U[i] = lo / su[i], hi / su[i]
            if c in self._rates:
                g.append((self._increments(Uf, i) / (self._rates[c] * dt)).T)
                lbg.append(-np.ones(N))
                ubg.append(np.ones(N))
                labels += [
                    (f"rate limit of {c}, interval {k}", 1.0, "x the limit") for k in range(N)
                ]

        J = 0
        for tr in self._tracks:
            if self.free_final_time and callable(tr.reference):
                raise ParameterError(
                    f"tracking reference of {tr.name} must be a constant with a free final time"
                )
            ref = _profile(tr.reference, t_nodes[1:], f"reference of {tr.name}")
            J += (
                tr.weight
                * ca.sumsqr((Q[self.quantities.index(tr.name), :] - ca.DM(ref).T) / tr.scale)
                / N
            )
        for ef in self._efforts:
            i = self.free_controls.index(ef.name)
            J += ef.weight * ca.sumsqr((Uf[i, :] - self.u0[self._free_idx[i]]) / ef.scale) / N
        for sm in self._smooths:
            i = self.free_controls.index(sm.name)
            J += sm.weight * ca.sumsqr(self._increments(Uf, i) / sm.scale) / N
        fuel = [j for j, i in enumerate(st) if i in fuel_states]
        if self._fuel_weight:
            J += self._fuel_weight * ca.sum1(Xn[fuel, 0] - Xn[fuel, N])
        if self._time_weight:
            J += self._time_weight * Ts

        w = [ca.vec(Xs), ca.vec(Us)]
        lbw = [lbx_X.ravel(order="F"), lbx_U.ravel(order="F")]
        ubw = [ubx_X.ravel(order="F"), ubx_U.ravel(order="F")]
        if self.free_final_time:
            w.append(Ts)
            lbw.append([self.horizon_bounds[0] / self.horizon])
            ubw.append([self.horizon_bounds[1] / self.horizon])
        nlp = {"x": ca.vertcat(*w), "f": J, "g": ca.vertcat(*g)}
        return (
            nlp,
            (np.concatenate(lbw), np.concatenate(ubw)),
            (np.concatenate(lbg), np.concatenate(ubg)),
            labels,
        )

    def _increments(self, Uf, i: int):
        """``u_k - u_{k-1}`` of free control ``i`` on every interval (1 x N), starting from u0."""
        return Uf[i, :] - ca.horzcat(ca.DM(self.u0[self._free_idx[i]]), Uf[i, : self.N - 1])

    def _select(self) -> np.ndarray:
        S = np.zeros((self.model.nu, len(self.free_controls)))
        S[self._free_idx, range(len(self._free_idx))] = 1.0
        return S

    def _fixed(self) -> np.ndarray:
        u = self.u0.copy()
        u[self._free_idx] = 0.0
        return u

    # ------------------------------------------------------------------ guesses
    def _n_decision(self) -> int:
        return (
            len(self.states) * (self.N + 1)
            + len(self.free_controls) * self.N
            + int(self.free_final_time)
        )

    def _pack(self, x_nodes: np.ndarray, u_free: np.ndarray, T: float) -> np.ndarray:
        """Decision vector from full node states ``(N+1, nx)``, free controls ``(N, n_free)`` and
        T."""
        sx, su = self._scales()
        w = [(x_nodes[:, self.states] / sx).ravel(), (u_free / su).ravel()]
        if self.free_final_time:
            w.append([T / self.horizon])
        return np.concatenate(w)

    def _unpack(self, w: np.ndarray):
        """Full node states, free controls and T from a decision vector."""
        na, nf, N = len(self.states), len(self.free_controls), self.N
        sx, su = self._scales()
        x = self._embed(w[: na * (N + 1)].reshape(N + 1, na) * sx)
        uf = w[na * (N + 1) : na * (N + 1) + nf * N].reshape(N, nf) * su
        T = float(w[-1]) * self.horizon if self.free_final_time else self.horizon
        return x, uf, T

    def rollout(
        self, free_controls: np.ndarray | None = None, horizon: float | None = None
    ) -> np.ndarray:
        """Full states at the nodes ``(N+1, nx)`` integrated with the planner's own integrator.

        ``free_controls`` ``(N, n_free)``; default: held at ``u0`` (the uncompensated flight);
        ``horizon``: final time (s; default the problem's)."""
        T = self.horizon if horizon is None else horizon
        if free_controls is None:
            free_controls = np.tile(self.u0[self._free_idx], (self.N, 1))
        xa = self.integrator.rollout(
            self.x0[self.states], free_controls, self.wind_samples(T), T / self.N
        )
        return self._embed(xa)

    def _guess(self, guess) -> tuple[np.ndarray, dict]:
        """Initial point and Ipopt warm-start data from ``guess`` (see :meth:`solve`)."""
        if guess is None:
            u = np.tile(self.u0[self._free_idx], (self.N, 1))
            return self._pack(self.rollout(u), u, self.horizon), {}
        if isinstance(guess, Plan):
            if guess.decision is not None and guess.decision.size == self._n_decision():
                return guess.decision, {"lam_x0": guess.lam_x, "lam_g0": guess.lam_g}
            guess = {"t": guess.t, "x": guess.x, "u": guess.u}
        if isinstance(guess, Trajectory):
            guess = {
                "t": guess.t,
                "x": guess.matrix(self.model.state_names),
                "u": guess.matrix(self.model.control_names),
            }
        if not isinstance(guess, dict) or "t" not in guess or "x" not in guess:
            raise ParameterError(
                "guess must be None, a Plan, a Trajectory or a dict with 't', 'x' (and 'u')"
            )
        t_g = np.asarray(guess["t"], dtype=float).ravel()
        x_g = np.asarray(guess["x"], dtype=float)
        if x_g.shape != (t_g.size, self.model.nx):
            raise ParameterError(
                f"guess x must have shape (len(t), {self.model.nx}), got {x_g.shape}"
            )
        T = float(np.clip(t_g[-1], *self.horizon_bounds)) if self.free_final_time else self.horizon
        tn = np.linspace(0.0, T, self.N + 1)
        x_nodes = np.column_stack([np.interp(tn, t_g, x_g[:, i]) for i in range(self.model.nx)])
        x_nodes[0] = self.x0
        u = np.tile(self.u0[self._free_idx], (self.N, 1))
        if guess.get("u") is not None:
            u_g = np.asarray(guess["u"], dtype=float)
            u = np.column_stack(
                [np.interp(tn[:-1], t_g[: len(u_g)], u_g[:, i]) for i in self._free_idx]
            )
        return self._pack(x_nodes, u, T), {}

    # ------------------------------------------------------------------ solve
    def solve(
        self,
        guess=None,
        ipopt: dict | None = None,
        expand: bool = False,
        verbose: bool = False,
        hessian: str | None = None,
        codegen: bool | str = False,
        interval: str | None = None,
    ) -> Plan:
        """Build and solve; returns a :class:`Plan` or raises :class:`SolverError`.

        ``guess``: None (roll out the held controls ``u0``), a previous :class:`Plan` (warm start
        with its primal and dual solution when the problem has the same size; interpolated
        otherwise), a simulated :class:`~airship_casadi.trajectory.Trajectory`, or a dict with
        ``t`` (s), ``x`` ``(len(t), nx)`` and optionally ``u`` (full controls per sample).
        ``ipopt``: extra Ipopt options (without the ``ipopt.`` prefix). ``expand``: expand the
        whole NLP to SX (faster iterations, much slower to build for large N). ``verbose``: print
        Ipopt's iteration log.
        ``hessian``: ``"exact"`` (Hessian of the Lagrangian) or ``"objective"`` (the objective's
        Hessian only, the constraints' curvature dropped: a Gauss-Newton-like approximation that
        halves the cost of an iteration on tracking problems). Default: ``"objective"`` when the
        objective has no fuel or time term (it is then a sum of squares), else ``"exact"``.
        ``codegen``: ``False`` (default), ``True`` or ``"auto"``: run the NLP functions as compiled
        C through :func:`airship_casadi.codegen.compiled_nlpsol` (cached on disk).
        ``interval``: form of the RK4 interval Function, ``"inline"`` (its sub-steps inlined into
        one SX Function: fastest in the virtual machine, but the generated C grows with the
        sub-steps per interval) or ``"calls"`` (MX calling one SX RK4 step per sub-step: the C
        code, and the compile time, no longer grow with the sub-steps). Default: ``"calls"`` when
        ``codegen`` is on (True or "auto"), else ``"inline"``. Both give the same iterates (to
        round-off); CVODES ignores it.
        """
        if interval is None:
            interval = "inline" if codegen is False else "calls"
        if interval not in INTERVAL_FORMS:
            raise ParameterError(
                f"interval must be one of {list(INTERVAL_FORMS)} or None, got {interval!r}"
            )
        t0 = time.perf_counter()
        nlp, (lbw, ubw), (lbg, ubg), labels = self._build(interval)
        opts = self.solver_options(nlp, hessian, expand, verbose)
        w0, warm = self._guess(guess)
        if warm:
            opts.update(
                {
                    "ipopt.warm_start_init_point": "yes",
                    "ipopt.warm_start_bound_push": 1e-9,
                    "ipopt.warm_start_mult_bound_push": 1e-9,
                    "ipopt.mu_init": 1e-6,
                }
            )
        opts.update({f"ipopt.{k}": v for k, v in (ipopt or {}).items()})
        solver = compiled_nlpsol(f"ocp_{self.name}", "ipopt", nlp, opts, codegen)
        t_build = time.perf_counter() - t0
        t1 = time.perf_counter()
        sol = solver(x0=np.clip(w0, lbw, ubw), lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg, **warm)
        t_solve = time.perf_counter() - t1
        st = solver.stats()
        stats = SolveStats(
            status=st["return_status"],
            success=bool(st["success"]),
            iterations=int(st.get("iter_count", 0)),
            objective=float(sol["f"]),
            build_time=t_build,
            solve_time=t_solve,
            n_decision=int(lbw.size),
            n_constraints=int(lbg.size),
        )
        w = np.asarray(sol["x"]).ravel()
        gval = np.asarray(sol["g"]).ravel()
        viol = np.maximum(np.maximum(lbg - gval, gval - ubg), 0.0)
        if not stats.success:
            raise self._failure(stats, viol, labels, w, lbw, ubw)
        x, uf, T = self._unpack(w)
        return Plan(
            name=self.name,
            t=np.linspace(0.0, T, self.N + 1),
            x=x,
            u=self.full_controls(uf),
            state_names=self.model.state_names,
            control_names=self.model.control_names,
            free_controls=self.free_controls,
            stats=stats,
            max_constraint_violation=float(viol.max(initial=0.0)),
            decision=w,
            lam_x=np.asarray(sol["lam_x"]).ravel(),
            lam_g=np.asarray(sol["lam_g"]).ravel(),
        )

    def solver_options(
        self, nlp: dict, hessian: str | None = None, expand: bool = False, verbose: bool = False
    ) -> dict:
        """The ``nlpsol("ipopt")`` options :meth:`solve` uses for ``nlp`` (see :meth:`solve` for
        ``hessian``, ``expand`` and ``verbose``), e.g. to pass the same NLP to another front end."""
        if hessian is None:
            hessian = "exact" if (self._fuel_weight or self._time_weight) else "objective"
        if hessian not in HESSIANS:
            raise ParameterError(f"hessian must be one of {list(HESSIANS)}, got {hessian!r}")
        opts = {
            "ipopt.print_level": 5 if verbose else 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": 300,
            "ipopt.mu_strategy": "adaptive",
            "expand": bool(expand),
        }
        if hessian == "objective":
            opts["hess_lag"] = self._objective_hessian(nlp)
        return opts

    @staticmethod
    def _objective_hessian(nlp: dict) -> ca.Function:
        """Ipopt's ``hess_lag`` with the objective's curvature only: ``lam_f * triu(d2f/dw2)``."""
        w = nlp["x"]
        lam_f, lam_g, p = (
            ca.MX.sym("lam_f"),
            ca.MX.sym("lam_g", nlp["g"].shape[0]),
            ca.MX.sym("p", 0),
        )
        H = lam_f * ca.triu(ca.hessian(nlp["f"], w)[0])
        return ca.Function(
            "hess_lag_objective",
            [w, p, lam_f, lam_g],
            [H],
            ["x", "p", "lam_f", "lam_g"],
            ["triu_hess_gamma_x_x"],
        )

    def _failure(self, stats: SolveStats, viol, labels, w, lbw, ubw) -> SolverError:
        """A SolverError naming Ipopt's status, the largest constraint violation and a hint."""
        where = "no constraint is violated at the last iterate"
        if viol.size and viol.max() > 0:
            k = int(np.argmax(viol))
            text, factor, unit_ = labels[k]
            where = f"largest violation {viol[k] * factor:.3g} {unit_} at {text}"
        _, uf, _ = self._unpack(w)
        _, lo, _ = self._unpack(np.where(np.isfinite(lbw), lbw, np.nan))
        _, hi, _ = self._unpack(np.where(np.isfinite(ubw), ubw, np.nan))
        on_bound = [
            c
            for i, c in enumerate(self.free_controls)
            if np.any(
                np.isclose(uf[:, i], lo[:, i], rtol=0, atol=1e-6 * np.abs(lo[:, i]).max(initial=1))
                | np.isclose(
                    uf[:, i], hi[:, i], rtol=0, atol=1e-6 * np.abs(hi[:, i]).max(initial=1)
                )
            )
        ]
        bound = f"; controls on a bound: {on_bound}" if on_bound else ""
        hint = _HINTS.get(stats.status, "inspect the bounds and start from a better guess")
        if (
            on_bound
            and viol.max(initial=0.0) > _STILL_INFEASIBLE
            and "Infeasible" not in stats.status
        ):
            hint = (
                f"the constraints are still violated with {on_bound} on a bound: the request is "
                "probably infeasible within the bounds (widen them or free another control, e.g. "
                f"gamma); else {hint}"
            )
        msg = (
            f"OCP {self.name!r} failed: Ipopt status {stats.status} after {stats.iterations} "
            f"iterations; {where}{bound}; hint: {hint}"
        )
        return SolverError(
            msg, status=stats.status, details={"stats": stats, "largest_violation": where}
        )
