/* meas_: the [measurement.NAME] sections and the readers of their files (see
 * include/tdsim/meas.h).
 * Invariant: a meas_data that meas_read returned TD_OK for is consistent with its file and the
 * case: every channel names a column of the record table that the engine has, every cell the
 * comparison reads is a finite number, a trace covers exactly one 720 deg cycle on a uniform
 * grid.  On failure nothing stays allocated. */
#include "tdsim/meas.h"
#include "tdsim/fxlib.h"
#include "tdsim/cfg.h"
#include "tdsim/text.h"
#include "tdsim/units.h"

#include <ctype.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define QUOTE_MAX 160
#define ANGLE_STEP_TOL 0.01   /* a step may differ from the median step by this fraction */
#define CYCLE_TOL_DEG 1e-3    /* the window must be 720 deg within this (plus the step tolerance) */
#define SUGGEST_MAX 3         /* edit distance of a "did you mean" */

#define M(field) offsetof(meas_params, field)
#define PR(field) (offsetof(meas_params, proc) + offsetof(ptrace_params, field))

static const param_desc meas_desc[] = {
    {.key = "file", .type = PARAM_PATH, .unit = "-", .flags = PARAM_REQUIRED, .offset = M(file),
     .doc = "the measurement's file (relative to the file that names it)"},
    {.key = "kind", .type = PARAM_ENUM, .unit = "-", .choices = "trace|cycles|points",
     .flags = PARAM_REQUIRED, .offset = M(kind),
     .doc = "trace: crank-angle pressure; cycles: a per-cycle series; points: steady points"},
    {.key = "description", .type = PARAM_STRING, .unit = "-", .def_str = "",
     .offset = M(description), .doc = "one line for the report"},
    {.key = "weight", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 1, .min = 0,
     .max = 1e6, .offset = M(weight),
     .doc = "multiplies the weights (1/sigma^2) of this measurement's residuals"},
    {.key = "set", .type = PARAM_STRING, .unit = "-", .def_str = "", .offset = M(set),
     .doc = "model overrides for this measurement: section.key=value; section.key=value"},
    {.key = "sigma", .type = PARAM_REAL_MAP, .unit = "column unit", .scale = 1, .min = 0,
     .max = INFINITY, .flags = PARAM_MIN_EXCL, .offset = M(sigma),
     .doc = "noise (one standard deviation) of channel NAME, in its unit (sigma.p_bar = 0.05)"},
    {.key = "sigma_rel", .type = PARAM_REAL_MAP, .unit = "1", .scale = 1, .min = 0,
     .max = INFINITY, .flags = PARAM_MIN_EXCL, .offset = M(sigma_rel),
     .doc = "relative noise of channel NAME (0.01: 1 % of the measured value)"},
    {.key = "inputs", .type = PARAM_STRING, .unit = "-", .def_str = "", .offset = M(inputs),
     .doc = "points: the columns that set the operating point (default speed_rpm and rack_mm "
            "or load_pct, those present)"},
    {.key = "label_column", .type = PARAM_STRING, .unit = "-", .def_str = "point",
     .offset = M(label_column), .doc = "points: the column that names each row, if present"},
    {.key = "align", .type = PARAM_ENUM, .unit = "-", .choices = "cycle|t_s", .def = 0,
     .offset = M(align), .doc = "cycles: align with the model's cycles on cycle or on t_s"},
    {.key = "angle_column", .type = PARAM_INT, .unit = "1", .def = 1, .min = 1,
     .max = TABLE_COLS_MAX, .offset = M(angle_column),
     .doc = "trace: the column of the crank angle (1-based); the others are cycles"},
    {.key = "pressure_unit", .type = PARAM_ENUM, .unit = "-", .choices = "bar|kPa|MPa|Pa|psi",
     .def = 0, .offset = M(pressure_unit), .doc = "trace: unit of the pressure columns"},
    {.key = "pressure_reference", .type = PARAM_ENUM, .unit = "-", .choices = "absolute|gauge",
     .def = 0, .offset = M(pressure_reference),
     .doc = "trace: absolute, or gauge (ambient_pressure_bar is added)"},
    {.key = "ambient_pressure_bar", .type = PARAM_REAL, .unit = "bar", .scale = TD_BAR,
     .def = 1.01325, .min = 0.1, .max = 10, .offset = M(ambient_pressure),
     .doc = "trace: the ambient pressure a gauge pressure is relative to"},
    {.key = "cylinder", .type = PARAM_INT, .unit = "1", .def = 1, .min = 1, .max = TD_MAX_CYL,
     .offset = M(cylinder), .doc = "trace: the cylinder the trace was recorded in"},
    {.key = "angle_origin_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 0,
     .min = -1440, .max = 1440, .offset = M(angle_origin),
     .doc = "trace: the angle the file calls firing TDC"},
    {.key = "cycles", .type = PARAM_STRING, .unit = "-", .def_str = "all", .offset = M(cycles),
     .doc = "trace: the pressure columns to use: all, or 1-based ranges (1-20, 25)"},
    {.key = "pressure_offset_bar", .type = PARAM_REAL, .unit = "bar", .scale = TD_BAR, .def = 0,
     .min = -100, .max = 100, .flags = PARAM_FIT, .offset = PR(offset),
     .doc = "trace: added to every measured pressure before the pegging (a transducer offset, "
            "known or fitted)"},
    {.key = "pegging", .type = PARAM_ENUM, .unit = "-", .choices = "none|intake_bdc|polytropic",
     .def = 0, .offset = PR(pegging),
     .doc = "trace: none; intake_bdc: intake pressure around intake BDC; polytropic: the offset "
            "that makes the compression polytropic"},
    {.key = "pegging_pressure_bar", .type = PARAM_REAL, .unit = "bar", .scale = TD_BAR,
     .def = NAN, .min = 0.01, .max = 100, .flags = PARAM_AUTO | PARAM_FIT,
     .offset = PR(peg_pressure),
     .doc = "trace: intake_bdc reference (a measured intake pressure); auto: the model's at "
            "this point"},
    {.key = "pegging_window_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 10,
     .min = 0, .max = 90, .offset = PR(peg_window),
     .doc = "trace: intake_bdc averages over intake BDC +- this"},
    {.key = "pegging_from_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = -100,
     .min = -360, .max = 0, .offset = PR(peg_from),
     .doc = "trace: polytropic pegging window start (compression)"},
    {.key = "pegging_to_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = -50,
     .min = -360, .max = 0, .offset = PR(peg_to),
     .doc = "trace: polytropic pegging window end"},
    {.key = "tdc_shift_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 0,
     .min = -30, .max = 30, .flags = PARAM_AUTO | PARAM_FIT, .offset = PR(tdc_shift),
     .doc = "trace: angle added to the file's angles to put firing TDC at 0; auto: found from "
            "a motored trace (tdc_method)"},
    {.key = "tdc_from", .type = PARAM_STRING, .unit = "-", .def_str = "",
     .offset = M(tdc_from),
     .doc = "trace: use the TDC shift (given or found) of this trace measurement (a motored one)"},
    {.key = "tdc_method", .type = PARAM_ENUM, .unit = "-", .choices = "loss_angle|symmetry",
     .def = 0, .offset = PR(tdc_method),
     .doc = "trace: auto TDC from the pressure peak at the loss angle, or from the axis of "
            "symmetry of the motored curve"},
    {.key = "loss_angle_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = NAN,
     .min = -10, .max = 10, .flags = PARAM_AUTO, .offset = PR(loss_angle),
     .doc = "trace: how far before TDC a motored trace's located feature lies; auto: the model's"},
    {.key = "tdc_window_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 40,
     .min = 10, .max = 120, .offset = PR(tdc_window),
     .doc = "trace: half width of the symmetry fit"},
    {.key = "smoothing_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 0,
     .min = 0, .max = 30, .offset = PR(smoothing),
     .doc = "trace: Savitzky-Golay window for the heat release (0: none)"},
    {.key = "n_compression_from_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG,
     .def = -90, .min = -360, .max = 0, .offset = PR(nc_from),
     .doc = "trace: window of the compression polytropic index"},
    {.key = "n_compression_to_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG,
     .def = -30, .min = -360, .max = 0, .offset = PR(nc_to),
     .doc = "trace: end of the compression window"},
    {.key = "n_expansion_from_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG,
     .def = 50, .min = 0, .max = 360, .offset = PR(ne_from),
     .doc = "trace: window of the expansion polytropic index"},
    {.key = "n_expansion_to_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 100,
     .min = 0, .max = 360, .offset = PR(ne_to), .doc = "trace: end of the expansion window"},
    {.key = "hr_mass_mg", .type = PARAM_REAL, .unit = "mg", .scale = TD_MG, .def = NAN,
     .min = 0, .max = 1e7, .flags = PARAM_AUTO | PARAM_MIN_EXCL, .offset = PR(hr_mass),
     .doc = "trace: gas mass for the heat-release temperature; auto: the model's at IVC"},
    {.key = "hr_residual_fraction", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = NAN,
     .min = 0, .max = 1, .flags = PARAM_AUTO, .offset = PR(hr_residual),
     .doc = "trace: burned-gas fraction at IVC for gamma(T, F); auto: the model's"},
};

