/* meas_: measurements named in a case — the [measurement.NAME] sections and their files.
 *
 * A case names any number (up to MEAS_MAX) of measurements, each a section [measurement.NAME]
 * with `file` (relative to the file that names it) and `kind`:
 *   trace    crank-angle cylinder pressure as an indicating system exports it: a text table
 *            (table_: commas, tabs or blanks; optional header), the angle in column
 *            `angle_column` and then one pressure column per recorded cycle (or one mean
 *            column).  The angles must increase by one step and cover one 720 deg cycle, either
 *            half open (-360 ... 359.5 at 0.5 deg) or closed (-360 ... 360; the last row, the
 *            first again, is dropped); `angle_origin_deg` is the angle the file calls firing
 *            TDC.  Pressures in `pressure_unit` (bar, kPa, MPa, Pa, psi), absolute or gauge
 *            (`pressure_reference`; gauge adds `ambient_pressure_bar`).  `cycles` picks columns
 *            ("all", or "1-20, 25": 1-based among the pressure columns).  Its channel is p_bar.
 *            The processing keys (pegging, tdc_shift_deg, ...) are ptrace_'s (ptrace.h);
 *            `tdc_from = NAME` takes the shift (given or found) of trace measurement NAME, the
 *            motored trace of the same indicating system.
 *   cycles   a per-cycle series (a transient): a header names the columns as in cycles.csv,
 *            aligned with the model's cycles on `cycle` or on `t_s` (`align`).
 *   points   steady operating points, one row each: the columns named by `inputs` set the point
 *            (default speed_rpm and whichever of rack_mm, load_pct there is; brake_torque_Nm and
 *            any model key written section.key may be inputs too), every other column is a
 *            measured output named as a cycles.csv or summary.csv column (per cylinder
 *            NAME_cylK); a column `label_column` (default "point") names the rows.
 * Noise: sigma.COLUMN (absolute, in the column's unit) and sigma_rel.COLUMN (relative), or a
 * column COLUMN_sigma in the file (per row; it wins over the keys).  `set` changes the model for
 * this measurement only ("section.key=value; section.key=value").  `weight` scales its share.
 *
 * Reading checks everything a comparison needs and fails with TD_ERR_INPUT and
 * "FILE:LINE: what is wrong": a missing or unknown column (with the close names), a non-monotone
 * or gappy angle, a cycle that is not 720 deg, a cell that is not a number (NaN included), a
 * sigma key for a channel the file does not have.  The block (meas_case) embeds the sweep case
 * first; meas_case_registry extends its registry with the family.
 */
#ifndef TDSIM_MEAS_H
#define TDSIM_MEAS_H

#include <stddef.h>
#include "tdsim/case.h"
#include "tdsim/effect.h"
#include "tdsim/error.h"
#include "tdsim/param.h"
#include "tdsim/ptrace.h"
#include "tdsim/record.h"
#include "tdsim/sweep.h"
#include "tdsim/table.h"

struct cfg;

#define MEAS_MAX 16          /* [measurement.NAME] sections in a case */
#define MEAS_CHANNELS_MAX 96 /* outputs of a points or cycles file */
#define MEAS_INPUTS_MAX 8    /* input columns of a points file */

typedef enum { MEAS_TRACE = 0, MEAS_CYCLES = 1, MEAS_POINTS = 2 } meas_kind;
typedef enum { MEAS_BAR = 0, MEAS_KPA, MEAS_MPA, MEAS_PA, MEAS_PSI } meas_unit;
typedef enum { MEAS_ABSOLUTE = 0, MEAS_GAUGE = 1 } meas_reference;
typedef enum { MEAS_ALIGN_CYCLE = 0, MEAS_ALIGN_TIME = 1 } meas_align;

typedef struct meas_params { /* [measurement.NAME] */
    char name[PARAM_NAME_MAX];
    char file[PARAM_STR_MAX];
    int kind;                   /* meas_kind */
    char description[PARAM_STR_MAX];
    double weight;
    char set[PARAM_STR_MAX];    /* model overrides of this measurement */
    param_real_map sigma;       /* user units of each channel */
    param_real_map sigma_rel;   /* fractions */
    /* points */
    char inputs[PARAM_STR_MAX];
    char label_column[PARAM_STR_MAX];
    /* cycles */
    int align;                  /* meas_align */
    /* trace */
    int angle_column;           /* 1-based */
    int pressure_unit;          /* meas_unit */
    int pressure_reference;     /* meas_reference */
    double ambient_pressure;    /* Pa */
    int cylinder;               /* 1-based */
    double angle_origin;        /* rad */
    char cycles[PARAM_STR_MAX];
    char tdc_from[PARAM_STR_MAX]; /* take the TDC shift of this (motored) trace measurement */
    ptrace_params proc;
} meas_params;

