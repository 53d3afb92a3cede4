/* inj_: injection-rate law, the directly specified injection and the injector's laws
 * (equations in include/tdsim/inj.h).  Invariant: S(0) = 0, S(1) = 1, S non-decreasing; every
 * law's injected mass is the integral of its rate and reaches the event's mass at its end. */
#include "tdsim/inj.h"
#include "tdsim/csv.h"
#include "tdsim/units.h"

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

/* The least pressure difference the orifice law takes, as a share of the injection pressure: a
 * chamber at or above the injection pressure would make the duration infinite (outside the
 * model: the nozzle would not open). */
#define INJ_DP_MIN_SHARE 0.01
/* Bisection steps for the end of a pressure-table injection within one of its segments (the
 * segment's width / 2^60: below round-off). */
#define INJ_END_ITER 60

static const param_desc inj_params_desc[] = {
    {.key = "mode", .type = PARAM_ENUM, .unit = "-", .def = INJ_DIRECT, .choices = "direct|pump",
     .offset = offsetof(inj_params, mode),
     .doc = "direct: start, duration and mass given here; pump: Bosch PE pump from the rack"},
    {.key = "start_deg_btdc", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 22,
     .min = -90, .max = 90, .offset = offsetof(inj_params, start_btdc),
     .doc = "start of injection before firing TDC (direct mode; dynamic timing)"},
    {.key = "duration_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 24, .min = 0,
     .max = 120, .flags = PARAM_MIN_EXCL, .offset = offsetof(inj_params, duration),
     .doc = "injection duration (direct mode, injector.law = shaped; the other laws find it)"},
    {.key = "mass_mg", .type = PARAM_REAL, .unit = "mg", .scale = TD_MG, .def = 150, .min = 0,
     .max = 2000, .offset = offsetof(inj_params, mass),
     .doc = "fuel per cylinder and cycle (direct mode)"},
    {.key = "dp_MPa", .type = PARAM_REAL, .unit = "MPa", .scale = TD_MPA, .def = 25, .min = 0,
     .max = 300, .flags = PARAM_MIN_EXCL, .offset = offsetof(inj_params, dp),
     .doc = "mean injection pressure drop across the nozzle (direct mode; feeds the SMD; with "
            "injector.law = orifice the injector's pressure difference instead)"},
    {.key = "ramp_fraction", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 0.25, .min = 0.01,
     .max = 0.5, .offset = offsetof(inj_params, ramp),
     .doc = "width of the raised-cosine rise and fall of the injection rate / duration"},
};

const param_section inj_param_section = {
    .name = "injection",
    .doc = "fuel injection: law, and start/duration/mass in direct mode",
    .params = inj_params_desc,
    .n = sizeof inj_params_desc / sizeof inj_params_desc[0],
};

double inj_fraction(double u, double a)
{
    if (u <= 0)
        return 0;
    if (u >= 1)
        return 1;
    const double h = 1 / (1 - a);
    if (u > 0.5)
        return 1 - inj_fraction(1 - u, a);
    if (u < a)
        return h * (u / 2 - a / (2 * TD_PI) * sin(TD_PI * u / a));
    return h * (a / 2 + (u - a));
}

double inj_shape(double u, double a)
{
    if (u <= 0 || u >= 1)
        return 0;
    const double h = 1 / (1 - a);
    if (u > 0.5)
        u = 1 - u;
    if (u < a)
        return h * (1 - cos(TD_PI * u / a)) / 2;
    return h;
}

void inj_eval(const inj_event *e, double phi, double ramp, double *Mi, double *rate)
{
    if (!(e->mass > 0) || !(e->dur > 0)) {
        *Mi = 0;
        *rate = 0;
        return;
    }
    const double u = (phi - e->phi_start) / e->dur;
    *Mi = e->mass * inj_fraction(u, ramp);
    *rate = e->mass / e->dur * inj_shape(u, ramp);
}

/* ---------------------------------------------------------------- the injector */

