/* pump_ and inj_: the Bosch PE element's delivery, duration, dynamic delay and mean nozzle
 * pressure drop against the formulas of include/tdsim/pump.h evaluated by hand; the static
 * timing as a cylinder-local angle (154 deg after BDC = 26 deg before TDC, as in Rakopoulos,
 * Giakoumis, Hountalas & Rakopoulos, SAE 2004) with a per-cylinder override from the engine
 * file; the injection-rate law: the cumulative fraction by hand, its symmetry, and the rate
 * integrating numerically to the fraction and to the delivered mass. */
#include "tdtest.h"

#include "tdcase.h"
#include "tdsim/inj.h"
#include "tdsim/params.h"
#include "tdsim/pump.h"
#include "tdsim/units.h"

#define ENGINE "data/engines/mwm_tbrhs518s.ini"

/* The [fuel] default density (the reference fuel, thermo_fuel_reference: 830 kg/m^3). */
static double fuel_density(void)
{
    thermo_fuel f;
    thermo_fuel_reference(&f);
    return f.density;
}

/* Midpoint rule for the injection rate of e over [lo, hi] in n steps. */
static double integrate_rate(const inj_event *e, double ramp, double lo, double hi, int n)
{
    const double h = (hi - lo) / n;
    double sum = 0;
    for (int i = 0; i < n; i++) {
        double Mi, rate;
        inj_eval(e, lo + (i + 0.5) * h, ramp, &Mi, &rate);
        sum += rate;
    }
    return sum * h;
}

/* Defaults (12 mm plunger, 0.2192 mm stroke per mm of rack from 1 mm, cam 0.2 mm per pump
 * degree, N_ref 1250 rpm, d1..d3 = -0.159/-0.655/3.61, 0.6 ms, C_d A_n = 0.38 mm^2, fuel
 * 830 kg/m^3) at rack 9.137 mm and 1137.4 rpm (119.108 rad/s), by hand:
 *   A = pi/4 (12 mm)^2 = 113.097 mm^2,  h = 8.137 * 0.2192 = 1.7836304 mm
 *   n = 1137.4/1250 - 1 = -0.09008,  eta_d = 1 + n(d1 + n(d2 + n d3)) = 1.00636906973
 *   V = eta_d A h = 203.008639049 mm^3,  m = 830 V = 168.49717041 mg
 *   duration 2 h / c_cam = 2 * 1.7836304 / 0.2 = 17.836304 deg crank (the pump turns at half
 *   crank speed), delay omega * 0.6 ms = 4.09464 deg
 *   dp = rho/2 (A c_cam (omega/2) / C_d A_n)^2 = 17.1204272681 MPa.
 * What could be wrong: the duration in pump degrees (half the crank angle), the cam rate's
 * mm/deg not converted, omega instead of omega/2 for the pump shaft (dp 4 times too large),
 * the characteristic's polynomial nested wrongly.  Tolerance 1e-10 (a few products). */
static void test_delivery_by_hand(void **state)
{
    (void)state;
    td_params P;
    td_params_defaults(&P);
    pump_delivery d;
    pump_deliver(&P.pump, fuel_density(), 9.137 * TD_MM, 1137.4 * TD_RPM, &d);
    assert_rel(d.volume / TD_MM3, 203.008639049, 1e-10);
    assert_rel(d.mass / TD_MG, 168.49717041, 1e-10);
    assert_rel(d.duration / TD_DEG, 17.836304, 1e-10);
    assert_rel(d.delay / TD_DEG, 4.09464, 1e-10);
    assert_rel(d.dp / TD_MPA, 17.1204272681, 1e-10);
    /* at the reference speed the characteristic is 1: V = A h; full-load stop (12 mm):
     * pi/4 * 144 * 11 * 0.2192 = 272.700295428 mm^3 */
    pump_deliver(&P.pump, fuel_density(), 12 * TD_MM, 1250 * TD_RPM, &d);
    assert_rel(d.volume / TD_MM3, 272.700295428, 1e-10);
}

/* The dynamic quantities scale as the header defines them: the delay angle is omega tau (linear
 * in speed), the pressure drop ~ omega^2, neither depends on the rack; the duration is linear in
 * the effective stroke and independent of speed; mass and dp are proportional to the fuel
 * density.  What could be wrong: delay as a fixed angle, dp from the delivered volume, duration
 * scaled by eta_d, a density constant in place of the [fuel] value.  Tolerance 1e-12. */
