/* The parametric studies of Rakopoulos et al., SAE 2004 (Figs. 1, 4-11) run as sweeps, and the paper's findings as
 * assertions on the simulated numbers.  Each test states the proxy it uses for the paper's
 * words.  Findings the model does not reproduce are not asserted here (README, "Studies").
 * The sweeps run once (in the group set-up) into build/studies/<study>/. */
#include "tdtest.h"

#include "tdcase.h"
#include "tdsim/csv.h"
#include "tdsim/sweep.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const studies[] = {"load_type",        "load_time",      "turbo_inertia",
                                      "faulty_pump",      "wall_temperature", "exhaust_volume",
                                      "exhaust_layout",   "aftercooler"};
#define NSTUDY (sizeof studies / sizeof studies[0])

static int setup(void **state)
{
    (void)state;
    for (size_t i = 0; i < NSTUDY; i++) {
        char path[256], out[256];
        snprintf(path, sizeof path, "cases/study_%s.ini", studies[i]);
        snprintf(out, sizeof out, "build/studies/%s", studies[i]);
        sweep_options o = {.out_dir = out, .jobs = 0};
        sweep_outcome r;
        td_error err;
        if (tdcase_sweep(path, &o, &r, &err)) {
            fprintf(stderr, "%s: %s\n", path, err.msg);
            return -1;
        }
        if (r.failed) {
            fprintf(stderr, "%s: %d variants failed\n", path, r.failed);
            return -1;
        }
    }
    return 0;
}

/* A column of a variant's summary row (sweep_summary.csv). */
static double summary(const char *study, const char *label, const char *col)
{
    char path[256];
    snprintf(path, sizeof path, "build/studies/%s/sweep_summary.csv", study);
    csv_table t;
    td_error err;
    if (csv_read(path, &t, &err))
        fail_msg("%s", err.msg);
    int cl, cc;
    if (csv_require_col(&t, "label", &cl, &err) || csv_require_col(&t, col, &cc, &err))
        fail_msg("%s", err.msg);
    double v = NAN;
    for (size_t r = 0; r < t.nrows; r++)
        if (strcmp(csv_cell(&t, r, cl), label) == 0) {
            const char *s = csv_cell(&t, r, cc);
            if (strcmp(s, "stalled") == 0 || strcmp(s, "ok") == 0)
                v = strcmp(s, "stalled") == 0;
            else if (csv_parse_double(s, &v) != 0)
                v = NAN;
        }
    csv_free(&t);
    if (isnan(v) && strcmp(col, "recovery_time_s") != 0)
        fail_msg("%s: no %s for %s", path, col, label);
    return v;
}

/* A cycles.csv column of a variant, into v (at most n cycles); returns the count. */
static int series(const char *study, const char *label, const char *col, double *v, int n)
{
    char path[256];
    snprintf(path, sizeof path, "build/studies/%s/%s/cycles.csv", study, label);
    csv_table t;
    td_error err;
    if (csv_read(path, &t, &err))
        fail_msg("%s", err.msg);
    int c;
    if (csv_require_col(&t, col, &c, &err))
        fail_msg("%s", err.msg);
    int k = 0;
    for (size_t r = 0; r < t.nrows && k < n; r++, k++)
        if (csv_double(&t, r, c, &v[k], &err))
            fail_msg("%s", err.msg);
    csv_free(&t);
    return k;
}

#define S(study, label, col) summary(study, label, col)

/* Fig. 4: speed-dependent loads reach equilibrium faster and with less droop than rigid load.
 * Proxy: max droop and recovery time ordered rigid > linear > quadratic; final droop likewise. */
static void test_load_type(void **state)
{
    (void)state;
    const char *st = "load_type";
    const double dr = S(st, "rigid", "droop_max_pct"), dl = S(st, "linear", "droop_max_pct"),
                 dq = S(st, "quadratic", "droop_max_pct");
    const double rr = S(st, "rigid", "recovery_time_s"), rl = S(st, "linear", "recovery_time_s"),
                 rq = S(st, "quadratic", "recovery_time_s");
    print_message("max droop rigid %.2f / linear %.2f / quadratic %.2f %%; recovery %.2f / %.2f / "
                  "%.2f s\n", dr, dl, dq, rr, rl, rq);
    assert_true(dr > dl && dl > dq);
    assert_true(rr > rl && rl > rq);
    assert_true(S(st, "rigid", "droop_final_pct") > S(st, "quadratic", "droop_final_pct"));
}

/* Fig. 4: the 900 % rigid step drives the rack to its full-load stop (~17 cycles in the paper)
 * and the engine stalls.  Proxy: status stalled; the rack reached its stop between cycles 8 and
 * 30, before the stall. */
