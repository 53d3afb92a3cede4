/* effect_: the registry of the model effects, the checks of a description, the binding of
 * switches and parameters, and the dispatch of the hooks (see include/tdsim/effect.h).
 * Invariant: with no effect on, every dispatch returns at its first test and the engine's
 * layout has no effect state. */
#include "tdsim/effect.h"
#include "tdsim/units.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

/* The model effects, one line each: the descriptor fx_NAME of src/engine/fx_NAME.c.  Adding an
 * effect is its file and its line here. */
#define MODEL_EFFECTS(X)        \
    X(fx_blowby)                \
    X(fx_crevice)               \
    X(fx_intake_heating)        \
    X(fx_boost_leak)            \
    X(fx_injector_fault)        \
    X(fx_ignition_delay)        \
    X(fx_combustion_turbulence) \
    X(fx_fumigated_fuel)

#define DECLARE(d) extern const effect_desc d;
MODEL_EFFECTS(DECLARE)
#undef DECLARE

void effect_model_list(effect_list *l)
{
#define ENTRY(d) &d,
    static const effect_desc *const model[] = {MODEL_EFFECTS(ENTRY) NULL};
#undef ENTRY
    l->n = 0;
    for (size_t i = 0; model[i] && l->n < EFFECT_MAX; i++)
        l->fx[l->n++] = model[i];
}

/* ---------------------------------------------------------------- descriptions */

static int name_ok(const char *s)
{
    if (!s || !islower((unsigned char)s[0]) || strlen(s) >= PARAM_NAME_MAX)
        return 0;
    for (; *s; s++)
        if (!islower((unsigned char)*s) && !isdigit((unsigned char)*s) && *s != '_')
            return 0;
    return 1;
}

static const param_desc *section_key(const param_section *s, const char *key)
{
    for (size_t i = 0; i < s->n; i++)
        if (strcmp(s->params[i].key, key) == 0)
            return &s->params[i];
    return NULL;
}

/* A fit entry of d: a real key of its section, lower <= off <= upper within the valid range. */
static td_status check_fit(const effect_desc *d, const effect_fit *f, td_error *err)
{
    const param_desc *p = section_key(d->section, f->key ? f->key : "");
    if (!p)
        return td_fail(err, TD_ERR_INPUT, "effect %s: fit key '%s' is not in [%s]", d->name,
                       f->key ? f->key : "", d->section->name);
    if (p->type != PARAM_REAL && p->type != PARAM_REAL_CYL)
        return td_fail(err, TD_ERR_INPUT, "effect %s: fit key %s is not a real", d->name, f->key);
    if (!(f->lower <= f->off && f->off <= f->upper))
        return td_fail(err, TD_ERR_INPUT, "effect %s: %s: off %g outside its fit bounds [%g, %g]",
                       d->name, f->key, f->off, f->lower, f->upper);
    if (!(f->lower >= p->min && f->upper <= p->max && f->upper > f->lower))
        return td_fail(err, TD_ERR_INPUT, "effect %s: %s: fit bounds [%g, %g] not inside its "
                       "range [%g, %g]", d->name, f->key, f->lower, f->upper, p->min, p->max);
    return TD_OK;
}

static int has_model_hook(const effect_desc *d)
{
    return d->setup || d->initial || d->port || d->flows || d->gate || d->combustion ||
           d->heat || d->cycle_start || d->event || d->injection || d->airpath || d->non_air;
}

