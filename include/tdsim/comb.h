/* comb_: Whitehouse-Way combustion with the Hiroyasu droplet-size correction.
 *
 * Whitehouse & Way (Proc. IMechE 184 3J, 1969-70; R1-R3), rates per deg CA:
 *     P = K1 Mi^(1-x) Mu^x po^y                           preparation
 *     R = K2 po / (N sqrt(T)) exp(-act/T) (Mp - Mb)       reaction
 * Mi fuel injected (supplied to the chamber) so far, Mp prepared so far, Mu = Mi - Mp unprepared,
 * Mp - Mb prepared but unburned, po oxygen partial pressure (bar), N speed (rpm), T chamber
 * temperature (K).
 * K1 follows the Sauter mean diameter (Hiroyasu, Kadota & Arai, Bull. JSME 26, 1983; eq. 3):
 *     SMD = 25.1 dp^-0.135 rho_g^0.12 V_tot^0.131            [um; MPa, kg/m^3, mm^3]
 *     K1  = K1_ref (SMD_ref / SMD)^2                          (Rakopoulos et al.: K1 ~ (1/SMD)^2)
 * dp the mean injection pressure drop, rho_g the charge density where the fuel is injected at
 * the start of injection, V_tot the fuel volume per stroke.  With the correction off K1 = K1_ref.
 *
 * IDI main chamber: the burning jet (comb_jet).  The fuel is injected into the prechamber,
 * where it is prepared and burns by R1, R2; the throat carries unprepared and prepared fuel with
 * the gas (in proportion to the mass that flows) into the main chamber, inside the jet of rich,
 * burning prechamber products.  There it burns as the jet mixes with the main chamber's air: a
 * turbulent diffusion flame, mixing-controlled (Heywood, Internal Combustion Engine
 * Fundamentals, 1988, ch. 10, on divided-chamber engines), not by the kinetics at the main
 * chamber's mean temperature, which a single zone keeps far below the jet's (< 1000 K at light
 * load).  The rate is Magnussen & Hjertager's eddy-dissipation form (16th Symposium
 * (International) on Combustion, 1976, pp. 719-729), fuel consumed at A eps/k times the fuel or
 * the oxygen available per kg of fuel, whichever is less, with the jet's turbulence for eps/k:
 *     omega_mix = C_mix sqrt(u_jet^2 + c_m^2) / D                      [1/s]
 *     P_main = omega_mix Mu_main                 (the jet's droplets evaporate in its hot gas)
 *     R_main = omega_mix min(Mp_main - Mb_main, m_O2 / s)
 * u_jet the throat jet's speed into the main chamber (0 while the throat flows the other way),
 * c_m the mean piston speed (the main chamber's own turbulence, as for its heat transfer), D the
 * bore (the length over which the jet crosses the chamber), m_O2 the main chamber's oxygen,
 * s = 3.46 kg O2 per kg C12H26; C_mix = 4, Magnussen & Hjertager's A with eps/k taken as the jet's
 * speed over the bore (PARAM_FIT).  One Whitehouse-Way set (k1, k2, act) serves where the fuel is
 * injected; with that set in the main chamber's single zone instead, 25 % of the fuel froze
 * unburned at full load and 33 % at 10 % load (README, "Decisions against the paper").
 * DI: one chamber, the Whitehouse-Way set.
 * Combustion efficiency eta (a tdsim extension of R2): of the fuel that reacts at rate R, eta R
 * burns (releases its heat and becomes products), (1 - eta) R leaves unreleased (the cylinder
 * counts it with the fuel lost unburned; in the exhaust it stands for HC and CO, which the four
 * species cannot carry).  eta = 1, the default, is the paper's complete combustion.
 * Defaults and their derivation: see the parameter table (comb.c) and README.
 */
#ifndef TDSIM_COMB_H
#define TDSIM_COMB_H

#include "tdsim/param.h"

