"""Identification: the fit's time, the coverage of its 95% intervals, and the sign experiment.

* **time** — 8 coefficients (:data:`FREE`) fitted to three flights (an elevator 3-2-1-1, a rudder
  doublet, both of them) of ``--duration`` seconds (600 s by default) at 10 Hz; target: <= 10 s.
  Routes side by side in one process: uncompiled; compiled (the sample step of the model and its
  sensitivities compiled once per airship and free-parameter set, the intervals mapped in the
  virtual machine); and the previous compiled route (:class:`LayoutCompiledProblem`: each
  shooting interval expanded to SX and compiled whole, once per log layout). A compiled route is
  timed **cold** (an empty cache: the build includes the compilation) and **warm** (a second
  problem object on the same cache). Reported per route: build, solve and their sum, wall-clock
  and CPU time — the CPU time includes the compiler's (child processes); on a shared machine it
  is the figure to compare with the target. Solvers (``--solvers``) on the same problem object;
  Ipopt's first solve includes building its ``nlpsol``, also timed alone.
* **coverage** — ``--seeds`` hidden truths, each free coefficient of the AS500 scaled by
  ``1 + U(−0.3, 0.3)`` (seeded), flown (the ``combined`` manoeuvre, ``--coverage-duration``
  seconds) with the default sensor noise, fitted from the nominal AS500; counted: the truth
  inside the estimate's 95% interval, per parameter the report calls determined; target >= 90%.
  Also the replay: the RMS weighted residual of each channel (1 = the noise level).
* **sign** — :func:`~airship_casadi.identify.sign.sign_experiment` for both readings and every
  seed; target: the generating reading recovered every time.

Run: ``python bench/bench_identify.py`` (``--quick``: 60 s flights, 3 seeds). The machine may be
shared: times are wall-clock of this one process.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from collections.abc import Sequence

import casadi as ca
import numpy as np
from common import REPO  # noqa: F401  (puts the repository on sys.path)

from airship_casadi import AirshipParams
from airship_casadi.codegen import compiled
from airship_casadi.identify import free_parameters, identify, with_values
from airship_casadi.identify.design import manoeuvre_flight
from airship_casadi.identify.ipopt import ipopt_solver
from airship_casadi.identify.problem import OutputErrorProblem
from airship_casadi.identify.sign import sign_experiment
from airship_casadi.settings import CodegenOptions, rk4_step

FREE = ("CX1", "CZ1", "CZ4", "CM1", "CM4", "CY4", "CN1", "CN4")
FLIGHTS = ("elevator_3211", "rudder_doublet", "combined")


def perturbed(params: AirshipParams, seed: int, spread: float = 0.3) -> AirshipParams:
    """``params`` with every free coefficient scaled by ``1 + U(−spread, spread)``."""
    rng = np.random.default_rng(1000 + seed)
    return with_values(
        params,
        {
            p.name: p.value * (1 + rng.uniform(-spread, spread))
            for p in free_parameters(params, FREE)
        },
    )


class LayoutCompiledProblem(OutputErrorProblem):
    """The previous compiled route, for comparison: the sample steps one SX expression each (the
    RK4 step with its variational sensitivities inlined, 22.7k instructions with 8 parameters)
    and every shooting interval (``mapaccum`` of them) compiled whole, keyed by the log layout
    (channels, noise, period, interval length) — compiled for about a minute once per layout."""

    def __init__(self, *args, layout_codegen=True, **kwargs):
        self.layout_codegen = CodegenOptions.of(layout_codegen)
        super().__init__(*args, **kwargs)

    def _steps(self, h: float, channels: Sequence[str], sigma: np.ndarray):
        """The one-sample steps of a log's channels, built once per (period, channels, noise):

        * ``step(x, u, θ̃, y_next) -> (x_next, r_next)``: RK4 over one sample, the weighted
          residual of the next sample;
        * ``sens_step(x, S, u, θ̃, y_next) -> (x_next, S_next, r_next, R_next)``: the same with
          the sensitivities ``S = ∂x/∂(s_dyn, θ̃)`` carried along (RK4 on the variational
          equation ``Ṡ = f_x S + [0 f_θ]``, which is the exact derivative of the RK4 map) and
          ``R = ∂r/∂(s, θ̃)`` over every node state and parameter;
        * ``resid(x, u, θ̃, y) -> (r, R)``: the residual of a sample at a node and its Jacobian.
        """
        key = (float(h), tuple(channels), tuple(map(float, sigma)))
        cache = self.__dict__.setdefault("_old_step_cache", {})
        if key in cache:
            return cache[key]
        m = self.model
        x, u = ca.SX.sym("x", m.nx), ca.SX.sym("u", m.nu)
        th = ca.SX.sym("th", self.n_free)
        y = ca.SX.sym("y", len(channels))
        S = ca.SX.sym("S", m.nx, self._P.shape[0])
        pm = self._model_params(th)
        extra = [pm] if self.model_free else []
        xdot = m.f(x, u, ca.DM.zeros(m.nw), *extra)
        rhs = ca.Function("rhs", [x, u, th], [xdot, ca.jacobian(xdot, x), ca.jacobian(xdot, th)])
        zero = ca.DM.zeros(m.nx, len(self._dynamic))

        def variational(z, _s):
            fx, A, B = rhs(z[:, 0], u, th)
            return ca.horzcat(fx, ca.mtimes(A, z[:, 1:]) + ca.horzcat(zero, B))

        z = ca.horzcat(x, S)
        for _ in range(self.substeps):
            z = rk4_step(variational, z, h / self.substeps)
        xs = ca.SX.sym("xs", m.nx)
        p_all = th * ca.DM(self.scale)
        B = ca.DM(self._bias_matrix(list(channels)))
        r = (self._measure(channels)(xs, u, pm) + ca.mtimes(B, p_all) - y) / ca.DM(np.array(sigma))
        resid = ca.Function(
            "resid", [xs, u, th, y], [r, ca.horzcat(ca.jacobian(r, xs), ca.jacobian(r, th))]
        )
        x1, S1 = z[:, 0], z[:, 1:]
        r1, R1 = resid(x1, u, th, y)
        S1_full = ca.mtimes(S1, ca.DM(self._P)) + ca.DM(self._Q)
        R1 = ca.mtimes(R1[:, : m.nx], S1_full) + ca.horzcat(
            ca.DM.zeros(len(channels), m.nx), R1[:, m.nx :]
        )
        names = ["x", "u", "th", "y"]
        step = ca.Function("step", [x, u, th, y], [x1, r1], names, ["x_next", "r"])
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
        """One shooting interval of ``length`` samples from its node state ``s`` (the RK4 steps
        chained by ``mapaccum``), compiled when code generation is on:
        ``(s, U, θ̃, Y) -> (x_end, r)``, or with ``sensitivities``
        ``-> (x_end, E, r, R)`` with ``E = ∂x_end/∂(s, θ̃)`` and ``R`` the residuals' Jacobian
        (``ny × (nx + n_free)`` per sample, side by side)."""
        cache = self.__dict__.setdefault("_old_interval_cache", {})
        ckey = (key, length, sensitivities)
        if ckey not in cache:  # the package's interval, on this route's steps, compiled whole
            interval = super()._interval(key, length, sensitivities)
            cache[ckey] = compiled(interval, self.layout_codegen)
        return cache[ckey]


def previous_route(prob: OutputErrorProblem):
    """The route this fit replaced, for comparison: Ipopt on the same multiple-shooting NLP
    with the Gauss–Newton Hessian ``JᵀJ`` from CasADi's AD of the residual graph (``jacobian``
    of the mapped intervals, separate Functions for Ipopt's constraint Jacobian and Hessian)."""
    J = ca.jacobian(prob.r, prob.w)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", prob.g.numel())
    hess = ca.Function(
        "nlp_hess_l",
        [prob.w, ca.MX(0, 1), lam_f, lam_g],
        [ca.triu(lam_f * (ca.mtimes(J.T, J) + 1e-8 * ca.MX.eye(prob.w.numel())))],
        ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )
    ipopt = {"tol": 1e-8, "acceptable_tol": 1e-4, "acceptable_iter": 5, "max_iter": 100}
    ipopt.update(print_level=0, sb="yes")
    return ca.nlpsol(
        "previous",
        "ipopt",
        {"x": prob.w, "f": 0.5 * ca.sumsqr(prob.r), "g": prob.g},
        {"hess_lag": hess, "print_time": False, "ipopt": ipopt},
    )


