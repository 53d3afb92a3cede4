/* flow_: the compressible orifice against the textbook choked mass flux and the isentropic
 * subsonic formula (Heywood 1988, App. C) by hand; reverse flow as the negative of the mirrored
 * case with the upstream state; the regularisation near equal pressures continuous with a
 * continuous slope; the quadratic restriction against dp = k mdot^2 / rho and its
 * regularisation. */
#include "tdtest.h"

#include "tdsim/flow.h"

#define PI_LIN 0.98 /* the solver's default orifice_pi_lin */

/* Exhaust gas at 3.137 bar, 873.6 K, R = 289.3 J/(kg K), gamma = 1.3537 through
 * C_d A = 2.385 cm^2.  pi* = (2/(g+1))^(g/(g-1)) = 0.536206766866.
 *  choked (1.0137 bar downstream, pi = 0.3231):
 *    mdot = A p sqrt(g/(R T)) (2/(g+1))^((g+1)/(2(g-1))) = 0.100722485291 kg/s
 *  subsonic (2.4385 bar, pi = 0.777335033471):
 *    mdot = A p / sqrt(R T) sqrt(2g/(g-1) (pi^(2/g) - pi^((g+1)/g))) = 0.0862723592216 kg/s
 * What could be wrong: the choke test at the wrong pressure ratio, R T under the root left
 * out, the exponents of pi swapped, the flow depending on the downstream pressure when choked.
 * Tolerance 1e-10 (a few pows). */
static void test_orifice_by_hand(void **state)
{
    (void)state;
    const double A = 2.385e-4, p = 3.137e5, T = 873.6, R = 289.3, g = 1.3537;
    assert_rel(flow_orifice(A, p, T, R, g, 1.0137e5, 341.7, 287.1, 1.3985, PI_LIN),
               0.100722485291, 1e-10);
    /* still choked, same flow, at any lower downstream pressure, also just below pi*, where
     * the subsonic formula would be low by 0.64 % (0.9 pi*) and 6.4e-5 (0.99 pi*) */
    const double fr[] = {0.5, 0.9, 0.99, 1 - 1e-6};
    for (int i = 0; i < 4; i++)
        assert_rel(flow_orifice(A, p, T, R, g, fr[i] * p * 0.536206766866, 341.7, 287.1, 1.3985,
                                PI_LIN),
                   0.100722485291, 1e-10);
    assert_rel(flow_orifice(A, p, T, R, g, 2.4385e5, 341.7, 287.1, 1.3985, PI_LIN),
               0.0862723592216, 1e-10);
    /* Psi is continuous at pi* (its slope is zero there, so the two sides agree to 2nd order) */
    const double ps = 0.536206766866;
    assert_rel(flow_psi(ps * (1 - 1e-9), g), flow_psi(ps * (1 + 1e-9), g), 1e-12);
    assert_true(flow_orifice(0, p, T, R, g, 1.0137e5, 341.7, 287.1, 1.3985, PI_LIN) == 0);
}

/* Reverse flow: swapping the two sides negates the flow exactly, the upstream side's state is
 * used and the downstream side's temperature and gas do not matter.  What could be wrong: the
 * downstream density used for backflow, a sign lost in one branch only. */
static void test_orifice_reverse(void **state)
{
    (void)state;
    const double A = 2.385e-4;
    const double hot[] = {3.137e5, 873.6, 289.3, 1.3537};
    const double pb[] = {1.0137e5, 2.4385e5, 3.0913e5}; /* choked, subsonic, regularised */
    for (int i = 0; i < 3; i++) {
        const double fwd = flow_orifice(A, hot[0], hot[1], hot[2], hot[3], pb[i], 341.7, 287.1,
                                        1.3985, PI_LIN);
        const double rev = flow_orifice(A, pb[i], 341.7, 287.1, 1.3985, hot[0], hot[1], hot[2],
                                        hot[3], PI_LIN);
        assert_true(fwd > 0);
        assert_true(rev == -fwd);
        const double other = flow_orifice(A, hot[0], hot[1], hot[2], hot[3], pb[i], 913.6, 275.3,
                                          1.2713, PI_LIN);
        assert_true(other == fwd);
    }
}

/* Near equal pressures the flow is the odd cubic of flow.h: continuous at pi_lin, with the
 * same slope on both sides, zero at equal pressures and linear in the pressure difference as
 * it vanishes (a finite derivative for the integrator).  Slopes from one-sided differences of
 * 1e-7 in pi: the curvature makes them differ by ~f'' d ~ 1e-7/(1 - pi_lin) = 5e-6 relative,
 * so 1e-4 separates a C1 join from a C0 one (whose slopes would differ by tens of percent). */
static void test_orifice_regularisation(void **state)
{
    (void)state;
    const double A = 2.385e-4, p = 3.137e5, T = 873.6, R = 289.3, g = 1.3537;
#define F(pi) flow_orifice(A, p, T, R, g, (pi) * p, 341.7, 287.1, 1.3985, PI_LIN)
    const double d = 1e-7;
    assert_rel(F(PI_LIN * (1 + 1e-12)), F(PI_LIN * (1 - 1e-12)), 1e-9);
    const double s_below = (F(PI_LIN) - F(PI_LIN - d)) / d;
    const double s_above = (F(PI_LIN + d) - F(PI_LIN)) / d;
    assert_rel(s_above, s_below, 1e-4);
    assert_true(F(1.0) == 0);
    assert_rel(F(1 - 2e-7) / F(1 - 1e-7), 2.0, 1e-6);
    /* the cubic stays between zero and the isentropic value it replaces */
    const double pi = 0.99137;
    assert_true(F(pi) > 0 && F(pi) < A * p / sqrt(R * T) * flow_psi(pi, g));
#undef F
}