static void test_dynamic_scaling(void **state)
{
    (void)state;
    td_params P;
    td_params_defaults(&P);
    pump_delivery a, b, c;
    const double w = 1137.4 * TD_RPM;
    pump_deliver(&P.pump, fuel_density(), 9.137 * TD_MM, w, &a);
    pump_deliver(&P.pump, fuel_density(), 9.137 * TD_MM, 1.237 * w, &b);
    pump_deliver(&P.pump, fuel_density(), 5.385 * TD_MM, w, &c);
    assert_rel(b.delay / a.delay, 1.237, 1e-12);
    assert_rel(b.dp / a.dp, 1.237 * 1.237, 1e-12);
    assert_rel(b.duration, a.duration, 1e-15);
    assert_rel(c.delay, a.delay, 1e-15);
    assert_rel(c.dp, a.dp, 1e-15);
    assert_rel(c.duration / a.duration, (5.385 - 1) / (9.137 - 1), 1e-12);
    /* the mass is the volume times the fuel's density (and dp is proportional to it) */
    pump_deliver(&P.pump, 841.3, 9.137 * TD_MM, w, &b);
    assert_rel(b.volume, a.volume, 1e-15);
    assert_rel(b.mass / a.mass, 841.3 / 830, 1e-12);
    assert_rel(b.dp / a.dp, 841.3 / 830, 1e-12);
    /* each element parameter reaches its quantity: dp ~ (C_d A_n)^-2, V ~ d_pl^2 (and dp ~
     * d_pl^4), duration ~ 1/c_cam (and dp ~ c_cam^2), delay ~ tau */
    pump_params q = P.pump;
    q.nozzle_cdA *= 1.37, q.plunger_d *= 1.113, q.cam_rate *= 0.913, q.delay *= 1.29;
    pump_deliver(&q, fuel_density(), 9.137 * TD_MM, w, &b);
    assert_rel(b.dp / a.dp, pow(1.113, 4) * 0.913 * 0.913 / (1.37 * 1.37), 1e-12);
    assert_rel(b.volume / a.volume, 1.113 * 1.113, 1e-12);
    assert_rel(b.duration / a.duration, 1 / 0.913, 1e-12);
    assert_rel(b.delay / a.delay, 1.29, 1e-12);
}

/* Zero delivery: a rack at or below the zero-delivery position gives no fuel and no duration
 * (never negative); the delivery characteristic is clamped at zero: at 311.7 rpm
 * (n = -0.75064) the cubic is -0.7766, so the element delivers nothing, while the plunger
 * stroke (and so the duration) is unchanged.  Exact comparisons: guarded branches. */
static void test_zero_delivery(void **state)
{
    (void)state;
    td_params P;
    td_params_defaults(&P);
    pump_delivery d;
    pump_deliver(&P.pump, fuel_density(), 0.637 * TD_MM, 1137.4 * TD_RPM, &d);
    assert_true(d.mass == 0 && d.volume == 0 && d.duration == 0);
    pump_deliver(&P.pump, fuel_density(), P.pump.rack_zero, 1137.4 * TD_RPM, &d);
    assert_true(d.mass == 0 && d.duration == 0);
    pump_deliver(&P.pump, fuel_density(), 9.137 * TD_MM, 311.7 * TD_RPM, &d);
    assert_true(d.mass == 0 && d.volume == 0);
    assert_rel(d.duration / TD_DEG, 17.836304, 1e-10);
}

/* Static timing as a local angle: 154 deg after the BDC that precedes firing TDC is 26 deg
 * before TDC (-26 deg); 180 deg aBDC is TDC.  The faulty-pump study's override in the engine
 * file ("static_timing_deg_abdc_cyl3 = 200") moves cylinder 3 only, to 20 deg after TDC.
 * What could be wrong: the BDC taken as the one after TDC (+334 deg), degrees not converted,
 * the per-cylinder element written to the wrong index.  Tolerance 1e-12. */
static void test_static_timing(void **state)
{
    (void)state;
    td_params P;
    td_params_defaults(&P);
    for (int k = 0; k < 6; k++)
        assert_rel(pump_static_local(&P.pump, k) / TD_DEG, -26, 1e-12);
    P.pump.static_timing[4] = 180 * TD_DEG;
    assert_abs(pump_static_local(&P.pump, 4), 0, 1e-15);

    td_error err;
    const char *sets[] = {"pump.static_timing_deg_abdc_cyl3=200"};
    assert_ok(tdcase_load_params(ENGINE, sets, 1, &P, &err), &err);
    for (int k = 0; k < 6; k++)
        assert_rel(pump_static_local(&P.pump, k) / TD_DEG, k == 2 ? 20 : -26, 1e-12);
}

/* The cumulative fraction by hand (ramp a = 0.2385, h = 1/(1 - a) = 1.31319763624):
 *   in the ramp, u = 0.1137:   S = h (u/2 - a/(2 pi) sin(pi u/a)) = 0.024941478421
 *   on the plateau, u = 0.4137: S = h (a/2 + u - a)               = 0.386671043992
 *   in the fall, u = 0.8137:   S = 1 - S(1 - u)                   = 0.909312484643
 * and S(0) = 0, S(1/2) = 1/2, S(1) = 1, clamped outside.  What could be wrong: the ramp's
 * integral (the sin term's factor), h not normalising, the fall mirrored the wrong way.
 * Tolerance 1e-11. */
