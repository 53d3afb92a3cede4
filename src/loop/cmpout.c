/* cmpout_: CSV files, gnuplot figures and the page of a comparison (see
 * include/tdsim/cmpout.h).
 * Invariant: the files only show what the result holds (no computation of their own beyond
 * unit conversion); each appears under its name only when complete. */
#include "tdsim/cmpout.h"
#include "tdsim/text.h"
#include "tdsim/csv.h"
#include "tdsim/html.h"
#include "tdsim/plot.h"
#include "tdsim/report.h"
#include "tdsim/units.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define PATH_MAX_ 1400
#define FIG_W 1600
#define FIG_H_TRACE 1100
#define PARITY_COLS 3
#define PARITY_ROW_H 430
#define CYCLE_ROW_H 300

static const char *const kind_names[] = {"trace", "cycles", "points"};

static void note_file(cmpout_outcome *out, const char *name)
{
    if (out->nfiles < CMPOUT_MAX_FILES)
        snprintf(out->files[out->nfiles++], CMPOUT_NAME_MAX, "%s", name);
}

/* A number cell, empty for NaN (an empty cell: no value, e.g. chi^2 without sigmas). */
static void put_num(csv_writer *w, double v, int digits)
{
    if (isnan(v))
        csv_put_str(w, "");
    else
        csv_put_num(w, v, digits);
}

static const char *at_what(const cmp *c, const cmp_entry *e)
{
    const int kind = cmp_data(c, e->meas)->kind;
    if (kind == MEAS_TRACE)
        return "deg";
    if (kind == MEAS_POINTS)
        return "point";
    return cmp_params(c, e->meas)->align == MEAS_ALIGN_TIME ? "t_s" : "cycle";
}

static td_status write_compare(const cmp *c, const cmp_result *r, const char *dir,
                               cmpout_outcome *out, td_error *err)
{
    csv_writer w;
    td_status st = csv_writer_open_in(&w, dir, "compare.csv", err);
    if (st)
        return st;
    static const char *const head[] = {"measurement", "kind", "channel", "unit", "window", "n",
                                       "bias", "rmse", "nrmse_pct", "max_abs_error", "at",
                                       "at_what", "chi2", "chi2_dof", "share_pct", "rank"};
    for (size_t i = 0; i < sizeof head / sizeof head[0]; i++)
        csv_put_str(&w, head[i]);
    csv_end_row(&w);
    for (size_t i = 0; i < r->nent; i++) {
        const cmp_entry *e = &r->ent[i];
        const int kind = cmp_data(c, e->meas)->kind;
        csv_put_str(&w, r->m[e->meas].name);
        csv_put_str(&w, kind_names[kind]);
        csv_put_str(&w, e->channel);
        csv_put_str(&w, e->unit);
        csv_put_str(&w, e->window);
        csv_put_num(&w, (double)e->n, 10);
        put_num(&w, e->bias, 6);
        put_num(&w, e->rmse, 6);
        put_num(&w, e->nrmse_pct, 5);
        put_num(&w, e->max_abs_error, 6);
        if (kind == MEAS_POINTS)
            csv_put_str(&w, e->at_text);
        else
            put_num(&w, e->at, 7);
        csv_put_str(&w, at_what(c, e));
        put_num(&w, e->chi2, 6);
        put_num(&w, e->chi2_dof, 6);
        put_num(&w, e->share_pct, 5);
        int rk = 0;
        for (size_t k = 0; k < r->nrank; k++)
            if (r->rank[k] == i)
                rk = (int)k + 1;
        if (rk)
            csv_put_num(&w, rk, 6);
        else
            csv_put_str(&w, "");
        csv_end_row(&w);
    }
    st = csv_writer_commit(&w, err);
    if (!st)
        note_file(out, "compare.csv");
    return st;
}

