/* solve_: the SUNDIALS drivers — ARKODE explicit Runge-Kutta integration of the engine in crank
 * angle, fixed-step (the paper's 1/4 deg closed / 1/2 deg open scheme) or error-controlled, and
 * KINSOL's Anderson-accelerated fixed-point iteration for periodic steady states.
 *
 * Integration (ARKODE ERKStep, Reynolds et al., SUNDIALS 6.4): methods
 *   rk4   classical 4th-order Runge-Kutta (4 stages)                 auto, fixed step
 *   heun  Heun-Euler 2(1)                                             cheap
 *   bs3   Bogacki-Shampine 3(2), FSAL                                  auto, adaptive (default)
 *   dp5   Dormand-Prince 5(4), FSAL
 *   kw3   Knoth-Wolke 3(0), low storage, no error estimate             fixed step only
 *   rkc   Runge-Kutta-Chebyshev, 2nd order, s stages for a stiff real spectrum (rkc.c; not
 *         ARKODE's)                                                    auto, adaptive (default)
 * A right-hand side returning > 0 (an unphysical state) makes the adaptive integrator retry
 * with a smaller step (SUNDIALS' recoverable-error convention).
 *
 * Steady state (KINSOL, KIN_FP strategy with Anderson acceleration; Walker & Ni 2011): the
 * periodic state is the fixed point x = G(x) of the one-cycle map; iteration stops when
 * max_i |G(x)_i - x_i| / scale_i < tol.  Plain relaxation (x <- G(x)) is available for
 * comparison.
 */
#ifndef TDSIM_SOLVE_H
#define TDSIM_SOLVE_H

#include "tdsim/error.h"
#include "tdsim/param.h"

typedef enum { SOLVE_FIXED = 0, SOLVE_ADAPTIVE = 1 } solve_scheme;

typedef struct solver_params { /* [solver] */
    int scheme;        /* solve_scheme */
    int method;        /* index into the method list of solve.c */
    double step_closed, step_open; /* rad */
    double rtol, atol_scale;
    double max_step;   /* rad, adaptive */
    double pi_lin;     /* orifice regularisation pressure ratio */
    int max_steps;     /* per call, adaptive */
    int rkc_max_stages; /* method rkc */
} solver_params;

typedef enum { STEADY_ACCEL = 0, STEADY_PLAIN = 1, STEADY_NONE = 2 } steady_method;

typedef struct steady_params { /* [steady] */
    int method;        /* steady_method */
    double tol;        /* scaled residual of the slow states */
    int max_cycles;
    int anderson_m;
    double damping;
    int warmup;        /* plain cycles before the accelerated iteration */
    double eta_guess;  /* indicated efficiency guessed for the governed search's rack gain */
    double shaft_tol;  /* turbocharger: mean power imbalance / compressor power at convergence */
    double shaft_gain; /* held turbocharger: relative speed change per relative power imbalance */
} steady_params;

extern const param_section solver_param_section; /* [solver] */
extern const param_section steady_param_section; /* [steady] */

typedef struct solve solve; /* opaque integrator handle; it stores the last error message */

/* Right-hand side: dy/dphi at (phi, y).  Return 0, > 0 recoverable, < 0 fatal. */
typedef int (*solve_rhs_fn)(double phi, const double *y, double *dy, void *user);

/* Create an integrator for n states from (phi0, y0).  scale[i] is the typical magnitude of y[i]
 * (absolute tolerance atol_scale * scale[i] in adaptive mode).  passive (NULL: none) flags with 1
 * the states no other state's rate reads (running integrals); RKC leaves them out of its spectral-radius
 * estimate, the other methods do not need it.  weigh_by (n indices, or NULL): RKC counts state i's
 * error times min(1, |y_j| / scale_j) of j = weigh_by[i] (-1: as it is), a chamber's temperature
 * by the mass it holds; the ARKODE methods (the former default, kept as it was for comparison)
 * weigh every state alone. */
td_status solve_create(int n, solve_rhs_fn f, void *user, const solver_params *p, double phi0,
                       const double *y0, const double *scale, const unsigned char *passive,
                       const int *weigh_by, solve **out, td_error *err);

