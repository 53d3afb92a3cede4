/* The parameter registry checks itself: every section and key is unique (a section bound in
 * parts declares each key in one of them), every key has a unit
 * and a description, every numeric default lies in its range, every enum default is a choice,
 * and the defaults of the whole model load and validate. */
#include "tdtest.h"

#include "tdsim/cfg.h"
#include "tdsim/case.h"
#include "tdsim/meas.h"

#include <stdlib.h>
#include <string.h>

static void check_registry(const param_registry *reg)
{
    const param_binding *b = reg->b;
    const size_t nb = reg->n;
    assert_true(nb > 20 && nb < PARAM_MAX_SECTIONS);
    int nkeys = 0;
    for (size_t i = 0; i < nb; i++) {
        const param_section *s = b[i].sec;
        assert_non_null(s->name);
        assert_true(s->doc && strlen(s->doc) > 5);
        for (size_t j = 0; j < i; j++) {
            if (strcmp(b[j].sec->name, s->name) != 0)
                continue;
            /* a section in parts (the [effects] switches): ordinary sections whose keys are
             * declared in one part only */
            if (b[j].sec == s || s->family_max > 0 || b[j].sec->family_max > 0)
                fail_msg("section [%s] is registered twice", s->name);
            for (size_t k = 0; k < s->n; k++)
                for (size_t l = 0; l < b[j].sec->n; l++)
                    if (strcmp(s->params[k].key, b[j].sec->params[l].key) == 0)
                        fail_msg("%s.%s is declared in two parts", s->name, s->params[k].key);
        }
        for (size_t k = 0; k < s->n; k++) {
            const param_desc *d = &s->params[k];
            nkeys++;
            if (!d->doc || strlen(d->doc) < 5)
                fail_msg("%s.%s has no description", s->name, d->key);
            if (!d->unit || !d->unit[0])
                fail_msg("%s.%s has no unit", s->name, d->key);
            for (size_t l = 0; l < k; l++)
                if (strcmp(s->params[l].key, d->key) == 0)
                    fail_msg("%s.%s is declared twice", s->name, d->key);
            if (d->type == PARAM_REAL || d->type == PARAM_REAL_CYL || d->type == PARAM_INT) {
                if (!(d->max > d->min))
                    fail_msg("%s.%s: range [%g, %g] is empty", s->name, d->key, d->min, d->max);
                if (d->flags & PARAM_REQUIRED)
                    continue;
                if (isnan(d->def) && (d->flags & PARAM_AUTO) && d->type == PARAM_REAL)
                    continue; /* auto: found by the code that uses it */
                const int lo = (d->flags & PARAM_MIN_EXCL) ? d->def > d->min : d->def >= d->min;
                const int hi = (d->flags & PARAM_MAX_EXCL) ? d->def < d->max : d->def <= d->max;
                if (!lo || !hi)
                    fail_msg("%s.%s: default %g outside its range [%g, %g]", s->name, d->key,
                             d->def, d->min, d->max);
                if ((d->type == PARAM_REAL || d->type == PARAM_REAL_CYL) && !(d->scale > 0))
                    fail_msg("%s.%s: no SI scale", s->name, d->key);
            }
            if (d->type == PARAM_ENUM) {
                assert_non_null(d->choices);
                int n = 1;
                for (const char *c = d->choices; *c; c++)
                    n += *c == '|';
                if (!(d->def >= 0 && d->def < n))
                    fail_msg("%s.%s: default index %g is not one of %s", s->name, d->key, d->def,
                             d->choices);
            }
        }
    }
    print_message("%zu sections, %d parameters\n", nb, nkeys);
}

static void test_registry_consistent(void **state)
{
    (void)state;
    param_registry reg;
    td_case_registry(&reg);
    check_registry(&reg);
    /* the whole registry of a case file: the sweep's and the measurements' sections too */
    meas_case_registry(&reg);
    check_registry(&reg);
    assert_int_equal(reg.b[reg.n - 1].sec->family_max, MEAS_MAX);
}

static void test_engine_file_loads(void **state)
{
    (void)state;
    /* the shipped engine file sets only declared keys, within range, and validates */
    param_registry reg;
    td_case_registry(&reg);
    td_case *C = calloc(1, sizeof *C);
    assert_non_null(C);
    td_params *P = &C->model;
    cfg *c = NULL;
    td_error err;
    assert_ok(cfg_load("data/engines/mwm_tbrhs518s.ini", NULL, 0, C, reg.b, reg.n, &c, &err), &err);
    assert_int_equal(P->engine.n_cyl, 6);
    assert_int_equal(P->engine.firing_order.n, 6);
    assert_int_equal(P->engine.firing_order.v[1], 5);
    assert_rel(P->cyl.bore, 0.140, 1e-15);
    assert_rel(P->pump.static_timing[2], 154 * 3.14159265358979323846 / 180, 1e-15);
    assert_rel(P->crank.inertia, 15.60, 1e-15);
    assert_rel(P->turbo.inertia, 7.5e-4, 1e-15);
    assert_rel(P->fric.c[0], 25, 1e-15);
    assert_rel(P->fric.c[5], 0.08, 1e-15);
    cfg_free(c);
    free(P);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_registry_consistent),
        cmocka_unit_test(test_engine_file_loads),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
