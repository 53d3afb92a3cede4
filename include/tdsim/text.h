/* text_: small text helpers of the base layer: quoting input safely in messages, turning a
 * name into a label that is safe as one directory name, and a growable text buffer (scripts and
 * pages built in memory).
 *
 * text_escape and text_dir_label write into a caller's buffer and never fail: they truncate (and
 * say so with "...") rather than overflow.  A text_buf grows as it is written; running out of
 * memory is recorded in it (oom) and later writes do nothing, so a writer checks once at the end.
 */
#ifndef TDSIM_TEXT_H
#define TDSIM_TEXT_H

#include "tdsim/error.h"

#include <stddef.h>

/* dir/name into out (n bytes); TD_ERR_IO naming both if it does not fit (a path is never
 * truncated: a shortened one would name another file). */
td_status text_join_path(char *out, size_t n, const char *dir, const char *name, td_error *err);

/* Copy s into out (n bytes) for quoting in a message: control bytes (below 0x20 and 0x7f),
 * bytes that are not part of valid UTF-8, and the UTF-8 forms of the C1 controls (U+0080 ..
 * U+009F) become "\xNN"; printable ASCII and valid UTF-8 text are kept.  Text that does not fit
 * ends with "...".  Returns out, so that it can be an argument of printf. */
const char *text_escape(char *out, size_t n, const char *s);

/* The length of a buffer that text_escape needs to keep every byte of a len-byte string. */
#define TEXT_ESCAPED_MAX(len) (4 * (len) + 1)

/* Turn name into a label that is safe as one directory name (out, n >= 2 bytes): every byte that
 * is not an ASCII letter, digit, '-', '_' or '.' becomes '_', a leading '.' becomes '_', and a
 * '.' right after a '.' becomes '_' (so no "..", no hidden name, no '/'); at most n - 1 and at
 * most 255 bytes (NAME_MAX).  An empty name gives "_".  Returns out. */
const char *text_dir_label(char *out, size_t n, const char *name);

/* Levenshtein distance between a and b ignoring ASCII case, for "did you mean" suggestions;
 * SIZE_MAX when either is longer than TEXT_EDIT_MAX characters. */
#define TEXT_EDIT_MAX 127
size_t text_edit_distance(const char *a, const char *b);

/* 1 if s is a decimal number and nothing else: an optional sign, digits with an optional point
 * (at least one digit), an optional exponent (e or E, optional sign, digits).  strtod alone also
 * takes hexadecimal ("0x8C"), "inf", "nan" and "infinity". */
int text_is_decimal(const char *s);

/* A growable, NUL-terminated text; zero-initialise it, free it with text_buf_free. */
typedef struct text_buf {
    char *s;       /* the text (NULL until the first write) */
    size_t len, cap;
    int oom;       /* an allocation failed: the text is incomplete */
} text_buf;

/* Make room for extra more bytes (and the NUL). */
void text_reserve(text_buf *b, size_t extra);

/* Append formatted text. */
void text_printf(text_buf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Append n bytes of s. */
void text_append(text_buf *b, const char *s, size_t n);

void text_buf_free(text_buf *b);

#endif
