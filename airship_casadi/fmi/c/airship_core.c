/* The airship FMU's core: its values, the model's evaluation, directional derivatives and the
 * RK4 co-simulation step. Shared by the FMI 2.0 and FMI 3.0 interfaces (airship_fmi2.c,
 * airship_fmi3.c), which include this file; it includes the model's generated C code
 * (airship_model.c, written by CasADi) and the sizes and value references of this FMU
 * (airship_config.h, written at export). Plain C99, libc and libm only. */

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "airship_config.h"

/* The CasADi functions are internal to the FMU: only the FMI functions are exported. */
#define CASADI_SYMBOL_EXPORT static
#include "airship_model.c"

#define AIRSHIP_MAX(a, b) ((a) > (b) ? (a) : (b))
#define SZ_ARG AIRSHIP_MAX(EVAL_SZ_ARG, FWD_SZ_ARG)
#define SZ_RES AIRSHIP_MAX(EVAL_SZ_RES, FWD_SZ_RES)
#define SZ_IW AIRSHIP_MAX(AIRSHIP_MAX(EVAL_SZ_IW, FWD_SZ_IW), 1)
#define SZ_W AIRSHIP_MAX(AIRSHIP_MAX(EVAL_SZ_W, FWD_SZ_W), 1)

/* What an FMU state holds: everything that is set, integrated or tuned. */
typedef struct {
    double time;
    double x[NX];  /* states */
    double v[NV];  /* inputs: controls, then wind */
    double p[NP];  /* tunable parameters */
    double step;   /* largest RK4 sub-step (s), co-simulation */
} AirshipValues;

typedef struct {
    AirshipValues s;
    double xdot[NX];
    double y[NY];
    int fresh; /* xdot and y belong to the current values */
    const casadi_real* arg[SZ_ARG];
    casadi_real* res[SZ_RES];
    casadi_int iw[SZ_IW];
    casadi_real w[SZ_W];
    double k[4][NX], xs[NX]; /* RK4 stages */
} AirshipCore;

/* Status codes of the core functions, mapped onto fmi2Status / fmi3Status by the interfaces. */
enum { CORE_OK = 0, CORE_BAD_REFERENCE = 1, CORE_BAD_VALUE = 2, CORE_EVAL_FAILED = 3 };

static void core_reset(AirshipCore* c) {
    c->s.time = 0.0;
    memcpy(c->s.x, AIRSHIP_START_X, sizeof c->s.x);
    memset(c->s.v, 0, sizeof c->s.v);
    memcpy(c->s.p, AIRSHIP_START_P, sizeof c->s.p);
    c->s.step = AIRSHIP_DEFAULT_STEP;
    c->fresh = 0;
}

static int all_finite(const double* a, int n) {
    for (int i = 0; i < n; i++)
        if (!isfinite(a[i])) return 0;
    return 1;
}

/* xdot (and y, unless NULL) at the state x and the current inputs and parameters. */
static int core_eval_at(AirshipCore* c, const double* x, double* xdot, double* y) {
    c->arg[0] = x;
    c->arg[1] = c->s.v;
    c->arg[2] = c->s.p;
    c->res[0] = xdot;
    c->res[1] = y;
    if (fmu_eval(c->arg, c->res, c->iw, c->w, 0)) return CORE_EVAL_FAILED;
    return all_finite(xdot, NX) ? CORE_OK : CORE_EVAL_FAILED;
}

static int core_update(AirshipCore* c) {
    if (c->fresh) return CORE_OK;
    int status = core_eval_at(c, c->s.x, c->xdot, c->y);
    if (status == CORE_OK) c->fresh = 1;
    return status;
}

static int in_block(unsigned vr, unsigned first, unsigned n) { return vr >= first && vr < first + n; }

static int core_get(AirshipCore* c, unsigned vr, double* value) {
    int status;
    if (vr == VR_TIME) {
        *value = c->s.time;
    } else if (in_block(vr, VR_X, NX)) {
        *value = c->s.x[vr - VR_X];
    } else if (in_block(vr, VR_DX, NX)) {
        if ((status = core_update(c)) != CORE_OK) return status;
        *value = c->xdot[vr - VR_DX];
    } else if (in_block(vr, VR_V, NV)) {
        *value = c->s.v[vr - VR_V];
    } else if (in_block(vr, VR_Y, NY)) {
        if ((status = core_update(c)) != CORE_OK) return status;
        *value = c->y[vr - VR_Y];
    } else if (in_block(vr, VR_P, NP)) {
        *value = c->s.p[vr - VR_P];
    } else if (vr == VR_STEP) {
        *value = c->s.step;
    } else {
        return CORE_BAD_REFERENCE;
    }
    return CORE_OK;
}

static int core_set(AirshipCore* c, unsigned vr, double value) {
    if (!isfinite(value)) return CORE_BAD_VALUE;
    if (in_block(vr, VR_X, NX)) {
        c->s.x[vr - VR_X] = value;
    } else if (in_block(vr, VR_V, NV)) {
        c->s.v[vr - VR_V] = value;
    } else if (in_block(vr, VR_P, NP)) {
        unsigned i = vr - VR_P;
        if (value < AIRSHIP_MIN_P[i] || (AIRSHIP_STRICT_P[i] && value == AIRSHIP_MIN_P[i]))
            return CORE_BAD_VALUE;
        c->s.p[i] = value;
    } else if (vr == VR_STEP) {
        if (!(value > 0.0)) return CORE_BAD_VALUE;
        c->s.step = value;
    } else {
        return CORE_BAD_REFERENCE;
    }
    c->fresh = 0;
    return CORE_OK;
}

