/* calib_: the statistics at the optimum (see the top of include/tdsim/calib.h for what is
 * computed and why), the Jacobi eigensolver and Student's t quantile.
 *
 * Coordinates: u in [0, 1] (the optimiser's, per unit range), x (user units, x = x(u), dx/du =
 * g_j), and the scaled xi_j = c_j u_j with c_j the norm of column j of J_u, in which J has
 * unit columns.  The eigen-analysis is of A = Js^T Js in xi; covariances go back through
 * u (divide by c) to x (multiply by g).
 * Invariant: the Jacobian's points stay inside the box, and each thread's points are fixed by
 * its index (worker w evaluates points w, w + T, ...), so the results do not depend on timing.
 */
#include "calib_impl.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Above this many degrees of freedom the t quantile comes from its expansion about the normal
 * (lgamma(dof/2) ~ 5e5 there still keeps 1e-10 of its digits for the incomplete beta). */
#define CALIB_T_LARGE_DOF 1e5
/* The Jacobi eigensolver's stop: the off-diagonal norm at a few roundings of the Frobenius
 * norm; cyclic Jacobi converges quadratically, so n <= 64 needs far fewer than 100 sweeps. */
#define CALIB_EIGEN_RTOL 1e-15
#define CALIB_EIGEN_SWEEPS 100
/* Bisections of the quantiles (each halves the bracket: 200 reach any double), to a relative
 * width of 1e-15; the incomplete beta's continued fraction to 1e-16 in at most 400 terms
 * (it needs O(sqrt(max(a, b))) terms, and a, b <= 5e4 here). */
#define CALIB_BISECTIONS 200
#define CALIB_QUANTILE_RTOL 1e-15
#define CALIB_CF_TERMS 400
#define CALIB_CF_EPS 1e-16
/* Eigenvector components equal to within rounding: the first member leads a combination. */
#define CALIB_TIE 1e-12

/* ---- the Jacobian ------------------------------------------------------------------------ */

typedef enum diff_kind { D_CENTRAL, D_FWD2, D_BWD2, D_FWD, D_BWD } diff_kind;

typedef struct diff_plan {
    diff_kind kind;
    int p1, p2; /* point indices (p2 < 0 for a first-order difference) */
} diff_plan;

typedef struct jac_work {
    calib *c;
    int npts, worker, nworkers;
} jac_work;

/* Evaluate the points of one worker: w, w + T, ...  */
static void *jac_worker(void *arg)
{
    jac_work *w = arg;
    calib *c = w->c;
    double x[CALIB_MAX_PARAMS];
    for (int k = w->worker; k < w->npts; k += w->nworkers) {
        td_error *e = &c->pts_err[k];
        td_error_clear(e);
        if (c->o.interrupt && *c->o.interrupt) {
            c->pts_status[k] = TD_ERR_INTERRUPTED;
            continue;
        }
        double *r = &c->points[(size_t)k * c->m];
        calib_x_from_u(c, &c->pts_u[(size_t)k * c->n], x);
        td_status st = c->fn(c->fn_ctx, w->worker, x, r, e);
        for (size_t i = 0; st == TD_OK && i < c->m; i++)
            if (!isfinite(r[i]))
                st = td_fail(e, TD_ERR_PHYSICS, "residual %zu is not finite (%g)", i + 1, r[i]);
        c->pts_status[k] = st;
    }
    return NULL;
}

/* Evaluate npts points on the allowed threads. */
static void run_points(calib *c, int npts)
{
    const int T = c->o.threads < npts ? c->o.threads : npts;
    jac_work w[CALIB_MAX_THREADS];
    pthread_t th[CALIB_MAX_THREADS];
    for (int i = 0; i < T; i++)
        w[i] = (jac_work){.c = c, .npts = npts, .worker = i, .nworkers = T};
    int started = 1;
    for (int i = 1; i < T; i++) {
        if (pthread_create(&th[i], NULL, jac_worker, &w[i]) != 0)
            break;
        started++;
    }
    if (started < T) /* fewer threads than asked: the calling thread does the rest */
        for (int i = started; i < T; i++)
            jac_worker(&w[i]);
    jac_worker(&w[0]);
    for (int i = 1; i < started; i++)
        pthread_join(th[i], NULL);
}

