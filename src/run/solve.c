/* solve_: ARKODE and KINSOL drivers (see include/tdsim/solve.h).
 * Invariant: SUNDIALS never prints (error handlers store the message in the handle); every
 * SUNDIALS object is owned by one solve handle or one steady_solve call. */
#include "tdsim/solve.h"
#include "tdsim/units.h"
#include "nvec_fast.h"
#include "rkc.h"

#include <arkode/arkode_erkstep.h>
#include <kinsol/kinsol.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { METHOD_RK4 = 0, METHOD_HEUN, METHOD_BS3, METHOD_DP5, METHOD_KW3, METHOD_RKC, METHOD_AUTO };

static const param_desc solver_desc[] = {
    {.key = "scheme", .type = PARAM_ENUM, .unit = "-", .def = SOLVE_ADAPTIVE,
     .choices = "fixed|adaptive", .offset = offsetof(solver_params, scheme),
     .doc = "adaptive: error-controlled (default, converged); fixed: step_closed_deg / "
            "step_open_deg (Rakopoulos et al.; under-resolves valve flow near equal pressures, README)"},
    {.key = "method", .type = PARAM_ENUM, .unit = "-", .def = METHOD_AUTO,
     .choices = "rk4|heun|bs3|dp5|kw3|rkc|auto", .offset = offsetof(solver_params, method),
     .doc = "explicit Runge-Kutta method; rkc: Runge-Kutta-Chebyshev (adaptive only); auto: rk4 "
            "for the fixed scheme, rkc for adaptive"},
    {.key = "step_closed_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 0.25,
     .min = 0, .max = 10, .flags = PARAM_MIN_EXCL, .offset = offsetof(solver_params, step_closed),
     .doc = "fixed step while any cylinder is closed, IVC..EVO (Rakopoulos et al.: 1/4 deg)"},
    {.key = "step_open_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 0.5,
     .min = 0, .max = 10, .flags = PARAM_MIN_EXCL, .offset = offsetof(solver_params, step_open),
     .doc = "fixed step otherwise (Rakopoulos et al.: 1/2 deg)"},
    {.key = "rtol", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 5e-5, .min = 1e-12, .max = 0.1,
     .offset = offsetof(solver_params, rtol), .doc = "relative tolerance (adaptive)"},
    {.key = "atol_scale", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 1e-5, .min = 1e-14,
     .max = 0.1, .offset = offsetof(solver_params, atol_scale),
     .doc = "absolute tolerance as a fraction of each state's typical magnitude (adaptive)"},
    {.key = "max_step_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 2, .min = 0,
     .max = 90, .flags = PARAM_MIN_EXCL, .offset = offsetof(solver_params, max_step),
     .doc = "largest step (adaptive)"},
    {.key = "orifice_pi_lin", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 0.98, .min = 0.9,
     .max = 0.99999, .offset = offsetof(solver_params, pi_lin),
     .doc = "pressure ratio above which orifice flow is regularised (finite slope at dp -> 0)"},
    {.key = "rkc_max_stages", .type = PARAM_INT, .unit = "1", .def = 40, .min = 2, .max = 1000,
     .offset = offsetof(solver_params, rkc_max_stages),
     .doc = "most stages of an RKC step (its stable step grows as the stages squared)"},
    {.key = "max_steps", .type = PARAM_INT, .unit = "1", .def = 100000, .min = 10, .max = 100000000,
     .offset = offsetof(solver_params, max_steps), .doc = "step limit per call (adaptive)"},
};

const param_section solver_param_section = {
    .name = "solver", .doc = "time integration (ARKODE explicit Runge-Kutta)",
    .params = solver_desc, .n = sizeof solver_desc / sizeof solver_desc[0],
};

