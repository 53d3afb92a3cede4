/* cmp_: runs, alignment, windows, metrics, chi^2, features and the "where it fails" ranking
 * (see include/tdsim/cmp.h).
 * Invariant: every measured value that is compared appears exactly once in the residual vector,
 * in exactly one disjoint entry; chi^2 is the sum over the residuals that have a sigma; shares
 * of the disjoint entries add up to 100 %.  The model never sees a measurement-side override,
 * the processing never a model one. */
#include "tdsim/cmp.h"
#include "tdsim/cfg.h"
#include "tdsim/fxlib.h"
#include "tdsim/text.h"
#include "tdsim/units.h"

#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define MAX_JOB_SETS 64        /* text overrides of one run */
#define SET_LEN 320            /* one generated override */
#define NOSIGMA_SCALE 0.01     /* a residual without sigma counts as sigma = 1 % of its scale */
#define TORQUE_TOL_REL 0.01    /* a points row is reached within 1 % of its torque ... */
#define TORQUE_TOL_ABS 2.0     /* ... or 2 N m */
#define SPEED_TOL_REL 0.005    /* and 0.5 % of its speed */
#define MAX_THREADS 64

struct cmp {
    const model *m;
    const struct cfg *origins;
    int n;
    meas_params p[MEAS_MAX];
    meas_data d[MEAS_MAX];
    effect_store mfx;        /* the measurement effects' switches and parameters */
};

int cmp_count(const cmp *c)
{
    return c->n;
}

const meas_data *cmp_data(const cmp *c, int i)
{
    return &c->d[i];
}

const meas_params *cmp_params(const cmp *c, int i)
{
    return &c->p[i];
}

/* The measurement named name, or -1. */
static int find_meas(const cmp *c, const char *name)
{
    for (int i = 0; i < c->n; i++)
        if (strcmp(c->p[i].name, name) == 0)
            return i;
    return -1;
}

/* tdc_from must name another trace measurement that takes no shift from a third one. */
static td_status check_tdc_from(const cmp *c, int i, td_error *err)
{
    const meas_params *p = &c->p[i];
    if (!p->tdc_from[0])
        return TD_OK;
    const int k = find_meas(c, p->tdc_from);
    const char *why = NULL;
    if (p->kind != MEAS_TRACE)
        why = "only a trace takes a TDC shift";
    else if (k < 0)
        why = "no such measurement in the case";
    else if (k == i)
        why = "a trace cannot take its shift from itself";
    else if (c->p[k].kind != MEAS_TRACE)
        why = "not a trace";
    else if (c->p[k].tdc_from[0])
        why = "that trace takes its own shift from another (one step only)";
    if (!why)
        return TD_OK;
    char section[PARAM_NAME_MAX + 16];
    snprintf(section, sizeof section, "measurement.%s", p->name);
    param_origin o = {.file = "", .line = 0};
    if (c->origins)
        cfg_origin(c->origins, section, "tdc_from", -1, &o);
    return td_fail(err, TD_ERR_INPUT, "%s:%d: %s.tdc_from: '%.64s': %s", o.file[0] ? o.file : "?",
                   o.line, section, p->tdc_from, why);
}

td_status cmp_create(const meas_case *mc, const struct cfg *origins, const model *m, cmp **out,
                     td_error *err)
{
    *out = NULL;
    cmp *c = calloc(1, sizeof *c);
    if (!c)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    c->m = m;
    c->origins = origins;
    c->n = meas_count(mc);
    memcpy(c->p, mc->meas, sizeof c->p);
    c->mfx = mc->mfx;
    td_status st = TD_OK;
    for (int i = 0; i < c->n && !st; i++)
        st = meas_read(&c->p[i], model_case(m), origins, &c->d[i], err);
    for (int i = 0; i < c->n && !st; i++)
        st = check_tdc_from(c, i, err);
    if (st) {
        cmp_free(c);
        return st;
    }
    *out = c;
    return TD_OK;
}

void cmp_free(cmp *c)
{
    if (!c)
        return;
    for (int i = 0; i < c->n; i++)
        meas_free(&c->d[i]);
    free(c);
}

/* ---------------------------------------------------------------- measurement-side overrides */

