"""do-mpc on the cruise task: the baseline of the NMPC benchmark (optional extra ``do-mpc``).

The same model (the project's burning ``AirshipModel.f``, reduced to the 7 longitudinal states
x, z, theta, u, w, q, m_fuel_1 with the lateral states held at zero), the same start, T_main and
delta_e free within the task's bounds, the same sample time and horizon, and the same objective
terms as :mod:`airship_casadi.control.nmpc` (pitch / 0.5 deg, altitude along the no-burn path /
5 m, airspeed / 1 m/s with weight 0.1, the control effort), each divided by the horizon's
interval count as the project's OCP takes means. do-mpc's defaults otherwise: orthogonal
collocation, Radau, degree 2, one finite element per step, Ipopt (MUMPS), warm start from its
previous solution. do-mpc cannot express rate limits as constraints: the closed loop applies
the task's rate limits to its commands, as to every controller's.

:data:`USER_IPOPT` is what a do-mpc user adds to make the warm start work (do-mpc passes Ipopt the
previous primal and dual solution, but without these options Ipopt restarts its barrier at 0.1
every step): :class:`DoMpcController` uses it unless told otherwise (``ipopt={}``: do-mpc's own
defaults), and the benchmarks report do-mpc's iteration counts (first step, then the median).

Differences that remain: do-mpc's stage cost is evaluated at the start of each interval
(k = 0 … N-1), the project's tracking terms at the nodes 1 … N (do-mpc's Meyer term cannot depend
on the time-varying altitude reference).
"""

from __future__ import annotations

import time
import warnings

import casadi as ca
import numpy as np

from airship_casadi.control.defaults import EFFORT_SCALES
from airship_casadi.control.log import STATUS_OK, Command
from airship_casadi.control.loop import Controller
from airship_casadi.control.nmpc import NMPCWeights

#: Ipopt options of do-mpc "as a user would": Ipopt told to use the warm start it is given.
USER_IPOPT = {"warm_start_init_point": "yes", "mu_init": 1e-4}


def available() -> bool:
    """Whether do-mpc can be imported."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import do_mpc  # noqa: F401
    except ImportError:
        return False
    return True


class DoMpcController(Controller):
    """do-mpc's MPC on the task (module docstring), as a closed-loop controller; ``ipopt``: extra
    Ipopt options (without the ``ipopt.`` prefix), default :data:`USER_IPOPT` (``{}``: do-mpc's
    own defaults)."""

    name = "do-mpc"

    def __init__(
        self,
        task,
        ts: float,
        horizon: float,
        weights: NMPCWeights | None = None,
        ipopt: dict | None = None,
    ):
        started = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import do_mpc
        self.task, self.ts = task, ts
        w = weights or NMPCWeights()
        m = task.model
        st = m.layout.state
        self.keep = st.indices("longitudinal", "fuel")
        n_long = len(st.group("longitudinal"))
        model = do_mpc.model.Model("continuous", "SX")
        model.set_variable("_x", "x", shape=(len(self.keep), 1))
        model.set_variable("_u", "u", shape=(len(task.controls), 1))
        model.set_variable("_tvp", "h_ref")
        fixed = {c: float(v) for c, v in zip(m.control_names, task.u0) if c not in task.controls}

        def longitudinal(xs, us):
            full = st.compose(
                {"longitudinal": xs[:n_long], "fuel": xs[n_long:], "lateral": ca.DM.zeros(6)}
            )
            u_full = m.layout.control.compose(
                {**fixed, **{c: us[i] for i, c in enumerate(task.controls)}}
            )
            return full, u_full

        full, u_full = longitudinal(model.x["x"], model.u["u"])
        model.set_rhs("x", m.f(full, u_full, ca.DM.zeros(m.nw))[self.keep])
        model.setup()
        xs, us, h_ref = model.x["x"], model.u["u"], model.tvp["h_ref"]
        s = st.split(longitudinal(xs, us)[0])
        airspeed = ca.sqrt(s["u"] ** 2 + s["w"] ** 2)
        n = round(horizon / ts)
        pitch, alt, speed = (task.channels[k] for k in ("pitch", "altitude", "airspeed"))
        stage = (
            ((s["theta"] - task.theta0) / pitch.scale) ** 2
            + ((-s["z"] - h_ref) / alt.scale) ** 2
            + speed.weight * ((airspeed - task.airspeed0) / speed.scale) ** 2
        )
        u0 = task.free_part(task.u0)
        for i, c in enumerate(task.controls):
            stage += w.effort_weight * ((us[i] - u0[i]) / EFFORT_SCALES[c]) ** 2
        mpc = do_mpc.controller.MPC(model)
        mpc.settings.n_horizon = n
        # orthogonal collocation as in do-mpc's examples (Radau, degree 2); one finite element
        # per step, the project's discretisation (the examples' two would only make it slower)
        mpc.settings.state_discretization = "collocation"
        mpc.settings.collocation_type = "radau"
        mpc.settings.collocation_deg = 2
        mpc.settings.collocation_ni = 1
        mpc.settings.t_step = ts
        mpc.settings.store_full_solution = False
        mpc.settings.nlpsol_opts = {
            "ipopt.print_level": 0,
            "print_time": 0,
            "ipopt.sb": "yes",
            **{f"ipopt.{k}": v for k, v in (USER_IPOPT if ipopt is None else ipopt).items()},
        }
        mpc.set_objective(lterm=stage / n, mterm=ca.DM(0.0))
        mpc.bounds["lower", "_u", "u"] = task.limits.lower
        mpc.bounds["upper", "_u", "u"] = task.limits.upper
        tvp = mpc.get_tvp_template()

        def tvp_fun(t_now):
            start = float(np.ravel(t_now)[0])
            for k in range(n + 1):
                tvp["_tvp", k, "h_ref"] = float(task.reference_altitude(start + k * ts))
            return tvp

        mpc.set_tvp_fun(tvp_fun)
        mpc.setup()
        self.mpc = mpc
        #: Wall time of building the problem (s): do-mpc's model, collocation NLP and Ipopt.
        self.build_time = time.perf_counter() - started

    def start(self, task, ts: float) -> None:
        """Reset do-mpc's time, start and initial guess."""
        mpc = self.mpc
        mpc.reset_history()
        mpc.t0 = 0.0
        mpc.x0 = task.x0[self.keep]
        mpc.u0 = task.free_part(task.u0)
        mpc.set_initial_guess()

    def __call__(self, t: float, x: np.ndarray, applied: np.ndarray) -> Command:
        """do-mpc's ``make_step`` from the longitudinal part of ``x``."""
        mpc = self.mpc
        mpc.t0 = t
        mpc.u0 = np.asarray(applied, dtype=float)
        u = np.asarray(mpc.make_step(x[self.keep])).ravel()
        stats = mpc.solver_stats
        status = STATUS_OK if stats["success"] else stats["return_status"]
        return Command(u, status, int(stats["iter_count"]), fallback=not stats["success"])
