/* airpath_: the air path's parameters, set-up and right-hand side (equations in
 * include/tdsim/airpath.h).  Default sizes are assumptions for a 16.6 L engine, stated with each
 * key. */
#include "tdsim/airpath.h"
#include "tdsim/flow.h"
#include "tdsim/tcmap.h"
#include "tdsim/units.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const param_desc amb_desc[] = {
    {.key = "p_bar", .type = PARAM_REAL, .unit = "bar", .scale = TD_BAR, .def = 1.013, .min = 0.1,
     .max = 5, .offset = offsetof(ambient_params, p), .doc = "ambient pressure"},
    {.key = "T_K", .type = PARAM_REAL, .unit = "K", .scale = 1, .def = 298, .min = 200, .max = 400,
     .offset = offsetof(ambient_params, T), .doc = "ambient temperature"},
    {.key = "back_pressure_bar", .type = PARAM_REAL, .unit = "bar", .scale = TD_BAR, .def = 1.04,
     .min = 0.1, .max = 5, .offset = offsetof(ambient_params, p_back),
     .doc = "pressure after the turbine (exhaust pipe and silencer; assumed)"},
};

const param_section ambient_param_section = {
    .name = "ambient", .doc = "ambient and exhaust back-pressure boundaries",
    .params = amb_desc, .n = sizeof amb_desc / sizeof amb_desc[0],
};

static const param_desc intake_desc[] = {
    {.key = "compressor_inlet_volume_L", .type = PARAM_REAL, .unit = "L", .scale = TD_L, .def = 6,
     .min = 0, .max = 1e4, .flags = PARAM_MIN_EXCL, .offset = offsetof(intake_params, V_ci),
     .doc = "filter housing and duct to the compressor (assumed)"},
    {.key = "compressor_outlet_volume_L", .type = PARAM_REAL, .unit = "L", .scale = TD_L, .def = 8,
     .min = 0, .max = 1e4, .flags = PARAM_MIN_EXCL, .offset = offsetof(intake_params, V_co),
     .doc = "compressor outlet duct and aftercooler inlet tank (assumed)"},
    {.key = "manifold_volume_L", .type = PARAM_REAL, .unit = "L", .scale = TD_L, .def = 20, .min = 0,
     .max = 1e4, .flags = PARAM_MIN_EXCL, .offset = offsetof(intake_params, V_im),
     .doc = "aftercooler outlet tank and intake manifold (assumed, ~1.2 x displacement)"},
    {.key = "filter_dp_kPa", .type = PARAM_REAL, .unit = "kPa", .scale = 1e3, .def = 2.5, .min = 0,
     .max = 100, .flags = PARAM_MIN_EXCL, .offset = offsetof(intake_params, filter_dp),
     .doc = "air filter pressure drop at ref_flow_kg_s (assumed)"},
    {.key = "aftercooler_dp_kPa", .type = PARAM_REAL, .unit = "kPa", .scale = 1e3, .def = 4, .min = 0,
     .max = 100, .flags = PARAM_MIN_EXCL, .offset = offsetof(intake_params, ac_dp),
     .doc = "aftercooler pressure drop at ref_flow_kg_s (assumed)"},
    {.key = "ref_flow_kg_s", .type = PARAM_REAL, .unit = "kg/s", .scale = 1, .def = 0.45, .min = 0,
     .max = 100, .flags = PARAM_MIN_EXCL, .offset = offsetof(intake_params, ref_flow),
     .doc = "air flow at which the pressure drops are given (rated point)"},
    {.key = "dp_lin_Pa", .type = PARAM_REAL, .unit = "Pa", .scale = 1, .def = 20, .min = 0,
     .max = 1e4, .flags = PARAM_MIN_EXCL, .offset = offsetof(intake_params, dp_lin),
     .doc = "pressure drop below which a quadratic restriction is regularised"},
};

const param_section intake_param_section = {
    .name = "intake", .doc = "intake side volumes and restrictions (filter, aftercooler)",
    .params = intake_desc, .n = sizeof intake_desc / sizeof intake_desc[0],
};

static td_status exhaust_validate(const void *sec, const param_check *chk)
{
    const exhaust_params *p = sec;
    for (int i = 0; i < p->split.n; i++)
        for (int j = 0; j < i; j++)
            if (p->split.v[i] == p->split.v[j])
                return param_fail(chk, "exhaust", "twin_first_entry",
                                  "cylinder %d is listed twice", p->split.v[i]);
    return TD_OK;
}

