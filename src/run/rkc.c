/* rkc_: Runge-Kutta-Chebyshev integration (equations and sources in rkc.h). */
#include "rkc.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define RKC_EPS (2.0 / 13.0)   /* damping of the Chebyshev polynomials (Sommeijer et al. 1997) */
#define RKC_RHO_EVERY 50       /* accepted steps between spectral-radius estimates */
#define RKC_RHO_SAFETY 1.2     /* the power iteration underestimates: margin on rho */
#define RKC_RHO_ITER 30        /* power iterations at most */
#define RKC_RHO_CONV 0.01      /* relative change of the estimate that ends the iteration */
#define RKC_SAFETY 0.8         /* step-size controller safety factor */
#define RKC_FAC_MIN 0.1
#define RKC_FAC_MAX 10.0

struct rkc {
    int n;
    rkc_rhs_fn f;
    void *user;
    rkc_config c;
    double *atol, *scale;
    unsigned char *passive;      /* no active state's rate depends on these (n flags) */
    int *weigh_by;               /* n indices, or NULL: none is weighed by another */
    int n_weighed, *wi, *wj;     /* the weighed states and their weighing states, compactly */
    double t, h;                 /* current point, next step size (0: to be chosen) */
    double *y, *fy;              /* state and F(y) at t */
    int fy_ok;
    double t_prev;               /* start of the last accepted step */
    double *y_prev, *f_prev;     /* its state and F there (dense output) */
    double *yj, *yjm1, *yjm2, *ftmp, *v; /* stages, a work vector, the power iteration's vector */
    double *q;                   /* the error estimate's weighted components */
    double rho;                  /* spectral radius estimate, 1/time */
    int rho_age;                 /* accepted steps since the last estimate (-1: none yet) */
    int have_v;
    long steps, nfe, rejects;
    int max_s;
};

static int eval(rkc *r, double t, const double *y, double *f)
{
    r->nfe++;
    return r->f(t, y, f, r->user);
}

td_status rkc_create(int n, rkc_rhs_fn f, void *user, const rkc_config *c, double t0,
                     const double *y0, rkc **out, td_error *err)
{
    *out = NULL;
    rkc *r = calloc(1, sizeof *r);
    if (!r)
        return td_fail(err, TD_ERR_NOMEM, "rkc: out of memory");
    r->n = n;
    r->f = f;
    r->user = user;
    r->c = *c;
    double **vecs[] = {&r->atol, &r->scale, &r->y, &r->fy, &r->y_prev, &r->f_prev,
                       &r->yj, &r->yjm1, &r->yjm2, &r->ftmp, &r->v, &r->q};
    for (size_t i = 0; i < sizeof vecs / sizeof vecs[0]; i++)
        if (!(*vecs[i] = calloc((size_t)n, sizeof(double)))) {
            rkc_free(r);
            return td_fail(err, TD_ERR_NOMEM, "rkc: out of memory");
        }
    if (!(r->passive = calloc((size_t)n, 1))) {
        rkc_free(r);
        return td_fail(err, TD_ERR_NOMEM, "rkc: out of memory");
    }
    if (c->passive)
        memcpy(r->passive, c->passive, (size_t)n);
    r->c.passive = r->passive;
    if (c->weigh_by) {
        r->weigh_by = malloc((size_t)n * sizeof *r->weigh_by);
        r->wi = malloc((size_t)n * sizeof *r->wi);
        r->wj = malloc((size_t)n * sizeof *r->wj);
        if (!r->weigh_by || !r->wi || !r->wj) {
            rkc_free(r);
            return td_fail(err, TD_ERR_NOMEM, "rkc: out of memory");
        }
        for (int i = 0; i < n; i++) {
            const int j = c->weigh_by[i];
            if (j >= n || (j >= 0 && !(c->scale[j] > 0))) {
                rkc_free(r);
                return td_fail(err, TD_ERR_INPUT,
                               "rkc: state %d is weighed by state %d, which has no scale", i, j);
            }
            r->weigh_by[i] = j < 0 ? -1 : j;
            if (j >= 0) {
                r->wi[r->n_weighed] = i;
                r->wj[r->n_weighed++] = j;
            }
        }
    }
    r->c.weigh_by = r->weigh_by;
    memcpy(r->atol, c->atol, (size_t)n * sizeof(double));
    memcpy(r->scale, c->scale, (size_t)n * sizeof(double));
    r->c.atol = r->atol;
    r->c.scale = r->scale;
    if (r->c.max_stages < 2)
        r->c.max_stages = 2;
    r->rho_age = -1;
    rkc_reset(r, t0, y0);
    *out = r;
    return TD_OK;
}