/* Lay out the points: [center], then one or two per parameter (inside the box). */
static int plan_points(calib *c, diff_plan *plan, int *center)
{
    const size_t n = c->n;
    const double h = c->o.diff_step;
    int k = 0;
    *center = -1;
    if (!c->best_r_valid) {
        memcpy(&c->pts_u[0], c->best_u, n * sizeof(double));
        *center = k++;
    }
    for (size_t j = 0; j < n; j++) {
        const double u = c->best_u[j];
        double d1, d2 = 0;
        if (c->o.diff == CALIB_DIFF_FORWARD) {
            plan[j].kind = u + h <= 1 ? D_FWD : D_BWD;
            d1 = plan[j].kind == D_FWD ? h : -h;
        } else if (u - h >= 0 && u + h <= 1) {
            plan[j].kind = D_CENTRAL, d1 = h, d2 = -h;
        } else if (u - h < 0) {
            plan[j].kind = D_FWD2, d1 = h, d2 = 2 * h;
        } else {
            plan[j].kind = D_BWD2, d1 = -h, d2 = -2 * h;
        }
        const int two = plan[j].kind == D_CENTRAL || plan[j].kind == D_FWD2
                        || plan[j].kind == D_BWD2;
        plan[j].p1 = k;
        memcpy(&c->pts_u[(size_t)k * n], c->best_u, n * sizeof(double));
        c->pts_u[(size_t)k++ * n + j] = u + d1;
        plan[j].p2 = -1;
        if (two) {
            plan[j].p2 = k;
            memcpy(&c->pts_u[(size_t)k * n], c->best_u, n * sizeof(double));
            c->pts_u[(size_t)k++ * n + j] = u + d2;
        }
    }
    return k;
}

/* Column j of J_u from its points; falls back to a first-order difference when one point of a
 * second-order one failed.  0 if it cannot be formed. */
static int jac_column(calib *c, size_t j, diff_plan pl)
{
    const size_t n = c->n, m = c->m;
    const double h = c->o.diff_step;
    const int ok1 = c->pts_status[pl.p1] == TD_OK;
    const int ok2 = pl.p2 >= 0 && c->pts_status[pl.p2] == TD_OK;
    if (pl.kind == D_CENTRAL && ok1 != ok2)
        pl.kind = ok1 ? D_FWD : D_BWD, pl.p1 = ok1 ? pl.p1 : pl.p2;
    else if ((pl.kind == D_FWD2 || pl.kind == D_BWD2) && ok1 && !ok2)
        pl.kind = pl.kind == D_FWD2 ? D_FWD : D_BWD;
    else if (!ok1 || (pl.p2 >= 0 && !ok2 && pl.kind != D_FWD && pl.kind != D_BWD))
        return 0;
    const double *r0 = c->best_r, *r1 = &c->points[(size_t)pl.p1 * m];
    const double *r2 = pl.p2 >= 0 ? &c->points[(size_t)pl.p2 * m] : NULL;
    for (size_t i = 0; i < m; i++) {
        double d;
        switch (pl.kind) {
        case D_CENTRAL: d = (r1[i] - r2[i]) / (2 * h); break;
        case D_FWD2: d = (-3 * r0[i] + 4 * r1[i] - r2[i]) / (2 * h); break;
        case D_BWD2: d = (3 * r0[i] - 4 * r1[i] + r2[i]) / (2 * h); break;
        case D_FWD: d = (r1[i] - r0[i]) / h; break;
        default: d = (r0[i] - r1[i]) / h; break;
        }
        c->jac_u[i * n + j] = d;
    }
    return 1;
}

/* J_u at best_u; 0 (message in stats_msg) if it cannot be formed, -1 if interrupted. */
static int jacobian(calib *c)
{
    diff_plan plan[CALIB_MAX_PARAMS];
    int center;
    const int npts = plan_points(c, plan, &center);
    run_points(c, npts);
    c->res.jacobian_evaluations = npts;
    for (int k = 0; k < npts; k++)
        if (c->pts_status[k] == TD_ERR_INTERRUPTED)
            return -1;
    if (center >= 0) {
        if (c->pts_status[center] != TD_OK) {
            snprintf(c->res.stats_msg, sizeof c->res.stats_msg, "the best point fails: %.900s",
                     c->pts_err[center].msg);
            return 0;
        }
        memcpy(c->best_r, &c->points[(size_t)center * c->m], c->m * sizeof(double));
        c->best_r_valid = 1;
        double s = 0;
        for (size_t i = 0; i < c->m; i++)
            s += c->best_r[i] * c->best_r[i];
        c->res.chi2 = s;
    }
    for (size_t j = 0; j < c->n; j++)
        if (!jac_column(c, j, plan[j])) {
            const int bad = c->pts_status[plan[j].p1] != TD_OK ? plan[j].p1 : plan[j].p2;
            snprintf(c->res.stats_msg, sizeof c->res.stats_msg,
                     "no Jacobian column for %s: its difference points fail: %.800s", c->name[j],
                     c->pts_err[bad].msg);
            return 0;
        }
    return 1;
}

/* ---- covariance -------------------------------------------------------------------------- */

/* s^2 and the quantile (see calib.h).  With a recheck its residuals give s^2, not the best
 * point's: the optimiser keeps the lowest objective it met, so where evaluations carry noise of
 * their own (a calibration's warm starts) the best point's chi^2 is biased low by it, and its
 * s^2 would make every standard error too small by sqrt(chi2 / chi2_recheck); the recheck's
 * chi^2 is the one a user reproduces at the fitted values (tdsim compare). */
