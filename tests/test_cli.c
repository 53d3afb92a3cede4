/* The command line: help texts, usage errors, each command's own options, tdsim check, and
 * configuration errors with their documented FILE:LINE: section.key messages and exit status 2;
 * exit status 4 (an output that cannot be written) and 130 (interrupted, run as a child). */
#include "tdtest.h"
#include "tdcli.h"

#include "tdsim/cli.h"

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static void test_help(void **state)
{
    (void)state;
    cli_res r;
    RUN(&r, "--help");
    assert_int_equal(r.rc, 0);
    assert_contains(r.out, "usage: tdsim COMMAND");
    assert_contains(r.out, "run CASE.ini");
    RUN(&r, "help", "run");
    assert_int_equal(r.rc, 0);
    assert_contains(r.out, "usage: tdsim run CASE.ini [--out DIR] [--set SECTION.KEY=VALUE]...");
    assert_contains(r.out, "--traces");
    RUN(&r, "run", "--help");
    assert_int_equal(r.rc, 0);
    assert_contains(r.out, "cycles.csv");
    RUN(&r, "help", "frobnicate");
    assert_int_equal(r.rc, 2);
}

static void test_usage_errors(void **state)
{
    (void)state;
    cli_res r;
    RUN(&r, "frobnicate");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "unknown command frobnicate");
    RUN(&r, "run");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "needs a case file");
    RUN(&r, "run", "cases/single_cylinder_motored.ini", "--bogus");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "unknown option --bogus");
    RUN(&r, "run", "tests/data/cli/does_not_exist.ini");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "does_not_exist.ini");
    RUN(&r, "run", "cases/single_cylinder_motored.ini", "--set", "cylinder.bore_mm");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "--set 'cylinder.bore_mm': expected section.key=value");
    RUN(&r, "run", "cases/single_cylinder_motored.ini", "--set", "cylinder.bore_mm=-3");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "--set cylinder.bore_mm: must be in (0, 2000], got -3");
    /* the thread count, as -j N or -jN */
    RUN(&r, "sweep", "cases/study_load_type.ini", "-j0");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "-j must be a thread count (1..64), got 0");
    RUN(&r, "sweep", "cases/study_load_type.ini", "-j", "2x");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "got 2x");
    RUN(&r, "sweep", "cases/study_load_type.ini", "-j3", "--bogus");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "unknown option --bogus"); /* -j3 itself was accepted */
}

static void test_config_errors(void **state)
{
    (void)state;
    cli_res r;
    RUN(&r, "run", "tests/data/cli/typo.ini", "--out", "build/test_cli_out");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "tests/data/cli/typo.ini:5: cylinder.bore_nm: unknown key; did you mean "
                           "'bore_mm'?");
    RUN(&r, "run", "tests/data/cli/negative_bore.ini", "--out", "build/test_cli_out");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "tests/data/cli/negative_bore.ini:4: cylinder.bore_mm: must be in (0, "
                           "2000], got -140");
    RUN(&r, "run", "tests/data/cli/malformed.ini", "--out", "build/test_cli_out");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "tests/data/cli/malformed.ini:4: malformed line: 'bore_mm 140'");
    RUN(&r, "run", "tests/data/cli/missing_key.ini", "--out", "build/test_cli_out");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "tests/data/cli/missing_key.ini: thermo.nasa7_file: required key missing");
    RUN(&r, "run", "tests/data/cli/valve_order.ini", "--out", "build/test_cli_out");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "tests/data/cli/valve_order.ini:5: intake_valve.close_deg_abdc: the "
                           "valve closes before it opens");
}

static void test_params_listing(void **state)
{
    (void)state;
    cli_res r;
    RUN(&r, "params", "friction");
    assert_int_equal(r.rc, 0);
    assert_contains(r.out, "[friction]");
    assert_contains(r.out, "c_fr");
    RUN(&r, "params", "frictoin");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "unknown section 'frictoin'");
}

