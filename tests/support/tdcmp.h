/* Test helper: a case with measurements loaded into a block, with its model handle and its
 * comparison (the set-up of every test that compares). */
#ifndef TDCMP_H
#define TDCMP_H

#include "tdsim/cfg.h"
#include "tdsim/cmp.h"
#include "tdsim/error.h"
#include "tdsim/meas.h"
#include "tdsim/model.h"

typedef struct tdcmp_loaded {
    meas_case *mc;
    cfg *c;
    model *m;
    cmp *cm;
} tdcmp_loaded;

/* Load the case at path, build its model and its comparison; on failure nothing is kept. */
td_status tdcmp_load(const char *path, tdcmp_loaded *L, td_error *err);

void tdcmp_unload(tdcmp_loaded *L);

#endif