static void residual_variance(calib *c)
{
    calib_result *R = &c->res;
    const double m = (double)c->m, d = c->o.huber_delta;
    const double *r = R->have_recheck ? c->recheck_r : c->best_r;
    const double chi2 = R->have_recheck ? R->chi2_recheck : R->chi2;
    R->dof = (int)c->m - R->rank;
    R->s2_from_sigmas = c->o.sigmas_known || R->dof <= 0;
    if (!R->s2_from_sigmas && c->o.loss == CALIB_LOSS_HUBER) {
        double psi2 = 0, inside = 0;
        for (size_t i = 0; i < c->m; i++) {
            const double a = fabs(r[i]);
            psi2 += a <= d ? a * a : d * d;
            inside += a <= d;
        }
        const double mean = inside / m, var = mean - mean * mean;
        if (mean > 0) {
            const double K = 1 + ((double)R->rank / m) * var / (mean * mean);
            R->s2 = K * K * (psi2 / R->dof) / (mean * mean);
        } else {
            R->s2_from_sigmas = 1; /* every residual beyond delta: no scale to estimate */
        }
    } else if (!R->s2_from_sigmas) {
        R->s2 = chi2 / R->dof;
    }
    if (R->s2_from_sigmas)
        R->s2 = 1;
    R->t95 = R->s2_from_sigmas ? calib_normal_quantile(0.975) : calib_t_quantile(0.975, R->dof);
}

/* Eigen-analysis of A = Js^T Js: rank, zero columns, condition number. */
static void eigen_analysis(calib *c)
{
    const size_t n = c->n, m = c->m;
    double cmax = 0;
    for (size_t j = 0; j < n; j++) {
        double s = 0;
        for (size_t i = 0; i < m; i++)
            s += c->jac_u[i * n + j] * c->jac_u[i * n + j];
        c->colnorm[j] = sqrt(s);
        cmax = c->colnorm[j] > cmax ? c->colnorm[j] : cmax;
    }
    const double czero = sqrt(c->o.rank_rtol) * cmax;
    for (size_t j = 0; j < n; j++)
        if (c->colnorm[j] <= czero)
            c->colnorm[j] = 0; /* no effect: a zero column in Js */
    for (size_t a = 0; a < n; a++)
        for (size_t b = a; b < n; b++) {
            double s = 0;
            if (c->colnorm[a] > 0 && c->colnorm[b] > 0)
                for (size_t i = 0; i < m; i++)
                    s += c->jac_u[i * n + a] * c->jac_u[i * n + b];
            const double v = s > 0 || s < 0 ? s / (c->colnorm[a] * c->colnorm[b]) : 0;
            c->a_work[a * n + b] = c->a_work[b * n + a] = v;
        }
    calib_eigen_sym(n, c->a_work, c->eval_, c->evec, CALIB_EIGEN_RTOL, CALIB_EIGEN_SWEEPS);
    const double lmax = c->eval_[0];
    c->res.rank = 0;
    for (size_t k = 0; k < n; k++)
        if (lmax > 0 && c->eval_[k] > c->o.rank_rtol * lmax)
            c->res.rank++;
    c->res.condition_number = c->res.rank == (int)n ? lmax / c->eval_[n - 1] : HUGE_VAL;
}

/* Covariance, standard errors, intervals, correlations, flags. */
static void covariance(calib *c)
{
    const size_t n = c->n, r = (size_t)c->res.rank;
    calib_result *R = &c->res;
    for (size_t j = 0; j < n; j++) {
        c->inf_var[j] = c->colnorm[j] == 0;
        for (size_t k = r; k < n; k++)
            if (fabs(c->evec[j * n + k]) > c->o.null_component)
                c->inf_var[j] = 1;
    }
    for (size_t a = 0; a < n; a++)
        for (size_t b = 0; b < n; b++) {
            double s = 0;
            for (size_t k = 0; k < r; k++)
                s += c->evec[a * n + k] * c->evec[b * n + k] / c->eval_[k];
            c->cov_s[a * n + b] = R->s2 * s;
            double v;
            if (c->inf_var[a] || c->inf_var[b])
                v = a == b ? HUGE_VAL : NAN;
            else
                v = c->cov_s[a * n + b] / (c->colnorm[a] * c->colnorm[b])
                    * calib_dxdu(c, a, c->best_x[a]) * calib_dxdu(c, b, c->best_x[b]);
            c->cov[a * n + b] = v;
        }
    for (size_t j = 0; j < n; j++) {
        const calib_param *p = &c->p[j];
        const double x = c->best_x[j];
        c->se[j] = sqrt(c->cov[j * n + j]);
        const double hw_u = c->inf_var[j] ? HUGE_VAL
                                          : R->t95 * sqrt(c->cov_s[j * n + j]) / c->colnorm[j];
        if (p->scale == CALIB_LOG) {
            c->ci_lo[j] = x * exp(-hw_u * c->width[j]);
            c->ci_hi[j] = x * exp(hw_u * c->width[j]);
        } else {
            c->ci_lo[j] = x - hw_u * c->width[j];
            c->ci_hi[j] = x + hw_u * c->width[j];
        }
        c->covers[j] = c->ci_lo[j] <= p->lower && c->ci_hi[j] >= p->upper;
        const double u = c->best_u[j], tol = c->o.xtol_rel;
        c->at_bound[j] = u <= tol ? -1 : (u >= 1 - tol ? 1 : 0);
    }
    for (size_t a = 0; a < n; a++)
        for (size_t b = 0; b < n; b++)
            c->corr[a * n + b] = a == b ? 1
                                 : (c->inf_var[a] || c->inf_var[b])
                                     ? NAN
                                     : c->cov[a * n + b] / (c->se[a] * c->se[b]);
}

