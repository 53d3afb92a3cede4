/* intake_heating: the charge heated in the intake port, between the manifold and the valve.
 *
 * The port's hot wall raises the temperature of the gas that flows into the cylinder by dT (a
 * temperature rise, the simplest of the forms Heywood 1988, sec. 6.2.1 gives: 10-30 K at full
 * load, more at part load):  the gas arrives at the intake valve at (p_im, T_im + dT), so the
 * valve's orifice flow and the enthalpy it brings are those of the heated gas; the manifold
 * gives its own enthalpy h(T_im) and the port's wall the rest,
 *     Q_port = mdot_in (h(T_im + dT) - h(T_im))                [W, forward flow only]
 * (gas flowing back from the cylinder leaves with the cylinder's state).  For a fixed plenum
 * this is the plenum at T_im + dT.  Heating the charge lowers its density: less air is trapped
 * at the same manifold pressure and the cycle runs hotter.
 * States of each cylinder (quadratures): m_heated, the mass heated (kg), and Q_port, the heat
 * the port's wall gave it (J).
 * Invariant: the cylinder receives the manifold's enthalpy plus exactly Q_port. */
#include "tdsim/effect.h"

#include <stddef.h>

typedef struct intake_heating_params {
    double dT; /* K */
} intake_heating_params;

static const param_desc ih_desc[] = {
    {.key = "temperature_rise_K", .type = PARAM_REAL, .unit = "K", .scale = 1, .def = 10,
     .min = 0, .max = 150, .offset = offsetof(intake_heating_params, dT),
     .doc = "rise of the charge's temperature in the intake port (10-30 K at full load)"},
};

static const param_section ih_section = {
    .name = "intake_heating", .doc = "charge heating in the intake port (effects.intake_heating = on)",
    .params = ih_desc, .n = sizeof ih_desc / sizeof ih_desc[0],
};

enum { IH_M = 0, IH_Q, IH_N };

static const effect_state ih_states[IH_N] = {
    {.name = "m_heated", .kind = EFFECT_STATE_QUADRATURE, .scale = 1e-3},
    {.name = "Q_port", .kind = EFFECT_STATE_QUADRATURE, .scale = 100},
};

static const vol_gas *ih_port(const effect_run *r, const effect_cyl *e, vol_gas *buf)
{
    const intake_heating_params *p = r->par;
    if (!(p->dT != 0))
        return e->gi;
    *buf = *e->gi;
    buf->T = e->gi->T + p->dT;
    thermo_props_eval(e->db, buf->F, buf->T, &buf->pr);
    buf->rho = buf->p / (buf->pr.R * buf->T);
    return buf;
}

static void ih_flows(const effect_run *r, effect_cyl *e)
{
    (void)r;
    const cyl_stage *v = e->v;
    if (!(v->m_iv > 0))
        return;
    e->ds[IH_M] = v->m_iv;
    e->ds[IH_Q] = v->h_iv - v->m_iv * e->gi->pr.h;
}

static const effect_fit ih_fit[] = {
    {.key = "temperature_rise_K", .off = 0, .lower = 0, .upper = 40},
};

static const effect_sig ih_sig[] = {
    {"air_flow_kg_s", "points", EFFECT_LOWERS, "about dT / T_im of the flow (3 % per 10 K)"},
    {"T_em_K", "points", EFFECT_RAISES, "the hotter, leaner-in-mass charge burns hotter"},
    {"bsfc_g_kWh", "points", EFFECT_RAISES, "slightly, with the hotter compression"},
    {"p_bar", "combustion", EFFECT_MOVES, "compression nearly unchanged (same manifold pressure)"},
};

const effect_desc fx_intake_heating = {
    EFFECT_SWITCH(fx_intake_heating, "intake_heating", "charge heating in the intake port"),
    .physics = "charge heating in the intake port before the cylinder (a temperature rise of the "
               "gas entering)",
    .source = "Heywood 1988, sec. 6.2.1 (volumetric efficiency: charge heating)",
    .kind = EFFECT_MODEL,
    .section = &ih_section,
    .params_size = sizeof(intake_heating_params),
    .fit = ih_fit,
    .nfit = sizeof ih_fit / sizeof ih_fit[0],
    .sig = ih_sig,
    .nsig = sizeof ih_sig / sizeof ih_sig[0],
    .cyl_states = ih_states,
    .ncyl_states = IH_N,
    .port = ih_port,
    .flows = ih_flows,
};
