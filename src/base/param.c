/* param_: the parameter registry -- lookup, defaults, strict parsing with range checks, user-unit
 * access, formatting, the `tdsim params` table and param_fail (see include/tdsim/param.h).
 *
 * Invariant: a value reaches a parameter block only through set_defaults, set_text or set_user,
 * and set_text/set_user store it only after it parsed completely and passed its type and range
 * check (in user units); reals are then stored in SI (user * scale).  Range bounds that are
 * infinite mean "unbounded".  A scale of 0 (left out of a designated initializer) is read as 1.
 * No state outside the caller's block; no output except param_print's table.
 */
#include "tdsim/param.h"
#include "tdsim/text.h"

#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

/* Address of d's field inside the block (the section struct sits at b->offset). */
static void *field(void *block, const param_binding *b, const param_desc *d)
{
    return (char *)block + b->offset + d->offset;
}

/* Read-only address of d's field inside the block. */
static const void *cfield(const void *block, const param_binding *b, const param_desc *d)
{
    return (const char *)block + b->offset + d->offset;
}

/* The factor user -> SI (0, i.e. not given, means 1). */
static double scale_of(const param_desc *d)
{
    return d->scale != 0 ? d->scale : 1.0;
}

/* True for the types held as a number (set_user/get_user work on them). */
static int is_numeric(param_type t)
{
    return t == PARAM_REAL || t == PARAM_REAL_CYL || t == PARAM_INT || t == PARAM_BOOL ||
           t == PARAM_ENUM;
}

/* True if the type has a min/max range. */
static int has_range(param_type t)
{
    return t == PARAM_REAL || t == PARAM_REAL_CYL || t == PARAM_INT || t == PARAM_REAL_MAP;
}

int param_is_map(param_type t)
{
    return t == PARAM_REAL_MAP || t == PARAM_TEXT_MAP;
}

/* Number of choices in an enum's "a|b|c" list. */
static int enum_count(const param_desc *d)
{
    if (!d->choices || !*d->choices)
        return 0;
    int n = 1;
    for (const char *p = d->choices; *p; p++)
        if (*p == '|')
            n++;
    return n;
}

/* The choice number idx of an enum: its start in *name and its length; returns 0 if none. */
static int enum_choice(const param_desc *d, int idx, const char **name, size_t *len)
{
    const char *p = d->choices ? d->choices : "";
    for (int i = 0; *p; i++) {
        size_t l = strcspn(p, "|");
        if (i == idx) {
            *name = p;
            *len = l;
            return 1;
        }
        if (!p[l])
            break;
        p += l + 1;
    }
    return 0;
}

/* Copy choice number idx of an enum into buf; returns 0 if there is no such choice. */
static int enum_name(const param_desc *d, int idx, char *buf, size_t n)
{
    const char *p;
    size_t len;
    if (!enum_choice(d, idx, &p, &len))
        return 0;
    if (len >= n)
        len = n - 1;
    memcpy(buf, p, len);
    buf[len] = '\0';
    return 1;
}

/* Index of name among an enum's choices, or -1. */
static int enum_index(const param_desc *d, const char *name)
{
    const char *p;
    size_t len;
    for (int i = 0; enum_choice(d, i, &p, &len); i++)
        if (len > 0 && len == strlen(name) && strncmp(p, name, len) == 0)
            return i;
    return -1;
}

/* Format one bound: "inf"/"-inf" or %.10g. */
static void fmt_num(char *buf, size_t n, double v)
{
    if (isinf(v))
        snprintf(buf, n, "%s", v < 0 ? "-inf" : "inf");
    else
        snprintf(buf, n, "%.10g", v);
}

/* Check v (user units) against d's range; fails with "must be > 0, got -1" or
 * "must be in (1, 40], got 0.5" (both bounds finite). */
static td_status check_range(const param_desc *d, double v, td_error *err)
{
    const int lo_x = (d->flags & PARAM_MIN_EXCL) != 0, hi_x = (d->flags & PARAM_MAX_EXCL) != 0;
    const int has_lo = !(isinf(d->min) && d->min < 0), has_hi = !(isinf(d->max) && d->max > 0);
    const int lo_ok = !has_lo || (lo_x ? v > d->min : v >= d->min);
    const int hi_ok = !has_hi || (hi_x ? v < d->max : v <= d->max);
    if (lo_ok && hi_ok)
        return TD_OK;
    char lo[32], hi[32], got[32];
    fmt_num(lo, sizeof lo, d->min);
    fmt_num(hi, sizeof hi, d->max);
    fmt_num(got, sizeof got, v);
    if (has_lo && has_hi)
        return td_fail(err, TD_ERR_INPUT, "must be in %c%s, %s%c, got %s", lo_x ? '(' : '[', lo,
                       hi, hi_x ? ')' : ']', got);
    if (has_lo)
        return td_fail(err, TD_ERR_INPUT, "must be %s %s, got %s", lo_x ? ">" : ">=", lo, got);
    return td_fail(err, TD_ERR_INPUT, "must be %s %s, got %s", hi_x ? "<" : "<=", hi, got);
}

