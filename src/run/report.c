/* report_: CSV report files (see include/tdsim/report.h).  Column names, units and digits come
 * from the column table of record_.
 * Invariant: a report file exists under its name only when complete (temporary name + rename). */
#include "tdsim/text.h"
#include "tdsim/report.h"
#include "tdsim/units.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* The cells of cycles.csv's header (the row is not ended). */
static void cycles_header_cells(csv_writer *w, int n_cyl)
{
    size_t n;
    const record_col *cols = record_columns(RECORD_CYCLE, &n);
    csv_put_str(w, "cycle");
    for (size_t i = 0; i < n; i++)
        if (!cols[i].get_cyl)
            csv_put_str(w, cols[i].name);
    for (int k = 0; k < n_cyl; k++)
        for (size_t i = 0; i < n; i++)
            if (cols[i].get_cyl) {
                char buf[96];
                record_col_name(&cols[i], k, buf, sizeof buf);
                csv_put_str(w, buf);
            }
}

void report_cycles_header(csv_writer *w, int n_cyl)
{
    cycles_header_cells(w, n_cyl);
    csv_end_row(w);
}

/* The cells of one cycles.csv row (the row is not ended). */
static void cycles_row_cells(csv_writer *w, const record_cycle *c)
{
    size_t n;
    const record_col *cols = record_columns(RECORD_CYCLE, &n);
    char buf[32];
    snprintf(buf, sizeof buf, "%d", c->cycle);
    csv_put_str(w, buf);
    for (size_t i = 0; i < n; i++)
        if (!cols[i].get_cyl)
            csv_put_num(w, cols[i].get(c), cols[i].digits);
    for (int k = 0; k < c->n_cyl; k++)
        for (size_t i = 0; i < n; i++)
            if (cols[i].get_cyl)
                csv_put_num(w, cols[i].get_cyl(&c->cyl[k]), cols[i].digits);
}

void report_cycles_row(csv_writer *w, const record_cycle *c)
{
    cycles_row_cells(w, c);
    csv_end_row(w);
}

td_status report_summary(const char *path, const record_summary *s, td_error *err)
{
    csv_writer w;
    td_status st = csv_writer_open(&w, path, err);
    if (st)
        return st;
    size_t n;
    const record_col *cols = record_columns(RECORD_SUMMARY, &n);
    for (size_t i = 0; i < n; i++)
        csv_put_str(&w, cols[i].name);
    csv_end_row(&w);
    for (size_t i = 0; i < n; i++) {
        if (cols[i].text)
            csv_put_str(&w, cols[i].text(s));
        else
            csv_put_num(&w, cols[i].get_sum(s), cols[i].digits);
    }
    csv_end_row(&w);
    return csv_writer_commit(&w, err);
}

td_status report_steady(const char *path, const record_cycle *c, const record_summary *s,
                        td_error *err)
{
    csv_writer w;
    td_status st = csv_writer_open(&w, path, err);
    if (st)
        return st;
    static const char *const extra[] = {"steady_cycle_evals", "steady_residual",
                                        "governor_a5_mm_per_rad2"};
    const record_col *xc[3];
    for (int i = 0; i < 3; i++) {
        int cyl;
        xc[i] = record_find(RECORD_SUMMARY, extra[i], 0, &cyl);
    }
    cycles_header_cells(&w, c->n_cyl);
    for (int i = 0; i < 3; i++)
        csv_put_str(&w, xc[i]->name);
    csv_end_row(&w);
    cycles_row_cells(&w, c);
    for (int i = 0; i < 3; i++)
        csv_put_num(&w, xc[i]->get_sum(s), xc[i]->digits);
    csv_end_row(&w);
    return csv_writer_commit(&w, err);
}

/* ---------------------------------------------------------------- traces */

static const char *const trace_base[] = {"p_bar",       "T_K",         "V_m3",
                                        "m_kg",        "hrr_J_deg",   "qwall_J_deg",
                                        "friction_Nm", "fuel_unprepared_mg", "fuel_prepared_mg"};
static const char *const trace_pc[] = {"p_pc_bar", "T_pc_K", "fuel_unprepared_pc_mg",
                                       "fuel_prepared_pc_mg", "throat_flow_kg_s"};

