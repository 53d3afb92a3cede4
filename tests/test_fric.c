/* fric_: the [friction] table againstTable 1 of Rakopoulos et al., SAE 2004, each Rezeka-Henein term (Rakopoulos et al.
 * eqs. 5a-5f) against a hand calculation from the printed formula with literal Table 1 numbers,
 * analytic facts (zeros, symmetries, scalings), the omega guard, the transient factor of eq. 8
 * and the cycle-mean friction mean effective pressure of a six-cylinder motoring trace. */
#include "tdtest.h"

#include "tdsim/fric.h"
#include "tdsim/kin.h"
#include "tdsim/units.h"

#include <string.h>

/* The defaults of the registry table stored in SI, as param_set_defaults does (done here by
 * hand from the descriptors so that the test depends on fric_ and kin_ only). */
static void fill_defaults(fric_params *p)
{
    memset(p, 0, sizeof *p);
    const param_section *s = &fric_param_section;
    for (size_t i = 0; i < s->n; i++) {
        const param_desc *d = &s->params[i];
        char *field = (char *)p + d->offset;
        if (d->type == PARAM_REAL) {
            double v = d->def * d->scale;
            memcpy(field, &v, sizeof v);
        } else if (d->type == PARAM_INT || d->type == PARAM_BOOL || d->type == PARAM_ENUM) {
            int v = (int)d->def;
            memcpy(field, &v, sizeof v);
        } else {
            fail_msg("friction.%s: unexpected parameter type %d", d->key, (int)d->type);
        }
    }
}

/* MWM TbRHS 518S: bore 140 mm, stroke 180 mm (Table 2 of Rakopoulos et al., SAE 2004), rod 350 mm. */
static kin_geom mwm_geom(void)
{
    kin_geom g = {.bore = 0.140, .stroke = 0.180, .rod = 0.350, .cr = 17.7};
    assert_int_equal(kin_geom_init(&g), 0);
    return g;
}

static void eval(const fric_params *p, const kin_geom *g, double phi, double pg, double omega,
                 fric_terms *t)
{
    kin_state k;
    kin_eval(g, phi, &k);
    fric_torque(p, g, &k, pg, omega, t);
}

static void test_section_table(void **state)
{
    (void)state;
    const param_section *s = &fric_param_section;
    assert_string_equal(s->name, "friction");
    assert_int_equal(s->n, 25);
    for (size_t i = 0; i < s->n; i++) {
        const param_desc *d = &s->params[i];
        assert_non_null(d->key);
        assert_non_null(d->doc);
        assert_non_null(d->unit);
        assert_true(d->offset < sizeof(fric_params));
        for (size_t j = 0; j < i; j++)
            assert_true(strcmp(d->key, s->params[j].key) != 0);
        /* the default lies in the range, with exclusive bounds honoured */
        if (d->flags & PARAM_MIN_EXCL)
            assert_true(d->def > d->min);
        else
            assert_true(d->def >= d->min);
        if (d->flags & PARAM_MAX_EXCL)
            assert_true(d->def < d->max);
        else
            assert_true(d->def <= d->max);
        /* exactly c1..c6, c_fr and Chen-Flynn's A..D are calibration constants */
        int fit = (d->key[0] == 'c' && d->key[1] >= '1' && d->key[1] <= '6' && d->key[2] == 0) ||
                  strcmp(d->key, "c_fr") == 0 || strncmp(d->key, "cf_", 3) == 0;
        assert_int_equal((d->flags & PARAM_FIT) != 0, fit);
        assert_true((d->flags & PARAM_REQUIRED) == 0);
    }
    fric_params p;
    fill_defaults(&p);
    /* Table 1 of Rakopoulos et al., SAE 2004, in SI */
    const double c[6] = {25, 0.197, 0.03, 1.768, 2.149, 0.08};
    for (int i = 0; i < 6; i++)
        assert_rel(p.c[i], c[i], 1e-15);
    assert_int_equal(p.n_oil, 2);
    assert_int_equal(p.n_comp, 3);
    assert_rel(p.w_oil, 6.0e-3, 1e-15);
    assert_rel(p.w_comp, 3.5e-3, 1e-15);
    assert_rel(p.skirt_len, 0.1521, 1e-15);
    assert_rel(p.r_journal, 0.0575, 1e-15);
    assert_rel(p.film, 1.8e-6, 1e-15);
    assert_rel(p.spring_force, 300.0, 1e-15);
    assert_rel(p.ring_pressure, 20000.0, 1e-15);
    assert_rel(p.viscosity, 0.015, 1e-15);
    assert_int_equal(p.n_valves, 2);
    assert_rel(p.c_fr, 0.5, 1e-15);
    assert_int_equal(p.transient, 1);
    assert_rel(p.omega_floor, 1.0, 1e-15);
    assert_int_equal(p.model, FRIC_REZEKA_HENEIN); /* the paper's law unless an engine says */
}