/* ---- dependencies in words ----------------------------------------------------------------- */

/* Append "c2 + 0.41 c3 - 2.2 c5" (coefficients coef over the members idx, the one at lead
 * first with coefficient 1) to buf. */
static void format_combination(const calib *c, const int *idx, int p, const double *coef,
                               int lead, char *buf, size_t n)
{
    size_t len = strlen(buf);
    len += (size_t)snprintf(buf + len, len < n ? n - len : 0, "%s", c->name[idx[lead]]);
    for (int i = 0; i < p; i++) {
        if (i == lead || coef[i] == 0)
            continue;
        const double k = coef[i] / coef[lead];
        char num[32];
        snprintf(num, sizeof num, "%.3g ", fabs(k));
        len += (size_t)snprintf(buf + len, len < n ? n - len : 0, " %c %s%s", k < 0 ? '-' : '+',
                                strcmp(num, "1 ") == 0 ? "" : num, c->name[idx[i]]);
    }
}

/* "a, b and c" */
static void format_names(const calib *c, const int *idx, int p, char *buf, size_t n)
{
    size_t len = 0;
    buf[0] = '\0';
    for (int i = 0; i < p; i++)
        len += (size_t)snprintf(buf + len, len < n ? n - len : 0, "%s%s",
                                i == 0 ? "" : (i == p - 1 ? " and " : ", "), c->name[idx[i]]);
}

/* What a group's text needs besides the handle. */
typedef struct group {
    int idx[CALIB_MAX_PARAMS], p;  /* its parameters */
    int flat;                      /* flat directions in it (the rank of its projector) */
    int ncomb;                     /* p - flat: the combinations the data determine */
    const double *comb;            /* ncomb x p: their coefficients on x (user units) */
    int lead[CALIB_MAX_PARAMS];    /* per combination, the member written first */
    char ratio[CALIB_TEXT_MAX / 2];/* one flat direction: "dp : dq = 1 : -2.6"; else "" */
} group;

static void group_text(const calib *c, const group *g, calib_dependency *d)
{
    char names[CALIB_TEXT_MAX / 2], combs[CALIB_TEXT_MAX / 2] = "", ci[128];
    format_names(c, g->idx, g->p, names, sizeof names);
    for (int k = 0; k < g->ncomb && k < 3; k++) {
        if (k > 0)
            snprintf(combs + strlen(combs), sizeof combs - strlen(combs), "; ");
        format_combination(c, g->idx, g->p, &g->comb[k * g->p], g->lead[k], combs, sizeof combs);
    }
    ci[0] = '\0';
    if (g->flat > 1)
        snprintf(ci, sizeof ci, "%d flat directions, ", g->flat);
    if (d->zero)
        snprintf(ci + strlen(ci), sizeof ci - strlen(ci), "eigenvalue zero");
    else
        snprintf(ci + strlen(ci), sizeof ci - strlen(ci), "condition index %.3g",
                 d->condition_index);
    const int one_flat = g->ratio[0] != '\0';
    if (g->p == 1 && c->colnorm[g->idx[0]] == 0)
        snprintf(d->text, sizeof d->text, "%s has no effect on the residuals here", names);
    else if (g->ncomb == 0)
        snprintf(d->text, sizeof d->text, "%.250s: their effects are nearly those of other "
                 "parameters here (%s)", names, ci);
    else if (!d->identifiable && g->p == 2 && one_flat)
        snprintf(d->text, sizeof d->text, "%.200s only enter as %.250s here: the data cannot "
                 "tell apart changes with %.250s (%s)", names, combs, g->ratio, ci);
    else if (!d->identifiable && one_flat)
        snprintf(d->text, sizeof d->text, "%.250s: the data cannot tell apart changes with "
                 "%.350s here (%s)", names, g->ratio, ci);
    else if (!d->identifiable)
        snprintf(d->text, sizeof d->text, "%.200s only enter as %.350s here (%s)", names, combs,
                 ci);
    else if (g->p == 2 && one_flat)
        snprintf(d->text, sizeof d->text, "%.200s are strongly correlated: the data determine "
                 "mainly %.250s (%s; along %.250s the 95 %% interval spans +-%.2g of a range)",
                 names, combs, ci, g->ratio, d->half_width);
    else if (one_flat)
        snprintf(d->text, sizeof d->text, "%.250s are strongly correlated: the data determine "
                 "them least along %.350s (%s; there the 95 %% interval spans +-%.2g of a range)",
                 names, g->ratio, ci, d->half_width);
    else
        snprintf(d->text, sizeof d->text, "%.200s are strongly correlated: the data determine "
                 "mainly %.350s (%s; along the flattest direction the 95 %% interval spans "
                 "+-%.2g of a range)", names, combs, ci, d->half_width);
}