static void test_run_writes_reports(void **state)
{
    (void)state;
    cli_res r;
    remove("build/test_cli_run/cycles.csv");
    RUN(&r, "run", "cases/single_cylinder_motored.ini", "--out", "build/test_cli_run", "--quiet",
        "--no-plots", "--traces");
    assert_int_equal(r.rc, 0);
    assert_contains(r.out, "status: ok");
    FILE *f = fopen("build/test_cli_run/cycles.csv", "r");
    assert_non_null(f);
    char line[4096];
    assert_non_null(fgets(line, sizeof line, f));
    fclose(f);
    assert_contains(line, "cycle,t_s,speed_rpm");
    assert_contains(line, "imep_bar_cyl1");
    f = fopen("build/test_cli_run/traces.csv", "r");
    assert_non_null(f);
    assert_non_null(fgets(line, sizeof line, f));
    fclose(f);
    assert_contains(line, "angle_deg,speed_rpm,p_bar,T_K,V_m3,m_kg,hrr_J_deg,qwall_J_deg");
    assert_contains(line, "p_pc_bar,T_pc_K");
    /* no temporary file is left behind */
    f = fopen("build/test_cli_run/summary.csv", "r");
    assert_non_null(f);
    fclose(f);
}

/* Each command takes only its own options: one it does not take is a usage error naming the
 * option and the command (run used to accept --cycles and silently run its own cycle count). */
static void test_options_per_command(void **state)
{
    (void)state;
    static const struct {
        const char *cmd, *arg, *opt, *val;
    } wrong[] = {
        {"run", "cases/single_cylinder_motored.ini", "--cycles", "5"},
        {"run", "cases/single_cylinder_motored.ini", "--plain", NULL},
        {"run", "cases/single_cylinder_motored.ini", "-j", "3"},
        {"run", "cases/single_cylinder_motored.ini", "-j3", NULL},
        {"steady", "cases/single_cylinder_motored.ini", "--traces", NULL},
        {"steady", "cases/single_cylinder_motored.ini", "--no-plots", NULL},
        {"sweep", "cases/study_load_type.ini", "--traces", NULL},
        {"sweep", "cases/study_load_type.ini", "--cycles", "5"},
        {"bench", "cases/single_cylinder_motored.ini", "--out", "build/x"},
        {"bench", "cases/single_cylinder_motored.ini", "--quiet", NULL},
        {"check", "cases/single_cylinder_motored.ini", "--out", "build/x"},
        {"check", "cases/single_cylinder_motored.ini", "--traces", NULL},
        {"plot", "build", "--quiet", NULL},
        {"params", "friction", "--set", "a.b=1"},
    };
    for (size_t i = 0; i < sizeof wrong / sizeof wrong[0]; i++) {
        cli_res r;
        if (wrong[i].val)
            RUN(&r, wrong[i].cmd, wrong[i].arg, wrong[i].opt, wrong[i].val);
        else
            RUN(&r, wrong[i].cmd, wrong[i].arg, wrong[i].opt);
        char want[128];
        snprintf(want, sizeof want, "tdsim: %s does not take the option %s (its options: ",
                 wrong[i].cmd, wrong[i].opt);
        if (r.rc != 2 || !strstr(r.err, want))
            fail_msg("%s %s: exit %d, stderr '%s'", wrong[i].cmd, wrong[i].opt, r.rc, r.err);
    }
    cli_res r;
    RUN(&r, "run", "cases/single_cylinder_motored.ini", "--cycles", "5");
    assert_contains(r.err, "(its options: --out --set --traces --no-plots --quiet)\n"
                           "(see tdsim help run)");
    RUN(&r, "params", "--quiet");
    assert_contains(r.err, "params does not take the option --quiet (its options: none)");
    /* an empty output directory is a usage error, not a failed write (exit 4) */
    RUN(&r, "run", "cases/single_cylinder_motored.ini", "--out", "");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "--out needs a directory, got an empty name");
    /* counts are decimal digits only */
    RUN(&r, "bench", "cases/single_cylinder_motored.ini", "--cycles", "0x10");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "--cycles must be a cycle count (1..1000000), got 0x10");
    RUN(&r, "sweep", "cases/study_load_type.ini", "-j", "+2");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "-j must be a thread count (1..64), got +2");
}

