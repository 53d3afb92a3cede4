/* cmp_ and tdsim compare: the model against measurements.
 *
 *  - The model compared with its own output (a fired DI cylinder's pressure trace written as an
 *    indicating system would, two steady points, its per-cycle series) gives zero residuals,
 *    zero feature differences and chi^2 = 0, whatever the number of threads.
 *  - Overrides by name reach both sides: a measurement's tdc_shift_deg (what a calibration
 *    fits) moves the measured trace, a model constant moves the model; keys that decide how a
 *    file is read are refused.
 *  - Bad input exits 2 with FILE:LINE and writes nothing: a points file with a typo'd column,
 *    a trace of a 719.8 deg cycle, a trace with NaN, a point the engine cannot reach.
 *  - The command writes every file it promises (compare.csv's columns, features.csv, the
 *    residuals, the processed traces, report.html) and prints the worst entries. */
#include "tdtest.h"
#include "tdcli.h"
#include "tdcase.h"
#include "tdcmp.h"

#include "tdsim/cfg.h"
#include "tdsim/cli.h"
#include "tdsim/cmp.h"
#include "tdsim/csv.h"
#include "tdsim/meas.h"
#include "tdsim/units.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static char dir[64];   /* scratch */
static char root[1024];

/* ---------------------------------------------------------------- the model's own data */

typedef struct rows_obs {
    double theta[4096], p[4096];
    int n, row;
    double ptheta[4096], pp[4096];
    int pn;
} rows_obs;

static td_status on_sample(void *ctx, const record_sample *s, td_error *err)
{
    (void)err;
    rows_obs *o = ctx;
    if (s->cycle != o->row) { /* keep this row and the one before */
        memcpy(o->ptheta, o->theta, sizeof o->theta);
        memcpy(o->pp, o->p, sizeof o->p);
        o->pn = o->n;
        o->n = 0;
        o->row = s->cycle;
    }
    if (o->n < 4096) {
        o->theta[o->n] = engine_local_angle(s->m, 0, s->phi);
        o->p[o->n++] = s->ws->co[0].p_mc;
    }
    return TD_OK;
}

/* Run the DI cylinder with overrides; its rows (and with traces its last complete cycle). */
static void run_di(const char *const *sets, size_t n, int traces, sim_result *r, rows_obs *o)
{
    const record_observer obs = {.ctx = o, .sample = on_sample};
    sim_options so = {.keep_rows = 1, .traces = traces, .observer = traces ? &obs : NULL};
    if (o)
        o->row = -1;
    td_error err;
    assert_ok(tdcase_run("cases/single_cylinder_di.ini", sets, n, MODEL_TRANSIENT, &so, r, &err),
              &err);
    if (o && o->n != 1440) { /* the run began a row it did not finish */
        memcpy(o->theta, o->ptheta, sizeof o->theta);
        memcpy(o->p, o->pp, sizeof o->p);
        o->n = o->pn;
    }
}

static const char *cols[] = {"pmax_bar", "imep_bar", "T_exh_K", "fuel_mg", "pmax_angle_deg_cyl1",
                             "burned_mg_cyl1"};
#define NCOLS (sizeof cols / sizeof cols[0])

static double col_value(const record_cycle *row, const char *name)
{
    int cyl;
    const record_col *c = record_find(RECORD_CYCLE, name, 1, &cyl);
    assert_non_null(c);
    return record_cycle_value(c, row, cyl);
}