static td_status write_features(const cmp_result *r, const char *dir, cmpout_outcome *out,
                                td_error *err)
{
    csv_writer w;
    td_status st = csv_writer_open_in(&w, dir, "features.csv", err);
    if (st)
        return st;
    static const char *const head[] = {"measurement", "feature", "measured", "model",
                                       "difference"};
    for (size_t i = 0; i < 5; i++)
        csv_put_str(&w, head[i]);
    csv_end_row(&w);
    for (size_t i = 0; i < r->nfeat; i++) {
        const cmp_feature *f = &r->feat[i];
        csv_put_str(&w, r->m[f->meas].name);
        csv_put_str(&w, f->name);
        put_num(&w, f->measured, 7);
        put_num(&w, f->model, 7);
        put_num(&w, f->difference, 6);
        csv_end_row(&w);
    }
    st = csv_writer_commit(&w, err);
    if (!st)
        note_file(out, "features.csv");
    return st;
}

static td_status write_residuals(const cmp_result *r, int mi, const char *dir,
                                 cmpout_outcome *out, td_error *err)
{
    char name[CMPOUT_NAME_MAX];
    snprintf(name, sizeof name, "residuals_%s.csv", r->m[mi].name);
    csv_writer w;
    td_status st = csv_writer_open_in(&w, dir, name, err);
    if (st)
        return st;
    static const char *const head[] = {"channel", "window", "x", "measured", "model",
                                       "residual", "sigma", "weight"};
    for (size_t i = 0; i < 8; i++)
        csv_put_str(&w, head[i]);
    csv_end_row(&w);
    for (size_t i = 0; i < r->nres; i++) {
        const cmp_residual *x = &r->res[i];
        if (x->meas != mi)
            continue;
        const cmp_entry *e = &r->ent[x->entry];
        csv_put_str(&w, e->channel);
        csv_put_str(&w, e->window);
        csv_put_num(&w, x->x, 8);
        csv_put_num(&w, x->measured, 7);
        csv_put_num(&w, x->model, 7);
        csv_put_num(&w, x->value, 6);
        put_num(&w, x->sigma, 5);
        csv_put_num(&w, x->weight, 6);
        csv_end_row(&w);
    }
    st = csv_writer_commit(&w, err);
    if (!st)
        note_file(out, name);
    return st;
}

static td_status write_trace(const cmp_result *r, int mi, const char *dir, cmpout_outcome *out,
                             td_error *err)
{
    const cmp_trace_out *t = &r->m[mi].tr;
    char name[CMPOUT_NAME_MAX];
    snprintf(name, sizeof name, "trace_%s.csv", r->m[mi].name);
    csv_writer w;
    td_status st = csv_writer_open_in(&w, dir, name, err);
    if (st)
        return st;
    static const char *const head[] = {"angle_deg", "p_measured_bar", "p_model_bar",
                                       "hrr_measured_J_deg", "hrr_model_J_deg",
                                       "heat_measured_J", "heat_model_J", "V_m3"};
    for (size_t i = 0; i < 8; i++)
        csv_put_str(&w, head[i]);
    csv_end_row(&w);
    const ptrace_result *m = &t->meas;
    for (int i = 0; i < m->n; i++) {
        csv_put_num(&w, m->theta[i] / TD_DEG, 8);
        csv_put_num(&w, m->p[i] / TD_BAR, 7);
        csv_put_num(&w, t->model_p[i] / TD_BAR, 7);
        csv_put_num(&w, m->hrr[i] * TD_DEG, 6);
        csv_put_num(&w, t->model_hrr[i] * TD_DEG, 6);
        csv_put_num(&w, m->Q[i], 6);
        csv_put_num(&w, ptrace_at(&t->model, t->model.Q, m->theta[i]), 6);
        csv_put_num(&w, m->V[i], 6);
        csv_end_row(&w);
    }
    st = csv_writer_commit(&w, err);
    if (!st)
        note_file(out, name);
    return st;
}

/* ---------------------------------------------------------------- figures */

static const char *q(const char *text, char *buf, size_t n)
{
    return plot_quote(text, buf, n);
}

void cmpout_figure(const cmp_result *r, int i, char *buf, size_t n)
{
    static const char *const prefix[] = {"trace", "cycles", "points"};
    snprintf(buf, n, "%s_%s.png", prefix[r->m[i].kind], r->m[i].name);
}