static const param_desc exhaust_desc[] = {
    {.key = "layout", .type = PARAM_ENUM, .unit = "-", .def = EXH_SINGLE, .choices = "single|twin",
     .offset = offsetof(exhaust_params, layout),
     .doc = "single manifold, or twin entry (two halves, see twin_first_entry)"},
    {.key = "volume_L", .type = PARAM_REAL, .unit = "L", .scale = TD_L, .def = 18, .min = 0,
     .max = 1e4, .flags = PARAM_MIN_EXCL, .offset = offsetof(exhaust_params, V),
     .doc = "whole exhaust manifold volume up to the turbine (twin: split in equal halves; assumed)"},
    {.key = "heat_transfer_W_m2K", .type = PARAM_REAL, .unit = "W/(m^2 K)", .scale = 1, .def = 60,
     .min = 0, .max = 1e4, .flags = PARAM_FIT, .offset = offsetof(exhaust_params, h),
     .doc = "gas-to-wall heat transfer coefficient of the manifold (water-cooled; assumed)"},
    {.key = "area_factor", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 10, .min = 4.8,
     .max = 100, .offset = offsetof(exhaust_params, area_factor),
     .doc = "wall area / volume^(2/3) (sphere 4.8; pipe with L/D = 20: 10)"},
    {.key = "wall_T_K", .type = PARAM_REAL, .unit = "K", .scale = 1, .def = 350, .min = 200,
     .max = 1500, .offset = offsetof(exhaust_params, T_wall),
     .doc = "temperature the manifold loses heat to (water-cooled marine manifold)"},
    {.key = "twin_first_entry", .type = PARAM_INT_LIST, .unit = "-", .def_str = "1-2-3",
     .offset = offsetof(exhaust_params, split),
     .doc = "cylinders on the first turbine entry (Rakopoulos et al.: 1-3 and 4-6)"},
};

const param_section exhaust_param_section = {
    .name = "exhaust", .doc = "exhaust manifold: single or twin entry (Rakopoulos et al., SAE 2004, Figs. 9-10)",
    .params = exhaust_desc, .n = sizeof exhaust_desc / sizeof exhaust_desc[0],
    .validate = exhaust_validate,
};

static const param_desc plenum_desc[] = {
    {.key = "intake_pressure_bar", .type = PARAM_REAL, .unit = "bar", .scale = TD_BAR, .def = NAN,
     .min = 0.1, .max = 20, .flags = PARAM_AUTO, .offset = offsetof(plenum_params, p_int),
     .doc = "intake plenum pressure, absolute, as measured in the intake manifold (auto: "
            "ambient.p_bar, a naturally aspirated engine breathing the test cell's air)"},
    {.key = "intake_temperature_K", .type = PARAM_REAL, .unit = "K", .scale = 1, .def = NAN,
     .min = 200, .max = 800, .flags = PARAM_AUTO, .offset = offsetof(plenum_params, T_int),
     .doc = "intake plenum temperature as measured in the intake manifold (after the charge "
            "cooler, if any; auto: ambient.T_K)"},
    {.key = "exhaust_pressure_bar", .type = PARAM_REAL, .unit = "bar", .scale = TD_BAR, .def = NAN,
     .min = 0.1, .max = 20, .flags = PARAM_AUTO, .offset = offsetof(plenum_params, p_exh),
     .doc = "exhaust plenum pressure, absolute (auto: ambient.back_pressure_bar)"},
    {.key = "exhaust_temperature_K", .type = PARAM_REAL, .unit = "K", .scale = 1, .def = 800,
     .min = 200, .max = 1500, .offset = offsetof(plenum_params, T_exh),
     .doc = "exhaust plenum temperature (gas that flows back into the cylinder)"},
    {.key = "exhaust_burned_fraction", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 0.5,
     .min = 0, .max = 1, .offset = offsetof(plenum_params, F_exh),
     .doc = "burned-gas fraction of the exhaust plenum gas"},
};

const param_section plenum_param_section = {
    .name = "plenum", .doc = "fixed intake and exhaust states (engine.airpath = plenum)",
    .params = plenum_desc, .n = sizeof plenum_desc / sizeof plenum_desc[0],
};

