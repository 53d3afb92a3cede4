/* cli_: argument parsing, help texts and the commands run, steady, sweep, bench, check, plot,
 * params and effects.
 * Invariant: every failure path prints one diagnostic naming what is wrong and returns the
 * documented exit status; nothing here exits the process.  Each command accepts only the options
 * of its row in the command table (commands[]), which is also what its help text lists; any
 * other option is a usage error (exit 2) that names the option and the command. */
#include "tdsim/cli.h"
#include "tdsim/bench.h"
#include "tdsim/calfit.h"
#include "tdsim/calout.h"
#include "tdsim/cfg.h"
#include "tdsim/cmp.h"
#include "tdsim/cmpout.h"
#include "tdsim/diag.h"
#include "tdsim/error.h"
#include "tdsim/fxlib.h"
#include "tdsim/meas.h"
#include "tdsim/model.h"
#include "tdsim/param.h"
#include "tdsim/plot.h"
#include "tdsim/report.h"
#include "tdsim/sweep.h"
#include "tdsim/text.h"
#include "tdsim/units.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define EXIT_USAGE 2
#define MAX_SETS 256
#define STR_(x) #x
#define XSTR(x) STR_(x) /* a macro's value as a string literal (help texts) */

static const char *const usage_main =
    "tdsim — crank-angle-resolved turbocharged diesel engine simulator\n"
    "\n"
    "usage: tdsim COMMAND [ARGS]\n"
    "\n"
    "commands:\n"
    "  run CASE.ini      simulate a case: steady state, then the transient; write reports\n"
    "  steady CASE.ini   find the periodic steady state only\n"
    "  check CASE.ini    read and validate a case (includes, keys, data and map files) without\n"
    "                    running it\n"
    "  params [SECTION]  list every model parameter: key, unit, default, range, description\n"
    "  effects [NAME]    list the effect library: physics the default model leaves out, each\n"
    "                    switched on by [effects] NAME = on, with its parameters and signature\n"
    "  bench CASE.ini    time a case: real-time factor, wall time per cycle, RHS cost\n"
    "  sweep CASE.ini    run the variants of a case's [sweep] section concurrently\n"
    "  compare CASE.ini  compare the model with the case's [measurement.NAME] data: where it\n"
    "                    fails, by channel, window and point; CSV files, plots, report.html\n"
    "  calibrate CASE.ini  fit the case's [calibrate] params to its measurements (NLopt):\n"
    "                    values, standard errors, correlations, what the data cannot tell apart\n"
    "  diagnose CASE.ini which physical effect is missing or which constant is wrong: every\n"
    "                    effect and fit constant screened, the best fitted, tested, ranked\n"
    "  plot DIR          draw the PNG plots of a run or sweep directory with gnuplot\n"
    "  help COMMAND      detailed help for a command (the options it takes)\n"
    "\n"
    "options (each command takes only those its help lists):\n"
    "  --set SECTION.KEY=VALUE   override a parameter (repeatable; see `tdsim params`):\n"
    "                            run, steady, sweep, compare, calibrate, diagnose, bench, check\n"
    "  --out DIR                 output directory (default out/<case name>): run, steady, sweep,\n"
    "                            compare, calibrate, diagnose\n"
    "\n"
    "exit status: 0 success (a stalled engine is a result, see summary.csv), 2 bad input or\n"
    "usage, 3 the simulation failed, 4 an output file could not be written, 130 interrupted.\n";

static const char *const usage_run =
    "usage: tdsim run CASE.ini [--out DIR] [--set SECTION.KEY=VALUE]... [--traces] [--no-plots]\n"
    "                          [--quiet]\n"
    "\n"
    "Loads CASE.ini (and the files it includes), finds the initial periodic steady state\n"
    "([steady]), then simulates [run] cycles — or, with run.until_periodic = true, cycles until\n"
    "the cycle repeats — and writes into the output directory (default out/<case name>):\n"
    "  cycles.csv    one row per engine cycle (engine columns, then per cylinder _cylK)\n"
    "  summary.csv   one row: status (ok | stalled), droop, recovery time, final state\n"
    "  traces.csv    with --traces: crank-angle traces of run.trace_cycles (default: the last)\n"
    "  *.png         plots (gnuplot), unless --no-plots or gnuplot is missing\n"
    "Files appear only when complete (written to a temporary name, then renamed).\n"
    "\n"
    "  --out DIR      output directory\n"
    "  --set S.K=V    override a parameter after the files are read (repeatable)\n"
    "  --traces       write traces.csv\n"
    "  --no-plots     do not draw plots\n"
    "  --quiet        no progress messages on stderr\n";

static const char *const usage_steady =
    "usage: tdsim steady CASE.ini [--plain] [--out DIR] [--set SECTION.KEY=VALUE]... [--quiet]\n"
    "\n"
    "Finds the periodic steady state of the case as the fixed point of the one-cycle map with\n"
    "Anderson acceleration (KINSOL), or with --plain by relaxing cycle after cycle, prints how\n"
    "many cycle evaluations it needed, and writes the steady cycle as DIR/steady.csv (default\n"
    "DIR: out/<case name>/steady): its cycles.csv row and the search's evaluations, residual and\n"
    "governor setting.\n"
    "Governed engines (crank.mode = free, injection.mode = pump) with governor.match_speed find\n"
    "the governor setting that holds operating.speed_rpm; with crank.mode = fixed_speed the speed\n"
    "(and the rack, on a dynamometer) are held.\n"
    "\n"
    "  --plain        relax cycle after cycle instead of the accelerated iteration\n"
    "  --out DIR      output directory (default out/<case name>)\n"
    "  --set S.K=V    override a parameter after the files are read (repeatable)\n"
    "  --quiet        no progress messages on stderr\n";

static const char *const usage_params =
    "usage: tdsim params [SECTION]\n"
    "\n"
    "Lists the model parameters (all sections, or one): key with its unit, default, valid range,\n"
    "and description. Per-cylinder keys accept KEY_cylN to set cylinder N only.  It takes no\n"
    "options.\n";

static const char *const usage_effects =
    "usage: tdsim effects [NAME] [--csv]\n"
    "\n"
    "Lists the effect library (all effects, or the one named): for each effect its physics and\n"
    "source, whether it acts on the model or on how a measured trace is read, its parameters (key\n"
    "as SECTION.KEY with its unit; for a fitted one the value at which the effect does nothing and\n"
    "the bounds of a fit) and its signature (the channels and windows it should move).  Switch an\n"
    "effect on with [effects] NAME = on in a case file or `--set effects.NAME=on`; its\n"
    "parameters are the keys of [NAME], set, swept and fitted like any other.\n"
    "\n"
    "  --csv          one row per parameter: effect,key,unit,off,lower,upper,description\n";

static const char *const usage_bench =
    "usage: tdsim bench CASE.ini [--cycles N] [--set SECTION.KEY=VALUE]... [--reference]\n"
    "                            [--baseline 'S.K=V;S.K=V'] [--warm-from S.K=V] [--steps]\n"
    "\n"
    "Runs the case (steady state, then the transient; no reports) and prints the simulated\n"
    "seconds per wall second (real-time factor) end to end and of the transient alone, the wall\n"
    "time per engine cycle, the steps and right-hand-side evaluations per cycle, the bare cost of\n"
    "one right-hand-side evaluation measured in the same run, its share of the wall time, and\n"
    "the peak memory.\n"
    "\n"
    "  --cycles N     simulate N transient cycles (default: run.cycles of the case)\n"
    "  --set S.K=V    override a parameter after the files are read (repeatable)\n"
    "  --reference    also run a 1/16 deg RK4 reference, its steady state converged to " XSTR(BENCH_REF_STEADY_TOL) "\n"
    "                 (so that its own search adds next to no offset), and print the largest\n"
    "                 deviation of the per-cycle outputs from it\n"
    "  --baseline L   also run with the overrides L (';'-separated, e.g. another solver) in the\n"
    "                 same process, in 3 pairs taken in turn with the case's own run, and print\n"
    "                 the median of the pairs' speed ratios (a machine whose speed drifts moves\n"
    "                 both runs of a pair alike) and their range; each side's fastest run shown\n"
    "  --warm-from A  the steady state cold, warm from the state of the case with A (a\n"
    "                 neighbouring operating point) and by plain relaxation: evaluations of each\n"
    "  --steps        where the transient's steps go (adaptive rkc only): its steps, rejections\n"
    "                 and RHS evaluations by the angle within the firing interval, and the states\n"
    "                 whose error held them (the largest weighted error of each step)\n";

static const char *const usage_sweep =
    "usage: tdsim sweep CASE.ini [-j N] [--out DIR] [--set SECTION.KEY=VALUE]... [--no-plots]\n"
    "                            [--quiet]\n"
    "\n"
    "Runs every variant of the case's [sweep] section — the values of sweep.key (with\n"
    "sweep.key2: their grid) and the zipped variants sweep.variant1..16 ('label: s.k=v; s.k=v')\n"
    "— on N threads at once (default: all processors).  Each variant writes cycles.csv and\n"
    "summary.csv into DIR/<label>/ (default DIR: out/<case name>); DIR/sweep_summary.csv has one\n"
    "row per variant: the swept values, the status (ok | stalled | failed) and the summary.\n"
    "sweep.mode = steady finds each variant's steady state instead (a full-load curve, say).\n"
    "A failed variant is reported in its row and does not stop the others.  Progress shows on\n"
    "stderr when it is a terminal.\n"
    "\n"
    "  -j N, -jN      run N variants at once (1..64; --jobs N as well)\n"
    "  --out DIR      output directory\n"
    "  --set S.K=V    override a parameter of every variant (repeatable)\n"
    "  --no-plots     do not draw plots\n"
    "  --quiet        no progress or per-variant messages on stderr\n";

