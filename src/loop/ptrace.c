/* ptrace_: cylinder-pressure processing (equations and order in include/tdsim/ptrace.h).
 *
 * Symbols: theta crank angle from firing TDC (rad), h the grid step (rad), p pressure (Pa),
 * V chamber volume (m^3), V_d displaced volume, gamma = cp/cv of the gas at (T, F), m the gas
 * mass at IVC (kg), F the burned-gas mass fraction, Q the apparent heat released (J).
 * Invariant: the same function processes a measured and a model trace; nothing here knows which
 * one it has (the caller passes the engine's data for both), so that like is compared with like.
 */
#include "tdsim/ptrace.h"
#include "tdsim/units.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PEG_N_LO 1.05        /* polytropic pegging: range of the index searched */
#define PEG_N_HI 1.6
#define GOLDEN_ITER 60       /* golden-section steps (interval shrinks by 0.618 each) */
#define SYM_FROM_DEG 5.0     /* symmetry fit: from this angle off the axis ... */
#define SYM_SEARCH_DEG 6.0   /* ... searching the axis within this of the pressure peak */
#define SOC_BEFORE_SOI_DEG 10.0 /* start of combustion searched from SOI minus this */
#define MIN_WINDOW_SAMPLES 3
#define HR_PASSES 3          /* heat release: passes for the mass and composition of the burned fuel */

double ptrace_wrap(double theta)
{
    double t = fmod(theta + TD_2PI, TD_4PI);
    if (t < 0)
        t += TD_4PI;
    t -= TD_2PI;
    if (t >= TD_2PI) /* rounding */
        t -= TD_4PI;
    return t;
}

double ptrace_volume(const ptrace_engine *e, double theta)
{
    kin_state k;
    kin_eval(&e->g, theta, &k);
    return e->V_offset + e->g.area * k.x;
}

void ptrace_params_defaults(ptrace_params *p)
{
    memset(p, 0, sizeof *p);
    p->pegging = PTRACE_PEG_NONE;
    p->peg_pressure = NAN;
    p->peg_window = 10 * TD_DEG;
    p->peg_from = -100 * TD_DEG;
    p->peg_to = -50 * TD_DEG;
    p->tdc_shift = 0;
    p->tdc_extra = 0;
    p->peg_error = 0;
    p->tdc_method = PTRACE_TDC_LOSS_ANGLE;
    p->loss_angle = NAN;
    p->tdc_window = 40 * TD_DEG;
    p->smoothing = 0;
    p->nc_from = -90 * TD_DEG;
    p->nc_to = -30 * TD_DEG;
    p->ne_from = 50 * TD_DEG;
    p->ne_to = 100 * TD_DEG;
    p->hr_mass = NAN;
    p->hr_residual = NAN;
}

void ptrace_result_free(ptrace_result *r)
{
    if (!r)
        return;
    free(r->theta);
    free(r->p);
    free(r->V);
    free(r->hrr);
    free(r->Q);
    free(r->imep_cycle);
    free(r->pmax_cycle);
    memset(r, 0, sizeof *r);
}

/* Index of sample j + k, periodic. */
static int wrapi(int j, int n)
{
    j %= n;
    return j < 0 ? j + n : j;
}

double ptrace_at(const ptrace_result *r, const double *y, double theta)
{
    const double u = (ptrace_wrap(theta) - r->theta[0]) / r->step;
    const double f = floor(u);
    const int j = (int)f;
    const double w = u - f;
    return (1 - w) * y[wrapi(j, r->n)] + w * y[wrapi(j + 1, r->n)];
}

/* Catmull-Rom cubic through the periodic samples y at theta (smooth for the fits). */
static double cubic_at(const ptrace_result *r, const double *y, double theta)
{
    const double u = (ptrace_wrap(theta) - r->theta[0]) / r->step;
    const double f = floor(u);
    const int j = (int)f;
    const double t = u - f;
    const double y0 = y[wrapi(j - 1, r->n)], y1 = y[wrapi(j, r->n)], y2 = y[wrapi(j + 1, r->n)],
                 y3 = y[wrapi(j + 2, r->n)];
    return y1 + 0.5 * t * (y2 - y0 + t * (2 * y0 - 5 * y1 + 4 * y2 - y3 + t * (3 * (y1 - y2) + y3 - y0)));
}