static void gp_common(text_buf *b)
{
    text_printf(b, "set datafile separator ','\n"
                 "set datafile missing ''\n"
                 "set grid lc rgb '#c4c4c4' lw 1\n"
                 "set border lw 1.2\n"
                 "set linetype 1 lc rgb '#1f77b4' lw 2\n"
                 "set linetype 2 lc rgb '#d62728' lw 2\n"
                 "set linetype 3 lc rgb '#555555' lw 1.5\n"
                 "set linetype 4 lc rgb '#2ca02c' lw 1\n");
}

/* Vertical lines at the window boundaries of a trace within [lo, hi] deg of the current panel
 * (gnuplot does not clip arrows to the panel). */
static void gp_window_lines(text_buf *b, const cmp_trace_out *t, double lo, double hi)
{
    const double at[4] = {t->ivc, t->soi, t->ca90, t->evo};
    text_printf(b, "unset arrow\n");
    for (int i = 0; i < 4; i++)
        if (!isnan(at[i]) && !(t->motored && (i == 1 || i == 2)) && at[i] / TD_DEG > lo &&
            at[i] / TD_DEG < hi)
            text_printf(b, "set arrow from %.6g, graph 0 to %.6g, graph 1 nohead lc rgb '#999999' "
                         "dt 2\n", at[i] / TD_DEG, at[i] / TD_DEG);
}

static void gp_trace(text_buf *b, const cmp_result *r, int mi)
{
    const cmp_trace_out *t = &r->m[mi].tr;
    char f[CMPOUT_NAME_MAX], png[CMPOUT_NAME_MAX], qf[2 * CMPOUT_NAME_MAX], qt[256];
    snprintf(f, sizeof f, "trace_%s.csv", r->m[mi].name);
    cmpout_figure(r, mi, png, sizeof png);
    char title[200];
    snprintf(title, sizeof title, "%s: measured (mean of %d cycles) and model", r->m[mi].name,
             t->meas.ncycles);
    q(f, qf, sizeof qf);
    text_printf(b, "\n# %s\nset output %s\n", png, q(png, qt, sizeof qt));
    text_printf(b, "set multiplot title %s\n", q(title, qt, sizeof qt));
    /* pressure */
    text_printf(b, "set origin 0,0.36\nset size 0.55,0.6\nset xrange [-360:360]\nset xtics 90\n"
                 "set xlabel ''\nset ylabel 'cylinder pressure (bar)'\nset key top left\n");
    gp_window_lines(b, t, -360, 360);
    text_printf(b, "plot %s u 'angle_deg':'p_measured_bar' w l lt 1 t 'measured', "
                 "'' u 'angle_deg':'p_model_bar' w l lt 2 t 'model'\n", qf);
    /* residual */
    text_printf(b, "set origin 0,0.02\nset size 0.55,0.34\nset xlabel 'crank angle from firing "
                 "TDC (deg)'\nset ylabel 'model - measured (bar)'\nunset key\n");
    gp_window_lines(b, t, -360, 360);
    text_printf(b, "plot %s u 'angle_deg':(column('p_model_bar')-column('p_measured_bar')) w l "
                 "lt 3 notitle, 0 w l lt 4 notitle\n", qf);
    /* log p - log V */
    text_printf(b, "unset arrow\nset origin 0.55,0.5\nset size 0.45,0.46\nset logscale xy\n"
                 "set xrange [*:*]\nset xtics auto\nset xlabel 'volume (m^3)'\n"
                 "set ylabel 'pressure (bar)'\nset key bottom left\n");
    text_printf(b, "plot %s u 'V_m3':'p_measured_bar' w l lt 1 t 'measured', '' u "
                 "'V_m3':'p_model_bar' w l lt 2 t 'model'\nunset logscale\n", qf);
    /* heat release */
    text_printf(b, "set origin 0.55,0.02\nset size 0.45,0.46\nset xrange [-60:120]\nset xtics 30\n"
                 "set xlabel 'crank angle (deg)'\nset ylabel 'apparent heat release (J/deg)'\n"
                 "set key top right\n");
    gp_window_lines(b, t, -60, 120);
    text_printf(b, "plot %s u 'angle_deg':'hrr_measured_J_deg' w l lt 1 t 'measured', '' u "
                 "'angle_deg':'hrr_model_J_deg' w l lt 2 t 'model'\n"
                 "unset multiplot\nunset arrow\nset xrange [*:*]\nset xtics auto\n", qf);
}

