/* tc_: compressor, turbine, shaft efficiency and aftercooler (equations in include/tdsim/tc.h).
 * Invariant: pure functions; flows are >= 0 (the maps never return reverse flow). */
#include "tdsim/tc.h"
#include "tdsim/tcmap.h"
#include "tdsim/units.h"

#include <math.h>
#include <stddef.h>

static const param_desc comp_desc[] = {
    {.key = "map_file", .type = PARAM_PATH, .unit = "-", .def_str = "",
     .offset = offsetof(compressor_params, map_file),
     .doc = "compressor map CSV (data/maps/README.md); required with engine.airpath = "
            "turbocharged, unused with plenum"},
    {.key = "T_ref_K", .type = PARAM_REAL, .unit = "K", .scale = 1, .def = 298.15, .min = 100,
     .max = 500, .offset = offsetof(compressor_params, T_ref), .doc = "map correction temperature"},
    {.key = "p_ref_bar", .type = PARAM_REAL, .unit = "bar", .scale = TD_BAR, .def = 1.0, .min = 0.1,
     .max = 10, .offset = offsetof(compressor_params, p_ref), .doc = "map correction pressure"},
    {.key = "flow_scale", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 1, .min = 0.1,
     .max = 10, .flags = PARAM_FIT, .offset = offsetof(compressor_params, flow_scale),
     .doc = "multiplies the map mass flow (matching to the engine)"},
    {.key = "eff_scale", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 1, .min = 0.1,
     .max = 1.5, .flags = PARAM_FIT, .offset = offsetof(compressor_params, eff_scale),
     .doc = "multiplies the map efficiency"},
    {.key = "speed_scale", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 1, .min = 0.1,
     .max = 10, .offset = offsetof(compressor_params, speed_scale),
     .doc = "map speed / actual corrected speed"},
};

const param_section compressor_param_section = {
    .name = "compressor", .doc = "compressor map and its scaling (KKK M4B, representative)",
    .params = comp_desc, .n = sizeof comp_desc / sizeof comp_desc[0],
};

static const param_desc turb_desc[] = {
    {.key = "map_file", .type = PARAM_PATH, .unit = "-", .def_str = "",
     .offset = offsetof(turbine_params, map_file),
     .doc = "turbine map CSV (data/maps/README.md); required with engine.airpath = turbocharged, "
            "unused with plenum"},
    {.key = "flow_scale", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 1, .min = 0.1,
     .max = 10, .flags = PARAM_FIT, .offset = offsetof(turbine_params, flow_scale),
     .doc = "multiplies the map reduced flow (matching)"},
    {.key = "eff_scale", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 1, .min = 0.1,
     .max = 1.5, .flags = PARAM_FIT, .offset = offsetof(turbine_params, eff_scale),
     .doc = "multiplies the map efficiency"},
    {.key = "speed_scale", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 1, .min = 0.1,
     .max = 10, .offset = offsetof(turbine_params, speed_scale),
     .doc = "map reduced speed / actual reduced speed"},
};

const param_section turbine_param_section = {
    .name = "turbine", .doc = "turbine map and its scaling (KKK M4B twin-entry axial, representative)",
    .params = turb_desc, .n = sizeof turb_desc / sizeof turb_desc[0],
};

static const param_desc turbo_desc[] = {
    {.key = "inertia_kgm2", .type = PARAM_REAL, .unit = "kg m^2", .scale = 1, .def = 7.5e-4, .min = 0,
     .max = 10, .flags = PARAM_MIN_EXCL, .offset = offsetof(turbo_params, inertia),
     .doc = "turbocharger moment of inertia G_TC (Table 2: 7.5e-4)"},
    {.key = "eta_m0", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 0.88, .min = 0.1, .max = 1,
     .flags = PARAM_FIT, .offset = offsetof(turbo_params, eta_m0),
     .doc = "mechanical efficiency eta_m = m0 + m1 n + m2 n^2, n = N_TC/100000 rpm (assumed)"},
    {.key = "eta_m1", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 0.15, .min = -2, .max = 2,
     .flags = PARAM_FIT, .offset = offsetof(turbo_params, eta_m1), .doc = "linear term of eta_m"},
    {.key = "eta_m2", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = -0.05, .min = -2, .max = 2,
     .flags = PARAM_FIT, .offset = offsetof(turbo_params, eta_m2), .doc = "quadratic term of eta_m"},
    {.key = "speed_initial_rpm", .type = PARAM_REAL, .unit = "rpm", .scale = TD_RPM, .def = 40000,
     .min = 0, .max = 5e5, .offset = offsetof(turbo_params, speed_init),
     .doc = "initial guess of the turbocharger speed for the steady state"},
    {.key = "speed_floor_rpm", .type = PARAM_REAL, .unit = "rpm", .scale = TD_RPM, .def = 1000,
     .min = 1, .max = 1e5, .offset = offsetof(turbo_params, speed_floor),
     .doc = "lower bound of omega_TC in the division of eq. 12"},
};

const param_section turbo_param_section = {
    .name = "turbo", .doc = "turbocharger shaft (R12)",
    .params = turbo_desc, .n = sizeof turbo_desc / sizeof turbo_desc[0],
};

