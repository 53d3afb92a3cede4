/* calib_: fitting parameters to data (weighted least squares with NLopt) and the statistics
 * that say how well the data determine them.
 *
 * A problem is n parameters (name, unit, bounds, start, lin or log scale) and a residual
 * function r(x) -> m residuals already divided by their sigmas, so that chi^2 = sum r_i^2.
 * calib_run minimises sum rho(r_i) over the box of the bounds (rho(r) = r^2, or Huber's loss),
 * in up to three stages: the start point; an optional global NLopt stage with its own budget;
 * a local NLopt stage from the best point so far and from starts-1 scattered points.  At the
 * optimum it computes the Jacobian of the residuals by finite differences (its points on the
 * caller's threads) and from it the covariance s^2 (J^T J)^-1, standard errors, 95 % intervals,
 * correlations, the eigen-decomposition of J^T J and the parameter combinations the data cannot
 * tell apart, in words.
 *
 * Scaling.  The optimiser works in u in [0, 1]^n: u = (x - lower)/(upper - lower) for a lin
 * parameter, u = ln(x/lower)/ln(upper/lower) for a log one (which is therefore optimised in log
 * space).  xtol_rel, initial_step and diff_step are fractions of this unit range: NLopt stops
 * when a step changes every u by less than xtol_rel.
 *
 * Objective.  none: sum r_i^2 (= chi^2).  huber: sum rho(r_i) with rho(r) = r^2 for |r| <=
 * delta and 2 delta |r| - delta^2 beyond (delta in sigma units; equal to chi^2 when no
 * residual exceeds delta; the default 1.345 keeps 95 % of the least-squares efficiency for
 * normal errors, Huber 1981).
 *
 * A residual function that fails (a td_status other than TD_OK, or a non-finite residual)
 * marks an unphysical point: the optimiser is given a penalty (10 x the largest objective of a
 * good point so far, + 1; NLopt's local methods need a finite value) and moves on.  Only a
 * failing start point stops the calibration (with the function's status and message).
 *
 * Statistics (at the best point, after the optimisation; not after an interrupt):
 *  - J: central differences with steps of diff_step in u (one-sided second order
 *    (-3 r0 + 4 r1 - r2)/(2h) at a bound, so that no point leaves the box), or forward ones.
 *  - The analysis uses J with its columns scaled to unit length ("scaled parameters",
 *    Belsley, Kuh & Welsch 1980): A = Js^T Js has a unit diagonal, its eigenvalues sum to n,
 *    and its condition number measures only how nearly the parameters' effects are collinear,
 *    whatever their units and bounds.  A parameter without effect has a zero column.  Eigen-
 *    values below rank_rtol x the largest count as zero; the rank r is the number of the
 *    others.
 *  - Covariance s^2 A^+ (on the rank-r eigen-space), mapped back to user units.  A parameter
 *    with a component of at least null_component in a zero eigenvector has infinite variance
 *    (std_error = +inf, its correlations NaN).  s^2 = chi^2/(m - r) (loss none), or Huber's
 *    K^2 [sum psi^2/(m - r)]/[sum psi'/m]^2 with K = 1 + (r/m) var(psi')/mean(psi')^2 (Huber
 *    1981, Sec. 7.6), both from the recheck's residuals when there is one (see recheck in
 *    calib_options), else the best point's.  When m <= r, or with sigmas_known, s^2 = 1
 *    (the sigmas are taken as they are given) and the intervals use the normal quantile 1.96
 *    instead of Student's t.
 *  - 95 % intervals: x +- t se (lin); exp(ln x +- t se_ln) (log: positive and asymmetric).
 *    Not clipped to the bounds; covers_range flags an interval that contains [lower, upper].
 *    A parameter at a bound (within xtol_rel of it, at_bound) has an optimum where the
 *    objective's slope is not zero, so its statistics are only indicative.
 *  - Dependencies: an eigen-direction is "flat" when its condition index
 *    sqrt(lambda_max/lambda_k) exceeds dependency_index (30: Belsley, Kuh & Welsch's "strong"
 *    dependency) or its eigenvalue counts as zero.  A flat direction is "not identifiable"
 *    when its eigenvalue is zero or its 95 % interval moves one of its parameters by at least
 *    half its range either way (the data do not settle it within the bounds); the others are
 *    strong correlations the data still resolve.  Each kind is described in groups, from the
 *    projector P onto its flat directions (independent of the basis the eigensolver chose when
 *    eigenvalues coincide): parameters with P_jj >= f^2 max P_jj take part (f =
 *    involved_fraction, 0.2: a fifth of the largest component), linked when |P_ij| >= f^2
 *    max P_jj.  A group of p parameters with d flat directions determines p - d
 *    combinations (P's null space within the group): "c2 and c3 only enter as c2 + 0.41 c3
 *    here: the data cannot tell apart changes with dc2 : dc3 = 1 : -2.4", or "c5 has no
 *    effect on the residuals here" (a zero column of J: its norm below sqrt(rank_rtol) of
 *    the largest, in range units).
 *
 * Determinism: for a given problem, seed and thread count the evaluations and results are the
 * same from run to run (NLopt's random algorithms are seeded with nlopt_srand before each
 * NLopt run; NLopt keeps its generator per thread, so calibrations on other threads do not
 * disturb it; the scattered starts come from a Halton design shifted by a seeded generator;
 * the Jacobian's points are assigned to threads statically).  Only elapsed times differ.
 *
 * Budget: evaluation 1 is the start point; the global stage has global_maxeval evaluations,
 * the start and the local stage maxeval together, shared by the local runs (what one leaves
 * passes on).  The count never exceeds `planned` (a run that reaches its share is stopped and
 * reported as MAXEVAL_REACHED even where NLopt itself would overshoot by a few).  The
 * Jacobian's evaluations (n forward, 2n central, + 1 if the best point's residuals are not
 * known) come on top.
 *
 * Threads: the residual function is called from the calling thread (worker 0) during the
 * optimisation and from `threads` threads (workers 0..threads-1) for the Jacobian; it must be
 * safe to call from several threads at once.  Library code: nothing is printed.
 */
