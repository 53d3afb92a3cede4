/* param_: the registry of model parameters.
 *
 * Every model parameter is declared exactly once, in the module that uses it, as a param_desc:
 * key (with its unit in the name: bore_mm, boost_bar, inertia_kgm2), type, unit, the factor to
 * SI, default, valid range and a one-line description.  A module groups its descriptors in a
 * param_section named for the INI section ([cylinder], [combustion], ...).  The configuration
 * reader (cfg_), `--set`, `tdsim params`, sweeps and the model handle's overrides find, parse,
 * check and store parameters through this one declaration.
 *
 * Storage: each section describes fields of one plain C struct (the module's *_params); the
 * struct lives inside the caller's parameter block at a binding offset.  Real values are stored
 * in SI: si = user * scale.  Ranges and defaults are stated in user units.
 *
 * Per-cylinder reals (PARAM_REAL_CYL) are arrays of TD_MAX_CYL doubles: "key = v" sets every
 * cylinder, "key_cylN = v" (N = 1..TD_MAX_CYL) sets cylinder N only, in order of appearance.
 *
 * Named reals (PARAM_REAL_MAP) hold up to PARAM_MAP_MAX entries named by the user: "key.NAME = v"
 * (sigma.p_bar = 0.05) sets entry NAME; what a NAME may be is for the section's own checks.
 * Named texts (PARAM_TEXT_MAP) are the same with a text value of up to PARAM_MAP_TEXT_MAX - 1
 * characters ("bounds.friction.c1 = 10 60"): the section's own code parses it.
 *
 * Parts of a section: an ordinary section may be bound in several parts, each a param_section
 * of the same name declaring some of its keys (the [effects] switches: one key from each
 * effect's file).  Lookups search every part; `tdsim params` prints the parts as one section.
 * A key is declared in one part only.
 *
 * Families of sections: a section with family_max > 0 is read as [name.INSTANCE] for up to
 * family_max instances named by the user ([measurement.motored], [measurement.full_load]); its
 * struct is then an array of family_max elements family_stride bytes apart, each keeping its
 * instance name at family_name_offset (empty: unused).  Its keys are named
 * "name.INSTANCE.key" on the command line and in overrides (param_resolve).
 *
 * Text is parsed strictly: numbers are decimal only (sign, digits, point, exponent: "140",
 * "-1.5e-3"; not "0x8C", "inf", "nan", "140mm"), and no value may contain control characters
 * (a tab is allowed).  Messages quote the value with its non-printable bytes as \xNN.
 */
#ifndef TDSIM_PARAM_H
#define TDSIM_PARAM_H

#include <stddef.h>
#include <stdio.h>
#include "tdsim/error.h"

#define TD_MAX_CYL 12
/* Size of a string or path field: a value as long as a whole case-file line (cfg reads lines of
 * up to 4096 characters) fits. */
#define PARAM_STR_MAX 4096
/* Size of an instance name of a family or an entry name of a map (with its terminator). */
#define PARAM_NAME_MAX 64
/* Entries of a PARAM_REAL_MAP or PARAM_TEXT_MAP. */
#define PARAM_MAP_MAX 32
/* Size of an entry's text in a PARAM_TEXT_MAP (with its terminator). */
#define PARAM_MAP_TEXT_MAX 256
/* Longest section name, family instances included: what the INI reader keeps of a
 * "[section]" line (inih's MAX_SECTION is 50 with the terminator). */
#define PARAM_SECTION_NAME_MAX 49

typedef enum param_type {
    PARAM_REAL,     /* double (SI) */
    PARAM_INT,      /* int */
    PARAM_BOOL,     /* int 0/1: true/false, yes/no, on/off, 1/0 */
    PARAM_ENUM,     /* int: index into choices "a|b|c" */
    PARAM_STRING,   /* char[PARAM_STR_MAX] */
    PARAM_PATH,     /* char[PARAM_STR_MAX]; a relative path is resolved against the directory of
                       the file that set it (the working directory for --set) */
    PARAM_REAL_CYL, /* double[TD_MAX_CYL] (SI), per cylinder */
    PARAM_INT_LIST, /* param_int_list: "1-5-3-6-2-4" or "1,5,3,6,2,4" */
    PARAM_REAL_MAP, /* param_real_map (SI): "key.NAME = v" for entries named by the user */
    PARAM_TEXT_MAP  /* param_text_map: "key.NAME = text" for entries named by the user */
} param_type;

