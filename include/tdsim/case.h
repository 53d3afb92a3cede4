/* case_: a case — what a user writes in a case file — as one block: the model's parameters
 * (td_params) and the run's ([case], [solver], [steady], [run]), with its registry.
 *
 * The registry places every section in td_case: the model's sections (td_params_registry)
 * shifted to td_case.model, then the run's own.  Higher layers that read more sections from the
 * same file (sweeps, measurements, calibration) embed a td_case at the start of their own block
 * and extend this registry the same way (param_registry_add).
 */
#ifndef TDSIM_CASE_H
#define TDSIM_CASE_H

#include "tdsim/error.h"
#include "tdsim/param.h"
#include "tdsim/params.h"
#include "tdsim/sim.h"
#include "tdsim/solve.h"

typedef struct case_params { /* [case] */
    char name[PARAM_STR_MAX];        /* output directory name; default: the case file's base name */
    char description[PARAM_STR_MAX];
} case_params;

extern const param_section case_param_section; /* [case] */

typedef struct td_case {
    td_params model;
    case_params case_;
    solver_params solver;
    steady_params steady;
    run_params run;
} td_case;

/* Every section of a case and its place in td_case (the order of `tdsim params`). */
void td_case_registry(param_registry *r);

/* Fill *c with every default. */
void td_case_defaults(td_case *c);

/* The run configuration of a case (pointers into it). */
sim_config td_case_sim_config(const td_case *c);

/* Apply one "section.key=value" assignment (a command-line style override) to a block laid out
 * by the registry r; a relative path is taken as given.  The message names the assignment. */
td_status td_case_apply(const param_registry *r, void *block, const char *assignment,
                        td_error *err);

#endif
