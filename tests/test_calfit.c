/* calfit_ and cmp_'s memo: fitting a case's constants to data the model made from known
 * constants plus noise.
 *
 * The problems are real model problems kept cheap: the MWM cylinder alone on a dynamometer
 * (cases/single_cylinder_di.ini: fixed intake and exhaust plenums, the paper's fixed 1/4 - 1/2
 * deg steps, run until the cycle repeats: 10 - 30 ms a point), and the same cylinder governed
 * under a load step.  The data are what such a test bed would record: brake torque at points,
 * speed and rack per cycle, a cylinder-pressure trace, each with Gaussian noise of a stated
 * sigma from a seeded generator (so each test sees the same numbers on every run).
 *
 *  - The friction shortcut gives every output column of a full run to 1e-9 (the only
 *    difference is rounding: the cylinders do not depend on the friction constants here),
 *    and it runs six runs per point once, then none.
 *  - Table 1's friction constants are recovered from starts at 0.6x and 1.7x within two
 *    standard errors, and the standard errors agree with the spread of the estimates over 10
 *    noise seeds within a factor 2 (the shortcut makes the 10 fits cheap; it is exact, so the
 *    statistics are those of the model).
 *  - Two parameters that only enter as a product (friction.c4 and the valve spring force, in
 *    R5d) are reported as not identifiable with their combination; c3 and c5, which only enter
 *    as c5 + k c3 (both terms are proportional to mu omega), likewise.
 *  - Bounds are respected at every evaluation; a start at a bound works.
 *  - The same seed gives the same result with a global method (and another seed another).
 *  - The governor's a1..a5 from two load steps; Whitehouse-Way K1, K2, the activation
 *    temperature and Annand's a from three traces.
 */
#include "tdtest.h"
#include "tdcase.h"

#include "tdsim/calfit.h"
#include "tdsim/cfg.h"
#include "tdsim/cmp.h"
#include "tdsim/record.h"
#include "tdsim/units.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char dir[64];
static char root[1024];

/* Table 1 of Rakopoulos et al. (the engine file's defaults). */
static const double table1[6] = {25, 0.197, 0.03, 1.768, 2.149, 0.08};

/* ---------------------------------------------------------------- data the model makes */

/* A seeded standard normal (xorshift64*, Box-Muller). */
static double gauss(uint64_t *s)
{
    double u[2];
    for (int i = 0; i < 2; i++) {
        *s ^= *s >> 12;
        *s ^= *s << 25;
        *s ^= *s >> 27;
        u[i] = ((*s * 2685821657736338717ULL) >> 11) * (1.0 / 9007199254740992.0);
    }
    return sqrt(-2 * log(u[0] + 1e-300)) * cos(2 * TD_PI * u[1]);
}

static void put_file(const char *name, const char *text)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

/* A model handle of cases/NAME with overrides. */
static model *engine(const char *name, const char *const *sets, size_t n, td_case **c)
{
    char p[1200];
    snprintf(p, sizeof p, "%s/cases/%s", root, name);
    *c = calloc(1, sizeof **c);
    assert_non_null(*c);
    td_error err;
    /* the paper's fixed steps: the outputs a smooth function of the constants (the single
     * cylinder's adaptive default is not, to the tolerances these tests check) */
    const char *all[64];
    assert_true(n < 63);
    for (size_t i = 0; i < n; i++)
        all[i] = sets[i];
    all[n] = "solver.scheme=fixed";
    assert_ok(tdcase_load(p, all, n + 1, *c, &err), &err);
    model *m = NULL;
    assert_ok(model_create(*c, NULL, &m, &err), &err);
    return m;
}

/* The last cycle of a run of m with overrides. */
static record_cycle last_cycle(const model *m, const char *const *sets, size_t n)
{
    model_run_opts ro = {.mode = MODEL_TRANSIENT, .sets = sets, .nsets = n,
                         .sim = {.keep_rows = 1}};
    sim_result r;
    td_error err;
    assert_ok(model_run(m, &ro, &r, &err), &err);
    assert_true(r.nrows > 0);
    record_cycle c = r.rows[r.nrows - 1];
    sim_result_free(&r);
    return c;
}

static double col(const record_cycle *r, const char *name)
{
    int cyl;
    const record_col *c = record_find(RECORD_CYCLE, name, r->n_cyl, &cyl);
    assert_non_null(c);
    return record_cycle_value(c, r, cyl);
}

/* The dynamometer points: speed x fuel x the test cell's intake pressure (the exhaust throttled
 * to 0.2 bar below it): 12 points that tell the friction terms apart as well as torques can
 * (R5a-f: omega^0.5, omega^0, omega^-0.5 and omega scale them, the cylinder pressure weighs
 * c1, c2 and c6 differently); the condition number of the column-scaled J^T J is ~3e4. */
static const double dyno_speed[] = {600, 1500, 2600};
static const double dyno_fuel[] = {0, 200};
static const double dyno_pin[] = {1.3, 2.6};
#define NSPEED 3
#define NFUEL 2
#define NPIN 2
#define NDYNO (NSPEED * NFUEL * NPIN)

static void dyno_point(int i, double *speed, double *fuel, double *pin)
{
    *speed = dyno_speed[i / (NFUEL * NPIN)];
    *fuel = dyno_fuel[(i / NPIN) % NFUEL];
    *pin = dyno_pin[i % NPIN];
}

/* The brake torque of every dynamometer point for friction constants c. */
static void dyno_torques(const model *m, const double *c, double *T)
{
    for (int i = 0; i < NDYNO; i++) {
        double speed, fuel, pin;
        dyno_point(i, &speed, &fuel, &pin);
        char s[10][64];
        snprintf(s[0], 64, "operating.speed_rpm=%g", speed);
        snprintf(s[1], 64, "injection.mass_mg=%g", fuel);
        snprintf(s[2], 64, "plenum.intake_pressure_bar=%g", pin);
        snprintf(s[3], 64, "plenum.exhaust_pressure_bar=%g", pin - 0.2);
        for (int f = 0; f < 6; f++)
            snprintf(s[4 + f], 64, "friction.c%d=%.12g", f + 1, c[f]);
        const char *sets[10];
        for (int j = 0; j < 10; j++)
            sets[j] = s[j];
        const record_cycle r = last_cycle(m, sets, 10);
        T[i] = r.brake_torque;
    }
}