/* Advance by one step: fixed mode a step of h (shortened to end at phi_stop); adaptive mode one
 * internal step, not past phi_stop.  On return *phi and y hold the new point. */
td_status solve_step(solve *s, double h, double phi_stop, double *phi, double *y, td_error *err);

/* Called after each step (fixed mode) or at each output point (adaptive mode) with the state;
 * return 0 to go on, non-zero to stop the advance there. */
typedef int (*solve_step_fn)(double phi, const double *y, void *user);

/* Advance to phi_stop, stopping exactly there: fixed mode with steps of h (the last one
 * shortened), calling cb after every step; adaptive mode with error control, calling cb at
 * every multiple of out_dphi and at phi_stop (dense output between the steps), or, with
 * out_dphi <= 0, after every internal step.  On return *phi
 * and y hold the last point reached; *stopped is set if cb asked to stop. */
td_status solve_advance(solve *s, double h, double phi_stop, double out_dphi, solve_step_fn cb,
                        void *cb_user, double *phi, double *y, int *stopped, td_error *err);

/* State at phi inside the last step (dense output; adaptive mode), into y. */
td_status solve_dense(solve *s, double phi, double *y, td_error *err);

/* Restart from (phi, y) after a discrete change of the state or the right-hand side. */
td_status solve_reset(solve *s, double phi, const double *y, td_error *err);

/* Called after every attempted step of the adaptive rkc method (accepted or rejected): its
 * start phi, size h, stages, error norm (<= 1 accepts; INFINITY: the right-hand side called a
 * stage unphysical), the state with the largest weighted error (-1: none) and whether it was
 * accepted.  Observing changes nothing. */
typedef void (*solve_attempt_fn)(void *user, double phi, double h, int stages, double err,
                                 int limiting, int accepted);

/* 1 if the solver block selects the rkc method (method rkc, or auto on adaptive steps). */
int solve_is_rkc(const solver_params *p);

#define SOLVE_NEEDS_RKC                                                                           \
    "the step anatomy needs the rkc method (solver.scheme = adaptive with solver.method = auto, " \
    "or solver.method = rkc)"

/* Install (fn NULL: remove) the attempt observer.  TD_ERR_INPUT unless the method is the
 * adaptive rkc (the ARKODE methods and the fixed scheme do not report their attempts). */
td_status solve_set_attempt_observer(solve *s, solve_attempt_fn fn, void *user, td_error *err);

/* Counters: steps taken, right-hand-side evaluations, failed steps. */
void solve_stats(const solve *s, long *steps, long *rhs_evals, long *fails);

void solve_free(solve *s);

/* One evaluation of the cycle map G(x) into gx.  Return TD_OK or an error. */
typedef td_status (*steady_map_fn)(const double *x, double *gx, void *user, td_error *err);

/* Called when the solver adopts the last evaluated point as its new base: a map that carries
 * hidden state between evaluations (the fast in-cylinder states) updates it only here, so that
 * G stays one fixed function during an accelerated round. May be NULL. */
typedef void (*steady_accept_fn)(void *user);

typedef struct steady_result {
    int evals;        /* cycle evaluations */
    double residual;  /* final max |G(x) - x| / scale */
    int converged;
} steady_result;

/* Find x = G(x) for n unknowns from the guess in x (overwritten with the solution); scale
 * as in solve_create.  p->method selects Anderson-accelerated (KINSOL) or plain relaxation.
 * Accelerated: warm-up plain cycles, then KINSOL rounds.  A round's answer is the last point
 * it evaluated (accepted as the new base), its residual max |G(x) - x| / scale known from that
 * evaluation: below tol, it is the solution (and its evaluation the last one run), else the next
 * round starts from its image.  No point is evaluated twice in a row.  A round whose
 * extrapolation the map cannot
 * evaluate (an unphysical state) is abandoned for a plain step from the last good point and
 * the next round is damped. */
td_status steady_solve(int n, steady_map_fn G, steady_accept_fn accept, void *user, double *x,
                       const double *scale, const steady_params *p, steady_result *res,
                       td_error *err);

#endif