def _cpu() -> float:
    """CPU seconds of this process and its finished children (the C compiler)."""
    me, kids = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _timed(fn):
    t0, c0 = time.perf_counter(), _cpu()
    out = fn()
    return out, time.perf_counter() - t0, _cpu() - c0


#: The routes of :func:`bench_time`: label -> (problem class, its codegen keyword, compiled?).
ROUTES = {
    "uncompiled": (OutputErrorProblem, "codegen", False),
    "compiled": (OutputErrorProblem, "codegen", True),
    "previous compiled (per log layout)": (LayoutCompiledProblem, "layout_codegen", True),
    "previous uncompiled": (LayoutCompiledProblem, "layout_codegen", False),
}


def bench_time(duration: float, routes: Sequence[str], previous: bool, solvers) -> dict:
    """Build and solve times (wall, CPU) of the fit by each of ``solvers`` on each of ``routes``
    (:data:`ROUTES`; a compiled one cold on an empty cache, then warm), and of the previous
    Ipopt route; the estimates of the routes compared."""
    nominal = AirshipParams.as500()
    truth = perturbed(nominal, 0)
    logs = [manoeuvre_flight(truth, name, duration, seed=k) for k, name in enumerate(FLIGHTS)]
    out = {"samples": sum(lg.t.size for lg in logs)}
    for route in routes:
        cls, keyword, cg = ROUTES[route]
        with tempfile.TemporaryDirectory() as cache:
            for state in ("cold", "warm") if cg else ("",):
                opts = CodegenOptions(True, cache_dir=cache) if cg else False
                prob, b_wall, b_cpu = _timed(
                    lambda cls=cls, keyword=keyword, opts=opts: cls(
                        nominal, logs, FREE, **{keyword: opts}
                    )
                )
                for solver in solvers:
                    label = f"{route}{', ' + state if state else ''}, {solver}"
                    if solver == "ipopt":
                        _, n_wall, n_cpu = _timed(lambda prob=prob: ipopt_solver(prob))
                        label += f" (nlpsol build {n_wall:.1f} / {n_cpu:.1f} s)"
                    sol, s_wall, s_cpu = _timed(lambda prob=prob, s=solver: prob.solve(solver=s))
                    out[label] = {
                        "build": (b_wall, b_cpu),
                        "solve": (s_wall, s_cpu),
                        "iterations": sol["iterations"],
                        "evaluations": sol["evaluations"],
                        "status": sol["status"],
                        "estimate": prob.values(sol["w"]),
                        "cost": sol["cost"],
                    }
                    print(f"  ... {label} done", flush=True)
    if previous:
        prob = OutputErrorProblem(nominal, logs, FREE)
        solver, b_wall, b_cpu = _timed(lambda: previous_route(prob))
        sol, s_wall, s_cpu = _timed(
            lambda: solver(x0=prob.w0, lbx=prob.lbw, ubx=prob.ubw, lbg=0.0, ubg=0.0)
        )
        out["previous (Ipopt, AD Jacobian)"] = {
            "build": (b_wall, b_cpu),
            "solve": (s_wall, s_cpu),
            "iterations": solver.stats()["iter_count"],
            "evaluations": None,
            "status": solver.stats()["return_status"],
            "estimate": prob.values(np.asarray(sol["x"]).ravel()),
            "cost": float(sol["f"]),
        }
    return out