/* Parse the whole of s as a finite decimal number; returns 0 on success. */
static int parse_real(const char *s, double *v)
{
    if (!text_is_decimal(s))
        return -1;
    char *end;
    double x = strtod(s, &end);
    if (*end != '\0' || !isfinite(x))
        return -1;
    *v = x;
    return 0;
}

/* Parse "1-5-3-6-2-4" or "1,5,3,6,2,4" (1..TD_MAX_CYL positive integers); returns 0 on success. */
static int parse_int_list(const char *s, param_int_list *out)
{
    param_int_list l = {0};
    const char sep = strchr(s, ',') ? ',' : '-';
    const char *p = s;
    for (;;) {
        while (*p == ' ' || *p == '\t')
            p++;
        if (!isdigit((unsigned char)*p) || l.n == TD_MAX_CYL)
            return -1;
        char *end;
        errno = 0;
        long v = strtol(p, &end, 10);
        if (errno || v < 1 || v > INT_MAX)
            return -1;
        l.v[l.n++] = (int)v;
        p = end;
        while (*p == ' ' || *p == '\t')
            p++;
        if (*p == '\0')
            break;
        if (*p != sep)
            return -1;
        p++;
    }
    *out = l;
    return 0;
}

/* Parse a boolean word (case-insensitive); returns 0 or 1, or -1 if it is none of them. */
static int parse_bool(const char *s)
{
    static const char *const yes[] = {"true", "yes", "on", "1"};
    static const char *const no[] = {"false", "no", "off", "0"};
    for (size_t i = 0; i < 4; i++) {
        if (strcasecmp(s, yes[i]) == 0)
            return 1;
        if (strcasecmp(s, no[i]) == 0)
            return 0;
    }
    return -1;
}

/* Skip leading "./" components ("./a" -> "a", "././a" -> "a"). */
static const char *skip_dot_slash(const char *p)
{
    while (p[0] == '.' && p[1] == '/') {
        p += 2;
        while (*p == '/')
            p++;
    }
    return p;
}

/* Join basedir and a relative path into out (n bytes), dropping leading "./"; returns the length
 * the result needs (>= n means it did not fit). */
static size_t join_path(char *out, size_t n, const char *basedir, const char *path)
{
    path = skip_dot_slash(path);
    if (basedir)
        basedir = skip_dot_slash(basedir);
    if (path[0] == '/' || !basedir || !*basedir || strcmp(basedir, ".") == 0 || !*path)
        return (size_t)snprintf(out, n, "%s", path);
    size_t bl = strlen(basedir);
    const char *slash = basedir[bl - 1] == '/' ? "" : "/";
    return (size_t)snprintf(out, n, "%s%s%s", basedir, slash, path);
}

/* Store a numeric user value (already range-checked) into the field; cyl < 0 fills every
 * cylinder of a PARAM_REAL_CYL. */
static void store_user(void *block, const param_binding *b, const param_desc *d, int cyl,
                       double v)
{
    void *f = field(block, b, d);
    switch (d->type) {
    case PARAM_REAL: *(double *)f = v * scale_of(d); break;
    case PARAM_REAL_CYL:
        for (int i = 0; i < TD_MAX_CYL; i++)
            if (cyl < 0 || i == cyl)
                ((double *)f)[i] = v * scale_of(d);
        break;
    case PARAM_INT:
    case PARAM_BOOL:
    case PARAM_ENUM: *(int *)f = (int)v; break;
    case PARAM_STRING:
    case PARAM_PATH:
    case PARAM_INT_LIST:
    case PARAM_REAL_MAP:
    case PARAM_TEXT_MAP: break;
    }
}

/* Check a numeric user value for d's type and range (integral int, 0/1 bool, enum index). */
static td_status check_user(const param_desc *d, int cyl, double v, td_error *err)
{
    char got[32];
    fmt_num(got, sizeof got, v);
    if (!isfinite(v))
        return td_fail(err, TD_ERR_INPUT, "must be a finite number, got %s", got);
    if (d->type == PARAM_REAL_CYL && cyl >= TD_MAX_CYL)
        return td_fail(err, TD_ERR_INPUT, "cylinder %d is out of range 1..%d", cyl + 1,
                       TD_MAX_CYL);
    if (d->type == PARAM_INT && (v != floor(v) || v < INT_MIN || v > INT_MAX))
        return td_fail(err, TD_ERR_INPUT, "must be an integer, got %s", got);
    if (d->type == PARAM_BOOL && v != 0 && v != 1)
        return td_fail(err, TD_ERR_INPUT, "must be 0 or 1, got %s", got);
    if (d->type == PARAM_ENUM && (v != floor(v) || v < 0 || v >= enum_count(d)))
        return td_fail(err, TD_ERR_INPUT, "must be the index of one of %s (0..%d), got %s",
                       d->choices ? d->choices : "", enum_count(d) - 1, got);
    return has_range(d->type) ? check_range(d, v, err) : TD_OK;
}