static td_status injector_validate(const void *sec, const param_check *chk)
{
    const injector_params *p = sec;
    if (p->law == INJ_LAW_ORIFICE) {
        if (p->holes < 1)
            return param_fail(chk, "injector", "law",
                              "orifice needs injector.holes (the nozzle's holes), got %d",
                              p->holes);
        if (!(p->hole_d > 0))
            return param_fail(chk, "injector", "law",
                              "orifice needs injector.hole_diameter_mm > 0");
        if (!(p->pressure > 0) && !p->pressure_file[0])
            return param_fail(chk, "injector", "law",
                              "orifice needs injector.pressure_MPa or injector.pressure_file");
    }
    if (p->law == INJ_LAW_RATE_TABLE && !p->rate_file[0])
        return param_fail(chk, "injector", "law", "rate_table needs injector.rate_file");
    return TD_OK;
}

static const param_desc injector_desc[] = {
    {.key = "law", .type = PARAM_ENUM, .unit = "-", .def = INJ_LAW_SHAPED,
     .choices = "shaped|orifice|rate_table", .offset = offsetof(injector_params, law),
     .doc = "shaped: [injection] or pump duration; orifice: the holes' orifice law on the "
            "pressure difference, the duration from the mass; rate_table: a measured rate (inj.h)"},
    {.key = "holes", .type = PARAM_INT, .unit = "1", .def = 0, .min = 0, .max = 64,
     .offset = offsetof(injector_params, holes), .doc = "nozzle holes (law = orifice)"},
    {.key = "hole_diameter_mm", .type = PARAM_REAL, .unit = "mm", .scale = TD_MM, .def = 0,
     .min = 0, .max = 5, .offset = offsetof(injector_params, hole_d),
     .doc = "nozzle hole diameter (law = orifice)"},
    {.key = "cd", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 0.7, .min = 0, .max = 1,
     .flags = PARAM_MIN_EXCL | PARAM_FIT, .offset = offsetof(injector_params, cd),
     .doc = "discharge coefficient of a hole (sharp-edged diesel nozzle holes 0.6-0.8, "
            "Heywood 1988 sec. 10.5)"},
    {.key = "pressure_MPa", .type = PARAM_REAL, .unit = "MPa", .scale = TD_MPA, .def = 0, .min = 0,
     .max = 400, .offset = offsetof(injector_params, pressure),
     .doc = "injection pressure upstream of the holes (rail, or the nozzle opening pressure of a "
            "pump-line-nozzle system; law = orifice without pressure_file)"},
    {.key = "pressure_file", .type = PARAM_PATH, .unit = "-", .def_str = "",
     .offset = offsetof(injector_params, pressure_file),
     .doc = "injection pressure over the injection (CSV: time_ms or angle_deg after its start, "
            "pressure_MPa or pressure_bar; beyond the table its last value; law = orifice)"},
    {.key = "rate_file", .type = PARAM_PATH, .unit = "-", .def_str = "",
     .offset = offsetof(injector_params, rate_file),
     .doc = "measured injection rate (CSV: time_ms or angle_deg after the start, rate in any "
            "unit: its shape, scaled to the injected mass; law = rate_table)"},
};

const param_section injector_param_section = {
    .name = "injector",
    .doc = "the injector: holes and pressure (orifice law) or a measured rate table (inj.h)",
    .params = injector_desc,
    .n = sizeof injector_desc / sizeof injector_desc[0],
    .validate = injector_validate,
};

void inj_table_free(inj_table *t)
{
    free(t->x);
    free(t->y);
    free(t->cum);
    memset(t, 0, sizeof *t);
}

/* The value column of a table: a pressure (MPa or bar) or a rate (the first column named
 * rate...), and its factor to SI. */
static td_status value_column(const csv_table *c, int kind, int *col, double *scale,
                              td_error *err)
{
    if (kind == INJ_TABLE_PRESSURE) {
        if ((*col = csv_col(c, "pressure_MPa")) >= 0) {
            *scale = TD_MPA;
            return TD_OK;
        }
        if ((*col = csv_col(c, "pressure_bar")) >= 0) {
            *scale = TD_BAR;
            return TD_OK;
        }
        return td_fail(err, TD_ERR_INPUT, "%s: missing column pressure_MPa or pressure_bar",
                       c->path);
    }
    *scale = 1;
    for (size_t j = 0; j < c->ncols; j++)
        if (strncmp(c->header[j], "rate", 4) == 0) {
            *col = (int)j;
            return TD_OK;
        }
    return td_fail(err, TD_ERR_INPUT, "%s: missing column rate (rate, rate_mg_ms, ...: any unit)",
                   c->path);
}