static const param_desc steady_desc[] = {
    {.key = "method", .type = PARAM_ENUM, .unit = "-", .def = STEADY_ACCEL,
     .choices = "accelerated|plain|none", .offset = offsetof(steady_params, method),
     .doc = "periodic steady state: KINSOL Anderson fixed point, plain cycle relaxation, or none"},
    {.key = "tol", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 2e-4, .min = 1e-12, .max = 0.1,
     .offset = offsetof(steady_params, tol),
     .doc = "max |G(x) - x| / scale over the states at convergence (a few times the cycle map's "
            "noise at the default tolerances; the answer then lies about as far from the fixed "
            "point as the integration error, README Speed; 1e-6 for a converged state)"},
    {.key = "max_cycles", .type = PARAM_INT, .unit = "1", .def = 300, .min = 1, .max = 100000,
     .offset = offsetof(steady_params, max_cycles), .doc = "cycle evaluations allowed"},
    {.key = "anderson_depth", .type = PARAM_INT, .unit = "1", .def = 5, .min = 0, .max = 50,
     .offset = offsetof(steady_params, anderson_m), .doc = "Anderson acceleration memory"},
    {.key = "damping", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 1.0, .min = 0.05, .max = 1,
     .offset = offsetof(steady_params, damping), .doc = "Anderson damping (1 = undamped)"},
    {.key = "warmup_cycles", .type = PARAM_INT, .unit = "1", .def = 3, .min = 0, .max = 1000,
     .offset = offsetof(steady_params, warmup),
     .doc = "plain cycles before the accelerated iteration (moves a rough guess into the basin)"},
    {.key = "shaft_power_tol", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 1e-3,
     .min = 1e-8, .max = 0.1, .offset = offsetof(steady_params, shaft_tol),
     .doc = "the turbocharger is steady when its mean power imbalance is below this fraction of "
            "the compressor power (tol reads the other states per cycle)"},
    {.key = "shaft_gain", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 0.3, .min = 0.01,
     .max = 5, .offset = offsetof(steady_params, shaft_gain),
     .doc = "held turbocharger: speed change per power imbalance, both relative (a gain: the "
            "steady state found does not depend on it, only how fast)"},
    {.key = "indicated_efficiency_guess", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 0.4,
     .min = 0.05, .max = 0.7, .offset = offsetof(steady_params, eta_guess),
     .doc = "indicated efficiency assumed for the rack correction of a governed search (a gain: "
            "the steady state found does not depend on it, only how fast)"},
};

const param_section steady_param_section = {
    .name = "steady", .doc = "periodic steady state (fixed point of the one-cycle map)",
    .params = steady_desc, .n = sizeof steady_desc / sizeof steady_desc[0],
};

/* ARKODE's name of a return flag, copied into buf: ERKStepGetReturnFlagName returns a string
 * the caller must free. */
static const char *flag_name(int flag, char *buf, size_t n)
{
    char *name = ERKStepGetReturnFlagName(flag);
    snprintf(buf, n, "%s", name ? name : "unknown flag");
    free(name);
    return buf;
}

struct solve {
    rkc *rk;           /* method rkc (else ARKODE's ERKStep in mem) */
    long rk_steps0, rk_nfe0; /* counters added since a reset */
    SUNContext ctx;
    void *mem;
    N_Vector y, tmp;
    ARKodeButcherTable table;
    int n;
    int fixed;
    solve_rhs_fn f;
    void *user;
    char msg[512];
};

static int rhs_wrap(realtype t, N_Vector y, N_Vector ydot, void *user)
{
    solve *s = user;
    return s->f(t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot), s->user);
}

static void err_handler(int code, const char *module, const char *function, char *msg, void *data)
{
    solve *s = data;
    (void)code;
    snprintf(s->msg, sizeof s->msg, "%s.%s: %s", module, function, msg);
}

static ARKodeButcherTable rk4_table(void)
{
    realtype c[4] = {0, 0.5, 0.5, 1};
    realtype A[16] = {0, 0, 0, 0, 0.5, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 1, 0};
    realtype b[4] = {1.0 / 6, 1.0 / 3, 1.0 / 3, 1.0 / 6};
    return ARKodeButcherTable_Create(4, 4, 0, c, A, b, NULL);
}