/* Windows that must be in order. */
static td_status meas_validate(const void *sec, const param_check *chk)
{
    const meas_params *p = sec;
    char s[PARAM_NAME_MAX + 16];
    snprintf(s, sizeof s, "measurement.%s", p->name);
    const ptrace_params *q = &p->proc;
    if (!(q->peg_to > q->peg_from))
        return param_fail(chk, s, "pegging_to_deg", "must be after pegging_from_deg (%.10g), got "
                          "%.10g", q->peg_from / TD_DEG, q->peg_to / TD_DEG);
    if (!(q->nc_to > q->nc_from))
        return param_fail(chk, s, "n_compression_to_deg", "must be after n_compression_from_deg "
                          "(%.10g), got %.10g", q->nc_from / TD_DEG, q->nc_to / TD_DEG);
    if (!(q->ne_to > q->ne_from))
        return param_fail(chk, s, "n_expansion_to_deg", "must be after n_expansion_from_deg "
                          "(%.10g), got %.10g", q->ne_from / TD_DEG, q->ne_to / TD_DEG);
    unsigned char sel[8];
    if (meas_parse_cycles(p->cycles, 0, sel) < 0)
        return param_fail(chk, s, "cycles", "must be all or 1-based ranges like 1-20, 25, got "
                          "'%.200s'", p->cycles);
    return TD_OK;
}

