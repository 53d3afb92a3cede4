/* thermo_: the NASA7 species data against an independent fit (Burcat / NASA Glenn table in
 * tests/data/thermo_check_burcat.csv, cp and h - h(298.15) within 0.5 % over 300-3000 K), the
 * air / products blend against a direct species sum, stoichiometry, the heating value at constant
 * volume, the fuel's evaporation energy and the u <-> T inverse. */
#include "tdtest.h"

#include "tdsim/csv.h"
#include "tdsim/pump.h"
#include "tdsim/thermo.h"

#include <string.h>

#define NASA7 "data/thermo/nasa7_gri30.csv"

static void test_against_burcat(void **state)
{
    (void)state;
    td_error err;
    thermo_nasa7 sp[THERMO_NSPECIES];
    memset(sp, 0, sizeof sp);
    assert_ok(thermo_read_nasa7(NASA7, sp, &err), &err);
    csv_table t;
    assert_ok(csv_read("tests/data/thermo_check_burcat.csv", &t, &err), &err);
    int cs, cT, ccp, cdh;
    assert_ok(csv_require_col(&t, "species", &cs, &err), &err);
    assert_ok(csv_require_col(&t, "T_K", &cT, &err), &err);
    assert_ok(csv_require_col(&t, "cp_J_molK", &ccp, &err), &err);
    assert_ok(csv_require_col(&t, "dh_J_mol", &cdh, &err), &err);
    static const char *names[] = {"O2", "N2", "CO2", "H2O"};
    int checked = 0;
    double worst = 0;
    for (size_t r = 0; r < t.nrows; r++) {
        int s = -1;
        for (int k = 0; k < 4; k++)
            if (strcmp(csv_cell(&t, r, cs), names[k]) == 0)
                s = k;
        assert_true(s >= 0);
        double T, cp, dh;
        assert_ok(csv_double(&t, r, cT, &T, &err), &err);
        assert_ok(csv_double(&t, r, ccp, &cp, &err), &err);
        assert_ok(csv_double(&t, r, cdh, &dh, &err), &err);
        double cp_m = thermo_species_cp(&sp[s], T);
        assert_rel(cp_m, cp, 0.005);
        if (fabs((cp_m - cp) / cp) > worst)
            worst = fabs((cp_m - cp) / cp);
        /* at 300 K dh is ~60 J/mol: compare against the enthalpy scale cp*T there */
        double dh_m = thermo_species_h(&sp[s], T) - thermo_species_h(&sp[s], THERMO_T_REF);
        if (T >= 400)
            assert_rel(dh_m, dh, 0.005);
        else
            assert_abs(dh_m, dh, 0.005 * cp * T);
        checked++;
    }
    assert_int_equal(checked, 52);
    csv_free(&t);
}

static void test_blend_equals_species_sum(void **state)
{
    (void)state;
    td_error err;
    thermo_db db;
    assert_ok(thermo_db_load(&db, NASA7, 42.5e6, &err), &err);
    const double Fs[] = {0.0, 0.385, 1.0};
    const double Ts[] = {312.7, 987.3, 1000.0, 1873.9, 2711.4};
    for (size_t i = 0; i < 3; i++)
        for (size_t j = 0; j < 5; j++) {
            double F = Fs[i], T = Ts[j];
            double Y[THERMO_NSPECIES];
            thermo_mass_fractions(&db, F, Y);
            double cp = 0, hs = 0, R = 0;
            for (int s = 0; s < THERMO_NSPECIES; s++) {
                cp += Y[s] * thermo_species_cp(&db.sp[s], T) / db.sp[s].M;
                hs += Y[s] *
                      (thermo_species_h(&db.sp[s], T) - thermo_species_h(&db.sp[s], THERMO_T_REF)) /
                      db.sp[s].M;
                R += Y[s] * THERMO_R_U / db.sp[s].M;
            }
            thermo_props p;
            thermo_props_eval(&db, F, T, &p);
            assert_rel(p.cp, cp, 1e-12);
            assert_rel(p.R, R, 1e-12);
            assert_rel(p.u_s, hs - R * (T - THERMO_T_REF), 1e-11);
            /* the flow enthalpy carries the flow work R T */
            assert_rel(p.h, p.u_s + R * T, 1e-13);
        }
}