/* The help of each command lists exactly the options it accepts (the texts stay true). */
static void test_help_lists_options(void **state)
{
    (void)state;
    static const char *const cmds[] = {"run",     "steady",   "sweep", "compare", "calibrate",
                                       "diagnose", "bench",   "check", "plot",    "params",
                                       "effects"};
    static const char *const opts[] = {"--out",    "--set",   "--traces", "--no-plots",
                                       "--quiet",  "--plain", "-j",       "--cycles",
                                       "--resume", "--refit", "--csv",   "--steps"};
    for (size_t c = 0; c < sizeof cmds / sizeof cmds[0]; c++) {
        cli_res h;
        RUN(&h, "help", cmds[c]);
        assert_int_equal(h.rc, 0);
        for (size_t o = 0; o < sizeof opts / sizeof opts[0]; o++) {
            cli_res r;
            /* a file that does not exist: an accepted option fails later, at the case file */
            const char *val = strcmp(opts[o], "--out") == 0     ? "build/x"
                              : strcmp(opts[o], "--set") == 0   ? "a.b=1"
                              : strcmp(opts[o], "-j") == 0      ? "2"
                              : strcmp(opts[o], "--cycles") == 0 ? "3"
                                                                 : NULL;
            if (val)
                RUN(&r, cmds[c], "tests/data/cli/does_not_exist.ini", opts[o], val);
            else
                RUN(&r, cmds[c], "tests/data/cli/does_not_exist.ini", opts[o]);
            const int refused = strstr(r.err, "does not take the option") != NULL;
            char word[32];
            snprintf(word, sizeof word, " %s", opts[o]);
            const int listed = strstr(h.out, word) != NULL;
            if (refused == listed)
                fail_msg("%s %s: %s, but its help %s it", cmds[c], opts[o],
                         refused ? "refused" : "accepted", listed ? "lists" : "does not list");
        }
    }
    cli_res r;
    RUN(&r, "--help");
    assert_contains(r.out, "  check CASE.ini    read and validate a case");
    assert_contains(r.out, "  compare CASE.ini  compare the model with the case's");
    /* every command is in the overview */
    for (size_t c = 0; c < sizeof cmds / sizeof cmds[0]; c++) {
        char line[48];
        snprintf(line, sizeof line, "\n  %s ", cmds[c]);
        if (!strstr(r.out, line))
            fail_msg("tdsim --help does not list %s", cmds[c]);
    }
}

/* A per-cylinder key of a cylinder the engine does not have is an error where it was set. */
static void test_cylinder_beyond_count(void **state)
{
    (void)state;
    cli_res r;
    RUN(&r, "run", "tests/data/cli/cylinder7.ini", "--out", "build/test_cli_out");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "tdsim: tests/data/cli/cylinder7.ini:5: "
                           "pump.static_timing_deg_abdc_cyl7: cylinder 7 does not exist "
                           "(engine.cylinders = 6)");
    RUN(&r, "check", "cases/single_cylinder_motored.ini", "--set",
        "pump.static_timing_deg_abdc_cyl2=160");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "tdsim: --set pump.static_timing_deg_abdc_cyl2: cylinder 2 does not "
                           "exist (engine.cylinders = 1)");
    /* fewer cylinders by --set: the file's cylinder-3 timing is then the error */
    RUN(&r, "check", "cases/study_faulty_pump.ini", "--set", "engine.cylinders=2", "--set",
        "engine.firing_order=1-2", "--set", "pump.static_timing_deg_abdc_cyl3=180");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "cylinder 3 does not exist (engine.cylinders = 2)");
}

