/* bench_: timing and accuracy figures of a case (see include/tdsim/bench.h). */
#include "tdsim/bench.h"
#include "tdsim/units.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#define BENCH_FLOOR 0.05 /* a deviation is relative to at least 5 % of the column's magnitude */

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static td_status timed_run(const model *m, const char *const *sets, size_t n, int cycles,
                           sim_attempt_fn on_attempt, void *attempt_ctx, bench_stats *out,
                           record_cycle **rows, int *nrows, td_error *err);

td_status bench_time(const model *m, const char *const *sets, size_t n, int cycles,
                     bench_stats *out, record_cycle **rows, int *nrows, td_error *err)
{
    return timed_run(m, sets, n, cycles, NULL, NULL, out, rows, nrows, err);
}

td_status bench_reference(const model *m, int cycles, bench_stats *out, record_cycle **rows,
                          int *nrows, td_error *err)
{
    char step_c[64], step_o[64], tol[64], shaft[64], maxc[64];
    snprintf(step_c, sizeof step_c, "solver.step_closed_deg=%.17g", BENCH_REF_STEP_DEG);
    snprintf(step_o, sizeof step_o, "solver.step_open_deg=%.17g", BENCH_REF_STEP_DEG);
    snprintf(tol, sizeof tol, "steady.tol=%.17g", BENCH_REF_STEADY_TOL);
    snprintf(shaft, sizeof shaft, "steady.shaft_power_tol=%.17g", BENCH_REF_SHAFT_TOL);
    snprintf(maxc, sizeof maxc, "steady.max_cycles=%d", BENCH_REF_MAX_CYCLES);
    const char *const sets[] = {"solver.scheme=fixed", "solver.method=rk4", step_c, step_o, tol,
                                shaft, maxc};
    const td_status st = timed_run(m, sets, sizeof sets / sizeof sets[0], cycles, NULL, NULL, out,
                                   rows, nrows, err);
    if (st)
        td_error_prefix(err, "the 1/16 deg RK4 reference (steady.tol %g, steady.shaft_power_tol "
                             "%g): ", BENCH_REF_STEADY_TOL, BENCH_REF_SHAFT_TOL);
    return st;
}

/* The attempt's kind: its state's name without the cylinder ("cyl3.T_mc" -> "T_mc"). */
static void kind_of(const sim_attempt *a, char *buf, size_t n)
{
    if (a->limiting < 0) {
        snprintf(buf, n, "(a stage unphysical)");
        return;
    }
    char name[64];
    engine_state_name(a->m, a->limiting, name, sizeof name);
    const char *dot = strchr(name, '.');
    snprintf(buf, n, "%s", strncmp(name, "cyl", 3) == 0 && dot ? dot + 1 : name);
}

static void on_attempt(void *ctx, const sim_attempt *a)
{
    bench_anatomy *an = ctx;
    if (!(an->interval > 0))
        an->interval = TD_4PI / a->m->n_cyl;
    double u = fmod(a->theta1, an->interval) / an->interval;
    int wi = (int)(u * BENCH_WINDOWS);
    wi = wi < 0 ? 0 : wi >= BENCH_WINDOWS ? BENCH_WINDOWS - 1 : wi;
    bench_window *w = &an->w[wi];
    w->stages += a->stages;
    an->stages += a->stages;
    if (a->accepted) {
        w->accepted++;
        w->h_sum += a->h;
        an->accepted++;
    } else {
        w->rejected++;
        an->rejected++;
        an->unphysical += !isfinite(a->err);
    }
    char kind[64];
    kind_of(a, kind, sizeof kind);
    int j = 0;
    while (j < an->nk && strcmp(an->k[j].name, kind) != 0)
        j++;
    if (j == an->nk) {
        if (an->nk == BENCH_KINDS) {
            j = BENCH_KINDS - 1;
            snprintf(an->k[j].name, sizeof an->k[j].name, "other");
        } else {
            snprintf(an->k[j].name, sizeof an->k[j].name, "%s", kind);
            an->nk++;
        }
    }
    if (a->accepted)
        an->k[j].accepted++;
    else
        an->k[j].rejected++;
    const int cyl = a->limiting >= 0 ? engine_state_cylinder(a->m, a->limiting) : -1;
    if (a->limiting >= 0 && cyl < 0)
        an->held_engine++;
    if (cyl >= 0) {
        const double loc = engine_local_angle(a->m, cyl, a->phi);
        int li = (int)(loc / TD_4PI * BENCH_LOCAL);
        li = li < 0 ? 0 : li >= BENCH_LOCAL ? BENCH_LOCAL - 1 : li;
        an->k[j].at[li]++;
        an->at[li]++;
    }
}

static int by_accepted(const void *pa, const void *pb)
{
    const bench_kind *a = pa, *b = pb;
    const long x = a->accepted + a->rejected, y = b->accepted + b->rejected;
    return (x < y) - (x > y);
}

td_status bench_steps(const model *m, const char *const *sets, size_t n, int cycles,
                      bench_anatomy *out, td_error *err)
{
    memset(out, 0, sizeof *out);
    td_status st = timed_run(m, sets, n, cycles, on_attempt, out, &out->run, NULL, NULL, err);
    if (st)
        return st;
    qsort(out->k, (size_t)out->nk, sizeof out->k[0], by_accepted);
    return TD_OK;
}

