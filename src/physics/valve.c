/* valve_: lift profile and effective area (equations in include/tdsim/valve.h).
 * Invariant: a valve's area is zero outside [open, open + dur) and continuous with a
 * continuous slope everywhere. */
#include "tdsim/valve.h"
#include "tdsim/csv.h"
#include "tdsim/units.h"

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

/* Table 2's events, the auto keys' values without a lift table (deg). */
#define IVO_BTDC 51.0
#define IVC_ABDC 60.0
#define EVO_BBDC 64.0
#define EVC_ATDC 47.0

/* The configured references, auto ones Table 2's (rad). */
static double ref_open(const valve_params *p, int is_exhaust)
{
    return isnan(p->open_ref) ? (is_exhaust ? EVO_BBDC : IVO_BTDC) * TD_DEG : p->open_ref;
}

static double ref_close(const valve_params *p, int is_exhaust)
{
    return isnan(p->close_ref) ? (is_exhaust ? EVC_ATDC : IVC_ABDC) * TD_DEG : p->close_ref;
}


static td_status valve_validate(const void *sec, const param_check *chk, const char *name,
                                const char *open_key, const char *close_key, double ref_open_at,
                                double ref_close_at, int is_exhaust)
{
    const valve_params *p = sec;
    if (p->lift_file[0] && (isnan(p->open_ref) || isnan(p->close_ref)))
        return TD_OK; /* the events come from the table, checked when it is read */
    /* duration = ref_close + close_ref - (ref_open - open_ref) */
    double dur = (ref_close_at + ref_close(p, is_exhaust)) - (ref_open_at - ref_open(p, is_exhaust));
    if (!(dur > 0))
        return param_fail(chk, name, close_key,
                          "the valve closes before it opens (%s + %s gives a duration of %.1f deg)",
                          open_key, close_key, dur / TD_DEG);
    if (dur >= 2 * TD_PI)
        return param_fail(chk, name, close_key,
                          "the valve is open for %.1f deg, not less than one revolution", dur / TD_DEG);
    return TD_OK;
}

static td_status intake_validate(const void *sec, const param_check *chk)
{
    return valve_validate(sec, chk, "intake_valve", "open_deg_btdc", "close_deg_abdc", 2 * TD_PI,
                          3 * TD_PI, 0);
}

static td_status exhaust_validate(const void *sec, const param_check *chk)
{
    return valve_validate(sec, chk, "exhaust_valve", "open_deg_bbdc", "close_deg_atdc", TD_PI,
                          2 * TD_PI, 1);
}

