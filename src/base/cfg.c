/* cfg_: reading a case from INI files (inih) into a parameter block, with includes, `--set`
 * overrides, required-key and cross-key checks, and a record of where every value came from
 * (see include/tdsim/cfg.h).
 *
 * Invariant: every value that cfg stores in the block through param_set_text has exactly one
 * cfg_rec appended (in order of application), so the origin of a value is the most recent
 * matching record; everything else in the block is a default.  A struct cfg owns all of its
 * memory (file names, records, a copy of the caller's bindings); the sections and parameter
 * descriptors the bindings point to are static tables.
 * cfg_load starts from param_set_defaults.  The first error in reading order is the one reported
 * (reading stops at it, except that inih reports a syntax error only at the end of its file); on
 * failure the block is partly filled and must not be used.
 *
 * inih (Debian r55) is driven through ini_parse_stream with our own line reader, which counts
 * lines (the handler gets no line number) and rejects what inih would silently misread: indented
 * lines (continuation lines) and unknown [sections] (reported at the section line).  Blank and
 * comment lines reach inih as "\n".
 *
 * Long lines.  Debian builds inih with a 200-byte line buffer (INI_MAX_LINE), which would cut a
 * long line in two.  Our reader reads each physical line into a fixed buffer of CFG_LINE_MAX
 * characters (never more: a file without a newline cannot grow memory) and rejects a longer line
 * or a NUL byte.  A line that fits inih's buffer is handed over as it is; a longer one is handed
 * over as a short stand-in with the same meaning: "[name]" for a section line, "name=" for a
 * "name = value" line, whose value we cut out ourselves by inih's own rules (the name ends at the
 * first '=' or ':', an inline comment starts at a ';' after white space, white space around is
 * trimmed) and give to the handler in place of the stand-in's empty value.  A long line that is
 * neither is handed over as "malformed", which inih reports at its line number.
 *
 * Files.  Only regular files are read: a directory, device, pipe or socket given as the case or
 * an include is an error at once (opened with O_NONBLOCK, so that not even a pipe blocks).
 * Every message that quotes file content (lines, names, values, paths) goes through text_escape.
 */
#include "tdsim/cfg.h"
#include "tdsim/text.h"

#include <ini.h>

#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#define CFG_LINE_MAX 4096 /* longest line of a case file, in characters without the line end */
#define CFG_QUOTE_MAX 256 /* longest quotation of file content in a message */
#define CFG_MAX_DEPTH 8   /* include nesting below the case file */
#define CFG_NAME_MAX 256  /* longest "section.key" accepted from --set */
#define CFG_SUGGEST_MAX 2 /* edit distance for "did you mean" */

/* One application of a value: which parameter (element), from where. */
typedef struct cfg_rec {
    const param_desc *d;
    int cyl;       /* -1: "key" (every cylinder of a PARAM_REAL_CYL), else key_cyl(cyl+1) */
    int slot;      /* the element of a family of sections, else 0 */
    char entry[PARAM_NAME_MAX]; /* the entry of a map ("" for other types) */
    size_t file;   /* index into cfg.files */
    int line;      /* 0 for --set and other labels */
    int instance;  /* which reading of a file or which --set (duplicate detection) */
} cfg_rec;

/* An instance of a family of sections ([measurement.motored]) and its element in the block. */
typedef struct cfg_inst {
    size_t bind;   /* index of the family's binding */
    int slot;
    char name[PARAM_NAME_MAX];
} cfg_inst;

struct cfg {
    param_binding *bind; /* owned copy */
    size_t nbind;
    cfg_inst *inst;      /* the family instances named so far, in order of appearance */
    size_t ninst;
    char *case_path;
    char *case_name;
    char **files; /* distinct origin names ("cases/x.ini", "--set", "sweep variant 3") */
    size_t nfiles;
    cfg_rec *recs;
    size_t nrecs, caprecs;
    int ninstances;
};

/* State shared by every file of one cfg_load. */
typedef struct cfg_load_state {
    cfg *c;
    void *block;
    td_error *err;
    td_status status; /* first failure; TD_OK while reading goes well */
} cfg_load_state;

/* One file being read (a stack of them through parent while includes nest). */
typedef struct cfg_file {
    cfg_load_state *ld;
    const struct cfg_file *parent;
    FILE *f;
    const char *path;          /* as shown in messages (owned by cfg.files) */
    size_t file;               /* its index in cfg.files */
    char dir[PARAM_STR_MAX];   /* directory that relative paths in it are resolved against */
    dev_t dev;                 /* identity, for include cycles */
    ino_t ino;
    int depth;                 /* 0 for the case file */
    int instance;
    int lineno;                /* physical lines read so far */
    int fail_line;             /* line of the error reported while reading this file, or 0 */
    int seen_section;          /* a "[...]" line has been read */
    char line[CFG_LINE_MAX + 2]; /* the current physical line (a '\r' may precede its '\n') */
    const char *text;          /* the current line without line end (and BOM) */
    int standin;               /* inih got a stand-in for the current line: use value below */
    const char *value;         /* the value of the current long "name = value" line */
} cfg_file;

/* --- small helpers ---------------------------------------------------------------------- */

/* Copy s[0..len) trimmed of surrounding white space into out (n bytes); returns 0 if it fit. */
static int trim_copy(char *out, size_t n, const char *s, size_t len)
{
    while (len > 0 && isspace((unsigned char)*s)) {
        s++;
        len--;
    }
    while (len > 0 && isspace((unsigned char)s[len - 1]))
        len--;
    if (len >= n)
        return -1;
    memcpy(out, s, len);
    out[len] = '\0';
    return 0;
}

/* The binding of the section named name, or NULL. */
static const param_binding *find_section(const cfg *c, const char *name)
{
    for (size_t i = 0; i < c->nbind; i++)
        if (strcmp(c->bind[i].sec->name, name) == 0)
            return &c->bind[i];
    return NULL;
}