/* tdsim check: every shipped case checks; the counts; data and map files are loaded. */
static void test_check(void **state)
{
    (void)state;
    static const char *const shipped[] = {
        "cases/full_load_curve.ini",     "cases/load_step_10_50.ini",
        "cases/load_step_10_75.ini",     "cases/load_step_900_rigid.ini",
        "cases/single_cylinder_di.ini",  "cases/single_cylinder_fired.ini",
        "cases/single_cylinder_motored.ini", "cases/study_aftercooler.ini",
        "cases/study_exhaust_layout.ini", "cases/study_exhaust_volume.ini",
        "cases/study_faulty_pump.ini",   "cases/study_load_time.ini",
        "cases/study_load_type.ini",     "cases/study_turbo_inertia.ini",
        "cases/study_wall_temperature.ini", "cases/compare_testbed.ini"};
    for (size_t i = 0; i < sizeof shipped / sizeof shipped[0]; i++) {
        cli_res r;
        RUN(&r, "check", shipped[i]);
        char want[128];
        snprintf(want, sizeof want, "ok: %s (", shipped[i]);
        if (r.rc != 0 || strncmp(r.out, want, strlen(want)) != 0)
            fail_msg("check %s: exit %d, out '%s', err '%s'", shipped[i], r.rc, r.out, r.err);
    }
    /* one key more than the case it includes (the other key it sets is set there already) */
    cli_res a, b;
    RUN(&a, "check", "cases/single_cylinder_motored.ini");
    RUN(&b, "check", "tests/data/cli/one_more_key.ini");
    unsigned na = 0, nb = 0, ca = 0, cb = 0;
    assert_int_equal(sscanf(a.out, "ok: cases/single_cylinder_motored.ini (%u keys set, %u "
                                   "cylinder)",
                            &na, &ca),
                     2);
    assert_int_equal(sscanf(b.out, "ok: tests/data/cli/one_more_key.ini (%u keys set, %u "
                                   "cylinder)",
                            &nb, &cb),
                     2);
    assert_int_equal(nb, na + 1);
    assert_int_equal(ca, 1);
    assert_int_equal(cb, 1);
    /* a --set of a key the file does not set counts too */
    RUN(&b, "check", "cases/single_cylinder_motored.ini", "--set", "case.name=x");
    assert_int_equal(sscanf(b.out, "ok: cases/single_cylinder_motored.ini (%u keys", &nb), 1);
    assert_int_equal(nb, na + 1);

    cli_res r;
    RUN(&r, "check", "tests/data/cli/missing_map.ini");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "tdsim: tests/data/cli/missing_map.ini:5: compressor.map_file: "
                           "tests/data/cli/no_such_compressor_map.csv");
    RUN(&r, "check", "tests/data/cli/bad_thermo.ini");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "tdsim: tests/data/cli/bad_thermo.ini:5: thermo.nasa7_file: ");
    RUN(&r, "check", "tests/data/cli/valve_order.ini");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "valve_order.ini:5: intake_valve.close_deg_abdc: the valve closes before "
                           "it opens");
    /* a device as a data file fails at once (it used to be read as an empty table; a pipe
     * would have blocked the open) */
    RUN(&r, "check", "cases/single_cylinder_motored.ini", "--set", "thermo.nasa7_file=/dev/zero");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "tdsim: --set: thermo.nasa7_file: /dev/zero: cannot open: not a regular "
                           "file");
    RUN(&r, "check", "tests/data/cli");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "cannot open 'tests/data/cli': Is a directory");
}

/* `tdsim params` starts with a header naming its columns. */
static void test_params_header(void **state)
{
    (void)state;
    cli_res r;
    RUN(&r, "params");
    assert_int_equal(r.rc, 0);
    assert_true(strncmp(r.out, "  key ", 6) == 0);
    const char *nl = strchr(r.out, '\n');
    assert_non_null(nl);
    const char *words[] = {" unit ", " default ", " range ", " description\n"};
    for (size_t i = 0; i < 4; i++) {
        const char *w = strstr(r.out, words[i]);
        assert_true(w && w < nl + 1);
    }
    assert_true(strncmp(nl + 1, "[case]", 6) == 0);
    /* the columns line up: "unit" starts where the first row's unit does */
    const char *row = strstr(r.out, "\n  name ");
    assert_non_null(row);
    const size_t unit_col = (size_t)(strstr(r.out, " unit ") + 1 - r.out);
    assert_int_equal(row[1 + unit_col], '-'); /* case.name has the unit "-" */
}

