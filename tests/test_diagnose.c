/* tdsim diagnose: its statistics against what they claim, and the shipped hidden-effect sets
 * treated as black boxes through the command line.
 *
 *  - The p-values: the chi-square tail at its tabulated 5 % points (Abramowitz & Stegun, Table
 *    26.8), the boundary mixtures at the 5 % points of the chi-bar-square (0.5 chi^2_0 + 0.5
 *    chi^2_1: 2.7055, Self & Liang 1987; 0.25, 0.5, 0.25 over chi^2_0..2: 4.2306, Shapiro
 *    1985), and the one-sided mixture by simulation: the likelihood ratio of a normal mean held
 *    >= 0 exceeds the mixture's 5 % point in 5 % of 40000 draws.
 *  - The hidden-effect sets (data/testbed/hidden/): the tests know of each only its
 *    MANIFEST.csv line (what is hidden, as a user would from its README), never the magnitude
 *    or the seed.  Diagnosed with --refit over all candidates: the hidden one ranks first and
 *    significant on at least 9 of the 10 sets with something hidden; its with_<candidate>.ini
 *    compares at chi^2/dof in [0.7, 1.5] (the noise: 2880 residuals give 1 +- 0.03, the rest of
 *    the band is for an imperfect fit); the sets with nothing hidden give no significant
 *    candidate and say so; with the hidden effect excluded, the verdict names no candidate as
 *    significant and gives the residual signature.
 *  - The false-alarm rate at the stated level: data the model makes itself at the case's
 *    constants (nothing missing) with noise of the stated sigma from 8 seeds of the test's own,
 *    diagnosed over the effects with --refit: at most 2 of 8 with a significant candidate
 *    (with Bonferroni the family's false-alarm probability is at most 0.05; P(X >= 3) for
 *    X ~ Binomial(8, 0.05) is 0.0058, so a correct level fails this test once in 170 runs at
 *    most, while a level of 0.3 would pass it with probability 0.55 only).
 * To keep make check short the sets are diagnosed with --top 1 (the best-screened candidate is
 * fitted; tdsim diagnose's default fits three) and the false alarms over the effects only.
 */
#include "tdtest.h"
#include "tdcli.h"
#include "tdcsv.h"

#include "tdsim/diag.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static char tmp[64];


/* A standard normal draw: Box-Muller on xorshift64* (the tests' own noise, reproducible). */
static double gauss(uint64_t *s)
{
    double u[2];
    for (int j = 0; j < 2; j++) {
        *s ^= *s >> 12;
        *s ^= *s << 25;
        *s ^= *s >> 27;
        u[j] = ((*s * 2685821657736338717ULL) >> 11) * (1.0 / 9007199254740992.0);
    }
    return sqrt(-2 * log(u[0] + 1e-300)) * cos(2 * 3.14159265358979323846 * u[1]);
}

/* The model's motored and fired pressures (bar, by angle -360 .. 359.5 in 0.5 deg) of the
 * none_a set's case, from tdsim compare's residuals (run into out; their rows go window by
 * window). */
static void none_a_traces(const char *out, double p[2][1440])
{
    static cli_res r;
    RUN(&r, "compare", "data/testbed/hidden/none_a/case.ini", "-j", "2", "--no-plots", "--quiet",
        "--out", out);
    assert_int_equal(r.rc, 0);
    static const char *const meas[2] = {"motored", "fired"};
    for (int m = 0; m < 2; m++) {
        char path[320], x[32], v[32];
        snprintf(path, sizeof path, "%s/residuals_%s.csv", out, meas[m]);
        int n = 0;
        for (int k = 1; tdcsv_cell(path, k, "x", x, sizeof x); k++, n++) {
            tdcsv_cell(path, k, "model", v, sizeof v);
            const int i = (int)lround((atof(x) + 360) * 2);
            assert_true(i >= 0 && i < 1440);
            p[m][i] = atof(v);
        }
        assert_int_equal(n, 1440);
    }
}

/* A trace file as the hidden sets hold it: the angle and p + offset + white noise of sigma. */
static void write_trace(const char *path, const double *p, double offset, double sigma,
                        uint64_t *s)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "crank_angle_deg\tp_bar\n");
    for (int i = 0; i < 1440; i++)
        fprintf(f, "%.1f\t%.5f\n", -360 + 0.5 * i, p[i] + offset + sigma * gauss(s));
    fclose(f);
}