/* The table through the registry: param_set_defaults gives the same block, and the ranges
 * reject what the model cannot take. */
static void test_registry(void **state)
{
    (void)state;
    const param_binding bind[] = {{.sec = &fric_param_section, .offset = 0}};
    fric_params a, b;
    fill_defaults(&a);
    memset(&b, 0x5a, sizeof b); /* every field must be written (padding is not) */
    param_set_defaults(&b, bind, 1);
    for (size_t i = 0; i < fric_param_section.n; i++) {
        const param_desc *d = &fric_param_section.params[i];
        size_t sz = d->type == PARAM_REAL ? sizeof(double) : sizeof(int);
        assert_memory_equal((const char *)&a + d->offset, (const char *)&b + d->offset, sz);
    }
    td_error err;
    const param_binding *pb;
    int cyl;
    const param_desc *d = param_find(bind, 1, "friction", "n_valves", &pb, &cyl);
    assert_non_null(d);
    assert_int_equal(param_set_text(&b, pb, d, cyl, "0", NULL, &err), TD_ERR_INPUT);
    assert_ok(param_set_text(&b, pb, d, cyl, "4", NULL, &err), &err);
    assert_int_equal(b.n_valves, 4);
    d = param_find(bind, 1, "friction", "oil_film_mm", &pb, &cyl);
    assert_non_null(d);
    assert_int_equal(param_set_text(&b, pb, d, cyl, "0", NULL, &err), TD_ERR_INPUT);
    assert_int_equal(param_set_text(&b, pb, d, cyl, "1.8", NULL, &err), TD_ERR_INPUT); /* um */
    assert_ok(param_set_text(&b, pb, d, cyl, "0.0025", NULL, &err), &err);
    assert_rel(b.film, 2.5e-6, 1e-15);
    d = param_find(bind, 1, "friction", "transient", &pb, &cyl);
    assert_non_null(d);
    assert_ok(param_set_text(&b, pb, d, cyl, "off", NULL, &err), &err);
    assert_int_equal(b.transient, 0);
    d = param_find(bind, 1, "friction", "omega_floor_rad_s", &pb, &cyl);
    assert_non_null(d);
    assert_int_equal(param_set_text(&b, pb, d, cyl, "0", NULL, &err), TD_ERR_INPUT);
}

/* Eqs. 5a-5f written out with the literal numbers of Table 1 and the MWM geometry: D = 0.140 m,
 * r = 0.090 m, L = 0.350 m; no fric_ or kin_ code. */
static void hand_terms(double phi_deg, double pg, double rpm, double T[6], double *R1_out)
{
    const double phi = phi_deg * 3.14159265358979323846 / 180.0;
    const double s = sin(phi), c = cos(phi);
    const double lam = 0.090 / 0.350;
    const double R1 = s + lam * s * c / sqrt(1.0 - lam * lam * s * s); /* eq. 6 */
    const double aR1 = fabs(R1);
    const double w = rpm * 2.0 * 3.14159265358979323846 / 60.0;
    /* 5a: c1 [mu r w |R1| (p_r + p_g)]^0.5 D r |R1| (n_o w_o^0.5 + 0.4 n_c w_c^0.5) */
    T[0] = 25.0 * sqrt(0.015 * 0.090 * w * aR1 * (20000.0 + pg)) * 0.140 * 0.090 * aR1 *
           (2.0 * sqrt(0.006) + 0.4 * 3.0 * sqrt(0.0035));
    /* 5b: c2 pi D n_c w_c (p_r + p_g) (1 - |sin phi|) r |R1| */
    T[1] = 0.197 * 3.14159265358979323846 * 0.140 * 3.0 * 0.0035 * (20000.0 + pg) *
           (1.0 - fabs(s)) * 0.090 * aR1;
    /* 5c: c3 (mu r w |R1| / h) D M r |R1| */
    T[2] = 0.03 * (0.015 * 0.090 * w * aR1 / 0.0018e-3) * 0.140 * 0.1521 * 0.090 * aR1;
    /* 5d: c4 n_v N_s r |R1| w^-0.5 */
    T[3] = 1.768 * 2.0 * 300.0 * 0.090 * aR1 / sqrt(w);
    /* 5e: c5 mu w */
    T[4] = 2.149 * 0.015 * w;
    /* 5f: c6 (pi D^2 / 4) r_jb p_g |cos phi| w^-0.5 */
    T[5] = 0.08 * (3.14159265358979323846 * 0.140 * 0.140 / 4.0) * 0.0575 * pg * fabs(c) / sqrt(w);
    *R1_out = R1;
}