def bench_coverage(seeds: int, duration: float) -> dict:
    nominal = AirshipParams.as500()
    inside = total = 0
    rms = []
    misses: dict[str, int] = {}
    statuses: dict[str, int] = {}
    per: dict[str, int] = {}  # seeds in which each parameter was reported determined
    for seed in range(seeds):
        truth = perturbed(nominal, seed)
        log = manoeuvre_flight(truth, "combined", duration, seed=seed)
        fit = identify([log], nominal, FREE)
        values = {p.name: p.value for p in free_parameters(truth, FREE)}
        for name in fit.identifiability.identifiable:
            lo, hi = fit.interval(name)
            ok = lo <= values[name] <= hi
            inside += ok
            total += 1
            per[name] = per.get(name, 0) + 1
            if not ok:
                misses[name] = misses.get(name, 0) + 1
        rms.append(max(fit.rms[0].values()))
        statuses[fit.status] = statuses.get(fit.status, 0) + 1
        print(
            f"coverage: seed {seed}: {inside}/{total} so far ({fit.status}, "
            f"{fit.iterations} iterations, {fit.seconds:.1f} s)",
            flush=True,
        )
    return {
        "inside": inside,
        "total": total,
        "misses": misses,
        "worst_rms": max(rms),
        "statuses": statuses,
        "per": per,
    }