static const char *const usage_compare =
    "usage: tdsim compare CASE.ini [--out DIR] [-j N] [--set SECTION.KEY=VALUE]... [--no-plots]\n"
    "                              [--quiet]\n"
    "\n"
    "Reads the case and its measurements ([measurement.NAME] sections: kind = trace, cycles or\n"
    "points; see README, Comparing with measurements), runs the model for each (traces at their\n"
    "operating point, transients, the steady state of every points row, N at once), processes\n"
    "measured and model cylinder pressures alike (pegging, TDC phasing, cycle averaging, heat\n"
    "release) and writes into DIR (default out/<case name>/compare):\n"
    "  compare.csv          bias, RMSE, NRMSE, largest error and where, chi^2/dof and share of\n"
    "                       the error per measurement x channel x window\n"
    "  features.csv         pmax, IMEP, polytropic indices, burn angles, TDC shift, ... measured\n"
    "                       and model\n"
    "  residuals_NAME.csv   every compared value: x, measured, model, residual, sigma\n"
    "  trace_NAME.csv       the processed measured and model traces and heat-release rates\n"
    "  *.png, compare.gp    overlays, residuals, parity plots (gnuplot), unless --no-plots\n"
    "  report.html          one self-contained page, worst first\n"
    "and prints the five worst entries.  Measurement keys are set like any other:\n"
    "--set measurement.NAME.tdc_shift_deg=0.8.\n"
    "\n"
    "  --out DIR      output directory\n"
    "  -j N, -jN      run N model runs at once (1..64; default: all processors)\n"
    "  --set S.K=V    override a parameter after the files are read (repeatable)\n"
    "  --no-plots     do not draw plots\n"
    "  --quiet        no progress messages on stderr\n";

static const char *const usage_calibrate =
    "usage: tdsim calibrate CASE.ini [--out DIR] [-j N] [--resume] [--set SECTION.KEY=VALUE]...\n"
    "                                [--no-plots] [--quiet]\n"
    "\n"
    "Fits the keys the case's [calibrate] section names (params = friction.c1 friction.c2 ...;\n"
    "any real model key, key_cylN per cylinder, or measurement.NAME.key) to its measurements:\n"
    "NLopt minimises the chi^2 of tdsim compare (or Huber's loss) within the bounds, then the\n"
    "Jacobian at the optimum gives standard errors, 95 % intervals, correlations and the\n"
    "parameter combinations the data cannot tell apart.  Keys of [calibrate] (see tdsim params\n"
    "calibrate): bounds.KEY = LOWER UPPER, scale.KEY = lin | log, algorithm, global, maxeval,\n"
    "xtol_rel, starts, seed, robust = none | huber, measurements = all | NAME[:WEIGHT] ...\n"
    "Progress (evaluation, best objective, parameters, time) goes to stderr.  Writes into DIR\n"
    "(default out/<case name>/calibrate):\n"
    "  calibrated.ini       the case (included) with the fitted values: tdsim run and tdsim\n"
    "                       compare take it as it is; rewritten at every improvement\n"
    "  history.csv          every evaluation: evaluation, wall_time_s, objective, parameters\n"
    "  parameters.csv       name, unit, initial, fitted, lower, upper, at_bound, std_error,\n"
    "                       ci95_low, ci95_high\n"
    "  correlation.csv      the correlation matrix of the fitted parameters\n"
    "  identifiability.csv  eigenvalues and vectors, condition number, what is not identifiable\n"
    "  objective.png        the objective over the evaluations (gnuplot)\n"
    "  before/, after/      tdsim compare's files at the start and at the fitted values\n"
    "and prints the objective before -> after (the lowest of the optimiser's chain of warm\n"
    "starts), the chi2 after (the fitted point compared fresh, as tdsim compare of\n"
    "calibrated.ini compares it; after/ and the standard errors use it) and each parameter +-\n"
    "its standard error, with warnings (at a bound, not identifiable, not converged).\n"
    "Ctrl-C stops it (exit 130) with calibrated.ini holding the best point so far; --resume\n"
    "continues from DIR/history.csv.\n"
    "\n"
    "  --out DIR      output directory\n"
    "  -j N, -jN      model runs at once (1..64; default: all processors)\n"
    "  --resume       continue the calibration whose history.csv is in DIR\n"
    "  --set S.K=V    override a parameter after the files are read (repeatable)\n"
    "  --no-plots     do not draw plots\n"
    "  --quiet        no progress messages on stderr\n";

static const char *const usage_diagnose =
    "usage: tdsim diagnose CASE.ini [--effects LIST] [--exclude LIST] [--candidates effects|params|all]\n"
    "                               [--measurements LIST] [--refit] [--top N] [-j N] [--out DIR]\n"
    "                               [--set S.K=V]...\n"
    "                               [--no-plots] [--quiet]\n"
    "\n"
    "Which physical effect is missing, or which constant is wrong.  The candidates are the effects\n"
    "of the library (tdsim effects: switched on, their fit parameters from their off values) and\n"
    "the registered fit constants (tdsim params: PARAM_FIT keys, per cylinder on an engine of\n"
    "several).  Baseline: the case's comparison (with --refit its [calibrate] params fitted first,\n"
    "and with every candidate).  Screening: a score test of every candidate from one Jacobian of\n"
    "the residuals; fits (NLopt) of the N best (--top, default 3); the likelihood-ratio p-value\n"
    "(chi-square, with the 50:50 boundary mixture for a parameter whose off value is its bound),\n"
    "Bonferroni-corrected over the candidates screened, at the level 0.05; ranking by Delta AIC.\n"
    "A candidate is significant when its p-value is below the level and its fit leaves noise-like\n"
    "residuals (chi^2/dof below the 99.9 % point); two whose Delta AIC differ by less than 2 are\n"
    "not distinguishable, and probe runs name the measurement that would separate them.  When\n"
    "nothing explains the error, the residual signature says where it sits and what it grows\n"
    "with.  Writes into DIR (default out/<case name>/diagnose):\n"
    "  diagnosis.csv        rank, candidate, kind, params, chi2_before, chi2_after, delta_aic,\n"
    "                       p_value, explained_pct, improved_where, verdict, delta_chi2,\n"
    "                       delta_bic, p_raw, screen_delta_chi2, fitted_values\n"
    "  with_NAME.ini        the case with candidate NAME switched on and fitted (tdsim compare)\n"
    "  before/, with_NAME/  tdsim compare's files at the base point and with the top three\n"
    "  report.html          the verdict, the table, before/after overlays of the top three\n"
    "and prints the table and the verdict.\n"
    "\n"
    "  --effects LIST     only these effects (comma or blank separated)\n"
    "  --exclude LIST     leave out these effects or keys\n"
    "  --candidates WHAT  effects, params or all (default all)\n"
    "  --measurements LIST  only these measurements of the case, NAME[:WEIGHT] (comma or blank\n"
    "                     separated; default all, each with its own weight)\n"
    "  --refit            fit the case's [calibrate] params first and jointly with each candidate\n"
    "  --top N            candidates fitted (1..20; default 3)\n"
    "  --out DIR          output directory\n"
    "  -j N, -jN          model runs at once (1..64; default: all processors)\n"
    "  --set S.K=V        override a parameter after the files are read (repeatable)\n"
    "  --no-plots         do not draw plots\n"
    "  --quiet            no progress messages on stderr\n";

static const char *const usage_check =
    "usage: tdsim check CASE.ini [--set SECTION.KEY=VALUE]...\n"
    "\n"
    "Reads CASE.ini and the files it includes and validates everything a run would read, without\n"
    "running it: every section and key, every value and its range, required keys, the cross-key\n"
    "checks, per-cylinder keys against engine.cylinders, the thermodynamic data file\n"
    "(thermo.nasa7_file) and, with engine.airpath = turbocharged, the compressor and turbine\n"
    "maps, the files of its measurements and its [calibrate] section (what needs no model run).\n"
    "Prints 'ok: CASE (N keys set, M cylinders)' and exits 0, or prints the first problem\n"
    "(FILE:LINE: section.key: what is wrong) and exits 2.  The variants of a [sweep] section are\n"
    "checked when the sweep runs.\n"
    "\n"
    "  --set S.K=V    override a parameter after the files are read (repeatable)\n";

static const char *const usage_plot =
    "usage: tdsim plot DIR\n"
    "\n"
    "Draws PNG plots with gnuplot from DIR/cycles.csv (a run) or DIR/sweep_summary.csv (a sweep):\n"
    "speed, rack, boost and turbocharger speed per cycle, and per-cylinder fuel and pmax.  It takes\n"
    "no options.\n";

/* The options a command may take (bits of cli_command.options). */
enum {
    OPT_OUT = 1 << 0,     /* --out DIR */
    OPT_SET = 1 << 1,     /* --set SECTION.KEY=VALUE, --set=... */
    OPT_TRACES = 1 << 2,  /* --traces */
    OPT_NO_PLOTS = 1 << 3, /* --no-plots */
    OPT_QUIET = 1 << 4,   /* --quiet */
    OPT_PLAIN = 1 << 5,   /* --plain */
    OPT_JOBS = 1 << 6,    /* -j N, -jN, --jobs N */
    OPT_CYCLES = 1 << 7,  /* --cycles N */
    OPT_REFERENCE = 1 << 8, /* --reference */
    OPT_BASELINE = 1 << 9, /* --baseline "S.K=V;S.K=V" */
    OPT_WARM = 1 << 10,   /* --warm-from S.K=V */
    OPT_RESUME = 1 << 11, /* --resume */
    OPT_CSV = 1 << 12,    /* --csv */
    OPT_DIAG = 1 << 13,   /* --effects --exclude --candidates --measurements LIST, --refit, --top N */
    OPT_STEPS = 1 << 14   /* --steps */
};

/* A command: its name, the options it takes, what its one argument is (NULL: none required,
 * an optional SECTION for params) and its help. */
typedef struct cli_command {
    const char *name;
    unsigned options;
    const char *argument; /* "a case file", "a run or sweep directory", or NULL (optional) */
    const char *const *help;
} cli_command;