void rkc_free(rkc *r)
{
    if (!r)
        return;
    free(r->atol);
    free(r->passive);
    free(r->weigh_by);
    free(r->wi);
    free(r->wj);
    free(r->q);
    free(r->scale);
    free(r->y);
    free(r->fy);
    free(r->y_prev);
    free(r->f_prev);
    free(r->yj);
    free(r->yjm1);
    free(r->yjm2);
    free(r->ftmp);
    free(r->v);
    free(r);
}

void rkc_reset(rkc *r, double t, const double *y)
{
    r->t = r->t_prev = t;
    memcpy(r->y, y, (size_t)r->n * sizeof *y);
    memcpy(r->y_prev, y, (size_t)r->n * sizeof *y);
    r->fy_ok = 0;
}

/* Spectral radius of dF/dy at (t, y) by a nonlinear power iteration on difference quotients in
 * the states' scales (eigenvalues do not change under the diagonal scaling), on the active states
 * only (no active rate reads a passive state, so the Jacobian is block lower-triangular with the
 * passive block nilpotent at most: the active block holds every nonzero eigenvalue). */
static int estimate_rho(rkc *r)
{
    const int n = r->n;
    double *z = r->ftmp, *fz = r->yjm2; /* work vectors, free between steps */
    if (!r->have_v) {
        for (int i = 0; i < n; i++) /* a direction with every active state: F's own */
            r->v[i] = r->passive[i] ? 0 : r->fy[i] / r->scale[i] + 1e-3 * (i % 2 ? 1 : -1);
        r->have_v = 1;
    }
    const double delta = sqrt(DBL_EPSILON) * 10; /* relative perturbation in scaled units */
    double sigma = 0;
    for (int it = 0; it < RKC_RHO_ITER; it++) {
        double vn = 0;
        for (int i = 0; i < n; i++)
            vn += r->v[i] * r->v[i];
        vn = sqrt(vn);
        if (!(vn > 0)) { /* F is flat along the last direction: no stiff mode there */
            if (it > 0)
                break;
            vn = 0;
            for (int i = 0; i < n; i++) {
                r->v[i] = r->passive[i] ? 0 : i % 2 ? 1 : -1;
                vn += r->v[i] * r->v[i];
            }
            if (!(vn > 0))
                break;
            vn = sqrt(vn);
        }
        for (int i = 0; i < n; i++)
            z[i] = r->y[i] + delta * r->scale[i] * r->v[i] / vn;
        const int rc = eval(r, r->t, z, fz);
        if (rc)
            return rc;
        double dn = 0;
        for (int i = 0; i < n; i++) {
            r->v[i] = r->passive[i] ? 0 : (fz[i] - r->fy[i]) / r->scale[i];
            dn += r->v[i] * r->v[i];
        }
        const double s_old = sigma;
        sigma = sqrt(dn) / delta;
        if (it >= 2 && fabs(sigma - s_old) <= RKC_RHO_CONV * sigma)
            break;
    }
    r->rho = RKC_RHO_SAFETY * sigma;
    r->rho_age = 0;
    return 0;
}

/* The weighted RMS norm of the step's error estimate (Sommeijer et al. 1997)
 *   e = 0.8 (y_n - y_n+1) + 0.4 h (F_n + F_n+1)
 * against the tolerances at y_n and y_n+1, then the weighed-by states' shares (rkc.h); imax
 * (NULL: not wanted) receives the component with the largest weighted error.  The passes are
 * branch-free over the components so that the compiler can vectorise the first; the sum keeps
 * the components' order. */
static double error_norm(const rkc *r, double h, int *imax)
{
    const int n = r->n;
    const double *y0 = r->y, *y1 = r->yj, *f0 = r->fy, *f1 = r->ftmp;
    const double *atol = r->atol, rtol = r->c.rtol;
    double *restrict q = r->q;
    for (int i = 0; i < n; i++) {
        const double e = 0.8 * (y0[i] - y1[i]) + 0.4 * h * (f0[i] + f1[i]);
        const double a = fabs(y0[i]), b = fabs(y1[i]);
        q[i] = e / (atol[i] + rtol * (a > b ? a : b));
    }
    for (int k = 0; k < r->n_weighed; k++) {
        const int j = r->wj[k];
        const double f = fabs(y1[j]) / r->scale[j];
        if (f < 1)
            q[r->wi[k]] *= f;
    }
    double s = 0;
    for (int i = 0; i < n; i++)
        s += q[i] * q[i];
    if (imax) {
        double qmax = -1;
        int im = -1;
        for (int i = 0; i < n; i++)
            if (q[i] * q[i] > qmax) {
                qmax = q[i] * q[i];
                im = i;
            }
        *imax = im;
    }
    return sqrt(s / n);
}

