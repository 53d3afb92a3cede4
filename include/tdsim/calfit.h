/* calfit_: a case's calibration — the [calibrate] section, the fitting problem it defines over
 * the case's measurements, and its run.
 *
 * The problem.  The parameters are any registered real-valued keys of the model ("friction.c1",
 * per cylinder "pump.static_timing_deg_abdc_cyl3") or of a measurement's processing
 * ("measurement.motored.tdc_shift_deg"), named by [calibrate] params (and, for a caller such as
 * a diagnosis, extra ones); each has bounds (bounds.KEY = LOWER UPPER, default the registry's
 * range), a scale (scale.KEY = lin | log) and a start (the case's value; a measurement's
 * tdc_shift_deg = auto starts from the shift the comparison finds).  The residuals are the
 * comparison's (cmp_) values that have a sigma, each (model - measured) / sigma times the square
 * root of its measurement's weight, so that chi^2 = sum r_i^2 is the comparison's; `measurements`
 * picks the measurements (all, or NAME[:WEIGHT] ..., the weight multiplying the measurement's
 * own).  Their order is fixed by the first evaluation (measurement, channel, sample or row), so
 * that the same index is the same measured value at every point.
 *
 * Throughput.  The model handle is the caller's, built once; every evaluation runs the points
 * and measurements on `jobs` threads, each steady state starting from the state that point had
 * at the best point so far (cmp_'s memo, accepted at each improvement); the Jacobian's points
 * run on the threads at once, each from the best point's states and reusing its runs where the
 * model side did not change (a measurement-side parameter runs nothing).  With
 * [calibrate] shortcut = true (the default) friction.c1 .. c6 are fitted without re-running the
 * cylinders where that gives the model's own result (a held speed, an aftercooler that does not
 * follow bmep: see cmp.h).
 *
 * Checks (calfit_create), each a TD_ERR_INPUT naming FILE:LINE of the [calibrate] key: an
 * unknown key, a key that is not a real number (an integer, a switch, a text), a key given
 * twice, bounds that are not two numbers in order or lie outside the registry's range, a start
 * outside the bounds, a log scale over bounds that are not positive, an unknown algorithm (with
 * the close names), bounds or a scale for a key that is not registered (one that is registered
 * but not fitted is left alone: an included case's [calibrate] may name it), a measurement that
 * is not in the case, no measured value with a sigma.
 *
 * Invariant: a calfit is used by one thread at a time; several calfits (with their own
 * comparisons) may share a model handle and run on several threads at once.
 */
#ifndef TDSIM_CALFIT_H
#define TDSIM_CALFIT_H

#include <stddef.h>
#include "tdsim/calib.h"
#include "tdsim/cmp.h"
#include "tdsim/error.h"
#include "tdsim/meas.h"
#include "tdsim/model.h"
#include "tdsim/param.h"

struct cfg;

/* Significant digits of the fitted values in the files (calibrated.ini, parameters.csv,
 * history.csv).  On error-controlled steps a change in the 13th digit already moves a trace's
 * chi^2 by ~0.2 % (the steps and the periodicity test decide differently), so the recheck
 * (options.fresh) runs the values rounded to these digits: tdsim compare of calibrated.ini
 * gives its chi^2 to the digit. */
#define CALFIT_VALUE_DIGITS 12

typedef struct calfit_params { /* [calibrate] */
    char params[PARAM_STR_MAX];       /* the keys to fit, separated by blanks or commas */
    param_text_map bounds;            /* bounds.KEY = LOWER UPPER (user units) */
    param_text_map scale;             /* scale.KEY = lin | log */
    char algorithm[PARAM_STR_MAX];    /* NLopt's local algorithm */
    char global[PARAM_STR_MAX];       /* none, or NLopt's global algorithm for a first stage */
    int global_maxeval;
    int maxeval;
    double xtol_rel;
    double initial_step;
    int starts;
    int seed;
    int robust;                       /* calib_loss: none | huber */
    double huber_delta;
    char measurements[PARAM_STR_MAX]; /* all | NAME[:WEIGHT] ... */
    int diff;                         /* calib_diff: central | forward */
    double diff_step;
    int shortcut;                     /* allow the friction shortcut */
} calfit_params;

extern const param_section calfit_param_section; /* [calibrate] */

/* A case that can be calibrated: the case with its measurements, then [calibrate]. */
typedef struct calfit_case {
    meas_case mc;
    calfit_params cal;
} calfit_case;

/* The measurement case's registry and [calibrate], placed in calfit_case. */
void calfit_case_registry(param_registry *r);