/* Write name: the points with the torques T plus noise of sigma (seed). */
static void write_dyno(const char *name, const double *T, double sigma, uint64_t seed)
{
    char text[4096];
    size_t k = 0;
    k += (size_t)snprintf(text + k, sizeof text - k, "point speed_rpm injection.mass_mg "
                          "plenum.intake_pressure_bar plenum.exhaust_pressure_bar "
                          "brake_torque_Nm\n");
    uint64_t s = seed * 0x9E3779B97F4A7C15ULL + 12345;
    for (int i = 0; i < NDYNO; i++) {
        double speed, fuel, pin;
        dyno_point(i, &speed, &fuel, &pin);
        k += (size_t)snprintf(text + k, sizeof text - k, "P%d %g %g %g %g %.8f\n", i + 1, speed,
                              fuel, pin, pin - 0.2, T[i] + sigma * gauss(&s));
    }
    put_file(name, text);
}

#define DYNO_INPUTS "speed_rpm, injection.mass_mg, plenum.intake_pressure_bar, " \
                    "plenum.exhaust_pressure_bar"

/* A case on the single DI cylinder with a points measurement file (its input columns) and more
 * text. */
static void write_dyno_case(const char *name, const char *file, const char *inputs, double sigma,
                            const char *more)
{
    char text[8192];
    snprintf(text, sizeof text,
             "include = %s/cases/single_cylinder_di.ini\n[solver]\nscheme = fixed\n"
             "[measurement.dyno]\nfile = %s\nkind = points\ninputs = %s\n"
             "sigma.brake_torque_Nm = %g\n%s",
             root, file, inputs, sigma, more);
    put_file(name, text);
}

/* ---------------------------------------------------------------- loading a case */

typedef struct loaded {
    calfit_case *cc;
    cfg *c;
    model *m;
} loaded;

static void load(const char *name, const char *const *sets, size_t n, loaded *L)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    L->cc = calloc(1, sizeof *L->cc);
    assert_non_null(L->cc);
    param_registry reg;
    calfit_case_registry(&reg);
    td_error err;
    assert_ok(cfg_load(path, sets, n, L->cc, reg.b, reg.n, &L->c, &err), &err);
    assert_ok(model_create(&L->cc->mc.sc.c, L->c, &L->m, &err), &err);
}

static void unload(loaded *L)
{
    model_free(L->m);
    cfg_free(L->c);
    free(L->cc);
}

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "/tmp/tdsim_test_calfit_XXXXXX");
    if (!getcwd(root, sizeof root) || !mkdtemp(dir))
        return -1;
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* ---------------------------------------------------------------- the friction shortcut */

/* Every output column of the record table at two fired points, as a points file (its values do
 * not matter here: the test compares the model's side), and the case's own transient. */
static void write_all_columns(const model *m)
{
    size_t nc;
    const record_col *cols = record_columns(RECORD_CYCLE, &nc);
    char *text = malloc(1 << 16);
    assert_non_null(text);
    size_t k = (size_t)snprintf(text, 1 << 16, "point speed_rpm injection.mass_mg");
    const double speed[2] = {1130, 1870}, fuel[2] = {115, 205};
    record_cycle r[2];
    for (int p = 0; p < 2; p++) {
        char s1[64], s2[64];
        snprintf(s1, sizeof s1, "operating.speed_rpm=%g", speed[p]);
        snprintf(s2, sizeof s2, "injection.mass_mg=%g", fuel[p]);
        const char *sets[] = {s1, s2};
        r[p] = last_cycle(m, sets, 2);
    }
    int used[256] = {0};
    for (size_t i = 0; i < nc && i < 256; i++) {
        char name[PARAM_NAME_MAX];
        record_col_name(&cols[i], cols[i].get_cyl ? 0 : -1, name, sizeof name);
        used[i] = isfinite(col(&r[0], name)) && isfinite(col(&r[1], name)) &&
                  strcmp(name, "speed_rpm") != 0;
        if (used[i])
            k += (size_t)snprintf(text + k, (1 << 16) - k, " %s", name);
    }
    k += (size_t)snprintf(text + k, (1 << 16) - k, "\n");
    for (int p = 0; p < 2; p++) {
        k += (size_t)snprintf(text + k, (1 << 16) - k, "P%d %g %g", p + 1, speed[p], fuel[p]);
        for (size_t i = 0; i < nc && i < 256; i++) {
            char name[PARAM_NAME_MAX];
            record_col_name(&cols[i], cols[i].get_cyl ? 0 : -1, name, sizeof name);
            if (used[i])
                k += (size_t)snprintf(text + k, (1 << 16) - k, " %.10g", col(&r[p], name));
        }
        k += (size_t)snprintf(text + k, (1 << 16) - k, "\n");
    }
    put_file("all_columns.txt", text);
    const char *sets[] = {"run.until_periodic=false", "run.cycles=3"};
    model_run_opts ro = {.mode = MODEL_TRANSIENT, .sets = sets, .nsets = 2,
                         .sim = {.keep_rows = 1}};
    sim_result rr;
    td_error err;
    assert_ok(model_run(m, &ro, &rr, &err), &err);
    k = (size_t)snprintf(text, 1 << 16, "cycle,brake_torque_Nm,bsfc_g_kWh\n");
    for (int i = 0; i < rr.nrows; i++)
        k += (size_t)snprintf(text + k, (1 << 16) - k, "%d,%.10g,%.10g\n", rr.rows[i].cycle,
                              col(&rr.rows[i], "brake_torque_Nm"), col(&rr.rows[i], "bsfc_g_kWh"));
    sim_result_free(&rr);
    put_file("all_cycles.csv", text);
    free(text);
}

