/* valve_: poppet valve lift and effective flow area.
 *
 * Timing in the configuration follows Table 2 of Rakopoulos et al. (IVO 51 deg bTDC, IVC 60 deg aBDC,
 * EVO 64 deg bBDC, EVC 47 deg aTDC); in the model, angles are cylinder-local from the firing
 * TDC (gas-exchange TDC = 360 deg):  IVO = 360 - ivo_btdc, IVC = 540 + ivc_abdc,
 * EVO = 180 - evo_bbdc, EVC = 360 + evc_atdc.
 * Lift over the event (u = (theta - theta_open)/duration in [0, 1]):
 *     L(u) = L_max sin^k(pi u),   k >= 2 so that lift and its slope are continuous
 * Effective area per valve: A = Cd min(pi d L, pi d^2 / 4) (curtain area limited by the port);
 * the cylinder's area is that times the number of valves.  (Heywood 1988, sec. 6.3.)
 * The lift shape is an assumption: Table 2 gives only the timing.
 *
 * A measured lift table instead (lift_file: CSV with columns angle_deg, crank degrees after
 * the gas-exchange TDC, negative before it, strictly increasing, and lift_mm >= 0, zero at both
 * ends): the lift is its monotone piecewise-cubic (PCHIP, Fritsch & Carlson, SIAM J. Numer. Anal.
 * 17, 1980) interpolant, the valve open from the last zero before the lift rises to the first
 * zero after it falls.  The events (open_deg_*, close_deg_*) are where the lift crosses
 * timing_lift_mm (a data sheet states its timing at some lift, often 0.5 or 1 mm; linear between
 * the table's points): keys left auto take them from the table; keys that are set must agree
 * with it within timing_tolerance_deg.  Without a table an auto event is Table 2's.
 */
#ifndef TDSIM_VALVE_H
#define TDSIM_VALVE_H

#include "tdsim/param.h"

typedef struct valve_params {
    double open_ref;   /* rad: intake before TDC / exhaust before BDC (as configured); NaN: auto */
    double close_ref;  /* rad: intake after BDC / exhaust after TDC; NaN: auto */
    double diameter;   /* m, seat diameter */
    double lift_max;   /* m */
    double cd;         /* discharge coefficient (1) */
    double shape;      /* lift shape exponent k */
    int count;         /* valves of this kind per cylinder */
    char lift_file[PARAM_STR_MAX]; /* measured lift table, or "" (the built-in shape) */
    double timing_lift; /* m: the lift at which the events are stated */
    double timing_tol;  /* rad: how far the keys may be from the table's events */
} valve_params;

/* A measured lift curve (valve_table_read). */
typedef struct valve_table {
    int n;
    double *angle;  /* rad after the gas-exchange TDC, strictly increasing */
    double *lift;   /* m, >= 0, zero at both ends */
    double *slope;  /* dL/dangle at each point (PCHIP), m/rad */
    int first, last; /* the zero points that bound the lift: the valve is open between them */
} valve_table;

/* A valve in cylinder-local angles, ready for evaluation. */
typedef struct valve {
    double open, dur;    /* local opening angle and duration, rad */
    double lift_max, diameter, cd, shape;
    int count;
    double port_area;    /* pi d^2 / 4 */
    const valve_table *table; /* measured lift (borrowed), or NULL: the built-in shape */
    double table_open;   /* the table's opening angle after the gas-exchange TDC, rad */
} valve;

extern const param_section valve_intake_section;   /* [intake_valve] */
extern const param_section valve_exhaust_section;  /* [exhaust_valve] */

/* Convert configured timing to local angles (is_exhaust selects the reference points; auto
 * events are Table 2's); the built-in lift shape. */
void valve_init(valve *v, const valve_params *p, int is_exhaust);

/* Read a lift table (CSV: angle_deg, lift_mm; see above).  Fails with FILE:LINE for an angle
 * that does not increase, a negative lift, a lift that is not zero at both ends, fewer than 3
 * points or a span of 720 deg or more. */
td_status valve_table_read(const char *path, valve_table *t, td_error *err);

/* Release a table's arrays (safe on a zeroed table). */
void valve_table_free(valve_table *t);

/* Where the lift of a table rises above timing_lift and falls back to it (rad after the
 * gas-exchange TDC); returns 0, or -1 if it never exceeds timing_lift. */
int valve_table_events(const valve_table *t, double timing_lift, double *open, double *close);

/* Let valve v (valve_init'ed from p) follow table t: its open interval and lift from the table,
 * its events checked against p's keys that are set.  On failure *key (may be NULL) names the
 * key ("open_deg_btdc", ..., "timing_lift_mm") and the message says by how much. */
td_status valve_use_table(valve *v, const valve_params *p, const valve_table *t, int is_exhaust,
                          const char **key, td_error *err);

/* Lift (m) at cylinder-local angle theta (rad, any value; reduced modulo 4 pi). */
double valve_lift(const valve *v, double theta);

/* Total effective flow area Cd*A of the cylinder's valves of this kind (m^2) at theta. */
double valve_area(const valve *v, double theta);

/* 1 if the valve is open at theta. */
int valve_is_open(const valve *v, double theta);

/* valve_area and valve_is_open at the same theta from one reduction of the angle: the area is
 * returned, *open set (the two functions' results bit for bit). */
double valve_area_open(const valve *v, double theta, int *open);

#endif