/* A first step from the size of F relative to the tolerances. */
static double initial_step(const rkc *r)
{
    double d = 0;
    for (int i = 0; i < r->n; i++) {
        const double q = r->fy[i] / (r->atol[i] + r->c.rtol * fabs(r->y[i]));
        d += q * q;
    }
    d = sqrt(d / r->n);
    double h = d > 0 ? 0.01 / d : r->c.max_step;
    if (r->rho > 0 && h * r->rho > 1)
        h = 1 / r->rho;
    return h < r->c.max_step ? h : r->c.max_step;
}

/* One RKC step of size h with s stages from (t, y, fy) into yj; returns the RHS status. */
static int stages(rkc *r, double h, int s)
{
    const int n = r->n;
    const double w0 = 1 + RKC_EPS / ((double)s * s);
    const double t1 = w0 * w0 - 1, t2 = sqrt(t1);
    const double arg = s * log(w0 + t2);
    const double w1 = sinh(arg) * t1 / (cosh(arg) * s * t2 - w0 * sinh(arg));
    double bjm1 = 1 / (4 * w0 * w0), bjm2 = bjm1;
    /* Y1 */
    double mus = w1 * bjm1;
    for (int i = 0; i < n; i++) {
        r->yjm2[i] = r->y[i];
        r->yjm1[i] = r->y[i] + h * mus * r->fy[i];
    }
    double thjm2 = 0, thjm1 = mus;
    double zjm1 = w0, zjm2 = 1, dzjm1 = 1, dzjm2 = 0, d2zjm1 = 0, d2zjm2 = 0;
    for (int j = 2; j <= s; j++) {
        const double zj = 2 * w0 * zjm1 - zjm2;
        const double dzj = 2 * w0 * dzjm1 - dzjm2 + 2 * zjm1;
        const double d2zj = 2 * w0 * d2zjm1 - d2zjm2 + 4 * dzjm1;
        const double bj = d2zj / (dzj * dzj);
        const double ajm1 = 1 - zjm1 * bjm1;
        const double mu = 2 * w0 * bj / bjm1, nu = -bj / bjm2;
        mus = mu * w1 / w0;
        const int rc = eval(r, r->t + h * thjm1, r->yjm1, r->ftmp);
        if (rc)
            return rc;
        for (int i = 0; i < n; i++)
            r->yj[i] = mu * r->yjm1[i] + nu * r->yjm2[i] + (1 - mu - nu) * r->y[i] +
                       h * mus * (r->ftmp[i] - ajm1 * r->fy[i]);
        const double thj = mu * thjm1 + nu * thjm2 + mus * (1 - ajm1);
        /* shift */
        double *tmp = r->yjm2;
        r->yjm2 = r->yjm1;
        r->yjm1 = r->yj;
        r->yj = tmp;
        thjm2 = thjm1, thjm1 = thj;
        bjm2 = bjm1, bjm1 = bj;
        zjm2 = zjm1, zjm1 = zj;
        dzjm2 = dzjm1, dzjm1 = dzj;
        d2zjm2 = d2zjm1, d2zjm1 = d2zj;
    }
    /* the result is in yjm1 after the last shift: move it to yj */
    double *tmp = r->yj;
    r->yj = r->yjm1;
    r->yjm1 = tmp;
    return 0;
}