td_status inj_table_read(const char *path, int kind, inj_table *t, td_error *err)
{
    memset(t, 0, sizeof *t);
    csv_table c;
    td_status st = csv_read(path, &c, err);
    if (st)
        return st;
    int cx = csv_col(&c, "time_ms"), cy = -1;
    t->time_axis = cx >= 0;
    if (cx < 0 && (cx = csv_col(&c, "angle_deg")) < 0) {
        st = td_fail(err, TD_ERR_INPUT, "%s: missing column time_ms or angle_deg (after the start "
                     "of injection)", path);
        goto out;
    }
    double yscale;
    if ((st = value_column(&c, kind, &cy, &yscale, err)))
        goto out;
    if (c.nrows < 2) {
        st = td_fail(err, TD_ERR_INPUT, "%s: an injection table needs at least 2 rows", path);
        goto out;
    }
    t->n = (int)c.nrows;
    t->x = malloc(c.nrows * sizeof *t->x);
    t->y = malloc(c.nrows * sizeof *t->y);
    t->cum = kind == INJ_TABLE_RATE ? malloc(c.nrows * sizeof *t->cum) : NULL;
    if (!t->x || !t->y || (kind == INJ_TABLE_RATE && !t->cum)) {
        st = td_fail(err, TD_ERR_NOMEM, "out of memory");
        goto out;
    }
    const double xscale = t->time_axis ? TD_MS : TD_DEG;
    for (size_t r = 0; r < c.nrows; r++) {
        double x, y;
        if ((st = csv_double(&c, r, cx, &x, err)) || (st = csv_double(&c, r, cy, &y, err)))
            goto out;
        if (r == 0 && x != 0) {
            st = td_fail(err, TD_ERR_INPUT, "%s:%d: the first %s must be 0 (the start of "
                         "injection), got %g", path, c.line[r], c.header[cx], x);
            goto out;
        }
        if (r > 0 && !(x * xscale > t->x[r - 1])) {
            st = td_fail(err, TD_ERR_INPUT, "%s:%d: %s must increase, got %g after %g", path,
                         c.line[r], c.header[cx], x, t->x[r - 1] / xscale);
            goto out;
        }
        if (kind == INJ_TABLE_PRESSURE ? !(y > 0) : !(y >= 0)) {
            st = td_fail(err, TD_ERR_INPUT, "%s:%d: %s must be %s, got %g", path, c.line[r],
                         c.header[cy], kind == INJ_TABLE_PRESSURE ? "> 0" : ">= 0", y);
            goto out;
        }
        t->x[r] = x * xscale;
        t->y[r] = y * yscale;
    }
    if (t->cum) {
        t->cum[0] = 0;
        for (int i = 1; i < t->n; i++)
            t->cum[i] = t->cum[i - 1] + 0.5 * (t->y[i - 1] + t->y[i]) * (t->x[i] - t->x[i - 1]);
        if (!(t->cum[t->n - 1] > 0)) {
            st = td_fail(err, TD_ERR_INPUT, "%s: the rate is zero everywhere", path);
            goto out;
        }
    }
out:
    csv_free(&c);
    if (st)
        inj_table_free(t);
    return st;
}

void inj_law_init(inj_law *l, const injector_params *p, double ramp, double rho_f,
                  const inj_table *pressure, const inj_table *rate)
{
    memset(l, 0, sizeof *l);
    l->kind = p->law;
    l->ramp = ramp;
    l->flow_coef = p->holes * p->cd * TD_PI / 4 * p->hole_d * p->hole_d * sqrt(2 * rho_f);
    l->pressure = p->pressure;
    if (l->kind == INJ_LAW_ORIFICE)
        l->table = pressure;
    else if (l->kind == INJ_LAW_RATE_TABLE && rate) {
        l->table = rate;
        l->rate_area = rate->cum[rate->n - 1];
    }
}

