/* calfit_: the [calibrate] section, the problem it defines and its run (see
 * include/tdsim/calfit.h).
 *
 * One evaluation: the parameters become overrides by number (model keys and
 * measurement.NAME.key alike), cmp_evaluate runs and compares with the worker's memo, and the
 * residuals with a sigma are put in the order fixed at the start point.  Worker 0 (the
 * optimisation, and part of the Jacobian) keeps its runs in the reference memo, which accepts
 * an evaluation when calib_ reports it as an improvement; the other workers (the Jacobian's
 * points only) start from and reuse the reference's kept runs.  The threads a worker's
 * comparison uses are the calibration's divided by the workers evaluating at that moment.
 * Invariant: the residual order and count are those of the start point; an evaluation that
 * compares other values is a bad point, not a silently shuffled vector.
 */
#include "tdsim/calfit.h"
#include "tdsim/fxlib.h"
#include "tdsim/cfg.h"
#include "tdsim/text.h"

#include <ctype.h>
#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#define CP(field) offsetof(calfit_params, field)
#define CALFIT_MAX_SETS 256 /* overrides of every evaluation */

static const param_desc calfit_desc[] = {
    {.key = "params", .type = PARAM_STRING, .unit = "-", .def_str = "", .offset = CP(params),
     .doc = "the keys to fit, separated by blanks or commas: any real model key (key_cylN per "
            "cylinder) or measurement.NAME.key"},
    {.key = "bounds", .type = PARAM_TEXT_MAP, .unit = "key unit", .offset = CP(bounds),
     .doc = "bounds.KEY = LOWER UPPER of a fitted key (default: its registry range)"},
    {.key = "scale", .type = PARAM_TEXT_MAP, .unit = "-", .offset = CP(scale),
     .doc = "scale.KEY = lin | log: the optimiser's coordinate (log needs positive bounds)"},
    {.key = "algorithm", .type = PARAM_STRING, .unit = "-", .def_str = "LN_BOBYQA",
     .offset = CP(algorithm),
     .doc = "NLopt's local algorithm (derivative-free, bounded: LN_BOBYQA, LN_COBYLA, "
            "LN_SBPLX, LN_NELDERMEAD, LN_NEWUOA_BOUND, LN_PRAXIS)"},
    {.key = "global", .type = PARAM_STRING, .unit = "-", .def_str = "none", .offset = CP(global),
     .doc = "none, or a global NLopt algorithm as a first stage (GN_CRS2_LM, GN_MLSL_LDS, "
            "GN_ISRES, GN_DIRECT_L, ...)"},
    {.key = "global_maxeval", .type = PARAM_INT, .unit = "1", .def = 500, .min = 1, .max = 1e7,
     .offset = CP(global_maxeval), .doc = "evaluations of the global stage"},
    {.key = "maxeval", .type = PARAM_INT, .unit = "1", .def = 300, .min = 1, .max = 1e7,
     .offset = CP(maxeval), .doc = "evaluations of the start point and the local stage"},
    {.key = "xtol_rel", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 1e-4, .min = 0,
     .max = 0.5, .flags = PARAM_MIN_EXCL, .offset = CP(xtol_rel),
     .doc = "stop when a step changes every parameter by less than this fraction of its range"},
    {.key = "initial_step", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 0.1, .min = 0,
     .max = 0.5, .flags = PARAM_MIN_EXCL, .offset = CP(initial_step),
     .doc = "first step of a local run, fraction of each parameter's range"},
    {.key = "starts", .type = PARAM_INT, .unit = "1", .def = 1, .min = 1, .max = 1000,
     .offset = CP(starts), .doc = "local runs: from the best point, then starts - 1 scattered"},
    {.key = "seed", .type = PARAM_INT, .unit = "1", .def = 1, .min = 0, .max = 2147483647,
     .offset = CP(seed), .doc = "seeds the global stage and the scattered starts"},
    {.key = "robust", .type = PARAM_ENUM, .unit = "-", .choices = "none|huber", .def = 0,
     .offset = CP(robust), .doc = "none: chi^2; huber: Huber's loss (outliers count linearly)"},
    {.key = "huber_delta", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 1.345, .min = 0,
     .max = 100, .flags = PARAM_MIN_EXCL, .offset = CP(huber_delta),
     .doc = "Huber's delta in sigmas (1.345: 95 % efficiency for normal noise)"},
    {.key = "measurements", .type = PARAM_STRING, .unit = "-", .def_str = "all",
     .offset = CP(measurements),
     .doc = "all, or the [measurement.NAME]s to fit, each NAME or NAME:WEIGHT (multiplies its "
            "weight)"},
    {.key = "diff", .type = PARAM_ENUM, .unit = "-", .choices = "central|forward", .def = 0,
     .offset = CP(diff), .doc = "the Jacobian's finite differences at the optimum"},
    /* 1 %: a steady state is found to steady.tol (1e-4) with an integration noise of 1e-5 ..
     * 1e-4, and the step that balances the noise of a difference against its truncation is
     * about the square root of the noise (the Jacobian of a friction fit at 0.1 % was noise) */
    {.key = "diff_step", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 1e-2, .min = 0,
     .max = 0.25, .flags = PARAM_MIN_EXCL, .offset = CP(diff_step),
     .doc = "their step, fraction of each parameter's range (the model's steady states carry "
            "a noise of ~1e-4: the step is about its square root)"},
    {.key = "shortcut", .type = PARAM_BOOL, .unit = "-", .def = 1, .offset = CP(shortcut),
     .doc = "fit friction.c1..c6 without re-running the cylinders where that is exact (held "
            "speed, aftercooler not following bmep)"},
};