static void gp_points(text_buf *b, const cmp *c, const cmp_result *r, int mi)
{
    const meas_data *d = cmp_data(c, mi);
    char f[CMPOUT_NAME_MAX], png[CMPOUT_NAME_MAX], qf[2 * CMPOUT_NAME_MAX], qt[256];
    snprintf(f, sizeof f, "residuals_%s.csv", r->m[mi].name);
    cmpout_figure(r, mi, png, sizeof png);
    q(f, qf, sizeof qf);
    const int rows = (d->nch + PARITY_COLS - 1) / PARITY_COLS;
    text_printf(b, "\n# %s\nset terminal pngcairo size %d,%d font 'Sans,12' noenhanced\n", png,
              FIG_W, 80 + rows * PARITY_ROW_H);
    text_printf(b, "set output %s\n", q(png, qt, sizeof qt));
    char title[200];
    snprintf(title, sizeof title, "%s: model against measured, %zu points", r->m[mi].name,
             d->tab.nrows);
    text_printf(b, "set multiplot layout %d,%d title %s\nunset key\nset size square\n", rows,
              PARITY_COLS, q(title, qt, sizeof qt));
    for (int k = 0; k < d->nch; k++) {
        char qc[200], lab[160];
        snprintf(lab, sizeof lab, "%s", d->ch[k].name);
        q(d->ch[k].name, qc, sizeof qc);
        /* the range: both axes the same, from the data of this channel */
        double lo = INFINITY, hi = -INFINITY;
        for (size_t i = 0; i < r->nres; i++) {
            const cmp_residual *x = &r->res[i];
            if (x->meas != mi || strcmp(r->ent[x->entry].channel, d->ch[k].name) != 0)
                continue;
            lo = fmin(lo, fmin(x->measured, x->model));
            hi = fmax(hi, fmax(x->measured, x->model));
        }
        double pad = 0.05 * (hi - lo);
        if (!(pad > 0))
            pad = fabs(hi) * 0.05 + 1e-9;
        text_printf(b, "set xrange [%.8g:%.8g]\nset yrange [%.8g:%.8g]\n", lo - pad, hi + pad,
                  lo - pad, hi + pad);
        text_printf(b, "set title %s\nset xlabel 'measured'\nset ylabel 'model'\n",
                  q(lab, qt, sizeof qt));
        text_printf(b, "plot x w l lt 3 notitle, %s u (strcol('channel') eq %s ? column('measured') "
                     ": NaN):'model':'sigma' w xerrorbars pt 7 ps 1.2 lt 1 notitle\n", qf, qc);
    }
    text_printf(b, "unset multiplot\nset size nosquare\nset xrange [*:*]\nset yrange [*:*]\n"
                 "unset title\n");
}

