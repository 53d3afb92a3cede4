/* What each command leaves behind and says: every command owns its files (a steady state does
 * not overwrite a run's reports, a run without plots or traces removes the earlier ones that
 * would no longer match), a case without a steady-state search is an error for `steady`, the
 * summary says whether the engine recovered, a sweep's default folder follows case.name, and
 * the stall message reads as a sentence. */
#include "tdtest.h"
#include "tdcli.h"

#include "tdsim/cli.h"
#include "tdsim/csv.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static int exists(const char *dir, const char *name)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    struct stat sb;
    return stat(p, &sb) == 0;
}

static void touch(const char *dir, const char *name)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fputs("stale\n", f);
    fclose(f);
}

/* The number of files in dir whose name contains needle. */
static int count_named(const char *dir, const char *needle)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)))
        n += strstr(e->d_name, needle) != NULL;
    closedir(d);
    return n;
}

/* A run gives the cycles asked for.  With --no-plots and without --traces it removes an earlier run's figures and traces (they
 * would no longer match its cycles.csv), leaves no temporary file, and keeps its own reports. */
static void test_run_owns_its_files(void **state)
{
    (void)state;
    const char *dir = "build/test_commands_run";
    mkdir("build", 0777);
    mkdir(dir, 0777);
    touch(dir, "run.png");
    touch(dir, "run_cylinders.png");
    touch(dir, "traces.csv");
    cli_res r;
    RUN(&r, "run", "cases/single_cylinder_motored.ini", "--out", dir, "--quiet", "--no-plots",
        "--set", "run.until_periodic=false", "--set", "run.cycles=3");
    assert_int_equal(r.rc, 0);
    assert_true(exists(dir, "cycles.csv") && exists(dir, "summary.csv"));
    /* as many rows as asked: a single cylinder's last row ends with the engine cycle, after
     * its window has closed (it used to be dropped) */
    td_error err;
    csv_table t;
    assert_ok(csv_read("build/test_commands_run/cycles.csv", &t, &err), &err);
    assert_int_equal(t.nrows, 3);
    csv_free(&t);
    assert_false(exists(dir, "run.png") || exists(dir, "run_cylinders.png"));
    assert_false(exists(dir, "traces.csv"));
    assert_int_equal(count_named(dir, ".tmp"), 0);
}

/* `steady` writes its own steady.csv (in DIR/steady by default) and nothing of a run's. */
static void test_steady_owns_its_files(void **state)
{
    (void)state;
    const char *dir = "build/test_commands_steady";
    mkdir("build", 0777);
    mkdir(dir, 0777);
    touch(dir, "cycles.csv");
    cli_res r;
    RUN(&r, "steady", "cases/single_cylinder_fired.ini", "--out", dir, "--set",
        "steady.method=plain");
    assert_int_equal(r.rc, 0);
    assert_contains(r.out, "steady.csv");
    assert_true(exists(dir, "steady.csv"));
    assert_false(exists(dir, "summary.csv"));
    FILE *f = fopen("build/test_commands_steady/cycles.csv", "r"); /* untouched */
    char line[64];
    assert_non_null(f);
    assert_non_null(fgets(line, sizeof line, f));
    fclose(f);
    assert_string_equal(line, "stale\n");
    /* steady.csv: one header (the cycles.csv columns and the search's), one row */
    td_error err;
    csv_table t;
    assert_ok(csv_read("build/test_commands_steady/steady.csv", &t, &err), &err);
    assert_int_equal(t.nrows, 1);
    int c;
    assert_ok(csv_require_col(&t, "imep_bar_cyl1", &c, &err), &err);
    assert_ok(csv_require_col(&t, "steady_cycle_evals", &c, &err), &err);
    double evals;
    assert_ok(csv_double(&t, 0, c, &evals, &err), &err);
    assert_true(evals >= 1);
    csv_free(&t);
}

/* A case whose [steady] search is switched off has no steady state to give: a clear input
 * error, not status ok with nan in the report. */
static void test_steady_without_search(void **state)
{
    (void)state;
    cli_res r;
    RUN(&r, "steady", "cases/single_cylinder_motored.ini", "--out", "build/test_commands_none");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "steady.method = none");
    assert_false(strstr(r.out, "status: ok") != NULL);
}

/* The summary says whether the speed recovered; the stall reads as a sentence. */
static void test_summary_recovery_and_stall(void **state)
{
    (void)state;
    cli_res r;
    RUN(&r, "run", "cases/load_step_900_rigid.ini", "--out", "build/test_commands_stall",
        "--no-plots");
    assert_int_equal(r.rc, 0);
    assert_contains(r.out, "status: stalled");
    assert_contains(r.err, "its speed fell to");
    assert_contains(r.err, "below run.stall_speed_rpm (500 rpm)");
    assert_contains(r.out, "not recovered");
    td_error err;
    csv_table t;
    assert_ok(csv_read("build/test_commands_stall/summary.csv", &t, &err), &err);
    int c;
    assert_ok(csv_require_col(&t, "recovered", &c, &err), &err);
    assert_string_equal(csv_cell(&t, 0, c), "0");
    assert_ok(csv_require_col(&t, "recovery_time_s", &c, &err), &err);
    assert_string_equal(csv_cell(&t, 0, c), "nan");
    csv_free(&t);
}

/* A sweep's default folder is out/<case.name>, and its summary has every summary column. */
static void test_sweep_folder_and_columns(void **state)
{
    (void)state;
    FILE *f = fopen("build/test_commands_sweep.ini", "w");
    assert_non_null(f);
    fputs("include = ../cases/single_cylinder_motored.ini\n"
          "[case]\nname = test_commands_named_sweep\n"
          "[run]\nmax_cycles = 4\n"
          "[sweep]\nkey = operating.speed_rpm\nvalues = 1237.5, 1562.5\n",
          f);
    fclose(f);
    cli_res r;
    RUN(&r, "sweep", "build/test_commands_sweep.ini", "--no-plots", "--quiet", "-j", "2");
    assert_int_equal(r.rc, 0);
    assert_contains(r.out, "out/test_commands_named_sweep/sweep_summary.csv");
    td_error err;
    csv_table t;
    assert_ok(csv_read("out/test_commands_named_sweep/sweep_summary.csv", &t, &err), &err);
    assert_int_equal(t.nrows, 2);
    static const char *const want[] = {"steady_residual", "wall_time_s", "recovered",
                                       "periodic_after_cycles", "governor_a5_mm_per_rad2"};
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++) {
        int c;
        assert_ok(csv_require_col(&t, want[i], &c, &err), &err);
    }
    csv_free(&t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_run_owns_its_files),
        cmocka_unit_test(test_steady_owns_its_files),
        cmocka_unit_test(test_steady_without_search),
        cmocka_unit_test(test_summary_recovery_and_stall),
        cmocka_unit_test(test_sweep_folder_and_columns),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