const param_section calfit_param_section = {
    .name = "calibrate",
    .doc = "fitting constants to the case's measurements with NLopt (tdsim calibrate)",
    .params = calfit_desc,
    .n = sizeof calfit_desc / sizeof calfit_desc[0],
};

void calfit_case_registry(param_registry *r)
{
    meas_case_registry(r);
    const param_binding b = {&calfit_param_section, offsetof(calfit_case, cal)};
    param_registry_add(r, &b, 1, 0);
}

/* ---------------------------------------------------------------- the problem */

typedef struct residual_key {
    int meas, channel;
    size_t item;
} residual_key;

/* One thread of evaluations. */
typedef struct calfit_worker {
    cmp_memo *memo;
} calfit_worker;

struct calfit {
    const model *m;
    meas_case *mc;                 /* the measurements fitted (a copy, weights applied) */
    cmp *cm;
    size_t n;
    calib_param p[CALIB_MAX_PARAMS];
    char name[CALIB_MAX_PARAMS][CALIB_NAME_MAX];
    char unit[CALIB_MAX_PARAMS][CALIB_UNIT_MAX];
    int meas_side[CALIB_MAX_PARAMS];
    char *sets[CALFIT_MAX_SETS];
    size_t nsets;
    int jobs;
    calib_options co;
    char algorithm[64], global[64];
    calfit_options fo;
    calib *cal;
    /* residuals: the order fixed at the start point */
    size_t nres;
    residual_key *keys;            /* nres, sorted */
    char channels[MEAS_MAX][MEAS_CHANNELS_MAX + 1][PARAM_NAME_MAX];
    int nchannels[MEAS_MAX];
    cmp_result start;              /* the comparison at the start point */
    int have_start;
    cmp_result fresh;              /* the best point run fresh (options.fresh) */
    int have_fresh;
    /* threads */
    calfit_worker w[CALIB_MAX_THREADS];
    int nworkers;
    atomic_int active;
    const volatile int *interrupt;
};

size_t calfit_count(const calfit *f)
{
    return f->n;
}

const calib_param *calfit_param(const calfit *f, size_t j)
{
    return j < f->n ? &f->p[j] : NULL;
}

int calfit_is_measurement_key(const calfit *f, size_t j)
{
    return j < f->n && f->meas_side[j];
}

size_t calfit_residual_count(const calfit *f)
{
    return f->nres;
}

const cmp *calfit_comparison(const calfit *f)
{
    return f->cm;
}

const cmp_result *calfit_start_comparison(const calfit *f)
{
    return f->have_start ? &f->start : NULL;
}

const calib_options *calfit_calib_options(const calfit *f)
{
    return &f->co;
}

size_t calfit_set_count(const calfit *f)
{
    return f->nsets;
}

const char *calfit_set(const calfit *f, size_t i)
{
    return i < f->nsets ? f->sets[i] : NULL;
}

const calib_result *calfit_result(const calfit *f)
{
    return f->cal ? calib_get_result(f->cal) : NULL;
}

void calfit_memo_stats(const calfit *f, cmp_memo_stats *s)
{
    memset(s, 0, sizeof *s);
    for (int i = 0; i < f->nworkers; i++) {
        cmp_memo_stats w;
        cmp_memo_get_stats(f->w[i].memo, &w);
        s->runs += w.runs;
        s->reused += w.reused;
        s->shortcut += w.shortcut;
        s->basis_runs += w.basis_runs;
    }
    if (f->have_fresh) /* the recheck ran without a memo: its comparison counted them */
        s->runs += f->fresh.runs;
}

/* "FILE:LINE: calibrate.KEY" of a [calibrate] key (an entry "bounds.friction.c1" too). */
static void where(const struct cfg *origins, const char *key, char *buf, size_t n)
{
    param_origin o = {.file = "", .line = 0};
    if (origins)
        cfg_origin(origins, "calibrate", key, -1, &o);
    if (o.file[0] && o.line > 0)
        snprintf(buf, n, "%s:%d: calibrate.%s", o.file, o.line, key);
    else if (o.file[0])
        snprintf(buf, n, "%s: calibrate.%s", o.file, key);
    else
        snprintf(buf, n, "calibrate.%s", key);
}

/* The next word of a list separated by blanks or commas into w (n bytes); returns the rest, or
 * NULL at the end.  A word too long for w is cut (and then does not name anything). */
static const char *next_word(const char *s, char *w, size_t n)
{
    while (*s == ' ' || *s == '\t' || *s == ',')
        s++;
    if (!*s)
        return NULL;
    size_t k = 0;
    while (*s && *s != ' ' && *s != '\t' && *s != ',') {
        if (k + 1 < n)
            w[k++] = *s;
        s++;
    }
    w[k] = '\0';
    return s;
}

/* Is binding sec one of the case's own (model and run) sections, which model_run overrides? */
static int model_section(const param_section *sec)
{
    param_registry r = {.n = 0};
    td_case_registry(&r);
    for (size_t i = 0; i < r.n; i++)
        if (r.b[i].sec == sec)
            return 1;
    return 0;
}