static void gp_cycles(text_buf *b, const cmp *c, const cmp_result *r, int mi)
{
    const meas_data *d = cmp_data(c, mi);
    char f[CMPOUT_NAME_MAX], png[CMPOUT_NAME_MAX], qf[2 * CMPOUT_NAME_MAX], qt[256];
    snprintf(f, sizeof f, "residuals_%s.csv", r->m[mi].name);
    cmpout_figure(r, mi, png, sizeof png);
    q(f, qf, sizeof qf);
    const int cols = 2, rows = (d->nch + cols - 1) / cols;
    text_printf(b, "\n# %s\nset terminal pngcairo size %d,%d font 'Sans,12' noenhanced\n", png,
              FIG_W, 80 + rows * CYCLE_ROW_H);
    text_printf(b, "set output %s\n", q(png, qt, sizeof qt));
    char title[200];
    snprintf(title, sizeof title, "%s: measured (points) and model (line) per cycle",
             r->m[mi].name);
    text_printf(b, "set multiplot layout %d,%d title %s\nunset key\n", rows, cols,
              q(title, qt, sizeof qt));
    const char *x = cmp_params(c, mi)->align == MEAS_ALIGN_TIME ? "time (s)" : "cycle";
    for (int k = 0; k < d->nch; k++) {
        char qc[200];
        q(d->ch[k].name, qc, sizeof qc);
        text_printf(b, "set title %s\nset xlabel %s\nset ylabel ''\n", q(d->ch[k].name, qt, sizeof qt),
                  q(x, f, sizeof f));
        text_printf(b, "plot %s u 'x':(strcol('channel') eq %s ? column('measured') : NaN) w p pt 7 "
                     "ps 0.7 lt 1 notitle, '' u 'x':(strcol('channel') eq %s ? column('model') : "
                     "NaN) w l lt 2 notitle\n", qf, qc, qc);
    }
    text_printf(b, "unset multiplot\nunset title\n");
}

/* The script of every figure, drawn by one gnuplot run. */
static td_status draw(const cmp *c, const cmp_result *r, const char *dir, cmpout_outcome *out,
                      td_error *err)
{
    text_buf b = {0};
    text_printf(&b, "# tdsim compare: the figures of this directory; rerun with  gnuplot compare.gp\n");
    const char *pngs[MEAS_MAX + 1];
    char names[MEAS_MAX][CMPOUT_NAME_MAX];
    int np = 0;
    gp_common(&b);
    for (int i = 0; i < r->nmeas; i++) {
        if (r->m[i].kind == MEAS_TRACE) {
            text_printf(&b, "set terminal pngcairo size %d,%d font 'Sans,12' noenhanced\n", FIG_W,
                      FIG_H_TRACE);
            gp_trace(&b, r, i);
        } else if (r->m[i].kind == MEAS_POINTS) {
            gp_points(&b, c, r, i);
        } else {
            gp_cycles(&b, c, r, i);
        }
        cmpout_figure(r, i, names[np], sizeof names[np]);
        pngs[np] = names[np];
        np++;
    }
    pngs[np] = NULL;
    if (b.oom) {
        free(b.s);
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    }
    td_status st = plot_script(dir, "compare.gp", b.s, pngs, err);
    free(b.s);
    if (!st) {
        note_file(out, "compare.gp");
        for (int i = 0; i < np; i++)
            note_file(out, pngs[i]);
        out->plots = np;
    }
    return st;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

td_status cmpout_write(const cmp *c, const cmp_result *r, const cmpout_options *o,
                       cmpout_outcome *out, td_error *err)
{
    memset(out, 0, sizeof *out);
    const double t0 = now_s();
    td_status st = report_mkdir(o->dir, err);
    if (!st)
        st = write_compare(c, r, o->dir, out, err);
    if (!st)
        st = write_features(r, o->dir, out, err);
    for (int i = 0; i < r->nmeas && !st; i++) {
        st = write_residuals(r, i, o->dir, out, err);
        if (!st && r->m[i].kind == MEAS_TRACE)
            st = write_trace(r, i, o->dir, out, err);
    }
    if (st)
        return st;
    if (o->plots) {
        td_error pe;
        td_error_clear(&pe);
        if (draw(c, r, o->dir, out, &pe) != TD_OK)
            snprintf(out->plot_error, sizeof out->plot_error, "%s", pe.msg);
    } else {
        snprintf(out->plot_error, sizeof out->plot_error, "plots were not asked for (--no-plots)");
    }
    const html_info hi = {.title = o->title, .description = o->description,
                          .plot_error = out->plot_error};
    char path[PATH_MAX_];
    st = text_join_path(path, sizeof path, o->dir, "report.html", err);
    if (!st)
        st = html_report(path, o->dir, c, r, &hi, err);
    if (!st)
        note_file(out, "report.html");
    out->time = now_s() - t0;
    return st;
}