static const param_desc ac_desc[] = {
    {.key = "b1", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 0.55, .min = -5, .max = 5,
     .flags = PARAM_FIT, .offset = offsetof(aftercooler_params, b1),
     .doc = "eps_ac = b1 + b2 bmep + b3 bmep^2 (eq. 9c, bmep in bar; assumed)"},
    {.key = "b2", .type = PARAM_REAL, .unit = "1/bar", .scale = 1, .def = 0.03, .min = -5, .max = 5,
     .flags = PARAM_FIT, .offset = offsetof(aftercooler_params, b2), .doc = "linear term of eq. 9c"},
    {.key = "b3", .type = PARAM_REAL, .unit = "1/bar^2", .scale = 1, .def = -0.001, .min = -5, .max = 5,
     .flags = PARAM_FIT, .offset = offsetof(aftercooler_params, b3), .doc = "quadratic term of eq. 9c"},
    {.key = "effectiveness_mode", .type = PARAM_ENUM, .unit = "-", .def = AC_EPS_BMEP,
     .choices = "constant|bmep", .offset = offsetof(aftercooler_params, eps_mode),
     .doc = "bmep: eq. 9c; constant: eps_ac = b1"},
    {.key = "coolant_T_K", .type = PARAM_REAL, .unit = "K", .scale = 1, .def = 300, .min = 250,
     .max = 400, .offset = offsetof(aftercooler_params, T_coolant), .doc = "cooling water temperature T_cw"},
    {.key = "c_ac_per_s", .type = PARAM_REAL, .unit = "1/s", .scale = 1, .def = 0.5, .min = 0,
     .max = 1e3, .flags = PARAM_MIN_EXCL | PARAM_FIT, .offset = offsetof(aftercooler_params, c_ac),
     .doc = "thermal-inertia constant of eq. 9a (assumed)"},
    {.key = "lag", .type = PARAM_BOOL, .unit = "-", .def = 1, .offset = offsetof(aftercooler_params, lag),
     .doc = "eq. 9a lag on (off: the outlet follows the steady value at once)"},
};

const param_section aftercooler_param_section = {
    .name = "aftercooler", .doc = "water aftercooler ((R9a)-c)",
    .params = ac_desc, .n = sizeof ac_desc / sizeof ac_desc[0],
};

unsigned tc_compressor(const struct tcmap *map, const compressor_params *p, double omega_tc,
                       double p1, double T1, double cp, double gamma, double p2, double *mdot,
                       double *T2, double *power)
{
    const double theta = sqrt(p->T_ref / T1);
    const double Nc = omega_tc / TD_RPM * theta * p->speed_scale;
    const double pr = p2 / p1;
    double flow_c = 0, eta = 0.5;
    unsigned flags = tcmap_eval(map, Nc, pr, &flow_c, &eta);
    eta *= p->eff_scale;
    const double m = flow_c * p->flow_scale * (p1 / p->p_ref) * theta;
    const double k = (gamma - 1) / gamma;
    const double dTs = pr > 1 ? T1 * (exp(k * log(pr)) - 1) : 0;
    *T2 = T1 + dTs / eta;
    *mdot = m;
    *power = m * cp * (*T2 - T1);
    return flags;
}

unsigned tc_turbine(const struct tcmap *map, const turbine_params *p, double omega_tc, double p3,
                    double T3, double cp, double gamma, double p4, double share, double *mdot,
                    double *power, double *T4)
{
    const double sq = sqrt(T3);
    const double Nr = omega_tc / TD_RPM / sq * p->speed_scale;
    const double pr = p3 / p4;
    double red = 0, eta = 0.5;
    unsigned flags = tcmap_eval(map, Nr, pr, &red, &eta);
    eta *= p->eff_scale;
    const double m = share * red * p->flow_scale * (p3 / TD_BAR) / sq;
    const double k = (gamma - 1) / gamma;
    const double dT = pr > 1 ? T3 * eta * (1 - exp(-k * log(pr))) : 0;
    *mdot = m;
    *power = m * cp * dT;
    *T4 = T3 - dT;
    return flags;
}

double tc_eta_m(const turbo_params *p, double omega_tc)
{
    const double n = omega_tc / TD_RPM / 1.0e5;
    double e = p->eta_m0 + n * (p->eta_m1 + n * p->eta_m2);
    if (e < 0.05)
        e = 0.05;
    if (e > 1)
        e = 1;
    return e;
}

double tc_ac_effectiveness(const aftercooler_params *p, double bmep)
{
    double e = p->b1;
    if (p->eps_mode == AC_EPS_BMEP) {
        const double b = bmep / TD_BAR;
        e += b * (p->b2 + b * p->b3);
    }
    if (e < 0)
        e = 0;
    if (e > 1)
        e = 1;
    return e;
}

double tc_ac_outlet(const aftercooler_params *p, double T2, double eps)
{
    return (1 - eps) * T2 + eps * p->T_coolant;
}

double tc_shaft_accel(const turbo_params *p, double omega_tc, double W_t, double W_c)
{
    const double w = omega_tc > p->speed_floor ? omega_tc : p->speed_floor;
    return (tc_eta_m(p, omega_tc) * W_t - W_c) / (p->inertia * w);
}

double tc_ac_lag_rate(const aftercooler_params *p, double T_ac, double T_ac_st)
{
    return p->lag ? p->c_ac * (T_ac_st - T_ac) : 0;
}