/* "a, b, c": the names of every bound section. */
static void section_list(const cfg *c, char *out, size_t n)
{
    size_t used = 0;
    out[0] = '\0';
    for (size_t i = 0; i < c->nbind && used < n; i++) {
        if (find_section(c, c->bind[i].sec->name) != &c->bind[i])
            continue; /* a further part of a section named already */
        int w = snprintf(out + used, n - used, "%s%s%s", i ? ", " : "", c->bind[i].sec->name,
                         c->bind[i].sec->family_max > 0 ? ".NAME" : "");
        if (w < 0)
            break;
        used += (size_t)w;
    }
}

/* The section named name: an ordinary one, or "family.INSTANCE" of a named instance.  *e
 * receives the binding to use (a family's element), *slot (may be NULL) its slot (0 for an
 * ordinary section), *base (may be NULL) the binding of the section itself; returns 0 if there
 * is no such section. */
static int resolve_section(const cfg *c, const char *name, param_binding *e, int *slot,
                           const param_binding **base)
{
    const param_binding *b = find_section(c, name);
    if (b && b->sec->family_max <= 0) {
        *e = *b;
        if (slot)
            *slot = 0;
        if (base)
            *base = b;
        return 1;
    }
    const char *dot = strchr(name, '.');
    if (!dot)
        return 0;
    for (size_t i = 0; i < c->ninst; i++) {
        const param_section *s = c->bind[c->inst[i].bind].sec;
        const size_t fl = strlen(s->name);
        if ((size_t)(dot - name) == fl && strncmp(name, s->name, fl) == 0 &&
            strcmp(dot + 1, c->inst[i].name) == 0) {
            *e = param_family_element(&c->bind[c->inst[i].bind], c->inst[i].slot);
            if (slot)
                *slot = c->inst[i].slot;
            if (base)
                *base = &c->bind[c->inst[i].bind];
            return 1;
        }
    }
    return 0;
}

/* key in the section resolved as (*eb, sb): in the family element, or in whichever part of an
 * ordinary section declares it (*eb then becomes that part's binding); NULL if none does. */
static const param_desc *find_key(const cfg *c, const param_binding *sb, param_binding *eb,
                                  const char *key, int *cyl)
{
    if (sb->sec->family_max > 0)
        return param_find(sb, 1, sb->sec->name, key, NULL, cyl);
    const param_binding *part = NULL;
    const param_desc *d = param_find(c->bind, c->nbind, sb->sec->name, key, &part, cyl);
    if (d)
        *eb = *part;
    return d;
}

/* The family binding named by the part of name before its first '.', or NULL. */
static const param_binding *family_of(const cfg *c, const char *name, const char **instance)
{
    const char *dot = strchr(name, '.');
    if (!dot)
        return NULL;
    for (size_t i = 0; i < c->nbind; i++) {
        const param_section *s = c->bind[i].sec;
        const size_t fl = strlen(s->name);
        if (s->family_max > 0 && (size_t)(dot - name) == fl && strncmp(name, s->name, fl) == 0) {
            *instance = dot + 1;
            return &c->bind[i];
        }
    }
    return NULL;
}

/* Record that instance of family b has element slot; returns 0, or -1 when out of memory. */
static int add_instance(cfg *c, const param_binding *b, const char *instance, int slot)
{
    const size_t bi = (size_t)(b - c->bind);
    for (size_t i = 0; i < c->ninst; i++)
        if (c->inst[i].bind == bi && strcmp(c->inst[i].name, instance) == 0)
            return 0;
    cfg_inst *grown = realloc(c->inst, (c->ninst + 1) * sizeof *grown);
    if (!grown)
        return -1;
    c->inst = grown;
    cfg_inst *in = &c->inst[c->ninst++];
    memset(in, 0, sizeof *in);
    in->bind = bi;
    in->slot = slot;
    snprintf(in->name, sizeof in->name, "%s", instance);
    return 0;
}

/* Hints for an unknown key from one part s of a section: a note on a bad cylinder suffix into
 * out, or the nearest key so far into *best_io, *hit_io, *hit_cyl_io ("stem_cylN" matched by its
 * stem against per-cylinder keys; the suffix into *suf_out). */
static void suggest_in(const param_section *s, const char *key, char *out, size_t n,
                       size_t *best_io, const param_desc **hit_io, int *hit_cyl_io,
                       const char **suf_out)
{
    out[0] = '\0';
    /* split off a "_cylN" suffix */
    const char *suf = NULL;
    for (const char *p = strstr(key, "_cyl"); p; p = strstr(p + 1, "_cyl"))
        suf = p;
    if (suf && (!suf[4] || strspn(suf + 4, "0123456789") != strlen(suf + 4)))
        suf = NULL;
    char stem[CFG_NAME_MAX] = "";
    if (suf && (size_t)(suf - key) < sizeof stem) {
        memcpy(stem, key, (size_t)(suf - key));
        stem[suf - key] = '\0';
    } else {
        suf = NULL;
    }

    size_t best = *best_io;
    const param_desc *hit = *hit_io;
    int hit_cyl = *hit_cyl_io;
    for (size_t i = 0; i < s->n; i++) {
        const param_desc *d = &s->params[i];
        if (suf && strcmp(stem, d->key) == 0) {
            if (d->type == PARAM_REAL_CYL)
                snprintf(out, n, "; cylinder %s is out of range 1..%d", suf + 4, TD_MAX_CYL);
            else
                snprintf(out, n, "; '%s' is not a per-cylinder key", d->key);
            return;
        }
        size_t e = text_edit_distance(key, d->key);
        if (e < best) {
            best = e;
            hit = d;
            hit_cyl = 0;
        }
        if (suf && d->type == PARAM_REAL_CYL) {
            e = text_edit_distance(stem, d->key);
            if (e < best) {
                best = e;
                hit = d;
                hit_cyl = 1;
            }
        }
    }
    *best_io = best;
    *hit_io = hit;
    *hit_cyl_io = hit_cyl;
    if (hit_cyl)
        *suf_out = suf;
}

