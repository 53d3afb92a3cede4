/* diag_: which physical effect is missing (see diag.h for the method and its sources). */
#include "tdsim/diag.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "tdsim/calout.h"
#include "tdsim/case.h"
#include "tdsim/cmpout.h"
#include "tdsim/effect.h"
#include "tdsim/fxlib.h"
#include "tdsim/html.h"
#include "tdsim/param.h"
#include "tdsim/plot.h"
#include "tdsim/report.h"
#include "tdsim/text.h"
#include "tdsim/units.h"

#define SET_MAX (CALIB_NAME_MAX + 48)
#define NOISE_Z 3.09            /* the 99.9 % normal quantile of the chi^2/dof band */
#define SCREEN_STEP 0.01        /* forward-difference step, fraction of a parameter's range */
#define SECANT_STEP 0.2         /* a one-sided parameter's secant, fraction of its range */
#define PROBE_SIGMA 3.0         /* a probe separates two candidates when they differ by this */
/* A probe moves a measurement when some value of it changes by this many sigma from the fitted
 * candidate's own run (less is the runs' path noise of a warm start, or nothing at all: an
 * override the measurement's rows set again, e.g. a points file's own speeds, or
 * injection.mass_mg with the injection in pump mode) */
#define PROBE_MOVED_SIGMA 0.1

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

const char *diag_kind_name(int kind)
{
    return kind == DIAG_EFFECT ? "effect" : kind == DIAG_MEAS_EFFECT ? "measurement effect"
                                                                     : "parameter";
}

const char *diag_verdict_name(int v)
{
    static const char *const n[] = {"screened", "not significant", "partial", "significant",
                                    "not applicable"};
    return v >= 0 && v <= 4 ? n[v] : "?";
}

/* ---------------------------------------------------------------- chi-square */

/* The regularised lower incomplete gamma P(a, x) (series) or upper Q (continued fraction),
 * Abramowitz & Stegun 6.5.29 and 6.5.31. */
static double gamma_q(double a, double x)
{
    if (x <= 0)
        return 1.0;
    const double lg = lgamma(a);
    if (x < a + 1) {
        double sum = 1.0 / a, term = sum, ap = a;
        for (int n = 0; n < 10000; n++) {
            ap += 1;
            term *= x / ap;
            sum += term;
            if (fabs(term) < fabs(sum) * 1e-16)
                break;
        }
        return 1.0 - sum * exp(-x + a * log(x) - lg);
    }
    /* Lentz's continued fraction */
    double b = x + 1 - a, c = 1e300, d = 1 / b, h = d;
    for (int i = 1; i < 10000; i++) {
        const double an = -i * (i - a);
        b += 2;
        d = an * d + b;
        if (fabs(d) < 1e-300)
            d = 1e-300;
        c = b + an / c;
        if (fabs(c) < 1e-300)
            c = 1e-300;
        d = 1 / d;
        const double del = d * c;
        h *= del;
        if (fabs(del - 1) < 1e-16)
            break;
    }
    return exp(-x + a * log(x) - lg) * h;
}

double diag_chi2_sf(double x, int k)
{
    if (k < 1 || isnan(x))
        return NAN;
    if (x <= 0)
        return 1.0;
    return gamma_q(0.5 * k, 0.5 * x);
}

double diag_lr_pvalue(double x, int p, int q)
{
    if (p < 1 || q < 0 || q > p || isnan(x))
        return NAN;
    if (x <= 0)
        return 1.0;
    double s = 0, binom = 1;
    for (int i = 0; i <= q; i++) {
        const int k = p - q + i;
        if (k > 0)
            s += binom * diag_chi2_sf(x, k);
        binom = binom * (q - i) / (i + 1);
    }
    return s / ldexp(1.0, q);
}

/* ---------------------------------------------------------------- candidates */

static int in_list(const char *list, const char *name)
{
    if (!list)
        return 0;
    const size_t n = strlen(name);
    for (const char *s = list; *s;) {
        while (*s == ' ' || *s == ',' || *s == '\t')
            s++;
        const size_t w = strcspn(s, " ,\t");
        if (w == n && strncmp(s, name, n) == 0)
            return 1;
        s += w;
    }
    return 0;
}

static int is_base_key(const diag_result *r, const char *key)
{
    for (int j = 0; j < r->nbase; j++)
        if (strcmp(r->base_key[j], key) == 0)
            return 1;
    return 0;
}

/* An effect of one cylinder (an INT key "cylinder": injector_fault) or with a per-cylinder fit
 * key (blowby's ring-pack area) on an engine of several cylinders: a candidate per cylinder,
 * NAME_cylK ("the injector of cylinder 4 is faulty", "cylinder 2 leaks"), besides the
 * engine-wide one of the per-cylinder kind. */
static const param_desc *effect_key(const effect_desc *d, const char *key)
{
    for (size_t j = 0; j < d->section->n; j++)
        if (strcmp(d->section->params[j].key, key) == 0)
            return &d->section->params[j];
    return NULL;
}

static void add_effect(const effect_desc *d, int kind, int cyl, int selector, diag_result *r)
{
    diag_candidate *c = &r->cand[r->ncand];
    memset(c, 0, sizeof *c);
    if (cyl > 0)
        snprintf(c->name, sizeof c->name, "%s_cyl%d", d->name, cyl);
    else
        snprintf(c->name, sizeof c->name, "%s", d->name);
    c->kind = kind;
    snprintf(c->set[c->nset++], DIAG_NAME, "effects.%s=on", d->name);
    if (cyl > 0 && selector)
        snprintf(c->set[c->nset++], DIAG_NAME, "%s.cylinder=%d", d->name, cyl);
    for (int k = 0; k < d->nfit && c->np < DIAG_MAX_P; k++) {
        const effect_fit *f = &d->fit[k];
        const param_desc *pd = effect_key(d, f->key);
        if (cyl > 0 && !selector && pd && pd->type == PARAM_REAL_CYL) {
            /* the others at the off value, this cylinder's fitted (applied after the sets) */
            if (c->nset < DIAG_MAX_SET)
                snprintf(c->set[c->nset++], DIAG_NAME, "%s.%s=%.10g", d->name, f->key, f->off);
            snprintf(c->key[c->np], DIAG_NAME, "%s.%s_cyl%d", d->name, f->key, cyl);
        } else {
            snprintf(c->key[c->np], DIAG_NAME, "%s.%s", d->name, f->key);
        }
        c->off[c->np] = f->off;
        c->lower[c->np] = f->lower;
        c->upper[c->np] = f->upper;
        c->one_sided[c->np] = f->off <= f->lower || f->off >= f->upper;
        c->np++;
    }
    r->ncand++;
}

static void add_effects(const effect_list *l, int kind, int ncyl, const diag_options *o,
                        diag_result *r)
{
    for (int i = 0; i < l->n && r->ncand < DIAG_MAX_CAND; i++) {
        const effect_desc *d = l->fx[i];
        if (d->nfit < 1 || (o->effects && !in_list(o->effects, d->name)) ||
            in_list(o->exclude, d->name))
            continue;
        const param_desc *sel = effect_key(d, "cylinder");
        const int selector = ncyl > 1 && sel && sel->type == PARAM_INT;
        int per = 0;
        for (int k = 0; k < d->nfit && ncyl > 1 && !selector; k++) {
            const param_desc *pd = effect_key(d, d->fit[k].key);
            per |= pd && pd->type == PARAM_REAL_CYL;
        }
        if (!selector)
            add_effect(d, kind, 0, 0, r);
        for (int cyl = 1; (selector || per) && cyl <= ncyl && r->ncand < DIAG_MAX_CAND; cyl++) {
            char name[DIAG_NAME];
            snprintf(name, sizeof name, "%s_cyl%d", d->name, cyl);
            if (!in_list(o->exclude, name))
                add_effect(d, kind, cyl, selector, r);
        }
    }
}

/* A model section (not [case], [run], a sweep's, a measurement's or [calibrate]). */
static int model_section_name(const char *s)
{
    static const char *const no[] = {"case", "run", "solver", "steady", "sweep", "calibrate",
                                     "measurement", "effects", "output"};
    for (size_t i = 0; i < sizeof no / sizeof no[0]; i++)
        if (strcmp(s, no[i]) == 0)
            return 0;
    return 1;
}

/* One two-sided parameter candidate (its off value the case's). */
static void add_param(diag_result *r, const char *key, double v, double lo, double hi)
{
    if (r->ncand >= DIAG_MAX_CAND || !(lo < hi) || v < lo || v > hi)
        return;
    diag_candidate *c = &r->cand[r->ncand++];
    memset(c, 0, sizeof *c);
    snprintf(c->name, sizeof c->name, "%s", key);
    c->kind = DIAG_PARAM;
    c->np = 1;
    snprintf(c->key[0], DIAG_NAME, "%s", key);
    c->off[0] = v;
    c->lower[0] = lo;
    c->upper[0] = hi;
    c->one_sided[0] = v <= lo || v >= hi;
}

