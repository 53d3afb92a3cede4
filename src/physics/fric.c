/* fric_: Rezeka-Henein friction torque of one cylinder and of the engine's auxiliaries, and its
 * transient correction.
 *
 * Source: Rezeka & Henein, "A new approach to evaluate instantaneous friction and its
 * components in internal combustion engines", SAE 840179, 1984, as applied by Rakopoulos et
 * al., SAE 2004, "Friction modelling", eqs. (5a)-(5f), (6), (7), (8), Table 1.
 *
 * Equations (SI; phi crank angle from the cylinder's firing TDC, omega crank speed, R1 reduced
 * piston speed of eq. 6 = kin_state.R1, D bore, r crank radius, both from kin_geom):
 *   (5a) rings, viscous:   T1 = c1 [mu r omega |R1| (p_r + p_g)]^0.5 D r |R1|
 *                                 * (n_o w_o^0.5 + 0.4 n_c w_c^0.5)
 *   (5b) rings, mixed:     T2 = c2 pi D n_c w_c (p_r + p_g) (1 - |sin phi|) r |R1|
 *   (5c) piston skirt:     T3 = c3 (mu r omega |R1| / h) D M r |R1|
 *   (5d) valve train:      T4 = c4 n_v N_s r |R1| omega_f^-0.5
 *   (5e) auxiliaries:      T5 = c5 mu omega
 *   (5f) loaded bearings:  T6 = c6 (pi D^2 / 4) r_jb p_g |cos phi| omega_f^-0.5
 *   (7)  total:            T_fr = sum over the cylinders of (T1 + T2 + T3 + T4 + T6) + T5
 *   (8)  transient:        T_fr,trans = T_fr (1 + c_fr |eps| / eps_max)
 * with omega_f = max(|omega|, omega_floor).
 *
 * Which terms belong to a cylinder.  T1-T3 concern "the cylinder movement" (rings, skirt), T4 and
 * T6 the crankshaft as loaded by each cylinder: each carries a per-cylinder quantity (the
 * cylinder's gas pressure p_g and crank position, its n_v valves per cylinder of Table 1).  T5 =
 * c5 mu omega, "the auxiliaries" (water, oil and fuel pumps driven by the engine), carries none:
 * Table 1 gives c5 with the engine's oil viscosity and speed only, and the pumps exist once per
 * engine.  So T5 is counted once per engine (fric_aux_torque), not once per cylinder; summed
 * per cylinder it would grow with the cylinder count (six times 4.0 N m at 1180 rpm instead of
 * once).  fric_torque gives a cylinder's five terms (t[4] = 0), the engine adds fric_aux_torque.
 *
 * Units of the constants.  With the quantities in SI, c1, c2, c3 are dimensionless (the width
 * under the root of 5a makes T1 a torque); c4 and c6 carry (rad/s)^0.5 and c5 carries m^3
 * (N m per Pa), so that every term is in N m.  Table 1 gives c1..c6 = 25 / 0.197 / 0.03 /
 * 1.768 / 2.149 / 0.08 for SI inputs; the registry states them with unit "1".
 *
 * Interpretations (where the printed equations are ambiguous):
 *  - 5a prints one width w with (n_o + 0.4 n_c) and says "w_c for the compression rings and w_o
 *    for the oil rings": each ring type is taken with its own width, i.e. the root of w is
 *    carried into the ring sum as n_o w_o^0.5 + 0.4 n_c w_c^0.5.
 *  - 5b concerns the compression rings (n_c) and so uses w_c.
 *  - 5a and 5c print R1 without bars inside the root / product; they are read as |R1| (5c is
 *    R1^2, 5a would otherwise take the root of a negative number on the up-strokes).  Every term
 *    is a magnitude >= 0 that opposes rotation; the caller applies the sign.
 *  - p_g is the main-chamber gas pressure, absolute, as the paper states (not the gauge value
 *    over the crankcase); p_g >= 0 is the caller's precondition and is not clamped, so that an
 *    upstream error shows instead of being hidden.
 *  - omega enters as |omega|; the omega^-0.5 terms (5d, 5f) use max(|omega|, omega_floor) so
 *    that they stay finite at stand-still (default floor 1 rad/s).  T1, T3, T5 vanish with
 *    omega, T2 (boundary friction) does not.
 *  - Eq. 8 is applied with |eps|: a crankshaft acceleration of either sign deflects the shaft
 *    and increases friction (the paper defines eps_max as a deceleration, eps/eps_max would
 *    otherwise lower friction during run-up).  eps_max is supplied by the caller; tdsim defines
 *    it as full-load torque / total moment of inertia (Rakopoulos et al.: 1520 N m / 15.6 kg m^2).
 *
 * Pure functions; the only global is the const parameter table.
 */