/* Closest keys of the section of name, for a message ("; close: friction.c1, friction.c2"). */
static void close_keys(const param_registry *reg, const char *name, char *buf, size_t n)
{
    buf[0] = '\0';
    const char *dot = strchr(name, '.');
    if (!dot)
        return;
    const size_t sl = (size_t)(dot - name);
    size_t used = 0;
    int found = 0;
    for (size_t i = 0; i < reg->n; i++) {
        const param_section *s = reg->b[i].sec;
        if (strlen(s->name) != sl || strncmp(s->name, name, sl) != 0 || s->family_max > 0)
            continue;
        for (size_t k = 0; k < s->n && used + 1 < n; k++) {
            const char *key = s->params[k].key, *want = dot + 1;
            /* a shared prefix of at least two characters, or one contains the other */
            if (!(strncmp(key, want, 2) == 0 || strstr(key, want) || strstr(want, key)))
                continue;
            if (s->params[k].type != PARAM_REAL && s->params[k].type != PARAM_REAL_CYL)
                continue;
            int w = snprintf(buf + used, n - used, "%s%s.%s", found ? ", " : "; close: ",
                             s->name, key);
            if (w < 0 || (size_t)w >= n - used) {
                buf[used] = '\0';
                return;
            }
            used += (size_t)w;
            if (++found == 6)
                return;
        }
    }
}

/* Resolve fitted key `name` against the whole case: its descriptor, binding, cylinder, and
 * whether it is measurement-side; a message (at `at`) if it cannot be fitted. */
static td_status resolve_key(const calfit_case *cc, const param_registry *reg, const char *name,
                             const char *at, const param_desc **d, param_binding *eb, int *cyl,
                             int *meas_side, td_error *err)
{
    char entry[PARAM_NAME_MAX], close[512];
    char q[160];
    text_escape(q, sizeof q, name);
    *d = param_resolve(cc, reg->b, reg->n, name, eb, cyl, entry, sizeof entry);
    if (!*d) {
        close_keys(reg, name, close, sizeof close);
        if (strncmp(name, "measurement.", 12) == 0)
            return td_fail(err, TD_ERR_INPUT, "%s: '%s' is not a key of a measurement of the "
                           "case (measurement.NAME.key: NAME one of its [measurement.NAME] "
                           "sections, key one of tdsim params measurement)", at, q);
        return td_fail(err, TD_ERR_INPUT, "%s: '%s' is not a registered key (tdsim params "
                       "lists them)%s", at, q, close);
    }
    /* a measurement's key, or a measurement effect's (tdc_offset.shift_deg: a diagnosis's
     * candidate), acts on the processing only */
    *meas_side = eb->sec == &meas_param_section || fxlib_is_measurement_key(name);
    if (!*meas_side && !model_section(eb->sec))
        return td_fail(err, TD_ERR_INPUT, "%s: '%s' is a key of [%s], not of the model or a "
                       "measurement: it cannot be fitted", at, q, eb->sec->name);
    const param_type t = (*d)->type;
    if (t != PARAM_REAL && !(t == PARAM_REAL_CYL && !*meas_side)) {
        const char *what = t == PARAM_INT ? "an integer" : t == PARAM_BOOL ? "a switch"
                         : t == PARAM_ENUM ? "a choice" : t == PARAM_INT_LIST ? "a list"
                         : param_is_map(t) ? "a named entry" : "a text";
        return td_fail(err, TD_ERR_INPUT, "%s: '%s' is not a number that can be fitted (it is "
                       "%s); only real-valued keys can", at, q, what);
    }
    if (*meas_side && cmp_is_reader_key((*d)->key))
        return td_fail(err, TD_ERR_INPUT, "%s: '%s' decides how the measurement's file is read "
                       "and cannot be fitted", at, q);
    return TD_OK;
}

/* Parse "LOWER UPPER" (two decimal numbers); 0 on success. */
static int parse_bounds(const char *s, double *lo, double *hi)
{
    char a[64], b[64], extra[8];
    if (sscanf(s, " %63s %63s %7s", a, b, extra) != 2)
        return -1;
    char *e1, *e2;
    *lo = strtod(a, &e1);
    *hi = strtod(b, &e2);
    if (*e1 || *e2 || !isfinite(*lo) || !isfinite(*hi))
        return -1;
    for (const char *p = a; *p; p++)
        if (!strchr("0123456789+-.eE", *p))
            return -1;
    for (const char *p = b; *p; p++)
        if (!strchr("0123456789+-.eE", *p))
            return -1;
    return 0;
}

/* The start value of a parameter: the case's (a measurement's auto TDC shift: NaN, found by
 * the start comparison). */
static double case_value(const calfit_case *cc, const param_desc *d, const param_binding *eb,
                         int cyl)
{
    double v = NAN;
    if (param_get_user(cc, eb, d, cyl, &v, NULL) != TD_OK)
        return NAN;
    return v;
}

/* Fill parameter j of f from its key (at: where the key is named, for messages), with the
 * [calibrate] bounds and scale unless the extra parameter x gives them. */
