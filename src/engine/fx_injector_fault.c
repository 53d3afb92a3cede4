/* injector_fault: one cylinder's injector delivers a different mass, at a different time.
 *
 * When cylinder K's injection is decided (the pump element sampled at its static timing, or the
 * direct schedule), its delivered mass is multiplied by f and its start moved by dphi (positive:
 * later), the duration kept (a worn or partly blocked nozzle, a sticking needle, a leaking
 * delivery valve: a different rate over the same delivery; Heywood 1988, sec. 10.5; the
 * faulty-pump study of Rakopoulos et al., SAE 2004, moves one element's static timing).  The
 * Whitehouse-Way K1 follows the new mass through the droplet size at the start of injection
 * (R3), the other cylinders are untouched.
 * Invariant: only cylinder K's injection changes. */
#include "tdsim/effect.h"
#include "tdsim/units.h"

#include <stddef.h>

typedef struct injector_fault_params {
    int cylinder;  /* 1-based */
    double factor; /* 1 */
    double shift;  /* rad */
} injector_fault_params;

static const param_desc if_desc[] = {
    {.key = "cylinder", .type = PARAM_INT, .unit = "1", .def = 1, .min = 1, .max = TD_MAX_CYL,
     .offset = offsetof(injector_fault_params, cylinder), .doc = "the cylinder whose injector is faulty"},
    {.key = "fuel_factor", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 0.9, .min = 0,
     .max = 3, .offset = offsetof(injector_fault_params, factor),
     .doc = "delivered fuel / the pump's delivery (0.9: 10 % less)"},
    {.key = "timing_shift_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 2,
     .min = -30, .max = 30, .offset = offsetof(injector_fault_params, shift),
     .doc = "start of injection moved by this (positive: later)"},
};

static const param_section if_section = {
    .name = "injector_fault", .doc = "one cylinder's faulty injector (effects.injector_fault = on)",
    .params = if_desc, .n = sizeof if_desc / sizeof if_desc[0],
};

static td_status if_setup(effect_run *r, const effect_env *env, td_error *err)
{
    const injector_fault_params *p = r->par;
    if (p->cylinder > env->n_cyl)
        return td_fail(err, TD_ERR_INPUT, "injector_fault.cylinder: cylinder %d does not exist "
                       "(engine.cylinders = %d)", p->cylinder, env->n_cyl);
    return TD_OK;
}

static void if_injection(const effect_run *r, int k, inj_event *e)
{
    const injector_fault_params *p = r->par;
    if (k != p->cylinder - 1)
        return;
    e->mass *= p->factor;
    e->phi_start += p->shift;
}

static const effect_fit if_fit[] = {
    {.key = "fuel_factor", .off = 1, .lower = 0.5, .upper = 1.5},
    {.key = "timing_shift_deg", .off = 0, .lower = -10, .upper = 10},
};

static const effect_sig if_sig[] = {
    {"imep_bar_cylK", "points", EFFECT_MOVES, "with the fuel factor; the other cylinders not"},
    {"pmax_bar_cylK", "points", EFFECT_MOVES, "lower for less fuel or a later start"},
    {"pmax_angle_deg_cylK", "points", EFFECT_MOVES, "later by about the timing shift"},
    {"fuel_mg_cylK", "points", EFFECT_MOVES, "exactly the fuel factor"},
    {"p_bar", "combustion", EFFECT_MOVES, "a trace of cylinder K only"},
};

const effect_desc fx_injector_fault = {
    EFFECT_SWITCH(fx_injector_fault, "injector_fault", "one cylinder's faulty injector"),
    .physics = "one cylinder's delivered-fuel factor and injection-timing shift (the cylinder is a "
               "parameter)",
    .source = "Heywood 1988, sec. 10.5; Rakopoulos et al., SAE 2004 (faulty pump element)",
    .kind = EFFECT_MODEL,
    .section = &if_section,
    .params_size = sizeof(injector_fault_params),
    .fit = if_fit,
    .nfit = sizeof if_fit / sizeof if_fit[0],
    .sig = if_sig,
    .nsig = sizeof if_sig / sizeof if_sig[0],
    .setup = if_setup,
    .injection = if_injection,
};