static td_status timed_run(const model *m, const char *const *sets, size_t n, int cycles,
                           sim_attempt_fn on_attempt_fn, void *attempt_ctx, bench_stats *out,
                           record_cycle **rows, int *nrows, td_error *err)
{
    memset(out, 0, sizeof *out);
    char ncyc[64];
    const char *all[64];
    size_t k = 0;
    for (size_t i = 0; i < n && k < 62; i++)
        all[k++] = sets[i];
    if (cycles > 0) {
        snprintf(ncyc, sizeof ncyc, "run.cycles=%d", cycles);
        all[k++] = ncyc;
    }
    all[k++] = "run.until_periodic=false";
    const model_run_opts ro = {.sets = all, .nsets = k, .label = "bench",
                               .sim = {.time_rhs = 1, .keep_rows = rows != NULL,
                                       .on_attempt = on_attempt_fn, .attempt_ctx = attempt_ctx}};
    sim_result r;
    const double t0 = now_s();
    td_status st = model_run(m, &ro, &r, err);
    if (st)
        return st;
    out->wall_total = now_s() - t0;
    const record_summary *s = &r.summary;
    out->wall_transient = s->wall_time;
    out->sim_time = s->sim_time;
    out->cycles = s->cycles;
    out->steady_evals = s->steady_evals;
    out->steady_residual = s->steady_evals > 0 ? s->steady_residual : 0;
    out->steps = s->steps;
    out->rhs_evals = s->rhs_evals;
    out->rhs_time = s->rhs_time;
    struct rusage ru;
    if (getrusage(RUSAGE_SELF, &ru) == 0)
        out->max_rss_kb = ru.ru_maxrss;
    if (rows) {
        *rows = r.rows;
        *nrows = r.nrows;
        r.rows = NULL;
    }
    sim_result_free(&r);
    return TD_OK;
}

/* 1 for the columns a deviation is not measured on (flags, a difference quantity). */
static int skipped(const char *name)
{
    return strstr(name, "map_flags") || strcmp(name, "accel_rad_s2") == 0 ||
           strcmp(name, "t_s") == 0;
}

void bench_deviation_of(const record_cycle *a, const record_cycle *ref, int n,
                        bench_deviation *out)
{
    memset(out, 0, sizeof *out);
    size_t nc;
    const record_col *cols = record_columns(RECORD_CYCLE, &nc);
    for (size_t c = 0; c < nc; c++) {
        if (skipped(cols[c].name))
            continue;
        const int ncyl = cols[c].get_cyl ? ref[0].n_cyl : 1;
        /* events located between integrator points (angles, the ignition delay): apart */
        const int is_deg = strstr(cols[c].name, "_deg") != NULL;
        const int is_ms = strcmp(cols[c].unit, "ms") == 0;
        for (int k = 0; k < ncyl; k++) {
            const int cyl = cols[c].get_cyl ? k : -1;
            double big = 0;
            for (int i = 0; i < n; i++) {
                const double v = fabs(record_cycle_value(&cols[c], &ref[i], cyl));
                if (isfinite(v) && v > big)
                    big = v;
            }
            for (int i = 0; i < n; i++) {
                const double x = record_cycle_value(&cols[c], &a[i], cyl);
                const double r = record_cycle_value(&cols[c], &ref[i], cyl);
                if (!isfinite(x) || !isfinite(r))
                    continue;
                double *worst = is_deg ? &out->deg : is_ms ? &out->ms : &out->rel;
                const double d = is_deg || is_ms
                                     ? fabs(x - r)
                                     : fabs(x - r) / fmax(fabs(r), BENCH_FLOOR * big);
                if (d > *worst) {
                    *worst = d;
                    char *where = is_deg ? out->deg_column : is_ms ? out->ms_column : out->column;
                    record_col_name(&cols[c], cyl, where, sizeof out->column);
                    if (!is_deg && !is_ms)
                        out->cycle = a[i].cycle;
                }
            }
        }
    }
}

td_status bench_steady(const model *m, const char *neighbour, int *cold, int *warm, int *plain,
                       td_error *err)
{
    sim_result r;
    model_run_opts ro = {.mode = MODEL_STEADY, .label = "bench"};
    td_status st = model_run(m, &ro, &r, err);
    if (st)
        return st;
    *cold = r.summary.steady_evals;
    sim_result_free(&r);
    const char *nb[] = {neighbour};
    model_run_opts rn = {.mode = MODEL_STEADY, .sets = nb, .nsets = 1, .label = "bench",
                         .sim = {.keep_state = 1}};
    sim_result rs;
    if ((st = model_run(m, &rn, &rs, err)))
        return st;
    model_run_opts rw = {.mode = MODEL_STEADY, .label = "bench", .sim = {.warm = rs.state}};
    st = model_run(m, &rw, &r, err);
    sim_result_free(&rs);
    if (st)
        return st;
    *warm = r.summary.steady_evals;
    sim_result_free(&r);
    const char *pl[] = {"steady.method=plain", "steady.max_cycles=2000"};
    model_run_opts rp = {.mode = MODEL_STEADY, .sets = pl, .nsets = 2, .label = "bench"};
    if ((st = model_run(m, &rp, &r, err)))
        return st;
    *plain = r.summary.steady_evals;
    sim_result_free(&r);
    return TD_OK;
}