const param_section meas_param_section = {
    .name = "measurement",
    .doc = "a measurement to compare the model with (tdsim compare)",
    .params = meas_desc,
    .n = sizeof meas_desc / sizeof meas_desc[0],
    .validate = meas_validate,
    .family_max = MEAS_MAX,
    .family_stride = sizeof(meas_params),
    .family_name_offset = offsetof(meas_params, name),
};

void meas_case_registry(param_registry *r)
{
    static const param_binding fam[] = {{&meas_param_section, offsetof(meas_case, meas)}};
    sweep_case_registry(r);
    effect_list ml;
    fxlib_measurement_list(&ml);
    effect_list_bind(&ml, 0, r, offsetof(meas_case, mfx));
    param_registry_add(r, fam, 1, 0);
}

int meas_count(const meas_case *mc)
{
    int n = 0;
    while (n < MEAS_MAX && mc->meas[n].name[0])
        n++;
    return n;
}

/* ---------------------------------------------------------------- helpers */

/* "FILE:LINE: measurement.NAME.key: " of a key, into buf. */
static const char *key_where(const meas_params *p, const struct cfg *origins, const char *key,
                             char *buf, size_t n)
{
    param_origin o = {.file = "", .line = 0};
    char section[PARAM_NAME_MAX + 16];
    snprintf(section, sizeof section, "measurement.%s", p->name);
    if (origins) {
        cfg_origin(origins, section, key, -1, &o);
        if (!o.file[0]) /* a default: the case names the measurement */
            snprintf(o.file, sizeof o.file, "%s", cfg_case_path(origins));
    }
    if (o.file[0] && o.line > 0)
        snprintf(buf, n, "%s:%d: %s.%s", o.file, o.line, section, key);
    else
        snprintf(buf, n, "%s%s%s.%s", o.file, o.file[0] ? ": " : "", section, key);
    return buf;
}

int meas_parse_cycles(const char *text, int ncols, unsigned char *sel)
{
    const char *p = text;
    while (isspace((unsigned char)*p))
        p++;
    if (strcmp(p, "all") == 0 || *p == '\0') {
        for (int i = 0; i < ncols; i++)
            sel[i] = 1;
        return ncols;
    }
    if (ncols > 0)
        memset(sel, 0, (size_t)ncols);
    int count = 0;
    for (;;) {
        while (isspace((unsigned char)*p))
            p++;
        if (!isdigit((unsigned char)*p))
            return -1;
        char *end;
        long a = strtol(p, &end, 10), b = a;
        p = end;
        while (isspace((unsigned char)*p))
            p++;
        if (*p == '-') {
            p++;
            while (isspace((unsigned char)*p))
                p++;
            if (!isdigit((unsigned char)*p))
                return -1;
            b = strtol(p, &end, 10);
            p = end;
        }
        if (a < 1 || b < a || b > TABLE_COLS_MAX)
            return -1;
        if (ncols > 0) { /* ncols 0: only the syntax is checked */
            if (b > ncols)
                return -1;
            for (long i = a; i <= b; i++)
                if (!sel[i - 1]) {
                    sel[i - 1] = 1;
                    count++;
                }
        } else {
            count++;
        }
        while (isspace((unsigned char)*p))
            p++;
        if (*p == '\0')
            return count;
        if (*p != ',')
            return -1;
        p++;
    }
}

