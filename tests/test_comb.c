/* comb_: Whitehouse-Way preparation and reaction rates (R1, R2 of Rakopoulos, Giakoumis,
 * Hountalas & Rakopoulos, SAE 2004: kg of fuel per deg CA, O2 partial pressure in bar, speed in
 * rpm) against hand evaluations, with the per-degree to per-radian conversion checked on its
 * own; the Arrhenius ratio between two temperatures; zero rates when nothing is left; the
 * Mi < Mu clamp; Hiroyasu's SMD (R3: um from MPa, kg/m^3, mm^3) by hand and its exponents;
 * the K1 ~ SMD^-2 scaling; the IDI main chamber's burning jet (mixing frequency, the fuel and the
 * oxygen limit) by hand. */
#include "tdtest.h"

#include "tdsim/comb.h"
#include "tdsim/params.h"
#include "tdsim/units.h"

#define DEG_PER_RAD 57.29577951308232 /* 180/pi, written out: the conversion under test */

/* The [combustion] defaults as an IDI engine resolves them (k1 and k2 are auto: the chamber
 * type's, comb_resolve). */
static comb_params defaults(void)
{
    td_params P;
    td_params_defaults(&P);
    comb_params c;
    comb_resolve(&P.comb, 0, &c);
    return c;
}

/* R1 with Whitehouse & Way's exponents x = 0.5, y = 0.4 (the code's fast path):
 * K1 = 0.00837, Mi = 61.7 mg, Mu = 23.85 mg, po = 13.73 bar:
 *   P = 0.00837 sqrt(6.17e-5 * 2.385e-5) 13.73^0.4 = 9.15546584042e-7 kg/deg
 *     = 5.24569552132e-5 kg/rad.
 * What could be wrong: the rate returned per degree (57 times too small per radian) or
 * converted twice, po left in Pa (100 000^0.4 = 100 times too large), the exponents swapped
 * between Mi and Mu.  Tolerance 1e-11: double rounding of a few products and one pow. */
static void test_prep_rate_by_hand(void **state)
{
    (void)state;
    const comb_params p = defaults();
    assert_true(p.x == 0.5 && p.y == 0.4);
    const double P = comb_prep_rate(&p, 0.00837, 6.17e-5, 2.385e-5, 13.73 * TD_BAR);
    assert_rel(P * TD_DEG, 9.15546584042e-7, 1e-11);    /* kg per degree, as R1 is written */
    assert_rel(P, 9.15546584042e-7 * DEG_PER_RAD, 1e-11); /* kg per radian, as returned */
    assert_rel(P, 5.24569552132e-5, 1e-11);

    /* the general path (other exponents): x = 0.37, y = 0.58 gives
     * 0.00837 (6.17e-5)^0.63 (2.385e-5)^0.37 13.73^0.58 = 1.66006359169e-6 kg/deg */
    comb_params q = p;
    q.x = 0.37, q.y = 0.58;
    const double Q = comb_prep_rate(&q, 0.00837, 6.17e-5, 2.385e-5, 13.73 * TD_BAR);
    assert_rel(Q * TD_DEG, 1.66006359169e-6, 1e-11);
}

/* R2: K2 = 1.137e6, act = 7800 K, X = Mp - Mb = 3.71 mg, po = 8.27 bar, 1137.4 rpm, 1483.7 K:
 *   R = 1.137e6 * 8.27 / (1137.4 sqrt(1483.7)) exp(-7800/1483.7) 3.71e-6 = 4.14870131198e-6
 * kg/deg.  What could be wrong: N taken in rad/s (9.55 times too large a rate), sqrt(T)
 * dropped, the per-degree result not converted.  Tolerance 1e-11 as above. */
static void test_react_rate_by_hand(void **state)
{
    (void)state;
    const double R =
        comb_react_rate(1.137e6, 7800, 3.71e-6, 8.27 * TD_BAR, 1137.4 * TD_RPM, 1483.7);
    assert_rel(R * TD_DEG, 4.14870131198e-6, 1e-11);
    assert_rel(R, 4.14870131198e-6 * DEG_PER_RAD, 1e-11);
}

/* The temperature dependence alone: rate(T1)/rate(T2) = sqrt(T2/T1) exp(-act/T1 + act/T2),
 * at T1 = 913.6 K, T2 = 1742.9 K, act = 7800 K: 0.0237684303215 (hand), for a second act as
 * well (the ratio must not depend on K2, X, po or N).  What could be wrong: exp(+act/T), T
 * instead of sqrt(T), the wrong temperature in one factor.  Tolerance 1e-11. */