/* The number of rows of diagnosis.csv whose verdict is "significant". */
static int significant_rows(const char *path)
{
    char v[64];
    int n = 0;
    for (int r = 1; tdcsv_cell(path, r, "verdict", v, sizeof v); r++)
        n += strcmp(v, "significant") == 0;
    return n;
}

static double chi2dof_of(const char *out)
{
    const char *p = strstr(out, "chi2/dof ");
    return p ? atof(p + 9) : NAN;
}

static void test_pvalues(void **state)
{
    (void)state;
    /* tabulated 5 % points: the tail is 0.05 to the table's 6 digits */
    assert_abs(diag_chi2_sf(3.841459, 1), 0.05, 1e-6);
    assert_abs(diag_chi2_sf(5.991465, 2), 0.05, 1e-6);
    assert_abs(diag_chi2_sf(18.307038, 10), 0.05, 1e-6);
    assert_abs(diag_chi2_sf(6.634897, 1), 0.01, 1e-7);
    assert_abs(diag_chi2_sf(0.0, 3), 1.0, 0);
    /* boundary mixtures: one one-sided parameter, two, one of two */
    assert_abs(diag_lr_pvalue(2.705543, 1, 1), 0.05, 1e-6);
    assert_abs(diag_lr_pvalue(4.2306, 2, 2), 0.05, 2e-5);
    assert_abs(diag_lr_pvalue(3.841459, 1, 0), 0.05, 1e-6);
    assert_abs(diag_lr_pvalue(0.0, 1, 1), 1.0, 0);
    /* the 50:50 mixture by simulation: LR = n max(0, mean)^2 for N(0, 1) data held >= 0;
     * 40000 draws: the fraction above the 5 % point is 0.05 +- 4 sd (sd 0.0011) */
    uint64_t s = 0x9e3779b97f4a7c15ULL;
    int above = 0;
    const int N = 40000;
    for (int i = 0; i < N; i++) {
        const double z = gauss(&s);
        const double lr = z > 0 ? z * z : 0; /* the mean of n draws is z / sqrt(n) */
        above += diag_lr_pvalue(lr, 1, 1) < 0.05;
    }
    assert_between((double)above / N, 0.05 - 4 * 0.0011, 0.05 + 4 * 0.0011);
}

typedef struct set {
    char name[96], hidden[96], candidate[96], kind[32];
} set;

static int manifest(set *s, int max)
{
    int n = 0;
    char v[96];
    for (int r = 1; n < max && tdcsv_cell("data/testbed/hidden/MANIFEST.csv", r, "set", v, sizeof v);
         r++) {
        snprintf(s[n].name, sizeof s[n].name, "%s", v);
        tdcsv_cell("data/testbed/hidden/MANIFEST.csv", r, "hidden", s[n].hidden,
                 sizeof s[n].hidden);
        tdcsv_cell("data/testbed/hidden/MANIFEST.csv", r, "candidate", s[n].candidate,
                 sizeof s[n].candidate);
        tdcsv_cell("data/testbed/hidden/MANIFEST.csv", r, "kind", s[n].kind, sizeof s[n].kind);
        /* the single cylinder's sets (traces) here; the six-cylinder engine's points and
         * load steps in test_diagnose_engine.c (and all of them in make bench-diagnose) */
        if (strcmp(s[n].kind, "traces") != 0)
            continue;
        n++;
    }
    return n;
}

static void test_hidden_sets(void **state)
{
    (void)state;
    set s[32];
    const int n = manifest(s, 32);
    assert_true(n >= 12);
    int hidden = 0, first = 0, none = 0;
    static cli_res r;
    for (int i = 0; i < n; i++) {
        char cas[256], out[256], csv[320];
        snprintf(cas, sizeof cas, "data/testbed/hidden/%.96s/case.ini", s[i].name);
        snprintf(out, sizeof out, "%s/%.96s", tmp, s[i].name);
        RUN(&r, "diagnose", cas, "--refit", "--top", "1", "-j", "2", "--no-plots", "--quiet",
            "--out", out);
        assert_int_equal(r.rc, 0);
        snprintf(csv, sizeof csv, "%s/diagnosis.csv", out);
        char c1[96] = "", v1[64] = "";
        tdcsv_cell(csv, 1, "candidate", c1, sizeof c1);
        tdcsv_cell(csv, 1, "verdict", v1, sizeof v1);
        if (!s[i].candidate[0]) { /* nothing hidden: nothing significant, and it says so */
            none++;
            assert_int_equal(significant_rows(csv), 0);
            assert_contains(r.out, "no candidate is significant");
            continue;
        }
        hidden++;
        const int ok = strcmp(c1, s[i].candidate) == 0 && strcmp(v1, "significant") == 0;
        first += ok;
        if (!ok) {
            print_message("set %s: first %s (%s), hidden %s\n", s[i].name, c1, v1,
                          s[i].candidate);
            continue;
        }
        /* switched on and fitted: the error falls to the noise */
        char ini[400];
        snprintf(ini, sizeof ini, "%s/with_%s.ini", out, s[i].candidate);
        assert_int_equal(access(ini, R_OK), 0);
        RUN(&r, "compare", ini, "-j", "2", "--no-plots", "--quiet", "--out", out);
        assert_int_equal(r.rc, 0);
        assert_between(chi2dof_of(r.out), 0.7, 1.5);
    }
    assert_true(none >= 2);
    assert_int_equal(hidden, 10);
    assert_true(first >= 9);
}