/* Consider candidate name c for the suggestion of name (the closest ones within SUGGEST_MAX). */
static void consider(const char *name, const char *c, char *best, size_t n, size_t *dist)
{
    const size_t e = text_edit_distance(name, c);
    if (e > SUGGEST_MAX || e > *dist)
        return;
    if (e < *dist) {
        *dist = e;
        best[0] = '\0';
    }
    const size_t used = strlen(best);
    if (used + strlen(c) + 8 < n && !strstr(best, c))
        snprintf(best + used, n - used, "%s'%s'", used ? " or " : "", c);
}

/* "; did you mean 'boost_bar'?" for an unknown column name, or "". */
static void suggest_column(const char *name, int n_cyl, int cycles_only, const char *const *extra,
                           char *out, size_t n)
{
    char best[256] = "";
    size_t dist = SIZE_MAX;
    for (int t = 0; t < (cycles_only ? 1 : 2); t++) {
        size_t nc;
        const record_col *cols = record_columns(t == 0 ? RECORD_CYCLE : RECORD_SUMMARY, &nc);
        for (size_t i = 0; i < nc; i++) {
            if (cols[i].get_cyl) {
                for (int k = 0; k < n_cyl; k++) {
                    char buf[96];
                    record_col_name(&cols[i], k, buf, sizeof buf);
                    consider(name, buf, best, sizeof best, &dist);
                }
            }
            consider(name, cols[i].name, best, sizeof best, &dist);
        }
    }
    for (const char *const *e = extra; e && *e; e++)
        consider(name, *e, best, sizeof best, &dist);
    if (best[0])
        snprintf(out, n, "; did you mean %s?", best);
    else
        out[0] = '\0';
}

/* The sigma keys of p must name channels the measurement has (names: NULL-terminated). */
static td_status check_sigma_keys(const meas_params *p, const struct cfg *origins,
                                  const char *const *names, int nnames, td_error *err)
{
    for (int m = 0; m < 2; m++) {
        const param_real_map *map = m ? &p->sigma_rel : &p->sigma;
        for (int i = 0; i < map->n; i++) {
            int found = 0;
            for (int k = 0; k < nnames && !found; k++)
                found = strcmp(names[k], map->name[i]) == 0;
            if (found)
                continue;
            char key[PARAM_NAME_MAX + 16], where[PARAM_STR_MAX + 128], list[512] = "";
            snprintf(key, sizeof key, "%s.%s", m ? "sigma_rel" : "sigma", map->name[i]);
            size_t used = 0;
            for (int k = 0; k < nnames && used < sizeof list - 80; k++)
                used += (size_t)snprintf(list + used, sizeof list - used, "%s%s", k ? ", " : "",
                                         names[k]);
            return td_fail(err, TD_ERR_INPUT, "%s: '%s' is not a channel of this measurement "
                           "(its channels: %s)", key_where(p, origins, key, where, sizeof where),
                           map->name[i], nnames ? list : "none");
        }
    }
    return TD_OK;
}

/* The value of a map's entry, or NaN. */
static double map_get(const param_real_map *m, const char *name)
{
    const int i = param_map_index(m, name);
    return i >= 0 ? m->v[i] : NAN;
}

/* ---------------------------------------------------------------- traces */

static double unit_factor(int u)
{
    switch (u) {
    case MEAS_KPA: return 1e3;
    case MEAS_MPA: return 1e6;
    case MEAS_PA: return 1;
    case MEAS_PSI: return 6894.757293168; /* 1 lbf/in^2 */
    default: return TD_BAR;
    }
}

/* Median of the n - 1 steps of the angle column, deg. */
static double median_step(const table *t, size_t col)
{
    const size_t n = t->nrows - 1;
    double *d = malloc(n * sizeof *d);
    if (!d)
        return NAN;
    for (size_t i = 0; i < n; i++)
        d[i] = table_value(t, i + 1, col) - table_value(t, i, col);
    /* insertion sort is fine for a few thousand steps; a nearly sorted array costs O(n) */
    for (size_t i = 1; i < n; i++)
        for (size_t j = i; j > 0 && d[j - 1] > d[j]; j--) {
            double x = d[j];
            d[j] = d[j - 1];
            d[j - 1] = x;
        }
    const double m = d[n / 2];
    free(d);
    return m;
}

/* The angle column must increase by one step over exactly one 720 deg cycle, half open or
 * closed (the last row the first again, dropped): *rows used, *h the step in deg. */