/* ---------------------------------------------------------------- the model */

/* Reference state of the scales of the volumes' masses (a typical manifold, 2 bar and 500 K). */
#define SCALE_P 2.0e5
#define SCALE_T 500.0
/* Reference state of the aftercooler's gas for its restriction constant (2 bar, 400 K). */
#define AC_REF_P 2.0e5
#define AC_REF_T 400.0

/* Offsets in the block (turbocharged). */
enum { IY_WTC = 0, IY_TAC, IY_VOL0 };

struct airpath {
    airpath_config c;
    const thermo_db *db;
    const struct tcmap *cmap, *tmap;
    int twin;
    int n;                       /* states in the block */
    int iy_vol[AP_NVOL];         /* offsets of the volumes in the block, -1 when absent */
    double V[AP_NVOL];           /* m^3 */
    double hA_exh[AP_NVOL];      /* exhaust manifold heat loss h A, W/K */
    double k_filter, k_ac;       /* quadratic restriction constants, 1/m^4 */
    int exh[TD_MAX_CYL];         /* exhaust volume of each cylinder */
    vol_gas amb;                 /* ambient */
    vol_gas plenum_int, plenum_exh;
};

/* A gas at rest at (p, T, F) standing for a boundary (ambient, a fixed plenum). */
static void fixed_gas(const thermo_db *db, double p, double T, double F, vol_gas *g)
{
    memset(g, 0, sizeof *g);
    g->T = T;
    g->F = F;
    g->p = p;
    g->V = 1;
    thermo_props_eval(db, F, T, &g->pr);
    g->rho = p / (g->pr.R * T);
    g->m = g->rho;
}

td_status airpath_create(const airpath_config *c, const thermo_db *db, const struct tcmap *cmap,
                         const struct tcmap *tmap, airpath **out, td_error *err)
{
    *out = NULL;
    airpath *a = calloc(1, sizeof *a);
    if (!a)
        return td_fail(err, TD_ERR_NOMEM, "air path: out of memory");
    a->c = *c;
    a->db = db;
    a->cmap = cmap;
    a->tmap = tmap;
    const int turbo = c->kind == AIRPATH_TURBO;
    a->twin = turbo && c->exhaust->layout == EXH_TWIN;
    for (int v = 0; v < AP_NVOL; v++)
        a->iy_vol[v] = -1;
    for (int k = 0; k < c->n_cyl; k++) {
        a->exh[k] = AP_EM1;
        if (a->twin) {
            int first = 0;
            for (int j = 0; j < c->exhaust->split.n; j++)
                if (c->exhaust->split.v[j] == k + 1)
                    first = 1;
            a->exh[k] = first ? AP_EM1 : AP_EM2;
        }
    }
    fixed_gas(db, c->amb->p, c->amb->T, 0, &a->amb);
    /* the plenums' auto states: the test cell's air and the exhaust back pressure */
    const plenum_params *pl = c->plenum;
    fixed_gas(db, isnan(pl->p_int) ? c->amb->p : pl->p_int,
              isnan(pl->T_int) ? c->amb->T : pl->T_int, 0, &a->plenum_int);
    fixed_gas(db, isnan(pl->p_exh) ? c->amb->p_back : pl->p_exh, pl->T_exh, pl->F_exh,
              &a->plenum_exh);
    if (!turbo) {
        *out = a;
        return TD_OK;
    }
    if (!cmap || !tmap) {
        free(a);
        return td_fail(err, TD_ERR_INPUT, "air path: a turbocharged air path needs both maps");
    }
    const intake_params *in = c->intake;
    a->V[AP_CI] = in->V_ci;
    a->V[AP_CO] = in->V_co;
    a->V[AP_IM] = in->V_im;
    a->V[AP_EM1] = a->twin ? c->exhaust->V / 2 : c->exhaust->V;
    a->V[AP_EM2] = a->twin ? c->exhaust->V / 2 : 0;
    int n = IY_VOL0;
    for (int v = 0; v < AP_NVOL; v++)
        if (a->V[v] > 0) {
            a->iy_vol[v] = n;
            n += 3;
        }
    a->n = n;
    for (int v = AP_EM1; v <= AP_EM2; v++)
        a->hA_exh[v] = c->exhaust->h * c->exhaust->area_factor * cbrt(a->V[v] * a->V[v]);
    const double rho_ac = AC_REF_P / (db->air.R * AC_REF_T);
    a->k_filter = flow_quadratic_k(in->filter_dp, in->ref_flow, a->amb.rho);
    a->k_ac = flow_quadratic_k(in->ac_dp, in->ref_flow, rho_ac);
    *out = a;
    return TD_OK;
}