static void add_params(const calfit_case *cc, const diag_options *o, diag_result *r)
{
    param_registry reg = {.n = 0};
    calfit_case_registry(&reg);
    const int ncyl = cc->mc.sc.c.model.engine.n_cyl;
    for (size_t b = 0; b < reg.n; b++) {
        const param_section *s = reg.b[b].sec;
        if (s->family_max > 0 || !model_section_name(s->name))
            continue;
        for (size_t k = 0; k < s->n; k++) {
            const param_desc *d = &s->params[k];
            if (!(d->flags & PARAM_FIT) || (d->type != PARAM_REAL && d->type != PARAM_REAL_CYL))
                continue;
            const int per = d->type == PARAM_REAL_CYL && ncyl > 1;
            for (int cyl = 0; cyl < (per ? ncyl : 1) && r->ncand < DIAG_MAX_CAND; cyl++) {
                char key[DIAG_NAME];
                if (per)
                    snprintf(key, sizeof key, "%s.%s_cyl%d", s->name, d->key, cyl + 1);
                else
                    snprintf(key, sizeof key, "%s.%s", s->name, d->key);
                if (is_base_key(r, key) || in_list(o->exclude, key))
                    continue;
                double v = NAN;
                if (param_get_user(cc, &reg.b[b], d, d->type == PARAM_REAL_CYL ? cyl : -1, &v,
                                   NULL) != TD_OK || !isfinite(v) || v == 0)
                    continue;
                double lo = fmin(0.6 * v, 1.6 * v), hi = fmax(0.6 * v, 1.6 * v);
                const double eps = 1e-9 * (fabs(v) + 1);
                lo = fmax(lo, d->min + ((d->flags & PARAM_MIN_EXCL) ? eps : 0));
                hi = fmin(hi, d->max - ((d->flags & PARAM_MAX_EXCL) ? eps : 0));
                /* a value at the end of its range (a combustion efficiency of 1) can only move
                 * one way: a one-sided candidate with its off value at the bound */
                if (v >= hi)
                    hi = v;
                if (v <= lo)
                    lo = v;
                add_param(r, key, v, lo, hi);
            }
        }
    }
}

/* The half-span of a measurement effect's first fit parameter (its range about off). */
static double meas_effect_span(const char *name, double fallback)
{
    effect_list l;
    fxlib_measurement_list(&l);
    for (int i = 0; i < l.n; i++)
        if (strcmp(l.fx[i]->name, name) == 0 && l.fx[i]->nfit > 0)
            return 0.5 * (l.fx[i]->fit[0].upper - l.fx[i]->fit[0].lower);
    return fallback;
}

/* The measurement-side constants (the PARAM_FIT keys of [measurement.NAME]) of each trace, when
 * the case holds several (with one they are the measurement effects tdc_offset and
 * pressure_offset themselves, which act on every trace): its TDC shift (unless it takes another
 * trace's, tdc_from, or finds its own, auto), its transducer's offset, and an intake-BDC pegging
 * pressure given as a number (0.6 .. 1.6 x, as the model's constants); the shift and the offset
 * over the spans of the measurement effects' fits about the case's values. */
static void add_meas_params(const calfit_case *cc, const diag_options *o, diag_result *r)
{
    const meas_case *mc = &cc->mc;
    const int n = meas_count(mc);
    int ntr = 0;
    for (int i = 0; i < n; i++)
        ntr += mc->meas[i].kind == MEAS_TRACE;
    if (ntr < 2)
        return;
    const double span_deg = meas_effect_span("tdc_offset", 3);
    const double span_bar = meas_effect_span("pressure_offset", 1);
    for (int i = 0; i < n; i++) {
        const meas_params *m = &mc->meas[i];
        if (m->kind != MEAS_TRACE)
            continue;
        const ptrace_params *p = &m->proc;
        char key[DIAG_NAME];
        snprintf(key, sizeof key, "measurement.%s.tdc_shift_deg", m->name);
        if (!m->tdc_from[0] && isfinite(p->tdc_shift) && !is_base_key(r, key) &&
            !in_list(o->exclude, key)) {
            const double v = p->tdc_shift / TD_DEG;
            add_param(r, key, v, v - span_deg, v + span_deg);
        }
        snprintf(key, sizeof key, "measurement.%s.pressure_offset_bar", m->name);
        if (!is_base_key(r, key) && !in_list(o->exclude, key)) {
            const double v = p->offset / TD_BAR;
            add_param(r, key, v, v - span_bar, v + span_bar);
        }
        snprintf(key, sizeof key, "measurement.%s.pegging_pressure_bar", m->name);
        if (p->pegging == PTRACE_PEG_INTAKE_BDC && isfinite(p->peg_pressure) && p->peg_pressure > 0 &&
            !is_base_key(r, key) && !in_list(o->exclude, key)) {
            const double v = p->peg_pressure / TD_BAR;
            add_param(r, key, v, 0.6 * v, 1.6 * v);
        }
    }
}

/* ---------------------------------------------------------------- evaluations */

/* The weighted residuals of a comparison (those with a sigma and a weight), m of them, in the
 * order of (measurement, channel, sample or row): a window's bounds may move with the
 * parameters (the combustion's end with its rate), and with them the comparison's order. */
typedef struct wres {
    int meas;
    const char *channel;
    size_t item;
    double r;
} wres;

static int wres_cmp(const void *pa, const void *pb)
{
    const wres *a = pa, *b = pb;
    if (a->meas != b->meas)
        return a->meas < b->meas ? -1 : 1;
    const int c = strcmp(a->channel, b->channel);
    if (c)
        return c;
    return (a->item > b->item) - (a->item < b->item);
}

static size_t weighted(const cmp_result *res, double *r, size_t m)
{
    size_t k = 0;
    for (size_t i = 0; i < res->nres; i++)
        k += res->res[i].sigma > 0 && res->res[i].weight > 0;
    if (!r || k != m)
        return k;
    wres *w = malloc((k ? k : 1) * sizeof *w);
    if (!w)
        return 0;
    k = 0;
    for (size_t i = 0; i < res->nres; i++) {
        const cmp_residual *e = &res->res[i];
        if (!(e->sigma > 0 && e->weight > 0))
            continue;
        w[k++] = (wres){e->meas, res->ent[e->entry].channel, e->item,
                        e->value * sqrt(e->weight)};
    }
    qsort(w, k, sizeof *w, wres_cmp);
    for (size_t i = 0; i < k; i++)
        r[i] = w[i].r;
    free(w);
    return k;
}

typedef struct evaluator {
    const cmp *cm;
    cmp_memo *base_memo;        /* the base point's runs (kept), or NULL */
    const volatile int *interrupt;
    char base[CALIB_MAX_PARAMS][SET_MAX];
    int nbase;
    size_t m;
} evaluator;

/* Run the comparison with the base point and extra sets; r (m) its weighted residuals; keep
 * (may be NULL) receives the comparison. */
static td_status evaluate_memo(const evaluator *ev, const char *const *extra, size_t nextra,
                               int jobs, cmp_memo *memo, double *r, double *chi2,
                               cmp_result *keep, td_error *err)
{
    const char *sets[CALIB_MAX_PARAMS + 16];
    size_t n = 0;
    for (int j = 0; j < ev->nbase; j++)
        sets[n++] = ev->base[j];
    for (size_t j = 0; j < nextra && n < sizeof sets / sizeof sets[0]; j++)
        sets[n++] = extra[j];
    cmp_result res;
    memset(&res, 0, sizeof res);
    const cmp_options co = {.jobs = jobs, .sets = sets, .nsets = n, .interrupt = ev->interrupt,
                            .memo = memo};
    td_status st = cmp_evaluate(ev->cm, &co, &res, err);
    if (!st && weighted(&res, NULL, 0) != ev->m)
        st = td_fail(err, TD_ERR_INPUT, "the comparison gave %zu values with a sigma, not %zu",
                     weighted(&res, NULL, 0), ev->m);
    if (!st) {
        weighted(&res, r, ev->m);
        double s = 0;
        for (size_t i = 0; i < ev->m; i++)
            s += r[i] * r[i];
        if (chi2)
            *chi2 = s;
        if (!isfinite(s))
            st = td_fail(err, TD_ERR_PHYSICS, "a residual is not finite");
    }
    if (!st && keep)
        *keep = res;
    else
        cmp_result_free(&res);
    return st;
}

static td_status evaluate(const evaluator *ev, const char *const *extra, size_t nextra, int jobs,
                          double *r, double *chi2, cmp_result *keep, td_error *err)
{
    return evaluate_memo(ev, extra, nextra, jobs, NULL, r, chi2, keep, err);
}

/* One column of the screening Jacobian. */
typedef struct column {
    int cand, par;              /* cand -1: base parameter par */
    char set[DIAG_MAX_SET + 1][SET_MAX];
    int nset;
    double h;                   /* the step, user units */
    double *J;                  /* m */
    int ok;
    char msg[TD_ERROR_MSG_MAX];
} column;

typedef struct pool {
    const evaluator *ev;
    const double *r0;
    column *col;
    int ncol, next, done;
    pthread_mutex_t mu;
    const diag_options *o;
} pool;

/* Each worker's memo starts every run from, and reuses, the base point's kept runs (warm
 * starts: a steady-state search from the base's state; a measurement-side change runs nothing). */
static void *worker(void *arg)
{
    pool *P = arg;
    cmp_memo *memo = NULL;
    td_error me;
    if (P->ev->base_memo && cmp_memo_create(P->ev->cm, P->ev->base_memo, 0, &memo, &me) != TD_OK)
        memo = NULL;
    for (;;) {
        pthread_mutex_lock(&P->mu);
        const int i = P->next++;
        pthread_mutex_unlock(&P->mu);
        if (i >= P->ncol || (P->ev->interrupt && *P->ev->interrupt))
            break;
        column *c = &P->col[i];
        const char *s[DIAG_MAX_SET + 1];
        for (int j = 0; j < c->nset; j++)
            s[j] = c->set[j];
        td_error e;
        td_error_clear(&e);
        c->ok = evaluate_memo(P->ev, s, (size_t)c->nset, 1, memo, c->J, NULL, NULL, &e) == TD_OK;
        if (c->ok)
            for (size_t k = 0; k < P->ev->m; k++)
                c->J[k] = (c->J[k] - P->r0[k]) / c->h;
        else
            snprintf(c->msg, sizeof c->msg, "%s", e.msg);
        pthread_mutex_lock(&P->mu);
        const int d = ++P->done;
        if (P->o->progress)
            P->o->progress(P->o->progress_ctx, "screening", d, P->ncol);
        pthread_mutex_unlock(&P->mu);
    }
    cmp_memo_free(memo);
    return NULL;
}

/* ---------------------------------------------------------------- linear algebra */

static double dot(const double *a, const double *b, size_t m)
{
    double s = 0;
    for (size_t i = 0; i < m; i++)
        s += a[i] * b[i];
    return s;
}