#include "tdsim/fric.h"

#include "tdsim/units.h"

#include <math.h>
#include <stddef.h>

#define FP(field) offsetof(fric_params, field)

/* Chen-Flynn defaults (bar, bar/bar, bar s/m, bar s^2/m^2): the MWM engine's Rezeka-Henein
 * friction (Table 1) condensed into the mean law.  Least squares over tdsim's FMEP of the
 * six-cylinder MWM engine (its cylinders' terms, the auxiliaries' once) from the single cylinder
 * between the rated-point plenums (cases/single_cylinder_fired.ini) at 1000, 1250 and 1500 rpm
 * and 0, 70, 140 and 210 mg per cycle: FMEP 1.58-2.17 bar at pmax 88-130 bar, c_m 6-9 m/s,
 * largest residual 0.04 bar (a D term changes it by 0.0004 bar: 0).  A defensible start where
 * an engine has no friction data of its own; fit them to its measured FMEP. */
#define CF_A_BAR 0.258
#define CF_B 0.0129
#define CF_C 0.031
#define CF_D 0.0

/* c1..c6: dimensionless in the registry, fittable (PARAM_FIT), >= 0 (0 switches a term off) */
#define FRIC_C(idx, key_, def_, max_, doc_)                                                       \
    {                                                                                             \
        .key = key_, .type = PARAM_REAL, .unit = "1", .scale = 1.0, .def = def_, .min = 0.0,      \
        .max = max_, .flags = PARAM_FIT, .offset = FP(c[idx]), .doc = doc_                         \
    }