void airpath_free(airpath *a)
{
    free(a);
}

int airpath_nstate(const airpath *a)
{
    return a->n;
}

int airpath_is_turbo(const airpath *a)
{
    return a->c.kind == AIRPATH_TURBO;
}

int airpath_is_twin(const airpath *a)
{
    return a->twin;
}

int airpath_exhaust_volume(const airpath *a, int k)
{
    return a->exh[k];
}

double airpath_tc_speed(const airpath *a, const double *y)
{
    return airpath_is_turbo(a) ? y[IY_WTC] : 0;
}

void airpath_initial_state(const airpath *a, double omega_tc, double *y, vol_gas *intake,
                           vol_gas *exhaust)
{
    if (!airpath_is_turbo(a)) {
        *intake = a->plenum_int;
        *exhaust = a->plenum_exh;
        return;
    }
    const airpath_config *c = &a->c;
    /* a rough guess: boost rising with the square of the turbocharger speed (a radial
     * compressor's pressure ratio ~ 1 + 1.2 (N / 80 000 rpm)^2 here), the exhaust manifold at
     * 85 % of the boost above the back pressure, the aftercooler 25 K above its coolant */
    const double ntc = omega_tc / TD_RPM / 80000.0;
    const double p_im = c->amb->p * (1 + 1.2 * ntc * ntc);
    const double p_em = c->amb->p_back + 0.85 * (p_im - c->amb->p);
    const double T_im = c->ac->T_coolant + 25;
    const double T_em = 750, F_em = 0.4;
    y[IY_WTC] = omega_tc;
    y[IY_TAC] = T_im;
    const struct {
        int v;
        double p, T, F;
    } init[] = {{AP_CI, c->amb->p, c->amb->T, 0},
                {AP_CO, p_im * 1.02, c->amb->T + 60, 0},
                {AP_IM, p_im, T_im, 0},
                {AP_EM1, p_em, T_em, F_em},
                {AP_EM2, p_em, T_em, F_em}};
    for (size_t i = 0; i < sizeof init / sizeof init[0]; i++) {
        const int iv = a->iy_vol[init[i].v];
        if (iv < 0)
            continue;
        const double R = thermo_R(a->db, init[i].F);
        const double mass = init[i].p * a->V[init[i].v] / (R * init[i].T);
        y[iv] = mass;
        y[iv + 1] = init[i].T;
        y[iv + 2] = init[i].F * mass;
    }
    fixed_gas(a->db, p_im, T_im, 0, intake);
    fixed_gas(a->db, p_em, T_em, F_em, exhaust);
}

static const char *const vol_names[AP_NVOL] = {"ci", "co", "im", "em1", "em2"};

int airpath_gas(const airpath *a, const double *y, airpath_ws *ws, char *why, size_t n)
{
    memset(ws->flux, 0, sizeof ws->flux);
    if (!airpath_is_turbo(a)) {
        ws->gas[AP_IM] = a->plenum_int;
        ws->gas[AP_EM1] = a->plenum_exh;
        ws->gas[AP_EM2] = a->plenum_exh;
        return 0;
    }
    for (int v = 0; v < AP_NVOL; v++) {
        const int iv = a->iy_vol[v];
        if (iv < 0)
            continue;
        if (vol_eval(a->db, y[iv], y[iv + 1], y[iv + 2], a->V[v], &ws->gas[v])) {
            snprintf(why, n, "%s.m = %.4g kg, T = %.4g K", vol_names[v], y[iv], y[iv + 1]);
            return 1;
        }
    }
    if (!a->twin)
        ws->gas[AP_EM2] = ws->gas[AP_EM1];
    return 0;
}

vol_flux *airpath_flux(const airpath *a, airpath_ws *ws, int v)
{
    return airpath_is_turbo(a) ? &ws->flux[v] : NULL;
}