/* Orthonormalise the columns Q (m x n, column-major, in place) by modified Gram-Schmidt;
 * returns the rank (columns of zero norm are dropped to the end). */
static int orthonormalise(double *Q, int n, size_t m)
{
    int k = 0;
    for (int j = 0; j < n; j++) {
        double *q = Q + (size_t)j * m;
        const double n0 = sqrt(dot(q, q, m));
        for (int i = 0; i < k; i++) {
            const double *p = Q + (size_t)i * m;
            const double a = dot(p, q, m);
            for (size_t t = 0; t < m; t++)
                q[t] -= a * p[t];
        }
        const double nn = sqrt(dot(q, q, m));
        if (!(nn > 1e-9 * n0) || n0 == 0)
            continue;
        double *dst = Q + (size_t)k * m;
        for (size_t t = 0; t < m; t++)
            dst[t] = q[t] / nn;
        k++;
    }
    return k;
}

/* v -= Q Q' v over the k orthonormal columns of Q. */
static void project_out(const double *Q, int k, double *v, size_t m)
{
    for (int i = 0; i < k; i++) {
        const double *q = Q + (size_t)i * m;
        const double a = dot(q, v, m);
        for (size_t t = 0; t < m; t++)
            v[t] -= a * q[t];
    }
}

/* Solve the n x n system A x = b (Gaussian elimination with partial pivoting; A, b destroyed);
 * returns 0, or -1 when singular. */
static int solve_small(int n, double *A, double *b, double *x)
{
    for (int c = 0; c < n; c++) {
        int p = c;
        for (int i = c + 1; i < n; i++)
            if (fabs(A[i * n + c]) > fabs(A[p * n + c]))
                p = i;
        if (!(fabs(A[p * n + c]) > 1e-300))
            return -1;
        for (int j = 0; j < n; j++) {
            const double t = A[c * n + j];
            A[c * n + j] = A[p * n + j];
            A[p * n + j] = t;
        }
        const double t = b[c];
        b[c] = b[p];
        b[p] = t;
        for (int i = c + 1; i < n; i++) {
            const double f = A[i * n + c] / A[c * n + c];
            for (int j = c; j < n; j++)
                A[i * n + j] -= f * A[c * n + j];
            b[i] -= f * b[c];
        }
    }
    for (int i = n - 1; i >= 0; i--) {
        double s = b[i];
        for (int j = i + 1; j < n; j++)
            s -= A[i * n + j] * x[j];
        x[i] = s / A[i * n + i];
    }
    return 0;
}

/* The score of a candidate: the linearised chi^2 drop over its (projected) columns J[0..np),
 * with the one-sided ones kept to their admissible side (dir[j]: +1 or -1 their side, 0 both)
 * by dropping a parameter whose step leaves it, until none does. */
static double score_of(const double *const *J, const int *dir, int np, const double *r, size_t m)
{
    int act[DIAG_MAX_P];
    for (int j = 0; j < np; j++)
        act[j] = 1;
    for (int pass = 0; pass <= np; pass++) {
        int idx[DIAG_MAX_P], n = 0;
        for (int j = 0; j < np; j++)
            if (act[j] && dot(J[j], J[j], m) > 0)
                idx[n++] = j;
        if (n == 0)
            return 0;
        double A[DIAG_MAX_P * DIAG_MAX_P], g[DIAG_MAX_P], gb[DIAG_MAX_P], d[DIAG_MAX_P];
        for (int a = 0; a < n; a++) {
            g[a] = -dot(J[idx[a]], r, m);
            gb[a] = g[a];
            for (int b = 0; b < n; b++)
                A[a * n + b] = dot(J[idx[a]], J[idx[b]], m);
        }
        double A2[DIAG_MAX_P * DIAG_MAX_P];
        memcpy(A2, A, sizeof A2);
        if (solve_small(n, A2, gb, d) != 0)
            return 0;
        int bad = -1;
        for (int a = 0; a < n; a++)
            if (dir[idx[a]] != 0 && d[a] * dir[idx[a]] < 0)
                bad = idx[a];
        if (bad < 0) {
            double s = 0;
            for (int a = 0; a < n; a++)
                s += d[a] * g[a];
            return fmax(0, s);
        }
        act[bad] = 0;
    }
    return 0;
}

/* ---------------------------------------------------------------- fits */

static void set_text(char *buf, size_t n, const char *key, double v)
{
    snprintf(buf, n, "%s=%.12g", key, v);
}

/* A copy of the case whose [calibrate] options suit a diagnosis's fits. */
static calfit_case *fit_case(const calfit_case *cc, int nparams, int base)
{
    calfit_case *f = malloc(sizeof *f);
    if (!f)
        return NULL;
    memcpy(f, cc, sizeof *f);
    if (!base)
        f->cal.maxeval = 60 + 30 * nparams;
    /* every measurement of the case with its own weight, as the screening sees them (a
     * [calibrate] measurements selection is the calibration's, not the diagnosis's) */
    snprintf(f->cal.measurements, sizeof f->cal.measurements, "all");
    snprintf(f->cal.global, sizeof f->cal.global, "none");
    f->cal.starts = 1;
    f->cal.diff = CALIB_DIFF_FORWARD;
    f->cal.diff_step = SCREEN_STEP;
    f->cal.robust = CALIB_LOSS_NONE;
    return f;
}

/* Fit candidate c from the base point (jointly with the base parameters). */
static td_status fit_candidate(const calfit_case *cc, const struct cfg *origins, const model *m,
                               const diag_options *o, diag_result *r, diag_candidate *c,
                               td_error *err)
{
    calfit_extra ex[CALIB_MAX_PARAMS];
    int n = 0;
    for (int j = 0; j < c->np; j++)
        ex[n++] = (calfit_extra){.key = c->key[j], .lower = c->lower[j], .upper = c->upper[j],
                                 .start = c->off[j], .scale = CALIB_LIN};
    for (int j = 0; j < r->nbase && n < CALIB_MAX_PARAMS; j++)
        ex[n++] = (calfit_extra){.key = r->base_key[j], .lower = NAN, .upper = NAN,
                                 .start = r->base_x[j], .scale = -1};
    calfit_case *fc = fit_case(cc, n, 0);
    if (!fc)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    const char *sets[DIAG_MAX_SET];
    for (int j = 0; j < c->nset; j++)
        sets[j] = c->set[j];
    const calfit_options fo = {.jobs = o->jobs, .sets = sets, .nsets = (size_t)c->nset,
                               .extra = ex, .nextra = (size_t)n, .without_case_params = 1,
                               .interrupt = o->interrupt};
    td_status st = calfit_create(fc, origins, m, &fo, &c->fit, err);
    if (!st)
        st = calfit_run(c->fit, NULL, err);
    free(fc);
    if (st)
        return st;
    const calib_result *cr = calfit_result(c->fit);
    c->fitted = 1;
    c->chi2_after = cr->chi2;
    for (int j = 0; j < c->np; j++)
        c->x[j] = cr->x[j];
    c->dof = (int)r->m - n;
    r->evaluations += cr->evaluations + cr->jacobian_evaluations;
    return TD_OK;
}

/* Where candidate c improved the fit: the entries whose chi^2 fell most. */
static void improved_where(const cmp_result *b, const cmp_result *a, char *buf, size_t n)
{
    buf[0] = '\0';
    if (a->nent != b->nent)
        return;
    size_t used = 0;
    int shown[3] = {-1, -1, -1};
    for (int k = 0; k < 3; k++) {
        int best = -1;
        double drop = 0;
        for (size_t i = 0; i < b->nent; i++) {
            const cmp_entry *e = &b->ent[i];
            if (e->whole || isnan(e->chi2) || isnan(a->ent[i].chi2))
                continue;
            if ((int)i == shown[0] || (int)i == shown[1])
                continue;
            const double d = e->chi2 - a->ent[i].chi2;
            if (d > drop) {
                drop = d;
                best = (int)i;
            }
        }
        if (best < 0 || drop <= 0)
            break;
        shown[k] = best;
        const cmp_entry *e = &b->ent[best];
        const int w = snprintf(buf + used, n - used, "%s%s %s %s: chi2 %.4g -> %.4g", k ? "; " : "",
                               b->m[e->meas].name, e->channel, e->window, e->chi2,
                               a->ent[best].chi2);
        if (w < 0 || (size_t)w >= n - used)
            break;
        used += (size_t)w;
    }
}

/* ---------------------------------------------------------------- signature */

static double pearson(const double *x, const double *y, size_t n)
{
    if (n < 3)
        return NAN;
    double mx = 0, my = 0;
    for (size_t i = 0; i < n; i++) {
        mx += x[i];
        my += y[i];
    }
    mx /= n;
    my /= n;
    double sxy = 0, sxx = 0, syy = 0;
    for (size_t i = 0; i < n; i++) {
        sxy += (x[i] - mx) * (y[i] - my);
        sxx += (x[i] - mx) * (x[i] - mx);
        syy += (y[i] - my) * (y[i] - my);
    }
    return sxx > 0 && syy > 0 ? sxy / sqrt(sxx * syy) : NAN;
}

/* The covariates of a points row: input or measured column values by name. */
static double row_value(const meas_data *d, size_t row, const char *name)
{
    for (int k = 0; k < d->nin; k++)
        if (strcmp(d->in[k].name, name) == 0)
            return table_value(&d->tab, row, (size_t)d->in[k].col);
    for (int k = 0; k < d->nch; k++)
        if (strcmp(d->ch[k].name, name) == 0)
            return meas_value(d, k, row);
    return NAN;
}

