/* table_: text tables separated by commas, tabs or blanks, with an optional header (see
 * include/tdsim/table.h).
 * Invariant: a table's cell texts all lie in buf_, which it owns; cells[i] and v[i] describe the
 * same cell; on failure nothing stays allocated. */
#include "tdsim/table.h"
#include "tdsim/text.h"

#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define QUOTE_MAX 160 /* longest quotation of file content in a message */

int table_parse_number(const char *s, double *v)
{
    if (!text_is_decimal(s))
        return 0;
    char *end;
    errno = 0;
    const double x = strtod(s, &end);
    if (*end != '\0' || !isfinite(x))
        return 0;
    *v = x;
    return 1;
}

void table_free(table *t)
{
    if (!t)
        return;
    free(t->path);
    free(t->header);
    free(t->cells);
    free(t->v);
    free(t->line);
    free(t->buf_);
    memset(t, 0, sizeof *t);
}

int table_col(const table *t, const char *name)
{
    if (!t->header)
        return -1;
    for (size_t i = 0; i < t->ncols; i++)
        if (strcmp(t->header[i], name) == 0)
            return (int)i;
    return -1;
}

const char *table_text(const table *t, size_t row, size_t col)
{
    return t->cells[row * t->ncols + col];
}

double table_value(const table *t, size_t row, size_t col)
{
    return t->v[row * t->ncols + col];
}

/* --- reading ------------------------------------------------------------------------------ */

/* What is being read: the growing text and the cell offsets into it. */
typedef struct reader {
    table *t;
    const char *shown;   /* the path as quoted in messages */
    FILE *f;
    int lineno;
    char line[TABLE_LINE_MAX + 2];
    size_t *off;         /* offsets of every cell's text in t->buf_ (header first) */
    size_t noff, capoff;
    size_t first_cells;  /* cells of the first row */
    int *lines;
    size_t nlines, caplines;
} reader;

/* Append n bytes and a terminator to the table's text; returns the offset or SIZE_MAX. */
static size_t put_text(table *t, const char *s, size_t n)
{
    if (t->nbuf_ + n + 1 > t->capbuf_) {
        size_t cap = t->capbuf_ ? t->capbuf_ : 65536;
        while (cap < t->nbuf_ + n + 1)
            cap *= 2;
        char *b = realloc(t->buf_, cap);
        if (!b)
            return SIZE_MAX;
        t->buf_ = b;
        t->capbuf_ = cap;
    }
    const size_t at = t->nbuf_;
    memcpy(t->buf_ + at, s, n);
    t->buf_[at + n] = '\0';
    t->nbuf_ += n + 1;
    return at;
}

static int push_off(reader *r, size_t off)
{
    if (r->noff == r->capoff) {
        size_t cap = r->capoff ? 2 * r->capoff : 4096;
        size_t *g = realloc(r->off, cap * sizeof *g);
        if (!g)
            return -1;
        r->off = g;
        r->capoff = cap;
    }
    r->off[r->noff++] = off;
    return 0;
}

static int push_line(reader *r, int line)
{
    if (r->nlines == r->caplines) {
        size_t cap = r->caplines ? 2 * r->caplines : 1024;
        int *g = realloc(r->lines, cap * sizeof *g);
        if (!g)
            return -1;
        r->lines = g;
        r->caplines = cap;
    }
    r->lines[r->nlines++] = line;
    return 0;
}

/* What next_line found. */
enum { LINE_EOF = 0, LINE_OK = 1, LINE_READ_ERROR = -1, LINE_TOO_LONG = -2, LINE_NUL = -3 };

/* The next physical line into r->line without its end; never reads more than the limit. */
static int next_line(reader *r, size_t *len_out)
{
    size_t len = 0;
    int ch;
    int any = 0;
    while ((ch = getc(r->f)) != EOF && ch != '\n') {
        any = 1;
        if (ch == '\0') {
            r->lineno++;
            return LINE_NUL;
        }
        if (len > TABLE_LINE_MAX) {
            r->lineno++;
            return LINE_TOO_LONG;
        }
        r->line[len++] = (char)ch;
    }
    if (ch == EOF && ferror(r->f))
        return LINE_READ_ERROR;
    if (ch == EOF && !any)
        return LINE_EOF;
    r->lineno++;
    while (len > 0 && r->line[len - 1] == '\r')
        len--;
    if (len > TABLE_LINE_MAX)
        return LINE_TOO_LONG;
    r->line[len] = '\0';
    *len_out = len;
    return LINE_OK;
}