static void check_state(double phi_deg, double pg, double rpm, const double anchor[6])
{
    fric_params p;
    fill_defaults(&p);
    kin_geom g = mwm_geom();
    double T[6], R1;
    hand_terms(phi_deg, pg, rpm, T, &R1);
    kin_state k;
    kin_eval(&g, phi_deg * TD_DEG, &k);
    assert_rel(k.R1, R1, 1e-14);
    fric_terms t;
    fric_torque(&p, &g, &k, pg, rpm * TD_RPM, &t);
    double sum = 0;
    for (int i = 0; i < 6; i++) {
        /* T5 (the auxiliaries) is the engine's, not the cylinder's: fric_aux_torque */
        const double ti = i == 4 ? fric_aux_torque(&p, rpm * TD_RPM) : t.t[i];
        assert_rel(ti, T[i], 1e-12);
        /* the same numbers computed independently (Python, double precision) */
        assert_rel(ti, anchor[i], 1e-10);
        if (i != 4)
            sum += T[i];
    }
    assert_true(t.t[4] == 0.0);
    assert_rel(t.total, sum, 1e-12);
}

/* Power stroke: 37.5 deg after firing TDC, 63.7 bar, 1317 rpm. */
static void test_terms_expansion(void **state)
{
    (void)state;
    /* N m: rings viscous, rings mixed, skirt, valve train, auxiliaries, bearings */
    const double anchor[6] = {48.8612346364, 150.352783849, 3.20835700104,
                              5.97120295334, 4.44571960037, 30.472120348};
    check_state(37.5, 63.7e5, 1317.0, anchor);
}

/* 431.2 deg after firing TDC = 71.2 deg after gas-exchange TDC (intake stroke), 1.87 bar. */
static void test_terms_gas_exchange(void **state)
{
    (void)state;
    const double anchor[6] = {14.5512745833, 0.92913962292, 6.27892306106,
                              8.35339599323, 4.44571960037, 0.363372680316};
    check_state(431.2, 1.87e5, 1317.0, anchor);
}

/* Exhaust stroke, 251.3 deg after firing TDC, 2.34 bar: sin, cos and R1 all negative, so
 * every absolute value of eqs. 5 is exercised. */
static void test_terms_exhaust(void **state)
{
    (void)state;
    const double anchor[6] = {12.486485892, 0.951535411314, 4.46712913494,
                              7.04587189077, 4.44571960037, 0.452369754719};
    check_state(251.3, 2.34e5, 1317.0, anchor);
}