static void signature(const cmp *cm, const cmp_result *b, char *buf, size_t n)
{
    size_t used = 0;
#define ADD(...)                                                                                  \
    do {                                                                                          \
        int w_ = snprintf(buf + used, n - used, __VA_ARGS__);                                     \
        if (w_ > 0 && (size_t)w_ < n - used)                                                      \
            used += (size_t)w_;                                                                   \
    } while (0)
    buf[0] = '\0';
    if (b->nrank == 0)
        return;
    /* where: the shares by window kind */
    double closed = 0, open = 0, comb = 0, pts = 0, cyc = 0, total = 0, motored = 0;
    for (size_t k = 0; k < b->nrank; k++) {
        const cmp_entry *e = &b->ent[b->rank[k]];
        total += e->share_pct;
        if (cmp_data(cm, e->meas)->kind == MEAS_TRACE && b->m[e->meas].tr.motored &&
            strcmp(e->window, "gas_exchange") != 0)
            motored += e->share_pct;
        if (strcmp(e->window, "gas_exchange") == 0)
            open += e->share_pct;
        else if (strcmp(e->window, "combustion") == 0)
            comb += e->share_pct, closed += e->share_pct;
        else if (strcmp(e->window, "compression") == 0 || strcmp(e->window, "expansion") == 0)
            closed += e->share_pct;
        else if (strcmp(e->window, "points") == 0)
            pts += e->share_pct;
        else
            cyc += e->share_pct;
    }
    const cmp_entry *w = &b->ent[b->rank[0]];
    ADD("the error sits in %s %s %s (%.0f %% of it)", b->m[w->meas].name, w->channel, w->window,
        w->share_pct);
    if (b->nrank > 1) {
        const cmp_entry *w2 = &b->ent[b->rank[1]];
        ADD(", then %s %s %s (%.0f %%)", b->m[w2->meas].name, w2->channel, w2->window,
            w2->share_pct);
    }
    const char *cyl = strstr(w->channel, "_cyl");
    if (cyl)
        ADD("; cylinder %s", cyl + 4);
    if (closed + open > 0.5 * total) {
        if (closed >= 0.8 * (closed + open))
            ADD("; the closed part of the cycle (%.0f %%%s)", closed,
                comb > 0.5 * closed ? ", mostly combustion" : ", compression and expansion");
        else if (open >= 0.5 * (closed + open))
            ADD("; the gas exchange (%.0f %%)", open);
    } else if (pts > 0.5 * total) {
        ADD("; at the steady points, worst at %s", w->at_text);
    } else if (cyc > 0.5 * total) {
        ADD("; in the transient, worst at %s", w->at_text);
    }
    /* grows with: traces against the measured pressure, points against the row covariates */
    double *x = malloc(b->nres * sizeof *x), *y = malloc(b->nres * sizeof *y);
    if (!x || !y) {
        free(x);
        free(y);
        return;
    }
    size_t nt = 0;
    double bias = 0;
    for (size_t i = 0; i < b->nres; i++) {
        const cmp_residual *e = &b->res[i];
        if (!(e->sigma > 0) || cmp_data(cm, e->meas)->kind != MEAS_TRACE)
            continue;
        if (b->ent[e->entry].whole)
            continue;
        x[nt] = e->measured;
        y[nt] = e->value / e->sigma;
        bias += e->value;
        nt++;
    }
    int said = 0;
    if (nt > 10) {
        const double rho = pearson(x, y, nt);
        bias /= nt;
        ADD("; the model is %s the measured pressure (mean %+.3g bar)",
            bias > 0 ? "above" : "below", bias);
        if (fabs(rho) * sqrt((double)nt) > 3 && fabs(rho) > 0.3) {
            ADD(", the difference %s with pressure (r = %.2f)", rho > 0 ? "grows" : "falls", rho);
            said = 1;
            if (rho > 0 && closed >= 0.8 * (closed + open) &&
                (comb < 0.5 * closed || motored >= 5))
                ADD(": like a leak or a storage volume (charge leaving the chamber near TDC%s)",
                    motored >= 5 ? "; it shows in the motored trace too, without combustion"
                                 : "");
            else if (rho < 0 && closed >= 0.8 * (closed + open))
                ADD(": like too little charge or energy at high pressure");
        }
    }
    static const char *const cov[][2] = {{"speed_rpm", "speed"},
                                         {"brake_torque_Nm", "load"},
                                         {"rack_mm", "load"},
                                         {"boost_bar", "pressure"},
                                         {"T_im_K", "temperature"},
                                         {"T_em_K", "temperature"},
                                         {"air_flow_kg_s", "mass flow"}};
    /* per channel that carries the error (a points entry of >= 10 % of it, the first three):
     * its residuals in sigma units row by row against each covariate; a correlation counts when
     * Fisher's z (atanh r sqrt(n - 3), Fisher 1915) says p < 0.01 two-sided, |z| > 2.576, and
     * the strongest is named.  "Grows" means the error's size grows: r times the sign of the
     * channel's mean residual. */
    double best = 0, bsign = 0;
    const char *bname = NULL, *bchan = NULL;
    int seen = 0;
    for (size_t k = 0; k < b->nrank && seen < 3; k++) {
        const int ei = b->rank[k];
        const cmp_entry *e = &b->ent[ei];
        if (strcmp(e->window, "points") != 0 || e->share_pct < 10)
            continue;
        seen++;
        for (size_t c = 0; c < sizeof cov / sizeof cov[0]; c++) {
            size_t np = 0;
            double mean = 0;
            for (size_t i = 0; i < b->nres; i++) {
                const cmp_residual *q = &b->res[i];
                if (q->entry != ei || !(q->sigma > 0))
                    continue;
                const double v = row_value(cmp_data(cm, q->meas), q->item, cov[c][0]);
                if (isnan(v))
                    continue;
                x[np] = v;
                y[np] = q->value / q->sigma;
                mean += y[np];
                np++;
            }
            const double rho = pearson(x, y, np);
            if (isnan(rho) || np < 4)
                continue;
            const double z = fabs(rho) < 1 - 1e-12 ? fabs(atanh(rho)) * sqrt((double)np - 3)
                                                   : INFINITY;
            if (z > 2.576 && fabs(rho) > best) {
                best = fabs(rho);
                bname = cov[c][1];
                bchan = e->channel;
                bsign = mean >= 0 ? rho : -rho;
            }
        }
    }
    if (bname)
        ADD("; the error %s with %s (%s: r = %.2f)", bsign > 0 ? "grows" : "falls", bname, bchan,
            bsign);
    else if (!said && nt <= 10)
        ADD("; it grows with none of speed, load, pressure, temperature, mass flow clearly");
    free(x);
    free(y);
#undef ADD
}

/* chi^2 of the sets (complete: base values included) with every job started from the base
 * point's kept state, so that two such numbers differ by the parameters, not by their paths. */
static td_status fresh_chi2(const evaluator *ev0, const char *const *sets, size_t n, int jobs,
                            double *chi2, cmp_result *keep, td_error *err)
{
    evaluator ev = *ev0;
    ev.nbase = 0;
    cmp_memo *memo = NULL;
    if (ev.base_memo && cmp_memo_create(ev.cm, ev.base_memo, 0, &memo, err) != TD_OK)
        return err->code;
    double *tmp = malloc((ev.m ? ev.m : 1) * sizeof *tmp);
    td_status st = tmp ? evaluate_memo(&ev, sets, n, jobs, memo, tmp, chi2, keep, err)
                       : td_fail(err, TD_ERR_NOMEM, "out of memory");
    free(tmp);
    cmp_memo_free(memo);
    return st;
}

/* ---------------------------------------------------------------- probes */

/* The fitted point of candidate c as sets (its switch, its and the base's values). */
static size_t fitted_sets(const diag_candidate *c, char (*buf)[SET_MAX], size_t max)
{
    size_t n = 0;
    const calib_result *cr = calfit_result(c->fit);
    for (int j = 0; j < c->nset && n < max; j++)
        snprintf(buf[n++], SET_MAX, "%s", c->set[j]);
    for (size_t j = 0; j < calfit_count(c->fit) && n < max; j++)
        set_text(buf[n++], SET_MAX, calfit_param(c->fit, j)->name, cr->x[j]);
    return n;
}

/* fresh_chi2 of candidate d at its fitted point (its sets, its and the base's values). */
static td_status fresh_fitted(const evaluator *ev, const diag_candidate *d, int jobs, double *chi2,
                              cmp_result *keep, td_error *err)
{
    char sb[CALIB_MAX_PARAMS + DIAG_MAX_SET][SET_MAX];
    const char *sl[CALIB_MAX_PARAMS + DIAG_MAX_SET];
    const size_t na = fitted_sets(d, sb, CALIB_MAX_PARAMS + DIAG_MAX_SET);
    for (size_t j = 0; j < na; j++)
        sl[j] = sb[j];
    return fresh_chi2(ev, sl, na, jobs, chi2, keep, err);
}

/* Whether the probe's run ra moves entry ent of the measurements from a0, the same candidate
 * without the probe (PROBE_MOVED_SIGMA).  The probes are overrides of the case, so what moves
 * one candidate's run moves the other's. */
static int entry_moved(const cmp_result *ra, const cmp_result *a0, const cmp_entry *ent)
{
    for (size_t i = ent->first; i < ent->first + ent->count && i < ra->nres; i++)
        if (ra->res[i].sigma > 0 &&
            fabs(ra->res[i].value - a0->res[i].value) > PROBE_MOVED_SIGMA * ra->res[i].sigma)
            return 1;
    return 0;
}

/* Returns the largest separation found (sigma units; 0: none).  A probe counts only over the
 * entries it moves: where it moves nothing, the two candidates' values are their fitted ones,
 * data already in hand, and no new measurement.  tried receives the probes that moved (or
 * counted) something, run every probe tried (and whether it could be run at all), both
 * "; "-separated ("" none). */
