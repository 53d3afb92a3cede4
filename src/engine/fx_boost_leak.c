/* boost_leak: a leak from the intake manifold to ambient (a loose hose clamp, a cracked charge
 * air pipe, a leaking manifold gasket).
 *
 * One compressible orifice of effective area A_leak between the intake manifold (p_im, T_im,
 * its gas) and ambient ([ambient] p_bar, T_K), the valves' isentropic orifice (flow_.h, Heywood
 * 1988, App. C), choked above p_im / p_amb ~ 1.9:
 *     mdot = A_leak p_up / sqrt(R T_up) Psi(p_down / p_up, gamma)          [kg/s]
 * The air that leaks carries the manifold's enthalpy and is lost; below ambient pressure
 * ambient air leaks in.  The compressor must deliver the engine's air plus the leak: boost falls,
 * and the compressor's work per kilogram of the air the engine gets, for the boost it makes,
 * rises (Heywood 1988, sec. 6.8; Watson & Janota 1982, ch. 10 on matching); what a test bed
 * meters at the compressor inlet is more than the engine burns with, so the exhaust runs hotter
 * for the metered air.  Turbocharged air paths only (a fixed plenum has no manifold state).
 * Engine-level states (quadratures): m_lost (kg) and H_lost (the enthalpy it carried, J).
 * Invariant: the manifold loses exactly what the quadratures count. */
#include "tdsim/effect.h"
#include "tdsim/flow.h"
#include "tdsim/params.h"

#include <stddef.h>

typedef struct boost_leak_params {
    double area; /* m^2, effective (Cd A) */
} boost_leak_params;

static const param_desc bl_desc[] = {
    {.key = "area_mm2", .type = PARAM_REAL, .unit = "mm^2", .scale = 1e-6, .def = 20, .min = 0,
     .max = 5000, .offset = offsetof(boost_leak_params, area),
     .doc = "effective flow area of the leak (20 mm^2: ~3 % of the air at full load)"},
};

static const param_section bl_section = {
    .name = "boost_leak", .doc = "a leak from the intake manifold to ambient (effects.boost_leak = on)",
    .params = bl_desc, .n = sizeof bl_desc / sizeof bl_desc[0],
};

enum { BL_M = 0, BL_H, BL_N };
enum { D_P, D_T, D_R, D_GAMMA, D_H, D_PILIN, D_N };

static const effect_state bl_states[BL_N] = {
    {.name = "m_lost", .kind = EFFECT_STATE_QUADRATURE, .scale = 1e-2},
    {.name = "H_lost", .kind = EFFECT_STATE_QUADRATURE, .scale = 1e3},
};

static td_status bl_setup(effect_run *r, const effect_env *env, td_error *err)
{
    if (!env->turbocharged)
        return td_fail(err, TD_ERR_INPUT, "needs engine.airpath = turbocharged (a fixed plenum "
                       "has no manifold to leak from)");
    thermo_props pr;
    thermo_props_eval(env->db, 0, env->P->amb.T, &pr);
    r->data[D_P] = env->P->amb.p;
    r->data[D_T] = env->P->amb.T;
    r->data[D_R] = pr.R;
    r->data[D_GAMMA] = pr.gamma;
    r->data[D_H] = pr.h;
    r->data[D_PILIN] = env->cyl[0].pi_lin;
    return TD_OK;
}

static void bl_airpath(const effect_run *r, effect_air *e)
{
    const boost_leak_params *p = r->par;
    if (!(p->area > 0))
        return;
    const double *d = r->data;
    const vol_gas *im = &e->ws->gas[AP_IM];
    const vol_gas amb = {.p = d[D_P], .T = d[D_T], .F = 0,
                         .pr = {.R = d[D_R], .gamma = d[D_GAMMA], .h = d[D_H]}};
    const double mdot = flow_orifice(p->area, im->p, im->T, im->pr.R, im->pr.gamma, amb.p, amb.T,
                                     amb.pr.R, amb.pr.gamma, d[D_PILIN]);
    vol_connect(airpath_flux(e->ap, e->ws, AP_IM), im, NULL, &amb, mdot);
    e->ds[BL_M] = mdot;
    e->ds[BL_H] = mdot * (mdot >= 0 ? im->pr.h : amb.pr.h);
}

static const effect_fit bl_fit[] = {
    {.key = "area_mm2", .off = 0, .lower = 0, .upper = 200},
};

static const effect_sig bl_sig[] = {
    {"boost_bar", "points", EFFECT_LOWERS, "most at high load (the leak grows with boost)"},
    {"T_em_K", "points", EFFECT_RAISES, "the engine gets less of the metered air for its fuel"},
    {"air_flow_kg_s", "points", EFFECT_MOVES,
     "the compressor's (what a test bed meters): nearly unchanged while the engine gets less"},
    {"tc_rpm", "points", EFFECT_MOVES, "lower at a held rack; higher for the boost it makes"},
    {"compressor_power_kW", "points", EFFECT_MOVES, "more per kg of the engine's air at a boost"},
    {"boost_bar", "cycles", EFFECT_LOWERS, "through a load step: less boost throughout"},
};

const effect_desc fx_boost_leak = {
    EFFECT_SWITCH(fx_boost_leak, "boost_leak", "a leak from the intake manifold to ambient"),
    .physics = "a leak from the intake manifold to ambient (compressible orifice of an effective "
               "area)",
    .source = "Heywood 1988, sec. 6.8 and App. C; Watson & Janota 1982, ch. 10",
    .kind = EFFECT_MODEL,
    .section = &bl_section,
    .params_size = sizeof(boost_leak_params),
    .fit = bl_fit,
    .nfit = sizeof bl_fit / sizeof bl_fit[0],
    .sig = bl_sig,
    .nsig = sizeof bl_sig / sizeof bl_sig[0],
    .eng_states = bl_states,
    .neng_states = BL_N,
    .setup = bl_setup,
    .airpath = bl_airpath,
};