/* The RKC integrator (rkc.h) for solver.method = rkc: adaptive only. */
static td_status create_rkc(solve *s, const solver_params *p, double phi0, const double *y0,
                            const double *scale, const unsigned char *passive,
                            const int *weigh_by, solve **out, td_error *err)
{
    if (s->fixed) {
        free(s);
        return td_fail(err, TD_ERR_INPUT,
                       "solver.method: rkc is error-controlled; use it with scheme = adaptive");
    }
    double *atol = malloc((size_t)s->n * sizeof *atol);
    if (!atol) {
        free(s);
        return td_fail(err, TD_ERR_NOMEM, "solver: out of memory");
    }
    for (int i = 0; i < s->n; i++)
        atol[i] = p->atol_scale * scale[i];
    const rkc_config c = {.rtol = p->rtol, .atol = atol, .scale = scale, .passive = passive,
                          .weigh_by = weigh_by, .max_step = p->max_step,
                          .max_steps = p->max_steps, .max_stages = p->rkc_max_stages};
    td_status st = rkc_create(s->n, s->f, s->user, &c, phi0, y0, &s->rk, err);
    free(atol);
    if (st) {
        free(s);
        return st;
    }
    *out = s;
    return TD_OK;
}

/* The method a solver block selects (auto resolved: rk4 on fixed steps, rkc adaptive). */
static int method_of(const solver_params *p)
{
    if (p->method == METHOD_AUTO)
        return p->scheme == SOLVE_FIXED ? METHOD_RK4 : METHOD_RKC;
    return p->method;
}

td_status solve_create(int n, solve_rhs_fn f, void *user, const solver_params *p, double phi0,
                       const double *y0, const double *scale, const unsigned char *passive,
                       const int *weigh_by, solve **out, td_error *err)
{
    *out = NULL;
    solve *s = calloc(1, sizeof *s);
    if (!s)
        return td_fail(err, TD_ERR_NOMEM, "solver: out of memory");
    s->n = n;
    s->f = f;
    s->user = user;
    s->fixed = p->scheme == SOLVE_FIXED;
    const int method = method_of(p);
    if (method == METHOD_RKC)
        return create_rkc(s, p, phi0, y0, scale, passive, weigh_by, out, err);
    if (SUNContext_Create(NULL, &s->ctx)) {
        free(s);
        return td_fail(err, TD_ERR_SOLVER, "solver: SUNContext_Create failed");
    }
    s->y = N_VNew_Serial(n, s->ctx);
    s->tmp = N_VNew_Serial(n, s->ctx);
    if (!s->y || !s->tmp) {
        solve_free(s);
        return td_fail(err, TD_ERR_NOMEM, "solver: cannot allocate vectors");
    }
    memcpy(N_VGetArrayPointer(s->y), y0, (size_t)n * sizeof *y0);
    /* compiled vector kernels (nvec_fast.c); ARKODE clones its work vectors from this one */
    nvec_fast_install(s->y);
    s->mem = ERKStepCreate(rhs_wrap, phi0, s->y, s->ctx);
    if (!s->mem) {
        solve_free(s);
        return td_fail(err, TD_ERR_SOLVER, "solver: ERKStepCreate failed");
    }
    int flag = ERKStepSetUserData(s->mem, s);
    flag |= ERKStepSetErrHandlerFn(s->mem, err_handler, s);
    switch (method) {
    case METHOD_RK4:
        s->table = rk4_table();
        flag |= ERKStepSetTable(s->mem, s->table);
        break;
    case METHOD_HEUN: flag |= ERKStepSetTableNum(s->mem, ARKODE_HEUN_EULER_2_1_2); break;
    case METHOD_BS3: flag |= ERKStepSetTableNum(s->mem, ARKODE_BOGACKI_SHAMPINE_4_2_3); break;
    case METHOD_KW3: flag |= ERKStepSetTableNum(s->mem, ARKODE_KNOTH_WOLKE_3_3); break;
    default: flag |= ERKStepSetTableNum(s->mem, ARKODE_DORMAND_PRINCE_7_4_5); break;
    }
    if (s->fixed) {
        flag |= ERKStepSetFixedStep(s->mem, p->step_closed);
    } else {
        if (method == METHOD_RK4 || method == METHOD_KW3) {
            solve_free(s);
            return td_fail(err, TD_ERR_INPUT,
                           "solver.method: %s has no error estimate; use bs3, dp5 or heun with "
                           "scheme = adaptive", method == METHOD_RK4 ? "rk4" : "kw3");
        }
        N_Vector atol = N_VNew_Serial(n, s->ctx);
        double *a = N_VGetArrayPointer(atol);
        for (int i = 0; i < n; i++)
            a[i] = p->atol_scale * scale[i];
        flag |= ERKStepSVtolerances(s->mem, p->rtol, atol);
        N_VDestroy(atol);
        flag |= ERKStepSetMaxStep(s->mem, p->max_step);
        flag |= ERKStepSetMaxNumSteps(s->mem, p->max_steps);
    }
    flag |= ERKStepSetMaxHnilWarns(s->mem, -1);
    if (flag) {
        td_fail(err, TD_ERR_SOLVER, "solver: setting up ARKODE failed: %s", s->msg);
        solve_free(s);
        return TD_ERR_SOLVER;
    }
    *out = s;
    return TD_OK;
}

