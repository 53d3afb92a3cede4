/* calib_: the problem, its checks and the optimisation with NLopt (see include/tdsim/calib.h;
 * the statistics at the optimum are in calib_stats.c).
 *
 * The optimisation runs in the calling thread: every NLopt objective call goes through
 * evaluate(), which maps u in [0, 1]^n to the user's x, calls the residual function, forms
 * sum rho(r_i), keeps the best point (with its residuals), calls the callbacks, and asks NLopt
 * to stop (nlopt_force_stop) on the interrupt flag, a failed callback, or when the run has
 * spent its share of evaluations (some NLopt algorithms overshoot their maxeval by a few; the
 * count the user sees never exceeds `planned`).  A run's start point whose objective is known
 * is served from a one-point cache, so it is not evaluated twice.
 * Invariant: best_f is the smallest objective of a good point evaluated (or resumed) so far,
 * and best_u/best_x are that point.
 */
#include "calib_impl.h"
#include "tdsim/text.h"

#include <ctype.h>
#include <math.h>
#include <nlopt.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

void calib_options_default(calib_options *o)
{
    memset(o, 0, sizeof *o);
    o->algorithm = "LN_BOBYQA";
    o->global = NULL;
    o->global_maxeval = 500;
    o->maxeval = 300;
    o->xtol_rel = 1e-4;
    o->initial_step = 0.1;
    o->starts = 1;
    o->seed = 1;
    o->loss = CALIB_LOSS_NONE;
    o->huber_delta = 1.345;
    o->diff = CALIB_DIFF_CENTRAL;
    o->diff_step = 1e-3;
    o->threads = 1;
    o->sigmas_known = 0;
    o->rank_rtol = 1e-10;
    o->null_component = 1e-3;
    o->dependency_index = 30;
    o->involved_fraction = 0.2;
}

const char *calib_stage_name(calib_stage s)
{
    switch (s) {
    case CALIB_STAGE_START: return "start";
    case CALIB_STAGE_GLOBAL: return "global";
    case CALIB_STAGE_LOCAL: return "local";
    }
    return "?";
}

/* ---- algorithm names ----------------------------------------------------------------- */

/* The algorithms calib accepts: derivative-free, honouring the bounds. */
static const char *const local_ok[] = {"LN_BOBYQA",   "LN_COBYLA", "LN_NEWUOA_BOUND",
                                       "LN_NELDERMEAD", "LN_SBPLX", "LN_PRAXIS"};
static const char *const global_ok[] = {
    "GN_CRS2_LM",       "GN_MLSL_LDS",   "GN_MLSL",          "G_MLSL_LDS",
    "G_MLSL",           "GN_ISRES",      "GN_ESCH",          "GN_DIRECT",
    "GN_DIRECT_L",      "GN_DIRECT_L_RAND", "GN_DIRECT_NOSCAL", "GN_DIRECT_L_NOSCAL",
    "GN_DIRECT_L_RAND_NOSCAL", "GN_ORIG_DIRECT", "GN_ORIG_DIRECT_L"};
enum { N_LOCAL_OK = sizeof local_ok / sizeof local_ok[0],
       N_GLOBAL_OK = sizeof global_ok / sizeof global_ok[0] };

/* Upper case without an "NLOPT_" prefix; 0 if it does not fit. */
static int normalise_name(const char *name, char *out, size_t n)
{
    if (strncasecmp(name, "NLOPT_", 6) == 0)
        name += 6;
    size_t k = 0;
    for (; name[k]; k++) {
        if (k + 1 >= n)
            return 0;
        out[k] = (char)toupper((unsigned char)name[k]);
    }
    out[k] = '\0';
    return 1;
}

/* "X, Y or Z": the accepted names closest to name (a substring either way first, then edit
 * distance <= 3), nearest first, at most three; all accepted names when none is close. */
static void close_matches(const char *name, const char *const *ok, int nok, char *buf, size_t n)
{
    int dist[N_GLOBAL_OK], order[N_GLOBAL_OK], k = 0;
    for (int i = 0; i < nok; i++) {
        const int sub = strstr(ok[i], name) || strstr(name, ok[i]);
        const size_t e = text_edit_distance(name, ok[i]);
        const int d = sub ? 0 : e > 99 ? 99 : (int)e;
        if (d <= 3) {
            dist[k] = d;
            order[k++] = i;
        }
    }
    for (int i = 1; i < k; i++) /* insertion sort by distance, stable */
        for (int j = i; j > 0 && dist[j] < dist[j - 1]; j--) {
            const int td = dist[j], to = order[j];
            dist[j] = dist[j - 1], order[j] = order[j - 1];
            dist[j - 1] = td, order[j - 1] = to;
        }
    const int shown = k == 0 ? nok : (k < 3 ? k : 3);
    size_t len = 0;
    buf[0] = '\0';
    for (int i = 0; i < shown && len < n; i++) {
        const char *sep = i == 0 ? "" : (i == shown - 1 ? " or " : ", ");
        len += (size_t)snprintf(buf + len, n - len, "%s%s", sep, ok[k == 0 ? i : order[i]]);
    }
}

