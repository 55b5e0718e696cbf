"""Controllers exported as dependency-free C, with the plant for software-in-the-loop.

:func:`export_controller` writes a folder that builds with any C99 compiler and needs only libm:

* ``airship_controller.h`` / ``airship_controller.c``: the controller step
  ``airship_controller_step(&state, t, x, applied, command)`` — the time (s), the state estimate
  (the model's state vector, SI, rad) and the free controls applied over the last sample in, the
  command for the free controls out — and ``airship_controller_init(&state)``. All memory is the
  caller's ``airship_controller_state`` (its size is fixed at export); the step allocates nothing.
* ``airship_plant.c`` (CasADi's code generation of one RK4 step of the burning model in calm air,
  ``airship_plant_step(x, u, h) -> x(t + h)``) and ``airship_plant.h`` (its workspace sizes);
* ``airship_task.h``: the task's start, sample time, actuator bounds and rate limits, and the
  plant's step;
* ``closed_loop.c``: a harness flying the closed loop (controller, actuator limits as
  :meth:`~.actuators.ActuatorLimits.apply` applies them, zero-order hold, the plant in RK4
  sub-steps as :class:`~airship_casadi.simulation.Simulator` takes them) and printing every
  sample's time, command and applied controls (``%.17g``), then the wall times to stderr;
* ``Makefile``: ``make`` builds ``closed_loop``; ``make run`` runs it.

Kinds (:data:`CONTROLLER_KINDS`, that is :data:`.defaults.EXPORT_KINDS`; the plant's largest
RK4 step :data:`.defaults.PLANT_STEP`, 0.5 s: stable for the fastest mode, −2.3 1/s, with a wide
margin, and the Python loop it is compared with flies the same steps):

* ``scheduled-lqr``: the law of :class:`~.gains.GainSchedule` (:mod:`.gains`: gains and trim
  feedforward interpolated on the measured fuel fraction, error integrals advanced on samples
  whose command was not limited), the schedule's arrays written as constants.
"""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import InputError
from ..outputs import OutputFolder
from ..settings import IntegratorOptions, rk4_step
from ..validation import positive
from ..version import __version__
from .defaults import DEFAULT_HORIZON, DEFAULT_OUTPUT_STEP, DEFAULT_TS, PLANT_STEP
from .defaults import EXPORT_KINDS as CONTROLLER_KINDS
from .lqr import LQRController, scheduled_lqr
from .rti import GENERATED_QP_SOLVERS, KKT_TOL, RTI
from .task import TrackingTask

__all__ = ["export_controller", "plant_integrator", "CONTROLLER_KINDS", "PLANT_STEP"]


def _array(values) -> str:
    return "{" + ", ".join(f"{float(v)!r}" for v in np.asarray(values, dtype=float).ravel()) + "}"


def _plant_source(task: TrackingTask, folder: Path) -> dict[str, int]:
    """``airship_plant.c``: one RK4 step of the task's model in calm air; returns the work
    sizes of the generated function."""
    m = task.model
    x, u, h = ca.SX.sym("x", m.nx), ca.SX.sym("u", m.nu), ca.SX.sym("h")
    w = ca.DM.zeros(m.nw)

    step = ca.Function(
        "airship_plant_step", [x, u, h], [rk4_step(lambda xx, _s: m.f(xx, u, w), x, h)]
    )
    gen = ca.CodeGenerator("airship_plant.c", {"with_header": True, "casadi_real": "double"})
    gen.add(step)
    gen.generate(str(folder) + "/")
    return {k: int(getattr(step, f"sz_{k}")()) for k in ("arg", "res", "iw", "w")}


