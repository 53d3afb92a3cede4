#include "tdcsv.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Field k (0-based) of one CSV line into buf; a quoted field's "" is one quote. */
static void field(const char *line, int k, char *buf, size_t n)
{
    int f = 0, quoted = 0;
    size_t o = 0;
    for (const char *p = line; *p && *p != '\n' && *p != '\r'; p++) {
        if (quoted) {
            if (*p == '"' && p[1] == '"')
                p++;
            else if (*p == '"') {
                quoted = 0;
                continue;
            }
        } else if (*p == '"') {
            quoted = 1;
            continue;
        } else if (*p == ',') {
            if (f == k)
                break;
            f++;
            continue;
        }
        if (f == k && o + 1 < n)
            buf[o++] = *p;
    }
    buf[o] = '\0';
}

/* The number of fields of a line (commas outside quotes + 1). */
static int nfields(const char *line)
{
    int f = 1, quoted = 0;
    for (const char *p = line; *p && *p != '\n'; p++) {
        if (*p == '"')
            quoted = !quoted;
        else if (*p == ',' && !quoted)
            f++;
    }
    return f;
}

/* One whole line of f (any length) in *line (grown); 0 at the end of the file. */
static int read_line(FILE *f, char **line, size_t *cap)
{
    size_t len = 0;
    int c;
    while ((c = fgetc(f)) != EOF) {
        if (len + 2 > *cap) {
            size_t nc = *cap ? 2 * *cap : 4096;
            char *p = realloc(*line, nc);
            if (!p)
                return 0;
            *line = p;
            *cap = nc;
        }
        (*line)[len++] = (char)c;
        if (c == '\n')
            break;
    }
    if (len == 0)
        return 0;
    (*line)[len] = '\0';
    return 1;
}

int tdcsv_cell(const char *path, int row, const char *col, char *buf, size_t n)
{
    buf[0] = '\0';
    FILE *f = fopen(path, "r");
    if (!f)
        return 0;
    char *line = NULL, name[256];
    size_t cap = 0;
    int k = -1, ok = 0;
    if (read_line(f, &line, &cap)) {
        const int nf = nfields(line);
        for (int i = 0; i < nf && k < 0; i++) {
            field(line, i, name, sizeof name);
            if (strcmp(name, col) == 0)
                k = i;
        }
    }
    for (int r = 0; k >= 0 && read_line(f, &line, &cap);)
        if (++r == row) {
            ok = k < nfields(line);
            if (ok)
                field(line, k, buf, n);
            break;
        }
    free(line);
    fclose(f);
    return ok;
}

int tdcsv_count(const char *path, const char *col, const char *value)
{
    char v[256];
    int n = 0;
    for (int r = 1; tdcsv_cell(path, r, col, v, sizeof v); r++)
        n += strcmp(v, value) == 0;
    return n;
}