/* With the hidden effect excluded: no wrong candidate significant, and the signature. */
static void test_excluded(void **state)
{
    (void)state;
    static cli_res r;
    char out[256], csv[320];
    snprintf(out, sizeof out, "%s/crevice_excluded", tmp);
    RUN(&r, "diagnose", "data/testbed/hidden/crevice/case.ini", "--refit", "--exclude", "crevice",
        "--top", "1", "-j", "2", "--no-plots", "--quiet", "--out", out);
    assert_int_equal(r.rc, 0);
    snprintf(csv, sizeof csv, "%s/diagnosis.csv", out);
    assert_int_equal(significant_rows(csv), 0);
    assert_contains(r.out, "no candidate explains the error");
    assert_contains(r.out, "residual signature: the error sits in");
    assert_contains(r.out, "closed part of the cycle");
    /* the excluded effect is not among the candidates */
    char c[96];
    for (int k = 1; tdcsv_cell(csv, k, "candidate", c, sizeof c); k++)
        assert_string_not_equal(c, "crevice");
}

/* Null data of the test's own: the model at the case's constants + noise, 8 seeds. */
static void test_false_alarms(void **state)
{
    (void)state;
    static cli_res r;
    char out[256];
    snprintf(out, sizeof out, "%s/null_model", tmp);
    static double p[2][1440];
    none_a_traces(out, p);
    const char *meas[2] = {"motored", "fired"};
    char cwd[1024];
    assert_non_null(getcwd(cwd, sizeof cwd));
    int alarms = 0;
    const int seeds = 8;
    uint64_t s = 20261216;
    for (int k = 0; k < seeds; k++) {
        char d[256], path[400];
        snprintf(d, sizeof d, "%s/null_%d", tmp, k);
        char cmd[400];
        snprintf(cmd, sizeof cmd, "mkdir -p %s", d);
        assert_int_equal(system(cmd), 0);
        for (int m = 0; m < 2; m++) {
            snprintf(path, sizeof path, "%s/%s.txt", d, meas[m]);
            write_trace(path, p[m], 0, 0.05, &s);
        }
        snprintf(path, sizeof path, "%s/case.ini", d);
        FILE *f = fopen(path, "w");
        assert_non_null(f);
        fprintf(f, "include = %s/data/testbed/hidden/none_a/case.ini\n[case]\nname = null_%d\n"
                   "[measurement.motored]\nfile = motored.txt\n[measurement.fired]\n"
                   "file = fired.txt\n", cwd, k);
        fclose(f);
        char o[300], csv[320];
        snprintf(o, sizeof o, "%s/out", d);
        RUN(&r, "diagnose", path, "--refit", "--candidates", "effects", "--top", "1", "-j", "2",
            "--no-plots", "--quiet", "--out", o);
        assert_int_equal(r.rc, 0);
        snprintf(csv, sizeof csv, "%s/diagnosis.csv", o);
        const int a = significant_rows(csv) > 0;
        alarms += a;
        /* the data are the model's: chi2/dof of the base is the noise's */
        if (a)
            print_message("false alarm with seed %d:\n%s\n", k, r.out);
    }
    print_message("false alarms: %d of %d at the level 0.05\n", alarms, seeds);
    assert_true(alarms <= 2);
}

/* One cylinder's faulty injector on the six-cylinder engine, the data the model's own (no
 * noise) at two full-load-like points on the dynamometer with the fault on cylinder 4 at a fuel
 * factor of 0.8835: the candidates are one per cylinder (injector_fault_cyl1..6), the fourth
 * ranks first and significant, its fit recovers the factor (to 0.002: the steady state's
 * tolerance, 2e-4 of the outputs, against an imep sensitivity of ~1 per unit factor), and its
 * with_injector_fault_cyl4.ini puts the fault on cylinder 4.  Also --measurements (the case
 * has a second measurement, which the diagnosis must leave out: its file is not even valid
 * data for the engine's points, 40 bar imep). */
