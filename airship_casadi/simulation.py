"""Simulation of an ``AirshipModel`` with CasADi integrators: :class:`Simulator` and
:func:`simulate`.

How a run is integrated:

* Control schedules (steps, ramps, tables) and wind profiles are CasADi expressions of time with
  their numbers as parameters, evaluated inside the integrator: a gust is resolved by the
  step-size control, not sampled. Their non-smooth times (gust edges, steps, ramp corners) are
  added to the integration grid; the result is reported on the caller's grid.
* A wind field W(p, t) (:mod:`airship_casadi.wind.fields`; a profile is the field that does not
  depend on position) is evaluated at the CV position of the integrated state: the model's wind
  input is W there and its rate along the flight ``∂W/∂t + (∂W/∂p) V_g``
  (:mod:`airship_casadi.wind_input`), and the gradient for a model with the hull-gradient term.
  The wind channels of the result are that input along the computed path.
* CVODES: one integrator call per *smooth segment* (between non-smooth input times and changes of
  the piecewise-constant controls), in normalised time ``tau = (t - a) / L`` with the segment's
  start ``a`` and length ``L`` as parameters. CVODES is restarted at every segment start (a
  multistep method must not step across a jump of the right-hand side), and a segment's
  integrator depends only on the relative positions of its output times, so equal grids reuse it.
  Integrators are built once per (model, options, relative grid, input structure) and cached on
  the :class:`Simulator`; :func:`simulate` keeps one ``Simulator`` per (model, options).
* RK4: fixed steps (at most ``rk4_max_step``, evenly per interval), all intervals in one
  ``Function.mapaccum`` call.
* Code generation (``codegen=True`` or ``"auto"``, :mod:`airship_casadi.codegen`): CVODES calls
  the segment's right-hand side and its Jacobian as compiled C (the DAE is an MX expression
  calling the compiled Function); RK4 calls one compiled RK4 step (four stages) per sub-step.
  The derived outputs of the result are evaluated compiled as well (always through
  :class:`~airship_casadi.batch.BatchEvaluator`). The compiled libraries are cached on disk,
  keyed by the Function, so only the first run of a (model, input structure) compiles. The
  arithmetic is the same as the SX path's (results agree to rounding; identical here).
* A tank running dry is handled by the model (its flow and engines fade out over the last
  ``dry_threshold`` kg); the run simply continues with zero thrust.

Failures: if the integrator fails, a state turns non-finite or theta reaches the Euler
singularity (+-90 deg), the failed segment is repeated interval by interval to find where; a
:class:`SolverError` names the time, the channels and what was tried. With ``allow_partial=True``
the computed part is returned instead, labelled ``partial``.

Altitude out of range: with an atmosphere that is defined on a range of altitudes (the standard
atmosphere to 32 km, a table between its rows; ``model.altitude_range``), a state whose altitude
leaves it is an *event*: the run stops at the last output time inside the range and is returned
labelled ``partial`` (whatever ``allow_partial`` says), with the event
``{"event": "altitude out of range", "t", "t_next", "why"}`` in ``meta["events"]``; no output
beyond the range, where the atmosphere would be extrapolated, is reported.
"""

from __future__ import annotations

import itertools
import re
import weakref
from collections.abc import Hashable, Sequence

import casadi as ca
import numpy as np

from . import interrupts
from .batch import BatchEvaluator
from .codegen import compiled, in_cache
from .errors import InputError, SolverError
from .model import FLOW_ROUNDOFF, AirshipModel
from .schedules import ControlSchedule
from .settings import CodegenLike, CodegenOptions, IntegratorLike, IntegratorOptions, rk4_step
from .trajectory import Trajectory
from .wind.fields import WindField, as_field
from .wind_input import wind_input

__all__ = ["simulate", "Simulator", "simulator_for", "output_channels"]

_AXES = "xyz"
#: Why a run stopped when its altitude left the atmosphere's range (an event, not a failure).
_OUT_OF_RANGE = (
    "the altitude left the atmosphere's range: -z = {altitude:.6g} m outside [{lo:g}, {hi:g}] m "
    "(no number is extrapolated)"
)
#: The name of the (compiled) RK4 step Function: its libraries in the codegen cache.
_RK4_STEP = "rk4_step"
#: Outputs with one column per tank (or per ballonet, ``air_flow``).
_PER_TANK = ("fuel_cm", "fuel_cm_dot", "fuel_cm_ddot", "fuel_flow", "air_flow")


