/* tdsim calibrate, the command: its files, its input errors, an interrupted and resumed run.
 *
 * The problem is the MWM cylinder alone on a dynamometer (cases/single_cylinder_di.ini on the
 * paper's fixed steps, three cycles from the first guess at each point: deterministic and a
 * smooth function of the constants; the case's adaptive default is not smooth to ~1e-4) with brake torques the model made from Table 1's friction constants plus noise.
 *  - A calibration writes every file it promises, with the columns of the contract, and
 *    calibrated.ini reproduces the best point: `tdsim compare calibrated.ini` gives the
 *    objective history.csv records for it.
 *  - With path noise (a coarse steady-state search from warm starts), the chi2 after that
 *    calibrate prints and writes is `tdsim compare calibrated.ini`'s, not the chain's lowest.
 *  - Each kind of bad input exits 2 naming FILE:LINE of the [calibrate] key: an unknown key, a
 *    key that is not a number, bounds outside the registry's range, a start outside the bounds,
 *    an unknown algorithm, bounds that are not two numbers, a scale for a key that does not
 *    exist, a key named twice, an unknown measurement.
 *  - SIGINT (sent by the test once history.csv has rows) stops it with exit 130, leaving a
 *    calibrated.ini that runs and holds the best row of history.csv; --resume continues to the
 *    optimum an uninterrupted run reaches.
 */
#include "tdtest.h"
#include "tdcase.h"

#include "tdsim/cli.h"
#include "tdsim/csv.h"
#include "tdsim/record.h"

#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static char dir[64];
static char root[1024];

static void put_file(const char *name, const char *text)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

static double gauss(uint64_t *s)
{
    double u[2];
    for (int i = 0; i < 2; i++) {
        *s ^= *s >> 12;
        *s ^= *s << 25;
        *s ^= *s >> 27;
        u[i] = ((*s * 2685821657736338717ULL) >> 11) * (1.0 / 9007199254740992.0);
    }
    return sqrt(-2 * log(u[0] + 1e-300)) * cos(2 * 3.14159265358979323846 * u[1]);
}

/* The dynamometer points: the brake torque of the cylinder with Table 1's constants, + noise. */
static void write_points(void)
{
    char p[1200];
    snprintf(p, sizeof p, "%s/cases/single_cylinder_di.ini", root);
    const char *three[] = {"run.until_periodic=false", "run.cycles=3", "solver.scheme=fixed"};
    td_case *c = calloc(1, sizeof *c);
    td_error err;
    assert_ok(tdcase_load(p, three, 3, c, &err), &err);
    model *m;
    assert_ok(model_create(c, NULL, &m, &err), &err);
    char text[4096];
    size_t k = (size_t)snprintf(text, sizeof text, "point speed_rpm injection.mass_mg "
                                                   "brake_torque_Nm\n");
    const double speed[] = {700, 1300, 2100, 2500}, fuel[] = {0, 110, 200};
    uint64_t s = 99;
    int n = 0;
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 3; j++) {
            char s1[64], s2[64];
            snprintf(s1, sizeof s1, "operating.speed_rpm=%g", speed[i]);
            snprintf(s2, sizeof s2, "injection.mass_mg=%g", fuel[j]);
            const char *sets[] = {s1, s2};
            model_run_opts ro = {.mode = MODEL_TRANSIENT, .sets = sets, .nsets = 2,
                                 .sim = {.keep_rows = 1}};
            sim_result r;
            assert_ok(model_run(m, &ro, &r, &err), &err);
            k += (size_t)snprintf(text + k, sizeof text - k, "P%d %g %g %.6f\n", ++n, speed[i],
                                  fuel[j], r.rows[r.nrows - 1].brake_torque + 0.1 * gauss(&s));
            sim_result_free(&r);
        }
    put_file("points.txt", text);
    model_free(m);
    free(c);
}