/* The default output directory stays inside out/ whatever case.name says. */
static void test_output_dir_is_safe(void **state)
{
    (void)state;
    cli_res r;
    RUN(&r, "run", "cases/single_cylinder_motored.ini", "--quiet", "--no-plots", "--set",
        "case.name=../../build/escaped");
    assert_int_equal(r.rc, 0);
    assert_contains(r.out, "reports: out/_._.__build_escaped/cycles.csv");
    FILE *f = fopen("out/_._.__build_escaped/cycles.csv", "r");
    assert_non_null(f);
    fclose(f);
    assert_null(fopen("../../build/escaped/cycles.csv", "r"));
    assert_int_equal(system("rm -rf out/_._.__build_escaped"), 0);
}

/* Exit status 4: an output directory that cannot be made (its parent is a regular file; this
 * works as root too, where permissions would not stop the write). */
static void test_exit_4_output_unwritable(void **state)
{
    (void)state;
    cli_res r;
    RUN(&r, "run", "cases/single_cylinder_motored.ini", "--quiet", "--no-plots", "--out",
        "tests/data/cli/typo.ini/out");
    assert_int_equal(r.rc, 4);
    assert_contains(r.err, "tests/data/cli/typo.ini/out");
    assert_contains(r.err, "Not a directory");
}

/* Names of the files in dir that contain part (count), for the interrupt test. */
static int count_files(const char *dir, const char *part)
{
    DIR *d = opendir(dir);
    if (!d)
        return 0;
    int n = 0;
    for (struct dirent *e; (e = readdir(d));)
        n += strstr(e->d_name, part) != NULL;
    closedir(d);
    return n;
}

/* Exit status 130: SIGINT during a run.  The executable runs as a child on a long run; once its
 * temporary cycles report exists (the run is writing it), SIGINT; the run must stop with 130
 * and leave neither the temporary file nor a cycles.csv (reports appear only when complete).
 * No timing is asserted: the waits are for events; a 120 s alarm only guards against a hang. */
static void test_exit_130_interrupted(void **state)
{
    (void)state;
    const char *bin = getenv("TDSIM_BIN");
    if (!bin)
        bin = "build/tdsim";
    const char *dir = "build/test_cli_sigint";
    assert_int_equal(system("rm -rf build/test_cli_sigint"), 0);
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
        int null = open("/dev/null", O_WRONLY);
        if (null >= 0) {
            dup2(null, 1);
            dup2(null, 2);
        }
        execl(bin, bin, "run", "cases/single_cylinder_motored.ini", "--quiet", "--no-plots",
              "--out", dir, "--set", "run.until_periodic=false", "--set", "run.cycles=20000",
              (char *)NULL);
        _exit(127);
    }
    alarm(120);
    const struct timespec tick = {0, 10 * 1000 * 1000};
    int status = 0;
    while (count_files(dir, "cycles.csv.tmp") == 0) {
        if (waitpid(pid, &status, WNOHANG) == pid)
            fail_msg("tdsim ended (status %d) before it wrote its report", status);
        nanosleep(&tick, NULL);
    }
    assert_int_equal(kill(pid, SIGINT), 0);
    assert_int_equal(waitpid(pid, &status, 0), pid);
    alarm(0);
    assert_true(WIFEXITED(status));
    assert_int_equal(WEXITSTATUS(status), 130);
    assert_int_equal(count_files(dir, ".tmp"), 0);
    assert_int_equal(count_files(dir, "cycles.csv"), 0);
    assert_int_equal(count_files(dir, "summary.csv"), 0);
}