static const param_desc fric_params_desc[] = {
    {.key = "model", .type = PARAM_ENUM, .unit = "-", .def = FRIC_REZEKA_HENEIN,
     .choices = "rezeka_henein|chen_flynn", .offset = FP(model),
     .doc = "rezeka_henein: (R5)-(R7) per crank angle with the MWM engine's Table 1 data; "
            "chen_flynn: FMEP = A + B pmax + C c_m + D c_m^2 fitted to the engine (fric.h)"},
    {.key = "cf_a_bar", .type = PARAM_REAL, .unit = "bar", .scale = TD_BAR, .def = CF_A_BAR,
     .min = 0, .max = 50, .flags = PARAM_FIT, .offset = FP(cf_a),
     .doc = "Chen-Flynn constant A (model = chen_flynn; default: the MWM engine's Rezeka-Henein "
            "friction in this form, fric.c)"},
    {.key = "cf_b", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = CF_B, .min = 0,
     .max = 1, .flags = PARAM_FIT, .offset = FP(cf_b),
     .doc = "Chen-Flynn B: FMEP per peak cylinder pressure (bar/bar)"},
    {.key = "cf_c_bar_s_m", .type = PARAM_REAL, .unit = "bar s/m", .scale = TD_BAR, .def = CF_C,
     .min = -10, .max = 10, .flags = PARAM_FIT, .offset = FP(cf_c),
     .doc = "Chen-Flynn C: FMEP per mean piston speed"},
    {.key = "cf_d_bar_s2_m2", .type = PARAM_REAL, .unit = "bar s^2/m^2", .scale = TD_BAR,
     .def = CF_D, .min = -1, .max = 1, .flags = PARAM_FIT, .offset = FP(cf_d),
     .doc = "Chen-Flynn D: FMEP per mean piston speed squared"},
    FRIC_C(0, "c1", 25.0, 2500.0,
           "ring viscous-lubrication constant of (R5a) (Table 1: the MWM engine's)"),
    FRIC_C(1, "c2", 0.197, 20.0,
           "ring mixed-lubrication constant of (R5b) (Table 1: the MWM engine's)"),
    FRIC_C(2, "c3", 0.03, 3.0, "piston-skirt constant of (R5c) (Table 1: the MWM engine's)"),
    FRIC_C(3, "c4", 1.768, 200.0,
           "valve-train constant of (R5d), SI value carries (rad/s)^0.5 (Table 1: the MWM "
           "engine's)"),
    FRIC_C(4, "c5", 2.149, 200.0,
           "auxiliaries constant of (R5e), once per engine; SI value carries m^3 (Table 1: the "
           "MWM engine's)"),
    FRIC_C(5, "c6", 0.08, 10.0,
           "loaded-bearing constant of (R5f), SI value carries (rad/s)^0.5 (Table 1: the MWM "
           "engine's)"),
    {.key = "n_oil_rings", .type = PARAM_INT, .unit = "1", .scale = 1.0, .def = 2, .min = 0,
     .max = 8, .offset = FP(n_oil), .doc = "oil rings per piston, n_o (Table 1)"},
    {.key = "n_comp_rings", .type = PARAM_INT, .unit = "1", .scale = 1.0, .def = 3, .min = 1,
     .max = 8, .offset = FP(n_comp),
     .doc = "compression rings per piston, n_c (Table 1)"},
    {.key = "w_oil_mm", .type = PARAM_REAL, .unit = "mm", .scale = TD_MM, .def = 6.0, .min = 0.0,
     .max = 50.0, .flags = PARAM_MIN_EXCL, .offset = FP(w_oil),
     .doc = "oil ring width, w_o (Table 1)"},
    {.key = "w_comp_mm", .type = PARAM_REAL, .unit = "mm", .scale = TD_MM, .def = 3.5, .min = 0.0,
     .max = 50.0, .flags = PARAM_MIN_EXCL, .offset = FP(w_comp),
     .doc = "compression ring width, w_c (Table 1)"},
    {.key = "skirt_length_mm", .type = PARAM_REAL, .unit = "mm", .scale = TD_MM, .def = 152.1,
     .min = 0.0, .max = 2000.0, .flags = PARAM_MIN_EXCL, .offset = FP(skirt_len),
     .doc = "piston skirt length, M (Table 1)"},
    {.key = "journal_radius_mm", .type = PARAM_REAL, .unit = "mm", .scale = TD_MM, .def = 57.5,
     .min = 0.0, .max = 1000.0, .flags = PARAM_MIN_EXCL, .offset = FP(r_journal),
     .doc = "journal bearing radius, r_jb (Table 1)"},
    {.key = "oil_film_mm", .type = PARAM_REAL, .unit = "mm", .scale = TD_MM, .def = 0.0018,
     .min = 0.0, .max = 1.0, .flags = PARAM_MIN_EXCL, .offset = FP(film),
     .doc = "skirt-liner oil film thickness, h (Table 1)"},
    {.key = "valve_spring_N", .type = PARAM_REAL, .unit = "N", .scale = 1.0, .def = 300.0,
     .min = 0.0, .max = 1.0e5, .flags = PARAM_MIN_EXCL, .offset = FP(spring_force),
     .doc = "valve spring force, N_s (Table 1)"},
    {.key = "ring_pressure_Pa", .type = PARAM_REAL, .unit = "Pa", .scale = 1.0, .def = 20000.0,
     .min = 0.0, .max = 1.0e7, .offset = FP(ring_pressure),
     .doc = "ring elastic pressure, p_r (Table 1)"},
    {.key = "oil_viscosity_Pa_s", .type = PARAM_REAL, .unit = "Pa s", .scale = 1.0, .def = 0.015,
     .min = 0.0, .max = 10.0, .flags = PARAM_MIN_EXCL, .offset = FP(viscosity),
     .doc = "oil dynamic viscosity, mu (Table 1)"},
    {.key = "n_valves", .type = PARAM_INT, .unit = "1", .scale = 1.0, .def = 2, .min = 1,
     .max = 8, .offset = FP(n_valves), .doc = "valves per cylinder, n_v (Table 1)"},
    {.key = "c_fr", .type = PARAM_REAL, .unit = "1", .scale = 1.0, .def = 0.5, .min = 0.0,
     .max = 10.0, .flags = PARAM_FIT, .offset = FP(c_fr),
     .doc = "transient friction increase constant of (R8) (Table 1)"},
    {.key = "transient", .type = PARAM_BOOL, .unit = "-", .scale = 1.0, .def = 1, .min = 0,
     .max = 1, .offset = FP(transient),
     .doc = "apply the transient correction of eq. 8 (Rakopoulos et al., SAE 2004)"},
    {.key = "omega_floor_rad_s", .type = PARAM_REAL, .unit = "rad/s", .scale = 1.0, .def = 1.0,
     .min = 0.0, .max = 100.0, .flags = PARAM_MIN_EXCL, .offset = FP(omega_floor),
     .doc = "lower bound of omega in the omega^-0.5 terms 5d, 5f (a tdsim guard, not in the paper)"},
};