static void friction_values(model_value *v, const double *c)
{
    static const char *const keys[6] = {"friction.c1", "friction.c2", "friction.c3",
                                        "friction.c4", "friction.c5", "friction.c6"};
    for (int f = 0; f < 6; f++)
        v[f] = (model_value){keys[f], c[f]};
}

/* What could be wrong: a friction-dependent output the shortcut leaves at the kept run's value
 * (a new column, a bsfc not recomputed), a friction term with the wrong coefficient, an output
 * of the cylinders that friction does change after all.  The shortcut and a full run are the
 * same computation up to rounding here (fixed steps, no steady-state search: the cylinders'
 * trajectory does not depend on c), so 1e-9 relative (with 1e-12 absolute for values that
 * are zero) is loose by orders of magnitude for rounding and tight for any physics. */
static void test_shortcut_equals_full_run(void **state)
{
    (void)state;
    td_case *ec;
    model *gm = engine("single_cylinder_di.ini", NULL, 0, &ec);
    write_all_columns(gm);
    model_free(gm);
    free(ec);
    char more[512];
    snprintf(more, sizeof more, "[measurement.series]\nfile = all_cycles.csv\nkind = cycles\n"
                                "sigma.brake_torque_Nm = 0.5\n"
                                "[run]\nuntil_periodic = false\ncycles = 3\n");
    write_dyno_case("shortcut.ini", "all_columns.txt", "speed_rpm, injection.mass_mg", 0.5, more);
    loaded L;
    load("shortcut.ini", NULL, 0, &L);
    td_error err;
    cmp *cm;
    assert_ok(cmp_create(&L.cc->mc, L.c, L.m, &cm, &err), &err);
    cmp_memo *memo;
    assert_ok(cmp_memo_create(cm, NULL, 1, &memo, &err), &err);
    const double a[6] = {15.2, 0.118, 0.018, 1.06, 1.29, 0.048};    /* 0.6 x Table 1 */
    const double b[6] = {42.5, 0.3349, 0.051, 3.0056, 3.6533, 0.136}; /* 1.7 x */
    model_value v[6];
    cmp_result ra, rb, rf;
    friction_values(v, a);
    cmp_options o = {.jobs = 2, .values = v, .nvalues = 6, .memo = memo};
    assert_ok(cmp_evaluate(cm, &o, &ra, &err), &err);
    assert_int_equal(ra.runs, 3); /* two points and the transient, all run */
    cmp_memo_accept(memo);
    friction_values(v, b);
    assert_ok(cmp_evaluate(cm, &o, &rb, &err), &err);
    /* the points by the shortcut (six runs each for the F_k), the transient run again */
    assert_int_equal(rb.shortcut, 2);
    assert_int_equal(rb.runs, 2 * 6 + 1);
    cmp_result_free(&rb);
    assert_ok(cmp_evaluate(cm, &o, &rb, &err), &err);
    assert_int_equal(rb.shortcut, 2);
    assert_int_equal(rb.runs, 1); /* the F_k are kept: only the transient runs */
    cmp_options full = {.jobs = 2, .values = v, .nvalues = 6};
    assert_ok(cmp_evaluate(cm, &full, &rf, &err), &err);
    assert_int_equal(rf.nres, rb.nres);
    int checked = 0, moved = 0;
    for (size_t i = 0; i < rf.nres; i++) {
        const double x = rb.res[i].model, y = rf.res[i].model;
        if (!(fabs(x - y) <= 1e-9 * fabs(y) + 1e-12))
            fail_msg("%s %s row %zu: shortcut %.15g, full run %.15g", rf.m[rf.res[i].meas].name,
                     rf.ent[rf.res[i].entry].channel, rf.res[i].item + 1, x, y);
        checked++;
        moved += fabs(ra.res[i].model - y) > 1e-6 * fabs(y) + 1e-9;
    }
    /* the friction constants did change something: torque, power, bmep, bsfc, friction (and
     * their cylinder columns) at both points and the transient's torque and bsfc rows */
    assert_true(checked > 80);
    assert_true(moved >= 2 * 7);
    cmp_memo_stats ms;
    cmp_memo_get_stats(memo, &ms);
    assert_int_equal(ms.basis_runs, 12);
    assert_int_equal(ms.shortcut, 4);
    cmp_result_free(&ra);
    cmp_result_free(&rb);
    cmp_result_free(&rf);
    cmp_memo_free(memo);
    cmp_free(cm);
    unload(&L);
}

/* ---------------------------------------------------------------- friction from the points */

#define NSEEDS 10
#define DYNO_SIGMA 0.1 /* N m: a torque flange of 0.05 % of the cylinder's 200 N m */

/* The fit of c1, c2, c4, c5, c6 (c3 stays at Table 1: see the next test for why c3 and c5
 * cannot both be fitted from torques) to the points of one noise seed, from start x start. */
