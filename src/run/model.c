/* model_: the model handle (see include/tdsim/model.h). */
#include "tdsim/model.h"
#include "tdsim/cfg.h"
#include "tdsim/tcmap.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct model {
    td_case c;
    const cfg *origins;
    param_registry reg;
    thermo_db db;              /* read from c.model.thermo.nasa7_file for the case's [fuel] */
    struct tcmap *cmap, *tmap; /* read from the case's map files (turbocharged), else NULL */
    valve_table lift[2];       /* the intake and exhaust valves' lift tables (n = 0: none) */
    inj_table inj_pressure, inj_rate; /* the injector's tables (n = 0: none) */
};

static const char *const valve_section[2] = {"intake_valve", "exhaust_valve"};

/* A data file named by section.key could not be read: "WHERE: section.key: why", where the
 * file and line set the key.  A missing or malformed input file is bad input. */
static td_status data_error(const model *m, const char *section, const char *key, td_status st,
                            td_error *err)
{
    param_origin o = {.file = "", .line = 0};
    if (m->origins)
        cfg_origin(m->origins, section, key, -1, &o);
    if (o.line > 0)
        td_error_prefix(err, "%s:%d: %s.%s: ", o.file, o.line, section, key);
    else
        td_error_prefix(err, "%s%s%s.%s: ", o.file, o.file[0] ? ": " : "", section, key);
    if (st == TD_ERR_IO)
        st = TD_ERR_INPUT;
    if (err)
        err->code = st;
    return st;
}

/* The valves' lift tables, read once; their events checked against the event keys that are set
 * (a disagreement is the key's input error, at its FILE:LINE). */
static td_status read_lift_tables(model *m, const td_params *P, td_error *err)
{
    const valve_params *vp[2] = {&P->iv, &P->ev};
    for (int i = 0; i < 2; i++) {
        if (!vp[i]->lift_file[0])
            continue;
        td_status st = valve_table_read(vp[i]->lift_file, &m->lift[i], err);
        if (st)
            return data_error(m, valve_section[i], "lift_file", st, err);
        valve v;
        valve_init(&v, vp[i], i);
        const char *key = NULL;
        if ((st = valve_use_table(&v, vp[i], &m->lift[i], i, &key, err)))
            return data_error(m, valve_section[i], key ? key : "lift_file", st, err);
    }
    return TD_OK;
}

/* The injector's pressure or rate table, read once. */
static td_status read_injector_tables(model *m, const td_params *P, td_error *err)
{
    const injector_params *ip = &P->injector;
    td_status st = TD_OK;
    if (ip->law == INJ_LAW_ORIFICE && ip->pressure_file[0] &&
        (st = inj_table_read(ip->pressure_file, INJ_TABLE_PRESSURE, &m->inj_pressure, err)))
        return data_error(m, "injector", "pressure_file", st, err);
    if (ip->law == INJ_LAW_RATE_TABLE &&
        (st = inj_table_read(ip->rate_file, INJ_TABLE_RATE, &m->inj_rate, err)))
        return data_error(m, "injector", "rate_file", st, err);
    return TD_OK;
}

/* A turbocharged engine needs both maps (a plenum engine neither, so the keys are optional). */
static td_status require_maps(const model *m, const td_params *P, td_error *err)
{
    const char *key = !P->comp.map_file[0] ? "compressor" : !P->turb.map_file[0] ? "turbine" : NULL;
    if (!key)
        return TD_OK;
    const char *path = m->origins ? cfg_case_path(m->origins) : NULL;
    return td_fail(err, TD_ERR_INPUT, "%s%s%s.map_file: required key missing (engine.airpath = "
                   "turbocharged)", path ? path : "", path ? ": " : "", key);
}

