/* plot_: gnuplot scripts for the per-cycle and sweep reports (see include/tdsim/plot.h).
 * Invariants: a plot never changes the data files; a missing or failing gnuplot is an error value;
 * every text that goes into the script is quoted with gp_quote (single-quoted gnuplot strings do
 * no backslash, backquote or macro substitution; a quote is doubled), so labels, titles and
 * directory names cannot break or extend the script; gnuplot is started without a shell. */
#include "tdsim/plot.h"
#include "tdsim/text.h"
#include "tdsim/csv.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#define PLOT_PATH_MAX 1400
#define PLOT_NCOLORS 10
#define PLOT_W 1600     /* the page (pixels) */
#define PLOT_H 1200
#define KEY_ROW_H 0.021 /* one key row (screen fraction) */

/* ---- text buffer ------------------------------------------------------------------------- */

/* Append text as a gnuplot single-quoted string: '' for a quote, control characters as blanks. */
static void sb_quote(text_buf *b, const char *text)
{
    text_reserve(b, 2 * strlen(text) + 2);
    if (b->oom)
        return;
    b->s[b->len++] = '\'';
    for (const unsigned char *p = (const unsigned char *)text; *p; p++) {
        if (*p == '\'')
            b->s[b->len++] = '\'';
        b->s[b->len++] = (*p < 0x20 || *p == 0x7f) ? ' ' : (char)*p;
    }
    b->s[b->len++] = '\'';
    b->s[b->len] = '\0';
}

/* Append text as a POSIX shell single-quoted word (for the comment that says how to rerun). */
static void sb_shell_quote(text_buf *b, const char *text)
{
    text_printf(b, "'");
    for (const unsigned char *p = (const unsigned char *)text; *p; p++) {
        if (*p == '\'')
            text_printf(b, "'\\''");
        else
            text_printf(b, "%c", (*p < 0x20 || *p == 0x7f) ? '?' : (char)*p);
    }
    text_printf(b, "'");
}

/* ---- files ----------------------------------------------------------------------------- */

static int is_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

static int is_file_in(const char *dir, const char *name)
{
    char path[PLOT_PATH_MAX];
    int k = snprintf(path, sizeof path, "%s/%s", dir, name);
    return k > 0 && (size_t)k < sizeof path && is_file(path);
}

