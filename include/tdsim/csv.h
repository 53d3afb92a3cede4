/* csv_: reading comma-separated tables and writing reports atomically.
 *
 * Reading: lines starting with '#' are comments, blank lines are skipped, the first other line
 * is the header.  Cells are kept as text; numeric access checks the value and reports
 * "FILE:LINE: column NAME: ..." on error.  No quoting (tdsim's files never need it).
 *
 * Writing: a report is written to "PATH.tmp.PID" and renamed onto PATH only by csv_writer_commit,
 * so an interrupted run never leaves a torn file; csv_writer_abort removes the temporary file.
 */
#ifndef TDSIM_CSV_H
#define TDSIM_CSV_H

#include <stdio.h>
#include <stddef.h>
#include "tdsim/error.h"

typedef struct csv_table {
    char *path;        /* as given to csv_read */
    size_t ncols;
    char **header;     /* ncols names */
    size_t nrows;
    char **cells;      /* nrows * ncols, row-major; point into one buffer */
    int *line;         /* source line number of each row */
    char *buf_;        /* owned text */
} csv_table;

/* Read a whole CSV file. Every row must have as many cells as the header. */
td_status csv_read(const char *path, csv_table *t, td_error *err);

/* Free the table's memory (safe on a zeroed table). */
void csv_free(csv_table *t);

/* Index of the column named name, or -1. */
int csv_col(const csv_table *t, const char *name);

/* Index of a required column; fails with "FILE: missing column NAME". */
td_status csv_require_col(const csv_table *t, const char *name, int *col, td_error *err);

/* The text of a cell. */
const char *csv_cell(const csv_table *t, size_t row, int col);

/* Parse a cell as a finite double; fails with "FILE:LINE: column NAME: 'x' is not a number". */
td_status csv_double(const csv_table *t, size_t row, int col, double *v, td_error *err);

/* Strip leading and trailing white space of s in place; returns the first kept character. */
char *csv_trim(char *s);

/* Parse a whole line of text as a finite double; returns 0 on success. */
int csv_parse_double(const char *s, double *v);

typedef struct csv_writer {
    FILE *f;
    char path[1024];
    char tmp[1100];
    int ncols;
    int col;           /* columns written in the current row */
    td_status status;  /* first write error */
} csv_writer;

/* Open PATH's temporary file for writing. */
td_status csv_writer_open(csv_writer *w, const char *path, td_error *err);

/* The same for dir/name (text_join_path: a path that does not fit is an error). */
td_status csv_writer_open_in(csv_writer *w, const char *dir, const char *name, td_error *err);

/* Write one header or text cell; rows are ended with csv_end_row. */
void csv_put_str(csv_writer *w, const char *s);

/* Write one numeric cell with %.*g (digits significant figures); NaN is written as "nan". */
void csv_put_num(csv_writer *w, double v, int digits);

/* End the current row. */
void csv_end_row(csv_writer *w);

/* Flush, fsync and rename onto the final path. */
td_status csv_writer_commit(csv_writer *w, td_error *err);

/* Close and remove the temporary file. */
void csv_writer_abort(csv_writer *w);

/* Write a whole text file atomically (temporary file + rename). */
td_status csv_write_text_atomic(const char *path, const char *text, td_error *err);

#endif