/* A case: the cylinder, the points, [calibrate] calib. */
static void write_case(const char *name, const char *calib)
{
    char text[4096];
    snprintf(text, sizeof text,
             "include = %s/cases/single_cylinder_di.ini\n"
             "[solver]\nscheme = fixed\n"
             "[run]\nuntil_periodic = false\ncycles = 3\n"
             "[measurement.dyno]\nfile = points.txt\nkind = points\n"
             "inputs = speed_rpm, injection.mass_mg\nsigma.brake_torque_Nm = 0.1\n"
             "[calibrate]\n%s",
             root, calib);
    put_file(name, text);
}

/* The line of the case file (written by write_case) where its [calibrate] line `text` is. */
static int line_of(const char *name, const char *text)
{
    char p[512], line[4096];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *f = fopen(p, "r");
    assert_non_null(f);
    int n = 0, found = 0;
    while (fgets(line, sizeof line, f)) {
        n++;
        if (!found && strncmp(line, text, strlen(text)) == 0)
            found = n;
    }
    fclose(f);
    assert_true(found > 0);
    return found;
}

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "/tmp/tdsim_test_calibrate_XXXXXX");
    if (!getcwd(root, sizeof root) || !mkdtemp(dir))
        return -1;
    write_points();
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* ---------------------------------------------------------------- running the command */

typedef struct cli_res {
    int rc;
    char out[16384];
    char err[16384];
} cli_res;

static void slurp(FILE *f, char *buf, size_t n)
{
    rewind(f);
    const size_t got = fread(buf, 1, n - 1, f);
    buf[got] = '\0';
    fclose(f);
}

static void run(cli_res *r, int argc, const char **argv)
{
    FILE *o = tmpfile(), *e = tmpfile();
    assert_non_null(o);
    assert_non_null(e);
    char *args[32];
    for (int i = 0; i < argc; i++)
        assert_non_null(args[i] = strdup(argv[i]));
    args[argc] = NULL;
    r->rc = cli_main(argc, args, NULL, o, e);
    for (int i = 0; i < argc; i++)
        free(args[i]);
    slurp(o, r->out, sizeof r->out);
    slurp(e, r->err, sizeof r->err);
}

static void calibrate(cli_res *r, const char *name, const char *out, const char *extra)
{
    char cas[512], o[512];
    snprintf(cas, sizeof cas, "%s/%s", dir, name);
    snprintf(o, sizeof o, "%s/%s", dir, out);
    const char *argv[] = {"tdsim", "calibrate", cas, "--out", o, "-j", "2", "--no-plots",
                          "--quiet", extra};
    run(r, extra ? 10 : 9, argv);
}

static int exists(const char *d, const char *name)
{
    char p[600];
    snprintf(p, sizeof p, "%s/%s/%s", dir, d, name);
    struct stat sb;
    return stat(p, &sb) == 0;
}

/* ---------------------------------------------------------------- the files */

/* The value `key = v` of section [sec] in an INI file (the last one), NaN if absent. */
static double ini_value(const char *path, const char *sec, const char *key)
{
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    char line[1024], cur[128] = "";
    double v = NAN;
    while (fgets(line, sizeof line, f)) {
        if (line[0] == '[') {
            sscanf(line, "[%127[^]]", cur);
            continue;
        }
        char k[128];
        double x;
        if (strcmp(cur, sec) == 0 && sscanf(line, " %127s = %lf", k, &x) == 2 &&
            strcmp(k, key) == 0)
            v = x;
    }
    fclose(f);
    return v;
}

/* The row of history.csv with the smallest objective: its objective and parameters. */
static int best_row(const char *out, double *objective, double *x, int n, int *rows)
{
    char p[600];
    snprintf(p, sizeof p, "%s/%s/history.csv", dir, out);
    csv_table t;
    td_error err;
    assert_ok(csv_read(p, &t, &err), &err);
    const int io = csv_col(&t, "objective");
    assert_true(io >= 0);
    int best = -1;
    double bo = INFINITY;
    for (size_t i = 0; i < t.nrows; i++) {
        const double o = strtod(csv_cell(&t, i, io), NULL);
        if (o < bo) {
            bo = o;
            best = (int)i;
        }
    }
    assert_true(best >= 0);
    *objective = bo;
    for (int j = 0; j < n; j++)
        x[j] = strtod(csv_cell(&t, (size_t)best, 5 + j), NULL);
    *rows = (int)t.nrows;
    const int ev = atoi(csv_cell(&t, (size_t)best, 0));
    csv_free(&t);
    return ev;
}

