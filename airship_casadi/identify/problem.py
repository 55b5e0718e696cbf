"""The output-error problem over one or several flight logs, by multiple shooting: its residuals,
their sensitivities in one call, and its Gauss–Newton solution.

For flight ``f`` with samples ``t_0 … t_N`` at period ``h``, commands ``u_k`` held over
``[t_k, t_k+1)`` and measurements ``y_k`` (sensor noise ``σ_c`` per channel ``c``), the model
``x' = f(x, u, 0; θ)`` (:class:`~airship_casadi.model.AirshipModel` with the free parameters
symbolic, calm air) is stepped by RK4 (``substeps`` steps per sample). The grid is cut into
shooting intervals of ``interval`` seconds; each interval starts from a node state ``s_i``, a
decision variable, and continuity ``Φ(s_i; θ) = s_{i+1}`` is a constraint. The problem is

    min_{θ, b, s}  ½ Σ_f Σ_k Σ_c ((h_c(x_k; θ) + b_c − y_{k,c}) / σ_c)²
    s.t.           continuity at every node,  bounds on θ,  fixed initial states held,

(the node states are not bounded: a full tank sits at its capacity), with ``h`` the measured
channels (states, or airspeed/alpha/beta/altitude) and ``b`` the sensor biases that are free.

Sensitivities. Each sample step carries, besides the state, its sensitivity ``S = ∂x/∂(s_i, θ̃)``
to the interval's node state and the model's parameters, by RK4
(:func:`~airship_casadi.settings.rk4_step`) on the variational equation ``Ṡ = f_x S + [0 f_θ]``
— the exact derivative of the RK4 map, with ``f_x``, ``f_θ`` from CasADi's AD of the model
(measured: 22.7k operations per sample with eight parameters, against 83.2k for forward AD
through the step in the 21 directions). The state directions the dynamics do not depend on (the
position) keep their unit sensitivity exactly and are not carried, nor are the biases (the
dynamics do not see them). The sample step is an MX RK4 around one SX Function of the model
(``OutputErrorProblem._flows``), the same for every log: with code generation on it is what is
compiled to C (:func:`~airship_casadi.codegen.compiled`; about 2 s of compiler CPU time, cached
by the airship, the free parameters and ``substeps``; the period is an input). Per log layout,
the residuals and their Jacobian (``ny × (nx + n_free)`` per sample) are a small SX Function of
the stepped state and sensitivity; an interval is one ``mapaccum`` of the step, all intervals of
a length one ``map``, evaluated by CasADi's virtual machine around the compiled step.
:attr:`sensitivities` gives, in one call, the residuals, the defects and each interval's
residual Jacobians and end-state Jacobian: an interval's defect depends only on its own node
state and the parameters, so :meth:`linearize` assembles ``JᵀJ``, ``Jᵀr`` and ``∂g/∂w`` sparse
from those blocks. Free parameters are scaled by the magnitude of their start values (a bias by
its channel's noise). The solver is :func:`~airship_casadi.identify.gauss_newton.gauss_newton`
or, on the same sensitivities, Ipopt (:mod:`~airship_casadi.identify.ipopt`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sps

from ..codegen import compiled
from ..errors import InputError, SolverError
from ..model import AirshipModel
from ..params import AirshipParams
from ..settings import CodegenLike, CodegenOptions, rk4_step
from .gauss_newton import Linearization, gauss_newton
from .ipopt import ipopt_solve
from .log import OUTPUT_CHANNELS, FlightLog
from .parameters import FreeParameter, free_parameters

__all__ = ["OutputErrorProblem", "Flight", "LONGITUDINAL_CHANNELS", "LATERAL_CHANNELS", "SOLVERS"]

#: The solvers of the problem: the constrained Gauss–Newton method (the default: faster, measured
#: in ``docs/identification.md``) and Ipopt with the same Gauss–Newton Hessian.
SOLVERS = ("gauss-newton", "ipopt")

#: Channels that see the longitudinal coefficients (CX, CZ, CM): one must be measured to free them.
LONGITUDINAL_CHANNELS = ("x", "z", "theta", "u", "w", "q", "alpha", "airspeed", "altitude")
#: Channels that see the lateral coefficients (CY, CL, CN).
LATERAL_CHANNELS = ("y", "phi", "psi", "v", "p", "r", "beta")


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
    con : slice
        Where its continuity defects sit in the defect vector (``nx × intervals``).
    """

    log: FlightLog
    nodes: np.ndarray
    channels: tuple[str, ...]
    sigma: np.ndarray
    fixed: tuple[str, ...]
    var: slice
    res: slice
    con: slice


