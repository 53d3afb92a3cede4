/* fxlib_: the effect library as a whole — the model effects (effect.h: the engine evaluates
 * them) and the measurement effects, which act on how a measured trace is read (here, with the
 * trace processing): their lists, their storage in a case with measurements (meas_case.mfx),
 * their action on a trace measurement's processing, and the listing of `tdsim effects`.
 *
 * Listing.  The table prints, per effect, its name, kind, physics, source, every parameter (key
 * as section.key with its unit, and for the fitted ones the off value and the fit bounds) and
 * its signature; the CSV one row per parameter:
 *     effect,key,unit,off,lower,upper,description
 * where off, lower, upper are those of the fit (effect.h) for a fitted parameter; a parameter
 * that is set, not fitted, has off "-" and its valid range as lower, upper ("" for a choice).
 */
#ifndef TDSIM_FXLIB_H
#define TDSIM_FXLIB_H

#include <stdio.h>
#include "tdsim/effect.h"
#include "tdsim/error.h"
#include "tdsim/ptrace.h"

/* The shipped measurement effects, in the order of their slots in meas_case.mfx. */
void fxlib_measurement_list(effect_list *l);

/* Every shipped effect: the model effects, then the measurement effects (for listing; the two
 * kinds have separate slots). */
void fxlib_all(effect_list *l);

/* Print the effects of l as the table of `tdsim effects`, or (csv) as its CSV. */
td_status fxlib_print(FILE *out, const effect_list *l, int csv, td_error *err);

/* The measurement effects switched on in store (slots of fxlib_measurement_list) applied to the
 * processing pp of trace measurement `measurement`. */
void fxlib_trace(const effect_store *store, const char *measurement, ptrace_params *pp);

/* 1 if a "section.key" name is a measurement effect's: its switch ("effects.tdc_offset") or one
 * of its parameters ("tdc_offset.shift_deg"). */
int fxlib_is_measurement_key(const char *name);

/* Apply a measurement effect's override (text, or the number value in its user unit when text
 * is NULL) to store. */
td_status fxlib_apply(effect_store *store, const char *name, const char *text, double value,
                      td_error *err);

#endif