/* One RKC step (rkc.h) towards phi_stop. */
static td_status rkc_one(solve *s, double phi_stop, double *phi, double *y, td_error *err)
{
    if (rkc_step(s->rk, phi_stop, phi, y, s->msg, sizeof s->msg))
        return td_fail(err, TD_ERR_SOLVER, "integration failed: %s", s->msg);
    return TD_OK;
}

td_status solve_step(solve *s, double h, double phi_stop, double *phi, double *y, td_error *err)
{
    realtype t = 0;
    int flag;
    s->msg[0] = '\0';
    if (s->rk)
        return rkc_one(s, phi_stop, phi, y, err);
    if (s->fixed) {
        double cur;
        ERKStepGetCurrentTime(s->mem, &cur);
        double hh = h;
        if (cur + hh > phi_stop)
            hh = phi_stop - cur;
        if (!(hh > 0))
            return td_fail(err, TD_ERR_SOLVER, "solver: no room for a step at phi = %.9g", cur);
        ERKStepSetFixedStep(s->mem, hh);
        ERKStepSetStopTime(s->mem, cur + hh);
        flag = ERKStepEvolve(s->mem, cur + hh, s->y, &t, ARK_ONE_STEP);
    } else {
        ERKStepSetStopTime(s->mem, phi_stop);
        flag = ERKStepEvolve(s->mem, phi_stop, s->y, &t, ARK_ONE_STEP);
    }
    if (flag < 0)
        return td_fail(err, TD_ERR_SOLVER, "integration failed at %.3f deg: %s (%s)", t / TD_DEG,
                       flag_name(flag, (char[64]){0}, 64), s->msg);
    *phi = t;
    memcpy(y, N_VGetArrayPointer(s->y), (size_t)s->n * sizeof *y);
    return TD_OK;
}

