/* fumigated_fuel: a secondary fuel premixed into the intake air (dual-fuel engines: natural gas,
 * DME, hydrogen), ignited by the diesel pilot and burning as a premixed charge.
 *
 * The fuel.  CxHyOz with its lower heating value at constant pressure as a gas at 298.15 K, by
 * name from a fuel table (name, table_file: thermo.h's rows, data/fuels/fuels.csv: methane,
 * hydrogen, dme, ...) and/or by the keys carbon, hydrogen, oxygen, lhv_MJ_kg (auto: the named
 * row's; without a name methane, CH4 at 50.0 MJ/kg, and a composition set without a name needs
 * its lhv_MJ_kg).  A row's heating value is its liquid's when it has one: the vapour's is that
 * plus the row's evaporation enthalpy (exact for a vapour at 298.15 K, the gases' and DME's; for
 * a liquid boiling above it, the vapour's heating to evaporation_T_K too: 0.3 % for n-heptane),
 * and the charge cooling of a liquid evaporating in the port is not modelled.
 * Supply.  The fuel is metered at mdot_sf (engine total, mass_flow_kg_h) into the charge air; each cylinder takes mdot_sf / n_cyl, admitted with
 * the air while its intake valve is open, in proportion to the valve's flow area:
 *     mdot_in(theta) = (mdot_sf / n_cyl) 4 pi A_iv(theta) / int A_iv dtheta        [kg/s]
 * so that a cycle admits exactly (mdot_sf / n_cyl) x the cycle time, at the manifold's
 * temperature.  In the chambers it is part of the gas (it takes its mass's share of the volume)
 * and moves with it: through the throat (IDI) and out of the valves in proportion to the mass
 * that flows; what leaves unburned is counted (m_out).
 * Burning.  From the diesel pilot's ignition (the flame weight of the cycle's combustion, cyl.h:
 * 0 until 1 % of the diesel has burned, 1 from there) a crank angle tau runs, and each chamber's
 * secondary fuel m burns at the hazard rate of a Wiebe function (Wiebe 1970; Heywood 1988, eq.
 * 9.23):
 *     x_b(tau) = 1 - exp(-a (tau / dtheta)^(m+1)),
 *     R = m a (m + 1) / dtheta (tau / dtheta)^m omega                           [kg/s]
 * so that in a closed chamber m(tau) = m(0) (1 - x_b(tau)) exactly; the charge's air limits it
 * (no more than the air left can burn).  Past the duration (x_b = 1 - exp(-a)) the rate stays
 * that at its end, and it stops with the flame (the exhaust valve's opening): a premixed charge
 * does not burn in the gas exchange.  The hazard rate at the end of the duration,
 * a (m + 1) / dtheta, must stay under about 2.5 per fixed step (1/2 deg open, 1/4 deg closed):
 * the bounds of a, m and dtheta keep it there.  Burning turns the fuel and its stoichiometric air
 * (AFR_sf = (x + y/4 - z/2) M_O2 / (Y_O2,air M_f) kg per kg) into burned gas and releases its
 * heating value at constant volume, LHV_v = LHV_p + (y/4 + z/2 - 1) R_u T0 / M_f (the mole
 * change of a gaseous fuel's reaction; methane 0, hydrogen -0.5; thermo.h gives the liquid
 * diesel's).  A gas brings no evaporation; the bookkeeping of the diesel (the audit's
 * evaporation at preparation, LHV_v on burning) is untouched.
 * Four species.  The engine's gas stays fresh air plus the diesel's stoichiometric products
 * (thermo.h: one burned-gas fraction F).  The secondary fuel's products are booked as burned gas
 * of that composition, with their exact mass and the exact oxygen they consume; their species
 * differ: methane's stoichiometric products have a gas constant 3.8 % above dodecane's (M = 27.6
 * against 28.7 g/mol) and more water, so the burned gas's R and c_p are low by that times the
 * secondary fuel's share of the burned gas (about 1 % at a 30 % energy share).  The unburned
 * fuel is counted as air in the gas's properties: it takes its mass's share of the volume, not
 * its moles' (methane's volume per kilogram is 1.81 times air's: the air it displaces is under-
 * estimated by that factor), and the diesel's oxygen partial pressure does not see it (high by
 * its share, 2-4 %); the trapped air that the reports give excludes it (non_air).
 * A governed engine at light load with much gas cuts its diesel towards nothing: without a pilot
 * nothing ignites (dual-fuel engines keep a minimum pilot), and the steady-state search may then
 * find no periodic state (the nominal case at 10 % load with 5 kg/h does not converge; 1 kg/h
 * does).
 * States of each cylinder: m_mc, m_pc (unburned secondary fuel in the main chamber and the
 * prechamber, kg), tau (rad since ignition, reset at each injection decision), dynamic; the
 * quadratures m_in, H_in (admitted, kg and its enthalpy J), burned (kg), Q (heat released, J),
 * m_out (left unburned through the valves, kg).
 * Invariant: admitted = burned + left + what the chambers hold. */