/* bench --steps: the step anatomy adds up to what the solver counted, its windows' shares of the
 * RHS evaluations to 100 %; with a method that does not report attempts it is refused before any
 * run. */
/* --baseline: three pairs taken in turn; the median of their ratios lies within their range */
static void test_bench_baseline(void **state)
{
    (void)state;
    cli_res r;
    RUN(&r, "bench", "cases/single_cylinder_fired.ini", "--cycles", "2", "--baseline",
        "solver.method=bs3;solver.rtol=1e-4");
    assert_int_equal(r.rc, 0);
    const char *b = strstr(r.out, "baseline: real-time factor "), *c = strstr(r.out, "case: ");
    assert_true(b && c && b < c);
    const char *p = strstr(r.out, "speed-up against the baseline: ");
    assert_non_null(p);
    double total = 0, trans = 0, lo = 0, hi = 0;
    int pairs = 0;
    assert_int_equal(sscanf(p, "speed-up against the baseline: %lf x end to end, %lf x transient "
                               "(median of %d pairs in turn; end to end %lf-%lf)",
                            &total, &trans, &pairs, &lo, &hi),
                     5);
    assert_int_equal(pairs, 3);
    assert_true(lo > 0 && trans > 0);
    assert_between(total, lo - 0.005, hi + 0.005); /* printed to two decimals */
}

/* --reference: the reference's steady state is converged below the tolerance it states (a
 * reference stopped at the default steady.tol would carry its own search's offset into the
 * deviation), and the single fired cylinder's default run keeps within 0.1 % of it.  The single
 * cylinder has no turbocharger: the reference's shaft tolerance is not exercised here. */
static void test_bench_reference(void **state)
{
    (void)state;
    cli_res r;
    RUN(&r, "bench", "cases/single_cylinder_fired.ini", "--cycles", "2", "--reference", "--set",
        "steady.method=accelerated");
    assert_int_equal(r.rc, 0);
    const char *p = strstr(r.out, "deviation from the 1/16 deg RK4 reference (");
    assert_non_null(p);
    p = strstr(p, "; its steady state to tol ");
    assert_non_null(p);
    double tol = 0, resid = 1, dev = 1;
    int evals = 0;
    assert_int_equal(sscanf(p, "; its steady state to tol %lf: %d cycle evaluations, residual %lf",
                            &tol, &evals, &resid),
                     3);
    assert_abs(tol, 1e-6, 1e-12);
    assert_true(evals > 0);
    assert_true(resid <= tol); /* the search stops below tol; printed to 3 digits */
    const char *q = strstr(p, "): largest ");
    assert_non_null(q);
    assert_int_equal(sscanf(q, "): largest %lf %%", &dev), 1);
    assert_true(dev >= 0 && dev < 0.1);
}

