/* text_: escaping quoted input for messages and directory-safe labels (see include/tdsim/text.h).
 *
 * Invariant: both functions write at most n bytes, always NUL-terminate (n > 0), and look only at
 * the bytes of their input up to its NUL.  UTF-8 validity follows RFC 3629: no overlong forms, no
 * surrogates (U+D800..U+DFFF), nothing above U+10FFFF.
 */
#include "tdsim/text.h"

#include <ctype.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdint.h>
#include <stdlib.h>

#include <string.h>

#define TEXT_NAME_MAX 255 /* longest directory name (NAME_MAX on Linux and the BSDs) */

/* Length of the valid, printable UTF-8 sequence at s (2..4 bytes), or 0 if s does not start
 * one (a stray continuation byte, an overlong form, a surrogate, a C1 control, a truncation). */
static size_t utf8_printable(const unsigned char *s)
{
    size_t len;
    unsigned cp;
    if (s[0] >= 0xC2 && s[0] <= 0xDF) {
        len = 2;
        cp = s[0] & 0x1Fu;
    } else if (s[0] >= 0xE0 && s[0] <= 0xEF) {
        len = 3;
        cp = s[0] & 0x0Fu;
    } else if (s[0] >= 0xF0 && s[0] <= 0xF4) {
        len = 4;
        cp = s[0] & 0x07u;
    } else {
        return 0;
    }
    for (size_t i = 1; i < len; i++) {
        if ((s[i] & 0xC0u) != 0x80u) /* also stops at the NUL */
            return 0;
        cp = (cp << 6) | (s[i] & 0x3Fu);
    }
    static const unsigned min_cp[5] = {0, 0, 0x80, 0x800, 0x10000};
    if (cp < min_cp[len] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF) || cp <= 0x9F)
        return 0;
    return len;
}

/* The piece of output for the input at *p (advanced past it): a printable byte or UTF-8
 * sequence (copied from where *p was; *src set) or "\xNN" (in esc). Returns its length. */
static size_t next_piece(const unsigned char **p, char esc[4], const unsigned char **src)
{
    static const char hex[] = "0123456789abcdef";
    const unsigned char *q = *p;
    size_t len;
    if (*q >= 0x20 && *q < 0x7F)
        len = 1;
    else
        len = utf8_printable(q);
    if (len > 0) {
        *src = q;
        *p = q + len;
        return len;
    }
    esc[0] = '\\';
    esc[1] = 'x';
    esc[2] = hex[*q >> 4];
    esc[3] = hex[*q & 0xF];
    *src = (const unsigned char *)esc;
    *p = q + 1;
    return 4;
}

/* Quote s with its non-printable bytes as \xNN, truncated with "..." to n bytes. */
const char *text_escape(char *out, size_t n, const char *s)
{
    if (!out || n == 0)
        return out;
    const unsigned char *start = (const unsigned char *)(s ? s : "");
    const unsigned char *p = start, *src;
    char esc[4];
    /* does all of it fit?  Then nothing is reserved for "..." */
    size_t total = 0;
    while (*p && total <= n - 1)
        total += next_piece(&p, esc, &src);
    const int cut = *p != '\0' || total > n - 1;
    const size_t limit = cut ? (n - 1 >= 3 ? n - 1 - 3 : 0) : n - 1;
    size_t used = 0;
    for (p = start; *p;) {
        size_t len = next_piece(&p, esc, &src);
        if (used + len > limit)
            break;
        memcpy(out + used, src, len);
        used += len;
    }
    if (cut) {
        size_t dots = n - 1 - used < 3 ? n - 1 - used : 3;
        memcpy(out + used, "...", dots);
        used += dots;
    }
    out[used] = '\0';
    return out;
}