def _task_header(task: TrackingTask, ts: float, n_sub: int, output_step: float, plant) -> str:
    lim = task.limits
    free = ", ".join(map(str, task.free_index))
    rate = ", ".join("HUGE_VAL" if math.isinf(r) else repr(float(r)) for r in lim.rate)
    lines = [
        f"/* The task flown by the harness (written by airship_casadi {__version__}). SI, rad. */",
        "#ifndef AIRSHIP_TASK_H",
        "#define AIRSHIP_TASK_H",
        "#include <math.h>",
        f"#define AIRSHIP_NX {task.model.nx}",
        f"#define AIRSHIP_NU {task.model.nu}",
        f"#define AIRSHIP_NF {len(task.controls)}",
        f"#define AIRSHIP_TS {ts!r}",
        f"#define AIRSHIP_N_SAMPLES {round(task.duration / ts)}",
        f"#define AIRSHIP_OUTPUTS_PER_SAMPLE {round(ts / output_step)}",
        f"#define AIRSHIP_OUTPUT_STEP {output_step!r}",
        f"#define AIRSHIP_SUBSTEPS {n_sub}  /* RK4 steps per output step */",
    ]
    lines += [f"#define AIRSHIP_PLANT_SZ_{k.upper()} {v}" for k, v in plant.items()]
    lines += [
        f"static const double AIRSHIP_X0[AIRSHIP_NX] = {_array(task.x0)};",
        f"static const double AIRSHIP_U0[AIRSHIP_NU] = {_array(task.u0)};",
        "/* positions of the free controls in the control vector */",
        f"static const int AIRSHIP_FREE[AIRSHIP_NF] = {{{free}}};",
        f"static const double AIRSHIP_LOWER[AIRSHIP_NF] = {_array(lim.lower)};",
        f"static const double AIRSHIP_UPPER[AIRSHIP_NF] = {_array(lim.upper)};",
        "/* rate limits (per second; HUGE_VAL: none) */",
        f"static const double AIRSHIP_RATE[AIRSHIP_NF] = {{{rate}}};",
        "#endif",
        "",
    ]
    return "\n".join(lines)