static void test_rigid_900_stalls(void **state)
{
    (void)state;
    const char *st = "load_type";
    const double stalled = S(st, "rigid_900pct", "status");
    const double stop = S(st, "rigid_900pct", "rack_stop_cycle");
    const double stall = S(st, "rigid_900pct", "stall_cycle");
    print_message("900 %% rigid: rack at its stop in cycle %.0f, stall in cycle %.0f\n", stop, stall);
    assert_true(stalled == 1);
    assert_between(stop, 8, 30);
    assert_true(stall > stop);
}

/* Fig. 5: instant application gives the largest maximum droop and the earliest speed minimum
 * (~10th cycle against ~35th for 3 s); the final droop is nearly the same for all.  Proxy: max
 * droop and minimum cycle ordered instant < 1.3 s < 3 s, instant's minimum by cycle 12, 3 s's
 * after cycle 25, final droops within 0.1 percentage point. */
static void test_load_time(void **state)
{
    (void)state;
    const char *st = "load_time";
    const double di = S(st, "instant", "droop_max_pct"), dn = S(st, "1.3s", "droop_max_pct"),
                 d3 = S(st, "3s", "droop_max_pct");
    const double ci = S(st, "instant", "speed_min_cycle"), cn = S(st, "1.3s", "speed_min_cycle"),
                 c3 = S(st, "3s", "speed_min_cycle");
    const double fi = S(st, "instant", "droop_final_pct"), fn = S(st, "1.3s", "droop_final_pct"),
                 f3 = S(st, "3s", "droop_final_pct");
    print_message("max droop %.2f / %.2f / %.2f %%, minimum at cycle %.0f / %.0f / %.0f, final "
                  "droop %.3f / %.3f / %.3f %%\n", di, dn, d3, ci, cn, c3, fi, fn, f3);
    assert_true(di > dn && dn > d3);
    assert_true(ci < cn && cn < c3);
    assert_true(ci <= 12 && c3 >= 25);
    assert_abs(fi, fn, 0.1);
    assert_abs(f3, fn, 0.1);
}

/* Fig. 6: x10 turbocharger inertia gives a clearly slower boost and turbocharger speed rise,
 * with small differences in engine speed.  Proxy: at cycle 20 the x10 turbocharger has gained
 * less than half the speed of the nominal one, and its boost is lower; the engine speed differs
 * far less than the turbocharger speed: the relative difference of the lowest engine speeds is
 * under a tenth of the relative difference of the turbocharger speeds at cycle 20.  (The max
 * droops differ by 1.4 percentage points here, 5.0 against 3.7 %: at 10 % load this engine's
 * turbocharger idles at 23,300 rpm and a ten times heavier rotor needs ten times the energy to
 * spool up; the paper's unpublished maps may idle it faster.  README, "Studies".) */
static void test_turbo_inertia(void **state)
{
    (void)state;
    const char *st = "turbo_inertia";
    double nom[40], big[40], bn[40], bb[40];
    series(st, "nominal", "tc_rpm", nom, 40);
    series(st, "ten_times", "tc_rpm", big, 40);
    series(st, "nominal", "boost_bar", bn, 40);
    series(st, "ten_times", "boost_bar", bb, 40);
    const double gn = nom[19] - nom[0], gb = big[19] - big[0];
    print_message("turbocharger speed gain by cycle 20: nominal %.0f rpm, x10 %.0f rpm; boost "
                  "%.3f / %.3f bar\n", gn, gb, bn[19], bb[19]);
    assert_true(gb < 0.5 * gn);
    assert_true(bb[19] < bn[19]);
    const double d5 = S(st, "one_fifth", "droop_max_pct"), d1 = S(st, "nominal", "droop_max_pct"),
                 d10 = S(st, "ten_times", "droop_max_pct");
    const double n1 = S(st, "nominal", "speed_min_rpm"), n10 = S(st, "ten_times", "speed_min_rpm");
    const double dn = fabs(n10 - n1) / n1, dt = fabs(big[19] - nom[19]) / nom[19];
    print_message("max droop 1/5 %.2f, x1 %.2f, x10 %.2f %%; lowest speed differs by %.2f %%, "
                  "turbocharger speed at cycle 20 by %.1f %%\n", d5, d1, d10, 100 * dn, 100 * dt);
    assert_abs(d5, d1, 1.0);
    assert_true(d10 > d1);
    assert_true(dn < 0.1 * dt);
}

