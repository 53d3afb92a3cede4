/* Test helper: one cell of a report's CSV file by its column's name, with the quoting of RFC
 * 4180 (tdsim's report writers quote a cell that holds a comma, e.g. diagnosis.csv's
 * improved_where; the library's csv_read does not read quotes). */
#ifndef TDCSV_H
#define TDCSV_H

#include <stddef.h>

/* The cell of column col in row `row` (1-based after the header) of the CSV file path, into
 * buf (n bytes, cut to fit); 1 if the file has that row and column, else 0 (buf ""). */
int tdcsv_cell(const char *path, int row, const char *col, char *buf, size_t n);

/* The number of rows of the file whose column col holds exactly value. */
int tdcsv_count(const char *path, const char *col, const char *value);

#endif
