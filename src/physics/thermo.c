/* thermo_: NASA 7-coefficient species properties, the air/products two-component mixture and
 * the fuel.
 *
 * Equations (NASA 7-term form, McBride, Gordon & Reno, NASA TM-4513, 1993):
 *   cp/R   = a1 + a2 T + a3 T^2 + a4 T^3 + a5 T^4
 *   h/(RT) = a1 + a2 T/2 + a3 T^2/3 + a4 T^3/4 + a5 T^4/5 + a6/T
 *   s/R    = a1 ln T + a2 T + a3 T^2/2 + a4 T^3/3 + a5 T^4/4 + a7        (at 1 bar)
 * Mixture per kg: the coefficients weighted by Y_i/M_i (exact for ideal-gas mixtures).
 * Mixing entropy: s = sum Y_i/M_i [s_i(T) - R_u ln(x_i p / p_ref)].
 * Viscosity: Sutherland's law for air, mu = 1.458e-6 T^1.5 / (T + 110.4) (White, Viscous Fluid
 * Flow, 1991); conductivity k = mu cp / Pr.
 * Fuel C_x H_y O_z: M_f = x M_C + y M_H + z M_O, O2 demand x + y/4 - z/2 per mol, products
 * x CO2 + y/2 H2O + the air's N2; stoichiometric air-fuel ratio (demand / 0.21) M_air / M_f.
 * For z = 0 every expression reduces to the hydrocarbon's, operation for operation (the terms
 * in z add an exact zero), so C12H26 gives the database it gave before oxygen was a term.
 *
 * Invariant: a thermo_db is immutable after thermo_db_init_fuel; all functions here are pure
 * (thermo_read_nasa7 and thermo_fuel_find read their files).
 */
#include "tdsim/thermo.h"
#include "tdsim/csv.h"
#include "tdsim/text.h"
#include "tdsim/units.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>

/* Standard atomic weights, kg/mol (IUPAC conventional values). */
#define M_O 15.999e-3
#define M_N 14.007e-3
#define M_C 12.011e-3
#define M_H 1.008e-3
#define AIR_X_O2 0.21 /* mole fraction of O2 in dry air, argon lumped into N2 */

static const char *const species_name[THERMO_NSPECIES] = {"O2", "N2", "CO2", "H2O"};
static const double species_M[THERMO_NSPECIES] = {2 * M_O, 2 * M_N, M_C + 2 * M_O, 2 * M_H + M_O};

static const param_desc thermo_desc[] = {
    {.key = "nasa7_file", .type = PARAM_PATH, .unit = "-", .flags = PARAM_REQUIRED,
     .offset = offsetof(thermo_params, nasa7_file),
     .doc = "NASA 7-coefficient data for O2, N2, CO2, H2O (data/thermo/nasa7_gri30.csv)"},
};

const param_section thermo_param_section = {
    .name = "thermo", .doc = "thermodynamic property data",
    .params = thermo_desc, .n = sizeof thermo_desc / sizeof thermo_desc[0],
};

/* The reference fuel (thermo_fuel_reference): the paper's n-dodecane. */
#define REF_NC 12.0
#define REF_NH 26.0
#define REF_LHV 42.5e6     /* J/kg, Rakopoulos et al., SAE 2004 */
#define REF_DENSITY 830.0  /* kg/m^3, diesel fuel at 15 C */
#define REF_EVAP 755.0e3   /* J/kg: latent heat 361 (NIST) + vapour heating to 489 K 394 */
#define REF_T_EVAP 489.0   /* K, n-dodecane normal boiling point (NIST) */