static void write_own_data(void)
{
    char path[512];
    /* the trace at 0.5 deg, two identical cycles, tabs, a header, file angles 0..719.5 with
     * firing TDC at 360 */
    static rows_obs o;
    const char *tsets[] = {"run.trace_step_deg=0.5"};
    sim_result r;
    run_di(tsets, 1, 1, &r, &o);
    assert_int_equal(o.n, 1440);
    snprintf(path, sizeof path, "%s/trace.txt", dir);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "deg\tc1\tc2\n");
    for (int i = 0; i < 1440; i++) {
        const double want = (i * 0.5 - 360) * TD_DEG; /* the file's angle i*0.5 is 360 + true */
        int k = 0;
        for (int j = 0; j < o.n; j++) {
            double d = o.theta[j] - want;
            d -= TD_4PI * floor(d / TD_4PI + 0.5);
            if (fabs(d) < 1e-6)
                k = j;
        }
        fprintf(f, "%.1f\t%.9g\t%.9g\n", i * 0.5, o.p[k] / TD_BAR, o.p[k] / TD_BAR);
    }
    fclose(f);
    /* the per-cycle series of the case's own run */
    snprintf(path, sizeof path, "%s/cycles.csv", dir);
    f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "cycle");
    for (size_t k = 0; k < NCOLS; k++)
        fprintf(f, ",%s", cols[k]);
    fprintf(f, "\n");
    for (int i = 0; i < r.nrows; i++) {
        fprintf(f, "%d", r.rows[i].cycle);
        for (size_t k = 0; k < NCOLS; k++)
            fprintf(f, ",%.12g", col_value(&r.rows[i], cols[k]));
        fprintf(f, "\n");
    }
    fclose(f);
    sim_result_free(&r);
    /* two points: speed and fuel as inputs, the last cycle of each run (the case has no
     * steady-state search: it runs until periodic) */
    snprintf(path, sizeof path, "%s/points.txt", dir);
    f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "point speed_rpm injection.mass_mg");
    for (size_t k = 0; k < NCOLS; k++)
        fprintf(f, " %s", cols[k]);
    fprintf(f, "\n");
    const double speed[2] = {1437.5, 1262.5}, fuel[2] = {187.25, 143.5};
    for (int p = 0; p < 2; p++) {
        char s1[64], s2[64];
        snprintf(s1, sizeof s1, "operating.speed_rpm=%.10g", speed[p]);
        snprintf(s2, sizeof s2, "injection.mass_mg=%.10g", fuel[p]);
        const char *sets[] = {s1, s2};
        run_di(sets, 2, 0, &r, NULL);
        fprintf(f, "P%d %.10g %.10g", p + 1, speed[p], fuel[p]);
        for (size_t k = 0; k < NCOLS; k++)
            fprintf(f, " %.12g", col_value(&r.rows[r.nrows - 1], cols[k]));
        fprintf(f, "\n");
        sim_result_free(&r);
    }
    fclose(f);
    /* the case */
    snprintf(path, sizeof path, "%s/own.ini", dir);
    f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "include = %s/cases/single_cylinder_di.ini\n[case]\nname = own\n"
               "[measurement.fired]\nfile = trace.txt\nkind = trace\nangle_origin_deg = 360\n"
               "sigma.p_bar = 0.05\n"
               "[measurement.pts]\nfile = points.txt\nkind = points\n"
               "inputs = speed_rpm, injection.mass_mg\nsigma.pmax_bar = 0.8\n"
               "sigma_rel.T_exh_K = 0.01\n"
               "[measurement.series]\nfile = cycles.csv\nkind = cycles\nsigma.imep_bar = 0.1\n",
            root);
    fclose(f);
}

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "/tmp/tdsim_test_compare_XXXXXX");
    if (!getcwd(root, sizeof root) || !mkdtemp(dir))
        return -1;
    write_own_data();
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* Load the scratch case name into a block and build its model and comparison. */
typedef tdcmp_loaded loaded;

static void load(const char *name, loaded *L)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    td_error err;
    assert_ok(tdcmp_load(path, L, &err), &err);
}

#define unload tdcmp_unload

/* ---------------------------------------------------------------- the tests */

/* The model against its own output: every residual is the rounding of the files (9 and 12
 * significant digits), every feature the same. */
