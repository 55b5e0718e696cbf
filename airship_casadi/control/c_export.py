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
from .defaults import DEFAULT_OUTPUT_STEP, DEFAULT_TS, PLANT_STEP
from .defaults import EXPORT_KINDS as CONTROLLER_KINDS
from .lqr import LQRController, scheduled_lqr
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
            "void airship_controller_init(airship_controller_state *s);",
            "/* t (s), x[AIRSHIP_CTRL_NX] (SI, rad), applied[AIRSHIP_CTRL_NF]: the free controls",
            "   applied over the last sample; command[AIRSHIP_CTRL_NF] out. Returns 0. */",
            "int airship_controller_step(airship_controller_state *s, double t, const double *x,",
            "                            const double *applied, double *command);",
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

void airship_controller_init(airship_controller_state *s) {{
  int i;
  for (i = 0; i < AIRSHIP_CTRL_NI; ++i) s->xi[i] = s->last_error[i] = 0.0;
  for (i = 0; i < AIRSHIP_CTRL_NF; ++i) s->last_command[i] = 0.0;
  s->has_last = 0;
}}

int airship_controller_step(airship_controller_state *s, double t, const double *x,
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


_HARNESS = r"""/* The closed loop in C: controller, actuator limits, zero-order hold, RK4 plant.
   stdout: one line per sample: t, command[NF], applied[NF] (%.17g).
   stderr: wall time of the whole loop and of the controller steps (s). */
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

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(void) {
  double x[AIRSHIP_NX], xn[AIRSHIP_NX], u[AIRSHIP_NU], applied[AIRSHIP_NF], cmd[AIRSHIP_NF];
  double h = AIRSHIP_OUTPUT_STEP / AIRSHIP_SUBSTEPS, start, t0, dt, ctrl = 0.0, ctrl_max = 0.0;
  airship_controller_state s;
  int i, j, k, q;
  for (i = 0; i < AIRSHIP_NX; ++i) x[i] = AIRSHIP_X0[i];
  for (i = 0; i < AIRSHIP_NU; ++i) u[i] = AIRSHIP_U0[i];
  for (i = 0; i < AIRSHIP_NF; ++i) applied[i] = AIRSHIP_U0[AIRSHIP_FREE[i]];
  airship_controller_init(&s);
  start = now();
  for (k = 0; k < AIRSHIP_N_SAMPLES; ++k) {
    double t = k * AIRSHIP_TS;
    t0 = now();
    if (airship_controller_step(&s, t, x, applied, cmd) != 0) {
      fprintf(stderr, "controller step failed at t = %g s\n", t);
      return 1;
    }
    dt = now() - t0;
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
  fprintf(stderr, "loop %.6f s, controller %.6f s (max step %.3g s), %d samples\n",
          now() - start, ctrl, ctrl_max, AIRSHIP_N_SAMPLES);
  return 0;
}
"""

_MAKEFILE = """# Builds the closed-loop harness; needs a C99 compiler and libm only.
CC ?= cc
CFLAGS ?= -O2 -std=c99
OBJECTS = closed_loop.o airship_controller.o airship_plant.o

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
    controller: LQRController | None = None,
    ts: float = DEFAULT_TS,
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
    controller : LQRController, optional
        The controller to export (default: :func:`~.lqr.scheduled_lqr` of ``task``).
    ts : float
        Sample time (s).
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
    >>> import tempfile, pathlib
    >>> from airship_casadi.cases.cruise import cruise_task
    >>> folder = pathlib.Path(tempfile.mkdtemp()) / "lqr"
    >>> _ = export_controller(cruise_task(), "scheduled-lqr", folder)
    >>> sorted(p.name for p in folder.iterdir())[:4]
    ['MANIFEST.json', 'Makefile', 'airship_controller.c', 'airship_controller.h']
    """
    if kind not in CONTROLLER_KINDS:
        raise InputError(f"kind must be one of {list(CONTROLLER_KINDS)}, got {kind!r}")
    ts = positive("ts", ts, "s")
    task.samples(ts, output_step)  # whole numbers of samples and of output steps
    n_sub = max(1, math.ceil(output_step / positive("plant_step", plant_step, "s")))
    if controller is None:
        controller = scheduled_lqr(task, ts)
    if not isinstance(controller, LQRController):
        raise InputError(f"controller must be an LQRController, got {type(controller).__name__}")
    controller.start(task, ts)  # checks that the schedule fits the task
    header, source = _lqr_sources(task, controller)
    with OutputFolder(out) as folder:
        plant = _plant_source(task, folder.path)
        (folder / "airship_task.h").write_text(_task_header(task, ts, n_sub, output_step, plant))
        (folder / "airship_controller.h").write_text(header)
        (folder / "airship_controller.c").write_text(source)
        (folder / "closed_loop.c").write_text(_HARNESS)
        (folder / "Makefile").write_text(_MAKEFILE)
    return Path(out)


def plant_integrator(plant_step: float = PLANT_STEP) -> IntegratorOptions:
    """The Python loop's integrator that flies the exported plant's steps (RK4, steps of at
    most ``plant_step`` s)."""
    return IntegratorOptions(method="rk4", rk4_max_step=plant_step)
