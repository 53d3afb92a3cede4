/* blowby: leakage past the piston rings, from the main chamber to the crankcase.
 *
 * The ring pack as one compressible orifice of effective area A_bb (cylinder k: area_mm2_cylK)
 * between the main chamber (p, T, its gas) and the crankcase (p_cc = cylinder.
 * crankcase_pressure_bar, T_cc), with the valves' isentropic orifice (flow_.h, Heywood 1988,
 * App. C):
 *     mdot = A_bb p_up / sqrt(R T_up) Psi(p_down / p_up, gamma)           [kg/s]
 * choked above p/p_cc ~ 1.9, i.e. over most of compression and expansion.  What leaves is lost
 * (no crankcase state: the blow-by gas is vented); in the intake stroke, when the chamber is
 * below the crankcase, crankcase air at T_cc flows back.  The gas carries its enthalpy and
 * burned fraction; fuel does not leave with it (the fuel vapour is not part of the gas, cyl.h).
 * A single effective orifice for the ring pack is the first model of Namazian & Heywood (SAE
 * 820088, 1982); typical blow-by is 0.5-1 % of the charge (Heywood 1988, sec. 8.6).
 * States of each cylinder (quadratures, for the balances): m_lost, the net mass to the
 * crankcase (kg), and H_lost, the sensible enthalpy it carried (J).
 * Invariant: the chamber loses exactly what the quadratures count. */
#include "tdsim/effect.h"
#include "tdsim/flow.h"
#include "tdsim/units.h"

#include <stddef.h>

typedef struct blowby_params {
    double area[TD_MAX_CYL]; /* m^2, effective (Cd A) */
    double T_cc;             /* K */
} blowby_params;

static const param_desc blowby_desc[] = {
    {.key = "area_mm2", .type = PARAM_REAL_CYL, .unit = "mm^2", .scale = 1e-6, .def = 0.5,
     .min = 0, .max = 100, .offset = offsetof(blowby_params, area),
     .doc = "effective flow area of the ring pack (0.5 mm^2: ~1 % of the charge at 1500 rpm)"},
    {.key = "crankcase_temperature_K", .type = PARAM_REAL, .unit = "K", .scale = 1, .def = 350,
     .min = 250, .max = 500, .offset = offsetof(blowby_params, T_cc),
     .doc = "temperature of the crankcase air that flows back in the intake stroke"},
};

static const param_section blowby_section = {
    .name = "blowby", .doc = "blow-by past the rings (effects.blowby = on)",
    .params = blowby_desc, .n = sizeof blowby_desc / sizeof blowby_desc[0],
};

enum { BB_M = 0, BB_H, BB_N };
enum { D_P, D_T, D_R, D_GAMMA, D_H, D_N };

static const effect_state blowby_states[BB_N] = {
    {.name = "m_lost", .kind = EFFECT_STATE_QUADRATURE, .scale = 1e-4},
    {.name = "H_lost", .kind = EFFECT_STATE_QUADRATURE, .scale = 100},
};

static td_status blowby_setup(effect_run *r, const effect_env *env, td_error *err)
{
    (void)err;
    const blowby_params *p = r->par;
    thermo_props pr;
    thermo_props_eval(env->db, 0, p->T_cc, &pr);
    r->data[D_P] = env->cyl[0].p_cc;
    r->data[D_T] = p->T_cc;
    r->data[D_R] = pr.R;
    r->data[D_GAMMA] = pr.gamma;
    r->data[D_H] = pr.h;
    return TD_OK;
}

static void blowby_flows(const effect_run *r, effect_cyl *e)
{
    const blowby_params *p = r->par;
    const double A = p->area[e->k];
    if (!(A > 0))
        return;
    const vol_gas *gm = &e->v->gm;
    const double *d = r->data;
    const vol_gas cc = {.p = d[D_P], .T = d[D_T], .F = 0, .pr = {.R = d[D_R], .gamma = d[D_GAMMA],
                                                                  .h = d[D_H]}};
    const double mdot = flow_orifice(A, gm->p, gm->T, gm->pr.R, gm->pr.gamma, cc.p, cc.T, cc.pr.R,
                                     cc.pr.gamma, e->c->pi_lin);
    vol_connect(&e->v->fm, gm, NULL, &cc, mdot);
    e->ds[BB_M] = mdot;
    e->ds[BB_H] = mdot * (mdot >= 0 ? gm->pr.h : cc.pr.h);
}

static const effect_fit blowby_fit[] = {
    {.key = "area_mm2", .off = 0, .lower = 0, .upper = 5},
};

static const effect_sig blowby_sig[] = {
    {"p_bar", "expansion", EFFECT_LOWERS,
     "motored or fired: the mass lost by then lowers the expansion more than the compression at "
     "the same volume; grows with pressure"},
    {"p_bar", "compression", EFFECT_LOWERS, "less than the expansion, growing towards TDC"},
    {"imep_bar", "points", EFFECT_LOWERS, "more at high load (higher pressures)"},
    {"pmax_bar", "points", EFFECT_LOWERS, "a few tenths of a bar per 0.5 mm^2"},
    {"air_flow_kg_s", "points", EFFECT_RAISES, "slightly: the cylinder refills what it lost"},
};

const effect_desc fx_blowby = {
    EFFECT_SWITCH(fx_blowby, "blowby", "blow-by past the rings to the crankcase"),
    .physics = "leakage past the rings from the chamber to the crankcase (compressible orifice, "
               "the mass is lost)",
    .source = "Namazian & Heywood, SAE 820088 (1982); Heywood 1988, sec. 8.6 and App. C",
    .kind = EFFECT_MODEL,
    .section = &blowby_section,
    .params_size = sizeof(blowby_params),
    .fit = blowby_fit,
    .nfit = sizeof blowby_fit / sizeof blowby_fit[0],
    .sig = blowby_sig,
    .nsig = sizeof blowby_sig / sizeof blowby_sig[0],
    .cyl_states = blowby_states,
    .ncyl_states = BB_N,
    .setup = blowby_setup,
    .flows = blowby_flows,
};