#define FUEL_AUTO (PARAM_AUTO)
static const param_desc fuel_desc[] = {
    {.key = "name", .type = PARAM_STRING, .unit = "-", .def_str = "",
     .offset = offsetof(fuel_params, name),
     .doc = "a fuel of table_file by name (data/fuels/fuels.csv: diesel, fame, hvo, gtl, dme, "
            "n-heptane, n-dodecane); the keys below that are set override its values; empty: "
            "the keys alone, auto ones the paper's n-dodecane"},
    {.key = "table_file", .type = PARAM_PATH, .unit = "-", .def_str = "",
     .offset = offsetof(fuel_params, table_file),
     .doc = "fuel table CSV (name, carbon, hydrogen, oxygen, lhv_MJ_kg, density_kg_m3, "
            "evaporation_kJ_kg, evaporation_T_K, source; data/fuels/fuels.csv and its README)"},
    {.key = "carbon", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = NAN, .min = 0,
     .max = 100, .flags = FUEL_AUTO, .offset = offsetof(fuel_params, carbon),
     .doc = "C atoms per fuel molecule(-equivalent) (auto: the named fuel's, else 12, "
            "n-dodecane)"},
    {.key = "hydrogen", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = NAN, .min = 0,
     .max = 200, .flags = FUEL_AUTO, .offset = offsetof(fuel_params, hydrogen),
     .doc = "H atoms per fuel molecule(-equivalent) (auto: the named fuel's, else 26)"},
    {.key = "oxygen", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = NAN, .min = 0,
     .max = 100, .flags = FUEL_AUTO, .offset = offsetof(fuel_params, oxygen),
     .doc = "O atoms per fuel molecule(-equivalent) (auto: the named fuel's, else 0)"},
    {.key = "lhv_MJ_kg", .type = PARAM_REAL, .unit = "MJ/kg", .scale = TD_MJ, .def = NAN, .min = 0,
     .max = 200, .flags = PARAM_MIN_EXCL | FUEL_AUTO, .offset = offsetof(fuel_params, lhv),
     .doc = "lower heating value at constant pressure, liquid fuel at 298.15 K (auto: the named "
            "fuel's, else Rakopoulos et al.'s 42.5 for dodecane); the chambers release it at "
            "constant volume (thermo.h)"},
    {.key = "density_kg_m3", .type = PARAM_REAL, .unit = "kg/m^3", .scale = 1, .def = NAN,
     .min = 0, .max = 2000, .flags = PARAM_MIN_EXCL | FUEL_AUTO,
     .offset = offsetof(fuel_params, density),
     .doc = "liquid fuel density (auto: the named fuel's, else 830, diesel fuel at 15 C)"},
    {.key = "evaporation_kJ_kg", .type = PARAM_REAL, .unit = "kJ/kg", .scale = TD_KJ, .def = NAN,
     .min = 0, .max = 5000, .flags = FUEL_AUTO, .offset = offsetof(fuel_params, evaporation),
     .doc = "enthalpy that prepares 1 kg of fuel: liquid at 298.15 K to vapour at evaporation_T_K "
            "(auto: the named fuel's, else 755 for n-dodecane: latent heat 61.5 kJ/mol = 361 "
            "kJ/kg at 298.15 K, NIST Chemistry WebBook, + 394 kJ/kg heating the vapour to 489 K, "
            "C12H26 polynomial of data/thermo/nasa7_gri30.csv); taken from the gas where the "
            "fuel is prepared"},
    {.key = "evaporation_T_K", .type = PARAM_REAL, .unit = "K", .scale = 1, .def = NAN,
     .min = 250, .max = 1500, .flags = FUEL_AUTO, .offset = offsetof(fuel_params, T_evaporation),
     .doc = "temperature of the prepared vapour (auto: the named fuel's, else 489, the n-dodecane "
            "normal boiling point, NIST)"},
};

const param_section fuel_param_section = {
    .name = "fuel",
    .doc = "the fuel: composition C/H/O, heating value, density, evaporation; by name from a table "
           "or by its keys (thermo.h)",
    .params = fuel_desc,
    .n = sizeof fuel_desc / sizeof fuel_desc[0],
};