def output_channels(model: AirshipModel) -> list[tuple[str, str, int, int]]:
    """Flattened derived outputs of ``model`` (an :class:`AirshipModel`):
    ``(channel, output, row, col)`` for every scalar of ``model.outputs``, named as in
    :mod:`airship_casadi.trajectory`."""
    out = []
    for i, name in enumerate(model.output_names):
        rows, cols = model.outputs.size_out(i)
        if name == "inertia":
            out += [
                (f"inertia_{_AXES[r]}{_AXES[c]}", name, r, c)
                for r in range(rows)
                for c in range(cols)
            ]
        elif name == "thrust":  # one column per engine, by name
            out += [(f"thrust_{e.name}", name, 0, c) for c, e in enumerate(model.params.engines)]
        elif name in _PER_TANK and rows == 1:
            out += [(f"{name}_{c + 1}", name, 0, c) for c in range(cols)]
        elif name in _PER_TANK:
            out += [
                (f"{name}_{c + 1}_{_AXES[r]}", name, r, c) for c in range(cols) for r in range(rows)
            ]
        elif rows == 1:
            out.append((name, name, 0, 0))
        else:
            out += [(f"{name}_{_AXES[r]}", name, r, 0) for r in range(rows)]
    return out


def _as_grid(t_grid) -> np.ndarray:
    t = np.asarray(t_grid, dtype=float).ravel()
    if t.size < 2:
        raise InputError(f"t_grid must hold at least 2 times (s), got {t.size}")
    if not np.all(np.isfinite(t)):
        raise InputError("t_grid must be finite")
    if np.any(np.diff(t) <= 0):
        raise InputError("t_grid must increase strictly")
    return t