td_status effect_check(const effect_desc *d, td_error *err)
{
    if (!d || !name_ok(d->name))
        return td_fail(err, TD_ERR_INPUT, "effect '%s': a name is lower-case letters, digits and "
                       "'_'", d && d->name ? d->name : "");
    if (!d->physics || strlen(d->physics) < 10 || !d->source || strlen(d->source) < 5)
        return td_fail(err, TD_ERR_INPUT, "effect %s: one line of physics and its source needed",
                       d->name);
    if (!d->section || !d->section->name || strcmp(d->section->name, d->name) != 0 ||
        d->section->family_max > 0)
        return td_fail(err, TD_ERR_INPUT, "effect %s: its parameters are the section [%s]",
                       d->name, d->name);
    if (d->params_size == 0 || d->params_size > EFFECT_PARAM_BYTES)
        return td_fail(err, TD_ERR_INPUT, "effect %s: parameters of %zu bytes do not fit a slot "
                       "of %d", d->name, d->params_size, EFFECT_PARAM_BYTES);
    for (size_t i = 0; i < d->section->n; i++)
        if (d->section->params[i].offset >= d->params_size)
            return td_fail(err, TD_ERR_INPUT, "effect %s: %s lies outside its parameter struct",
                           d->name, d->section->params[i].key);
    if (!d->sw.key || strcmp(d->sw.key, d->name) != 0 || d->sw.type != PARAM_BOOL ||
        !d->sw_section.name || strcmp(d->sw_section.name, "effects") != 0 ||
        d->sw_section.params != &d->sw || d->sw_section.n != 1)
        return td_fail(err, TD_ERR_INPUT, "effect %s: its switch is [effects] %s (EFFECT_SWITCH)",
                       d->name, d->name);
    for (int i = 0; i < d->nfit; i++) {
        td_status st = check_fit(d, &d->fit[i], err);
        if (st)
            return st;
    }
    if (d->nsig < 1)
        return td_fail(err, TD_ERR_INPUT, "effect %s: no signature (channels it should move)",
                       d->name);
    if (d->ncyl_states > EFFECT_STATES_MAX || d->neng_states > EFFECT_STATES_MAX ||
        d->ncyl_states < 0 || d->neng_states < 0)
        return td_fail(err, TD_ERR_INPUT, "effect %s: at most %d states per cylinder and %d "
                       "engine-level", d->name, EFFECT_STATES_MAX, EFFECT_STATES_MAX);
    if (d->kind == EFFECT_MEASUREMENT && (has_model_hook(d) || !d->trace || d->ncyl_states ||
                                          d->neng_states))
        return td_fail(err, TD_ERR_INPUT, "effect %s: a measurement effect has the trace hook "
                       "only", d->name);
    if (d->kind == EFFECT_MODEL && (d->trace || !has_model_hook(d)))
        return td_fail(err, TD_ERR_INPUT, "effect %s: a model effect acts through model hooks",
                       d->name);
    if (d->kind != EFFECT_MODEL && d->kind != EFFECT_MEASUREMENT)
        return td_fail(err, TD_ERR_INPUT, "effect %s: unknown kind %d", d->name, d->kind);
    return TD_OK;
}

td_status effect_list_add(effect_list *l, const effect_desc *d, td_error *err)
{
    td_status st = effect_check(d, err);
    if (st)
        return st;
    if (effect_list_find(l, d->name) >= 0)
        return td_fail(err, TD_ERR_INPUT, "effect %s is registered already", d->name);
    if (l->n >= EFFECT_MAX)
        return td_fail(err, TD_ERR_INPUT, "effect %s: a list holds at most %d effects", d->name,
                       EFFECT_MAX);
    l->fx[l->n++] = d;
    return TD_OK;
}

int effect_list_find(const effect_list *l, const char *name)
{
    for (int i = 0; i < l->n; i++)
        if (strcmp(l->fx[i]->name, name) == 0)
            return i;
    return -1;
}

void effect_list_bind(const effect_list *l, int first, param_registry *r, size_t store)
{
    for (int i = first; i < l->n; i++) {
        const param_binding b[2] = {
            {&l->fx[i]->sw_section, store + offsetof(effect_store, on) + (size_t)i * sizeof(int)},
            {l->fx[i]->section,
             store + offsetof(effect_store, slot) + (size_t)i * sizeof(effect_slot)}};
        param_registry_add(r, b, 2, 0);
    }
}

const effect_fit *effect_fit_of(const effect_desc *d, const char *key)
{
    for (int i = 0; i < d->nfit; i++)
        if (strcmp(d->fit[i].key, key) == 0)
            return &d->fit[i];
    return NULL;
}

const void *effect_params(const effect_store *s, int i)
{
    return s->slot[i].bytes;
}

/* ---------------------------------------------------------------- the set of an engine */

int effect_block_size(const effect_desc *d, int n_cyl)
{
    return d->ncyl_states * n_cyl + d->neng_states;
}