def _lqr_sources(task: TrackingTask, controller: LQRController) -> tuple[str, str]:
    sch = controller.schedule
    order = np.argsort(sch.fuel_fraction)
    m = task.model
    n, nf = len(sch), len(sch.controls)
    nl, ni = len(sch.states), len(sch.outputs)
    idx = [m.index(s) for s in sch.states]
    fuel = m.layout.state.indices("fuel")
    velocity = m.layout.state.indices("velocity")
    h0, climb = sch.reference["altitude"]
    header = "\n".join(
        [
            f"/* The scheduled LQR's step (written by airship_casadi {__version__}). */",
            "#ifndef AIRSHIP_CONTROLLER_H",
            "#define AIRSHIP_CONTROLLER_H",
            f"#define AIRSHIP_CTRL_NF {nf}  /* free controls: {', '.join(sch.controls)} */",
            f"#define AIRSHIP_CTRL_NI {ni}  /* integrated errors: {', '.join(sch.outputs)} */",
            f"#define AIRSHIP_CTRL_NX {m.nx}  /* the state estimate: the model's state vector */",
            "/* the controller's whole memory: no allocation anywhere */",
            "typedef struct {",
            "  double xi[AIRSHIP_CTRL_NI];        /* error integrals */",
            "  double last_error[AIRSHIP_CTRL_NI];",
            "  double last_command[AIRSHIP_CTRL_NF];",
            "  int has_last;",
            "} airship_controller_state;",
            "int airship_controller_init(airship_controller_state *s); /* returns 0 */",
            "/* t (s), x[AIRSHIP_CTRL_NX] (SI, rad), applied[AIRSHIP_CTRL_NF]: the free controls",
            "   applied over the last sample; command[AIRSHIP_CTRL_NF] out. Returns 0. */",
            "int airship_controller_step(airship_controller_state *s, double t, const double *x,",
            "                            const double *applied, double *command);",
            "/* the step in its two phases: the law (feedback), then nothing to prepare */",
            "int airship_controller_feedback(airship_controller_state *s, double t,",
            "                                const double *x, const double *applied,",
            "                                double *command);",
            "int airship_controller_prepare(airship_controller_state *s, double t_next);",
            "#endif",
            "",
        ]
    )
    error_lines = []
    for r, name in enumerate(sch.outputs):
        channel, value, rate = sch.reference["outputs"][name]
        if channel == "altitude":
            y = f"-x[{m.index('z')}]"
        elif channel == "airspeed":
            y = "sqrt(" + " + ".join(f"x[{i}] * x[{i}]" for i in velocity) + ")"
        else:
            y = f"x[{m.index(channel)}]"
        error_lines.append(f"  e[{r}] = {y} - ({float(value)!r} + {float(rate)!r} * t);")
    source = f"""/* The scheduled LQR (airship_casadi {__version__}): the law of GainSchedule,
   f = total fuel / capacity; dx = x_lin - x_op(f), dz = z + h_ref(t);
   u = u_op(f) - K(f) [dx; xi]; xi += ts e after each sample whose command was not limited;
   K, x_op, u_op linear in f between the points, held beyond; h_ref(t) = h0 + climb t. */
#include <math.h>
#include "airship_controller.h"

#define NP {n}
#define NL {nl}
#define NA {nl + ni}
static const double FRACTION[NP] = {_array(sch.fuel_fraction[order])};
static const double K[NP][AIRSHIP_CTRL_NF][NA] = {_array(sch.K[order])};
static const double XOP[NP][NL] = {_array(sch.x_op[order])};
static const double UOP[NP][AIRSHIP_CTRL_NF] = {_array(sch.u_op[order])};
static const int IDX[NL] = {{{", ".join(map(str, idx))}}};
static const int FUEL[{len(fuel)}] = {{{", ".join(map(str, fuel))}}};
#define N_FUEL {len(fuel)}
#define Z_ROW {sch.states.index("z")}
#define CAPACITY {task.fuel_capacity!r}
#define TS {sch.ts!r}
#define H0 {float(h0)!r}
#define CLIMB {float(climb)!r}

int airship_controller_init(airship_controller_state *s) {{
  int i;
  for (i = 0; i < AIRSHIP_CTRL_NI; ++i) s->xi[i] = s->last_error[i] = 0.0;
  for (i = 0; i < AIRSHIP_CTRL_NF; ++i) s->last_command[i] = 0.0;
  s->has_last = 0;
  return 0;
}}

int airship_controller_step(airship_controller_state *s, double t, const double *x,
                            const double *applied, double *command) {{
  int flag = airship_controller_feedback(s, t, x, applied, command);
  return flag != 0 ? flag : airship_controller_prepare(s, t + TS);
}}

int airship_controller_prepare(airship_controller_state *s, double t_next) {{
  (void)s;
  (void)t_next;
  return 0;
}}

int airship_controller_feedback(airship_controller_state *s, double t, const double *x,
                                const double *applied, double *command) {{
  double f = 0.0, w, href, dx[NA], e[AIRSHIP_CTRL_NI];
  int i, j, lo, hi, below, same;
  if (s->has_last) {{
    same = 1;
    for (i = 0; i < AIRSHIP_CTRL_NF; ++i) same = same && applied[i] == s->last_command[i];
    if (same)
      for (i = 0; i < AIRSHIP_CTRL_NI; ++i) s->xi[i] = s->xi[i] + TS * s->last_error[i];
  }}
  for (i = 0; i < N_FUEL; ++i) f += x[FUEL[i]];
  f = f / CAPACITY;
  if (NP == 1) {{
    lo = hi = 0;
    w = 0.0;
  }} else {{
    below = 0; /* the points below f: numpy's searchsorted */
    for (i = 0; i < NP; ++i) below += FRACTION[i] < f;
    lo = below - 1;
    if (lo < 0) lo = 0;
    if (lo > NP - 2) lo = NP - 2;
    hi = lo + 1;
    w = (f - FRACTION[lo]) / (FRACTION[hi] - FRACTION[lo]);
    if (w < 0.0) w = 0.0;
    if (w > 1.0) w = 1.0;
  }}
  href = H0 + CLIMB * t;
  for (i = 0; i < NL; ++i) dx[i] = x[IDX[i]] - ((1 - w) * XOP[lo][i] + w * XOP[hi][i]);
  dx[Z_ROW] = x[IDX[Z_ROW]] + href;
  for (i = 0; i < AIRSHIP_CTRL_NI; ++i) dx[NL + i] = s->xi[i];
  for (j = 0; j < AIRSHIP_CTRL_NF; ++j) {{
    double acc = 0.0;
    for (i = 0; i < NA; ++i) acc += ((1 - w) * K[lo][j][i] + w * K[hi][j][i]) * dx[i];
    command[j] = ((1 - w) * UOP[lo][j] + w * UOP[hi][j]) - acc;
  }}
{chr(10).join(error_lines)}
  for (i = 0; i < AIRSHIP_CTRL_NI; ++i) s->last_error[i] = e[i];
  for (j = 0; j < AIRSHIP_CTRL_NF; ++j) s->last_command[j] = command[j];
  s->has_last = 1;
  return 0;
}}
"""
    return header, source


