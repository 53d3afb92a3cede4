/* calib_ private: the handle shared by calib.c (problem, optimisation) and calib_stats.c
 * (Jacobian, covariance, identifiability).  Nothing here is public. */
#ifndef TDSIM_CALIB_IMPL_H
#define TDSIM_CALIB_IMPL_H

#include "tdsim/calib.h"

#include <time.h>

/* Why the objective wrapper asked NLopt to stop. */
typedef enum calib_stop {
    CALIB_STOP_NONE = 0,
    CALIB_STOP_INTERRUPT,  /* the interrupt flag */
    CALIB_STOP_CALLBACK,   /* a callback failed (its status in cb_status) */
    CALIB_STOP_BUDGET      /* the run's share of evaluations is spent */
} calib_stop;

struct calib {
    size_t n, m;
    char name[CALIB_MAX_PARAMS][CALIB_NAME_MAX];
    char unit[CALIB_MAX_PARAMS][CALIB_UNIT_MAX];
    calib_param p[CALIB_MAX_PARAMS];   /* name/unit point into the arrays above */
    double log_lo[CALIB_MAX_PARAMS];   /* ln(lower) of a log parameter */
    double width[CALIB_MAX_PARAMS];    /* upper - lower, or ln(upper/lower) */
    calib_residual_fn fn;
    void *fn_ctx;
    calib_options o;
    char local_name[64], global_name[64];
    int local_alg, global_alg, has_global; /* nlopt_algorithm values */

    /* the run */
    struct timespec t0;
    double *u, *x, *r;                 /* the objective wrapper's scratch (n, n, m) */
    double *best_u, *best_x, *best_r;  /* n, n, m */
    int best_r_valid;                  /* best_r holds the residuals at best_x */
    double *recheck_r;                 /* m: the recheck's residuals at best_x */
    double best_f, worst_good_f;
    int have_best;
    double *cache_u;                   /* one point whose objective is known (a run's start) */
    double cache_f;
    int cache_valid;
    int evals, run_evals, run_cap;
    calib_stage stage;
    int start_index, starts;
    calib_stop stop;
    td_status cb_status;
    td_error cb_err;
    void *current_opt;                 /* the nlopt_opt running (for nlopt_force_stop) */
    int run_improved;                  /* the best improved during this NLopt run */
    double run_best_f;                 /* the best objective of this NLopt run */

    /* the result and its arrays */
    calib_result res;
    double *res_start_objective;       /* starts */
    double *jac;                       /* m x n, user units */
    double *jac_u;                     /* m x n, per unit u */
    double *points;                    /* (2n + 1) x m: residuals at the Jacobian's points */
    double *pts_u;                     /* (2n + 1) x n */
    td_status *pts_status;
    td_error *pts_err;
    double *cov, *cov_s, *se, *ci_lo, *ci_hi, *corr, *colnorm, *eval_, *evec, *a_work;
    double *dep_comb;                  /* n x n x n: each dependency's combinations */
    int *dep_inv;                      /* n x n: each dependency's parameters */
    double *dep_work, *dep_vec, *dep_val; /* n x n, n x n, n: a group's eigen-problem */
    int *at_bound, *covers, *inf_var;
    calib_dependency *deps;
};

/* x (user units) from u in [0, 1] (clamped to the bounds). */
void calib_x_from_u(const calib *c, const double *u, double *x);

/* u from x (user units). */
void calib_u_from_x(const calib *c, const double *x, double *u);

/* dx/du of parameter j at x. */
double calib_dxdu(const calib *c, size_t j, double x);

/* The statistics at best_x (calib_stats.c).  Leaves have_stats = 0 and a message in stats_msg
 * when the Jacobian cannot be computed; returns TD_ERR_INTERRUPTED if the flag was set while
 * it ran, else TD_OK. */
td_status calib_statistics(calib *c);

#endif