static void test_stoichiometry(void **state)
{
    (void)state;
    td_error err;
    thermo_db db;
    assert_ok(thermo_db_load(&db, NASA7, 42.5e6, &err), &err);
    /* C12H26 + 18.5 (O2 + 3.762 N2): AFR_st = 18.5 * 137.38 / 170.34 = 14.92 */
    assert_rel(db.afr_stoich, 14.92, 0.002);
    assert_rel(db.o2_per_fuel, 18.5, 1e-12);
    assert_rel(db.fuel_M, 0.170338, 1e-4);
    /* element balance: products mass = air + fuel per kg fuel (to atomic-weight rounding) */
    double Yo2 = db.Y_air[THERMO_O2];
    assert_rel(Yo2, 0.2329, 0.001);
    assert_abs(db.Y_prod[THERMO_O2], 0.0, 0.0);
    double sumY = 0;
    for (int s = 0; s < THERMO_NSPECIES; s++)
        sumY += db.Y_prod[s];
    assert_rel(sumY, 1.0, 1e-14);
    /* CO2 in products: 12 * 44.009 / (2541.6 + 170.34) */
    assert_rel(db.Y_prod[THERMO_CO2], 12 * 44.009 / (2541.6 + 170.34), 0.002);
    /* O2 mole fraction of air and of a half-burned gas */
    assert_rel(thermo_x_o2(&db, 0.0), 0.21, 1e-12);
    assert_true(thermo_x_o2(&db, 0.5) < 0.105 + 0.005 && thermo_x_o2(&db, 0.5) > 0.095);
    assert_abs(thermo_x_o2(&db, 1.0), 0.0, 1e-15);
}

/* The chambers release the heating value at constant volume: the published LHV (constant
 * pressure, liquid fuel) plus the pV the extra product moles would do, dn R_u T0 / M_f with
 * dn = 12 + 13 - 18.5 = 6.5 mol per mol of C12H26.  Checked by hand and against the mixture
 * model itself: per kg of fuel, (1 + AFR) kg of products replace AFR kg of air, and their pV at
 * T0 differs by ((1 + AFR) R_prod - AFR R_air) T0 (tolerance 1e-3: the products' mass equals
 * air + fuel only to the rounding of the atomic weights). */
static void test_lhv_constant_volume(void **state)
{
    (void)state;
    td_error err;
    thermo_db db;
    assert_ok(thermo_db_load(&db, NASA7, 43.17e6, &err), &err);
    assert_rel(db.lhv_p, 43.17e6, 1e-15);
    const double hand = 6.5 * 8.314462618 * 298.15 / 0.170338; /* 94,598 J/kg */
    assert_rel(db.lhv - db.lhv_p, hand, 1e-4);
    const double pv = ((1 + db.afr_stoich) * db.prod.R - db.afr_stoich * db.air.R) * 298.15;
    assert_rel(db.lhv - db.lhv_p, pv, 1e-3);
    /* 0.22 % of the paper's 42.5 MJ/kg */
    assert_rel(hand / 42.5e6, 0.00223, 0.01);
}

/* The [fuel] default (the reference fuel's) evaporation enthalpy: n-dodecane's latent heat at 298.15 K (61.5 kJ/mol,
 * NIST) plus heating the vapour to its boiling point, 489 K, recomputed here from the C12H26
 * rows of the shipped NASA7 file (h/R = a1 T + a2 T^2/2 + ... + a6); tolerance 0.5 kJ/kg, the
 * rounding of the default.  And what the gas gives per kg: that enthalpy less R_f T_e. */