#include "tdsim/effect.h"
#include "tdsim/thermo.h"
#include "tdsim/units.h"
#include "tdsim/valve.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#define AREA_POINTS 2000 /* the quadrature of the intake valve's area */
#define METHANE_LHV 50.0e6 /* J/kg, gas at 298.15 K (NIST: 802.3 kJ/mol) */

typedef struct fumigated_params {
    double mdot;      /* kg/s, engine total */
    char name[PARAM_STR_MAX];       /* a row of table_file, or "" */
    char table_file[PARAM_STR_MAX]; /* a fuel table (thermo.h), or "" */
    double nC, nH, nO; /* atoms per molecule, or NaN (auto) */
    double lhv;       /* J/kg, at constant pressure, the gas at 298.15 K, or NaN (auto) */
    double a, m;      /* Wiebe efficiency and form factors */
    double dur;       /* rad */
} fumigated_params;

static const param_desc ff_desc[] = {
    {.key = "mass_flow_kg_h", .type = PARAM_REAL, .unit = "kg/h", .scale = 1 / 3600.0, .def = 5,
     .min = 0, .max = 1000, .offset = offsetof(fumigated_params, mdot),
     .doc = "the secondary fuel's mass flow into the charge air, the engine's total"},
    {.key = "name", .type = PARAM_STRING, .unit = "-", .def_str = "",
     .offset = offsetof(fumigated_params, name),
     .doc = "the fuel by name from table_file (data/fuels/fuels.csv: methane, hydrogen, dme, ...); "
            "none: methane, or the keys"},
    {.key = "table_file", .type = PARAM_PATH, .unit = "-", .def_str = "",
     .offset = offsetof(fumigated_params, table_file),
     .doc = "fuel table CSV (thermo.h's columns), for name"},
    {.key = "carbon", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = NAN, .min = 0,
     .max = 30, .flags = PARAM_AUTO, .offset = offsetof(fumigated_params, nC),
     .doc = "x of CxHyOz (auto: the named fuel's, else methane's 1)"},
    {.key = "hydrogen", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = NAN, .min = 0,
     .max = 70, .flags = PARAM_AUTO, .offset = offsetof(fumigated_params, nH),
     .doc = "y of CxHyOz (auto: the named fuel's, else 4)"},
    {.key = "oxygen", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = NAN, .min = 0,
     .max = 10, .flags = PARAM_AUTO, .offset = offsetof(fumigated_params, nO),
     .doc = "z of CxHyOz (auto: the named fuel's, else 0)"},
    {.key = "lhv_MJ_kg", .type = PARAM_REAL, .unit = "MJ/kg", .scale = 1e6, .def = NAN, .min = 0,
     .max = 200, .flags = PARAM_MIN_EXCL | PARAM_AUTO, .offset = offsetof(fumigated_params, lhv),
     .doc = "lower heating value of the gas at 298.15 K (auto: the named row's LHV plus its "
            "evaporation; else methane's 50.0; hydrogen 120.0)"},
    {.key = "wiebe_a", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 6.908, .min = 0.1,
     .max = 10, .offset = offsetof(fumigated_params, a),
     .doc = "Wiebe efficiency factor (6.908: 99.9 % burned at the end of the duration)"},
    {.key = "wiebe_m", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 2, .min = 0, .max = 4,
     .offset = offsetof(fumigated_params, m),
     .doc = "Wiebe form factor (2: a premixed flame's slow start)"},
    {.key = "duration_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 40,
     .min = 10, .max = 180, .offset = offsetof(fumigated_params, dur),
     .doc = "the premixed charge's burn duration from the pilot's ignition"},
};

static const param_section ff_section = {
    .name = "fumigated_fuel",
    .doc = "a secondary fuel premixed into the intake air (effects.fumigated_fuel = on)",
    .params = ff_desc, .n = sizeof ff_desc / sizeof ff_desc[0],
};

enum { FF_MC = 0, FF_PC, FF_TAU, FF_MIN, FF_HIN, FF_BURN, FF_Q, FF_OUT, FF_N };
enum { D_AREA, D_AFR, D_LHV, D_N };