/* What could be wrong: a promised file missing, a column of the contract misnamed, a
 * calibrated.ini that does not hold the best point (a stale one, values rounded away), a
 * summary without its numbers.  The objective of `tdsim compare calibrated.ini` must be the
 * one history.csv records for the best evaluation to the 6 digits compare prints (the values
 * are written to 12). */
static void test_files_and_calibrated_ini(void **state)
{
    (void)state;
    write_case("ok.ini", "params = friction.c1 friction.c5\nbounds.friction.c1 = 5 60\n"
                         "bounds.friction.c5 = 0.5 6\n");
    cli_res r;
    calibrate(&r, "ok.ini", "ok", NULL);
    if (r.rc != 0)
        fail_msg("exit %d: %s", r.rc, r.err);
    const char *files[] = {"calibrated.ini", "history.csv", "parameters.csv", "correlation.csv",
                           "identifiability.csv", "before/compare.csv", "after/compare.csv"};
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++)
        if (!exists("ok", files[i]))
            fail_msg("ok/%s was not written", files[i]);
    char p[600];
    snprintf(p, sizeof p, "%s/ok/parameters.csv", dir);
    csv_table t;
    td_error err;
    assert_ok(csv_read(p, &t, &err), &err);
    const char *need[] = {"name", "unit", "initial", "fitted", "lower", "upper", "at_bound",
                          "std_error", "ci95_low", "ci95_high"};
    for (size_t i = 0; i < sizeof need / sizeof need[0]; i++)
        assert_true(csv_col(&t, need[i]) >= 0);
    assert_int_equal(t.nrows, 2);
    assert_string_equal(csv_cell(&t, 0, 0), "friction.c1");
    csv_free(&t);
    assert_non_null(strstr(r.out, "objective: "));
    assert_non_null(strstr(r.out, "friction.c1 = "));
    assert_non_null(strstr(r.out, " +- "));
    double bo, x[2];
    int rows;
    best_row("ok", &bo, x, 2, &rows);
    snprintf(p, sizeof p, "%s/ok/calibrated.ini", dir);
    assert_rel(ini_value(p, "friction", "c1"), x[0], 1e-11);
    assert_rel(ini_value(p, "friction", "c5"), x[1], 1e-11);
    char out[600];
    snprintf(out, sizeof out, "%s/cmp_ok", dir);
    const char *argv[] = {"tdsim", "compare", p, "--out", out, "--no-plots", "--quiet"};
    cli_res c;
    run(&c, 7, argv);
    if (c.rc != 0)
        fail_msg("compare calibrated.ini: exit %d: %s", c.rc, c.err);
    const char *chi = strstr(c.out, "; chi2 ");
    assert_non_null(chi);
    assert_rel(strtod(chi + 7, NULL), bo, 1e-5);
}

/* The chi2 of `compare CASE` (run on one thread) as it prints it, and its files in dir/out. */
static double compare_chi2(const char *ini, const char *out)
{
    char o[600];
    snprintf(o, sizeof o, "%s/%s", dir, out);
    const char *argv[] = {"tdsim", "compare", ini, "--out", o, "-j", "1", "--no-plots",
                          "--quiet"};
    cli_res c;
    run(&c, 9, argv);
    if (c.rc != 0)
        fail_msg("compare %s: exit %d: %s", ini, c.rc, c.err);
    const char *chi = strstr(c.out, "; chi2 ");
    assert_non_null(chi);
    return strtod(chi + 7, NULL);
}