def bench_sign(seeds: int, duration: float) -> dict:
    rows = []
    for gen in ("figures", "printed"):
        for seed in range(seeds):
            out = sign_experiment(gen, seed=seed, duration=duration)
            rows.append(
                (
                    gen,
                    seed,
                    out.recovered,
                    out.log10_odds,
                    out.elevator_cp,
                    out.rudder_cp,
                    out.fit.status,
                )
            )
            gen, seed, rec, odds, e, ru, status = rows[-1]
            print(
                f"sign: {gen} seed {seed}: recovered {rec}, log10 odds {odds:.4g}, elevator cp "
                f"{e[0]:+.3f} ± {e[1]:.3f} m, rudder cp {ru[0]:+.3f} ± {ru[1]:.3f} m ({status})",
                flush=True,
            )
    return {"rows": rows, "all": all(r[0] == r[2] for r in rows)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="60 s flights, 3 seeds")
    ap.add_argument("--duration", type=float, default=600.0, help="time benchmark flights (s)")
    ap.add_argument("--seeds", type=int, default=50, help="coverage and sign seeds")
    ap.add_argument("--coverage-duration", type=float, default=60.0, help="coverage flights (s)")
    ap.add_argument("--only", choices=("time", "coverage", "sign"), default=None)
    ap.add_argument(
        "--previous",
        action="store_true",
        help="also time the previous route (Ipopt, AD Jacobian): slow beyond 60 s flights",
    )
    ap.add_argument(
        "--routes",
        default=",".join(list(ROUTES)[:3]),
        help=f"comma-separated routes to time side by side, of {list(ROUTES)} (default the "
        "first three)",
    )
    ap.add_argument(
        "--solvers",
        default="gauss-newton,ipopt",
        help="comma-separated solvers to time side by side (default both)",
    )
    args = ap.parse_args()
    if args.quick:
        args.duration, args.seeds = 60.0, 3
    if args.only in (None, "time"):
        solvers = tuple(args.solvers.split(","))
        r = bench_time(args.duration, args.routes.split(","), args.previous, solvers)
        print(
            f"time: {len(FREE)} coefficients, 3 x {args.duration:g} s at 10 Hz "
            f"({r.pop('samples')} samples); wall / CPU seconds of this process (CPU with the "
            f"compiler's), load average {' '.join(f'{v:.1f}' for v in os.getloadavg())}:"
        )
        ref = r[next(iter(r))]["estimate"]
        for label, v in r.items():
            diff = np.max(np.abs(v["estimate"] - ref) / np.abs(ref))
            total = [v["build"][i] + v["solve"][i] for i in (0, 1)]
            print(
                f"  {label}: build {v['build'][0]:.1f} / {v['build'][1]:.1f} s, solve "
                f"{v['solve'][0]:.2f} / {v['solve'][1]:.2f} s, total {total[0]:.1f} / "
                f"{total[1]:.1f} s ({v['iterations']} iterations, {v['evaluations']} Jacobian "
                f"evaluations, {v['status']}); cost {v['cost']:.6f}; largest relative "
                f"difference of the estimates from the first route {diff:.1e}",
                flush=True,
            )
        for label, v in r.items():
            if not label.startswith("previous (") and ", ipopt" not in label:
                cpu = v["build"][1] + v["solve"][1]
                print(
                    f"  target build + solve <= 10 s CPU, {label}: {cpu:.1f} s, "
                    f"{'met' if cpu <= 10 else 'NOT met'}"
                )
        for label, v in r.items():
            if ", ipopt" in label:
                gn = r.get(label.split(", ipopt")[0] + ", gauss-newton")
                if gn:
                    print(
                        f"  ipopt / gauss-newton solve, {label.split(', ipopt')[0]} (CPU): "
                        f"{v['solve'][1] / gn['solve'][1]:.2f}x",
                        flush=True,
                    )
        if args.previous:
            best = min(v["solve"][1] for k, v in r.items() if not k.startswith("previous ("))
            prev = r["previous (Ipopt, AD Jacobian)"]["solve"][1]
            print(f"  previous Ipopt / fastest solve (CPU): {prev / best:.1f}x", flush=True)
    if args.only in (None, "coverage"):
        r = bench_coverage(args.seeds, args.coverage_duration)
        frac = r["inside"] / max(r["total"], 1)
        print(
            f"coverage: {args.seeds} seeds, {r['inside']}/{r['total']} = {frac:.1%} of the "
            f"determined parameters' truths inside their 95% intervals (target >= 90%: "
            f"{'met' if frac >= 0.9 else 'NOT met'}); misses {r['misses']}; worst channel RMS "
            f"weighted residual {r['worst_rms']:.3f}; solver statuses {r['statuses']}",
            flush=True,
        )
        for name in FREE:
            n, miss = r["per"].get(name, 0), r["misses"].get(name, 0)
            print(
                f"coverage: {name}: determined in {n} of {args.seeds} seeds, truth inside the "
                f"95% interval in {n - miss} of them ({(n - miss) / max(n, 1):.0%})",
                flush=True,
            )
    if args.only in (None, "sign"):
        r = bench_sign(args.seeds, 40.0)
        rows = r["rows"]
        for gen in ("figures", "printed"):
            mine = [row for row in rows if row[0] == gen]
            ok = sum(row[2] == gen for row in mine)
            statuses = {st: sum(row[6] == st for row in mine) for st in {row[6] for row in mine}}
            ru = [row[5][0] for row in mine]
            el = [row[4][0] for row in mine]
            print(
                f"sign: {gen}: recovered in {ok} of {len(mine)} seeds; log10 odds "
                f"{min(row[3] for row in mine):.4g} … {max(row[3] for row in mine):.4g}; rudder "
                f"cp {min(ru):+.3f} … {max(ru):+.3f} m, elevator cp {min(el):+.3f} … "
                f"{max(el):+.3f} m; statuses {statuses}",
                flush=True,
            )
        print(f"sign: generating reading recovered in every seed: {r['all']}", flush=True)


if __name__ == "__main__":
    main()