static void test_fuel_evaporation(void **state)
{
    (void)state;
    td_error err;
    csv_table t;
    assert_ok(csv_read(NASA7, &t, &err), &err);
    int cs, cr, ca[6];
    assert_ok(csv_require_col(&t, "species", &cs, &err), &err);
    assert_ok(csv_require_col(&t, "range", &cr, &err), &err);
    const char *names[6] = {"a1", "a2", "a3", "a4", "a5", "a6"};
    for (int i = 0; i < 6; i++)
        assert_ok(csv_require_col(&t, names[i], &ca[i], &err), &err);
    double a[6] = {0};
    int found = 0;
    for (size_t r = 0; r < t.nrows; r++)
        if (strcmp(csv_cell(&t, r, cs), "C12H26") == 0 && strcmp(csv_cell(&t, r, cr), "low") == 0) {
            for (int i = 0; i < 6; i++)
                assert_ok(csv_double(&t, r, ca[i], &a[i], &err), &err);
            found = 1;
        }
    csv_free(&t);
    assert_true(found);
    const double R = 8.314462618, M = 0.170338;
    double h[2];
    const double T[2] = {298.15, 489.0};
    for (int j = 0; j < 2; j++)
        h[j] = R * (T[j] * (a[0] + T[j] * (a[1] / 2 + T[j] * (a[2] / 3 + T[j] * (a[3] / 4 + T[j] * a[4] / 5)))) + a[5]);
    const double heat_vapour = (h[1] - h[0]) / M;  /* 394.0 kJ/kg */
    const double latent = 61.5e3 / M;              /* 361.0 kJ/kg */
    /* the [fuel] keys default to auto: without a fuel name, the reference fuel's values */
    thermo_fuel ref;
    thermo_fuel_reference(&ref);
    const double def = ref.h_evap, Te = ref.T_evap;
    assert_rel(Te, 489.0, 0);
    assert_abs(def, latent + heat_vapour, 500);
    thermo_db db;
    assert_ok(thermo_db_load(&db, NASA7, 42.5e6, &err), &err);
    assert_rel(thermo_fuel_evaporation(&db, 754.8e3, 489.0), 754.8e3 - R / M * 489.0, 1e-4);
}

static void test_T_from_u(void **state)
{
    (void)state;
    td_error err;
    thermo_db db;
    assert_ok(thermo_db_load(&db, NASA7, 42.5e6, &err), &err);
    const double Ts[] = {287.4, 655.1, 999.9, 1000.1, 2385.0};
    for (size_t j = 0; j < 5; j++) {
        double u = thermo_u_s(&db, 0.62, Ts[j]);
        double T;
        assert_ok(thermo_T_from_u(&db, 0.62, u, 800, 1e-10, &T, &err), &err);
        assert_rel(T, Ts[j], 1e-11);
    }
    /* sensible energies vanish at the reference temperature */
    assert_abs(thermo_u_s(&db, 0.3, THERMO_T_REF), 0.0, 1e-6);
}

static void test_bad_files(void **state)
{
    (void)state;
    td_error err;
    thermo_nasa7 sp[THERMO_NSPECIES];
    const char *path = "build/test_thermo_bad.csv";
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs("species,range,T_low_K,T_high_K,a1,a2,a3,a4,a5,a6,a7\n"
          "O2,low,200,1000,3.7,-0.003,9.8e-06,-9.7e-09,3.2e-12,-1063.9,x3.6\n",
          f);
    fclose(f);
    assert_int_equal(thermo_read_nasa7(path, sp, &err), TD_ERR_INPUT);
    assert_non_null(strstr(err.msg, "test_thermo_bad.csv:2: column 'a7'"));
    f = fopen(path, "w");
    fputs("species,range,T_low_K,T_high_K,a1,a2,a3,a4,a5,a6,a7\n"
          "O2,low,200,1000,3.7,-0.003,9.8e-06,-9.7e-09,3.2e-12,-1063.9,3.6\n",
          f);
    fclose(f);
    assert_int_equal(thermo_read_nasa7(path, sp, &err), TD_ERR_INPUT);
    assert_non_null(strstr(err.msg, "needs a low and a high range"));
    remove(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_against_burcat),
        cmocka_unit_test(test_blend_equals_species_sum),
        cmocka_unit_test(test_stoichiometry),
        cmocka_unit_test(test_lhv_constant_volume),
        cmocka_unit_test(test_fuel_evaporation),
        cmocka_unit_test(test_T_from_u),
        cmocka_unit_test(test_bad_files),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