/* A hint for an unknown key of the section bound at sb (every part of it): "; did you mean
 * 'bore_mm'?" (nearest key within edit distance 2), a note on a bad cylinder suffix, or "". */
static void suggest_key(const cfg *c, const param_binding *sb, const char *key, char *out,
                        size_t n)
{
    out[0] = '\0';
    size_t best = SIZE_MAX;
    const param_desc *hit = NULL;
    int hit_cyl = 0;
    const char *suf = NULL;
    for (size_t i = 0; i < c->nbind; i++) {
        const param_section *s = c->bind[i].sec;
        if (s != sb->sec && (sb->sec->family_max > 0 || strcmp(s->name, sb->sec->name) != 0))
            continue;
        suggest_in(s, key, out, n, &best, &hit, &hit_cyl, &suf);
        if (out[0])
            return;
    }
    if (hit && best <= CFG_SUGGEST_MAX)
        snprintf(out, n, "; did you mean '%s%s'?", hit->key, hit_cyl ? suf : "");
}

/* Index of name in c->files (added if new), or SIZE_MAX when out of memory. */
static size_t intern_file(cfg *c, const char *name)
{
    for (size_t i = 0; i < c->nfiles; i++)
        if (strcmp(c->files[i], name) == 0)
            return i;
    char **grown = realloc(c->files, (c->nfiles + 1) * sizeof *grown);
    if (!grown)
        return SIZE_MAX;
    c->files = grown;
    if (!(c->files[c->nfiles] = strdup(name)))
        return SIZE_MAX;
    return c->nfiles++;
}

/* Append a record; returns 0, or -1 when out of memory. */
static int add_rec(cfg *c, const param_desc *d, int cyl, int slot, const char *entry, size_t file,
                   int line, int instance)
{
    if (c->nrecs == c->caprecs) {
        size_t cap = c->caprecs ? 2 * c->caprecs : 64;
        cfg_rec *grown = realloc(c->recs, cap * sizeof *grown);
        if (!grown)
            return -1;
        c->recs = grown;
        c->caprecs = cap;
    }
    cfg_rec *r = &c->recs[c->nrecs++];
    *r = (cfg_rec){.d = d, .cyl = cyl, .slot = slot, .file = file, .line = line,
                   .instance = instance};
    snprintf(r->entry, sizeof r->entry, "%s", entry ? entry : "");
    return 0;
}

/* --- reading one file ------------------------------------------------------------------- */

/* Report "FILE:LINE: message" for the current line of fp (first error only); returns 0, the
 * inih handler's "stop" value. */