td_status thermo_read_nasa7(const char *path, thermo_nasa7 sp[THERMO_NSPECIES], td_error *err)
{
    csv_table t;
    td_status st = csv_read(path, &t, err);
    if (st)
        return st;
    static const char *const cols[] = {"species", "range", "T_low_K", "T_high_K", "a1", "a2",
                                       "a3",      "a4",    "a5",      "a6",       "a7"};
    int c[11];
    for (int k = 0; k < 11; k++)
        if ((st = csv_require_col(&t, cols[k], &c[k], err)))
            goto out;
    int have[THERMO_NSPECIES][2] = {{0}};
    for (size_t r = 0; r < t.nrows; r++) {
        const char *name = csv_cell(&t, r, c[0]);
        int s = -1;
        for (int k = 0; k < THERMO_NSPECIES; k++)
            if (strcmp(name, species_name[k]) == 0)
                s = k;
        if (s < 0)
            continue; /* other species (the fuel) are not needed by the gas model */
        const char *range = csv_cell(&t, r, c[1]);
        int hi;
        if (strcmp(range, "low") == 0)
            hi = 0;
        else if (strcmp(range, "high") == 0)
            hi = 1;
        else {
            char q[256];
            st = td_fail(err, TD_ERR_INPUT, "%s:%d: column 'range': '%s' is not low or high", path,
                         t.line[r], text_escape(q, sizeof q, range));
            goto out;
        }
        if (have[s][hi]) {
            st = td_fail(err, TD_ERR_INPUT, "%s:%d: second %s range for %s", path, t.line[r], range,
                         name);
            goto out;
        }
        double v[9];
        for (int k = 0; k < 9; k++)
            if ((st = csv_double(&t, r, c[k + 2], &v[k], err)))
                goto out;
        if (!(v[0] > 0 && v[1] > v[0])) {
            st = td_fail(err, TD_ERR_INPUT, "%s:%d: %s %s range: T_high_K must exceed T_low_K > 0",
                         path, t.line[r], name, range);
            goto out;
        }
        double *coef = hi ? sp[s].b : sp[s].a;
        memcpy(coef, v + 2, 7 * sizeof *coef);
        if (hi) {
            sp[s].T_mid = v[0];
            sp[s].T_high = v[1];
        } else {
            sp[s].T_low = v[0];
            if (!have[s][1])
                sp[s].T_mid = v[1];
        }
        have[s][hi] = 1;
    }
    for (int s = 0; s < THERMO_NSPECIES; s++) {
        if (!have[s][0] || !have[s][1]) {
            st = td_fail(err, TD_ERR_INPUT, "%s: species %s needs a low and a high range", path,
                         species_name[s]);
            goto out;
        }
        sp[s].M = species_M[s];
    }
    /* the low range must end where the high range starts */
    for (size_t r = 0; r < t.nrows; r++) {
        const char *name = csv_cell(&t, r, c[0]);
        for (int s = 0; s < THERMO_NSPECIES; s++) {
            if (strcmp(name, species_name[s]) || strcmp(csv_cell(&t, r, c[1]), "low"))
                continue;
            double thigh;
            csv_double(&t, r, c[3], &thigh, NULL);
            if (fabs(thigh - sp[s].T_mid) > 1e-9) {
                st = td_fail(err, TD_ERR_INPUT,
                             "%s:%d: %s low range ends at %g K but the high range starts at %g K",
                             path, t.line[r], name, thigh, sp[s].T_mid);
                goto out;
            }
        }
    }
out:
    csv_free(&t);
    return st;
}

static double poly_cp(const double *a, double T)
{
    return a[0] + T * (a[1] + T * (a[2] + T * (a[3] + T * a[4])));
}

static double poly_h(const double *a, double T) /* h/R, K */
{
    return T * (a[0] + T * (a[1] / 2 + T * (a[2] / 3 + T * (a[3] / 4 + T * a[4] / 5)))) + a[5];
}

/* poly_h with the divided coefficients d[k] = a[k] / (k + 1), k < 4, of blend_init: the same
 * operations on the same values, bit for bit (T a[4] / 5 is divided as there). */
static double poly_h_div(const double *d, const double *a, double T)
{
    return T * (d[0] + T * (d[1] + T * (d[2] + T * (d[3] + T * a[4] / 5)))) + a[5];
}

