"""Direct multiple shooting: an integrator from node to node, mapped over the intervals.

:class:`MultipleShooting` (the transcription) integrates each control interval of length ``dt``
(s) from its node state with the controls held (zero-order hold) and requires the result to equal
the next node state. The interval integrator (:class:`IntervalIntegrator`) is fixed-step RK4
(sub-steps of at most ``rk4_max_step``; explicit, so stable only for steps below 1.2 s on the
AS500's heave mode) or CVODES (about 45x slower per Ipopt iteration). ``Function.map(N)``
evaluates all intervals at once, so building the NLP costs the same for any N.

The RK4 interval comes in two equivalent forms (same arithmetic, results equal to round-off),
both built from ONE SX Function ``rk4_step`` (one RK4 step):

* ``inline=True`` (``interval="inline"``): the sub-steps inlined into one SX Function (fastest
  in CasADi's virtual machine), whose size, and the size of the C code generated from its
  derivatives, grows with the sub-steps;
* ``inline=False`` (``interval="calls"``): an MX Function calling ``rk4_step`` once per sub-step
  (``rk4_step.mapaccum``), so its derivatives call the derivatives of one step and the generated
  C code (and its compile time) no longer grows with the sub-steps: the form to compile.

The wind (NED, ``[Wx, Wy, Wz, dWx, dWy, dWz]``, m/s and m/s^2) is given per interval as its
samples at the RK4 stage times ``t0 + j dt / (2 substeps)``, j = 0 … 2 substeps (a matrix
``nw x (2 substeps + 1)``), so a previewed gust enters the plan exactly where the integrator
looks at it. A calm preview and a fixed interval length are built into the interval Function as
constants. A wind field that depends on position is evaluated inside the dynamics at each stage's
state (:func:`in_field`); the interval then takes the stage *times* (``1 x (2 substeps + 1)``,
s) as its ``wind`` input, and CVODES integrates the field in time too.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..codegen import compiled
from ..errors import InputError
from ..model import AirshipModel
from ..settings import CodegenLike, IntegratorLike, IntegratorOptions, rk4_step
from ..wind_input import held_wind_input
from .reduction import reduced_dynamics
from .transcription import Intervals, Transcription

__all__ = [
    "INTERVAL_FORMS",
    "SHOOTING_INTEGRATOR",
    "stage_times",
    "IntervalIntegrator",
    "MultipleShooting",
    "in_field",
]

#: Forms of the RK4 interval Function (``MultipleShooting(interval=...)``): the sub-steps inlined
#: into one SX Function, or an MX Function calling one SX RK4 step per sub-step.
INTERVAL_FORMS: tuple[str, ...] = ("inline", "calls")
#: The shooting integrator by default: RK4 with steps of at most 1 s (stable on the AS500's
#: fastest mode, eigenvalue about -2.4 1/s, which bounds RK4 steps to h < 1.2 s).
SHOOTING_INTEGRATOR = IntegratorOptions(method="rk4", rk4_max_step=1.0)


def in_field(dynamics: ca.Function, held_wind: ca.Function) -> ca.Function:
    """``(x, u, t) -> outputs`` of ``dynamics(x, u, wind)`` with the wind input
    ``held_wind(x, t)`` (a field at the state; :func:`~airship_casadi.wind_input.held_wind_input`),
    ``t`` in s (SX)."""
    x = ca.SX.sym("x", dynamics.size1_in(0))
    u = ca.SX.sym("u", dynamics.size1_in(1))
    t = ca.SX.sym("t")
    out = dynamics(x, u, held_wind(x, t))
    return ca.Function(
        f"{dynamics.name()}_in_field",
        [x, u, t],
        list(out),
        ["x", "u", "t"],
        dynamics.name_out(),
    )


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
    integrator : IntegratorOptions or None
        ``method="rk4"`` (default, ``None``) or ``"cvodes"`` (with its ``rtol``, ``atol`` and
        ``max_steps``). CVODES holds the wind at the interval's first sample and so supports
        only wind that is constant within each interval.
    free_controls, u_fixed : names of the control inputs of ``step`` (default all); the others
        are the constants ``u_fixed`` (nu,) built into the Function.
    states, x_fixed : names of the states integrated (default all); the others are held at
        ``x_fixed`` (nx,).
    inline : bool
        RK4 only: ``True`` (default) inlines the ``substeps`` RK4 steps into one SX Function;
        ``False`` builds an MX Function calling the one-step SX Function ``rk4_step``
        ``substeps`` times (compiles in a time independent of ``substeps``; see the module doc).
    field : WindField or None
        A wind field that depends on position, evaluated at each stage's state; the ``wind``
        input of ``step`` is then the stage times (``1 x (2 substeps + 1)``, s). None: the wind
        input is the model's wind input at the stage times (``nw x (2 substeps + 1)``).

    Attributes: ``step`` (the interval Function ``(x0, u, wind, dt) -> xf``), ``rk4_step`` (RK4
    only: the one-step SX Function both forms are built from), ``f`` (the reduced dynamics,
    :func:`~airship_casadi.ocp.reduction.reduced_dynamics`), ``method`` (``"rk4"`` or
    ``"cvodes"``).
    """

    def __init__(
        self,
        model: AirshipModel,
        substeps: int,
        integrator: IntegratorOptions | None = None,
        free_controls: Sequence[str] | None = None,
        u_fixed=None,
        states: Sequence[str] | None = None,
        x_fixed=None,
        inline: bool = True,
        field=None,
    ):
        options = SHOOTING_INTEGRATOR if integrator is None else integrator
        if not isinstance(options, IntegratorOptions):
            raise InputError(
                f"integrator must be an IntegratorOptions or None, got {type(options).__name__}"
            )
        if int(substeps) != substeps or substeps < 1:
            raise InputError(f"substeps must be an integer >= 1, got {substeps!r}")
        if not isinstance(inline, (bool, np.bool_)):
            raise InputError(f"inline must be True or False, got {inline!r}")
        self.inline = bool(inline)
        self.model = model
        self.substeps = int(substeps)
        self.options = options
        self.method = options.method
        self.n_wind_samples = 2 * self.substeps + 1
        self.free_controls = tuple(model.control_names if free_controls is None else free_controls)
        self.states = tuple(model.state_names if states is None else states)
        x_fixed = np.zeros(model.nx) if x_fixed is None else x_fixed
        self.f = reduced_dynamics(
            model,
            self.states,
            self.free_controls,
            x_fixed,
            np.zeros(model.nu) if u_fixed is None else u_fixed,
        )
        self.spatial = field is not None
        #: rows of one wind sample: the wind input, or the time with a field
        self.wind_rows = 1 if self.spatial else model.nw
        if self.spatial:
            self.f = in_field(self.f, held_wind_input(model, field, self.states, x_fixed))
        sym = ca.SX if self.method == "cvodes" or self.inline else ca.MX
        x = sym.sym("x", len(self.states))
        u = sym.sym("u", len(self.free_controls))
        wind = sym.sym("wind", self.wind_rows, self.n_wind_samples)
        dt = sym.sym("dt")
        if self.method == "rk4":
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

    def _rk4_step(self) -> ca.Function:
        """One classical RK4 step ``(x, u, w0, wm, w1, h) -> x(t + h)`` as an SX Function; ``w0``,
        ``wm``, ``w1``: the wind (nw,) at the step's start, midpoint and end; ``h`` (s)."""
        nw = self.wind_rows
        x, u = ca.SX.sym("x", len(self.states)), ca.SX.sym("u", len(self.free_controls))
        w0, wm, w1, h = (
            ca.SX.sym("w0", nw),
            ca.SX.sym("wm", nw),
            ca.SX.sym("w1", nw),
            ca.SX.sym("h"),
        )

        wind = {0.0: w0, 0.5: wm, 1.0: w1}

        def f(x, s):
            return self.f(x, u, wind[s])[0]

        return ca.Function(
            "rk4_step",
            [x, u, w0, wm, w1, h],
            [rk4_step(f, x, h)],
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
        if self.spatial:  # the field at the state and the time t0 + tau dt
            tau = ca.SX.sym("tau")
            ode = {"x": x, "p": p, "t": tau, "ode": dt * self.f(x, u, first + tau * dt)[0]}
        integ = ca.integrator(
            "cvodes_interval",
            "cvodes",
            ode,
            0.0,
            1.0,
            {
                "abstol": self.options.atol,
                "reltol": self.options.rtol,
                "max_num_steps": self.options.max_steps,
            },
        )
        xm = ca.MX.sym("x", x.numel())
        um = ca.MX.sym("u", u.numel())
        wm = ca.MX.sym("wind", self.wind_rows, self.n_wind_samples)
        dtm = ca.MX.sym("dt")
        xf = integ(x0=xm, p=ca.vertcat(um, wm[:, 0], dtm))["xf"]
        return ca.Function(
            "cvodes_interval", [xm, um, wm, dtm], [xf], ["x0", "u", "wind", "dt"], ["xf"]
        )

    def mapped(
        self, n_intervals: int, threads: int = 1, codegen: CodegenLike = False
    ) -> ca.Function:
        """``step`` mapped over ``n_intervals`` (inputs as columns), evaluated serially or, with
        ``threads`` > 1, on that many threads (the intervals are independent).

        ``codegen``: the step compiled when code generation is on, and when it is off the
        compiled step that an earlier run left in the cache, if any (never compiled then:
        :func:`~airship_casadi.codegen.compiled` with ``lookup``); a compiled step is mapped
        serially (it runs about five times faster than the virtual machine's on the threads).
        The step, not the map, is compiled and checked: the cache's test evaluation costs one
        interval, not N."""
        step = compiled(self.step, codegen, lookup=True)
        if threads > 1 and step is self.step:
            return step.map(int(n_intervals), "thread", int(threads))
        return step.map(int(n_intervals))

    def rollout(self, x0, controls, wind_samples, dt) -> np.ndarray:
        """Integrate interval by interval: kept states at the N+1 nodes, shape
        ``(N+1, len(states))``.

        ``x0``: kept states; ``controls``: free controls ``(N, n_free)``;
        ``wind_samples``: ``(N, wind_rows, 2 substeps + 1)``; ``dt`` (s).
        """
        xs = [np.asarray(x0, dtype=float).ravel()]
        for k in range(len(controls)):
            xs.append(np.asarray(self.step(xs[-1], controls[k], wind_samples[k], dt)).ravel())
        return np.array(xs)


def _shooting_options(integrator: IntegratorLike) -> IntegratorOptions:
    """``integrator`` as options: None (:data:`SHOOTING_INTEGRATOR`), an IntegratorOptions, or a
    mapping of its fields over :data:`SHOOTING_INTEGRATOR`."""
    if integrator is None:
        return SHOOTING_INTEGRATOR
    if isinstance(integrator, Mapping):
        fields = IntegratorOptions.__dataclass_fields__
        unknown = sorted(set(integrator) - set(fields))
        if unknown:
            raise InputError(f"unknown integrator option(s) {unknown}; options are {list(fields)}")
        return dataclasses.replace(SHOOTING_INTEGRATOR, **integrator)
    return IntegratorOptions.of(integrator)


@dataclass(frozen=True)
class MultipleShooting(Transcription):
    """Direct multiple shooting: each control interval integrated from its node (module doc).

    Parameters
    ----------
    integrator : IntegratorOptions, mapping or None
        The interval integrator: ``method="rk4"`` with steps of at most ``rk4_max_step`` (s), or
        ``"cvodes"`` with ``rtol``, ``atol``, ``max_steps``. ``None``: :data:`SHOOTING_INTEGRATOR`
        (RK4, steps <= 1 s); a mapping of fields is applied over it, e.g. ``{"method":
        "cvodes"}`` or ``{"rk4_max_step": 0.5}``.
    interval : str or None
        Form of the RK4 interval Function, one of :data:`INTERVAL_FORMS`: ``"inline"`` (fastest
        in the virtual machine) or ``"calls"`` (the form to compile). ``None``: ``"calls"`` when
        the NLP is compiled, else ``"inline"``. Both give the same iterates (to round-off);
        CVODES ignores it.

    Examples
    --------
    >>> MultipleShooting().describe()
    'multiple shooting, RK4 steps <= 1 s'
    >>> MultipleShooting(integrator={"method": "cvodes"}).describe()
    'multiple shooting, CVODES (rtol 1e-09, atol 1e-09)'
    """

    integrator: IntegratorLike = None
    interval: str | None = None
    name = "shooting"

    def __post_init__(self) -> None:
        object.__setattr__(self, "integrator", _shooting_options(self.integrator))
        if self.interval is not None and self.interval not in INTERVAL_FORMS:
            raise InputError(
                f"interval must be one of {list(INTERVAL_FORMS)} or None, got {self.interval!r}"
            )

    def describe(self) -> str:
        """One line naming the integrator (e.g. ``'multiple shooting, RK4 steps <= 1 s'``)."""
        opts = self.integrator
        if opts.method == "rk4":
            return f"multiple shooting, RK4 steps <= {opts.rk4_max_step:g} s"
        return f"multiple shooting, CVODES (rtol {opts.rtol:g}, atol {opts.atol:g})"

    def substeps(self, problem) -> int:
        """RK4 steps per interval of ``problem``: ``ceil(longest interval / rk4_max_step)``
        (1 for CVODES)."""
        if self.integrator.method != "rk4":
            return 1
        return max(1, math.ceil(problem.max_interval / self.integrator.rk4_max_step - 1e-9))

    def form(self, codegen: bool = False) -> str:
        """The RK4 interval form used (``interval``, or its default for ``codegen``)."""
        return self.interval or ("calls" if codegen else "inline")

    def interval_integrator(self, problem, form: str = "inline") -> IntervalIntegrator:
        """The :class:`IntervalIntegrator` of ``problem`` (kept states, free controls) in the
        RK4 ``form`` (one of :data:`INTERVAL_FORMS`)."""
        return IntervalIntegrator(
            problem.model,
            self.substeps(problem),
            self.integrator,
            problem.free_controls,
            problem.u0,
            problem.states,
            problem.x0,
            inline=form == "inline",
            field=problem.field if problem.spatial_wind else None,
        )

    def wind_fractions(self, problem) -> np.ndarray:
        """Times of the wind samples as fractions of an interval of ``problem`` (the RK4 stage
        times)."""
        n = self.substeps(problem)
        return np.arange(2 * n + 1) / (2 * n)

    def discretize(self, problem, codegen: bool = False) -> Intervals:
        """The shooting intervals of ``problem`` (see
        :class:`~airship_casadi.ocp.transcription.Intervals`); ``codegen`` picks the default
        RK4 form."""
        form = self.form(codegen)
        integ = self.interval_integrator(problem, form)
        fractions = self.wind_fractions(problem)
        if integ.method == "cvodes" and problem.wind is not None and not problem.spatial_wind:
            t = stage_times(problem.node_times[:-1], problem.horizon / problem.N, integ.substeps)
            if np.ptp(problem.wind_at(t.ravel()).reshape(t.shape + (-1,)), axis=1).max() > 0:
                raise InputError(
                    "integrator 'cvodes' holds the wind constant within an interval; "
                    "use integrator method 'rk4' for a time-varying wind"
                )
        sym = ca.SX if form == "inline" and integ.method == "rk4" else ca.MX
        na, nf = len(problem.states), len(problem.free_controls)
        x, u, internal = sym.sym("x", na), sym.sym("u", nf), sym.sym("internal", 0)
        inputs, names = [x, u, internal], ["x", "u", "internal"]
        if problem.free_final_time:
            dt = sym.sym("dt")
            inputs.append(dt)
            names.append("dt")
        else:
            dt = problem.horizon / problem.N
        if problem.wind is not None:
            wind = sym.sym("wind", problem.wind_rows, fractions.size)
            inputs.append(wind)
            names.append("wind")
        else:
            wind = ca.DM.zeros(problem.model.nw, fractions.size)
        sx, su = problem.state_scales, problem.control_scales
        x_end = integ.step(x * sx, u * su, wind, dt) / sx
        function = ca.Function(
            "shooting_interval", inputs, [x_end, sym(0, 1)], names, ["x_end", "residual"]
        )
        return Intervals(function, np.zeros(0), fractions, [], [])

    def rollout(
        self, problem, free_controls: np.ndarray | None = None, horizon: float | None = None
    ) -> np.ndarray:
        """Full states at the nodes ``(N+1, nx)`` of ``problem`` integrated by this
        transcription's integrator from the start, with the wind at the nominal times.

        ``free_controls`` ``(N, n_free)``; default: held at ``u0`` (the uncompensated flight);
        ``horizon``: final time (s; default the problem's)."""
        T = problem.horizon if horizon is None else float(horizon)
        if free_controls is None:
            free_controls = np.tile(problem.u0[problem.free_indices], (problem.N, 1))
        integ = self.interval_integrator(problem, "inline")
        t = stage_times(np.linspace(0.0, T, problem.N + 1)[:-1], T / problem.N, integ.substeps)
        wind = problem.wind_samples(t.ravel()).reshape(t.shape + (-1,)).transpose(0, 2, 1)
        xa = integ.rollout(problem.x0[problem.state_indices], free_controls, wind, T / problem.N)
        return problem.embed(xa)