/* The sum of compare.csv's chi2 column in dir/sub. */
static double files_chi2(const char *sub)
{
    char p[600];
    snprintf(p, sizeof p, "%s/%s/compare.csv", dir, sub);
    csv_table t;
    td_error err;
    assert_ok(csv_read(p, &t, &err), &err);
    const int ic = csv_col(&t, "chi2");
    assert_true(ic >= 0);
    double s = 0;
    for (size_t i = 0; i < t.nrows; i++)
        s += strtod(csv_cell(&t, i, ic), NULL);
    csv_free(&t);
    return s;
}

/* What could be wrong: the chi^2 after that calibrate prints and writes is the optimiser's
 * lowest, reached down a chain of warm starts, and so biased low by the path noise of the
 * steady-state search (the winner's curse), or after/ compares the chain's runs.  Here every
 * point runs a plain steady-state search to a coarse tolerance (1e-2, fifty times the default)
 * with the lagged wall temperature (a slow state) and Annand's a fitted (it moves the cylinder's
 * states, as friction at a held speed does not), so that a point's brake torque depends on
 * the state its search started from.  (The model is not the one that made the points, so the
 * chi^2 is large: the test is about which chi^2 is reported, not the fit.)  The chain's lowest
 * then differs from the same point compared fresh (asserted, so that the test has something to
 * catch: 4996.23 against compare's 4997.22; the code before the recheck printed and wrote the
 * chain's 4996.23).  On one thread compare runs the rows in the same order from the same
 * states, so the printed chi2 after must be `tdsim compare calibrated.ini`'s to the 6 digits
 * both print, and the chi2 of after/compare.csv and of calibrated.ini's header (10 digits)
 * the same to their rounding. */
static void test_chi2_after_is_compares(void **state)
{
    (void)state;
    write_case("noisy.ini", "params = friction.c1 heat_transfer.annand_a_main\n"
                            "bounds.friction.c1 = 5 60\nbounds.heat_transfer.annand_a_main = "
                            "0.2 0.8\n[steady]\nmethod = plain\ntol = 1e-2\n"
                            "[wall]\nmode = lagged\n");
    char cas[512], o[512];
    snprintf(cas, sizeof cas, "%s/noisy.ini", dir);
    snprintf(o, sizeof o, "%s/noisy", dir);
    const char *argv[] = {"tdsim", "calibrate", cas, "--out", o, "-j", "1", "--no-plots",
                          "--quiet"};
    cli_res r;
    run(&r, 9, argv);
    if (r.rc != 0)
        fail_msg("exit %d: %s", r.rc, r.err);
    const char *at = strstr(r.out, "chi2 after ");
    if (!at)
        fail_msg("no 'chi2 after' in: %s", r.out);
    const double printed = strtod(at + 11, NULL);
    double chain, x[2];
    int rows;
    best_row("noisy", &chain, x, 2, &rows);
    char ini[600];
    snprintf(ini, sizeof ini, "%s/noisy/calibrated.ini", dir);
    const double cmp = compare_chi2(ini, "cmp_noisy");
    const double files = files_chi2("noisy/after");
    FILE *f = fopen(ini, "r");
    assert_non_null(f);
    char line[1024], head[1024] = "";
    while (fgets(line, sizeof line, f))
        if (strstr(line, "chi2 after "))
            snprintf(head, sizeof head, "%s", line);
    fclose(f);
    const char *hc = strstr(head, "chi2 after ");
    assert_non_null(hc);
    const double written = strtod(hc + 11, NULL);
    print_message("chain's lowest %.10g, printed chi2 after %.6g, calibrated.ini %.10g, "
                  "after/ %.10g, compare %.6g (%d evaluations)\n", chain, printed, written,
                  files, cmp, rows);
    assert_true(fabs(chain - cmp) > 3e-5 * cmp); /* path noise well above 1e-5 */
    assert_rel(printed, cmp, 1e-5);              /* both print 6 digits */
    assert_rel(written, cmp, 1e-5);
    assert_rel(files, written, 1e-5);            /* compare.csv: 6 digits per entry */
}