td_status solve_advance(solve *s, double h, double phi_stop, double out_dphi, solve_step_fn cb,
                        void *cb_user, double *phi, double *y, int *stopped, td_error *err)
{
    realtype t = 0, cur = 0;
    int flag = 0;
    s->msg[0] = '\0';
    *stopped = 0;
    if (s->rk) { /* the callback at every accepted step; no grid (dense output on request) */
        double tt = 0;
        for (;;) {
            const td_status st = rkc_one(s, phi_stop, &tt, y, err);
            if (st)
                return st;
            *phi = tt;
            if (cb && cb(tt, y, cb_user)) {
                *stopped = 1;
                return TD_OK;
            }
            if (tt >= phi_stop)
                return TD_OK;
        }
    }
    ERKStepGetCurrentTime(s->mem, &cur);
    if (!(phi_stop > cur))
        return td_fail(err, TD_ERR_SOLVER, "solver: no room to advance at phi = %.9g", cur);
    ERKStepSetStopTime(s->mem, phi_stop);
    if (s->fixed) {
        /* one step per call: ARKODE then keeps f(y_n+1) for its interpolant and reuses it as
         * the first stage of the next step (3 new evaluations per RK4 step instead of 4) */
        ERKStepSetFixedStep(s->mem, h);
        t = cur;
        while (t < phi_stop) {
            if (t + h >= phi_stop - 1e-12 * h)
                ERKStepSetFixedStep(s->mem, phi_stop - t);
            flag = ERKStepEvolve(s->mem, phi_stop, s->y, &t, ARK_ONE_STEP);
            if (flag < 0)
                break;
            if (cb && cb(t, N_VGetArrayPointer(s->y), cb_user)) {
                *stopped = 1;
                break;
            }
        }
    } else if (out_dphi <= 0) {
        /* the callback at the integrator's own steps: no interpolation of the whole state */
        t = cur;
        while (t < phi_stop) {
            flag = ERKStepEvolve(s->mem, phi_stop, s->y, &t, ARK_ONE_STEP);
            if (flag < 0)
                break;
            if (cb && cb(t, N_VGetArrayPointer(s->y), cb_user)) {
                *stopped = 1;
                break;
            }
        }
    } else {
        double g = (floor(cur / out_dphi) + 1) * out_dphi;
        for (;;) {
            const double tout = g < phi_stop - 1e-12 ? g : phi_stop;
            flag = ERKStepEvolve(s->mem, tout, s->y, &t, ARK_NORMAL);
            if (flag < 0)
                break;
            if (cb && cb(t, N_VGetArrayPointer(s->y), cb_user)) {
                *stopped = 1;
                break;
            }
            if (tout >= phi_stop)
                break;
            g += out_dphi;
        }
    }
    if (flag < 0)
        return td_fail(err, TD_ERR_SOLVER, "integration failed at %.3f deg: %s (%s)", t / TD_DEG,
                       flag_name(flag, (char[64]){0}, 64), s->msg);
    *phi = t;
    memcpy(y, N_VGetArrayPointer(s->y), (size_t)s->n * sizeof *y);
    return TD_OK;
}

td_status solve_dense(solve *s, double phi, double *y, td_error *err)
{
    if (s->rk) {
        if (rkc_dense(s->rk, phi, y))
            return td_fail(err, TD_ERR_SOLVER, "dense output at %.3f deg: outside the last step",
                           phi / TD_DEG);
        return TD_OK;
    }
    int flag = ERKStepGetDky(s->mem, phi, 0, s->tmp);
    if (flag < 0)
        return td_fail(err, TD_ERR_SOLVER, "dense output at %.3f deg failed: %s", phi / TD_DEG,
                       flag_name(flag, (char[64]){0}, 64));
    memcpy(y, N_VGetArrayPointer(s->tmp), (size_t)s->n * sizeof *y);
    return TD_OK;
}

td_status solve_reset(solve *s, double phi, const double *y, td_error *err)
{
    if (s->rk) {
        rkc_reset(s->rk, phi, y);
        return TD_OK;
    }
    memcpy(N_VGetArrayPointer(s->y), y, (size_t)s->n * sizeof *y);
    int flag = ERKStepReset(s->mem, phi, s->y);
    if (flag < 0)
        return td_fail(err, TD_ERR_SOLVER, "solver reset failed: %s",
                       flag_name(flag, (char[64]){0}, 64));
    return TD_OK;
}

int solve_is_rkc(const solver_params *p)
{
    return method_of(p) == METHOD_RKC;
}