static const cli_command commands[] = {
    {"run", OPT_OUT | OPT_SET | OPT_TRACES | OPT_NO_PLOTS | OPT_QUIET, "a case file", &usage_run},
    {"steady", OPT_PLAIN | OPT_OUT | OPT_SET | OPT_QUIET, "a case file", &usage_steady},
    {"sweep", OPT_JOBS | OPT_OUT | OPT_SET | OPT_NO_PLOTS | OPT_QUIET, "a case file", &usage_sweep},
    {"compare", OPT_JOBS | OPT_OUT | OPT_SET | OPT_NO_PLOTS | OPT_QUIET, "a case file",
     &usage_compare},
    {"calibrate", OPT_JOBS | OPT_OUT | OPT_SET | OPT_RESUME | OPT_NO_PLOTS | OPT_QUIET,
     "a case file", &usage_calibrate},
    {"diagnose", OPT_JOBS | OPT_OUT | OPT_SET | OPT_DIAG | OPT_NO_PLOTS | OPT_QUIET, "a case file",
     &usage_diagnose},
    {"bench", OPT_CYCLES | OPT_SET | OPT_REFERENCE | OPT_BASELINE | OPT_WARM | OPT_STEPS, "a case file",
     &usage_bench},
    {"check", OPT_SET, "a case file", &usage_check},
    {"plot", 0, "a run or sweep directory", &usage_plot},
    {"params", 0, NULL, &usage_params},
    {"effects", OPT_CSV, NULL, &usage_effects},
};
#define NCOMMANDS (sizeof commands / sizeof commands[0])

typedef struct cli_args {
    const cli_command *cmd;
    const char *case_path;
    const char *out_dir;
    const char *sets[MAX_SETS];
    size_t nsets;
    int traces, plots, quiet, plain, cycles, jobs, reference, resume, csv, steps;
    const char *baseline;  /* bench: "S.K=V;S.K=V" */
    const char *warm_from; /* bench: S.K=V */
    const char *effects, *exclude, *measurements; /* diagnose */
    int candidates, refit, top;
} cli_args;

/* Print "tdsim: WHAT ARG" and the help hint; return the usage exit status. */
static int usage_error(FILE *err, const char *what, const char *arg)
{
    char quoted[256];
    fprintf(err, "tdsim: %s%s%s\n(see tdsim --help)\n", what, arg ? " " : "",
            arg ? text_escape(quoted, sizeof quoted, arg) : "");
    return EXIT_USAGE;
}

/* The command named name, or NULL. */
static const cli_command *find_command(const char *name)
{
    for (size_t i = 0; i < NCOMMANDS; i++)
        if (strcmp(commands[i].name, name) == 0)
            return &commands[i];
    return NULL;
}

/* "--out --set ...": the options of a command, for messages. */
static void option_list(unsigned options, char *buf, size_t n)
{
    static const struct {
        unsigned bit;
        const char *name;
    } names[] = {{OPT_JOBS, "-j"},          {OPT_PLAIN, "--plain"},   {OPT_CYCLES, "--cycles"},
                 {OPT_OUT, "--out"},        {OPT_SET, "--set"},       {OPT_TRACES, "--traces"},
                 {OPT_NO_PLOTS, "--no-plots"}, {OPT_QUIET, "--quiet"},
                 {OPT_REFERENCE, "--reference"}, {OPT_STEPS, "--steps"}, {OPT_BASELINE, "--baseline"},
                 {OPT_WARM, "--warm-from"}, {OPT_RESUME, "--resume"},
                 {OPT_CSV, "--csv"}, {OPT_DIAG, "--effects --exclude --candidates --measurements --refit --top"}};
    size_t used = 0;
    buf[0] = '\0';
    for (size_t i = 0; i < sizeof names / sizeof names[0] && used < n; i++) {
        if (!(options & names[i].bit))
            continue;
        int w = snprintf(buf + used, n - used, "%s%s", used ? " " : "", names[i].name);
        if (w < 0)
            break;
        used += (size_t)w;
    }
    if (!used)
        snprintf(buf, n, "none");
}

/* The option bit that argument s spells (0: not an option tdsim knows). */
static unsigned option_of(const char *s)
{
    if (strcmp(s, "--set") == 0 || strncmp(s, "--set=", 6) == 0)
        return OPT_SET;
    if (strcmp(s, "--out") == 0)
        return OPT_OUT;
    if (strcmp(s, "--traces") == 0)
        return OPT_TRACES;
    if (strcmp(s, "--no-plots") == 0)
        return OPT_NO_PLOTS;
    if (strcmp(s, "--quiet") == 0)
        return OPT_QUIET;
    if (strcmp(s, "--plain") == 0)
        return OPT_PLAIN;
    if (strcmp(s, "-j") == 0 || strcmp(s, "--jobs") == 0 ||
        (strncmp(s, "-j", 2) == 0 && s[2] >= '0' && s[2] <= '9'))
        return OPT_JOBS;
    if (strcmp(s, "--cycles") == 0)
        return OPT_CYCLES;
    if (strcmp(s, "--steps") == 0)
        return OPT_STEPS;
    if (strcmp(s, "--reference") == 0)
        return OPT_REFERENCE;
    if (strcmp(s, "--baseline") == 0)
        return OPT_BASELINE;
    if (strcmp(s, "--warm-from") == 0)
        return OPT_WARM;
    if (strcmp(s, "--resume") == 0)
        return OPT_RESUME;
    if (strcmp(s, "--csv") == 0)
        return OPT_CSV;
    if (strcmp(s, "--effects") == 0 || strcmp(s, "--exclude") == 0 ||
        strcmp(s, "--measurements") == 0 || strcmp(s, "--candidates") == 0 || strcmp(s, "--refit") == 0 || strcmp(s, "--top") == 0)
        return OPT_DIAG;
    return 0;
}

/* Parse s as a whole decimal count in [lo, hi] (digits only: no sign, space or "0x");
 * returns 0 on success. */
static int parse_count(const char *s, long lo, long hi, int *v)
{
    if (!*s || strspn(s, "0123456789") != strlen(s) || strlen(s) > 9)
        return -1;
    long x = strtol(s, NULL, 10);
    if (x < lo || x > hi)
        return -1;
    *v = (int)x;
    return 0;
}

/* Parse argv[first..] for a->cmd: only its own options, at most one argument. */
static int parse_args(int argc, char **argv, int first, cli_args *a, FILE *err)
{
    const cli_command *cmd = a->cmd;
    for (int i = first; i < argc; i++) {
        const char *s = argv[i];
        const unsigned opt = option_of(s);
        if (opt && !(cmd->options & opt)) {
            char list[128], what[256];
            option_list(cmd->options, list, sizeof list);
            snprintf(what, sizeof what, "%s does not take the option", cmd->name);
            fprintf(err, "tdsim: %s %s (its options: %s)\n(see tdsim help %s)\n", what, s, list,
                    cmd->name);
            return EXIT_USAGE;
        }
        switch (opt) {
        case OPT_SET: {
            const char *v = s[5] == '=' ? s + 6 : NULL;
            if (!v && i + 1 >= argc)
                return usage_error(err, "--set needs", "SECTION.KEY=VALUE");
            if (a->nsets >= MAX_SETS)
                return usage_error(err, "too many --set options", NULL);
            a->sets[a->nsets++] = v ? v : argv[++i];
            break;
        }
        case OPT_OUT:
            if (i + 1 >= argc)
                return usage_error(err, "--out needs a directory", NULL);
            a->out_dir = argv[++i];
            if (!*a->out_dir)
                return usage_error(err, "--out needs a directory, got an empty name", NULL);
            break;
        case OPT_TRACES: a->traces = 1; break;
        case OPT_NO_PLOTS: a->plots = 0; break;
        case OPT_QUIET: a->quiet = 1; break;
        case OPT_PLAIN: a->plain = 1; break;
        case OPT_JOBS: {
            const char *num = s[2] >= '0' && s[2] <= '9' ? s + 2 : NULL; /* -j4 as well as -j 4 */
            if (!num && i + 1 >= argc)
                return usage_error(err, "-j needs a number", NULL);
            if (!num)
                num = argv[++i];
            if (parse_count(num, 1, 64, &a->jobs) != 0)
                return usage_error(err, "-j must be a thread count (1..64), got", num);
            break;
        }
        case OPT_CYCLES:
            if (i + 1 >= argc)
                return usage_error(err, "--cycles needs a number", NULL);
            if (parse_count(argv[++i], 1, 1000000, &a->cycles) != 0)
                return usage_error(err, "--cycles must be a cycle count (1..1000000), got",
                                   argv[i]);
            break;
        case OPT_REFERENCE: a->reference = 1; break;
        case OPT_STEPS: a->steps = 1; break;
        case OPT_RESUME: a->resume = 1; break;
        case OPT_CSV: a->csv = 1; break;
        case OPT_DIAG:
            if (strcmp(s, "--refit") == 0) {
                a->refit = 1;
                break;
            }
            if (i + 1 >= argc)
                return usage_error(err, s, "needs a value");
            if (strcmp(s, "--effects") == 0) {
                a->effects = argv[++i];
            } else if (strcmp(s, "--exclude") == 0) {
                a->exclude = argv[++i];
            } else if (strcmp(s, "--measurements") == 0) {
                a->measurements = argv[++i];
            } else if (strcmp(s, "--top") == 0) {
                if (parse_count(argv[++i], 1, 20, &a->top) != 0)
                    return usage_error(err, "--top must be a count (1..20), got", argv[i]);
            } else {
                const char *w = argv[++i];
                a->candidates = strcmp(w, "effects") == 0  ? DIAG_CAND_EFFECTS
                                : strcmp(w, "params") == 0 ? DIAG_CAND_PARAMS
                                : strcmp(w, "all") == 0    ? DIAG_CAND_ALL
                                                           : -1;
                if (a->candidates < 0)
                    return usage_error(err, "--candidates must be effects, params or all, got", w);
            }
            break;
        case OPT_BASELINE:
        case OPT_WARM:
            if (i + 1 >= argc || !argv[i + 1][0] || !strchr(argv[i + 1], '='))
                return usage_error(err, opt == OPT_WARM ? "--warm-from needs"
                                                        : "--baseline needs",
                                   "SECTION.KEY=VALUE[;SECTION.KEY=VALUE...]");
            if (opt == OPT_WARM)
                a->warm_from = argv[++i];
            else
                a->baseline = argv[++i];
            break;
        default:
            if (s[0] == '-' && s[1] != '\0')
                return usage_error(err, "unknown option", s);
            if (a->case_path)
                return usage_error(err, "unexpected argument", s);
            a->case_path = s;
        }
    }
    return 0;
}

typedef struct log_ctx {
    FILE *err;
    int quiet;
} log_ctx;