/* Fig. 7: cylinder 3 injecting at 200 deg aBDC is motored by the others in the early cycles and
 * the droop grows notably; at 180 deg the effect is smaller.  Proxy: cylinder 3's brake bsfc
 * (fuel / (indicated - friction work)) is negative in cycles 1-3 at 200 deg and positive at
 * 154; the max droop grows by > 0.5 percentage point at 200 deg and lies between at 180. */
static void test_faulty_pump(void **state)
{
    (void)state;
    const char *st = "faulty_pump";
    double b200[5], b154[5];
    series(st, "delayed_200", "bsfc_g_kWh_cyl3", b200, 5);
    series(st, "nominal_154", "bsfc_g_kWh_cyl3", b154, 5);
    print_message("cylinder 3 bsfc, cycles 1-3: %.0f %.0f %.0f g/kWh at 200 deg, %.0f at 154 deg\n",
                  b200[0], b200[1], b200[2], b154[0]);
    for (int i = 0; i < 3; i++) {
        assert_true(b200[i] < 0);
        assert_true(b154[i] > 0);
    }
    const double d154 = S(st, "nominal_154", "droop_max_pct"),
                 d180 = S(st, "delayed_180", "droop_max_pct"),
                 d200 = S(st, "delayed_200", "droop_max_pct");
    print_message("max droop %.2f / %.2f / %.2f %%\n", d154, d180, d200);
    assert_true(d200 > d154 + 0.5);
    assert_true(d180 > d154 && d180 < d200);
}

/* Fig. 8: fixed 400 K and the lagged wall temperature nearly coincide in speed until cycle 15
 * (reproduced; proxy: mean speeds of cycles 1-15 within 0.05 %).  "600 K changes the speed
 * response only slightly": 600 K walls heat the charge at 10 % load (the trapped air falls by
 * ~8 %), the turbocharger starts slower and the end of the ramp runs short of air (the
 * cycle-mean air-fuel ratio falls below stoichiometric), so the max droop does grow, but by
 * less than half a percentage point (0.30 of 3.50 % here; the 200 deg CA faulty pump, which the
 * paper calls a notable increase, adds 0.92).  Until the main chamber's jet burned
 * mixing-controlled (comb.h) the air shortage left much more fuel unburned and the droop grew by
 * 0.9; this test asserted that then.  Asserted now: the mechanism (less air, AFR below
 * stoichiometric, a larger droop), an increase below half a point, and a nearly unaffected
 * final equilibrium (final droops within 0.2). */
static void test_wall_temperature(void **state)
{
    (void)state;
    const char *st = "wall_temperature";
    double a[15], b[15];
    series(st, "fixed_400K", "speed_rpm", a, 15);
    series(st, "lagged_400_500K", "speed_rpm", b, 15);
    double worst = 0;
    for (int i = 0; i < 15; i++)
        if (fabs(a[i] - b[i]) / b[i] > worst)
            worst = fabs(a[i] - b[i]) / b[i];
    print_message("fixed 400 K vs lagged, cycles 1-15: largest speed difference %.4f %%\n",
                  100 * worst);
    assert_true(worst < 5e-4);
    const double d6 = S(st, "fixed_600K", "droop_max_pct"),
                 dl = S(st, "lagged_400_500K", "droop_max_pct");
    double air6[1], airl[1], afr6[40], afrl[40];
    series(st, "fixed_600K", "trapped_air_mg_cyl1", air6, 1);
    series(st, "lagged_400_500K", "trapped_air_mg_cyl1", airl, 1);
    const int n = series(st, "fixed_600K", "afr", afr6, 40);
    series(st, "lagged_400_500K", "afr", afrl, 40);
    double min6 = INFINITY, minl = INFINITY;
    for (int i = 0; i < n; i++) {
        min6 = fmin(min6, afr6[i]);
        minl = fmin(minl, afrl[i]);
    }
    const double afr_stoich = 14.98; /* C12H26 + 18.5 (O2 + 3.76 N2) */
    print_message("max droop lagged %.2f %%, 600 K %.2f %%; trapped air at 10 %% load %.0f / %.0f "
                  "mg; lowest AFR %.1f / %.1f\n", dl, d6, airl[0], air6[0], minl, min6);
    assert_true(air6[0] < 0.95 * airl[0]);
    assert_true(min6 < minl && min6 < afr_stoich);
    assert_true(d6 > dl && d6 < dl + 0.5); /* larger, by less than half a point (above) */
    assert_abs(S(st, "fixed_600K", "droop_final_pct"), S(st, "lagged_400_500K", "droop_final_pct"),
               0.2);
}