class Simulator:
    """Integrates one :class:`AirshipModel` with fixed integrator options; reusable across runs.

    ``Simulator(model).run(x0, t_grid, controls, wind)`` returns a :class:`Trajectory`.
    ``controls``: ``None`` (all zero), a control vector (``nu``, constant), an array
    ``(len(t_grid) - 1, nu)`` (piecewise constant per grid interval), a
    :class:`~airship_casadi.schedules.ControlSchedule`, or a dict ``{name: number | Schedule}``.
    ``wind``: ``None`` (calm), a :class:`~airship_casadi.wind.fields.WindField`, a
    :class:`~airship_casadi.wind.WindProfile`, or a steady NED velocity (m/s). Units SI, angles in
    radians.

    Parameters
    ----------
    model : AirshipModel
        The model to integrate.
    integrator : IntegratorOptions or mapping, optional
        How to integrate (:class:`~airship_casadi.settings.IntegratorOptions`; default CVODES
        with rtol = atol = 1e-9).
    codegen : CodegenOptions, bool or "auto"
        Compile the right-hand side, its Jacobian and the outputs
        (:class:`~airship_casadi.settings.CodegenOptions`; default off).
    lookup : bool
        With code generation off: the integrator's functions (the right-hand side and its
        Jacobian, the RK4 step) compiled where an earlier run with code generation on left them
        in the cache (:func:`~airship_casadi.codegen.compiled` ``lookup``); nothing is compiled.
        Default off.
    """

    def __init__(
        self,
        model: AirshipModel,
        integrator: IntegratorLike = None,
        codegen: CodegenLike = False,
        lookup: bool = False,
    ):
        if not isinstance(model, AirshipModel):
            raise TypeError(f"model must be an AirshipModel, got {type(model).__name__}")
        self.model = model
        self.options = IntegratorOptions.of(integrator)
        self.codegen = CodegenOptions.of(codegen)
        self.lookup = bool(lookup)
        # integrators and the (compiled) Functions they call, by input structure
        self._integrators: dict[Hashable, object] = {}
        self._channels = output_channels(model)
        self._outputs: BatchEvaluator | None = None  # the derived outputs, built on first use

    # ------------------------------------------------------------------ integrator construction
    def _cached(self, key: Hashable, build):
        if key not in self._integrators:
            self._integrators[key] = build()
        return self._integrators[key]

    def _compiled(self, fn: ca.Function, with_jacobian: bool) -> tuple[ca.Function, type]:
        """``fn`` compiled as the ``codegen`` option says, and the symbol type to call it with: MX
        for a compiled (external) Function, SX otherwise (then the call inlines ``fn``, as without
        codegen)."""
        fc = compiled(fn, self.codegen, with_jacobian=with_jacobian, lookup=self.lookup)
        return fc, (ca.MX if fc.class_name() == "External" else ca.SX)

    @staticmethod
    def _inputs_key(control: ControlSchedule, wind: WindField) -> tuple:
        return control.structure(), wind.structure(), wind.params().size

    def _wind_input(self, wind: WindField) -> ca.Function:
        """``wind_input(x, t, tb, p_w) -> wind``: the model's wind input from the field at the
        state (:func:`~airship_casadi.wind_input.wind_input`)."""
        key = ("wind_input", wind.structure(), wind.params().size)
        return self._cached(key, lambda: wind_input(self.model, wind))

    def _rhs(self, control: ControlSchedule, wind: WindField) -> ca.Function:
        """``rhs(x, t, tb, u_pc, p_c, p_w) -> xdot``: the model with the inputs as functions of
        time (the wind, of the state's position and time)."""

        def build():
            m = self.model
            x, t, tb = ca.SX.sym("x", m.nx), ca.SX.sym("t"), ca.SX.sym("tb")
            u_pc = ca.SX.sym("u_pc", m.nu)
            p_c = ca.SX.sym("p_c", control.params().size)
            p_w = ca.SX.sym("p_w", wind.params().size)
            w_in = self._wind_input(wind)(x, t, tb, p_w)
            xdot = m.f(x, u_pc + control.expr(t, p_c, tb), w_in)
            return ca.Function("rhs", [x, t, tb, u_pc, p_c, p_w], [xdot])

        return self._cached(("rhs", *self._inputs_key(control, wind)), build)

    def _segment_ode(self, control: ControlSchedule, wind: WindField) -> tuple[ca.Function, type]:
        """``segment_ode(x, tau, [a, L, tb, u_pc, p_c, p_w]) = L * rhs(x, a + L * tau, …)``
        (possibly compiled, with its Jacobian) and the symbol type to call it with (see
        :meth:`_compiled`)."""

        def build():
            m = self.model
            x, tau, a, L, tb = (
                ca.SX.sym("x", m.nx),
                ca.SX.sym("tau"),
                ca.SX.sym("a"),
                ca.SX.sym("L"),
                ca.SX.sym("tb"),
            )
            u_pc = ca.SX.sym("u_pc", m.nu)
            p_c = ca.SX.sym("p_c", control.params().size)
            p_w = ca.SX.sym("p_w", wind.params().size)
            ode = L * self._rhs(control, wind)(x, a + L * tau, tb, u_pc, p_c, p_w)
            fn = ca.Function("segment_ode", [x, tau, ca.vertcat(a, L, tb, u_pc, p_c, p_w)], [ode])
            return self._compiled(fn, with_jacobian=True)

        return self._cached(("segment_ode", *self._inputs_key(control, wind)), build)

    def _rk4_step(self, control: ControlSchedule, wind: WindField) -> tuple[ca.Function, type]:
        """One RK4 step ``(x, [t; dt; tb; u_pc], [p_c; p_w]) -> x(t + dt)`` (possibly compiled) and
        the symbol type to call it with (see :meth:`_compiled`)."""

        def build():
            m = self.model
            rhs = self._rhs(control, wind)
            nc = control.params().size
            x = ca.SX.sym("x", m.nx)
            q = ca.SX.sym("q", 3 + m.nu)
            p = ca.SX.sym("p", nc + wind.params().size)
            ti, dt, tb, u_pc = q[0], q[1], q[2], q[3:]
            f = lambda xx, s: rhs(xx, ti + s * dt, tb, u_pc, p[:nc], p[nc:])  # noqa: E731
            return self._compiled(
                ca.Function(_RK4_STEP, [x, q, p], [rk4_step(f, x, dt)]),
                with_jacobian=False,
            )

        return self._cached(("rk4_step", *self._inputs_key(control, wind)), build)

    def _cvodes(
        self, tau: tuple[float, ...], control: ControlSchedule, wind: WindField
    ) -> ca.Function:
        """CVODES over one smooth segment ``[a, a + L]`` in normalised time ``tau = (t - a) / L``,
        output at ``tau``; parameters ``[a, L, tb, u_pc, p_c, p_w]``."""

        def build():
            opt = self.options
            seg, sym = self._segment_ode(control, wind)
            xs, ts, ps = (
                sym.sym("x", seg.size1_in(0)),
                sym.sym("tau"),
                sym.sym("p", seg.size1_in(2)),
            )
            dae = {"x": xs, "t": ts, "p": ps, "ode": seg(xs, ts, ps)}
            # csparse: with the default dense QR, the structurally non-zero but numerically zero
            # wind-parameter entries of the Jacobian made CVODES take ~25x more steps
            # (bench/README.md)
            return ca.integrator(
                "sim",
                "cvodes",
                dae,
                0.0,
                list(tau),
                {
                    "abstol": opt.atol,
                    "reltol": opt.rtol,
                    "max_num_steps": int(opt.max_steps),
                    "linear_solver": "csparse",
                    # a failure is reported once, by SolverError, not as CVODES's own text or a
                    # warning per failed right-hand-side evaluation of a diverging run
                    "disable_internal_warnings": True,
                    "show_eval_warnings": False,
                },
            )

        return self._cached(("cvodes", tau, *self._inputs_key(control, wind)), build)

    def _rk4(
        self, n_intervals: int, n_sub: int, control: ControlSchedule, wind: WindField
    ) -> ca.Function:
        """Fixed-step RK4, ``n_sub`` steps per interval, all intervals in one ``mapaccum`` call:
        ``(x0, [t_k; h_k; tb_k; u_pc_k] per interval, [p_c; p_w]) -> states at the interval
        ends``."""

        def build():
            step, sym = self._rk4_step(control, wind)
            # one output interval [t0, t0 + h] of n_sub steps: SX inlines them, MX calls the
            # compiled step
            xs, qs, ps = (sym.sym(step.name_in(i), step.size1_in(i)) for i in range(3))
            t0, h, rest = qs[0], qs[1] / n_sub, qs[2:]
            xk = xs
            for i in range(n_sub):
                xk = step(xk, ca.vertcat(t0 + i * h, h, rest), ps)
            return ca.Function("rk4_interval", [xs, qs, ps], [xk]).mapaccum("sim", n_intervals)

        return self._cached(("rk4", n_intervals, n_sub, *self._inputs_key(control, wind)), build)

    def compiled_rk4(self, controls=None, wind=None, t_grid=(0.0, 1.0)) -> bool:
        """Whether a run of this fixed-step RK4 simulator with ``controls`` and ``wind`` (as for
        :meth:`run`; ``t_grid``: its output times, for an array of controls) takes compiled
        steps: code generation on, or the step found in the cache with ``lookup``. False for
        CVODES."""
        if self.options.method != "rk4":
            return False
        if not self.codegen.on and not (self.lookup and in_cache(_RK4_STEP, self.codegen)):
            return False  # not built only to be looked up in vain
        _, schedule = self._control_parts(controls, _as_grid(t_grid))
        step, _ = self._rk4_step(schedule, as_field(wind))
        return step.class_name() == "External"

    # ------------------------------------------------------------------ inputs
    def _controls(self, controls, t: np.ndarray) -> tuple[np.ndarray, ControlSchedule]:
        """Piecewise-constant part per user interval ``(len(t)-1, nu)`` and the scheduled part;
        the mass flows are checked against their ranges over the run."""
        u_pc, schedule = self._control_parts(controls, t)
        self._check_flows(u_pc, schedule, t)
        return u_pc, schedule

    def _check_flows(self, u_pc: np.ndarray, schedule: ControlSchedule, t: np.ndarray) -> None:
        """:class:`InputError` if a mass flow leaves its range (``params.channel_bounds()``) on
        an interval: checked at both ends of every interval and at the schedule's breakpoints
        (between them the schedules are linear or constant)."""
        lay = self.model.layout.control
        if not lay.group("flows"):
            return
        inner = np.array([b for b in schedule.breakpoints() if t[0] < b < t[-1]], dtype=float)
        which = np.searchsorted(t, inner, side="right") - 1
        n = t.size - 1
        times = np.r_[t[:-1], t[1:], inner]
        values = u_pc[np.r_[np.arange(n), np.arange(n), which]] + schedule.scheduled(times)
        bounds = self.model.params.channel_bounds()
        for name in lay.group("flows"):
            (lo, hi), col = bounds[name], values[:, lay.index(name)]
            slack = FLOW_ROUNDOFF * (1.0 + max(abs(lo), abs(hi)))
            bad = np.flatnonzero((col < lo - slack) | (col > hi + slack))
            if bad.size:
                i = bad[np.argmin(times[bad])]  # the first time it leaves its range
                raise InputError(
                    f"control {name} must lie in [{lo:g}, {hi:g}] kg/s, got {col[i]:g} at "
                    f"t = {times[i]:g} s"
                )

    def _control_parts(self, controls, t: np.ndarray) -> tuple[np.ndarray, ControlSchedule]:
        m = self.model
        none = ControlSchedule(layout=m.layout.control)
        if isinstance(controls, dict):
            controls = ControlSchedule(controls, layout=m.layout.control)
        if isinstance(controls, ControlSchedule):
            controls = controls.bind(m.layout.control)
            return np.tile(controls.constant, (t.size - 1, 1)), controls
        if controls is None:
            return np.zeros((t.size - 1, m.nu)), none
        arr = np.asarray(controls, dtype=float)
        if arr.ndim == 1:
            return np.tile(m.check_control(arr), (t.size - 1, 1)), none
        if arr.shape != (t.size - 1, m.nu):
            raise InputError(
                f"controls must be a vector of {m.nu} {list(m.control_names)} or an array of shape "
                f"(len(t_grid) - 1, {m.nu}) = {(t.size - 1, m.nu)}, got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise InputError("controls must be finite")
        return arr, none

    @staticmethod
    def _merged_grid(
        t: np.ndarray, breaks: Sequence[float]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The caller's grid with the inputs' non-smooth times added, where the caller's points are
        in it, and which of its points are non-smooth times."""
        tol = 1e-9 * max(1.0, float(np.max(np.abs(t))))
        inner = [b for b in breaks if t[0] + tol < b < t[-1] - tol]
        extra = [b for b in inner if np.min(np.abs(t - b)) > tol]
        merged = np.sort(np.r_[t, extra])  # not np.unique: it imports numpy.ma (0.1 s)
        merged = merged[np.r_[True, merged[1:] != merged[:-1]]]
        is_break = np.zeros(merged.size, dtype=bool)
        for b in inner:
            is_break[int(np.argmin(np.abs(merged - b)))] = True
        return merged, np.searchsorted(merged, t), is_break

    def describe(self) -> str:
        """The integrator and, when on, the code-generation switch, in one line (for messages
        and ``Trajectory.meta``)."""
        cg = f", codegen={self.codegen.enabled!r}" if self.codegen.on else ""
        return self.options.describe() + cg

    # ------------------------------------------------------------------ running
    def run(
        self,
        x0,
        t_grid,
        controls=None,
        wind=None,
        allow_partial: bool = False,
        meta: dict | None = None,
    ) -> Trajectory:
        """Integrate from ``x0`` over ``t_grid``.

        Parameters
        ----------
        x0 : array_like
            Initial state (``model.state_names``; SI, rad).
        t_grid : array_like
            Strictly increasing output times (s), at least two.
        controls : None, array_like, ControlSchedule or dict
            See the class docstring (N, rad).
        wind : None, WindField, WindProfile or 3 numbers
            See the class docstring (NED, m/s).
        allow_partial : bool
            On failure return the computed part (``partial=True``, reason in ``message``) instead of
            raising :class:`SolverError`.
        meta : dict, optional
            Labels stored in the result's ``meta`` (the method description is added).

        Returns
        -------
        Trajectory
            Every state, control, wind and derived-output channel at ``t_grid``.
        """
        m = self.model
        x0 = m.check_state(x0)
        t = _as_grid(t_grid)
        u_user, schedule = self._controls(controls, t)
        wind = as_field(wind)
        tm, where, is_break = self._merged_grid(t, schedule.breakpoints() + wind.breakpoints())
        u_pc = u_user[np.searchsorted(t, tm[:-1], side="right") - 1]  # per merged interval
        p_in = np.r_[schedule.params(), wind.params()]
        meta = dict(meta or {}, method=self.describe())
        if self.options.method == "cvodes":
            # smooth segments: split where an input is not smooth or a piecewise-constant control
            # changes
            cut = is_break.copy()
            cut[1:-1] |= np.any(u_pc[1:] != u_pc[:-1], axis=1)
            cut[[0, -1]] = True
            states, reason, status = self._run_cvodes(
                x0, tm, np.flatnonzero(cut), u_pc, p_in, schedule, wind
            )
            meta["segments"] = int(cut.sum() - 1)
        else:
            states, reason, status = self._run_rk4(x0, tm, u_pc, p_in, schedule, wind)
        if not reason:
            return self._trajectory(t, states[where], u_user, schedule, wind, meta)
        n_good = len(states)
        t_fail = (tm[n_good - 1], tm[min(n_good, tm.size - 1)])
        last = ", ".join(f"{n}={v:.6g}" for n, v in zip(m.state_names, states[-1]))
        message = (
            f"simulation failed between t = {t_fail[0]:.6g} s and t = {t_fail[1]:.6g} s: {reason}; "
            f"tried {self.describe()}; last good state: {last}"
        )
        if status == "altitude out of range":  # an event: the run stops there, labelled partial
            message = f"stopped between t = {t_fail[0]:.6g} s and t = {t_fail[1]:.6g} s: {reason}"
        elif not allow_partial:
            raise SolverError(
                message, status=status, details={"t_fail": t_fail, "last_state": states[-1]}
            )
        n_user = int(np.searchsorted(where, n_good - 1, side="right"))
        meta = dict(meta, t_fail=float(t_fail[0]), status=status)
        if status == "altitude out of range":
            meta["events"] = [
                {"event": status, "t": float(t_fail[0]), "t_next": float(t_fail[1]), "why": reason}
            ]
        return self._trajectory(
            t[:n_user],
            states[where[:n_user]],
            u_user,
            schedule,
            wind,
            meta,
            partial=True,
            message=message,
        )

    def _run_cvodes(self, x0, tm, cuts, u_pc, p_in, schedule, wind) -> tuple[np.ndarray, str, str]:
        """One CVODES call per smooth segment. Returns the states at ``tm`` (up to a failure) and,
        on failure, the reason and status found by repeating the failed segment interval by
        interval."""
        states = [x0]
        for i0, i1 in itertools.pairwise(cuts):
            a, L = tm[i0], tm[i1] - tm[i0]
            tb = 0.5 * (tm[i0] + tm[i1])
            tau = tuple(np.round((tm[i0 + 1 : i1 + 1] - a) / L, 12))
            p = np.r_[a, L, tb, u_pc[i0], p_in]
            try:
                xs = self._cvodes(tau, schedule, wind)(x0=states[-1], p=p)["xf"].full().T
            except RuntimeError:
                xs = None
            interrupts.check()  # Ctrl-C, also when CasADi turned it into a failure or lost it
            if xs is not None and not self._first_invalid(xs)[1]:
                states += list(xs)
                continue
            one = self._cvodes((1.0,), schedule, wind)
            for k in range(i0, i1):
                p = np.r_[tm[k], tm[k + 1] - tm[k], tb, u_pc[k], p_in]
                try:
                    x_next = one(x0=states[-1], p=p)["xf"].full().ravel()
                except RuntimeError as exc:
                    interrupts.check()
                    found = re.search(r"returned \"?(\w+)", str(exc))
                    status = found.group(1) if found else "integrator error"
                    return np.array(states), f"the integrator failed ({status})", status
                interrupts.check()
                reason = self._first_invalid(x_next[None, :])[1]
                if reason:
                    return np.array(states), reason, self._stop_reason(reason)
                states.append(x_next)
            reason = "the segment failed as a whole although each of its intervals succeeds alone"
            return np.array(states), reason, "segment failure"
        return np.array(states), "", ""

    def _run_rk4(self, x0, tm, u_pc, p_in, schedule, wind) -> tuple[np.ndarray, str, str]:
        """All intervals in one fixed-step RK4 call; stops at the first unusable state."""
        h = np.diff(tm)
        n_sub = max(1, int(np.ceil(np.max(h) / self.options.rk4_max_step)))
        if n_sub > self.options.max_steps:
            raise InputError(
                f"rk4_max_step = {self.options.rk4_max_step:g} s splits an output interval of "
                f"{np.max(h):g} s into {n_sub:.3g} RK4 steps, more than max_steps = "
                f"{self.options.max_steps}: raise rk4_max_step (--rk4-step) or max_steps"
            )
        q = np.vstack([tm[:-1], h, 0.5 * (tm[:-1] + tm[1:]), u_pc.T])
        xs = self._rk4(tm.size - 1, n_sub, schedule, wind)(x0, q, p_in).full().T
        interrupts.check()
        k, reason = self._first_invalid(xs)
        return np.vstack([x0, xs[:k]]), reason, self._stop_reason(reason) if reason else ""

    def _first_invalid(self, xs: np.ndarray) -> tuple[int, str]:
        """Index of the first unusable state among the rows of ``xs`` and why (non-finite entries or
        the Euler singularity); ``(len(xs), "")`` if all are fine."""
        names = self.model.state_names
        theta = self.model.index("theta")
        lo, hi = self.model.altitude_range
        altitude = -xs[:, self.model.index("z")]
        with np.errstate(invalid="ignore"):
            outside = (altitude < lo) | (altitude > hi)
            bad = ~np.all(np.isfinite(xs), axis=1) | (np.abs(xs[:, theta]) >= np.pi / 2) | outside
        if not bad.any():
            return len(xs), ""
        k = int(np.argmax(bad))
        nonfinite = [n for n, v in zip(names, xs[k]) if not np.isfinite(v)]
        if nonfinite:
            return k, f"state(s) {nonfinite} became non-finite"
        if outside[k]:
            return k, _OUT_OF_RANGE.format(altitude=altitude[k], lo=lo, hi=hi)
        return (
            k,
            f"theta reached {np.degrees(xs[k, theta]):.1f} deg, the ZYX Euler singularity at +-90 "
            "deg",
        )

    def _stop_reason(self, reason: str) -> str:
        """The status of a run stopped by ``reason`` (from :meth:`_first_invalid`)."""
        return "altitude out of range" if reason.startswith(_OUT_OF_RANGE[:20]) else "invalid state"

    def _winds(self, wind: WindField, t: np.ndarray, states: np.ndarray) -> np.ndarray:
        """The model's wind input along the computed path, ``(len(t), nw)`` (at a non-smooth
        time, the piece that starts there)."""
        if not t.size:
            return np.zeros((0, self.model.nw))
        key = ("wind_batch", wind.structure(), wind.params().size)
        batch = self._cached(key, lambda: BatchEvaluator(self._wind_input(wind)))
        return _in_chunks(batch, states, t[:, None], t[:, None], wind.params())[0]

    def _trajectory(
        self, t, states, u_user, schedule, wind, meta, partial=False, message=""
    ) -> Trajectory:
        """Assemble the named channels: states, controls, wind and flattened derived outputs."""
        m = self.model
        n = t.size
        u_pc = np.vstack([u_user, u_user[-1:]])[:n]  # interval value, held at the end
        controls = u_pc + schedule.scheduled(t)
        winds = self._winds(wind, t, states)
        channels: dict[str, np.ndarray] = {}
        for i, name in enumerate(m.state_names):
            channels[name] = states[:, i]
        for i, name in enumerate(m.control_names):
            channels[name] = controls[:, i]
        for i, name in enumerate(m.wind_names):
            channels[name] = winds[:, i]
        if n:
            if self._outputs is None:
                self._outputs = BatchEvaluator(compiled(m.outputs, self.codegen))
            res = _in_chunks(self._outputs, states, controls, winds)  # (n, rows[, cols]) each
            for label, name, r, c in self._channels:
                arr = res[m.output_names.index(name)]
                channels[label] = arr[:, r] if arr.ndim == 2 else arr[:, r, c]
        else:
            for label, *_ in self._channels:
                channels[label] = np.zeros(0)
        events = self._events(t, channels) + list(meta.get("events", ()))
        if events:
            meta = {**meta, "events": events}
        return Trajectory(t, channels, partial=partial, message=message, meta=meta)

    def _events(self, t: np.ndarray, channels: dict[str, np.ndarray]) -> list[dict]:
        """Tanks that run dry during the run: ``{"event": "tank dry", "tank", "state", "t"}``.
        The time is found from the last sample with fuel left and its fuel flow (the flow is
        smooth up to the dry fade-out), so it does not depend on the output step."""
        m = self.model
        if not m.time_varying_mass or t.size < 2:
            return []
        thr = m.params.dry_threshold
        events = []
        st = m.layout.state
        for j, (tank, name) in enumerate(zip(m.params.tanks, st.group("fuel"))):
            fuel, flow = channels[name], channels[f"fuel_flow_{j + 1}"]
            below = np.flatnonzero(fuel <= thr)
            if fuel[0] <= thr or not below.size:
                continue
            k = int(below[0])
            rate = max(-flow[k - 1], (fuel[k - 1] - fuel[k]) / (t[k] - t[k - 1]))
            t_dry = float(min(t[k], t[k - 1] + (fuel[k - 1] - thr) / rate))
            events.append({"event": "tank dry", "tank": tank.name, "state": name, "t": t_dry})
        return events


#: Points per batch evaluation of the channels of a run: building a mapped Function costs in
#: proportion to its size (3 us a point, as much as evaluating it), so a run's thousands of
#: samples are evaluated in chunks of one size, its map built once per Function.
_CHUNK = 1024


def _in_chunks(batch: BatchEvaluator, *inputs: np.ndarray) -> list[np.ndarray]:
    """``batch(*inputs)`` over the rows of the 2-D ``inputs`` (1-D ones: the same for every
    row), :data:`_CHUNK` rows at a time."""
    n = max(a.shape[0] for a in inputs if a.ndim == 2)
    if n <= _CHUNK:
        return batch(*inputs)
    parts = [
        batch(*(a[i : i + _CHUNK] if a.ndim == 2 else a for a in inputs))
        for i in range(0, n, _CHUNK)
    ]
    return [np.concatenate(p) for p in zip(*parts)]


#: Simulators reused by :func:`simulate`, per model and settings. This is the one piece of
#: module state of the package: building CVODES integrators costs far more than a short run, so
#: repeated ``simulate`` calls on one model share them. It is bounded: keyed weakly by the model
#: (dropped with it) and then by the (hashable) settings a caller uses.
_SIMULATORS: weakref.WeakKeyDictionary[AirshipModel, dict] = weakref.WeakKeyDictionary()


def simulator_for(
    model: AirshipModel,
    integrator: IntegratorLike = None,
    codegen: CodegenLike = False,
    lookup: bool = False,
) -> Simulator:
    """The shared :class:`Simulator` of ``model`` for the settings ``integrator``, ``codegen``
    and ``lookup`` (as for :class:`Simulator`), built on first use and dropped with the
    model."""
    key = (IntegratorOptions.of(integrator), CodegenOptions.of(codegen), bool(lookup))
    cache = _SIMULATORS.setdefault(model, {})
    if key not in cache:
        cache[key] = Simulator(model, *key)
    return cache[key]


def simulate(
    model: AirshipModel,
    x0,
    t_grid,
    controls=None,
    wind=None,
    *,
    integrator: IntegratorLike = None,
    codegen: CodegenLike = False,
    allow_partial: bool = False,
    meta: dict | None = None,
) -> Trajectory:
    """Simulate ``model`` from ``x0`` over ``t_grid`` and return a
    :class:`~airship_casadi.trajectory.Trajectory`.

    Parameters
    ----------
    model : AirshipModel
        The model to integrate.
    x0 : array_like
        Initial state, ``model.state_names`` (SI, rad), e.g. ``model.hover_state(20.0)``.
    t_grid : array_like
        Strictly increasing output times (s), at least two; the result is sampled exactly there.
    controls : None, array_like, ControlSchedule or dict
        ``None`` (zero), a control vector, a ``(len(t_grid) - 1, nu)`` array (piecewise constant
        per interval), a :class:`~airship_casadi.schedules.ControlSchedule` or a dict
        ``{name: number | Schedule}`` (N, rad).
    wind : None, WindField, WindProfile or 3 numbers
        ``None`` (calm), a :class:`~airship_casadi.wind.fields.WindField` (evaluated at the CV
        position along the flight), a :class:`~airship_casadi.wind.WindProfile` or a steady NED
        velocity (m/s).
    integrator : IntegratorOptions or mapping, optional
        How to integrate (:class:`~airship_casadi.settings.IntegratorOptions`: CVODES with
        rtol = atol = 1e-9 by default, or ``{"method": "rk4", "rk4_max_step": 0.05}``).
    codegen : CodegenOptions, bool or "auto"
        Compile the model's functions to C (:class:`~airship_casadi.settings.CodegenOptions`;
        default off; the cache directory is ``$AIRSHIP_CASADI_CACHE``, see
        :mod:`airship_casadi.codegen`).
    allow_partial : bool
        On failure return the computed part (``traj.partial``, ``traj.message``) instead of
        raising :class:`~airship_casadi.errors.SolverError`.
    meta : dict, optional
        Labels stored in ``traj.meta``.

    Returns
    -------
    Trajectory
        Every state, control, wind and derived-output channel at ``t_grid``.

    Integrators are built once per model and settings and reused by later calls.

    Examples
    --------
    >>> import numpy as np
    >>> from airship_casadi import AirshipModel, AirshipParams, simulate
    >>> model = AirshipModel(AirshipParams.as500())
    >>> traj = simulate(
    ...     model, model.hover_state(20.0), np.linspace(0.0, 600.0, 61), controls={"T_main": 20.0}
    ... )
    >>> round(float(traj.deg("theta")[-1]), 1), round(float(traj["u"][-1]), 1)
    (16.9, 20.3)
    >>> rk4 = simulate(
    ...     model,
    ...     model.hover_state(20.0),
    ...     np.linspace(0.0, 600.0, 61),
    ...     controls={"T_main": 20.0},
    ...     integrator={"method": "rk4"},
    ... )
    >>> bool(abs(rk4["theta"][-1] - traj["theta"][-1]) < 1e-6)
    True
    """
    sim = simulator_for(model, integrator, codegen)
    return sim.run(x0, t_grid, controls=controls, wind=wind, allow_partial=allow_partial, meta=meta)