/* Format "WHERE: section.key: message" into chk->err; always TD_ERR_INPUT. */
td_status param_fail(const param_check *chk, const char *section, const char *key, const char *fmt,
                     ...)
{
    if (!chk || !chk->err)
        return TD_ERR_INPUT;
    char msg[TD_ERROR_MSG_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    param_origin o = {.file = "", .line = 0};
    if (chk->origin)
        chk->origin(chk->ctx, section, key, -1, &o);
    if (o.file[0] && o.line > 0)
        return td_fail(chk->err, TD_ERR_INPUT, "%s:%d: %s.%s: %s", o.file, o.line, section, key,
                       msg);
    return td_fail(chk->err, TD_ERR_INPUT, "%s: %s.%s: %s", o.file[0] ? o.file : "default",
                   section, key, msg);
}

/* The descriptor named key in one section (exact match), or the map whose name is key's part
 * before its first '.' ("sigma.p_bar" -> sigma), or NULL. */
static const param_desc *find_in_section(const param_section *s, const char *key)
{
    for (size_t i = 0; i < s->n; i++)
        if (strcmp(s->params[i].key, key) == 0)
            return &s->params[i];
    const char *dot = strchr(key, '.');
    if (!dot || !dot[1])
        return NULL;
    const size_t len = (size_t)(dot - key);
    for (size_t i = 0; i < s->n; i++)
        if (param_is_map(s->params[i].type) && strlen(s->params[i].key) == len &&
            strncmp(s->params[i].key, key, len) == 0)
            return &s->params[i];
    return NULL;
}

/* Exact section.key, else "stem_cylN" of a per-cylinder stem. */
size_t param_registry_add(param_registry *r, const param_binding *b, size_t n, size_t base)
{
    size_t k = 0;
    for (; k < n && r->n < PARAM_MAX_SECTIONS; k++, r->n++) {
        r->b[r->n].sec = b[k].sec;
        r->b[r->n].offset = b[k].offset + base;
    }
    return k;
}

/* key in one section: exact (or a map's "name.ENTRY"), else "stem_cylN" of a per-cylinder stem
 * (*cyl = N - 1); NULL if the section does not declare it. */
static const param_desc *find_key(const param_section *s, const char *key, int *cyl)
{
    *cyl = -1;
    const param_desc *d = find_in_section(s, key);
    if (d)
        return d;
    /* "stem_cylN": N decimal without leading zeros, 1..TD_MAX_CYL */
    const char *suf = strstr(key, "_cyl");
    for (const char *p = suf; p; p = strstr(p + 1, "_cyl"))
        suf = p;
    if (!suf)
        return NULL;
    const char *num = suf + 4;
    if (!isdigit((unsigned char)num[0]) || num[0] == '0' || strlen(num) > 2 ||
        strspn(num, "0123456789") != strlen(num))
        return NULL;
    int n = atoi(num);
    if (n < 1 || n > TD_MAX_CYL)
        return NULL;
    char stem[256];
    size_t sl = (size_t)(suf - key);
    if (sl == 0 || sl >= sizeof stem)
        return NULL;
    memcpy(stem, key, sl);
    stem[sl] = '\0';
    d = find_in_section(s, stem);
    if (!d || d->type != PARAM_REAL_CYL)
        return NULL;
    *cyl = n - 1;
    return d;
}

const param_desc *param_find(const param_binding *bind, size_t nbind, const char *section,
                             const char *key, const param_binding **b, int *cyl)
{
    if (!section || !key)
        return NULL;
    for (size_t i = 0; i < nbind; i++) {
        const param_section *s = bind[i].sec;
        if (strcmp(s->name, section) != 0)
            continue;
        int c;
        const param_desc *d = find_key(s, key, &c);
        if (!d)
            continue; /* another part of the section may declare it */
        if (b)
            *b = &bind[i];
        if (cyl)
            *cyl = c;
        return d;
    }
    return NULL;
}

/* param_find on "section.key", split at the first dot. */
const param_desc *param_find_dotted(const param_binding *bind, size_t nbind, const char *name,
                                    const param_binding **b, int *cyl)
{
    const char *dot = name ? strchr(name, '.') : NULL;
    char section[256];
    if (!dot || (size_t)(dot - name) >= sizeof section)
        return NULL;
    memcpy(section, name, (size_t)(dot - name));
    section[dot - name] = '\0';
    return param_find(bind, nbind, section, dot + 1, b, cyl);
}

/* The defaults of one section (or family element) at binding b. */
static void section_defaults(void *block, const param_binding *b)
{
    const param_section *s = b->sec;
    {
        for (size_t j = 0; j < s->n; j++) {
            const param_desc *d = &s->params[j];
            void *f = field(block, b, d);
            const int req = (d->flags & PARAM_REQUIRED) != 0;
            switch (d->type) {
            case PARAM_REAL:
            case PARAM_REAL_CYL:
            case PARAM_INT:
            case PARAM_ENUM: store_user(block, b, d, -1, req ? 0.0 : d->def); break;
            case PARAM_BOOL: *(int *)f = req ? 0 : d->def != 0; break;
            case PARAM_STRING:
            case PARAM_PATH:
                snprintf((char *)f, PARAM_STR_MAX, "%s", !req && d->def_str ? d->def_str : "");
                break;
            case PARAM_INT_LIST: {
                param_int_list *l = f;
                memset(l, 0, sizeof *l);
                if (!req && d->def_str)
                    (void)parse_int_list(d->def_str, l); /* a bad default leaves n = 0 */
                break;
            }
            case PARAM_REAL_MAP: memset(f, 0, sizeof(param_real_map)); break;
            case PARAM_TEXT_MAP: memset(f, 0, sizeof(param_text_map)); break;
            }
        }
    }
}

/* Every default into the block (SI); required parameters zero/empty; families unnamed. */
void param_set_defaults(void *block, const param_binding *bind, size_t nbind)
{
    for (size_t i = 0; i < nbind; i++) {
        const param_section *s = bind[i].sec;
        const int nel = s->family_max > 0 ? s->family_max : 1;
        for (int k = 0; k < nel; k++) {
            const param_binding e = param_family_element(&bind[i], k);
            section_defaults(block, &e);
            if (s->family_max > 0)
                memset((char *)block + e.offset + s->family_name_offset, 0, PARAM_NAME_MAX);
        }
    }
}

/* Parse trimmed text strictly for d, check its range, store it (SI). */
td_status param_set_text(void *block, const param_binding *b, const param_desc *d, int cyl,
                         const char *text, const char *basedir, td_error *err)
{
    /* trimmed copy of the text */
    while (isspace((unsigned char)*text))
        text++;
    size_t len = strlen(text);
    while (len > 0 && isspace((unsigned char)text[len - 1]))
        len--;
    if (len >= PARAM_STR_MAX)
        return td_fail(err, TD_ERR_INPUT, "is too long (%zu characters, at most %d)", len,
                       PARAM_STR_MAX - 1);
    char s[PARAM_STR_MAX];
    memcpy(s, text, len);
    s[len] = '\0';
    char q[256]; /* s as quoted in a message: control bytes escaped, long text cut */
    text_escape(q, sizeof q, s);
    for (size_t i = 0; i < len; i++)
        if (((unsigned char)s[i] < 0x20 && s[i] != '\t') || s[i] == 0x7f)
            return td_fail(err, TD_ERR_INPUT, "must not contain control characters, got '%s'", q);

    double v;
    switch (d->type) {
    case PARAM_REAL:
    case PARAM_REAL_CYL:
        if (d->type == PARAM_REAL && (d->flags & PARAM_AUTO) && strcmp(s, "auto") == 0) {
            *(double *)field(block, b, d) = NAN;
            return TD_OK;
        }
        if (parse_real(s, &v) != 0)
            return td_fail(err, TD_ERR_INPUT, "must be a finite decimal number%s, got '%s'",
                           d->type == PARAM_REAL && (d->flags & PARAM_AUTO) ? " or auto" : "",
                           q);
        break;
    case PARAM_INT:
        if (parse_real(s, &v) != 0 || v != floor(v) || v < INT_MIN || v > INT_MAX)
            return td_fail(err, TD_ERR_INPUT, "must be an integer, got '%s'", q);
        break;
    case PARAM_BOOL: {
        int t = parse_bool(s);
        if (t < 0)
            return td_fail(err, TD_ERR_INPUT,
                           "must be true/false, yes/no, on/off or 1/0, got '%s'", q);
        v = t;
        break;
    }
    case PARAM_ENUM: {
        int k = enum_index(d, s);
        if (k < 0)
            return td_fail(err, TD_ERR_INPUT, "must be one of %s, got '%s'",
                           d->choices ? d->choices : "", q);
        v = k;
        break;
    }
    case PARAM_STRING:
        memcpy(field(block, b, d), s, len + 1);
        return TD_OK;
    case PARAM_PATH: {
        char out[PARAM_STR_MAX];
        size_t need = join_path(out, sizeof out, basedir, s);
        if (need >= sizeof out)
            return td_fail(err, TD_ERR_INPUT, "path is too long (%zu characters, at most %d): '%s'",
                           need, PARAM_STR_MAX - 1, q);
        memcpy(field(block, b, d), out, need + 1);
        return TD_OK;
    }
    case PARAM_INT_LIST: {
        param_int_list l;
        if (parse_int_list(s, &l) != 0)
            return td_fail(err, TD_ERR_INPUT,
                           "must be 1 to %d positive integers separated by '-' or ',', got '%s'",
                           TD_MAX_CYL, q);
        *(param_int_list *)field(block, b, d) = l;
        return TD_OK;
    }
    case PARAM_REAL_MAP:
    case PARAM_TEXT_MAP:
        return td_fail(err, TD_ERR_INPUT, "names its entries: %s.NAME = value", d->key);
    default: return td_fail(err, TD_ERR_INPUT, "has an unknown parameter type %d", (int)d->type);
    }
    td_status st = check_user(d, cyl, v, err);
    if (st != TD_OK)
        return st;
    store_user(block, b, d, cyl, v);
    return TD_OK;
}

/* The current value in user units (REAL_CYL with cyl < 0: cylinder 1). */
td_status param_get_user(const void *block, const param_binding *b, const param_desc *d, int cyl,
                         double *value, td_error *err)
{
    const void *f = cfield(block, b, d);
    switch (d->type) {
    case PARAM_REAL: *value = *(const double *)f / scale_of(d); return TD_OK;
    case PARAM_REAL_CYL:
        if (cyl >= TD_MAX_CYL)
            return td_fail(err, TD_ERR_INPUT, "cylinder %d is out of range 1..%d", cyl + 1,
                           TD_MAX_CYL);
        *value = ((const double *)f)[cyl < 0 ? 0 : cyl] / scale_of(d);
        return TD_OK;
    case PARAM_INT:
    case PARAM_BOOL:
    case PARAM_ENUM: *value = *(const int *)f; return TD_OK;
    case PARAM_STRING:
    case PARAM_PATH:
    case PARAM_INT_LIST:
    case PARAM_REAL_MAP:
    case PARAM_TEXT_MAP: break;
    }
    return td_fail(err, TD_ERR_INPUT, "is not numeric");
}

/* Store a user-unit number after the checks of param_set_text. */
td_status param_set_user(void *block, const param_binding *b, const param_desc *d, int cyl,
                         double value, td_error *err)
{
    if (!is_numeric(d->type))
        return td_fail(err, TD_ERR_INPUT, "is not numeric");
    td_status st = check_user(d, cyl, value, err);
    if (st != TD_OK)
        return st;
    store_user(block, b, d, cyl, value);
    return TD_OK;
}

/* Format an int list as "1-5-3-6-2-4" into buf. */
static void fmt_int_list(const param_int_list *l, char *buf, size_t n)
{
    size_t used = 0;
    buf[0] = '\0';
    for (int i = 0; i < l->n && i < TD_MAX_CYL && used < n; i++) {
        int w = snprintf(buf + used, n - used, i ? "-%d" : "%d", l->v[i]);
        if (w < 0)
            break;
        used += (size_t)w;
    }
}

/* Format a map as "a=1, b=2" (user units). */
static void fmt_map(const param_desc *d, const param_real_map *m, char *buf, size_t n)
{
    size_t used = 0;
    buf[0] = '\0';
    for (int i = 0; i < m->n && i < PARAM_MAP_MAX && used < n; i++) {
        int w = snprintf(buf + used, n - used, "%s%s=%.10g", i ? ", " : "", m->name[i],
                         m->v[i] / scale_of(d));
        if (w < 0)
            break;
        used += (size_t)w;
    }
}

/* Format a text map as "a=x y, b=z". */
static void fmt_text_map(const param_text_map *m, char *buf, size_t n)
{
    size_t used = 0;
    buf[0] = '\0';
    for (int i = 0; i < m->n && i < PARAM_MAP_MAX && used < n; i++) {
        int w = snprintf(buf + used, n - used, "%s%s=%s", i ? ", " : "", m->name[i], m->text[i]);
        if (w < 0)
            break;
        used += (size_t)w;
    }
}

/* The current value as text in user units (reads back with param_set_text). */
void param_format(const void *block, const param_binding *b, const param_desc *d, int cyl,
                  char *buf, size_t n)
{
    if (!buf || n == 0)
        return;
    const void *f = cfield(block, b, d);
    double v;
    switch (d->type) {
    case PARAM_REAL:
    case PARAM_REAL_CYL:
        if (param_get_user(block, b, d, cyl, &v, NULL) == TD_OK && isnan(v) &&
            (d->flags & PARAM_AUTO))
            snprintf(buf, n, "auto");
        else if (param_get_user(block, b, d, cyl, &v, NULL) == TD_OK)
            snprintf(buf, n, "%.10g", v);
        else
            snprintf(buf, n, "?");
        break;
    case PARAM_INT: snprintf(buf, n, "%d", *(const int *)f); break;
    case PARAM_BOOL: snprintf(buf, n, "%s", *(const int *)f ? "true" : "false"); break;
    case PARAM_ENUM:
        if (!enum_name(d, *(const int *)f, buf, n))
            snprintf(buf, n, "?%d", *(const int *)f);
        break;
    case PARAM_STRING:
    case PARAM_PATH: snprintf(buf, n, "%s", (const char *)f); break;
    case PARAM_INT_LIST: fmt_int_list(f, buf, n); break;
    case PARAM_REAL_MAP: fmt_map(d, f, buf, n); break;
    case PARAM_TEXT_MAP: fmt_text_map(f, buf, n); break;
    }
}

/* The default column of the table (user units), or "required". */
static void fmt_default(const param_desc *d, char *buf, size_t n)
{
    if (d->flags & PARAM_REQUIRED) {
        snprintf(buf, n, "required");
        return;
    }
    switch (d->type) {
    case PARAM_REAL:
    case PARAM_REAL_CYL:
    case PARAM_INT:
        if (isnan(d->def) && (d->flags & PARAM_AUTO))
            snprintf(buf, n, "auto");
        else
            fmt_num(buf, n, d->def);
        break;
    case PARAM_BOOL: snprintf(buf, n, "%s", d->def != 0 ? "true" : "false"); break;
    case PARAM_ENUM:
        if (!enum_name(d, (int)d->def, buf, n))
            snprintf(buf, n, "?");
        break;
    case PARAM_STRING:
    case PARAM_PATH:
    case PARAM_INT_LIST:
        snprintf(buf, n, "%s", d->def_str && *d->def_str ? d->def_str : "\"\"");
        break;
    case PARAM_REAL_MAP:
    case PARAM_TEXT_MAP: snprintf(buf, n, "none"); break;
    }
}

/* The range column of the table: "(0, inf)", "[0, 100]", "idi|di", "true|false", "1..12 items"
 * or "-". */
static void fmt_range(const param_desc *d, char *buf, size_t n)
{
    char lo[32], hi[32];
    switch (d->type) {
    case PARAM_REAL:
    case PARAM_REAL_CYL:
    case PARAM_REAL_MAP:
    case PARAM_INT:
        fmt_num(lo, sizeof lo, d->min);
        fmt_num(hi, sizeof hi, d->max);
        snprintf(buf, n, "%c%s, %s%c",
                 (d->flags & PARAM_MIN_EXCL) || (isinf(d->min) && d->min < 0) ? '(' : '[', lo, hi,
                 (d->flags & PARAM_MAX_EXCL) || (isinf(d->max) && d->max > 0) ? ')' : ']');
        if (d->flags & PARAM_AUTO) {
            const size_t l = strlen(buf);
            snprintf(buf + l, n > l ? n - l : 0, " or auto");
        }
        break;
    case PARAM_BOOL: snprintf(buf, n, "true|false"); break;
    case PARAM_ENUM: snprintf(buf, n, "%s", d->choices ? d->choices : ""); break;
    case PARAM_INT_LIST: snprintf(buf, n, "1..%d items", TD_MAX_CYL); break;
    case PARAM_STRING:
    case PARAM_PATH:
    case PARAM_TEXT_MAP: snprintf(buf, n, "-"); break;
    }
}

/* The key as a user writes it: "key", or "key.NAME" for a map. */
static const char *shown_key(const param_desc *d, char *buf, size_t n)
{
    if (!param_is_map(d->type))
        return d->key;
    snprintf(buf, n, "%s.NAME", d->key);
    return buf;
}

/* Widen *w to hold s. */
static void widen(int *w, const char *s)
{
    int l = (int)strlen(s);
    if (l > *w)
        *w = l;
}

/* The first binding of the section that binding i is a part of. */
static size_t first_part(const param_binding *bind, size_t i)
{
    for (size_t j = 0; j < i; j++)
        if (strcmp(bind[j].sec->name, bind[i].sec->name) == 0)
            return j;
    return i;
}

/* The `tdsim params` table, one aligned block per section (all its parts). */
td_status param_print(FILE *out, const param_binding *bind, size_t nbind,
                      const char *section_filter, td_error *err)
{
    int found = section_filter == NULL;
    for (size_t i = 0; i < nbind && !found; i++)
        found = strcmp(bind[i].sec->name, section_filter) == 0;
    if (!found) {
        char list[TD_ERROR_MSG_MAX] = "";
        size_t used = 0;
        for (size_t i = 0; i < nbind && used < sizeof list; i++) {
            if (first_part(bind, i) != i)
                continue;
            int w = snprintf(list + used, sizeof list - used, "%s%s", i ? ", " : "",
                             bind[i].sec->name);
            if (w < 0)
                break;
            used += (size_t)w;
        }
        return td_fail(err, TD_ERR_INPUT, "unknown section '%s'; sections: %s", section_filter,
                       list);
    }

    /* column widths over every printed row and the header */
    static const char *const head[5] = {"key", "unit", "default", "range", "description"};
    int wk = (int)strlen(head[0]), wu = (int)strlen(head[1]), wd = (int)strlen(head[2]),
        wr = (int)strlen(head[3]);
    char def[PARAM_STR_MAX], range[PARAM_STR_MAX];
    for (size_t i = 0; i < nbind; i++) {
        const param_section *s = bind[i].sec;
        if (section_filter && strcmp(s->name, section_filter) != 0)
            continue;
        for (size_t j = 0; j < s->n; j++) {
            const param_desc *d = &s->params[j];
            char kb[PARAM_NAME_MAX + 8];
            fmt_default(d, def, sizeof def);
            fmt_range(d, range, sizeof range);
            widen(&wk, shown_key(d, kb, sizeof kb));
            widen(&wu, d->unit ? d->unit : "-");
            widen(&wd, def);
            widen(&wr, range);
        }
    }

    /* the header names the columns of the rows below it; each block is one [section] */
    fprintf(out, "  %-*s  %-*s  %-*s  %-*s  %s\n", wk, head[0], wu, head[1], wd, head[2], wr,
            head[3], head[4]);
    int first = 1;
    for (size_t i = 0; i < nbind; i++) {
        const param_section *s = bind[i].sec;
        if (section_filter && strcmp(s->name, section_filter) != 0)
            continue;
        if (first_part(bind, i) != i)
            continue; /* printed with the section's first part */
        if (s->family_max > 0)
            fprintf(out, "%s[%s.NAME]  %s (up to %d sections, each named)\n", first ? "" : "\n",
                    s->name, s->doc ? s->doc : "", s->family_max);
        else
            fprintf(out, "%s[%s]  %s\n", first ? "" : "\n", s->name, s->doc ? s->doc : "");
        first = 0;
        for (size_t pi = i; pi < nbind; pi++) {
            const param_section *ps = bind[pi].sec;
            if (strcmp(ps->name, s->name) != 0)
                continue;
            for (size_t j = 0; j < ps->n; j++) {
                const param_desc *d = &ps->params[j];
                char kb[PARAM_NAME_MAX + 8];
                fmt_default(d, def, sizeof def);
                fmt_range(d, range, sizeof range);
                fprintf(out, "  %-*s  %-*s  %-*s  %-*s  %s", wk, shown_key(d, kb, sizeof kb), wu,
                        d->unit ? d->unit : "-", wd, def, wr, range, d->doc ? d->doc : "");
                if (d->type == PARAM_REAL_CYL)
                    fprintf(out, " (per cylinder: %s_cylN)", d->key);
                fputc('\n', out);
            }
        }
    }
    if (ferror(out))
        return td_fail(err, TD_ERR_IO, "writing the parameter table failed");
    return TD_OK;
}

/* ---------------------------------------------------------------- families and maps */

int param_instance_name_ok(const char *name)
{
    const size_t len = name ? strlen(name) : 0;
    if (len == 0 || len >= PARAM_NAME_MAX)
        return 0;
    for (const char *p = name; *p; p++)
        if (!isalnum((unsigned char)*p) && *p != '_' && *p != '-')
            return 0;
    return 1;
}

param_binding param_family_element(const param_binding *b, int slot)
{
    param_binding e = *b;
    if (b->sec->family_max > 0 && slot > 0)
        e.offset += (size_t)slot * b->sec->family_stride;
    return e;
}

const char *param_family_name(const void *block, const param_binding *b, int slot)
{
    const param_section *s = b->sec;
    if (s->family_max <= 0 || slot < 0 || slot >= s->family_max)
        return "";
    const param_binding e = param_family_element(b, slot);
    return (const char *)block + e.offset + s->family_name_offset;
}

int param_family_slot(const void *block, const param_binding *b, const char *instance)
{
    for (int k = 0; k < b->sec->family_max; k++) {
        const char *n = param_family_name(block, b, k);
        if (n[0] && strcmp(n, instance) == 0)
            return k;
    }
    return -1;
}

int param_family_claim(void *block, const param_binding *b, const char *instance)
{
    if (!param_instance_name_ok(instance))
        return -1;
    const int have = param_family_slot(block, b, instance);
    if (have >= 0)
        return have;
    for (int k = 0; k < b->sec->family_max; k++) {
        const param_binding e = param_family_element(b, k);
        char *n = (char *)block + e.offset + b->sec->family_name_offset;
        if (!n[0]) {
            section_defaults(block, &e);
            snprintf(n, PARAM_NAME_MAX, "%s", instance);
            return k;
        }
    }
    return -1;
}

const param_desc *param_resolve(const void *block, const param_binding *bind, size_t nbind,
                                const char *name, param_binding *out, int *cyl, char *entry,
                                size_t n)
{
    if (entry && n)
        entry[0] = '\0';
    const char *dot = name ? strchr(name, '.') : NULL;
    char section[PARAM_SECTION_NAME_MAX + 1];
    if (!dot || (size_t)(dot - name) > PARAM_SECTION_NAME_MAX)
        return NULL;
    memcpy(section, name, (size_t)(dot - name));
    section[dot - name] = '\0';
    const char *key = dot + 1;
    const param_binding *b = NULL;
    int c = -1;
    const param_desc *d = NULL;
    int slot = 0;
    for (size_t i = 0; i < nbind && !b; i++)
        if (strcmp(bind[i].sec->name, section) == 0)
            b = &bind[i];
    if (!b)
        return NULL;
    if (b->sec->family_max > 0) { /* name.INSTANCE.key */
        const char *dot2 = strchr(key, '.');
        char inst[PARAM_NAME_MAX];
        if (!dot2 || (size_t)(dot2 - key) >= sizeof inst)
            return NULL;
        memcpy(inst, key, (size_t)(dot2 - key));
        inst[dot2 - key] = '\0';
        if ((slot = param_family_slot(block, b, inst)) < 0)
            return NULL;
        key = dot2 + 1;
    }
    if (b->sec->family_max > 0)
        d = param_find(b, 1, section, key, NULL, &c);
    else /* every part of the section */
        d = param_find(bind, nbind, section, key, &b, &c);
    if (!d)
        return NULL;
    if (param_is_map(d->type)) {
        const char *e = strchr(key, '.');
        if (!e || !e[1] || strlen(e + 1) >= PARAM_NAME_MAX)
            return NULL;
        if (entry && n)
            snprintf(entry, n, "%s", e + 1);
    }
    if (out)
        *out = param_family_element(b, slot);
    if (cyl)
        *cyl = c;
    return d;
}

int param_map_index(const param_real_map *m, const char *entry)
{
    for (int i = 0; i < m->n && i < PARAM_MAP_MAX; i++)
        if (strcmp(m->name[i], entry) == 0)
            return i;
    return -1;
}

int param_text_map_index(const param_text_map *m, const char *entry)
{
    for (int i = 0; i < m->n && i < PARAM_MAP_MAX; i++)
        if (strcmp(m->name[i], entry) == 0)
            return i;
    return -1;
}

/* Check an entry name and find or add its slot among a map's n names; returns the index (a new
 * one is counted in *n) or -1 (err). */
static int map_slot(char (*names)[PARAM_NAME_MAX], int *count, const char *entry, td_error *err)
{
    const size_t len = entry ? strlen(entry) : 0;
    char q[128];
    if (len == 0 || len >= PARAM_NAME_MAX) {
        td_fail(err, TD_ERR_INPUT, "entry name must be 1 to %d characters, got '%s'",
                PARAM_NAME_MAX - 1, text_escape(q, sizeof q, entry ? entry : ""));
        return -1;
    }
    for (size_t i = 0; i < len; i++)
        if ((unsigned char)entry[i] <= 0x20 || entry[i] == 0x7f) {
            td_fail(err, TD_ERR_INPUT, "entry name must not contain blanks or control "
                    "characters, got '%s'", text_escape(q, sizeof q, entry));
            return -1;
        }
    for (int i = 0; i < *count && i < PARAM_MAP_MAX; i++)
        if (strcmp(names[i], entry) == 0)
            return i;
    if (*count >= PARAM_MAP_MAX) {
        td_fail(err, TD_ERR_INPUT, "has more than %d entries", PARAM_MAP_MAX);
        return -1;
    }
    const int i = (*count)++;
    memcpy(names[i], entry, len + 1);
    return i;
}

td_status param_set_entry_user(void *block, const param_binding *b, const param_desc *d,
                               const char *entry, double value, td_error *err)
{
    if (d->type != PARAM_REAL_MAP)
        return td_fail(err, TD_ERR_INPUT, "is not a map of named values");
    char got[32];
    fmt_num(got, sizeof got, value);
    if (!isfinite(value))
        return td_fail(err, TD_ERR_INPUT, "must be a finite number, got %s", got);
    td_status st = check_range(d, value, err);
    if (st)
        return st;
    param_real_map *m = field(block, b, d);
    const int i = map_slot(m->name, &m->n, entry, err);
    if (i < 0)
        return TD_ERR_INPUT;
    m->v[i] = value * scale_of(d);
    return TD_OK;
}

/* param_set_entry_text for a PARAM_TEXT_MAP: the trimmed text as it is. */
static td_status set_entry_text_map(void *block, const param_binding *b, const param_desc *d,
                                    const char *entry, const char *text, int *index,
                                    td_error *err)
{
    while (isspace((unsigned char)*text))
        text++;
    size_t len = strlen(text);
    while (len > 0 && isspace((unsigned char)text[len - 1]))
        len--;
    char q[128];
    if (len >= PARAM_MAP_TEXT_MAX)
        return td_fail(err, TD_ERR_INPUT, "is too long (%zu characters, at most %d)", len,
                       PARAM_MAP_TEXT_MAX - 1);
    for (size_t i = 0; i < len; i++)
        if (((unsigned char)text[i] < 0x20 && text[i] != '\t') || text[i] == 0x7f)
            return td_fail(err, TD_ERR_INPUT, "must not contain control characters, got '%s'",
                           text_escape(q, sizeof q, text));
    param_text_map *m = field(block, b, d);
    const int i = map_slot(m->name, &m->n, entry, err);
    if (i < 0)
        return TD_ERR_INPUT;
    memcpy(m->text[i], text, len);
    m->text[i][len] = '\0';
    if (index)
        *index = i;
    return TD_OK;
}

td_status param_set_entry_text(void *block, const param_binding *b, const param_desc *d,
                               const char *entry, const char *text, int *index, td_error *err)
{
    if (d->type == PARAM_TEXT_MAP)
        return set_entry_text_map(block, b, d, entry, text, index, err);
    if (d->type != PARAM_REAL_MAP)
        return td_fail(err, TD_ERR_INPUT, "is not a map of named values");
    while (isspace((unsigned char)*text))
        text++;
    size_t len = strlen(text);
    while (len > 0 && isspace((unsigned char)text[len - 1]))
        len--;
    char s[64], q[128];
    if (len >= sizeof s) {
        text_escape(q, sizeof q, text);
        return td_fail(err, TD_ERR_INPUT, "must be a finite decimal number, got '%s'", q);
    }
    memcpy(s, text, len);
    s[len] = '\0';
    double v;
    if (parse_real(s, &v) != 0)
        return td_fail(err, TD_ERR_INPUT, "must be a finite decimal number, got '%s'",
                       text_escape(q, sizeof q, s));
    td_status st = param_set_entry_user(block, b, d, entry, v, err);
    if (!st && index)
        *index = param_map_index(field(block, b, d), entry);
    return st;
}