static int in_list(const char *name, const char *const *list, int n)
{
    for (int i = 0; i < n; i++)
        if (strcmp(name, list[i]) == 0)
            return 1;
    return 0;
}

/* Why a name NLopt knows is refused for the stage, or NULL if it is accepted. */
static const char *refusal(const char *nm, int global)
{
    const nlopt_algorithm a = nlopt_algorithm_from_string(nm);
    if (strstr(nlopt_algorithm_name(a), "NOT COMPILED"))
        return "is not compiled into this NLopt";
    if (in_list(nm, global ? global_ok : local_ok, global ? N_GLOBAL_OK : N_LOCAL_OK))
        return NULL;
    if (nm[1] == 'D' || strncmp(nm, "GD_", 3) == 0)
        return "needs gradients, which calib does not compute: choose a derivative-free (N) "
               "algorithm";
    if (!global && nm[0] == 'G')
        return "is a global algorithm: give it as the global stage";
    if (global && nm[0] == 'L')
        return "is a local algorithm: give it as the local algorithm";
    if (strcmp(nm, "LN_NEWUOA") == 0)
        return "ignores bounds: use LN_NEWUOA_BOUND or LN_BOBYQA";
    if (strstr(nm, "AUGLAG"))
        return "is for nonlinear constraints, which calib does not have (only bounds)";
    return "is not supported by calib";
}

td_status calib_check_algorithm(const char *name, int global, td_error *err)
{
    const char *kind = global ? "global" : "local";
    char nm[64], list[512];
    if (!name || !name[0])
        return td_fail(err, TD_ERR_INPUT, "no %s NLopt algorithm given", kind);
    if (!normalise_name(name, nm, sizeof nm) || (int)nlopt_algorithm_from_string(nm) < 0) {
        close_matches(nm, global ? global_ok : local_ok, global ? N_GLOBAL_OK : N_LOCAL_OK, list,
                      sizeof list);
        return td_fail(err, TD_ERR_INPUT, "unknown NLopt algorithm '%.63s' for the %s stage; "
                       "did you mean %s?", name, kind, list);
    }
    const char *why = refusal(nm, global);
    if (why) {
        close_matches(nm, global ? global_ok : local_ok, global ? N_GLOBAL_OK : N_LOCAL_OK, list,
                      sizeof list);
        return td_fail(err, TD_ERR_INPUT, "NLopt algorithm %s %s (%s stage: for example %s)", nm,
                       why, kind, list);
    }
    return TD_OK;
}

/* ---- parameters ------------------------------------------------------------------------ */

td_status calib_check_param(const calib_param *p, td_error *err)
{
    const char *nm = p->name;
    if (!nm || !nm[0])
        return td_fail(err, TD_ERR_INPUT, "a calibration parameter has no name");
    if (strlen(nm) >= CALIB_NAME_MAX)
        return td_fail(err, TD_ERR_INPUT, "parameter name '%.40s...' is longer than %d characters",
                       nm, CALIB_NAME_MAX - 1);
    if (p->unit && strlen(p->unit) >= CALIB_UNIT_MAX)
        return td_fail(err, TD_ERR_INPUT, "%s: unit '%.40s' is longer than %d characters", nm,
                       p->unit, CALIB_UNIT_MAX - 1);
    if (!isfinite(p->lower) || !isfinite(p->upper))
        return td_fail(err, TD_ERR_INPUT, "%s: bounds must be finite, got %g %g", nm, p->lower,
                       p->upper);
    if (p->lower > p->upper)
        return td_fail(err, TD_ERR_INPUT, "%s: bounds reversed: lower %g is above upper %g", nm,
                       p->lower, p->upper);
    if (p->lower == p->upper)
        return td_fail(err, TD_ERR_INPUT, "%s: lower and upper bound are both %g: a parameter "
                       "fixed by its bounds cannot be fitted (leave it out)", nm, p->lower);
    if (p->has_range && (p->lower < p->range_min || p->upper > p->range_max))
        return td_fail(err, TD_ERR_INPUT, "%s: bounds %g %g lie outside its admissible range "
                       "[%g, %g]", nm, p->lower, p->upper, p->range_min, p->range_max);
    if (p->scale == CALIB_LOG && p->lower <= 0)
        return td_fail(err, TD_ERR_INPUT, "%s: log scale needs a positive lower bound, got %g", nm,
                       p->lower);
    if (p->scale != CALIB_LIN && p->scale != CALIB_LOG)
        return td_fail(err, TD_ERR_INPUT, "%s: unknown scale %d (lin or log)", nm, (int)p->scale);
    if (!isfinite(p->start) || p->start < p->lower || p->start > p->upper)
        return td_fail(err, TD_ERR_INPUT, "%s: start %g is outside its bounds [%g, %g]", nm,
                       p->start, p->lower, p->upper);
    return TD_OK;
}