static double poly_s(const double *a, double T) /* s/R */
{
    return a[0] * log(T) + T * (a[1] + T * (a[2] / 2 + T * (a[3] / 3 + T * a[4] / 4))) + a[6];
}

double thermo_species_cp(const thermo_nasa7 *s, double T)
{
    return THERMO_R_U * poly_cp(T < s->T_mid ? s->a : s->b, T);
}

double thermo_species_h(const thermo_nasa7 *s, double T)
{
    return THERMO_R_U * poly_h(T < s->T_mid ? s->a : s->b, T);
}

double thermo_species_s(const thermo_nasa7 *s, double T)
{
    return THERMO_R_U * poly_s(T < s->T_mid ? s->a : s->b, T);
}

static td_status blend_init(thermo_blend *bl, const thermo_nasa7 sp[], const double Y[],
                            td_error *err)
{
    memset(bl, 0, sizeof *bl);
    bl->T_mid = sp[0].T_mid;
    double nmol = 0; /* mol/kg */
    for (int s = 0; s < THERMO_NSPECIES; s++) {
        if (fabs(sp[s].T_mid - bl->T_mid) > 1e-9)
            return td_fail(err, TD_ERR_INPUT,
                           "thermo: species %s breaks at %g K, others at %g K; a common break "
                           "temperature is required",
                           species_name[s], sp[s].T_mid, bl->T_mid);
        double w = Y[s] / sp[s].M;
        nmol += w;
        for (int k = 0; k < 7; k++) {
            bl->a[k] += w * sp[s].a[k];
            bl->b[k] += w * sp[s].b[k];
        }
    }
    for (int k = 0; k < 4; k++) {
        bl->ha[k] = bl->a[k] / (k + 1);
        bl->hb[k] = bl->b[k] / (k + 1);
    }
    bl->R = THERMO_R_U * nmol;
    bl->M = 1.0 / nmol;
    const double *c = THERMO_T_REF < bl->T_mid ? bl->a : bl->b;
    bl->h_ref = THERMO_R_U * poly_h(c, THERMO_T_REF);
    return TD_OK;
}

/* ---------------------------------------------------------------- the fuel */

void thermo_fuel_reference(thermo_fuel *f)
{
    memset(f, 0, sizeof *f);
    f->nC = REF_NC;
    f->nH = REF_NH;
    f->nO = 0;
    f->lhv = REF_LHV;
    f->density = REF_DENSITY;
    f->h_evap = REF_EVAP;
    f->T_evap = REF_T_EVAP;
}

double thermo_fuel_molar_mass(const thermo_fuel *f)
{
    return f->nC * M_C + f->nH * M_H + f->nO * M_O;
}

double thermo_fuel_o2_demand(const thermo_fuel *f)
{
    return f->nC + f->nH / 4 - f->nO / 2;
}

/* The first problem of a fuel's values: the [fuel] key it belongs to, or NULL; why in buf. */
static const char *fuel_problem(const thermo_fuel *f, char *buf, size_t n)
{
    const double atoms[3] = {f->nC, f->nH, f->nO};
    static const char *const atom_key[3] = {"carbon", "hydrogen", "oxygen"};
    for (int i = 0; i < 3; i++)
        if (!(atoms[i] >= 0 && isfinite(atoms[i]))) {
            snprintf(buf, n, "%s atoms per molecule must be >= 0, got %g", atom_key[i], atoms[i]);
            return atom_key[i];
        }
    if (!(f->nC + f->nH > 0)) {
        snprintf(buf, n, "the fuel has neither carbon nor hydrogen");
        return "carbon";
    }
    if (!(thermo_fuel_o2_demand(f) > 0)) {
        snprintf(buf, n, "C%gH%gO%g needs no oxygen to burn (x + y/4 - z/2 = %g): it holds more "
                 "oxygen than its products", f->nC, f->nH, f->nO, thermo_fuel_o2_demand(f));
        return "oxygen";
    }
    if (!(f->lhv > 0 && isfinite(f->lhv))) {
        snprintf(buf, n, "lower heating value must be > 0, got %g J/kg", f->lhv);
        return "lhv_MJ_kg";
    }
    if (!(f->density > 0 && isfinite(f->density))) {
        snprintf(buf, n, "density must be > 0, got %g kg/m^3", f->density);
        return "density_kg_m3";
    }
    if (!(f->h_evap >= 0 && isfinite(f->h_evap))) {
        snprintf(buf, n, "evaporation enthalpy must be >= 0, got %g J/kg", f->h_evap);
        return "evaporation_kJ_kg";
    }
    if (!(f->T_evap > 0 && isfinite(f->T_evap))) {
        snprintf(buf, n, "evaporation temperature must be > 0, got %g K", f->T_evap);
        return "evaporation_T_K";
    }
    return NULL;
}