static void test_model_against_itself(void **state)
{
    (void)state;
    loaded L;
    load("own.ini", &L);
    cmp_result r1, r2;
    td_error err;
    cmp_options o = {.jobs = 1};
    assert_ok(cmp_evaluate(L.cm, &o, &r1, &err), &err);
    assert_int_equal(r1.nmeas, 3);
    assert_int_equal(r1.runs, 4); /* the trace, the series, two points */
    assert_true(r1.nres > 1440 + 2 * NCOLS);
    for (size_t i = 0; i < r1.nres; i++) {
        const cmp_residual *x = &r1.res[i];
        if (!(fabs(x->value) <= 1e-7 * (1 + fabs(x->measured))))
            fail_msg("residual %zu (%s %s at %g): measured %.12g, model %.12g", i,
                     r1.ent[x->entry].channel, r1.ent[x->entry].window, x->x, x->measured,
                     x->model);
    }
    for (size_t i = 0; i < r1.nfeat; i++) {
        const cmp_feature *f = &r1.feat[i];
        if (isnan(f->model))
            continue; /* the measured-only ones (COV) */
        if (!(fabs(f->difference) <= 1e-5 * (1 + fabs(f->measured))))
            fail_msg("feature %s: measured %.10g, model %.10g", f->name, f->measured, f->model);
    }
    assert_true(r1.chi2 < 1e-6);
    /* the values with a sigma: the trace, pmax and T_exh of both points, imep of each cycle */
    assert_int_equal(r1.n_sigma, 1440 + 2 + 2 + r1.m[2].nrows);
    /* shares add up to 100 % over the disjoint entries */
    double share = 0;
    for (size_t k = 0; k < r1.nrank; k++)
        share += r1.ent[r1.rank[k]].share_pct;
    assert_abs(share, 100, 1e-9);
    /* the same on two threads, value for value */
    o.jobs = 2;
    assert_ok(cmp_evaluate(L.cm, &o, &r2, &err), &err);
    assert_int_equal(r2.nres, r1.nres);
    for (size_t i = 0; i < r1.nres; i++)
        assert_true(r1.res[i].model == r2.res[i].model);
    cmp_result_free(&r1);
    cmp_result_free(&r2);
    unload(&L);
}

/* The entry of measurement mi, channel and window; its index or fails. */
static const cmp_entry *entry(const cmp_result *r, int mi, const char *ch, const char *win)
{
    for (size_t i = 0; i < r->nent; i++)
        if (r->ent[i].meas == mi && strcmp(r->ent[i].channel, ch) == 0 &&
            strcmp(r->ent[i].window, win) == 0)
            return &r->ent[i];
    fail_msg("no entry %s %s", ch, win);
    return NULL;
}