void calib_x_from_u(const calib *c, const double *u, double *x)
{
    for (size_t j = 0; j < c->n; j++) {
        const calib_param *p = &c->p[j];
        const double v = p->scale == CALIB_LOG ? exp(c->log_lo[j] + u[j] * c->width[j])
                                               : p->lower + u[j] * c->width[j];
        x[j] = v < p->lower ? p->lower : (v > p->upper ? p->upper : v);
    }
}

void calib_u_from_x(const calib *c, const double *x, double *u)
{
    for (size_t j = 0; j < c->n; j++) {
        const calib_param *p = &c->p[j];
        const double v = p->scale == CALIB_LOG ? (log(x[j]) - c->log_lo[j]) / c->width[j]
                                               : (x[j] - p->lower) / c->width[j];
        u[j] = v < 0 ? 0 : (v > 1 ? 1 : v);
    }
}

double calib_dxdu(const calib *c, size_t j, double x)
{
    return c->p[j].scale == CALIB_LOG ? x * c->width[j] : c->width[j];
}

/* ---- create / free ----------------------------------------------------------------------- */

static td_status check_options(const calib_options *o, td_error *err)
{
    if (o->maxeval < 1)
        return td_fail(err, TD_ERR_INPUT, "maxeval must be >= 1, got %d", o->maxeval);
    if (!(o->xtol_rel > 0 && o->xtol_rel < 1))
        return td_fail(err, TD_ERR_INPUT, "xtol_rel must be in (0, 1), got %g", o->xtol_rel);
    if (!(o->initial_step > 0 && o->initial_step <= 0.5))
        return td_fail(err, TD_ERR_INPUT, "initial_step must be in (0, 0.5] of the range, got %g",
                       o->initial_step);
    if (o->starts < 1 || o->starts > 10000)
        return td_fail(err, TD_ERR_INPUT, "starts must be in 1..10000, got %d", o->starts);
    if (o->loss != CALIB_LOSS_NONE && o->loss != CALIB_LOSS_HUBER)
        return td_fail(err, TD_ERR_INPUT, "unknown robust loss %d (none or huber)", (int)o->loss);
    if (o->loss == CALIB_LOSS_HUBER && !(o->huber_delta > 0 && isfinite(o->huber_delta)))
        return td_fail(err, TD_ERR_INPUT, "huber delta must be > 0 (sigma units), got %g",
                       o->huber_delta);
    if (o->diff != CALIB_DIFF_CENTRAL && o->diff != CALIB_DIFF_FORWARD)
        return td_fail(err, TD_ERR_INPUT, "unknown difference scheme %d", (int)o->diff);
    if (!(o->diff_step > 0 && o->diff_step <= 0.25))
        return td_fail(err, TD_ERR_INPUT, "diff_step must be in (0, 0.25] of the range, got %g",
                       o->diff_step);
    if (o->threads < 1 || o->threads > CALIB_MAX_THREADS)
        return td_fail(err, TD_ERR_INPUT, "threads must be in 1..%d, got %d", CALIB_MAX_THREADS,
                       o->threads);
    if (!(o->rank_rtol > 0 && o->rank_rtol < 1) || !(o->null_component > 0 && o->null_component < 1)
        || !(o->dependency_index >= 1) || !(o->involved_fraction > 0 && o->involved_fraction <= 1))
        return td_fail(err, TD_ERR_INPUT, "rank_rtol, null_component and involved_fraction must "
                       "be in (0, 1) and dependency_index >= 1");
    td_status st = calib_check_algorithm(o->algorithm, 0, err);
    if (st != TD_OK)
        return st;
    if (o->global && strcasecmp(o->global, "none") != 0) {
        if ((st = calib_check_algorithm(o->global, 1, err)) != TD_OK)
            return st;
        if (o->global_maxeval < 1)
            return td_fail(err, TD_ERR_INPUT, "global_maxeval must be >= 1, got %d",
                           o->global_maxeval);
    }
    return TD_OK;
}

/* The row of the history with the smallest finite objective, or -1. */
static long history_best(const calib_history *h)
{
    long best = -1;
    for (size_t i = 0; i < h->rows; i++)
        if (isfinite(h->objective[i]) && (best < 0 || h->objective[i] < h->objective[best]))
            best = (long)i;
    return best;
}