static void log_cb(void *ctx, int level, const char *msg)
{
    log_ctx *l = ctx;
    if (l->quiet && level == 0)
        return;
    fprintf(l->err, "tdsim: %s\n", msg);
}

/* The whole registry a case file may use (every layer's sections). */
static void full_registry(param_registry *r)
{
    calfit_case_registry(r);
}

/* Allocate the whole case block (a calfit_case, whose first member is the measurement case,
 * whose first is the sweep case *P points at: free(*P) frees it) and load the case into it
 * (with the --set overrides), and check its per-cylinder keys against engine.cylinders; on
 * failure the error is printed, nothing is left allocated and the exit code is returned. */
static int load_case(const cli_args *a, sweep_case **P, cfg **c, FILE *err)
{
    calfit_case *M = calloc(1, sizeof *M);
    *P = M ? &M->mc.sc : NULL;
    if (!*P) {
        fprintf(err, "tdsim: out of memory\n");
        return 4;
    }
    param_registry reg;
    full_registry(&reg);
    td_error e;
    td_error_clear(&e);
    td_status st = cfg_load(a->case_path, a->sets, a->nsets, M, reg.b, reg.n, c, &e);
    if (st == TD_OK)
        st = cfg_check_cylinders(*c, *P, "engine.cylinders", &e);
    if (st) {
        fprintf(err, "tdsim: %s\n", e.msg);
        cfg_free(*c);
        *c = NULL;
        free(*P);
        *P = NULL;
        return td_status_exit_code(st);
    }
    return 0;
}

/* The default output directory "out/LABEL" (n bytes) of a case: LABEL is case.name, else the
 * case file's base name, made safe as one directory name (no '/', no "..", no leading dot). */
static void default_out_dir(char *dir, size_t n, const sweep_case *P, const cfg *c)
{
    char label[256];
    const char *name = P->c.case_.name[0] ? P->c.case_.name : cfg_case_name(c);
    snprintf(dir, n, "out/%s", text_dir_label(label, sizeof label, name));
}

/* The command's output folder: --out, or out/<case> with the command's own subfolder (sub: NULL
 * for none), so that one command never overwrites another's reports. */
static void command_out_dir(char *dir, size_t n, const cli_args *a, const sweep_case *P,
                            const cfg *c, const char *sub)
{
    if (a->out_dir) {
        snprintf(dir, n, "%s", a->out_dir);
        return;
    }
    default_out_dir(dir, n, P, c);
    if (sub)
        strncat(dir, sub, n - strlen(dir) - 1);
}

static void print_summary(FILE *out, const record_summary *s, const char *dir)
{
    fprintf(out, "status: %s\n", s->stalled ? "stalled" : "ok");
    if (s->stalled)
        fprintf(out, "stalled in cycle %d\n", s->stall_cycle);
    fprintf(out, "cycles: %d\n", s->cycles);
    if (s->steady_evals > 0)
        fprintf(out, "steady state: %d cycle evaluations (residual %.2g)\n", s->steady_evals,
                s->steady_residual);
    if (s->periodic_after > 0)
        fprintf(out, "periodic after %d cycles\n", s->periodic_after);
    fprintf(out, "speed: initial %.1f rpm, minimum %.1f rpm (cycle %d), final %.1f rpm\n",
            s->speed_initial / TD_RPM, s->speed_min / TD_RPM, s->speed_min_cycle,
            s->speed_final / TD_RPM);
    if (s->recovered)
        fprintf(out, "droop: max %.2f %%, final %.2f %%; recovery time %.2f s\n", s->droop_max_pct,
                s->droop_final_pct, s->recovery_time);
    else
        fprintf(out, "droop: max %.2f %%, final %.2f %%; not recovered (the speed has not "
                     "settled in the band by the last cycle)\n",
                s->droop_max_pct, s->droop_final_pct);
    if (dir)
        fprintf(out, "reports: %s/cycles.csv, %s/summary.csv\n", dir, dir);
}

static void print_steady(FILE *out, const record_cycle *s)
{
    fprintf(out, "steady cycle: %.1f rpm, brake torque %.1f N m, bmep %.2f bar, bsfc %.1f g/kWh, "
                 "boost %.3f bar, turbocharger %.0f rpm, rack %.3f mm\n",
            s->speed / TD_RPM, s->brake_torque, s->bmep / TD_BAR, s->bsfc / TD_G_PER_KWH,
            s->boost / TD_BAR, s->tc_speed / TD_RPM, s->rack / TD_MM);
}

/* Build the model handle of a loaded case and run it (mode: transient or steady). */
static td_status run_model(const sweep_case *P, const cfg *c, const model_run_opts *ro,
                           sim_result *r, td_error *e)
{
    model *m = NULL;
    td_status st = model_create(&P->c, c, &m, e);
    if (!st)
        st = model_run(m, ro, r, e);
    model_free(m);
    return st;
}

static int cmd_run(const cli_args *a, const volatile int *intr, FILE *out, FILE *err, int steady)
{
    sweep_case *P = NULL;
    cfg *c = NULL;
    int rc = load_case(a, &P, &c, err);
    if (rc)
        return rc;
    if (sweep_defined(&P->sweep)) {
        fprintf(err, "tdsim: %s defines a [sweep]; run it with: tdsim sweep %s\n", a->case_path,
                a->case_path);
        cfg_free(c);
        free(P);
        return 2;
    }
    if (a->plain)
        P->c.steady.method = STEADY_PLAIN;
    char dir[1024];
    command_out_dir(dir, sizeof dir, a, P, c, steady ? "/steady" : NULL);
    log_ctx lc = {err, a->quiet};
    model_run_opts ro = {.mode = steady ? MODEL_STEADY : MODEL_TRANSIENT,
                         .sim = {.out_dir = steady ? NULL : dir, .traces = a->traces,
                                 .log = log_cb, .log_ctx = &lc, .interrupt = intr}};
    sim_result r;
    td_error e;
    td_error_clear(&e);
    td_status st = TD_OK;
    if (steady) /* a bad output directory is found before the work */
        st = report_mkdir(dir, &e);
    if (!st)
        st = run_model(P, c, &ro, &r, &e);
    if (!st && steady) {
        char path[1200];
        snprintf(path, sizeof path, "%s/steady.csv", dir);
        st = report_steady(path, &r.steady, &r.summary, &e);
        if (st)
            sim_result_free(&r);
    }
    if (st) {
        fprintf(err, "tdsim: %s\n", e.msg);
        rc = td_status_exit_code(st);
    } else if (steady) {
        fprintf(out, "status: ok\n");
        fprintf(out, "steady state: %d cycle evaluations (residual %.2g)\n", r.summary.steady_evals,
                r.summary.steady_residual);
        print_steady(out, &r.steady);
        fprintf(out, "report: %s/steady.csv\n", dir);
        sim_result_free(&r);
    } else {
        print_summary(out, &r.summary, dir);
        if (a->plots) {
            td_error pe;
            td_error_clear(&pe);
            td_status ps = plot_dir(dir, &pe);
            if (ps == TD_OK)
                fprintf(out, "plots: %s/*.png\n", dir);
            else if (!a->quiet)
                fprintf(err, "tdsim: no plots: %s\n", pe.msg);
        } else {
            plot_remove(dir);
        }
        sim_result_free(&r);
    }
    cfg_free(c);
    free(P);
    return rc;
}

static int cmd_params(const cli_args *a, FILE *out, FILE *err)
{
    param_registry reg;
    full_registry(&reg);
    td_error e;
    td_status st = param_print(out, reg.b, reg.n, a->case_path, &e);
    if (st) {
        fprintf(err, "tdsim: %s\n", e.msg);
        return td_status_exit_code(st);
    }
    return 0;
}

static int cmd_effects(const cli_args *a, FILE *out, FILE *err)
{
    effect_list all, shown;
    fxlib_all(&all);
    shown = all;
    if (a->case_path) { /* one effect by name */
        const int i = effect_list_find(&all, a->case_path);
        if (i < 0) {
            char names[512] = "";
            for (int k = 0; k < all.n; k++)
                snprintf(names + strlen(names), sizeof names - strlen(names), "%s%s",
                         k ? ", " : "", all.fx[k]->name);
            char quoted[256];
            fprintf(err, "tdsim: effects: no effect '%s' (effects: %s)\n",
                    text_escape(quoted, sizeof quoted, a->case_path), names);
            return EXIT_USAGE;
        }
        shown.n = 1;
        shown.fx[0] = all.fx[i];
    }
    td_error e;
    td_status st = fxlib_print(out, &shown, a->csv, &e);
    if (st) {
        fprintf(err, "tdsim: %s\n", e.msg);
        return td_status_exit_code(st);
    }
    return 0;
}

/* Pairs of baseline and case runs that tdsim bench --baseline takes in turn (odd: a median). */
#define BENCH_PAIRS 3
_Static_assert(BENCH_PAIRS == 3, "median3 takes the median of three");

static double median3(const double v[3])
{
    const double a = v[0], b = v[1], c = v[2];
    return a < b ? (b < c ? b : a < c ? c : a) : (a < c ? a : b < c ? c : b);
}

static void print_bench(FILE *out, const char *what, const bench_stats *b, int ncyl)
{
    const double per = b->cycles + 1; /* the transient's lead-in cycle is integrated too */
    fprintf(out, "%s: real-time factor %.2f x end to end (%.3f s wall for %.3f s, steady state "
                 "%d cycle evaluations), %.2f x transient only\n",
            what, b->sim_time / b->wall_total, b->wall_total, b->sim_time, b->steady_evals,
            b->sim_time / b->wall_transient);
    fprintf(out, "%s: %.2f ms per engine cycle, %.0f steps and %.0f RHS evaluations per cycle, "
                 "RHS %.3f us per evaluation (%d cylinders), %.0f %% of the wall time\n",
            what, 1e3 * b->wall_transient / per, b->steps / per, b->rhs_evals / per,
            b->rhs_evals > 0 ? 1e6 * b->rhs_time / b->rhs_evals : 0, ncyl,
            100 * b->rhs_time / b->wall_transient);
}