static void test_analytic_facts(void **state)
{
    (void)state;
    fric_params p;
    fill_defaults(&p);
    kin_geom g = mwm_geom();
    const double w = 1317.0 * TD_RPM, pg = 63.7e5;
    fric_terms ref, t;
    eval(&p, &g, 37.5 * TD_DEG, pg, w, &ref);

    /* |sin phi| = 1 at 90 and 270 deg: no mixed ring friction; |cos phi| = 0: no bearing load */
    fric_terms t0;
    eval(&p, &g, 0.0, pg, w, &t0);
    assert_true(t0.t[5] > 0);
    const double quarter[2] = {90.0, 270.0};
    for (int i = 0; i < 2; i++) {
        eval(&p, &g, quarter[i] * TD_DEG, pg, w, &t);
        assert_abs(t.t[1], 0.0, 1e-12 * ref.t[1]);
        assert_abs(t.t[5], 0.0, 1e-14 * t0.t[5]);
        assert_true(t.t[0] > 0 && t.t[2] > 0 && t.t[3] > 0);
    }

    /* TDC and BDC: R1 = 0, so the piston terms and the valve train vanish */
    for (int i = 0; i < 4; i++)
        assert_true(t0.t[i] == 0.0);
    const double dead[3] = {180.0, 360.0, 540.0};
    for (int j = 0; j < 3; j++) {
        eval(&p, &g, dead[j] * TD_DEG, pg, w, &t);
        for (int i = 0; i < 4; i++)
            assert_abs(t.t[i], 0.0, 1e-12 * ref.t[i]);
    }

    /* T5 is the engine's: never in a cylinder's terms, and it depends on omega only */
    for (double phi = 0; phi < 720; phi += 7.3) {
        eval(&p, &g, phi * TD_DEG, 1.0e5 + 100.0 * phi * 1.0e3, w, &t);
        assert_true(t.t[4] == 0.0);
    }
    const double aux = fric_aux_torque(&p, w);

    /* speed scalings (above the omega floor): T3, T5 ~ omega, T1 ~ omega^0.5, T4, T6 ~ omega^-0.5,
     * T2 independent of speed */
    const double ks[3] = {2.0, 0.37, 1.9};
    for (int i = 0; i < 3; i++) {
        double kf = ks[i];
        eval(&p, &g, 37.5 * TD_DEG, pg, kf * w, &t);
        assert_rel(t.t[2], kf * ref.t[2], 1e-14);
        assert_rel(fric_aux_torque(&p, kf * w), kf * aux, 1e-14);
        assert_rel(t.t[0], sqrt(kf) * ref.t[0], 1e-14);
        assert_rel(t.t[1], ref.t[1], 1e-15);
        assert_rel(t.t[3], ref.t[3] / sqrt(kf), 1e-14);
        assert_rel(t.t[5], ref.t[5] / sqrt(kf), 1e-14);
    }

    /* doubling the viscosity: T3, T5 x 2, T1 x sqrt 2, the others unchanged */
    fric_params p2 = p;
    p2.viscosity = 2 * p.viscosity;
    eval(&p2, &g, 37.5 * TD_DEG, pg, w, &t);
    assert_rel(t.t[2], 2 * ref.t[2], 1e-15);
    assert_rel(fric_aux_torque(&p2, w), 2 * aux, 1e-15);
    assert_rel(t.t[0], sqrt(2.0) * ref.t[0], 1e-15);
    assert_true(t.t[1] == ref.t[1] && t.t[3] == ref.t[3] && t.t[5] == ref.t[5]);

    /* T6 is linear in the gas pressure */
    eval(&p, &g, 37.5 * TD_DEG, 0.5 * pg, w, &t);
    assert_rel(t.t[5], 0.5 * ref.t[5], 1e-15);
}

static void test_omega_guard(void **state)
{
    (void)state;
    fric_params p;
    fill_defaults(&p);
    p.omega_floor = 2.5;
    kin_geom g = mwm_geom();
    const double phi = 37.5 * TD_DEG, pg = 63.7e5;
    fric_terms t_floor, t;
    eval(&p, &g, phi, pg, 2.5, &t_floor);
    /* stand-still: viscous terms vanish, the omega^-0.5 terms stay at their floor value */
    eval(&p, &g, phi, pg, 0.0, &t);
    assert_true(t.t[0] == 0.0 && t.t[2] == 0.0 && t.t[4] == 0.0);
    assert_true(fric_aux_torque(&p, 0.0) == 0.0);
    assert_true(fric_aux_torque(&p, -150.0) == fric_aux_torque(&p, 150.0));
    assert_rel(t.t[1], t_floor.t[1], 1e-15);
    assert_rel(t.t[3], t_floor.t[3], 1e-15);
    assert_rel(t.t[5], t_floor.t[5], 1e-15);
    assert_true(isfinite(t.total) && t.total > 0);
    eval(&p, &g, phi, pg, 0.3, &t);
    assert_rel(t.t[3], t_floor.t[3], 1e-15);
    assert_rel(t.t[5], t_floor.t[5], 1e-15);
    /* the floor is active below 2.5 rad/s only */
    eval(&p, &g, phi, pg, 4.0, &t);
    assert_rel(t.t[3], t_floor.t[3] * sqrt(2.5 / 4.0), 1e-14);
    /* magnitudes: reversed rotation gives the same terms */
    fric_terms tf, tb;
    eval(&p, &g, phi, pg, 150.0, &tf);
    eval(&p, &g, phi, pg, -150.0, &tb);
    for (int i = 0; i < 6; i++)
        assert_true(tf.t[i] == tb.t[i]);
}