static td_status add_param(calfit *f, const calfit_case *cc, const struct cfg *origins,
                           const param_registry *reg, const char *name, const char *at,
                           const calfit_extra *x, td_error *err)
{
    if (f->n >= CALIB_MAX_PARAMS)
        return td_fail(err, TD_ERR_INPUT, "%s: more than %d parameters", at, CALIB_MAX_PARAMS);
    for (size_t j = 0; j < f->n; j++)
        if (strcmp(f->name[j], name) == 0)
            return td_fail(err, TD_ERR_INPUT, "%s: '%s' is named twice", at, name);
    if (strlen(name) >= CALIB_NAME_MAX)
        return td_fail(err, TD_ERR_INPUT, "%s: '%.40s...' is too long a key", at, name);
    const param_desc *d = NULL;
    param_binding eb;
    int cyl = -1, ms = 0;
    td_status st = resolve_key(cc, reg, name, at, &d, &eb, &cyl, &ms, err);
    if (st)
        return st;
    const size_t j = f->n;
    calib_param *p = &f->p[j];
    snprintf(f->name[j], sizeof f->name[j], "%s", name);
    snprintf(f->unit[j], sizeof f->unit[j], "%s", d->unit ? d->unit : "1");
    p->name = f->name[j];
    p->unit = f->unit[j];
    f->meas_side[j] = ms;
    p->has_range = 1;
    p->range_min = d->min;
    p->range_max = d->max;
    p->lower = d->min;
    p->upper = d->max;
    p->scale = CALIB_LIN;
    const calfit_params *cp = &cc->cal;
    char bat[PARAM_NAME_MAX + 512];
    const int ib = param_text_map_index(&cp->bounds, name);
    snprintf(bat, sizeof bat, "%s", at);
    if (x && !isnan(x->lower) && !isnan(x->upper)) {
        p->lower = x->lower;
        p->upper = x->upper;
    } else if (ib >= 0) {
        char key[PARAM_NAME_MAX + 8];
        snprintf(key, sizeof key, "bounds.%s", name);
        where(origins, key, bat, sizeof bat);
        if (parse_bounds(cp->bounds.text[ib], &p->lower, &p->upper) != 0)
            return td_fail(err, TD_ERR_INPUT, "%s: must be two numbers LOWER UPPER, got '%.80s'",
                           bat, cp->bounds.text[ib]);
    }
    if (!(isfinite(p->lower) && isfinite(p->upper)))
        return td_fail(err, TD_ERR_INPUT, "%s: %s has no finite range in the registry ([%g, %g]): "
                       "give calibrate.bounds.%s = LOWER UPPER", at, name, d->min, d->max, name);
    const int is = param_text_map_index(&cp->scale, name);
    if (x && x->scale >= 0) {
        p->scale = x->scale == CALIB_LOG ? CALIB_LOG : CALIB_LIN;
    } else if (is >= 0) {
        char key[PARAM_NAME_MAX + 8], sat[PARAM_NAME_MAX + 512];
        snprintf(key, sizeof key, "scale.%s", name);
        where(origins, key, sat, sizeof sat);
        const char *s = cp->scale.text[is];
        if (strcmp(s, "log") == 0)
            p->scale = CALIB_LOG;
        else if (strcmp(s, "lin") != 0)
            return td_fail(err, TD_ERR_INPUT, "%s: must be lin or log, got '%.40s'", sat, s);
        if (p->scale == CALIB_LOG && p->lower <= 0)
            return td_fail(err, TD_ERR_INPUT, "%s: log needs positive bounds; %s's are %g %g "
                           "(give calibrate.bounds.%s)", sat, name, p->lower, p->upper, name);
    }
    p->start = x && !isnan(x->start) ? x->start : case_value(cc, d, &eb, cyl);
    if (p->lower >= p->upper)
        return td_fail(err, TD_ERR_INPUT, "%s: %s: the lower bound %g is not below the upper %g",
                       bat, name, p->lower, p->upper);
    if (p->lower < d->min || p->upper > d->max)
        return td_fail(err, TD_ERR_INPUT, "%s: %s: bounds %g %g lie outside its registry range "
                       "[%g, %g]", bat, name, p->lower, p->upper, d->min, d->max);
    if (p->scale == CALIB_LOG && p->lower <= 0)
        return td_fail(err, TD_ERR_INPUT, "%s: %s: a log scale needs a positive lower bound, "
                       "got %g", bat, name, p->lower);
    if (!isnan(p->start) && (p->start < p->lower || p->start > p->upper)) {
        param_origin o = {.file = "", .line = 0};
        if (origins && !ms)
            cfg_origin(origins, eb.sec->name, d->key, cyl, &o);
        char from[PARAM_STR_MAX + 32];
        if (x && !isnan(x->start))
            snprintf(from, sizeof from, "the start given");
        else if (o.file[0] && o.line > 0)
            snprintf(from, sizeof from, "its value, set at %s:%d", o.file, o.line);
        else
            snprintf(from, sizeof from, "its value in the case%s", ms ? "" : " (its default)");
        return td_fail(err, TD_ERR_INPUT, "%s: %s starts at %.10g (%s), outside its bounds "
                       "[%.10g, %.10g]", bat, name, p->start, from, p->lower, p->upper);
    }
    f->n++;
    return TD_OK;
}

/* The keys of [calibrate] params and the extra ones; then no bounds or scale entry may name a
 * key that is not fitted. */