td_status model_create(const td_case *c, const cfg *origins, model **out, td_error *err)
{
    *out = NULL;
    model *m = calloc(1, sizeof *m);
    if (!m)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    m->c = *c;
    m->origins = origins;
    td_case_registry(&m->reg);
    const td_params *P = &m->c.model;
    thermo_fuel fuel;
    const char *fuel_key = NULL;
    td_status st = thermo_fuel_resolve(&P->fuel, &fuel, &fuel_key, err);
    if (st)
        st = data_error(m, "fuel", fuel_key ? fuel_key : "name", st, err);
    if (!st && (st = thermo_db_load_fuel(&m->db, P->thermo.nasa7_file, &fuel, err)))
        st = data_error(m, "thermo", "nasa7_file", st, err);
    if (!st && P->engine.airpath == AIRPATH_TURBO)
        st = require_maps(m, P, err);
    if (!st && P->engine.airpath == AIRPATH_TURBO) {
        st = tcmap_load(P->comp.map_file, TCMAP_COMPRESSOR, &m->cmap, err);
        if (st)
            st = data_error(m, "compressor", "map_file", st, err);
    }
    if (!st && P->engine.airpath == AIRPATH_TURBO) {
        st = tcmap_load(P->turb.map_file, TCMAP_TURBINE, &m->tmap, err);
        if (st)
            st = data_error(m, "turbine", "map_file", st, err);
    }
    if (!st)
        st = read_lift_tables(m, P, err);
    if (!st)
        st = read_injector_tables(m, P, err);
    if (!st) { /* what only an engine built from the case can tell (geometry, inertias) */
        engine_model *e = malloc(sizeof *e);
        const engine_setup su = {.pi_lin = m->c.solver.pi_lin, .db = &m->db, .cmap = m->cmap,
                                 .tmap = m->tmap, .iv_table = m->lift[0].n ? &m->lift[0] : NULL,
                                 .ev_table = m->lift[1].n ? &m->lift[1] : NULL,
                                 .inj_pressure = m->inj_pressure.n ? &m->inj_pressure : NULL,
                                 .inj_rate = m->inj_rate.n ? &m->inj_rate : NULL};
        st = e ? engine_init(e, P, &su, err) : td_fail(err, TD_ERR_NOMEM, "out of memory");
        if (!st)
            engine_free(e);
        free(e);
    }
    if (st) {
        model_free(m);
        return st;
    }
    *out = m;
    return TD_OK;
}

void model_free(model *m)
{
    if (!m)
        return;
    tcmap_free(m->cmap);
    tcmap_free(m->tmap);
    valve_table_free(&m->lift[0]);
    valve_table_free(&m->lift[1]);
    inj_table_free(&m->inj_pressure);
    inj_table_free(&m->inj_rate);
    free(m);
}

const td_case *model_case(const model *m)
{
    return &m->c;
}

/* ---------------------------------------------------------------- overrides */

/* Origins for the cross-key checks: the run's overrides name themselves, everything else is
 * where the case file set it. */
typedef struct origin_ctx {
    const model *m;
    const model_run_opts *o;
} origin_ctx;

static int overridden(const model_run_opts *o, const char *section, const char *key)
{
    char name[256];
    snprintf(name, sizeof name, "%s.%s", section, key);
    const size_t n = strlen(name);
    for (size_t i = 0; i < o->nsets; i++)
        if (strncmp(o->sets[i], name, n) == 0 && (o->sets[i][n] == '=' || o->sets[i][n] == '_'))
            return 1;
    for (size_t i = 0; i < o->nvalues; i++)
        if (strncmp(o->values[i].key, name, n) == 0 &&
            (o->values[i].key[n] == '\0' || o->values[i].key[n] == '_'))
            return 1;
    return 0;
}

static void origin_cb(const void *ctx, const char *section, const char *key, int cyl,
                      param_origin *out)
{
    const origin_ctx *oc = ctx;
    memset(out, 0, sizeof *out);
    if (overridden(oc->o, section, key)) {
        snprintf(out->file, sizeof out->file, "%s", oc->o->label ? oc->o->label : "override");
        return;
    }
    if (oc->m->origins)
        cfg_origin(oc->m->origins, section, key, cyl, out);
}

/* A per-cylinder key names a cylinder the engine has. */
static td_status check_cylinder(const td_case *c, const char *name, int cyl, td_error *err)
{
    if (cyl >= c->model.engine.n_cyl)
        return td_fail(err, TD_ERR_INPUT, "override %s: cylinder %d does not exist "
                                          "(engine.cylinders = %d)",
                       name, cyl + 1, c->model.engine.n_cyl);
    return TD_OK;
}

