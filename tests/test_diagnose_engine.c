/* tdsim diagnose on the six-cylinder hidden-effect sets (data/testbed/hidden/, MANIFEST.csv kind
 * points or cycles), treated as black boxes through the command line: the tests know of each set
 * only its MANIFEST.csv line (what is hidden and the candidate that names it, as a user would
 * from its README), never the magnitude, the nuisance values or the seed.
 *
 *  - A set with something hidden: `tdsim diagnose SET/case.ini --refit` ranks the candidate of
 *    MANIFEST.csv first and calls it significant, and its with_<candidate>.ini (the case with
 *    it switched on and fitted, with the calibrated constants) compares at chi^2/dof in
 *    [0.7, 1.5].  A points set has 105 values with a sigma, so with the right model the chi^2
 *    of the noise alone is 105 +- 14.5 (chi^2/dof 1 +- 0.14): [0.7, 1.5] is that +- 2 sd and a
 *    little room above for a fit that is not exactly the truth; a load step of 40 cycles has
 *    280 values (1 +- 0.085).
 *  - A set with nothing hidden: no candidate is significant and the verdict says so.
 *  - Rule: every tested set with something hidden ranks it first, 2 of 2 (the leak's chi^2
 *    drop on the points is about 210 over 105 values, on the step about 64 over 280, and the
 *    next candidate over all candidates is worse by Delta AIC 44 and 7: a miss is a fault, not
 *    bad luck).
 *
 * Which sets: a six-cylinder diagnosis over all candidates costs 130-150 s on 2 cores (the
 * model runs six steady points per evaluation, about 200 evaluations: the refit of the base,
 * one screening step per candidate parameter, the fits), more than make check can spend on
 * the whole file (~150 s).  So make check diagnoses TESTED below with the candidates cut to the
 * effects of the library (--candidates effects) and only the best-screened fitted (--top 1);
 * every six-cylinder set over all candidates, including the wrong constants, the one-cylinder
 * injector fault and the pair of steps where one step cannot tell a boost leak from the
 * turbocharger's efficiency and two can, is make bench-diagnose's (scripts/bench_diagnose.py;
 * data/testbed/hidden/README.md has the results).  The three sets here take 37-50 s each.
 *  - A pair the data cannot tell apart on points whose rows set their own operating point: the
 *    verdict says that no probe moves them (test_probes_move_nothing, about 25 s).
 */
#include "tdtest.h"
#include "tdcli.h"
#include "tdcsv.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define MANIFEST "data/testbed/hidden/MANIFEST.csv"

static char tmp[64];

/* The sets make check diagnoses (their MANIFEST.csv lines give what is hidden). */
static const char *const TESTED[] = {"boost_leak6", "none6_a", "boost_leak6_step"};

typedef struct set {
    char name[96], hidden[96], kind[32], candidate[96];
} set;

/* MANIFEST.csv's line of set `name`; 0 if it has none. */
static int manifest_line(const char *name, set *s)
{
    char v[96];
    for (int r = 1; tdcsv_cell(MANIFEST, r, "set", v, sizeof v); r++)
        if (strcmp(v, name) == 0) {
            snprintf(s->name, sizeof s->name, "%s", v);
            tdcsv_cell(MANIFEST, r, "hidden", s->hidden, sizeof s->hidden);
            tdcsv_cell(MANIFEST, r, "kind", s->kind, sizeof s->kind);
            tdcsv_cell(MANIFEST, r, "candidate", s->candidate, sizeof s->candidate);
            return 1;
        }
    return 0;
}

/* "chi2/dof X" of a compare's terminal summary. */
static double chi2dof_of(const char *out)
{
    const char *p = strstr(out, "chi2/dof ");
    return p ? atof(p + 9) : NAN;
}

/* The manifest knows every six-cylinder set of the generator, each once, with its kind. */
static void test_manifest(void **state)
{
    (void)state;
    char v[96], k[32];
    int points = 0, cycles = 0, empty_points = 0, empty_cycles = 0;
    for (int r = 1; tdcsv_cell(MANIFEST, r, "set", v, sizeof v); r++) {
        tdcsv_cell(MANIFEST, r, "kind", k, sizeof k);
        assert_int_equal(tdcsv_count(MANIFEST, "set", v), 1);
        if (strcmp(k, "traces") == 0)
            continue;
        assert_true(strcmp(k, "points") == 0 || strcmp(k, "cycles") == 0);
        char cand[96], path[256];
        tdcsv_cell(MANIFEST, r, "candidate", cand, sizeof cand);
        const int empty = cand[0] == '\0';
        points += strcmp(k, "points") == 0;
        cycles += strcmp(k, "cycles") == 0;
        empty_points += empty && strcmp(k, "points") == 0;
        empty_cycles += empty && strcmp(k, "cycles") == 0;
        /* the set is there: its case, its README and its data */
        snprintf(path, sizeof path, "data/testbed/hidden/%.96s/case.ini", v);
        assert_int_equal(access(path, R_OK), 0);
        snprintf(path, sizeof path, "data/testbed/hidden/%.96s/README.md", v);
        assert_int_equal(access(path, R_OK), 0);
        snprintf(path, sizeof path, "data/testbed/hidden/%.96s/%s", v,
                 strcmp(k, "points") == 0 ? "full_load.txt" : "step.txt");
        assert_int_equal(access(path, R_OK), 0);
    }
    /* at least the issue's: five effects or constants and two empty sets of points, a step
     * with nothing and one with something */
    assert_true(points - empty_points >= 5);
    assert_true(empty_points >= 2);
    assert_true(cycles - empty_cycles >= 1);
    assert_true(empty_cycles >= 1);
    for (size_t i = 0; i < sizeof TESTED / sizeof TESTED[0]; i++) {
        set s;
        assert_true(manifest_line(TESTED[i], &s));
    }
}