/* flags */
#define PARAM_MIN_EXCL 0x1u /* value must be > min (default: >= min) */
#define PARAM_MAX_EXCL 0x2u /* value must be < max (default: <= max) */
#define PARAM_REQUIRED 0x4u /* no default: the configuration must set it */
#define PARAM_FIT 0x8u      /* a model constant that is uncertain and may be fitted to data */
#define PARAM_AUTO 0x10u    /* PARAM_REAL: the text "auto" is accepted and stored as NaN (the
                               value is then found by the code that uses it); a NaN default
                               means auto */

typedef struct param_int_list {
    int n;
    int v[TD_MAX_CYL];
} param_int_list;

/* Named reals: entry i is name[i] = v[i] (SI), i < n, in order of first appearance. */
typedef struct param_real_map {
    int n;
    char name[PARAM_MAP_MAX][PARAM_NAME_MAX];
    double v[PARAM_MAP_MAX];
} param_real_map;

/* Named texts: entry i is name[i] = text[i], i < n, in order of first appearance. */
typedef struct param_text_map {
    int n;
    char name[PARAM_MAP_MAX][PARAM_NAME_MAX];
    char text[PARAM_MAP_MAX][PARAM_MAP_TEXT_MAX];
} param_text_map;

typedef struct param_desc {
    const char *key;     /* INI key within the section, unit in the name */
    param_type type;
    const char *unit;    /* user unit ("mm", "bar", "1" for dimensionless, "-" non-numeric) */
    double scale;        /* SI value = user value * scale (REAL, REAL_CYL) */
    double def;          /* default in user units (numeric types; enum: index) */
    double min, max;     /* valid range in user units (numeric types) */
    unsigned flags;
    const char *choices; /* PARAM_ENUM: "idi|di" */
    const char *def_str; /* PARAM_STRING / PARAM_PATH / PARAM_INT_LIST default text, or NULL */
    size_t offset;       /* offsetof(module struct, field) */
    const char *doc;     /* one line */
} param_desc;

/* Reports a cross-key problem found by a section's validate function. */
typedef struct param_check param_check;

typedef struct param_section {
    const char *name; /* INI section, e.g. "cylinder" */
    const char *doc;  /* one line */
    const param_desc *params;
    size_t n;
    /* Optional cross-key checks on the filled struct (valve closing before opening, ...).
     * Report with param_fail and return its status; TD_OK if all is well. */
    td_status (*validate)(const void *sec_struct, const param_check *chk);
    /* A family of sections [name.INSTANCE] (see above) when family_max > 0: the number of
     * elements, their distance in bytes and where each keeps its instance name
     * (char[PARAM_NAME_MAX]).  validate is then called once per named element. */
    int family_max;
    size_t family_stride;
    size_t family_name_offset;
} param_section;

/* A section placed in a caller's parameter block. */
typedef struct param_binding {
    const param_section *sec;
    size_t offset; /* offsetof(block, member) */
} param_binding;

/* A registry assembled from the bindings of several layers: a block that embeds a lower layer's
 * block at some offset takes that layer's bindings shifted by it (param_registry_add). */
#define PARAM_MAX_SECTIONS 96
typedef struct param_registry {
    param_binding b[PARAM_MAX_SECTIONS];
    size_t n;
} param_registry;

/* Append n bindings whose offsets are relative to a member at byte offset base of the
 * registry's block.  Returns the number appended (fewer when the registry is full). */
size_t param_registry_add(param_registry *r, const param_binding *b, size_t n, size_t base);

/* Where a value came from, for messages: "cases/x.ini:14", "--set", or "default". */
typedef struct param_origin {
    char file[PARAM_STR_MAX]; /* empty for a default */
    int line;                 /* 0 for --set or default */
} param_origin;

/* Maps (section, key[, cylinder]) to the origin of its current value. */
struct param_check {
    const void *ctx;
    /* Fill *o with the origin of section.key (cyl < 0: the key itself). */
    void (*origin)(const void *ctx, const char *section, const char *key, int cyl, param_origin *o);
    td_error *err;
};

/* Report "WHERE: section.key: message" (WHERE from the check's origin function) and return
 * TD_ERR_INPUT. */
td_status param_fail(const param_check *chk, const char *section, const char *key, const char *fmt,
                     ...) __attribute__((format(printf, 4, 5)));

/* Find section.key in the bindings (in every part of the section).  "key_cylN" finds a
 * PARAM_REAL_CYL key with *cyl = N-1; otherwise *cyl = -1; "map.ENTRY" finds a PARAM_REAL_MAP or
 * PARAM_TEXT_MAP key named map.  Returns NULL (and *b unchanged) if there is no such parameter.
 * A family is found by its bare name (its binding
 * points at element 0: see param_family_element and param_resolve). */