static td_status check_history(const calib *c, const calib_history *h, td_error *err)
{
    if (h->rows == 0 || !h->x || !h->objective)
        return td_fail(err, TD_ERR_INPUT, "the history to resume from is empty");
    const long b = history_best(h);
    if (b < 0)
        return td_fail(err, TD_ERR_INPUT, "the history to resume from has no good evaluation "
                       "(no finite objective in %zu rows)", h->rows);
    for (size_t j = 0; j < c->n; j++) {
        const double v = h->x[(size_t)b * c->n + j];
        if (!(v >= c->p[j].lower && v <= c->p[j].upper))
            return td_fail(err, TD_ERR_INPUT, "%s: the history's best point (row %ld) has %g, "
                           "outside the bounds [%g, %g]", c->p[j].name, b + 1, v,
                           c->p[j].lower, c->p[j].upper);
    }
    return TD_OK;
}

static int alloc_arrays(calib *c)
{
    const size_t n = c->n, m = c->m, np = 2 * n + 1;
    int ok = 1;
#define ALLOC(ptr, count)                                                                          \
    do {                                                                                           \
        (ptr) = calloc((count), sizeof *(ptr));                                                    \
        ok = ok && (ptr) != NULL;                                                                  \
    } while (0)
    ALLOC(c->u, n); ALLOC(c->x, n); ALLOC(c->r, m);
    ALLOC(c->best_u, n); ALLOC(c->best_x, n); ALLOC(c->best_r, m); ALLOC(c->cache_u, n);
    ALLOC(c->recheck_r, m);
    ALLOC(c->res_start_objective, (size_t)c->o.starts);
    ALLOC(c->jac, m * n); ALLOC(c->jac_u, m * n);
    ALLOC(c->points, np * m); ALLOC(c->pts_u, np * n);
    ALLOC(c->pts_status, np); ALLOC(c->pts_err, np);
    ALLOC(c->cov, n * n); ALLOC(c->cov_s, n * n); ALLOC(c->se, n); ALLOC(c->ci_lo, n);
    ALLOC(c->ci_hi, n); ALLOC(c->corr, n * n); ALLOC(c->colnorm, n); ALLOC(c->eval_, n);
    ALLOC(c->evec, n * n); ALLOC(c->a_work, n * n); ALLOC(c->dep_comb, n * n * n);
    ALLOC(c->dep_work, n * n); ALLOC(c->dep_vec, n * n); ALLOC(c->dep_val, n);
    ALLOC(c->dep_inv, n * n); ALLOC(c->at_bound, n); ALLOC(c->covers, n); ALLOC(c->inf_var, n);
    ALLOC(c->deps, n);
#undef ALLOC
    return ok;
}

td_status calib_create(const calib_param *params, size_t n, size_t m, calib_residual_fn fn,
                       void *fn_ctx, const calib_options *o, calib **out, td_error *err)
{
    *out = NULL;
    if (n < 1 || n > CALIB_MAX_PARAMS)
        return td_fail(err, TD_ERR_INPUT, "a calibration needs 1..%d parameters, got %zu",
                       CALIB_MAX_PARAMS, n);
    if (m < 1)
        return td_fail(err, TD_ERR_INPUT, "a calibration needs at least one residual");
    if (!fn)
        return td_fail(err, TD_ERR_INPUT, "a calibration needs a residual function");
    for (size_t j = 0; j < n; j++) {
        td_status st = calib_check_param(&params[j], err);
        if (st != TD_OK)
            return st;
        for (size_t k = 0; k < j; k++)
            if (strcmp(params[j].name, params[k].name) == 0)
                return td_fail(err, TD_ERR_INPUT, "%s: given twice", params[j].name);
    }
    calib_options def;
    calib_options_default(&def);
    if (!o)
        o = &def;
    td_status st = check_options(o, err);
    if (st != TD_OK)
        return st;
    calib *c = calloc(1, sizeof *c);
    if (!c)
        return td_fail(err, TD_ERR_NOMEM, "out of memory for a calibration");
    c->n = n;
    c->m = m;
    c->fn = fn;
    c->fn_ctx = fn_ctx;
    c->o = *o;
    normalise_name(o->algorithm, c->local_name, sizeof c->local_name);
    c->local_alg = (int)nlopt_algorithm_from_string(c->local_name);
    c->has_global = o->global && strcasecmp(o->global, "none") != 0;
    if (c->has_global) {
        normalise_name(o->global, c->global_name, sizeof c->global_name);
        c->global_alg = (int)nlopt_algorithm_from_string(c->global_name);
    }
    c->o.algorithm = c->local_name;
    c->o.global = c->has_global ? c->global_name : NULL;
    for (size_t j = 0; j < n; j++) {
        c->p[j] = params[j];
        snprintf(c->name[j], sizeof c->name[j], "%s", params[j].name);
        snprintf(c->unit[j], sizeof c->unit[j], "%s", params[j].unit ? params[j].unit : "");
        c->p[j].name = c->name[j];
        c->p[j].unit = c->unit[j];
        if (params[j].scale == CALIB_LOG) {
            c->log_lo[j] = log(params[j].lower);
            c->width[j] = log(params[j].upper) - c->log_lo[j];
        } else {
            c->width[j] = params[j].upper - params[j].lower;
        }
    }
    if (o->resume && (st = check_history(c, o->resume, err)) != TD_OK) {
        free(c);
        return st;
    }
    if (!alloc_arrays(c)) {
        calib_free(c);
        return td_fail(err, TD_ERR_NOMEM, "out of memory for a calibration of %zu parameters "
                       "and %zu residuals", n, m);
    }
    *out = c;
    return TD_OK;
}