typedef struct comb_params {
    double k1;        /* K1_ref of the chamber the fuel is injected into, 1/(deg bar^y); NaN:
                         the chamber type's default (comb_resolve) */
    double x, y;      /* exponents of Mu and po */
    double k2;        /* K2 of the chamber the fuel is injected into, rpm K^0.5/(bar deg); NaN:
                         the chamber type's default */
    double act;       /* reduced activation temperature, K */
    double jet_mixing; /* C_mix of the IDI main chamber's burning jet (comb_jet) */
    int smd_correction;
    double smd_ref;   /* m */
    double efficiency; /* combustion efficiency: the share of the reacting fuel that burns */
} comb_params;

extern const param_section comb_param_section; /* [combustion] */

/* The Whitehouse-Way constants' defaults by chamber type (k1 = auto, k2 = auto), with Whitehouse
 * & Way's x, y and act.  IDI: matched to the MWM TbRHS 518S's prechamber (README, "Combustion
 * defaults").  DI: matched on the shipped single-cylinder DI engine (Kirloskar TV1 at its rated
 * fuelling, 1500 rpm, cases/kirloskar_tv1_fired.ini) to an ignition delay of 1.2 ms (11 deg CA
 * after its 23 deg bTDC injection, the delay the TV1 literature reports for diesel at full load)
 * with a 10-90 % burn in Heywood's 40-60 deg for DI engines and >= 98 % burned by EVO (Heywood,
 * Internal Combustion Engine Fundamentals, 1988, sec. 10.6 and Fig. 10-9): a faster preparation
 * than the prechamber's (an open chamber's spray mixes with more air) and a faster reaction (its
 * charge is cooler than a prechamber's at the start of injection).  Measured on that case:
 * delay 1.17 ms, 10-90 % 46 deg, 98.9 % burned by EVO; with the IDI set there, 1.61 ms, 91 deg
 * and 91.8 %. */
#define COMB_K1_IDI 0.008
#define COMB_K2_IDI 1.0e6
#define COMB_K1_DI 0.010
#define COMB_K2_DI 4.0e6

/* The constants for a chamber type (di: 1 for a DI engine): *out = *p with k1 and k2 that are
 * auto (NaN) replaced by the chamber type's defaults. */
void comb_resolve(const comb_params *p, int di, comb_params *out);


/* Hiroyasu SMD (m) from the pressure drop (Pa), gas density (kg/m^3), fuel volume (m^3). */
double comb_smd(double dp, double rho_g, double v_fuel);

/* (SMD_ref/SMD)^2, or 1 when the correction is off or smd <= 0. */
double comb_smd_factor(const comb_params *p, double smd);

/* Effective K1 for a droplet size (K1_ref when the correction is off or smd <= 0). */
double comb_k1(const comb_params *p, double smd);

/* Preparation rate P (kg/rad) for fuel supplied Mi, unprepared Mu (kg), O2 partial pressure
 * po (Pa). */
double comb_prep_rate(const comb_params *p, double k1, double Mi, double Mu, double po);

/* Reaction rate R (kg/rad) of prepared-unburned fuel X (kg) with constants k2 and act (K) at
 * po (Pa), crank speed omega (rad/s) and temperature T (K). */
double comb_react_rate(double k2, double act, double X, double po, double omega, double T);

/* The IDI main chamber's burning jet (see above): mixing frequency omega_mix (1/s) from the jet
 * speed u_jet (m/s, >= 0), the mean piston speed c_m (m/s) and the length D (m). */
double comb_jet_frequency(const comb_params *p, double u_jet, double c_m, double D);

/* Preparation *P and burning *R (kg/s) of the main chamber's unprepared Mu and prepared unburned
 * fuel X (kg) at mixing frequency omega_mix (1/s), with fuel_o2 (kg) the fuel the chamber's
 * oxygen can burn (m_O2 / s). */
void comb_jet_rates(double omega_mix, double Mu, double X, double fuel_o2, double *P, double *R);

#endif
