/* ptrace_: cylinder-pressure processing, the same for measured and model traces.
 *
 * A trace is one cylinder's pressure over one or more 720 deg cycles on a uniform crank-angle
 * grid.  Processing, in this order (Heywood 1988, ch. 9.2 and 10.3; Brunt & Emtage, SAE 970538
 * and SAE 960609 for pegging and phasing):
 *   1. TDC phasing: the grid angle theta_i = theta0 + i h (from the file's firing TDC) is moved
 *      to theta_i + tdc_shift (+ tdc_extra, a measurement effect's phasing error).  tdc_shift = auto (motored traces): the shift that puts the
 *      located feature of the cycle-mean trace where the thermodynamics put it: with
 *      tdc_method = loss_angle the pressure peak at -loss_angle (the thermodynamic loss angle:
 *      heat loss and blow-by make a motored cycle peak before TDC); with tdc_method = symmetry
 *      the axis of symmetry of the pressure curve (least squares of p(a + t) - p(a - t) over
 *      t in [5 deg, tdc_window]) at -loss_angle.  loss_angle = auto takes the model's own (its
 *      trace at the same operating point, located the same way).
 *   2. Pegging, per cycle (an offset c, p + c, after the fixed `offset`; plus peg_error, a
 *      measurement effect's error of the pegging): none; intake_bdc: the mean over intake BDC
 *      +- peg_window equals the intake pressure; polytropic: c and C, n that fit
 *      p + c = C V^-n best over the compression window [peg_from, peg_to] (n searched in
 *      [1.05, 1.6], C and c by linear least squares), i.e. the offset that makes the
 *      compression polytropic with one constant index.
 *   3. Cycle averaging: the mean trace; per cycle the net IMEP and pmax, their mean, standard
 *      deviation and COV = std / mean.
 *   4. Optional smoothing of the mean trace for the heat release (Savitzky-Golay, quadratic,
 *      over `smoothing` rad; 0: none).
 *   5. Apparent (net) heat-release rate by the single-zone first law of the closed chamber
 *      with tdsim's own thermodynamic data (thermo_),
 *          dQ/dtheta = d(m u_s(T, F))/dtheta + p dV/dtheta,   T = p V / (m R(F)),
 *      which for a constant mass and composition is the textbook
 *          dQ/dtheta = gamma/(gamma - 1) p dV/dtheta + 1/(gamma - 1) V dp/dtheta
 *      with gamma(T) = cp/cv of the gas; here the fuel burned so far (Q / LHV) adds to the gas
 *      mass m (from its IVC value) and turns air into products, raising the burned-gas
 *      fraction F from its IVC value by (1 + AFR_st) Q / (LHV m) (three passes), so that the
 *      integral from IVC to EVO is the chemical energy released minus the wall heat.  Start
 *      of combustion: the minimum of the cumulative heat release between SOI - 10 deg (IVC if
 *      no injection) and its maximum; CA10/50/90: where the rise from there reaches
 *      10/50/90 % (linear interpolation).
 *   6. Gross IMEP (int p dV over BDC..BDC through firing TDC) and net IMEP (the whole cycle)
 *      per displaced volume; polytropic indices of compression and expansion (least squares of
 *      ln p on ln V over the windows); pmax and its angle (parabola through the highest three
 *      samples); for a motored trace the loss angle -theta(pmax).
 * Angles are cylinder-local, rad, 0 = firing TDC; results are on the shifted grid, rotated to
 * start in [-2 pi, -2 pi + h).  Volumes are the chamber the pressure is measured in: the main
 * chamber V(theta) = V_offset + A x(theta) (kin_).  No state; results own their arrays.
 */
#ifndef TDSIM_PTRACE_H
#define TDSIM_PTRACE_H

#include <stddef.h>
#include "tdsim/error.h"
#include "tdsim/kin.h"
#include "tdsim/thermo.h"

typedef enum { PTRACE_PEG_NONE = 0, PTRACE_PEG_INTAKE_BDC = 1, PTRACE_PEG_POLYTROPIC = 2 } ptrace_peg;
typedef enum { PTRACE_TDC_LOSS_ANGLE = 0, PTRACE_TDC_SYMMETRY = 1 } ptrace_tdc_method;