/* Fig. 9: a large exhaust manifold slows the turbocharger and the recovery.  Proxy: with the
 * large manifold the turbocharger speed at cycle 30 and the final boost are lower than with the
 * nominal one, and the engine speed is lower in every cycle from 30 on (a slower recovery; the
 * recovery time to 0.5 % of the last cycle does not show it: the large manifold's speed is in
 * that band early, before its slower turbocharger has caught up); the very small manifold's
 * turbocharger is faster. */
static void test_exhaust_volume(void **state)
{
    (void)state;
    const char *st = "exhaust_volume";
    double n[80], l[80], v[80], sn[80], sl[80];
    series(st, "nominal", "tc_rpm", n, 80);
    series(st, "large", "tc_rpm", l, 80);
    series(st, "very_small", "tc_rpm", v, 80);
    const int k = series(st, "nominal", "speed_rpm", sn, 80);
    series(st, "large", "speed_rpm", sl, 80);
    print_message("turbocharger speed at cycle 30: very small %.0f, nominal %.0f, large %.0f rpm; "
                  "engine speed at cycle 80: nominal %.1f, large %.1f rpm\n", v[29], n[29], l[29],
                  sn[k - 1], sl[k - 1]);
    assert_true(l[29] < n[29] && n[29] < v[29]);
    assert_true(S(st, "large", "boost_final_bar") < S(st, "nominal", "boost_final_bar"));
    for (int i = 29; i < k; i++)
        assert_true(sl[i] < sn[i]);
}

/* Fig. 10: the twin entry gives a faster boost response than the single entry.  Proxy: the
 * turbocharger runs faster with the twin entry in every cycle from 8 on, and the boost is
 * higher from cycle 25 on and at the end. */
static void test_exhaust_layout(void **state)
{
    (void)state;
    const char *st = "exhaust_layout";
    double s1[80], t2[80], ws[80], wt[80];
    const int n = series(st, "layout_single", "boost_bar", s1, 80);
    series(st, "layout_twin", "boost_bar", t2, 80);
    series(st, "layout_single", "tc_rpm", ws, 80);
    series(st, "layout_twin", "tc_rpm", wt, 80);
    print_message("boost at cycle 30: single %.4f, twin %.4f bar; final %.4f / %.4f; turbocharger "
                  "at cycle 15: %.0f / %.0f rpm\n", s1[29], t2[29], s1[n - 1], t2[n - 1], ws[14],
                  wt[14]);
    for (int i = 7; i < n; i++)
        assert_true(wt[i] > ws[i]);
    for (int i = 24; i < n; i++)
        assert_true(t2[i] > s1[i]);
}

/* Fig. 11: the aftercooler effectiveness barely changes the speed response.  Proxy: max droops
 * of low and high effectiveness within 0.1 percentage point, final speeds within 0.1 %. */
static void test_aftercooler(void **state)
{
    (void)state;
    const char *st = "aftercooler";
    const double lo = S(st, "low", "droop_max_pct"), hi = S(st, "high", "droop_max_pct");
    print_message("max droop low %.3f / high %.3f %%\n", lo, hi);
    assert_abs(lo, hi, 0.1);
    assert_rel(S(st, "low", "speed_final_rpm"), S(st, "high", "speed_final_rpm"), 1e-3);
}

/* Fig. 1: during the nominal step the first and the last cylinder in firing order receive
 * different fuel in the same cycle (up to ~10 % in the paper).  Proxy: the largest difference
 * during the ramp exceeds 5 % and never exceeds 25 %. */
static void test_first_last_cylinder(void **state)
{
    (void)state;
    double f1[30], f4[30];
    /* cylinder 1 fires first, cylinder 4 last (1-5-3-6-2-4) */
    const int n = series("load_time", "1.3s", "fuel_mg_cyl1", f1, 30);
    series("load_time", "1.3s", "fuel_mg_cyl4", f4, 30);
    double worst = 0;
    for (int i = 0; i < n; i++)
        if (f4[i] / f1[i] - 1 > worst)
            worst = f4[i] / f1[i] - 1;
    print_message("largest first/last cylinder fuel difference in a cycle: %.1f %%\n", 100 * worst);
    assert_true(worst > 0.05 && worst < 0.25);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_load_type),        cmocka_unit_test(test_rigid_900_stalls),
        cmocka_unit_test(test_load_time),        cmocka_unit_test(test_turbo_inertia),
        cmocka_unit_test(test_faulty_pump),      cmocka_unit_test(test_wall_temperature),
        cmocka_unit_test(test_exhaust_volume),   cmocka_unit_test(test_exhaust_layout),
        cmocka_unit_test(test_aftercooler),      cmocka_unit_test(test_first_last_cylinder),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
