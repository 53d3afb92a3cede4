/* calout_: the files of a calibration (see include/tdsim/calout.h).
 * Invariant: calibrated.ini and the result files appear only when complete (temporary file +
 * rename); history.csv is appended row by row and flushed, so that a crash leaves every row but
 * perhaps a torn last one, which reading drops. */
#define _XOPEN_SOURCE 700 /* realpath */
#include "tdsim/text.h"
#include "tdsim/calout.h"
#include "tdsim/csv.h"
#include "tdsim/plot.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CALOUT_PATH_MAX 4096
#define VALUE_DIGITS CALFIT_VALUE_DIGITS /* fitted values and history columns (see calfit.h) */

/* ---------------------------------------------------------------- small helpers */

typedef struct strbuf {
    char *s;
    size_t len, cap;
    int oom;
} strbuf;

static void sb_add(strbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void sb_add(strbuf *b, const char *fmt, ...)
{
    if (b->oom)
        return;
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        const int k = vsnprintf(b->s ? b->s + b->len : NULL, b->s ? b->cap - b->len : 0, fmt, ap);
        va_end(ap);
        if (k < 0) {
            b->oom = 1;
            return;
        }
        if (b->s && b->len + (size_t)k < b->cap) {
            b->len += (size_t)k;
            return;
        }
        const size_t cap = (b->cap + (size_t)k + 1) * 2;
        char *n = realloc(b->s, cap);
        if (!n) {
            b->oom = 1;
            return;
        }
        b->s = n;
        b->cap = cap;
    }
}

/* A text cell, quoted when it holds a comma, a quote or a line break (RFC 4180). */
static void put_text(csv_writer *w, const char *s)
{
    if (!strpbrk(s, ",\"\n\r")) {
        csv_put_str(w, s);
        return;
    }
    size_t n = 3;
    for (const char *p = s; *p; p++)
        n += *p == '"' ? 2 : 1;
    char *q = malloc(n);
    if (!q) {
        csv_put_str(w, "");
        return;
    }
    size_t k = 0;
    q[k++] = '"';
    for (const char *p = s; *p; p++) {
        if (*p == '"')
            q[k++] = '"';
        q[k++] = *p;
    }
    q[k++] = '"';
    q[k] = '\0';
    csv_put_str(w, q);
    free(q);
}

static void put_num(csv_writer *w, double v, int digits)
{
    csv_put_num(w, v, digits);
}

/* The path of `target` as seen from directory `from` (both made absolute): "../../cases/x.ini".
 * Falls back to the absolute path when they share nothing but the root. */
static td_status relative_path(const char *from, const char *target, char *out, size_t n,
                               td_error *err)
{
    char a[PATH_MAX], b[PATH_MAX];
    if (!realpath(from, a))
        return td_fail(err, TD_ERR_IO, "%s: %s", from, strerror(errno));
    if (!realpath(target, b))
        return td_fail(err, TD_ERR_IO, "%s: %s", target, strerror(errno));
    /* the common leading components */
    size_t i = 0, last = 0;
    while (a[i] && b[i] && a[i] == b[i]) {
        if (a[i] == '/')
            last = i;
        i++;
    }
    if (!a[i] && (b[i] == '/' || !b[i]))
        last = i;
    size_t used = 0;
    out[0] = '\0';
    for (const char *p = a + last; *p; p++) /* one ".." per component of a left */
        if (*p == '/' && p[1]) {
            const int k = snprintf(out + used, n - used, "../");
            if (k < 0 || (size_t)k >= n - used)
                return td_fail(err, TD_ERR_IO, "%s: path too long", target);
            used += (size_t)k;
        }
    const char *rest = b + last + (b[last] == '/');
    const int k = snprintf(out + used, n - used, "%s", rest);
    if (k < 0 || (size_t)k >= n - used)
        return td_fail(err, TD_ERR_IO, "%s: path too long", target);
    if (last == 0) /* nothing in common but "/" */
        snprintf(out, n, "%s", b);
    return TD_OK;
}

/* ---------------------------------------------------------------- calibrated.ini */

typedef struct assignment {
    char section[PARAM_SECTION_NAME_MAX + PARAM_NAME_MAX + 16];
    char key[PARAM_NAME_MAX * 2 + 8];
    char value[PARAM_STR_MAX];
} assignment;