/* True if theta lies in [a, b) (all in [-2 pi, 2 pi); a window may wrap: a > b). */
static int in_window(double theta, double a, double b)
{
    return a <= b ? theta >= a && theta < b : theta >= a || theta < b;
}

/* The working state of one processing. */
typedef struct work {
    const ptrace_data *d;
    const ptrace_params *pp;
    const ptrace_engine *e;
    ptrace_result *r;
    int *rot;        /* grid index j -> sample index of the data */
    double *dV;      /* V(theta + h/2) - V(theta - h/2) */
    double *dVdth;   /* dV/dtheta */
    double *pc;      /* one cycle on the grid */
    double *offset;  /* pegging offset of each cycle */
    double *offset_grid; /* scratch on the grid */
    double Vd;
} work;

/* The grid for a shift: theta_j ascending from [-2 pi, -2 pi + h), volumes. */
static void build_grid(work *w, double shift)
{
    ptrace_result *r = w->r;
    const int n = r->n;
    const double h = r->step;
    int first = 0;
    double lo = INFINITY;
    for (int i = 0; i < n; i++) {
        const double a = ptrace_wrap(w->d->theta0 + shift + i * h);
        if (a < lo) {
            lo = a;
            first = i;
        }
    }
    for (int j = 0; j < n; j++) {
        w->rot[j] = (first + j) % n;
        r->theta[j] = lo + j * h;
        kin_state k;
        kin_eval(&w->e->g, r->theta[j], &k);
        r->V[j] = w->e->V_offset + w->e->g.area * k.x;
        w->dVdth[j] = w->e->g.area * k.dx;
        w->dV[j] = ptrace_volume(w->e, r->theta[j] + h / 2) -
                   ptrace_volume(w->e, r->theta[j] - h / 2);
    }
    r->tdc_shift = shift;
}

/* Cycle c of the data on the grid into w->pc. */
static void cycle_on_grid(work *w, int c)
{
    const int n = w->r->n;
    const double *p = w->d->p + (size_t)c * (size_t)n;
    for (int j = 0; j < n; j++)
        w->pc[j] = p[w->rot[j]] + w->pp->offset;
}

/* Residual sum of squares of p + c = C x, x = V^-n, over the window (c and C by least squares);
 * the offset found into *c. */
static double poly_fit(const work *w, double nidx, double *c)
{
    const ptrace_result *r = w->r;
    double sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
    int m = 0;
    for (int j = 0; j < r->n; j++) {
        if (!in_window(r->theta[j], w->pp->peg_from, w->pp->peg_to))
            continue;
        const double x = pow(r->V[j], -nidx), y = w->pc[j];
        sx += x, sy += y, sxx += x * x, sxy += x * y, syy += y * y;
        m++;
    }
    /* y = C x - c: slope C, intercept -c */
    const double det = m * sxx - sx * sx;
    if (m < MIN_WINDOW_SAMPLES || !(fabs(det) > 0)) {
        *c = 0;
        return INFINITY;
    }
    const double C = (m * sxy - sx * sy) / det;
    const double b = (sy - C * sx) / m;
    *c = -b;
    /* RSS = sum (y - C x - b)^2 */
    return syy + C * C * sxx + m * b * b - 2 * C * sxy - 2 * b * sy + 2 * C * b * sx;
}