/* sensitivity[i] = sum_j d unknown_i / d known_j seed[j]; knowns are states or inputs, unknowns
 * state derivatives, outputs or states. Exact: CasADi's forward-mode AD (fmu_fwd). */
static int core_directional(AirshipCore* c, const unsigned* unknowns, size_t n_unknowns,
                            const unsigned* knowns, size_t n_knowns, const double* seed,
                            double* sensitivity) {
    double dx[NX] = {0}, dv[NV > 0 ? NV : 1] = {0}, dxdot[NX], dy[NY];
    for (size_t j = 0; j < n_knowns; j++) {
        if (in_block(knowns[j], VR_X, NX))
            dx[knowns[j] - VR_X] += seed[j];
        else if (in_block(knowns[j], VR_V, NV))
            dv[knowns[j] - VR_V] += seed[j];
        else
            return CORE_BAD_REFERENCE;
    }
    c->arg[0] = c->s.x;
    c->arg[1] = c->s.v;
    c->arg[2] = c->s.p;
    c->arg[3] = dx;
    c->arg[4] = dv;
    c->res[0] = dxdot;
    c->res[1] = dy;
    if (fmu_fwd(c->arg, c->res, c->iw, c->w, 0)) return CORE_EVAL_FAILED;
    for (size_t i = 0; i < n_unknowns; i++) {
        unsigned vr = unknowns[i];
        if (in_block(vr, VR_DX, NX))
            sensitivity[i] = dxdot[vr - VR_DX];
        else if (in_block(vr, VR_Y, NY))
            sensitivity[i] = dy[vr - VR_Y];
        else if (in_block(vr, VR_X, NX))
            sensitivity[i] = dx[vr - VR_X];
        else
            return CORE_BAD_REFERENCE;
    }
    return CORE_OK;
}

/* Advance the state over h seconds with the classical RK4 method on n = ceil(h / step) equal
 * sub-steps, inputs held (zero-order hold); time advances by h. On failure nothing changes. */
static int core_rk4(AirshipCore* c, double h) {
    static const double a[3] = {0.5, 0.5, 1.0};
    double x[NX];
    int n = (int)ceil(h / c->s.step - 1e-9);
    if (n < 1) n = 1;
    double dt = h / n;
    memcpy(x, c->s.x, sizeof x);
    for (int step = 0; step < n; step++) {
        if (core_eval_at(c, x, c->k[0], NULL) != CORE_OK) return CORE_EVAL_FAILED;
        for (int stage = 0; stage < 3; stage++) {
            for (int i = 0; i < NX; i++) c->xs[i] = x[i] + a[stage] * dt * c->k[stage][i];
            if (core_eval_at(c, c->xs, c->k[stage + 1], NULL) != CORE_OK) return CORE_EVAL_FAILED;
        }
        for (int i = 0; i < NX; i++)
            x[i] += dt / 6.0 * (c->k[0][i] + 2.0 * c->k[1][i] + 2.0 * c->k[2][i] + c->k[3][i]);
    }
    if (!all_finite(x, NX)) return CORE_EVAL_FAILED;
    memcpy(c->s.x, x, sizeof x);
    c->s.time += h;
    c->fresh = 0;
    return CORE_OK;
}

/* A copy of the values (an FMU state); NULL when out of memory. */
static AirshipValues* core_save(const AirshipCore* c, AirshipValues* into) {
    if (into == NULL) into = (AirshipValues*)malloc(sizeof(AirshipValues));
    if (into != NULL) *into = c->s;
    return into;
}

static void core_restore(AirshipCore* c, const AirshipValues* from) {
    c->s = *from;
    c->fresh = 0;
}

/* A serialized FMU state: a size header (the bytes of AirshipValues) then the values. */
#define SERIALIZED_SIZE (sizeof(size_t) + sizeof(AirshipValues))

static int core_serialize(const AirshipValues* s, unsigned char* bytes, size_t size) {
    size_t n = sizeof(AirshipValues);
    if (size < SERIALIZED_SIZE) return CORE_BAD_VALUE;
    memcpy(bytes, &n, sizeof n);
    memcpy(bytes + sizeof n, s, n);
    return CORE_OK;
}

static int core_deserialize(const unsigned char* bytes, size_t size, AirshipValues* s) {
    size_t n;
    if (size != SERIALIZED_SIZE) return CORE_BAD_VALUE;
    memcpy(&n, bytes, sizeof n);
    if (n != sizeof(AirshipValues)) return CORE_BAD_VALUE;
    memcpy(s, bytes + sizeof n, n);
    return CORE_OK;
}

static const char* core_message(int status) {
    switch (status) {
        case CORE_BAD_REFERENCE: return "unknown or read-only value reference";
        case CORE_BAD_VALUE:
            return "value out of range (not finite, or below the parameter's minimum: rigid_mass, "
                   "air_density and rk4_max_step > 0, burn rates >= 0)";
        case CORE_EVAL_FAILED: return "the model evaluated to a non-finite value";
        default: return "ok";
    }
}