/* The separator of a first row: ',' or '\t' if it has one, else ' ' (runs of blanks). */
static char separator_of(const char *s)
{
    if (strchr(s, ','))
        return ',';
    if (strchr(s, '\t'))
        return '\t';
    return ' ';
}

/* Split the line at the table's separator, appending the trimmed cells; returns the count, or
 * -1 when out of memory, -2 for too many cells. */
static long split_line(reader *r, char *s)
{
    table *t = r->t;
    long n = 0;
    char *p = s;
    for (;;) {
        while (*p == ' ' || *p == '\t')
            p++;
        char *end;
        if (t->sep == ' ') {
            if (!*p)
                break;
            end = p + strcspn(p, " \t");
        } else {
            end = p + strcspn(p, t->sep == ',' ? "," : "\t");
        }
        const char next = *end;
        char *e = end;
        while (e > p && (e[-1] == ' ' || e[-1] == '\t'))
            e--;
        if (n >= TABLE_COLS_MAX)
            return -2;
        size_t at = put_text(t, p, (size_t)(e - p));
        if (at == SIZE_MAX || push_off(r, at) != 0)
            return -1;
        n++;
        if (!next)
            break;
        p = end + 1;
        if (t->sep != ' ' && !*p) { /* a trailing separator: one more, empty cell */
            at = put_text(t, "", 0);
            if (at == SIZE_MAX || push_off(r, at) != 0)
                return -1;
            n++;
            break;
        }
    }
    return n;
}

/* Read every row; the first decides the separator and whether it is a header. */
static td_status read_rows(reader *r, td_error *err)
{
    table *t = r->t;
    for (;;) {
        size_t len = 0;
        const int got = next_line(r, &len);
        if (got == LINE_EOF)
            return TD_OK;
        if (got == LINE_READ_ERROR)
            return td_fail(err, TD_ERR_IO, "%s: read error: %s", r->shown, strerror(errno));
        if (got == LINE_TOO_LONG)
            return td_fail(err, TD_ERR_INPUT, "%s:%d: line longer than %d characters", r->shown,
                           r->lineno, TABLE_LINE_MAX);
        if (got == LINE_NUL)
            return td_fail(err, TD_ERR_INPUT, "%s:%d: NUL byte in the line (is this a binary "
                           "file?)", r->shown, r->lineno);
        char *s = r->line;
        if (r->lineno == 1 && len >= 3 && (unsigned char)s[0] == 0xEF &&
            (unsigned char)s[1] == 0xBB && (unsigned char)s[2] == 0xBF)
            s += 3; /* a UTF-8 byte order mark */
        const char *q = s;
        while (*q == ' ' || *q == '\t')
            q++;
        if (*q == '\0' || *q == '#')
            continue;
        for (const char *c = q; *c; c++)
            if (((unsigned char)*c < 0x20 && *c != '\t') || *c == 0x7f) {
                char quoted[QUOTE_MAX];
                return td_fail(err, TD_ERR_INPUT, "%s:%d: control character in the line: '%s'",
                               r->shown, r->lineno, text_escape(quoted, sizeof quoted, q));
            }
        if (r->first_cells == 0)
            t->sep = separator_of(q);
        const long n = split_line(r, s);
        if (n == -1)
            return td_fail(err, TD_ERR_NOMEM, "out of memory");
        if (n == -2)
            return td_fail(err, TD_ERR_INPUT, "%s:%d: more than %d cells in a row", r->shown,
                           r->lineno, TABLE_COLS_MAX);
        if (r->first_cells == 0) {
            r->first_cells = (size_t)n;
        } else if ((size_t)n != r->first_cells) {
            return td_fail(err, TD_ERR_INPUT, "%s:%d: %ld cell%s, but the first row (line %d) "
                           "has %zu", r->shown, r->lineno, n, n == 1 ? "" : "s", r->lines[0],
                           r->first_cells);
        }
        if (r->nlines >= TABLE_ROWS_MAX + 1)
            return td_fail(err, TD_ERR_INPUT, "%s:%d: more than %d rows", r->shown, r->lineno,
                           TABLE_ROWS_MAX);
        if (push_line(r, r->lineno) != 0)
            return td_fail(err, TD_ERR_NOMEM, "out of memory");
    }
}