/* The pegging offset of the cycle in w->pc. */
static td_status peg_offset(work *w, double *offset, td_error *err)
{
    const ptrace_params *pp = w->pp;
    const ptrace_result *r = w->r;
    *offset = 0;
    if (pp->pegging == PTRACE_PEG_INTAKE_BDC) {
        const double ref = isnan(pp->peg_pressure) ? w->e->intake_pressure : pp->peg_pressure;
        double s = 0;
        int m = 0;
        for (int j = 0; j < r->n; j++)
            if (fabs(r->theta[j] + TD_PI) <= pp->peg_window + 1e-9) {
                s += w->pc[j];
                m++;
            }
        if (m == 0)
            return td_fail(err, TD_ERR_INPUT, "pegging = intake_bdc: no sample within %.10g deg "
                           "of intake BDC", pp->peg_window / TD_DEG);
        if (!(ref > 0))
            return td_fail(err, TD_ERR_INPUT, "pegging = intake_bdc: no intake pressure to peg "
                           "to (set pegging_pressure_bar)");
        *offset = ref - s / m;
    } else if (pp->pegging == PTRACE_PEG_POLYTROPIC) {
        /* golden section on the index; the offset of the best fit */
        const double g = (sqrt(5.0) - 1) / 2;
        double a = PEG_N_LO, b = PEG_N_HI, c;
        double x1 = b - g * (b - a), x2 = a + g * (b - a);
        double f1 = poly_fit(w, x1, &c), f2 = poly_fit(w, x2, &c);
        if (isinf(f1))
            return td_fail(err, TD_ERR_INPUT, "pegging = polytropic: fewer than %d samples in "
                           "pegging_from_deg .. pegging_to_deg (%.10g .. %.10g deg)",
                           MIN_WINDOW_SAMPLES, pp->peg_from / TD_DEG, pp->peg_to / TD_DEG);
        for (int it = 0; it < GOLDEN_ITER; it++) {
            if (f1 < f2) {
                b = x2, x2 = x1, f2 = f1;
                x1 = b - g * (b - a);
                f1 = poly_fit(w, x1, &c);
            } else {
                a = x1, x1 = x2, f1 = f2;
                x2 = a + g * (b - a);
                f2 = poly_fit(w, x2, &c);
            }
        }
        poly_fit(w, (a + b) / 2, offset);
    }
    return TD_OK;
}

/* Pegging of every cycle, the mean trace and the per-cycle IMEP and pmax. */
static td_status peg_and_average(work *w, td_error *err)
{
    ptrace_result *r = w->r;
    const int n = r->n, nc = r->ncycles;
    memset(r->p, 0, (size_t)n * sizeof *r->p);
    r->peg_offset = 0;
    for (int c = 0; c < nc; c++) {
        cycle_on_grid(w, c);
        td_status st = peg_offset(w, &w->offset[c], err);
        if (st)
            return st;
        w->offset[c] += w->pp->peg_error;
        double work_c = 0, pmax = -INFINITY;
        for (int j = 0; j < n; j++) {
            const double p = w->pc[j] + w->offset[c];
            r->p[j] += p / nc;
            work_c += p * w->dV[j];
            if (p > pmax)
                pmax = p;
        }
        r->imep_cycle[c] = work_c / w->Vd;
        r->pmax_cycle[c] = pmax;
        r->peg_offset += w->offset[c] / nc;
    }
    for (int j = 0; j < n; j++)
        if (!(r->p[j] > 0))
            return td_fail(err, TD_ERR_INPUT, "the pressure is %.6g bar at %.10g deg%s: not "
                           "positive (a gauge pressure read as absolute, or pegging needed?)",
                           r->p[j] / TD_BAR, r->theta[j] / TD_DEG,
                           w->pp->pegging != PTRACE_PEG_NONE ? " after pegging" : "");
    return TD_OK;
}

/* The peak of y: its value and angle (parabola through the highest sample and its neighbours). */
static void peak(const ptrace_result *r, const double *y, double *vmax, double *angle)
{
    int jm = 0;
    for (int j = 1; j < r->n; j++)
        if (y[j] > y[jm])
            jm = j;
    const double a = y[wrapi(jm - 1, r->n)], b = y[jm], c = y[wrapi(jm + 1, r->n)];
    const double den = a - 2 * b + c;
    double off = 0;
    if (den < 0)
        off = 0.5 * (a - c) / den;
    if (off > 0.5)
        off = 0.5;
    if (off < -0.5)
        off = -0.5;
    *vmax = b - 0.25 * (a - c) * off;
    *angle = r->theta[jm] + off * r->step;
}

/* Sum of squares of the asymmetry about axis a over t in [SYM_FROM_DEG, tdc_window]. */
static double asymmetry(const work *w, double a)
{
    const ptrace_result *r = w->r;
    double s = 0;
    for (double t = SYM_FROM_DEG * TD_DEG; t <= w->pp->tdc_window + 1e-12; t += r->step) {
        const double dlt = cubic_at(r, r->p, a + t) - cubic_at(r, r->p, a - t);
        s += dlt * dlt;
    }
    return s;
}