static td_status check_angles(const table *t, size_t acol, int column, size_t *rows, double *h,
                              td_error *err)
{
    const double hs = median_step(t, acol);
    if (!(hs > 0))
        return td_fail(err, TD_ERR_INPUT, "%s:%d: the angles (column %d) do not increase",
                       t->path, t->line[1], column);
    for (size_t i = 1; i < t->nrows; i++) {
        const double a0 = table_value(t, i - 1, acol), a1 = table_value(t, i, acol);
        if (!(a1 > a0))
            return td_fail(err, TD_ERR_INPUT, "%s:%d: angle %.10g deg does not follow %.10g deg "
                           "(the angles must increase)", t->path, t->line[i], a1, a0);
        if (fabs(a1 - a0 - hs) > ANGLE_STEP_TOL * hs)
            return td_fail(err, TD_ERR_INPUT, "%s:%d: angle %.10g deg after %.10g deg: a gap "
                           "or an uneven step (the step is %.10g deg)", t->path, t->line[i], a1,
                           a0, hs);
    }
    const double first = table_value(t, 0, acol), last = table_value(t, t->nrows - 1, acol);
    const double span = last - first;
    const double tol = CYCLE_TOL_DEG + ANGLE_STEP_TOL * hs;
    size_t n = t->nrows;
    if (fabs(span - 720) <= tol)
        n--; /* closed: the last row is the first again */
    else if (!(fabs(span + hs - 720) <= tol))
        return td_fail(err, TD_ERR_INPUT, "%s:%d: the angles cover %.10g deg (%.10g to %.10g in "
                       "steps of %.10g): one cycle must be 720 deg", t->path,
                       t->line[t->nrows - 1], span + hs, first, last, hs);
    if (fabs(720 / hs - (double)n) > 0.5)
        return td_fail(err, TD_ERR_INPUT, "%s: %zu samples do not divide 720 deg by the step "
                       "%.10g deg", t->path, n, hs);
    *h = hs;
    *rows = n;
    return TD_OK;
}

static td_status read_trace(const meas_params *p, const td_case *c, const struct cfg *origins,
                            meas_data *d, td_error *err)
{
    const table *t = &d->tab;
    char q[QUOTE_MAX], where[PARAM_STR_MAX + 128];
    const size_t acol = (size_t)p->angle_column - 1;
    if (acol >= t->ncols || t->ncols < 2)
        return td_fail(err, TD_ERR_INPUT, "%s:%d: %zu column%s: a trace needs the angle (column "
                       "%d) and at least one pressure column", t->path, t->line[0], t->ncols,
                       t->ncols == 1 ? "" : "s", p->angle_column);
    if (p->cylinder > c->model.engine.n_cyl)
        return td_fail(err, TD_ERR_INPUT, "%s: cylinder %d does not exist (engine.cylinders = "
                       "%d)", key_where(p, origins, "cylinder", where, sizeof where),
                       p->cylinder, c->model.engine.n_cyl);
    /* every cell a number */
    for (size_t i = 0; i < t->nrows; i++)
        for (size_t k = 0; k < t->ncols; k++)
            if (isnan(table_value(t, i, k)))
                return td_fail(err, TD_ERR_INPUT, "%s:%d: column %zu%s%s%s: '%s' is not a number",
                               t->path, t->line[i], k + 1, t->header ? " (" : "",
                               t->header ? t->header[k] : "", t->header ? ")" : "",
                               text_escape(q, sizeof q, table_text(t, i, k)));
    if (t->nrows < 16)
        return td_fail(err, TD_ERR_INPUT, "%s:%d: %zu rows: too few for a 720 deg cycle",
                       t->path, t->line[t->nrows - 1], t->nrows);
    size_t rows = 0;
    double h = 0;
    td_status st = check_angles(t, acol, p->angle_column, &rows, &h, err);
    if (st)
        return st;
    const double first = table_value(t, 0, acol);
    /* the cycles */
    const int npc = (int)t->ncols - 1;
    unsigned char *sel = calloc((size_t)npc, 1);
    if (!sel)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    const int nsel = meas_parse_cycles(p->cycles, npc, sel);
    if (nsel <= 0) {
        free(sel);
        return td_fail(err, TD_ERR_INPUT, "%s: '%s' does not select among the %d pressure "
                       "columns of %s", key_where(p, origins, "cycles", where, sizeof where),
                       text_escape(q, sizeof q, p->cycles), npc, t->path);
    }
    meas_trace *tr = &d->trace;
    tr->n = (int)rows;
    tr->ncycles = nsel;
    tr->step = 720.0 / (double)rows * TD_DEG;
    tr->theta0 = first * TD_DEG - p->angle_origin;
    tr->p = malloc((size_t)nsel * rows * sizeof *tr->p);
    tr->column = malloc((size_t)nsel * sizeof *tr->column);
    if (!tr->p || !tr->column) {
        free(sel);
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    }
    const double f = unit_factor(p->pressure_unit);
    const double off = p->pressure_reference == MEAS_GAUGE ? p->ambient_pressure : 0;
    int cyc = 0;
    for (size_t k = 0, pc = 0; k < t->ncols; k++) {
        if (k == acol)
            continue;
        if (sel[pc++]) {
            tr->column[cyc] = (int)k + 1;
            for (size_t i = 0; i < rows; i++)
                tr->p[(size_t)cyc * rows + i] = table_value(t, i, k) * f + off;
            cyc++;
        }
    }
    free(sel);
    tr->sigma = map_get(&p->sigma, "p_bar");
    tr->sigma_rel = map_get(&p->sigma_rel, "p_bar");
    static const char *const names[] = {"p_bar"};
    return check_sigma_keys(p, origins, names, 1, err);
}

