/* html_: the self-contained report page (see include/tdsim/html.h).
 * Invariant: every text that comes from the case or its files passes through esc(); the page
 * references nothing outside itself. */
#include "tdsim/html.h"
#include "tdsim/text.h"
#include "tdsim/cmpout.h"
#include "tdsim/csv.h"
#include "tdsim/units.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define IMAGE_MAX (64u << 20) /* a figure larger than this is not embedded */
#define HEADLINE_ROWS 15      /* entries in the headline table; the rest folded below it */

void html_esc(text_buf *b, const char *t)
{
    for (const unsigned char *p = (const unsigned char *)(t ? t : ""); *p; p++) {
        switch (*p) {
        case '&': text_printf(b, "&amp;"); break;
        case '<': text_printf(b, "&lt;"); break;
        case '>': text_printf(b, "&gt;"); break;
        case '"': text_printf(b, "&quot;"); break;
        case '\'': text_printf(b, "&#39;"); break;
        default:
            if (*p >= 0x20 && *p != 0x7f) {
                text_reserve(b, 1);
                if (!b->oom) {
                    b->s[b->len++] = (char)*p;
                    b->s[b->len] = '\0';
                }
            }
        }
    }
}

/* A number for a table cell ("" for NaN). */
static void num(text_buf *b, double v, int digits)
{
    if (isnan(v))
        text_printf(b, "<td></td>");
    else
        text_printf(b, "<td class=\"n\">%.*g</td>", digits, v);
}