_RTI_FUNCTIONS = ("prepare", "feedback", "expand", "shift")


def _rti_sources(task: TrackingTask, rti: RTI, folder: Path) -> tuple[str, str, dict]:
    """``airship_rti.c``/``.h`` (CasADi's code of the RTI's phases, the QP solver qrqp in it)
    and the controller step around them; returns the header, the source and the sizes."""
    if rti.qp_solver not in GENERATED_QP_SOLVERS:
        raise InputError(
            f"the C export needs a QP solver whose code CasADi generates "
            f"({list(GENERATED_QP_SOLVERS)}), the RTI has {rti.qp_solver!r}"
        )
    fns = {k: rti.functions[k] for k in _RTI_FUNCTIONS}
    gen = ca.CodeGenerator("airship_rti.c", {"with_header": True, "casadi_real": "double"})
    for f in fns.values():
        gen.add(f)
    gen.generate(str(folder) + "/")
    s, prob, sz = rti.solver, rti.problem, rti._sizes
    prep, fb = fns["prepare"], fns["feedback"]
    qp = [prep.name_out(i) for i in range(prep.n_out())]  # the QP's arrays, then L
    work = {k: max(int(getattr(f, f"sz_{k}")()) for f in fns.values()) for k in ("arg", "res")}
    work.update({k: max(int(getattr(f, f"sz_{k}")()) for f in fns.values()) for k in ("iw", "w")})
    w0, pf0 = rti._start_point()
    nw, npf, na, nf = s.n_decision, sz["np"], sz["na"], sz["nf"]
    fields = [f"  double {n}[{prep.nnz_out(n)}];" for n in qp]
    header = "\n".join(
        [
            f"/* The RTI NMPC's step (written by airship_casadi {__version__}): preparation and",
            "   feedback apart; all memory in the caller's state, nothing allocated. */",
            "#ifndef AIRSHIP_CONTROLLER_H",
            "#define AIRSHIP_CONTROLLER_H",
            '#include "airship_rti.h"',
            f"#define AIRSHIP_CTRL_NF {nf}  /* free controls: {', '.join(task.controls)} */",
            f"#define AIRSHIP_CTRL_NX {task.model.nx}  /* the state estimate: the model's state */",
            f"#define AIRSHIP_RTI_NW {nw}  /* the NLP's decision vector (scaled) */",
            f"#define AIRSHIP_RTI_NP {npf}  /* the feedback parameters [x0; u_prev] (scaled) */",
            f"#define AIRSHIP_RTI_NV {sz['nv']}  /* the QP's variables: the control steps */",
            "/* work sizes of the generated functions (the largest of the four) */",
            *[f"#define AIRSHIP_RTI_SZ_{k.upper()} {v}" for k, v in work.items()],
            "typedef struct {",
            "  double w[AIRSHIP_RTI_NW];   /* the linearisation point */",
            "  double pf[AIRSHIP_RTI_NP];  /* its predicted feedback parameters */",
            "  double w_new[AIRSHIP_RTI_NW];",
            "  double dv[AIRSHIP_RTI_NV], dp[AIRSHIP_RTI_NP], kkt, qp_solved;",
            "  /* the condensed QP and the stage maps, written by the preparation */",
            *fields,
            "  double t_prepared;",
            "  int failed;  /* the last feedback's QP failed: the fallback was flown */",
            "  const casadi_real *arg[AIRSHIP_RTI_SZ_ARG];",
            "  casadi_real *res[AIRSHIP_RTI_SZ_RES];",
            "  casadi_int iw[AIRSHIP_RTI_SZ_IW + 1];",
            "  casadi_real work[AIRSHIP_RTI_SZ_W + 1];",
            "} airship_controller_state;",
            "/* the start plan (converged offline) and the first preparation; returns 0 */",
            "int airship_controller_init(airship_controller_state *s);",
            "/* feedback: t (s), x[AIRSHIP_CTRL_NX] (SI, rad), applied[AIRSHIP_CTRL_NF] (the",
            "   free controls applied over the last sample) in, command[AIRSHIP_CTRL_NF] out.",
            "   Returns 0, 1 when the QP failed (command: the shifted previous plan's), -1 when",
            "   t is not the prepared sample's time. */",
            "int airship_controller_feedback(airship_controller_state *s, double t,",
            "                                const double *x, const double *applied,",
            "                                double *command);",
            "/* preparation of the sample at t_next (s): expand, shift, linearise, condense */",
            "int airship_controller_prepare(airship_controller_state *s, double t_next);",
            "/* feedback, then the preparation of t + ts */",
            "int airship_controller_step(airship_controller_state *s, double t, const double *x,",
            "                            const double *applied, double *command);",
            "#endif",
            "",
        ]
    )

    def call(fn: ca.Function, ins: list[str], outs: list[str]) -> str:
        lines = [f"  s->arg[{i}] = {v};" for i, v in enumerate(ins)]
        lines += [f"  s->res[{i}] = {v};" for i, v in enumerate(outs)]
        lines.append(f"  flag = {fn.name()}(s->arg, s->res, s->iw, s->work, 0);")
        return "\n".join(lines)

    qp_in = [f"s->{n}" for n in qp[:-1]]
    source = f"""/* The RTI NMPC (airship_casadi {__version__}): one Gauss-Newton SQP step per
   sample, the phases generated by CasADi (airship_rti.c, the QP solver qrqp in it). */
#include <math.h>
#include "airship_controller.h"

#define TS {rti.ts!r}
#define KKT_TOL {KKT_TOL!r}
static const double W0[AIRSHIP_RTI_NW] = {_array(np.asarray(w0).ravel())};
static const double PF0[AIRSHIP_RTI_NP] = {_array(np.asarray(pf0).ravel())};
/* the state estimate's entries the NLP holds, and the scales of the scaled variables */
static const int IDX[{na}] = {{{", ".join(map(str, prob.state_indices))}}};
static const double SX[{na}] = {_array(s._sx)};
static const double SU[{nf}] = {_array(s._su)};

static int linearise(airship_controller_state *s, double t_next) {{
  int flag;
  double t = t_next;
{call(prep, ["s->w", "s->pf", "&t"], [f"s->{n}" for n in qp])}
  s->t_prepared = t_next;
  return flag;
}}

int airship_controller_init(airship_controller_state *s) {{
  int i;
  for (i = 0; i < AIRSHIP_RTI_NW; ++i) s->w[i] = W0[i];
  for (i = 0; i < AIRSHIP_RTI_NP; ++i) s->pf[i] = PF0[i];
  s->failed = 0;
  return linearise(s, 0.0);
}}

int airship_controller_feedback(airship_controller_state *s, double t, const double *x,
                                const double *applied, double *command) {{
  int i, flag;
  if (fabs(t - s->t_prepared) > 1e-9 * TS) return -1;
  for (i = 0; i < {na}; ++i) s->dp[i] = x[IDX[i]] / SX[i] - s->pf[i];
  for (i = 0; i < {nf}; ++i) s->dp[{na} + i] = applied[i] / SU[i] - s->pf[{na} + i];
{call(fb, [*qp_in, f"s->w + {na}", "s->dp"], ["s->dv", "command", "&s->kkt", "&s->qp_solved"])}
  s->failed = flag != 0 || !(s->kkt <= KKT_TOL);
  if (s->failed) /* the shifted previous plan's first control */
    for (i = 0; i < {nf}; ++i) command[i] = s->w[{na} + i] * SU[i];
  return s->failed;
}}

int airship_controller_prepare(airship_controller_state *s, double t_next) {{
  int i, flag;
  if (s->failed) {{
    for (i = 0; i < AIRSHIP_RTI_NW; ++i) s->w_new[i] = s->w[i];
  }} else {{
{call(fns["expand"], ["s->w", "s->L", "s->dv", "s->dp"], ["s->w_new"])}
    if (flag) return flag;
  }}
{call(fns["shift"], ["s->w_new"], ["s->w", "s->pf"])}
  if (flag) return flag;
  return linearise(s, t_next);
}}

int airship_controller_step(airship_controller_state *s, double t, const double *x,
                            const double *applied, double *command) {{
  int flag = airship_controller_feedback(s, t, x, applied, command);
  if (flag < 0) return flag;
  return airship_controller_prepare(s, t + TS) != 0 ? -1 : flag;
}}
"""
    return (
        header,
        source,
        {"work": work, "state_doubles": nw * 2 + npf + sum(prep.nnz_out(n) for n in qp)},
    )