td_status solve_set_attempt_observer(solve *s, solve_attempt_fn fn, void *user, td_error *err)
{
    if (!s->rk)
        return td_fail(err, TD_ERR_INPUT,
                       SOLVE_NEEDS_RKC);
    rkc_set_attempt_observer(s->rk, fn, user);
    return TD_OK;
}

void solve_stats(const solve *s, long *steps, long *rhs_evals, long *fails)
{
    if (s->rk) {
        rkc_stats(s->rk, steps, rhs_evals, fails, NULL);
        return;
    }
    long ns = 0, nf = 0, ne = 0;
    ERKStepGetNumSteps(s->mem, &ns);
    ERKStepGetNumRhsEvals(s->mem, &nf);
    ERKStepGetNumErrTestFails(s->mem, &ne);
    if (steps)
        *steps = ns;
    if (rhs_evals)
        *rhs_evals = nf;
    if (fails)
        *fails = ne;
}

void solve_free(solve *s)
{
    if (!s)
        return;
    rkc_free(s->rk);
    if (s->mem)
        ERKStepFree(&s->mem);
    if (s->table)
        ARKodeButcherTable_Free(s->table);
    if (s->y)
        N_VDestroy(s->y);
    if (s->tmp)
        N_VDestroy(s->tmp);
    if (s->ctx)
        SUNContext_Free(&s->ctx);
    free(s);
}

/* ---------------------------------------------------------------- steady state */

typedef struct fp_ctx {
    int n;
    double beta;           /* damping of the map KINSOL sees: (1 - beta) x + beta G(x) */
    steady_map_fn G;
    steady_accept_fn accept;
    void *user;
    const double *scale;
    int evals;
    int round_evals;   /* evaluations in the current round */
    double last_resid; /* the raw map's residual at the last point evaluated ... */
    double *xlast;     /* ... that point and the raw map's image of it (NULL: not kept) */
    double *gxlast;
    td_status st;
    td_error *err;
    char kmsg[512];
} fp_ctx;

static int fp_func(N_Vector u, N_Vector g, void *data)
{
    fp_ctx *c = data;
    const double *x = N_VGetArrayPointer(u);
    double *gx = N_VGetArrayPointer(g);
    c->evals++;
    td_status st = c->G(x, gx, c->user, c->err);
    if (st) {
        c->st = st;
        return -1;
    }
    double r = 0;
    for (int i = 0; i < c->n; i++) {
        double d = fabs(gx[i] - x[i]) / c->scale[i];
        if (d > r)
            r = d;
    }
    c->last_resid = r;
    c->round_evals++;
    if (c->xlast) {
        memcpy(c->xlast, x, (size_t)c->n * sizeof *x);
        memcpy(c->gxlast, gx, (size_t)c->n * sizeof *gx);
    }
    if (c->beta < 1) /* the damped map: the same fixed point, a shorter step */
        for (int i = 0; i < c->n; i++)
            gx[i] = x[i] + c->beta * (gx[i] - x[i]);
    return 0;
}

static void kin_err(int code, const char *module, const char *function, char *msg, void *data)
{
    fp_ctx *c = data;
    (void)code;
    snprintf(c->kmsg, sizeof c->kmsg, "%s.%s: %s", module, function, msg);
}

static void accept(fp_ctx *c)
{
    if (c->accept)
        c->accept(c->user);
}

static td_status plain_relax(fp_ctx *c, double *x, const steady_params *p, steady_result *res)
{
    double *gx = malloc((size_t)c->n * sizeof *gx);
    if (!gx)
        return td_fail(c->err, TD_ERR_NOMEM, "steady: out of memory");
    td_status st = TD_OK;
    res->converged = 0;
    while (c->evals < p->max_cycles) {
        c->evals++;
        st = c->G(x, gx, c->user, c->err);
        if (st)
            break;
        accept(c);
        double r = 0;
        for (int i = 0; i < c->n; i++) {
            double d = fabs(gx[i] - x[i]) / c->scale[i];
            if (d > r)
                r = d;
        }
        memcpy(x, gx, (size_t)c->n * sizeof *x);
        res->residual = r;
        if (r < p->tol) {
            res->converged = 1;
            break;
        }
    }
    free(gx);
    return st;
}

