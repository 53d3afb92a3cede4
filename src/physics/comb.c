/* comb_: Whitehouse-Way preparation and reaction rates, Hiroyasu SMD (equations in
 * include/tdsim/comb.h).
 *
 * Defaults.  x = 0.5 and y = 0.4 are Whitehouse & Way's exponents (Benson & Whitehouse,
 * Internal Combustion Engines, 1979), act = 7800 K their reduced activation temperature.  K1
 * and K2 depend on the chamber type (auto): for the IDI prechamber they were chosen for the MWM
 * engine so that at nominal fuelling the ignition delay is 1-2 ms and >= 98 % of the fuel has
 * burned by exhaust opening (see tests/test_cylinder.c and README "Combustion defaults"); for a
 * DI chamber they were matched on the shipped DI engine (comb.h gives the targets and their
 * sources); C_mix = 4 is Magnussen & Hjertager's constant A (comb.h).  They are
 * the constants a calibration against measured pressure traces would fit (PARAM_FIT).
 * Invariant: rates are non-negative and zero when there is nothing to prepare or burn. */
#include "tdsim/comb.h"
#include "tdsim/units.h"

#include <math.h>
#include <stddef.h>

static const param_desc comb_params_desc[] = {
    {.key = "k1", .type = PARAM_REAL, .unit = "1/(deg bar^y)", .scale = 1, .def = NAN, .min = 0,
     .max = 10, .flags = PARAM_MIN_EXCL | PARAM_FIT | PARAM_AUTO,
     .offset = offsetof(comb_params, k1),
     .doc = "Whitehouse-Way preparation constant K1 at smd_ref_um (eq. 1); auto: the chamber's "
            "default (IDI 0.008, matched to the MWM prechamber; DI 0.010, matched to a DI engine's "
            "delay and burn duration, comb.h)"},
    {.key = "x", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 0.5, .min = 0, .max = 1,
     .offset = offsetof(comb_params, x), .doc = "exponent of unprepared fuel in P (Whitehouse-Way: 0.5)"},
    {.key = "y", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 0.4, .min = 0, .max = 2,
     .offset = offsetof(comb_params, y), .doc = "exponent of O2 partial pressure in P (Whitehouse-Way: 0.4)"},
    {.key = "k2", .type = PARAM_REAL, .unit = "rpm K^0.5/(bar deg)", .scale = 1, .def = NAN,
     .min = 0, .max = 1e12, .flags = PARAM_MIN_EXCL | PARAM_FIT | PARAM_AUTO,
     .offset = offsetof(comb_params, k2),
     .doc = "reaction constant K2 where the fuel is injected (eq. 2); auto: the chamber's default "
            "(IDI 1e6, matched to the MWM prechamber; DI 4e6, comb.h)"},
    {.key = "act_K", .type = PARAM_REAL, .unit = "K", .scale = 1, .def = 7800, .min = 0, .max = 50000,
     .flags = PARAM_FIT, .offset = offsetof(comb_params, act),
     .doc = "reduced activation temperature (Whitehouse-Way; sets the ignition delay)"},
    {.key = "jet_mixing", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 4, .min = 0,
     .max = 100, .flags = PARAM_MIN_EXCL | PARAM_FIT, .offset = offsetof(comb_params, jet_mixing),
     .doc = "C_mix of the IDI main chamber's burning jet: mixing frequency C_mix sqrt(u_jet^2 + "
            "c_m^2) / bore (Magnussen & Hjertager 1976: A = 4; comb.h)"},
    {.key = "smd_correction", .type = PARAM_BOOL, .unit = "-", .def = 1,
     .offset = offsetof(comb_params, smd_correction),
     .doc = "scale K1 with (SMD_ref/SMD)^2, SMD from Hiroyasu (eq. 3)"},
    {.key = "smd_ref_um", .type = PARAM_REAL, .unit = "um", .scale = TD_UM, .def = 40, .min = 1,
     .max = 500, .offset = offsetof(comb_params, smd_ref),
     .doc = "droplet size at which K1 = k1"},
    {.key = "efficiency", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 1, .min = 0,
     .max = 1, .flags = PARAM_MIN_EXCL | PARAM_FIT, .offset = offsetof(comb_params, efficiency),
     .doc = "combustion efficiency: the share of the reacting fuel that burns; the rest leaves "
            "unreleased, counted as fuel lost unburned (from the exhaust's HC and CO, typically "
            "0.98-0.995; 1: the paper's complete combustion)"},
};

const param_section comb_param_section = {
    .name = "combustion",
    .doc = "Whitehouse-Way combustion with the Hiroyasu SMD correction (R1-R3)",
    .params = comb_params_desc,
    .n = sizeof comb_params_desc / sizeof comb_params_desc[0],
};

void comb_resolve(const comb_params *p, int di, comb_params *out)
{
    *out = *p;
    if (isnan(out->k1))
        out->k1 = di ? COMB_K1_DI : COMB_K1_IDI;
    if (isnan(out->k2))
        out->k2 = di ? COMB_K2_DI : COMB_K2_IDI;
}

double comb_smd(double dp, double rho_g, double v_fuel)
{
    const double dp_mpa = dp / TD_MPA;
    const double v_mm3 = v_fuel / TD_MM3;
    if (!(dp_mpa > 0 && rho_g > 0 && v_mm3 > 0))
        return 0;
    return 25.1 * pow(dp_mpa, -0.135) * pow(rho_g, 0.12) * pow(v_mm3, 0.131) * TD_UM;
}

double comb_smd_factor(const comb_params *p, double smd)
{
    if (!p->smd_correction || !(smd > 0))
        return 1;
    const double r = p->smd_ref / smd;
    return r * r;
}

double comb_k1(const comb_params *p, double smd)
{
    return p->k1 * comb_smd_factor(p, smd);
}

double comb_prep_rate(const comb_params *p, double k1, double Mi, double Mu, double po)
{
    if (!(Mu > 0) || !(po > 0))
        return 0;
    if (Mi < Mu)
        Mi = Mu;
    const double po_bar = po / TD_BAR;
    /* K1 Mi^(1-x) Mu^x po^y per degree -> per radian */
    double v;
    if (p->x == 0.5 && p->y == 0.4)
        v = sqrt(Mi * Mu) * exp(0.4 * log(po_bar));
    else
        v = pow(Mi, 1 - p->x) * pow(Mu, p->x) * pow(po_bar, p->y);
    return k1 * v / TD_DEG;
}

double comb_jet_frequency(const comb_params *p, double u_jet, double c_m, double D)
{
    return p->jet_mixing * sqrt(u_jet * u_jet + c_m * c_m) / D;
}

void comb_jet_rates(double omega_mix, double Mu, double X, double fuel_o2, double *P, double *R)
{
    *P = Mu > 0 ? omega_mix * Mu : 0;
    double burnable = X < fuel_o2 ? X : fuel_o2; /* Magnussen's min(fuel, oxygen / s) */
    *R = burnable > 0 ? omega_mix * burnable : 0;
}

double comb_react_rate(double k2, double act, double X, double po, double omega, double T)
{
    if (!(X > 0) || !(po > 0) || !(T > 0))
        return 0;
    const double N = omega / TD_RPM;
    if (!(N > 0))
        return 0;
    return k2 * (po / TD_BAR) / (N * sqrt(T)) * exp(-act / T) * X / TD_DEG;
}