const param_section fric_param_section = {
    .name = "friction",
    .doc = "Rezeka-Henein friction torque (per cylinder; the auxiliaries once per engine) and its transient increase (Rakopoulos et al., SAE 2004)",
    .params = fric_params_desc,
    .n = sizeof fric_params_desc / sizeof fric_params_desc[0],
    .validate = NULL, /* single-key ranges cover every constraint (n_valves >= 1, widths > 0) */
};

void fric_torque(const fric_params *p, const kin_geom *g, const kin_state *k, double p_gas,
                 double omega, fric_terms *out)
{
    const double D = g->bore, r = g->r, mu = p->viscosity;
    const double aw = fabs(omega);
    const double inv_sqrt_w = 1.0 / sqrt(fmax(aw, p->omega_floor));
    const double aR1 = fabs(k->R1);
    const double rR1 = r * aR1;       /* |dx/dphi|, m/rad */
    const double cp = rR1 * aw;       /* |piston speed|, m/s */
    const double pload = p->ring_pressure + p_gas;
    const double ring_w = p->n_oil * sqrt(p->w_oil) + 0.4 * p->n_comp * sqrt(p->w_comp);

    out->t[0] = p->c[0] * sqrt(mu * cp * pload) * D * rR1 * ring_w;
    out->t[1] =
        p->c[1] * TD_PI * D * p->n_comp * p->w_comp * pload * (1.0 - fabs(k->sin_phi)) * rR1;
    out->t[2] = p->c[2] * (mu * cp / p->film) * D * p->skirt_len * rR1;
    out->t[3] = p->c[3] * p->n_valves * p->spring_force * rR1 * inv_sqrt_w;
    out->t[4] = 0; /* T5, the auxiliaries, is the engine's: fric_aux_torque */
    out->t[5] =
        p->c[5] * (TD_PI / 4) * D * D * p->r_journal * p_gas * fabs(k->cos_phi) * inv_sqrt_w;
    out->total = out->t[0] + out->t[1] + out->t[2] + out->t[3] + out->t[4] + out->t[5];
}

double fric_aux_torque(const fric_params *p, double omega)
{
    return p->c[4] * p->viscosity * fabs(omega);
}

double fric_chen_flynn_fmep(const fric_params *p, double p_max, double c_m)
{
    return p->cf_a + p->cf_b * p_max + c_m * (p->cf_c + p->cf_d * c_m);
}

double fric_chen_flynn_torque(const kin_geom *g, const kin_state *k, double fmep)
{
    return fmep * g->area * fabs(k->dx) / 4.0;
}

double fric_transient_factor(const fric_params *p, double eps, double eps_max)
{
    if (!p->transient || !(eps_max > 0))
        return 1.0;
    return 1.0 + p->c_fr * fabs(eps) / eps_max;
}