static unsigned stages_of(const effect_desc *d)
{
    return (d->port ? EFFECT_AT_PORT : 0u) | (d->flows ? EFFECT_AT_FLOWS : 0u) |
           (d->gate ? EFFECT_AT_GATE : 0u) | (d->combustion ? EFFECT_AT_COMBUSTION : 0u) |
           (d->heat ? EFFECT_AT_HEAT : 0u) | (d->cycle_start ? EFFECT_AT_CYCLE : 0u) |
           (d->event ? EFFECT_AT_EVENT : 0u) | (d->injection ? EFFECT_AT_INJECTION : 0u) |
           (d->airpath ? EFFECT_AT_AIRPATH : 0u) | (d->non_air ? EFFECT_AT_NON_AIR : 0u);
}

td_status effect_set_build(effect_set *s, const effect_list *l, const effect_store *store,
                           const effect_env *env, int iy0, td_error *err)
{
    memset(s, 0, sizeof *s);
    int iy = iy0;
    for (int i = 0; i < l->n; i++) {
        const effect_desc *d = l->fx[i];
        if (!store->on[i] || d->kind != EFFECT_MODEL)
            continue;
        effect_run *r = &s->r[s->n];
        r->d = d;
        r->par = effect_params(store, i);
        r->n_cyl = env->n_cyl;
        r->event_local = NAN;
        const int nb = effect_block_size(d, env->n_cyl);
        r->iy = nb > 0 ? iy : -1;
        if (d->setup) {
            td_status st = d->setup(r, env, err);
            if (st) {
                td_error_prefix(err, "effects.%s: ", d->name);
                return st;
            }
        }
        if (d->event && isnan(r->event_local))
            return td_fail(err, TD_ERR_INPUT, "effects.%s: its setup gave no event angle",
                           d->name);
        iy += nb;
        s->stages |= stages_of(d);
        s->n++;
    }
    s->nstate = iy - iy0;
    return TD_OK;
}

int effect_state_index(const effect_run *r, int k, int o)
{
    if (k < 0)
        return r->iy + r->d->ncyl_states * r->n_cyl + o;
    return r->iy + r->d->ncyl_states * k + o;
}

const effect_state *effect_state_at(const effect_set *s, int i, const effect_run **r, int *k,
                                    int *o)
{
    for (int j = 0; j < s->n; j++) {
        const effect_run *e = &s->r[j];
        if (e->iy < 0)
            continue;
        const int rel = i - e->iy;
        const int nc = e->d->ncyl_states * e->n_cyl;
        if (rel < 0 || rel >= nc + e->d->neng_states)
            continue;
        *r = e;
        if (rel < nc) {
            *k = rel / e->d->ncyl_states;
            *o = rel % e->d->ncyl_states;
            return &e->d->cyl_states[*o];
        }
        *k = -1;
        *o = rel - nc;
        return &e->d->eng_states[*o];
    }
    return NULL;
}

/* ---------------------------------------------------------------- dispatch */

/* Point e at run r's states of its cylinder. */
static void at_run(const effect_run *r, effect_cyl *e)
{
    if (r->d->ncyl_states > 0) {
        const int i = effect_state_index(r, e->k, 0);
        e->s = e->in->fy + i;
        e->ds = e->in->fdy + i;
    } else {
        e->s = NULL;
        e->ds = NULL;
    }
}

const vol_gas *effect_cyl_port(const effect_set *s, effect_cyl *e, vol_gas *buf)
{
    const vol_gas *g = e->gi;
    if (!(s->stages & EFFECT_AT_PORT))
        return g;
    for (int j = 0; j < s->n; j++)
        if (s->r[j].d->port) {
            at_run(&s->r[j], e);
            g = s->r[j].d->port(&s->r[j], e, buf);
        }
    return g;
}

/* The hooks of one stage: which member of effect_desc. */
typedef enum { STAGE_FLOWS, STAGE_COMBUSTION, STAGE_HEAT } stage;