/* The axis of symmetry of the mean trace near its peak. */
static double symmetry_axis(const work *w)
{
    double pm, am;
    peak(w->r, w->r->p, &pm, &am);
    const double g = (sqrt(5.0) - 1) / 2;
    double a = am - SYM_SEARCH_DEG * TD_DEG, b = am + SYM_SEARCH_DEG * TD_DEG;
    double x1 = b - g * (b - a), x2 = a + g * (b - a);
    double f1 = asymmetry(w, x1), f2 = asymmetry(w, x2);
    for (int it = 0; it < GOLDEN_ITER; it++) {
        if (f1 < f2) {
            b = x2, x2 = x1, f2 = f1;
            x1 = b - g * (b - a);
            f1 = asymmetry(w, x1);
        } else {
            a = x1, x1 = x2, f1 = f2;
            x2 = a + g * (b - a);
            f2 = asymmetry(w, x2);
        }
    }
    return (a + b) / 2;
}

/* -n of the least-squares line of ln p on ln V over [a, b]; NaN with fewer than 3 samples. */
static double poly_index(const ptrace_result *r, double a, double b)
{
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int m = 0;
    for (int j = 0; j < r->n; j++) {
        if (!in_window(r->theta[j], a, b))
            continue;
        const double x = log(r->V[j]), y = log(r->p[j]);
        sx += x, sy += y, sxx += x * x, sxy += x * y;
        m++;
    }
    const double det = m * sxx - sx * sx;
    if (m < MIN_WINDOW_SAMPLES || !(fabs(det) > 0))
        return NAN;
    return -(m * sxy - sx * sy) / det;
}

/* Savitzky-Golay quadratic smoothing of the periodic samples y over 2 half + 1 points. */
static void smooth(const double *y, double *out, int n, int half)
{
    if (half < 1) {
        memcpy(out, y, (size_t)n * sizeof *y);
        return;
    }
    const double m = half;
    const double norm = (2 * m + 3) * (2 * m + 1) * (2 * m - 1) / 3.0;
    for (int j = 0; j < n; j++) {
        double s = 0;
        for (int k = -half; k <= half; k++)
            s += (3 * m * m + 3 * m - 1 - 5.0 * k * k) * y[wrapi(j + k, n)];
        out[j] = s / norm;
    }
}

/* The apparent heat-release rate and its integral from IVC to EVO: dQ = d(m u_s)/dtheta +
 * p dV/dtheta with T = p V / (m R(F)), the fuel burned (Q / LHV so far) adding to the mass and
 * turning air into products; HR_PASSES passes, the first at the IVC mass and composition. */
static void heat_release(work *w, double *ps)
{
    ptrace_result *r = w->r;
    const ptrace_engine *e = w->e;
    const int n = r->n;
    const double h = r->step;
    const double m0 = isnan(w->pp->hr_mass) ? e->mass_ivc : w->pp->hr_mass;
    const double F0 = isnan(w->pp->hr_residual) ? e->F_ivc : w->pp->hr_residual;
    smooth(r->p, ps, n, (int)floor(w->pp->smoothing / (2 * h) + 0.5));
    for (int j = 0; j < n; j++)
        r->Q[j] = 0;
    for (int pass = 0; pass < HR_PASSES; pass++) {
        /* the sensible internal energy m u_s of the gas at each angle (the last pass's Q) */
        for (int j = 0; j < n; j++) {
            const double mb = pass > 0 && r->Q[j] > 0 ? r->Q[j] / e->db->lhv : 0;
            const double m = m0 + mb;
            double F = m > 0 ? (F0 * m0 + (1 + e->db->afr_stoich) * mb) / m : F0;
            if (F > 1)
                F = 1;
            const double T = ps[j] * r->V[j] / (m * thermo_R(e->db, F));
            r->hrr[j] = m * thermo_u_s(e->db, F, T); /* U for now */
        }
        double Q = 0, prev = 0;
        int started = 0;
        double *q = w->offset_grid;
        for (int j = 0; j < n; j++) {
            const double th = r->theta[j];
            if (!(th >= e->ivc && th <= e->evo) || !(m0 > 0)) {
                q[j] = 0;
                continue;
            }
            const double dU = (r->hrr[wrapi(j + 1, n)] - r->hrr[wrapi(j - 1, n)]) / (2 * h);
            q[j] = dU + ps[j] * w->dVdth[j];
        }
        for (int j = 0; j < n; j++) {
            const double th = r->theta[j];
            if (th >= e->ivc && th <= e->evo && m0 > 0) {
                if (started)
                    Q += 0.5 * (prev + q[j]) * h;
                started = 1;
                prev = q[j];
            }
            r->Q[j] = started ? Q : 0;
        }
        memcpy(r->hrr, q, (size_t)n * sizeof *q);
    }
}