static void fit_friction(const double *T, uint64_t seed, double start, double *x, double *se,
                         double *chi2_dof, int *evals)
{
    char file[64], name[64], more[2048];
    snprintf(file, sizeof file, "dyno_%d.txt", (int)seed);
    snprintf(name, sizeof name, "dyno_%d_%g.ini", (int)seed, start);
    write_dyno(file, T, DYNO_SIGMA, seed);
    snprintf(more, sizeof more,
             "[friction]\nc1 = %.10g\nc2 = %.10g\nc4 = %.10g\nc5 = %.10g\nc6 = %.10g\n"
             "[calibrate]\nparams = friction.c1 friction.c2 friction.c4 friction.c5 friction.c6\n"
             "bounds.friction.c1 = 1 100\nbounds.friction.c2 = 0.005 1\n"
             "bounds.friction.c4 = 0.05 10\nbounds.friction.c5 = 0.05 10\n"
             "bounds.friction.c6 = 0.002 0.5\nxtol_rel = 1e-7\nmaxeval = 400\n",
             start * table1[0], start * table1[1], start * table1[3], start * table1[4],
             start * table1[5]);
    write_dyno_case(name, file, DYNO_INPUTS, DYNO_SIGMA, more);
    loaded L;
    load(name, NULL, 0, &L);
    calfit *f;
    td_error err;
    const calfit_options o = {.jobs = 2};
    assert_ok(calfit_create(L.cc, L.c, L.m, &o, &f, &err), &err);
    assert_ok(calfit_run(f, NULL, &err), &err);
    const calib_result *r = calfit_result(f);
    assert_true(r->have_stats);
    for (size_t j = 0; j < 5; j++) {
        x[j] = r->x[j];
        se[j] = r->std_error[j];
    }
    *chi2_dof = r->chi2 / r->dof;
    *evals = r->evaluations;
    cmp_memo_stats ms;
    calfit_memo_stats(f, &ms);
    /* the points ran for the start and for the F_k only: the fit itself is the shortcut's */
    assert_true(ms.runs <= NDYNO * (1 + 6));
    calfit_free(f);
    unload(&L);
}

/* What could be wrong: an optimiser that stops short (the two starts would disagree), standard
 * errors that do not mean what they say (too small: the spread over seeds exceeds them; too
 * large: it falls short), a residual scaled by sigma twice or not at all (chi^2/dof far from 1).
 * The problem is linear in the constants, so the estimates are normal with the covariance the
 * Jacobian gives: each within 2 se of the truth happens with 95 % probability per parameter,
 * and the sample standard deviation of 10 seeds lies within a factor 2 of sigma with
 * probability 0.97 (chi-square with 9 degrees of freedom); the seeds are fixed, so the outcome
 * is too.  The two starts reach the same minimum to 1 % of a standard error (xtol_rel 1e-7). */
static void test_friction_recovered_with_standard_errors(void **state)
{
    (void)state;
    td_case *ec;
    model *gm = engine("single_cylinder_di.ini", NULL, 0, &ec);
    double T[NDYNO];
    dyno_torques(gm, table1, T);
    model_free(gm);
    free(ec);
    const int idx[5] = {0, 1, 3, 4, 5};
    double x[NSEEDS][5], se[NSEEDS][5], chi[NSEEDS];
    int ev;
    for (int s = 0; s < NSEEDS; s++)
        fit_friction(T, (uint64_t)s + 1, 0.6, x[s], se[s], &chi[s], &ev);
    double x17[5], se17[5], chi17;
    fit_friction(T, 1, 1.7, x17, se17, &chi17, &ev);
    for (int j = 0; j < 5; j++) {
        const double truth = table1[idx[j]];
        if (!(fabs(x[0][j] - truth) <= 2 * se[0][j]) || !(fabs(x17[j] - truth) <= 2 * se17[j]))
            fail_msg("c%d: %.6g (from 0.6x) and %.6g (from 1.7x) +- %.3g, Table 1 %.6g",
                     idx[j] + 1, x[0][j], x17[j], se[0][j], truth);
        assert_abs(x17[j], x[0][j], 0.01 * se[0][j]);
        double m = 0, v = 0, sem = 0;
        for (int s = 0; s < NSEEDS; s++) {
            m += x[s][j] / NSEEDS;
            sem += se[s][j] / NSEEDS;
        }
        for (int s = 0; s < NSEEDS; s++)
            v += (x[s][j] - m) * (x[s][j] - m) / (NSEEDS - 1);
        const double spread = sqrt(v);
        print_message("c%d: Table 1 %.5g, mean over %d seeds %.5g, spread %.3g, standard error "
                      "%.3g (ratio %.2f)\n", idx[j] + 1, truth, NSEEDS, m, spread, sem,
                      spread / sem);
        assert_between(spread / sem, 0.5, 2.0);
    }
    /* chi^2/dof of a correct model: mean 1, standard deviation sqrt(2/4) over 4 dof */
    double cm = 0;
    for (int s = 0; s < NSEEDS; s++)
        cm += chi[s] / NSEEDS;
    assert_between(cm, 0.5, 1.6);
}

/* ---------------------------------------------------------------- what the data cannot tell */

/* Fit params (with more [calibrate] text) to the torques T of seed 1; returns the calfit. */
static calfit *fit_pair(const double *T, const char *name, const char *params, const char *more,
                        loaded *L)
{
    char file[80], text[4096];
    snprintf(file, sizeof file, "%s.txt", name);
    write_dyno(file, T, DYNO_SIGMA, 1);
    snprintf(text, sizeof text, "[calibrate]\nparams = %s\n%s", params, more);
    char ini[80];
    snprintf(ini, sizeof ini, "%s.ini", name);
    write_dyno_case(ini, file, DYNO_INPUTS, DYNO_SIGMA, text);
    load(ini, NULL, 0, L);
    calfit *f;
    td_error err;
    const calfit_options o = {.jobs = 2};
    assert_ok(calfit_create(L->cc, L->c, L->m, &o, &f, &err), &err);
    assert_ok(calfit_run(f, NULL, &err), &err);
    assert_true(calfit_result(f)->have_stats);
    return f;
}

/* The one not-identifiable group of a result, with both parameters in it. */
static const calib_dependency *only_dependency(const calib_result *r)
{
    assert_int_equal(r->n_unidentifiable, 1);
    const calib_dependency *d = &r->dependencies[0];
    assert_false(d->identifiable);
    assert_int_equal(d->n_params, 2);
    assert_true(d->involved[0] && d->involved[1]);
    assert_int_equal(d->n_combinations, 1);
    return d;
}