static double probes(const evaluator *ev0, const calfit_case *cc, const diag_options *o,
                     const diag_candidate *A, const diag_candidate *B, char *out, size_t outn,
                     char *tried, size_t triedn, char *run, size_t runn)
{
    evaluator ev = *ev0;
    ev.nbase = 0; /* the fitted candidates carry their base values */
    char probe[4][SET_MAX], what[4][128];
    int np = 0;
    const td_params *P = &cc->mc.sc.c.model;
    const double rpm = P->op.speed / TD_RPM;
    /* first the case's own measurements that this diagnosis gives no weight (weight 0, or
     * NAME:0 in --measurements): counted, one may be the separating measurement already made,
     * and it is named before any new one */
    int unweighted = 0;
    for (int i = 0; i < meas_count(&cc->mc); i++)
        unweighted |= !(cc->mc.meas[i].weight > 0);
    if (unweighted) {
        probe[np][0] = '\0';
        snprintf(what[np++], 128, "counting the case's measurements of weight 0");
    }
    if (P->inj.mass > 0) {
        snprintf(probe[np], SET_MAX, "injection.mass_mg=0");
        snprintf(what[np++], 128, "a motored run at the case's point (%.0f rpm)", rpm);
    }
    snprintf(probe[np], SET_MAX, "operating.speed_rpm=%.0f", 0.75 * rpm);
    snprintf(what[np++], 128, "the case at %.0f rpm", 0.75 * rpm);
    snprintf(probe[np], SET_MAX, "operating.speed_rpm=%.0f", 1.25 * rpm);
    snprintf(what[np++], 128, "the case at %.0f rpm", 1.25 * rpm);
    char sa[CALIB_MAX_PARAMS + 2][SET_MAX], sb[CALIB_MAX_PARAMS + 2][SET_MAX];
    double bestsep = 0;
    size_t tl = 0, rl = 0;
    tried[0] = run[0] = '\0';
    /* A at its fitted point without a probe: what a probe must move (if that run fails, every
     * value counts, as if each probe moved it) */
    cmp_result a0;
    memset(&a0, 0, sizeof a0);
    int have_a0 = 0;
    {
        const char *l0[CALIB_MAX_PARAMS + 3];
        const size_t n0 = fitted_sets(A, sa, CALIB_MAX_PARAMS + 2);
        for (size_t i = 0; i < n0; i++)
            l0[i] = sa[i];
        double *tmp = malloc(ev.m * sizeof *tmp);
        td_error e;
        have_a0 = tmp && evaluate(&ev, l0, n0, o->jobs, tmp, NULL, &a0, &e) == TD_OK;
        free(tmp);
    }
    for (int k = 0; k < np && !(k > 0 && !probe[0][0] && bestsep >= PROBE_SIGMA); k++) {
        const int own = !probe[k][0]; /* the weight-0 measurements at the case's point */
        cmp_result ra, rb;
        const char *la[CALIB_MAX_PARAMS + 3], *lb[CALIB_MAX_PARAMS + 3];
        const size_t na = fitted_sets(A, sa, CALIB_MAX_PARAMS + 2);
        const size_t nb = fitted_sets(B, sb, CALIB_MAX_PARAMS + 2);
        for (size_t i = 0; i < na; i++)
            la[i] = sa[i];
        for (size_t i = 0; i < nb; i++)
            lb[i] = sb[i];
        la[na] = probe[k];
        lb[nb] = probe[k];
        const size_t npa = na + !own, npb = nb + !own;
        double *tmp = malloc(ev.m * sizeof *tmp);
        if (!tmp)
            return bestsep;
        td_error e;
        memset(&ra, 0, sizeof ra);
        memset(&rb, 0, sizeof rb);
        int ok = evaluate(&ev, la, npa, o->jobs, tmp, NULL, &ra, &e) == TD_OK;
        ok = ok && evaluate(&ev, lb, npb, o->jobs, tmp, NULL, &rb, &e) == TD_OK;
        free(tmp);
        const int cmp0 = have_a0 && ra.nres == a0.nres && ra.nent == a0.nent;
        if (rl + 1 < runn) { /* a points row the probe overrides may not run at all */
            const int w = snprintf(run + rl, runn - rl, "%s%s%s", rl ? "; " : "", what[k],
                                   ok ? "" : " (cannot be run with these measurements)");
            if (w > 0)
                rl = rl + (size_t)w < runn ? rl + (size_t)w : runn - 1;
        }
        if (ok && ra.nres == rb.nres && ra.nent == rb.nent) {
            /* the residuals' difference (the model's, and a measurement-side candidate's change
             * of the processed measurement) over every value the probe gives: the chi^2 the
             * probe's data would put between the two, its root in sigma units; and the entry
             * where most of it is */
            double tot = 0, most = -1;
            const cmp_entry *where = NULL;
            int moved = 0;
            for (size_t en = 0; en < ra.nent; en++) {
                const cmp_entry *ent = &ra.ent[en];
                if (ent->whole || (own && cc->mc.meas[ent->meas].weight > 0))
                    continue;
                if (!own && cmp0 && !entry_moved(&ra, &a0, ent))
                    continue; /* A's fitted values again (and B's): nothing new */
                moved = 1;
                double s = 0;
                for (size_t i = ent->first; i < ent->first + ent->count && i < ra.nres; i++)
                    if (ra.res[i].sigma > 0) {
                        const double d = (ra.res[i].value - rb.res[i].value) / ra.res[i].sigma;
                        s += d * d;
                    }
                tot += s;
                if (s > most) {
                    most = s;
                    where = ent;
                }
            }
            tot = sqrt(tot);
            if (moved && tl + 1 < triedn) {
                const int w = snprintf(tried + tl, triedn - tl, "%s%s", tl ? "; " : "", what[k]);
                if (w > 0)
                    tl = tl + (size_t)w < triedn ? tl + (size_t)w : triedn - 1;
            }
            if (where && tot > bestsep) {
                bestsep = tot;
                snprintf(out, outn, "%s separates %s from %s by %.1f sigma (the root of the sum "
                         "of squared differences over sigma; most in %s %s %s)", what[k],
                         A->name, B->name, tot, ra.m[where->meas].name, where->channel,
                         where->window);
            }
        }
        cmp_result_free(&ra);
        cmp_result_free(&rb);
    }
    cmp_result_free(&a0);
    return bestsep;
}

/* ---------------------------------------------------------------- the run */

static int by_rank(const void *pa, const void *pb)
{
    const diag_candidate *a = pa, *b = pb;
    const int fa = a->fitted, fb = b->fitted;
    if (fa != fb)
        return fb - fa;
    if (fa)
        return (a->delta_aic > b->delta_aic) - (a->delta_aic < b->delta_aic);
    const int na = a->verdict == DIAG_NOT_APPLICABLE, nb = b->verdict == DIAG_NOT_APPLICABLE;
    if (na != nb)
        return na - nb;
    return (a->score < b->score) - (a->score > b->score);
}

static int by_score(const void *pa, const void *pb)
{
    const diag_candidate *a = pa, *b = pb;
    const int na = a->verdict == DIAG_NOT_APPLICABLE, nb = b->verdict == DIAG_NOT_APPLICABLE;
    if (na != nb)
        return na - nb;
    return (a->score < b->score) - (a->score > b->score);
}

static double noise_limit(int dof)
{
    return dof > 0 ? 1 + NOISE_Z * sqrt(2.0 / dof) : INFINITY;
}