static const effect_state ff_states[FF_N] = {
    {.name = "m_mc", .kind = EFFECT_STATE_DYNAMIC, .scale = 1e-5, .nonneg = 1},
    {.name = "m_pc", .kind = EFFECT_STATE_DYNAMIC, .scale = 1e-5, .nonneg = 1},
    {.name = "tau", .kind = EFFECT_STATE_DYNAMIC, .scale = 1, .nonneg = 1},
    {.name = "m_in", .kind = EFFECT_STATE_QUADRATURE, .scale = 1e-5},
    {.name = "H_in", .kind = EFFECT_STATE_QUADRATURE, .scale = 10},
    {.name = "burned", .kind = EFFECT_STATE_QUADRATURE, .scale = 1e-5},
    {.name = "Q", .kind = EFFECT_STATE_QUADRATURE, .scale = 1e3},
    {.name = "m_out", .kind = EFFECT_STATE_QUADRATURE, .scale = 1e-5},
};

/* The fuel of the section: the named row (its vapour's heating value) or methane, the keys that
 * are set over it, checked. */
static td_status ff_fuel(const fumigated_params *p, thermo_fuel *f, td_error *err)
{
    if (p->name[0]) {
        if (!p->table_file[0])
            return td_fail(err, TD_ERR_INPUT, "fumigated_fuel.name: a fuel by name needs "
                                              "fumigated_fuel.table_file (the shipped table is "
                                              "data/fuels/fuels.csv)");
        td_status st = thermo_fuel_find(p->table_file, p->name, f, err);
        if (st) {
            td_error_prefix(err, "fumigated_fuel.name: ");
            return st;
        }
        f->lhv += f->h_evap;
    } else {
        if ((!isnan(p->nC) || !isnan(p->nH) || !isnan(p->nO)) && isnan(p->lhv))
            return td_fail(err, TD_ERR_INPUT, "fumigated_fuel.lhv_MJ_kg: a composition set "
                                              "without a name needs its heating value");
        *f = (thermo_fuel){.nC = 1, .nH = 4, .nO = 0, .lhv = METHANE_LHV, .density = 0.678,
                           .h_evap = 0, .T_evap = THERMO_T_REF};
        snprintf(f->name, sizeof f->name, "methane");
    }
    if (!isnan(p->nC))
        f->nC = p->nC;
    if (!isnan(p->nH))
        f->nH = p->nH;
    if (!isnan(p->nO))
        f->nO = p->nO;
    if (!isnan(p->lhv))
        f->lhv = p->lhv;
    td_status st = thermo_fuel_check(f, err);
    if (st)
        td_error_prefix(err, "fumigated_fuel: ");
    return st;
}

static td_status ff_setup(effect_run *r, const effect_env *env, td_error *err)
{
    const fumigated_params *p = r->par;
    thermo_fuel f;
    td_status st = ff_fuel(p, &f, err);
    if (st)
        return st;
    const double o2 = thermo_fuel_o2_demand(&f); /* mol O2 per mol fuel */
    const double Mf = thermo_fuel_molar_mass(&f);
    const thermo_db *db = env->db;
    r->data[D_AFR] = o2 * db->sp[THERMO_O2].M / (db->Y_air[THERMO_O2] * Mf);
    r->data[D_LHV] = f.lhv + (f.nH / 4 + f.nO / 2 - 1) * THERMO_R_U * THERMO_T_REF / Mf;
    /* int A_iv dtheta over the intake event (the midpoint rule on a fine grid) */
    const valve *iv = &env->cyl[0].iv;
    double area = 0;
    for (int i = 0; i < AREA_POINTS; i++)
        area += valve_area(iv, iv->open + (i + 0.5) * iv->dur / AREA_POINTS);
    r->data[D_AREA] = area * iv->dur / AREA_POINTS;
    if (!(r->data[D_AREA] > 0))
        return td_fail(err, TD_ERR_INPUT, "fumigated_fuel: the intake valve never opens");
    return TD_OK;
}

static void ff_cycle_start(const effect_run *r, effect_event *e)
{
    (void)r;
    e->s[FF_TAU] = 0;
}

/* Admission with the air, transport with the gas (throat, valves). */
static void ff_transport(const effect_run *r, effect_cyl *e)
{
    const fumigated_params *p = r->par;
    const cyl_stage *v = e->v;
    const double *s = e->s;
    double *ds = e->ds;
    const double a_iv = valve_area(&e->c->iv, e->theta);
    if (a_iv > 0 && p->mdot > 0) {
        const double in = p->mdot / r->n_cyl * TD_4PI * a_iv / r->data[D_AREA];
        e->v->fm.mdot += in;
        e->v->fm.hdot += in * e->gi->pr.h;
        ds[FF_MC] += in;
        ds[FF_MIN] = in;
        ds[FF_HIN] = in * e->gi->pr.h;
    }
    double out = 0; /* gas leaving the main chamber through the valves */
    if (v->m_ev > 0)
        out += v->m_ev;
    if (v->m_iv < 0)
        out -= v->m_iv;
    if (out > 0) {
        const double f = out / v->gm.m * s[FF_MC];
        ds[FF_MC] -= f;
        ds[FF_OUT] = f;
    }
    if (e->c->idi) {
        const double f = v->m_th >= 0 ? v->m_th / v->gm.m * s[FF_MC] : v->m_th / v->gp.m * s[FF_PC];
        ds[FF_MC] -= f;
        ds[FF_PC] += f;
    }
}