/* What could be wrong: a dependency missed (noise in the Jacobian hides it, or the analysis),
 * or reported with the wrong combination.  friction.c4 and the valve spring force N_s only
 * enter as their product in R5d (N_s nowhere else), so the data fix c4 N_s: to first order
 * N_s dc4 + c4 dN_s, coefficients in the ratio N_s : c4 (300 : 1.768) — checked to 1 %, the
 * linearisation over the Jacobian's 1 % steps.  c3 and c5 enter (R5c, R5e: both proportional
 * to mu omega at every crank angle) as c5 + k c3, k the ratio of the two terms' torques per
 * unit constant, computed here from two runs with c = e3 and c = e5: 0.1 %, since the
 * shortcut's Jacobian is exact. */
static void test_products_and_sums_not_identifiable(void **state)
{
    (void)state;
    td_case *ec;
    model *gm = engine("single_cylinder_di.ini", NULL, 0, &ec);
    double T[NDYNO];
    dyno_torques(gm, table1, T);
    const double e3[6] = {0, 0, 1, 0, 0, 0}, e5[6] = {0, 0, 0, 0, 1, 0};
    double T3[NDYNO], T5[NDYNO], T0[NDYNO];
    const double zero[6] = {0};
    dyno_torques(gm, e3, T3);
    dyno_torques(gm, e5, T5);
    dyno_torques(gm, zero, T0);
    model_free(gm);
    free(ec);
    const double k = (T0[0] - T3[0]) / (T0[0] - T5[0]); /* friction torque per unit c3 / c5 */
    loaded L;
    calfit *f = fit_pair(T, "prod", "friction.c4 friction.valve_spring_N",
                         "bounds.friction.c4 = 0.5 5\nscale.friction.c4 = log\n"
                         "bounds.friction.valve_spring_N = 100 900\n"
                         "scale.friction.valve_spring_N = log\n", &L);
    const calib_result *r = calfit_result(f);
    const calib_dependency *d = only_dependency(r);
    const double ratio = d->combinations[0] / d->combinations[1];
    print_message("c4 x N_s: %s (coefficients %.6g : %.6g; c4 N_s = %.6g, Table 1 %.6g)\n",
                  d->text, d->combinations[0], d->combinations[1], r->x[0] * r->x[1],
                  1.768 * 300);
    assert_rel(ratio, r->x[1] / r->x[0], 0.01);
    assert_rel(r->x[0] * r->x[1], 1.768 * 300, 0.05); /* what the data do determine */
    assert_non_null(strstr(d->text, "friction.c4"));
    assert_non_null(strstr(d->text, "friction.valve_spring_N"));
    calfit_free(f);
    unload(&L);
    f = fit_pair(T, "sum", "friction.c3 friction.c5",
                 "bounds.friction.c3 = 0 0.3\nbounds.friction.c5 = 0 10\n", &L);
    r = calfit_result(f);
    d = only_dependency(r);
    print_message("c3, c5: %s (k from two runs %.6g)\n", d->text, k);
    assert_true(d->zero); /* exactly collinear: a zero eigenvalue */
    assert_rel(d->combinations[0] / d->combinations[1], k, 1e-3);
    assert_rel(r->x[1] + k * r->x[0], table1[4] + k * table1[2], 0.02);
    calfit_free(f);
    unload(&L);
}

/* ---------------------------------------------------------------- bounds, seeds */

/* Every evaluation's parameters, as the progress callback sees them. */
typedef struct trail {
    int n;
    double x[2048][2];
    double objective[2048];
} trail;

static td_status record_trail(void *ctx, const calib_progress *p, td_error *err)
{
    (void)err;
    trail *t = ctx;
    if (t->n < 2048) {
        t->x[t->n][0] = p->x[0];
        t->x[t->n][1] = p->x[1];
        t->objective[t->n++] = p->objective;
    }
    return TD_OK;
}

/* Fit friction.c1 and c5 to seed 1's torques with the [calibrate] text more (and [friction]
 * text fric for the start) on jobs threads, recording every evaluation. */
static void fit_c1_c5(const double *T, const char *name, const char *fric, const char *more,
                      int jobs, trail *tr, double *x, double *objective)
{
    char file[80], text[4096], ini[80];
    snprintf(file, sizeof file, "%s.txt", name);
    snprintf(ini, sizeof ini, "%s.ini", name);
    write_dyno(file, T, DYNO_SIGMA, 1);
    snprintf(text, sizeof text, "[friction]\n%s\n[calibrate]\nparams = friction.c1 friction.c5\n"
                                "%s", fric, more);
    write_dyno_case(ini, file, DYNO_INPUTS, DYNO_SIGMA, text);
    loaded L;
    load(ini, NULL, 0, &L);
    calfit *f;
    td_error err;
    memset(tr, 0, sizeof *tr);
    const calfit_options o = {.jobs = jobs, .progress = record_trail, .callback_ctx = tr};
    assert_ok(calfit_create(L.cc, L.c, L.m, &o, &f, &err), &err);
    assert_ok(calfit_run(f, NULL, &err), &err);
    const calib_result *r = calfit_result(f);
    x[0] = r->x[0];
    x[1] = r->x[1];
    *objective = r->objective;
    if (!strstr(name, "bound")) {
        calfit_free(f);
        unload(&L);
        return;
    }
    /* the bounds test: c1 ends at its lower bound (the truth, 25, lies below it) */
    assert_int_equal(r->at_bound[0], -1);
    assert_int_equal(r->at_bound[1], 0);
    calfit_free(f);
    unload(&L);
}

/* What could be wrong: an evaluation outside the box (NLopt's steps, the scattered starts), a
 * start at a bound refused or stuck there, a bound that is not reported as reached.  The
 * truth of c1 (25) lies below the box [30, 60], so the fit must end on its lower bound; c5
 * starts on its lower bound (1) and must leave it (towards 2.149, less what c1 took). */