/* The cubic as flow.h defines it, formed the long way: Psi_e = Psi(pi_lin) of flow_psi, the
 * normalised slope s = -(1 - pi_lin) Psi'(pi_lin) / Psi_e with Psi' from a central difference
 * of flow_psi (step 1e-6: error ~ Psi''' h^2 / 6 + eps / h ~ 1e-10 relative), b = (s - 1)/2,
 * a = 1 - b.  flow_orifice_reg forms the same cubic from q = pi_lin^(1/gamma) in closed form;
 * they agree to the difference quotient's error (1e-8 leaves room for it; a wrong closed form,
 * e.g. gamma for gamma + 1, moves the slope by percents), for the gammas of air to hot
 * products, at both ends of the cubic and inside it; flow_orifice is flow_orifice_reg. */
static void test_orifice_cubic_closed_form(void **state)
{
    (void)state;
    const double A = 2.385e-4, p = 3.137e5, T = 873.6, R = 289.3, h = 1e-6;
    const double gammas[] = {1.2713, 1.3349, 1.3985};
    const double pis[] = {PI_LIN, 0.98537, 0.99386, 0.999713};
    flow_reg reg;
    flow_reg_init(&reg, PI_LIN);
    for (size_t i = 0; i < sizeof gammas / sizeof gammas[0]; i++) {
        const double g = gammas[i];
        const double psi_e = flow_psi(PI_LIN, g);
        const double dpsi = (flow_psi(PI_LIN + h, g) - flow_psi(PI_LIN - h, g)) / (2 * h);
        const double s = -(1 - PI_LIN) * dpsi / psi_e;
        const double b = (s - 1) / 2, a = 1 - b;
        for (size_t j = 0; j < sizeof pis / sizeof pis[0]; j++) {
            const double x = (1 - pis[j]) / (1 - PI_LIN);
            const double want = A * p / sqrt(R * T) * psi_e * x * (a + b * x * x);
            const double got = flow_orifice_reg(A, p, T, R, g, pis[j] * p, 341.7, 287.1, 1.3985,
                                                &reg);
            assert_rel(got, want, 1e-8);
            assert_true(got == flow_orifice(A, p, T, R, g, pis[j] * p, 341.7, 287.1, 1.3985,
                                            PI_LIN));
        }
    }
}

/* Quadratic restriction: k = dp_ref rho_ref / mdot_ref^2 = 2500 * 1.185 / 0.45^2 =
 * 14629.6296296 1/m^4; at 3.137 kPa and 2.385 kg/m^3 upstream mdot = sqrt(rho dp / k) =
 * 0.715129650988 kg/s, so that k mdot^2 / rho = dp; reversed, the other side's density and a
 * negative flow.  Below dp_lin = 20 Pa the odd cubic: at 7.37 Pa (x = 0.3685)
 * sqrt(rho dp_lin/k) x (1.25 - 0.25 x^2) = 0.025587752423 kg/s, continuous and C1 at dp_lin.
 * What could be wrong: rho dividing instead of multiplying, the downstream density used,
 * the regularisation's join.  Tolerance 1e-11; the slope check as for the orifice. */
static void test_quadratic(void **state)
{
    (void)state;
    const double k = flow_quadratic_k(2500, 0.45, 1.185);
    assert_rel(k, 14629.6296296, 1e-11);
    const double m = flow_quadratic(k, 1.0437e5 + 3137, 2.385, 1.0437e5, 1.137, 20);
    assert_rel(m, 0.715129650988, 1e-11);
    assert_rel(k * m * m / 2.385, 3137, 1e-12);
    const double r = flow_quadratic(k, 1.0437e5, 1.137, 1.0437e5 + 3137, 2.385, 20);
    assert_true(r == -m);
    assert_rel(flow_quadratic(k, 1.0437e5 + 3137, 1.137, 1.0437e5, 2.385, 20),
               sqrt(1.137 * 3137 / k), 1e-12);
    assert_rel(flow_quadratic(k, 1.0437e5 + 7.37, 2.385, 1.0437e5, 2.385, 20), 0.025587752423,
               1e-10);
    assert_true(flow_quadratic(k, 1.0437e5, 2.385, 1.0437e5, 2.385, 20) == 0);
#define Q(dp) flow_quadratic(k, 1.0437e5 + (dp), 2.385, 1.0437e5, 2.385, 20)
    assert_rel(Q(20 * (1 + 1e-12)), Q(20 * (1 - 1e-12)), 1e-9);
    const double d = 1e-5;
    assert_rel((Q(20 + d) - Q(20)) / d, (Q(20) - Q(20 - d)) / d, 1e-4);
    assert_rel((Q(20 + d) - Q(20)) / d, Q(20) / (2 * 20), 1e-4); /* d sqrt(dp)/d dp */
    assert_rel(Q(-7.37), -Q(7.37), 1e-10);
#undef Q
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_orifice_by_hand),
        cmocka_unit_test(test_orifice_reverse),
        cmocka_unit_test(test_orifice_regularisation),
        cmocka_unit_test(test_orifice_cubic_closed_form),
        cmocka_unit_test(test_quadratic),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