td_status diag_run(const calfit_case *cc, const struct cfg *origins, const model *m,
                   const diag_options *o0, diag_result *r, td_error *err)
{
    memset(r, 0, sizeof *r);
    diag_options o = *o0;
    if (o.top <= 0)
        o.top = 3;
    if (!(o.level > 0))
        o.level = 0.05;
    if (!o.candidates)
        o.candidates = DIAG_CAND_ALL;
    r->level = o.level;
    const double t0 = now_s();
    calfit_case *sel = NULL; /* the case with only the measurements asked for */
    if (o.measurements) {
        sel = malloc(sizeof *sel);
        if (!sel)
            return td_fail(err, TD_ERR_NOMEM, "out of memory");
        memcpy(sel, cc, sizeof *sel);
        td_status ss = calfit_select_measurements(&cc->mc, o.measurements, "--measurements",
                                                  &sel->mc, err);
        if (!ss && meas_count(&sel->mc) == 0)
            ss = td_fail(err, TD_ERR_INPUT, "--measurements: no measurement left");
        if (ss) {
            free(sel);
            return ss;
        }
        cc = sel;
    }
    r->cand = calloc(DIAG_MAX_CAND, sizeof *r->cand);
    cmp *cm = NULL;
    td_status st = r->cand ? cmp_create(&cc->mc, origins, m, &cm, err)
                           : td_fail(err, TD_ERR_NOMEM, "out of memory");
    if (st) {
        free(sel);
        return st;
    }
    evaluator ev = {.cm = cm, .interrupt = o.interrupt};
    double *r0 = NULL;
    column *cols = NULL;
    int ncol = 0;
    /* the case as it is, and the base */
    {
        cmp_result c0;
        memset(&c0, 0, sizeof c0);
        const cmp_options co = {.jobs = o.jobs, .interrupt = o.interrupt};
        st = cmp_evaluate(cm, &co, &c0, err);
        if (st)
            goto done;
        r->m = weighted(&c0, NULL, 0);
        r->chi2_case = c0.chi2;
        cmp_result_free(&c0);
        if (r->m == 0) {
            st = td_fail(err, TD_ERR_INPUT, "no measured value has a sigma: a diagnosis needs "
                         "them (sigma.COLUMN in the [measurement.NAME] sections)");
            goto done;
        }
        ev.m = r->m;
    }
    if (o.refit && cc->cal.params[0]) {
        calfit_case *fc = fit_case(cc, 0, 1);
        calfit *bf = NULL;
        if (!fc) {
            st = td_fail(err, TD_ERR_NOMEM, "out of memory");
            goto done;
        }
        const calfit_options fo = {.jobs = o.jobs, .interrupt = o.interrupt};
        if (o.progress)
            o.progress(o.progress_ctx, "refitting the base", 0, 1);
        st = calfit_create(fc, origins, m, &fo, &bf, err);
        if (!st)
            st = calfit_run(bf, NULL, err);
        free(fc);
        if (!st) {
            const calib_result *br = calfit_result(bf);
            r->nbase = (int)calfit_count(bf);
            for (int j = 0; j < r->nbase; j++) {
                snprintf(r->base_key[j], CALIB_NAME_MAX, "%s", calfit_param(bf, (size_t)j)->name);
                r->base_x[j] = br->x[j];
                set_text(ev.base[j], SET_MAX, r->base_key[j], br->x[j]);
            }
            ev.nbase = r->nbase;
            r->evaluations += br->evaluations + br->jacobian_evaluations;
        }
        calfit_free(bf);
        if (st)
            goto done;
    }
    r0 = malloc(r->m * sizeof *r0);
    if (!r0) {
        st = td_fail(err, TD_ERR_NOMEM, "out of memory");
        goto done;
    }
    st = cmp_memo_create(cm, NULL, 0, &ev.base_memo, err);
    if (!st)
        st = evaluate_memo(&ev, NULL, 0, o.jobs, ev.base_memo, r0, &r->chi2_base, &r->before, err);
    if (st)
        goto done;
    cmp_memo_accept(ev.base_memo);
    r->dof_base = (int)r->m - r->nbase;
    r->noise_like_base = r->chi2_base / r->dof_base <= noise_limit(r->dof_base);
    /* candidates */
    if (o.candidates & DIAG_CAND_EFFECTS) {
        effect_list l;
        effect_model_list(&l);
        const int ncyl = cc->mc.sc.c.model.engine.n_cyl;
        add_effects(&l, DIAG_EFFECT, ncyl, &o, r);
        fxlib_measurement_list(&l);
        add_effects(&l, DIAG_MEAS_EFFECT, ncyl, &o, r);
    }
    if (o.candidates & DIAG_CAND_PARAMS) {
        add_params(cc, &o, r);
        add_meas_params(cc, &o, r);
    }
    if (r->ncand == 0) {
        st = td_fail(err, TD_ERR_INPUT, "no candidate left to test (--effects, --exclude and "
                     "--candidates left none)");
        goto done;
    }
    /* screening: one column per candidate parameter and per base parameter */
    const double ts = now_s();
    for (int c = 0; c < r->ncand; c++)
        for (int j = 0; j < r->cand[c].np; j++)
            ncol += 1 + r->cand[c].one_sided[j];
    ncol += r->nbase;
    cols = calloc((size_t)ncol, sizeof *cols);
    double *Jall = cols ? calloc((size_t)ncol * r->m, sizeof *Jall) : NULL;
    if (!Jall) {
        free(cols);
        cols = NULL;
        st = td_fail(err, TD_ERR_NOMEM, "out of memory");
        goto done;
    }
    {
        int k = 0;
        for (int c = 0; c < r->ncand; c++) {
            diag_candidate *d = &r->cand[c];
            /* the derivative's columns, then a secant for each one-sided parameter */
            for (int pass = 0; pass < 2; pass++)
                for (int j = 0; j < d->np; j++) {
                    if (pass == 1 && !d->one_sided[j])
                        continue;
                    column *cl = &cols[k];
                    cl->cand = c;
                    cl->par = j;
                    cl->J = Jall + (size_t)k * r->m;
                    double h = (pass ? SECANT_STEP : SCREEN_STEP) * (d->upper[j] - d->lower[j]);
                    if (d->off[j] + h > d->upper[j])
                        h = -h;
                    cl->h = h;
                    for (int i = 0; i < d->nset; i++)
                        snprintf(cl->set[cl->nset++], SET_MAX, "%s", d->set[i]);
                    set_text(cl->set[cl->nset++], SET_MAX, d->key[j], d->off[j] + h);
                    k++;
                }
        }
        for (int j = 0; j < r->nbase; j++, k++) {
            column *cl = &cols[k];
            cl->cand = -1;
            cl->par = j;
            cl->J = Jall + (size_t)k * r->m;
            const double v = r->base_x[j];
            double h = SCREEN_STEP * (fabs(v) > 0 ? fabs(v) : 1);
            cl->h = h;
            /* the base value itself is replaced: the later set wins */
            set_text(cl->set[cl->nset++], SET_MAX, r->base_key[j], v + h);
        }
        pool P = {.ev = &ev, .r0 = r0, .col = cols, .ncol = ncol, .o = &o};
        pthread_mutex_init(&P.mu, NULL);
        int nt = o.jobs > 0 ? o.jobs : 2;
        if (nt > 64)
            nt = 64;
        if (nt > ncol)
            nt = ncol;
        pthread_t th[64];
        int started = 0;
        for (int i = 1; i < nt; i++)
            if (pthread_create(&th[started], NULL, worker, &P) == 0)
                started++;
        worker(&P);
        for (int i = 0; i < started; i++)
            pthread_join(th[i], NULL);
        pthread_mutex_destroy(&P.mu);
        r->evaluations += ncol;
        if (o.interrupt && *o.interrupt) {
            st = td_fail(err, TD_ERR_INTERRUPTED, "interrupted");
            goto done;
        }
        /* project the base columns out of r0 and of every candidate column */
        double *Q = malloc(((size_t)r->nbase + 1) * r->m * sizeof *Q);
        double *rp = malloc(r->m * sizeof *rp);
        if (!Q || !rp) {
            free(Q);
            free(rp);
            st = td_fail(err, TD_ERR_NOMEM, "out of memory");
            goto done;
        }
        int nb = 0;
        for (int j = 0; j < r->nbase; j++) {
            const column *cl = &cols[ncol - r->nbase + j];
            if (cl->ok)
                memcpy(Q + (size_t)nb++ * r->m, cl->J, r->m * sizeof *Q);
        }
        nb = orthonormalise(Q, nb, r->m);
        memcpy(rp, r0, r->m * sizeof *rp);
        project_out(Q, nb, rp, r->m);
        k = 0;
        for (int c = 0; c < r->ncand; c++) {
            diag_candidate *d = &r->cand[c];
            const double *J[DIAG_MAX_P], *Js[DIAG_MAX_P];
            int dir[DIAG_MAX_P], ok = 1;
            for (int j = 0; j < d->np; j++, k++) {
                ok = ok && cols[k].ok;
                if (cols[k].ok)
                    project_out(Q, nb, cols[k].J, r->m);
                J[j] = Js[j] = cols[k].J;
                dir[j] = d->one_sided[j] ? (d->off[j] <= d->lower[j] ? 1 : -1) : 0;
            }
            for (int j = 0; j < d->np; j++)
                if (d->one_sided[j]) {
                    ok = ok && cols[k].ok;
                    if (cols[k].ok)
                        project_out(Q, nb, cols[k].J, r->m);
                    Js[j] = cols[k++].J;
                }
            if (!ok) {
                d->verdict = DIAG_NOT_APPLICABLE;
                snprintf(d->improved, sizeof d->improved, "does not apply here: %.900s",
                         cols[k - 1].ok ? "a parameter's run failed" : cols[k - 1].msg);
                d->score = 0;
                continue;
            }
            /* the larger of the derivative's and the secant's: an effect with a threshold (a
             * dead zone at its off value) has no derivative there */
            d->score = fmax(score_of(J, dir, d->np, rp, r->m), score_of(Js, dir, d->np, rp, r->m));
            r->screened++;
        }
        free(Q);
        free(rp);
    }
    free(Jall);
    r->time_screen = now_s() - ts;
    /* fits of the top candidates by score */
    const double tf = now_s();
    qsort(r->cand, (size_t)r->ncand, sizeof *r->cand, by_score);
    for (int c = 0; c < r->ncand && c < o.top; c++) {
        diag_candidate *d = &r->cand[c];
        if (d->verdict == DIAG_NOT_APPLICABLE)
            break;
        if (o.progress)
            o.progress(o.progress_ctx, d->name, c + 1, o.top);
        td_error fe;
        if (fit_candidate(cc, origins, m, &o, r, d, &fe) != TD_OK) {
            if (o.interrupt && *o.interrupt) {
                *err = fe;
                st = TD_ERR_INTERRUPTED;
                goto done;
            }
            d->verdict = DIAG_NOT_APPLICABLE;
            snprintf(d->improved, sizeof d->improved, "its fit failed: %.900s", fe.msg);
        }
    }
    /* The test's two chi^2 from runs that start alike.  A fit's own chi^2 comes from its chain
     * of warm starts (each run from the best point's state so far): the steady state found
     * depends on the start by the search's tolerance, and the lowest of a fit's evaluations is
     * biased low by that noise (the optimiser keeps the luckiest).  So every fitted point is
     * run again with each job started from the base point's state, and so is the null model
     * at each fit's base values (the candidate at off): the base fit's budget may have stopped
     * short of its optimum, and a candidate's fit, moving the base parameters too, would
     * otherwise be credited with the rest.  The lowest of these and the base's chi^2 is the
     * null's (an upper bound on its minimum: the test stays conservative). */
    r->chi2_null = r->chi2_base;
    for (int c = 0; c < r->ncand; c++) {
        diag_candidate *d = &r->cand[c];
        if (!d->fitted)
            continue;
        double x2;
        td_error fe;
        if (fresh_fitted(&ev, d, o.jobs, &x2, c < 3 ? &d->after : NULL, &fe) == TD_OK) {
            d->chi2_after = x2;
            d->have_after = c < 3; /* the comparison after, for the top three by score */
        }
        r->evaluations++;
        if (r->nbase == 0)
            continue;
        /* the null at its base values: the base's sets of its fitted point */
        char sb[CALIB_MAX_PARAMS][SET_MAX];
        const char *sl[CALIB_MAX_PARAMS];
        const calib_result *cr = calfit_result(d->fit);
        size_t ns = 0;
        for (size_t j = (size_t)d->np; j < calfit_count(d->fit) && ns < CALIB_MAX_PARAMS; j++) {
            set_text(sb[ns], SET_MAX, calfit_param(d->fit, j)->name, cr->x[j]);
            sl[ns] = sb[ns];
            ns++;
        }
        if (fresh_chi2(&ev, sl, ns, o.jobs, &x2, NULL, &fe) == TD_OK &&
            x2 < r->chi2_null)
            r->chi2_null = x2;
        r->evaluations++;
    }
    r->time_fits = now_s() - tf;
    /* the statistics */
    {
        int best = -1;
        for (int c = 0; c < r->ncand; c++) {
            diag_candidate *d = &r->cand[c];
            d->p_raw = d->p_value = d->delta_aic = d->delta_bic = d->explained_pct = NAN;
            if (!d->fitted) {
                d->chi2_after = NAN;
                if (d->verdict != DIAG_NOT_APPLICABLE) {
                    d->verdict = DIAG_SCREENED;
                    snprintf(d->improved, sizeof d->improved, "screened only: linearised "
                             "chi2 drop %.4g", d->score);
                }
                continue;
            }
            d->delta_chi2 = fmax(0, r->chi2_null - d->chi2_after);
            d->delta_aic = 2 * d->np - d->delta_chi2;
            d->delta_bic = d->np * log((double)r->m) - d->delta_chi2;
            const double excess = r->chi2_null - r->dof_base;
            d->explained_pct = excess > 0 ? fmin(100, fmax(0, 100 * d->delta_chi2 / excess)) : 0;
            if (best < 0 || d->chi2_after < r->cand[best].chi2_after)
                best = c;
        }
        double s2 = 1;
        if (best >= 0) {
            const diag_candidate *b = &r->cand[best];
            r->noise_limit = noise_limit(b->dof);
            r->noise_like_best = b->chi2_after / b->dof <= r->noise_limit;
            if (!r->noise_like_best)
                s2 = b->chi2_after / b->dof;
        }
        for (int c = 0; c < r->ncand; c++) {
            diag_candidate *d = &r->cand[c];
            if (!d->fitted)
                continue;
            int q = 0;
            for (int j = 0; j < d->np; j++)
                q += d->one_sided[j];
            d->p_raw = diag_lr_pvalue(d->delta_chi2 / s2, d->np, q);
            d->p_value = fmin(1, d->p_raw * (r->screened > 0 ? r->screened : 1));
            const int adequate = d->chi2_after / d->dof <= noise_limit(d->dof);
            d->verdict = d->p_value < r->level ? (adequate ? DIAG_SIGNIFICANT : DIAG_PARTIAL)
                                               : DIAG_NOT_SIGNIFICANT;
        }
    }
    qsort(r->cand, (size_t)r->ncand, sizeof *r->cand, by_rank);
    /* where the top three (by rank now) improved: their comparisons after, from the fresh runs
     * (a fitted candidate ranked in the top three was among the top three by score: only those
     * are fitted unless --top asks for more, and then its comparison is run here) */
    for (int c = 0; c < r->ncand && c < 3; c++) {
        diag_candidate *d = &r->cand[c];
        if (!d->fitted)
            break;
        if (!d->have_after) {
            double x2;
            td_error fe;
            d->have_after = fresh_fitted(&ev, d, o.jobs, &x2, &d->after, &fe) == TD_OK;
        }
        if (d->have_after)
            improved_where(&r->before, &d->after, d->improved, sizeof d->improved);
    }
    /* the comparisons of candidates no longer in the top three are not written: free them */
    for (int c = 3; c < r->ncand; c++)
        if (r->cand[c].have_after) {
            cmp_result_free(&r->cand[c].after);
            r->cand[c].have_after = 0;
        }
    /* verdict */
    {
        const diag_candidate *a = r->ncand > 0 ? &r->cand[0] : NULL;
        const diag_candidate *b = r->ncand > 1 ? &r->cand[1] : NULL;
        const int sa = a && a->verdict == DIAG_SIGNIFICANT;
        const int sb = b && b->verdict == DIAG_SIGNIFICANT;
        char corr[160];
        snprintf(corr, sizeof corr, "level %g, Bonferroni over %d candidates", r->level,
                 r->screened);
        if (sa && sb && fabs(a->delta_aic - b->delta_aic) < 2) {
            r->indistinct = 1;
            snprintf(r->verdict, sizeof r->verdict, "%s and %s are both significant (%s) and not "
                     "distinguishable with this data: their Delta AIC differ by %.2f (< 2)",
                     a->name, b->name, corr, fabs(a->delta_aic - b->delta_aic));
            char tried[512], run[512];
            if (probes(&ev, cc, &o, a, b, r->separate, sizeof r->separate, tried, sizeof tried,
                       run, sizeof run) < PROBE_SIGMA) {
                if (tried[0])
                    snprintf(r->separate, sizeof r->separate, "none of the probes that move "
                             "these measurements (%s) separates %s from %s by %g sigma or "
                             "more: to them they are the same", tried, a->name, b->name,
                             PROBE_SIGMA);
                else
                    snprintf(r->separate, sizeof r->separate, "no probe moves these "
                             "measurements (tried: %s; the rows set their own operating point): "
                             "a measurement of another kind would have to tell %s from %s",
                             run[0] ? run : "none", a->name, b->name);
            }
        } else if (sa) {
            int w = snprintf(r->verdict, sizeof r->verdict, "%s: significant (p = %.3g, %s), "
                             "chi2/dof %.4g -> %.4g, explains %.0f %% of the excess over the "
                             "noise", a->name, a->p_value, corr, r->chi2_base / r->dof_base,
                             a->chi2_after / a->dof, a->explained_pct);
            if (sb && w > 0 && (size_t)w < sizeof r->verdict)
                snprintf(r->verdict + w, sizeof r->verdict - (size_t)w, "; %s is significant "
                         "too but its Delta AIC is worse by %.3g (>= 2: the data prefer %s)",
                         b->name, b->delta_aic - a->delta_aic, a->name);
        } else if (r->noise_like_base) {
            snprintf(r->verdict, sizeof r->verdict, "no candidate is significant (%s): the "
                     "residual is noise-like (chi2/dof %.4g)", corr,
                     r->chi2_base / r->dof_base);
        } else {
            snprintf(r->verdict, sizeof r->verdict, "no candidate explains the error (%s): the "
                     "residuals are not noise-like even with the best, %s (chi2/dof %.4g -> "
                     "%.4g, noise-like below %.4g): something the library lacks",
                     corr, a && a->fitted ? a->name : "-", r->chi2_base / r->dof_base,
                     a && a->fitted ? a->chi2_after / a->dof : NAN, r->noise_limit);
        }
        if (!r->noise_like_base)
            signature(cm, &r->before, r->signature, sizeof r->signature);
    }
done:
    free(cols);
    free(r0);
    cmp_memo_free(ev.base_memo);
    cmp_free(cm);
    free(sel);
    r->time_total = now_s() - t0;
    return st;
}