@dataclass(frozen=True)
class _Group:
    """Shooting intervals of one length in one flight (or a flight's first sample, ``length``
    1 without defects): where their variables, residuals, defects and sensitivity blocks sit."""

    length: int
    nodes: np.ndarray  # (count, nx) indices of each interval's node state in w
    rows: np.ndarray  # (count, length * ny) indices of its residuals in r
    defects: np.ndarray | None  # (count, nx) indices of its defects in g
    R: slice  # its residual Jacobians in the output R
    E: slice | None  # its end-state Jacobians in the output E


class _Buffered:
    """A one-input Function evaluated into preallocated arrays (``Function.buffer``): no
    conversion through ``DM``, which costs more than a compiled interval sweep. The outputs are
    overwritten by the next call."""

    def __init__(self, fn: ca.Function):
        self._buf, self._eval = fn.buffer()
        self._out = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        for i, o in enumerate(self._out):
            self._buf.set_res(i, memoryview(o))

    def __call__(self, w: np.ndarray) -> list[np.ndarray]:
        self._w = np.ascontiguousarray(w, dtype=float)  # kept alive while the buffer points at it
        self._buf.set_arg(0, memoryview(self._w))
        self._eval()
        return self._out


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
    codegen : CodegenOptions, bool or "auto"
        Compile the sample step of the model, with and without its sensitivities, to C
        (:mod:`airship_casadi.codegen`; off by default): about 2 s of compilation once per
        airship, free-parameter set and ``substeps`` (cached), whatever the logs.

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
        codegen: CodegenLike = False,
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
        self.codegen = CodegenOptions.of(codegen)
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

    def _flows(self) -> tuple[ca.Function, ca.Function]:
        """The sample step of the dynamics, built (and compiled) once per problem:

        * ``flow(x, u, θ̃_m, h) -> x_next``: RK4 over one sample period ``h`` (``substeps``
          steps);
        * ``flow_sens(x, S, u, θ̃_m, h) -> (x_next, S_next)``: the same with the sensitivities
          ``S = ∂x/∂(s_dyn, θ̃_m)`` carried along by RK4 on the variational equation
          ``Ṡ = f_x S + [0 f_θ]`` (the exact derivative of the RK4 map),

        with ``θ̃_m`` the scaled free parameters of the model (not the biases). Both are MX RK4
        steps around one SX Function of the model, so the generated C holds the model once
        (compiled in about a second each) and is keyed by the airship, its free parameters and
        ``substeps`` only (the period is an input), not by a log's layout. Compiled, the SX
        Function is the variational right-hand side ``(x, S) -> [f, f_x S + [0 f_θ]]``; in the
        virtual machine it is ``(f, f_x, f_θ)`` and the products are MX (fewer instructions:
        measured 1.5× faster there, slower compiled), and ``flow`` is expanded to one SX
        expression (faster there than four calls).
        """
        if "_flow_fns" in self.__dict__:
            return self._flow_fns
        m = self.model
        nm, nd = len(self.model_free), len(self._dynamic)
        x, u, th = ca.SX.sym("x", m.nx), ca.SX.sym("u", m.nu), ca.SX.sym("th", nm)
        scale = np.array([s for p, s in zip(self.free, self.scale) if not p.is_bias])
        extra = [th * ca.DM(scale)] if nm else []
        xdot = m.f(x, u, ca.DM.zeros(m.nw), *extra)
        A, B = ca.jacobian(xdot, x), ca.jacobian(xdot, th)
        f = ca.Function("f", [x, u, th], [xdot])
        X, U, TH = ca.MX.sym("x", m.nx), ca.MX.sym("u", m.nu), ca.MX.sym("th", nm)
        S, H = ca.MX.sym("S", m.nx, nd + nm), ca.MX.sym("h")
        zero = ca.DM.zeros(m.nx, nd)

        def rk4(rhs, z0):
            z = z0
            for _ in range(self.substeps):
                z = rk4_step(rhs, z, H / self.substeps)
            return z

        x1 = rk4(lambda z, _s: f(z, U, TH), X)
        flow = ca.Function("flow", [X, U, TH, H], [x1], ["x", "u", "th", "h"], ["x_next"])

        def flow_sens(variational):
            z = rk4(variational, ca.horzcat(X, S))
            names = ["x", "S", "u", "th", "h"]
            return ca.Function(
                "flow_sens", [X, S, U, TH, H], [z[:, 0], z[:, 1:]], names, ["x_next", "S_next"]
            )

        Sx = ca.SX.sym("S", m.nx, nd + nm)
        var = ca.Function(
            "variational",
            [x, Sx, u, th],
            [ca.horzcat(xdot, ca.mtimes(A, Sx) + ca.horzcat(zero, B))],
        )
        sens = flow_sens(lambda z, _s: var(z[:, 0], z[:, 1:], U, TH))
        sens_c = compiled(sens, self.codegen)
        if sens_c is sens:  # the virtual machine: the products as MX
            rhs = ca.Function("rhs", [x, u, th], [xdot, A, B])

            def variational(z, _s):
                fx, A_, B_ = rhs(z[:, 0], U, TH)
                return ca.horzcat(fx, ca.mtimes(A_, z[:, 1:]) + ca.horzcat(zero, B_))

            sens_c = flow_sens(variational)
        flow_c = compiled(flow, self.codegen)
        self._flow_fns = (flow.expand() if flow_c is flow else flow_c, sens_c)
        return self._flow_fns

    def _steps(self, h: float, channels: Sequence[str], sigma: np.ndarray):
        """The one-sample steps of a log's channels, built once per (period, channels, noise)
        around :meth:`_flows`:

        * ``step(x, u, θ̃, y_next) -> (x_next, r_next)``: one sample, the weighted residual of
          the next sample;
        * ``sens_step(x, S, u, θ̃, y_next) -> (x_next, S_next, r_next, R_next)``: the same with
          the sensitivities ``S = ∂x/∂(s_dyn, θ̃_m)`` and ``R = ∂r/∂(s, θ̃)`` over every node
          state and parameter;
        * ``resid(x, u, θ̃, y) -> (r, R)``: the residual of a sample at a node and its Jacobian.
        """
        key = (float(h), tuple(channels), tuple(map(float, sigma)))
        cache = self.__dict__.setdefault("_step_cache", {})
        if key in cache:
            return cache[key]
        flow, flow_sens = self._flows()
        m = self.model
        ny = len(channels)
        xs, us = ca.SX.sym("x", m.nx), ca.SX.sym("u", m.nu)
        ths, ys = ca.SX.sym("th", self.n_free), ca.SX.sym("y", ny)
        B = ca.DM(self._bias_matrix(list(channels)))
        r = (
            self._measure(channels)(xs, us, self._model_params(ths))
            + ca.mtimes(B, ths * ca.DM(self.scale))
            - ys
        ) / ca.DM(np.array(sigma))
        names = ["x", "u", "th", "y"]
        res = ca.Function("res", [xs, us, ths, ys], [r], names, ["r"])
        R = ca.horzcat(ca.jacobian(r, xs), ca.jacobian(r, ths))
        resid = ca.Function("resid", [xs, us, ths, ys], [r, R], names, ["r", "R"])
        # the residual's Jacobian over (s, θ̃) through the carried S, in SX (P, Q select)
        Ss = ca.SX.sym("S", m.nx, self._P.shape[0])
        S_full = ca.mtimes(Ss, ca.DM(self._P)) + ca.DM(self._Q)
        R_chain = ca.mtimes(R[:, : m.nx], S_full) + ca.horzcat(ca.DM.zeros(ny, m.nx), R[:, m.nx :])
        observe = ca.Function("observe", [xs, Ss, us, ths, ys], [r, R_chain])
        x, u = ca.MX.sym("x", m.nx), ca.MX.sym("u", m.nu)
        th, y = ca.MX.sym("th", self.n_free), ca.MX.sym("y", ny)
        S = ca.MX.sym("S", m.nx, self._P.shape[0])
        th_m = th[[i for i, p in enumerate(self.free) if not p.is_bias]]
        x1 = flow(x, u, th_m, h)
        step = ca.Function("step", [x, u, th, y], [x1, res(x1, u, th, y)], names, ["x_next", "r"])
        x1, S1 = flow_sens(x, S, u, th_m, h)
        r1, R1 = observe(x1, S1, u, th, y)
        sens = ca.Function(
            "sens_step",
            [x, S, u, th, y],
            [x1, S1, r1, R1],
            ["x", "S", "u", "th", "y"],
            ["x_next", "S_next", "r", "R"],
        )
        cache[key] = (step, sens, resid)
        return cache[key]

    def _interval(self, key, length: int, sensitivities: bool) -> ca.Function:
        """One shooting interval of ``length`` samples from its node state ``s`` (the sample
        steps chained by ``mapaccum``, in the virtual machine around the compiled
        :meth:`_flows`): ``(s, U, θ̃, Y) -> (x_end, r)``, or with ``sensitivities``
        ``-> (x_end, E, r, R)`` with ``E = ∂x_end/∂(s, θ̃)`` and ``R`` the residuals' Jacobian
        (``ny × (nx + n_free)`` per sample, side by side)."""
        cache = self.__dict__.setdefault("_interval_cache", {})
        ckey = (key, length, sensitivities)
        if ckey in cache:
            return cache[ckey]
        step, sens, _ = self._steps(*key)
        m = self.model
        ny = len(key[1])
        s, th = ca.MX.sym("s", m.nx), ca.MX.sym("th", self.n_free)
        U, Y = ca.MX.sym("U", m.nu, length), ca.MX.sym("Y", ny, length)
        if sensitivities:
            S0 = ca.DM(self._P.T[: m.nx])  # ∂s/∂(s_dyn, θ̃_m) at the node: unit columns
            path, SS, r, R = sens.mapaccum(f"sens{length}", length, 2)(s, S0, U, th, Y)
            E = ca.mtimes(SS[:, -self._P.shape[0] :], ca.DM(self._P)) + ca.DM(self._Q)
            fn = ca.Function(
                f"interval_sens{length}",
                [s, U, th, Y],
                [path[:, -1], E, r, R],
                ["s", "U", "th", "Y"],
                ["x_end", "E", "r", "R"],
            )
        else:
            path, r = step.mapaccum(f"steps{length}", length)(s, U, th, Y)
            fn = ca.Function(
                f"interval{length}",
                [s, U, th, Y],
                [path[:, -1], r],
                ["s", "U", "th", "Y"],
                ["x_end", "r"],
            )
        cache[ckey] = fn
        return fn

    def _bias_matrix(self, channels: Sequence[str]) -> np.ndarray:
        """``B`` with ``y = h(x) + B p``: 1 where a free bias belongs to a channel."""
        B = np.zeros((len(channels), self.n_free))
        for j, p in enumerate(self.free):
            if p.is_bias and p.channel in channels:
                B[channels.index(p.channel), j] = 1.0
        return B

    def _sensitivity_layout(self) -> None:
        """Which state directions the dynamics depend on (``_dynamic``), and the matrices
        ``P``, ``Q`` with ``∂x/∂(s, θ̃) = S P + Q`` from the carried sensitivities ``S`` (the
        dynamic directions and the model's parameters; a bias has none): a direction the state
        derivative does not depend on (the position) keeps its unit sensitivity exactly
        (``Ṡ_j = f_x e_j = 0``)."""
        m = self.model
        x, u = ca.SX.sym("x", m.nx), ca.SX.sym("u", m.nu)
        p = ca.SX.sym("p", len(self.model_free))
        args = [x, u, ca.DM.zeros(m.nw)] + ([p] if self.model_free else [])
        sp = ca.jacobian(m.f(*args), x).sparsity()
        colind = np.asarray(sp.colind())
        self._dynamic = tuple(int(j) for j in np.flatnonzero(np.diff(colind)))
        nd, nc = len(self._dynamic), m.nx + self.n_free
        model_free = [j for j, p in enumerate(self.free) if not p.is_bias]
        P = np.zeros((nd + len(model_free), nc))
        P[np.arange(nd), list(self._dynamic)] = 1.0
        P[nd + np.arange(len(model_free)), m.nx + np.array(model_free, dtype=int)] = 1.0
        Q = np.zeros((m.nx, nc))
        for j in sorted(set(range(m.nx)) - set(self._dynamic)):
            Q[j, j] = 1.0
        self._P, self._Q = P, Q

    def _build(self, logs: list[FlightLog]) -> None:
        m = self.model
        lay = m.layout.state
        self._sensitivity_layout()
        nc = m.nx + self.n_free
        th = ca.MX.sym("th", self.n_free)
        blocks, res_blocks, g_blocks, R_out, E_out = [th], [], [], [], []
        res_s, g_s = [], []
        lbw, ubw, w0 = [], [], []
        for p, s in zip(self.free, self.scale):
            lbw.append(p.lower / s)
            ubw.append(p.upper / s)
            w0.append(p.value / s)
        flights, groups = [], []
        n_w, n_r, n_g, n_R, n_E = self.n_free, 0, 0, 0, 0
        for lg in logs:
            N = lg.t.size - 1
            M = max(1, round(self.interval / lg.period))
            nodes = np.unique(np.r_[np.arange(0, N, M), N])
            K = nodes.size - 1
            channels = lg.channels
            ny = len(channels)
            sigma = np.array([lg.noise_std[c] for c in channels])
            key = (float(lg.period), tuple(channels), tuple(map(float, sigma)))
            _, _, resid = self._steps(*key)
            S = ca.MX.sym(f"S_{len(flights)}", m.nx, K + 1)
            blocks.append(ca.vec(S))
            cmd = np.vstack([lg.commands[n] for n in m.control_names])  # nu x (N+1), by sample
            Y = np.vstack([lg.measured[c] for c in channels])  # ny x (N+1)
            # the residual of sample 0 at the first node, then interval by interval
            r0, R0 = resid(S[:, 0], cmd[:, 0], th, Y[:, 0])
            R_out.append(ca.vec(R0))
            groups.append(
                _Group(
                    length=1,
                    nodes=n_w + np.arange(m.nx)[None, :],
                    rows=n_r + np.arange(ny)[None, :],
                    defects=None,
                    R=slice(n_R, n_R + ny * nc),
                    E=None,
                )
            )
            n_R += ny * nc
            # full intervals of M samples, then the rest (the last interval): in time order
            X_end, R_parts, Xs_end, Rs_parts, first = [], [], [], [], 0
            for length, count in ((M, N // M), (N % M, 1)):
                if not (length and count):
                    continue
                cols = np.arange(first, first + length * count)
                args = (S[:, first // M : first // M + count], cmd[:, cols], th, Y[:, cols + 1])
                x_end, r = self._interval(key, length, False).map(count)(*args)
                xs_end, E, rs, R = self._interval(key, length, True).map(count)(*args)
                X_end.append(x_end)
                R_parts.append(r)
                Xs_end.append(xs_end)
                Rs_parts.append(rs)
                R_out.append(ca.vec(R))
                E_out.append(ca.vec(E))
                iv = first // M + np.arange(count)
                groups.append(
                    _Group(
                        length=length,
                        nodes=n_w + m.nx * iv[:, None] + np.arange(m.nx),
                        rows=n_r
                        + ny * (first + 1 + length * np.arange(count)[:, None])
                        + np.arange(length * ny),
                        defects=n_g + m.nx * iv[:, None] + np.arange(m.nx),
                        R=slice(n_R, n_R + ny * nc * length * count),
                        E=slice(n_E, n_E + m.nx * nc * count),
                    )
                )
                n_R += ny * nc * length * count
                n_E += m.nx * nc * count
                first += length * count
            res_blocks.append(ca.vec(ca.horzcat(r0, *R_parts)))
            g_blocks.append(ca.vec(ca.horzcat(*X_end) - S[:, 1:]))
            res_s.append(ca.vec(ca.horzcat(r0, *Rs_parts)))
            g_s.append(ca.vec(ca.horzcat(*Xs_end) - S[:, 1:]))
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
            flights.append(
                Flight(
                    lg,
                    nodes,
                    tuple(channels),
                    sigma,
                    fixed,
                    slice(n_w, n_w + m.nx * (K + 1)),
                    slice(n_r, n_r + ny * (N + 1)),
                    slice(n_g, n_g + m.nx * K),
                )
            )
            n_w += m.nx * (K + 1)
            n_r += ny * (N + 1)
            n_g += m.nx * K
        self.flights: tuple[Flight, ...] = tuple(flights)
        self._groups: tuple[_Group, ...] = tuple(groups)
        self.w = ca.vertcat(*blocks)
        self.r = ca.vertcat(*res_blocks)
        self.g = ca.vertcat(*g_blocks)
        self.lbw, self.ubw, self.w0 = np.array(lbw), np.array(ubw), np.array(w0)
        #: ``w -> (r, g)``: the weighted residuals and the continuity defects.
        self.residuals = ca.Function(
            "residuals", [self.w], [ca.densify(self.r), ca.densify(self.g)], ["w"], ["r", "g"]
        )
        #: ``w -> (r, g, R, E)``: the same with every interval's residual Jacobian ``R`` and
        #: end-state Jacobian ``E`` (with respect to its node state and the parameters), in one
        #: call; :meth:`linearize` assembles them.
        self.sensitivities = ca.Function(
            "sensitivities",
            [self.w],
            [ca.densify(ca.vertcat(*v)) for v in (res_s, g_s, R_out, E_out)],
            ["w"],
            ["r", "g", "R", "E"],
        )
        self._eval_residuals = _Buffered(self.residuals)
        self._eval_sensitivities = _Buffered(self.sensitivities)
        self._pattern()

    def _model_params(self, th):
        """The airship parameters (their units) from the scaled decision variables ``th``."""
        idx = [i for i, p in enumerate(self.free) if not p.is_bias]
        if not idx:
            return ca.DM.zeros(0)
        return ca.vertcat(*(th[i] * self.scale[i] for i in idx))

    def _pattern(self) -> None:
        """Row and column indices of the Hessian and constraint-Jacobian entries
        :meth:`linearize` fills, in the order it computes them (built once)."""
        th = np.arange(self.n_free)
        Hr, Hc, Gr, Gc = [], [], [], []
        for grp in self._groups:
            cols = np.hstack([grp.nodes, np.broadcast_to(th, (grp.nodes.shape[0], th.size))])
            self.__dict__.setdefault("_cols", []).append(cols)
            nc = cols.shape[1]
            Hr.append(np.broadcast_to(cols[:, :, None], (cols.shape[0], nc, nc)).ravel())
            Hc.append(np.broadcast_to(cols[:, None, :], (cols.shape[0], nc, nc)).ravel())
            if grp.defects is not None:
                d = grp.defects
                Gr.append(np.broadcast_to(d[:, :, None], (d.shape[0], d.shape[1], nc)).ravel())
                Gc.append(np.broadcast_to(cols[:, None, :], (d.shape[0], d.shape[1], nc)).ravel())
        for grp in self._groups:  # −I at the next node
            if grp.defects is not None:
                Gr.append(grp.defects.ravel())
                Gc.append((grp.nodes + self.model.nx).ravel())
        self._H_index = (np.concatenate(Hr), np.concatenate(Hc))
        self._G_index = (
            (np.concatenate(Gr), np.concatenate(Gc)) if Gr else (np.zeros(0, int), np.zeros(0, int))
        )

    @property
    def n_residuals(self) -> int:
        """Number of weighted residuals."""
        return self.r.numel()

    def evaluate(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The weighted residuals ``r`` and continuity defects ``g`` at ``w``."""
        r, g = self._eval_residuals(w)
        return r.copy(), g.copy()

    def linearize(self, w: np.ndarray) -> Linearization:
        """Residuals, defects, the Gauss–Newton Hessian ``JᵀJ``, the gradient ``Jᵀr`` and the
        constraint Jacobian at ``w``: one call of :attr:`sensitivities`, then each interval's
        blocks (its node state and the parameters) assembled sparse."""
        w = np.array(w, dtype=float).ravel()
        r, g, R, E = self._eval_sensitivities(w)
        r, g = r.copy(), g.copy()
        nx, nc = self.model.nx, self.model.nx + self.n_free
        grad = np.zeros(w.size)
        Hd, Gd = [], []
        for grp, cols in zip(self._groups, self._cols):
            count = cols.shape[0]
            ny = grp.rows.shape[1] // grp.length
            Rg = R[grp.R].reshape(count, grp.length, nc, ny).transpose(0, 1, 3, 2)
            Rg = Rg.reshape(count, grp.length * ny, nc)
            rg = r[grp.rows]
            Rt = Rg.transpose(0, 2, 1)
            Hd.append(np.matmul(Rt, Rg).ravel())
            np.add.at(grad, cols, np.matmul(Rt, rg[:, :, None])[:, :, 0])
            if grp.E is not None:
                Gd.append(E[grp.E].reshape(count, nc, nx).transpose(0, 2, 1).ravel())
        Gd += [-np.ones(grp.defects.size) for grp in self._groups if grp.defects is not None]
        n = w.size
        H = sps.csc_matrix((np.concatenate(Hd), self._H_index), shape=(n, n))
        G = sps.csc_matrix(
            (np.concatenate(Gd) if Gd else np.zeros(0), self._G_index), shape=(g.size, n)
        )
        return Linearization(w=w, r=r, g=g, grad=grad, H=H, G=G)

    # ------------------------------------------------------------------ solving
    def solve(
        self,
        start: np.ndarray | None = None,
        fix: Mapping[str, float] | None = None,
        options: Mapping | None = None,
        solver: str = "gauss-newton",
    ) -> dict:
        """Solve by Gauss–Newton (:func:`~airship_casadi.identify.gauss_newton.gauss_newton`)
        or Ipopt (:func:`~airship_casadi.identify.ipopt.ipopt_solve`, the same sensitivities);
        returns ``{"w", "cost", "status", "success", "iterations", "evaluations", "seconds",
        "linearization"}``.

        Parameters
        ----------
        start : numpy.ndarray, optional
            A decision vector to start from (default :attr:`w0`).
        fix : mapping name -> value, optional
            Free parameters held at a value (their units) for this solve (profiles).
        options : mapping, optional
            Solver options (:data:`~airship_casadi.identify.gauss_newton.DEFAULTS`; for Ipopt
            any Ipopt option, :data:`~airship_casadi.identify.ipopt.DEFAULTS`).
        solver : str
            One of :data:`SOLVERS`.
        """
        if solver not in SOLVERS:
            raise InputError(f"solver must be one of {list(SOLVERS)}, got {solver!r}")
        lbw, ubw = self.lbw.copy(), self.ubw.copy()
        for name, v in (fix or {}).items():
            j = self.names.index(name)
            lbw[j] = ubw[j] = v / self.scale[j]
        w0 = self.w0 if start is None else start
        if solver == "ipopt":
            return ipopt_solve(self, np.clip(w0, lbw, ubw), lbw, ubw, options)
        res = gauss_newton(self, w0, lbw, ubw, options, border=np.arange(self.n_free))
        return {
            "w": res.w,
            "cost": res.cost,
            "status": res.status,
            "success": res.success,
            "iterations": res.iterations,
            "evaluations": res.evaluations,
            "seconds": res.seconds,
            "linearization": res.linearization,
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
        r = self.evaluate(w)[0][fl.res]
        return r.reshape((len(fl.channels), -1), order="F")


def _solver_error(result: dict, solver: str = "gauss-newton") -> SolverError:
    name = "Gauss-Newton" if solver == "gauss-newton" else "Ipopt"
    return SolverError(
        f"identification did not converge: {name} {result['status']} after "
        f"{result['iterations']} iterations (cost {result['cost']:.6g})",
        status=result["status"],
    )