static td_status build_params(calfit *f, const calfit_case *cc, const struct cfg *origins,
                              const calfit_options *o, td_error *err)
{
    param_registry reg = {.n = 0};
    calfit_case_registry(&reg);
    char at[PARAM_STR_MAX + 64];
    where(origins, "params", at, sizeof at);
    char w[PARAM_STR_MAX];
    td_status st = TD_OK;
    if (!o->without_case_params)
        for (const char *s = cc->cal.params; !st && (s = next_word(s, w, sizeof w));)
            st = add_param(f, cc, origins, &reg, w, at, NULL, err);
    for (size_t i = 0; !st && i < o->nextra; i++)
        st = add_param(f, cc, origins, &reg, o->extra[i].key, "a calibration parameter",
                       &o->extra[i], err);
    if (st)
        return st;
    if (f->n == 0)
        return td_fail(err, TD_ERR_INPUT, "%s: names nothing to fit (params = KEY KEY ...: "
                       "see tdsim help calibrate)", at);
    /* an entry for a key that is not fitted: a typo, unless it names a registered key (a
     * [calibrate] of an included case, whose params this one replaced) */
    const param_text_map *maps[2] = {&cc->cal.bounds, &cc->cal.scale};
    const char *mapname[2] = {"bounds", "scale"};
    for (int k = 0; k < 2; k++)
        for (int e = 0; e < maps[k]->n; e++) {
            int fitted = 0;
            for (size_t j = 0; j < f->n; j++)
                fitted |= strcmp(f->name[j], maps[k]->name[e]) == 0;
            param_binding eb;
            int cyl;
            const int known = param_resolve(cc, reg.b, reg.n, maps[k]->name[e], &eb, &cyl, NULL,
                                            0) != NULL;
            if (!fitted && !known) {
                char key[PARAM_NAME_MAX + 8], bat[PARAM_STR_MAX + 64];
                snprintf(key, sizeof key, "%s.%s", mapname[k], maps[k]->name[e]);
                where(origins, key, bat, sizeof bat);
                return td_fail(err, TD_ERR_INPUT, "%s: %s is not a registered key (the fitted "
                               "params: %s)", bat, maps[k]->name[e], cc->cal.params);
            }
        }
    return TD_OK;
}

td_status calfit_select_measurements(const meas_case *in, const char *list, const char *at,
                                     meas_case *out, td_error *err)
{
    memcpy(out, in, sizeof *out);
    const int n = meas_count(in);
    while (*list == ' ' || *list == '\t')
        list++;
    if (strcmp(list, "all") == 0 || !*list)
        return TD_OK;
    int take[MEAS_MAX] = {0};
    double weight[MEAS_MAX];
    char w[PARAM_STR_MAX];
    for (const char *s = list; (s = next_word(s, w, sizeof w));) {
        char *colon = strchr(w, ':');
        double wt = 1;
        if (colon) {
            *colon = '\0';
            char *end;
            wt = strtod(colon + 1, &end);
            if (!colon[1] || *end || !isfinite(wt) || wt < 0)
                return td_fail(err, TD_ERR_INPUT, "%s: the weight of %s must be a number >= 0, "
                               "got '%.40s'", at, w, colon + 1);
        }
        int k = -1;
        for (int i = 0; i < n; i++)
            if (strcmp(in->meas[i].name, w) == 0)
                k = i;
        if (k < 0) {
            char names[1024] = "";
            size_t used = 0;
            for (int i = 0; i < n && used < sizeof names; i++)
                used += (size_t)snprintf(names + used, sizeof names - used, "%s%s", i ? ", " : "",
                                         in->meas[i].name);
            return td_fail(err, TD_ERR_INPUT, "%s: '%.64s' is not a measurement of the case "
                           "(its measurements: %s)", at, w, n ? names : "none");
        }
        if (take[k])
            return td_fail(err, TD_ERR_INPUT, "%s: %s is listed twice", at, w);
        take[k] = 1;
        weight[k] = wt;
    }
    int kept = 0;
    for (int i = 0; i < n; i++)
        if (take[i]) {
            out->meas[kept] = in->meas[i];
            out->meas[kept].weight *= weight[i];
            kept++;
        }
    for (int i = kept; i < MEAS_MAX; i++)
        memset(&out->meas[i], 0, sizeof out->meas[i]);
    for (int i = 0; i < kept; i++) { /* a fired trace's TDC from a motored one not listed */
        const meas_params *p = &out->meas[i];
        if (!p->tdc_from[0])
            continue;
        int there = 0;
        for (int k = 0; k < kept; k++)
            there |= strcmp(out->meas[k].name, p->tdc_from) == 0;
        if (!there)
            return td_fail(err, TD_ERR_INPUT, "%s: measurement.%s takes its TDC shift from "
                           "measurement.%s (tdc_from), which is not listed: list it too (%s:0 "
                           "keeps its values out of the objective)", at, p->name, p->tdc_from,
                           p->tdc_from);
    }
    return TD_OK;
}

/* The measurements fitted: all, or those `measurements` lists, with their weights multiplied. */
static td_status select_measurements(calfit *f, const calfit_case *cc, const struct cfg *origins,
                                     td_error *err)
{
    f->mc = malloc(sizeof *f->mc);
    if (!f->mc)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    char at[PARAM_STR_MAX + 64];
    where(origins, "measurements", at, sizeof at);
    return calfit_select_measurements(&cc->mc, cc->cal.measurements, at, f->mc, err);
}

/* ---------------------------------------------------------------- residuals */

static int key_cmp(const void *a, const void *b)
{
    const residual_key *x = a, *y = b;
    if (x->meas != y->meas)
        return x->meas < y->meas ? -1 : 1;
    if (x->channel != y->channel)
        return x->channel < y->channel ? -1 : 1;
    return x->item < y->item ? -1 : x->item > y->item;
}