static void test_arrhenius_ratio(void **state)
{
    (void)state;
    const double w = 1137.4 * TD_RPM;
    const double r1 = comb_react_rate(1.137e6, 7800, 3.71e-6, 8.27 * TD_BAR, w, 913.6);
    const double r2 = comb_react_rate(1.137e6, 7800, 3.71e-6, 8.27 * TD_BAR, w, 1742.9);
    assert_rel(r1 / r2, 0.0237684303215, 1e-11);
    const double act = 3137.0;
    const double s1 = comb_react_rate(2.385e5, act, 1.9e-6, 11.3 * TD_BAR, 1.37 * w, 913.6);
    const double s2 = comb_react_rate(2.385e5, act, 1.9e-6, 11.3 * TD_BAR, 1.37 * w, 1742.9);
    assert_rel(s1 / s2, sqrt(1742.9 / 913.6) * exp(-act / 913.6 + act / 1742.9), 1e-12);
}

/* Nothing left, nothing happens: no unprepared fuel, no prepared-unburned fuel, no oxygen, a
 * stopped engine or T = 0 give exactly zero, never a negative or NaN rate (the invariant stated
 * in comb.c).  Exact comparisons: these are guarded branches, not small numbers. */
static void test_zero_rates(void **state)
{
    (void)state;
    const comb_params p = defaults();
    const double po = 13.73 * TD_BAR, w = 1137.4 * TD_RPM;
    assert_true(comb_prep_rate(&p, 0.00837, 6.17e-5, 0, po) == 0);
    assert_true(comb_prep_rate(&p, 0.00837, 6.17e-5, -1.3e-9, po) == 0);
    assert_true(comb_prep_rate(&p, 0.00837, 6.17e-5, 2.385e-5, 0) == 0);
    assert_true(comb_prep_rate(&p, 0.00837, 0, 0, po) == 0); /* before injection */
    assert_true(comb_react_rate(1.137e6, 7800, 0, po, w, 1483.7) == 0);
    assert_true(comb_react_rate(1.137e6, 7800, -2.7e-10, po, w, 1483.7) == 0);
    assert_true(comb_react_rate(1.137e6, 7800, 3.71e-6, 0, w, 1483.7) == 0);
    assert_true(comb_react_rate(1.137e6, 7800, 3.71e-6, po, 0, 1483.7) == 0);
    assert_true(comb_react_rate(1.137e6, 7800, 3.71e-6, po, w, 0) == 0);
}

/* Mi < Mu cannot happen physically (unprepared fuel is part of the injected fuel), but an
 * integrator's step can produce it; the rate then uses Mi = Mu:  K1 Mu po^y =
 * 0.00837 * 2.385e-5 * 13.73^0.4 = 5.69222497239e-7 kg/deg, the same as at Mi = Mu.
 * What could be wrong: Mi^(1-x) of a smaller Mi lowering the rate, or the clamp applied the
 * other way (Mu cut to Mi).  Tolerance 1e-11. */
static void test_mi_below_mu_clamp(void **state)
{
    (void)state;
    const comb_params p = defaults();
    const double po = 13.73 * TD_BAR;
    const double low = comb_prep_rate(&p, 0.00837, 1.1e-5, 2.385e-5, po);
    assert_rel(low * TD_DEG, 5.69222497239e-7, 1e-11);
    assert_rel(low, comb_prep_rate(&p, 0.00837, 2.385e-5, 2.385e-5, po), 1e-15);
}

/* Hiroyasu's SMD in its published units: dp = 27.35 MPa, rho_g = 18.63 kg/m^3, V = 137.4 mm^3:
 *   SMD = 25.1 * 27.35^-0.135 * 18.63^0.12 * 137.4^0.131 = 43.4696643106 um.
 * The exponents one at a time: doubling dp scales SMD by 2^-0.135 = 0.910669833592; 1.37 times
 * the density by 1.37^0.12 = 1.03849992154; 1.37 times the volume by 1.37^0.131 =
 * 1.04210239569.  Non-positive inputs give 0 (comb_k1 then keeps K1_ref).
 * What could be wrong: an input left in SI (Pa^-0.135 is 6.45 times smaller), the exponents
 * exchanged, the result not returned in metres.  Tolerance 1e-11. */
static void test_smd_by_hand(void **state)
{
    (void)state;
    const double dp = 27.35 * TD_MPA, rho = 18.63, v = 137.4 * TD_MM3;
    const double smd = comb_smd(dp, rho, v);
    assert_rel(smd / TD_UM, 43.4696643106, 1e-11);
    assert_rel(comb_smd(2 * dp, rho, v) / smd, 0.910669833592, 1e-11);
    assert_rel(comb_smd(dp, 1.37 * rho, v) / smd, 1.03849992154, 1e-11);
    assert_rel(comb_smd(dp, rho, 1.37 * v) / smd, 1.04210239569, 1e-11);
    assert_true(comb_smd(0, rho, v) == 0);
    assert_true(comb_smd(dp, 0, v) == 0);
    assert_true(comb_smd(dp, rho, 0) == 0);
    assert_true(comb_smd(-dp, rho, v) == 0);
}