int rkc_step(rkc *r, double t_stop, double *t, double *y, char *msg, size_t mn)
{
    const int n = r->n;
    if (!r->fy_ok) {
        const int rc = eval(r, r->t, r->y, r->fy);
        if (rc) {
            snprintf(msg, mn, "rkc: the right-hand side fails at the start of a step, t = %.9g",
                     r->t);
            return -1;
        }
        r->fy_ok = 1;
    }
    const double remain = t_stop - r->t;
    if (!(remain > 0)) {
        snprintf(msg, mn, "rkc: no room for a step at t = %.9g", r->t);
        return -1;
    }
    const double hmin = 10 * DBL_EPSILON * (fabs(r->t) + fabs(t_stop));
    if (r->rho_age < 0 || r->rho_age >= RKC_RHO_EVERY) {
        const int rc = estimate_rho(r);
        if (rc < 0) {
            snprintf(msg, mn, "rkc: the right-hand side failed fatally (power iteration)");
            return -1;
        }
        if (rc > 0) /* no estimate here: keep the last one, or be cautious */
            r->rho = r->rho > 0 ? r->rho : 1 / r->c.max_step;
    }
    double h = r->h > 0 ? r->h : initial_step(r);
    for (long tries = 0;; tries++) {
        if (h > r->c.max_step)
            h = r->c.max_step;
        if (h >= remain)
            h = remain;
        else if (h > 0.5 * remain) /* no sliver of a last step */
            h = 0.5 * remain;
        int s = 1 + (int)sqrt(1 + 1.54 * h * r->rho);
        if (s < 2)
            s = 2;
        if (s > r->c.max_stages) { /* the step the most stages can hold */
            s = r->c.max_stages;
            h = ((double)(s - 1) * (s - 1) - 1) / (1.54 * r->rho);
        }
        if (h < hmin || tries > 60) {
            snprintf(msg, mn, "rkc: step size %.3g too small at t = %.9g (rho %.3g)", h, r->t,
                     r->rho);
            return -1;
        }
        if (s > r->max_s)
            r->max_s = s;
        int rc = stages(r, h, s);
        if (rc < 0) {
            snprintf(msg, mn, "rkc: the right-hand side failed fatally at t = %.9g", r->t);
            return -1;
        }
        if (rc == 0)
            rc = eval(r, r->t + h, r->yj, r->ftmp); /* F(y_n+1), reused if accepted */
        if (rc < 0) {
            snprintf(msg, mn, "rkc: the right-hand side failed fatally at t = %.9g", r->t + h);
            return -1;
        }
        if (rc > 0) { /* an unphysical stage: a smaller step */
            if (r->c.on_attempt)
                r->c.on_attempt(r->c.attempt_user, r->t, h, s, INFINITY, -1, 0);
            r->rejects++;
            h *= 0.25;
            r->rho_age = RKC_RHO_EVERY; /* and a fresh estimate with the next step */
            continue;
        }
        int imax = -1;
        const double e = error_norm(r, h, r->c.on_attempt ? &imax : NULL);
        if (r->c.on_attempt)
            r->c.on_attempt(r->c.attempt_user, r->t, h, s, e, imax, e <= 1);
        if (!(e <= 1)) {
            r->rejects++;
            double fac = isfinite(e) ? RKC_SAFETY * pow(e, -1.0 / 3) : RKC_FAC_MIN;
            if (fac < RKC_FAC_MIN)
                fac = RKC_FAC_MIN;
            h *= fac;
            /* a rejection after a fresh estimate is the accuracy's; after an old one it may be
             * an instability when it repeats: estimate again */
            if (tries > 0 && r->rho_age > 0 && estimate_rho(r) < 0) {
                snprintf(msg, mn, "rkc: the right-hand side failed fatally (power iteration)");
                return -1;
            }
            continue;
        }
        /* accepted: the vectors move by pointer (y_prev <- y <- yj, f_prev <- fy <- ftmp; the
         * old y_prev and f_prev become the free work vectors) */
        r->t_prev = r->t;
        double *yfree = r->y_prev, *ffree = r->f_prev;
        r->y_prev = r->y;
        r->f_prev = r->fy;
        r->y = r->yj;
        r->fy = r->ftmp;
        r->yj = yfree;
        r->ftmp = ffree;
        r->t = h == remain ? t_stop : r->t + h;
        r->steps++;
        r->rho_age++;
        double fac = e > 0 ? RKC_SAFETY * pow(e, -1.0 / 3) : RKC_FAC_MAX;
        if (fac > RKC_FAC_MAX)
            fac = RKC_FAC_MAX;
        if (tries > 0 && fac > 1) /* after a rejection, do not grow at once */
            fac = 1;
        r->h = h * fac;
        *t = r->t;
        memcpy(y, r->y, (size_t)n * sizeof(double));
        return 0;
    }
}

int rkc_dense(const rkc *r, double t, double *y)
{
    const double h = r->t - r->t_prev;
    if (!(h > 0)) {
        if (t == r->t) {
            memcpy(y, r->y, (size_t)r->n * sizeof *y);
            return 0;
        }
        return -1;
    }
    const double tol = 1e-9 * h;
    if (t < r->t_prev - tol || t > r->t + tol)
        return -1;
    const double u = (t - r->t_prev) / h, u2 = u * u, u3 = u2 * u;
    const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u;
    const double h01 = -2 * u3 + 3 * u2, h11 = u3 - u2;
    for (int i = 0; i < r->n; i++)
        y[i] = h00 * r->y_prev[i] + h10 * h * r->f_prev[i] + h01 * r->y[i] + h11 * h * r->fy[i];
    return 0;
}

void rkc_set_attempt_observer(rkc *r, rkc_attempt_fn fn, void *user)
{
    r->c.on_attempt = fn;
    r->c.attempt_user = user;
}

void rkc_stats(const rkc *r, long *steps, long *nfe, long *rejects, int *max_stages)
{
    if (steps)
        *steps = r->steps;
    if (nfe)
        *nfe = r->nfe;
    if (rejects)
        *rejects = r->rejects;
    if (max_stages)
        *max_stages = r->max_s;
}