/* The step anatomy of bench --steps. */
static void print_anatomy(FILE *out, const bench_anatomy *an)
{
    const double per = an->run.cycles + 1; /* the lead-in cycle too */
    const double deg = an->interval / TD_DEG / BENCH_WINDOWS;
    fprintf(out, "steps of the transient (%d cycles and the lead-in): %ld accepted (the solver "
                 "counted %ld), %ld rejected (%ld of them an unphysical stage), %ld RHS "
                 "evaluations in their stages\n",
            an->run.cycles, an->accepted, an->run.steps, an->rejected, an->unphysical,
            an->stages);
    fprintf(out, "by the angle after a firing TDC (every cylinder's interval of %.0f deg folded "
                 "onto one), per engine cycle:\n",
            an->interval / TD_DEG);
    fprintf(out, "  %-11s %9s %9s %9s %12s %8s\n", "window deg", "steps", "rejected", "RHS",
            "mean step", "RHS %");
    for (int i = 0; i < BENCH_WINDOWS; i++) {
        const bench_window *w = &an->w[i];
        char win[32];
        snprintf(win, sizeof win, "%.0f-%.0f", i * deg, (i + 1) * deg);
        fprintf(out, "  %-11s %9.1f %9.1f %9.1f %8.3f deg %7.1f\n", win, w->accepted / per,
                w->rejected / per, w->stages / per,
                w->accepted > 0 ? w->h_sum / w->accepted / TD_DEG : 0,
                an->stages > 0 ? 100.0 * w->stages / an->stages : 0);
    }
    fprintf(out, "the state with the largest weighted error of the step (cylinder numbers "
                 "dropped), per engine cycle, and where its cylinder was (deg after its own "
                 "firing TDC; 360 is its gas-exchange TDC: the two windows holding most of them):\n");
    fprintf(out, "  %-22s %9s %9s   %s\n", "state", "accepted", "rejected", "where");
    for (int j = 0; j < an->nk && j < 12; j++) {
        const bench_kind *k = &an->k[j];
        char where[96] = "";
        int top[2] = {-1, -1};
        long all = 0;
        for (int i = 0; i < BENCH_LOCAL; i++) {
            all += k->at[i];
            if (k->at[i] > 0 && (top[0] < 0 || k->at[i] > k->at[top[0]])) {
                top[1] = top[0];
                top[0] = i;
            } else if (k->at[i] > 0 && (top[1] < 0 || k->at[i] > k->at[top[1]])) {
                top[1] = i;
            }
        }
        const double w = 720.0 / BENCH_LOCAL;
        size_t l = 0;
        for (int t = 0; t < 2 && top[t] >= 0; t++)
            l += (size_t)snprintf(where + l, sizeof where - l, "%s%.0f-%.0f (%.0f %%)",
                                  t ? ", " : "", top[t] * w, (top[t] + 1) * w,
                                  100.0 * k->at[top[t]] / all);
        fprintf(out, "  %-22s %9.1f %9.1f   %s\n", k->name, k->accepted / per,
                k->rejected / per, all > 0 ? where : "(engine)");
    }
    /* the attempts by where their holding cylinder was: around its gas-exchange TDC (60 deg
     * before to 30 after: the end of the exhaust stroke and the valve overlap), around its firing
     * TDC (60 deg either side: compression end, injection, combustion), elsewhere */
    long gx = 0, fire = 0, cyl_all = 0;
    for (int i = 0; i < BENCH_LOCAL; i++) {
        const double lo = i * 720.0 / BENCH_LOCAL, hi = (i + 1) * 720.0 / BENCH_LOCAL;
        cyl_all += an->at[i];
        if (lo >= 300 && hi <= 390)
            gx += an->at[i];
        if (lo >= 660 || hi <= 60)
            fire += an->at[i];
    }
    const double held = (double)(cyl_all + an->held_engine);
    if (held > 0)
        fprintf(out, "held by a cylinder's state at 300-390 deg of its own cycle (gas-exchange TDC "
                     "-60..+30): %.1f %% of the steps; at 660-60 deg (firing TDC -60..+60): %.1f "
                     "%%; elsewhere %.1f %%; by an engine-level state %.1f %%\n",
                100 * gx / held, 100 * fire / held, 100 * (cyl_all - gx - fire) / held,
                100 * an->held_engine / held);
}

/* Split "a;b;c" (copied into buf) into at most max items. */
static size_t split_sets(const char *list, char *buf, size_t n, const char **items, size_t max)
{
    snprintf(buf, n, "%s", list);
    size_t k = 0;
    for (char *p = strtok(buf, ";"); p && k < max; p = strtok(NULL, ";"))
        items[k++] = p;
    return k;
}

static int cmd_bench(const cli_args *a, const volatile int *intr, FILE *out, FILE *err)
{
    (void)intr;
    sweep_case *P = NULL;
    cfg *c = NULL;
    int rc = load_case(a, &P, &c, err);
    if (rc)
        return rc;
    td_error e;
    td_error_clear(&e);
    model *m = NULL;
    bench_stats now, base;
    record_cycle *rows = NULL, *ref = NULL;
    int nrows = 0, nref = 0;
    const int ncyl = P->c.model.engine.n_cyl;
    if (a->steps && !solve_is_rkc(&P->c.solver)) { /* known before any run */
        fprintf(err, "tdsim: %s: --steps: %s\n", a->case_path, SOLVE_NEEDS_RKC);
        cfg_free(c);
        free(P);
        return 2;
    }
    td_status st = model_create(&P->c, c, &m, &e);
    /* with a baseline, BENCH_PAIRS pairs (baseline, then the case's own run): a ratio within a
     * pair sees the machine at one speed, the median of the pairs drops a pair a drift split */
    double up_total[BENCH_PAIRS], up_trans[BENCH_PAIRS];
    const int pairs = a->baseline ? BENCH_PAIRS : 1;
    for (int i = 0; !st && i < pairs; i++) {
        bench_stats b, t;
        if (a->baseline) {
            char buf[2048];
            const char *items[32];
            const size_t k = split_sets(a->baseline, buf, sizeof buf, items, 32);
            if ((st = bench_time(m, items, k, a->cycles, &b, NULL, NULL, &e)))
                break;
            if (i == 0 || b.wall_total < base.wall_total)
                base = b;
        }
        if ((st = bench_time(m, NULL, 0, a->cycles, &t, a->reference && i == 0 ? &rows : NULL,
                             &nrows, &e)))
            break;
        if (i == 0 || t.wall_total < now.wall_total) {
            const long rss = i == 0 ? t.max_rss_kb : now.max_rss_kb;
            now = t;
            now.max_rss_kb = rss > t.max_rss_kb ? rss : t.max_rss_kb;
        }
        if (a->baseline) {
            up_total[i] = b.wall_total / t.wall_total;
            up_trans[i] = b.wall_transient / t.wall_transient;
        }
    }
    if (!st) {
        if (a->baseline)
            print_bench(out, "baseline", &base, ncyl);
        fprintf(out, "case: %s (%d cycles)\n", a->case_path, now.cycles);
        print_bench(out, "this", &now, ncyl);
        fprintf(out, "peak memory: %ld kB resident\n", now.max_rss_kb);
        if (a->baseline) {
            double lo = up_total[0], hi = up_total[0];
            for (int i = 1; i < pairs; i++) {
                lo = up_total[i] < lo ? up_total[i] : lo;
                hi = up_total[i] > hi ? up_total[i] : hi;
            }
            fprintf(out, "speed-up against the baseline: %.2f x end to end, %.2f x transient "
                         "(median of %d pairs in turn; end to end %.2f-%.2f)\n",
                    median3(up_total), median3(up_trans), pairs, lo, hi);
        }
    }
    if (!st && a->reference) {
        bench_stats rb;
        if (!(st = bench_reference(m, a->cycles, &rb, &ref, &nref, &e))) {
            bench_deviation d;
            bench_deviation_of(rows, ref, nrows < nref ? nrows : nref, &d);
            char sst[160] = "";
            if (rb.steady_evals > 0)
                snprintf(sst, sizeof sst,
                         "; its steady state to tol %.3g: %d cycle evaluations, residual %.3g",
                         BENCH_REF_STEADY_TOL, rb.steady_evals, rb.steady_residual);
            fprintf(out, "deviation from the 1/16 deg RK4 reference (%.1f s%s): largest %.3f %% "
                         "(%s, cycle %d); events %.3f deg (%s), %.3f ms (%s)\n",
                    rb.wall_total, sst, 100 * d.rel, d.column, d.cycle, d.deg, d.deg_column, d.ms,
                    d.ms_column);
        }
    }
    if (!st && a->warm_from) {
        int cold, warm, plain;
        if (!(st = bench_steady(m, a->warm_from, &cold, &warm, &plain, &e)))
            fprintf(out, "steady state: %d cycle evaluations cold, %d warm (from %s), %d by "
                         "plain relaxation\n",
                    cold, warm, a->warm_from, plain);
    }
    if (!st && a->steps) {
        bench_anatomy an;
        if (!(st = bench_steps(m, NULL, 0, a->cycles, &an, &e)))
            print_anatomy(out, &an);
    }
    if (st) {
        fprintf(err, "tdsim: %s\n", e.msg);
        rc = td_status_exit_code(st);
    }
    free(rows);
    free(ref);
    model_free(m);
    cfg_free(c);
    free(P);
    return rc;
}

static int cmd_plot(const cli_args *a, FILE *out, FILE *err)
{
    if (!a->case_path)
        return usage_error(err, "plot needs a run or sweep directory", NULL);
    td_error e;
    td_error_clear(&e);
    td_status st = plot_dir(a->case_path, &e);
    if (st) {
        fprintf(err, "tdsim: %s\n", e.msg);
        return td_status_exit_code(st);
    }
    fprintf(out, "plots: %s/*.png\n", a->case_path);
    return 0;
}