/* Start of combustion and CA10/50/90 from the cumulative heat release. */
static void burn_angles(work *w)
{
    ptrace_result *r = w->r;
    const ptrace_engine *e = w->e;
    r->soc = r->ca10 = r->ca50 = r->ca90 = NAN;
    r->q_total = NAN;
    if (e->motored)
        return;
    const double from = isnan(e->soi) ? e->ivc : e->soi - SOC_BEFORE_SOI_DEG * TD_DEG;
    int jmax = -1;
    for (int j = 0; j < r->n; j++)
        if (r->theta[j] >= from && r->theta[j] <= e->evo && (jmax < 0 || r->Q[j] > r->Q[jmax]))
            jmax = j;
    if (jmax < 0)
        return;
    int jmin = jmax;
    for (int j = 0; j < jmax; j++)
        if (r->theta[j] >= from && r->Q[j] < r->Q[jmin])
            jmin = j;
    const double q0 = r->Q[jmin], dq = r->Q[jmax] - q0;
    if (!(dq > 0))
        return;
    r->soc = r->theta[jmin];
    r->q_total = dq;
    const double frac[3] = {0.1, 0.5, 0.9};
    double *out[3] = {&r->ca10, &r->ca50, &r->ca90};
    for (int f = 0; f < 3; f++)
        for (int j = jmin + 1; j <= jmax; j++) {
            const double a = r->Q[j - 1] - q0, b = r->Q[j] - q0, target = frac[f] * dq;
            if (b >= target && a < target) {
                *out[f] = r->theta[j - 1] + (target - a) / (b - a) * r->step;
                break;
            }
        }
}

/* Mean, standard deviation and COV of x[0..n). */
static void stats(const double *x, int n, double *mean, double *sd, double *cov)
{
    double s = 0, ss = 0;
    for (int i = 0; i < n; i++)
        s += x[i];
    *mean = s / n;
    for (int i = 0; i < n; i++)
        ss += (x[i] - *mean) * (x[i] - *mean);
    *sd = n > 1 ? sqrt(ss / (n - 1)) : 0;
    *cov = *mean != 0 ? 100 * *sd / fabs(*mean) : NAN;
}

/* The features of the mean trace. */
static td_status features(work *w, td_error *err)
{
    ptrace_result *r = w->r;
    const ptrace_params *pp = w->pp;
    peak(r, r->p, &r->pmax, &r->pmax_angle);
    double wn = 0, wg = 0;
    for (int j = 0; j < r->n; j++) {
        wn += r->p[j] * w->dV[j];
        if (r->theta[j] >= -TD_PI && r->theta[j] < TD_PI)
            wg += r->p[j] * w->dV[j];
    }
    r->imep_net = wn / w->Vd;
    r->imep_gross = wg / w->Vd;
    r->n_comp = poly_index(r, pp->nc_from, pp->nc_to);
    r->n_exp = poly_index(r, pp->ne_from, pp->ne_to);
    if (isnan(r->n_comp) || isnan(r->n_exp))
        return td_fail(err, TD_ERR_INPUT, "fewer than %d samples in the %s window",
                       MIN_WINDOW_SAMPLES, isnan(r->n_comp) ? "n_compression" : "n_expansion");
    r->loss_angle = r->symmetry_axis = NAN;
    if (w->e->motored) {
        r->loss_angle = -r->pmax_angle;
        r->symmetry_axis = symmetry_axis(w);
    }
    stats(r->imep_cycle, r->ncycles, &r->imep_mean, &r->imep_std, &r->cov_imep);
    stats(r->pmax_cycle, r->ncycles, &r->pmax_mean, &r->pmax_std, &r->cov_pmax);
    return TD_OK;
}