/* Split "section.key=value" or "measurement.NAME.key=value" into a; 0 on success. */
static int split_assignment(const char *s, assignment *a)
{
    const char *eq = strchr(s, '=');
    const char *dot = strchr(s, '.');
    if (!eq || !dot || dot > eq)
        return -1;
    size_t sl = (size_t)(dot - s);
    if (strncmp(s, "measurement.", 12) == 0) { /* a family: the instance is part of it */
        const char *d2 = strchr(dot + 1, '.');
        if (!d2 || d2 > eq)
            return -1;
        sl = (size_t)(d2 - s);
        dot = d2;
    }
    size_t kl = (size_t)(eq - dot - 1);
    while (kl > 0 && (dot[kl] == ' ' || dot[kl] == '\t'))
        kl--;
    if (sl >= sizeof a->section || kl == 0 || kl >= sizeof a->key)
        return -1;
    memcpy(a->section, s, sl);
    a->section[sl] = '\0';
    memcpy(a->key, dot + 1, kl);
    a->key[kl] = '\0';
    const char *v = eq + 1;
    while (*v == ' ' || *v == '\t')
        v++;
    snprintf(a->value, sizeof a->value, "%s", v);
    return 0;
}

td_status calout_write_case(const char *path, const char *case_path, const char *const *sets,
                            size_t nsets, const calfit *f, const double *x, const char *comment,
                            td_error *err)
{
    char dir[CALOUT_PATH_MAX], inc[CALOUT_PATH_MAX];
    snprintf(dir, sizeof dir, "%s", path);
    char *slash = strrchr(dir, '/');
    if (slash)
        *slash = '\0';
    else
        snprintf(dir, sizeof dir, ".");
    td_status st = relative_path(dir, case_path, inc, sizeof inc, err);
    if (st)
        return st;
    const size_t n = calfit_count(f);
    const size_t total = nsets + n;
    assignment *a = calloc(total ? total : 1, sizeof *a);
    if (!a)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    size_t na = 0;
    for (size_t i = 0; i < nsets; i++)
        if (split_assignment(sets[i], &a[na]) == 0)
            na++;
    for (size_t j = 0; j < n; j++) {
        char s[PARAM_STR_MAX];
        snprintf(s, sizeof s, "%s=%.*g", calfit_param(f, j)->name, VALUE_DIGITS, x[j]);
        if (split_assignment(s, &a[na]) == 0)
            na++;
    }
    strbuf b = {0};
    sb_add(&b, "; calibrated by tdsim calibrate: the case, then the values it fitted\n");
    if (comment && *comment)
        sb_add(&b, "; %s\n", comment);
    sb_add(&b, "include = %s\n", inc);
    /* each section once, in the order of first appearance; a later value of a key wins */
    for (size_t i = 0; i < na; i++) {
        int first = 1;
        for (size_t k = 0; k < i; k++)
            first &= strcmp(a[k].section, a[i].section) != 0;
        if (!first)
            continue;
        sb_add(&b, "\n[%s]\n", a[i].section);
        for (size_t k = i; k < na; k++) {
            if (strcmp(a[k].section, a[i].section) != 0)
                continue;
            int last = 1;
            for (size_t l = k + 1; l < na; l++)
                last &= !(strcmp(a[l].section, a[k].section) == 0 &&
                          strcmp(a[l].key, a[k].key) == 0);
            if (last)
                sb_add(&b, "%s = %s\n", a[k].key, a[k].value);
        }
    }
    free(a);
    if (b.oom) {
        free(b.s);
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    }
    st = csv_write_text_atomic(path, b.s, err);
    free(b.s);
    return st;
}

/* ---------------------------------------------------------------- history.csv */

struct calout_history {
    FILE *fp;
    char path[CALOUT_PATH_MAX];
    size_t n;
};

static const char *const hist_head[] = {"evaluation", "wall_time_s", "objective",
                                        "best_objective", "stage"};
#define HIST_FIXED 5