/* How a trace is processed (a measurement's keys; SI).  NaN means auto where stated. */
typedef struct ptrace_params {
    double offset;          /* Pa added to every sample before the pegging (a transducer offset
                               known or fitted; the model's trace takes none) */
    int pegging;            /* ptrace_peg */
    double peg_pressure;    /* Pa, intake_bdc reference; NaN: the engine's intake pressure */
    double peg_window;      /* rad, half width around intake BDC */
    double peg_from, peg_to; /* rad, polytropic pegging window */
    double tdc_shift;       /* rad added to the grid angles; NaN: auto (motored) */
    int tdc_method;         /* ptrace_tdc_method */
    double loss_angle;      /* rad, the feature's angle before TDC; NaN: the model's */
    double tdc_window;      /* rad, half width of the symmetry fit */
    double smoothing;       /* rad, Savitzky-Golay window for the heat release; 0: none */
    double nc_from, nc_to;  /* rad, compression polytropic window */
    double ne_from, ne_to;  /* rad, expansion polytropic window */
    double hr_mass;         /* kg, gas mass for T in the heat release; NaN: the engine's */
    double hr_residual;     /* burned-gas fraction at IVC; NaN: the engine's */
    /* set by the measurement effects (fxlib.h), 0 otherwise: */
    double tdc_extra;       /* rad added to the shift, given or found (a phasing error) */
    double peg_error;       /* Pa added after the pegging (the pegging's error) */
} ptrace_params;

/* What the processing knows of the engine at the trace's operating point. */
typedef struct ptrace_engine {
    kin_geom g;             /* the cylinder (kin_geom_init done) */
    double V_offset;        /* m^3, chamber volume at TDC: V = V_offset + A x(theta) */
    double ivc, evo;        /* rad, local angles in [-2 pi, 2 pi) */
    double soi;             /* rad, start of injection (NaN: none, a motored cycle) */
    int motored;            /* no fuel burns */
    const thermo_db *db;
    double intake_pressure; /* Pa (auto pegging reference) */
    double mass_ivc;        /* kg in the chamber at IVC (auto hr_mass) */
    double F_ivc;           /* burned-gas fraction at IVC (auto hr_residual) */
    double loss_angle;      /* rad, the model's (auto loss_angle); NaN: unknown */
} ptrace_engine;

/* A trace: ncycles cycles of n samples, sample i of cycle c at theta0 + i step (rad). */
typedef struct ptrace_data {
    int n, ncycles;
    double theta0, step;
    const double *p;        /* Pa, [c * n + i] */
} ptrace_data;

typedef struct ptrace_result {
    int n, ncycles;
    double step;
    double *theta;          /* rad, shifted grid, ascending from [-2 pi, -2 pi + step) */
    double *p;              /* Pa, cycle mean after pegging */
    double *V;              /* m^3 */
    double *hrr;            /* J/rad, apparent net heat-release rate (from the smoothed mean;
                               0 outside IVC..EVO) */
    double *Q;              /* J, its integral from IVC (0 before IVC, its EVO value after) */
    double *imep_cycle;     /* Pa, net IMEP of each cycle */
    double *pmax_cycle;     /* Pa */
    double tdc_shift;       /* rad, applied (given or found) */
    int tdc_found;          /* 1: found by auto */
    double peg_offset;      /* Pa, mean offset added by the pegging */
    double pmax, pmax_angle;
    double imep_gross, imep_net;
    double n_comp, n_exp;
    double soc, ca10, ca50, ca90; /* rad (NaN motored or not found) */
    double q_total;         /* J, the cumulative rise from SOC to its maximum */
    double loss_angle;      /* rad, -pmax_angle of a motored trace (NaN fired) */
    double symmetry_axis;   /* rad, of a motored trace (NaN fired) */
    double imep_mean, imep_std, cov_imep; /* Pa, Pa, % */
    double pmax_mean, pmax_std, cov_pmax;
} ptrace_result;

/* Fill p with the defaults of the measurement keys (no pegging, no shift, ...). */
void ptrace_params_defaults(ptrace_params *p);

/* Process a trace (see above).  TD_ERR_INPUT with a message (no location: the caller adds the
 * file) for a trace the processing cannot use: a non-positive pressure after pegging, a
 * polytropic window without samples, auto phasing of a fired trace. */
td_status ptrace_process(const ptrace_data *d, const ptrace_params *pp, const ptrace_engine *e,
                         ptrace_result *r, td_error *err);

void ptrace_result_free(ptrace_result *r);

/* The value of a processed trace's array y (r->theta grid) at angle theta, by linear
 * interpolation, periodic over 4 pi. */
double ptrace_at(const ptrace_result *r, const double *y, double theta);

/* Wrap an angle into [-2 pi, 2 pi). */
double ptrace_wrap(double theta);

/* The chamber volume at theta. */
double ptrace_volume(const ptrace_engine *e, double theta);

#endif
