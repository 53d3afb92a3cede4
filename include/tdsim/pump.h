/* pump_: Bosch PE in-line injection pump, one element per cylinder (Rakopoulos et al., SAE 2004, "Fuel pump
 * operation"; simplified quasi-steady form of the pump-line-nozzle model [29]).
 *
 * Each element is sampled at its cylinder's static injection timing theta_s (deg after the
 * BDC before firing TDC; nominal 154, i.e. 26 deg bTDC) with the rack z and speed N of that
 * instant, and delivers for the coming combustion:
 *   effective plunger stroke   h = max(0, z - z_0) * s_h                       (helix geometry)
 *   delivered volume           V = eta_d(N) A_pl h,
 *                              eta_d = 1 + d1 n + d2 n^2 + d3 n^3,  n = N/N_ref - 1
 *                              (the pump's full-load delivery characteristic: throttling at the
 *                              spill port and the torque-control spring of the governor)
 *   fuel mass                  m = rho_f V
 *   duration (crank angle)     dphi = 2 h / c_cam        (cam rate c_cam per pump-shaft radian)
 *   dynamic timing             phi_soi = phi_s + omega tau_d  (pressure-wave travel + needle lift)
 *   mean nozzle pressure drop  dp = rho_f / 2 (A_pl c_cam omega/2 / (C_d A_n))^2
 *                              (plunger displacement rate = nozzle flow)
 * The values are frozen for that cycle; the rack's movement during the cycle therefore gives the
 * cylinders later in the firing order different fuelling (Rakopoulos et al., Fig. 1).
 */
#ifndef TDSIM_PUMP_H
#define TDSIM_PUMP_H

#include "tdsim/param.h"

typedef struct pump_params { /* [pump] */
    double static_timing[TD_MAX_CYL]; /* rad after BDC (per cylinder) */
    double plunger_d;     /* m */
    double stroke_per_rack; /* effective stroke per rack travel, m/m */
    double rack_zero;     /* rack at zero delivery, m */
    double cam_rate;      /* plunger lift per pump-shaft radian, m/rad */
    double speed_ref;     /* rad/s (crank) */
    double d1, d2, d3;    /* delivery characteristic */
    double delay;         /* injection delay, s */
    double nozzle_cdA;    /* m^2 */
} pump_params;

extern const param_section pump_param_section; /* [pump] */

/* What one element delivers for a cycle. */
typedef struct pump_delivery {
    double mass;     /* kg */
    double volume;   /* m^3 */
    double duration; /* crank angle, rad */
    double delay;    /* crank angle from the static timing to the start of injection, rad */
    double dp;       /* mean nozzle pressure drop, Pa */
} pump_delivery;

/* Delivery of one element at rack z (m) and crank speed omega (rad/s) of a fuel of liquid density
 * fuel_density (kg/m^3; the [fuel] section, thermo_fuel). */
void pump_deliver(const pump_params *p, double fuel_density, double z, double omega,
                  pump_delivery *out);

/* Fuel mass delivered per rack travel at the reference speed, d(mass)/dz (kg/m). */
double pump_mass_per_rack(const pump_params *p, double fuel_density);

/* Static timing of cylinder k as a local angle from its firing TDC (rad, in (-2pi, 2pi)). */
double pump_static_local(const pump_params *p, int k);

#endif
