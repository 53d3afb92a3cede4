/* record_: what a run records — each cylinder's working cycle, each engine cycle, the run's
 * summary, crank-angle samples — the observer interface that receives them, and the one column
 * table (name, unit, meaning, accessor) that every CSV writer (cycles.csv, summary.csv,
 * sweep_summary.csv) and every by-name lookup (comparisons with measurements) uses.
 *
 * Records are in SI (Pa, K, kg, rad, s, J); a column converts to its unit at the edge (bar,
 * rpm, mg, deg, g/kWh).  Column names carry their unit; per-cylinder columns are named
 * NAME_cylK (K = 1..n) and engine-level aggregates of them (mean, maximum) have the plain NAME.
 */
#ifndef TDSIM_RECORD_H
#define TDSIM_RECORD_H

#include <stddef.h>
#include "tdsim/engine.h"
#include "tdsim/error.h"
#include "tdsim/param.h"

/* One cylinder's working cycle. */
typedef struct record_cyl {
    double fuel;        /* injected, kg */
    double burned;      /* kg */
    double pmax;        /* main chamber, Pa */
    double pmax_angle;  /* rad after its firing TDC */
    double imep;        /* Pa */
    double W_ind;       /* J */
    double W_fric;      /* J */
    double Q_wall;      /* J */
    double Q_fuel;      /* J, net heat from the fuel into the gas (heat of reaction less the
                           evaporation of fuel lost unburned; cyl.h) */
    double m_in, m_out; /* kg through the intake / exhaust valves (net) */
    double H_in, H_out; /* J sensible enthalpy through the valves (net) */
    double T_exh;       /* K, energy-mean temperature of the gas leaving */
    double bsfc;        /* kg/J of the cylinder's brake work W_ind - W_fric (negative: motored) */
    double trapped_air; /* kg in the cylinder at IVC */
    double fuel_lost;   /* fuel left unburned (through the valves, or in the chambers at the end
                           of the cycle), kg */
    double Tw;          /* wall temperature during the cycle, K */
    double soi;         /* start of injection, rad after TDC (negative: before) */
    double inj_dur;     /* rad */
    double ca1, ca10, ca50, ca90; /* rad after TDC where 1/10/50/90 % of the injected fuel has
                                     burned since the injection decision (NaN if never) */
    double ign_delay;   /* s from the start of injection to 1 % burned */
    double burned_evo;  /* fraction of the injected fuel burned by exhaust valve opening */
    double m_start, m_end; /* gas mass in the cylinder at the window's start and end, kg */
    double U_start, U_end; /* sensible internal energy of the cylinder's gas, J */
} record_cyl;

/* One engine cycle (a row of cycles.csv). */
typedef struct record_cycle {
    int cycle;
    int n_cyl;
    double t;                 /* s at the start */
    double dt;                /* s, duration */
    double speed, speed_min, speed_max; /* rad/s */
    double accel;             /* cycle-mean crank acceleration, rad/s^2 */
    double rack, rack_max;    /* m (mean, maximum) */
    double boost, p_exh;      /* Pa (means) */
    double T_im, T_em;        /* K */
    double tc_speed;          /* rad/s */
    double load_torque, fric_torque, brake_torque; /* N m means */
    double load_pct;          /* % at the end of the cycle */
    double bmep;              /* Pa */
    double bsfc;              /* kg/J */
    double afr;               /* air / fuel of the row's working cycles */
    double W_brake, W_load, W_turb, W_turb_is, W_comp; /* J over the engine cycle */
    double m_comp, m_turb, H_turb_in, H_turb_out, Q_exh, Q_ac; /* kg, J over the engine cycle */
    unsigned map_flags_c, map_flags_t; /* TCMAP_ flags of the map regions met in the cycle */
    record_cyl cyl[TD_MAX_CYL];
} record_cycle;