size_t html_base64(const unsigned char *in, size_t n, char *o)
{
    static const char tab[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    size_t k = 0;
    for (size_t i = 0; i < n; i += 3) {
        const unsigned v = (unsigned)in[i] << 16 | (i + 1 < n ? (unsigned)in[i + 1] << 8 : 0) |
                           (i + 2 < n ? in[i + 2] : 0);
        o[k++] = tab[v >> 18 & 63];
        o[k++] = tab[v >> 12 & 63];
        o[k++] = i + 1 < n ? tab[v >> 6 & 63] : '=';
        o[k++] = i + 2 < n ? tab[v & 63] : '=';
    }
    o[k] = '\0';
    return k;
}

void html_image(text_buf *b, const char *dir, const char *name, const char *alt)
{
    char path[1400];
    if (text_join_path(path, sizeof path, dir, name, NULL))
        return; /* a path that does not fit names no figure of ours */
    struct stat st;
    if (stat(path, &st) != 0 || !S_ISREG(st.st_mode) || st.st_size <= 0 ||
        (unsigned long long)st.st_size > IMAGE_MAX)
        return;
    FILE *f = fopen(path, "rb");
    if (!f)
        return;
    const size_t n = (size_t)st.st_size;
    unsigned char *data = malloc(n);
    const size_t got = data ? fread(data, 1, n, f) : 0;
    fclose(f);
    if (got == n) {
        text_reserve(b, 4 * (n / 3 + 1) + 256);
        if (!b->oom) {
            text_printf(b, "<p><img alt=\"");
            html_esc(b, alt);
            text_printf(b, "\" src=\"data:image/png;base64,");
            text_reserve(b, 4 * (n / 3 + 1) + 1);
            if (!b->oom)
                b->len += html_base64(data, n, b->s + b->len);
            text_printf(b, "\"></p>\n");
        }
    }
    free(data);
}

static const char *const kind_names[] = {"trace", "cycles", "points"};

static void entry_row(text_buf *b, const cmp *c, const cmp_result *r, const cmp_entry *e, int rank,
                      const char *cls)
{
    text_printf(b, "<tr%s>", cls);
    if (rank > 0)
        text_printf(b, "<td class=\"n\">%d</td>", rank);
    text_printf(b, "<td><a href=\"#m-");
    html_esc(b, r->m[e->meas].name);
    text_printf(b, "\">");
    html_esc(b, r->m[e->meas].name);
    text_printf(b, "</a></td><td>");
    html_esc(b, e->channel);
    text_printf(b, "</td><td>");
    html_esc(b, e->window);
    text_printf(b, "</td>");
    if (rank > 0)
        num(b, e->share_pct, 3);
    text_printf(b, "<td class=\"n\">%zu</td>", e->n);
    num(b, e->bias, 4);
    num(b, e->rmse, 4);
    num(b, e->nrmse_pct, 3);
    num(b, e->max_abs_error, 4);
    text_printf(b, "<td>");
    html_esc(b, e->at_text);
    text_printf(b, "</td>");
    num(b, e->chi2_dof, 4);
    text_printf(b, "</tr>\n");
    (void)c;
}

void html_head(text_buf *b, const char *command, const char *title)
{
    text_printf(b, "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>tdsim "
           "%s: ", command);
    html_esc(b, title);
    text_printf(b, "</title>\n<style>\n"
           "body{font-family:sans-serif;margin:1.5em auto;max-width:1650px;color:#222;"
           "background:#fff}\n"
           "h1{font-size:1.6em}h2{margin-top:1.6em;border-bottom:1px solid #ccc}\n"
           "table{border-collapse:collapse;margin:0.6em 0}td,th{border:1px solid #ccc;"
           "padding:3px 8px}th{background:#eef2f7;text-align:left}\n"
           "td.n{text-align:right;font-variant-numeric:tabular-nums}\n"
           "tr.worst td{background:#fde2e1}img{max-width:100%%;border:1px solid #ddd}\n"
           ".note{color:#555}\n</style>\n"
           "<script>\nwindow.addEventListener('load', function () {\n"
           "  var im = document.images, ok = 0;\n"
           "  for (var i = 0; i < im.length; i++) if (im[i].complete && im[i].naturalWidth > 0) "
           "ok++;\n"
           "  document.title = document.title + ' [images ' + ok + '/' + im.length + ']';\n"
           "  var s = document.getElementById('images');\n"
           "  if (s) s.textContent = ok + ' of ' + im.length + ' figures shown.';\n"
           "});\n</script>\n</head>\n<body>\n");
}

static const char *const entry_head =
    "<th>measurement</th><th>channel</th><th>window</th>";
static const char *const entry_tail =
    "<th>n</th><th>bias</th><th>RMSE</th><th>NRMSE %</th><th>max |error|</th><th>at</th>"
    "<th>&chi;&sup2;/dof</th></tr>\n";

/* The page's opening: title, totals and the headline table "where it fails". */
static void headline(text_buf *b, const cmp *c, const cmp_result *r, const html_info *info)
{
    text_printf(b, "<h1>Where the model fails: ");
    html_esc(b, info->title);
    text_printf(b, "</h1>\n");
    if (info->description && info->description[0]) {
        text_printf(b, "<p>");
        html_esc(b, info->description);
        text_printf(b, "</p>\n");
    }
    text_printf(b, "<p>%d measurement%s, %d model run%s, %zu compared values", r->nmeas,
        r->nmeas == 1 ? "" : "s", r->runs, r->runs == 1 ? "" : "s", r->nres);
    if (r->n_sigma)
        text_printf(b, "; &chi;&sup2; = %.6g over %zu values with a stated noise, &chi;&sup2;/dof = "
               "%.4g", r->chi2, r->n_sigma, r->chi2_dof);
    else
        text_printf(b, "; no noise (sigma) stated, so no &chi;&sup2;");
    text_printf(b, ". <span id=\"images\" class=\"note\"></span></p>\n");
    if (info->plot_error && info->plot_error[0]) {
        text_printf(b, "<p class=\"note\">No figures: ");
        html_esc(b, info->plot_error);
        text_printf(b, "</p>\n");
    }
    text_printf(b, "<h2>Where it fails</h2>\n<p class=\"note\">Each channel and window of each "
           "measurement by its share of the error, worst first: the share of "
           "&Sigma; w (r/&sigma;)&sup2; (a value without a stated &sigma; counts as if "
           "&sigma; were 1 %% of its NRMSE scale).</p>\n<table><tr><th>rank</th>%s<th>share %%</th>%s",
        entry_head, entry_tail);
    for (size_t k = 0; k < r->nrank && k < HEADLINE_ROWS; k++) /* the worst three stand out */
        entry_row(b, c, r, &r->ent[r->rank[k]], (int)k + 1, k < 3 ? " class=\"worst\"" : "");
    text_printf(b, "</table>\n");
    if (r->nrank > HEADLINE_ROWS) {
        text_printf(b, "<details><summary>the other %zu entries</summary>\n<table><tr><th>rank</th>%s"
               "<th>share %%</th>%s", r->nrank - HEADLINE_ROWS, entry_head, entry_tail);
        for (size_t k = HEADLINE_ROWS; k < r->nrank; k++)
            entry_row(b, c, r, &r->ent[r->rank[k]], (int)k + 1, "");
        text_printf(b, "</table></details>\n");
    }
}

/* Measurement i: its heading, figure, entries and features. */
static void section(text_buf *b, const char *dir, const cmp *c, const cmp_result *r, int i)
{
    const meas_data *d = cmp_data(c, i);
    const meas_params *p = cmp_params(c, i);
    text_printf(b, "<h2 id=\"m-");
    html_esc(b, r->m[i].name);
    text_printf(b, "\">");
    html_esc(b, r->m[i].name);
    text_printf(b, " <small>(%s, ", kind_names[r->m[i].kind]);
    html_esc(b, d->file);
    text_printf(b, ")</small></h2>\n");
    if (p->description[0]) {
        text_printf(b, "<p>");
        html_esc(b, p->description);
        text_printf(b, "</p>\n");
    }
    if (r->m[i].kind == MEAS_TRACE) {
        const cmp_trace_out *t = &r->m[i].tr;
        text_printf(b, "<p class=\"note\">Cylinder %d, %d cycles of %d samples (%.4g deg); TDC shift "
               "%.4g deg (%s); pegging offset %.4g bar.</p>\n",
            p->cylinder, t->meas.ncycles, t->meas.n, t->meas.step / TD_DEG,
            t->meas.tdc_shift / TD_DEG, t->meas.tdc_found ? "found" : "given",
            t->meas.peg_offset / TD_BAR);
    } else {
        text_printf(b, "<p class=\"note\">%zu %s.</p>\n", r->m[i].nrows,
            r->m[i].kind == MEAS_POINTS ? "operating points" : "cycles");
    }
    char fig[CMPOUT_NAME_MAX];
    cmpout_figure(r, i, fig, sizeof fig);
    html_image(b, dir, fig, fig);
    text_printf(b, "<table><tr>%s%s", entry_head, entry_tail);
    for (size_t k = 0; k < r->nent; k++)
        if (r->ent[k].meas == i)
            entry_row(b, c, r, &r->ent[k], 0, "");
    text_printf(b, "</table>\n<table><tr><th>feature</th><th>measured</th><th>model</th>"
           "<th>difference</th></tr>\n");
    for (size_t k = 0; k < r->nfeat; k++) {
        const cmp_feature *f = &r->feat[k];
        if (f->meas != i)
            continue;
        text_printf(b, "<tr><td>");
        html_esc(b, f->name);
        text_printf(b, "</td>");
        num(b, f->measured, 6);
        num(b, f->model, 6);
        num(b, f->difference, 4);
        text_printf(b, "</tr>\n");
    }
    text_printf(b, "</table>\n");
}

td_status html_report(const char *path, const char *dir, const cmp *c, const cmp_result *r,
                      const html_info *info, td_error *err)
{
    text_buf b = {0};
    html_head(&b, "compare", info->title);
    headline(&b, c, r, info);
    for (int i = 0; i < r->nmeas; i++)
        section(&b, dir, c, r, i);
    text_printf(&b, "<p class=\"note\">Written by tdsim compare. The numbers are in compare.csv, "
            "features.csv and residuals_NAME.csv beside this page.</p>\n</body></html>\n");
    if (b.oom) {
        free(b.s);
        return td_fail(err, TD_ERR_NOMEM, "out of memory writing the report page");
    }
    td_status st = csv_write_text_atomic(path, b.s, err);
    free(b.s);
    return st;
}