#ifndef TDSIM_CALIB_H
#define TDSIM_CALIB_H

#include <stddef.h>
#include "tdsim/error.h"

#define CALIB_MAX_PARAMS 64
#define CALIB_MAX_THREADS 64
#define CALIB_NAME_MAX 128
#define CALIB_UNIT_MAX 32
#define CALIB_TEXT_MAX 1024

typedef struct calib calib; /* opaque: the problem, its options and its last result */

typedef enum calib_scale { CALIB_LIN = 0, CALIB_LOG = 1 } calib_scale;
typedef enum calib_loss { CALIB_LOSS_NONE = 0, CALIB_LOSS_HUBER = 1 } calib_loss;
typedef enum calib_diff { CALIB_DIFF_CENTRAL = 0, CALIB_DIFF_FORWARD = 1 } calib_diff;

/* One parameter.  A zero-initialised struct has no admissible range and lin scale. */
typedef struct calib_param {
    const char *name;        /* "friction.c1" (copied; unique, non-empty) */
    const char *unit;        /* its user unit ("bar"); NULL: none (copied) */
    double lower, upper;     /* bounds in user units: finite, lower < upper */
    double start;            /* user units, lower <= start <= upper */
    calib_scale scale;       /* CALIB_LOG needs lower > 0 */
    int has_range;           /* 1: the bounds must lie within [range_min, range_max] */
    double range_min, range_max; /* the admissible range (the registry's), user units */
} calib_param;

/* Fill r[0..m-1] with the residuals at x[0..n-1] (user units), each divided by its sigma.
 * worker (0..threads-1) tells concurrent calls apart (per-worker scratch, warm starts).
 * Return TD_OK, or a failure (with a message in err) for a point where the model fails. */
typedef td_status (*calib_residual_fn)(void *ctx, int worker, const double *x, double *r,
                                       td_error *err);

/* An evaluation history (for a resumed calibration): rows evaluations of the same problem. */
typedef struct calib_history {
    size_t rows;
    const double *x;         /* rows x n, row-major, user units */
    const double *objective; /* rows; a non-finite value or a penalty marks a bad point */
} calib_history;

typedef enum calib_stage {
    CALIB_STAGE_START = 0,   /* the start point */
    CALIB_STAGE_GLOBAL = 1,  /* the global NLopt stage */
    CALIB_STAGE_LOCAL = 2    /* a local NLopt run (from start `start` of `starts`) */
} calib_stage;

/* What the progress and improvement callbacks see (pointers valid during the call only). */
typedef struct calib_progress {
    int evaluation;          /* 1-based; a resumed run continues after its history's rows */
    int planned;             /* global_maxeval (with a global stage) + maxeval */
    calib_stage stage;
    int start, starts;       /* local stage: the run (0 = from the best point so far) */
    const double *x;         /* this evaluation's parameters, user units */
    double objective;        /* its objective (the penalty for a bad point) */
    int bad;                 /* 1: the residual function failed here */
    const char *bad_msg;     /* its message ("" if good) */
    const double *best_x;    /* best point so far, user units */
    double best_objective;
    int best_evaluation;
    double elapsed_s;        /* wall time since calib_run began */
} calib_progress;