td_status calout_history_open(const char *path, const calfit *f, int append,
                              calout_history **out, td_error *err)
{
    *out = NULL;
    calout_history *h = calloc(1, sizeof *h);
    if (!h)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    snprintf(h->path, sizeof h->path, "%s", path);
    h->n = calfit_count(f);
    h->fp = fopen(path, append ? "a" : "w");
    if (!h->fp) {
        free(h);
        return td_fail(err, TD_ERR_IO, "%s: %s", path, strerror(errno));
    }
    if (!append) {
        for (int i = 0; i < HIST_FIXED; i++)
            fprintf(h->fp, "%s%s", i ? "," : "", hist_head[i]);
        for (size_t j = 0; j < h->n; j++)
            fprintf(h->fp, ",%s", calfit_param(f, j)->name);
        fputc('\n', h->fp);
    }
    if (fflush(h->fp) != 0) {
        calout_history_close(h);
        return td_fail(err, TD_ERR_IO, "%s: %s", path, strerror(errno));
    }
    *out = h;
    return TD_OK;
}

td_status calout_history_row(calout_history *h, const calib_progress *p, double time_offset,
                             td_error *err)
{
    fprintf(h->fp, "%d,%.4f,", p->evaluation, p->elapsed_s + time_offset);
    if (p->bad)
        fprintf(h->fp, "nan,");
    else
        fprintf(h->fp, "%.*g,", VALUE_DIGITS, p->objective);
    fprintf(h->fp, "%.*g,%s", VALUE_DIGITS, p->best_objective, calib_stage_name(p->stage));
    for (size_t j = 0; j < h->n; j++)
        fprintf(h->fp, ",%.*g", VALUE_DIGITS, p->x[j]);
    fputc('\n', h->fp);
    if (fflush(h->fp) != 0 || ferror(h->fp))
        return td_fail(err, TD_ERR_IO, "%s: %s", h->path, strerror(errno));
    return TD_OK;
}

void calout_history_close(calout_history *h)
{
    if (!h)
        return;
    if (h->fp)
        fclose(h->fp);
    free(h);
}

void calout_resume_free(calout_resume *r)
{
    free(r->x);
    free(r->objective);
    memset(r, 0, sizeof *r);
}

/* Split a line (modified) at commas into at most max cells; returns the count. */
static size_t split_line(char *line, char **cells, size_t max)
{
    size_t n = 0;
    char *p = line;
    for (;;) {
        if (n < max)
            cells[n] = p;
        n++;
        char *c = strchr(p, ',');
        if (!c)
            break;
        *c = '\0';
        p = c + 1;
    }
    return n;
}

td_status calout_history_read(const char *path, const calfit *f, calout_resume *r,
                              td_error *err)
{
    memset(r, 0, sizeof *r);
    FILE *fp = fopen(path, "r");
    if (!fp)
        return td_fail(err, TD_ERR_INPUT, "%s: %s (--resume needs the history of an earlier "
                       "run in the output directory)", path, strerror(errno));
    const size_t n = calfit_count(f), ncols = HIST_FIXED + n;
    char *line = malloc(65536);
    char **cells = malloc((ncols + 1) * sizeof *cells);
    size_t cap = 0;
    td_status st = TD_OK;
    int lineno = 0;
    if (!line || !cells)
        st = td_fail(err, TD_ERR_NOMEM, "out of memory");
    while (!st && fgets(line, 65536, fp)) {
        lineno++;
        const size_t len = strlen(line);
        const int complete = len > 0 && line[len - 1] == '\n';
        if (complete)
            line[len - 1] = '\0';
        const size_t k = split_line(line, cells, ncols + 1);
        if (lineno == 1) { /* the header must be this problem's */
            int ok = k == ncols;
            for (size_t i = 0; ok && i < HIST_FIXED; i++)
                ok = strcmp(cells[i], hist_head[i]) == 0;
            for (size_t j = 0; ok && j < n; j++)
                ok = strcmp(cells[HIST_FIXED + j], calfit_param(f, j)->name) == 0;
            if (!ok)
                st = td_fail(err, TD_ERR_INPUT, "%s:1: its columns are not those of this "
                             "calibration (evaluation, wall_time_s, objective, best_objective, "
                             "stage, then the params in the order [calibrate] names them): "
                             "resume only the same calibration", path);
            continue;
        }
        if (!complete && feof(fp))
            break; /* a torn last line: the row was being written */
        if (k != ncols) {
            st = td_fail(err, TD_ERR_INPUT, "%s:%d: %zu cells, %zu expected", path, lineno, k,
                         ncols);
            break;
        }
        if (r->h.rows == cap) {
            cap = cap ? 2 * cap : 256;
            double *x = realloc(r->x, cap * (n ? n : 1) * sizeof *x);
            if (x)
                r->x = x;
            double *o = realloc(r->objective, cap * sizeof *o);
            if (o)
                r->objective = o;
            if (!x || !o) {
                st = td_fail(err, TD_ERR_NOMEM, "out of memory");
                break;
            }
        }
        double t, obj;
        int bad = csv_parse_double(cells[1], &t) != 0;
        if (strcmp(cells[2], "nan") == 0)
            obj = NAN;
        else
            bad |= csv_parse_double(cells[2], &obj) != 0;
        for (size_t j = 0; j < n && !bad; j++)
            bad |= csv_parse_double(cells[HIST_FIXED + j], &r->x[r->h.rows * n + j]) != 0;
        if (bad) {
            st = td_fail(err, TD_ERR_INPUT, "%s:%d: a cell is not a number", path, lineno);
            break;
        }
        r->objective[r->h.rows] = obj;
        r->last_time = t;
        r->h.rows++;
    }
    if (!st && lineno == 0)
        st = td_fail(err, TD_ERR_INPUT, "%s: empty", path);
    fclose(fp);
    free(line);
    free(cells);
    if (st) {
        calout_resume_free(r);
        return st;
    }
    r->h.x = r->x;
    r->h.objective = r->objective;
    return TD_OK;
}