/* The combinations group g determines: the eigenvectors of its block of the projector P onto
 * the flat directions with eigenvalue ~0 (orthogonal to every flat direction), mapped from
 * scaled coordinates to coefficients on x.  comb gets ncomb x p values. */
static void group_combinations(calib *c, const double *P, group *g, double *comb)
{
    const size_t n = c->n, p = (size_t)g->p;
    double *blk = c->dep_work, *vec = c->dep_vec, *val = c->dep_val;
    for (size_t a = 0; a < p; a++)
        for (size_t b = 0; b < p; b++)
            blk[a * p + b] = P[(size_t)g->idx[a] * n + (size_t)g->idx[b]];
    calib_eigen_sym(p, blk, val, vec, CALIB_EIGEN_RTOL, CALIB_EIGEN_SWEEPS);
    for (int k = 0; k < g->ncomb; k++) {
        const size_t col = p - 1 - (size_t)k; /* the smallest eigenvalues */
        double big = 0;
        g->lead[k] = 0;
        for (size_t a = 0; a < p; a++) {
            const double w = vec[a * p + col];
            if (fabs(w) > big + CALIB_TIE)
                big = fabs(w), g->lead[k] = (int)a;
        }
        for (size_t a = 0; a < p; a++) {
            const int j = g->idx[a];
            const double w = vec[a * p + col];
            /* xi_j = c_j u_j and u_j = x_j / g_j locally: w xi = w c_j / g_j x_j */
            comb[(size_t)k * p + a] = fabs(w) < c->o.null_component * big
                                          ? 0
                                          : w * c->colnorm[j] / calib_dxdu(c, (size_t)j, c->best_x[j]);
        }
    }
}

/* g->ratio: the changes along flat direction k the data cannot see, "dp : dq = 1 : -2.62"
 * (user units, relative to the first member's). */
static void flat_ratio(const calib *c, group *g, int k)
{
    const size_t n = c->n, cap = sizeof g->ratio;
    double dx[CALIB_MAX_PARAMS];
    size_t len = 0;
    for (int a = 0; a < g->p; a++) {
        const int j = g->idx[a];
        const double cu = c->colnorm[j] > 0 ? c->colnorm[j] : 1;
        dx[a] = c->evec[(size_t)j * n + (size_t)k] / cu * calib_dxdu(c, (size_t)j, c->best_x[j]);
        len += (size_t)snprintf(g->ratio + len, len < cap ? cap - len : 0,
                                a == 0 ? "d%s" : " : d%s", c->name[j]);
    }
    len += (size_t)snprintf(g->ratio + len, len < cap ? cap - len : 0, " = 1");
    for (int a = 1; a < g->p; a++)
        len += (size_t)snprintf(g->ratio + len, len < cap ? cap - len : 0, " : %.3g",
                                dx[a] / dx[0]);
}

/* Group the eigen-directions dirs (all "not identifiable", or all "strong but determined"):
 * P = sum over them of w w^T is the projector onto the flat subspace (whatever basis the
 * eigensolver chose in it); parameters with P_ii >= f^2 max P_ii take part, and two of them
 * are in one group when |P_ij| >= f^2 max P_ii (f = involved_fraction). */
