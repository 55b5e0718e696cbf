"""Real-time-iteration NMPC against the converged NMPC and do-mpc, side by side in one process,
and the controllers exported as C.

* The QP solver by measurement (``--qp``): every CasADi QP plugin on the stage-wise QP as the
  RTI solves it (HPIPM told its stage structure), at the QPs the RTI prepared along a gust
  flight and with their feedback: median solve time, successes, and the first control step
  against qrqp's.
* The flights, in calm air and through the gust: per-step median, p99 and maximum of the RTI's
  feedback phase, its preparation and the whole step, in CasADi's virtual machine (VM) and
  compiled (``codegen=True``), against the converged NMPC's step; the closed-loop errors of the
  RTI against the converged NMPC's; do-mpc in calm air (its build, a user's cost, reported
  beside its steps; its Ipopt iterations).
* The C exports (scheduled LQR, RTI NMPC): built with the system compiler, the 5000 s calm
  flight in C: the loop's wall and CPU time, the per-step and feedback times (the harness's
  ``timing.csv``), the generated sources' bytes, the objects' text/data/bss (``size``) and
  the controller state's bytes.

The machine may be shared: the ratios, measured in one process, are what counts.

    python bench/bench_rti.py [--quick] [--qp [SOLVER ...]]
"""

from __future__ import annotations

import resource
import subprocess
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np
from common import Row, cli
from dompc_baseline import USER_IPOPT, DoMpcController, available

from airship_casadi.cases.cruise import PAPER_GUST, cruise_task
from airship_casadi.control import NMPC, Condition, run_closed_loop, run_metrics, scheduled_lqr
from airship_casadi.control.c_export import export_controller
from airship_casadi.control.defaults import DEFAULT_HORIZON
from airship_casadi.control.rti import QP_OPTIONS, QP_SOLVERS, RTI

TS = 10.0
HORIZON = DEFAULT_HORIZON


def _stats(times_s) -> dict[str, float]:
    ms = np.asarray(times_s, dtype=float) * 1e3
    return {"median": float(np.median(ms)), "p99": float(np.percentile(ms, 99)), "max": ms.max()}