/* ---------------------------------------------------------------- points and cycles */

/* Is name an input column name of a points file? */
static int input_kind(const char *name)
{
    if (strcmp(name, "speed_rpm") == 0)
        return MEAS_IN_SPEED;
    if (strcmp(name, "rack_mm") == 0)
        return MEAS_IN_RACK;
    if (strcmp(name, "load_pct") == 0)
        return MEAS_IN_LOAD;
    if (strcmp(name, "brake_torque_Nm") == 0)
        return MEAS_IN_TORQUE;
    return strchr(name, '.') ? MEAS_IN_KEY : -1;
}

/* The inputs of a points file: the `inputs` key, or the default ones present. */
static td_status find_inputs(const meas_params *p, const td_case *c, const struct cfg *origins,
                             meas_data *d, td_error *err)
{
    const table *t = &d->tab;
    char where[PARAM_STR_MAX + 128], q[QUOTE_MAX];
    char list[PARAM_STR_MAX];
    snprintf(list, sizeof list, "%s", p->inputs);
    const int given = list[strspn(list, " \t,")] != '\0';
    if (!given)
        snprintf(list, sizeof list, "speed_rpm%s%s", table_col(t, "rack_mm") >= 0 ? ",rack_mm" : "",
                 table_col(t, "load_pct") >= 0 ? ",load_pct" : "");
    for (char *s = strtok(list, ", \t"); s; s = strtok(NULL, ", \t")) {
        const int kind = input_kind(s);
        if (kind < 0)
            return td_fail(err, TD_ERR_INPUT, "%s: '%s' cannot set an operating point (speed_rpm, "
                           "rack_mm, load_pct, brake_torque_Nm or a model key section.key)",
                           key_where(p, origins, "inputs", where, sizeof where),
                           text_escape(q, sizeof q, s));
        if (kind == MEAS_IN_KEY) {
            param_registry reg;
            td_case_registry(&reg);
            const param_binding *b;
            int cyl;
            if (!param_find_dotted(reg.b, reg.n, s, &b, &cyl))
                return td_fail(err, TD_ERR_INPUT, "%s: '%s' is not a model key (see tdsim params)",
                               key_where(p, origins, "inputs", where, sizeof where),
                               text_escape(q, sizeof q, s));
        }
        const int col = table_col(t, s);
        if (col < 0)
            return td_fail(err, TD_ERR_INPUT, "%s:%d: missing input column '%s'%s", t->path,
                           t->header_line, text_escape(q, sizeof q, s),
                           given ? " (named by inputs)" : " (speed_rpm sets the operating point)");
        if (d->nin >= MEAS_INPUTS_MAX)
            return td_fail(err, TD_ERR_INPUT, "%s: more than %d inputs",
                           key_where(p, origins, "inputs", where, sizeof where), MEAS_INPUTS_MAX);
        for (int i = 0; i < d->nin; i++)
            if (d->in[i].col == col)
                return td_fail(err, TD_ERR_INPUT, "%s: '%s' is named twice",
                               key_where(p, origins, "inputs", where, sizeof where), s);
        meas_input *in = &d->in[d->nin++];
        snprintf(in->name, sizeof in->name, "%s", s);
        in->col = col;
        in->kind = kind;
    }
    int load = 0, rack = 0;
    for (int i = 0; i < d->nin; i++) {
        load += d->in[i].kind == MEAS_IN_LOAD || d->in[i].kind == MEAS_IN_TORQUE;
        rack += d->in[i].kind == MEAS_IN_RACK;
    }
    if (load > 1 || (load && rack))
        return td_fail(err, TD_ERR_INPUT, "%s: name one of rack_mm, load_pct, brake_torque_Nm: "
                       "each sets the operating point on its own",
                       key_where(p, origins, "inputs", where, sizeof where));
    (void)c;
    return TD_OK;
}