static td_status apply_overrides(const model *m, const model_run_opts *o, td_case *c,
                                 td_error *err)
{
    for (size_t i = 0; i < o->nsets; i++) {
        td_status st = td_case_apply(&m->reg, c, o->sets[i], err);
        if (st)
            return st;
    }
    for (size_t i = 0; i < o->nvalues; i++) {
        const param_binding *b;
        int cyl;
        const param_desc *d = param_find_dotted(m->reg.b, m->reg.n, o->values[i].key, &b, &cyl);
        if (!d)
            return td_fail(err, TD_ERR_INPUT, "override %s: unknown parameter (see tdsim params)",
                           o->values[i].key);
        td_status st = param_set_user(c, b, d, cyl, o->values[i].value, err);
        if (st) {
            td_error_prefix(err, "override %s: ", o->values[i].key);
            return st;
        }
    }
    /* the cylinder suffixes name cylinders of the engine as it is after the overrides */
    for (size_t i = 0; i < o->nsets; i++) {
        char name[256];
        const char *eq = strchr(o->sets[i], '=');
        snprintf(name, sizeof name, "%.*s", (int)(eq - o->sets[i]), o->sets[i]);
        const param_binding *b;
        int cyl;
        if (param_find_dotted(m->reg.b, m->reg.n, name, &b, &cyl) && cyl >= 0) {
            td_status st = check_cylinder(c, name, cyl, err);
            if (st)
                return st;
        }
    }
    for (size_t i = 0; i < o->nvalues; i++) {
        const param_binding *b;
        int cyl;
        param_find_dotted(m->reg.b, m->reg.n, o->values[i].key, &b, &cyl);
        td_status st = check_cylinder(c, o->values[i].key, cyl, err);
        if (st)
            return st;
    }
    return TD_OK;
}

static td_status validate(const model *m, const model_run_opts *o, const td_case *c, td_error *err)
{
    origin_ctx oc = {m, o};
    const param_check chk = {.ctx = &oc, .origin = origin_cb, .err = err};
    for (size_t i = 0; i < m->reg.n; i++) {
        const param_section *s = m->reg.b[i].sec;
        if (!s->validate)
            continue;
        td_error_clear(err);
        td_status st = s->validate((const char *)c + m->reg.b[i].offset, &chk);
        if (st) {
            if (err && !err->msg[0])
                td_fail(err, st, "[%s]: validation failed", s->name);
            return st;
        }
    }
    return TD_OK;
}

td_status model_check(const model *m, const model_run_opts *o, td_case *out, td_error *err)
{
    td_case *c = malloc(sizeof *c);
    if (!c)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    *c = m->c;
    td_status st = apply_overrides(m, o, c, err);
    if (!st && (o->nsets || o->nvalues))
        st = validate(m, o, c, err);
    if (!st && out)
        *out = *c;
    free(c);
    return st;
}

/* ---------------------------------------------------------------- running */

/* The shared data a run may borrow: those its parameters name as the handle's do. */
static engine_setup shared_data(const model *m, const td_params *P)
{
    const td_params *H = &m->c.model;
    engine_setup su = {0};
    if (strcmp(P->thermo.nasa7_file, H->thermo.nasa7_file) == 0 &&
        thermo_fuel_params_same(&P->fuel, &H->fuel))
        su.db = &m->db;
    if (m->cmap && strcmp(P->comp.map_file, H->comp.map_file) == 0)
        su.cmap = m->cmap;
    if (m->tmap && strcmp(P->turb.map_file, H->turb.map_file) == 0)
        su.tmap = m->tmap;
    if (m->lift[0].n && strcmp(P->iv.lift_file, H->iv.lift_file) == 0)
        su.iv_table = &m->lift[0];
    if (m->lift[1].n && strcmp(P->ev.lift_file, H->ev.lift_file) == 0)
        su.ev_table = &m->lift[1];
    if (m->inj_pressure.n && strcmp(P->injector.pressure_file, H->injector.pressure_file) == 0)
        su.inj_pressure = &m->inj_pressure;
    if (m->inj_rate.n && strcmp(P->injector.rate_file, H->injector.rate_file) == 0)
        su.inj_rate = &m->inj_rate;
    return su;
}

td_status model_run(const model *m, const model_run_opts *o, sim_result *res, td_error *err)
{
    memset(res, 0, sizeof *res);
    td_case *c = malloc(sizeof *c);
    if (!c)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    td_status st = model_check(m, o, c, err);
    if (!st) {
        const sim_config sc = td_case_sim_config(c);
        const engine_setup su = shared_data(m, &c->model);
        st = o->mode == MODEL_STEADY ? sim_steady(&c->model, &sc, &su, &o->sim, res, err)
                                     : sim_run(&c->model, &sc, &su, &o->sim, res, err);
    }
    free(c);
    return st;
}
