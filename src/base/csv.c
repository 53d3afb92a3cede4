/* csv_: comma-separated tables in, atomic reports out (see include/tdsim/csv.h).
 * Invariant: a csv_table's cells all point into buf_, which the table owns. */
#include "tdsim/csv.h"
#include "tdsim/text.h"

#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

char *csv_trim(char *s)
{
    while (*s && isspace((unsigned char)*s))
        s++;
    char *e = s + strlen(s);
    while (e > s && isspace((unsigned char)e[-1]))
        *--e = '\0';
    return s;
}

/* Split s at commas in place; returns the number of cells (at most max). */
static size_t split(char *s, char **cells, size_t max)
{
    size_t n = 0;
    char *p = s;
    for (;;) {
        char *c = strchr(p, ',');
        if (c)
            *c = '\0';
        if (n < max)
            cells[n] = csv_trim(p);
        n++;
        if (!c)
            break;
        p = c + 1;
    }
    return n;
}

void csv_free(csv_table *t)
{
    if (!t)
        return;
    free(t->path);
    free(t->header);
    free(t->cells);
    free(t->line);
    free(t->buf_);
    memset(t, 0, sizeof *t);
}

td_status csv_read(const char *path, csv_table *t, td_error *err)
{
    memset(t, 0, sizeof *t);
    /* a regular file only; O_NONBLOCK so that a pipe without a writer cannot block the open */
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0)
        return td_fail(err, TD_ERR_INPUT, "%s: cannot open: %s", path, strerror(errno));
    struct stat sb;
    if (fstat(fd, &sb) != 0 || !S_ISREG(sb.st_mode)) {
        const int dir = S_ISDIR(sb.st_mode);
        close(fd);
        return td_fail(err, TD_ERR_INPUT, "%s: cannot open: %s", path,
                       dir ? strerror(EISDIR) : "not a regular file");
    }
    FILE *f = fdopen(fd, "rb");
    if (!f) {
        close(fd);
        return td_fail(err, TD_ERR_NOMEM, "%s: out of memory", path);
    }
    if (fseek(f, 0, SEEK_END) != 0) {
        fclose(f);
        return td_fail(err, TD_ERR_IO, "%s: cannot seek", path);
    }
    long size = ftell(f);
    rewind(f);
    if (size < 0) {
        fclose(f);
        return td_fail(err, TD_ERR_IO, "%s: cannot size", path);
    }
    t->buf_ = malloc((size_t)size + 1);
    t->path = strdup(path);
    if (!t->buf_ || !t->path) {
        fclose(f);
        csv_free(t);
        return td_fail(err, TD_ERR_NOMEM, "%s: out of memory", path);
    }
    size_t got = fread(t->buf_, 1, (size_t)size, f);
    fclose(f);
    t->buf_[got] = '\0';
    if (memchr(t->buf_, '\0', got)) {
        td_fail(err, TD_ERR_INPUT, "%s: binary data (NUL byte) in a CSV file", path);
        csv_free(t);
        return TD_ERR_INPUT;
    }

    /* Count lines to size the arrays. */
    size_t nlines = 1;
    for (size_t i = 0; i < got; i++)
        if (t->buf_[i] == '\n')
            nlines++;

    size_t cap_rows = nlines;
    char *p = t->buf_;
    int lineno = 0;
    int have_header = 0;
    char **rowcells = NULL;
    while (p && *p) {
        char *nl = strchr(p, '\n');
        if (nl)
            *nl = '\0';
        lineno++;
        char *s = csv_trim(p);
        p = nl ? nl + 1 : NULL;
        if (*s == '\0' || *s == '#')
            continue;
        if (!have_header) {
            size_t n = 1;
            for (const char *c = s; *c; c++)
                n += (*c == ',');
            t->header = calloc(n, sizeof *t->header);
            rowcells = calloc(n, sizeof *rowcells);
            t->cells = calloc(cap_rows * n, sizeof *t->cells);
            t->line = calloc(cap_rows, sizeof *t->line);
            if (!t->header || !rowcells || !t->cells || !t->line) {
                free(rowcells);
                csv_free(t);
                return td_fail(err, TD_ERR_NOMEM, "%s: out of memory", path);
            }
            split(s, t->header, n);
            t->ncols = n;
            for (size_t k = 0; k < n; k++) {
                if (t->header[k][0] == '\0') {
                    free(rowcells);
                    td_fail(err, TD_ERR_INPUT, "%s:%d: empty column name in header", path, lineno);
                    csv_free(t);
                    return TD_ERR_INPUT;
                }
                for (size_t j = 0; j < k; j++)
                    if (strcmp(t->header[j], t->header[k]) == 0) {
                        char q[256];
                        free(rowcells);
                        td_fail(err, TD_ERR_INPUT, "%s:%d: column '%s' appears twice", path, lineno,
                                text_escape(q, sizeof q, t->header[k]));
                        csv_free(t);
                        return TD_ERR_INPUT;
                    }
            }
            have_header = 1;
            continue;
        }
        size_t n = split(s, rowcells, t->ncols);
        if (n != t->ncols) {
            free(rowcells);
            td_fail(err, TD_ERR_INPUT, "%s:%d: %zu cells, header has %zu columns", path, lineno, n,
                    t->ncols);
            csv_free(t);
            return TD_ERR_INPUT;
        }
        memcpy(t->cells + t->nrows * t->ncols, rowcells, n * sizeof *rowcells);
        t->line[t->nrows] = lineno;
        t->nrows++;
    }
    free(rowcells);
    if (!have_header) {
        td_fail(err, TD_ERR_INPUT, "%s: no header line", path);
        csv_free(t);
        return TD_ERR_INPUT;
    }
    return TD_OK;
}