/* The channel number of entry e's channel in its measurement (-1: new and no room). */
static int channel_id(calfit *f, int meas, const char *name, int add)
{
    for (int k = 0; k < f->nchannels[meas]; k++)
        if (strcmp(f->channels[meas][k], name) == 0)
            return k;
    if (!add || f->nchannels[meas] > MEAS_CHANNELS_MAX)
        return -1;
    snprintf(f->channels[meas][f->nchannels[meas]], PARAM_NAME_MAX, "%s", name);
    return f->nchannels[meas]++;
}

/* A residual takes part when it has a sigma and a weight. */
static int counts(const cmp_residual *r)
{
    return r->sigma > 0 && r->weight > 0;
}

/* Fix the residual order from the start comparison. */
static td_status order_residuals(calfit *f, const cmp_result *res, td_error *err)
{
    size_t n = 0;
    for (size_t i = 0; i < res->nres; i++)
        n += counts(&res->res[i]);
    if (n == 0)
        return td_fail(err, TD_ERR_INPUT, "no measured value of the calibrated measurements has a "
                       "sigma (and a weight above 0): give sigma.COLUMN (or sigma_rel.COLUMN, or "
                       "a COLUMN_sigma column) in their [measurement.NAME] sections");
    f->keys = malloc(n * sizeof *f->keys);
    if (!f->keys)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    size_t k = 0;
    for (size_t i = 0; i < res->nres; i++) {
        const cmp_residual *r = &res->res[i];
        if (!counts(r))
            continue;
        const int ch = channel_id(f, r->meas, res->ent[r->entry].channel, 1);
        if (ch < 0)
            return td_fail(err, TD_ERR_INPUT, "too many channels in measurement %d", r->meas + 1);
        f->keys[k++] = (residual_key){r->meas, ch, r->item};
    }
    qsort(f->keys, n, sizeof *f->keys, key_cmp);
    for (size_t i = 1; i < n; i++)
        if (key_cmp(&f->keys[i - 1], &f->keys[i]) == 0)
            return td_fail(err, TD_ERR_INPUT, "the comparison gave one measured value twice "
                           "(measurement %d)", f->keys[i].meas + 1);
    f->nres = n;
    return TD_OK;
}

/* The residual vector of a comparison in the fixed order. */
static td_status fill_residuals(calfit *f, const cmp_result *res, double *r, td_error *err)
{
    size_t n = 0;
    for (size_t i = 0; i < f->nres; i++)
        r[i] = NAN;
    for (size_t i = 0; i < res->nres; i++) {
        const cmp_residual *x = &res->res[i];
        if (!counts(x))
            continue;
        const int ch = channel_id(f, x->meas, res->ent[x->entry].channel, 0);
        const residual_key key = {x->meas, ch, x->item};
        const residual_key *at = ch < 0 ? NULL
                                        : bsearch(&key, f->keys, f->nres, sizeof key, key_cmp);
        if (!at)
            return td_fail(err, TD_ERR_PHYSICS, "the comparison compared a value it did not "
                           "compare at the start (%s, %s, item %zu)", res->m[x->meas].name,
                           res->ent[x->entry].channel, x->item);
        r[at - f->keys] = x->value * sqrt(x->weight);
        n++;
    }
    if (n != f->nres)
        return td_fail(err, TD_ERR_PHYSICS, "the comparison compared %zu values with a sigma, %zu "
                       "at the start", n, f->nres);
    return TD_OK;
}

/* The overrides of one evaluation at x: the calfit's text sets and the parameters by number. */
static void values_at(const calfit *f, const double *x, model_value *v)
{
    for (size_t j = 0; j < f->n; j++)
        v[j] = (model_value){f->name[j], x[j]};
}

/* The comparison at x with worker w's memo (NULL: none) on `jobs` threads. */
static td_status compare_at(calfit *f, cmp_memo *memo, int jobs, const double *x, cmp_result *res,
                            td_error *err)
{
    model_value v[CALIB_MAX_PARAMS];
    values_at(f, x, v);
    const cmp_options co = {.jobs = jobs,
                            .sets = (const char *const *)f->sets,
                            .nsets = f->nsets,
                            .values = v,
                            .nvalues = f->n,
                            .interrupt = f->interrupt,
                            .memo = memo};
    return cmp_evaluate(f->cm, &co, res, err);
}

/* calib_'s residual function. */
static td_status residual_fn(void *ctx, int worker, const double *x, double *r, td_error *err)
{
    calfit *f = ctx;
    if (worker < 0 || worker >= f->nworkers)
        return td_fail(err, TD_ERR_INPUT, "calfit: worker %d of %d", worker, f->nworkers);
    const int active = atomic_fetch_add(&f->active, 1) + 1;
    int jobs = f->jobs / (active > 0 ? active : 1);
    if (jobs < 1)
        jobs = 1;
    cmp_result res;
    td_status st = compare_at(f, f->w[worker].memo, jobs, x, &res, err);
    atomic_fetch_sub(&f->active, 1);
    if (st)
        return st;
    st = fill_residuals(f, &res, r, err);
    cmp_result_free(&res);
    return st;
}

/* calib_'s recheck (options.fresh): the best point, its values rounded as the files write them,
 * compared without a memo as tdsim compare runs it (every trace and transient from the first
 * guess, a points file's rows in a chain of warm starts on each thread), not from the best
 * point's own runs, whose states came down the optimiser's chain; the comparison is kept for
 * the caller (the files "after"). */