td_status thermo_fuel_check(const thermo_fuel *f, td_error *err)
{
    char why[256];
    if (fuel_problem(f, why, sizeof why))
        return td_fail(err, TD_ERR_INPUT, "fuel: %s", why);
    return TD_OK;
}

/* The columns of a fuel table, in the order of their fields. */
enum { FT_NAME = 0, FT_C, FT_H, FT_O, FT_LHV, FT_RHO, FT_EVAP, FT_TEVAP, FT_NCOL };
static const char *const fuel_cols[FT_NCOL] = {
    "name", "carbon", "hydrogen", "oxygen", "lhv_MJ_kg", "density_kg_m3", "evaporation_kJ_kg",
    "evaporation_T_K"};

/* The row named name of a read fuel table into *f; TD_ERR_INPUT (naming the table's fuels) if
 * there is none, *found = 0; a malformed cell fails with its FILE:LINE, *found = 1. */
static td_status fuel_table_lookup(const csv_table *t, const char *name, thermo_fuel *f,
                                   int *found, td_error *err)
{
    *found = 0;
    int c[FT_NCOL];
    for (int k = 0; k < FT_NCOL; k++) {
        td_status st = csv_require_col(t, fuel_cols[k], &c[k], err);
        if (st) {
            *found = 1; /* the table's fault, not the name's */
            return st;
        }
    }
    for (size_t r = 0; r < t->nrows; r++) {
        if (strcasecmp(csv_cell(t, r, c[FT_NAME]), name) != 0)
            continue;
        *found = 1;
        double v[FT_NCOL];
        for (int k = FT_C; k < FT_NCOL; k++) {
            td_status st = csv_double(t, r, c[k], &v[k], err);
            if (st)
                return st;
        }
        memset(f, 0, sizeof *f);
        snprintf(f->name, sizeof f->name, "%s", csv_cell(t, r, c[FT_NAME]));
        f->nC = v[FT_C];
        f->nH = v[FT_H];
        f->nO = v[FT_O];
        f->lhv = v[FT_LHV] * TD_MJ;
        f->density = v[FT_RHO];
        f->h_evap = v[FT_EVAP] * TD_KJ;
        f->T_evap = v[FT_TEVAP];
        char why[256];
        if (fuel_problem(f, why, sizeof why))
            return td_fail(err, TD_ERR_INPUT, "%s:%d: fuel %s: %s", t->path, t->line[r],
                           f->name, why);
        return TD_OK;
    }
    char list[512] = "", q[128];
    size_t len = 0;
    for (size_t r = 0; r < t->nrows && len + 2 < sizeof list; r++)
        len += (size_t)snprintf(list + len, sizeof list - len, "%s%s", r ? ", " : "",
                                text_escape(q, sizeof q, csv_cell(t, r, c[FT_NAME])));
    return td_fail(err, TD_ERR_INPUT, "%s: no fuel '%s' in the table (it has: %s)", t->path,
                   text_escape(q, sizeof q, name), list);
}

td_status thermo_fuel_find(const char *path, const char *name, thermo_fuel *f, td_error *err)
{
    csv_table t;
    td_status st = csv_read(path, &t, err);
    if (st)
        return st;
    int found;
    st = fuel_table_lookup(&t, name, f, &found, err);
    csv_free(&t);
    return st;
}

