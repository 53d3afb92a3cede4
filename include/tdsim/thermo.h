/* thermo_: species and mixture properties of the engine gases, and the fuel.
 *
 * Species O2, N2, CO2, H2O as ideal gases with NASA 7-coefficient polynomials
 * (data/thermo/nasa7_gri30.csv: GRI-Mech 3.0).  The fuel is described by its composition
 * C_x H_y O_z per molecule (or per molecule-equivalent of a blend: any multiple of the atom
 * numbers describes the same fuel), its lower heating value, liquid density and the enthalpy
 * that vaporises it (thermo_fuel); complete lean combustion
 *     C_x H_y O_z + (x + y/4 - z/2) O2 -> x CO2 + y/2 H2O
 * gives the stoichiometry, the products' composition and the stoichiometric air-fuel ratio.  The
 * reference fuel is the paper's: n-dodecane C12H26, LHV 42.5 MJ/kg (Rakopoulos et al., SAE
 * 2004), C12H26 + 18.5 O2 -> 12 CO2 + 13 H2O.  Other fuels by their keys or by name from a
 * table (data/fuels/fuels.csv, thermo_fuel_find).
 *
 * Composition.  Every gas in the engine is fresh air (21 % O2 / 79 % N2 by mole, argon lumped
 * into N2) plus stoichiometric combustion products of the fuel with air.  One scalar, the
 * burned-gas mass fraction F in [0, 1], therefore carries the four-species composition exactly:
 *     Y_i = (1 - F) Y_i,air + F Y_i,prod .
 * (A fuel's oxygen goes into the products: it lowers the O2 taken from the air, z/2 mol per mol.)
 * Mass-specific properties are linear in the Y_i, so a mixture is evaluated as a blend of two
 * pseudo-species "air" and "prod" whose NASA coefficients are the Y_i/M_i weighted sums of the
 * species coefficients (Biteus 2004, "control volume with two components, air and exhaust").
 *
 * Energy reference.  Sensible internal energy u_s(T) = [h(T) - h(T0)] - R (T - T0), zero at
 * T0 = 298.15 K; the chemical energy enters the chamber balances as the heating value at
 * constant volume times the burned fuel mass.  A lower heating value as published (42.5 MJ/kg,
 * Rakopoulos et al.) is a constant-pressure figure, -dH of liquid fuel + O2 -> CO2 + H2O (gas)
 * at T0; the chambers' balances are in internal energy, and with the mole increase of the
 * products the internal energy released is larger by the pV work the products do not do:
 *     LHV_v = LHV_p + dn R_u T0 / M_f,   dn = n_CO2 + n_H2O - n_O2 = y/4 + z/2 per mol of liquid
 * fuel (the liquid's volume neglected): 6.5 mol for C12H26, +94.6 kJ/kg = +0.22 %.  db->lhv is
 * LHV_v, db->lhv_p the figure it was built from.  The enthalpy a flow carries must use the same reference as U = m u_s: it is
 *     h = u_s + R T          (= h(T) - h(T0) + R T0, not zero at T0)
 * since the flow work p v = R T is part of it.  (Using h(T) - h(T0) instead would lose
 * mdot R T0 in every open balance: a filling tank would cool.)
 *
 * Units: SI throughout (K, Pa, kg, J).  Molar quantities per mol, specific per kg.
 */
#ifndef TDSIM_THERMO_H
#define TDSIM_THERMO_H

#include "tdsim/error.h"
#include "tdsim/param.h"

#define THERMO_R_U 8.314462618      /* universal gas constant, J/(mol K) */
#define THERMO_T_REF 298.15         /* reference temperature of u_s, K */
#define THERMO_P_REF 1.0e5          /* standard pressure of the NASA entropies, Pa */

typedef enum thermo_species {
    THERMO_O2 = 0,
    THERMO_N2,
    THERMO_CO2,
    THERMO_H2O,
    THERMO_NSPECIES
} thermo_species;

/* One species' NASA 7-coefficient fit: a[0..6] for T < T_mid, b[0..6] for T >= T_mid. */
typedef struct thermo_nasa7 {
    double T_low, T_mid, T_high; /* validity range and break temperature, K */
    double a[7];                 /* low range coefficients */
    double b[7];                 /* high range coefficients */
    double M;                    /* molar mass, kg/mol */
} thermo_nasa7;

/* A pseudo-species per kg of mixture: coefficients weighted by Y_i/M_i (mol/kg). */
typedef struct thermo_blend {
    double T_mid;
    double a[7], b[7];
    double ha[4], hb[4]; /* a[k] / (k + 1), b[k] / (k + 1), k < 4: the terms of h/(RT) */
    double R;       /* specific gas constant, J/(kg K) */
    double h_ref;   /* absolute enthalpy at THERMO_T_REF, J/kg */
    double M;       /* mean molar mass, kg/mol */
} thermo_blend;