static void dependency_groups(calib *c, const int *dirs, int ndirs, int identifiable,
                              const double *hw)
{
    const size_t n = c->n;
    calib_result *R = &c->res;
    double *P = c->a_work;
    double pmax = 0;
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++) {
            double s = 0;
            for (int k = 0; k < ndirs; k++)
                s += c->evec[i * n + (size_t)dirs[k]] * c->evec[j * n + (size_t)dirs[k]];
            P[i * n + j] = s;
        }
    for (size_t i = 0; i < n; i++)
        pmax = P[i * n + i] > pmax ? P[i * n + i] : pmax;
    const double f2 = c->o.involved_fraction * c->o.involved_fraction * pmax;
    int root[CALIB_MAX_PARAMS];
    for (size_t i = 0; i < n; i++)
        root[i] = P[i * n + i] >= f2 ? (int)i : -1;
    for (size_t i = 0; i < n; i++) /* union of connected members, the smallest index as root */
        for (size_t j = i + 1; j < n; j++)
            if (root[i] >= 0 && root[j] >= 0 && fabs(P[i * n + j]) >= f2) {
                const int a = root[i], b = root[j], lo = a < b ? a : b, hi = a < b ? b : a;
                for (size_t k = 0; k < n; k++)
                    if (root[k] == hi)
                        root[k] = lo;
            }
    for (size_t r = 0; r < n; r++) {
        group g = {.p = 0};
        double trace = 0;
        for (size_t i = 0; i < n; i++)
            if (root[i] == (int)r)
                g.idx[g.p++] = (int)i, trace += P[i * n + i];
        if (g.p == 0)
            continue;
        calib_dependency *d = &c->deps[R->n_dependencies];
        int *inv = &c->dep_inv[R->n_dependencies * n];
        double *comb = &c->dep_comb[R->n_dependencies * n * n];
        R->n_dependencies++;
        g.flat = (int)lround(trace);
        g.flat = g.flat < 1 ? 1 : (g.flat > g.p ? g.p : g.flat);
        g.ncomb = g.p - g.flat;
        *d = (calib_dependency){.identifiable = identifiable, .n_params = g.p,
                                .n_flat = g.flat, .n_combinations = g.ncomb, .involved = inv,
                                .combinations = comb};
        memset(inv, 0, n * sizeof *inv);
        for (int a = 0; a < g.p; a++)
            inv[g.idx[a]] = 1;
        int single = -1, belong = 0; /* the directions mostly inside the group */
        for (int k = 0; k < ndirs; k++) {
            double in = 0;
            for (int a = 0; a < g.p; a++)
                in += c->evec[(size_t)g.idx[a] * n + (size_t)dirs[k]]
                      * c->evec[(size_t)g.idx[a] * n + (size_t)dirs[k]];
            if (in < 0.5)
                continue;
            const int zero = dirs[k] >= R->rank;
            const double ci = zero ? HUGE_VAL : sqrt(c->eval_[0] / c->eval_[dirs[k]]);
            d->zero |= zero;
            d->condition_index = ci > d->condition_index ? ci : d->condition_index;
            d->half_width = hw[k] > d->half_width ? hw[k] : d->half_width;
            single = belong++ == 0 ? dirs[k] : -1;
        }
        group_combinations(c, P, &g, comb);
        g.comb = comb;
        g.ratio[0] = '\0';
        if (single >= 0 && g.p >= 2)
            flat_ratio(c, &g, single);
        group_text(c, &g, d);
        R->n_unidentifiable += !identifiable;
    }
}

/* Classify the eigen-directions (see calib.h) and describe them in groups. */
static void dependencies(calib *c)
{
    const size_t n = c->n;
    calib_result *R = &c->res;
    int flat[CALIB_MAX_PARAMS], strong[CALIB_MAX_PARAMS], nf = 0, ns = 0;
    double hw_flat[CALIB_MAX_PARAMS], hw_strong[CALIB_MAX_PARAMS];
    R->n_dependencies = R->n_unidentifiable = 0;
    for (size_t k = 0; k < n; k++) {
        const int zero = (int)k >= R->rank;
        const double ci = zero ? HUGE_VAL : sqrt(c->eval_[0] / c->eval_[k]);
        if (!zero && !(ci > c->o.dependency_index))
            continue;
        double umax = 0; /* the largest change of a u along the unit direction in xi */
        for (size_t j = 0; j < n; j++) {
            const double du = c->colnorm[j] > 0 ? fabs(c->evec[j * n + k]) / c->colnorm[j] : 0;
            umax = du > umax ? du : umax;
        }
        const double hw = zero ? HUGE_VAL : R->t95 * sqrt(R->s2 / c->eval_[k]) * umax;
        if (zero || hw >= 0.5)
            hw_flat[nf] = hw, flat[nf++] = (int)k;
        else
            hw_strong[ns] = hw, strong[ns++] = (int)k;
    }
    if (nf > 0)
        dependency_groups(c, flat, nf, 0, hw_flat);
    if (ns > 0)
        dependency_groups(c, strong, ns, 1, hw_strong);
}