/* A callback; returning a failure stops the calibration with that status (best point kept). */
typedef td_status (*calib_callback)(void *ctx, const calib_progress *p, td_error *err);

typedef struct calib_options {
    const char *algorithm;   /* local NLopt algorithm, derivative-free (default "LN_BOBYQA") */
    const char *global;      /* NULL or "none": no global stage; else e.g. "GN_CRS2_LM" */
    int global_maxeval;      /* evaluations of the global stage (default 500) */
    int maxeval;             /* evaluations of the start and the local stage (default 300) */
    double xtol_rel;         /* NLopt's step tolerance, fraction of the range (default 1e-4) */
    double initial_step;     /* first step of a local run, fraction of the range (0.1) */
    int starts;              /* local runs: 1 + starts-1 scattered points (default 1) */
    unsigned long seed;      /* seeds the global stage and the scattered starts (default 1) */
    calib_loss loss;         /* default none */
    double huber_delta;      /* Huber's delta in sigma units (default 1.345) */
    calib_diff diff;         /* Jacobian differences (default central) */
    double diff_step;        /* their step, fraction of the range (default 1e-3) */
    int threads;             /* threads for the Jacobian's points, 1..CALIB_MAX_THREADS (1) */
    int sigmas_known;        /* 1: s^2 = 1 instead of chi^2/(m - r) (default 0) */
    double rank_rtol;        /* eigenvalues below this x the largest are zero (1e-10) */
    double null_component;   /* a component this large in a zero eigenvector: variance
                                infinite (default 1e-3) */
    double dependency_index; /* condition index that makes a dependency (default 30) */
    double involved_fraction;/* a parameter takes part in a dependency when its component in
                                the flat directions is at least this fraction of the largest
                                (default 0.2) */
    calib_callback progress; /* after every evaluation (NULL: none) */
    calib_callback improved; /* after every evaluation that lowers the best objective, right
                                after its progress call (so a history written by progress
                                already holds the point improved is told about) */
    void *callback_ctx;
    const volatile int *interrupt; /* nonzero: stop before the next evaluation, keep the best */
    const calib_history *resume;   /* non-NULL: start from its best row (see calib_run) */
    calib_residual_fn recheck;     /* non-NULL: after the optimisation, before the statistics,
                                      the residuals at the best point once more (worker 0), by
                                      an evaluation that does not depend on the path that
                                      reached it; their chi^2 is chi2_recheck and s^2 comes
                                      from them.  Its failure is not the calibration's: the
                                      result says so (recheck_msg) and keeps the best point's */
} calib_options;

/* A group of parameters whose effects are (nearly) collinear: what the data determine of
 * them and what not (see "Dependencies" at the top of this file). */
typedef struct calib_dependency {
    int identifiable;        /* 0: not identifiable: the data do not settle its flat
                                directions within the bounds (or their eigenvalue is zero) */
    int zero;                /* one of its directions has a zero eigenvalue */
    int n_params;            /* parameters in the group */
    int n_flat;              /* its flat eigen-directions */
    int n_combinations;      /* n_params - n_flat: the combinations the data determine */
    double condition_index;  /* the largest of its directions; +inf for a zero eigenvalue */
    double half_width;       /* the largest 95 % half-width along its directions, as a fraction
                                of the range of the parameter moved most; +inf for zero */
    const int *involved;     /* n: 1 for its parameters */
    const double *combinations; /* n_combinations x n_params: the coefficients on x (user
                                units, the group's parameters in index order) of each
                                determined combination, linearised at the optimum */
    char text[CALIB_TEXT_MAX];
} calib_dependency;