static void test_bounds_respected_start_at_bound(void **state)
{
    (void)state;
    td_case *ec;
    model *gm = engine("single_cylinder_di.ini", NULL, 0, &ec);
    double T[NDYNO];
    dyno_torques(gm, table1, T);
    model_free(gm);
    free(ec);
    static trail tr;
    double x[2], obj;
    fit_c1_c5(T, "bound", "c1 = 45\nc5 = 1", "bounds.friction.c1 = 30 60\n"
              "bounds.friction.c5 = 1 4\nstarts = 3\nxtol_rel = 1e-6\n", 2, &tr, x, &obj);
    assert_true(tr.n > 10);
    for (int i = 0; i < tr.n; i++) {
        assert_between(tr.x[i][0], 30, 60);
        assert_between(tr.x[i][1], 1, 4);
    }
    assert_rel(x[0], 30, 1e-6);
    assert_true(x[1] > 1.01); /* c5 takes up part of c1's excess: below 2.149, above 1 */
}

/* What could be wrong: a random stage that is not seeded (or seeded from the clock), results
 * that depend on the number of threads (which job ran where, which thread's memo a warm start
 * came from).  Two runs with seed 7 must make the same evaluations bit for bit, on one thread
 * and on two; seed 8 must make others. */
static void test_same_seed_same_result(void **state)
{
    (void)state;
    td_case *ec;
    model *gm = engine("single_cylinder_di.ini", NULL, 0, &ec);
    double T[NDYNO];
    dyno_torques(gm, table1, T);
    model_free(gm);
    free(ec);
    static trail a, b, c, d;
    double xa[2], xb[2], xc[2], xd[2], oa, ob, oc, od;
    const char *more = "bounds.friction.c1 = 5 60\nbounds.friction.c5 = 0.5 6\n"
                       "global = GN_CRS2_LM\nglobal_maxeval = 60\nmaxeval = 40\nseed = 7\n";
    fit_c1_c5(T, "seed_a", "c1 = 40\nc5 = 4", more, 2, &a, xa, &oa);
    fit_c1_c5(T, "seed_b", "c1 = 40\nc5 = 4", more, 2, &b, xb, &ob);
    fit_c1_c5(T, "seed_c", "c1 = 40\nc5 = 4", more, 1, &c, xc, &oc);
    char other[512];
    snprintf(other, sizeof other, "%.*sseed = 8\n", (int)(strstr(more, "seed") - more), more);
    fit_c1_c5(T, "seed_d", "c1 = 40\nc5 = 4", other, 2, &d, xd, &od);
    assert_int_equal(a.n, b.n);
    assert_int_equal(a.n, c.n);
    assert_memory_equal(a.x, b.x, sizeof a.x[0] * (size_t)a.n);
    assert_memory_equal(a.x, c.x, sizeof a.x[0] * (size_t)a.n);
    assert_memory_equal(xa, xb, sizeof xa);
    assert_memory_equal(xa, xc, sizeof xa);
    assert_true(oa == ob && oa == oc);
    int differ = 0;
    for (int i = 1; i < a.n && i < d.n; i++)
        differ |= a.x[i][0] != d.x[i][0] || a.x[i][1] != d.x[i][1];
    assert_true(differ);
}

/* ---------------------------------------------------------------- the governor */

/* One MWM cylinder governed under a load step: the cylinder between fixed plenums, the
 * crankshaft free (a sixth of the engine's inertia), the governor (R13) moving the pump rack,
 * the load a sixth of the engine's; 10 % -> FINAL % in 0.3 s, 20 cycles, the paper's fixed
 * steps (error-controlled steps can crawl through the states a governed search tries far from
 * the optimum: the report names it). */
static const char *const gov_engine =
    "[engine]\ncylinders = 1\nfiring_order = 1\nairpath = plenum\n"
    "[plenum]\nintake_pressure_bar = 1.6\nintake_temperature_K = 320\n"
    "exhaust_pressure_bar = 1.5\nexhaust_temperature_K = 800\nexhaust_burned_fraction = 0.5\n"
    "[crank]\ninertia_kgm2 = 2.6\n[load]\nfull_torque_Nm = 253\nstart_s = 0.05\n"
    "ramp_s = 0.3\n[wall]\nmode = fixed\nT_K = 450\n[run]\ncycles = 20\n"
    "[solver]\nscheme = fixed\n";

/* The governor's a1, a2, a4 of the engine file and the a5 its speed match gives at 1180 rpm. */
static const double gov_true[4] = {-0.244, -0.0413, -0.000262, NAN};

/* What could be wrong: a transient measurement whose residuals are not aligned cycle by cycle,
 * a governor constant whose effect the fit cannot see, standard errors out of scale.  The data
 * are the model's speed and rack per cycle (sigma 1 rpm, 0.03 mm) of two load steps, made with
 * the engine file's a1, a2, a4 (a3 = 0) and the a5 that holds 1180 rpm at 10 % load; the fit
 * starts 10 % off in each and must end within two standard errors of every true value (and
 * a1, a2: the governor's damping and stiffness, which the recovery's shape shows, within 10 %).
 * a3 stays at 0: it multiplies z omega^2 and the speed moves by 3 % here, so its effect is
 * a2's to within 6 % (fitted too, the two are reported strongly correlated). */