td_status calib_statistics(calib *c)
{
    calib_result *R = &c->res;
    R->have_stats = 0;
    R->stats_msg[0] = '\0';
    const int j = jacobian(c);
    if (j < 0)
        return TD_ERR_INTERRUPTED;
    if (j == 0)
        return TD_OK;
    const size_t n = c->n;
    for (size_t i = 0; i < c->m; i++)
        for (size_t k = 0; k < n; k++)
            c->jac[i * n + k] = c->jac_u[i * n + k] / calib_dxdu(c, k, c->best_x[k]);
    eigen_analysis(c);
    residual_variance(c);
    covariance(c);
    dependencies(c);
    for (size_t k = 0; k < n; k++)
        c->colnorm[k] /= calib_dxdu(c, k, c->best_x[k]); /* reported in user units */
    R->jacobian = c->jac;
    R->covariance = c->cov;
    R->std_error = c->se;
    R->ci95_low = c->ci_lo;
    R->ci95_high = c->ci_hi;
    R->correlation = c->corr;
    R->at_bound = c->at_bound;
    R->covers_range = c->covers;
    R->column_norm = c->colnorm;
    R->eigenvalues = c->eval_;
    R->eigenvectors = c->evec;
    R->dependencies = c->deps;
    R->have_stats = 1;
    return TD_OK;
}

double calib_combination_se(const calib *c, const double *a)
{
    const calib_result *R = &c->res;
    if (!R->have_stats)
        return NAN;
    const size_t n = c->n;
    double b[CALIB_MAX_PARAMS], bnorm = 0;
    for (size_t j = 0; j < n; j++) {
        const double cu = c->colnorm[j] * calib_dxdu(c, j, c->best_x[j]); /* back to u */
        if (cu == 0) {
            if (a[j] != 0)
                return HUGE_VAL;
            b[j] = 0;
            continue;
        }
        b[j] = a[j] * calib_dxdu(c, j, c->best_x[j]) / cu;
        bnorm += b[j] * b[j];
    }
    bnorm = sqrt(bnorm);
    double var = 0;
    for (size_t k = 0; k < n; k++) {
        double p = 0;
        for (size_t j = 0; j < n; j++)
            p += b[j] * c->evec[j * n + k];
        if ((int)k >= R->rank) {
            if (fabs(p) > c->o.null_component * bnorm)
                return HUGE_VAL;
            continue;
        }
        var += p * p / c->eval_[k];
    }
    return sqrt(R->s2 * var);
}

/* ---- Jacobi eigensolver -------------------------------------------------------------------- */

int calib_eigen_sym(size_t n, double *a, double *values, double *vectors, double rtol,
                    int max_sweeps)
{
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++)
            vectors[i * n + j] = i == j;
    double fro = 0;
    for (size_t i = 0; i < n * n; i++)
        fro += a[i] * a[i];
    fro = sqrt(fro);
    int sweep = 0, done = 0;
    for (; sweep < max_sweeps && !done; sweep++) {
        double off = 0;
        for (size_t p = 0; p < n; p++)
            for (size_t q = p + 1; q < n; q++)
                off += 2 * a[p * n + q] * a[p * n + q];
        if (sqrt(off) <= rtol * fro) {
            done = 1;
            break;
        }
        for (size_t p = 0; p < n; p++)
            for (size_t q = p + 1; q < n; q++) {
                const double apq = a[p * n + q];
                if (apq == 0)
                    continue;
                /* the rotation that zeroes a_pq: t = tan(phi) the smaller root of
                 * t^2 + 2 theta t - 1 = 0, theta = (a_qq - a_pp) / (2 a_pq) */
                const double theta = (a[q * n + q] - a[p * n + p]) / (2 * apq);
                const double t = (theta >= 0 ? 1 : -1) / (fabs(theta) + sqrt(theta * theta + 1));
                const double cs = 1 / sqrt(t * t + 1), sn = t * cs;
                for (size_t k = 0; k < n; k++) { /* columns p, q */
                    const double akp = a[k * n + p], akq = a[k * n + q];
                    a[k * n + p] = cs * akp - sn * akq;
                    a[k * n + q] = sn * akp + cs * akq;
                }
                for (size_t k = 0; k < n; k++) { /* rows p, q */
                    const double apk = a[p * n + k], aqk = a[q * n + k];
                    a[p * n + k] = cs * apk - sn * aqk;
                    a[q * n + k] = sn * apk + cs * aqk;
                }
                a[p * n + q] = a[q * n + p] = 0;
                for (size_t k = 0; k < n; k++) {
                    const double vkp = vectors[k * n + p], vkq = vectors[k * n + q];
                    vectors[k * n + p] = cs * vkp - sn * vkq;
                    vectors[k * n + q] = sn * vkp + cs * vkq;
                }
            }
    }
    for (size_t i = 0; i < n; i++)
        values[i] = a[i * n + i];
    for (size_t i = 1; i < n; i++) /* sort descending, columns along */
        for (size_t j = i; j > 0 && values[j] > values[j - 1]; j--) {
            const double tv = values[j];
            values[j] = values[j - 1], values[j - 1] = tv;
            for (size_t k = 0; k < n; k++) {
                const double t = vectors[k * n + j];
                vectors[k * n + j] = vectors[k * n + j - 1], vectors[k * n + j - 1] = t;
            }
        }
    /* a sign convention, so that results do not depend on rotation order: the largest
     * component of each eigenvector is positive */
    for (size_t j = 0; j < n; j++) {
        size_t big = 0;
        for (size_t k = 1; k < n; k++)
            if (fabs(vectors[k * n + j]) > fabs(vectors[big * n + j]))
                big = k;
        if (vectors[big * n + j] < 0)
            for (size_t k = 0; k < n; k++)
                vectors[k * n + j] = -vectors[k * n + j];
    }
    return done ? sweep : -1;
}