/* The property data used by every submodel.  Immutable after thermo_db_init. */
typedef struct thermo_params { /* [thermo] */
    char nasa7_file[PARAM_STR_MAX];
} thermo_params;

extern const param_section thermo_param_section; /* [thermo] */

#define THERMO_FUEL_NAME_MAX 64

/* A fuel: what the gas model, the chambers' energy balances and the injection need of it. */
typedef struct thermo_fuel {
    char name[THERMO_FUEL_NAME_MAX]; /* its name in a fuel table, or "" */
    double nC, nH, nO;  /* atoms per molecule (or molecule-equivalent): C_nC H_nH O_nO */
    double lhv;         /* lower heating value at constant pressure, liquid at 298.15 K, J/kg */
    double density;     /* liquid density, kg/m^3 */
    double h_evap;      /* enthalpy from liquid at 298.15 K to vapour at T_evap, J/kg */
    double T_evap;      /* temperature of the prepared vapour, K */
} thermo_fuel;

/* [fuel]: the fuel of a case, by name from a table and/or by its keys.  The numeric keys are NaN
 * ("auto") unless set: then they come from the named table entry, or without a name from the
 * reference fuel (thermo_fuel_reference).  A key that is set overrides the table. */
typedef struct fuel_params {
    char name[PARAM_STR_MAX];       /* a row of table_file, or "" */
    char table_file[PARAM_STR_MAX]; /* the fuel table (data/fuels/fuels.csv), or "" */
    double carbon, hydrogen, oxygen; /* atoms per molecule(-equivalent), or NaN */
    double lhv;           /* J/kg, at constant pressure, liquid fuel at 298.15 K, or NaN */
    double density;       /* kg/m^3, or NaN */
    double evaporation;   /* J/kg: liquid at 298.15 K -> vapour at T_evaporation (enthalpy), or NaN */
    double T_evaporation; /* K, or NaN */
} fuel_params;

extern const param_section fuel_param_section; /* [fuel] */

/* The reference fuel, the [fuel] section's values without a name: n-dodecane C12H26 with the
 * paper's LHV 42.5 MJ/kg, 830 kg/m^3 (diesel fuel at 15 C), evaporation 755 kJ/kg to 489 K. */
void thermo_fuel_reference(thermo_fuel *f);

/* Check a fuel's values (atoms >= 0 with carbon > 0 or hydrogen > 0, an O2 demand > 0 and less
 * oxygen than the products hold, LHV, density, temperatures > 0); TD_ERR_INPUT says which. */
td_status thermo_fuel_check(const thermo_fuel *f, td_error *err);

/* Molar mass (kg/mol) and stoichiometric O2 demand x + y/4 - z/2 (mol O2 per mol) of a fuel. */
double thermo_fuel_molar_mass(const thermo_fuel *f);
double thermo_fuel_o2_demand(const thermo_fuel *f);

/* Find the row named name (case-insensitive) of the fuel table at path (CSV: name, carbon,
 * hydrogen, oxygen, lhv_MJ_kg, density_kg_m3, evaporation_kJ_kg, evaporation_T_K, source) and
 * fill *f.  An unknown name fails with TD_ERR_INPUT naming the table's fuels. */
td_status thermo_fuel_find(const char *path, const char *name, thermo_fuel *f, td_error *err);

/* Below this density (kg/m^3) a fuel is a gas: no [fuel] (the injected liquid) but a fumigated
 * one (the lightest liquid fuels, LPG's propane and DME, are near 500-670). */
#define THERMO_LIQUID_DENSITY_MIN 100.0

/* The fuel of a [fuel] section: the named row of its table (or the reference fuel) with the
 * keys that are set put over it, checked (a gas's row refused: the injected fuel is a liquid).  On failure *key (may be NULL) names the key the
 * problem belongs to ("name", "table_file", "carbon", ...). */
td_status thermo_fuel_resolve(const fuel_params *p, thermo_fuel *f, const char **key,
                              td_error *err);

/* 1 if two [fuel] sections describe the same fuel (the same name, table and keys). */
int thermo_fuel_params_same(const fuel_params *a, const fuel_params *b);

typedef struct thermo_db {
    thermo_nasa7 sp[THERMO_NSPECIES];
    thermo_blend air;          /* fresh air */
    thermo_blend prod;         /* stoichiometric products of the fuel with air */
    double Y_air[THERMO_NSPECIES];
    double Y_prod[THERMO_NSPECIES];
    thermo_fuel fuel;          /* the fuel the database was built for */
    double fuel_M;             /* kg/mol */
    double fuel_nC, fuel_nH, fuel_nO; /* atoms per fuel molecule */
    double o2_per_fuel;        /* mol O2 per mol fuel for complete combustion */
    double afr_stoich;         /* kg air per kg fuel */
    double lhv_p;              /* lower heating value at constant pressure (as given), J/kg */
    double lhv;                /* the same at constant volume, LHV_v: what a chamber releases per
                                  kg of liquid fuel burned, J/kg */
    double o2_consumed_per_fuel; /* kg O2 per kg fuel */
} thermo_db;

