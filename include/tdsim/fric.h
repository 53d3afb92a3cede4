/* fric_: Rezeka-Henein friction torque of one cylinder, of the engine's auxiliaries, and the
 * transient correction.
 *
 * Six terms ((R5a)-(R5f), after Rezeka & Henein, SAE 840179, 1984), evaluated per
 * cylinder at its crank angle phi (rad from firing TDC), with R1 the reduced piston speed of
 * kin_ (R6), D the bore and r the crank radius of kin_geom, omega the crank speed:
 *   rings, viscous   T1 = c1 [mu r omega |R1| (p_r + p_g)]^0.5 D r |R1|
 *                           * (n_o w_o^0.5 + 0.4 n_c w_c^0.5)
 *   rings, mixed     T2 = c2 pi D n_c w_c (p_r + p_g) (1 - |sin phi|) r |R1|
 *   piston skirt     T3 = c3 (mu r omega |R1| / h) D M r |R1|
 *   valve train      T4 = c4 n_v N_s r |R1| omega^-0.5
 *   auxiliaries      T5 = c5 mu omega                      (once per engine, not per cylinder)
 *   loaded bearings  T6 = c6 (pi D^2 / 4) r_jb p_g |cos phi| omega^-0.5
 *   total (eq. 7)    T_fr = sum over cylinders (T1 + T2 + T3 + T4 + T6) + T5
 *   transient (8)    T_fr,trans = T_fr (1 + c_fr |eps| / eps_max)
 * Every term is a magnitude (N m, >= 0); the engine dynamics apply it against the rotation.
 * Details, units of c1..c6, why T5 is the engine's and interpretations: src/physics/fric.c.
 * The constants c1..c6 and the ring, skirt, bearing and valve data of Table 1 belong to the
 * paper's engine, the MWM TbRHS 518S (140 mm bore): on a small engine they give far too much
 * friction (3.6-4 bar FMEP on a 90 mm single cylinder), so an engine without its own
 * Rezeka-Henein data takes the mean law below.
 *
 * Chen-Flynn (friction.model = chen_flynn; Chen & Flynn, SAE 650733, 1965): a mean friction
 * law a user fits to measured FMEP (motoring, Willans line),
 *     FMEP = A + B p_max + C c_m + D c_m^2                 [Pa; p_max Pa, c_m m/s]
 * p_max the peak cylinder pressure of the last engine cycle (the mean of the cylinders'
 * peaks; the run layer keeps it, engine_disc.pmax), c_m = 2 S N the mean piston speed.  It is
 * turned into each cylinder's torque as a constant friction force F = FMEP A_p / 4 opposing the
 * piston's motion,
 *     T_fr = F |dx/dphi| = FMEP A_p |dx/dphi| / 4,
 * whose mean over the 720 deg cycle is exactly FMEP V_d / (4 pi) (the piston travels 4 S per
 * cycle: mean |dx/dphi| = S / pi), the definition of the FMEP; the torque follows the piston
 * speed as ring and skirt friction do (T1-T3 above) and vanishes at the dead centres.  The
 * whole engine's friction is in the law: no auxiliaries' term; (R8) applies as to Rezeka-Henein.
 */
#ifndef TDSIM_FRIC_H
#define TDSIM_FRIC_H

#include "tdsim/kin.h"
#include "tdsim/param.h"

typedef enum { FRIC_REZEKA_HENEIN = 0, FRIC_CHEN_FLYNN = 1 } fric_model;

/* The [friction] section, stored SI (m, N, Pa, Pa s, rad/s). */
typedef struct fric_params {
    int model;           /* fric_model */
    double cf_a, cf_b, cf_c, cf_d; /* Chen-Flynn A (Pa), B (1), C (Pa s/m), D (Pa s^2/m^2) */
    double c[6];         /* c1..c6 of eqs. 5a-5f (c4, c6 in (rad/s)^0.5, c5 in m^3; see fric.c) */
    int n_oil, n_comp;   /* oil / compression rings per piston */
    double w_oil, w_comp; /* ring widths, m */
    double skirt_len;    /* piston skirt length M, m */
    double r_journal;    /* journal bearing radius r_jb, m */
    double film;         /* skirt-liner oil film thickness h, m */
    double spring_force; /* valve spring force N_s, N */
    double ring_pressure; /* ring elastic pressure p_r, Pa */
    double viscosity;    /* oil dynamic viscosity mu, Pa s */
    int n_valves;        /* valves per cylinder n_v */
    double c_fr;         /* transient increase constant of eq. 8 */
    int transient;       /* R8 on/off */
    double omega_floor;  /* lower bound of omega in the omega^-0.5 terms, rad/s */
} fric_params;

/* The terms of one cylinder and their sum, N m (magnitudes); t[4] (T5, the auxiliaries) is 0
 * here: it is the engine's (fric_aux_torque). */
typedef struct fric_terms {
    double t[6];  /* t[i] = T(i+1) */
    double total; /* the cylinder's share of eq. 7: T1 + T2 + T3 + T4 + T6 */
} fric_terms;

extern const param_section fric_param_section; /* [friction] */

/* Friction torque terms of one cylinder (N m, magnitudes) at kinematic state k (of geometry g),
 * main-chamber gas pressure p_gas (Pa, absolute, >= 0) and crank speed omega (rad/s; |omega|
 * is used, the omega^-0.5 terms with max(|omega|, omega_floor)). */
void fric_torque(const fric_params *p, const kin_geom *g, const kin_state *k, double p_gas,
                 double omega, fric_terms *out);

/* Auxiliaries' friction torque T5 = c5 mu |omega| (R5e), N m: once per engine. */
double fric_aux_torque(const fric_params *p, double omega);

/* Chen-Flynn FMEP (Pa) at the peak cylinder pressure p_max (Pa) and mean piston speed c_m (m/s). */
double fric_chen_flynn_fmep(const fric_params *p, double p_max, double c_m);

/* A cylinder's Chen-Flynn friction torque (N m, magnitude) for a FMEP (Pa) at kinematic state k
 * of geometry g: FMEP A_p |dx/dphi| / 4, its cycle mean FMEP V_d / (4 pi). */
double fric_chen_flynn_torque(const kin_geom *g, const kin_state *k, double fmep);

/* Transient factor of R8: 1 + c_fr |eps| / eps_max (1 if transient is off or eps_max <= 0).
 * eps: crankshaft angular acceleration, rad/s^2; eps_max: full-load torque / total inertia. */
double fric_transient_factor(const fric_params *p, double eps, double eps_max);

#endif