/* What a run ended with (summary.csv). */
typedef struct record_summary {
    int stalled;
    int stall_cycle;
    int cycles;
    double speed_initial, speed_min, speed_final; /* rad/s */
    int speed_min_cycle;
    double droop_max_pct, droop_final_pct;
    int recovered;            /* the speed settled in the band before the last cycles */
    double recovery_time;     /* s from the start of the load change; NaN if not recovered */
    double rack_max;          /* m */
    int rack_stop_cycle;      /* first cycle the rack reached its full-load stop (-1 never) */
    double boost_final;       /* Pa */
    double tc_final;          /* rad/s */
    int steady_evals;         /* cycle evaluations of the steady-state search */
    double steady_residual;
    int periodic_after;       /* until_periodic: cycles needed (-1 if not reached) */
    double a5;                /* governor setting used, m/rad^2 */
    double wall_time;         /* s */
    double sim_time;          /* simulated s (reported cycles) */
    long steps, rhs_evals;
    double rhs_time;          /* s spent in the right-hand side (if measured) */
    unsigned map_flags_c, map_flags_t; /* TCMAP_ flags met in the reported cycles */
    int map_first_cycle;      /* first reported cycle that left a map (-1 never) */
} record_summary;

/* A crank-angle sample of a traced cycle: the state there (from the integrator's dense
 * output) and the right-hand side's workspace evaluated at it. */
typedef struct record_sample {
    int cycle;                /* 0-based reported cycle */
    double phi;               /* global crank angle, rad */
    int tentative;            /* sampled in case the cycle turns out to be the last one */
    const engine_model *m;
    const double *y;
    const engine_ws *ws;
} record_sample;

/* Receives a run's results as they are made.  Any function may be NULL; a non-OK status stops
 * the run with that error. */
typedef struct record_observer {
    void *ctx;
    td_status (*cycle)(void *ctx, const record_cycle *row, td_error *err);
    td_status (*sample)(void *ctx, const record_sample *s, td_error *err);
} record_observer;

/* ---------------------------------------------------------------- the column table */

typedef enum {
    RECORD_CYCLE = 0, /* a column of an engine cycle (cycles.csv); per-cylinder ones too */
    RECORD_SUMMARY = 1 /* a column of a run's summary (summary.csv) */
} record_table;

/* One column. Exactly one accessor is set: get (an engine-level value), get_cyl (cylinder k's
 * value, 0-based; the column is written once per cylinder as NAME_cylK), get_sum (a summary
 * value) or text (a non-numeric summary value). */
typedef struct record_col {
    const char *name;      /* with its unit: boost_bar, pmax_bar (per cylinder: pmax_bar_cylK) */
    const char *unit;      /* "bar", "1", "-" for text */
    const char *meaning;   /* one line */
    int digits;            /* significant digits written */
    double (*get)(const record_cycle *c);
    double (*get_cyl)(const record_cyl *c);
    double (*get_sum)(const record_summary *s);
    const char *(*text)(const record_summary *s);
} record_col;

/* The columns of a table, in the order they are written. */
const record_col *record_columns(record_table t, size_t *n);

/* Find a column by its written name: "boost_bar", "pmax_bar_cyl3" (*cyl = 2), "pmax_bar" (an
 * engine-level aggregate, *cyl = -1).  NULL if the table has no such column. */
const record_col *record_find(record_table t, const char *name, int n_cyl, int *cyl);

/* The value of column c of a cycle (cyl: 0-based cylinder for a per-cylinder column). */
double record_cycle_value(const record_col *c, const record_cycle *r, int cyl);

/* The written name of column c for cylinder cyl (0-based, -1: not per cylinder) into buf. */
void record_col_name(const record_col *c, int cyl, char *buf, size_t n);

/* Fill the cycle's derived values (air-fuel ratio, bsfc) from its cylinders; call once a row's
 * cylinders are complete. */
void record_cycle_finish(record_cycle *r);

#endif
