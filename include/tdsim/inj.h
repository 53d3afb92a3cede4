/* inj_: fuel injection — the injection-rate law and the directly specified injection (the
 * Bosch PE in-line pump that decides each injection of the multi-cylinder engine is pump_).
 *
 * Injection-rate law: over the injection duration (u in [0,1]) the rate has raised-cosine
 * ramps of width a (fraction of the duration) at both ends and a plateau between, normalised
 * to the injected mass:  r(u) = h (1 - cos(pi u / a))/2 for u < a, h for a <= u <= 1 - a,
 * symmetric at the end, h = 1/(1 - a).  The cumulative fraction S(u) is its exact integral.
 * The rate and its slope are continuous, so the integrator needs no stop at injection start.
 * (A shaped pump-line-nozzle rate; the paper's injection submodel [29] is not published in
 * enough detail to reproduce.)
 *
 * The injector ([injector], law): how the rate and the duration follow from an injector's data.
 *   shaped      the law above over duration_deg (direct mode) or the pump's duration.
 *   orifice     the nozzle holes' orifice law on the pressure difference to the chamber the fuel
 *               is injected into, dm/dt = n C_d (pi d^2 / 4) sqrt(2 rho_f (p_inj - p_c))
 *               (n holes of diameter d, discharge coefficient C_d; Heywood 1988, sec. 10.5),
 *               with p_c the chamber pressure at the start of injection.  With a constant
 *               injection pressure the rate is the shaped law (the ramps stand for the needle)
 *               with its plateau at that rate, so the duration follows from the mass:
 *                   T = m / (rate (1 - a));
 *               with a pressure table p_inj(t) over the injection (after its start; beyond the
 *               table, its last value) the rate is the orifice law at every instant and the
 *               injection ends when the mass is in.  The Hiroyasu SMD (comb.h) takes the mean
 *               pressure difference over the injection.
 *   rate_table  a measured injection-rate table (time or crank angle after the start of
 *               injection, rate in any unit: its shape), scaled to the injected mass; its span
 *               is the duration.
 * The tables' rates and pressures are linear between their points; the cumulative injected mass
 * is their exact integral, so the rate integrates to the mass.
 */
#ifndef TDSIM_INJ_H
#define TDSIM_INJ_H

#include "tdsim/param.h"

/* One cylinder's injection for one cycle, in absolute global crank angle. */
typedef struct inj_event {
    double phi_start; /* rad, global crank angle of start of injection (unwrapped) */
    double dur;       /* rad */
    double mass;      /* kg */
    double dp;        /* mean injection pressure drop, Pa */
    double k1;        /* Whitehouse-Way K1 for this injection (after the SMD correction) */
    double smd;       /* m, 0 until the start of injection */
    int k1_ready;     /* K1 was set from the charge density at the start of injection */
    int active;       /* a table law's injection is under way: set at its start, cleared at its
                         end (events), so that a step ending there takes the rate on its own side */
} inj_event;

typedef enum { INJ_DIRECT = 0, INJ_PUMP = 1 } inj_mode;

/* [injection]: how the fuel is given. */
typedef struct inj_params {
    int mode;          /* inj_mode */
    double start_btdc; /* rad before firing TDC (direct mode) */
    double duration;   /* rad (direct mode) */
    double mass;       /* kg per cylinder and cycle (direct mode) */
    double dp;         /* Pa (direct mode) */
    double ramp;       /* ramp width a, fraction of the duration */
} inj_params;

extern const param_section inj_param_section; /* [injection] */

typedef enum { INJ_LAW_SHAPED = 0, INJ_LAW_ORIFICE = 1, INJ_LAW_RATE_TABLE = 2 } inj_law_kind;

/* [injector]: the injector's data (see above). */
typedef struct injector_params {
    int law;            /* inj_law_kind */
    int holes;          /* nozzle holes */
    double hole_d;      /* m */
    double cd;          /* discharge coefficient of a hole */
    double pressure;    /* injection pressure upstream of the holes, Pa (0: from pressure_file) */
    char pressure_file[PARAM_STR_MAX]; /* injection pressure over the injection, or "" */
    char rate_file[PARAM_STR_MAX];     /* measured injection rate (law = rate_table), or "" */
} injector_params;

extern const param_section injector_param_section; /* [injector] */

typedef enum { INJ_TABLE_RATE = 0, INJ_TABLE_PRESSURE = 1 } inj_table_kind;

/* A table over an injection (inj_table_read): CSV with a first column time_ms or angle_deg after
 * the start of injection (from 0, strictly increasing) and a value column: rate* (any unit, >= 0,
 * not all zero) or pressure_MPa / pressure_bar (> 0). */
typedef struct inj_table {
    int n;
    double *x;      /* after the start of injection: s (time_axis) or rad; x[0] = 0 */
    double *y;      /* a rate as given, or a pressure, Pa */
    double *cum;    /* a rate table's integral from 0 to x[i] (trapezoids: exact for the linear
                       rate); NULL for a pressure table */
    int time_axis;  /* 1: x is time, 0: crank angle */
} inj_table;

td_status inj_table_read(const char *path, int kind, inj_table *t, td_error *err);
void inj_table_free(inj_table *t);

/* An injector's law, built at set-up (inj_law_init); borrows its tables. */
typedef struct inj_law {
    int kind;          /* inj_law_kind */
    double ramp;       /* the shaped law's ramp fraction */
    double flow_coef;  /* n C_d (pi d^2/4) sqrt(2 rho_f): kg/s per Pa^0.5 (orifice) */
    double pressure;   /* constant injection pressure, Pa (orifice without a table) */
    const inj_table *table; /* the pressure (orifice) or rate (rate_table) table, or NULL */
    double rate_area;  /* the rate table's integral over its x */
} inj_law;

/* Build the law of p for a fuel of liquid density rho_f (kg/m^3) with the shaped law's ramp; the
 * pressure or rate table (may be NULL when p does not need one). */
void inj_law_init(inj_law *l, const injector_params *p, double ramp, double rho_f,
                  const inj_table *pressure, const inj_table *rate);

/* 1 if the law's rate may jump at the start and end of injection (the tables' laws): the
 * integrator then stops there. */
int inj_law_steps(const inj_law *l);

/* The duration (rad) of injecting mass (kg) at crank speed omega (rad/s) into a chamber at p_c
 * (Pa) from the start of injection, and the pressure drops it implies: *dp the drop at the start
 * (it fixes p_c for inj_law_eval) and *dp_mean its mean over the injection (the SMD's); the
 * shaped law keeps *dur and *dp, *dp_mean = *dp. */
void inj_law_start(const inj_law *l, double mass, double p_c, double omega, double *dur,
                   double *dp, double *dp_mean);

/* Injected mass so far (kg) and rate (kg/rad) of event e at global angle phi and crank speed
 * omega under the law (the shaped law: inj_eval).  A table law injects only while e->active,
 * its position within the injection clamped to [0, 1]. */
void inj_law_eval(const inj_law *l, const inj_event *e, double phi, double omega, double *Mi,
                  double *rate);

/* Cumulative injected fraction S(u), u clamped to [0,1]. */
double inj_fraction(double u, double ramp);

/* Rate shape dS/du at u (0 outside [0,1]). */
double inj_shape(double u, double ramp);

/* Injected mass so far (kg) and rate (kg/rad) of an event at global angle phi. */
void inj_eval(const inj_event *e, double phi, double ramp, double *Mi, double *rate);

#endif