/* Move mdot (>= 0) from volume `from` to volume `to` with the specific enthalpy h_to it arrives
 * with (the component's own energy balance) and the upstream burned fraction. */
static void transfer(airpath_ws *ws, int from, int to, double mdot, double h_to)
{
    const vol_gas *g = &ws->gas[from];
    ws->flux[from].mdot -= mdot;
    ws->flux[from].hdot -= mdot * g->pr.h;
    ws->flux[from].mbdot -= mdot * g->F;
    ws->flux[to].mdot += mdot;
    ws->flux[to].hdot += mdot * h_to;
    ws->flux[to].mbdot += mdot * g->F;
}

/* Filter, compressor and aftercooler: ambient -> V_ci -> V_co -> V_im (R9a-c). */
static void intake_side(const airpath *a, double bmep, const double *y, airpath_ws *ws,
                        double *dydt, airpath_out *o)
{
    const airpath_config *c = &a->c;
    vol_gas *g = ws->gas;
    const double m_f = flow_quadratic(a->k_filter, a->amb.p, a->amb.rho, g[AP_CI].p, g[AP_CI].rho,
                                      c->intake->dp_lin);
    vol_connect(NULL, &a->amb, &ws->flux[AP_CI], &g[AP_CI], m_f);
    const vol_gas *g1 = &g[AP_CI];
    double m_c, T2, W_c;
    o->map_flags_c = tc_compressor(a->cmap, c->comp, y[IY_WTC], g1->p, g1->T, g1->pr.cp,
                                   g1->pr.gamma, g[AP_CO].p, &m_c, &T2, &W_c);
    /* the compressor's energy balance gives the outlet enthalpy directly */
    transfer(ws, AP_CI, AP_CO, m_c, m_c > 0 ? g1->pr.h + W_c / m_c : g1->pr.h);
    const vol_gas *gco = &g[AP_CO];
    const double eps_ac = tc_ac_effectiveness(c->ac, bmep);
    const double T_ac_st = tc_ac_outlet(c->ac, gco->T, eps_ac);
    const double T_ac = c->ac->lag ? y[IY_TAC] : T_ac_st;
    const double m_ac = flow_quadratic(a->k_ac, gco->p, gco->rho, g[AP_IM].p, g[AP_IM].rho,
                                       c->intake->dp_lin);
    o->qdot_ac = 0;
    if (m_ac >= 0) { /* cooled to T_ac on the way */
        thermo_props pac;
        thermo_props_eval(a->db, gco->F, T_ac, &pac);
        transfer(ws, AP_CO, AP_IM, m_ac, pac.h);
        o->qdot_ac = m_ac * (gco->pr.h - pac.h);
    } else {
        vol_connect(&ws->flux[AP_CO], gco, &ws->flux[AP_IM], &g[AP_IM], m_ac);
    }
    dydt[IY_TAC] = tc_ac_lag_rate(c->ac, y[IY_TAC], T_ac_st);
    o->mdot_comp = m_c;
    o->power_comp = W_c;
    o->T2 = T2;
    o->T_ac_st = T_ac_st;
}

/* Turbine entries to the back pressure, with the manifolds' heat loss. */
static void exhaust_side(const airpath *a, const double *y, airpath_ws *ws, airpath_out *o)
{
    const airpath_config *c = &a->c;
    double W_t = 0, m_t = 0, h_t = 0, h_t4 = 0, q_exh = 0;
    unsigned flags = 0;
    const int nent = a->twin ? 2 : 1;
    for (int j = 0; j < nent; j++) {
        const int v = j == 0 ? AP_EM1 : AP_EM2;
        const vol_gas *g3 = &ws->gas[v];
        double mt, Wt, T4;
        flags |= tc_turbine(a->tmap, c->turb, y[IY_WTC], g3->p, g3->T, g3->pr.cp, g3->pr.gamma,
                            c->amb->p_back, a->twin ? 0.5 : 1.0, &mt, &Wt, &T4);
        (void)T4; /* the outlet state follows from the energy balance below */
        ws->flux[v].mdot -= mt;
        ws->flux[v].hdot -= mt * g3->pr.h;
        ws->flux[v].mbdot -= mt * g3->F;
        const double ql = a->hA_exh[v] * (g3->T - c->exhaust->T_wall);
        ws->flux[v].qdot -= ql;
        q_exh += ql;
        W_t += Wt;
        m_t += mt;
        h_t += mt * g3->pr.h;
        h_t4 += mt * g3->pr.h - Wt; /* the turbine's energy balance */
    }
    o->map_flags_t = flags;
    o->mdot_turb = m_t;
    o->power_turb = W_t;
    o->hdot_turb_in = h_t;
    o->hdot_turb_out = h_t4;
    o->qdot_exh = q_exh;
}