/* The burning of one chamber's secondary fuel mf at the Wiebe hazard h (1/s), limited by its air. */
static double ff_burn(const effect_run *r, double mf, double h, const vol_gas *g, vol_flux *f)
{
    const double afr = r->data[D_AFR];
    if (!(mf > 0))
        return 0;
    double R = mf * h;
    const double air = (1 - g->F) * g->m - mf; /* the unburned gas that is air */
    if (air < afr * mf) /* rich: what the air can burn */
        R *= air > 0 ? air / (afr * mf) : 0;
    f->mbdot += (1 + afr) * R;
    f->qdot += r->data[D_LHV] * R;
    return R;
}

static void ff_combustion(const effect_run *r, effect_cyl *e)
{
    const fumigated_params *p = r->par;
    ff_transport(r, e);
    const double *s = e->s;
    double *ds = e->ds;
    /* the pilot's flame of this cycle: the weight counts the injection event's fuel, and before
     * this cycle's injection decision the event is still the last cycle's */
    const inj_event *inj = e->in->inj;
    const double flame = cyl_event_this_cycle(e->theta, e->phi, inj) ? e->v->flame : 0;
    ds[FF_TAU] = flame * e->omega;
    double x = s[FF_TAU] / p->dur;
    if (!(x > 0) || !(flame > 0))
        return;
    if (x > 1) /* burned but for exp(-a); the rate stays that at the end of the duration */
        x = 1;
    const double h = p->a * (p->m + 1) / p->dur * pow(x, p->m) * e->omega * flame;
    double R = ff_burn(r, s[FF_MC], h, &e->v->gm, &e->v->fm);
    ds[FF_MC] -= R;
    if (e->c->idi) {
        const double Rp = ff_burn(r, s[FF_PC], h, &e->v->gp, &e->v->fp);
        ds[FF_PC] -= Rp;
        R += Rp;
    }
    ds[FF_BURN] = R;
    ds[FF_Q] = r->data[D_LHV] * R;
}

static double ff_non_air(const effect_run *r, const double *s)
{
    (void)r;
    return s[FF_MC] + s[FF_PC];
}

static const effect_fit ff_fit[] = {
    {.key = "mass_flow_kg_h", .off = 0, .lower = 0, .upper = 30},
};

static const effect_sig ff_sig[] = {
    {"imep_bar", "points", EFFECT_RAISES, "at the same diesel mass: the second fuel's heat"},
    {"trapped_air_mg_cylK", "points", EFFECT_LOWERS, "the fuel takes part of the charge"},
    {"p_bar", "combustion", EFFECT_RAISES, "after the pilot's ignition, over the burn duration"},
    {"p_bar", "expansion", EFFECT_RAISES, "the premixed charge's late burning"},
    {"T_exh_K", "points", EFFECT_RAISES, "more heat for less air"},
    {"bsfc_g_kWh", "points", EFFECT_LOWERS, "of the diesel alone (the second fuel is not in it)"},
};

const effect_desc fx_fumigated_fuel = {
    EFFECT_SWITCH(fx_fumigated_fuel, "fumigated_fuel", "a secondary fuel premixed into the air"),
    .physics = "a secondary fuel premixed into the intake air (natural gas, DME, hydrogen) by mass "
               "flow, LHV and composition, burning premixed at a Wiebe rate after the pilot's "
               "ignition",
    .source = "Wiebe 1970; Heywood 1988, eq. 9.23; Karim, Dual-Fuel Diesel Engines, 2015, ch. 4",
    .kind = EFFECT_MODEL,
    .section = &ff_section,
    .params_size = sizeof(fumigated_params),
    .fit = ff_fit,
    .nfit = sizeof ff_fit / sizeof ff_fit[0],
    .sig = ff_sig,
    .nsig = sizeof ff_sig / sizeof ff_sig[0],
    .cyl_states = ff_states,
    .ncyl_states = FF_N,
    .setup = ff_setup,
    .cycle_start = ff_cycle_start,
    .combustion = ff_combustion,
    .non_air = ff_non_air,
};