const param_desc *param_find(const param_binding *bind, size_t nbind, const char *section,
                             const char *key, const param_binding **b, int *cyl);

/* Find by a dotted name "section.key" or "section.key_cylN". */
const param_desc *param_find_dotted(const param_binding *bind, size_t nbind, const char *name,
                                    const param_binding **b, int *cyl);

/* True if name can name an instance of a family: 1 to PARAM_NAME_MAX - 1 ASCII letters,
 * digits, '_' or '-' (it becomes part of file names). */
int param_instance_name_ok(const char *name);

/* The element of family binding b named instance in block: its slot 0..family_max-1, or -1. */
int param_family_slot(const void *block, const param_binding *b, const char *instance);

/* The slot of instance in block, naming the first unused element if it has none yet (its values
 * are the defaults); -1 when every element is taken or the name is not valid. */
int param_family_claim(void *block, const param_binding *b, const char *instance);

/* The binding of element slot of family binding b (b itself for an ordinary section). */
param_binding param_family_element(const param_binding *b, int slot);

/* The instance name of element slot ("" if unused). */
const char *param_family_name(const void *block, const param_binding *b, int slot);

/* Resolve a full dotted name against bindings and a block: "section.key",
 * "section.key_cylN", "section.map.ENTRY" and, for a family, "name.INSTANCE.key" (INSTANCE must
 * be named in block).  *out receives the binding to use with the descriptor (a family's element),
 * *cyl the cylinder (-1 none), entry (n bytes, may be NULL) a map's entry name ("" none).
 * NULL if there is no such parameter. */
const param_desc *param_resolve(const void *block, const param_binding *bind, size_t nbind,
                                const char *name, param_binding *out, int *cyl, char *entry,
                                size_t n);

/* Parse text for entry of a PARAM_REAL_MAP like a PARAM_REAL (strict decimal, range, scale)
 * and store it, adding the entry if new (at most PARAM_MAP_MAX; an entry name must be 1 to
 * PARAM_NAME_MAX - 1 bytes without control characters).  *index (may be NULL) receives its
 * index.  For a PARAM_TEXT_MAP the trimmed text is stored as it is (at most
 * PARAM_MAP_TEXT_MAX - 1 characters, no control characters but tabs). */
td_status param_set_entry_text(void *block, const param_binding *b, const param_desc *d,
                               const char *entry, const char *text, int *index, td_error *err);

/* Store a user-unit number as entry of a PARAM_REAL_MAP, with the checks of
 * param_set_entry_text. */
td_status param_set_entry_user(void *block, const param_binding *b, const param_desc *d,
                               const char *entry, double value, td_error *err);

/* Index of entry in a map, or -1. */
int param_map_index(const param_real_map *m, const char *entry);
int param_text_map_index(const param_text_map *m, const char *entry);

/* 1 for the map types (PARAM_REAL_MAP, PARAM_TEXT_MAP): keys "key.ENTRY". */
int param_is_map(param_type t);

/* Store every default in the block (required keys are left zero/empty; every element of a
 * family gets the defaults and no name). */
void param_set_defaults(void *block, const param_binding *bind, size_t nbind);

/* Parse text for one parameter, check type and range, convert and store it.  basedir resolves
 * relative PARAM_PATH values (NULL: keep as given).  The message has no location prefix: it
 * reads "must be > 0, got -1" so that the caller can prepend "FILE:LINE: section.key: ". */
td_status param_set_text(void *block, const param_binding *b, const param_desc *d, int cyl,
                         const char *text, const char *basedir, td_error *err);

/* Numeric value in user units (REAL, REAL_CYL with cyl >= 0, INT, BOOL, ENUM index). */
td_status param_get_user(const void *block, const param_binding *b, const param_desc *d, int cyl,
                         double *value, td_error *err);

/* Store a numeric value given in user units, with the range check of param_set_text. */
td_status param_set_user(void *block, const param_binding *b, const param_desc *d, int cyl,
                         double value, td_error *err);

/* Format the current value in user units into buf ("140", "idi", "1-5-3-6-2-4"). */
void param_format(const void *block, const param_binding *b, const param_desc *d, int cyl,
                  char *buf, size_t n);

/* Print the registry as a table for users: a header line naming the columns (key, unit, default,
 * range, description), then one block per section ("[name]  doc", a row per key).
 * section_filter NULL prints every section. Returns TD_ERR_INPUT for an unknown section. */
td_status param_print(FILE *out, const param_binding *bind, size_t nbind,
                      const char *section_filter, td_error *err);

#endif