static int file_fail(cfg_file *fp, td_status code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static int file_fail(cfg_file *fp, td_status code, const char *fmt, ...)
{
    fp->fail_line = fp->lineno;
    if (fp->ld->status != TD_OK)
        return 0;
    char msg[TD_ERROR_MSG_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    fp->ld->status = td_fail(fp->ld->err, code, "%s:%d: %s", fp->path, fp->lineno, msg);
    return 0;
}

/* What next_line found. */
enum { LINE_EOF = 0, LINE_OK = 1, LINE_READ_ERROR = -1, LINE_TOO_LONG = -2, LINE_NUL = -3 };

/* Read the next physical line of fp's file into fp->line without its line end ("\n", "\r\n")
 * and, on line 1, without a UTF-8 byte order mark; fp->text points at it and fp->lineno counts
 * it.  Never reads more than CFG_LINE_MAX + 2 bytes of a line before it decides. */
static int next_line(cfg_file *fp)
{
    size_t len = 0;
    int ch;
    fp->text = "";
    while ((ch = getc(fp->f)) != EOF && ch != '\n') {
        if (len == 0)
            fp->lineno++;
        if (ch == '\0')
            return LINE_NUL;
        if (len > CFG_LINE_MAX) /* one byte more than the limit may still be a '\r' */
            return LINE_TOO_LONG;
        fp->line[len++] = (char)ch;
    }
    if (ch == EOF && ferror(fp->f))
        return LINE_READ_ERROR;
    if (ch == EOF && len == 0)
        return LINE_EOF;
    if (ch == '\n' && len == 0)
        fp->lineno++;
    while (len > 0 && fp->line[len - 1] == '\r')
        len--;
    if (len > CFG_LINE_MAX)
        return LINE_TOO_LONG;
    fp->line[len] = '\0';
    const char *t = fp->line;
    if (fp->lineno == 1 && len >= 3 && (unsigned char)t[0] == 0xEF &&
        (unsigned char)t[1] == 0xBB && (unsigned char)t[2] == 0xBF)
        t += 3;
    fp->text = t;
    return LINE_OK;
}

/* next_line, with its failures reported; 1 for a line, 0 at the end or after an error. */
static int next_line_checked(cfg_file *fp)
{
    switch (next_line(fp)) {
    case LINE_OK: return 1;
    case LINE_EOF: return 0; /* end of file */
    case LINE_READ_ERROR:
        file_fail(fp, TD_ERR_IO, "read error: %s", strerror(errno));
        return 0;
    case LINE_TOO_LONG:
        file_fail(fp, TD_ERR_INPUT, "line longer than %d characters", CFG_LINE_MAX);
        return 0;
    default:
        file_fail(fp, TD_ERR_INPUT, "NUL byte in the line (is this a binary file?)");
        return 0;
    }
}

/* The first character of s that is in chars (NULL: none) or starts an inline comment (a ';'
 * after white space), or the end of s: inih's own rule (INI_ALLOW_INLINE_COMMENTS, prefix ";"). */
static const char *find_chars_or_comment(const char *s, const char *chars)
{
    int after_space = 0;
    for (; *s; s++) {
        if (chars && strchr(chars, *s))
            break;
        if (after_space && *s == ';')
            break;
        after_space = isspace((unsigned char)*s);
    }
    return s;
}

/* A "[family.INSTANCE]" line: check the name (inih keeps PARAM_SECTION_NAME_MAX characters of
 * a section name) and claim the instance's element of the block.  Returns 0 on error. */
static int family_section(cfg_file *fp, const param_binding *b, const char *name,
                          const char *instance)
{
    char quoted[CFG_QUOTE_MAX], qi[CFG_QUOTE_MAX];
    const param_section *s = b->sec;
    if (strlen(name) > PARAM_SECTION_NAME_MAX)
        return file_fail(fp, TD_ERR_INPUT, "[%s]: section name longer than %d characters",
                         text_escape(quoted, sizeof quoted, name), PARAM_SECTION_NAME_MAX);
    if (!param_instance_name_ok(instance))
        return file_fail(fp, TD_ERR_INPUT, "[%s]: the name after '%s.' must be letters, digits, "
                         "'_' or '-', got '%s'", text_escape(quoted, sizeof quoted, name),
                         s->name, text_escape(qi, sizeof qi, instance));
    const int slot = param_family_claim(fp->ld->block, b, instance);
    if (slot < 0)
        return file_fail(fp, TD_ERR_INPUT, "[%s]: more than %d [%s.NAME] sections", name,
                         s->family_max, s->name);
    if (add_instance(fp->ld->c, b, instance, slot) != 0)
        return file_fail(fp, TD_ERR_NOMEM, "out of memory");
    return 1;
}

/* Check a "[name]" line (inih's rules: the name ends at ']', an inline ';' comment preceded by
 * white space ends the line); an unknown name is an error here, at its own line.  A line without
 * ']' is left to inih, which reports it as malformed.  Returns 0 on error. */
static int check_section_line(cfg_file *fp, const char *p)
{
    fp->seen_section = 1;
    const char *q = find_chars_or_comment(p + 1, "]");
    if (*q != ']')
        return 1;
    char name[CFG_NAME_MAX];
    size_t len = (size_t)(q - (p + 1));
    if (len >= sizeof name)
        len = sizeof name - 1;
    memcpy(name, p + 1, len);
    name[len] = '\0';
    char known[TD_ERROR_MSG_MAX / 2], quoted[CFG_QUOTE_MAX];
    const param_binding *b = find_section(fp->ld->c, name);
    if (b && b->sec->family_max <= 0)
        return 1;
    if (b) /* a family's bare name */
        return file_fail(fp, TD_ERR_INPUT, "[%s]: name the section: [%s.NAME] (any number up to "
                         "%d, each with its own name)", b->sec->name, b->sec->name,
                         b->sec->family_max);
    const char *instance = NULL;
    if ((b = family_of(fp->ld->c, name, &instance)) != NULL)
        return family_section(fp, b, name, instance);
    section_list(fp->ld->c, known, sizeof known);
    return file_fail(fp, TD_ERR_INPUT, "[%s]: unknown section (known: %s)",
                     text_escape(quoted, sizeof quoted, name), known);
}

/* Put the stand-in for fp's current line, which does not fit inih's num-byte buffer, into str
 * (see the file comment); returns str, or NULL after an error. */
static char *stand_in(cfg_file *fp, char *str, size_t num)
{
    char *t = fp->line + (fp->text - fp->line); /* the line, writable */
    if (*t == '[') {
        const char *end = find_chars_or_comment(t + 1, "]");
        size_t nl = (size_t)(end - (t + 1));
        if (*end != ']')
            nl = 0; /* "[" alone: inih reports the missing ']' */
        if (nl + 4 > num) { /* a known section's name always fits */
            file_fail(fp, TD_ERR_INPUT, "section name too long (%zu characters)", nl);
            return NULL;
        }
        str[0] = '[';
        memcpy(str + 1, t + 1, nl);
        memcpy(str + 1 + nl, *end == ']' ? "]\n" : "\n", *end == ']' ? 3 : 2);
        return str;
    }
    char *end = t + (find_chars_or_comment(t, "=:") - t);
    if (*end != '=' && *end != ':') {
        memcpy(str, "malformed\n", 11); /* no '=': inih reports the line as malformed */
        return str;
    }
    size_t nl = (size_t)(end - t);
    while (nl > 0 && isspace((unsigned char)t[nl - 1]))
        nl--;
    if (nl + 3 > num) {
        file_fail(fp, TD_ERR_INPUT, "key name too long (%zu characters)", nl);
        return NULL;
    }
    char *value = end + 1;
    *(value + (find_chars_or_comment(value, NULL) - value)) = '\0';
    while (isspace((unsigned char)*value))
        value++;
    size_t vl = strlen(value);
    while (vl > 0 && isspace((unsigned char)value[vl - 1]))
        value[--vl] = '\0';
    memcpy(str, t, nl);
    memcpy(str + nl, "=\n", 3);
    fp->standin = 1;
    fp->value = value;
    return str;
}

/* inih reader: the next line of the file into str (num bytes), counted in fp->lineno; NULL at
 * the end of the file or after an error. */
static char *read_line(char *str, int num, void *stream)
{
    cfg_file *fp = stream;
    fp->standin = 0;
    fp->value = NULL;
    if (fp->ld->status != TD_OK || num < 16)
        return NULL;
    if (!next_line_checked(fp))
        return NULL; /* end of file, or an error (reported) */
    const char *t = fp->text;
    const char *p = t;
    while (isspace((unsigned char)*p))
        p++;
    if (*p == '\0' || *p == ';' || *p == '#') {
        memcpy(str, "\n", 2); /* blank or comment */
        return str;
    }
    if (p != t) {
        char quoted[CFG_QUOTE_MAX];
        file_fail(fp, TD_ERR_INPUT,
                  "continuation lines are not supported (the line is indented): '%s'",
                  text_escape(quoted, sizeof quoted, t));
        return NULL;
    }
    if (*p == '[' && !check_section_line(fp, p))
        return NULL;
    size_t len = strlen(t);
    if (len + 2 > (size_t)num)
        return stand_in(fp, str, (size_t)num);
    memcpy(str, t, len);
    memcpy(str + len, "\n", 2);
    return str;
}

/* Open path for reading as fp: a regular file only (O_NONBLOCK: a pipe must not block us).
 * Fills f, dev, ino.  Returns TD_OK, or TD_ERR_INPUT with the reason in why (n bytes), or
 * TD_ERR_NOMEM. */
static td_status open_file(cfg_file *fp, const char *path, char *why, size_t n)
{
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        snprintf(why, n, "%s", strerror(errno));
        return TD_ERR_INPUT;
    }
    struct stat st;
    const char *kind = NULL;
    if (fstat(fd, &st) != 0)
        kind = strerror(errno);
    else if (S_ISDIR(st.st_mode))
        kind = strerror(EISDIR);
    else if (S_ISCHR(st.st_mode))
        kind = "not a regular file (a character device)";
    else if (S_ISBLK(st.st_mode))
        kind = "not a regular file (a block device)";
    else if (S_ISFIFO(st.st_mode))
        kind = "not a regular file (a pipe)";
    else if (!S_ISREG(st.st_mode))
        kind = "not a regular file";
    if (kind) {
        snprintf(why, n, "%s", kind);
        close(fd);
        return TD_ERR_INPUT;
    }
    FILE *f = fdopen(fd, "r");
    if (!f) {
        close(fd);
        return TD_ERR_NOMEM;
    }
    fp->f = f;
    fp->dev = st.st_dev;
    fp->ino = st.st_ino;
    return TD_OK;
}

/* Close fp's file. */
static void close_file(cfg_file *fp)
{
    if (fp->f)
        fclose(fp->f);
    fp->f = NULL;
}

/* Set fp's display name (escaped) and directory from path; returns 0, or -1 (error reported). */
static int name_file(cfg_file *fp, const char *path)
{
    cfg *c = fp->ld->c;
    const char *slash = strrchr(path, '/');
    size_t dl = slash ? (size_t)(slash - path) : 0;
    size_t pl = strlen(path);
    if (pl >= PARAM_STR_MAX) {
        char quoted[CFG_QUOTE_MAX];
        fp->ld->status = td_fail(fp->ld->err, TD_ERR_INPUT,
                                 "cannot open '%s': path is too long (at most %d characters)",
                                 text_escape(quoted, sizeof quoted, path), PARAM_STR_MAX - 1);
        return -1;
    }
    if (!slash)
        memcpy(fp->dir, ".", 2);
    else if (dl == 0)
        memcpy(fp->dir, "/", 2);
    else {
        memcpy(fp->dir, path, dl);
        fp->dir[dl] = '\0';
    }
    char *shown = malloc(TEXT_ESCAPED_MAX(pl));
    fp->file = shown ? intern_file(c, text_escape(shown, TEXT_ESCAPED_MAX(pl), path)) : SIZE_MAX;
    free(shown);
    if (fp->file == SIZE_MAX) {
        fp->ld->status = td_fail(fp->ld->err, TD_ERR_NOMEM, "out of memory");
        return -1;
    }
    fp->path = c->files[fp->file];
    fp->instance = ++c->ninstances;
    return 0;
}

static td_status parse_file(cfg_file *fp);

/* The include statement "include = value" of fp: resolve, check depth and cycles, read it. */
static int do_include(cfg_file *fp, const char *value)
{
    /* resolve the path like a PARAM_PATH value, relative to this file's directory */
    static const param_desc include_desc = {.key = "include", .type = PARAM_PATH, .unit = "-",
                                            .doc = "file read at this point"};
    static const param_section include_sec = {.name = "", .params = &include_desc, .n = 1};
    const param_binding ib = {.sec = &include_sec, .offset = 0};
    char path[PARAM_STR_MAX], quoted[CFG_QUOTE_MAX], why[128];
    td_error e;
    if (!*value)
        return file_fail(fp, TD_ERR_INPUT, "include: empty path");
    if (param_set_text(path, &ib, &include_desc, -1, value, fp->dir, &e) != TD_OK)
        return file_fail(fp, e.code, "include: %s", e.msg);
    text_escape(quoted, sizeof quoted, path);
    if (fp->depth >= CFG_MAX_DEPTH)
        return file_fail(fp, TD_ERR_INPUT, "include: nested more than %d deep at '%s'",
                         CFG_MAX_DEPTH, quoted);

    cfg_file child = {.ld = fp->ld, .parent = fp, .depth = fp->depth + 1};
    td_status os = open_file(&child, path, why, sizeof why);
    if (os == TD_ERR_NOMEM)
        return file_fail(fp, TD_ERR_NOMEM, "out of memory");
    if (os != TD_OK)
        return file_fail(fp, TD_ERR_INPUT, "include: cannot open '%s': %s", quoted, why);
    for (const cfg_file *a = fp; a; a = a->parent) {
        if (a->dev != child.dev || a->ino != child.ino)
            continue;
        /* cycle: list the chain from the file that is read again down to this one */
        char chain[TD_ERROR_MSG_MAX] = "";
        size_t used = 0;
        const cfg_file *stack[CFG_MAX_DEPTH + 1];
        int n = 0;
        for (const cfg_file *s = fp; s && n <= CFG_MAX_DEPTH; s = s->parent) {
            stack[n++] = s;
            if (s == a)
                break;
        }
        for (int i = n - 1; i >= 0 && used < sizeof chain; i--) {
            int w = snprintf(chain + used, sizeof chain - used, "%s -> ", stack[i]->path);
            if (w < 0)
                break;
            used += (size_t)w;
        }
        close_file(&child);
        return file_fail(fp, TD_ERR_INPUT, "include: cycle: %s%s", chain, quoted);
    }
    td_status st = TD_OK;
    if (name_file(&child, path) == 0)
        st = parse_file(&child);
    else
        st = fp->ld->status;
    close_file(&child);
    if (st != TD_OK) {
        fp->fail_line = fp->lineno;
        return 0;
    }
    return 1;
}

/* inih handler: one "name = value" of fp's current line. Returns 1 to go on, 0 on error. */
static int on_pair(void *user, const char *section, const char *name, const char *value)
{
    cfg_file *fp = user;
    cfg_load_state *ld = fp->ld;
    cfg *c = ld->c;
    char quoted[CFG_QUOTE_MAX];
    if (ld->status != TD_OK)
        return 0;
    if (fp->standin)
        value = fp->value; /* the long line's value, cut out by stand_in */
    if (!*name)
        return file_fail(fp, TD_ERR_INPUT, "malformed line: '%s'",
                         text_escape(quoted, sizeof quoted, fp->text));
    if (strcmp(name, "include") == 0) {
        if (*section || fp->seen_section)
            return file_fail(fp, TD_ERR_INPUT, "include must come before the first section");
        return do_include(fp, value);
    }
    if (!*section && !fp->seen_section)
        return file_fail(fp, TD_ERR_INPUT, "'%s' outside a section",
                         text_escape(quoted, sizeof quoted, name));
    param_binding eb;
    const param_binding *sb = NULL;
    int slot = 0;
    if (!resolve_section(c, section, &eb, &slot, &sb)) {
        /* normally caught at the section line; this covers names inih truncates */
        char known[TD_ERROR_MSG_MAX / 2];
        section_list(c, known, sizeof known);
        return file_fail(fp, TD_ERR_INPUT, "[%s]: unknown section (known: %s)",
                         text_escape(quoted, sizeof quoted, section), known);
    }
    int cyl = -1;
    const param_desc *d = find_key(c, sb, &eb, name, &cyl);
    if (!d) {
        char hint[CFG_NAME_MAX + 64];
        suggest_key(c, sb, name, hint, sizeof hint);
        return file_fail(fp, TD_ERR_INPUT, "%s.%s: unknown key%s", section,
                         text_escape(quoted, sizeof quoted, name), hint);
    }
    const char *entry = param_is_map(d->type) ? strchr(name, '.') : NULL;
    entry = entry ? entry + 1 : "";
    for (size_t i = 0; i < c->nrecs; i++) {
        const cfg_rec *r = &c->recs[i];
        if (r->instance == fp->instance && r->d == d && r->cyl == cyl && r->slot == slot &&
            strcmp(r->entry, entry) == 0)
            return file_fail(fp, TD_ERR_INPUT, "%s.%s: already set at line %d", section,
                             text_escape(quoted, sizeof quoted, name), r->line);
    }
    td_error e;
    td_status st = param_is_map(d->type) && *entry
                       ? param_set_entry_text(ld->block, &eb, d, entry, value, NULL, &e)
                       : param_set_text(ld->block, &eb, d, cyl, value, fp->dir, &e);
    if (st != TD_OK)
        return file_fail(fp, e.code, "%s.%s: %s", section,
                         text_escape(quoted, sizeof quoted, name), e.msg);
    if (add_rec(c, d, cyl, slot, entry, fp->file, fp->lineno, fp->instance) != 0)
        return file_fail(fp, TD_ERR_NOMEM, "out of memory");
    return 1;
}

/* Line n of fp's file (re-read from the start), for a malformed-line message; "" if gone. */
static const char *line_at(cfg_file *fp, int n)
{
    if (fseek(fp->f, 0L, SEEK_SET) != 0)
        return "";
    clearerr(fp->f);
    for (fp->lineno = 0; fp->lineno < n;)
        if (next_line(fp) != LINE_OK)
            return "";
    return fp->text;
}

/* Read one opened, named file through inih; returns the load status. */
static td_status parse_file(cfg_file *fp)
{
    cfg_load_state *ld = fp->ld;
    int rv = ini_parse_stream(read_line, fp, on_pair, fp);
    if (rv > 0 && (ld->status == TD_OK || rv < fp->fail_line)) {
        /* inih found a syntax error at line rv, before any error of ours */
        char quoted[CFG_QUOTE_MAX];
        text_escape(quoted, sizeof quoted, line_at(fp, rv));
        ld->status = td_fail(ld->err, TD_ERR_INPUT, "%s:%d: malformed line: '%s'", fp->path, rv,
                             quoted);
    } else if (ld->status == TD_OK && rv == -2) {
        ld->status = td_fail(ld->err, TD_ERR_NOMEM, "%s: out of memory", fp->path);
    } else if (ld->status == TD_OK && rv < 0) {
        ld->status = td_fail(ld->err, TD_ERR_IO, "%s: the INI reader failed (%d)", fp->path, rv);
    }
    return ld->status;
}

/* --- the cfg object --------------------------------------------------------------------- */

/* A new, empty origin record for the case file path. */
static cfg *cfg_new(const char *path, const param_binding *bind, size_t nbind)
{
    cfg *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    param_binding *copy = malloc((nbind ? nbind : 1) * sizeof *copy);
    if (!copy) {
        free(c);
        return NULL;
    }
    memcpy(copy, bind, nbind * sizeof *copy);
    c->bind = copy;
    c->nbind = nbind;
    c->case_path = strdup(path);
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    c->case_name = strdup(base);
    if (!c->case_path || !c->case_name) {
        cfg_free(c);
        return NULL;
    }
    char *dot = strrchr(c->case_name, '.');
    if (dot && dot != c->case_name)
        *dot = '\0';
    return c;
}

/* Free the origin record (NULL is fine). */
void cfg_free(cfg *c)
{
    if (!c)
        return;
    for (size_t i = 0; i < c->nfiles; i++)
        free(c->files[i]);
    free(c->files);
    free(c->recs);
    free(c->inst);
    free(c->case_path);
    free(c->case_name);
    free(c->bind);
    free(c);
}

/* Check that every required key was set ("key", or every element "key_cylN"), in every
 * ordinary section and in every named instance of a family. */
static td_status check_required(const cfg *c, td_error *err)
{
    for (size_t i = 0; i < c->nbind; i++) {
        const param_section *s = c->bind[i].sec;
        const int family = s->family_max > 0;
        const size_t nel = family ? c->ninst : 1;
        for (size_t in = 0; in < nel; in++) {
            if (family && c->inst[in].bind != i)
                continue;
            const int slot = family ? c->inst[in].slot : 0;
            char shown[PARAM_SECTION_NAME_MAX + PARAM_NAME_MAX + 2];
            snprintf(shown, sizeof shown, "%s%s%s", s->name, family ? "." : "",
                     family ? c->inst[in].name : "");
            for (size_t j = 0; j < s->n; j++) {
                const param_desc *d = &s->params[j];
                if (!(d->flags & PARAM_REQUIRED))
                    continue;
                int whole = 0, ncyl = 0, seen[TD_MAX_CYL] = {0};
                for (size_t k = 0; k < c->nrecs; k++) {
                    const cfg_rec *r = &c->recs[k];
                    if (r->d != d || r->slot != slot)
                        continue;
                    if (r->cyl < 0)
                        whole = 1;
                    else if (!seen[r->cyl]) {
                        seen[r->cyl] = 1;
                        ncyl++;
                    }
                }
                if (whole || ncyl == TD_MAX_CYL)
                    continue;
                if (ncyl > 0)
                    return td_fail(err, TD_ERR_INPUT,
                                   "%s: %s.%s: required key missing (%s_cylN sets one cylinder "
                                   "only)", c->case_path, shown, d->key, d->key);
                return td_fail(err, TD_ERR_INPUT, "%s: %s.%s: required key missing",
                               c->case_path, shown, d->key);
            }
        }
    }
    return TD_OK;
}

/* Defaults, the case file and its includes, the --set list, required keys, validate. */
td_status cfg_load(const char *path, const char *const *sets, size_t nsets, void *block,
                   const param_binding *bind, size_t nbind, cfg **out, td_error *err)
{
    if (out)
        *out = NULL;
    cfg *c = cfg_new(path, bind, nbind);
    if (!c)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    param_set_defaults(block, bind, nbind);

    cfg_load_state ld = {.c = c, .block = block, .err = err, .status = TD_OK};
    cfg_file top = {.ld = &ld};
    char why[128], quoted[CFG_QUOTE_MAX];
    td_status os = open_file(&top, path, why, sizeof why);
    if (os != TD_OK) {
        cfg_free(c);
        if (os == TD_ERR_NOMEM)
            return td_fail(err, TD_ERR_NOMEM, "out of memory");
        return td_fail(err, TD_ERR_INPUT, "cannot open '%s': %s",
                       text_escape(quoted, sizeof quoted, path), why);
    }
    td_status st = name_file(&top, path) == 0 ? parse_file(&top) : ld.status;
    close_file(&top);
    for (size_t i = 0; i < nsets && st == TD_OK; i++)
        st = cfg_apply_set(c, block, sets[i], "--set", err);
    if (st == TD_OK)
        st = check_required(c, err);
    if (st == TD_OK)
        st = cfg_validate(c, block, err);
    if (st != TD_OK || !out)
        cfg_free(c);
    else
        *out = c;
    return st;
}

/* One "section.key=value" override, recorded with origin label (line 0). */
td_status cfg_apply_set(cfg *c, void *block, const char *assignment, const char *label,
                        td_error *err)
{
    if (!label)
        label = "--set";
    const char *eq = strchr(assignment, '=');
    char name[CFG_NAME_MAX];
    const char *dot = NULL;
    if (eq && trim_copy(name, sizeof name, assignment, (size_t)(eq - assignment)) == 0)
        dot = strchr(name, '.');
    char quoted[CFG_QUOTE_MAX];
    if (!dot || dot == name || !dot[1])
        return td_fail(err, TD_ERR_INPUT, "%s '%s': expected section.key=value", label,
                       text_escape(quoted, sizeof quoted, assignment));

    /* the section: "section", or "family.INSTANCE" for a family */
    char section[CFG_NAME_MAX];
    const char *inst = NULL;
    if (family_of(c, name, &inst) && strchr(inst, '.'))
        dot = strchr(inst, '.');
    memcpy(section, name, (size_t)(dot - name));
    section[dot - name] = '\0';
    const char *key = dot + 1;
    param_binding eb;
    const param_binding *sb = NULL;
    int slot = 0, cyl = -1;
    const param_desc *d = NULL;
    if (resolve_section(c, section, &eb, &slot, &sb))
        d = find_key(c, sb, &eb, key, &cyl);
    if (!d) {
        char hint[TD_ERROR_MSG_MAX];
        const char *fi = NULL;
        const param_binding *fam = family_of(c, section, &fi);
        if (sb) {
            suggest_key(c, sb, key, hint, sizeof hint);
        } else if (fam) {
            char names[TD_ERROR_MSG_MAX / 4] = "";
            size_t used = 0;
            for (size_t i = 0; i < c->ninst && used < sizeof names; i++) {
                if (&c->bind[c->inst[i].bind] != fam)
                    continue;
                int w = snprintf(names + used, sizeof names - used, "%s%s", used ? ", " : "",
                                 c->inst[i].name);
                if (w < 0)
                    break;
                used += (size_t)w;
            }
            snprintf(hint, sizeof hint, " (no section [%s]; the case names: %s)",
                     text_escape(quoted, sizeof quoted, section), used ? names : "none");
        } else {
            char known[TD_ERROR_MSG_MAX / 4];
            section_list(c, known, sizeof known);
            snprintf(hint, sizeof hint, " (no section '%s'; sections: %s)",
                     text_escape(quoted, sizeof quoted, section), known);
        }
        return td_fail(err, TD_ERR_INPUT, "%s %s: unknown key%s", label,
                       text_escape(quoted, sizeof quoted, name), hint);
    }
    td_error e;
    const char *entry = param_is_map(d->type) ? strchr(key, '.') : NULL;
    entry = entry ? entry + 1 : "";
    td_status st = param_is_map(d->type) && *entry
                       ? param_set_entry_text(block, &eb, d, entry, eq + 1, NULL, &e)
                       : param_set_text(block, &eb, d, cyl, eq + 1, NULL, &e);
    if (st != TD_OK)
        return td_fail(err, e.code, "%s %s: %s", label, text_escape(quoted, sizeof quoted, name),
                       e.msg);
    size_t file = intern_file(c, label);
    if (file == SIZE_MAX || add_rec(c, d, cyl, slot, entry, file, 0, ++c->ninstances) != 0)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    return TD_OK;
}

/* Run each section's validate with origins from c; the first failure wins. */
td_status cfg_validate(const cfg *c, const void *block, td_error *err)
{
    param_check chk = cfg_checker(c, err);
    for (size_t i = 0; i < c->nbind; i++) {
        const param_section *s = c->bind[i].sec;
        if (!s->validate)
            continue;
        const int nel = s->family_max > 0 ? s->family_max : 1;
        for (int k = 0; k < nel; k++) {
            if (s->family_max > 0 && !param_family_name(block, &c->bind[i], k)[0])
                continue; /* an unused element of a family */
            const param_binding e = param_family_element(&c->bind[i], k);
            td_error_clear(err);
            td_status st = s->validate((const char *)block + e.offset, &chk);
            if (st != TD_OK) {
                if (err && err->msg[0] == '\0')
                    td_fail(err, st, "%s: [%s]: validation failed", c->case_path, s->name);
                return st;
            }
        }
    }
    return TD_OK;
}

/* param_check origin callback: cfg_origin on the cfg in ctx. */
static void origin_cb(const void *ctx, const char *section, const char *key, int cyl,
                      param_origin *o)
{
    cfg_origin(ctx, section, key, cyl, o);
}

/* A param_check answering origins from c. */
param_check cfg_checker(const cfg *c, td_error *err)
{
    param_check chk = {.ctx = c, .origin = origin_cb, .err = err};
    return chk;
}

/* The most recent record for section.key (cylinder cyl, or any element for cyl < 0; a
 * "key_cylN" name selects that element; "map.ENTRY" that entry; a section "family.INSTANCE"
 * that instance), or NULL. */
static const cfg_rec *latest(const cfg *c, const char *section, const char *key, int cyl)
{
    if (!c || !section || !key)
        return NULL;
    int kc = -1, slot = 0;
    param_binding eb;
    const param_binding *sb = NULL;
    if (!resolve_section(c, section, &eb, &slot, &sb))
        return NULL;
    const param_desc *d = find_key(c, sb, &eb, key, &kc);
    if (!d)
        return NULL;
    if (kc >= 0)
        cyl = kc;
    const char *entry = param_is_map(d->type) ? strchr(key, '.') : NULL;
    for (size_t i = c->nrecs; i-- > 0;) {
        const cfg_rec *r = &c->recs[i];
        if (r->d == d && r->slot == slot && (cyl < 0 || r->cyl < 0 || r->cyl == cyl) &&
            (!entry || strcmp(r->entry, entry + 1) == 0))
            return r;
    }
    return NULL;
}

/* Origin of the current value: most recent record, else "" / 0 (default). */
void cfg_origin(const cfg *c, const char *section, const char *key, int cyl, param_origin *o)
{
    const cfg_rec *r = latest(c, section, key, cyl);
    o->file[0] = '\0';
    o->line = 0;
    if (r) {
        snprintf(o->file, sizeof o->file, "%s", c->files[r->file]);
        o->line = r->line;
    }
}

/* The case file as given to cfg_load. */
const char *cfg_case_path(const cfg *c)
{
    return c->case_path;
}

/* The case file name without directory and extension. */
const char *cfg_case_name(const cfg *c)
{
    return c->case_name;
}

/* True if a file or a --set gave section.key (or one of its elements) a value. */
int cfg_is_set(const cfg *c, const char *section, const char *key)
{
    return latest(c, section, key, -1) != NULL;
}

/* The section name of descriptor d among c's bindings ("?" if it is not bound). */
static const char *section_of(const cfg *c, const param_desc *d)
{
    for (size_t i = 0; i < c->nbind; i++) {
        const param_section *s = c->bind[i].sec;
        if (d >= s->params && d < s->params + s->n)
            return s->name;
    }
    return "?";
}

/* Every "key_cylN" record beyond the count held by count_key: the first in reading order fails. */
td_status cfg_check_cylinders(const cfg *c, const void *block, const char *count_key,
                              td_error *err)
{
    const param_binding *b = NULL;
    int kc = -1;
    const param_desc *cd = param_find_dotted(c->bind, c->nbind, count_key, &b, &kc);
    double v = 0;
    if (!cd || cd->type != PARAM_INT || kc >= 0 || param_get_user(block, b, cd, -1, &v, err))
        return td_fail(err, TD_ERR_INPUT, "cfg_check_cylinders: '%s' is not an integer key",
                       count_key);
    const int n = (int)v;
    for (size_t i = 0; i < c->nrecs; i++) {
        const cfg_rec *r = &c->recs[i];
        if (r->cyl < n)
            continue; /* "key" (cyl -1) or an existing cylinder */
        const char *file = c->files[r->file];
        if (r->line > 0)
            return td_fail(err, TD_ERR_INPUT,
                           "%s:%d: %s.%s_cyl%d: cylinder %d does not exist (%s = %d)", file,
                           r->line, section_of(c, r->d), r->d->key, r->cyl + 1, r->cyl + 1,
                           count_key, n);
        return td_fail(err, TD_ERR_INPUT, "%s %s.%s_cyl%d: cylinder %d does not exist (%s = %d)",
                       file, section_of(c, r->d), r->d->key, r->cyl + 1, r->cyl + 1, count_key,
                       n);
    }
    return TD_OK;
}

/* Distinct (parameter, element) pairs that a file or an override set. */
size_t cfg_keys_set(const cfg *c)
{
    size_t n = 0;
    for (size_t i = 0; i < c->nrecs; i++) {
        size_t j = 0;
        while (j < i && !(c->recs[j].d == c->recs[i].d && c->recs[j].cyl == c->recs[i].cyl &&
                          c->recs[j].slot == c->recs[i].slot &&
                          strcmp(c->recs[j].entry, c->recs[i].entry) == 0))
            j++;
        n += j == i;
    }
    return n;
}