/* Map name onto [A-Za-z0-9._-] without a leading '.', "..", or an empty result. */
const char *text_dir_label(char *out, size_t n, const char *name)
{
    if (!out || n == 0)
        return out;
    size_t max = n - 1 < TEXT_NAME_MAX ? n - 1 : TEXT_NAME_MAX;
    size_t j = 0;
    for (const char *p = name ? name : ""; *p && j < max; p++) {
        const char ch = *p;
        const int keep = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                         (ch >= '0' && ch <= '9') || ch == '-' || ch == '_' || ch == '.';
        char c = keep ? ch : '_';
        if (c == '.' && (j == 0 || out[j - 1] == '.'))
            c = '_';
        out[j++] = c;
    }
    if (j == 0 && max > 0)
        out[j++] = '_';
    out[j] = '\0';
    return out;
}

void text_reserve(text_buf *b, size_t extra)
{
    if (b->oom || b->len + extra + 1 <= b->cap)
        return;
    size_t cap = b->cap ? b->cap : 4096;
    while (cap < b->len + extra + 1)
        cap *= 2;
    char *g = realloc(b->s, cap);
    if (!g) {
        b->oom = 1;
        return;
    }
    b->s = g;
    b->cap = cap;
}

void text_printf(text_buf *b, const char *fmt, ...)
{
    if (b->oom)
        return;
    va_list ap;
    va_start(ap, fmt);
    const int n = vsnprintf(NULL, 0, fmt, ap);
    va_end(ap);
    if (n < 0) {
        b->oom = 1;
        return;
    }
    text_reserve(b, (size_t)n);
    if (b->oom)
        return;
    va_start(ap, fmt);
    vsnprintf(b->s + b->len, b->cap - b->len, fmt, ap);
    va_end(ap);
    b->len += (size_t)n;
}

void text_append(text_buf *b, const char *s, size_t n)
{
    text_reserve(b, n);
    if (b->oom)
        return;
    memcpy(b->s + b->len, s, n);
    b->len += n;
    b->s[b->len] = '\0';
}

void text_buf_free(text_buf *b)
{
    free(b->s);
    b->s = NULL;
    b->len = b->cap = 0;
    b->oom = 0;
}

size_t text_edit_distance(const char *a, const char *b)
{
    const size_t la = strlen(a), lb = strlen(b);
    if (la > TEXT_EDIT_MAX || lb > TEXT_EDIT_MAX)
        return SIZE_MAX;
    size_t row[TEXT_EDIT_MAX + 1];
    for (size_t j = 0; j <= lb; j++)
        row[j] = j;
    for (size_t i = 1; i <= la; i++) {
        size_t diag = row[0];
        row[0] = i;
        for (size_t j = 1; j <= lb; j++) {
            const size_t up = row[j];
            const size_t cost =
                tolower((unsigned char)a[i - 1]) != tolower((unsigned char)b[j - 1]);
            size_t best = diag + cost;
            if (up + 1 < best)
                best = up + 1;
            if (row[j - 1] + 1 < best)
                best = row[j - 1] + 1;
            row[j] = best;
            diag = up;
        }
    }
    return row[lb];
}

int text_is_decimal(const char *s)
{
    const char *p = s;
    if (*p == '+' || *p == '-')
        p++;
    size_t digits = strspn(p, "0123456789");
    p += digits;
    if (*p == '.') {
        p++;
        const size_t frac = strspn(p, "0123456789");
        p += frac;
        digits += frac;
    }
    if (digits == 0)
        return 0;
    if (*p == 'e' || *p == 'E') {
        p++;
        if (*p == '+' || *p == '-')
            p++;
        const size_t exp = strspn(p, "0123456789");
        if (exp == 0)
            return 0;
        p += exp;
    }
    return *p == '\0';
}

td_status text_join_path(char *out, size_t n, const char *dir, const char *name, td_error *err)
{
    const int k = snprintf(out, n, "%s/%s", dir, name);
    if (k < 0 || (size_t)k >= n) {
        if (n)
            out[0] = '\0'; /* no truncated path left behind */
        return td_fail(err, TD_ERR_IO, "%s/%s: path too long", dir, name);
    }
    return TD_OK;
}