/* ---------------------------------------------------------------- bad input */

/* Calibrating case name (with [calibrate] calib) exits 2 with "FILE:LINE: calibrate.KEY..." at
 * the line of `at`, and the message holds want. */
static void expect_exit2(const char *name, const char *calib, const char *at, const char *key,
                         const char *want)
{
    write_case(name, calib);
    cli_res r;
    calibrate(&r, name, "bad", NULL);
    char where[700];
    snprintf(where, sizeof where, "%s/%s:%d: calibrate.%s", dir, name, line_of(name, at), key);
    if (r.rc != 2 || !strstr(r.err, where) || !strstr(r.err, want))
        fail_msg("%s: exit %d, expected 2 with\n  %s ... %s\ngot\n  %s", name, r.rc, where, want,
                 r.err);
    /* tdsim check finds it too: none of these needs the model */
    char cas[512];
    snprintf(cas, sizeof cas, "%s/%s", dir, name);
    const char *argv[] = {"tdsim", "check", cas};
    cli_res c;
    run(&c, 3, argv);
    if (c.rc != 2 || !strstr(c.err, where))
        fail_msg("tdsim check %s: exit %d: %s", name, c.rc, c.err);
}

/* What could be wrong: a bad key that only fails when NLopt first tries it (after the model
 * ran), or fails without saying where. */
static void test_bad_input_exits_2(void **state)
{
    (void)state;
    expect_exit2("b1.ini", "params = friction.c1 friction.c7\n", "params", "params",
                 "'friction.c7' is not a registered key");
    expect_exit2("b2.ini", "params = cylinder.chamber\n", "params", "params",
                 "is not a number that can be fitted (it is a choice)");
    expect_exit2("b3.ini", "params = friction.c1\nbounds.friction.c1 = -5 60\n",
                 "bounds.friction.c1", "bounds.friction.c1",
                 "bounds -5 60 lie outside its registry range [0, 2500]");
    expect_exit2("b4.ini", "params = friction.c1\nbounds.friction.c1 = 30 60\n",
                 "bounds.friction.c1", "bounds.friction.c1", "friction.c1 starts at 25");
    expect_exit2("b5.ini", "params = friction.c1\nalgorithm = LN_BOBYQUA\n", "algorithm",
                 "algorithm", "unknown NLopt algorithm 'LN_BOBYQUA'");
    expect_exit2("b6.ini", "params = friction.c1\nbounds.friction.c1 = 10\n",
                 "bounds.friction.c1", "bounds.friction.c1", "must be two numbers LOWER UPPER");
    expect_exit2("b7.ini", "params = friction.c1\nscale.friction.c7 = log\n",
                 "scale.friction.c7", "scale.friction.c7", "friction.c7 is not a registered key");
    expect_exit2("b8.ini", "params = friction.c1 friction.c1\n", "params", "params",
                 "is named twice");
    expect_exit2("b9.ini", "params = friction.c1\nmeasurements = dyno nope\n", "measurements",
                 "measurements", "'nope' is not a measurement of the case");
    /* a named text entry longer than its 255 characters (the reader's own message) */
    char longb[400];
    snprintf(longb, sizeof longb, "params = friction.c1\nbounds.friction.c1 = 10 %0300d\n", 6);
    expect_exit2("b10.ini", longb, "bounds.friction.c1", "bounds.friction.c1",
                 "is too long (303 characters, at most 255)");
    assert_false(exists("bad", "history.csv")); /* nothing ran */
}

/* ---------------------------------------------------------------- interrupt and resume */

static const char *bin(void)
{
    const char *b = getenv("TDSIM_BIN");
    return b && *b ? b : "build/tdsim";
}

static int count_lines(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return 0;
    int n = 0, c;
    while ((c = fgetc(f)) != EOF)
        n += c == '\n';
    fclose(f);
    return n;
}