_HARNESS = r"""/* The closed loop in C: controller, actuator limits, zero-order hold, RK4 plant.
   stdout: one line per sample: t, command[NF], applied[NF] (%.17g).
   stderr: wall time of the whole loop and of the controller steps (s).
   closed_loop FILE: also every sample's feedback and whole-step wall times (s) into FILE. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "airship_task.h"
#include "airship_controller.h"
#include "airship_plant.h"

static const casadi_real *plant_arg[AIRSHIP_PLANT_SZ_ARG];
static casadi_real *plant_res[AIRSHIP_PLANT_SZ_RES];
static casadi_int plant_iw[AIRSHIP_PLANT_SZ_IW + 1];
static casadi_real plant_w[AIRSHIP_PLANT_SZ_W + 1];
static airship_controller_state s; /* the controller's memory, fixed at export */

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv) {
  double x[AIRSHIP_NX], xn[AIRSHIP_NX], u[AIRSHIP_NU], applied[AIRSHIP_NF], cmd[AIRSHIP_NF];
  double h = AIRSHIP_OUTPUT_STEP / AIRSHIP_SUBSTEPS, start, t0, t1, dt, ctrl = 0.0;
  double ctrl_max = 0.0;
  FILE *timing = argc > 1 ? fopen(argv[1], "w") : NULL;
  int i, j, k, q, flag, failed = 0;
  if (argc > 1 && timing == NULL) {
    fprintf(stderr, "cannot write %s\n", argv[1]);
    return 1;
  }
  for (i = 0; i < AIRSHIP_NX; ++i) x[i] = AIRSHIP_X0[i];
  for (i = 0; i < AIRSHIP_NU; ++i) u[i] = AIRSHIP_U0[i];
  for (i = 0; i < AIRSHIP_NF; ++i) applied[i] = AIRSHIP_U0[AIRSHIP_FREE[i]];
  if (airship_controller_init(&s) != 0) {
    fprintf(stderr, "controller init failed\n");
    return 1;
  }
  start = now();
  for (k = 0; k < AIRSHIP_N_SAMPLES; ++k) {
    double t = k * AIRSHIP_TS;
    t0 = now();
    flag = airship_controller_feedback(&s, t, x, applied, cmd);
    t1 = now();
    if (flag < 0 || airship_controller_prepare(&s, t + AIRSHIP_TS) != 0) {
      fprintf(stderr, "controller step failed at t = %g s\n", t);
      return 1;
    }
    failed += flag > 0; /* a fallback command (the log's "qp failed") */
    dt = now() - t0;
    if (timing != NULL) fprintf(timing, "%.17g,%.9g,%.9g\n", t, t1 - t0, dt);
    ctrl += dt;
    if (dt > ctrl_max) ctrl_max = dt;
    for (i = 0; i < AIRSHIP_NF; ++i) { /* the rate limit, then the bounds */
      double step = AIRSHIP_RATE[i] * AIRSHIP_TS, lo = applied[i] - step, hi = applied[i] + step;
      double r = cmd[i] < lo ? lo : (cmd[i] > hi ? hi : cmd[i]);
      double a = r < AIRSHIP_LOWER[i] ? AIRSHIP_LOWER[i] : r;
      applied[i] = a > AIRSHIP_UPPER[i] ? AIRSHIP_UPPER[i] : a;
      u[AIRSHIP_FREE[i]] = applied[i];
    }
    printf("%.17g", t);
    for (i = 0; i < AIRSHIP_NF; ++i) printf(",%.17g", cmd[i]);
    for (i = 0; i < AIRSHIP_NF; ++i) printf(",%.17g", applied[i]);
    printf("\n");
    plant_arg[0] = x;
    plant_arg[1] = u;
    plant_arg[2] = &h;
    plant_res[0] = xn;
    for (q = 0; q < AIRSHIP_OUTPUTS_PER_SAMPLE * AIRSHIP_SUBSTEPS; ++q) {
      airship_plant_step(plant_arg, plant_res, plant_iw, plant_w, 0);
      for (j = 0; j < AIRSHIP_NX; ++j) x[j] = xn[j];
    }
  }
  if (timing != NULL) fclose(timing);
  fprintf(stderr, "loop %.6f s, controller %.6f s (max step %.3g s), %d samples, %d fallbacks\n",
          now() - start, ctrl, ctrl_max, AIRSHIP_N_SAMPLES, failed);
  return 0;
}
"""