static void trace_name(csv_writer *w, const char *base, int n_cyl, int k)
{
    char buf[64];
    if (n_cyl == 1)
        snprintf(buf, sizeof buf, "%s", base);
    else
        snprintf(buf, sizeof buf, "%s_cyl%d", base, k + 1);
    csv_put_str(w, buf);
}

void report_traces_header(csv_writer *w, int n_cyl, int idi)
{
    csv_put_str(w, "cycle");
    csv_put_str(w, "angle_deg");
    csv_put_str(w, "speed_rpm");
    for (int k = 0; k < n_cyl; k++) {
        for (size_t i = 0; i < sizeof trace_base / sizeof trace_base[0]; i++)
            trace_name(w, trace_base[i], n_cyl, k);
        if (idi)
            for (size_t i = 0; i < sizeof trace_pc / sizeof trace_pc[0]; i++)
                trace_name(w, trace_pc[i], n_cyl, k);
    }
    csv_end_row(w);
}

void report_traces_row(csv_writer *w, const record_sample *s)
{
    const engine_model *m = s->m;
    const engine_ws *ws = s->ws;
    char buf[32];
    snprintf(buf, sizeof buf, "%d", s->cycle + 1); /* numbered like cycles.csv */
    csv_put_str(w, buf);
    csv_put_num(w, (s->phi - 4 * TD_PI * s->cycle) / TD_DEG, 7);
    csv_put_num(w, ws->omega / TD_RPM, 7);
    const double per_deg = TD_DEG / ws->omega; /* s per degree */
    for (int k = 0; k < m->n_cyl; k++) {
        const cyl_out *o = &ws->co[k];
        const double *yc = s->y + m->iy_cyl[k];
        csv_put_num(w, o->p_mc / TD_BAR, 6);
        csv_put_num(w, o->T_mc, 6);
        csv_put_num(w, o->V_mc, 6);
        csv_put_num(w, yc[CYL_M_MC], 6);
        csv_put_num(w, m->db->lhv * o->burn * per_deg, 6);
        csv_put_num(w, o->qdot_wall * per_deg, 6);
        csv_put_num(w, o->torque_fric, 6);
        csv_put_num(w, yc[CYL_U_MC] / TD_MG, 6);
        csv_put_num(w, yc[CYL_X_MC] / TD_MG, 6);
        if (m->idi) {
            csv_put_num(w, o->p_pc / TD_BAR, 6);
            csv_put_num(w, o->T_pc, 6);
            csv_put_num(w, yc[CYL_U_PC] / TD_MG, 6);
            csv_put_num(w, yc[CYL_X_PC] / TD_MG, 6);
            csv_put_num(w, o->mdot_th, 6);
        }
    }
    csv_end_row(w);
}

/* ---------------------------------------------------------------- directories */

td_status report_mkdir(const char *path, td_error *err)
{
    char buf[1024];
    if (!path[0])
        return td_fail(err, TD_ERR_INPUT, "empty output directory name");
    if (strlen(path) >= sizeof buf)
        return td_fail(err, TD_ERR_IO, "%s: path too long", path);
    snprintf(buf, sizeof buf, "%s", path);
    for (char *p = buf + 1; *p; p++) {
        if (*p != '/')
            continue;
        *p = '\0';
        if (mkdir(buf, 0777) != 0 && errno != EEXIST)
            return td_fail(err, TD_ERR_IO, "%s: cannot create directory: %s", buf, strerror(errno));
        *p = '/';
    }
    if (mkdir(buf, 0777) != 0 && errno != EEXIST)
        return td_fail(err, TD_ERR_IO, "%s: cannot create directory: %s", buf, strerror(errno));
    struct stat sb;
    if (stat(buf, &sb) != 0 || !S_ISDIR(sb.st_mode))
        return td_fail(err, TD_ERR_IO, "%s: not a directory", buf);
    return TD_OK;
}

td_status report_remove(const char *dir, const char *name, td_error *err)
{
    char path[1200];
    td_status st = text_join_path(path, sizeof path, dir, name, err);
    if (st)
        return st;
    if (unlink(path) != 0 && errno != ENOENT)
        return td_fail(err, TD_ERR_IO, "%s: cannot remove the earlier report: %s", path,
                       strerror(errno));
    return TD_OK;
}

/* ---------------------------------------------------------------- the writer */