static void test_one_cylinder(void **state)
{
    (void)state;
    char d[128], path[256], pts[256], cwd[200];
    assert_non_null(getcwd(cwd, sizeof cwd));
    snprintf(d, sizeof d, "%s/one_cyl", tmp);
    assert_int_equal(mkdir(d, 0755), 0);
    static const char *const rack[2] = {"9.35", "11.15"}, *const rpm[2] = {"1235", "1480"};
    static const char *const cols[] = {"imep_bar_cyl1", "imep_bar_cyl2", "imep_bar_cyl3",
                                       "imep_bar_cyl4", "imep_bar_cyl5", "imep_bar_cyl6",
                                       "pmax_bar_cyl1", "pmax_bar_cyl4"};
    snprintf(pts, sizeof pts, "%s/points.txt", d);
    FILE *f = fopen(pts, "w");
    assert_non_null(f);
    fprintf(f, "speed_rpm rack_mm");
    for (size_t c = 0; c < sizeof cols / sizeof cols[0]; c++)
        fprintf(f, " %s", cols[c]);
    fprintf(f, "\n");
    for (int p = 0; p < 2; p++) {
        char o[200], sp[64], rk[64], csv[240];
        cli_res r;
        snprintf(o, sizeof o, "%s/truth%d", d, p);
        snprintf(sp, sizeof sp, "operating.speed_rpm=%s", rpm[p]);
        snprintf(rk, sizeof rk, "operating.rack_mm=%s", rack[p]);
        RUN(&r, "steady", "cases/load_step_10_75.ini", "--set", "crank.mode=fixed_speed", "--set",
            sp, "--set", rk, "--set", "effects.injector_fault=on", "--set",
            "injector_fault.cylinder=4", "--set", "injector_fault.fuel_factor=0.8835", "--quiet",
            "--out", o);
        assert_int_equal(r.rc, 0);
        snprintf(csv, sizeof csv, "%s/steady.csv", o);
        fprintf(f, "%s %s", rpm[p], rack[p]);
        for (size_t c = 0; c < sizeof cols / sizeof cols[0]; c++) {
            char v[64];
            assert_true(tdcsv_cell(csv, 1, cols[c], v, sizeof v));
            fprintf(f, " %s", v);
        }
        fprintf(f, "\n");
    }
    fclose(f);
    snprintf(path, sizeof path, "%s/bad.txt", d);
    f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "speed_rpm rack_mm imep_bar_cyl1\n1250 9 40\n");
    fclose(f);
    snprintf(path, sizeof path, "%s/case.ini", d);
    /* the other measurement first: the sigmas that follow are the points' */
    f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "include = %s/cases/load_step_10_75.ini\n[case]\nname = one_cyl\n"
               "[measurement.other]\nfile = bad.txt\nkind = points\ninputs = speed_rpm, rack_mm\n"
               "sigma.imep_bar_cyl1 = 0.08\n"
               "[measurement.pts]\nfile = points.txt\nkind = points\ninputs = speed_rpm, rack_mm\n",
            cwd);
    for (int k = 1; k <= 6; k++)
        fprintf(f, "sigma.imep_bar_cyl%d = 0.08\n", k);
    fprintf(f, "sigma.pmax_bar_cyl1 = 0.8\nsigma.pmax_bar_cyl4 = 0.8\n");
    fclose(f);
    char o[200], csv[240], cell[256];
    snprintf(o, sizeof o, "%s/out", d);
    cli_res r;
    RUN(&r, "diagnose", path, "--candidates", "effects", "--effects", "injector_fault",
        "--measurements", "pts", "--top", "2", "-j", "2", "--no-plots", "--quiet", "--out", o);
    if (r.rc != 0)
        print_message("%s\n%s\n", r.out, r.err);
    assert_int_equal(r.rc, 0);
    snprintf(csv, sizeof csv, "%s/diagnosis.csv", o);
    int seen = 0;
    for (int row = 1; row <= 6; row++) {
        assert_true(tdcsv_cell(csv, row, "candidate", cell, sizeof cell));
        seen |= strncmp(cell, "injector_fault_cyl", 18) == 0 ? 1 << (cell[18] - '1') : 0;
    }
    assert_int_equal(seen, 0x3f); /* one candidate per cylinder, nothing engine-wide */
    assert_true(tdcsv_cell(csv, 1, "candidate", cell, sizeof cell));
    assert_string_equal(cell, "injector_fault_cyl4");
    assert_true(tdcsv_cell(csv, 1, "verdict", cell, sizeof cell));
    assert_string_equal(cell, "significant");
    assert_true(tdcsv_cell(csv, 1, "fitted_values", cell, sizeof cell));
    print_message("injector_fault_cyl4 fitted at %s (truth 0.8835)\n", cell);
    assert_true(fabs(atof(cell) - 0.8835) < 0.002);
    snprintf(path, sizeof path, "%s/with_injector_fault_cyl4.ini", o);
    f = fopen(path, "r");
    assert_non_null(f);
    static char text[8192];
    const size_t n = fread(text, 1, sizeof text - 1, f);
    text[n] = '\0';
    fclose(f);
    assert_contains(text, "cylinder = 4");
    /* --measurements names what is not there: exit 2 with the case's list */
    RUN(&r, "diagnose", path, "--measurements", "pts nope", "--quiet", "--out", o);
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "'nope' is not a measurement of the case");
}