/* What could be wrong: a calibrated.ini torn or stale at the interrupt, an exit status other
 * than 130, a resume that starts over (or from the wrong row) instead of continuing.  The test
 * starts the real executable, sends SIGINT once history.csv has 8 rows (no timing: it waits
 * for rows), and checks what was left; the resumed run must reach the optimum of an
 * uninterrupted run to within 1e-3 of each range (xtol_rel 1e-5 of it; the paths differ). */
static void test_interrupt_and_resume(void **state)
{
    (void)state;
    const char *calib = "params = friction.c1 friction.c5\nbounds.friction.c1 = 5 60\n"
                        "bounds.friction.c5 = 0.5 6\nxtol_rel = 1e-5\nshortcut = false\n";
    write_case("int.ini", calib);
    char cas[512], out[512], hist[600];
    snprintf(cas, sizeof cas, "%s/int.ini", dir);
    snprintf(out, sizeof out, "%s/int", dir);
    snprintf(hist, sizeof hist, "%s/history.csv", out);
    const pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        freopen("/dev/null", "w", stdout);
        freopen("/dev/null", "w", stderr);
        execl(bin(), "tdsim", "calibrate", cas, "--out", out, "-j", "2", "--no-plots",
              (char *)NULL);
        _exit(127);
    }
    int status = 0;
    for (;;) { /* wait for rows, or for the end */
        if (waitpid(pid, &status, WNOHANG) == pid)
            fail_msg("the calibration ended (status %d) before it could be interrupted", status);
        if (count_lines(hist) >= 1 + 8)
            break;
        const struct timespec ms = {0, 1000000};
        nanosleep(&ms, NULL);
    }
    kill(pid, SIGINT);
    assert_int_equal(waitpid(pid, &status, 0), pid);
    assert_true(WIFEXITED(status));
    assert_int_equal(WEXITSTATUS(status), 130);
    double bo, x[2];
    int rows;
    best_row("int", &bo, x, 2, &rows);
    char ini[600];
    snprintf(ini, sizeof ini, "%s/calibrated.ini", out);
    assert_rel(ini_value(ini, "friction", "c1"), x[0], 1e-11);
    assert_rel(ini_value(ini, "friction", "c5"), x[1], 1e-11);
    char runout[600];
    snprintf(runout, sizeof runout, "%s/run_int", dir);
    const char *argv[] = {"tdsim", "run", ini, "--out", runout, "--no-plots", "--quiet"};
    cli_res c;
    run(&c, 7, argv);
    if (c.rc != 0)
        fail_msg("tdsim run calibrated.ini: exit %d: %s", c.rc, c.err);
    /* resume, and a run from scratch */
    cli_res r, full;
    calibrate(&r, "int.ini", "int", "--resume");
    if (r.rc != 0)
        fail_msg("--resume: exit %d: %s", r.rc, r.err);
    calibrate(&full, "int.ini", "full", NULL);
    assert_int_equal(full.rc, 0);
    double bo2, x2[2], bo3, x3[2];
    int rows2, rows3;
    best_row("int", &bo2, x2, 2, &rows2);
    best_row("full", &bo3, x3, 2, &rows3);
    assert_true(rows2 > rows); /* it continued the history */
    assert_true(bo2 <= bo);
    print_message("interrupted after %d rows; resumed to %d rows, c1 %.6g c5 %.6g; "
                  "uninterrupted %d rows, c1 %.6g c5 %.6g\n", rows, rows2, x2[0], x2[1], rows3,
                  x3[0], x3[1]);
    assert_abs(x2[0], x3[0], 1e-3 * 55);
    assert_abs(x2[1], x3[1], 1e-3 * 5.5);
    assert_rel(bo2, bo3, 1e-6);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_files_and_calibrated_ini),
        cmocka_unit_test(test_chi2_after_is_compares),
        cmocka_unit_test(test_bad_input_exits_2),
        cmocka_unit_test(test_interrupt_and_resume),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
