/* html_: the report page of a comparison — one self-contained HTML file.
 *
 * The page needs nothing outside itself: its style is inline and its figures are the PNGs of the
 * comparison's directory embedded as data: URIs.  It opens with the headline table "where it
 * fails" (the disjoint entries by their share of the error, worst first), then each measurement
 * with its figure, its entries and its features.  A small inline script, after the page has
 * loaded, counts the images that decoded (naturalWidth > 0) and appends "[images N/M]" to the
 * document title, so that a headless browser can tell (--dump-dom) that every image loaded.
 * All text from the case and the files is HTML-escaped.
 */
#ifndef TDSIM_HTML_H
#define TDSIM_HTML_H

#include "tdsim/cmp.h"
#include "tdsim/error.h"
#include "tdsim/text.h"

typedef struct html_info {
    const char *title;        /* the case's name */
    const char *description;  /* one line, may be empty */
    const char *plot_error;   /* why there are no figures ("" if there are) */
} html_info;

/* Write the page to path (atomically); the figures are read from dir. */
td_status html_report(const char *path, const char *dir, const cmp *c, const cmp_result *r,
                      const html_info *info, td_error *err);

/* The parts of such a page, for other commands' pages (tdsim diagnose's):
 * html_head: the doctype, the title "tdsim COMMAND: TITLE", the style and the script that counts
 * the decoded images, up to <body>;  html_esc: text with &, <, >, " and ' escaped, control
 * characters dropped;  html_image: the figure dir/name as an <img> with a data: URI (nothing if
 * the file is missing or larger than 64 MiB). */
void html_head(text_buf *b, const char *command, const char *title);
void html_esc(text_buf *b, const char *text);
void html_image(text_buf *b, const char *dir, const char *name, const char *alt);

/* Append the base64 encoding of n bytes to out (4 * ceil(n / 3) + 1 bytes); returns the length. */
size_t html_base64(const unsigned char *in, size_t n, char *out);

#endif