static td_status read_text(const char *path, char **out, td_error *err)
{
    *out = NULL;
    FILE *f = fopen(path, "r");
    if (!f)
        return td_fail(err, TD_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
    text_buf b = {0};
    char chunk[4096];
    size_t got;
    while ((got = fread(chunk, 1, sizeof chunk, f)) > 0 && !b.oom)
        text_append(&b, chunk, got);
    const int bad = ferror(f);
    fclose(f);
    if (b.oom) {
        free(b.s);
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    }
    if (bad) {
        free(b.s);
        return td_fail(err, TD_ERR_IO, "%s: read error", path);
    }
    if (!b.s) {
        b.s = malloc(1);
        if (!b.s)
            return td_fail(err, TD_ERR_NOMEM, "out of memory");
        b.s[0] = '\0';
    }
    *out = b.s;
    return TD_OK;
}

/* ---- axis labels ----------------------------------------------------------------------- */

typedef struct known_col {
    const char *name, *label, *unit;
} known_col;

static const known_col known_cols[] = {
    {"cycle", "engine cycle", ""},
    {"t_s", "time", "s"},
    {"speed_rpm", "engine speed", "rpm"},
    {"speed_min_rpm", "engine speed, cycle minimum", "rpm"},
    {"speed_max_rpm", "engine speed, cycle maximum", "rpm"},
    {"accel_rad_s2", "crank acceleration", "rad/s^2"},
    {"rack_mm", "fuel pump rack", "mm"},
    {"rack_max_mm", "fuel pump rack, cycle maximum", "mm"},
    {"boost_bar", "boost pressure", "bar"},
    {"p_exh_bar", "exhaust manifold pressure", "bar"},
    {"T_im_K", "intake manifold temperature", "K"},
    {"T_em_K", "exhaust manifold temperature", "K"},
    {"tc_rpm", "turbocharger speed", "rpm"},
    {"load_pct", "load", "%"},
    {"load_torque_Nm", "load torque", "N m"},
    {"friction_torque_Nm", "friction torque", "N m"},
    {"brake_torque_Nm", "brake torque", "N m"},
    {"bmep_bar", "bmep", "bar"},
    {"bsfc_g_kWh", "bsfc", "g/kWh"},
    {"afr", "air-fuel ratio", "-"},
    {"power_kW", "brake power", "kW"},
    {"fuel_mg", "injected fuel per cycle", "mg"},
    {"pmax_bar", "peak cylinder pressure", "bar"},
    {"pmax_angle_deg", "angle of peak pressure", "deg"},
    {"imep_bar", "imep", "bar"},
    {"T_exh_K", "exhaust gas temperature", "K"},
    {"trapped_air_mg", "trapped air", "mg"},
    {"burned_mg", "burned fuel", "mg"},
    {"Tw_K", "wall temperature", "K"},
    {"soi_deg", "start of injection", "deg"},
    {"ignition_delay_ms", "ignition delay", "ms"},
    {"ca50_deg", "CA50", "deg"},
    {"burn_10_90_deg", "10-90 % burn duration", "deg"},
    {"burned_at_evo_pct", "fuel burned at exhaust valve opening", "%"},
    {"inertia_kgm2", "inertia", "kg m^2"},
};

typedef struct unit_suffix {
    const char *suffix, *unit;
} unit_suffix;

/* Longest first where one suffix ends another. */
static const unit_suffix unit_suffixes[] = {
    {"_g_kWh", "g/kWh"}, {"_rad_s2", "rad/s^2"}, {"_rad_s", "rad/s"}, {"_kgm2", "kg m^2"},
    {"_Nm", "N m"},      {"_kW", "kW"},          {"_rpm", "rpm"},     {"_bar", "bar"},
    {"_mm", "mm"},       {"_mg", "mg"},          {"_ms", "ms"},       {"_deg", "deg"},
    {"_pct", "%"},       {"_kg", "kg"},          {"_Pa", "Pa"},       {"_m3", "m^3"},
    {"_m2", "m^2"},      {"_K", "K"},            {"_W", "W"},         {"_J", "J"},
    {"_m", "m"},         {"_s", "s"},
};

char *plot_axis_label(const char *column, char *out, size_t n)
{
    if (!out || n == 0)
        return out;
    char base[256];
    snprintf(base, sizeof base, "%s", column ? column : "");
    /* a per-cylinder column ends in _cylK */
    int cyl = 0;
    char *c = strstr(base, "_cyl");
    while (c) {
        char *next = strstr(c + 1, "_cyl");
        if (!next)
            break;
        c = next;
    }
    if (c && c[4]) {
        const char *d = c + 4;
        while (*d >= '0' && *d <= '9')
            d++;
        if (*d == '\0') {
            cyl = atoi(c + 4);
            *c = '\0';
        }
    }
    const char *label = NULL, *unit = NULL;
    for (size_t i = 0; i < sizeof known_cols / sizeof *known_cols; i++)
        if (strcmp(base, known_cols[i].name) == 0) {
            label = known_cols[i].label;
            unit = known_cols[i].unit;
            break;
        }
    char name[256];
    if (!label) {
        const size_t bl = strlen(base);
        for (size_t i = 0; i < sizeof unit_suffixes / sizeof *unit_suffixes; i++) {
            const size_t sl = strlen(unit_suffixes[i].suffix);
            if (bl > sl && strcmp(base + bl - sl, unit_suffixes[i].suffix) == 0) {
                unit = unit_suffixes[i].unit;
                base[bl - sl] = '\0';
                break;
            }
        }
        snprintf(name, sizeof name, "%s", base);
        for (char *p = name; *p; p++)
            if (*p == '_')
                *p = ' ';
        label = name;
    }
    char cylpart[32] = "";
    if (cyl > 0)
        snprintf(cylpart, sizeof cylpart, ", cylinder %d", cyl);
    if (unit && unit[0])
        snprintf(out, n, "%s%s (%s)", label, cylpart, unit);
    else
        snprintf(out, n, "%s%s", label, cylpart);
    return out;
}

/* The axis label of a parameter key section.key: the key's readable name, then the key. */
static void key_axis_label(const char *key, char *out, size_t n)
{
    const char *dot = strrchr(key, '.');
    char lab[300];
    plot_axis_label(dot ? dot + 1 : key, lab, sizeof lab);
    if (strcmp(lab, key) == 0)
        snprintf(out, n, "%s", key);
    else
        snprintf(out, n, "%s   [%s]", lab, key);
}

/* ---- running gnuplot ------------------------------------------------------------------- */

/* The absolute path of gnuplot found on PATH, or 0. */
static int find_gnuplot(char *out, size_t n)
{
    const char *path = getenv("PATH");
    if (!path)
        path = "/usr/local/bin:/usr/bin:/bin";
    for (const char *p = path;;) {
        const char *e = strchr(p, ':');
        const size_t len = e ? (size_t)(e - p) : strlen(p);
        char cand[PLOT_PATH_MAX];
        int k;
        if (len == 0)
            k = snprintf(cand, sizeof cand, "./gnuplot");
        else
            k = snprintf(cand, sizeof cand, "%.*s/gnuplot", (int)len, p);
        if (k > 0 && (size_t)k < sizeof cand && is_file(cand) && access(cand, X_OK) == 0) {
            if (cand[0] == '/') {
                snprintf(out, n, "%s", cand);
                return 1;
            }
            char cwd[PLOT_PATH_MAX];
            if (getcwd(cwd, sizeof cwd)) {
                k = snprintf(out, n, "%s/%s", cwd, cand);
                if (k > 0 && (size_t)k < n)
                    return 1;
            }
        }
        if (!e)
            return 0;
        p = e + 1;
    }
}

/* The last non-blank line of DIR/plot.log (gnuplot's error), at most n - 1 characters. */
static void last_log_line(const char *dir, char *out, size_t n)
{
    out[0] = '\0';
    char path[PLOT_PATH_MAX], *text = NULL;
    if (text_join_path(path, sizeof path, dir, "plot.log", NULL) || read_text(path, &text, NULL))
        return;
    char *line = NULL;
    for (char *p = text; p;) {
        char *nl = strchr(p, '\n');
        if (nl)
            *nl = '\0';
        char *t = csv_trim(p);
        if (*t && strspn(t, " ^") != strlen(t)) /* skip gnuplot's caret lines */
            line = t;
        p = nl ? nl + 1 : NULL;
    }
    if (line)
        snprintf(out, n, "%s", line);
    free(text);
}

/* Write DIR/script, then run gnuplot on it in DIR (output to DIR/plot.log) and check that it
 * drew every PNG in pngs (NULL-terminated; stale ones are removed first). */
static td_status run_script(const char *dir, const char *script, const text_buf *text,
                            const char *const *pngs, td_error *err)
{
    if (text->oom)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    char path[PLOT_PATH_MAX];
    td_status st = text_join_path(path, sizeof path, dir, script, err);
    if (!st)
        st = csv_write_text_atomic(path, text->s, err);
    if (st)
        return st;
    char gp[PLOT_PATH_MAX];
    if (!find_gnuplot(gp, sizeof gp))
        return td_fail(err, TD_ERR_IO,
                       "gnuplot is not installed (Debian package gnuplot-nox); the script is in "
                       "%s, draw it with: cd %s && gnuplot %s",
                       path, dir, script);
    for (const char *const *p = pngs; *p; p++) {
        char png[PLOT_PATH_MAX];
        if (!text_join_path(png, sizeof png, dir, *p, NULL))
            (void)unlink(png);
    }
    pid_t pid = fork();
    if (pid < 0)
        return td_fail(err, TD_ERR_IO, "%s: cannot start gnuplot: %s", path, strerror(errno));
    if (pid == 0) { /* the child: only async-signal-safe calls until exec */
        if (chdir(dir) != 0)
            _exit(125);
        int log = open("plot.log", O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (log < 0)
            _exit(126);
        int nul = open("/dev/null", O_RDONLY);
        if (nul >= 0)
            dup2(nul, 0);
        dup2(log, 1);
        dup2(log, 2);
        execl(gp, "gnuplot", script, (char *)NULL);
        _exit(127);
    }
    int status = 0;
    while (waitpid(pid, &status, 0) < 0) {
        if (errno != EINTR)
            return td_fail(err, TD_ERR_IO, "%s: waiting for gnuplot: %s", path, strerror(errno));
    }
    if (WIFSIGNALED(status))
        return td_fail(err, TD_ERR_IO, "%s: gnuplot was killed by signal %d", path,
                       WTERMSIG(status));
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    if (code == 125)
        return td_fail(err, TD_ERR_IO, "%s: cannot enter the directory to run gnuplot", dir);
    if (code == 126)
        return td_fail(err, TD_ERR_IO, "%s/plot.log: cannot create gnuplot's log", dir);
    if (code == 127)
        return td_fail(err, TD_ERR_IO, "%s: cannot execute gnuplot", gp);
    if (code != 0) {
        char line[400];
        last_log_line(dir, line, sizeof line);
        return td_fail(err, TD_ERR_IO, "%s: gnuplot failed (exit status %d)%s%s (see %s/plot.log)",
                       path, code, line[0] ? ": " : "", line, dir);
    }
    for (const char *const *p = pngs; *p; p++) {
        char png[PLOT_PATH_MAX];
        struct stat sst;
        const td_status js = text_join_path(png, sizeof png, dir, *p, err);
        if (js)
            return js;
        if (stat(png, &sst) != 0 || sst.st_size == 0)
            return td_fail(err, TD_ERR_IO, "%s: gnuplot drew nothing (see %s/plot.log)", png, dir);
    }
    return TD_OK;
}

td_status plot_script(const char *dir, const char *script, const char *text,
                      const char *const *pngs, td_error *err)
{
    text_buf b = {0};
    text_printf(&b, "%s", text);
    td_status st = run_script(dir, script, &b, pngs, err);
    free(b.s);
    return st;
}

char *plot_quote(const char *text, char *out, size_t n)
{
    if (n < 3) {
        if (n)
            out[0] = '\0';
        return out;
    }
    size_t k = 0;
    out[k++] = '\'';
    for (const unsigned char *p = (const unsigned char *)text; *p && k + 3 < n; p++) {
        if (*p == '\'') {
            if (k + 4 >= n)
                break;
            out[k++] = '\'';
        }
        out[k++] = (*p < 0x20 || *p == 0x7f) ? ' ' : (char)*p;
    }
    out[k++] = '\'';
    out[k] = '\0';
    return out;
}

/* ---- common script parts --------------------------------------------------------------- */

/* Terminal, data format, grid and the colours of the series. */
static void gp_preamble_settings(text_buf *b)
{
    text_printf(b, "set terminal pngcairo size %d,%d font 'Sans,13' noenhanced\n", PLOT_W, PLOT_H);
    text_printf(b, "set datafile separator ','\n"
                 "set datafile missing 'nan'\n"
                 "set grid lc rgb '#c4c4c4' lw 1 dt 1\n"
                 "set border lw 1.2\n"
                 "set mxtics\n");
    /* ten distinct colours; later series repeat them with another dash pattern */
    static const char *const colors[PLOT_NCOLORS] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e",
                                                     "#9467bd", "#8c564b", "#e377c2", "#17becf",
                                                     "#7f7f7f", "#bcbd22"};
    for (int i = 0; i < PLOT_NCOLORS; i++)
        text_printf(b, "set linetype %d lc rgb '%s' lw 2 pt 7 ps 0.6\n", i + 1, colors[i]);
    text_printf(b, "set linetype cycle %d\n", PLOT_NCOLORS);
}

static void gp_preamble(text_buf *b, const char *what, const char *dir, const char *script)
{
    text_printf(b, "# tdsim: %s, written by tdsim plot.\n", what);
    text_printf(b, "# Data paths are relative to the directory of this script; rerun with\n");
    text_printf(b, "#   cd ");
    sb_shell_quote(b, dir);
    text_printf(b, " && gnuplot %s\n", script);
    gp_preamble_settings(b);
}

/* The style of series i of many: colour i mod 10, dash pattern i / 10. */
static void gp_style(text_buf *b, int i)
{
    text_printf(b, " lt %d dt %d", i % PLOT_NCOLORS + 1, i / PLOT_NCOLORS % 5 + 1);
}

static void gp_ylabel(text_buf *b, const char *axis, const char *label)
{
    text_printf(b, "set %slabel ", axis);
    sb_quote(b, label);
    text_printf(b, " noenhanced\n");
}

/* The page: PLOT_W x PLOT_H pixels.  Panels are placed by hand (margins at screen positions)
 * rather than by `multiplot layout`, so that the keys get the room they need: gnuplot wraps a
 * horizontal key into balanced rows of columns about (label + 3) * 9.5 + 60 pixels wide. */

static int key_rows(int n, size_t maxlen, double width_px)
{
    if (n <= 0)
        return 0;
    const double colw = ((double)maxlen + 3.0) * 9.5 + 60.0;
    int fit = (int)(width_px / colw);
    if (fit < 1)
        fit = 1;
    return (n + fit - 1) / fit;
}

typedef struct layout {
    int rows, cols;
    double left, right, bottom, top; /* the panel area (screen fractions) */
    double xgap;                     /* between columns (the right panel's tics and label) */
    double xlab;                     /* below every panel: its tics and x label */
    double keyh[3];                  /* above each row: its panels' keys */
} layout;

static double grid_w(const layout *g)
{
    return (g->right - g->left - (g->cols - 1) * g->xgap) / g->cols;
}

/* The key space above a row whose panels' largest key has n entries of at most maxlen chars. */
static double row_key_space(const layout *g, int n, size_t maxlen)
{
    const int rows = key_rows(n, maxlen, grid_w(g) * PLOT_W);
    return rows ? rows * KEY_ROW_H + 0.012 : 0.012;
}

/* Place the next plot in panel (row, col). */
static void gp_place(text_buf *b, const layout *g, int row, int col)
{
    double sumk = 0;
    for (int r = 0; r < g->rows; r++)
        sumk += g->keyh[r];
    const double h = (g->top - g->bottom - g->rows * g->xlab - sumk) / g->rows;
    const double w = grid_w(g);
    double t = g->top;
    for (int r = 0; r < row; r++)
        t -= g->keyh[r] + h + g->xlab;
    t -= g->keyh[row];
    const double l = g->left + col * (w + g->xgap);
    text_printf(b, "set lmargin at screen %.4f\nset rmargin at screen %.4f\n", l, l + w);
    text_printf(b, "set tmargin at screen %.4f\nset bmargin at screen %.4f\n", t, t - h);
}

/* A key just above the plot frame of one panel. */
static void gp_panel_key(text_buf *b)
{
    text_printf(b, "set key at graph 0.5, graph 1.012 center bottom horizontal Left reverse "
                 "samplen 3 spacing 1.05 width 0 noenhanced\n");
}

/* The top of the panels under the figure title and a figure key of n entries (at most maxlen
 * characters) across the page. */
static double figure_key_top(int n, size_t maxlen)
{
    return 0.945 - KEY_ROW_H * key_rows(n, maxlen, 0.96 * PLOT_W) - 0.02;
}

/* Start the figure key: an empty plot across the top of the page whose key lists the series;
 * the caller appends the entries (e.g. "-1 w l lt 1 t 'x'"; -1 is outside the y range) and a
 * newline.  Drawn last, since it unsets the border, tics and labels. */
static void gp_figure_key_begin(text_buf *b)
{
    text_printf(b, "\n# the figure key (an empty plot across the top of the page)\n"
                 "unset border\nunset tics\nunset xlabel\nunset ylabel\nunset y2label\n"
                 "unset grid\nunset label\nunset title\nunset logscale\n"
                 "set xrange [0:1]\nset yrange [0:1]\n"
                 "set lmargin at screen 0.02\nset rmargin at screen 0.98\n"
                 "set tmargin at screen 0.96\nset bmargin at screen 0.93\n"
                 "set key at screen 0.5, screen 0.945 center top horizontal Left reverse "
                 "samplen 3.5 spacing 1.1 width 0 noenhanced\n"
                 "plot ");
}

static void gp_multiplot(text_buf *b, const char *title)
{
    text_printf(b, "set multiplot title ");
    sb_quote(b, title);
    text_printf(b, " font ',17' noenhanced\n");
}

/* A note in red at the bottom of the page (only in the next plot). */
static void gp_note(text_buf *b, const char *prefix, const text_buf *note)
{
    if (!note->len)
        return;
    char text[1400];
    snprintf(text, sizeof text, "%s%.1300s%s", prefix, note->s, note->len > 1300 ? " ..." : "");
    text_printf(b, "set label 1 ");
    sb_quote(b, text);
    text_printf(b, " at screen 0.5, screen 0.015 center textcolor rgb '#b00000' noenhanced\n");
}

/* ---- a single run ---------------------------------------------------------------------- */

static int count_cylinders(const csv_table *t)
{
    int n = 0;
    char name[64];
    for (;;) {
        snprintf(name, sizeof name, "fuel_mg_cyl%d", n + 1);
        if (csv_col(t, name) < 0)
            return n;
        n++;
    }
}

static td_status require_cols(const csv_table *t, const char *const *cols, int ncyl,
                              td_error *err)
{
    for (const char *const *c = cols; *c; c++) {
        if (ncyl == 0) {
            if (csv_col(t, *c) < 0)
                return td_fail(err, TD_ERR_INPUT, "%s: missing column %s", t->path, *c);
            continue;
        }
        for (int k = 1; k <= ncyl; k++) {
            char name[128];
            snprintf(name, sizeof name, "%s_cyl%d", *c, k);
            if (csv_col(t, name) < 0)
                return td_fail(err, TD_ERR_INPUT, "%s: missing column %s", t->path, name);
        }
    }
    return TD_OK;
}

/* The range of the finite values of some columns. */
typedef struct span {
    double lo, hi;
    int any;
} span;

static void span_add(span *sp, const csv_table *t, const char *name)
{
    const int col = csv_col(t, name);
    for (size_t r = 0; col >= 0 && r < t->nrows; r++) {
        double v;
        if (csv_parse_double(csv_cell(t, r, col), &v))
            continue;
        sp->lo = sp->any && sp->lo < v ? sp->lo : v;
        sp->hi = sp->any && sp->hi > v ? sp->hi : v;
        sp->any = 1;
    }
}

/* The columns cols (NULL-terminated), each COL_cylK for K = 1..ncyl if ncyl > 0. */
static span span_of(const csv_table *t, const char *const *cols, int ncyl)
{
    span sp = {0, 0, 0};
    for (const char *const *c = cols; *c; c++)
        for (int k = ncyl > 0 ? 1 : 0; k <= ncyl; k++) {
            char name[128];
            if (ncyl > 0)
                snprintf(name, sizeof name, "%s_cyl%d", *c, k);
            else
                snprintf(name, sizeof name, "%s", *c);
            span_add(&sp, t, name);
        }
    return sp;
}

/* The y range of the next panel: autoscaled, unless its values are (nearly) all equal -- a
 * single cycle, a held speed, a motored engine's fuel -- which gnuplot would draw within +-1 %
 * with tics in the fourth decimal (then +-5 % around the value), or there are none (all nan: a
 * motored engine's ignition delay), which gnuplot refuses to plot (then an empty panel that
 * says so).  Label 2 is the panel's "no data" note. */
static void gp_yrange(text_buf *b, span sp)
{
    const double mid = 0.5 * (sp.lo + sp.hi), mag = fmax(fabs(sp.lo), fabs(sp.hi));
    if (!sp.any) {
        text_printf(b, "set yrange [-1:1]\nset label 2 'no data (every value is nan)' at graph 0.5, "
                     "graph 0.5 center textcolor rgb '#808080'\n");
        return;
    }
    text_printf(b, "unset label 2\n");
    if (sp.hi - sp.lo > 1e-3 * mag) {
        text_printf(b, "set yrange [*:*]\n");
        return;
    }
    const double d = mag > 0 ? fmax(0.05 * mag, sp.hi - sp.lo) : 1.0;
    text_printf(b, "set yrange [%.6g:%.6g]\n", mid - d, mid + d);
}

static void gp_flat_yrange(text_buf *b, const csv_table *t, const char *const *cols, int ncyl)
{
    gp_yrange(b, span_of(t, cols, ncyl));
}

/* An x axis of engine cycles with the curves kept off the top and bottom of the frame. */
static void gp_cycle_settings(text_buf *b)
{
    text_printf(b, "set autoscale xfix\nset offsets 0, 0, graph 0.04, graph 0.04\n"
                 "set xlabel 'engine cycle'\n");
}

/* The cycle axis: the range of the cycles (so that a panel without data can still be drawn),
 * around a single cycle, and integer tics on a short one. */
static void gp_cycle_axis(text_buf *b, span x)
{
    if (!x.any)
        return;
    if (x.hi - x.lo < 0.5)
        text_printf(b, "set xrange [%.6g:%.6g]\n", x.lo - 1, x.hi + 1);
    else
        text_printf(b, "set xrange [%.6g:%.6g]\n", x.lo, x.hi);
    if (x.hi - x.lo <= 12)
        text_printf(b, "set xtics 1\nunset mxtics\n");
}

/* One panel of per-cylinder lines of column COL_cylK (titled or not). */
static void gp_cyl_panel(text_buf *b, const char *col, int ncyl, const char *sty, int titled)
{
    text_printf(b, "plot ");
    for (int k = 1; k <= ncyl; k++) {
        text_printf(b, "%s'cycles.csv' u 'cycle':'%s_cyl%d' w %s", k > 1 ? ", \\\n     " : "", col,
                  k, sty);
        gp_style(b, k - 1);
        if (titled)
            text_printf(b, " t 'cyl %d' noenhanced", k);
        else
            text_printf(b, " notitle");
    }
    text_printf(b, "\n");
}

static td_status plot_run(const char *dir, td_error *err)
{
    char path[PLOT_PATH_MAX];
    td_status st = text_join_path(path, sizeof path, dir, "cycles.csv", err);
    csv_table t;
    memset(&t, 0, sizeof t);
    if (!st)
        st = csv_read(path, &t, err);
    if (st)
        return st;
    static const char *const eng[] = {"cycle",    "speed_rpm", "speed_min_rpm", "speed_max_rpm",
                                      "rack_mm",  "rack_max_mm", "boost_bar",   "p_exh_bar",
                                      "tc_rpm",   NULL};
    static const char *const cyl[] = {"fuel_mg",  "pmax_bar",          "imep_bar",
                                      "T_exh_K",  "bsfc_g_kWh",        "ignition_delay_ms",
                                      NULL};
    const int n = count_cylinders(&t);
    const size_t nrows = t.nrows;
    st = require_cols(&t, eng, 0, err);
    if (!st && n == 0)
        st = td_fail(err, TD_ERR_INPUT, "%s: no per-cylinder columns (fuel_mg_cyl1, ...)", path);
    if (!st)
        st = require_cols(&t, cyl, n, err);
    if (!st && nrows == 0)
        st = td_fail(err, TD_ERR_INPUT, "%s: no engine cycles to plot", path);
    if (st) {
        csv_free(&t);
        return st;
    }

    char title[PLOT_PATH_MAX];
    snprintf(title, sizeof title, "%s", dir);
    for (size_t l = strlen(title); l > 1 && title[l - 1] == '/'; l--)
        title[l - 1] = '\0';
    /* one cycle: big points; more: lines with small points */
    const char *sty = nrows > 1 ? "lp" : "p ps 1.8";
    text_buf b = {0};
    gp_preamble(&b, "per-cycle results of a run", dir, "plot.gp");
    gp_cycle_settings(&b);
    gp_cycle_axis(&b, span_of(&t, (const char *const[]){"cycle", NULL}, 0));

    text_printf(&b, "\n# ---- run.png: the engine and turbocharger\nset output 'run.png'\n");
    char t1[PLOT_PATH_MAX + 64];
    snprintf(t1, sizeof t1, "%s: per-cycle results", title);
    layout g = {.rows = 3, .cols = 2, .left = 0.085, .right = 0.975, .bottom = 0.0, .top = 0.955,
              .xgap = 0.095, .xlab = 0.068};
    g.keyh[0] = row_key_space(&g, 2, 24);
    g.keyh[1] = row_key_space(&g, 2, 14);
    g.keyh[2] = row_key_space(&g, n, 6);
    gp_multiplot(&b, t1);
    gp_panel_key(&b);
    gp_place(&b, &g, 0, 0);
    gp_ylabel(&b, "y", "engine speed (rpm)");
    gp_flat_yrange(&b, &t, (const char *const[]){"speed_min_rpm", "speed_max_rpm", NULL}, 0);
    text_printf(&b, "plot 'cycles.csv' u 'cycle':'speed_min_rpm':'speed_max_rpm' w filledcurves "
                  "fs transparent solid 0.2 noborder lt 1 t 'min-max within the cycle', \\\n"
                  "     '' u 'cycle':'speed_rpm' w %s lt 1 t 'cycle mean'\n",
              sty);
    gp_place(&b, &g, 0, 1);
    gp_ylabel(&b, "y", "fuel pump rack (mm)");
    gp_flat_yrange(&b, &t, (const char *const[]){"rack_mm", "rack_max_mm", NULL}, 0);
    text_printf(&b, "plot 'cycles.csv' u 'cycle':'rack_max_mm' w l lt 2 dt 2 lw 1.5 t 'cycle "
                  "maximum', \\\n     '' u 'cycle':'rack_mm' w %s lt 1 t 'cycle mean'\n",
              sty);
    gp_place(&b, &g, 1, 0);
    gp_ylabel(&b, "y", "manifold pressure, absolute (bar)");
    gp_flat_yrange(&b, &t, (const char *const[]){"boost_bar", "p_exh_bar", NULL}, 0);
    text_printf(&b, "plot 'cycles.csv' u 'cycle':'boost_bar' w %s lt 1 t 'intake (boost)', \\\n"
                  "     '' u 'cycle':'p_exh_bar' w %s lt 2 t 'exhaust'\n",
              sty, sty);
    gp_place(&b, &g, 1, 1);
    gp_ylabel(&b, "y", "turbocharger speed (rpm)");
    gp_flat_yrange(&b, &t, (const char *const[]){"tc_rpm", NULL}, 0);
    text_printf(&b, "plot 'cycles.csv' u 'cycle':'tc_rpm' w %s lt 1 notitle\n", sty);
    gp_place(&b, &g, 2, 0);
    gp_ylabel(&b, "y", "injected fuel per cylinder and cycle (mg)");
    gp_flat_yrange(&b, &t, (const char *const[]){"fuel_mg", NULL}, n);
    gp_cyl_panel(&b, "fuel_mg", n, sty, 1);
    gp_place(&b, &g, 2, 1);
    gp_ylabel(&b, "y", "peak main-chamber pressure (bar)");
    gp_flat_yrange(&b, &t, (const char *const[]){"pmax_bar", NULL}, n);
    gp_cyl_panel(&b, "pmax_bar", n, sty, 1);
    text_printf(&b, "unset multiplot\n");

    text_printf(&b, "\n# ---- run_cylinders.png: cylinder by cylinder\nreset\n");
    gp_preamble_settings(&b);
    gp_cycle_settings(&b);
    text_printf(&b, "unset key\nset output 'run_cylinders.png'\n");
    gp_cycle_axis(&b, span_of(&t, (const char *const[]){"cycle", NULL}, 0));
    char t2[PLOT_PATH_MAX + 64];
    snprintf(t2, sizeof t2, "%s: per-cylinder results", title);
    layout g2 = {.rows = 2, .cols = 2, .left = 0.085, .right = 0.975, .bottom = 0.0,
               .top = figure_key_top(n, 6), .xgap = 0.095, .xlab = 0.068,
               .keyh = {0.012, 0.03}};
    gp_multiplot(&b, t2);
    static const char *const cyl_cols[4] = {"imep_bar", "T_exh_K", "bsfc_g_kWh",
                                            "ignition_delay_ms"};
    static const char *const cyl_labels[4] = {"imep (bar)", "exhaust gas temperature (K)",
                                              "bsfc of the cylinder (g/kWh)",
                                              "ignition delay (ms)"};
    for (int p = 0; p < 4; p++) {
        gp_place(&b, &g2, p / 2, p % 2);
        gp_ylabel(&b, "y", cyl_labels[p]);
        gp_flat_yrange(&b, &t, (const char *const[]){cyl_cols[p], NULL}, n);
        gp_cyl_panel(&b, cyl_cols[p], n, sty, 0);
    }
    gp_figure_key_begin(&b);
    for (int k = 1; k <= n; k++) {
        text_printf(&b, "%s-1 w %s", k > 1 ? ", " : "", sty);
        gp_style(&b, k - 1);
        text_printf(&b, " t 'cylinder %d'", k);
    }
    text_printf(&b, "\nunset multiplot\n");

    csv_free(&t);
    static const char *const pngs[] = {"run.png", "run_cylinders.png", NULL};
    st = run_script(dir, "plot.gp", &b, pngs, err);
    free(b.s);
    return st;
}

/* ---- sweeps ---------------------------------------------------------------------------- */

typedef struct sweep_info {
    char *text;                 /* sweep_plot.ini (the strings below point into it) */
    const char *title, *mode, *key, *fourth, *fourth_label;
    char *variants;
    char **labels;
    int nlabels;
    csv_table sum;              /* sweep_summary.csv, if have_sum */
    int have_sum;
} sweep_info;

static void sweep_info_free(sweep_info *S)
{
    free(S->text);
    free(S->labels);
    csv_free(&S->sum);
}

static td_status split_labels(sweep_info *S, td_error *err)
{
    int cap = 1;
    for (const char *p = S->variants; *p; p++)
        cap += *p == ',';
    S->labels = calloc((size_t)cap, sizeof *S->labels);
    if (!S->labels)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    S->nlabels = 0;
    for (char *p = S->variants;;) {
        char *c = strchr(p, ',');
        if (c)
            *c = '\0';
        char *l = csv_trim(p);
        if (*l)
            S->labels[S->nlabels++] = l;
        if (!c)
            break;
        p = c + 1;
    }
    return TD_OK;
}

/* Read DIR/sweep_plot.ini and DIR/sweep_summary.csv (either may be missing, not both). */
static td_status sweep_load(const char *dir, sweep_info *S, td_error *err)
{
    memset(S, 0, sizeof *S);
    S->title = dir;
    S->mode = "";
    S->key = "";
    S->fourth = "tc_rpm";
    S->fourth_label = "";
    char path[PLOT_PATH_MAX];
    td_status st = text_join_path(path, sizeof path, dir, "sweep_summary.csv", err);
    if (st)
        return st;
    if (is_file(path)) {
        st = csv_read(path, &S->sum, err);
        if (st)
            return st;
        S->have_sum = 1;
    }
    st = text_join_path(path, sizeof path, dir, "sweep_plot.ini", err);
    if (st)
        return st;
    if (is_file(path)) {
        st = read_text(path, &S->text, err);
        if (st)
            return st;
        int lineno = 0;
        for (char *line = S->text; line;) {
            char *nl = strchr(line, '\n');
            if (nl)
                *nl = '\0';
            lineno++;
            char *s = csv_trim(line);
            line = nl ? nl + 1 : NULL;
            if (!*s || *s == ';' || *s == '#')
                continue;
            char *eq = strchr(s, '=');
            if (!eq)
                return td_fail(err, TD_ERR_INPUT, "%s:%d: malformed line: '%s'", path, lineno, s);
            *eq = '\0';
            const char *k = csv_trim(s);
            char *v = csv_trim(eq + 1);
            if (strcmp(k, "title") == 0)
                S->title = v;
            else if (strcmp(k, "mode") == 0)
                S->mode = v;
            else if (strcmp(k, "key") == 0)
                S->key = v;
            else if (strcmp(k, "fourth") == 0)
                S->fourth = v;
            else if (strcmp(k, "fourth_label") == 0)
                S->fourth_label = v;
            else if (strcmp(k, "variants") == 0)
                S->variants = v;
            /* other keys: written by a newer tdsim, ignored */
        }
        if (!S->fourth[0])
            S->fourth = "tc_rpm";
        if (!S->title[0])
            S->title = dir;
    }
    /* what sweep_plot.ini does not say, sweep_summary.csv does */
    if (S->have_sum) {
        if (S->sum.ncols < 3 || strcmp(S->sum.header[1], "label") != 0)
            return td_fail(err, TD_ERR_INPUT, "%s/sweep_summary.csv: not a sweep summary (expected "
                                              "columns variant,label,KEY,...)",
                           dir);
        if (!S->key[0])
            S->key = S->sum.header[2];
        if (!S->mode[0])
            S->mode = csv_col(&S->sum, "power_kW") >= 0 ? "steady" : "run";
    }
    if (strcmp(S->mode, "run") != 0 && strcmp(S->mode, "steady") != 0)
        return td_fail(err, TD_ERR_INPUT, "%s/sweep_plot.ini: mode = %s: expected run or steady",
                       dir, S->mode);
    if (S->variants)
        return split_labels(S, err);
    if (!S->have_sum)
        return td_fail(err, TD_ERR_INPUT, "%s/sweep_plot.ini: no variants line", dir);
    S->labels = calloc(S->sum.nrows + 1, sizeof *S->labels);
    if (!S->labels)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    for (size_t r = 0; r < S->sum.nrows; r++)
        S->labels[S->nlabels++] = S->sum.cells[r * S->sum.ncols + 1];
    return TD_OK;
}

/* The status of a variant in sweep_summary.csv, or NULL. */
static const char *variant_status(const sweep_info *S, const char *label)
{
    const int sc = S->have_sum ? csv_col(&S->sum, "status") : -1;
    if (sc < 0)
        return NULL;
    for (size_t r = 0; r < S->sum.nrows; r++)
        if (strcmp(csv_cell(&S->sum, r, 1), label) == 0)
            return csv_cell(&S->sum, r, sc);
    return NULL;
}

static void note_skip(text_buf *note, const char *label, const char *why)
{
    text_printf(note, "%s%s (%s)", note->len ? ", " : "", label, why);
}

/* mode = run: the quadruple diagram of every variant's cycles.csv. */
static td_status plot_sweep_run(const char *dir, const sweep_info *S, td_error *err)
{
    if (S->nlabels == 0)
        return td_fail(err, TD_ERR_INPUT, "%s: the sweep has no variants", dir);
    int *drawn = calloc((size_t)S->nlabels, sizeof *drawn);
    if (!drawn)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    text_buf note = {0};
    td_status st = TD_OK;
    int ndrawn = 0;
    size_t maxlen = 4;
    const char *const cols[4] = {"speed_rpm", "rack_mm", "boost_bar", S->fourth};
    span xs = {0, 0, 0}, ys[4] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    for (int i = 0; i < S->nlabels && !st; i++) {
        const char *label = S->labels[i];
        const char *status = variant_status(S, label);
        char rel[PLOT_PATH_MAX], path[PLOT_PATH_MAX];
        if (snprintf(rel, sizeof rel, "%s/cycles.csv", label) >= (int)sizeof rel ||
            text_join_path(path, sizeof path, dir, rel, NULL)) {
            note_skip(&note, label, "path too long");
            continue;
        }
        if (!is_file(path)) {
            note_skip(&note, label,
                      status && strcmp(status, "ok") != 0 && strcmp(status, "stalled") != 0
                          ? status
                          : "no cycles.csv");
            continue;
        }
        csv_table t;
        td_error e;
        if (csv_read(path, &t, &e)) {
            note_skip(&note, label, "unreadable cycles.csv");
            continue;
        }
        static const char *const need[] = {"cycle", "speed_rpm", "rack_mm", "boost_bar", NULL};
        if (csv_col(&t, S->fourth) < 0)
            st = td_fail(err, TD_ERR_INPUT, "%s/sweep_plot.ini: fourth = %s: no such column in %s",
                         dir, S->fourth, path);
        if (!st)
            st = require_cols(&t, need, 0, err);
        if (!st && t.nrows == 0)
            note_skip(&note, label, "no cycles");
        else if (!st) {
            drawn[i] = 1;
            ndrawn++;
            span_add(&xs, &t, "cycle");
            for (int p = 0; p < 4; p++)
                span_add(&ys[p], &t, cols[p]);
            if (strlen(label) > maxlen)
                maxlen = strlen(label);
        }
        csv_free(&t);
    }
    if (!st && ndrawn == 0)
        st = td_fail(err, TD_ERR_INPUT, "%s: no sweep variant has a cycles.csv to plot%s%s", dir,
                     note.len ? ": " : "", note.len ? note.s : "");
    if (!st && note.oom)
        st = td_fail(err, TD_ERR_NOMEM, "out of memory");
    if (st) {
        free(drawn);
        free(note.s);
        return st;
    }

    char fourth_label[400];
    if (S->fourth_label[0])
        snprintf(fourth_label, sizeof fourth_label, "%s", S->fourth_label);
    else
        plot_axis_label(S->fourth, fourth_label, sizeof fourth_label);
    char title[1200];
    snprintf(title, sizeof title, "%s   (sweep of %s)", S->title, S->key[0] ? S->key : "variants");

    text_buf b = {0};
    gp_preamble(&b, "the sweep's quadruple diagram (mode = run)", dir, "sweep.gp");
    gp_cycle_settings(&b);
    text_printf(&b, "unset key\nset output 'sweep.png'\n");
    layout g = {.rows = 2, .cols = 2, .left = 0.085, .right = 0.975,
              .bottom = note.len ? 0.03 : 0.0, .top = figure_key_top(ndrawn, maxlen),
              .xgap = 0.095, .xlab = 0.068, .keyh = {0.012, 0.03}};
    gp_cycle_axis(&b, xs);
    gp_multiplot(&b, title);
    const char *const labels[4] = {"engine speed (rpm)", "fuel pump rack (mm)",
                                   "boost pressure, absolute (bar)", fourth_label};
    for (int p = 0; p < 4; p++) {
        gp_place(&b, &g, p / 2, p % 2);
        gp_ylabel(&b, "y", labels[p]);
        gp_yrange(&b, ys[p]);
        if (p == 0)
            gp_note(&b, "not drawn: ", &note);
        text_printf(&b, "plot ");
        int k = 0;
        for (int i = 0; i < S->nlabels; i++) {
            if (!drawn[i])
                continue;
            char rel[PLOT_PATH_MAX];
            snprintf(rel, sizeof rel, "%s/cycles.csv", S->labels[i]);
            if (k++)
                text_printf(&b, ", \\\n     ");
            sb_quote(&b, rel);
            text_printf(&b, " u 'cycle':");
            sb_quote(&b, cols[p]);
            text_printf(&b, " w l");
            gp_style(&b, i);
            text_printf(&b, " t ");
            sb_quote(&b, S->labels[i]);
            text_printf(&b, " noenhanced");
        }
        text_printf(&b, "\n");
        if (p == 0 && note.len)
            text_printf(&b, "unset label 1\n");
    }
    gp_figure_key_begin(&b);
    for (int i = 0, k = 0; i < S->nlabels; i++) {
        if (!drawn[i])
            continue;
        const char *status = variant_status(S, S->labels[i]);
        char entry[PLOT_PATH_MAX];
        snprintf(entry, sizeof entry, "%s%s", S->labels[i],
                 status && strcmp(status, "stalled") == 0 ? " (stalled)" : "");
        text_printf(&b, "%s-1 w l", k++ ? ", \\\n     " : "");
        gp_style(&b, i);
        text_printf(&b, " t ");
        sb_quote(&b, entry);
        text_printf(&b, " noenhanced");
    }
    text_printf(&b, "\n");
    text_printf(&b, "unset multiplot\n");
    free(drawn);
    free(note.s);
    static const char *const pngs[] = {"sweep.png", NULL};
    st = run_script(dir, "sweep.gp", &b, pngs, err);
    free(b.s);
    return st;
}

typedef struct steady_series {
    const char *col, *title;
    int y2;
} steady_series;

typedef struct steady_panel {
    const char *ylabel, *y2label;
    steady_series s[3];
    int ns;
} steady_panel;

/* mode = steady: sweep_summary.csv against the swept key. */
static td_status plot_sweep_steady(const char *dir, const sweep_info *S, td_error *err)
{
    if (!S->have_sum)
        return td_fail(err, TD_ERR_INPUT, "%s: a steady sweep needs sweep_summary.csv", dir);
    const csv_table *t = &S->sum;
    static const steady_panel panels[4] = {
        {"brake torque (N m)", "brake power (kW)",
         {{"brake_torque_Nm", "brake torque (left axis)", 0},
          {"power_kW", "brake power (right axis)", 1}},
         2},
        {"bsfc (g/kWh)", NULL, {{"bsfc_g_kWh", "bsfc", 0}}, 1},
        {"manifold pressure, absolute (bar)", NULL,
         {{"boost_bar", "intake (boost)", 0}, {"p_exh_bar", "exhaust", 0}}, 2},
        {"air-fuel ratio (-)", "exhaust temperature (K)",
         {{"afr", "air-fuel ratio (left axis)", 0},
          {"T_em_K", "exhaust manifold (right)", 1},
          {"T_exh_K", "cylinder exhaust (right)", 1}},
         3},
    };
    for (int p = 0; p < 4; p++)
        for (int s = 0; s < panels[p].ns; s++)
            if (csv_col(t, panels[p].s[s].col) < 0)
                return td_fail(err, TD_ERR_INPUT, "%s: missing column %s (not a steady sweep?)",
                               t->path, panels[p].s[s].col);
    const int sc = csv_col(t, "status");
    /* the second key, if the sweep is a grid: one line per value */
    const int grid = t->ncols > 4 && sc > 3;
    int numeric = t->nrows > 0;
    for (size_t r = 0; r < t->nrows; r++) {
        double v;
        if (csv_parse_double(csv_cell(t, r, 2), &v))
            numeric = 0;
    }
    const char **groups = calloc(t->nrows + 1, sizeof *groups);
    if (!groups)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    int ngroups = 0;
    if (grid && numeric)
        for (size_t r = 0; r < t->nrows; r++) {
            const char *g = csv_cell(t, r, 3);
            int seen = 0;
            for (int j = 0; j < ngroups && !seen; j++)
                seen = strcmp(groups[j], g) == 0;
            if (!seen)
                groups[ngroups++] = g;
        }
    text_buf note = {0};
    int nok = 0;
    for (size_t r = 0; r < t->nrows; r++) {
        const char *status = sc >= 0 ? csv_cell(t, r, sc) : "ok";
        if (strcmp(status, "failed") == 0 || strcmp(status, "interrupted") == 0)
            note_skip(&note, csv_cell(t, r, 1), status);
        else
            nok++;
    }
    td_status st = TD_OK;
    if (nok == 0)
        st = td_fail(err, TD_ERR_INPUT, "%s: no variant of the steady sweep succeeded", t->path);
    else if (note.oom)
        st = td_fail(err, TD_ERR_NOMEM, "out of memory");
    if (st) {
        free(groups);
        free(note.s);
        return st;
    }

    char xlabel[700], title[1200];
    if (numeric)
        key_axis_label(t->header[2], xlabel, sizeof xlabel);
    else
        snprintf(xlabel, sizeof xlabel, "variant");
    snprintf(title, sizeof title, "%s   (steady states, sweep of %s)", S->title,
             S->key[0] ? S->key : t->header[2]);
    const char *g2 = grid ? strrchr(t->header[3], '.') : NULL;
    g2 = g2 ? g2 + 1 : (grid ? t->header[3] : "");

    /* the series' key titles, and the key room above each row of panels */
    const int ng = ngroups > 0 ? ngroups : 1;
    char(*titles)[3][160] = calloc((size_t)4 * (size_t)ng, sizeof *titles);
    if (!titles) {
        free(groups);
        free(note.s);
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    }
    layout g = {.rows = 2, .cols = 2, .left = 0.08, .right = 0.925,
              .bottom = note.len ? 0.03 : 0.0, .top = 0.945, .xgap = 0.155, .xlab = 0.068};
    for (int p = 0; p < 4; p++) {
        size_t maxlen = 0;
        for (int q = 0; q < panels[p].ns; q++)
            for (int j = 0; j < ng; j++) {
                char *tt = titles[p * ng + j][q];
                if (ngroups > 0)
                    snprintf(tt, 160, "%s, %s = %.60s", panels[p].s[q].title, g2, groups[j]);
                else
                    snprintf(tt, 160, "%s", panels[p].s[q].title);
                if (strlen(tt) > maxlen)
                    maxlen = strlen(tt);
            }
        const int entries = panels[p].ns * ng > 1 ? panels[p].ns * ng : 0;
        const double kh = row_key_space(&g, entries, maxlen);
        if (kh > g.keyh[p / 2])
            g.keyh[p / 2] = kh;
    }

    text_buf b = {0};
    gp_preamble(&b, "the steady-state sweep (mode = steady)", dir, "sweep.gp");
    text_printf(&b, "set offsets graph 0.04, graph 0.04, graph 0.08, graph 0.08\n"
                  "set output 'steady.png'\n");
    if (numeric)
        text_printf(&b, "set autoscale xfix\n");
    else if (t->nrows > 6)
        text_printf(&b, "set xtics rotate by -30\n");
    gp_ylabel(&b, "x", xlabel);
    gp_panel_key(&b);
    gp_multiplot(&b, title);
    for (int p = 0; p < 4; p++) {
        const steady_panel *P = &panels[p];
        gp_place(&b, &g, p / 2, p % 2);
        gp_ylabel(&b, "y", P->ylabel);
        if (P->y2label) {
            /* the y2 range with the room that offsets give the y range */
            span y2 = {0, 0, 0};
            for (int q = 0; q < P->ns; q++)
                if (P->s[q].y2)
                    span_add(&y2, t, P->s[q].col);
            gp_ylabel(&b, "y2", P->y2label);
            text_printf(&b, "set ytics nomirror\nset y2tics\nset my2tics\n");
            if (y2.any) {
                const double pad = y2.hi > y2.lo ? 0.08 * (y2.hi - y2.lo)
                                                 : (y2.hi != 0 ? 0.05 * fabs(y2.hi) : 1.0);
                text_printf(&b, "set y2range [%.6g:%.6g]\n", y2.lo - pad, y2.hi + pad);
            } else {
                text_printf(&b, "set y2range [*:*]\n");
            }
        } else {
            text_printf(&b, "unset y2label\nunset y2tics\nunset my2tics\nset ytics mirror\n");
        }
        if (p == 0)
            gp_note(&b, "no steady state: ", &note);
        text_printf(&b, "plot ");
        for (int q = 0; q < P->ns; q++)
            for (int j = 0; j < ng; j++) {
                const steady_series *ser = &P->s[q];
                if (q || j)
                    text_printf(&b, ", \\\n     ");
                text_printf(&b, "'sweep_summary.csv' u ");
                if (!numeric) {
                    text_printf(&b, "1:");
                    sb_quote(&b, ser->col);
                    text_printf(&b, ":xtic(2) w lp");
                } else if (ngroups > 0) {
                    text_printf(&b, "3:(strcol(4) eq ");
                    sb_quote(&b, groups[j]);
                    text_printf(&b, " ? column(");
                    sb_quote(&b, ser->col);
                    text_printf(&b, ") : NaN) smooth unique w lp");
                } else {
                    text_printf(&b, "3:");
                    sb_quote(&b, ser->col);
                    text_printf(&b, " smooth unique w lp");
                }
                if (ngroups > 0)
                    text_printf(&b, " lt %d dt %d pt %d", j % PLOT_NCOLORS + 1, q + 1, 7 + 2 * q);
                else
                    text_printf(&b, " lt %d pt %d", q + 1, 7 + 2 * q);
                text_printf(&b, " ps 1.3 axes x1y%d ", ser->y2 ? 2 : 1);
                if (P->ns * ng == 1) {
                    text_printf(&b, "notitle");
                } else {
                    text_printf(&b, "t ");
                    sb_quote(&b, titles[p * ng + j][q]);
                    text_printf(&b, " noenhanced");
                }
            }
        text_printf(&b, "\n");
        if (p == 0 && note.len)
            text_printf(&b, "unset label 1\n");
    }
    free(titles);
    text_printf(&b, "unset multiplot\n");
    free(groups);
    free(note.s);
    static const char *const pngs[] = {"steady.png", NULL};
    st = run_script(dir, "sweep.gp", &b, pngs, err);
    free(b.s);
    return st;
}

/* ---- entry ----------------------------------------------------------------------------- */

td_status plot_dir(const char *dir, td_error *err)
{
    if (!dir || !dir[0])
        return td_fail(err, TD_ERR_INPUT, "plot: no directory given");
    struct stat sst;
    if (stat(dir, &sst) != 0 || !S_ISDIR(sst.st_mode))
        return td_fail(err, TD_ERR_INPUT, "%s: no such directory", dir);
    if (is_file_in(dir, "sweep_plot.ini") || is_file_in(dir, "sweep_summary.csv")) {
        sweep_info S;
        td_status st = sweep_load(dir, &S, err);
        if (!st)
            st = strcmp(S.mode, "steady") == 0 ? plot_sweep_steady(dir, &S, err)
                                               : plot_sweep_run(dir, &S, err);
        sweep_info_free(&S);
        return st;
    }
    if (is_file_in(dir, "cycles.csv"))
        return plot_run(dir, err);
    return td_fail(err, TD_ERR_INPUT,
                   "%s: nothing to plot (neither cycles.csv of a run nor sweep_summary.csv / "
                   "sweep_plot.ini of a sweep)",
                   dir);
}

void plot_remove(const char *dir)
{
    static const char *const names[] = {"run.png", "run_cylinders.png", "plot.gp", "sweep.png",
                                        "steady.png", "sweep.gp", "plot.log"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        char path[1200];
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        remove(path);
    }
}
