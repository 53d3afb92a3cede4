/* Test helper: a case with measurements, its model and its comparison (tdcmp.h). */
#include "tdcmp.h"

#include <stdlib.h>
#include <string.h>

td_status tdcmp_load(const char *path, tdcmp_loaded *L, td_error *err)
{
    memset(L, 0, sizeof *L);
    L->mc = calloc(1, sizeof *L->mc);
    if (!L->mc)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    param_registry reg;
    meas_case_registry(&reg);
    td_status st = cfg_load(path, NULL, 0, L->mc, reg.b, reg.n, &L->c, err);
    if (!st)
        st = model_create(&L->mc->sc.c, L->c, &L->m, err);
    if (!st)
        st = cmp_create(L->mc, L->c, L->m, &L->cm, err);
    if (st)
        tdcmp_unload(L);
    return st;
}

void tdcmp_unload(tdcmp_loaded *L)
{
    cmp_free(L->cm);
    model_free(L->m);
    cfg_free(L->c);
    free(L->mc);
    memset(L, 0, sizeof *L);
}