static int cmd_sweep(const cli_args *a, const volatile int *intr, FILE *out, FILE *err)
{
    sweep_case *P = NULL;
    cfg *c = NULL;
    int rc = load_case(a, &P, &c, err);
    if (rc)
        return rc;
    char dir[1024];
    if (a->out_dir)
        snprintf(dir, sizeof dir, "%s", a->out_dir);
    else
        default_out_dir(dir, sizeof dir, P, c);
    sweep_options o = {.out_dir = dir,
                       .jobs = a->jobs,
                       .sets = a->sets,
                       .nsets = a->nsets,
                       .progress = (!a->quiet && isatty(fileno(err))) ? err : NULL,
                       .log = a->quiet ? NULL : err,
                       .interrupt = intr};
    sweep_outcome r;
    td_error e;
    td_error_clear(&e);
    td_status st = sweep_run(P, c, &o, &r, &e);
    cfg_free(c);
    free(P);
    if (st) {
        fprintf(err, "tdsim: %s\n", e.msg);
        return td_status_exit_code(st);
    }
    fprintf(out, "sweep: %d variants: %d ok, %d stalled, %d failed\n", r.variants, r.ok, r.stalled,
            r.failed);
    fprintf(out, "summary: %s/sweep_summary.csv\n", dir);
    if (a->plots) {
        td_error pe;
        td_error_clear(&pe);
        if (plot_dir(dir, &pe) == TD_OK)
            fprintf(out, "plots: %s/*.png\n", dir);
        else if (!a->quiet)
            fprintf(err, "tdsim: no plots: %s\n", pe.msg);
    }
    return 0;
}

typedef struct progress_ctx {
    FILE *err;
} progress_ctx;

static void compare_progress(void *ctx, int done, int total)
{
    progress_ctx *p = ctx;
    fprintf(p->err, "\rtdsim: model runs %d of %d", done, total);
    if (done == total)
        fputc('\n', p->err);
    fflush(p->err);
}

/* The five worst entries and the files written. */
static void print_compare(FILE *out, const cmp *cm, const cmp_result *r, const cmpout_outcome *o,
                          const char *dir, double read_time)
{
    fprintf(out, "compared: %d measurement%s, %d model run%s, %zu values", r->nmeas,
            r->nmeas == 1 ? "" : "s", r->runs, r->runs == 1 ? "" : "s", r->nres);
    if (r->n_sigma)
        fprintf(out, "; chi2 %.6g over %zu values with a sigma, chi2/dof %.4g\n", r->chi2,
                r->n_sigma, r->chi2_dof);
    else
        fprintf(out, "; no sigma given, no chi2\n");
    fprintf(out, "where it fails (worst first; share of the error):\n");
    for (size_t k = 0; k < r->nrank && k < 5; k++) {
        const cmp_entry *e = &r->ent[r->rank[k]];
        char unit[24];
        snprintf(unit, sizeof unit, "%s%s", e->unit[0] && strcmp(e->unit, "1") ? " " : "",
                 strcmp(e->unit, "1") ? e->unit : "");
        fprintf(out, "  %zu. %s %s %s: %.1f %%, rmse %.4g%s, bias %.4g%s, largest %.4g%s at %s",
                k + 1, r->m[e->meas].name, e->channel, e->window, e->share_pct, e->rmse, unit,
                e->bias, unit, e->max_abs_error, unit, e->at_text);
        if (!isnan(e->chi2_dof))
            fprintf(out, ", chi2/dof %.4g", e->chi2_dof);
        fputc('\n', out);
    }
    (void)cm;
    fprintf(out, "files (%s/):", dir);
    for (int i = 0; i < o->nfiles; i++)
        fprintf(out, " %s", o->files[i]);
    fputc('\n', out);
    fprintf(out, "time: reading the measurements %.3f s, model runs %.2f s, processing %.3f s, "
                 "files and plots %.3f s\n",
            read_time, r->time_runs, r->time_process, o->time);
}

/* tdsim compare: the model against the case's measurements. */
static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int cmd_compare(const cli_args *a, const volatile int *intr, FILE *out, FILE *err)
{
    sweep_case *P = NULL;
    cfg *c = NULL;
    int rc = load_case(a, &P, &c, err);
    if (rc)
        return rc;
    const meas_case *M = (const meas_case *)P;
    td_error e;
    td_error_clear(&e);
    td_status st = TD_OK;
    if (meas_count(M) == 0)
        st = td_fail(&e, TD_ERR_INPUT, "%s names no measurement: add a [measurement.NAME] section "
                     "with file and kind (see tdsim params measurement)", a->case_path);
    char dir[1024];
    command_out_dir(dir, sizeof dir, a, P, c, "/compare");
    model *m = NULL;
    cmp *cm = NULL;
    cmp_result r;
    memset(&r, 0, sizeof r);
    if (!st)
        st = model_create(&P->c, c, &m, &e);
    const double t_read = now_s();
    if (!st)
        st = cmp_create(M, c, m, &cm, &e);
    const double read_time = now_s() - t_read;
    if (!st) { /* a bad output directory is found before the work */
        td_error de;
        if (report_mkdir(dir, &de) != TD_OK) {
            e = de;
            st = de.code;
        }
    }
    progress_ctx pc = {err};
    const cmp_options co = {.jobs = a->jobs, .interrupt = intr,
                            .progress = (!a->quiet && isatty(fileno(err))) ? compare_progress
                                                                             : NULL,
                            .progress_ctx = &pc};
    if (!st)
        st = cmp_evaluate(cm, &co, &r, &e);
    cmpout_outcome oc;
    memset(&oc, 0, sizeof oc);
    if (!st) {
        char label[256];
        const char *name = P->c.case_.name[0] ? P->c.case_.name : cfg_case_name(c);
        const cmpout_options oo = {.dir = dir, .plots = a->plots,
                                   .title = text_dir_label(label, sizeof label, name),
                                   .description = P->c.case_.description};
        st = cmpout_write(cm, &r, &oo, &oc, &e);
    }
    if (st) {
        fprintf(err, "tdsim: %s\n", e.msg);
        rc = td_status_exit_code(st);
    } else {
        print_compare(out, cm, &r, &oc, dir, read_time);
        if (a->plots && oc.plot_error[0] && !a->quiet)
            fprintf(err, "tdsim: no plots: %s\n", oc.plot_error);
    }
    cmp_result_free(&r);
    cmp_free(cm);
    model_free(m);
    cfg_free(c);
    free(P);
    return rc;
}

/* ---------------------------------------------------------------- tdsim calibrate */

typedef struct cal_ctx {
    FILE *err;
    int tty, quiet;
    calout_history *hist;
    double time_offset;          /* a resumed run: the wall time of the earlier ones */
    const calfit *f;
    const char *case_path;
    const cli_args *a;
    char ini[1100];
    int first_eval;              /* this run's first evaluation */
    int line_open;               /* a progress line is on the terminal */
} cal_ctx;

/* "41 s", "3.2 min", "1.5 h" */
static void fmt_duration(double s, char *buf, size_t n)
{
    if (!isfinite(s) || s < 0)
        snprintf(buf, n, "?");
    else if (s < 100)
        snprintf(buf, n, "%.0f s", s);
    else if (s < 6000)
        snprintf(buf, n, "%.1f min", s / 60);
    else
        snprintf(buf, n, "%.1f h", s / 3600);
}

/* The progress line of one evaluation (a terminal: rewritten in place). */
static void cal_progress_line(cal_ctx *k, const calib_progress *p)
{
    if (k->first_eval == 0)
        k->first_eval = p->evaluation;
    const int done = p->evaluation - k->first_eval + 1;
    const double left = done > 0 ? (p->planned - p->evaluation) * p->elapsed_s / done : NAN;
    char el[32], lf[32];
    fmt_duration(p->elapsed_s + k->time_offset, el, sizeof el);
    fmt_duration(left, lf, sizeof lf);
    fprintf(k->err, "%stdsim: evaluation %d of %d (%s): best %.6g (evaluation %d):",
            k->tty ? "\r" : "", p->evaluation, p->planned, calib_stage_name(p->stage),
            p->best_objective, p->best_evaluation);
    for (size_t j = 0; j < calfit_count(k->f); j++)
        fprintf(k->err, " %s=%.5g", calfit_param(k->f, j)->name, p->best_x[j]);
    fprintf(k->err, "; %s, about %s left%s", el, lf, k->tty ? "\033[K" : "\n");
    k->line_open = k->tty;
    fflush(k->err);
}

static td_status cal_progress(void *ctx, const calib_progress *p, td_error *err)
{
    cal_ctx *k = ctx;
    td_status st = calout_history_row(k->hist, p, k->time_offset, err);
    if (st)
        return st;
    const int improved = p->best_evaluation == p->evaluation;
    if (!k->quiet && (k->tty || improved || p->evaluation % 25 == 0 ||
                      p->evaluation == p->planned))
        cal_progress_line(k, p);
    return TD_OK;
}

/* calibrated.ini at the best point so far. */
static td_status cal_write_ini(cal_ctx *k, const double *x, const char *comment, td_error *err)
{
    return calout_write_case(k->ini, k->case_path, k->a->sets, k->a->nsets, k->f, x, comment,
                             err);
}

static td_status cal_improved(void *ctx, const calib_progress *p, td_error *err)
{
    cal_ctx *k = ctx;
    char c[256];
    snprintf(c, sizeof c, "the best point so far: evaluation %d, objective %.10g",
             p->best_evaluation, p->best_objective);
    return cal_write_ini(k, p->best_x, c, err);
}