/* Place column k as a channel (a record column), an input, the label, or its sigma. */
static td_status add_channels(const meas_params *p, const td_case *c, const struct cfg *origins,
                              meas_data *d, td_error *err)
{
    const table *t = &d->tab;
    const int n_cyl = c->model.engine.n_cyl;
    const int cycles = d->kind == MEAS_CYCLES;
    char q[QUOTE_MAX];
    for (size_t k = 0; k < t->ncols; k++) {
        const char *name = t->header[k];
        int skip = (int)k == d->label_col || (int)k == d->x_col;
        for (int i = 0; i < d->nin; i++)
            skip |= d->in[i].col == (int)k;
        if (cycles && (strcmp(name, "cycle") == 0 || strcmp(name, "t_s") == 0))
            skip = 1; /* the alignment columns */
        const size_t len = strlen(name);
        if (skip || (len > 6 && strcmp(name + len - 6, "_sigma") == 0))
            continue;
        int cyl = -1;
        record_table tab = RECORD_CYCLE;
        const record_col *rc = record_find(RECORD_CYCLE, name, n_cyl, &cyl);
        if (!rc && !cycles) {
            tab = RECORD_SUMMARY;
            rc = record_find(RECORD_SUMMARY, name, n_cyl, &cyl);
            if (rc && rc->text)
                rc = NULL; /* a text column cannot be compared */
        }
        if (!rc) {
            char hint[300];
            static const char *const extra_points[] = {"speed_rpm", "rack_mm", "load_pct",
                                                       "brake_torque_Nm", "point", NULL};
            static const char *const extra_cycles[] = {"cycle", "t_s", NULL};
            suggest_column(name, n_cyl, cycles, cycles ? extra_cycles : extra_points, hint,
                           sizeof hint);
            return td_fail(err, TD_ERR_INPUT, "%s:%d: column '%s' is not a column of %s%s", t->path,
                           t->header_line, text_escape(q, sizeof q, name),
                           cycles ? "cycles.csv" : "cycles.csv or summary.csv", hint);
        }
        if (d->nch >= MEAS_CHANNELS_MAX)
            return td_fail(err, TD_ERR_INPUT, "%s:%d: more than %d measured columns", t->path,
                           t->header_line, MEAS_CHANNELS_MAX);
        meas_channel *ch = &d->ch[d->nch++];
        snprintf(ch->name, sizeof ch->name, "%s", name);
        ch->col = (int)k;
        ch->rc = rc;
        ch->table = tab;
        ch->cyl = cyl;
        char sn[PARAM_NAME_MAX + 8];
        snprintf(sn, sizeof sn, "%s_sigma", name);
        ch->sigma_col = table_col(t, sn);
        ch->sigma = map_get(&p->sigma, name);
        ch->sigma_rel = map_get(&p->sigma_rel, name);
    }
    /* a COLUMN_sigma column must belong to a channel */
    for (size_t k = 0; k < t->ncols; k++) {
        const char *name = t->header[k];
        const size_t len = strlen(name);
        if (!(len > 6 && strcmp(name + len - 6, "_sigma") == 0))
            continue;
        int found = 0;
        for (int i = 0; i < d->nch && !found; i++)
            found = d->ch[i].sigma_col == (int)k;
        if (!found)
            return td_fail(err, TD_ERR_INPUT, "%s:%d: column '%s' is the sigma of no measured "
                           "column", t->path, t->header_line, text_escape(q, sizeof q, name));
    }
    if (d->nch == 0)
        return td_fail(err, TD_ERR_INPUT, "%s:%d: no measured columns (only the inputs)", t->path,
                       t->header_line);
    const char *names[MEAS_CHANNELS_MAX];
    for (int i = 0; i < d->nch; i++)
        names[i] = d->ch[i].name;
    return check_sigma_keys(p, origins, names, d->nch, err);
}

/* Every cell that the comparison reads must be a number (sigmas positive). */
static td_status check_cells(const meas_data *d, td_error *err)
{
    const table *t = &d->tab;
    char q[QUOTE_MAX];
    for (size_t i = 0; i < t->nrows; i++) {
        int cols[MEAS_CHANNELS_MAX * 2 + MEAS_INPUTS_MAX + 1], n = 0;
        for (int k = 0; k < d->nin; k++)
            cols[n++] = d->in[k].col;
        for (int k = 0; k < d->nch; k++) {
            cols[n++] = d->ch[k].col;
            if (d->ch[k].sigma_col >= 0)
                cols[n++] = d->ch[k].sigma_col;
        }
        if (d->x_col >= 0)
            cols[n++] = d->x_col;
        for (int j = 0; j < n; j++) {
            const double v = table_value(t, i, (size_t)cols[j]);
            if (isnan(v))
                return td_fail(err, TD_ERR_INPUT, "%s:%d: column '%s': '%s' is not a number",
                               t->path, t->line[i], t->header[cols[j]],
                               text_escape(q, sizeof q, table_text(t, i, (size_t)cols[j])));
        }
        for (int k = 0; k < d->nch; k++)
            if (d->ch[k].sigma_col >= 0 && !(table_value(t, i, (size_t)d->ch[k].sigma_col) > 0))
                return td_fail(err, TD_ERR_INPUT, "%s:%d: column '%s': a sigma must be > 0, got "
                               "%s", t->path, t->line[i], t->header[d->ch[k].sigma_col],
                               table_text(t, i, (size_t)d->ch[k].sigma_col));
    }
    return TD_OK;
}

