/* cmp_: the comparison of the model with a case's measurements — where the model fails.
 *
 * cmp_create reads every [measurement.NAME] of a case once (meas_) and keeps the model handle
 * (borrowed).  cmp_evaluate then runs the model for everything measured, in parallel through the
 * handle (each trace's operating point, each transient, each steady point: a points file's rows
 * run their steady states on the threads with warm starts), processes measured and model
 * cylinder pressures alike (ptrace_), aligns them (traces on the measured, phased crank-angle
 * grid, the model interpolated onto it; transients on cycle or t_s; points row by row) and
 * returns, in memory:
 *   - the residual vector: every compared value once, as (value = model - measured, sigma,
 *     weight = measurement weight / sigma^2 (0 without a sigma), where: measurement, channel,
 *     window, x);
 *   - the entries, one per measurement x channel x window (a trace's windows: compression
 *     IVC-SOI, combustion SOI-CA90, expansion CA90-EVO, gas exchange EVO-IVC, and the whole
 *     cycle; a motored trace has compression IVC-TDC and expansion TDC-EVO; points and cycles
 *     have one window each): n, bias, RMSE, NRMSE (% of the measured pmax for a pressure, of the
 *     mean |measured value| otherwise), the largest error and where (angle, cycle or point),
 *     chi^2 and chi^2/dof (NaN without sigmas) and the entry's share of the error;
 *   - the features (pmax, IMEP, polytropic indices, burn angles, loss angle, TDC shift, COV of
 *     IMEP; per points channel its mean, per transient channel its minimum, maximum and final
 *     value): measured, model, difference;
 *   - the ranking "where it fails": the disjoint entries (not the whole-cycle summaries) by
 *     their share, worst first.  A share is the entry's part of sum w (r/sigma)^2; a residual
 *     without a sigma counts as if its sigma were 1 % of its entry's scale (the NRMSE's).
 * The measurement effects switched on in the case ([effects] tdc_offset, pressure_offset;
 * fxlib.h) act on the processing of every measured trace.
 * Overrides by name apply to every run: model keys as for model_run, and the measurement-side
 * keys "measurement.NAME.key" of the processing (tdc_shift_deg, pegging, loss_angle_deg,
 * smoothing_deg, the windows, sigma.COLUMN, weight, ...) and of the measurement effects
 * (effects.tdc_offset, tdc_offset.shift_deg, ...), so that a calibration can fit both.
 * Keys that decide how a file is read (file, kind, angle_column, cycles, ...) are fixed when the
 * comparison is created.
 * Evaluations in a row (a calibration) may keep what they ran in a memo (cmp_memo, one per
 * thread of evaluations):
 *   - warm starts: every run starts its steady-state search from the state its job found in
 *     the memo's kept evaluation (not from whichever job ran before it on the same thread, as
 *     a single comparison does), so that the results do not depend on the threads' timing;
 *   - reuse: a job whose model-side inputs (its overrides as text and numbers) are those of
 *     the kept evaluation is not run again (a change of measurement-side keys only, such as
 *     measurement.NAME.tdc_shift_deg, runs nothing);
 *   - the friction shortcut (cmp_memo_create's friction flag): a job whose inputs differ from
 *     the kept ones only in friction.c1 .. c6, at a held speed (crank.mode = fixed_speed: no
 *     crank dynamics, so no transient friction (R8), and no governor moving the rack) and with
 *     an aftercooler whose effectiveness does not depend on bmep (engine.airpath = plenum,
 *     aftercooler.effectiveness_mode = constant, or b2 = b3 = 0; R9c), is not run: there the
 *     friction torque (R5a-f) is a sum c1 F1 + ... + c6 F6 whose F_k the friction constants do
 *     not change, and the cylinders, the air path and every other output do not see it.  A
 *     points job gets its friction torque, brake torque and work, bmep, bsfc and the cylinders'
 *     friction work and bsfc from the kept run plus sum (c_k - c0_k) F_k; a trace job's
 *     pressure is the kept one.  The F_k come from six runs of the kept inputs with c = e_k
 *     (from the kept run's own start), made once per kept evaluation.  The result is the
 *     model's own to rounding when the integration does not depend on the friction constants
 *     (solver.scheme = fixed without a steady-state search: tests/test_calfit.c checks every
 *     column to 1e-9 against full runs); with error-controlled steps or a steady-state search
 *     the full run differs from it by the integrator's and the search's tolerance, as two full
 *     runs from different starts do.
 * A memo keeps (accepts, cmp_memo_accept) the runs of an evaluation when its caller says so (a
 * calibration: when the point was the best so far); until then the last evaluation's runs are
 * held, and the next evaluation discards them.  A memo made with a reference memo keeps nothing
 * of its own and starts from and reuses the reference's kept runs (read only: the reference
 * must not accept while it is in use), so that several threads evaluate around one point.
 * Invariant: a cmp is immutable after cmp_create; cmp_evaluate may run on several threads, each
 * with its own memo (or none).
 */
#ifndef TDSIM_CMP_H
#define TDSIM_CMP_H

#include <stddef.h>
#include "tdsim/error.h"
#include "tdsim/meas.h"
#include "tdsim/model.h"
#include "tdsim/ptrace.h"

struct cfg;

#define CMP_WINDOW_NAME 24
#define CMP_FEATURE_NAME 96

typedef struct cmp cmp; /* opaque */