/* ---------------------------------------------------------------- the results */

static const char *bound_name(int b)
{
    return b < 0 ? "lower" : b > 0 ? "upper" : "no";
}

static td_status write_parameters(const char *dir, const calfit *f, const calib_result *r,
                                  td_error *err)
{
    csv_writer w;
    td_status st = csv_writer_open_in(&w, dir, "parameters.csv", err);
    if (st)
        return st;
    static const char *const head[] = {"name",     "unit",      "initial",   "fitted",
                                       "lower",    "upper",     "at_bound",  "std_error",
                                       "ci95_low", "ci95_high", "scale",     "covers_range"};
    for (size_t i = 0; i < sizeof head / sizeof head[0]; i++)
        csv_put_str(&w, head[i]);
    csv_end_row(&w);
    for (size_t j = 0; j < calfit_count(f); j++) {
        const calib_param *p = calfit_param(f, j);
        const int s = r->have_stats;
        put_text(&w, p->name);
        put_text(&w, p->unit ? p->unit : "");
        put_num(&w, p->start, VALUE_DIGITS);
        put_num(&w, r->x[j], VALUE_DIGITS);
        put_num(&w, p->lower, VALUE_DIGITS);
        put_num(&w, p->upper, VALUE_DIGITS);
        csv_put_str(&w, s ? bound_name(r->at_bound[j]) : "");
        put_num(&w, s ? r->std_error[j] : NAN, 6);
        put_num(&w, s ? r->ci95_low[j] : NAN, VALUE_DIGITS);
        put_num(&w, s ? r->ci95_high[j] : NAN, VALUE_DIGITS);
        csv_put_str(&w, p->scale == CALIB_LOG ? "log" : "lin");
        csv_put_str(&w, s ? (r->covers_range[j] ? "yes" : "no") : "");
        csv_end_row(&w);
    }
    return csv_writer_commit(&w, err);
}

static td_status write_correlation(const char *dir, const calfit *f, const calib_result *r,
                                   td_error *err)
{
    csv_writer w;
    td_status st = csv_writer_open_in(&w, dir, "correlation.csv", err);
    if (st)
        return st;
    const size_t n = calfit_count(f);
    csv_put_str(&w, "name");
    for (size_t j = 0; j < n; j++)
        put_text(&w, calfit_param(f, j)->name);
    csv_end_row(&w);
    for (size_t i = 0; i < n; i++) {
        put_text(&w, calfit_param(f, i)->name);
        for (size_t j = 0; j < n; j++)
            put_num(&w, r->have_stats ? r->correlation[i * n + j] : NAN, 6);
        csv_end_row(&w);
    }
    return csv_writer_commit(&w, err);
}

