/* calout_: the files of a calibration (calfit_), written as it runs and at its end.
 *
 *   calibrated.ini       `include = ` the case (its path relative to the file), then the
 *                        overrides the case was run with and the fitted values as sections
 *                        ([friction] c1 = 27.41, [measurement.motored] tdc_shift_deg = -0.78), so
 *                        that tdsim run and tdsim compare take it as it is; written atomically
 *                        (temporary file + rename) at every improvement
 *   history.csv          one row per evaluation, appended as it is made (flushed): evaluation,
 *                        wall_time_s, objective (nan: a point the model could not run),
 *                        best_objective, stage, then every parameter by its key; a resumed run
 *                        appends to it
 *   parameters.csv       name, unit, initial, fitted, lower, upper, at_bound (lower | upper |
 *                        no), std_error, ci95_low, ci95_high, scale, covers_range
 *   correlation.csv      name, then one column per parameter: the correlation matrix
 *   identifiability.csv  kind, index, value, condition_index, one column per parameter, text:
 *                        the eigenvalues of the column-scaled J^T W J (`eigenvalue`, with their
 *                        eigenvectors), the `condition_number`, every group of parameters whose
 *                        effects are nearly collinear (`not_identifiable` or
 *                        `strong_correlation`, with its parameters marked 1 and the combination
 *                        the data cannot tell apart in words), and each parameter whose 95 %
 *                        interval covers its whole range (`covers_range`)
 *   objective.png        the objective and the best so far over the evaluations (gnuplot, from
 *                        objective.gp and history.csv)
 * Text cells that may hold commas are quoted (RFC 4180).
 */
#ifndef TDSIM_CALOUT_H
#define TDSIM_CALOUT_H

#include <stddef.h>
#include "tdsim/calfit.h"
#include "tdsim/calib.h"
#include "tdsim/error.h"

/* Write calibrated.ini: path, the case file case_path it includes, the overrides sets[0..n-1]
 * ("section.key=value", "measurement.NAME.key=value") and then f's parameters at x; comment
 * (may be NULL) becomes the header's second line. */
td_status calout_write_case(const char *path, const char *case_path, const char *const *sets,
                            size_t nsets, const calfit *f, const double *x, const char *comment,
                            td_error *err);

typedef struct calout_history calout_history; /* history.csv, open for appending */

/* Open path for the rows of f's evaluations: a new file with its header, or (append) an
 * existing one whose header names f's parameters. */
td_status calout_history_open(const char *path, const calfit *f, int append,
                              calout_history **out, td_error *err);

/* Append the row of one evaluation (time_offset: seconds of the earlier runs of a resumed
 * calibration). */
td_status calout_history_row(calout_history *h, const calib_progress *p, double time_offset,
                             td_error *err);

void calout_history_close(calout_history *h);

/* An earlier history.csv of the same parameters, read for a resumed calibration (a torn last
 * line, from a crash, is dropped).  *last_time: its last wall_time_s. */
typedef struct calout_resume {
    calib_history h;
    double *x, *objective;
    double last_time;
} calout_resume;

td_status calout_history_read(const char *path, const calfit *f, calout_resume *r,
                              td_error *err);

void calout_resume_free(calout_resume *r);

/* parameters.csv, correlation.csv and identifiability.csv of f's last result into dir. */
td_status calout_write_results(const char *dir, const calfit *f, td_error *err);

/* objective.png (and objective.gp) from dir/history.csv; TD_ERR_IO without gnuplot. */
td_status calout_plot(const char *dir, td_error *err);

#endif