/* Turn the offsets into the table's arrays: the header (if the first row is one) and rows. */
static td_status finish(reader *r, td_error *err)
{
    table *t = r->t;
    t->ncols = r->first_cells;
    if (r->nlines == 0 || t->ncols == 0)
        return td_fail(err, TD_ERR_INPUT, "%s: no rows (an empty table)", r->shown);
    int header = 0; /* a header: the first row has a cell that is text, not a number */
    for (size_t k = 0; k < t->ncols; k++) {
        double v;
        const char *cell = t->buf_ + r->off[k];
        if (cell[0] && !table_parse_number(cell, &v))
            header = 1;
    }
    const size_t first = header ? 1 : 0;
    t->nrows = r->nlines - first;
    if (t->nrows == 0)
        return td_fail(err, TD_ERR_INPUT, "%s:%d: a header line and no data rows", r->shown,
                       r->lines[0]);
    const size_t ncells = t->nrows * t->ncols;
    t->cells = malloc(ncells * sizeof *t->cells);
    t->v = malloc(ncells * sizeof *t->v);
    t->line = malloc(t->nrows * sizeof *t->line);
    if (header)
        t->header = malloc(t->ncols * sizeof *t->header);
    if (!t->cells || !t->v || !t->line || (header && !t->header))
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    if (header) {
        t->header_line = r->lines[0];
        for (size_t k = 0; k < t->ncols; k++) {
            t->header[k] = t->buf_ + r->off[k];
            char quoted[QUOTE_MAX];
            if (!t->header[k][0])
                return td_fail(err, TD_ERR_INPUT, "%s:%d: column %zu of the header has no "
                               "name", r->shown, t->header_line, k + 1);
            for (size_t j = 0; j < k; j++)
                if (strcmp(t->header[j], t->header[k]) == 0)
                    return td_fail(err, TD_ERR_INPUT, "%s:%d: column '%s' appears twice in the "
                                   "header (columns %zu and %zu)", r->shown, t->header_line,
                                   text_escape(quoted, sizeof quoted, t->header[k]), j + 1,
                                   k + 1);
        }
    }
    for (size_t i = 0; i < ncells; i++) {
        t->cells[i] = t->buf_ + r->off[i + first * t->ncols];
        double v;
        t->v[i] = table_parse_number(t->cells[i], &v) ? v : NAN;
    }
    for (size_t i = 0; i < t->nrows; i++)
        t->line[i] = r->lines[i + first];
    return TD_OK;
}

td_status table_read(const char *path, table *t, td_error *err)
{
    memset(t, 0, sizeof *t);
    char shown[QUOTE_MAX];
    text_escape(shown, sizeof shown, path);
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0)
        return td_fail(err, TD_ERR_INPUT, "%s: cannot open: %s", shown, strerror(errno));
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        close(fd);
        return td_fail(err, TD_ERR_INPUT, "%s: not a regular file", shown);
    }
    reader *r = calloc(1, sizeof *r);
    FILE *f = r ? fdopen(fd, "r") : NULL;
    if (!f) {
        close(fd);
        free(r);
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    }
    r->t = t;
    r->shown = shown;
    r->f = f;
    t->path = strdup(path);
    td_status s = t->path ? read_rows(r, err) : td_fail(err, TD_ERR_NOMEM, "out of memory");
    fclose(f);
    if (!s)
        s = finish(r, err);
    free(r->off);
    free(r->lines);
    free(r);
    if (s)
        table_free(t);
    return s;
}