void diag_result_free(diag_result *r)
{
    if (!r)
        return;
    for (int c = 0; r->cand && c < r->ncand; c++) {
        calfit_free(r->cand[c].fit);
        if (r->cand[c].have_after)
            cmp_result_free(&r->cand[c].after);
    }
    free(r->cand);
    cmp_result_free(&r->before);
    memset(r, 0, sizeof *r);
}

/* ---------------------------------------------------------------- files */

static void csv_text(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        if (*s == '"')
            fputc('"', f);
        fputc(*s, f);
    }
    fputc('"', f);
}

static void csv_num(FILE *f, double v)
{
    if (isnan(v))
        fprintf(f, ",");
    else
        fprintf(f, ",%.6g", v);
}

static int improves(const diag_candidate *d)
{
    return d->fitted && d->delta_chi2 > 0;
}

/* The overlays: for each measurement, the model before and with each of the top three fitted
 * candidates in one figure (overlay_NAME.png), from the comparisons' residuals_NAME.csv in
 * before/ and with_NAME/: a trace's pressure against the angle over the measured one, and below
 * it (every kind) the residuals in sigma units, (model - measured) / sigma, value by value. */
static td_status draw_overlays(const diag_result *r, const char *dir, char (*png)[160],
                               int *npng, td_error *err)
{
    static const char *const colour[3] = {"#d62728", "#2ca02c", "#ff7f0e"};
    text_buf b = {0};
    const char *pngs[MEAS_MAX + 1];
    char qt[600], qa[400], qb[400];
    *npng = 0;
    text_printf(&b, "# tdsim diagnose: before and after in one figure per measurement; rerun "
                    "with  gnuplot overlays.gp\nset datafile separator ','\nset grid lc rgb "
                    "'#c4c4c4'\nset key outside right top\nset terminal pngcairo size 1600,1000 "
                    "font 'Sans,12' noenhanced\n");
    for (int i = 0; i < r->before.nmeas && *npng < MEAS_MAX; i++) {
        const char *name = r->before.m[i].name;
        const int trace = r->before.m[i].kind == MEAS_TRACE;
        char t[300], f[300];
        snprintf(png[*npng], 160, "overlay_%s.png", name);
        pngs[*npng] = png[*npng];
        snprintf(t, sizeof t, "%s: measured, the model before and with the top candidates", name);
        text_printf(&b, "\nset output %s\nset multiplot layout %d,1 title %s\n",
                    plot_quote(png[*npng], qa, sizeof qa), trace ? 2 : 1,
                    plot_quote(t, qt, sizeof qt));
        snprintf(f, sizeof f, "before/residuals_%s.csv", name);
        plot_quote(f, qb, sizeof qb);
        if (trace) {
            text_printf(&b, "set xlabel 'crank angle (deg)'\nset ylabel 'cylinder pressure "
                            "(bar)'\nset xrange [-150:150]\nplot %s u 'x':'measured' w p pt 7 ps 0.6 lc rgb '#1f77b4' "
                            "t 'measured', '' u 'x':'model' smooth unique w l lw 2 lc rgb '#555555' t 'before'",
                        qb);
            for (int c = 0; c < r->ncand && c < 3; c++) {
                if (!r->cand[c].have_after)
                    continue;
                snprintf(f, sizeof f, "with_%s/residuals_%s.csv", r->cand[c].name, name);
                snprintf(t, sizeof t, "with %s", r->cand[c].name);
                text_printf(&b, ", %s u 'x':'model' smooth unique w l lw 1.5 lc rgb '%s' t %s",
                            plot_quote(f, qa, sizeof qa), colour[c], plot_quote(t, qt, sizeof qt));
            }
            text_printf(&b, "\n");
        }
        /* a trace's residuals against the angle, the others value by value */
        const char *x = trace ? "'x'" : "($0)";
        text_printf(&b, "set xlabel %s\nset ylabel '(model - measured) / sigma'\nplot %s u "
                        "%s:(column('residual')/column('sigma')) w p pt 7 ps 0.4 lc rgb "
                        "'#555555' t 'before'",
                    trace ? "'crank angle (deg)'" : "'value (the order of residuals_NAME.csv)'",
                    qb, x);
        for (int c = 0; c < r->ncand && c < 3; c++) {
            if (!r->cand[c].have_after)
                continue;
            snprintf(f, sizeof f, "with_%s/residuals_%s.csv", r->cand[c].name, name);
            snprintf(t, sizeof t, "with %s", r->cand[c].name);
            text_printf(&b, ", %s u %s:(column('residual')/column('sigma')) w p pt 7 ps 0.4 "
                            "lc rgb '%s' t %s",
                        plot_quote(f, qa, sizeof qa), x, colour[c], plot_quote(t, qt, sizeof qt));
        }
        text_printf(&b, "\nunset multiplot\nset autoscale x\n");
        (*npng)++;
    }
    pngs[*npng] = NULL;
    if (b.oom) {
        text_buf_free(&b);
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    }
    const td_status st = plot_script(dir, "overlays.gp", b.s, pngs, err);
    text_buf_free(&b);
    return st;
}