extern const param_section meas_param_section; /* [measurement.NAME] */

/* A case with measurements: the sweep case, the measurements, and the switches and parameters of
 * the measurement effects (fxlib.h: [effects] tdc_offset = on, [tdc_offset]). */
typedef struct meas_case {
    sweep_case sc;
    meas_params meas[MEAS_MAX];
    effect_store mfx;
} meas_case;

/* The sweep case's registry, the measurement effects and the [measurement.NAME] family, placed
 * in meas_case. */
void meas_case_registry(param_registry *r);

/* The number of named measurements (they occupy meas[0 .. n-1], in order of appearance). */
int meas_count(const meas_case *mc);

/* What an input column of a points file sets. */
typedef enum {
    MEAS_IN_SPEED = 0,   /* speed_rpm: operating.speed_rpm */
    MEAS_IN_RACK,        /* rack_mm: operating.rack_mm on the dynamometer (crank fixed_speed) */
    MEAS_IN_LOAD,        /* load_pct: the load at the point, governed */
    MEAS_IN_TORQUE,      /* brake_torque_Nm: the load that gives this torque, governed */
    MEAS_IN_KEY          /* section.key: that model key */
} meas_input_kind;

typedef struct meas_input {
    char name[PARAM_NAME_MAX];
    int col;
    int kind;               /* meas_input_kind */
} meas_input;

/* A measured output column (points, cycles). */
typedef struct meas_channel {
    char name[PARAM_NAME_MAX];   /* as in the reports: boost_bar, pmax_bar_cyl3 */
    int col;                     /* its column in the table */
    int sigma_col;               /* COLUMN_sigma, or -1 */
    const record_col *rc;        /* its column of the record table */
    record_table table;          /* RECORD_CYCLE or RECORD_SUMMARY */
    int cyl;                     /* 0-based, -1 engine level */
    double sigma, sigma_rel;     /* from the keys (user unit, fraction); NaN: none */
} meas_channel;

/* A trace as read: pressures in Pa absolute. */
typedef struct meas_trace {
    int n, ncycles;
    double theta0, step;         /* rad: sample 0 from the file's firing TDC; the step */
    double *p;                   /* [c * n + i] */
    int *column;                 /* the file column (1-based) of each cycle */
    double sigma, sigma_rel;     /* of p_bar: bar, fraction; NaN: none */
} meas_trace;

/* One measurement read and checked. */
typedef struct meas_data {
    char name[PARAM_NAME_MAX];
    int kind;
    const char *file;            /* the params' path (borrowed) */
    meas_trace trace;
    table tab;                   /* points, cycles */
    meas_input in[MEAS_INPUTS_MAX];
    int nin;
    meas_channel ch[MEAS_CHANNELS_MAX];
    int nch;
    int x_col;                   /* cycles: the cycle or t_s column */
    int label_col;               /* points: the label column, or -1 */
} meas_data;

/* Read and check measurement p's file for the case c (its cylinders name the per-cylinder
 * columns; origins, may be NULL, place the keys in messages). */
td_status meas_read(const meas_params *p, const td_case *c, const struct cfg *origins,
                    meas_data *d, td_error *err);

void meas_free(meas_data *d);

/* The label of points row i ("FL1000", or "row 3"). */
void meas_point_label(const meas_data *d, size_t row, char *buf, size_t n);

/* Sigma of channel k at row i in the channel's unit (NaN: none given). */
double meas_sigma(const meas_data *d, int k, size_t row);

/* The table value of channel k at row i. */
double meas_value(const meas_data *d, int k, size_t row);

/* Parse a cycle selection "all" or "1-20, 25" for ncols columns into sel (1 = used); returns
 * the number selected, or -1 for bad text or a number outside 1..ncols. */
int meas_parse_cycles(const char *text, int ncols, unsigned char *sel);

#endif