/* The auto shift: the located feature of the unshifted mean trace moved to -loss_angle. */
static td_status auto_shift(work *w, double *shift, td_error *err)
{
    const ptrace_params *pp = w->pp;
    if (!w->e->motored)
        return td_fail(err, TD_ERR_INPUT, "tdc_shift_deg = auto needs a motored trace (no fuel "
                       "at this operating point); give the shift found on a motored trace");
    const double loss = isnan(pp->loss_angle) ? w->e->loss_angle : pp->loss_angle;
    if (isnan(loss))
        return td_fail(err, TD_ERR_INPUT, "tdc_shift_deg = auto: no loss angle (set "
                       "loss_angle_deg)");
    double located, pm;
    if (pp->tdc_method == PTRACE_TDC_SYMMETRY)
        located = symmetry_axis(w);
    else
        peak(w->r, w->r->p, &pm, &located);
    *shift += -loss - located;
    return TD_OK;
}

td_status ptrace_process(const ptrace_data *d, const ptrace_params *pp, const ptrace_engine *e,
                         ptrace_result *r, td_error *err)
{
    memset(r, 0, sizeof *r);
    if (d->n < 16 || d->ncycles < 1 || !(d->step > 0))
        return td_fail(err, TD_ERR_INPUT, "a trace needs at least 16 samples and one cycle");
    const int n = d->n, nc = d->ncycles;
    r->n = n;
    r->ncycles = nc;
    r->step = d->step;
    work w = {.d = d, .pp = pp, .e = e, .r = r};
    w.Vd = e->g.v_disp;
    r->theta = malloc((size_t)n * sizeof *r->theta);
    r->p = malloc((size_t)n * sizeof *r->p);
    r->V = malloc((size_t)n * sizeof *r->V);
    r->hrr = malloc((size_t)n * sizeof *r->hrr);
    r->Q = malloc((size_t)n * sizeof *r->Q);
    r->imep_cycle = malloc((size_t)nc * sizeof *r->imep_cycle);
    r->pmax_cycle = malloc((size_t)nc * sizeof *r->pmax_cycle);
    w.rot = malloc((size_t)n * sizeof *w.rot);
    w.dV = malloc((size_t)n * sizeof *w.dV);
    w.dVdth = malloc((size_t)n * sizeof *w.dVdth);
    w.pc = malloc((size_t)n * sizeof *w.pc);
    w.offset = malloc((size_t)nc * sizeof *w.offset);
    w.offset_grid = malloc((size_t)n * sizeof *w.offset_grid);
    td_status st = TD_OK;
    if (!r->theta || !r->p || !r->V || !r->hrr || !r->Q || !r->imep_cycle || !r->pmax_cycle ||
        !w.rot || !w.dV || !w.dVdth || !w.pc || !w.offset || !w.offset_grid)
        st = td_fail(err, TD_ERR_NOMEM, "out of memory");
    double shift = isnan(pp->tdc_shift) ? 0 : pp->tdc_shift + pp->tdc_extra;
    if (!st) {
        build_grid(&w, shift);
        st = peg_and_average(&w, err);
    }
    if (!st && isnan(pp->tdc_shift)) {
        st = auto_shift(&w, &shift, err);
        shift += pp->tdc_extra;
        if (!st) { /* again on the phased grid: the pegging windows move with TDC */
            build_grid(&w, shift);
            st = peg_and_average(&w, err);
            r->tdc_found = 1;
        }
    }
    if (!st)
        st = features(&w, err);
    if (!st) {
        heat_release(&w, w.pc); /* pc is free now: the smoothed mean */
        burn_angles(&w);
    }
    free(w.rot);
    free(w.dV);
    free(w.dVdth);
    free(w.pc);
    free(w.offset);
    free(w.offset_grid);
    if (st)
        ptrace_result_free(r);
    return st;
}