#define VALVE_COMMON(WHAT, DIAM, LIFT)                                                             \
    {.key = "diameter_mm", .type = PARAM_REAL, .unit = "mm", .scale = TD_MM, .def = DIAM,        \
     .min = 0, .max = 500, .flags = PARAM_MIN_EXCL, .offset = offsetof(valve_params, diameter),   \
     .doc = WHAT " valve seat diameter (assumed, not in Table 2)"},                               \
    {.key = "max_lift_mm", .type = PARAM_REAL, .unit = "mm", .scale = TD_MM, .def = LIFT,        \
     .min = 0, .max = 200, .flags = PARAM_MIN_EXCL, .offset = offsetof(valve_params, lift_max),   \
     .doc = WHAT " valve maximum lift (assumed)"},                                                \
    {.key = "cd", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 0.65, .min = 0, .max = 1,  \
     .flags = PARAM_MIN_EXCL | PARAM_FIT, .offset = offsetof(valve_params, cd),                   \
     .doc = WHAT " valve discharge coefficient on the curtain area (Heywood 1988, 0.6-0.7)"},     \
    {.key = "lift_shape_exponent", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 2,        \
     .min = 2, .max = 10, .offset = offsetof(valve_params, shape),                                \
     .doc = "k in L = L_max sin^k(pi u); 2 = harmonic cam (smooth lift and slope)"},              \
    {.key = "count", .type = PARAM_INT, .unit = "1", .scale = 1, .def = 1, .min = 1, .max = 4,    \
     .offset = offsetof(valve_params, count), .doc = WHAT " valves per cylinder (Table 1: 2 valves in all)"}, \
    {.key = "lift_file", .type = PARAM_PATH, .unit = "-", .def_str = "",                          \
     .offset = offsetof(valve_params, lift_file),                                                 \
     .doc = WHAT " valve lift table (CSV: angle_deg after the gas-exchange TDC, lift_mm); "      \
            "empty: the built-in shape over the events (valve.h)"},                               \
    {.key = "timing_lift_mm", .type = PARAM_REAL, .unit = "mm", .scale = TD_MM, .def = 0,         \
     .min = 0, .max = 50, .offset = offsetof(valve_params, timing_lift),                          \
     .doc = "lift at which the events are stated (a lift table's events are read there; "         \
            "0: where the lift leaves and returns to zero)"},                                     \
    {.key = "timing_tolerance_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 1, \
     .min = 0, .max = 90, .offset = offsetof(valve_params, timing_tol),                           \
     .doc = "how far set event keys may be from a lift table's events"}

static const param_desc intake_params[] = {
    {.key = "open_deg_btdc", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = NAN,
     .min = -180, .max = 180, .flags = PARAM_AUTO, .offset = offsetof(valve_params, open_ref),
     .doc = "intake opening before gas-exchange TDC (auto: from lift_file, else Table 2's 51)"},
    {.key = "close_deg_abdc", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = NAN,
     .min = -180, .max = 180, .flags = PARAM_AUTO, .offset = offsetof(valve_params, close_ref),
     .doc = "intake closing after BDC (auto: from lift_file, else Table 2's 60)"},
    VALVE_COMMON("intake", 58, 15),
};

static const param_desc exhaust_params[] = {
    {.key = "open_deg_bbdc", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = NAN,
     .min = -180, .max = 180, .flags = PARAM_AUTO, .offset = offsetof(valve_params, open_ref),
     .doc = "exhaust opening before BDC (auto: from lift_file, else Table 2's 64)"},
    {.key = "close_deg_atdc", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = NAN,
     .min = -180, .max = 180, .flags = PARAM_AUTO, .offset = offsetof(valve_params, close_ref),
     .doc = "exhaust closing after gas-exchange TDC (auto: from lift_file, else Table 2's 47)"},
    VALVE_COMMON("exhaust", 52, 14),
};

const param_section valve_intake_section = {
    .name = "intake_valve",
    .doc = "intake valve timing, size and lift (Table 2 of Rakopoulos et al., SAE 2004; sizes assumed)",
    .params = intake_params,
    .n = sizeof intake_params / sizeof intake_params[0],
    .validate = intake_validate,
};

const param_section valve_exhaust_section = {
    .name = "exhaust_valve",
    .doc = "exhaust valve timing, size and lift (Table 2 of Rakopoulos et al., SAE 2004; sizes assumed)",
    .params = exhaust_params,
    .n = sizeof exhaust_params / sizeof exhaust_params[0],
    .validate = exhaust_validate,
};

void valve_init(valve *v, const valve_params *p, int is_exhaust)
{
    double open, close;
    if (is_exhaust) {
        open = TD_PI - ref_open(p, 1);
        close = 2 * TD_PI + ref_close(p, 1);
    } else {
        open = 2 * TD_PI - ref_open(p, 0);
        close = 3 * TD_PI + ref_close(p, 0);
    }
    v->open = fmod(open + TD_4PI, TD_4PI);
    v->dur = close - open;
    v->lift_max = p->lift_max;
    v->diameter = p->diameter;
    v->cd = p->cd;
    v->shape = p->shape;
    v->count = p->count;
    v->port_area = TD_PI / 4 * p->diameter * p->diameter;
    v->table = NULL;
    v->table_open = 0;
}

/* Position within the event, u in [0,1), or -1 when closed. */
static double event_u(const valve *v, double theta)
{
    double d = theta - v->open;
    d -= TD_4PI * floor(d / TD_4PI);
    return d < v->dur ? d / v->dur : -1;
}

/* The table's lift at angle a (rad after the gas-exchange TDC, within its range): the cubic
 * Hermite piece of its interval. */
static double table_lift(const valve_table *t, double a)
{
    int lo = t->first, hi = t->last;
    while (hi - lo > 1) { /* the interval [angle[lo], angle[lo + 1]] holding a */
        const int mid = (lo + hi) / 2;
        if (t->angle[mid] <= a)
            lo = mid;
        else
            hi = mid;
    }
    const double h = t->angle[lo + 1] - t->angle[lo];
    const double x = (a - t->angle[lo]) / h;
    const double x2 = x * x, x3 = x2 * x;
    const double L = (2 * x3 - 3 * x2 + 1) * t->lift[lo] + (x3 - 2 * x2 + x) * h * t->slope[lo] +
                     (3 * x2 - 2 * x3) * t->lift[lo + 1] + (x3 - x2) * h * t->slope[lo + 1];
    return L > 0 ? L : 0;
}

/* The lift at event position u (< 0: closed). */
static double lift_at(const valve *v, double u)
{
    if (u < 0)
        return 0;
    if (v->table)
        return table_lift(v->table, v->table_open + u * v->dur);
    double s = sin(TD_PI * u);
    return v->lift_max * (v->shape == 2 ? s * s : pow(s, v->shape));
}

/* The effective area at lift L. */
static double area_at(const valve *v, double L)
{
    if (L <= 0)
        return 0;
    double a = TD_PI * v->diameter * L;
    if (a > v->port_area)
        a = v->port_area;
    return v->count * v->cd * a;
}

double valve_lift(const valve *v, double theta)
{
    return lift_at(v, event_u(v, theta));
}

double valve_area(const valve *v, double theta)
{
    return area_at(v, valve_lift(v, theta));
}

int valve_is_open(const valve *v, double theta)
{
    return event_u(v, theta) >= 0;
}

double valve_area_open(const valve *v, double theta, int *open)
{
    const double u = event_u(v, theta);
    *open = u >= 0;
    return area_at(v, lift_at(v, u));
}

/* ---------------------------------------------------------------- lift tables */

#define TABLE_MIN_POINTS 3

void valve_table_free(valve_table *t)
{
    free(t->angle);
    free(t->lift);
    free(t->slope);
    memset(t, 0, sizeof *t);
}

/* PCHIP slopes (Fritsch & Carlson 1980, with the shape-preserving three-point ends of Moler,
 * Numerical Computing with MATLAB, 2004): zero at a local extremum, a weighted harmonic mean of
 * the neighbouring secants elsewhere, so the interpolant is monotone where the data are. */
static void pchip_slopes(int n, const double *x, const double *y, double *m)
{
    for (int k = 1; k < n - 1; k++) {
        const double h0 = x[k] - x[k - 1], h1 = x[k + 1] - x[k];
        const double d0 = (y[k] - y[k - 1]) / h0, d1 = (y[k + 1] - y[k]) / h1;
        if (d0 * d1 <= 0) {
            m[k] = 0;
        } else {
            const double w1 = 2 * h1 + h0, w2 = h1 + 2 * h0;
            m[k] = (w1 + w2) / (w1 / d0 + w2 / d1);
        }
    }
    for (int e = 0; e < 2; e++) { /* the two ends */
        const int k = e ? n - 1 : 0, s = e ? -1 : 1;
        const double h0 = fabs(x[k + s] - x[k]), h1 = fabs(x[k + 2 * s] - x[k + s]);
        const double d0 = (y[k + s] - y[k]) / (x[k + s] - x[k]);
        const double d1 = (y[k + 2 * s] - y[k + s]) / (x[k + 2 * s] - x[k + s]);
        double mk = ((2 * h0 + h1) * d0 - h0 * d1) / (h0 + h1);
        if (mk * d0 <= 0)
            mk = 0;
        else if (d0 * d1 <= 0 && fabs(mk) > fabs(3 * d0))
            mk = 3 * d0;
        m[k] = mk;
    }
}

td_status valve_table_read(const char *path, valve_table *t, td_error *err)
{
    memset(t, 0, sizeof *t);
    csv_table c;
    td_status st = csv_read(path, &c, err);
    if (st)
        return st;
    int ca, cl;
    if ((st = csv_require_col(&c, "angle_deg", &ca, err)) ||
        (st = csv_require_col(&c, "lift_mm", &cl, err)))
        goto out;
    if (c.nrows < TABLE_MIN_POINTS) {
        st = td_fail(err, TD_ERR_INPUT, "%s: a lift table needs at least %d points, it has %zu",
                     path, TABLE_MIN_POINTS, c.nrows);
        goto out;
    }
    t->n = (int)c.nrows;
    t->angle = malloc(c.nrows * sizeof *t->angle);
    t->lift = malloc(c.nrows * sizeof *t->lift);
    t->slope = malloc(c.nrows * sizeof *t->slope);
    if (!t->angle || !t->lift || !t->slope) {
        st = td_fail(err, TD_ERR_NOMEM, "out of memory");
        goto out;
    }
    for (size_t r = 0; r < c.nrows; r++) {
        double a, L;
        if ((st = csv_double(&c, r, ca, &a, err)) || (st = csv_double(&c, r, cl, &L, err)))
            goto out;
        if (!(a >= -360 && a <= 360)) {
            st = td_fail(err, TD_ERR_INPUT, "%s:%d: angle_deg must be within [-360, 360] deg "
                         "after the gas-exchange TDC, got %g", path, c.line[r], a);
            goto out;
        }
        if (r > 0 && !(a * TD_DEG > t->angle[r - 1])) {
            st = td_fail(err, TD_ERR_INPUT, "%s:%d: angle_deg must increase, got %g after %g",
                         path, c.line[r], a, t->angle[r - 1] / TD_DEG);
            goto out;
        }
        if (!(L >= 0)) {
            st = td_fail(err, TD_ERR_INPUT, "%s:%d: lift_mm must be >= 0, got %g", path,
                         c.line[r], L);
            goto out;
        }
        if ((r == 0 || r == c.nrows - 1) && L != 0) {
            st = td_fail(err, TD_ERR_INPUT, "%s:%d: the lift must be 0 at the table's %s angle "
                         "(the valve closed), got %g mm", path, c.line[r],
                         r == 0 ? "first" : "last", L);
            goto out;
        }
        t->angle[r] = a * TD_DEG;
        t->lift[r] = L * TD_MM;
    }
    if (!(t->angle[t->n - 1] - t->angle[0] < 4 * TD_PI)) {
        st = td_fail(err, TD_ERR_INPUT, "%s: the table spans %g deg, not less than a cycle", path,
                     (t->angle[t->n - 1] - t->angle[0]) / TD_DEG);
        goto out;
    }
    t->first = t->last = -1;
    for (int k = 0; k < t->n; k++)
        if (t->lift[k] > 0) {
            if (t->first < 0)
                t->first = k - 1;
            t->last = k + 1;
        }
    if (t->first < 0) {
        st = td_fail(err, TD_ERR_INPUT, "%s: the lift is zero everywhere", path);
        goto out;
    }
    pchip_slopes(t->n, t->angle, t->lift, t->slope);
out:
    csv_free(&c);
    if (st)
        valve_table_free(t);
    return st;
}

int valve_table_events(const valve_table *t, double timing_lift, double *open, double *close)
{
    if (!(timing_lift > 0)) {
        *open = t->angle[t->first];
        *close = t->angle[t->last];
        return 0;
    }
    int up = -1, down = -1;
    for (int k = 0; k + 1 < t->n; k++) {
        if (up < 0 && t->lift[k] <= timing_lift && t->lift[k + 1] > timing_lift)
            up = k;
        if (t->lift[k] > timing_lift && t->lift[k + 1] <= timing_lift)
            down = k;
    }
    if (up < 0 || down < 0)
        return -1;
    const double *a = t->angle, *L = t->lift;
    *open = a[up] + (timing_lift - L[up]) / (L[up + 1] - L[up]) * (a[up + 1] - a[up]);
    *close = a[down] + (timing_lift - L[down]) / (L[down + 1] - L[down]) * (a[down + 1] - a[down]);
    return 0;
}

td_status valve_use_table(valve *v, const valve_params *p, const valve_table *t, int is_exhaust,
                          const char **key, td_error *err)
{
    if (key)
        *key = NULL;
    double a_open, a_close;
    if (valve_table_events(t, p->timing_lift, &a_open, &a_close)) {
        if (key)
            *key = "timing_lift_mm";
        return td_fail(err, TD_ERR_INPUT, "the lift table never exceeds timing_lift_mm = %g mm",
                       p->timing_lift / TD_MM);
    }
    /* the table's events as the keys state them (bTDC / aBDC, bBDC / aTDC) */
    const double table_ref[2] = {is_exhaust ? -TD_PI - a_open : -a_open,
                                 is_exhaust ? a_close : a_close - TD_PI};
    const double keys[2] = {p->open_ref, p->close_ref};
    static const char *const names[2][2] = {{"open_deg_btdc", "close_deg_abdc"},
                                            {"open_deg_bbdc", "close_deg_atdc"}};
    for (int i = 0; i < 2; i++) {
        if (isnan(keys[i]) || fabs(keys[i] - table_ref[i]) <= p->timing_tol)
            continue;
        if (key)
            *key = names[is_exhaust][i];
        return td_fail(err, TD_ERR_INPUT,
                       "%g deg, but the lift table %s at %.2f deg (at timing_lift_mm = %g): "
                       "%.2f deg apart, more than timing_tolerance_deg = %g",
                       keys[i] / TD_DEG, i ? "closes" : "opens", table_ref[i] / TD_DEG,
                       p->timing_lift / TD_MM, fabs(keys[i] - table_ref[i]) / TD_DEG,
                       p->timing_tol / TD_DEG);
    }
    const double a0 = t->angle[t->first], a1 = t->angle[t->last];
    v->open = fmod(2 * TD_PI + a0 + TD_4PI, TD_4PI);
    v->dur = a1 - a0;
    v->table = t;
    v->table_open = a0;
    double Lmax = 0;
    for (int k = 0; k < t->n; k++)
        if (t->lift[k] > Lmax)
            Lmax = t->lift[k];
    v->lift_max = Lmax;
    return TD_OK;
}