_MAKEFILE = """# Builds the closed-loop harness; needs a C99 compiler and libm only.
CC ?= cc
CFLAGS ?= -O1 -std=c99  # -O2 evaluates no faster and compiles the RTI much slower
OBJECTS = closed_loop.o airship_controller.o airship_plant.o{extra}

closed_loop: $(OBJECTS)
\t$(CC) $(CFLAGS) -o $@ $(OBJECTS) -lm

%.o: %.c
\t$(CC) $(CFLAGS) -c $< -o $@

run: closed_loop
\t./closed_loop > commands.csv

clean:
\trm -f closed_loop $(OBJECTS) commands.csv

.PHONY: run clean
"""


def export_controller(
    task: TrackingTask,
    kind: str,
    out: str | Path,
    *,
    controller: LQRController | RTI | None = None,
    ts: float = DEFAULT_TS,
    horizon: float = DEFAULT_HORIZON,
    plant_step: float = PLANT_STEP,
    output_step: float = DEFAULT_OUTPUT_STEP,
) -> Path:
    """Write the C export of a controller of ``task`` to the folder ``out`` (module docstring).

    Parameters
    ----------
    task : TrackingTask
        The task (start, reference, actuator limits, duration of the harness's flight).
    kind : str
        One of :data:`CONTROLLER_KINDS`.
    out : str or Path
        The folder to write (replaced as a whole, :class:`~airship_casadi.outputs.OutputFolder`).
    controller : LQRController or RTI, optional
        The controller to export (default: :func:`~.lqr.scheduled_lqr` of ``task``, or the
        :class:`~.rti.RTI` of ``task`` with qrqp).
    ts : float
        Sample time (s).
    horizon : float
        Prediction horizon of the default RTI (s).
    plant_step : float
        Largest RK4 step of the harness's plant (s).
    output_step : float
        The plant's output step (s), split into equal RK4 steps; ``ts`` must be a whole number
        of them (as in :func:`~.loop.run_closed_loop`).

    Returns
    -------
    Path
        ``out``.

    Examples
    --------
    A task of 100 s built from its parts (the cruise's are in ``airship_casadi.cases.cruise``),
    its RTI NMPC over a 30 s horizon written as C:

    >>> import tempfile, pathlib
    >>> from airship_casadi import AirshipModel, AirshipParams, Trimmer
    >>> from airship_casadi.control import ActuatorLimits, Channel, Reference, TrackingTask
    >>> params = AirshipParams.as500()
    >>> trim = Trimmer(params).steady_state({"T_main": 20.0}, fuel_fraction=1.0)
    >>> model, controls = AirshipModel(params), ("T_main", "delta_e")
    >>> pitch = Channel("theta", Reference(float(trim.x[model.index("theta")])), scale=0.01)
    >>> task = TrackingTask(
    ...     model,
    ...     trim.x,
    ...     trim.u,
    ...     controls,
    ...     ActuatorLimits.of(params, controls),
    ...     {"pitch": pitch},
    ...     hold=(),
    ...     duration=100.0,
    ... )
    >>> folder = pathlib.Path(tempfile.mkdtemp()) / "rti"
    >>> _ = export_controller(task, "nmpc-rti", folder, horizon=30.0)
    >>> sorted(p.name for p in folder.iterdir())[:5]
    ['MANIFEST.json', 'Makefile', 'airship_controller.c', 'airship_controller.h', 'airship_plant.c']
    """
    if kind not in CONTROLLER_KINDS:
        raise InputError(f"kind must be one of {list(CONTROLLER_KINDS)}, got {kind!r}")
    ts = positive("ts", ts, "s")
    task.samples(ts, output_step)  # whole numbers of samples and of output steps
    n_sub = max(1, math.ceil(output_step / positive("plant_step", plant_step, "s")))
    wanted = LQRController if kind == "scheduled-lqr" else RTI
    if controller is None:
        controller = (
            scheduled_lqr(task, ts)
            if kind == "scheduled-lqr"
            else RTI(task, ts, horizon, qp_solver="qrqp")
        )
    if not isinstance(controller, wanted):
        raise InputError(
            f"controller of kind {kind} must be an {wanted.__name__}, got "
            f"{type(controller).__name__}"
        )
    controller.start(task, ts)  # checks that the controller was built for the task
    with OutputFolder(out) as folder:
        extra = ""
        if kind == "scheduled-lqr":
            header, source = _lqr_sources(task, controller)
        else:
            header, source, _ = _rti_sources(task, controller, folder.path)
            extra = " airship_rti.o"
        plant = _plant_source(task, folder.path)
        (folder / "airship_task.h").write_text(_task_header(task, ts, n_sub, output_step, plant))
        (folder / "airship_controller.h").write_text(header)
        (folder / "airship_controller.c").write_text(source)
        (folder / "closed_loop.c").write_text(_HARNESS)
        (folder / "Makefile").write_text(_MAKEFILE.format(extra=extra))
    return Path(out)


def plant_integrator(plant_step: float = PLANT_STEP) -> IntegratorOptions:
    """The Python loop's integrator that flies the exported plant's steps (RK4, steps of at
    most ``plant_step`` s)."""
    return IntegratorOptions(method="rk4", rk4_max_step=plant_step)