static td_status read_series(const meas_params *p, const td_case *c, const struct cfg *origins,
                             meas_data *d, td_error *err)
{
    const table *t = &d->tab;
    if (!t->header)
        return td_fail(err, TD_ERR_INPUT, "%s:%d: a %s file needs a header line naming its "
                       "columns", t->path, t->line[0], d->kind == MEAS_POINTS ? "points" : "cycles");
    d->x_col = -1;
    d->label_col = -1;
    td_status st = TD_OK;
    if (d->kind == MEAS_POINTS) {
        d->label_col = table_col(t, p->label_column);
        st = find_inputs(p, c, origins, d, err);
    } else {
        const char *x = p->align == MEAS_ALIGN_TIME ? "t_s" : "cycle";
        d->x_col = table_col(t, x);
        if (d->x_col < 0)
            return td_fail(err, TD_ERR_INPUT, "%s:%d: missing column '%s' (align = %s)", t->path,
                           t->header_line, x, x);
    }
    if (!st)
        st = add_channels(p, c, origins, d, err);
    if (!st)
        st = check_cells(d, err);
    if (!st && d->x_col >= 0) /* the series must move forward */
        for (size_t i = 1; i < t->nrows && !st; i++)
            if (!(table_value(t, i, (size_t)d->x_col) > table_value(t, i - 1, (size_t)d->x_col)))
                st = td_fail(err, TD_ERR_INPUT, "%s:%d: %s %s does not follow %s (it must "
                             "increase)", t->path, t->line[i], t->header[d->x_col],
                             table_text(t, i, (size_t)d->x_col),
                             table_text(t, i - 1, (size_t)d->x_col));
    return st;
}

/* ---------------------------------------------------------------- the public functions */

td_status meas_read(const meas_params *p, const td_case *c, const struct cfg *origins,
                    meas_data *d, td_error *err)
{
    memset(d, 0, sizeof *d);
    snprintf(d->name, sizeof d->name, "%s", p->name);
    d->kind = p->kind;
    d->file = p->file;
    d->x_col = d->label_col = -1;
    td_status st = table_read(p->file, &d->tab, err);
    if (st) {
        char where[PARAM_STR_MAX + 128];
        if (st == TD_ERR_IO)
            st = TD_ERR_INPUT;
        if (err) {
            err->code = st;
            if (strstr(err->msg, "cannot open") || strstr(err->msg, "not a regular file"))
                td_error_prefix(err, "%s: ", key_where(p, origins, "file", where, sizeof where));
        }
        return st;
    }
    st = p->kind == MEAS_TRACE ? read_trace(p, c, origins, d, err)
                               : read_series(p, c, origins, d, err);
    if (st)
        meas_free(d);
    return st;
}

void meas_free(meas_data *d)
{
    if (!d)
        return;
    table_free(&d->tab);
    free(d->trace.p);
    free(d->trace.column);
    memset(&d->trace, 0, sizeof d->trace);
}

void meas_point_label(const meas_data *d, size_t row, char *buf, size_t n)
{
    if (d->label_col >= 0)
        text_escape(buf, n, table_text(&d->tab, row, (size_t)d->label_col));
    else
        snprintf(buf, n, "row %zu", row + 1);
}

double meas_value(const meas_data *d, int k, size_t row)
{
    return table_value(&d->tab, row, (size_t)d->ch[k].col);
}

double meas_sigma(const meas_data *d, int k, size_t row)
{
    const meas_channel *ch = &d->ch[k];
    if (ch->sigma_col >= 0)
        return table_value(&d->tab, row, (size_t)ch->sigma_col);
    const double v = meas_value(d, k, row);
    const double a = isnan(ch->sigma) ? 0 : ch->sigma;
    const double r = isnan(ch->sigma_rel) ? 0 : ch->sigma_rel * fabs(v);
    if (isnan(ch->sigma) && isnan(ch->sigma_rel))
        return NAN;
    return sqrt(a * a + r * r);
}
