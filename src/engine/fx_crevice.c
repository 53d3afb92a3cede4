/* crevice: a crevice volume at wall temperature (the top land and ring grooves) that stores gas
 * as the pressure rises and returns it as it falls.
 *
 * The crevice gas is at the main chamber's wall temperature T_w, its pressure
 * p_cr = m_cr R(F_cr) T_w / V_cr (Gatowski et al., SAE 841359, 1984: the crevice gas at the wall
 * temperature and the chamber's pressure; Namazian & Heywood, SAE 820088, 1982).  It follows the
 * chamber's pressure with a first-order lag of theta_lag crank degrees (the top land fills
 * through a gap of tenths of a millimetre in well under a millisecond; a lag in crank angle keeps
 * the fixed-step integration stable at any speed: theta_lag >= 2 steps):
 *     mdot_cr = (m_eq - m_cr) omega / theta_lag,   m_eq = p_mc V_cr / (R(F_cr) T_w)   [kg/s in]
 * so that near the pressure peak the crevice holds p V_cr / (R T_w), the pV = mRT answer (the
 * lag leaves theta_lag^2 m_eq''/m_eq there: 0.3 % for 1 deg at a compression ratio of 17.7).  Gas
 * flowing in carries the chamber's enthalpy and burned fraction and is cooled to T_w at the wall;
 * gas flowing out carries the crevice's (h(T_w, F_cr)).  The fuel stays in the chamber.
 * States of each cylinder: m (crevice gas, kg) and mb (its burned gas, kg), dynamic; quadratures
 * H_in, the net enthalpy the chamber gave the crevice (J), and Q_wall, the heat the crevice gas
 * gave its wall (J): with U_cr = m u_s(T_w, F_cr), dU_cr/dt = H_in' - Q_wall'.
 * Invariant: chamber plus crevice gas mass is constant while the valves are closed. */
#include "tdsim/effect.h"
#include "tdsim/units.h"

#include <stddef.h>

typedef struct crevice_params {
    double V;   /* m^3 */
    double lag; /* rad */
} crevice_params;

static const param_desc crevice_desc[] = {
    {.key = "volume_cm3", .type = PARAM_REAL, .unit = "cm^3", .scale = 1e-6, .def = 2.5,
     .min = 0, .max = 100, .offset = offsetof(crevice_params, V),
     .doc = "crevice volume (2.5 cm^3: 1.5 % of the MWM's 166 cm^3 clearance, 1-3 % typical)"},
    {.key = "lag_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 1, .min = 0.5,
     .max = 20, .offset = offsetof(crevice_params, lag),
     .doc = "lag of the crevice pressure behind the chamber's (1 deg: 0.11 ms at 1500 rpm)"},
};

static const param_section crevice_section = {
    .name = "crevice", .doc = "crevice volume at wall temperature (effects.crevice = on)",
    .params = crevice_desc, .n = sizeof crevice_desc / sizeof crevice_desc[0],
};

enum { CR_M = 0, CR_MB, CR_H, CR_Q, CR_N };

static const effect_state crevice_states[CR_N] = {
    {.name = "m", .kind = EFFECT_STATE_DYNAMIC, .scale = 1e-4, .nonneg = 1},
    {.name = "mb", .kind = EFFECT_STATE_DYNAMIC, .scale = 1e-4, .nonneg = 1},
    {.name = "H_in", .kind = EFFECT_STATE_QUADRATURE, .scale = 100},
    {.name = "Q_wall", .kind = EFFECT_STATE_QUADRATURE, .scale = 100},
};

/* Burned fraction of the crevice gas (that of the chamber while it is empty). */
static double crevice_F(const double *s, double F_chamber)
{
    if (!(s[CR_M] > 1e-12))
        return F_chamber;
    const double F = s[CR_MB] / s[CR_M];
    return F < 0 ? 0 : F > 1 ? 1 : F;
}

static void crevice_initial(const effect_run *r, effect_event *e)
{
    const crevice_params *p = r->par;
    const double *y = e->y;
    const double F = y[CYL_MB_MC] / y[CYL_M_MC];
    const double V = cyl_volume_mc(e->c, e->theta);
    const double pmc = y[CYL_M_MC] * thermo_R(e->db, F) * y[CYL_T_MC] / V;
    e->s[CR_M] = pmc * p->V / (thermo_R(e->db, F) * e->Tw);
    e->s[CR_MB] = F * e->s[CR_M];
}

static void crevice_flows(const effect_run *r, effect_cyl *e)
{
    const crevice_params *p = r->par;
    const vol_gas *gm = &e->v->gm;
    const double Tw = e->in->Tw_mc;
    const double F_cr = crevice_F(e->s, gm->F);
    thermo_props pw;
    thermo_props_eval(e->db, F_cr, Tw, &pw);
    const double m_eq = gm->p * p->V / (pw.R * Tw);
    const double mdot = (m_eq - e->s[CR_M]) * e->omega / p->lag;
    const double h = mdot >= 0 ? gm->pr.h : pw.h;
    const double F = mdot >= 0 ? gm->F : F_cr;
    vol_flux *f = &e->v->fm;
    f->mdot -= mdot;
    f->hdot -= mdot * h;
    f->mbdot -= mdot * F;
    e->ds[CR_M] = mdot;
    e->ds[CR_MB] = mdot * F;
    e->ds[CR_H] = mdot * h;
    /* the crevice's energy at T_w: U = m u_s(T_w, F_cr), linear in m and mb */
    const double u_air = pw.u_s - F_cr * pw.du_dF;
    const double dU = e->ds[CR_M] * u_air + e->ds[CR_MB] * pw.du_dF;
    e->ds[CR_Q] = e->ds[CR_H] - dU;
}

static const effect_fit crevice_fit[] = {
    {.key = "volume_cm3", .off = 0, .lower = 0, .upper = 15},
};

static const effect_sig crevice_sig[] = {
    {"p_bar", "compression", EFFECT_LOWERS,
     "towards TDC: the crevice fills as the pressure rises; grows with pressure"},
    {"p_bar", "expansion", EFFECT_LOWERS,
     "most just after TDC, then less as the gas comes back (cooled); blow-by's deficit keeps "
     "growing"},
    {"pmax_bar", "points", EFFECT_LOWERS, "about 1 % per 1 % of the clearance volume"},
    {"n_compression", "points", EFFECT_LOWERS, "the apparent polytropic index of a motored trace"},
};

const effect_desc fx_crevice = {
    EFFECT_SWITCH(fx_crevice, "crevice", "a crevice volume at wall temperature"),
    .physics = "a crevice volume at wall temperature that stores gas as the pressure rises and "
               "returns it",
    .source = "Gatowski et al., SAE 841359 (1984); Namazian & Heywood, SAE 820088 (1982)",
    .kind = EFFECT_MODEL,
    .section = &crevice_section,
    .params_size = sizeof(crevice_params),
    .fit = crevice_fit,
    .nfit = sizeof crevice_fit / sizeof crevice_fit[0],
    .sig = crevice_sig,
    .nsig = sizeof crevice_sig / sizeof crevice_sig[0],
    .cyl_states = crevice_states,
    .ncyl_states = CR_N,
    .initial = crevice_initial,
    .flows = crevice_flows,
};