/* Overrides by name reach the measurement side and the model side. */
static void test_overrides_by_name(void **state)
{
    (void)state;
    loaded L;
    load("own.ini", &L);
    td_error err;
    cmp_result r;
    /* a shift of the measured trace: its pressure moves against the model around TDC */
    const model_value v1[] = {{"measurement.fired.tdc_shift_deg", 0.625}};
    cmp_options o = {.values = v1, .nvalues = 1};
    assert_ok(cmp_evaluate(L.cm, &o, &r, &err), &err);
    assert_abs(r.m[0].tr.meas.tdc_shift / TD_DEG, 0.625, 1e-12);
    const cmp_entry *e = entry(&r, 0, "p_bar", "combustion");
    assert_true(e->rmse > 1);     /* bar: 0.6 deg near TDC of a 127 bar peak */
    assert_true(entry(&r, 1, "pmax_bar", "points")->rmse < 1e-6); /* the model did not move */
    const double chi_shift = r.chi2;
    cmp_result_free(&r);
    /* the sigma of the trace by text: chi^2 of the trace falls by (0.05 / 0.1)^2 */
    const char *s1[] = {"measurement.fired.sigma.p_bar=0.1",
                        "measurement.fired.tdc_shift_deg = 0.625"};
    o = (cmp_options){.sets = s1, .nsets = 2};
    assert_ok(cmp_evaluate(L.cm, &o, &r, &err), &err);
    assert_rel(entry(&r, 0, "p_bar", "whole")->chi2 * 4, chi_shift, 1e-3);
    cmp_result_free(&r);
    /* a transducer offset on the measured side (what a calibration fits with pegging none):
     * the measured trace rises by it everywhere, so the bias is exactly minus it */
    const model_value v0[] = {{"measurement.fired.pressure_offset_bar", 0.2375}};
    o = (cmp_options){.values = v0, .nvalues = 1};
    assert_ok(cmp_evaluate(L.cm, &o, &r, &err), &err);
    assert_abs(entry(&r, 0, "p_bar", "whole")->bias, -0.2375, 1e-6);
    assert_abs(entry(&r, 0, "p_bar", "whole")->rmse, 0.2375, 1e-6);
    cmp_result_free(&r);
    /* a model constant: both the trace and the points move */
    const model_value v2[] = {{"combustion.k1", 0.0095}};
    o = (cmp_options){.values = v2, .nvalues = 1};
    assert_ok(cmp_evaluate(L.cm, &o, &r, &err), &err);
    assert_true(entry(&r, 0, "p_bar", "combustion")->rmse > 0.1);
    assert_true(entry(&r, 1, "pmax_bar", "points")->rmse > 0.1);
    cmp_result_free(&r);
    /* what cannot be overridden, and what does not exist */
    const char *s2[] = {"measurement.fired.file=other.txt"};
    o = (cmp_options){.sets = s2, .nsets = 1};
    assert_int_equal(cmp_evaluate(L.cm, &o, &r, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "override measurement.fired.file: file decides how the file is "
                                 "read; set it in the case");
    const model_value v3[] = {{"measurement.nothere.tdc_shift_deg", 1}};
    o = (cmp_options){.values = v3, .nvalues = 1};
    assert_int_equal(cmp_evaluate(L.cm, &o, &r, &err), TD_ERR_INPUT);
    assert_non_null(strstr(err.msg, "override measurement.nothere.tdc_shift_deg: no such"));
    const model_value v4[] = {{"measurement.fired.tdc_shift_deg", 45}};
    o = (cmp_options){.values = v4, .nvalues = 1};
    assert_int_equal(cmp_evaluate(L.cm, &o, &r, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "override measurement.fired.tdc_shift_deg: must be in [-30, "
                                 "30], got 45");
    const model_value v5[] = {{"combustion.k_one", 1}};
    o = (cmp_options){.values = v5, .nvalues = 1};
    assert_int_equal(cmp_evaluate(L.cm, &o, &r, &err), TD_ERR_INPUT);
    assert_non_null(strstr(err.msg, "combustion.k_one: unknown parameter"));
    unload(&L);
}

static int exists(const char *d, const char *name)
{
    char p[600];
    snprintf(p, sizeof p, "%s/%s", d, name);
    struct stat sb;
    return stat(p, &sb) == 0;
}

/* The command: its files, their columns, the terminal summary. */
static void test_command_files(void **state)
{
    (void)state;
    char cas[512], out[512];
    snprintf(cas, sizeof cas, "%s/own.ini", dir);
    snprintf(out, sizeof out, "%s/out_own", dir);
    cli_res r;
    const char *argv[] = {"tdsim", "compare", cas, "--out", out, "-j", "2", "--no-plots",
                          "--quiet"};
    cli_run(&r, 9, argv);
    if (r.rc != 0)
        fail_msg("exit %d: %s", r.rc, r.err);
    const char *files[] = {"compare.csv", "features.csv", "residuals_fired.csv",
                           "residuals_pts.csv", "residuals_series.csv", "trace_fired.csv",
                           "report.html"};
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++)
        if (!exists(out, files[i]))
            fail_msg("%s/%s was not written", out, files[i]);
    assert_false(exists(out, "compare.gp")); /* --no-plots */
    char p[600];
    snprintf(p, sizeof p, "%s/compare.csv", out);
    csv_table t;
    td_error err;
    assert_ok(csv_read(p, &t, &err), &err);
    const char *need[] = {"measurement", "channel", "window", "n", "bias", "rmse", "nrmse_pct",
                          "max_abs_error", "at", "chi2_dof"};
    for (size_t i = 0; i < sizeof need / sizeof need[0]; i++)
        assert_true(csv_col(&t, need[i]) >= 0);
    /* the trace's windows: compression, combustion, expansion, gas exchange, whole */
    int windows = 0;
    for (size_t i = 0; i < t.nrows; i++)
        windows += strcmp(csv_cell(&t, i, csv_col(&t, "measurement")), "fired") == 0;
    assert_int_equal(windows, 5);
    csv_free(&t);
    assert_non_null(strstr(r.out, "where it fails (worst first; share of the error):\n  1. "));
    assert_non_null(strstr(r.out, "files ("));
}

/* A case around one measurement section (body), for the error cases. */
static void put_case(const char *name, const char *engine_case, const char *body)
{
    char p[600];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fprintf(f, "include = %s/cases/%s\n%s", root, engine_case, body);
    fclose(f);
}

/* Run compare on scratch case name; it must exit 2 with want (after "tdsim: "; %s: the scratch
 * dir) and leave no compare.csv. */
static void expect_exit2(const char *name, const char *want)
{
    char cas[512], out[512], full[2048];
    snprintf(cas, sizeof cas, "%s/%s", dir, name);
    snprintf(out, sizeof out, "%s/out_%s", dir, name);
    cli_res r;
    const char *argv[] = {"tdsim", "compare", cas, "--out", out, "--quiet"};
    cli_run(&r, 6, argv);
    size_t k = 0;
    k += (size_t)snprintf(full, sizeof full, "tdsim: ");
    for (const char *q = want; *q && k + 1 < sizeof full; q++) {
        if (q[0] == '%' && q[1] == 's') {
            k += (size_t)snprintf(full + k, sizeof full - k, "%s", dir);
            q++;
        } else {
            full[k++] = *q;
        }
    }
    full[k] = '\0';
    assert_int_equal(r.rc, 2);
    if (!strstr(r.err, full))
        fail_msg("expected\n  %s\ngot\n  %s", full, r.err);
    assert_false(exists(out, "compare.csv")); /* nothing half-written */
}

static void test_bad_input_exits_2(void **state)
{
    (void)state;
    char p[600];
    /* a points file with a typo'd column */
    snprintf(p, sizeof p, "%s/typo.txt", dir);
    FILE *f = fopen(p, "w");
    fprintf(f, "speed_rpm injection.mass_mg pmax_baar\n1500 210 129\n");
    fclose(f);
    put_case("typo.ini", "single_cylinder_di.ini",
             "[measurement.pts]\nfile = typo.txt\nkind = points\n"
             "inputs = speed_rpm, injection.mass_mg\n");
    expect_exit2("typo.ini", "%s/typo.txt:1: column 'pmax_baar' is not a column of cycles.csv or "
                             "summary.csv; did you mean 'pmax_bar'?");
    { /* tdsim check reads the measurement files as compare does */
        char cas[512];
        snprintf(cas, sizeof cas, "%s/typo.ini", dir);
        cli_res r;
        const char *argv[] = {"tdsim", "check", cas};
        cli_run(&r, 3, argv);
        assert_int_equal(r.rc, 2);
        assert_non_null(strstr(r.err, "typo.txt:1: column 'pmax_baar' is not a column"));
    }
    /* a trace of 719.8 deg: 0.2 deg steps, one sample short */
    snprintf(p, sizeof p, "%s/short.txt", dir);
    f = fopen(p, "w");
    for (int i = 0; i < 3599; i++)
        fprintf(f, "%.1f %.4f\n", -360 + 0.2 * i, 2.5 + 0.001 * i);
    fclose(f);
    put_case("short.ini", "single_cylinder_di.ini",
             "[measurement.t]\nfile = short.txt\nkind = trace\n");
    expect_exit2("short.ini", "%s/short.txt:3599: the angles cover 719.8 deg (-360 to 359.6 in "
                              "steps of 0.2): one cycle must be 720 deg");
    /* a trace with NaN */
    snprintf(p, sizeof p, "%s/nan.txt", dir);
    f = fopen(p, "w");
    for (int i = 0; i < 720; i++)
        fprintf(f, "%d\t%s\n", -360 + i, i == 417 ? "nan" : "2.5");
    fclose(f);
    put_case("nan.ini", "single_cylinder_di.ini",
             "[measurement.t]\nfile = nan.txt\nkind = trace\n");
    expect_exit2("nan.ini", "%s/nan.txt:418: column 2: 'nan' is not a number");
    /* a point the engine cannot reach: 2600 N m is beyond the full-load torque (the search
     * gives up early here: 40 cycle evaluations instead of 300) */
    snprintf(p, sizeof p, "%s/far.txt", dir);
    f = fopen(p, "w");
    fprintf(f, "point,speed_rpm,brake_torque_Nm,boost_bar\nok,1250,760,1.2\nfar,1250,2600,2\n");
    fclose(f);
    put_case("far.ini", "load_step_10_75.ini",
             "[steady]\nmax_cycles = 40\n"
             "[measurement.pts]\nfile = far.txt\nkind = points\n"
             "inputs = speed_rpm, brake_torque_Nm\n");
    expect_exit2("far.ini", "%s/far.txt:3: point far: the model cannot reach this operating "
                            "point: ");
    /* a case without measurements */
    put_case("none.ini", "single_cylinder_di.ini", "");
    expect_exit2("none.ini", "%s/none.ini names no measurement: add a [measurement.NAME] section");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_model_against_itself),
        cmocka_unit_test(test_overrides_by_name),
        cmocka_unit_test(test_command_files),
        cmocka_unit_test(test_bad_input_exits_2),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