td_status diag_write(const diag_result *r, const char *dir, const char *case_path,
                     const char *title, int plots, td_error *err)
{
    td_status st = report_mkdir(dir, err);
    if (st)
        return st;
    char path[1400];
    /* every file through its temporary one: an interrupted run leaves no half-written file */
    csv_writer w;
    st = csv_writer_open_in(&w, dir, "diagnosis.csv", err);
    if (st)
        return st;
    FILE *f = w.f;
    fprintf(f, "rank,candidate,kind,params,chi2_before,chi2_after,delta_aic,p_value,"
               "explained_pct,improved_where,verdict,delta_chi2,delta_bic,p_raw,"
               "screen_delta_chi2,fitted_values\n");
    for (int c = 0; c < r->ncand; c++) {
        const diag_candidate *d = &r->cand[c];
        char keys[DIAG_MAX_P * DIAG_NAME + 8] = "", vals[DIAG_MAX_P * 40 + 8] = "";
        for (int j = 0; j < d->np; j++) {
            strcat(keys, j ? " " : "");
            strcat(keys, d->key[j]);
            if (d->fitted) {
                char v[40];
                snprintf(v, sizeof v, "%s%.6g", j ? " " : "", d->x[j]);
                strcat(vals, v);
            }
        }
        fprintf(f, "%d,%s,%s,", c + 1, d->name, diag_kind_name(d->kind));
        csv_text(f, keys);
        csv_num(f, r->chi2_null);
        csv_num(f, d->chi2_after);
        csv_num(f, d->delta_aic);
        csv_num(f, d->p_value);
        csv_num(f, d->explained_pct);
        fputc(',', f);
        csv_text(f, d->improved);
        fprintf(f, ",%s", diag_verdict_name(d->verdict));
        csv_num(f, d->fitted ? d->delta_chi2 : NAN);
        csv_num(f, d->delta_bic);
        csv_num(f, d->p_raw);
        csv_num(f, d->score);
        fputc(',', f);
        csv_text(f, vals);
        fputc('\n', f);
    }
    st = csv_writer_commit(&w, err);
    if (st)
        return st;
    /* with_<candidate>.ini */
    for (int c = 0; c < r->ncand; c++) {
        const diag_candidate *d = &r->cand[c];
        if (!improves(d))
            continue;
        snprintf(path, sizeof path, "%s/with_%s.ini", dir, d->name);
        char comment[256];
        snprintf(comment, sizeof comment, "diagnosis: %s switched on and fitted (chi2 %.6g -> "
                 "%.6g)", d->name, r->chi2_base, d->chi2_after);
        const char *sets[DIAG_MAX_SET];
        for (int j = 0; j < d->nset; j++)
            sets[j] = d->set[j];
        st = calout_write_case(path, case_path, sets, (size_t)d->nset, d->fit,
                               calfit_result(d->fit)->x, comment, err);
        if (st)
            return st;
    }
    /* comparisons: before and the top three after */
    char sub[1400], t[400];
    cmpout_outcome oc;
    snprintf(sub, sizeof sub, "%s/before", dir);
    snprintf(t, sizeof t, "%s (before the diagnosis)", title);
    const cmp *cm = NULL;
    for (int c = 0; c < r->ncand && !cm; c++)
        if (r->cand[c].fit)
            cm = calfit_comparison(r->cand[c].fit);
    if (cm) {
        cmpout_options oo = {.dir = sub, .plots = plots, .title = t};
        memset(&oc, 0, sizeof oc);
        st = cmpout_write(cm, &r->before, &oo, &oc, err);
        for (int c = 0; !st && c < r->ncand && c < 3; c++) {
            const diag_candidate *d = &r->cand[c];
            if (!d->have_after)
                continue;
            snprintf(sub, sizeof sub, "%s/with_%s", dir, d->name);
            snprintf(t, sizeof t, "%s with %s", title, d->name);
            oo.dir = sub;
            st = cmpout_write(calfit_comparison(d->fit), &d->after, &oo, &oc, err);
        }
        if (st)
            return st;
    }
    /* the overlays (a figure that fails is said on the page; the files stand) */
    char png[MEAS_MAX][160], plot_error[TD_ERROR_MSG_MAX] = "";
    int npng = 0;
    if (plots && cm) {
        td_error pe;
        td_error_clear(&pe);
        if (draw_overlays(r, dir, png, &npng, &pe) != TD_OK) {
            snprintf(plot_error, sizeof plot_error, "%s", pe.msg);
            npng = 0;
        }
    }
    /* report.html: self-contained (the overlays embedded), its text escaped */
    text_buf h = {0};
    html_head(&h, "diagnose", title);
    text_printf(&h, "<h1>diagnosis: ");
    html_esc(&h, title);
    text_printf(&h, "</h1>\n<p>");
    html_esc(&h, r->verdict);
    text_printf(&h, "</p>\n");
    if (r->separate[0]) {
        text_printf(&h, "<p>");
        html_esc(&h, r->separate);
        text_printf(&h, "</p>\n");
    }
    if (r->signature[0]) {
        text_printf(&h, "<p>residual signature: ");
        html_esc(&h, r->signature);
        text_printf(&h, "</p>\n");
    }
    text_printf(&h, "<table><tr><th>rank</th><th>candidate</th><th>kind</th><th>&chi;&sup2; "
                    "after</th><th>&Delta;AIC</th><th>p</th><th>verdict</th><th>improved "
                    "where</th></tr>\n");
    for (int c = 0; c < r->ncand; c++) {
        const diag_candidate *d = &r->cand[c];
        text_printf(&h, "<tr><td>%d</td><td>", c + 1);
        html_esc(&h, d->name);
        text_printf(&h, "</td><td>%s</td>", diag_kind_name(d->kind));
        const double v[3] = {d->chi2_after, d->delta_aic, d->p_value};
        for (int k = 0; k < 3; k++) /* a candidate not fitted has none of them */
            if (isnan(v[k]))
                text_printf(&h, "<td></td>");
            else
                text_printf(&h, "<td class=\"n\">%.*g</td>", k == 0 ? 6 : k == 1 ? 4 : 3, v[k]);
        text_printf(&h, "<td>%s</td><td>", diag_verdict_name(d->verdict));
        html_esc(&h, d->improved);
        text_printf(&h, "</td></tr>\n");
    }
    text_printf(&h, "</table>\n<h2>before and after</h2>\n<p>Each figure: the measurement, the "
                    "model before the diagnosis (grey) and with each of the top candidates "
                    "switched on and fitted (colours); below, the residuals in sigma units. "
                    "<span id=\"images\"></span> Each comparison's own page: before/report.html"
                    );
    for (int c = 0; c < r->ncand && c < 3; c++)
        if (r->cand[c].have_after) {
            text_printf(&h, ", with_");
            html_esc(&h, r->cand[c].name);
            text_printf(&h, "/report.html");
        }
    text_printf(&h, ".</p>\n");
    for (int i = 0; i < npng; i++) {
        char alt[300];
        snprintf(alt, sizeof alt, "%s: before and after", r->before.m[i].name);
        text_printf(&h, "<h3>");
        html_esc(&h, r->before.m[i].name);
        text_printf(&h, "</h3>\n");
        html_image(&h, dir, png[i], alt);
    }
    if (plot_error[0]) {
        text_printf(&h, "<p class=\"note\">The figures could not be drawn: ");
        html_esc(&h, plot_error);
        text_printf(&h, "</p>\n");
    } else if (!plots) {
        text_printf(&h, "<p class=\"note\">No figures: plots were not asked for "
                        "(--no-plots).</p>\n");
    }
    text_printf(&h, "<p class=\"note\">Written by tdsim diagnose. The numbers are in "
                    "diagnosis.csv beside this page.</p>\n</body></html>\n");
    if (h.oom) {
        text_buf_free(&h);
        return td_fail(err, TD_ERR_NOMEM, "out of memory writing the report page");
    }
    char page[1400];
    st = text_join_path(page, sizeof page, dir, "report.html", err);
    if (!st)
        st = csv_write_text_atomic(page, h.s, err);
    text_buf_free(&h);
    return st;
}