/* The residual signature of points: six dynamometer points the model made itself, their
 * exhaust temperature then read high by an error that grows linearly with the speed (0 K at
 * 1000 rpm, 38.5 K at 1500 rpm: a thermocouple's radiation error, say — nothing in the library),
 * the rack chosen uncorrelated with the speed.  Diagnosed against crevice only (it cannot move
 * the exhaust temperature without moving the imep and pmax the points also hold): no candidate
 * explains it, and the signature names where (the points' T_em_K) and what it grows with
 * (speed). */
static void test_points_signature(void **state)
{
    (void)state;
    char d[128], path[256], pts[256], cwd[200];
    assert_non_null(getcwd(cwd, sizeof cwd));
    snprintf(d, sizeof d, "%s/signature", tmp);
    assert_int_equal(mkdir(d, 0755), 0);
    static const double rpm[6] = {1000, 1100, 1200, 1300, 1400, 1500};
    static const double rack[6] = {9.85, 7.35, 10.95, 8.15, 10.45, 7.65};
    static const char *const cols[] = {"T_em_K", "imep_bar_cyl1", "pmax_bar_cyl1"};
    snprintf(pts, sizeof pts, "%s/points.txt", d);
    FILE *f = fopen(pts, "w");
    assert_non_null(f);
    fprintf(f, "speed_rpm\track_mm\tT_em_K\timep_bar_cyl1\tpmax_bar_cyl1\n");
    for (int p = 0; p < 6; p++) {
        char o[200], sp[64], rk[64], csv[240], v[3][64];
        cli_res r;
        snprintf(o, sizeof o, "%s/truth%d", d, p);
        snprintf(sp, sizeof sp, "operating.speed_rpm=%g", rpm[p]);
        snprintf(rk, sizeof rk, "operating.rack_mm=%g", rack[p]);
        RUN(&r, "steady", "cases/load_step_10_75.ini", "--set", "crank.mode=fixed_speed", "--set",
            sp, "--set", rk, "--quiet", "--out", o);
        assert_int_equal(r.rc, 0);
        snprintf(csv, sizeof csv, "%s/steady.csv", o);
        for (int c = 0; c < 3; c++)
            assert_true(tdcsv_cell(csv, 1, cols[c], v[c], sizeof v[c]));
        fprintf(f, "%g\t%g\t%.3f\t%s\t%s\n", rpm[p], rack[p],
                atof(v[0]) + 38.5 * (rpm[p] - 1000) / 500, v[1], v[2]);
    }
    fclose(f);
    snprintf(path, sizeof path, "%s/case.ini", d);
    f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "include = %s/cases/load_step_10_75.ini\n[case]\nname = signature\n"
               "[measurement.pts]\nfile = points.txt\nkind = points\ninputs = speed_rpm, rack_mm\n"
               "sigma.T_em_K = 5\nsigma.imep_bar_cyl1 = 0.08\nsigma.pmax_bar_cyl1 = 0.8\n", cwd);
    fclose(f);
    char o[200];
    snprintf(o, sizeof o, "%s/out", d);
    cli_res r;
    RUN(&r, "diagnose", path, "--candidates", "effects", "--effects", "crevice", "--top", "1",
        "-j", "2", "--no-plots", "--quiet", "--out", o);
    if (r.rc != 0)
        print_message("%s\n%s\n", r.out, r.err);
    assert_int_equal(r.rc, 0);
    print_message("%s", strstr(r.out, "verdict:") ? strstr(r.out, "verdict:") : r.out);
    assert_contains(r.out, "verdict: no candidate explains the error");
    assert_contains(r.out, "residual signature: the error sits in pts T_em_K points");
    assert_contains(r.out, "the error grows with speed");
}