td_status thermo_fuel_resolve(const fuel_params *p, thermo_fuel *f, const char **key,
                              td_error *err)
{
    const char *k = NULL;
    td_status st = TD_OK;
    if (p->name[0]) {
        if (!p->table_file[0]) {
            k = "name";
            st = td_fail(err, TD_ERR_INPUT, "a fuel by name needs fuel.table_file (the shipped "
                                            "table is data/fuels/fuels.csv)");
        } else {
            csv_table t;
            st = csv_read(p->table_file, &t, err);
            if (st) {
                k = "table_file";
            } else {
                int found;
                st = fuel_table_lookup(&t, p->name, f, &found, err);
                k = found ? "table_file" : "name";
                csv_free(&t);
            }
        }
    } else {
        thermo_fuel_reference(f);
    }
    if (!st) { /* the keys that are set, over the table's values */
        if (!isnan(p->carbon))
            f->nC = p->carbon;
        if (!isnan(p->hydrogen))
            f->nH = p->hydrogen;
        if (!isnan(p->oxygen))
            f->nO = p->oxygen;
        if (!isnan(p->lhv))
            f->lhv = p->lhv;
        if (!isnan(p->density))
            f->density = p->density;
        if (!isnan(p->evaporation))
            f->h_evap = p->evaporation;
        if (!isnan(p->T_evaporation))
            f->T_evap = p->T_evaporation;
        char why[256];
        if ((k = fuel_problem(f, why, sizeof why)))
            st = td_fail(err, TD_ERR_INPUT, "%s", why);
        else if (f->density < THERMO_LIQUID_DENSITY_MIN) {
            k = isnan(p->density) ? "name" : "density_kg_m3";
            st = td_fail(err, TD_ERR_INPUT,
                         "%s is a gas (%g kg/m^3): the [fuel] is the injected liquid; a gas goes "
                         "in with the air as effects.fumigated_fuel", f->name[0] ? f->name : "the fuel",
                         f->density);
        }
    }
    if (key)
        *key = st ? k : NULL;
    return st;
}

static int same_value(double a, double b)
{
    return a == b || (isnan(a) && isnan(b));
}

int thermo_fuel_params_same(const fuel_params *a, const fuel_params *b)
{
    return strcmp(a->name, b->name) == 0 && strcmp(a->table_file, b->table_file) == 0 &&
           same_value(a->carbon, b->carbon) && same_value(a->hydrogen, b->hydrogen) &&
           same_value(a->oxygen, b->oxygen) && same_value(a->lhv, b->lhv) &&
           same_value(a->density, b->density) && same_value(a->evaporation, b->evaporation) &&
           same_value(a->T_evaporation, b->T_evaporation);
}

/* ---------------------------------------------------------------- the database */