static void test_transient_factor(void **state)
{
    (void)state;
    fric_params p;
    fill_defaults(&p);
    const double expect = 1.0 + 0.5 * 23.9 / 97.44;
    assert_rel(fric_transient_factor(&p, 23.9, 97.44), expect, 1e-15);
    assert_rel(fric_transient_factor(&p, -23.9, 97.44), expect, 1e-15);
    assert_rel(fric_transient_factor(&p, 0.0, 97.44), 1.0, 0.0);
    p.c_fr = 0.8;
    assert_rel(fric_transient_factor(&p, -23.9, 97.44), 1.0 + 0.8 * 23.9 / 97.44, 1e-15);
    /* no correction without a positive eps_max, or when switched off */
    assert_true(fric_transient_factor(&p, 23.9, 0.0) == 1.0);
    assert_true(fric_transient_factor(&p, 23.9, -97.44) == 1.0);
    p.transient = 0;
    assert_true(fric_transient_factor(&p, 23.9, 97.44) == 1.0);
    assert_true(fric_transient_factor(&p, -23.9, 97.44) == 1.0);
}

/* Motoring trace: 1.9 bar outside the closed part, p = 1.9 bar (V_bdc/V)^1.35 from BDC of
 * compression (540 deg) to BDC of expansion (180 deg); 1500 rpm; six cylinders fired 120 deg
 * apart, and the auxiliaries once for the engine; fmep = 4 pi T_mean / V_d,total. */
static void test_cycle_mean_fmep(void **state)
{
    (void)state;
    fric_params p;
    fill_defaults(&p);
    kin_geom g = mwm_geom();
    const double w = 1500.0 * TD_RPM;
    const double v_bdc = g.v_clear + g.v_disp;
    const int n = 2880; /* 0.25 deg */
    double sum = 0, sum_i[6] = {0};
    for (int j = 0; j < n; j++) {
        double theta = 720.0 * (j + 0.5) / n;
        for (int cyl = 0; cyl < 6; cyl++) {
            double phi = fmod(theta - 120.0 * cyl + 720.0, 720.0);
            double pg = 1.9e5;
            if (phi <= 180.0 || phi >= 540.0)
                pg = 1.9e5 * pow(v_bdc / kin_volume(&g, phi * TD_DEG), 1.35);
            fric_terms t;
            eval(&p, &g, phi * TD_DEG, pg, w, &t);
            double s = 0;
            for (int i = 0; i < 6; i++) {
                assert_true(t.t[i] >= 0);
                sum_i[i] += t.t[i];
                s += t.t[i];
            }
            assert_rel(t.total, s, 1e-15);
            sum += t.total;
        }
    }
    const double t_aux = fric_aux_torque(&p, w); /* once per engine, not six times */
    sum += n * t_aux;
    sum_i[4] = n * t_aux;
    const double t_mean = sum / n;
    const double vd_tot = 6 * g.v_disp;
    const double fmep = 4 * TD_PI * t_mean / vd_tot;
    print_message("fric: motoring 1500 rpm, 6 cyl: mean friction torque %.2f N m, fmep %.4f bar\n",
                  t_mean, fmep / TD_BAR);
    print_message("fric: fmep by term (bar): rings viscous %.3f, rings mixed %.3f, skirt %.3f, "
                  "valve train %.3f, auxiliaries %.3f, bearings %.3f\n",
                  4 * TD_PI * sum_i[0] / n / vd_tot / TD_BAR,
                  4 * TD_PI * sum_i[1] / n / vd_tot / TD_BAR,
                  4 * TD_PI * sum_i[2] / n / vd_tot / TD_BAR,
                  4 * TD_PI * sum_i[3] / n / vd_tot / TD_BAR,
                  4 * TD_PI * sum_i[4] / n / vd_tot / TD_BAR,
                  4 * TD_PI * sum_i[5] / n / vd_tot / TD_BAR);
    /* a heavy-duty diesel motoring near rated speed: 0.8-2.5 bar */
    assert_between(fmep / TD_BAR, 0.8, 2.5);
    /* independent Python quadrature of the same trace (0.1 deg midpoint) with T5 in each of the
     * six cylinders gave 1.8848 bar; counting T5 once removes 5 c5 mu w 4 pi / V_d,total =
     * 5 x 2.149 x 0.015 x 157.080 rad/s x 4 pi / (6 x 2.7709e-3 m^3) = 0.19132 bar: 1.6935 bar */
    assert_rel(fmep / TD_BAR, 1.8848 - 0.19132, 1e-3);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_section_table),
        cmocka_unit_test(test_registry),
        cmocka_unit_test(test_terms_expansion),
        cmocka_unit_test(test_terms_gas_exchange),
        cmocka_unit_test(test_terms_exhaust),
        cmocka_unit_test(test_analytic_facts),
        cmocka_unit_test(test_omega_guard),
        cmocka_unit_test(test_transient_factor),
        cmocka_unit_test(test_cycle_mean_fmep),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
