/* bench_: timing a case the way a user runs it, for `tdsim bench` and `make bench` — wall time
 * end to end (steady state included) and of the transient alone, the integrator's work per
 * cycle, the right-hand side's own cost, the largest deviation of the per-cycle outputs from a
 * reference run (1/16 deg RK4), the steady-state search cold, warm (from a neighbouring point's
 * state) and by plain relaxation, and the peak memory.  All runs go through one model handle, so
 * a comparison of two configurations is made in the same process.
 * Invariant: library code: nothing is printed; the caller reports the figures. */
#ifndef TDSIM_BENCH_H
#define TDSIM_BENCH_H

#include <stddef.h>
#include "tdsim/error.h"
#include "tdsim/model.h"

/* One timed run. */
typedef struct bench_stats {
    double wall_total;     /* s, steady state and transient */
    double wall_transient; /* s */
    double sim_time;       /* s simulated in the transient */
    int cycles;            /* reported cycles (the transient has one more, its lead-in) */
    int steady_evals;
    double steady_residual; /* the steady-state search's last residual (0: no search) */
    long steps, rhs_evals; /* of the transient */
    double rhs_time;       /* s in the right-hand side, transient */
    long max_rss_kb;       /* the process's peak resident memory after the run */
} bench_stats;

/* Run the case with the overrides (n of them) for `cycles` cycles (0: the case's) and time it;
 * rows (may be NULL) receives the per-cycle records (malloc'ed, *nrows of them). */
td_status bench_time(const model *m, const char *const *sets, size_t n, int cycles,
                     bench_stats *out, record_cycle **rows, int *nrows, td_error *err);

/* The reference run: RK4 on fixed 1/16 deg steps, its steady state searched to
 * BENCH_REF_STEADY_TOL (turbocharger power balance BENCH_REF_SHAFT_TOL, at most
 * BENCH_REF_MAX_CYCLES evaluations) from the case's own start, so that the deviation measures the
 * case's run against a converged periodic state rather than against another search's stopping
 * point (at the default steady.tol that point lies about as far from the fixed point as the
 * integration error: README, Speed).  Its per-cycle records go to rows as for bench_time; an error
 * says it was the reference's. */
#define BENCH_REF_STEP_DEG 0.0625
#define BENCH_REF_STEADY_TOL 1e-6
#define BENCH_REF_SHAFT_TOL 1e-5
#define BENCH_REF_MAX_CYCLES 1000
td_status bench_reference(const model *m, int cycles, bench_stats *out, record_cycle **rows,
                          int *nrows, td_error *err);

/* The largest deviation of rows a from the reference rows ref (the same cycles): relative, on
 * every per-cycle column but the map flags and the crank acceleration, |a - r| / max(|r|, 5 %
 * of the column's largest |r|); the events located between integrator points apart and
 * absolute: the angle columns (*_deg) in degrees, the timings (ms) in ms. */
typedef struct bench_deviation {
    double rel;            /* largest relative deviation */
    char column[96];       /* where */
    int cycle;
    double deg;            /* largest deviation of an angle column, deg */
    char deg_column[96];
    double ms;             /* largest deviation of a timing column, ms */
    char ms_column[96];
} bench_deviation;

void bench_deviation_of(const record_cycle *a, const record_cycle *ref, int n,
                        bench_deviation *out);

/* The steady state of the case cold, warm (starting from the steady state of the case with
 * the `neighbour` override, e.g. "operating.speed_rpm=1150") and by plain relaxation: the
 * cycle evaluations of each. */
td_status bench_steady(const model *m, const char *neighbour, int *cold, int *warm, int *plain,
                       td_error *err);

/* Where the transient's steps go: its attempts by the angle within the firing interval (720 deg
 * over the cylinders, from a firing TDC: the windows of every cylinder folded onto one), and by
 * the state whose weighted error was the largest (the cylinder's number dropped: "T_mc" for every
 * cylinder's main-chamber temperature), with where that cylinder was in its own working cycle
 * (BENCH_LOCAL windows from its firing TDC).  Needs the adaptive rkc method. */
#define BENCH_WINDOWS 12
#define BENCH_KINDS 64
#define BENCH_LOCAL 24 /* 30 deg windows of a cylinder's own 720 deg */

typedef struct bench_window {
    long accepted, rejected;
    long stages;       /* RHS evaluations of its attempts (an attempt of s stages costs s) */
    double h_sum;      /* rad, over the accepted steps */
} bench_window;

typedef struct bench_kind {
    char name[64];
    long accepted, rejected; /* steps whose largest weighted error was this state's */
    long at[BENCH_LOCAL];    /* a cylinder's state: those attempts by the cylinder's own angle
                                after its firing TDC (all zero for an engine-level state) */
} bench_kind;

typedef struct bench_anatomy {
    double interval;   /* the firing interval, rad */
    bench_window w[BENCH_WINDOWS];
    bench_kind k[BENCH_KINDS];
    int nk;            /* kinds seen (the rest, if more, in the last: "other") */
    long at[BENCH_LOCAL]; /* attempts held by a cylinder's state, by that cylinder's own angle */
    long held_engine;  /* attempts held by an engine-level state */
    long accepted, rejected, stages, unphysical;
    bench_stats run;   /* the same run's figures (its solver's own step count) */
} bench_anatomy;

td_status bench_steps(const model *m, const char *const *sets, size_t n, int cycles,
                      bench_anatomy *out, td_error *err);

#endif