/* Two candidates the data cannot tell apart, and the measurement that would: the model's own
 * single-cylinder traces (the none_a set's case) with noise, the fired one read 0.2735 bar
 * high, diagnosed with the motored trace at weight 0 (--measurements "motored:0 fired").
 * "Every transducer is offset" (the measurement effect pressure_offset) and "the fired trace's
 * transducer is offset" (measurement.fired.pressure_offset_bar) then explain the data equally:
 * the verdict must say they are not distinguishable, and name the motored trace (it is in the
 * case; counted, the two candidates' residuals differ there by tens of sigma).  Counted, it
 * does separate them: the fired trace's own offset ranks first, significant, and the verdict
 * no longer says "not distinguishable". */
static void test_indistinct(void **state)
{
    (void)state;
    static cli_res r;
    char out[256], d[256], path[400], cwd[1024];
    snprintf(out, sizeof out, "%s/indistinct_model", tmp);
    static double p[2][1440];
    none_a_traces(out, p);
    assert_non_null(getcwd(cwd, sizeof cwd));
    snprintf(d, sizeof d, "%s/indistinct", tmp);
    assert_int_equal(mkdir(d, 0755), 0);
    uint64_t s = 7355608;
    snprintf(path, sizeof path, "%s/motored.txt", d);
    write_trace(path, p[0], 0, 0.05, &s);
    snprintf(path, sizeof path, "%s/fired.txt", d);
    write_trace(path, p[1], 0.2735, 0.05, &s);
    snprintf(path, sizeof path, "%s/case.ini", d);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "include = %s/data/testbed/hidden/none_a/case.ini\n[case]\nname = indistinct\n"
               "[measurement.motored]\nfile = motored.txt\n"
               "[measurement.fired]\nfile = fired.txt\n", cwd);
    fclose(f);
    char o[300];
    snprintf(o, sizeof o, "%s/out", d);
    RUN(&r, "diagnose", path, "--effects", "pressure_offset", "--measurements", "motored:0 fired",
        "--top", "2", "-j", "2", "--no-plots", "--quiet", "--out", o);
    if (r.rc != 0)
        print_message("%s\n%s\n", r.out, r.err);
    assert_int_equal(r.rc, 0);
    print_message("%s", strstr(r.out, "verdict:") ? strstr(r.out, "verdict:") : r.out);
    assert_contains(r.out, "not distinguishable with this data");
    assert_contains(r.out, "pressure_offset");
    assert_contains(r.out, "measurement.fired.pressure_offset_bar");
    assert_contains(r.out, "counting the case's measurements of weight 0 separates");
    assert_contains(r.out, "most in motored ");
    /* the measurement named, counted */
    RUN(&r, "diagnose", path, "--effects", "pressure_offset", "--measurements", "motored fired",
        "--top", "2", "-j", "2", "--no-plots", "--quiet", "--out", o);
    assert_int_equal(r.rc, 0);
    print_message("%s", strstr(r.out, "verdict:") ? strstr(r.out, "verdict:") : r.out);
    assert_null(strstr(r.out, "not distinguishable"));
    char csv[400], cell[128];
    snprintf(csv, sizeof csv, "%s/diagnosis.csv", o);
    assert_true(tdcsv_cell(csv, 1, "candidate", cell, sizeof cell));
    assert_string_equal(cell, "measurement.fired.pressure_offset_bar");
    assert_true(tdcsv_cell(csv, 1, "verdict", cell, sizeof cell));
    assert_string_equal(cell, "significant");
}

static int setup(void **state)
{
    (void)state;
    snprintf(tmp, sizeof tmp, "/tmp/tdsim_diagnose_XXXXXX");
    return mkdtemp(tmp) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf %s", tmp);
    return system(cmd) == 0 ? 0 : -1;
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pvalues),
        cmocka_unit_test(test_hidden_sets),
        cmocka_unit_test(test_excluded),
        cmocka_unit_test(test_false_alarms),
        cmocka_unit_test(test_one_cylinder),
        cmocka_unit_test(test_points_signature),
        cmocka_unit_test(test_indistinct),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