static td_status fresh_fn(void *ctx, int worker, const double *x, double *r, td_error *err)
{
    calfit *f = ctx;
    (void)worker;
    if (f->have_fresh)
        cmp_result_free(&f->fresh);
    f->have_fresh = 0;
    double xr[CALIB_MAX_PARAMS]; /* as calibrated.ini holds them */
    for (size_t j = 0; j < f->n; j++) {
        char t[64];
        snprintf(t, sizeof t, "%.*g", CALFIT_VALUE_DIGITS, x[j]);
        xr[j] = strtod(t, NULL);
    }
    model_value v[CALIB_MAX_PARAMS];
    values_at(f, xr, v);
    const cmp_options co = {.jobs = f->jobs,
                            .sets = (const char *const *)f->sets,
                            .nsets = f->nsets,
                            .values = v,
                            .nvalues = f->n,
                            .interrupt = f->interrupt};
    td_status st = cmp_evaluate(f->cm, &co, &f->fresh, err);
    if (st)
        return st;
    f->have_fresh = 1;
    return fill_residuals(f, &f->fresh, r, err);
}

/* The improvement callback: the reference memo keeps this point's runs, then the caller's. */
static td_status improved_fn(void *ctx, const calib_progress *p, td_error *err)
{
    calfit *f = ctx;
    cmp_memo_accept(f->w[0].memo);
    return f->fo.improved ? f->fo.improved(f->fo.callback_ctx, p, err) : TD_OK;
}

static td_status progress_fn(void *ctx, const calib_progress *p, td_error *err)
{
    calfit *f = ctx;
    return f->fo.progress ? f->fo.progress(f->fo.callback_ctx, p, err) : TD_OK;
}

/* ---------------------------------------------------------------- create, run */

/* calib_ options from [calibrate]. */
static td_status make_options(calfit *f, const calfit_case *cc, const struct cfg *origins,
                              td_error *err)
{
    const calfit_params *cp = &cc->cal;
    calib_options *o = &f->co;
    calib_options_default(o);
    char at[PARAM_STR_MAX + 64];
    snprintf(f->algorithm, sizeof f->algorithm, "%.63s", cp->algorithm);
    snprintf(f->global, sizeof f->global, "%.63s", cp->global);
    td_error e;
    if (calib_check_algorithm(cp->algorithm, 0, &e) != TD_OK) {
        where(origins, "algorithm", at, sizeof at);
        return td_fail(err, TD_ERR_INPUT, "%s: %s", at, e.msg);
    }
    const int has_global = strcasecmp(cp->global, "none") != 0 && cp->global[0];
    if (has_global && calib_check_algorithm(cp->global, 1, &e) != TD_OK) {
        where(origins, "global", at, sizeof at);
        return td_fail(err, TD_ERR_INPUT, "%s: %s", at, e.msg);
    }
    o->algorithm = f->algorithm;
    o->global = has_global ? f->global : NULL;
    o->global_maxeval = cp->global_maxeval;
    o->maxeval = cp->maxeval;
    o->xtol_rel = cp->xtol_rel;
    o->initial_step = cp->initial_step;
    o->starts = cp->starts;
    o->seed = (unsigned long)cp->seed;
    o->loss = cp->robust == 1 ? CALIB_LOSS_HUBER : CALIB_LOSS_NONE;
    o->huber_delta = cp->huber_delta;
    o->diff = cp->diff == 1 ? CALIB_DIFF_FORWARD : CALIB_DIFF_CENTRAL;
    o->diff_step = cp->diff_step;
    o->threads = f->nworkers;
    o->progress = progress_fn;
    o->improved = improved_fn;
    o->recheck = f->fo.fresh ? fresh_fn : NULL;
    o->callback_ctx = f;
    o->interrupt = f->fo.interrupt;
    return TD_OK;
}

/* The start values a comparison finds: a measurement's tdc_shift_deg = auto. */
static td_status found_starts(calfit *f, td_error *err)
{
    for (size_t j = 0; j < f->n; j++) {
        if (!isnan(f->p[j].start))
            continue;
        const char *key = f->name[j];
        const char *dot = strrchr(key, '.');
        const char *meas = key + 12;
        if (f->meas_side[j] && dot && strcmp(dot + 1, "tdc_shift_deg") == 0)
            for (int i = 0; i < f->start.nmeas; i++)
                if ((size_t)(dot - meas) == strlen(f->start.m[i].name) &&
                    strncmp(meas, f->start.m[i].name, (size_t)(dot - meas)) == 0)
                    for (size_t k = 0; k < f->start.nfeat; k++)
                        if (f->start.feat[k].meas == i &&
                            strcmp(f->start.feat[k].name, "tdc_shift_deg") == 0)
                            f->p[j].start = f->start.feat[k].measured;
        if (isnan(f->p[j].start))
            return td_fail(err, TD_ERR_INPUT, "%s is auto in the case and has no value to start "
                           "from: give it a number", key);
        if (f->p[j].start < f->p[j].lower || f->p[j].start > f->p[j].upper)
            return td_fail(err, TD_ERR_INPUT, "%s: the comparison finds %.6g, outside its bounds "
                           "[%g, %g]", key, f->p[j].start, f->p[j].lower, f->p[j].upper);
    }
    return TD_OK;
}