def qp_solver_table(
    duration: float = 1000.0, samples: int = 20, solvers: tuple[str, ...] = QP_SOLVERS
) -> list[dict]:
    """Median solve time (ms) of every QP plugin on the stage-wise QP as the RTI solves it, at
    ``samples`` QPs the RTI prepared through the gust with their feedback (HPIPM told the
    stage structure; plugins that fail are reported), and how often the feedback needed it."""
    task = cruise_task(duration=duration)
    rti = RTI(task, TS, HORIZON)
    prep_fn = rti.functions["prepare"]
    names = [prep_fn.name_out(i) for i in range(7)]  # H, g, A, lba, uba, lbx, ubx (after x_0)
    captured = []
    call = rti.__call__

    def capture(t, x, applied):  # the prepared QP and the feedback it met
        prep, s = rti.prepared, rti.solver
        pf = np.concatenate([x[rti.problem.state_indices] / s._sx, applied / s._su])
        qp = [ca.DM(prep_fn.sparsity_out(n), prep[n]) for n in names]
        captured.append(({"qp": qp}, pf - prep["pf"], t))
        return call(t, x, applied)

    cond = Condition("gust", gust=PAPER_GUST)
    res = run_closed_loop(task, _Wrapped(rti, capture), cond)
    n_qp = int(np.count_nonzero(res.log.iterations))
    print(f"the feedback solved the QP on {n_qp} of {len(res.log)}")
    gust = [c for c in captured if 490.0 <= c[2] <= 700.0] or captured
    picks = gust[:: max(1, len(gust) // samples)][:samples]
    sz = rti._sizes
    structure = {
        "N": sz["N"],
        "nx": [sz["np"]] * (sz["N"] + 1),
        "nu": [sz["nf"]] * sz["N"] + [0],
        "ng": [(prep_fn.size1_out("A") - sz["N"] * sz["np"]) // sz["N"]] * sz["N"] + [0],
    }
    out, reference = [], None
    for qp_name in solvers:
        row = {"qp_solver": qp_name, "form": "stage-wise"}
        try:
            times, ok, first = [], 0, []
            for prep, dp, _t in picks:
                d = dict(zip(names, prep["qp"][:7]))
                args = {
                    "h": d["H"],
                    "g": d["g"],
                    "a": d["A"],
                    "lba": d["lba"],
                    "uba": d["uba"],
                    "lbx": np.r_[dp, np.asarray(d["lbx"]).ravel()],
                    "ubx": np.r_[dp, np.asarray(d["ubx"]).ravel()],
                }
                qp = ca.conic(
                    "q",
                    qp_name,
                    {"h": args["h"].sparsity(), "a": args["a"].sparsity()},
                    {
                        **QP_OPTIONS[qp_name],
                        **(structure if qp_name == "hpipm" else {}),
                        "error_on_fail": False,
                    },
                )
                t0 = time.perf_counter()
                sol = qp(**args)
                times.append(time.perf_counter() - t0)
                ok += bool(qp.stats()["success"])
                first.append(float(np.asarray(sol["x"]).ravel()[sz["np"]]))
            row.update(solve_ms=float(np.median(times) * 1e3), ok=f"{ok}/{len(picks)}")
            if qp_name == "qrqp":
                reference = np.array(first)
            if reference is not None:
                diff = np.abs(np.array(first) - reference).max()
                row["max_diff_first_step_vs_qrqp"] = float(diff)
        except Exception as exc:  # a plugin that cannot take this QP is reported, not fatal
            row["error"] = f"{type(exc).__name__}: {str(exc).strip().splitlines()[-1][:90]}"
        out.append(row)
        print(row, flush=True)
    return out


class _Wrapped:
    """The RTI with its call intercepted (the QP table's capture); the loop's Controller API."""

    def __init__(self, rti, call):
        self.rti, self.call, self.name = rti, call, rti.name

    def start(self, task, ts):
        self.rti.start(task, ts)

    def __call__(self, t, x, applied):
        return self.call(t, x, applied)


class _CpuTimed(_Wrapped):
    """A controller whose every call's CPU time (the thread's, s) is recorded in ``cpu``."""

    def __init__(self, ctrl):
        super().__init__(ctrl, ctrl)
        self.cpu: list[float] = []

    def start(self, task, ts):
        self.cpu = []
        super().start(task, ts)

    def __call__(self, t, x, applied):
        c0 = time.thread_time()
        command = self.rti(t, x, applied)
        self.cpu.append(time.thread_time() - c0)
        return command


def _c_flight(task, kind: str, controller) -> dict:
    """Export, build and fly ``controller`` in C; the timings (ms) and the memory footprint."""
    folder = Path(tempfile.mkdtemp()) / kind
    export_controller(task, kind, folder, controller=controller)
    t0 = time.perf_counter()
    subprocess.run(["make", "-s"], cwd=folder, check=True, capture_output=True, timeout=3600)
    build = time.perf_counter() - t0
    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
    run = subprocess.run(
        ["./closed_loop", "timing.csv"],
        cwd=folder,
        check=True,
        capture_output=True,
        text=True,
        timeout=3600,
    )
    loop = float(run.stderr.split()[1])
    cpu = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime - cpu0
    timing = np.loadtxt(folder / "timing.csv", delimiter=",", ndmin=2)
    objs = ["airship_controller.o"] + (["airship_rti.o"] if kind == "nmpc-rti" else [])
    size = subprocess.run(
        ["size", *objs, "closed_loop.o"], cwd=folder, capture_output=True, text=True
    ).stdout.splitlines()[1:]
    text = data = 0
    bss = 0
    for line in size:
        f = line.split()
        if f[-1] == "closed_loop.o":
            bss = int(f[2])  # the harness's static controller state (and the plant's work)
        else:
            text, data = text + int(f[0]), data + int(f[1])
    sources = sum(f.stat().st_size for f in folder.glob("airship_*.c"))
    return {
        "source": sources,
        "build_s": build,
        "loop_s": loop,
        "cpu_s": cpu,
        "step": _stats(timing[:, 2]),
        "feedback": _stats(timing[:, 1]),
        "text": text,
        "data": data,
        "bss": bss,
    }


def run(quick: bool = False) -> list[Row]:
    duration = 1000.0 if quick else 5000.0  # the gust starts at 500 s
    task = cruise_task(duration=duration)
    rows: list[Row] = []
    t0 = time.perf_counter()
    rti = RTI(task, TS, HORIZON)
    rti_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    rtic = RTI(task, TS, HORIZON, codegen=True)
    rtic_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    nmpc = NMPC(task, TS, HORIZON)
    nmpc_build = time.perf_counter() - t0
    dompc, d_build = None, None
    if available():
        t0 = time.perf_counter()
        dompc = DoMpcController(task, TS, HORIZON, ipopt=USER_IPOPT)
        d_build = time.perf_counter() - t0
    builds = (
        f"build: RTI {rti_build:.1f} s (VM), {rtic_build:.1f} s (compiled, C cached), "
        f"NMPC {nmpc_build:.1f} s" + (f", do-mpc {d_build:.1f} s" if d_build else "")
    )
    for kind in ("calm", "gust"):
        cond = Condition(kind, gust=PAPER_GUST if kind == "gust" else None)
        timed = _CpuTimed(nmpc)
        n_res = run_closed_loop(task, timed, cond)
        n_m, nm, nm_cpu = run_metrics(n_res), _stats(n_res.log.solve_time), _stats(timed.cpu)
        for label, ctrl in (("VM", rti), ("compiled", rtic)):
            r_res = run_closed_loop(task, ctrl, cond)
            fb, prep = _stats(ctrl.feedback_times), _stats(ctrl.preparation_times[1:])
            whole = _stats(r_res.log.solve_time)
            its = np.asarray(r_res.log.iterations)
            qps = int(np.count_nonzero(its))
            fb_qp = np.asarray(ctrl.feedback_times)[its > 0] * 1e3
            fb_qp_cpu = np.asarray(ctrl.feedback_cpu_times)[its > 0] * 1e3
            qp_note = (
                f"QP solved on {qps} of {len(r_res.log)} samples ({int(np.sum(its == 2))} by "
                f"the QP solver), its feedback {', '.join(f'{v:.2f}' for v in fb_qp)} ms "
                f"(CPU {', '.join(f'{v:.2f}' for v in fb_qp_cpu)} ms); "
            )
            # CPU times (the thread's): the phases apart from the scheduler of a loaded machine
            fb_cpu = _stats(ctrl.feedback_cpu_times)
            whole_cpu = _stats(np.add(ctrl.feedback_cpu_times, ctrl.preparation_cpu_times[1:]))
            fb_target = 5.0 if label == "VM" else {"median": 1.0, "p99": 3.0}
            for stat in ("median", "p99", "max"):
                tgt = fb_target if isinstance(fb_target, float) else fb_target.get(stat)
                rows.append(
                    Row(
                        "rti",
                        f"RTI feedback ({label}), {stat} ({kind})",
                        "RTI feedback",
                        fb[stat],
                        "NMPC step",
                        nm[stat],
                        "ms",
                        f"<= {tgt:g} ms" if tgt and stat != "max" else "",
                        fb[stat] <= tgt if tgt and stat != "max" else None,
                        (qp_note if stat == "median" else "") + f"CPU {fb_cpu[stat]:.3g} ms",
                    )
                )
                rows.append(
                    Row(
                        "rti",
                        f"RTI whole step ({label}), {stat} ({kind})",
                        "RTI step",
                        whole[stat],
                        "NMPC step",
                        nm[stat],
                        "ms",
                        (">= 20x" + (", <= 5 ms" if label == "compiled" else ""))
                        if stat == "median"
                        else "",
                        (nm[stat] / whole[stat] >= 20 and (label == "VM" or whole[stat] <= 5.0))
                        if stat == "median"
                        else None,
                        f"preparation {prep[stat]:.3g} ms; CPU: whole step "
                        f"{whole_cpu[stat]:.3g} ms, NMPC step {nm_cpu[stat]:.3g} ms "
                        f"({nm_cpu[stat] / whole_cpu[stat]:.1f}x)",
                    )
                )
            if label == "compiled":
                r_m = run_metrics(r_res)
                for err in ("pitch_error_deg", "altitude_error_m"):
                    ours, ref = r_m[f"max_{err}"], n_m[f"max_{err}"]
                    rows.append(
                        Row(
                            "rti",
                            f"max {err.replace('_', ' ')} ({kind})",
                            "RTI",
                            ours,
                            "converged NMPC",
                            ref,
                            err.rsplit("_", 1)[1],
                            "within 10%",
                            abs(ours - ref) <= 0.1 * abs(ref),
                            "inside the band" if kind == "calm" and r_m.get("within_band") else "",
                        )
                    )
        if dompc is not None and kind == "calm":
            d_res = run_closed_loop(task, dompc, cond)
            d_st = _stats(d_res.log.solve_time)
            its = (int(d_res.log.iterations[0]), float(np.median(d_res.log.iterations[1:])))
            per_step_with_build = d_st["median"] + d_build * 1e3 / len(d_res.log)
            for label, ours in (
                ("RTI whole step (compiled)", whole["median"]),
                ("converged NMPC step", nm["median"]),
            ):
                need = 50 if label.startswith("RTI") else 4
                rows.append(
                    Row(
                        "rti",
                        f"{label} vs do-mpc step, median ({kind})",
                        label,
                        ours,
                        "do-mpc step",
                        d_st["median"],
                        "ms",
                        f">= {need}x",
                        d_st["median"] / ours >= need,
                        f"do-mpc Ipopt iterations: first {its[0]}, then median {its[1]:g}; with "
                        f"its build spread over the flight {per_step_with_build:.0f} ms a step",
                    )
                )
    c_task = cruise_task(duration=5000.0)  # the C flights are always the 5000 s cruise
    c_runs = {"scheduled-lqr": scheduled_lqr(c_task, TS), "nmpc-rti": rti}
    for kind, ctrl in c_runs.items():
        c = _c_flight(c_task, kind, ctrl)
        for stat in ("median", "p99", "max"):
            rows.append(
                Row(
                    "rti",
                    f"C {kind}: step / feedback, {stat}",
                    "step",
                    c["step"][stat],
                    "feedback",
                    c["feedback"][stat],
                    "ms",
                    "",
                    None,
                )
            )
        rows.append(
            Row(
                "rti",
                f"C {kind}: 5000 s closed loop",
                "C loop",
                c["loop_s"],
                "",
                None,
                "s",
                "<= 0.5 s",
                c["loop_s"] <= 0.5,
                f"CPU {c['cpu_s']:.2f} s (user); build {c['build_s']:.0f} s; C sources "
                f"{c['source']} B; text {c['text']} B, data {c['data']} B, harness bss "
                f"(controller state + plant work) {c['bss']} B",
            )
        )
    work = {k: f.sz_w() for k, f in rti.functions.items()}
    rows[0].note = f"{builds}; work arrays (doubles) {work}; {rows[0].note}"
    return rows


def main() -> None:
    cli(run, __doc__, "1000 s flights")


if __name__ == "__main__":
    import sys

    if "--qp" in sys.argv:
        chosen = tuple(sys.argv[sys.argv.index("--qp") + 1 :])
        qp_solver_table(solvers=chosen or QP_SOLVERS)
    else:
        main()