/* Largest scaled difference |a - b| / scale. */
static double scaled_diff(int n, const double *a, const double *b, const double *scale)
{
    double r = 0;
    for (int i = 0; i < n; i++) {
        const double d = fabs(a[i] - b[i]) / scale[i];
        if (d > r)
            r = d;
    }
    return r;
}

/* One KINSOL Anderson round from x with at most maxit evaluations; x receives KINSOL's answer
 * (the last point it evaluated).  *failed is set if the map could not be evaluated at an
 * extrapolated point.
 * Damping: KINSOL 6.4's own (KINSetDampingAA) starts a round at beta G(x0) instead of
 * x0 + beta (G(x0) - x0) — it scales the state itself, so that a held speed is halved — so the
 * round is run undamped on the damped map (1 - beta) x + beta G(x), which has the same fixed
 * point; its residual is beta times the map's, hence the tolerance beta tol. */
static td_status kinsol_round(fp_ctx *c, double *x, const steady_params *p, int depth, int maxit,
                              double damping, int *failed)
{
    const int n = c->n;
    *failed = 0;
    SUNContext ctx;
    if (SUNContext_Create(NULL, &ctx))
        return td_fail(c->err, TD_ERR_SOLVER, "steady: SUNContext_Create failed");
    N_Vector u = N_VNew_Serial(n, ctx), us = N_VNew_Serial(n, ctx), fs = N_VNew_Serial(n, ctx);
    void *kmem = KINCreate(ctx);
    td_status st = TD_OK;
    if (!u || !us || !fs || !kmem) {
        st = td_fail(c->err, TD_ERR_NOMEM, "steady: cannot allocate KINSOL");
        goto out;
    }
    nvec_fast_install(u);
    memcpy(N_VGetArrayPointer(u), x, (size_t)n * sizeof *x);
    double *a = N_VGetArrayPointer(us), *b = N_VGetArrayPointer(fs);
    for (int i = 0; i < n; i++) {
        a[i] = 1 / c->scale[i];
        b[i] = 1 / c->scale[i];
    }
    int flag = KINSetErrHandlerFn(kmem, kin_err, c);
    flag |= KINSetMAA(kmem, depth);
    flag |= KINInit(kmem, fp_func, u);
    flag |= KINSetUserData(kmem, c);
    c->beta = damping < 1 ? damping : 1;
    flag |= KINSetFuncNormTol(kmem, c->beta * p->tol);
    flag |= KINSetNumMaxIters(kmem, maxit);
    if (flag) {
        st = td_fail(c->err, TD_ERR_SOLVER, "steady: setting up KINSOL failed: %s", c->kmsg);
        goto out;
    }
    KINSol(kmem, u, KIN_FP, us, fs); /* success or not, the caller checks the answer */
    if (c->st == TD_ERR_SOLVER || c->st == TD_ERR_PHYSICS) {
        *failed = 1; /* an extrapolated point the model cannot run */
        c->st = TD_OK;
        goto out;
    }
    if (c->st) {
        st = c->st;
        goto out;
    }
    memcpy(x, N_VGetArrayPointer(u), (size_t)n * sizeof *x);
out:
    if (kmem)
        KINFree(&kmem);
    if (u)
        N_VDestroy(u);
    if (us)
        N_VDestroy(us);
    if (fs)
        N_VDestroy(fs);
    SUNContext_Free(&ctx);
    return st;
}