td_status thermo_db_init_fuel(thermo_db *db, const thermo_nasa7 sp[THERMO_NSPECIES],
                              const thermo_fuel *f, td_error *err)
{
    td_status st = thermo_fuel_check(f, err);
    if (st)
        return st;
    const double nC = f->nC, nH = f->nH, nO = f->nO, lhv = f->lhv;
    memset(db, 0, sizeof *db);
    memcpy(db->sp, sp, THERMO_NSPECIES * sizeof *sp);
    db->fuel = *f;
    db->fuel_nC = nC;
    db->fuel_nH = nH;
    db->fuel_nO = nO;
    db->fuel_M = thermo_fuel_molar_mass(f);
    db->o2_per_fuel = thermo_fuel_o2_demand(f);
    db->lhv_p = lhv;
    /* constant volume: + (n_CO2 + n_H2O - n_O2) R_u T0 / M_f, the mole increase y/4 + z/2 per
     * mol of liquid fuel (thermo.h) */
    db->lhv = lhv + (nH / 4 + nO / 2) * THERMO_R_U * THERMO_T_REF / db->fuel_M;

    /* air by mole: 0.21 O2, 0.79 N2 */
    double xn2 = 1 - AIR_X_O2;
    double mair = AIR_X_O2 * sp[THERMO_O2].M + xn2 * sp[THERMO_N2].M; /* kg per mol air */
    db->Y_air[THERMO_O2] = AIR_X_O2 * sp[THERMO_O2].M / mair;
    db->Y_air[THERMO_N2] = xn2 * sp[THERMO_N2].M / mair;

    /* stoichiometric products per mol fuel: its C and H burned with the air's O2 (the fuel's
     * own O counted), the air's N2 */
    double mol_air = db->o2_per_fuel / AIR_X_O2;
    double m_air = mol_air * mair;
    db->afr_stoich = m_air / db->fuel_M;
    double m_co2 = nC * sp[THERMO_CO2].M;
    double m_h2o = nH / 2 * sp[THERMO_H2O].M;
    double m_n2 = mol_air * xn2 * sp[THERMO_N2].M;
    double m_prod = m_co2 + m_h2o + m_n2; /* = m_air + fuel_M within rounding of atomic weights */
    db->Y_prod[THERMO_CO2] = m_co2 / m_prod;
    db->Y_prod[THERMO_H2O] = m_h2o / m_prod;
    db->Y_prod[THERMO_N2] = m_n2 / m_prod;
    db->o2_consumed_per_fuel = db->o2_per_fuel * sp[THERMO_O2].M / db->fuel_M;

    st = blend_init(&db->air, sp, db->Y_air, err);
    if (!st)
        st = blend_init(&db->prod, sp, db->Y_prod, err);
    return st;
}

td_status thermo_db_load_fuel(thermo_db *db, const char *nasa7_path, const thermo_fuel *f,
                              td_error *err)
{
    thermo_nasa7 sp[THERMO_NSPECIES];
    memset(sp, 0, sizeof sp);
    td_status st = thermo_read_nasa7(nasa7_path, sp, err);
    if (st)
        return st;
    return thermo_db_init_fuel(db, sp, f, err);
}

td_status thermo_db_init(thermo_db *db, const thermo_nasa7 sp[THERMO_NSPECIES], double nC,
                         double nH, double lhv, td_error *err)
{
    if (!(nC > 0 && nH > 0))
        return td_fail(err, TD_ERR_INPUT, "thermo: fuel C%gH%g is not a hydrocarbon", nC, nH);
    if (!(lhv > 0 && isfinite(lhv)))
        return td_fail(err, TD_ERR_INPUT, "thermo: lower heating value must be > 0, got %g", lhv);
    thermo_fuel f;
    thermo_fuel_reference(&f);
    f.nC = nC;
    f.nH = nH;
    f.lhv = lhv;
    return thermo_db_init_fuel(db, sp, &f, err);
}

td_status thermo_db_load(thermo_db *db, const char *nasa7_path, double lhv, td_error *err)
{
    thermo_fuel f;
    thermo_fuel_reference(&f);
    f.lhv = lhv;
    return thermo_db_load_fuel(db, nasa7_path, &f, err);
}

void thermo_props_eval(const thermo_db *db, double F, double T, thermo_props *out)
{
    const int hi = T >= db->air.T_mid;
    const double *ca = hi ? db->air.b : db->air.a;
    const double *cb = hi ? db->prod.b : db->prod.a;
    const double *da = hi ? db->air.hb : db->air.ha;
    const double *dbb = hi ? db->prod.hb : db->prod.ha;
    /* the two pseudo-species at T, then the blend (linear in F) */
    const double cpa = poly_cp(ca, T), cpb = poly_cp(cb, T);
    const double ha = THERMO_R_U * poly_h_div(da, ca, T) - db->air.h_ref;
    const double hb = THERMO_R_U * poly_h_div(dbb, cb, T) - db->prod.h_ref;
    const double g = 1 - F;
    const double R = g * db->air.R + F * db->prod.R;
    const double cp = THERMO_R_U * (g * cpa + F * cpb);
    const double dT0 = T - THERMO_T_REF;
    const double hs = g * ha + F * hb; /* h(T) - h(T_ref) */
    out->R = R;
    out->cp = cp;
    out->cv = cp - R;
    out->u_s = hs - R * dT0;
    out->h = out->u_s + R * T;
    out->gamma = cp / (cp - R);
    out->du_dF = (hb - ha) - (db->prod.R - db->air.R) * dT0;
    out->dh_dF = out->du_dF + (db->prod.R - db->air.R) * T;
}