/* ---- Student's t ---------------------------------------------------------------------------- */

/* The continued fraction 1/(1 + d1/(1 + d2/(1 + ...))) of the regularised incomplete beta
 * function, I_x(a, b) = x^a (1 - x)^b / (a B(a, b)) times it, with
 * d_2k+1 = -(a + k)(a + b + k) x / ((a + 2k)(a + 2k + 1)), d_2k = k (b - k) x / ((a + 2k - 1)(a + 2k)),
 * evaluated by the modified Lentz method as f = 1 + 1/(1 + d1/...) (converges fast for
 * x < (a + 1)/(a + b + 2)). */
static double beta_cf(double a, double b, double x)
{
    const double tiny = 1e-300; /* Lentz's guard against a zero denominator */
    double f = 1, C = 1, D = 0;
    for (int i = 0; i <= CALIB_CF_TERMS; i++) {
        const int mm = i / 2;
        double num;
        if (i == 0)
            num = 1;
        else if (i % 2 == 0)
            num = mm * (b - mm) * x / ((a + 2 * mm - 1) * (a + 2 * mm));
        else
            num = -(a + mm) * (a + b + mm) * x / ((a + 2 * mm) * (a + 2 * mm + 1));
        D = 1 + num * D;
        D = fabs(D) < tiny ? tiny : D;
        C = 1 + num / C;
        C = fabs(C) < tiny ? tiny : C;
        D = 1 / D;
        const double delta = C * D;
        f *= delta;
        if (fabs(delta - 1) < CALIB_CF_EPS)
            break;
    }
    return f - 1; /* f = 1 + 1/(1 + d1/(1 + d2/...)): the fraction wanted is f - 1 */
}

/* I_x(a, b). */
static double beta_reg(double a, double b, double x)
{
    if (x <= 0)
        return 0;
    if (x >= 1)
        return 1;
    const double front = exp(lgamma(a + b) - lgamma(a) - lgamma(b) + a * log(x) + b * log1p(-x));
    if (x < (a + 1) / (a + b + 2))
        return front * beta_cf(a, b, x) / a;
    return 1 - front * beta_cf(b, a, 1 - x) / b;
}

/* P(T <= t) for t >= 0. */
static double t_cdf_pos(double t, double dof)
{
    return 1 - 0.5 * beta_reg(dof / 2, 0.5, dof / (dof + t * t));
}

/* The standard normal quantile (bisection on 0.5 erfc(-z / sqrt 2)). */
static double normal_quantile(double p)
{
    double lo = -40, hi = 40;
    for (int i = 0; i < CALIB_BISECTIONS && hi - lo > CALIB_QUANTILE_RTOL * (fabs(lo) + fabs(hi));
         i++) {
        const double mid = 0.5 * (lo + hi);
        if (0.5 * erfc(-mid / sqrt(2.0)) < p)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

double calib_t_quantile(double p, double dof)
{
    if (!(p > 0 && p < 1) || !(dof > 0))
        return NAN;
    if (p == 0.5)
        return 0;
    if (dof > CALIB_T_LARGE_DOF) {
        /* the Cornish-Fisher expansion in 1/dof (Abramowitz & Stegun 26.7.5): lgamma of
         * dof/2 would lose the digits the tail needs; the next term is O(dof^-3) < 1e-15 */
        const double z = normal_quantile(p), z2 = z * z;
        const double g1 = (z2 + 1) * z / 4, g2 = ((5 * z2 + 16) * z2 + 3) * z / 96;
        return z + g1 / dof + g2 / (dof * dof);
    }
    const double q = p > 0.5 ? p : 1 - p;
    double lo = 0, hi = 1;
    while (t_cdf_pos(hi, dof) < q && hi < 1e300)
        hi *= 2;
    for (int i = 0; i < CALIB_BISECTIONS && hi - lo > CALIB_QUANTILE_RTOL * hi; i++) {
        const double mid = 0.5 * (lo + hi);
        if (t_cdf_pos(mid, dof) < q)
            lo = mid;
        else
            hi = mid;
    }
    const double t = 0.5 * (lo + hi);
    return p > 0.5 ? t : -t;
}

double calib_normal_quantile(double p)
{
    return (p > 0 && p < 1) ? normal_quantile(p) : NAN;
}