/* K1 = K1_ref (SMD_ref/SMD)^2 (the paper's K1 ~ (1/SMD)^2): defaults K1_ref = 0.008 at
 * 40 um; at the SMD above (43.4697 um) K1 = 0.00677387840926; any two droplet sizes give
 * K1(a)/K1(b) = (b/a)^2; with the correction off, or no SMD yet, K1 = K1_ref; doubling the
 * injection pressure drop raises K1 by 2^0.27 = 1.20580782769.
 * What could be wrong: SMD^-1 or SMD^+2, the ratio inverted, the switch ignored.
 * Tolerance 1e-11 (a division and a square). */
static void test_k1_scaling(void **state)
{
    (void)state;
    comb_params p = defaults();
    assert_true(p.smd_correction == 1);
    assert_rel(p.k1, 0.008, 1e-15);
    assert_rel(p.smd_ref, 40e-6, 1e-15);
    assert_rel(comb_k1(&p, 43.4696643106e-6), 0.00677387840926, 1e-11);
    assert_rel(comb_k1(&p, p.smd_ref), p.k1, 1e-15);
    const double a = 23.85e-6, b = 61.37e-6;
    assert_rel(comb_k1(&p, a) / comb_k1(&p, b), (b / a) * (b / a), 1e-12);
    assert_rel(comb_smd_factor(&p, a), (40.0 / 23.85) * (40.0 / 23.85), 1e-12);
    const double dp = 27.35 * TD_MPA, rho = 18.63, v = 137.4 * TD_MM3;
    assert_rel(comb_k1(&p, comb_smd(2 * dp, rho, v)) / comb_k1(&p, comb_smd(dp, rho, v)),
               1.20580782769, 1e-11);
    assert_true(comb_k1(&p, 0) == p.k1);
    p.smd_correction = 0;
    assert_true(comb_k1(&p, a) == p.k1);
    assert_true(comb_smd_factor(&p, a) == 1);
}

/* The IDI main chamber's jet (comb.h): C_mix = 4 (the default, Magnussen & Hjertager's A), a
 * jet of 87.3 m/s into the main chamber, mean piston speed 7.08 m/s, bore 0.14 m:
 *   omega_mix = 4 sqrt(87.3^2 + 7.08^2) / 0.14 = 2502.47492 1/s (Python, double precision);
 * 2.385 mg unprepared and 1.37 mg prepared fuel: P = omega Mu, R = omega X; with oxygen for only
 * 0.913 mg of fuel, R = omega 0.913 mg (Magnussen's min).  No jet: the piston's turbulence
 * alone.  What could be wrong: the jet speed and the piston speed added linearly, D for the
 * radius, the oxygen limit missing or applied to the preparation.  Tolerance 1e-12. */
static void test_jet_by_hand(void **state)
{
    (void)state;
    comb_params p = defaults();
    assert_rel(p.jet_mixing, 4, 0);
    const double w = comb_jet_frequency(&p, 87.3, 7.08, 0.14);
    assert_rel(w, 2502.47492189, 1e-11);
    assert_rel(comb_jet_frequency(&p, 0, 7.08, 0.14), 4 * 7.08 / 0.14, 1e-15);
    double P, R;
    comb_jet_rates(w, 2.385e-6, 1.37e-6, 5e-5, &P, &R);
    assert_rel(P, 0.00596840268871, 1e-10);
    assert_rel(R, 0.00342839064299, 1e-10);
    comb_jet_rates(w, 2.385e-6, 1.37e-6, 0.913e-6, &P, &R);
    assert_rel(P, 0.00596840268871, 1e-10);
    assert_rel(R, 0.00228475960369, 1e-10);
    /* nothing to prepare or burn, no oxygen: zero rates, never negative */
    comb_jet_rates(w, -1.3e-12, -2.7e-12, 5e-5, &P, &R);
    assert_true(P == 0 && R == 0);
    comb_jet_rates(w, 2.385e-6, 1.37e-6, 0, &P, &R);
    assert_true(R == 0 && P > 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_prep_rate_by_hand),
        cmocka_unit_test(test_react_rate_by_hand),
        cmocka_unit_test(test_arrhenius_ratio),
        cmocka_unit_test(test_zero_rates),
        cmocka_unit_test(test_mi_below_mu_clamp),
        cmocka_unit_test(test_smd_by_hand),
        cmocka_unit_test(test_k1_scaling),
        cmocka_unit_test(test_jet_by_hand),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