int airpath_index_shaft(const airpath *a)
{
    return airpath_is_turbo(a) ? IY_WTC : -1;
}

int airpath_index_aftercooler(const airpath *a)
{
    return airpath_is_turbo(a) ? IY_TAC : -1;
}

void airpath_rhs(const airpath *a, double bmep, unsigned holds, const double *y, airpath_ws *ws,
                 double *dydt, airpath_out *o)
{
    memset(o, 0, sizeof *o);
    if (!airpath_is_turbo(a))
        return;
    intake_side(a, bmep, y, ws, dydt, o);
    if (holds & AIRPATH_HOLD_AFTERCOOLER)
        dydt[IY_TAC] = 0;
    exhaust_side(a, y, ws, o);
    const turbo_params *tp = a->c.turbo;
    o->eta_m = tc_eta_m(tp, y[IY_WTC]);
    o->power_turb_shaft = o->eta_m * o->power_turb;
    dydt[IY_WTC] = holds & AIRPATH_HOLD_SHAFT
                       ? 0
                       : tc_shaft_accel(tp, y[IY_WTC], o->power_turb, o->power_comp); /* (R12) */
    for (int v = 0; v < AP_NVOL; v++) {
        const int iv = a->iy_vol[v];
        if (iv >= 0)
            vol_rates(a->db, &ws->gas[v], 0, &ws->flux[v], &dydt[iv], &dydt[iv + 1],
                      &dydt[iv + 2]);
    }
}

/* ---------------------------------------------------------------- state metadata */

static int clamp(double *v, double lo, double hi)
{
    if (*v < lo) {
        *v = lo;
        return 1;
    }
    if (*v > hi) {
        *v = hi;
        return 1;
    }
    return 0;
}

/* The volume whose (m, T, m_b) holds block index i, or -1. */
static int volume_of(const airpath *a, int i)
{
    for (int v = 0; v < AP_NVOL; v++)
        if (a->iy_vol[v] >= 0 && i >= a->iy_vol[v] && i < a->iy_vol[v] + 3)
            return v;
    return -1;
}

int airpath_sanitize(const airpath *a, double *y)
{
    if (!airpath_is_turbo(a))
        return 0;
    int n = 0;
    for (int v = 0; v < AP_NVOL; v++) {
        const int iv = a->iy_vol[v];
        if (iv < 0)
            continue;
        n += vol_sanitize(y + iv, airpath_state_scale(a, iv));
    }
    n += clamp(&y[IY_WTC], a->c.turbo->speed_floor, INFINITY);
    n += clamp(&y[IY_TAC], 200, 1000);
    return n;
}

double airpath_state_scale(const airpath *a, int i)
{
    if (i == IY_WTC)
        return 5000;
    if (i == IY_TAC)
        return 300;
    const int v = volume_of(a, i);
    if (v < 0)
        return 1;
    if (i == a->iy_vol[v] + 1)
        return SCALE_T;
    return SCALE_P * a->V[v] / (a->db->air.R * SCALE_T);
}

void airpath_state_name(const airpath *a, int i, char *buf, size_t n)
{
    if (i == IY_WTC) {
        snprintf(buf, n, "omega_tc");
        return;
    }
    if (i == IY_TAC) {
        snprintf(buf, n, "T_ac");
        return;
    }
    const int v = volume_of(a, i);
    const int o = v >= 0 ? i - a->iy_vol[v] : -1;
    if (v < 0)
        snprintf(buf, n, "airpath%d", i);
    else
        snprintf(buf, n, "%s.%s", vol_names[v], o == 0 ? "m" : o == 1 ? "T" : "mb");
}

int airpath_state_kind(const airpath *a, int i)
{
    if (i == IY_TAC)
        return 1;
    const int v = volume_of(a, i);
    if (v < 0)
        return 0;
    const int o = i - a->iy_vol[v];
    return o == 1 ? 1 : o == 0 ? 2 : 0;
}