void calib_free(calib *c)
{
    if (!c)
        return;
    double *d[] = {c->u, c->x, c->r, c->best_u, c->best_x, c->best_r, c->recheck_r, c->cache_u,
                   c->res_start_objective, c->jac, c->jac_u, c->points, c->pts_u, c->cov,
                   c->cov_s, c->se, c->ci_lo, c->ci_hi, c->corr, c->colnorm, c->eval_, c->evec,
                   c->a_work, c->dep_comb, c->dep_work, c->dep_vec, c->dep_val};
    for (size_t i = 0; i < sizeof d / sizeof d[0]; i++)
        free(d[i]);
    free(c->pts_status);
    free(c->pts_err);
    free(c->dep_inv);
    free(c->at_bound);
    free(c->covers);
    free(c->inf_var);
    free(c->deps);
    free(c);
}

/* ---- the objective ----------------------------------------------------------------------- */

static double elapsed_since(const struct timespec *t0)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)(t.tv_sec - t0->tv_sec) + 1e-9 * (double)(t.tv_nsec - t0->tv_nsec);
}

/* sum rho(r_i) (see the top of calib.h). */
static double objective_of(const calib *c, const double *r)
{
    double f = 0;
    const double d = c->o.huber_delta;
    for (size_t i = 0; i < c->m; i++) {
        const double a = fabs(r[i]);
        f += (c->o.loss == CALIB_LOSS_HUBER && a > d) ? 2 * d * a - d * d : a * a;
    }
    return f;
}

static void request_stop(calib *c, calib_stop why)
{
    if (c->stop == CALIB_STOP_NONE)
        c->stop = why;
    if (c->current_opt)
        nlopt_force_stop((nlopt_opt)c->current_opt);
}

static void call_back(calib *c, calib_callback cb, const calib_progress *p)
{
    if (!cb || c->stop == CALIB_STOP_CALLBACK)
        return;
    td_error e;
    td_error_clear(&e);
    const td_status st = cb(c->o.callback_ctx, p, &e);
    if (st != TD_OK) {
        c->cb_status = st;
        c->cb_err = e;
        c->cb_err.code = st;
        request_stop(c, CALIB_STOP_CALLBACK);
    }
}

/* Evaluate the residuals at u (at x_exact if not NULL, the same point as given by the user):
 * 1 for a good point (objective in *f), 0 for a bad one (its
 * message in *e).  Counts the evaluation, keeps the best, calls the callbacks. */
static int evaluate_point(calib *c, const double *u, const double *x_exact, double *f,
                          td_error *e)
{
    if (x_exact)
        memcpy(c->x, x_exact, c->n * sizeof *c->x);
    else
        calib_x_from_u(c, u, c->x);
    td_error_clear(e);
    td_status st = c->fn(c->fn_ctx, 0, c->x, c->r, e);
    if (st == TD_OK)
        for (size_t i = 0; i < c->m; i++)
            if (!isfinite(c->r[i])) {
                st = td_fail(e, TD_ERR_PHYSICS, "residual %zu is not finite (%g)", i + 1, c->r[i]);
                break;
            }
    const int good = st == TD_OK;
    if (good && e->code == TD_OK)
        e->msg[0] = '\0';
    c->evals++;
    c->run_evals++;
    *f = good ? objective_of(c, c->r) : 10 * c->worst_good_f + 1;
    if (!good) {
        c->res.bad_evaluations++;
        snprintf(c->res.last_bad_msg, sizeof c->res.last_bad_msg, "%s", e->msg);
    }
    calib_progress p = {.evaluation = c->evals, .planned = c->res.planned, .stage = c->stage,
                        .start = c->start_index, .starts = c->starts, .x = c->x, .objective = *f,
                        .bad = !good, .bad_msg = good ? "" : e->msg};
    int improved = 0;
    if (good) {
        if (*f > c->worst_good_f || !c->have_best)
            c->worst_good_f = *f;
        if (*f < c->run_best_f)
            c->run_best_f = *f;
        if (!c->have_best || *f < c->best_f) {
            c->have_best = 1;
            c->best_f = *f;
            c->res.best_evaluation = c->evals;
            memcpy(c->best_u, u, c->n * sizeof(double));
            memcpy(c->best_x, c->x, c->n * sizeof(double));
            memcpy(c->best_r, c->r, c->m * sizeof(double));
            c->best_r_valid = 1;
            c->run_improved = 1;
            improved = 1;
        }
    }
    p.best_x = c->best_x, p.best_objective = c->best_f;
    p.best_evaluation = c->res.best_evaluation, p.elapsed_s = elapsed_since(&c->t0);
    call_back(c, c->o.progress, &p); /* first the history row, then the new best */
    if (improved)
        call_back(c, c->o.improved, &p);
    return good;
}