static void test_fraction_by_hand(void **state)
{
    (void)state;
    const double a = 0.2385;
    assert_rel(inj_fraction(0.1137, a), 0.024941478421, 1e-11);
    assert_rel(inj_fraction(0.4137, a), 0.386671043992, 1e-11);
    assert_rel(inj_fraction(0.8137, a), 0.909312484643, 1e-11);
    assert_true(inj_fraction(0, a) == 0 && inj_fraction(-0.3, a) == 0);
    assert_true(inj_fraction(1, a) == 1 && inj_fraction(1.7, a) == 1);
    assert_rel(inj_fraction(0.5, a), 0.5, 1e-15);
    assert_rel(inj_shape(0.5, a), 1 / (1 - a), 1e-15);
    assert_true(inj_shape(0, a) == 0 && inj_shape(1, a) == 0 && inj_shape(-0.1, a) == 0);
}

/* The shape is the fraction's derivative: its midpoint integral from 0 to u (2e5 steps per
 * unit) equals S(u) at points in the ramp, on the plateau and in the fall, and is 1 over the
 * whole duration, for two ramp widths.  What could be wrong: shape and fraction written
 * separately and disagreeing (the mass burned would not be the mass injected).  Tolerance
 * 1e-8: the midpoint rule's error is h^2/24 max|S'''| ~ 1e-10 * (pi/a)^2. */
static void test_shape_integrates_to_fraction(void **state)
{
    (void)state;
    const double ramps[] = {0.2385, 0.0937};
    const double us[] = {0.0713, 0.2385, 0.4137, 0.7311, 0.9627, 1.0};
    for (int r = 0; r < 2; r++)
        for (int i = 0; i < 6; i++) {
            const int n = (int)(2e5 * us[i]);
            const double h = us[i] / n;
            double sum = 0;
            for (int j = 0; j < n; j++)
                sum += inj_shape((j + 0.5) * h, ramps[r]);
            assert_abs(sum * h, inj_fraction(us[i], ramps[r]), 1e-8);
        }
}

/* An injection from the pump's delivery (rack 9.137 mm, 1137.4 rpm: 168.497 mg over
 * 17.836 deg) in the third cycle (start 37.385 rad): the rate integrated numerically (midpoint,
 * 2e5 steps over the event and 0.05 rad either side) is the injected mass; Mi is 0 before and
 * the mass after; at the middle Mi is half the mass; the rate at the plateau is
 * m / (dur (1 - a)).  What could be wrong: the rate per unit u instead of per radian (a factor
 * dur = 0.311 rad), the event's start not subtracted.  Tolerance 1e-6 relative, as the brief
 * asks (the quadrature is good to ~1e-9). */
static void test_rate_integrates_to_mass(void **state)
{
    (void)state;
    td_params P;
    td_params_defaults(&P);
    pump_delivery d;
    pump_deliver(&P.pump, fuel_density(), 9.137 * TD_MM, 1137.4 * TD_RPM, &d);
    const inj_event e = {.phi_start = 37.385, .dur = d.duration, .mass = d.mass, .dp = d.dp};
    const double a = P.inj.ramp;
    const double m = integrate_rate(&e, a, e.phi_start - 0.05, e.phi_start + e.dur + 0.05, 200000);
    assert_rel(m, d.mass, 1e-6);
    double Mi, rate;
    inj_eval(&e, e.phi_start - 1e-3, a, &Mi, &rate);
    assert_true(Mi == 0 && rate == 0);
    inj_eval(&e, e.phi_start + e.dur + 1e-3, a, &Mi, &rate);
    assert_true(Mi == d.mass && rate == 0);
    inj_eval(&e, e.phi_start + 0.5 * e.dur, a, &Mi, &rate);
    assert_rel(Mi, 0.5 * d.mass, 1e-12);
    assert_rel(rate, d.mass / (d.duration * (1 - a)), 1e-12);
    /* Mi so far equals the integral of the rate so far, at a point in the ramp */
    const double phi = e.phi_start + 0.137 * e.dur;
    inj_eval(&e, phi, a, &Mi, &rate);
    assert_rel(integrate_rate(&e, a, e.phi_start, phi, 50000), Mi, 1e-6);
    /* an empty event contributes nothing */
    const inj_event none = {.phi_start = 37.385, .dur = d.duration, .mass = 0};
    inj_eval(&none, e.phi_start + 0.5 * e.dur, a, &Mi, &rate);
    assert_true(Mi == 0 && rate == 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_delivery_by_hand),
        cmocka_unit_test(test_dynamic_scaling),
        cmocka_unit_test(test_zero_delivery),
        cmocka_unit_test(test_static_timing),
        cmocka_unit_test(test_fraction_by_hand),
        cmocka_unit_test(test_shape_integrates_to_fraction),
        cmocka_unit_test(test_rate_integrates_to_mass),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