int inj_law_steps(const inj_law *l)
{
    return l->table != NULL;
}

/* The segment of table t holding x: k with x[k] <= x < x[k + 1], or n - 1 beyond its end. */
static int segment(const inj_table *t, double x)
{
    if (x >= t->x[t->n - 1])
        return t->n - 1;
    int lo = 0, hi = t->n - 1;
    while (hi - lo > 1) {
        const int mid = (lo + hi) / 2;
        if (t->x[mid] <= x)
            lo = mid;
        else
            hi = mid;
    }
    return lo;
}

/* The integral of sqrt(max(d, 0)) over a width h along which d goes linearly from d0 to d1. */
static double sqrt_integral(double d0, double d1, double h)
{
    if (d0 <= 0 && d1 <= 0)
        return 0;
    if (d0 < 0) /* rises through zero: the part after the crossing */
        return 2.0 / 3.0 * h * d1 / (d1 - d0) * sqrt(d1);
    if (d1 < 0)
        return 2.0 / 3.0 * h * d0 / (d0 - d1) * sqrt(d0);
    const double dd = d1 - d0;
    if (fabs(dd) <= 1e-12 * (d0 + d1))
        return h * sqrt(0.5 * (d0 + d1));
    return 2.0 / 3.0 * h * (d1 * sqrt(d1) - d0 * sqrt(d0)) / dd;
}

/* The integral of max(d, 0) over the same. */
static double lin_integral(double d0, double d1, double h)
{
    if (d0 <= 0 && d1 <= 0)
        return 0;
    if (d0 < 0)
        return 0.5 * h * d1 * d1 / (d1 - d0);
    if (d1 < 0)
        return 0.5 * h * d0 * d0 / (d0 - d1);
    return 0.5 * h * (d0 + d1);
}

/* The pressure difference to p_c of a pressure table beyond its end: its last value, at least
 * INJ_DP_MIN_SHARE of its highest (so that the mass is reached). */
static double tail_dp(const inj_table *t, double p_c)
{
    double pmax = 0;
    for (int i = 0; i < t->n; i++)
        if (t->y[i] > pmax)
            pmax = t->y[i];
    const double d = t->y[t->n - 1] - p_c;
    return d > INJ_DP_MIN_SHARE * pmax ? d : INJ_DP_MIN_SHARE * pmax;
}

/* G(x) = integral from 0 to x of sqrt(max(p(s) - p_c, 0)) ds over a pressure table; *mean_dp
 * (may be NULL) the mean of max(p - p_c, 0) over [0, x]. */
static double pressure_G(const inj_table *t, double p_c, double x, double *mean_dp)
{
    double G = 0, D = 0;
    const int k = segment(t, x);
    for (int i = 0; i < k; i++) {
        const double d0 = t->y[i] - p_c, d1 = t->y[i + 1] - p_c, h = t->x[i + 1] - t->x[i];
        G += sqrt_integral(d0, d1, h);
        D += lin_integral(d0, d1, h);
    }
    const double s = x - t->x[k];
    if (k == t->n - 1) {
        const double d = tail_dp(t, p_c);
        G += s * sqrt(d);
        D += s * d;
    } else {
        const double h = t->x[k + 1] - t->x[k];
        const double d0 = t->y[k] - p_c, d1 = t->y[k + 1] - p_c;
        const double ds = d0 + (d1 - d0) * s / h;
        G += sqrt_integral(d0, ds, s);
        D += lin_integral(d0, ds, s);
    }
    if (mean_dp)
        *mean_dp = x > 0 ? D / x : t->y[0] - p_c;
    return G;
}