/* The NLopt objective: u -> sum rho(r_i), or a penalty for a bad point. */
static double nlopt_objective(unsigned n, const double *u, double *grad, void *data)
{
    calib *c = data;
    (void)grad;
    if (c->cache_valid && memcmp(u, c->cache_u, n * sizeof *u) == 0) {
        c->cache_valid = 0;
        return c->cache_f;
    }
    if (c->stop != CALIB_STOP_NONE) {
        request_stop(c, c->stop);
        return c->best_f;
    }
    if (c->o.interrupt && *c->o.interrupt) {
        request_stop(c, CALIB_STOP_INTERRUPT);
        return c->best_f;
    }
    if (c->run_evals >= c->run_cap) {
        request_stop(c, CALIB_STOP_BUDGET);
        return c->best_f;
    }
    double f;
    td_error e;
    evaluate_point(c, u, NULL, &f, &e);
    if (c->o.interrupt && *c->o.interrupt)
        request_stop(c, CALIB_STOP_INTERRUPT);
    return f;
}

/* ---- the stages ---------------------------------------------------------------------------- */

static int is_mlsl(int alg)
{
    return alg == NLOPT_GN_MLSL || alg == NLOPT_GN_MLSL_LDS || alg == NLOPT_G_MLSL
           || alg == NLOPT_G_MLSL_LDS;
}

/* A local optimiser with calib's tolerance and first step. */
static nlopt_opt local_opt(const calib *c)
{
    nlopt_opt o = nlopt_create((nlopt_algorithm)c->local_alg, (unsigned)c->n);
    if (!o)
        return NULL;
    double step[CALIB_MAX_PARAMS];
    for (size_t j = 0; j < c->n; j++)
        step[j] = c->o.initial_step;
    nlopt_set_xtol_abs1(o, c->o.xtol_rel);
    nlopt_set_initial_step(o, step);
    return o;
}

/* One NLopt run from u (in: start, out: NLopt's end point) with at most cap evaluations;
 * *code receives NLopt's result (a run stopped on its share: MAXEVAL_REACHED). */
static td_status nlopt_stage(calib *c, int global, double *u, int cap, int *code, td_error *err)
{
    nlopt_opt o = global ? nlopt_create((nlopt_algorithm)c->global_alg, (unsigned)c->n)
                         : local_opt(c);
    if (!o)
        return td_fail(err, TD_ERR_NOMEM, "NLopt could not create its optimiser");
    if (global && is_mlsl(c->global_alg)) {
        nlopt_opt lo = local_opt(c);
        if (!lo) {
            nlopt_destroy(o);
            return td_fail(err, TD_ERR_NOMEM, "NLopt could not create its local optimiser");
        }
        nlopt_set_local_optimizer(o, lo);
        nlopt_destroy(lo);
    }
    nlopt_set_lower_bounds1(o, 0.0);
    nlopt_set_upper_bounds1(o, 1.0);
    nlopt_set_min_objective(o, nlopt_objective, c);
    nlopt_set_maxeval(o, cap + (c->cache_valid ? 1 : 0));
    nlopt_srand(c->o.seed);
    c->current_opt = o;
    c->run_evals = 0;
    c->run_cap = cap;
    c->run_improved = 0;
    c->run_best_f = c->cache_valid ? c->cache_f : HUGE_VAL;
    double f = 0;
    nlopt_result r = nlopt_optimize(o, u, &f);
    c->current_opt = NULL;
    c->cache_valid = 0;
    if (c->stop == CALIB_STOP_BUDGET) {
        c->stop = CALIB_STOP_NONE;
        r = NLOPT_MAXEVAL_REACHED;
    }
    td_status st = TD_OK;
    if (r == NLOPT_INVALID_ARGS)
        st = td_fail(err, TD_ERR_SOLVER, "NLopt %s: invalid arguments (%s)",
                     global ? c->global_name : c->local_name,
                     nlopt_get_errmsg(o) ? nlopt_get_errmsg(o) : "no message");
    else if (r == NLOPT_OUT_OF_MEMORY)
        st = td_fail(err, TD_ERR_NOMEM, "NLopt ran out of memory");
    nlopt_destroy(o);
    *code = (int)r;
    return st;
}

/* Point k (>= 1) of the scattered starts: the Halton sequence in the first n primes, shifted
 * modulo 1 by a vector drawn from splitmix64(seed) (a Cranley-Patterson rotation), so that a
 * seed gives a reproducible, evenly spread design and different seeds different ones. */