static void cyl_stage_hooks(const effect_set *s, stage which, effect_cyl *e)
{
    for (int j = 0; j < s->n; j++) {
        const effect_desc *d = s->r[j].d;
        void (*h)(const effect_run *, effect_cyl *) = which == STAGE_FLOWS ? d->flows
                                                     : which == STAGE_COMBUSTION ? d->combustion
                                                                                 : d->heat;
        if (h) {
            at_run(&s->r[j], e);
            h(&s->r[j], e);
        }
    }
}

void effect_cyl_flows(const effect_set *s, effect_cyl *e)
{
    if (s->stages & EFFECT_AT_FLOWS)
        cyl_stage_hooks(s, STAGE_FLOWS, e);
}

double effect_cyl_gate(const effect_set *s, effect_cyl *e)
{
    double g = 1;
    if (!(s->stages & EFFECT_AT_GATE))
        return g;
    for (int j = 0; j < s->n; j++)
        if (s->r[j].d->gate) {
            at_run(&s->r[j], e);
            g *= s->r[j].d->gate(&s->r[j], e);
        }
    return g;
}

void effect_cyl_combustion(const effect_set *s, effect_cyl *e)
{
    if (s->stages & EFFECT_AT_COMBUSTION)
        cyl_stage_hooks(s, STAGE_COMBUSTION, e);
}

void effect_cyl_heat(const effect_set *s, effect_cyl *e)
{
    if (s->stages & EFFECT_AT_HEAT)
        cyl_stage_hooks(s, STAGE_HEAT, e);
}

/* Point an event at run r's states of its cylinder in y. */
static int event_at(const effect_run *r, effect_event *e, double *y)
{
    if (r->d->ncyl_states <= 0)
        return 0;
    e->s = y + effect_state_index(r, e->k, 0);
    return 1;
}

void effect_cyl_initial(const effect_set *s, effect_event *e, double *y)
{
    for (int j = 0; j < s->n; j++)
        if (s->r[j].d->initial && event_at(&s->r[j], e, y))
            s->r[j].d->initial(&s->r[j], e);
}

void effect_cyl_cycle_start(const effect_set *s, effect_event *e, double *y)
{
    if (!(s->stages & EFFECT_AT_CYCLE))
        return;
    for (int j = 0; j < s->n; j++)
        if (s->r[j].d->cycle_start && event_at(&s->r[j], e, y))
            s->r[j].d->cycle_start(&s->r[j], e);
}

int effect_cyl_events(const effect_set *s, effect_event *e, double *y, double tol)
{
    int changed = 0;
    if (!(s->stages & EFFECT_AT_EVENT))
        return 0;
    for (int j = 0; j < s->n; j++) {
        const effect_run *r = &s->r[j];
        if (!r->d->event)
            continue;
        const double d = remainder(e->theta - r->event_local, TD_4PI);
        if (fabs(d) <= tol && event_at(r, e, y)) {
            r->d->event(r, e);
            changed = 1;
        }
    }
    return changed;
}

void effect_injection(const effect_set *s, int k, inj_event *e)
{
    if (!(s->stages & EFFECT_AT_INJECTION))
        return;
    for (int j = 0; j < s->n; j++)
        if (s->r[j].d->injection)
            s->r[j].d->injection(&s->r[j], k, e);
}

void effect_airpath(const effect_set *s, effect_air *e, const double *y, double *dy)
{
    if (!(s->stages & EFFECT_AT_AIRPATH))
        return;
    for (int j = 0; j < s->n; j++) {
        const effect_run *r = &s->r[j];
        if (!r->d->airpath)
            continue;
        const int i = r->d->neng_states > 0 ? effect_state_index(r, -1, 0) : -1;
        e->s = i >= 0 ? y + i : NULL;
        e->ds = i >= 0 ? dy + i : NULL;
        r->d->airpath(r, e);
    }
}

double effect_non_air(const effect_set *s, int k, const double *y)
{
    double m = 0;
    if (!(s->stages & EFFECT_AT_NON_AIR))
        return 0;
    for (int j = 0; j < s->n; j++) {
        const effect_run *r = &s->r[j];
        if (r->d->non_air && r->d->ncyl_states > 0)
            m += r->d->non_air(r, y + effect_state_index(r, k, 0));
    }
    return m;
}