/* The terminal summary of a finished calibration. */
static void print_calibration(FILE *out, const calfit *f, const calib_result *r, const char *dir,
                              double seconds, const cmp_memo_stats *ms, int plots)
{
    const cmp_result *s = calfit_start_comparison(f);
    const size_t n = calfit_count(f);
    fprintf(out, "calibrated: %zu parameter%s against %zu values with a sigma (%d measurement%s)\n",
            n, n == 1 ? "" : "s", r->m, s->nmeas, s->nmeas == 1 ? "" : "s");
    fprintf(out, "evaluations: %d", r->evaluations);
    if (r->jacobian_evaluations)
        fprintf(out, " (+%d for the Jacobian)", r->jacobian_evaluations);
    fprintf(out, " in %.1f s; model runs %ld, reused %ld, by the friction shortcut %ld (%ld runs "
                 "for its coefficients)\n",
            seconds, ms->runs, ms->reused, ms->shortcut, ms->basis_runs);
    /* the optimiser's lowest objective, biased low by the path noise of its chain of warm
     * starts (it keeps the lowest value it met); chi2 after is the best point compared fresh,
     * as tdsim compare of calibrated.ini compares it */
    fprintf(out, "objective: %.6g -> %.6g", r->objective_start, r->objective);
    const double chi2 = r->have_recheck ? r->chi2_recheck : r->chi2;
    if (r->have_recheck) {
        fprintf(out, " (chain");
        if (fabs(r->chi2 - r->objective) > 1e-9 * fabs(r->chi2)) /* a robust loss */
            fprintf(out, "; its chi2 %.6g", r->chi2);
        fprintf(out, "), chi2 after %.6g fresh", chi2);
    }
    if (r->have_stats && r->dof > 0 && r->have_recheck)
        fprintf(out, " (chi2/dof %.4g with %d degrees of freedom)", chi2 / r->dof, r->dof);
    else if (r->have_stats && r->dof > 0)
        fprintf(out, " (chi2 %.6g, chi2/dof %.4g with %d degrees of freedom)", chi2,
                chi2 / r->dof, r->dof);
    fprintf(out, "\nstopped: %s (%s)\n", r->nlopt_result ? r->nlopt_result : "?",
            r->converged ? "converged" : "not converged");
    int w = 0;
    for (size_t j = 0; j < n; j++)
        if ((int)strlen(calfit_param(f, j)->name) > w)
            w = (int)strlen(calfit_param(f, j)->name);
    for (size_t j = 0; j < n; j++) {
        const calib_param *p = calfit_param(f, j);
        const char *u = p->unit && strcmp(p->unit, "1") != 0 ? p->unit : "";
        fprintf(out, "  %-*s = %-12.6g", w, p->name, r->x[j]);
        if (r->have_stats)
            fprintf(out, " +- %-10.3g", r->std_error[j]);
        fprintf(out, " %-6s (start %.6g, bounds %.6g .. %.6g)\n", u, p->start, p->lower, p->upper);
    }
    int nw = 0;
    char text[CALIB_TEXT_MAX + 256];
    for (int pass = 0; pass < 2; pass++) { /* count, then print */
        int k = 0;
#define WARN(...)                                                                                 \
    do {                                                                                          \
        if (pass) {                                                                               \
            snprintf(text, sizeof text, __VA_ARGS__);                                             \
            fprintf(out, "%s  %s\n", k == 0 ? "warnings:\n" : "", text);                         \
        }                                                                                         \
        k++;                                                                                      \
    } while (0)
        if (!r->converged)
            WARN("not converged: NLopt stopped with %s before xtol_rel was met (raise maxeval, or "
                 "resume with --resume)", r->nlopt_result ? r->nlopt_result : "?");
        if (!r->have_stats)
            WARN("no statistics: %s", r->stats_msg);
        for (size_t j = 0; r->have_stats && j < n; j++)
            if (r->at_bound[j])
                WARN("%s is at its %s bound %.6g: the optimum lies at or beyond it, its "
                     "statistics are only indicative", calfit_param(f, j)->name,
                     r->at_bound[j] < 0 ? "lower" : "upper",
                     r->at_bound[j] < 0 ? calfit_param(f, j)->lower : calfit_param(f, j)->upper);
        for (size_t g = 0; r->have_stats && g < r->n_dependencies; g++)
            if (!r->dependencies[g].identifiable)
                WARN("not identifiable: %s", r->dependencies[g].text);
        for (size_t j = 0; r->have_stats && j < n; j++)
            if (r->covers_range[j])
                WARN("%s: its 95 %% interval covers its whole range: the data do not determine "
                     "it", calfit_param(f, j)->name);
        if (r->bad_evaluations)
            WARN("%d evaluation%s could not be run (the last: %s)", r->bad_evaluations,
                 r->bad_evaluations == 1 ? "" : "s", r->last_bad_msg);
        if (!r->have_recheck && r->recheck_msg[0])
            WARN("the fitted point could not be compared fresh (%s): chi2 is the chain's, after/ "
                 "compares the chain's runs", r->recheck_msg);
#undef WARN
        nw = k;
    }
    for (size_t g = 0; r->have_stats && g < r->n_dependencies; g++)
        if (r->dependencies[g].identifiable)
            fprintf(out, "strongly correlated (the data still resolve it): %s\n",
                    r->dependencies[g].text);
    if (nw == 0)
        fprintf(out, "warnings: none\n");
    fprintf(out, "files (%s/): calibrated.ini history.csv parameters.csv correlation.csv "
                 "identifiability.csv%s before/ after/\n",
            dir, plots ? " objective.png" : "");
}

/* The comparison files of one point into dir/sub. */
static td_status cal_compare_files(const calfit *f, const cmp_result *r, const char *dir,
                                   const char *sub, const sweep_case *P, const cfg *c, int plots,
                                   FILE *err, int quiet)
{
    char d[1200], label[256], title[320];
    snprintf(d, sizeof d, "%s/%s", dir, sub);
    const char *name = P->c.case_.name[0] ? P->c.case_.name : cfg_case_name(c);
    snprintf(title, sizeof title, "%s (%s calibration)", text_dir_label(label, sizeof label, name),
             sub);
    const cmpout_options oo = {.dir = d, .plots = plots, .title = title,
                               .description = P->c.case_.description};
    cmpout_outcome oc;
    memset(&oc, 0, sizeof oc);
    td_error e;
    td_status st = cmpout_write(calfit_comparison(f), r, &oo, &oc, &e);
    if (st)
        fprintf(err, "tdsim: %s\n", e.msg);
    else if (plots && oc.plot_error[0] && !quiet)
        fprintf(err, "tdsim: no plots in %s: %s\n", d, oc.plot_error);
    return st;
}

/* Everything written after a finished calibration. */
static td_status cal_finish(cal_ctx *k, calfit *f, const sweep_case *P, const cfg *c,
                            const char *dir, td_error *e)
{
    const calib_result *r = calfit_result(f);
    char comment[256];
    int k0 = snprintf(comment, sizeof comment, "fitted: objective %.10g -> %.10g in %d "
                      "evaluations (%s)", r->objective_start, r->objective, r->evaluations,
                      r->nlopt_result ? r->nlopt_result : "?");
    if (r->have_recheck && k0 > 0 && (size_t)k0 < sizeof comment)
        snprintf(comment + k0, sizeof comment - (size_t)k0, "; chi2 after %.10g (compared fresh, "
                 "as tdsim compare of this file does)", r->chi2_recheck);
    td_status st = cal_write_ini(k, r->x, comment, e);
    if (!st)
        st = calout_write_results(dir, f, e);
    if (st)
        return st;
    if (k->a->plots) {
        td_error pe;
        if (calout_plot(dir, &pe) != TD_OK && !k->a->quiet)
            fprintf(k->err, "tdsim: no plots: %s\n", pe.msg);
    }
    if (cal_compare_files(f, calfit_start_comparison(f), dir, "before", P, c, k->a->plots,
                          k->err, k->a->quiet))
        return td_fail(e, TD_ERR_IO, "the comparison before could not be written");
    /* after/: the fresh run of the fitted point (its chi^2 is the one printed), or without
     * one the chain's runs at the best point */
    const cmp_result *fresh = calfit_fresh_comparison(f);
    cmp_result after;
    memset(&after, 0, sizeof after);
    if (!fresh) {
        st = calfit_compare(f, r->x, &after, e);
        if (st)
            return st;
    }
    if (cal_compare_files(f, fresh ? fresh : &after, dir, "after", P, c, k->a->plots, k->err,
                          k->a->quiet))
        st = td_fail(e, TD_ERR_IO, "the comparison after could not be written");
    if (!fresh)
        cmp_result_free(&after);
    return st;
}

/* tdsim calibrate: fit the case's [calibrate] params to its measurements. */
static int cmd_calibrate(const cli_args *a, const volatile int *intr, FILE *out, FILE *err)
{
    sweep_case *P = NULL;
    cfg *c = NULL;
    int rc = load_case(a, &P, &c, err);
    if (rc)
        return rc;
    const calfit_case *cc = (const calfit_case *)P;
    char dir[1024];
    command_out_dir(dir, sizeof dir, a, P, c, "/calibrate");
    td_error e;
    td_error_clear(&e);
    model *m = NULL;
    calfit *f = NULL;
    calout_resume res;
    memset(&res, 0, sizeof res);
    cal_ctx k = {.err = err, .tty = isatty(fileno(err)), .quiet = a->quiet, .case_path =
                 a->case_path, .a = a};
    snprintf(k.ini, sizeof k.ini, "%s/calibrated.ini", dir);
    const double t0 = now_s();
    td_status st = report_mkdir(dir, &e); /* a bad output directory is found before the work */
    if (!st)
        st = model_create(&P->c, c, &m, &e);
    const calfit_options fo = {.jobs = a->jobs, .progress = cal_progress, .improved = cal_improved,
                               .callback_ctx = &k, .interrupt = intr, .fresh = 1};
    if (!st)
        st = calfit_create(cc, c, m, &fo, &f, &e);
    k.f = f;
    char hist[1100];
    snprintf(hist, sizeof hist, "%s/history.csv", dir);
    if (!st && a->resume) {
        st = calout_history_read(hist, f, &res, &e);
        k.time_offset = res.last_time;
    }
    if (!st)
        st = calout_history_open(hist, f, a->resume, &k.hist, &e);
    if (!st && !a->quiet)
        fprintf(err, "tdsim: calibrating %zu parameter%s against %zu values%s\n", calfit_count(f),
                calfit_count(f) == 1 ? "" : "s", calfit_residual_count(f),
                a->resume ? " (resumed)" : "");
    if (!st)
        st = calfit_run(f, a->resume ? &res.h : NULL, &e);
    if (k.line_open)
        fputc('\n', err);
    const calib_result *r = f ? calfit_result(f) : NULL;
    if (st == TD_ERR_INTERRUPTED && r && r->evaluations > 0) {
        fprintf(err, "tdsim: interrupted after %d evaluations; the best point so far (evaluation "
                     "%d, objective %.6g) is in %s; continue with: tdsim calibrate %s --resume "
                     "--out %s\n",
                r->evaluations, r->best_evaluation, r->objective, k.ini, a->case_path, dir);
        rc = td_status_exit_code(st);
    } else if (st) {
        fprintf(err, "tdsim: %s\n", e.msg);
        rc = td_status_exit_code(st);
    } else {
        calout_history_close(k.hist);
        k.hist = NULL;
        st = cal_finish(&k, f, P, c, dir, &e);
        if (st) {
            fprintf(err, "tdsim: %s\n", e.msg);
            rc = td_status_exit_code(st);
        } else {
            cmp_memo_stats ms;
            calfit_memo_stats(f, &ms);
            print_calibration(out, f, calfit_result(f), dir, now_s() - t0, &ms, a->plots);
        }
    }
    calout_history_close(k.hist);
    calout_resume_free(&res);
    calfit_free(f);
    model_free(m);
    cfg_free(c);
    free(P);
    return rc;
}