static void test_engine_sets(void **state)
{
    (void)state;
    static cli_res r;
    int hidden = 0, first = 0, none = 0;
    for (size_t i = 0; i < sizeof TESTED / sizeof TESTED[0]; i++) {
        set s;
        assert_true(manifest_line(TESTED[i], &s));
        char cas[256], out[256], csv[320];
        snprintf(cas, sizeof cas, "data/testbed/hidden/%.96s/case.ini", s.name);
        snprintf(out, sizeof out, "%s/%.96s", tmp, s.name);
        RUN(&r, "diagnose", cas, "--refit", "--candidates", "effects", "--top", "1", "-j", "2",
            "--no-plots", "--quiet", "--out", out);
        assert_int_equal(r.rc, 0);
        snprintf(csv, sizeof csv, "%s/diagnosis.csv", out);
        char c1[96], v1[64];
        assert_true(tdcsv_cell(csv, 1, "candidate", c1, sizeof c1));
        assert_true(tdcsv_cell(csv, 1, "verdict", v1, sizeof v1));
        if (!s.candidate[0]) { /* nothing hidden: nothing significant, and it says so */
            none++;
            assert_int_equal(tdcsv_count(csv, "verdict", "significant"), 0);
            assert_contains(r.out, "no candidate is significant");
            continue;
        }
        hidden++;
        const int ok = strcmp(c1, s.candidate) == 0 && strcmp(v1, "significant") == 0;
        first += ok;
        if (!ok) {
            print_message("set %s (%s): first %s (%s), hidden %s\n", s.name, s.kind, c1, v1,
                          s.candidate);
            continue;
        }
        /* switched on and fitted: the error falls to the noise */
        char ini[400];
        snprintf(ini, sizeof ini, "%s/with_%s.ini", out, s.candidate);
        assert_int_equal(access(ini, R_OK), 0);
        RUN(&r, "compare", ini, "-j", "2", "--no-plots", "--quiet", "--out", out);
        assert_int_equal(r.rc, 0);
        assert_between(chi2dof_of(r.out), 0.7, 1.5);
    }
    assert_true(none >= 1);
    assert_true(hidden >= 2);
    assert_int_equal(first, hidden);
}

/* Two candidates the full-load points cannot tell apart, and the probes that could: on steady
 * points the turbocharger's mechanical efficiency (turbo.eta_m0) and its turbine's
 * (turbine.eff_scale) both set its overall efficiency, so with the set whose hidden effect is a
 * turbocharger efficiency (its MANIFEST.csv line) they come out significant and not
 * distinguishable.  Every row of these points sets its own speed and rack (the injection in pump
 * mode), so no probe of the case moves them: the motored run changes nothing, and the case at
 * 0.75 and 1.25 x its speed cannot run a row that asks for its own.  The verdict must say so,
 * name the probes tried, and name none as separating the two (summed over the unmoved rows, a
 * probe would only count the fitted values, data already in hand).  The
 * candidates are cut to the constants, the first three fitted, on the full-load points alone
 * (about 25 s on 2 cores). */
static void test_probes_move_nothing(void **state)
{
    (void)state;
    static cli_res r;
    set s;
    assert_true(manifest_line("turbo_efficiency6", &s));
    assert_string_equal(s.kind, "points");
    char cas[256], out[256];
    snprintf(cas, sizeof cas, "data/testbed/hidden/%.96s/case.ini", s.name);
    snprintf(out, sizeof out, "%s/%.96s", tmp, s.name);
    RUN(&r, "diagnose", cas, "--candidates", "params", "--top", "3", "--measurements",
        "full_load", "-j", "2", "--no-plots", "--quiet", "--out", out);
    assert_int_equal(r.rc, 0);
    const char *v = strstr(r.out, "verdict: ");
    assert_non_null(v);
    print_message("%s", v);
    assert_contains(v, "not distinguishable with this data");
    assert_contains(v, "turbo.eta_m0");
    assert_contains(v, "turbine.eff_scale");
    assert_contains(v, "to separate them: no probe moves these measurements (tried: a motored "
                       "run at the case's point");
    assert_contains(v, "rpm (cannot be run with these measurements)");
    assert_null(strstr(v, " separates "));
}

static int setup(void **state)
{
    (void)state;
    snprintf(tmp, sizeof tmp, "/tmp/tdsim_diagnose_engine_XXXXXX");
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
        cmocka_unit_test(test_manifest),
        cmocka_unit_test(test_engine_sets),
        cmocka_unit_test(test_probes_move_nothing),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