static void scattered_start(const calib *c, int k, double *u)
{
    static const unsigned primes[CALIB_MAX_PARAMS] = {
        2,   3,   5,   7,   11,  13,  17,  19,  23,  29,  31,  37,  41,  43,  47,  53,
        59,  61,  67,  71,  73,  79,  83,  89,  97,  101, 103, 107, 109, 113, 127, 131,
        137, 139, 149, 151, 157, 163, 167, 173, 179, 181, 191, 193, 197, 199, 211, 223,
        227, 229, 233, 239, 241, 251, 257, 263, 269, 271, 277, 281, 283, 293, 307, 311};
    uint64_t s = (uint64_t)c->o.seed;
    for (size_t j = 0; j < c->n; j++) {
        s += 0x9E3779B97F4A7C15ull; /* splitmix64 */
        uint64_t z = s;
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        z ^= z >> 31;
        const double shift = (double)(z >> 11) * 0x1.0p-53;
        double h = 0, f = 1.0 / primes[j];
        for (unsigned i = (unsigned)k; i > 0; i /= primes[j], f /= primes[j])
            h += f * (double)(i % primes[j]);
        const double v = h + shift;
        u[j] = v - floor(v);
    }
}

/* The local stage: run 0 from the best point so far, then starts-1 scattered points, sharing
 * `budget` evaluations (what a run leaves passes on to the next). */
static td_status local_stage(calib *c, int starts, int budget, td_error *err)
{
    double u[CALIB_MAX_PARAMS];
    c->stage = CALIB_STAGE_LOCAL;
    c->starts = starts;
    c->res.nlopt_code = NLOPT_MAXEVAL_REACHED;
    for (int k = 0; k < starts && c->stop == CALIB_STOP_NONE; k++) {
        const int used0 = c->evals;
        const int share = (budget + (starts - k) - 1) / (starts - k); /* run 0 first */
        c->start_index = k;
        if (share < 1)
            continue;
        if (k == 0) {
            memcpy(u, c->best_u, c->n * sizeof *u);
            memcpy(c->cache_u, u, c->n * sizeof *u);
            c->cache_f = c->best_f;
            c->cache_valid = 1;
        } else {
            scattered_start(c, k, u);
        }
        const double best_before = c->best_f;
        int code = 0;
        td_status st = nlopt_stage(c, 0, u, share, &code, err);
        if (st != TD_OK)
            return st;
        budget -= c->evals - used0;
        c->res_start_objective[c->res.starts_done++] = c->run_best_f;
        if (k == 0 || c->best_f < best_before)
            c->res.nlopt_code = code;
    }
    return TD_OK;
}

static void reset_run(calib *c)
{
    memset(&c->res, 0, sizeof c->res);
    c->have_best = 0;
    c->best_f = HUGE_VAL;
    c->worst_good_f = 0;
    c->best_r_valid = 0;
    c->cache_valid = 0;
    c->evals = 0;
    c->stop = CALIB_STOP_NONE;
    c->cb_status = TD_OK;
    td_error_clear(&c->cb_err);
    c->current_opt = NULL;
    c->start_index = 0;
    c->starts = 1;
    c->res.n = c->n;
    c->res.m = c->m;
    c->res.planned = c->o.maxeval + (c->has_global ? c->o.global_maxeval : 0);
    c->res.x = c->best_x;
    c->res.residuals = c->best_r;
    c->res.start_objective = c->res_start_objective;
    c->res.objective = NAN;
    c->res.chi2 = NAN;
    c->res.chi2_recheck = NAN;
    clock_gettime(CLOCK_MONOTONIC, &c->t0);
}

/* The incumbent from a resumed history. */
static void load_history(calib *c)
{
    const calib_history *h = c->o.resume;
    const size_t b = (size_t)history_best(h);
    memcpy(c->best_x, &h->x[b * c->n], c->n * sizeof *c->best_x);
    calib_u_from_x(c, c->best_x, c->best_u);
    c->best_f = h->objective[b];
    c->have_best = 1;
    for (size_t i = 0; i < h->rows; i++)
        if (isfinite(h->objective[i]) && h->objective[i] > c->worst_good_f)
            c->worst_good_f = h->objective[i];
    c->evals = (int)h->rows;
    c->res.best_evaluation = (int)b + 1;
    c->res.objective_start = h->objective[0];
}

/* Evaluate the start point (evaluation 1); a failure there ends the calibration. */
static td_status start_point(calib *c, td_error *err)
{
    double x0[CALIB_MAX_PARAMS], u0[CALIB_MAX_PARAMS], f;
    for (size_t j = 0; j < c->n; j++)
        x0[j] = c->p[j].start;
    calib_u_from_x(c, x0, u0);
    c->stage = CALIB_STAGE_START;
    c->run_evals = 0;
    c->run_cap = 1;
    td_error e;
    if (!evaluate_point(c, u0, x0, &f, &e)) {
        *err = e;
        td_error_prefix(err, "the start point fails");
        return e.code != TD_OK ? e.code : TD_ERR_PHYSICS;
    }
    c->res.objective_start = f;
    return TD_OK;
}