int csv_col(const csv_table *t, const char *name)
{
    for (size_t k = 0; k < t->ncols; k++)
        if (strcmp(t->header[k], name) == 0)
            return (int)k;
    return -1;
}

td_status csv_require_col(const csv_table *t, const char *name, int *col, td_error *err)
{
    *col = csv_col(t, name);
    if (*col < 0)
        return td_fail(err, TD_ERR_INPUT, "%s: missing column '%s'", t->path, name);
    return TD_OK;
}

const char *csv_cell(const csv_table *t, size_t row, int col)
{
    return t->cells[row * t->ncols + (size_t)col];
}

int csv_parse_double(const char *s, double *v)
{
    if (!s || !*s)
        return -1;
    char *end;
    errno = 0;
    double x = strtod(s, &end);
    if (end == s || errno == ERANGE)
        return -1;
    while (*end && isspace((unsigned char)*end))
        end++;
    if (*end != '\0' || !isfinite(x))
        return -1;
    *v = x;
    return 0;
}

td_status csv_double(const csv_table *t, size_t row, int col, double *v, td_error *err)
{
    const char *s = csv_cell(t, row, col);
    char qc[128], q[256]; /* column name and cell as quoted: control bytes escaped */
    if (csv_parse_double(s, v) != 0)
        return td_fail(err, TD_ERR_INPUT, "%s:%d: column '%s': '%s' is not a finite number", t->path,
                       t->line[row], text_escape(qc, sizeof qc, t->header[col]),
                       text_escape(q, sizeof q, s));
    return TD_OK;
}

td_status csv_writer_open(csv_writer *w, const char *path, td_error *err)
{
    memset(w, 0, sizeof *w);
    if (strlen(path) >= sizeof w->path)
        return td_fail(err, TD_ERR_IO, "%s: path too long", path);
    snprintf(w->path, sizeof w->path, "%s", path);
    snprintf(w->tmp, sizeof w->tmp, "%s.tmp.%ld", path, (long)getpid());
    w->f = fopen(w->tmp, "w");
    if (!w->f)
        return td_fail(err, TD_ERR_IO, "%s: cannot create: %s", w->tmp, strerror(errno));
    return TD_OK;
}

td_status csv_writer_open_in(csv_writer *w, const char *dir, const char *name, td_error *err)
{
    char path[sizeof w->path];
    memset(w, 0, sizeof *w);
    const td_status st = text_join_path(path, sizeof path, dir, name, err);
    return st ? st : csv_writer_open(w, path, err);
}

void csv_put_str(csv_writer *w, const char *s)
{
    if (!w->f)
        return;
    if (w->col++ > 0)
        fputc(',', w->f);
    fputs(s, w->f);
}

void csv_put_num(csv_writer *w, double v, int digits)
{
    if (!w->f)
        return;
    if (w->col++ > 0)
        fputc(',', w->f);
    if (isnan(v))
        fputs("nan", w->f);
    else
        fprintf(w->f, "%.*g", digits, v);
}

void csv_end_row(csv_writer *w)
{
    if (!w->f)
        return;
    fputc('\n', w->f);
    w->col = 0;
}

td_status csv_writer_commit(csv_writer *w, td_error *err)
{
    if (!w->f)
        return td_fail(err, TD_ERR_IO, "%s: writer not open", w->path);
    int bad = ferror(w->f);
    if (fflush(w->f) != 0)
        bad = 1;
    if (!bad && fsync(fileno(w->f)) != 0)
        bad = 1;
    if (fclose(w->f) != 0)
        bad = 1;
    w->f = NULL;
    if (bad) {
        remove(w->tmp);
        return td_fail(err, TD_ERR_IO, "%s: write failed: %s", w->path, strerror(errno));
    }
    if (rename(w->tmp, w->path) != 0) {
        int e = errno;
        remove(w->tmp);
        return td_fail(err, TD_ERR_IO, "%s: cannot rename from %s: %s", w->path, w->tmp,
                       strerror(e));
    }
    return TD_OK;
}

void csv_writer_abort(csv_writer *w)
{
    if (w->f) {
        fclose(w->f);
        w->f = NULL;
        remove(w->tmp);
    }
}

td_status csv_write_text_atomic(const char *path, const char *text, td_error *err)
{
    csv_writer w;
    td_status st = csv_writer_open(&w, path, err);
    if (st)
        return st;
    fputs(text, w.f);
    return csv_writer_commit(&w, err);
}