/* Evaluated mixture properties at one temperature. */
typedef struct thermo_props {
    double R;    /* J/(kg K) */
    double cp;   /* J/(kg K) */
    double cv;   /* J/(kg K) */
    double h;    /* flow enthalpy consistent with u_s: u_s + R T, J/kg */
    double u_s;  /* sensible internal energy, J/kg */
    double gamma;
    double dh_dF; /* partial derivative of h with respect to F at constant T, J/kg */
    double du_dF; /* partial derivative of u_s with respect to F at constant T, J/kg */
} thermo_props;

/* Read NASA7 coefficients for O2, N2, CO2, H2O from a CSV file (format of data/thermo/). */
td_status thermo_read_nasa7(const char *path, thermo_nasa7 sp[THERMO_NSPECIES], td_error *err);

/* Build the database from species fits and a fuel (thermo_fuel_check'ed); db->lhv is its LHV
 * converted to constant volume. */
td_status thermo_db_init_fuel(thermo_db *db, const thermo_nasa7 sp[THERMO_NSPECIES],
                              const thermo_fuel *f, td_error *err);

/* Read the CSV file and build the database for a fuel. */
td_status thermo_db_load_fuel(thermo_db *db, const char *nasa7_path, const thermo_fuel *f,
                              td_error *err);

/* The same for the hydrocarbon C_nC H_nH with lower heating value lhv at constant pressure
 * (J/kg, liquid fuel at 298.15 K) and the reference fuel's other properties. */
td_status thermo_db_init(thermo_db *db, const thermo_nasa7 sp[THERMO_NSPECIES], double nC,
                         double nH, double lhv, td_error *err);

/* Convenience: read the CSV file and build the database for the reference fuel, n-dodecane,
 * with the given LHV. */
td_status thermo_db_load(thermo_db *db, const char *nasa7_path, double lhv, td_error *err);

/* Species molar heat capacity cp (J/(mol K)), absolute enthalpy (J/mol, includes formation)
 * and standard entropy at THERMO_P_REF (J/(mol K)). */
double thermo_species_cp(const thermo_nasa7 *s, double T);
double thermo_species_h(const thermo_nasa7 *s, double T);
double thermo_species_s(const thermo_nasa7 *s, double T);

/* Properties of the mixture with burned-gas fraction F at temperature T. */
void thermo_props_eval(const thermo_db *db, double F, double T, thermo_props *out);

/* Specific gas constant of the mixture with burned-gas fraction F, J/(kg K). */
double thermo_R(const thermo_db *db, double F);

/* Sensible internal energy of the mixture, J/kg (the inverse is thermo_T_from_u). */
double thermo_u_s(const thermo_db *db, double F, double T);

/* Temperature with sensible internal energy u_s (J/kg) by Newton iteration from T_guess;
 * tol_K is the temperature tolerance. Returns TD_ERR_PHYSICS if it does not converge. */
td_status thermo_T_from_u(const thermo_db *db, double F, double u_s, double T_guess, double tol_K,
                          double *T, td_error *err);

/* Temperature with sensible enthalpy h_s (J/kg, the h of thermo_props) by Newton iteration
 * from T_guess, at most max_iter steps; tol_K is the temperature tolerance.  Returns
 * TD_ERR_PHYSICS if it does not converge. */
td_status thermo_T_from_h(const thermo_db *db, double F, double h_s, double T_guess, double tol_K,
                          int max_iter, double *T, td_error *err);

/* Specific entropy of the mixture at (T, p) including the ideal mixing term, J/(kg K). */
double thermo_s(const thermo_db *db, double F, double T, double p);

/* Mass fractions of the four species for burned-gas fraction F. */
void thermo_mass_fractions(const thermo_db *db, double F, double Y[THERMO_NSPECIES]);

/* O2 mole fraction of the mixture with burned-gas fraction F. */
double thermo_x_o2(const thermo_db *db, double F);

/* Energy the gas gives to prepare 1 kg of fuel (J/kg): the enthalpy h_evap (liquid at
 * THERMO_T_REF to vapour at T_evap) less the vapour's R_f T_evap, since the prepared vapour is
 * not part of the gas (it takes no volume and does no pV work on it) until it burns; then it
 * returns this energy with the heat of reaction (cyl.h). */
double thermo_fuel_evaporation(const thermo_db *db, double h_evap, double T_evap);

/* Dynamic viscosity of the gas (air, Sutherland's law), Pa s. */
double thermo_viscosity(double T);

/* Thermal conductivity from viscosity and cp with a constant Prandtl number, W/(m K). */
double thermo_conductivity(double T, double cp, double prandtl);

#endif