static td_status finish(calib *c, td_error *err)
{
    calib_result *R = &c->res;
    R->evaluations = c->evals;
    R->objective = c->have_best ? c->best_f : NAN;
    if (c->best_r_valid) {
        double s = 0;
        for (size_t i = 0; i < c->m; i++)
            s += c->best_r[i] * c->best_r[i];
        R->chi2 = s;
    }
    R->nlopt_result = nlopt_result_to_string((nlopt_result)R->nlopt_code);
    const int code = R->nlopt_code;
    R->converged = code == NLOPT_SUCCESS || code == NLOPT_STOPVAL_REACHED
                   || code == NLOPT_FTOL_REACHED || code == NLOPT_XTOL_REACHED;
    if (c->stop == CALIB_STOP_INTERRUPT) {
        R->interrupted = 1;
        R->converged = 0;
        R->nlopt_code = NLOPT_FORCED_STOP;
        R->nlopt_result = nlopt_result_to_string(NLOPT_FORCED_STOP);
        return td_fail(err, TD_ERR_INTERRUPTED, "calibration interrupted after %d evaluations "
                       "(best objective %.6g at evaluation %d)", c->evals, R->objective,
                       R->best_evaluation);
    }
    if (c->stop == CALIB_STOP_CALLBACK) {
        R->converged = 0;
        R->nlopt_code = NLOPT_FORCED_STOP;
        R->nlopt_result = nlopt_result_to_string(NLOPT_FORCED_STOP);
        if (err)
            *err = c->cb_err;
        return c->cb_status;
    }
    return TD_OK;
}

/* The recheck of the best point (calib_options.recheck); TD_ERR_INTERRUPTED only stops. */
static td_status recheck(calib *c, td_error *err)
{
    calib_result *R = &c->res;
    if (!c->o.recheck || !c->have_best)
        return TD_OK;
    td_error e;
    td_error_clear(&e);
    td_status st = c->o.recheck(c->fn_ctx, 0, c->best_x, c->recheck_r, &e);
    double s = 0;
    for (size_t i = 0; !st && i < c->m; i++)
        s += c->recheck_r[i] * c->recheck_r[i];
    if (st == TD_ERR_INTERRUPTED) {
        R->interrupted = 1;
        return td_fail(err, TD_ERR_INTERRUPTED, "calibration interrupted while rechecking the "
                       "best point (best objective %.6g after %d evaluations)", R->objective,
                       c->evals);
    }
    if (st == TD_OK && !isfinite(s))
        st = td_fail(&e, TD_ERR_PHYSICS, "a residual is not finite");
    if (st) {
        snprintf(R->recheck_msg, sizeof R->recheck_msg, "%s", e.msg);
        return TD_OK;
    }
    R->have_recheck = 1;
    R->chi2_recheck = s;
    R->recheck_residuals = c->recheck_r;
    return TD_OK;
}

td_status calib_run(calib *c, td_error *err)
{
    reset_run(c);
    td_status st = TD_OK;
    if (c->o.interrupt && *c->o.interrupt) {
        c->stop = CALIB_STOP_INTERRUPT;
        return finish(c, err);
    }
    if (c->o.resume) {
        load_history(c);
        st = local_stage(c, 1, c->res.planned - c->evals, err);
    } else {
        st = start_point(c, err);
        if (st == TD_OK && c->stop == CALIB_STOP_NONE && c->has_global) {
            double u[CALIB_MAX_PARAMS];
            int code;
            memcpy(u, c->best_u, c->n * sizeof *u);
            memcpy(c->cache_u, u, c->n * sizeof *u);
            c->cache_f = c->best_f;
            c->cache_valid = 1;
            c->stage = CALIB_STAGE_GLOBAL;
            st = nlopt_stage(c, 1, u, c->o.global_maxeval, &code, err);
        }
        if (st == TD_OK && c->stop == CALIB_STOP_NONE)
            st = local_stage(c, c->o.starts, c->res.planned - c->evals, err);
    }
    if (st != TD_OK)
        return st;
    st = finish(c, err);
    if (st != TD_OK)
        return st;
    st = recheck(c, err);
    if (st != TD_OK)
        return st;
    st = calib_statistics(c);
    if (st == TD_ERR_INTERRUPTED) {
        c->res.interrupted = 1;
        return td_fail(err, TD_ERR_INTERRUPTED, "calibration interrupted while computing the "
                       "Jacobian (best objective %.6g after %d evaluations)", c->res.objective,
                       c->evals);
    }
    return TD_OK;
}

const calib_result *calib_get_result(const calib *c)
{
    return &c->res;
}