/* Keys that decide how a file is read: fixed once the comparison exists. */
int cmp_is_reader_key(const char *key)
{
    static const char *const keys[] = {"file", "kind", "angle_column", "pressure_unit",
                                       "pressure_reference", "ambient_pressure_bar", "cylinder",
                                       "angle_origin_deg", "cycles", "inputs", "label_column",
                                       "align", "set", "description"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
        if (strcmp(key, keys[i]) == 0)
            return 1;
    return 0;
}

/* Apply one measurement-side override (text or number) to the parameter copies p. */
static td_status apply_meas_override(meas_params *p, const char *name, const char *text,
                                     double value, td_error *err)
{
    const param_binding fam = {&meas_param_section, 0};
    param_binding eb;
    int cyl = -1;
    char entry[PARAM_NAME_MAX];
    const param_desc *d = param_resolve(p, &fam, 1, name, &eb, &cyl, entry, sizeof entry);
    if (!d)
        return td_fail(err, TD_ERR_INPUT, "override %s: no such measurement key (a "
                       "[measurement.NAME] of the case and a key of tdsim params measurement)",
                       name);
    if (cmp_is_reader_key(d->key))
        return td_fail(err, TD_ERR_INPUT, "override %s: %s decides how the file is read; set it "
                       "in the case", name, d->key);
    td_status st;
    if (d->type == PARAM_REAL_MAP)
        st = text ? param_set_entry_text(p, &eb, d, entry, text, NULL, err)
                  : param_set_entry_user(p, &eb, d, entry, value, err);
    else
        st = text ? param_set_text(p, &eb, d, cyl, text, NULL, err)
                  : param_set_user(p, &eb, d, cyl, value, err);
    if (st)
        td_error_prefix(err, "override %s: ", name);
    return st;
}

/* A measurement-side key: of a measurement, or of a measurement effect (fxlib.h). */
static int is_meas_key(const char *name)
{
    return strncmp(name, "measurement.", 12) == 0 || fxlib_is_measurement_key(name);
}

/* One measurement-side override: to the measurements' or the measurement effects' copies. */
static td_status apply_meas_side(meas_params *p, effect_store *fx, const char *name,
                                 const char *text, double value, td_error *err)
{
    if (strncmp(name, "measurement.", 12) != 0)
        return fxlib_apply(fx, name, text, value, err);
    return apply_meas_override(p, name, text, value, err);
}

/* The measurement-side overrides of o applied to copies of the case's measurement parameters
 * and measurement effects. */
static td_status meas_overrides(const cmp *c, const cmp_options *o, meas_params *p,
                                effect_store *fx, td_error *err)
{
    memcpy(p, c->p, sizeof c->p);
    *fx = c->mfx;
    for (size_t i = 0; i < o->nsets; i++) {
        if (!is_meas_key(o->sets[i]))
            continue;
        const char *eq = strchr(o->sets[i], '=');
        char name[256];
        if (!eq || (size_t)(eq - o->sets[i]) >= sizeof name)
            return td_fail(err, TD_ERR_INPUT, "override '%s': expected section.key=value",
                           o->sets[i]);
        snprintf(name, sizeof name, "%.*s", (int)(eq - o->sets[i]), o->sets[i]);
        char *t = name + strlen(name);
        while (t > name && (t[-1] == ' ' || t[-1] == '\t'))
            *--t = '\0';
        td_status st = apply_meas_side(p, fx, name, eq + 1, 0, err);
        if (st)
            return st;
    }
    for (size_t i = 0; i < o->nvalues; i++) {
        if (!is_meas_key(o->values[i].key))
            continue;
        td_status st = apply_meas_side(p, fx, o->values[i].key, NULL, o->values[i].value, err);
        if (st)
            return st;
    }
    return TD_OK;
}

/* ---------------------------------------------------------------- runs */

/* One crank-angle sample of the traced cylinder. */
typedef struct tsample {
    double theta;            /* local angle, rad, in [-2 pi, 2 pi) */
    double p, V, T, m, mb;   /* main chamber */
} tsample;

enum { JOB_TRACE = 0, JOB_CYCLES = 1, JOB_POINT = 2 };

typedef struct job {
    int kind, meas;
    size_t row;
    char sets[MAX_JOB_SETS][SET_LEN];
    int nsets;
    /* results */
    td_status st;
    td_error err;
    sim_result res;
    double time;
    /* trace observer */
    int cyl;                 /* 0-based */
    int row_traced;          /* the row whose samples are being taken */
    tsample *smp;            /* its samples */
    size_t ns, caps;
    int row_prev;            /* the row before (the run may stop just after a row closed) */
    tsample *prev;
    size_t nprev, capprev;
    int have_engine;
    kin_geom g;
    double V_offset, ivc, evo;
    thermo_db db;
    record_cycle last;       /* the last completed row */
    int have_last;
    /* with a memo */
    int borrowed;            /* its results belong to the memo (free_jobs leaves them) */
    int how;                 /* job_how */
    int nruns;               /* model runs made for it */
    int nbasis;              /* of them, for the friction shortcut's F_k */
} job;

enum job_how { JOB_RAN = 0, JOB_REUSED = 1, JOB_SHORTCUT = 2 };

/* Append a text override to a job; returns 0, or -1 if there is no room. */
static int job_set(job *j, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int job_set(job *j, const char *fmt, ...)
{
    if (j->nsets >= MAX_JOB_SETS)
        return -1;
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(j->sets[j->nsets], SET_LEN, fmt, ap);
    va_end(ap);
    if (n < 0 || n >= SET_LEN)
        return -1;
    j->nsets++;
    return 0;
}

static td_status trace_sample(void *ctx, const record_sample *s, td_error *err)
{
    job *j = ctx;
    const engine_model *m = s->m;
    const int k = j->cyl;
    if (s->cycle != j->row_traced) { /* a later (tentative) row: keep it and the one before */
        tsample *t = j->prev;
        const size_t c = j->capprev;
        j->prev = j->smp;
        j->capprev = j->caps;
        j->nprev = j->ns;
        j->row_prev = j->row_traced;
        j->smp = t;
        j->caps = c;
        j->row_traced = s->cycle;
        j->ns = 0;
    }
    if (!j->have_engine) {
        const cyl_model *c = &m->cyl[k];
        j->g = c->g;
        j->V_offset = c->V_mc_clear;
        j->ivc = ptrace_wrap(c->iv.open + c->iv.dur);
        j->evo = ptrace_wrap(c->ev.open);
        j->db = *m->db;
        j->have_engine = 1;
    }
    if (j->ns == j->caps) {
        size_t cap = j->caps ? 2 * j->caps : 4096;
        tsample *g = realloc(j->smp, cap * sizeof *g);
        if (!g)
            return td_fail(err, TD_ERR_NOMEM, "out of memory for the model trace");
        j->smp = g;
        j->caps = cap;
    }
    const cyl_out *o = &s->ws->co[k];
    const double *yc = s->y + m->iy_cyl[k];
    tsample *t = &j->smp[j->ns++];
    t->theta = ptrace_wrap(engine_local_angle(m, k, s->phi));
    t->p = o->p_mc;
    t->V = o->V_mc;
    t->T = o->T_mc;
    t->m = yc[CYL_M_MC];
    t->mb = yc[CYL_MB_MC];
    return TD_OK;
}

static td_status trace_cycle(void *ctx, const record_cycle *row, td_error *err)
{
    (void)err;
    job *j = ctx;
    j->last = *row;
    j->have_last = 1;
    return TD_OK;
}

/* Split a measurement's `set` ("s.k=v; s.k=v") into the job's overrides. */
static td_status add_meas_sets(job *j, const meas_params *p, td_error *err)
{
    char buf[PARAM_STR_MAX];
    snprintf(buf, sizeof buf, "%s", p->set);
    for (char *s = strtok(buf, ";"); s; s = strtok(NULL, ";")) {
        while (*s == ' ' || *s == '\t')
            s++;
        char *e = s + strlen(s);
        while (e > s && (e[-1] == ' ' || e[-1] == '\t'))
            *--e = '\0';
        if (!*s)
            continue;
        if (job_set(j, "%s", s))
            return td_fail(err, TD_ERR_INPUT, "measurement.%s.set: too many or too long "
                           "assignments", p->name);
    }
    return TD_OK;
}

/* The overrides that put a points row's operating point. */
static td_status add_point_sets(job *j, const meas_data *d, const td_case *c, td_error *err)
{
    double speed = NAN;
    for (int i = 0; i < d->nin; i++)
        if (d->in[i].kind == MEAS_IN_SPEED)
            speed = table_value(&d->tab, j->row, (size_t)d->in[i].col);
    int bad = 0;
    for (int i = 0; i < d->nin; i++) {
        const double v = table_value(&d->tab, j->row, (size_t)d->in[i].col);
        switch (d->in[i].kind) {
        case MEAS_IN_SPEED: bad |= job_set(j, "operating.speed_rpm=%.10g", v); break;
        case MEAS_IN_RACK:
            bad |= job_set(j, "crank.mode=fixed_speed");
            bad |= job_set(j, "operating.rack_mm=%.10g", v);
            break;
        case MEAS_IN_LOAD:
        case MEAS_IN_TORQUE: {
            const double pct = d->in[i].kind == MEAS_IN_LOAD ? v : 100 * v / c->model.load.T_full;
            bad |= job_set(j, "crank.mode=free");
            bad |= job_set(j, "load.initial_pct=%.10g", pct);
            bad |= job_set(j, "load.final_pct=%.10g", pct);
            if (!isnan(speed))
                bad |= job_set(j, "load.ref_speed_rpm=%.10g", speed);
            break;
        }
        default: bad |= job_set(j, "%s=%.10g", d->in[i].name, v); break;
        }
    }
    if (bad)
        return td_fail(err, TD_ERR_INPUT, "measurement.%s: too many overrides for a point",
                       d->name);
    return TD_OK;
}

/* The shared state of the workers. */
typedef struct pool {
    const cmp *c;
    const cmp_options *o;
    job *jobs;
    int njobs, next, done;
    pthread_mutex_t mu;
    const char *msets[MAX_JOB_SETS]; /* the model-side text overrides of every run */
    int nmsets;
    model_value *mvalues;
    size_t nmvalues;
} pool;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* Run job j (warm: the state to start from, or NULL; values, nvalues: the numeric overrides,
 * NULL: the pool's); with keep_state the state found is returned in j->res.state. */
static void run_job_with(pool *P, job *j, const sim_state *warm, const model_value *values,
                         size_t nvalues, int keep_state)
{
    const char *sets[2 * MAX_JOB_SETS];
    size_t n = 0;
    for (int i = 0; i < j->nsets; i++)
        sets[n++] = j->sets[i];
    for (int i = 0; i < P->nmsets; i++)
        sets[n++] = P->msets[i];
    char label[PARAM_NAME_MAX + 64];
    if (j->kind == JOB_POINT) {
        char lab[64];
        meas_point_label(&P->c->d[j->meas], j->row, lab, sizeof lab);
        snprintf(label, sizeof label, "measurement.%s, point %s", P->c->d[j->meas].name, lab);
    } else {
        snprintf(label, sizeof label, "measurement.%s", P->c->d[j->meas].name);
    }
    const record_observer obs = {.ctx = j, .cycle = trace_cycle, .sample = trace_sample};
    /* a case without a steady-state search (cycles run until periodic) gives a point's steady
     * cycle as the last cycle of its run */
    const int no_search = model_case(P->c->m)->steady.method == STEADY_NONE;
    const int steady = j->kind == JOB_POINT && !no_search;
    model_run_opts ro = {.mode = steady ? MODEL_STEADY : MODEL_TRANSIENT,
                         .sets = sets,
                         .nsets = n,
                         .values = values ? values : P->mvalues,
                         .nvalues = values ? nvalues : P->nmvalues,
                         .label = label,
                         .sim = {.traces = j->kind == JOB_TRACE,
                                 .keep_rows = j->kind == JOB_CYCLES || !steady,
                                 .observer = j->kind == JOB_TRACE ? &obs : NULL,
                                 .warm = warm,
                                 .keep_state = keep_state,
                                 .interrupt = P->o->interrupt}};
    j->row_traced = j->row_prev = -1;
    const double t0 = now_s();
    td_error_clear(&j->err);
    j->st = model_run(P->c->m, &ro, &j->res, &j->err);
    j->time = now_s() - t0;
    j->nruns++;
    if (j->st == TD_OK && j->kind == JOB_POINT && !steady) {
        if (j->res.nrows > 0)
            j->res.steady = j->res.rows[j->res.nrows - 1];
        else
            j->st = td_fail(&j->err, TD_ERR_SOLVER, "the run reported no cycle");
    }
}

/* Run job j as a comparison does: its points keep their steady state for the next one. */
static void run_job(pool *P, job *j, const sim_state *warm)
{
    const int steady = j->kind == JOB_POINT &&
                       model_case(P->c->m)->steady.method != STEADY_NONE;
    run_job_with(P, j, warm, NULL, 0, steady || P->o->memo != NULL);
}

static void memo_job(pool *P, job *j, int i);

static void *worker(void *arg)
{
    pool *P = arg;
    sim_state *warm = NULL;
    int warm_meas = -1;
    for (;;) {
        pthread_mutex_lock(&P->mu);
        const int i = P->next < P->njobs ? P->next++ : -1;
        pthread_mutex_unlock(&P->mu);
        if (i < 0)
            break;
        job *j = &P->jobs[i];
        int stop = P->o->interrupt && *P->o->interrupt;
        if (stop) {
            j->st = td_fail(&j->err, TD_ERR_INTERRUPTED, "interrupted");
        } else if (P->o->memo) {
            memo_job(P, j, i);
        } else {
            run_job(P, j, j->kind == JOB_POINT && warm_meas == j->meas ? warm : NULL);
            if (j->kind == JOB_POINT && j->st == TD_OK && j->res.state) {
                sim_state_free(warm);
                warm = j->res.state;
                j->res.state = NULL;
                warm_meas = j->meas;
            }
        }
        pthread_mutex_lock(&P->mu);
        const int done = ++P->done;
        pthread_mutex_unlock(&P->mu);
        if (P->o->progress)
            P->o->progress(P->o->progress_ctx, done, P->njobs);
    }
    sim_state_free(warm);
    return NULL;
}

/* Make the jobs: a run per trace and transient, one per points row. */
static td_status make_jobs(const cmp *c, const meas_params *p, job **out, int *n, td_error *err)
{
    int total = 0;
    for (int i = 0; i < c->n; i++)
        total += c->d[i].kind == MEAS_POINTS ? (int)c->d[i].tab.nrows : 1;
    job *jobs = calloc((size_t)(total ? total : 1), sizeof *jobs);
    if (!jobs)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    const td_case *tc = model_case(c->m);
    int k = 0;
    td_status st = TD_OK;
    for (int i = 0; i < c->n && !st; i++) {
        const meas_data *d = &c->d[i];
        const int rows = d->kind == MEAS_POINTS ? (int)d->tab.nrows : 1;
        for (int r = 0; r < rows && !st; r++) {
            job *j = &jobs[k++];
            j->kind = d->kind == MEAS_TRACE ? JOB_TRACE : d->kind == MEAS_CYCLES ? JOB_CYCLES
                                                                                : JOB_POINT;
            j->meas = i;
            j->row = (size_t)r;
            j->cyl = p[i].cylinder - 1;
            st = add_meas_sets(j, &p[i], err);
            if (!st && j->kind == JOB_POINT)
                st = add_point_sets(j, d, tc, err);
            if (!st && j->kind == JOB_TRACE) {
                double step = d->trace.step / TD_DEG;
                if (step < 0.01)
                    step = 0.01;
                if (step > 10)
                    step = 10;
                int bad = job_set(j, "run.trace_step_deg=%.12g", step);
                if (tc->steady.method != STEADY_NONE) {
                    bad |= job_set(j, "run.cycles=1");
                    bad |= job_set(j, "run.until_periodic=false");
                }
                if (bad)
                    st = td_fail(err, TD_ERR_INPUT, "measurement.%s.set: too many assignments",
                                 d->name);
            }
        }
    }
    if (st) {
        free(jobs);
        return st;
    }
    *out = jobs;
    *n = total;
    return TD_OK;
}

/* The arrays a job's results own. */
static void free_job_results(job *j)
{
    sim_result_free(&j->res);
    free(j->smp);
    free(j->prev);
    j->smp = j->prev = NULL;
}

static void free_jobs(job *jobs, int n)
{
    for (int i = 0; i < n; i++)
        if (!jobs[i].borrowed)
            free_job_results(&jobs[i]);
    free(jobs);
}

/* Run every job on the pool's threads. */
static void run_jobs(pool *P)
{
    int threads = P->o->jobs > 0 ? P->o->jobs : (int)sysconf(_SC_NPROCESSORS_ONLN);
    if (threads < 1)
        threads = 1;
    if (threads > P->njobs)
        threads = P->njobs;
    if (threads > MAX_THREADS)
        threads = MAX_THREADS;
    pthread_mutex_init(&P->mu, NULL);
    pthread_t th[MAX_THREADS];
    int started = 0;
    for (int i = 1; i < threads; i++)
        if (pthread_create(&th[started], NULL, worker, P) == 0)
            started++;
    worker(P); /* this thread works too */
    for (int i = 0; i < started; i++)
        pthread_join(th[i], NULL);
    pthread_mutex_destroy(&P->mu);
}

/* ---------------------------------------------------------------- memo */

#define NFRIC 6 /* friction.c1 .. c6 (R5a-f) */

/* A job's run kept (or held) by a memo. */
typedef struct memo_run {
    int have;
    job j;                       /* its results: the memo owns their arrays */
    char *inputs;                /* its model-side inputs, the friction constants' values left out */
    double fric[NFRIC];          /* the friction constants its numbers set (NaN: none does) */
    sim_state *start;            /* kept: the state its run started from (owned; NULL: cold) */
    const sim_state *start_ref;  /* held: the same, still the kept run's */
    long gen;                    /* kept runs are numbered; the F_k belong to one */
} memo_run;

/* The friction shortcut's coefficients for one job (see cmp.h). */
typedef struct memo_basis {
    atomic_long gen;             /* the kept run they belong to (0: none yet); stored last, so
                                    that another thread that sees it sees the rest */
    int ok;                      /* 1: the job qualifies and the F_k are there */
    double c0[NFRIC];            /* the kept run's friction constants */
    double f_eng[NFRIC];         /* mean friction torque per unit c_k, N m */
    double f_cyl[NFRIC][TD_MAX_CYL]; /* each cylinder's friction work per unit c_k, J */
} memo_basis;

struct cmp_memo {
    const cmp *c;
    const cmp_memo *ref;
    int friction;
    int njobs;
    memo_run *kept;              /* njobs; unused with a reference */
    memo_run *held;              /* njobs: the last evaluation's own runs */
    memo_basis *basis;           /* njobs */
    long gen;
    cmp_memo_stats stats;
};

static const char *const fric_keys[NFRIC] = {"friction.c1", "friction.c2", "friction.c3",
                                             "friction.c4", "friction.c5", "friction.c6"};

static int fric_index(const char *key)
{
    for (int k = 0; k < NFRIC; k++)
        if (strcmp(key, fric_keys[k]) == 0)
            return k;
    return -1;
}

/* The jobs of a comparison (a fixed number: one per trace and transient, one per points row). */
static int count_jobs(const cmp *c)
{
    int total = 0;
    for (int i = 0; i < c->n; i++)
        total += c->d[i].kind == MEAS_POINTS ? (int)c->d[i].tab.nrows : 1;
    return total;
}

static void memo_run_free(memo_run *r)
{
    if (!r->have)
        return;
    free_job_results(&r->j);
    free(r->inputs);
    sim_state_free(r->start);
    memset(r, 0, sizeof *r);
}

td_status cmp_memo_create(const cmp *c, const cmp_memo *ref, int friction, cmp_memo **out,
                          td_error *err)
{
    *out = NULL;
    if (ref && ref->c != c)
        return td_fail(err, TD_ERR_INPUT, "cmp_memo_create: the reference memo is another "
                       "comparison's");
    cmp_memo *m = calloc(1, sizeof *m);
    const int n = count_jobs(c);
    const size_t nj = (size_t)(n > 0 ? n : 1);
    if (m) {
        m->kept = ref ? NULL : calloc(nj, sizeof *m->kept);
        m->held = calloc(nj, sizeof *m->held);
        m->basis = calloc(nj, sizeof *m->basis);
    }
    if (!m || (!ref && !m->kept) || !m->held || !m->basis) {
        cmp_memo_free(m);
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    }
    for (size_t i = 0; i < nj; i++)
        atomic_init(&m->basis[i].gen, 0);
    m->c = c;
    m->ref = ref;
    m->friction = friction;
    m->njobs = n;
    *out = m;
    return TD_OK;
}

void cmp_memo_free(cmp_memo *m)
{
    if (!m)
        return;
    for (int i = 0; i < m->njobs; i++) {
        if (m->kept)
            memo_run_free(&m->kept[i]);
        memo_run_free(&m->held[i]);
    }
    free(m->kept);
    free(m->held);
    free(m->basis);
    free(m);
}

/* Drop the runs held since the last evaluation. */
static void memo_release(cmp_memo *m)
{
    for (int i = 0; i < m->njobs; i++)
        memo_run_free(&m->held[i]);
}

void cmp_memo_accept(cmp_memo *m)
{
    if (!m)
        return;
    if (m->ref) {
        memo_release(m);
        return;
    }
    for (int i = 0; i < m->njobs; i++) {
        memo_run *h = &m->held[i], *k = &m->kept[i];
        if (!h->have)
            continue;
        /* the new kept run started from the old one's state: it moves over with it */
        sim_state *start = NULL;
        if (k->have && h->start_ref && h->start_ref == k->j.res.state) {
            start = k->j.res.state;
            k->j.res.state = NULL;
        }
        memo_run_free(k);
        *k = *h;
        k->start = start;
        k->start_ref = NULL;
        k->gen = ++m->gen;
        memset(h, 0, sizeof *h);
    }
}

void cmp_memo_get_stats(const cmp_memo *m, cmp_memo_stats *s)
{
    *s = m->stats;
}

/* The kept run of job i (the reference's for a memo made with one). */
static const memo_run *memo_kept(const cmp_memo *m, int i)
{
    return m->ref ? &m->ref->kept[i] : &m->kept[i];
}

/* Job j's model-side inputs as text (its overrides, then the pool's; the numbers but the
 * friction constants' values, which go to fric), malloc'ed; NULL when out of memory. */
static char *job_inputs(const pool *P, const job *j, double *fric)
{
    size_t len = 16;
    for (int i = 0; i < j->nsets; i++)
        len += strlen(j->sets[i]) + 1;
    for (int i = 0; i < P->nmsets; i++)
        len += strlen(P->msets[i]) + 1;
    for (size_t i = 0; i < P->nmvalues; i++)
        len += strlen(P->mvalues[i].key) + 32;
    char *s = malloc(len);
    if (!s)
        return NULL;
    size_t used = 0;
    for (int i = 0; i < j->nsets; i++)
        used += (size_t)snprintf(s + used, len - used, "%s\n", j->sets[i]);
    for (int i = 0; i < P->nmsets; i++)
        used += (size_t)snprintf(s + used, len - used, "%s\n", P->msets[i]);
    used += (size_t)snprintf(s + used, len - used, "#\n");
    for (int k = 0; k < NFRIC; k++)
        fric[k] = NAN;
    for (size_t i = 0; i < P->nmvalues; i++) {
        const int k = fric_index(P->mvalues[i].key);
        if (k >= 0) { /* the key is part of the inputs, its value is not */
            fric[k] = P->mvalues[i].value;
            used += (size_t)snprintf(s + used, len - used, "%s\n", P->mvalues[i].key);
        } else {
            used += (size_t)snprintf(s + used, len - used, "%s=%a\n", P->mvalues[i].key,
                                     P->mvalues[i].value);
        }
    }
    return s;
}

static int same_fric(const double *a, const double *b)
{
    for (int k = 0; k < NFRIC; k++)
        if (!(a[k] == b[k] || (isnan(a[k]) && isnan(b[k]))))
            return 0;
    return 1;
}

/* The pool's numbers with the friction constants set to fric (NaN: left as they are) and then,
 * with unit >= 0, all six to the unit vector e_unit; n receives the count.  malloc'ed. */
static model_value *fric_values(const pool *P, const double *fric, int unit, size_t *n)
{
    model_value *v = malloc((P->nmvalues + NFRIC + 1) * sizeof *v);
    if (!v)
        return NULL;
    size_t k = 0;
    for (size_t i = 0; i < P->nmvalues; i++) {
        v[k] = P->mvalues[i];
        const int f = fric_index(v[k].key);
        if (f >= 0 && !isnan(fric[f]))
            v[k].value = fric[f];
        k++;
    }
    for (int f = 0; unit >= 0 && f < NFRIC; f++)
        v[k++] = (model_value){fric_keys[f], f == unit ? 1.0 : 0.0};
    *n = k;
    return v;
}

/* Does job j (with the kept run k's inputs) qualify for the friction shortcut: a held speed
 * and an aftercooler effectiveness that does not depend on bmep (see cmp.h)?  c0 receives the
 * friction constants of the kept run. */
static int fric_qualifies(const pool *P, const job *j, const memo_run *k, double *c0)
{
    if (j->kind != JOB_POINT && j->kind != JOB_TRACE)
        return 0;
    size_t nv;
    model_value *v = fric_values(P, k->fric, -1, &nv);
    td_case *e = malloc(sizeof *e);
    const char *sets[2 * MAX_JOB_SETS];
    size_t n = 0;
    for (int i = 0; i < j->nsets; i++)
        sets[n++] = j->sets[i];
    for (int i = 0; i < P->nmsets; i++)
        sets[n++] = P->msets[i];
    const model_run_opts ro = {.sets = sets, .nsets = n, .values = v, .nvalues = nv};
    int ok = v && e && model_check(P->c->m, &ro, e, NULL) == TD_OK;
    if (ok) {
        const td_params *M = &e->model;
        const int bmep_free = M->engine.airpath == AIRPATH_PLENUM ||
                              M->ac.eps_mode == AC_EPS_CONSTANT ||
                              (M->ac.b2 == 0 && M->ac.b3 == 0);
        ok = M->crank.mode == CRANK_FIXED_SPEED && bmep_free;
        for (int f = 0; f < NFRIC; f++)
            c0[f] = M->fric.c[f];
    }
    free(v);
    free(e);
    /* a points job scales its brake work: it must have some */
    if (ok && j->kind == JOB_POINT)
        ok = k->j.res.steady.W_brake != 0 && k->j.res.steady.bmep != 0;
    return ok;
}

/* The F_k of job j from six runs of the kept inputs with c = e_k, from the kept run's start. */
static void make_basis(pool *P, job *j, const memo_run *k, memo_basis *b)
{
    b->ok = fric_qualifies(P, j, k, b->c0);
    if (!b->ok || j->kind != JOB_POINT) { /* a trace's pressure does not depend on friction */
        atomic_store_explicit(&b->gen, k->gen, memory_order_release);
        return;
    }
    job *t = malloc(sizeof *t);
    if (!t) {
        b->ok = 0;
        return;
    }
    for (int f = 0; f < NFRIC && b->ok; f++) {
        size_t nv;
        model_value *v = fric_values(P, k->fric, f, &nv);
        memcpy(t, j, sizeof *t);
        memset(&t->res, 0, sizeof t->res);
        t->smp = t->prev = NULL;
        t->ns = t->caps = t->nprev = t->capprev = 0;
        t->nruns = 0;
        if (v)
            run_job_with(P, t, k->start, v, nv, 0);
        b->ok = v && t->st == TD_OK;
        j->nruns += t->nruns;
        j->nbasis += t->nruns;
        if (b->ok) {
            const record_cycle *r = &t->res.steady;
            b->f_eng[f] = r->fric_torque;
            for (int c = 0; c < r->n_cyl && c < TD_MAX_CYL; c++)
                b->f_cyl[f][c] = r->cyl[c].W_fric;
        }
        free_job_results(t);
        free(v);
    }
    free(t);
    atomic_store_explicit(&b->gen, k->gen, memory_order_release);
}

/* The F_k of job i for the kept run k: this memo's, the reference's when it has them for the
 * same run (the Jacobian's threads share the optimisation's), or made now. */
static const memo_basis *get_basis(pool *P, job *j, int i, const memo_run *k)
{
    cmp_memo *mm = P->o->memo;
    memo_basis *b = &mm->basis[i];
    if (atomic_load_explicit(&b->gen, memory_order_acquire) == k->gen)
        return b;
    const memo_basis *rb = mm->ref ? &mm->ref->basis[i] : NULL;
    if (rb && atomic_load_explicit(&rb->gen, memory_order_acquire) == k->gen)
        return rb;
    make_basis(P, j, k, b);
    return b;
}

/* Job j from the kept run k by the friction shortcut with the constants fric (see cmp.h). */
static void apply_shortcut(job *j, const memo_run *k, const memo_basis *b, const double *fric)
{
    *j = k->j;
    j->borrowed = 1;
    j->how = JOB_SHORTCUT;
    if (j->kind != JOB_POINT)
        return;
    double dc[NFRIC];
    for (int f = 0; f < NFRIC; f++)
        dc[f] = (isnan(fric[f]) ? b->c0[f] : fric[f]) - b->c0[f];
    record_cycle *r = &j->res.steady;
    double dT = 0;
    for (int f = 0; f < NFRIC; f++)
        dT += dc[f] * b->f_eng[f];
    const double W0 = r->W_brake;
    r->fric_torque += dT;
    r->brake_torque -= dT;
    r->W_brake -= TD_4PI * dT;
    r->bmep *= r->W_brake / W0;
    for (int c = 0; c < r->n_cyl && c < TD_MAX_CYL; c++) {
        record_cyl *y = &r->cyl[c];
        for (int f = 0; f < NFRIC; f++)
            y->W_fric += dc[f] * b->f_cyl[f][c];
        const double wb = y->W_ind - y->W_fric;
        y->bsfc = wb != 0 ? y->fuel / wb : NAN;
    }
    record_cycle_finish(r);
}

/* Job j (number i) with a memo: reused, by the shortcut, or run and held. */
static void memo_job(pool *P, job *j, int i)
{
    cmp_memo *mm = P->o->memo;
    const memo_run *k = memo_kept(mm, i);
    double fric[NFRIC];
    char *inputs = job_inputs(P, j, fric);
    if (!inputs) {
        j->st = td_fail(&j->err, TD_ERR_NOMEM, "out of memory");
        return;
    }
    const int same_inputs = k->have && strcmp(k->inputs, inputs) == 0;
    if (same_inputs && same_fric(k->fric, fric)) {
        *j = k->j;
        j->borrowed = 1;
        j->how = JOB_REUSED;
        j->nruns = 0;
        free(inputs);
        return;
    }
    if (same_inputs && mm->friction) {
        const memo_basis *b = get_basis(P, j, i, k);
        if (b->ok) {
            const int nruns = j->nruns, nbasis = j->nbasis;
            apply_shortcut(j, k, b, fric);
            j->nruns = nruns;
            j->nbasis = nbasis;
            free(inputs);
            return;
        }
    }
    const sim_state *warm = k->have ? k->j.res.state : NULL;
    run_job(P, j, warm);
    if (j->st != TD_OK) {
        free(inputs);
        return;
    }
    memo_run *h = &mm->held[i];
    memo_run_free(h);
    h->have = 1;
    h->j = *j;
    h->inputs = inputs;
    memcpy(h->fric, fric, sizeof h->fric);
    h->start_ref = warm;
    j->borrowed = 1; /* the memo holds the results now */
}

/* ---------------------------------------------------------------- the result */

typedef struct builder {
    cmp_result *r;
    size_t capres, capent, capfeat;
    int oom;
} builder;

static cmp_residual *add_res(builder *b)
{
    cmp_result *r = b->r;
    if (r->nres == b->capres) {
        size_t cap = b->capres ? 2 * b->capres : 4096;
        cmp_residual *g = realloc(r->res, cap * sizeof *g);
        if (!g) {
            b->oom = 1;
            return NULL;
        }
        r->res = g;
        b->capres = cap;
    }
    cmp_residual *x = &r->res[r->nres++];
    memset(x, 0, sizeof *x);
    return x;
}

static cmp_entry *add_entry(builder *b, int meas, const char *channel, const char *unit,
                            const char *window)
{
    cmp_result *r = b->r;
    if (r->nent == b->capent) {
        size_t cap = b->capent ? 2 * b->capent : 64;
        cmp_entry *g = realloc(r->ent, cap * sizeof *g);
        if (!g) {
            b->oom = 1;
            return NULL;
        }
        r->ent = g;
        b->capent = cap;
    }
    cmp_entry *e = &r->ent[r->nent++];
    memset(e, 0, sizeof *e);
    e->meas = meas;
    snprintf(e->channel, sizeof e->channel, "%s", channel);
    snprintf(e->unit, sizeof e->unit, "%s", unit);
    snprintf(e->window, sizeof e->window, "%s", window);
    e->first = r->nres;
    return e;
}

static void add_feature(builder *b, int meas, const char *name, double measured, double modeled)
{
    if (isnan(measured) && isnan(modeled))
        return;
    cmp_result *r = b->r;
    if (r->nfeat == b->capfeat) {
        size_t cap = b->capfeat ? 2 * b->capfeat : 64;
        cmp_feature *g = realloc(r->feat, cap * sizeof *g);
        if (!g) {
            b->oom = 1;
            return;
        }
        r->feat = g;
        b->capfeat = cap;
    }
    cmp_feature *f = &r->feat[r->nfeat++];
    f->meas = meas;
    snprintf(f->name, sizeof f->name, "%s", name);
    f->measured = measured;
    f->model = modeled;
    f->difference = modeled - measured;
}

/* The sigma of a channel from the keys sigma.NAME and sigma_rel.NAME (combined in quadrature),
 * in the channel's unit, for the measured value v; NaN if neither is given. */
static double key_sigma(const meas_params *p, const char *channel, double v)
{
    const int ia = param_map_index(&p->sigma, channel), ir = param_map_index(&p->sigma_rel, channel);
    if (ia < 0 && ir < 0)
        return NAN;
    const double a = ia >= 0 ? p->sigma.v[ia] : 0, r = ir >= 0 ? p->sigma_rel.v[ir] * fabs(v) : 0;
    return sqrt(a * a + r * r);
}

/* The sigma of channel k of a points or cycles row: the file's COLUMN_sigma, else the keys. */
static double row_sigma(const meas_params *p, const meas_data *d, int k, size_t row)
{
    const meas_channel *ch = &d->ch[k];
    if (ch->sigma_col >= 0)
        return table_value(&d->tab, row, (size_t)ch->sigma_col);
    return key_sigma(p, ch->name, meas_value(d, k, row));
}

/* One residual of entry e. */
static void put(builder *b, int meas, size_t entry, double x, size_t item, double measured,
                double modeled, double sigma, double weight)
{
    cmp_residual *x_ = add_res(b);
    if (!x_)
        return;
    x_->meas = meas;
    x_->entry = (int)entry;
    x_->x = x;
    x_->item = item;
    x_->measured = measured;
    x_->model = modeled;
    x_->value = modeled - measured;
    x_->sigma = sigma;
    x_->weight = sigma > 0 ? weight / (sigma * sigma) : 0;
}

/* Metrics of entry e over residuals [first, first + count), scale for the NRMSE. */
static void metrics(cmp_result *r, cmp_entry *e, int kind)
{
    double s = 0, ss = 0, worst = -1, chi = 0, score = 0;
    size_t nsig = 0;
    const cmp_residual *xs = r->res + e->first;
    for (size_t i = 0; i < e->count; i++) {
        const double v = xs[i].value;
        s += v;
        ss += v * v;
        if (fabs(v) > worst) {
            worst = fabs(v);
            e->at = xs[i].x;
        }
        if (xs[i].sigma > 0) {
            chi += xs[i].weight * v * v;
            score += xs[i].weight * v * v;
            nsig++;
        } else {
            const double sc = NOSIGMA_SCALE * (e->scale > 0 ? e->scale : 1);
            score += v * v / (sc * sc);
        }
    }
    e->n = e->count;
    e->bias = e->n ? s / e->n : NAN;
    e->rmse = e->n ? sqrt(ss / e->n) : NAN;
    e->max_abs_error = e->n ? worst : NAN;
    e->nrmse_pct = e->scale > 0 ? 100 * e->rmse / e->scale : NAN;
    e->chi2 = nsig ? chi : NAN;
    e->chi2_dof = nsig ? chi / nsig : NAN;
    e->score = score;
    if (kind == MEAS_TRACE)
        snprintf(e->at_text, sizeof e->at_text, "%.4g deg", e->at);
    else if (kind == MEAS_CYCLES)
        snprintf(e->at_text, sizeof e->at_text, "cycle %.6g", e->at);
}

/* The model's trace samples as a uniform grid starting at the first sample's angle. */
static td_status model_grid(const job *j, double step, double **p, int *n, double *theta0,
                            td_error *err)
{
    const int nn = (int)floor(TD_4PI / step + 0.5);
    if (j->ns < (size_t)nn / 2 || nn < 16)
        return td_fail(err, TD_ERR_SOLVER, "the model trace has %zu samples, %d expected",
                       j->ns, nn);
    double *g = malloc((size_t)nn * sizeof *g);
    unsigned char *have = calloc((size_t)nn, 1);
    if (!g || !have) {
        free(g);
        free(have);
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    }
    const double t0 = j->smp[0].theta;
    for (size_t i = 0; i < j->ns; i++) {
        double u = (j->smp[i].theta - t0) / step;
        long b = lround(u);
        b %= nn;
        if (b < 0)
            b += nn;
        g[b] = j->smp[i].p;
        have[b] = 1;
    }
    /* a grid point the tracer skipped (an unevaluable state): from its neighbours */
    int missing = 0;
    for (int i = 0; i < nn; i++)
        if (!have[i]) {
            int a = i, c = i;
            do
                a = (a + nn - 1) % nn;
            while (!have[a] && a != i);
            do
                c = (c + 1) % nn;
            while (!have[c] && c != i);
            if (!have[a] || !have[c]) {
                free(g);
                free(have);
                return td_fail(err, TD_ERR_SOLVER, "the model trace is empty");
            }
            const int da = (i - a + nn) % nn, dc = (c - i + nn) % nn;
            g[i] = (g[a] * dc + g[c] * da) / (da + dc);
            missing++;
        }
    free(have);
    if (missing > nn / 20) {
        free(g);
        return td_fail(err, TD_ERR_SOLVER, "the model trace misses %d of %d samples", missing, nn);
    }
    *p = g;
    *n = nn;
    *theta0 = t0;
    return TD_OK;
}

/* The model's state at IVC from the samples: gas mass and burned-gas fraction. */
static void state_at_ivc(const job *j, double *m, double *F)
{
    size_t best = 0;
    double bd = INFINITY;
    for (size_t i = 0; i < j->ns; i++) {
        const double d = fabs(ptrace_wrap(j->smp[i].theta - j->ivc));
        if (d < bd) {
            bd = d;
            best = i;
        }
    }
    *m = j->smp[best].m;
    *F = j->smp[best].m > 0 ? j->smp[best].mb / j->smp[best].m : 0;
}

/* The trace windows, in order, as [from, to) pairs of local angles. */
typedef struct window {
    const char *name;
    double from, to;
} window;

static int trace_windows(const cmp_trace_out *t, window *w)
{
    if (t->motored || isnan(t->soi) || isnan(t->ca90)) {
        w[0] = (window){"compression", t->ivc, 0};
        w[1] = (window){"expansion", 0, t->evo};
        w[2] = (window){"gas_exchange", t->evo, t->ivc};
        return 3;
    }
    w[0] = (window){"compression", t->ivc, t->soi};
    w[1] = (window){"combustion", t->soi, t->ca90};
    w[2] = (window){"expansion", t->ca90, t->evo};
    w[3] = (window){"gas_exchange", t->evo, t->ivc};
    return 4;
}

static int in_win(double th, const window *w)
{
    return w->from <= w->to ? th >= w->from && th < w->to : th >= w->from || th < w->to;
}

/* Process the model's and the measured trace alike into t (the model first: it gives the
 * measured trace its loss angle), and the model's pressure on the measured grid. */
static td_status process_traces(const meas_params *p, const meas_data *d, const job *j,
                                cmp_trace_out *t, td_error *err)
{
    const record_cyl *rc = &j->last.cyl[j->cyl];
    ptrace_engine e = {.g = j->g, .V_offset = j->V_offset, .ivc = j->ivc, .evo = j->evo,
                       .soi = rc->fuel > 0 ? rc->soi : NAN, .motored = !(rc->fuel > 0),
                       .db = &j->db, .intake_pressure = j->last.boost, .loss_angle = NAN};
    state_at_ivc(j, &e.mass_ivc, &e.F_ivc);
    double *mp = NULL;
    int mn = 0;
    double mt0 = 0;
    td_status st = model_grid(j, d->trace.step, &mp, &mn, &mt0, err);
    if (st)
        return st;
    ptrace_params pm = p->proc;
    pm.tdc_shift = 0; /* the model's TDC is exact; the measurement-side quantities are the */
    pm.offset = 0;    /* measurement's (its effects too) */
    pm.tdc_extra = 0;
    pm.peg_error = 0;
    const ptrace_data dm = {.n = mn, .ncycles = 1, .theta0 = mt0, .step = TD_4PI / mn, .p = mp};
    st = ptrace_process(&dm, &pm, &e, &t->model, err);
    free(mp);
    if (st) {
        td_error_prefix(err, "measurement.%s (the model's trace): ", d->name);
        return st;
    }
    e.loss_angle = p->proc.tdc_method == PTRACE_TDC_SYMMETRY ? -t->model.symmetry_axis
                                                               : t->model.loss_angle;
    const ptrace_data dd = {.n = d->trace.n, .ncycles = d->trace.ncycles,
                            .theta0 = d->trace.theta0, .step = d->trace.step, .p = d->trace.p};
    st = ptrace_process(&dd, &p->proc, &e, &t->meas, err);
    if (st) {
        td_error_prefix(err, "%s: measurement.%s: ", d->file, d->name);
        return st;
    }
    const ptrace_result *rm = &t->meas, *rd = &t->model;
    t->model_p = malloc((size_t)rm->n * sizeof *t->model_p);
    t->model_hrr = malloc((size_t)rm->n * sizeof *t->model_hrr);
    if (!t->model_p || !t->model_hrr)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    for (int i = 0; i < rm->n; i++) {
        t->model_p[i] = ptrace_at(rd, rd->p, rm->theta[i]);
        t->model_hrr[i] = ptrace_at(rd, rd->hrr, rm->theta[i]);
    }
    t->ivc = e.ivc;
    t->evo = e.evo;
    t->soi = e.soi;
    t->ca90 = !isnan(rm->ca90) ? rm->ca90 : rd->ca90;
    t->motored = e.motored;
    t->Vd = e.g.v_disp;
    return TD_OK;
}

/* The trace's residuals window by window (each sample in exactly one), and the whole cycle. */
static td_status trace_entries(builder *b, int mi, const meas_params *p, const cmp_trace_out *t,
                               td_error *err)
{
    const ptrace_result *rm = &t->meas;
    window w[4];
    const int nw = trace_windows(t, w);
    const size_t whole_first = b->r->nres;
    const double scale = rm->pmax / TD_BAR;
    for (int k = 0; k <= nw; k++) {
        cmp_entry *en = add_entry(b, mi, "p_bar", "bar", k < nw ? w[k].name : "whole");
        if (!en)
            return td_fail(err, TD_ERR_NOMEM, "out of memory");
        const size_t ei = b->r->nent - 1;
        for (int i = 0; i < rm->n && k < nw; i++) {
            if (!in_win(rm->theta[i], &w[k]))
                continue;
            const double pm = rm->p[i] / TD_BAR, pd = t->model_p[i] / TD_BAR;
            put(b, mi, ei, rm->theta[i] / TD_DEG, (size_t)i, pm, pd, key_sigma(p, "p_bar", pm),
                p->weight);
        }
        en = &b->r->ent[ei];
        if (k == nw) { /* the whole cycle: the residuals of its windows */
            en->whole = 1;
            en->first = whole_first;
        }
        en->count = b->r->nres - en->first;
        en->scale = scale;
        metrics(b->r, en, MEAS_TRACE);
    }
    return TD_OK;
}

static void trace_features(builder *b, int mi, const meas_params *p, const cmp_trace_out *t)
{
    const ptrace_result *rm = &t->meas, *rd = &t->model;
    const double D = 1 / TD_DEG;
    add_feature(b, mi, "pmax_bar", rm->pmax / TD_BAR, rd->pmax / TD_BAR);
    add_feature(b, mi, "pmax_angle_deg", rm->pmax_angle * D, rd->pmax_angle * D);
    add_feature(b, mi, "imep_gross_bar", rm->imep_gross / TD_BAR, rd->imep_gross / TD_BAR);
    add_feature(b, mi, "imep_net_bar", rm->imep_net / TD_BAR, rd->imep_net / TD_BAR);
    add_feature(b, mi, "n_compression", rm->n_comp, rd->n_comp);
    add_feature(b, mi, "n_expansion", rm->n_exp, rd->n_exp);
    add_feature(b, mi, "soc_deg", rm->soc * D, rd->soc * D);
    add_feature(b, mi, "ca10_deg", rm->ca10 * D, rd->ca10 * D);
    add_feature(b, mi, "ca50_deg", rm->ca50 * D, rd->ca50 * D);
    add_feature(b, mi, "ca90_deg", rm->ca90 * D, rd->ca90 * D);
    add_feature(b, mi, "heat_released_J", rm->q_total, rd->q_total);
    add_feature(b, mi, "loss_angle_deg", rm->loss_angle * D, rd->loss_angle * D);
    add_feature(b, mi, "tdc_shift_deg", rm->tdc_shift * D, 0);
    add_feature(b, mi, "pegging_offset_bar", rm->peg_offset / TD_BAR, rd->peg_offset / TD_BAR);
    if (p->proc.offset != 0)
        add_feature(b, mi, "pressure_offset_bar", p->proc.offset / TD_BAR, 0);
    add_feature(b, mi, "cov_imep_pct", rm->cov_imep, NAN);
    add_feature(b, mi, "cov_pmax_pct", rm->cov_pmax, NAN);
}

/* Process a trace measurement and compare it. */
static td_status compare_trace(builder *b, int mi, const meas_params *p, const meas_data *d,
                               const job *j, td_error *err)
{
    cmp_meas_out *mo = &b->r->m[mi];
    if (!j->have_engine || !j->have_last)
        return td_fail(err, TD_ERR_SOLVER, "measurement.%s: the model run gave no trace",
                       d->name);
    /* the samples of the last completed row (record cycles count from 1, samples from 0) */
    job jc = *j;
    if (j->row_traced != j->last.cycle - 1 && j->row_prev == j->last.cycle - 1) {
        jc.smp = j->prev;
        jc.ns = j->nprev;
    }
    td_status st = process_traces(p, d, &jc, &mo->tr, err);
    if (!st)
        st = trace_entries(b, mi, p, &mo->tr, err);
    if (!st) {
        trace_features(b, mi, p, &mo->tr);
        mo->nrows = (size_t)mo->tr.meas.n;
    }
    return st;
}

/* The model's value of channel k for a record row / summary. */
static double channel_model(const meas_channel *ch, const record_cycle *row,
                            const record_summary *sum)
{
    if (ch->table == RECORD_SUMMARY)
        return ch->rc->get_sum(sum);
    return record_cycle_value(ch->rc, row, ch->cyl);
}

/* The operating point of a points row was not reached: an input error at its line. */
static td_status check_reached(const meas_data *d, const job *j, const td_case *c, td_error *err)
{
    const record_cycle *s = &j->res.steady;
    char lab[64];
    meas_point_label(d, j->row, lab, sizeof lab);
    const int line = d->tab.line[j->row];
    for (int i = 0; i < d->nin; i++) {
        const double v = table_value(&d->tab, j->row, (size_t)d->in[i].col);
        if (d->in[i].kind == MEAS_IN_SPEED && fabs(s->speed / TD_RPM - v) > SPEED_TOL_REL * v)
            return td_fail(err, TD_ERR_INPUT, "%s:%d: point %s: the model cannot reach this "
                           "operating point: %.6g rpm asked, %.6g rpm reached", d->file, line,
                           lab, v, s->speed / TD_RPM);
        if (d->in[i].kind == MEAS_IN_TORQUE || d->in[i].kind == MEAS_IN_LOAD) {
            const double T = d->in[i].kind == MEAS_IN_TORQUE ? v : v / 100 * c->model.load.T_full;
            if (fabs(s->brake_torque - T) > TORQUE_TOL_REL * fabs(T) + TORQUE_TOL_ABS)
                return td_fail(err, TD_ERR_INPUT, "%s:%d: point %s: the model cannot reach this "
                               "operating point: brake torque %.6g N m asked, %.6g N m reached "
                               "(rack %.4g mm, its stop %.4g mm)", d->file, line, lab, T,
                               s->brake_torque, s->rack / TD_MM, c->model.gov.z_max / TD_MM);
        }
    }
    return TD_OK;
}

static td_status compare_points(builder *b, int mi, const meas_params *p, const meas_data *d,
                                const job *jobs, const td_case *c, td_error *err)
{
    cmp_meas_out *mo = &b->r->m[mi];
    const size_t nr = d->tab.nrows;
    mo->nrows = nr;
    mo->nch = d->nch;
    mo->model = malloc(nr * (size_t)d->nch * sizeof *mo->model);
    if (!mo->model)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    for (size_t r = 0; r < nr; r++) {
        td_status st = check_reached(d, &jobs[r], c, err);
        if (st)
            return st;
        for (int k = 0; k < d->nch; k++)
            mo->model[r * (size_t)d->nch + (size_t)k] =
                channel_model(&d->ch[k], &jobs[r].res.steady, &jobs[r].res.summary);
    }
    for (int k = 0; k < d->nch; k++) {
        cmp_entry *en = add_entry(b, mi, d->ch[k].name, d->ch[k].rc->unit, "points");
        if (!en)
            return td_fail(err, TD_ERR_NOMEM, "out of memory");
        const size_t ei = b->r->nent - 1;
        double sm = 0, smod = 0, sabs = 0;
        for (size_t r = 0; r < nr; r++) {
            const double v = meas_value(d, k, r), mv = mo->model[r * (size_t)d->nch + (size_t)k];
            put(b, mi, ei, (double)(r + 1), r, v, mv, row_sigma(p, d, k, r), p->weight);
            sm += v;
            smod += mv;
            sabs += fabs(v);
        }
        en = &b->r->ent[ei];
        en->count = b->r->nres - en->first;
        en->scale = sabs / (double)nr;
        metrics(b->r, en, MEAS_POINTS);
        meas_point_label(d, (size_t)en->at - 1, en->at_text, sizeof en->at_text);
        add_feature(b, mi, d->ch[k].name, sm / (double)nr, smod / (double)nr);
    }
    return TD_OK;
}

static td_status compare_cycles(builder *b, int mi, const meas_params *p, const meas_data *d,
                                const job *j, td_error *err)
{
    cmp_meas_out *mo = &b->r->m[mi];
    const size_t nr = d->tab.nrows;
    const sim_result *res = &j->res;
    mo->nrows = nr;
    mo->nch = d->nch;
    mo->model = malloc(nr * (size_t)d->nch * sizeof *mo->model);
    if (!mo->model)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    const int by_time = p->align == MEAS_ALIGN_TIME;
    for (size_t r = 0; r < nr; r++) {
        const double x = table_value(&d->tab, r, (size_t)d->x_col);
        int a = -1;
        double w = 0;
        if (!by_time) {
            for (int i = 0; i < res->nrows && a < 0; i++)
                if (res->rows[i].cycle == (int)x && x == floor(x))
                    a = i;
        } else {
            for (int i = 0; i + 1 < res->nrows && a < 0; i++)
                if (x >= res->rows[i].t && x <= res->rows[i + 1].t) {
                    a = i;
                    w = (x - res->rows[i].t) / (res->rows[i + 1].t - res->rows[i].t);
                }
        }
        if (a < 0)
            return td_fail(err, TD_ERR_INPUT, "%s:%d: %s %.10g: the model's run has no such %s "
                           "(it reports %d cycles%s)", d->file, d->tab.line[r],
                           by_time ? "t_s" : "cycle", x, by_time ? "time" : "cycle", res->nrows,
                           by_time ? "; run.cycles sets how many" : "; run.cycles sets how many");
        for (int k = 0; k < d->nch; k++) {
            const meas_channel *ch = &d->ch[k];
            double v = record_cycle_value(ch->rc, &res->rows[a], ch->cyl);
            if (by_time && w > 0)
                v = (1 - w) * v + w * record_cycle_value(ch->rc, &res->rows[a + 1], ch->cyl);
            mo->model[r * (size_t)d->nch + (size_t)k] = v;
        }
    }
    for (int k = 0; k < d->nch; k++) {
        cmp_entry *en = add_entry(b, mi, d->ch[k].name, d->ch[k].rc->unit, "cycles");
        if (!en)
            return td_fail(err, TD_ERR_NOMEM, "out of memory");
        const size_t ei = b->r->nent - 1;
        double sabs = 0, mmin = INFINITY, mmax = -INFINITY, dmin = INFINITY, dmax = -INFINITY;
        for (size_t r = 0; r < nr; r++) {
            const double v = meas_value(d, k, r), mv = mo->model[r * (size_t)d->nch + (size_t)k];
            put(b, mi, ei, table_value(&d->tab, r, (size_t)d->x_col), r, v, mv,
                row_sigma(p, d, k, r), p->weight);
            sabs += fabs(v);
            mmin = fmin(mmin, v), mmax = fmax(mmax, v);
            dmin = fmin(dmin, mv), dmax = fmax(dmax, mv);
        }
        en = &b->r->ent[ei];
        en->count = b->r->nres - en->first;
        en->scale = sabs / (double)nr;
        metrics(b->r, en, MEAS_CYCLES);
        if (by_time)
            snprintf(en->at_text, sizeof en->at_text, "t %.4g s", en->at);
        char name[CMP_FEATURE_NAME];
        snprintf(name, sizeof name, "%s_min", d->ch[k].name);
        add_feature(b, mi, name, mmin, dmin);
        snprintf(name, sizeof name, "%s_max", d->ch[k].name);
        add_feature(b, mi, name, mmax, dmax);
        snprintf(name, sizeof name, "%s_final", d->ch[k].name);
        add_feature(b, mi, name, meas_value(d, k, nr - 1),
                    mo->model[(nr - 1) * (size_t)d->nch + (size_t)k]);
    }
    return TD_OK;
}

/* Shares of the disjoint entries, the ranking and the totals. */
static td_status rank(cmp_result *r, td_error *err)
{
    double total = 0;
    r->chi2 = 0;
    r->n_sigma = 0;
    for (size_t i = 0; i < r->nent; i++)
        if (!r->ent[i].whole)
            total += r->ent[i].score;
    for (size_t i = 0; i < r->nres; i++)
        if (r->res[i].sigma > 0) {
            r->chi2 += r->res[i].weight * r->res[i].value * r->res[i].value;
            r->n_sigma++;
        }
    if (r->n_sigma == 0)
        r->chi2 = NAN;
    r->chi2_dof = r->n_sigma ? r->chi2 / (double)r->n_sigma : NAN;
    r->rank = malloc((r->nent ? r->nent : 1) * sizeof *r->rank);
    if (!r->rank)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    for (size_t i = 0; i < r->nent; i++) {
        cmp_entry *e = &r->ent[i];
        if (!e->whole) {
            e->share_pct = total > 0 ? 100 * e->score / total : 0;
            r->rank[r->nrank++] = i;
        }
    }
    for (size_t i = 0; i < r->nent; i++) { /* a whole cycle: the sum of its windows */
        cmp_entry *e = &r->ent[i];
        if (!e->whole)
            continue;
        for (size_t k = 0; k < r->nent; k++)
            if (!r->ent[k].whole && r->ent[k].meas == e->meas &&
                strcmp(r->ent[k].channel, e->channel) == 0)
                e->share_pct += r->ent[k].share_pct;
    }
    for (size_t i = 1; i < r->nrank; i++) /* by score, worst first; stable */
        for (size_t k = i; k > 0 && r->ent[r->rank[k - 1]].score < r->ent[r->rank[k]].score; k--) {
            const size_t t = r->rank[k];
            r->rank[k] = r->rank[k - 1];
            r->rank[k - 1] = t;
        }
    return TD_OK;
}

/* The model-side overrides of o into the pool (the measurement-side ones are meas_overrides'),
 * checked once before any run. */
static td_status model_overrides(const cmp *c, const cmp_options *o, pool *P, td_error *err)
{
    for (size_t i = 0; i < o->nsets; i++)
        if (!is_meas_key(o->sets[i])) {
            if (P->nmsets >= MAX_JOB_SETS)
                return td_fail(err, TD_ERR_INPUT, "too many overrides (at most %d)",
                               MAX_JOB_SETS);
            P->msets[P->nmsets++] = o->sets[i];
        }
    if (o->nvalues) {
        P->mvalues = malloc(o->nvalues * sizeof *P->mvalues);
        if (!P->mvalues)
            return td_fail(err, TD_ERR_NOMEM, "out of memory");
        for (size_t i = 0; i < o->nvalues; i++)
            if (!is_meas_key(o->values[i].key))
                P->mvalues[P->nmvalues++] = o->values[i];
    }
    const model_run_opts ro = {.sets = P->msets, .nsets = (size_t)P->nmsets, .values = P->mvalues,
                               .nvalues = P->nmvalues, .label = "override"};
    return model_check(c->m, &ro, NULL, err);
}

/* The first failed run, in the order of the measurements: a points row the model cannot reach
 * is bad input at its line. */
static td_status job_failure(const cmp *c, const job *jobs, int njobs, td_error *err)
{
    for (int i = 0; i < njobs; i++) {
        const job *j = &jobs[i];
        if (j->st == TD_OK)
            continue;
        td_status st = j->st;
        if (err) {
            *err = j->err;
            const meas_data *d = &c->d[j->meas];
            if (j->kind == JOB_POINT && st != TD_ERR_INTERRUPTED && st != TD_ERR_NOMEM) {
                char lab[64], msg[TD_ERROR_MSG_MAX];
                meas_point_label(d, j->row, lab, sizeof lab);
                snprintf(msg, sizeof msg, "%s", j->err.msg);
                st = td_fail(err, TD_ERR_INPUT, "%s:%d: point %s: the model cannot reach this "
                             "operating point: %s", d->file, d->tab.line[j->row], lab, msg);
            } else if (st != TD_ERR_INTERRUPTED) {
                td_error_prefix(err, "measurement.%s: ", d->name);
            }
        }
        return st;
    }
    return TD_OK;
}

/* Compare every measurement with its runs: the traces that find or are given their TDC shift
 * first, those that take it (tdc_from) after; the measurement effects on (fx) act on every
 * trace's processing (a shift taken with tdc_from carries them already). */
static td_status compare_all(const cmp *c, meas_params *p, const effect_store *fx,
                             const job *jobs, cmp_result *res, td_error *err)
{
    builder b = {.r = res};
    res->nmeas = c->n;
    size_t first_job[MEAS_MAX];
    for (int i = 0, ji = 0; i < c->n; i++) {
        first_job[i] = (size_t)ji;
        ji += c->d[i].kind == MEAS_POINTS ? (int)c->d[i].tab.nrows : 1;
    }
    int order[MEAS_MAX], no = 0;
    for (int pass = 0; pass < 2; pass++)
        for (int i = 0; i < c->n; i++)
            if ((p[i].tdc_from[0] != 0) == pass)
                order[no++] = i;
    td_status st = TD_OK;
    for (int oi = 0; oi < no && !st; oi++) {
        const int i = order[oi];
        const meas_data *d = &c->d[i];
        const job *jb = &jobs[first_job[i]];
        snprintf(res->m[i].name, sizeof res->m[i].name, "%s", d->name);
        res->m[i].kind = d->kind;
        const int rows = d->kind == MEAS_POINTS ? (int)d->tab.nrows : 1;
        for (int r = 0; r < rows; r++)
            res->m[i].run_time += jb[r].time;
        if (d->kind == MEAS_TRACE)
            fxlib_trace(fx, d->name, &p[i].proc);
        if (p[i].tdc_from[0]) {
            p[i].proc.tdc_shift = res->m[find_meas(c, p[i].tdc_from)].tr.meas.tdc_shift;
            p[i].proc.tdc_extra = 0;
        }
        if (d->kind == MEAS_TRACE)
            st = compare_trace(&b, i, &p[i], d, jb, err);
        else if (d->kind == MEAS_CYCLES)
            st = compare_cycles(&b, i, &p[i], d, jb, err);
        else
            st = compare_points(&b, i, &p[i], d, jb, model_case(c->m), err);
        if (!st && b.oom)
            st = td_fail(err, TD_ERR_NOMEM, "out of memory");
    }
    return st ? st : rank(res, err);
}

td_status cmp_evaluate(const cmp *c, const cmp_options *o, cmp_result *res, td_error *err)
{
    memset(res, 0, sizeof *res);
    const cmp_options none = {0};
    if (!o)
        o = &none;
    meas_params *p = malloc(sizeof c->p);
    effect_store *fx = malloc(sizeof *fx);
    if (!p || !fx) {
        free(p);
        free(fx);
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    }
    pool P = {.c = c, .o = o};
    job *jobs = NULL;
    int njobs = 0;
    td_status st = meas_overrides(c, o, p, fx, err);
    if (!st)
        st = model_overrides(c, o, &P, err);
    if (!st)
        st = make_jobs(c, p, &jobs, &njobs, err);
    if (!st && o->memo && o->memo->njobs != njobs)
        st = td_fail(err, TD_ERR_INPUT, "cmp_evaluate: the memo belongs to another comparison");
    if (!st && o->memo)
        memo_release(o->memo);
    const double t0 = now_s();
    if (!st && njobs > 0) {
        P.jobs = jobs;
        P.njobs = njobs;
        run_jobs(&P);
        for (int i = 0; i < njobs; i++) {
            res->runs += o->memo ? jobs[i].nruns : 1;
            res->reused += jobs[i].how == JOB_REUSED;
            res->shortcut += jobs[i].how == JOB_SHORTCUT;
            if (o->memo)
                o->memo->stats.basis_runs += jobs[i].nbasis;
        }
        if (o->memo) {
            o->memo->stats.runs += res->runs;
            o->memo->stats.reused += res->reused;
            o->memo->stats.shortcut += res->shortcut;
        }
        st = job_failure(c, jobs, njobs, err);
    }
    const double t1 = now_s();
    res->time_runs = t1 - t0;
    if (!st)
        st = compare_all(c, p, fx, jobs, res, err);
    res->time_process = now_s() - t1;
    free_jobs(jobs, njobs);
    free(P.mvalues);
    free(p);
    free(fx);
    if (st)
        cmp_result_free(res);
    return st;
}

void cmp_result_free(cmp_result *r)
{
    if (!r)
        return;
    free(r->res);
    free(r->ent);
    free(r->feat);
    free(r->rank);
    for (int i = 0; i < MEAS_MAX; i++) {
        ptrace_result_free(&r->m[i].tr.meas);
        ptrace_result_free(&r->m[i].tr.model);
        free(r->m[i].tr.model_p);
        free(r->m[i].tr.model_hrr);
        free(r->m[i].model);
    }
    memset(r, 0, sizeof *r);
}