static td_status write_identifiability(const char *dir, const calfit *f, const calib_result *r,
                                       td_error *err)
{
    csv_writer w;
    td_status st = csv_writer_open_in(&w, dir, "identifiability.csv", err);
    if (st)
        return st;
    const size_t n = calfit_count(f);
    static const char *const head[] = {"kind", "index", "value", "condition_index"};
    for (size_t i = 0; i < 4; i++)
        csv_put_str(&w, head[i]);
    for (size_t j = 0; j < n; j++)
        put_text(&w, calfit_param(f, j)->name);
    csv_put_str(&w, "text");
    csv_end_row(&w);
    if (!r->have_stats) {
        csv_put_str(&w, "none");
        for (size_t i = 0; i < 3 + n; i++)
            csv_put_str(&w, "");
        put_text(&w, r->stats_msg[0] ? r->stats_msg : "no statistics");
        csv_end_row(&w);
        return csv_writer_commit(&w, err);
    }
    const double lmax = n ? r->eigenvalues[0] : NAN;
    for (size_t k = 0; k < n; k++) {
        const double l = r->eigenvalues[k];
        csv_put_str(&w, "eigenvalue");
        put_num(&w, (double)(k + 1), 6);
        put_num(&w, l, 8);
        put_num(&w, l > 0 ? sqrt(lmax / l) : INFINITY, 6);
        for (size_t j = 0; j < n; j++)
            put_num(&w, r->eigenvectors[j * n + k], 6);
        csv_put_str(&w, "");
        csv_end_row(&w);
    }
    csv_put_str(&w, "condition_number");
    csv_put_str(&w, "");
    put_num(&w, r->condition_number, 6);
    csv_put_str(&w, "");
    for (size_t j = 0; j < n; j++)
        csv_put_str(&w, "");
    char text[256];
    snprintf(text, sizeof text, "largest / smallest eigenvalue of the column-scaled J^T W J "
             "(rank %d of %zu)", r->rank, n);
    put_text(&w, text);
    csv_end_row(&w);
    for (size_t g = 0; g < r->n_dependencies; g++) {
        const calib_dependency *d = &r->dependencies[g];
        csv_put_str(&w, d->identifiable ? "strong_correlation" : "not_identifiable");
        put_num(&w, (double)(g + 1), 6);
        put_num(&w, d->half_width, 6);
        put_num(&w, d->condition_index, 6);
        for (size_t j = 0; j < n; j++)
            put_num(&w, d->involved[j], 1);
        put_text(&w, d->text);
        csv_end_row(&w);
    }
    for (size_t j = 0; j < n; j++) {
        if (!r->covers_range[j])
            continue;
        csv_put_str(&w, "covers_range");
        put_num(&w, (double)(j + 1), 6);
        put_num(&w, r->std_error[j], 6);
        csv_put_str(&w, "");
        for (size_t k = 0; k < n; k++)
            put_num(&w, k == j, 1);
        char t[512];
        snprintf(t, sizeof t, "%s: its 95 %% interval [%.6g, %.6g] covers its whole range "
                 "[%.6g, %.6g]: the data do not determine it", calfit_param(f, j)->name,
                 r->ci95_low[j], r->ci95_high[j], calfit_param(f, j)->lower,
                 calfit_param(f, j)->upper);
        put_text(&w, t);
        csv_end_row(&w);
    }
    return csv_writer_commit(&w, err);
}

td_status calout_write_results(const char *dir, const calfit *f, td_error *err)
{
    const calib_result *r = calfit_result(f);
    if (!r)
        return td_fail(err, TD_ERR_INPUT, "calout_write_results: no result");
    td_status st = write_parameters(dir, f, r, err);
    if (!st)
        st = write_correlation(dir, f, r, err);
    if (!st)
        st = write_identifiability(dir, f, r, err);
    return st;
}

td_status calout_plot(const char *dir, td_error *err)
{
    static const char script[] =
        "# the objective over the evaluations of tdsim calibrate (from history.csv)\n"
        "set terminal pngcairo size 1200,700 font 'Sans,12' noenhanced\n"
        "set output 'objective.png'\n"
        "set datafile separator ','\n"
        "set datafile missing 'nan'\n"
        "set key top right\n"
        "set grid\n"
        "set logscale y\n"
        "set xlabel 'evaluation'\n"
        "set ylabel 'objective (chi^2, or Huber loss)'\n"
        "set title 'tdsim calibrate: objective over the evaluations'\n"
        "plot 'history.csv' using 1:3 skip 1 with points pt 7 ps 0.6 lc rgb '#7f7f7f' "
        "title 'evaluation', \\\n"
        "     '' using 1:4 skip 1 with lines lw 2 lc rgb '#1f77b4' title 'best so far'\n";
    static const char *const pngs[] = {"objective.png", NULL};
    return plot_script(dir, "objective.gp", script, pngs, err);
}
