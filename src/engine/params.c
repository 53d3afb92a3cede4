/* td_params: the model's sections and their place in the block (see include/tdsim/params.h).
 * The order of the bindings is the order of `tdsim params`; the model effects' switches and
 * sections follow them (effect.h).  The engine's own sections, [engine] (layout) and
 * [operating] (operating point), are declared here. */
#include "tdsim/params.h"
#include "tdsim/units.h"

#include <stddef.h>

static td_status engine_validate(const void *sec, const param_check *chk)
{
    const engine_params *p = sec;
    if (p->firing_order.n != p->n_cyl)
        return param_fail(chk, "engine", "firing_order", "lists %d cylinders, engine.cylinders is %d",
                          p->firing_order.n, p->n_cyl);
    int seen[TD_MAX_CYL + 1] = {0};
    for (int i = 0; i < p->firing_order.n; i++) {
        int c = p->firing_order.v[i];
        if (c < 1 || c > p->n_cyl)
            return param_fail(chk, "engine", "firing_order", "cylinder %d does not exist (1..%d)", c,
                              p->n_cyl);
        if (seen[c]++)
            return param_fail(chk, "engine", "firing_order", "cylinder %d appears twice", c);
    }
    return TD_OK;
}

static const param_desc engine_desc[] = {
    {.key = "cylinders", .type = PARAM_INT, .unit = "1", .def = 6, .min = 1, .max = TD_MAX_CYL,
     .offset = offsetof(engine_params, n_cyl), .doc = "number of cylinders (Table 2: 6, in line)"},
    {.key = "firing_order", .type = PARAM_INT_LIST, .unit = "-", .def_str = "1-5-3-6-2-4",
     .offset = offsetof(engine_params, firing_order),
     .doc = "firing order, cylinders evenly spaced over 720 deg"},
    {.key = "airpath", .type = PARAM_ENUM, .unit = "-", .def = AIRPATH_TURBO,
     .choices = "plenum|turbocharged", .offset = offsetof(engine_params, airpath),
     .doc = "plenum: fixed intake/exhaust states; turbocharged: manifolds, turbocharger, aftercooler"},
};

const param_section engine_param_section = {
    .name = "engine", .doc = "engine layout",
    .params = engine_desc, .n = sizeof engine_desc / sizeof engine_desc[0],
    .validate = engine_validate,
};

static const param_desc operating_desc[] = {
    {.key = "speed_rpm", .type = PARAM_REAL, .unit = "rpm", .scale = TD_RPM, .def = 1180, .min = 0,
     .max = 1e5, .flags = PARAM_MIN_EXCL, .offset = offsetof(operating_params, speed),
     .doc = "engine speed: held (crank.mode = fixed_speed) or initial (governed)"},
    {.key = "rack_mm", .type = PARAM_REAL, .unit = "mm", .scale = TD_MM, .def = 4, .min = -100,
     .max = 100, .offset = offsetof(operating_params, rack),
     .doc = "rack position: held (dynamometer) or first guess (governed)"},
};

const param_section operating_param_section = {
    .name = "operating", .doc = "operating point: speed and rack",
    .params = operating_desc, .n = sizeof operating_desc / sizeof operating_desc[0],
};

#define BIND(sec, member) {&(sec), offsetof(td_params, member)}

static const param_binding bindings[] = {
    BIND(thermo_param_section, thermo),
    BIND(engine_param_section, engine),
    BIND(cyl_param_section, cyl),
    BIND(pc_param_section, pc),
    BIND(valve_intake_section, iv),
    BIND(valve_exhaust_section, ev),
    BIND(ht_param_section, ht),
    BIND(wall_param_section, wall),
    BIND(comb_param_section, comb),
    BIND(inj_param_section, inj),
    BIND(injector_param_section, injector),
    BIND(fuel_param_section, fuel),
    BIND(pump_param_section, pump),
    BIND(fric_param_section, fric),
    BIND(crank_param_section, crank),
    BIND(load_param_section, load),
    BIND(gov_param_section, gov),
    BIND(operating_param_section, op),
    BIND(plenum_param_section, plenum),
    BIND(ambient_param_section, amb),
    BIND(intake_param_section, intake),
    BIND(exhaust_param_section, exhaust),
    BIND(compressor_param_section, comp),
    BIND(turbine_param_section, turb),
    BIND(turbo_param_section, turbo),
    BIND(aftercooler_param_section, ac),
};

void td_params_registry(param_registry *r)
{
    r->n = 0;
    param_registry_add(r, bindings, sizeof bindings / sizeof bindings[0], 0);
    effect_list fx;
    effect_model_list(&fx);
    effect_list_bind(&fx, 0, r, offsetof(td_params, fx));
}

void td_params_defaults(td_params *p)
{
    param_registry r;
    td_params_registry(&r);
    param_set_defaults(p, r.b, r.n);
}