typedef struct calib_result {
    size_t n, m;
    /* the optimisation */
    const double *x;          /* best point, user units */
    const double *residuals;  /* m, at x */
    double objective;         /* sum rho(r_i) at x */
    double chi2;              /* sum r_i^2 at x */
    int have_recheck;         /* 1: the recheck's residuals are there (chi2_recheck) */
    double chi2_recheck;      /* sum r_i^2 of the recheck at x (NaN: none, or it failed) */
    const double *recheck_residuals; /* m, or NULL */
    char recheck_msg[TD_ERROR_MSG_MAX]; /* why a recheck asked for is missing ("" if none) */
    double objective_start;   /* at the start point (a resumed run: its history's first row) */
    int best_evaluation;
    int evaluations;          /* of the optimisation, a resumed history's rows included */
    int planned;
    int bad_evaluations;
    char last_bad_msg[TD_ERROR_MSG_MAX];
    int nlopt_code;           /* nlopt_result of the run that found the best point */
    const char *nlopt_result; /* its name: "XTOL_REACHED", "MAXEVAL_REACHED", "FORCED_STOP" */
    int converged;            /* that run stopped on a tolerance (SUCCESS, STOPVAL, FTOL, XTOL) */
    int interrupted;          /* stopped by the interrupt flag */
    int starts_done;
    const double *start_objective; /* starts_done: best objective of each local run */
    /* the statistics */
    int have_stats;           /* 0: interrupted, stopped, or the Jacobian failed (stats_msg) */
    char stats_msg[TD_ERROR_MSG_MAX];
    int jacobian_evaluations;
    const double *jacobian;   /* m x n row-major: d r_i / d x_j, user units */
    int rank;
    int dof;                  /* m - rank */
    double s2;                /* the residual variance factor (see the top of this file) */
    int s2_from_sigmas;       /* 1: s^2 = 1 (sigmas_known, or m <= rank) */
    double t95;               /* the 97.5 % quantile used (Student's t with dof, or normal) */
    const double *covariance; /* n x n, user units; +inf / NaN where not identifiable */
    const double *std_error;  /* n */
    const double *ci95_low, *ci95_high; /* n */
    const double *correlation;/* n x n */
    const int *at_bound;      /* n: -1 at the lower bound, +1 at the upper, 0 inside */
    const int *covers_range;  /* n: the 95 % interval contains [lower, upper] */
    const double *column_norm;/* n: |column j of J| in user units (the scaling) */
    const double *eigenvalues;/* n, descending, of A = Js^T Js */
    const double *eigenvectors; /* n x n row-major; column k belongs to eigenvalues[k] */
    double condition_number;  /* lambda_max / lambda_min of A; +inf when rank < n */
    size_t n_dependencies;    /* groups: the not identifiable first, then the strong */
    const calib_dependency *dependencies;
    size_t n_unidentifiable;  /* groups with identifiable == 0 */
} calib_result;

/* The defaults named in calib_options. */
void calib_options_default(calib_options *o);

/* Check one parameter: name, finite bounds in order and within the admissible range, start
 * within the bounds, log scale with lower > 0.  The message names the parameter. */
td_status calib_check_param(const calib_param *p, td_error *err);

/* Check an NLopt algorithm name for the local (global = 0) or the global stage: known,
 * derivative-free, respecting bounds, of the right kind.  Case and an "NLOPT_" prefix are
 * ignored.  An unknown name's message lists the close matches. */
td_status calib_check_algorithm(const char *name, int global, td_error *err);

/* Build a problem: n parameters (copied), m residuals, the residual function, the options
 * (copied; NULL: defaults).  Checks everything calib_run would reject. */
td_status calib_create(const calib_param *params, size_t n, size_t m, calib_residual_fn fn,
                       void *fn_ctx, const calib_options *o, calib **out, td_error *err);

void calib_free(calib *c);

/* Run the calibration and then the statistics.  TD_OK also when NLopt stopped on its budget
 * (see converged).  With the interrupt flag: TD_ERR_INTERRUPTED, the result holding the best
 * point so far (no statistics).  A callback's failure: its status, likewise.  A failing start
 * point: the residual function's status.  A resumed run (options.resume) takes the history's
 * best row as its start, numbers its evaluations after the history's, skips the global stage
 * and the scattered starts, and gives its local run the budget the history left (none: the
 * history's best point is the result, with MAXEVAL_REACHED). */
td_status calib_run(calib *c, td_error *err);

/* The result of the last calib_run (valid until the next calib_run or calib_free). */
const calib_result *calib_get_result(const calib *c);

/* The standard error of the combination sum_j a_j x_j (user units) at the optimum: +inf when
 * it changes along a zero eigen-direction, NaN without statistics. */
double calib_combination_se(const calib *c, const double *a);

/* Name of a stage ("start", "global", "local"). */
const char *calib_stage_name(calib_stage s);

/* Eigen-decomposition of the symmetric n x n matrix a (row-major, destroyed) by cyclic Jacobi
 * rotations: values descending, vectors n x n row-major with column k for values[k] (its
 * largest component positive, so that the signs do not depend on rotation order).  Stops
 * when the off-diagonal norm is below rtol x the Frobenius norm; returns the sweeps used, or
 * -1 if max_sweeps were not enough (the values are then the best so far). */
int calib_eigen_sym(size_t n, double *a, double *values, double *vectors, double rtol,
                    int max_sweeps);

/* Quantile of Student's t distribution with dof > 0 degrees of freedom: P(T <= t) = p,
 * 0 < p < 1 (bisection on the CDF from the regularised incomplete beta function; above 1e5
 * degrees of freedom the Cornish-Fisher expansion about the normal).  NaN outside. */
double calib_t_quantile(double p, double dof);

/* Quantile of the standard normal distribution, 0 < p < 1 (NaN outside). */
double calib_normal_quantile(double p);

#endif