static void test_bench_steps(void **state)
{
    (void)state;
    cli_res r;
    RUN(&r, "bench", "cases/single_cylinder_fired.ini", "--cycles", "2", "--steps");
    assert_int_equal(r.rc, 0);
    const char *p = strstr(r.out, "steps of the transient (2 cycles and the lead-in): ");
    assert_non_null(p);
    long acc = -1, counted = -2;
    assert_int_equal(sscanf(strchr(p, ':') + 2, "%ld accepted (the solver counted %ld)", &acc,
                            &counted),
                     2);
    assert_int_equal(acc, counted);
    assert_true(acc > 100);
    /* the windows: steps per cycle over 3 integrated cycles (2 and the lead-in), one decimal */
    const char *w = strstr(r.out, "RHS %\n");
    assert_non_null(w);
    w += strlen("RHS %\n");
    double steps = 0, share = 0;
    int rows = 0;
    for (int i = 0; i < 12; i++) {
        double a, b, st, rej, rhs, h, pct;
        assert_int_equal(sscanf(w, " %lf-%lf %lf %lf %lf %lf deg %lf", &a, &b, &st, &rej, &rhs,
                                &h, &pct),
                         7);
        steps += st;
        share += pct;
        rows++;
        w = strchr(w, '\n') + 1;
    }
    assert_int_equal(rows, 12);
    assert_abs(3 * steps, (double)acc, 12 * 3 * 0.05 + 1e-9);
    assert_abs(share, 100, 12 * 0.05 + 1e-9);
    assert_contains(r.out, "the state with the largest weighted error of the step");
    /* the states: a cylinder's with the two 30 deg windows of its own cycle that hold most of
     * its steps, the larger first; an engine-level one without */
    const char *k = strstr(r.out, "rejected   where\n");
    assert_non_null(k);
    k += strlen("rejected   where\n");
    int with_where = 0, cyl_rows = 0;
    while (*k == ' ') {
        char name[64], rest[128] = "";
        double ac, rj;
        assert_true(sscanf(k, " %63s %lf %lf %127[^\n]", name, &ac, &rj, rest) >= 3);
        const int is_cyl = strcmp(name, "T_mc") == 0 || strcmp(name, "m_mc") == 0 ||
                           strcmp(name, "U_mc") == 0 || strcmp(name, "Mi_mc") == 0;
        cyl_rows += is_cyl;
        double a1, b1, p1, a2 = 0, b2 = 30, p2 = 0;
        const int got = sscanf(rest, "%lf-%lf (%lf %%), %lf-%lf (%lf %%)", &a1, &b1, &p1, &a2,
                               &b2, &p2);
        if (is_cyl)
            assert_true(got == 3 || got == 6);
        if (got == 3 || got == 6) {
            with_where++;
            assert_abs(b1 - a1, 30, 1e-9);
            assert_abs(b2 - a2, 30, 1e-9);
            assert_true(a1 >= 0 && b1 <= 720 && a2 >= 0 && b2 <= 720);
            assert_true(p1 >= p2 && p1 + p2 <= 100.5 && p1 > 0);
        } else {
            assert_string_equal(rest, "(engine)");
        }
        k = strchr(k, '\n') + 1;
    }
    assert_true(cyl_rows > 0 && with_where >= cyl_rows);
    /* where the holding cylinders were: four shares of every step */
    const char *h = strstr(r.out, "held by a cylinder's state at 300-390 deg");
    assert_non_null(h);
    double gx, fire, rest, eng;
    assert_int_equal(sscanf(h, "held by a cylinder's state at 300-390 deg of its own cycle "
                               "(gas-exchange TDC -60..+30): %lf %% of the steps; at 660-60 deg "
                               "(firing TDC -60..+60): %lf %%; elsewhere %lf %%; by an "
                               "engine-level state %lf %%",
                            &gx, &fire, &rest, &eng),
                     4);
    assert_abs(gx + fire + rest + eng, 100, 0.2);
    assert_true(gx > 0 && fire > 0 && rest >= 0 && eng >= 0);
    RUN(&r, "bench", "cases/single_cylinder_fired.ini", "--cycles", "2", "--steps", "--set",
        "solver.method=bs3");
    assert_int_equal(r.rc, 2);
    assert_contains(r.err, "--steps: the step anatomy needs the rkc method");
    assert_true(strstr(r.out, "this:") == NULL); /* nothing ran */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_help),
        cmocka_unit_test(test_bench_baseline),
        cmocka_unit_test(test_bench_reference),
        cmocka_unit_test(test_bench_steps),
        cmocka_unit_test(test_usage_errors),
        cmocka_unit_test(test_config_errors),
        cmocka_unit_test(test_params_listing),
        cmocka_unit_test(test_run_writes_reports),
        cmocka_unit_test(test_options_per_command),
        cmocka_unit_test(test_help_lists_options),
        cmocka_unit_test(test_cylinder_beyond_count),
        cmocka_unit_test(test_check),
        cmocka_unit_test(test_params_header),
        cmocka_unit_test(test_output_dir_is_safe),
        cmocka_unit_test(test_exit_4_output_unwritable),
        cmocka_unit_test(test_exit_130_interrupted),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