/* A parameter beyond [calibrate] params (a diagnosis's candidate). */
typedef struct calfit_extra {
    const char *key;
    double lower, upper; /* NaN: [calibrate] bounds.KEY, else the registry's range */
    double start;        /* NaN: the case's value */
    int scale;           /* -1: [calibrate] scale.KEY (default lin); else calib_scale */
} calfit_extra;

typedef struct calfit_options {
    int jobs;                          /* model runs at once in all (<= 0: every processor) */
    const char *const *sets;           /* more overrides of every evaluation, either side */
    size_t nsets;
    const calfit_extra *extra;         /* parameters after [calibrate]'s */
    size_t nextra;
    int without_case_params;           /* 1: only the extra parameters */
    int fresh;                         /* 1: after the optimisation, compare its best point
                                          once more without a memo, as tdsim compare does
                                          (calib_options.recheck): chi2_recheck, the s^2 of
                                          the statistics, calfit_fresh_comparison */
    calib_callback progress;           /* calib_options' (after the memo has kept the point) */
    calib_callback improved;
    void *callback_ctx;
    const volatile int *interrupt;
} calfit_options;

/* The measurements of in that list names ("all", or NAME[:WEIGHT] ..., the weight multiplying
 * the measurement's own), into out; at names the list in messages ("FILE:LINE: calibrate.
 * measurements", "--measurements").  A fired trace whose TDC comes from a motored one
 * (tdc_from) needs that one listed too. */
td_status calfit_select_measurements(const meas_case *in, const char *list, const char *at,
                                     meas_case *out, td_error *err);

typedef struct calfit calfit; /* opaque: the problem, its comparison, memos and result */

/* Build the problem of a loaded case (origins: where its values came from, for messages) on the
 * model handle m (borrowed; built from the same case), check it (see above), read the
 * measurements and evaluate the start point once (the comparison "before"). */
td_status calfit_create(const calfit_case *cc, const struct cfg *origins, const model *m,
                        const calfit_options *o, calfit **out, td_error *err);

/* The checks of calfit_create that need no model run (the keys, bounds, scales, starts given
 * as numbers, the algorithms, the measurements named), for tdsim check; TD_OK for a case
 * whose [calibrate] names no params. */
td_status calfit_check(const calfit_case *cc, const struct cfg *origins, td_error *err);

void calfit_free(calfit *f);

/* The parameters (name, unit, bounds, start, scale, the registry's range). */
size_t calfit_count(const calfit *f);
const calib_param *calfit_param(const calfit *f, size_t j);

/* 1 if parameter j is a measurement-side key (measurement.NAME.key). */
int calfit_is_measurement_key(const calfit *f, size_t j);

/* The residuals: their number, and the comparison they come from. */
size_t calfit_residual_count(const calfit *f);
const cmp *calfit_comparison(const calfit *f);

/* The comparison at the start point (made by calfit_create). */
const cmp_result *calfit_start_comparison(const calfit *f);

/* The options calib_ runs with (from [calibrate] and the calfit options). */
const calib_options *calfit_calib_options(const calfit *f);

/* Run the calibration (calib_run's statuses: TD_OK also when the budget ran out,
 * TD_ERR_INTERRUPTED with the best point so far); resume (may be NULL): the evaluations of an
 * earlier run of the same problem (its history.csv), continued from their best point. */
td_status calfit_run(calfit *f, const calib_history *resume, td_error *err);

/* The result of the last calfit_run (fitted values, chi^2, dof, the statistics). */
const calib_result *calfit_result(const calfit *f);

/* The comparison at x (user units, calfit_count values), e.g. the fitted point, on the
 * options' threads; res as from cmp_evaluate (free with cmp_result_free). */
td_status calfit_compare(calfit *f, const double *x, cmp_result *res, td_error *err);

/* The comparison of the last run's recheck (options.fresh): the best point (rounded to
 * CALFIT_VALUE_DIGITS) compared without a memo, every trace and transient from the first guess
 * and a points file's rows in a chain on each thread, exactly as tdsim compare runs the
 * calibrated case, not from the states the optimiser's chain of warm starts left (the
 * optimiser keeps the lowest objective it met, and that chain's path noise makes it biased
 * low); its chi^2 depends on the fitted values only.  NULL without one, or when it failed
 * (calfit_result()->recheck_msg). */
const cmp_result *calfit_fresh_comparison(const calfit *f);

/* What the comparison's memos did (runs, reuses, shortcuts) over every evaluation so far. */
void calfit_memo_stats(const calfit *f, cmp_memo_stats *s);

/* The overrides of every evaluation as given in calfit_options (for a calibrated case file). */
size_t calfit_set_count(const calfit *f);
const char *calfit_set(const calfit *f, size_t i);

#endif