struct report_writer {
    char dir[1024];
    csv_writer cycles, traces;
    int traces_open;
    /* tentative samples of the cycle being traced and of the one before (kept in memory until
     * the run says which cycle is the last) */
    FILE *cur;
    char *cur_buf, *prev_buf;
    size_t cur_len, prev_len;
    int cur_row, prev_row;
};

td_status report_writer_open(const char *dir, int n_cyl, int idi, int traces, report_writer **out,
                             td_error *err)
{
    *out = NULL;
    td_status st = report_mkdir(dir, err);
    if (st)
        return st;
    report_writer *w = calloc(1, sizeof *w);
    if (!w)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    snprintf(w->dir, sizeof w->dir, "%s", dir);
    w->cur_row = w->prev_row = -1;
    char path[1200];
    snprintf(path, sizeof path, "%s/cycles.csv", dir);
    if ((st = csv_writer_open(&w->cycles, path, err))) {
        free(w);
        return st;
    }
    report_cycles_header(&w->cycles, n_cyl);
    if (traces) {
        snprintf(path, sizeof path, "%s/traces.csv", dir);
        if ((st = csv_writer_open(&w->traces, path, err))) {
            csv_writer_abort(&w->cycles);
            free(w);
            return st;
        }
        w->traces_open = 1;
        report_traces_header(&w->traces, n_cyl, idi);
    }
    *out = w;
    return TD_OK;
}

static td_status on_cycle(void *ctx, const record_cycle *row, td_error *err)
{
    (void)err;
    report_writer *w = ctx;
    report_cycles_row(&w->cycles, row);
    return TD_OK;
}

static td_status on_sample(void *ctx, const record_sample *s, td_error *err)
{
    report_writer *w = ctx;
    if (!w->traces_open)
        return TD_OK;
    if (!s->tentative) {
        report_traces_row(&w->traces, s);
        return TD_OK;
    }
    if (!w->cur || w->cur_row != s->cycle) {
        if (w->cur) { /* the previous cycle is complete: keep it */
            fclose(w->cur);
            w->cur = NULL;
            free(w->prev_buf);
            w->prev_buf = w->cur_buf;
            w->prev_len = w->cur_len;
            w->prev_row = w->cur_row;
            w->cur_buf = NULL;
            w->cur_len = 0;
        }
        w->cur = open_memstream(&w->cur_buf, &w->cur_len);
        if (!w->cur)
            return td_fail(err, TD_ERR_NOMEM, "cannot buffer the trace");
        w->cur_row = s->cycle;
    }
    csv_writer mem = {.f = w->cur};
    report_traces_row(&mem, s);
    return TD_OK;
}

record_observer report_writer_observer(report_writer *w)
{
    return (record_observer){.ctx = w, .cycle = on_cycle, .sample = on_sample};
}

static void free_buffers(report_writer *w)
{
    if (w->cur)
        fclose(w->cur);
    free(w->cur_buf);
    free(w->prev_buf);
}

td_status report_writer_commit(report_writer *w, int last_row, const record_summary *s,
                               td_error *err)
{
    td_status st = TD_OK;
    if (w->cur) {
        fclose(w->cur);
        w->cur = NULL;
    }
    if (w->traces_open) {
        const char *buf = NULL;
        size_t len = 0;
        if (w->cur_buf && w->cur_row == last_row)
            buf = w->cur_buf, len = w->cur_len;
        else if (w->prev_buf && w->prev_row == last_row)
            buf = w->prev_buf, len = w->prev_len;
        if (buf)
            fwrite(buf, 1, len, w->traces.f);
        w->traces_open = 0;
        st = csv_writer_commit(&w->traces, err);
    }
    if (st)
        csv_writer_abort(&w->cycles);
    else
        st = csv_writer_commit(&w->cycles, err);
    if (!st) {
        char path[1200];
        snprintf(path, sizeof path, "%s/summary.csv", w->dir);
        st = report_summary(path, s, err);
    }
    free_buffers(w);
    free(w);
    return st;
}

void report_writer_abort(report_writer *w)
{
    if (!w)
        return;
    if (w->traces_open)
        csv_writer_abort(&w->traces);
    csv_writer_abort(&w->cycles);
    free_buffers(w);
    free(w);
}
