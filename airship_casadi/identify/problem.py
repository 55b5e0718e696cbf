"""The output-error problem over one or several flight logs, by multiple shooting, and its
Gauss–Newton solution with Ipopt.

For flight ``f`` with samples ``t_0 … t_N`` at period ``h``, commands ``u_k`` held over
``[t_k, t_k+1)`` and measurements ``y_k`` (sensor noise ``σ_c`` per channel ``c``), the model
``x' = f(x, u, 0; θ)`` (:class:`~airship_casadi.model.AirshipModel` with the free parameters
symbolic, calm air) is stepped by RK4 (``substeps`` steps per sample). The grid is cut into
shooting intervals of ``interval`` seconds; each interval starts from a node state ``s_i``, a
decision variable, and continuity ``Φ(s_i; θ) = s_{i+1}`` is a constraint. The problem is

    min_{θ, b, s}  ½ Σ_f Σ_k Σ_c ((h_c(x_k; θ) + b_c − y_{k,c}) / σ_c)²
    s.t.           continuity at every node,  bounds on θ,  fixed initial states held,

(the node states are not bounded: a full tank sits at its capacity, and a bound there would push
the interior-point iterates off it; without bounds on the states the interior point has no
barrier to drive down), with ``h`` the measured
channels (states, or airspeed/alpha/beta/altitude) and ``b`` the sensor
biases that are free. Ipopt solves it with the Gauss–Newton Hessian ``JᵀJ`` of the weighted
residuals ``r`` (passed as ``hess_lag``: the constraints' curvature is left out), which is exact at
a zero-residual optimum and positive semi-definite everywhere; ``1e-8`` on its diagonal keeps a
direction no residual sees from making the steps singular. Free parameters are scaled by the
magnitude of their start values (a bias by its channel's noise).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import InputError, SolverError
from ..model import AirshipModel
from ..params import AirshipParams
from ..settings import rk4_step
from .log import OUTPUT_CHANNELS, FlightLog
from .parameters import FreeParameter, free_parameters

__all__ = ["OutputErrorProblem", "Flight", "LONGITUDINAL_CHANNELS", "LATERAL_CHANNELS"]

#: Channels that see the longitudinal coefficients (CX, CZ, CM): one must be measured to free them.
LONGITUDINAL_CHANNELS = ("x", "z", "theta", "u", "w", "q", "alpha", "airspeed", "altitude")
#: Channels that see the lateral coefficients (CY, CL, CN).
LATERAL_CHANNELS = ("y", "phi", "psi", "v", "p", "r", "beta")
#: Added to the Gauss–Newton Hessian's diagonal: a direction no residual sees (an initial state
#: no channel measures) keeps a positive curvature and stays where it starts.
_LM_FLOOR = 1e-8


@dataclass(frozen=True)
class Flight:
    """One log as the problem sees it: where its variables and residuals sit.

    Parameters
    ----------
    log : FlightLog
        The log.
    nodes : numpy.ndarray
        Sample index of each shooting node (first 0, last the final sample).
    channels : tuple of str
        Its measured channels, in residual order.
    sigma : numpy.ndarray
        Their noise standard deviations.
    fixed : tuple of str
        The states whose initial value is held (not estimated).
    var : slice
        Where its node states sit in the decision vector (``nx × len(nodes)``, column-major).
    res : slice
        Where its residuals sit in the residual vector (``len(channels) × samples``, sample by
        sample).
    """

    log: FlightLog
    nodes: np.ndarray
    channels: tuple[str, ...]
    sigma: np.ndarray
    fixed: tuple[str, ...]
    var: slice
    res: slice


def _needs(name: str) -> tuple[str, ...] | None:
    """The channels of which one must be measured to free ``name`` (``None``: any)."""
    if name[:2] in ("CX", "CZ", "CM") and name[2:].isdigit():
        return LONGITUDINAL_CHANNELS
    if name[:2] in ("CY", "CL", "CN") and name[2:].isdigit():
        return LATERAL_CHANNELS
    if name.startswith("bias_"):
        return (name[5:],)
    return None


class OutputErrorProblem:
    """The output-error NLP of ``logs`` with the parameters ``free`` of ``params`` to estimate.

    Parameters
    ----------
    params : AirshipParams
        The airship; the free parameters start from its values, the others stay as they are.
    logs : sequence of FlightLog
        The flights (each with every control of the airship as a command).
    free : sequence of str
        The parameters to estimate (:mod:`airship_casadi.identify.parameters`).
    bounds : mapping name -> (lower, upper), optional
        Bounds on free parameters (default: unbounded; burn rates and added masses ``>= 0``).
    fixed_initial : sequence of str or "all", optional
        States whose value at each flight's start is held at the log's
        ``meta["initial_state"]`` instead of estimated; ``"all"`` holds every initial state.
        Default: the mass states (the fuel and air loaded are known) and, in each log, the
        states it does not measure (held at its ``initial_state`` if it gives them, else at
        rest: 0) — the data hardly sees them, and estimating them makes the problem singular.
    interval : float
        Length of the shooting intervals (s, > 0; rounded to whole samples).
    substeps : int
        RK4 steps per sample period (>= 1).
    model_options : mapping, optional
        Further :class:`~airship_casadi.model.AirshipModel` switches (``time_varying_mass`` …).

    Raises
    ------
    InputError
        An unknown parameter, a log without a command the airship needs, no measured channel
        that sees a free parameter, an initial state to hold that a log does not give.
    """

    def __init__(
        self,
        params: AirshipParams,
        logs: Sequence[FlightLog],
        free: Sequence[str],
        bounds: Mapping[str, tuple[float, float]] | None = None,
        fixed_initial: Sequence[str] | str | None = None,
        interval: float = 5.0,
        substeps: int = 1,
        model_options: Mapping | None = None,
    ):
        logs = list(logs)
        if not logs or not all(isinstance(lg, FlightLog) for lg in logs):
            raise InputError("logs must be one or more FlightLog objects")
        if not (np.isfinite(interval) and interval > 0):
            raise InputError(f"interval must be > 0 s, got {interval}")
        if int(substeps) != substeps or substeps < 1:
            raise InputError(f"substeps must be an integer >= 1, got {substeps}")
        self.params = params
        self.free: tuple[FreeParameter, ...] = free_parameters(params, free, bounds)
        self.model_free = tuple(p for p in self.free if not p.is_bias)
        self.biases = tuple(p for p in self.free if p.is_bias)
        self.model = AirshipModel(
            params, symbolic=[p.path for p in self.model_free], **dict(model_options or {})
        )
        self._numeric = AirshipModel(params, **dict(model_options or {}))
        lay = self.model.layout.state
        if fixed_initial == "all":
            fixed_initial = lay.names
        for n in fixed_initial or ():
            lay.index(n)  # a state name
        measured = set()
        for lg in logs:
            lg.require(commands=self.model.control_names)
            for c in lg.channels:
                if c not in lay and c not in OUTPUT_CHANNELS:
                    raise InputError(
                        f"log {lg.name!r}: channel {c!r} is neither a state {list(lay.names)} "
                        f"nor one of {list(OUTPUT_CHANNELS)}"
                    )
            measured |= set(lg.channels)
            start = lg.meta.get("initial_state", {})
            for n in lay.group("mass") if fixed_initial is None else fixed_initial:
                if n not in start:
                    raise InputError(
                        f"log {lg.name!r} gives no initial_state value for {n!r}, needed to "
                        "hold it fixed (or estimate it: leave it out of fixed_initial)"
                    )
        for p in self.free:
            need = _needs(p.name)
            if need is not None and not measured & set(need):
                raise InputError(
                    f"free parameter {p.name!r} needs a measured channel among {list(need)}; "
                    f"the logs measure {sorted(measured)}"
                )
        noise = {c: lg.noise_std[c] for lg in reversed(logs) for c in lg.channels}
        #: Scale of each free parameter: its start magnitude, a bias its channel's noise std.
        self.scale = np.array(
            [noise[p.channel] if p.is_bias else max(abs(p.value), 1e-3) for p in self.free]
        )
        self._fixed_initial = None if fixed_initial is None else tuple(fixed_initial)
        self.substeps = int(substeps)
        self.interval = float(interval)
        self._build(logs)

    # ------------------------------------------------------------------ construction
    @property
    def n_free(self) -> int:
        """Number of free parameters."""
        return len(self.free)

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the free parameters, in order."""
        return tuple(p.name for p in self.free)

    @property
    def start(self) -> np.ndarray:
        """Start values of the free parameters (their units)."""
        return np.array([p.value for p in self.free])

    def _measure(self, channels: Sequence[str]) -> ca.Function:
        """``h(x, u, p) -> y``: the channels from the state and the derived outputs."""
        m = self.model
        x, u = ca.SX.sym("x", m.nx), ca.SX.sym("u", m.nu)
        p = ca.SX.sym("p", len(self.model_free))
        args = [x, u, ca.DM.zeros(m.nw)] + ([p] if self.model_free else [])
        outs = (
            dict(zip(m.output_names, m.outputs(*args)))
            if set(channels) - set(m.state_names)
            else {}
        )
        y = [x[m.index(c)] if c in m.state_names else outs[c] for c in channels]
        return ca.Function("measure", [x, u, p], [ca.vertcat(*y)])

    def _step(self, h: float, channels: Sequence[str], sigma: np.ndarray, bias: np.ndarray):
        """``step(x, u, θ̃, y_next) -> (x_next, r_next)``: RK4 over one sample, the weighted
        residual of the next sample."""
        m = self.model
        x, u = ca.SX.sym("x", m.nx), ca.SX.sym("u", m.nu)
        th = ca.SX.sym("th", self.n_free)
        y = ca.SX.sym("y", len(channels))
        p_all = th * ca.DM(self.scale)
        pm = self._model_params(th)
        extra = [pm] if self.model_free else []
        w0 = ca.DM.zeros(m.nw)
        dt = h / self.substeps
        xk = x
        for _ in range(self.substeps):
            xk = rk4_step(lambda xx, _s: m.f(xx, u, w0, *extra), xk, dt)
        meas = self._measure(channels)
        r = (meas(xk, u, pm) + ca.DM(bias) @ p_all - y) / ca.DM(sigma)
        return ca.Function("step", [x, u, th, y], [xk, r], ["x", "u", "th", "y"], ["x_next", "r"])

    def _bias_matrix(self, channels: Sequence[str]) -> np.ndarray:
        """``B`` with ``y = h(x) + B p``: 1 where a free bias belongs to a channel."""
        B = np.zeros((len(channels), self.n_free))
        for j, p in enumerate(self.free):
            if p.is_bias and p.channel in channels:
                B[channels.index(p.channel), j] = 1.0
        return B

    def _build(self, logs: list[FlightLog]) -> None:
        m = self.model
        lay = m.layout.state
        th = ca.MX.sym("th", self.n_free)
        blocks, res_blocks, g_blocks = [th], [], []
        lbw, ubw, w0 = [], [], []
        for p, s in zip(self.free, self.scale):
            lbw.append(p.lower / s)
            ubw.append(p.upper / s)
            w0.append(p.value / s)
        flights = []
        n_w, n_r = self.n_free, 0
        for lg in logs:
            N = lg.t.size - 1
            M = max(1, round(self.interval / lg.period))
            nodes = np.unique(np.r_[np.arange(0, N, M), N])
            K = nodes.size - 1
            channels = lg.channels
            sigma = np.array([lg.noise_std[c] for c in channels])
            step = self._step(lg.period, channels, sigma, self._bias_matrix(list(channels)))
            S = ca.MX.sym(f"S_{len(flights)}", m.nx, K + 1)
            blocks.append(ca.vec(S))
            cmd = np.vstack([lg.commands[n] for n in m.control_names])  # nu x (N+1), by sample
            Y = np.vstack([lg.measured[c] for c in channels])  # ny x (N+1)
            # the residual of sample 0 from the first node, then interval by interval
            meas = self._measure(channels)
            B = ca.DM(self._bias_matrix(list(channels)))
            y0 = meas(S[:, 0], cmd[:, 0], self._model_params(th)) + B @ (th * ca.DM(self.scale))
            # full intervals of M samples, then the rest (the last interval): in time order
            X_end, R_parts, first = [], [], 0
            for length, count in ((M, N // M), (N % M, 1)):
                if not (length and count):
                    continue
                F = step.mapaccum(f"interval{length}", length).map(count)
                cols = np.arange(first, first + length * count)
                steps, R = F(
                    S[:, first // M : first // M + count], cmd[:, cols], th, Y[:, cols + 1]
                )
                X_end.append(steps[:, length - 1 :: length])  # each interval's last step
                R_parts.append(R)
                first += length * count
            res_blocks.append(ca.vec(ca.horzcat((y0 - Y[:, 0]) / ca.DM(sigma), *R_parts)))
            g_blocks.append(ca.vec(ca.horzcat(*X_end) - S[:, 1:]))
            # bounds and the initial guess of the node states
            start = lg.meta.get("initial_state", {})
            guess = np.zeros((m.nx, K + 1))
            hover = self._numeric.hover_state()
            for name in lay.names:
                i = lay.index(name)
                if name in lg.measured:
                    guess[i] = lg.measured[name][nodes]
                elif name in start:
                    guess[i] = start[name]
                else:  # the nominal load for a mass, 0 for anything else
                    guess[i] = hover[i]
            lo = np.full((m.nx, K + 1), -np.inf)
            hi = np.full((m.nx, K + 1), np.inf)
            fixed = self._fixed_initial
            if fixed is None:
                fixed = tuple(n for n in lay.names if n in lay.group("mass") or n not in channels)
            for name in fixed:
                i = lay.index(name)
                lo[i, 0] = hi[i, 0] = guess[i, 0] = start.get(name, guess[i, 0])
            lbw += list(lo.ravel(order="F"))
            ubw += list(hi.ravel(order="F"))
            w0 += list(guess.ravel(order="F"))
            ny = len(channels)
            flights.append(
                Flight(
                    lg,
                    nodes,
                    tuple(channels),
                    sigma,
                    fixed,
                    slice(n_w, n_w + m.nx * (K + 1)),
                    slice(n_r, n_r + ny * (N + 1)),
                )
            )
            n_w += m.nx * (K + 1)
            n_r += ny * (N + 1)
        self.flights: tuple[Flight, ...] = tuple(flights)
        self.w = ca.vertcat(*blocks)
        self.r = ca.vertcat(*res_blocks)
        self.g = ca.vertcat(*g_blocks)
        self.lbw, self.ubw, self.w0 = np.array(lbw), np.array(ubw), np.array(w0)
        self.residuals = ca.Function("residuals", [self.w], [self.r])
        J = ca.jacobian(self.r, self.w)
        self.jacobians = ca.Function(
            "sensitivities", [self.w], [J, ca.jacobian(self.g, self.w)], ["w"], ["J", "G"]
        )
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.g.numel())
        self._hess = ca.Function(
            "nlp_hess_l",
            [self.w, ca.MX(0, 1), lam_f, lam_g],
            [ca.triu(lam_f * (ca.mtimes(J.T, J) + _LM_FLOOR * ca.MX.eye(self.w.numel())))],
            ["x", "p", "lam_f", "lam_g"],
            ["triu_hess_gamma_x_x"],
        )

    def _model_params(self, th):
        """The airship parameters (their units) from the scaled decision variables ``th``."""
        idx = [i for i, p in enumerate(self.free) if not p.is_bias]
        if not idx:
            return ca.DM.zeros(0)
        return ca.vertcat(*(th[i] * self.scale[i] for i in idx))

    # ------------------------------------------------------------------ solving
    def solver(self, options: Mapping | None = None) -> ca.Function:
        """The Ipopt solver of the problem with the Gauss–Newton Hessian (built once).

        Parameters
        ----------
        options : mapping, optional
            Ipopt options (without the ``ipopt.`` prefix) replacing the defaults
            (``tol = 1e-8``; ``acceptable_tol = 1e-4`` for 5 iterations in a row, which ends a
            crawl along a direction the data hardly determines; ``max_iter = 100``; silent).
        """
        key = tuple(sorted((options or {}).items()))
        cache = self.__dict__.setdefault("_solvers", {})
        if key not in cache:
            ipopt = {
                "tol": 1e-8,
                "acceptable_tol": 1e-4,
                "acceptable_iter": 5,
                "max_iter": 100,
                "print_level": 0,
                "sb": "yes",
            }
            ipopt.update(options or {})
            cache[key] = ca.nlpsol(
                "output_error",
                "ipopt",
                {"x": self.w, "f": 0.5 * ca.sumsqr(self.r), "g": self.g},
                {"hess_lag": self._hess, "print_time": False, "ipopt": ipopt},
            )
        return cache[key]

    def solve(
        self,
        start: np.ndarray | None = None,
        fix: Mapping[str, float] | None = None,
        options: Mapping | None = None,
    ) -> dict:
        """Solve; returns ``{"w", "cost", "status", "success", "iterations", "seconds"}``.

        Parameters
        ----------
        start : numpy.ndarray, optional
            A decision vector to start from (default :attr:`w0`).
        fix : mapping name -> value, optional
            Free parameters held at a value (their units) for this solve (profiles).
        options : mapping, optional
            Ipopt options (:meth:`solver`).
        """
        lbw, ubw = self.lbw.copy(), self.ubw.copy()
        for name, v in (fix or {}).items():
            j = self.names.index(name)
            lbw[j] = ubw[j] = v / self.scale[j]
        w0 = np.clip(self.w0 if start is None else start, lbw, ubw)
        solver = self.solver(options)
        tic = time.perf_counter()
        sol = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=0.0, ubg=0.0)
        seconds = time.perf_counter() - tic
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        return {
            "w": np.asarray(sol["x"]).ravel(),
            "cost": float(sol["f"]),
            "status": status,
            "success": status in ("Solve_Succeeded", "Solved_To_Acceptable_Level"),
            "iterations": int(stats.get("iter_count", -1)),
            "seconds": seconds,
        }

    def values(self, w: np.ndarray) -> np.ndarray:
        """The free parameters (their units) in the decision vector ``w``."""
        return np.asarray(w[: self.n_free]) * self.scale

    def node_states(self, w: np.ndarray, flight: int) -> np.ndarray:
        """The node states of flight ``flight`` (index) in the decision vector ``w``, shape
        ``(nx, nodes)``."""
        fl = self.flights[flight]
        return np.asarray(w[fl.var]).reshape((self.model.nx, -1), order="F")

    def weighted_residuals(self, w: np.ndarray, flight: int) -> np.ndarray:
        """The residuals ``(h + b − y) / σ`` of flight ``flight`` at the decision vector ``w``,
        shape ``(channels, samples)``."""
        fl = self.flights[flight]
        r = np.asarray(self.residuals(w)).ravel()[fl.res]
        return r.reshape((len(fl.channels), -1), order="F")


def _solver_error(result: dict) -> SolverError:
    return SolverError(
        f"identification did not converge: Ipopt {result['status']} after "
        f"{result['iterations']} iterations (cost {result['cost']:.6g})",
        status=result["status"],
    )