static void test_governor_from_load_steps(void **state)
{
    (void)state;
    char text[4096];
    snprintf(text, sizeof text, "include = %s/cases/load_step_10_75.ini\n%s", root, gov_engine);
    put_file("gov_engine.ini", text);
    char path[600];
    snprintf(path, sizeof path, "%s/gov_engine.ini", dir);
    td_case *c = calloc(1, sizeof *c);
    td_error err;
    assert_ok(tdcase_load(path, NULL, 0, c, &err), &err);
    model *m;
    assert_ok(model_create(c, NULL, &m, &err), &err);
    double a5 = NAN;
    uint64_t s = 4242;
    for (int step = 0; step < 2; step++) {
        const char *sets[] = {step ? "load.final_pct=75" : "load.final_pct=50"};
        model_run_opts ro = {.mode = MODEL_TRANSIENT, .sets = sets, .nsets = 1,
                             .sim = {.keep_rows = 1}};
        sim_result r;
        assert_ok(model_run(m, &ro, &r, &err), &err);
        a5 = r.summary.a5 / TD_MM;
        size_t k = (size_t)snprintf(text, sizeof text, "cycle,speed_rpm,rack_mm\n");
        for (int i = 0; i < r.nrows; i++)
            k += (size_t)snprintf(text + k, sizeof text - k, "%d,%.6f,%.6f\n", r.rows[i].cycle,
                                  r.rows[i].speed / TD_RPM + 1.0 * gauss(&s),
                                  r.rows[i].rack / TD_MM + 0.03 * gauss(&s));
        sim_result_free(&r);
        put_file(step ? "step_75.csv" : "step_50.csv", text);
    }
    model_free(m);
    free(c);
    double truth[4];
    memcpy(truth, gov_true, sizeof truth);
    truth[3] = a5;
    snprintf(text, sizeof text,
             "include = gov_engine.ini\n[governor]\nmatch_speed = false\n"
             "a1_per_rad = %.8g\na2_per_rad2 = %.8g\na3_s2_per_rad4 = 0\n"
             "a4_mm_s2_per_rad4 = %.8g\na5_mm_per_rad2 = %.8g\n"
             "[measurement.step_50]\nfile = step_50.csv\nkind = cycles\nset = load.final_pct=50\n"
             "sigma.speed_rpm = 1\nsigma.rack_mm = 0.03\n"
             "[measurement.step_75]\nfile = step_75.csv\nkind = cycles\nset = load.final_pct=75\n"
             "sigma.speed_rpm = 1\nsigma.rack_mm = 0.03\n"
             "[calibrate]\nparams = governor.a1_per_rad governor.a2_per_rad2 "
             "governor.a4_mm_s2_per_rad4 governor.a5_mm_per_rad2\n"
             "bounds.governor.a1_per_rad = -0.5 -0.12\nbounds.governor.a2_per_rad2 = -0.07 -0.02\n"
             "bounds.governor.a4_mm_s2_per_rad4 = -0.0004 -0.00018\n"
             "bounds.governor.a5_mm_per_rad2 = 2.5 6.5\nmaxeval = 300\n",
             1.1 * truth[0], 0.9 * truth[1], 0.9 * truth[2], 1.1 * truth[3]);
    put_file("gov.ini", text);
    loaded L;
    load("gov.ini", NULL, 0, &L);
    calfit *f;
    const calfit_options o = {.jobs = 2};
    assert_ok(calfit_create(L.cc, L.c, L.m, &o, &f, &err), &err);
    assert_ok(calfit_run(f, NULL, &err), &err);
    const calib_result *r = calfit_result(f);
    assert_true(r->have_stats);
    for (int j = 0; j < 4; j++) {
        print_message("%s = %.6g +- %.3g (true %.6g)\n", calfit_param(f, (size_t)j)->name,
                      r->x[j], r->std_error[j], truth[j]);
        if (!(fabs(r->x[j] - truth[j]) <= 2 * r->std_error[j]))
            fail_msg("%s = %.6g +- %.3g, true %.6g", calfit_param(f, (size_t)j)->name, r->x[j],
                     r->std_error[j], truth[j]);
    }
    assert_rel(r->x[0], truth[0], 0.1);
    assert_rel(r->x[1], truth[1], 0.1);
    print_message("chi2/dof %.3f over %zu values, %d evaluations\n", r->chi2 / r->dof, r->m,
                  r->evaluations);
    assert_between(r->chi2 / r->dof, 0.6, 1.5); /* 76 dof: 1 +- 0.16 */
    calfit_free(f);
    unload(&L);
}

/* ---------------------------------------------------------------- combustion from traces */

typedef struct trace_obs {
    double theta[4096], p[4096];
    int n, row;
    double ptheta[4096], pp[4096];
    int pn;
} trace_obs;