/* ---------------------------------------------------------------- tdsim diagnose */

static void diag_progress(void *ctx, const char *stage, int done, int total)
{
    progress_ctx *p = ctx;
    if (strcmp(stage, "screening") == 0) {
        if (done == total || isatty(fileno(p->err))) {
            fprintf(p->err, "%stdsim: screening %d of %d%s", isatty(fileno(p->err)) ? "\r" : "",
                    done, total, done == total || !isatty(fileno(p->err)) ? "\n" : "");
            fflush(p->err);
        }
    } else if (done == 0) {
        fprintf(p->err, "tdsim: %s\n", stage);
    } else {
        fprintf(p->err, "tdsim: fitting %s (%d of %d)\n", stage, done, total);
    }
}

static void print_diagnosis(FILE *out, const diag_result *r, const char *dir)
{
    fprintf(out, "diagnosed: %d candidates screened against %zu values with a sigma", r->screened,
            r->m);
    if (r->nbase)
        fprintf(out, "; base refitted (%d parameter%s): chi2 %.6g -> %.6g", r->nbase,
                r->nbase == 1 ? "" : "s", r->chi2_case, r->chi2_base);
    else
        fprintf(out, "; chi2 %.6g", r->chi2_base);
    fprintf(out, ", chi2/dof %.4g\n", r->chi2_base / r->dof_base);
    if (r->chi2_null < r->chi2_base)
        fprintf(out, "the null model at a fit's base values has chi2 %.6g: the tests are against "
                     "it (the base fit stopped short of its optimum)\n", r->chi2_null);
    fprintf(out, "%4s  %-32s %-10s %12s %10s %10s %9s  %s\n", "rank", "candidate", "kind",
            "chi2_after", "delta_aic", "p_value", "explained", "verdict");
    for (int c = 0; c < r->ncand && c < 10; c++) {
        const diag_candidate *d = &r->cand[c];
        if (d->verdict == DIAG_NOT_APPLICABLE)
            continue;
        if (d->fitted)
            fprintf(out, "%4d  %-32s %-10s %12.6g %10.4g %10.3g %8.0f%%  %s\n", c + 1, d->name,
                    d->kind == DIAG_PARAM ? "parameter" : "effect", d->chi2_after, d->delta_aic,
                    d->p_value, d->explained_pct, diag_verdict_name(d->verdict));
        else
            fprintf(out, "%4d  %-32s %-10s %12s %10s %10s %9s  screened (score %.4g)\n", c + 1,
                    d->name, d->kind == DIAG_PARAM ? "parameter" : "effect", "-", "-", "-", "-",
                    d->score);
    }
    for (int c = 0; c < r->ncand && c < 3; c++)
        if (r->cand[c].fitted && r->cand[c].improved[0])
            fprintf(out, "  %s improved: %s\n", r->cand[c].name, r->cand[c].improved);
    fprintf(out, "verdict: %s\n", r->verdict);
    if (r->separate[0])
        fprintf(out, "to separate them: %s\n", r->separate);
    if (r->signature[0])
        fprintf(out, "residual signature: %s\n", r->signature);
    fprintf(out, "time: %.1f s (screening %.1f s, fits %.1f s), %d evaluations\n", r->time_total,
            r->time_screen, r->time_fits, r->evaluations);
    fprintf(out, "files (%s/): diagnosis.csv report.html before/", dir);
    for (int c = 0; c < r->ncand; c++)
        if (r->cand[c].fitted && r->cand[c].delta_chi2 > 0)
            fprintf(out, " with_%s.ini", r->cand[c].name);
    fputc('\n', out);
}

/* tdsim diagnose: which effect is missing. */
static int cmd_diagnose(const cli_args *a, const volatile int *intr, FILE *out, FILE *err)
{
    sweep_case *P = NULL;
    cfg *c = NULL;
    int rc = load_case(a, &P, &c, err);
    if (rc)
        return rc;
    const calfit_case *cc = (const calfit_case *)P;
    char dir[1024];
    command_out_dir(dir, sizeof dir, a, P, c, "/diagnose");
    td_error e;
    td_error_clear(&e);
    model *m = NULL;
    diag_result r;
    memset(&r, 0, sizeof r);
    td_status st = TD_OK;
    if (meas_count(&cc->mc) == 0)
        st = td_fail(&e, TD_ERR_INPUT, "%s names no measurement: add a [measurement.NAME] section "
                     "with file and kind (see tdsim params measurement)", a->case_path);
    if (!st)
        st = report_mkdir(dir, &e);
    if (!st)
        st = model_create(&P->c, c, &m, &e);
    progress_ctx pc = {err};
    const diag_options o = {.jobs = a->jobs, .refit = a->refit, .candidates = a->candidates,
                            .effects = a->effects, .exclude = a->exclude, .top = a->top,
                            .measurements = a->measurements,
                            .interrupt = intr, .progress = a->quiet ? NULL : diag_progress,
                            .progress_ctx = &pc};
    if (!st)
        st = diag_run(cc, c, m, &o, &r, &e);
    if (!st) {
        char label[256];
        const char *name = P->c.case_.name[0] ? P->c.case_.name : cfg_case_name(c);
        st = diag_write(&r, dir, a->case_path, text_dir_label(label, sizeof label, name),
                        a->plots, &e);
    }
    if (st) {
        fprintf(err, "tdsim: %s\n", e.msg);
        rc = td_status_exit_code(st);
    } else {
        print_diagnosis(out, &r, dir);
    }
    diag_result_free(&r);
    model_free(m);
    cfg_free(c);
    free(P);
    return rc;
}

/* tdsim check: load and validate the case, the data files it names and an engine built from
 * it (and a sweep's variants); run nothing. */
static int cmd_check(const cli_args *a, FILE *out, FILE *err)
{
    sweep_case *P = NULL;
    cfg *c = NULL;
    int rc = load_case(a, &P, &c, err);
    if (rc)
        return rc;
    td_error e;
    td_error_clear(&e);
    model *m = NULL;
    int nvar = 0;
    td_status st = model_create(&P->c, c, &m, &e);
    cmp *cm = NULL;
    if (!st) /* the measurement files, read and checked as tdsim compare reads them */
        st = cmp_create((const meas_case *)P, c, m, &cm, &e);
    cmp_free(cm);
    model_free(m);
    if (!st && sweep_defined(&P->sweep))
        st = sweep_check(P, c, &nvar, &e);
    if (!st) /* the [calibrate] section, as tdsim calibrate checks it before it runs */
        st = calfit_check((const calfit_case *)P, c, &e);
    if (st) {
        fprintf(err, "tdsim: %s\n", e.msg);
        rc = td_status_exit_code(st);
    } else {
        const size_t nkeys = cfg_keys_set(c);
        const int ncyl = P->c.model.engine.n_cyl;
        fprintf(out, "ok: %s (%zu key%s set, %d cylinder%s", a->case_path, nkeys,
                nkeys == 1 ? "" : "s", ncyl, ncyl == 1 ? "" : "s");
        if (nvar > 0)
            fprintf(out, ", %d sweep variant%s", nvar, nvar == 1 ? "" : "s");
        fprintf(out, ")\n");
    }
    cfg_free(c);
    free(P);
    return rc;
}

/* The help text of a command (NULL: the overview), or NULL for an unknown command. */
static const char *help_for(const char *cmd)
{
    if (!cmd)
        return usage_main;
    const cli_command *c = find_command(cmd);
    return c ? *c->help : NULL;
}

int cli_main(int argc, char **argv, const volatile int *interrupt, FILE *out, FILE *err)
{
    if (argc < 2)
        return usage_error(err, "no command given", NULL);
    const char *cmd = argv[1];
    if (strcmp(cmd, "--help") == 0 || strcmp(cmd, "-h") == 0) {
        fputs(usage_main, out);
        return 0;
    }
    if (strcmp(cmd, "--version") == 0) {
        fputs("tdsim 0.1\n", out);
        return 0;
    }
    if (strcmp(cmd, "help") == 0) {
        const char *h = help_for(argc > 2 ? argv[2] : NULL);
        if (!h)
            return usage_error(err, "no help for", argv[2]);
        fputs(h, out);
        return 0;
    }
    const cli_command *command = find_command(cmd);
    if (!command)
        return usage_error(err, "unknown command", cmd);
    for (int i = 2; i < argc; i++)
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            fputs(*command->help, out);
            return 0;
        }
    cli_args a = {.cmd = command, .plots = 1};
    int rc = parse_args(argc, argv, 2, &a, err);
    if (rc)
        return rc;
    if (command->argument && !a.case_path) {
        if (strcmp(cmd, "plot") == 0)
            return usage_error(err, "plot needs a run or sweep directory", NULL);
        return usage_error(err, "this command needs a case file:", cmd);
    }
    if (strcmp(cmd, "params") == 0)
        return cmd_params(&a, out, err);
    if (strcmp(cmd, "effects") == 0)
        return cmd_effects(&a, out, err);
    if (strcmp(cmd, "plot") == 0)
        return cmd_plot(&a, out, err);
    if (strcmp(cmd, "check") == 0)
        return cmd_check(&a, out, err);
    if (strcmp(cmd, "sweep") == 0)
        return cmd_sweep(&a, interrupt, out, err);
    if (strcmp(cmd, "compare") == 0)
        return cmd_compare(&a, interrupt, out, err);
    if (strcmp(cmd, "calibrate") == 0)
        return cmd_calibrate(&a, interrupt, out, err);
    if (strcmp(cmd, "diagnose") == 0)
        return cmd_diagnose(&a, interrupt, out, err);
    if (strcmp(cmd, "bench") == 0)
        return cmd_bench(&a, interrupt, out, err);
    return cmd_run(&a, interrupt, out, err, strcmp(cmd, "steady") == 0);
}