/* The x at which G(x) reaches target (G is non-decreasing; past the table it grows linearly). */
static double pressure_end(const inj_table *t, double p_c, double target)
{
    double G = 0;
    for (int i = 0; i + 1 < t->n; i++) {
        const double d0 = t->y[i] - p_c, d1 = t->y[i + 1] - p_c, h = t->x[i + 1] - t->x[i];
        const double g = sqrt_integral(d0, d1, h);
        if (G + g >= target) { /* within this segment: bisection on the partial integral */
            double lo = 0, hi = h;
            for (int it = 0; it < INJ_END_ITER; it++) {
                const double mid = 0.5 * (lo + hi);
                const double dm = d0 + (d1 - d0) * mid / h;
                if (G + sqrt_integral(d0, dm, mid) < target)
                    lo = mid;
                else
                    hi = mid;
            }
            return t->x[i] + 0.5 * (lo + hi);
        }
        G += g;
    }
    return t->x[t->n - 1] + (target - G) / sqrt(tail_dp(t, p_c));
}

void inj_law_start(const inj_law *l, double mass, double p_c, double omega, double *dur,
                   double *dp, double *dp_mean)
{
    const double w = fabs(omega);
    if (l->kind == INJ_LAW_RATE_TABLE && l->table) {
        const double X = l->table->x[l->table->n - 1];
        *dur = l->table->time_axis ? X * w : X;
    } else if (l->kind == INJ_LAW_ORIFICE && l->table) {
        const inj_table *t = l->table;
        /* time axis: C G(T) = m; crank angle: (C / omega) G(phi) = m */
        const double target = l->flow_coef > 0 ? mass / l->flow_coef * (t->time_axis ? 1 : w) : 0;
        const double X = target > 0 ? pressure_end(t, p_c, target) : 0;
        *dur = t->time_axis ? X * w : X;
        *dp = t->y[0] - p_c; /* fixes p_c for the evaluation (it may be negative) */
        pressure_G(t, p_c, X, dp_mean);
        return;
    } else if (l->kind == INJ_LAW_ORIFICE) {
        double d = l->pressure - p_c;
        if (d < INJ_DP_MIN_SHARE * l->pressure)
            d = INJ_DP_MIN_SHARE * l->pressure;
        const double rate = l->flow_coef * sqrt(d); /* kg/s at the plateau */
        *dur = rate > 0 ? mass / (rate * (1 - l->ramp)) * w : 0;
        *dp = d;
    }
    *dp_mean = *dp;
}

void inj_law_eval(const inj_law *l, const inj_event *e, double phi, double omega, double *Mi,
                  double *rate)
{
    if (!l->table || !(e->mass > 0) || !(e->dur > 0)) {
        inj_eval(e, phi, l->ramp, Mi, rate);
        return;
    }
    double u = (phi - e->phi_start) / e->dur;
    if (!e->active) {
        *Mi = u < 0.5 ? 0 : e->mass;
        *rate = 0;
        return;
    }
    u = u < 0 ? 0 : u > 1 ? 1 : u;
    const inj_table *t = l->table;
    if (l->kind == INJ_LAW_RATE_TABLE) {
        const double X = t->x[t->n - 1], x = u * X;
        int k = segment(t, x);
        if (k == t->n - 1)
            k--; /* the end itself: the last segment's */
        const double h = t->x[k + 1] - t->x[k], s = x - t->x[k];
        const double slope = (t->y[k + 1] - t->y[k]) / h;
        const double r = t->y[k] + slope * s;
        *Mi = e->mass * (t->cum[k] + s * (t->y[k] + 0.5 * slope * s)) / l->rate_area;
        *rate = e->mass * r * X / (l->rate_area * e->dur);
        return;
    }
    /* orifice on a pressure table: normalised so that the mass is reached at the end exactly */
    const double p_c = t->y[0] - e->dp;
    const double X = t->time_axis ? e->dur / fabs(omega) : e->dur, x = u * X;
    const double GX = pressure_G(t, p_c, X, NULL);
    if (!(GX > 0)) {
        *Mi = e->mass * u;
        *rate = e->mass / e->dur;
        return;
    }
    const int k = segment(t, x);
    double d;
    if (k == t->n - 1)
        d = tail_dp(t, p_c);
    else
        d = t->y[k] - p_c + (t->y[k + 1] - t->y[k]) * (x - t->x[k]) / (t->x[k + 1] - t->x[k]);
    *Mi = e->mass * pressure_G(t, p_c, x, NULL) / GX;
    *rate = e->mass * (d > 0 ? sqrt(d) : 0) * X / (GX * e->dur);
}