static td_status copy_sets(calfit *f, const calfit_options *o, td_error *err)
{
    if (o->nsets > CALFIT_MAX_SETS)
        return td_fail(err, TD_ERR_INPUT, "more than %d overrides", CALFIT_MAX_SETS);
    for (size_t i = 0; i < o->nsets; i++) {
        f->sets[i] = strdup(o->sets[i]);
        if (!f->sets[i])
            return td_fail(err, TD_ERR_NOMEM, "out of memory");
        f->nsets++;
    }
    return TD_OK;
}

/* Threads: the calibration's, and a memo per worker (0: the reference). */
static td_status make_workers(calfit *f, int shortcut, td_error *err)
{
    int jobs = f->fo.jobs > 0 ? f->fo.jobs : (int)sysconf(_SC_NPROCESSORS_ONLN);
    if (jobs < 1)
        jobs = 1;
    if (jobs > CALIB_MAX_THREADS)
        jobs = CALIB_MAX_THREADS;
    f->jobs = jobs;
    f->nworkers = jobs;
    for (int i = 0; i < f->nworkers; i++) {
        td_status st = cmp_memo_create(f->cm, i ? f->w[0].memo : NULL, shortcut, &f->w[i].memo,
                                       err);
        if (st)
            return st;
    }
    atomic_init(&f->active, 0);
    return TD_OK;
}

td_status calfit_create(const calfit_case *cc, const struct cfg *origins, const model *m,
                        const calfit_options *o, calfit **out, td_error *err)
{
    *out = NULL;
    const calfit_options none = {0};
    if (!o)
        o = &none;
    calfit *f = calloc(1, sizeof *f);
    if (!f)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    f->m = m;
    f->fo = *o;
    f->fo.sets = NULL;
    f->fo.nsets = 0;
    f->fo.extra = NULL;
    f->fo.nextra = 0;
    f->interrupt = o->interrupt;
    td_status st = copy_sets(f, o, err);
    if (!st)
        st = build_params(f, cc, origins, o, err);
    if (!st)
        st = select_measurements(f, cc, origins, err);
    if (!st && meas_count(f->mc) == 0)
        st = td_fail(err, TD_ERR_INPUT, "the case names no measurement to calibrate against: add "
                     "a [measurement.NAME] section (see tdsim params measurement)");
    if (!st)
        st = cmp_create(f->mc, origins, m, &f->cm, err);
    if (!st)
        st = make_workers(f, cc->cal.shortcut, err);
    if (!st)
        st = make_options(f, cc, origins, err);
    if (!st) { /* the start point (a measurement's auto shift: as the case has it) */
        model_value v[CALIB_MAX_PARAMS];
        size_t nv = 0;
        for (size_t j = 0; j < f->n; j++)
            if (!isnan(f->p[j].start))
                v[nv++] = (model_value){f->name[j], f->p[j].start};
        const cmp_options co = {.jobs = f->jobs, .sets = (const char *const *)f->sets,
                                .nsets = f->nsets, .values = v, .nvalues = nv,
                                .interrupt = f->interrupt, .memo = f->w[0].memo};
        st = cmp_evaluate(f->cm, &co, &f->start, err);
        if (st)
            td_error_prefix(err, "the start point: ");
        f->have_start = !st;
    }
    if (!st)
        st = found_starts(f, err);
    if (!st)
        st = order_residuals(f, &f->start, err);
    if (!st) /* every check calib_run would make, now */
        st = calib_create(f->p, f->n, f->nres, residual_fn, f, &f->co, &f->cal, err);
    if (st) {
        calfit_free(f);
        return st;
    }
    cmp_memo_accept(f->w[0].memo);
    *out = f;
    return TD_OK;
}

td_status calfit_check(const calfit_case *cc, const struct cfg *origins, td_error *err)
{
    if (!cc->cal.params[0])
        return TD_OK;
    calfit *f = calloc(1, sizeof *f);
    if (!f)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    const calfit_options none = {0};
    f->nworkers = 1;
    td_status st = build_params(f, cc, origins, &none, err);
    if (!st)
        st = select_measurements(f, cc, origins, err);
    if (!st)
        st = make_options(f, cc, origins, err);
    free(f->mc);
    free(f);
    return st;
}

void calfit_free(calfit *f)
{
    if (!f)
        return;
    calib_free(f->cal);
    for (int i = f->nworkers; i-- > 0;)
        cmp_memo_free(f->w[i].memo);
    if (f->have_start)
        cmp_result_free(&f->start);
    if (f->have_fresh)
        cmp_result_free(&f->fresh);
    cmp_free(f->cm);
    free(f->mc);
    free(f->keys);
    for (size_t i = 0; i < f->nsets; i++)
        free(f->sets[i]);
    free(f);
}

td_status calfit_run(calfit *f, const calib_history *resume, td_error *err)
{
    calib_free(f->cal);
    f->cal = NULL;
    f->co.resume = resume;
    td_status st = calib_create(f->p, f->n, f->nres, residual_fn, f, &f->co, &f->cal, err);
    f->co.resume = NULL;
    return st ? st : calib_run(f->cal, err);
}

td_status calfit_compare(calfit *f, const double *x, cmp_result *res, td_error *err)
{
    return compare_at(f, f->w[0].memo, f->jobs, x, res, err);
}

const cmp_result *calfit_fresh_comparison(const calfit *f)
{
    return f->have_fresh ? &f->fresh : NULL;
}