td_status steady_solve(int n, steady_map_fn G, steady_accept_fn acc, void *user, double *x,
                       const double *scale, const steady_params *p, steady_result *res,
                       td_error *err)
{
    fp_ctx c = {.n = n, .beta = 1, .G = G, .accept = acc, .user = user, .scale = scale,
                .err = err};
    memset(res, 0, sizeof *res);
    if (p->method == STEADY_NONE)
        return TD_OK;
    if (p->method == STEADY_PLAIN) {
        td_status st = plain_relax(&c, x, p, res);
        res->evals = c.evals;
        if (!st && !res->converged)
            return td_fail(err, TD_ERR_SOLVER,
                           "steady state: plain relaxation not converged after %d cycles "
                           "(residual %.3g > tol %.3g)",
                           c.evals, res->residual, p->tol);
        return st;
    }
    double *gx = malloc((size_t)n * sizeof *gx);
    double *xgood = malloc((size_t)n * sizeof *xgood);
    c.xlast = malloc((size_t)n * sizeof *c.xlast);
    c.gxlast = malloc((size_t)n * sizeof *c.gxlast);
    if (!gx || !xgood || !c.xlast || !c.gxlast) {
        free(gx);
        free(xgood);
        free(c.xlast);
        free(c.gxlast);
        return td_fail(err, TD_ERR_NOMEM, "steady: out of memory");
    }
    td_status st = TD_OK;
    double damping = p->damping;
    int depth = p->anderson_m;
    int warm = p->warmup;
    double last_round = INFINITY;
    /* rounds are short so that a stalling acceleration is noticed and made more cautious */
    const int round_len = 10 + 4 * p->anderson_m;
    for (;;) {
        /* plain cycles: the warm-up, and the fallback after a failed round */
        for (int i = 0; i < warm && c.evals < p->max_cycles; i++) {
            c.evals++;
            if ((st = G(x, gx, user, err)))
                goto out;
            accept(&c);
            res->residual = scaled_diff(n, gx, x, scale);
            memcpy(x, gx, (size_t)n * sizeof *x);
            if (res->residual < p->tol) {
                res->converged = 1;
                goto out;
            }
        }
        if (c.evals >= p->max_cycles)
            break;
        /* an Anderson round; its answer is the last point it evaluated (KINSOL returns that
         * point), whose residual and image are known: no cycle is run again to check it */
        memcpy(xgood, x, (size_t)n * sizeof *x);
        int failed;
        int left = p->max_cycles - c.evals;
        if (depth < 1) { /* acceleration given up: plain cycles for the rest */
            warm = left;
            continue;
        }
        c.round_evals = 0;
        if ((st = kinsol_round(&c, x, p, depth, left < round_len ? left : round_len, damping,
                               &failed)))
            goto out;
        if (failed) {
            memcpy(x, xgood, (size_t)n * sizeof *x);
            damping = damping > 0.3 ? damping * 0.5 : damping;
            warm = 2;
            continue;
        }
        if (c.round_evals == 0) { /* nothing evaluated (no room left): a plain cycle */
            warm = 1;
            continue;
        }
        memcpy(x, c.xlast, (size_t)n * sizeof *x);
        memcpy(gx, c.gxlast, (size_t)n * sizeof *x);
        accept(&c);
        res->residual = c.last_resid;
        if (res->residual < p->tol) {
            res->converged = 1;
            break;
        }
        memcpy(x, gx, (size_t)n * sizeof *x); /* restart from the map's image */
        warm = 0;
        if (res->residual > 0.5 * last_round) {
            /* the round did not halve the residual: a non-smooth stretch of the map; less
             * memory and some damping, and in the end plain relaxation */
            depth = depth > 2 ? depth / 2 : depth - 1;
            damping = damping > 0.5 ? 0.5 : damping;
            warm = 2;
        }
        last_round = res->residual;
    }
out:
    res->evals = c.evals;
    free(gx);
    free(xgood);
    free(c.xlast);
    free(c.gxlast);
    if (!st && !res->converged)
        st = td_fail(err, TD_ERR_SOLVER,
                     "steady state not found after %d cycle evaluations (residual %.3g > tol "
                     "%.3g)%s%s",
                     c.evals, res->residual, p->tol, c.kmsg[0] ? ": " : "", c.kmsg);
    return st;
}