double thermo_R(const thermo_db *db, double F)
{
    return (1 - F) * db->air.R + F * db->prod.R;
}

double thermo_u_s(const thermo_db *db, double F, double T)
{
    thermo_props p;
    thermo_props_eval(db, F, T, &p);
    return p.u_s;
}

td_status thermo_T_from_u(const thermo_db *db, double F, double u_s, double T_guess, double tol_K,
                          double *T, td_error *err)
{
    double x = T_guess > 100 ? T_guess : 300;
    for (int it = 0; it < 50; it++) {
        thermo_props p;
        thermo_props_eval(db, F, x, &p);
        double dx = (u_s - p.u_s) / p.cv;
        x += dx;
        if (x < 50)
            x = 50;
        if (fabs(dx) < tol_K) {
            *T = x;
            return TD_OK;
        }
    }
    return td_fail(err, TD_ERR_PHYSICS, "thermo: no temperature for u_s = %g J/kg (F = %g)", u_s, F);
}

td_status thermo_T_from_h(const thermo_db *db, double F, double h_s, double T_guess, double tol_K,
                          int max_iter, double *T, td_error *err)
{
    double x = T_guess > 100 ? T_guess : 300;
    for (int it = 0; it < max_iter; it++) {
        thermo_props p;
        thermo_props_eval(db, F, x, &p);
        double dx = (h_s - p.h) / p.cp;
        x += dx;
        if (x < 50)
            x = 50;
        if (fabs(dx) < tol_K) {
            *T = x;
            return TD_OK;
        }
    }
    return td_fail(err, TD_ERR_PHYSICS,
                   "thermo: no temperature for h_s = %g J/kg (F = %g) in %d iterations", h_s, F,
                   max_iter);
}

void thermo_mass_fractions(const thermo_db *db, double F, double Y[THERMO_NSPECIES])
{
    for (int s = 0; s < THERMO_NSPECIES; s++)
        Y[s] = (1 - F) * db->Y_air[s] + F * db->Y_prod[s];
}

double thermo_x_o2(const thermo_db *db, double F)
{
    /* x_O2 = (Y_O2 / M_O2) / (1/M_mix), with 1/M_mix = R / R_u */
    double y = (1 - F) * db->Y_air[THERMO_O2];
    return y / db->sp[THERMO_O2].M * THERMO_R_U / thermo_R(db, F);
}

double thermo_s(const thermo_db *db, double F, double T, double p)
{
    double Y[THERMO_NSPECIES];
    thermo_mass_fractions(db, F, Y);
    double nmol = 0;
    for (int s = 0; s < THERMO_NSPECIES; s++)
        nmol += Y[s] / db->sp[s].M;
    double sum = 0;
    for (int s = 0; s < THERMO_NSPECIES; s++) {
        if (Y[s] <= 0)
            continue;
        double n = Y[s] / db->sp[s].M;
        double x = n / nmol;
        sum += n * (thermo_species_s(&db->sp[s], T) - THERMO_R_U * log(x * p / THERMO_P_REF));
    }
    return sum;
}

double thermo_fuel_evaporation(const thermo_db *db, double h_evap, double T_evap)
{
    return h_evap - THERMO_R_U / db->fuel_M * T_evap;
}

double thermo_viscosity(double T)
{
    return 1.458e-6 * T * sqrt(T) / (T + 110.4);
}

double thermo_conductivity(double T, double cp, double prandtl)
{
    return thermo_viscosity(T) * cp / prandtl;
}