typedef struct cmp_residual {
    int meas;          /* measurement index */
    int entry;         /* its (disjoint) entry */
    double x;          /* trace: angle, deg; cycles: cycle (or t_s); points: row number */
    size_t item;       /* its place in its measurement: the trace sample (0-based, of the
                          measured grid), the cycles or points row (0-based) */
    double measured, model;
    double value;      /* model - measured, the channel's unit */
    double sigma;      /* NaN: none given */
    double weight;     /* measurement weight / sigma^2; 0 without a sigma */
} cmp_residual;

typedef struct cmp_entry {
    int meas;
    char channel[PARAM_NAME_MAX];
    char unit[16];
    char window[CMP_WINDOW_NAME];
    int whole;         /* 1: the whole cycle, a summary of the trace's windows */
    size_t first, count; /* its residuals (for a whole entry: those of its windows) */
    size_t n;
    double bias, rmse, nrmse_pct, max_abs_error;
    double at;         /* x of the largest error */
    char at_text[64];  /* "12.5 deg", "cycle 17", "FL1250" */
    double scale;      /* what the NRMSE divides by */
    double chi2, chi2_dof; /* NaN without sigmas */
    double score, share_pct;
} cmp_entry;

typedef struct cmp_feature {
    int meas;
    char name[CMP_FEATURE_NAME];
    double measured, model, difference;
} cmp_feature;

/* A trace measurement's processed traces. */
typedef struct cmp_trace_out {
    ptrace_result meas, model;
    double *model_p;   /* the model's mean pressure on the measured grid, Pa */
    double *model_hrr; /* its heat-release rate there, J/rad */
    double ivc, evo, soi, ca90; /* window boundaries used, rad */
    int motored;
    double Vd;
} cmp_trace_out;

/* What each measurement's runs gave (for the files and the plots). */
typedef struct cmp_meas_out {
    char name[PARAM_NAME_MAX];
    int kind;
    cmp_trace_out tr;  /* trace */
    size_t nrows;      /* points, cycles: the rows compared */
    int nch;
    double *model;     /* [row * nch + k], the channel's unit */
    double run_time;   /* s of model runs */
} cmp_meas_out;

typedef struct cmp_result {
    cmp_residual *res;
    size_t nres;
    cmp_entry *ent;
    size_t nent;
    cmp_feature *feat;
    size_t nfeat;
    size_t *rank;      /* indices of the disjoint entries, worst first */
    size_t nrank;
    double chi2;       /* over the residuals with a sigma (NaN: none has one) */
    size_t n_sigma;
    double chi2_dof;
    int nmeas;
    cmp_meas_out m[MEAS_MAX];
    int runs;          /* model runs made (with a memo: the friction shortcut's too) */
    int reused;        /* jobs taken from a memo as they were */
    int shortcut;      /* points and traces taken from a memo by the friction shortcut */
    double time_runs;  /* s wall for the runs */
    double time_process; /* s wall for reading nothing, processing and metrics */
} cmp_result;

typedef struct cmp_memo cmp_memo; /* opaque: what a thread of evaluations keeps (see above) */

typedef struct cmp_options {
    int jobs;                       /* concurrent runs (<= 0: all processors) */
    const char *const *sets;        /* "section.key=value" / "measurement.NAME.key=value" */
    size_t nsets;
    const model_value *values;      /* the same by number (user units) */
    size_t nvalues;
    const volatile int *interrupt;
    cmp_memo *memo;                 /* NULL: none (every job runs, warm-started in a chain) */
    void (*progress)(void *ctx, int done, int total); /* after each run; may be NULL */
    void *progress_ctx;
} cmp_options;

/* Read the measurements of a loaded case (origins place its keys in messages; may be NULL) for
 * the model handle m (borrowed: it must outlive the comparison). */
td_status cmp_create(const meas_case *mc, const struct cfg *origins, const model *m, cmp **out,
                     td_error *err);

void cmp_free(cmp *c);

/* The measurements: their number, and each one's data as read. */
int cmp_count(const cmp *c);
const meas_data *cmp_data(const cmp *c, int i);
const meas_params *cmp_params(const cmp *c, int i);

/* Run, process and compare everything (see above). */
td_status cmp_evaluate(const cmp *c, const cmp_options *o, cmp_result *res, td_error *err);

void cmp_result_free(cmp_result *r);

/* 1 if a measurement key decides how its file is read (file, kind, angle_column, cycles, ...):
 * fixed once the comparison exists, so not an override. */
int cmp_is_reader_key(const char *key);

/* A memo for evaluations of c (see above): friction 1 allows the friction shortcut; ref (may be
 * NULL) a memo whose kept runs this one starts from and reuses instead of keeping its own. */
td_status cmp_memo_create(const cmp *c, const cmp_memo *ref, int friction, cmp_memo **out,
                          td_error *err);

void cmp_memo_free(cmp_memo *m);

/* Keep the runs of the memo's last evaluation (a memo made with a reference keeps nothing). */
void cmp_memo_accept(cmp_memo *m);

/* What a memo did so far: model runs, jobs reused, jobs by the friction shortcut, runs made
 * for the shortcut's F_k. */
typedef struct cmp_memo_stats {
    long runs, reused, shortcut, basis_runs;
} cmp_memo_stats;
void cmp_memo_get_stats(const cmp_memo *m, cmp_memo_stats *s);

#endif