/* Keep the samples of the last row (and the row before: a run may end just after one). */
static td_status on_sample(void *ctx, const record_sample *s, td_error *err)
{
    (void)err;
    trace_obs *o = ctx;
    if (s->cycle != o->row) {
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

/* The DI cylinder's pressure at 0.5 deg at an operating point, written as an indicating system
 * would (-360 .. 359.5 deg, bar, one column: the mean of its cycles) with noise of sigma. */
static void write_trace(const model *m, const char *name, const char *const *sets, size_t n,
                        double sigma, uint64_t seed)
{
    static trace_obs o;
    o.row = -1;
    o.n = o.pn = 0;
    const char *all[8];
    for (size_t i = 0; i < n; i++)
        all[i] = sets[i];
    all[n] = "run.trace_step_deg=0.5";
    const record_observer obs = {.ctx = &o, .sample = on_sample};
    model_run_opts ro = {.mode = MODEL_TRANSIENT, .sets = all, .nsets = n + 1,
                         .sim = {.traces = 1, .observer = &obs}};
    sim_result r;
    td_error err;
    assert_ok(model_run(m, &ro, &r, &err), &err);
    sim_result_free(&r);
    if (o.n != 1440) {
        memcpy(o.theta, o.ptheta, sizeof o.theta);
        memcpy(o.p, o.pp, sizeof o.p);
        o.n = o.pn;
    }
    assert_int_equal(o.n, 1440);
    static char text[1440 * 32];
    size_t k = (size_t)snprintf(text, sizeof text, "deg p\n");
    uint64_t s = seed;
    for (int i = 0; i < 1440; i++) {
        const double want = (i * 0.5 - 360) * TD_DEG;
        int best = 0;
        for (int j = 0; j < o.n; j++) {
            double d = o.theta[j] - want;
            d -= TD_4PI * floor(d / TD_4PI + 0.5);
            if (fabs(d) < 1e-6)
                best = j;
        }
        k += (size_t)snprintf(text + k, sizeof text - k, "%.1f %.6f\n", i * 0.5 - 360,
                              o.p[best] / TD_BAR + sigma * gauss(&s));
    }
    put_file(name, text);
}

/* What could be wrong: the trace's residuals compared on a shifted grid or in another order
 * from one evaluation to the next, a combustion constant that never reaches the chamber, a
 * heat-transfer constant confounded with the combustion ones.  The data are the DI cylinder's
 * pressure at three operating points made with the engine file's K1, K2, activation temperature
 * and Annand's a, with 0.05 bar of noise per sample; the fit starts 15-25 % off and must end
 * within two standard errors of each (a 95 % event per parameter: the noise seed is fixed, so
 * the outcome is too), and within 2 % (the activation temperature sets the ignition delay, K1
 * and K2 the burn rate, a the heat loss of compression and expansion: each moves its own part
 * of the trace). */
static void test_combustion_from_traces(void **state)
{
    (void)state;
    /* four cycles from the first guess, the data's and the model's alike: a fixed number, so
     * that the trace is a smooth function of the constants (until_periodic stops after a
     * number of cycles that jumps with them, and the last cycle with it, by ~1e-5) */
    const char *four[] = {"run.until_periodic=false", "run.cycles=4"};
    td_case *ec;
    model *gm = engine("single_cylinder_di.ini", four, 2, &ec);
    static const char *const pts[3][2] = {
        {"operating.speed_rpm=1500", "injection.mass_mg=210"},
        {"operating.speed_rpm=1200", "injection.mass_mg=140"},
        {"operating.speed_rpm=950", "injection.mass_mg=80"}};
    char text[8192];
    size_t k = (size_t)snprintf(text, sizeof text,
                                "include = %s/cases/single_cylinder_di.ini\n[solver]\nscheme = fixed\n"
                                "[combustion]\nk1 = 0.0096\nk2 = 850000\nact_K = 6600\n"
                                "[heat_transfer]\nannand_a_main = 0.5\n"
                                "[run]\nuntil_periodic = false\ncycles = 4\n", root);
    for (int i = 0; i < 3; i++) {
        char name[32];
        snprintf(name, sizeof name, "trace_%d.txt", i + 1);
        write_trace(gm, name, pts[i], 2, 0.05, 1001 + (uint64_t)i);
        k += (size_t)snprintf(text + k, sizeof text - k,
                              "[measurement.t%d]\nfile = %s\nkind = trace\npegging = none\n"
                              "tdc_shift_deg = 0\nsigma.p_bar = 0.05\nset = %s; %s\n",
                              i + 1, name, pts[i][0], pts[i][1]);
    }
    model_free(gm);
    free(ec);
    snprintf(text + k, sizeof text - k,
             "[calibrate]\nparams = combustion.k1 combustion.k2 combustion.act_K "
             "heat_transfer.annand_a_main\n"
             "bounds.combustion.k1 = 0.002 0.03\nscale.combustion.k1 = log\n"
             "bounds.combustion.k2 = 2e5 5e6\nscale.combustion.k2 = log\n"
             "bounds.combustion.act_K = 5000 11000\nbounds.heat_transfer.annand_a_main = 0.2 0.9\n"
             "xtol_rel = 1e-6\n");
    put_file("traces.ini", text);
    loaded L;
    load("traces.ini", NULL, 0, &L);
    calfit *f;
    td_error err;
    const calfit_options o = {.jobs = 2};
    assert_ok(calfit_create(L.cc, L.c, L.m, &o, &f, &err), &err);
    assert_int_equal(calfit_residual_count(f), 3 * 1440);
    assert_ok(calfit_run(f, NULL, &err), &err);
    const calib_result *r = calfit_result(f);
    assert_true(r->have_stats);
    const double truth[4] = {0.008, 1e6, 7800, 0.4};
    for (int j = 0; j < 4; j++)
        print_message("%s = %.6g +- %.3g (true %.6g)\n", calfit_param(f, (size_t)j)->name,
                      r->x[j], r->std_error[j], truth[j]);
    print_message("chi2/dof %.3f, %d evaluations\n", r->chi2 / r->dof, r->evaluations);
    for (int j = 0; j < 4; j++) {
        if (!(fabs(r->x[j] - truth[j]) <= 2 * r->std_error[j]))
            fail_msg("%s = %.6g +- %.3g, true %.6g", calfit_param(f, (size_t)j)->name, r->x[j],
                     r->std_error[j], truth[j]);
        assert_rel(r->x[j], truth[j], 0.02);
    }
    /* the minimum lies below the truth by chi^2 with 4 degrees of freedom: 13.3 or less in 99
     * % of noise draws (a fit that stopped short, or residuals out of step, would not) */
    cmp_result rt;
    assert_ok(calfit_compare(f, truth, &rt, &err), &err);
    print_message("chi2 at the truth %.6g, at the fit %.6g\n", rt.chi2, r->chi2);
    assert_between(rt.chi2 - r->chi2, 0, 13.3);
    cmp_result_free(&rt);
    assert_between(r->chi2 / r->dof, 0.85, 1.15); /* 4316 dof: 1 +- 0.02 */
    calfit_free(f);
    unload(&L);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_shortcut_equals_full_run),
        cmocka_unit_test(test_friction_recovered_with_standard_errors),
        cmocka_unit_test(test_products_and_sums_not_identifiable),
        cmocka_unit_test(test_bounds_respected_start_at_bound),
        cmocka_unit_test(test_same_seed_same_result),
        cmocka_unit_test(test_governor_from_load_steps),
        cmocka_unit_test(test_combustion_from_traces),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
