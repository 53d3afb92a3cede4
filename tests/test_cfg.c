/* param_ and cfg_: a fake three-section registry (every parameter type, a scale, a required key,
 * a validate function) read from the INI fixtures in tests/data/cfg/: defaults in SI, includes
 * with overrides and relative paths, per-cylinder keys in order, --set, origins, and the exact
 * text of every kind of error message; the registry table, user-unit access and formatting. */
#include "tdtest.h"

#include "tdsim/cfg.h"
#include "tdsim/csv.h"
#include "tdsim/param.h"
#include "tdsim/text.h"
#include "tdsim/units.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>

#define D "tests/data/cfg/"

/* --- the fake registry ------------------------------------------------------------------ */

typedef struct cyl_p {
    double bore, stroke, cr;
    double inj_mass[TD_MAX_CYL];
    int n_cyl;
    param_int_list firing;
} cyl_p;

typedef struct comb_p {
    int mode, egr;
    char wiebe_file[PARAM_STR_MAX];
    char label[PARAM_STR_MAX];
} comb_p;

typedef struct valve_p {
    double open, close;
} valve_p;

typedef struct block {
    int pad; /* the sections do not start at offset 0 */
    cyl_p cyl;
    comb_p comb;
    valve_p valves;
} block;

static const param_desc cyl_desc[] = {
    {.key = "bore_mm", .type = PARAM_REAL, .unit = "mm", .scale = TD_MM, .def = 137.25,
     .min = 0, .max = INFINITY, .flags = PARAM_MIN_EXCL, .offset = offsetof(cyl_p, bore),
     .doc = "cylinder bore"},
    {.key = "stroke_mm", .type = PARAM_REAL, .unit = "mm", .scale = TD_MM, .min = 0,
     .max = INFINITY, .flags = PARAM_MIN_EXCL | PARAM_REQUIRED, .offset = offsetof(cyl_p, stroke),
     .doc = "piston stroke"},
    {.key = "compression_ratio", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 17.25,
     .min = 1, .max = 40, .flags = PARAM_MIN_EXCL | PARAM_FIT, .offset = offsetof(cyl_p, cr),
     .doc = "geometric compression ratio"},
    {.key = "inj_mass_mg", .type = PARAM_REAL_CYL, .unit = "mg", .scale = TD_MG, .def = 83.5,
     .min = 0, .max = 500, .offset = offsetof(cyl_p, inj_mass), .doc = "injected fuel per cycle"},
    {.key = "n_cyl", .type = PARAM_INT, .unit = "1", .scale = 1, .def = 4, .min = 1,
     .max = TD_MAX_CYL, .offset = offsetof(cyl_p, n_cyl), .doc = "number of cylinders"},
    {.key = "firing_order", .type = PARAM_INT_LIST, .unit = "-", .def_str = "1-3-4-2",
     .offset = offsetof(cyl_p, firing), .doc = "firing order"},
};

static const param_desc comb_desc[] = {
    {.key = "mode", .type = PARAM_ENUM, .unit = "-", .def = 1, .choices = "idi|di",
     .offset = offsetof(comb_p, mode), .doc = "injection system"},
    {.key = "egr", .type = PARAM_BOOL, .unit = "-", .def = 0, .offset = offsetof(comb_p, egr),
     .doc = "exhaust gas recirculation"},
    {.key = "wiebe_file", .type = PARAM_PATH, .unit = "-", .def_str = "data/wiebe.csv",
     .offset = offsetof(comb_p, wiebe_file), .doc = "Wiebe parameter table"},
    {.key = "label", .type = PARAM_STRING, .unit = "-", .offset = offsetof(comb_p, label),
     .doc = "free text for reports"},
};

static const param_desc valve_desc[] = {
    {.key = "open_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = -12.5,
     .min = -360, .max = 360, .offset = offsetof(valve_p, open), .doc = "inlet valve opening"},
    {.key = "close_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 217.75,
     .min = -360, .max = 360, .offset = offsetof(valve_p, close), .doc = "inlet valve closing"},
};

/* cross-key check: the valve must close after it opens */
static td_status valves_validate(const void *sec, const param_check *chk)
{
    const valve_p *v = sec;
    if (!(v->close > v->open))
        return param_fail(chk, "valves", "close_deg", "must be after open_deg (%.10g), got %.10g",
                          v->open / TD_DEG, v->close / TD_DEG);
    return TD_OK;
}

static const param_section cyl_sec = {.name = "cylinder", .doc = "cylinder geometry",
                                      .params = cyl_desc,
                                      .n = sizeof cyl_desc / sizeof cyl_desc[0]};
static const param_section comb_sec = {.name = "combustion", .doc = "combustion model",
                                       .params = comb_desc,
                                       .n = sizeof comb_desc / sizeof comb_desc[0]};
static const param_section valve_sec = {.name = "valves", .doc = "valve timing",
                                        .params = valve_desc,
                                        .n = sizeof valve_desc / sizeof valve_desc[0],
                                        .validate = valves_validate};

static const param_binding BIND[] = {
    {&cyl_sec, offsetof(block, cyl)},
    {&comb_sec, offsetof(block, comb)},
    {&valve_sec, offsetof(block, valves)},
};
#define NBIND (sizeof BIND / sizeof BIND[0])

/* --- helpers ---------------------------------------------------------------------------- */

/* Load a fixture that must fail with TD_ERR_INPUT and exactly msg. */
static void expect_error(const char *path, const char *const *sets, size_t nsets, const char *msg)
{
    block b;
    td_error err;
    td_error_clear(&err);
    cfg *c = (cfg *)&b; /* must be reset to NULL */
    assert_int_equal(cfg_load(path, sets, nsets, &b, BIND, NBIND, &c, &err), TD_ERR_INPUT);
    assert_null(c);
    assert_int_equal(err.code, TD_ERR_INPUT);
    assert_string_equal(err.msg, msg);
}

/* Origin of section.key[cyl] as "FILE:LINE" / "FILE" / "default". */
static const char *where(const cfg *c, const char *sec, const char *key, int cyl, char *buf,
                         size_t n)
{
    param_origin o;
    cfg_origin(c, sec, key, cyl, &o);
    if (o.line > 0)
        snprintf(buf, n, "%s:%d", o.file, o.line);
    else
        snprintf(buf, n, "%s", o.file[0] ? o.file : "default");
    return buf;
}

/* --- tests ------------------------------------------------------------------------------ */

/* Defaults land in SI; required keys stay zero. */
static void test_defaults_in_si(void **state)
{
    (void)state;
    block b;
    memset(&b, 0x5a, sizeof b);
    param_set_defaults(&b, BIND, NBIND);
    assert_rel(b.cyl.bore, 0.13725, 1e-15);
    assert_true(b.cyl.stroke == 0.0); /* required: left zero */
    assert_rel(b.cyl.cr, 17.25, 0);
    for (int i = 0; i < TD_MAX_CYL; i++)
        assert_rel(b.cyl.inj_mass[i], 83.5e-6, 1e-15);
    assert_int_equal(b.cyl.n_cyl, 4);
    assert_int_equal(b.cyl.firing.n, 4);
    assert_int_equal(b.cyl.firing.v[0], 1);
    assert_int_equal(b.cyl.firing.v[1], 3);
    assert_int_equal(b.cyl.firing.v[2], 4);
    assert_int_equal(b.cyl.firing.v[3], 2);
    assert_int_equal(b.comb.mode, 1);
    assert_int_equal(b.comb.egr, 0);
    assert_string_equal(b.comb.wiebe_file, "data/wiebe.csv");
    assert_string_equal(b.comb.label, "");
    assert_rel(b.valves.open, -12.5 * TD_DEG, 1e-15);
    assert_rel(b.valves.close, 217.75 * TD_DEG, 1e-15);
}

/* Nested includes, overrides in order, relative PATH values, origins. */
static void test_include_chain(void **state)
{
    (void)state;
    block b;
    td_error err;
    cfg *c = NULL;
    assert_ok(cfg_load(D "good.ini", NULL, 0, &b, BIND, NBIND, &c, &err), &err);
    assert_non_null(c);
    /* shared/common.ini set 139.5, engines/mwm.ini (after its include) 128.375 */
    assert_rel(b.cyl.bore, 0.128375, 1e-15);
    /* engines/mwm.ini 147.5, overridden by good.ini */
    assert_rel(b.cyl.stroke, 0.151625, 1e-15);
    assert_rel(b.cyl.cr, 16.875, 0);
    assert_int_equal(b.cyl.n_cyl, 6);
    const int fo[] = {1, 4, 2, 6, 3, 5};
    assert_int_equal(b.cyl.firing.n, 6);
    for (int i = 0; i < 6; i++)
        assert_int_equal(b.cyl.firing.v[i], fo[i]);
    assert_int_equal(b.comb.mode, 0);
    assert_int_equal(b.comb.egr, 1);
    /* relative to the directory of the file that set it */
    assert_string_equal(b.comb.wiebe_file, D "engines/maps/wiebe_mwm.csv");
    assert_string_equal(b.comb.label, "run A, 1730 rpm");
    assert_rel(b.valves.open, -13.75 * TD_DEG, 1e-15);
    assert_rel(b.valves.close, 221.5 * TD_DEG, 1e-15);

    char w[PARAM_STR_MAX + 16];
    assert_string_equal(where(c, "cylinder", "bore_mm", -1, w, sizeof w), D "engines/mwm.ini:4");
    assert_string_equal(where(c, "cylinder", "stroke_mm", -1, w, sizeof w), D "good.ini:5");
    assert_string_equal(where(c, "cylinder", "compression_ratio", -1, w, sizeof w),
                        D "engines/../shared/common.ini:6");
    assert_string_equal(where(c, "valves", "close_deg", -1, w, sizeof w),
                        D "engines/../shared/common.ini:3");
    assert_string_equal(where(c, "combustion", "label", -1, w, sizeof w), D "good.ini:10");
    assert_string_equal(where(c, "combustion", "wiebe_file", -1, w, sizeof w),
                        D "engines/mwm.ini:12");
    assert_string_equal(where(c, "cylinder", "no_such_key", -1, w, sizeof w), "default");
    assert_true(cfg_is_set(c, "combustion", "egr"));
    assert_false(cfg_is_set(c, "cylinder", "no_such_key"));
    assert_string_equal(cfg_case_path(c), D "good.ini");
    assert_string_equal(cfg_case_name(c), "good");
    cfg_free(c);
}

/* "key" and "key_cylN" apply in order of appearance; element origins. */
static void test_per_cylinder_order(void **state)
{
    (void)state;
    block b;
    td_error err;
    cfg *c = NULL;
    /* engines/mwm.ini: all 91.5, cyl2 88.25; good.ini: cyl3 77.125 */
    assert_ok(cfg_load(D "good.ini", NULL, 0, &b, BIND, NBIND, &c, &err), &err);
    assert_rel(b.cyl.inj_mass[0], 91.5e-6, 1e-15);
    assert_rel(b.cyl.inj_mass[1], 88.25e-6, 1e-15);
    assert_rel(b.cyl.inj_mass[2], 77.125e-6, 1e-15);
    assert_rel(b.cyl.inj_mass[11], 91.5e-6, 1e-15);
    char w[PARAM_STR_MAX + 16];
    assert_string_equal(where(c, "cylinder", "inj_mass_mg", 2, w, sizeof w), D "good.ini:6");
    assert_string_equal(where(c, "cylinder", "inj_mass_mg", 1, w, sizeof w), D "engines/mwm.ini:7");
    assert_string_equal(where(c, "cylinder", "inj_mass_mg", 0, w, sizeof w), D "engines/mwm.ini:6");
    assert_string_equal(where(c, "cylinder", "inj_mass_mg_cyl3", -1, w, sizeof w), D "good.ini:6");
    cfg_free(c);

    /* percyl.ini: cyl2 61.75 (line 3), then all 93.125 (line 4), cyl5 70.5, cyl12 55.25 */
    assert_ok(cfg_load(D "percyl.ini", NULL, 0, &b, BIND, NBIND, &c, &err), &err);
    assert_rel(b.cyl.inj_mass[1], 93.125e-6, 1e-15); /* the later "key" wins */
    assert_rel(b.cyl.inj_mass[4], 70.5e-6, 1e-15);
    assert_rel(b.cyl.inj_mass[11], 55.25e-6, 1e-15);
    assert_rel(b.cyl.inj_mass[0], 93.125e-6, 1e-15);
    assert_string_equal(where(c, "cylinder", "inj_mass_mg", 1, w, sizeof w), D "percyl.ini:4");
    assert_string_equal(where(c, "cylinder", "inj_mass_mg", 4, w, sizeof w), D "percyl.ini:5");
    assert_string_equal(where(c, "cylinder", "inj_mass_mg", -1, w, sizeof w), D "percyl.ini:6");
    assert_string_equal(where(c, "cylinder", "bore_mm", -1, w, sizeof w), "default");
    assert_false(cfg_is_set(c, "cylinder", "bore_mm"));
    assert_true(cfg_is_set(c, "cylinder", "inj_mass_mg"));
    cfg_free(c);
}

/* --set and cfg_apply_set override files and record their labels. */
static void test_set_overrides(void **state)
{
    (void)state;
    block b;
    td_error err;
    cfg *c = NULL;
    const char *sets[] = {"cylinder.stroke_mm=149.5", " cylinder.inj_mass_mg_cyl3 = 80.25 ",
                          "combustion.wiebe_file=rel/w.csv"};
    assert_ok(cfg_load(D "good.ini", sets, 3, &b, BIND, NBIND, &c, &err), &err);
    assert_rel(b.cyl.stroke, 0.1495, 1e-15);
    assert_rel(b.cyl.inj_mass[2], 80.25e-6, 1e-15);
    assert_rel(b.cyl.inj_mass[3], 91.5e-6, 1e-15);
    assert_string_equal(b.comb.wiebe_file, "rel/w.csv"); /* --set: as given */
    char w[PARAM_STR_MAX + 16];
    assert_string_equal(where(c, "cylinder", "stroke_mm", -1, w, sizeof w), "--set");
    assert_string_equal(where(c, "cylinder", "inj_mass_mg", 2, w, sizeof w), "--set");
    assert_string_equal(where(c, "cylinder", "inj_mass_mg", 3, w, sizeof w), D "engines/mwm.ini:6");

    /* a sweep's override after loading, with its own label */
    assert_ok(cfg_apply_set(c, &b, "valves.open_deg=-17.25", "sweep variant 3", &err), &err);
    assert_rel(b.valves.open, -17.25 * TD_DEG, 1e-15);
    assert_string_equal(where(c, "valves", "open_deg", -1, w, sizeof w), "sweep variant 3");
    assert_int_equal(cfg_apply_set(c, &b, "valves.open_deg=-400", "sweep variant 4", &err),
                     TD_ERR_INPUT);
    assert_string_equal(err.msg,
                        "sweep variant 4 valves.open_deg: must be in [-360, 360], got -400");
    assert_rel(b.valves.open, -17.25 * TD_DEG, 1e-15); /* unchanged */

    /* validate reports where the offending key came from */
    assert_ok(cfg_apply_set(c, &b, "valves.close_deg=-20.5", NULL, &err), &err);
    assert_int_equal(cfg_validate(c, &b, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg,
                        "--set: valves.close_deg: must be after open_deg (-17.25), got -20.5");
    cfg_free(c);
}

/* Every kind of bad --set, with its exact message. */
static void test_set_errors(void **state)
{
    (void)state;
    const char *s1[] = {"cylinder.bore_mm"};
    expect_error(D "good.ini", s1, 1, "--set 'cylinder.bore_mm': expected section.key=value");
    const char *s2[] = {"bore_mm=137.25"};
    expect_error(D "good.ini", s2, 1, "--set 'bore_mm=137.25': expected section.key=value");
    const char *s3[] = {"cylinder.boer_mm=137.25"};
    expect_error(D "good.ini", s3, 1,
                 "--set cylinder.boer_mm: unknown key; did you mean 'bore_mm'?");
    const char *s4[] = {"cylinder.stroke_mm=152.4", "cylinder.bore_mm=-1"};
    expect_error(D "good.ini", s4, 2, "--set cylinder.bore_mm: must be > 0, got -1");
    const char *s5[] = {"cylnder.bore_mm=1"};
    expect_error(D "good.ini", s5, 1,
                 "--set cylnder.bore_mm: unknown key (no section 'cylnder'; sections: cylinder, "
                 "combustion, valves)");
    const char *s6[] = {"cylinder.inj_mas_mg_cyl3=1"};
    expect_error(D "good.ini", s6, 1,
                 "--set cylinder.inj_mas_mg_cyl3: unknown key; did you mean 'inj_mass_mg_cyl3'?");
    const char *s7[] = {"cylinder.inj_mass_mg_cyl13=1"};
    expect_error(D "good.ini", s7, 1,
                 "--set cylinder.inj_mass_mg_cyl13: unknown key; cylinder 13 is out of range "
                 "1..12");
    const char *s8[] = {"cylinder.bore_mm_cyl2=1"};
    expect_error(D "good.ini", s8, 1,
                 "--set cylinder.bore_mm_cyl2: unknown key; 'bore_mm' is not a per-cylinder key");
    const char *s9[] = {"valves.close_deg=-20.5"};
    expect_error(D "good.ini", s9, 1,
                 "--set: valves.close_deg: must be after open_deg (-13.75), got -20.5");
    /* --set cannot stand in for a file that does not exist */
    expect_error(D "no_such_case.ini", s4, 1,
                 "cannot open '" D "no_such_case.ini': No such file or directory");
}

/* A misspelt key is reported with file, line and a suggestion. */
static void test_typo(void **state)
{
    (void)state;
    expect_error(D "typo.ini", NULL, 0,
                 D "typo.ini:4: cylinder.bor_mm: unknown key; did you mean 'bore_mm'?");
}

/* A required key that nothing sets names the case file. */
static void test_required_missing(void **state)
{
    (void)state;
    expect_error(D "missing_required.ini", NULL, 0,
                 D "missing_required.ini: cylinder.stroke_mm: required key missing");
    /* --set may supply it */
    block b;
    td_error err;
    const char *sets[] = {"cylinder.stroke_mm=150.875"};
    assert_ok(cfg_load(D "missing_required.ini", sets, 1, &b, BIND, NBIND, NULL, &err), &err);
    assert_rel(b.cyl.stroke, 0.150875, 1e-15);
}

/* Range, enum and int-list errors carry FILE:LINE: section.key. */
static void test_range_and_values(void **state)
{
    (void)state;
    expect_error(D "negative_bore.ini", NULL, 0,
                 D "negative_bore.ini:3: cylinder.bore_mm: must be > 0, got -1.5");
    expect_error(D "bad_enum.ini", NULL, 0,
                 D "bad_enum.ini:5: combustion.mode: must be one of idi|di, got 'dii'");
    expect_error(D "bad_list.ini", NULL, 0,
                 D "bad_list.ini:3: cylinder.firing_order: must be 1 to 12 positive integers "
                   "separated by '-' or ',', got '1-5-0-6'");
}

/* Malformed, indented, unknown-section, duplicate, outside-section and long lines. */
static void test_syntax_errors(void **state)
{
    (void)state;
    expect_error(D "malformed.ini", NULL, 0, D "malformed.ini:3: malformed line: 'bore_mm 137.25'");
    /* the first error in the file wins, even though inih reports it only at the end */
    expect_error(D "malformed_first.ini", NULL, 0,
                 D "malformed_first.ini:3: malformed line: 'bore_mm 137.25'");
    expect_error(D "unterminated.ini", NULL, 0, D "unterminated.ini:3: malformed line: '[valves'");
    expect_error(D "continuation.ini", NULL, 0,
                 D "continuation.ini:3: continuation lines are not supported (the line is "
                   "indented): '  137.25'");
    expect_error(D "unknown_section.ini", NULL, 0,
                 D "unknown_section.ini:2: [cylindre]: unknown section (known: cylinder, "
                   "combustion, valves)");
    expect_error(D "duplicate.ini", NULL, 0,
                 D "duplicate.ini:5: cylinder.bore_mm: already set at line 3");
    expect_error(D "duplicate_cyl.ini", NULL, 0,
                 D "duplicate_cyl.ini:5: cylinder.inj_mass_mg_cyl4: already set at line 4");
    expect_error(D "outside.ini", NULL, 0, D "outside.ini:2: 'bore_mm' outside a section");

    /* a 258-character value line is longer than inih's 200-byte line buffer: it is read whole
     * (it used to be "line is too long") */
    block b;
    td_error err;
    assert_ok(cfg_load(D "long_line.ini", NULL, 0, &b, BIND, NBIND, NULL, &err), &err);
    assert_int_equal(strlen(b.comb.label), 250);
    assert_int_equal(strspn(b.comb.label, "x"), 250);
    /* byte order mark and CRLF line ends */
    assert_ok(cfg_load(D "bom.ini", NULL, 0, &b, BIND, NBIND, NULL, &err), &err);
    assert_rel(b.cyl.stroke, 0.146125, 1e-15);
}

/* Include cycles, late includes, missing files and the depth limit. */
static void test_include_errors(void **state)
{
    (void)state;
    expect_error(D "cycle_a.ini", NULL, 0,
                 D "cycle_b.ini:1: include: cycle: " D "cycle_a.ini -> " D "cycle_b.ini -> " D
                   "cycle_a.ini");
    /* the same file under another name */
    expect_error(D "self.ini", NULL, 0,
                 D "self.ini:1: include: cycle: " D "self.ini -> " D "../cfg/self.ini");
    expect_error(D "include_after.ini", NULL, 0,
                 D "include_after.ini:4: include must come before the first section");
    expect_error(D "missing_include.ini", NULL, 0,
                 D "missing_include.ini:2: include: cannot open '" D
                   "no_such_file.ini': No such file or directory");
    /* d1 -> ... -> d9 is 8 levels below the case file: allowed; d0 makes it 9 */
    block b;
    td_error err;
    assert_ok(cfg_load(D "deep/d1.ini", NULL, 0, &b, BIND, NBIND, NULL, &err), &err);
    assert_rel(b.cyl.stroke, 0.149875, 1e-15);
    /* one file included twice: two readings, the second overrides the first */
    cfg *c = NULL;
    assert_ok(cfg_load(D "diamond.ini", NULL, 0, &b, BIND, NBIND, &c, &err), &err);
    char w[PARAM_STR_MAX + 16];
    assert_string_equal(where(c, "cylinder", "compression_ratio", -1, w, sizeof w),
                        D "engines/../shared/common.ini:6");
    cfg_free(c);
    expect_error(D "deep/d0.ini", NULL, 0,
                 D "deep/d8.ini:1: include: nested more than 8 deep at '" D "deep/d9.ini'");
}

/* validate messages carry the origin of the key they name. */
static void test_validate_origin(void **state)
{
    (void)state;
    expect_error(D "bad_valves.ini", NULL, 0,
                 D "bad_valves.ini:7: valves.close_deg: must be after open_deg (35.5), got 12.25");
    /* with nothing set, the origin is "default" */
    block b;
    td_error err;
    cfg *c = NULL;
    const char *sets[] = {"cylinder.stroke_mm=152.4"};
    assert_ok(cfg_load(D "missing_required.ini", sets, 1, &b, BIND, NBIND, &c, &err), &err);
    b.valves.close = b.valves.open;
    assert_int_equal(cfg_validate(c, &b, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg,
                        "default: valves.close_deg: must be after open_deg (-12.5), got -12.5");
    param_check chk = cfg_checker(c, &err);
    assert_int_equal(param_fail(&chk, "cylinder", "bore_mm", "needs %d more", 3), TD_ERR_INPUT);
    assert_string_equal(err.msg, D "missing_required.ini:2: cylinder.bore_mm: needs 3 more");
    cfg_free(c);
}

/* Lookup of keys, key_cylN bounds and dotted names. */
static void test_param_find(void **state)
{
    (void)state;
    const param_binding *b = NULL;
    int cyl = 99;
    const param_desc *d = param_find(BIND, NBIND, "cylinder", "inj_mass_mg_cyl12", &b, &cyl);
    assert_ptr_equal(d, &cyl_desc[3]);
    assert_ptr_equal(b, &BIND[0]);
    assert_int_equal(cyl, 11);
    assert_ptr_equal(param_find(BIND, NBIND, "cylinder", "inj_mass_mg", &b, &cyl), &cyl_desc[3]);
    assert_int_equal(cyl, -1);
    b = NULL;
    assert_null(param_find(BIND, NBIND, "cylinder", "inj_mass_mg_cyl13", &b, &cyl));
    assert_null(param_find(BIND, NBIND, "cylinder", "inj_mass_mg_cyl0", &b, &cyl));
    assert_null(param_find(BIND, NBIND, "cylinder", "inj_mass_mg_cyl01", &b, &cyl));
    assert_null(param_find(BIND, NBIND, "cylinder", "inj_mass_mg_cyl", &b, &cyl));
    assert_null(param_find(BIND, NBIND, "cylinder", "bore_mm_cyl2", &b, &cyl));
    assert_null(param_find(BIND, NBIND, "valves", "bore_mm", &b, &cyl));
    assert_null(b);
    assert_ptr_equal(param_find_dotted(BIND, NBIND, "valves.close_deg", &b, &cyl), &valve_desc[1]);
    assert_ptr_equal(b, &BIND[2]);
    assert_ptr_equal(param_find_dotted(BIND, NBIND, "cylinder.inj_mass_mg_cyl4", &b, &cyl),
                     &cyl_desc[3]);
    assert_int_equal(cyl, 3);
    assert_null(param_find_dotted(BIND, NBIND, "valves_close_deg", &b, &cyl));
}

/* set_text accepts only complete, finite, typed text. */
static void test_set_text_strict(void **state)
{
    (void)state;
    block b;
    td_error err;
    param_set_defaults(&b, BIND, NBIND);
    const param_binding *cb = &BIND[0], *kb = &BIND[1];
    const param_desc *bore = &cyl_desc[0], *ncyl = &cyl_desc[4], *fo = &cyl_desc[5];
    const param_desc *mode = &comb_desc[0], *egr = &comb_desc[1], *wf = &comb_desc[2];
    assert_ok(param_set_text(&b, cb, bore, -1, " 131.625\t", NULL, &err), &err);
    assert_rel(b.cyl.bore, 0.131625, 1e-15);
    /* strtod would take the hexadecimal ones (0x8C = 140), "infinity" and "nan(1)" */
    static const char *const bad[] = {"137.25mm", "", "nan", "inf", "-inf", "1e999", "0x",
                                      "0x8C", "0X8c", "0x1p3", "infinity", "nan(1)", "1e",
                                      "1e+", ".", "-", "+-1", "1.2.3", "1 2", "1,5", "e5"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_int_equal(param_set_text(&b, cb, bore, -1, bad[i], NULL, &err), TD_ERR_INPUT);
        char want[64];
        snprintf(want, sizeof want, "must be a finite decimal number, got '%s'", bad[i]);
        assert_string_equal(err.msg, want);
    }
    assert_rel(b.cyl.bore, 0.131625, 1e-15); /* unchanged by failures */
    /* every decimal form: the value in mm, stored in m (one rounding of strtod, then * 1e-3) */
    static const struct {
        const char *text;
        double mm;
    } good[] = {{"+139.875", 139.875}, {"-0", 0}, {".5e2", 50},  {"5.", 5},
                {"1.3875E+2", 138.75}, {"13875e-2", 138.75}, {"0138.5", 138.5}};
    for (size_t i = 0; i < sizeof good / sizeof good[0]; i++) {
        if (good[i].mm <= 0) { /* bore must be > 0: "-0" is a number, out of range */
            assert_int_equal(param_set_text(&b, cb, bore, -1, good[i].text, NULL, &err),
                             TD_ERR_INPUT);
            assert_string_equal(err.msg, "must be > 0, got -0");
            continue;
        }
        assert_ok(param_set_text(&b, cb, bore, -1, good[i].text, NULL, &err), &err);
        assert_rel(b.cyl.bore, good[i].mm * 1e-3, 1e-15);
    }
    assert_int_equal(param_set_text(&b, cb, ncyl, -1, "0x6", NULL, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "must be an integer, got '0x6'");

    assert_ok(param_set_text(&b, cb, ncyl, -1, "11", NULL, &err), &err);
    assert_int_equal(b.cyl.n_cyl, 11);
    assert_int_equal(param_set_text(&b, cb, ncyl, -1, "6.5", NULL, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "must be an integer, got '6.5'");
    assert_int_equal(param_set_text(&b, cb, ncyl, -1, "13", NULL, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "must be in [1, 12], got 13");

    static const char *const t[] = {"TRUE", "yes", "On", "1"};
    static const char *const f[] = {"false", "NO", "off", "0"};
    for (size_t i = 0; i < 4; i++) {
        assert_ok(param_set_text(&b, kb, egr, -1, t[i], NULL, &err), &err);
        assert_int_equal(b.comb.egr, 1);
        assert_ok(param_set_text(&b, kb, egr, -1, f[i], NULL, &err), &err);
        assert_int_equal(b.comb.egr, 0);
    }
    assert_int_equal(param_set_text(&b, kb, egr, -1, "maybe", NULL, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "must be true/false, yes/no, on/off or 1/0, got 'maybe'");

    assert_ok(param_set_text(&b, kb, mode, -1, "idi", NULL, &err), &err);
    assert_int_equal(b.comb.mode, 0);
    assert_int_equal(param_set_text(&b, kb, mode, -1, "i", NULL, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "must be one of idi|di, got 'i'");

    assert_ok(param_set_text(&b, cb, fo, -1, "1, 5, 3, 6, 2, 4", NULL, &err), &err);
    assert_int_equal(b.cyl.firing.n, 6);
    assert_int_equal(b.cyl.firing.v[5], 4);
    assert_ok(param_set_text(&b, cb, fo, -1, "12-11-10-9-8-7-6-5-4-3-2-1", NULL, &err), &err);
    assert_int_equal(b.cyl.firing.n, 12);
    assert_int_equal(b.cyl.firing.v[11], 1);
    static const char *const badl[] = {"1-2-3-4-5-6-7-8-9-10-11-12-13", "1--2", "1-2-", "", "1,-2",
                                       "1-2,3", "1.5-2", "x"};
    for (size_t i = 0; i < sizeof badl / sizeof badl[0]; i++)
        assert_int_equal(param_set_text(&b, cb, fo, -1, badl[i], NULL, &err), TD_ERR_INPUT);
    assert_int_equal(b.cyl.firing.n, 12);

    assert_ok(param_set_text(&b, kb, wf, -1, "maps/w.csv", "cases/sub", &err), &err);
    assert_string_equal(b.comb.wiebe_file, "cases/sub/maps/w.csv");
    assert_ok(param_set_text(&b, kb, wf, -1, "./maps/w.csv", "./cases/", &err), &err);
    assert_string_equal(b.comb.wiebe_file, "cases/maps/w.csv");
    assert_ok(param_set_text(&b, kb, wf, -1, "./w.csv", ".", &err), &err);
    assert_string_equal(b.comb.wiebe_file, "w.csv");
    assert_ok(param_set_text(&b, kb, wf, -1, "/abs/w.csv", "cases", &err), &err);
    assert_string_equal(b.comb.wiebe_file, "/abs/w.csv");
    char base[PARAM_STR_MAX - 4];
    memset(base, 'd', sizeof base - 1);
    base[sizeof base - 1] = '\0';
    assert_int_equal(param_set_text(&b, kb, wf, -1, "w.csv", base, &err), TD_ERR_INPUT);
    /* 4091 d's + '/' + "w.csv" */
    assert_non_null(strstr(err.msg, "path is too long (4097 characters, at most 4095)"));
    assert_string_equal(b.comb.wiebe_file, "/abs/w.csv");

    assert_int_equal(param_set_text(&b, cb, &cyl_desc[3], 12, "1", NULL, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "cylinder 13 is out of range 1..12");
}

/* set_user applies the same range checks, in user units. */
static void test_set_user_range(void **state)
{
    (void)state;
    block b;
    td_error err;
    param_set_defaults(&b, BIND, NBIND);
    const param_binding *cb = &BIND[0];
    const param_desc *cr = &cyl_desc[2];
    assert_int_equal(param_set_user(&b, cb, cr, -1, 0.5, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "must be in (1, 40], got 0.5");
    assert_int_equal(param_set_user(&b, cb, cr, -1, 1.0, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "must be in (1, 40], got 1");
    assert_int_equal(param_set_user(&b, cb, cr, -1, 40.25, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "must be in (1, 40], got 40.25");
    assert_int_equal(param_set_user(&b, cb, cr, -1, NAN, &err), TD_ERR_INPUT);
    assert_rel(b.cyl.cr, 17.25, 0);
    assert_ok(param_set_user(&b, cb, cr, -1, 40.0, &err), &err);
    assert_rel(b.cyl.cr, 40.0, 0);

    const param_desc *bore = &cyl_desc[0];
    assert_int_equal(param_set_user(&b, cb, bore, -1, -0.5, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "must be > 0, got -0.5");
    assert_ok(param_set_user(&b, cb, bore, -1, 142.375, &err), &err);
    assert_rel(b.cyl.bore, 0.142375, 1e-15);
    double v = 0;
    assert_ok(param_get_user(&b, cb, bore, -1, &v, &err), &err);
    assert_rel(v, 142.375, 1e-15);

    const param_desc *inj = &cyl_desc[3];
    assert_ok(param_set_user(&b, cb, inj, 4, 66.75, &err), &err);
    assert_rel(b.cyl.inj_mass[4], 66.75e-6, 1e-15);
    assert_rel(b.cyl.inj_mass[3], 83.5e-6, 1e-15);
    assert_ok(param_get_user(&b, cb, inj, 4, &v, &err), &err);
    assert_rel(v, 66.75, 1e-15);
    assert_ok(param_get_user(&b, cb, inj, -1, &v, &err), &err); /* cylinder 1 */
    assert_rel(v, 83.5, 1e-15);
    assert_int_equal(param_set_user(&b, cb, inj, 2, 500.5, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "must be in [0, 500], got 500.5");

    assert_int_equal(param_set_user(&b, cb, &cyl_desc[4], -1, 2.5, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "must be an integer, got 2.5");
    assert_int_equal(param_set_user(&b, &BIND[1], &comb_desc[0], -1, 2, &err), TD_ERR_INPUT);
    assert_int_equal(param_set_user(&b, &BIND[1], &comb_desc[1], -1, 0.5, &err), TD_ERR_INPUT);
    assert_int_equal(param_set_user(&b, &BIND[1], &comb_desc[3], -1, 1, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "is not numeric");
    assert_int_equal(param_get_user(&b, cb, &cyl_desc[5], -1, &v, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "is not numeric");
}

/* param_format text reads back to the same stored value. */
static void test_format_round_trip(void **state)
{
    (void)state;
    block a, b;
    td_error err;
    memset(&a, 0, sizeof a);
    memset(&b, 0, sizeof b);
    assert_ok(cfg_load(D "good.ini", NULL, 0, &a, BIND, NBIND, NULL, &err), &err);
    param_set_defaults(&b, BIND, NBIND);
    char buf[PARAM_STR_MAX], again[PARAM_STR_MAX];
    int checked = 0;
    for (size_t i = 0; i < NBIND; i++)
        for (size_t j = 0; j < BIND[i].sec->n; j++) {
            const param_desc *d = &BIND[i].sec->params[j];
            int ncyl = d->type == PARAM_REAL_CYL ? TD_MAX_CYL : 1;
            for (int k = 0; k < ncyl; k++) {
                int cyl = d->type == PARAM_REAL_CYL ? k : -1;
                param_format(&a, &BIND[i], d, cyl, buf, sizeof buf);
                assert_ok(param_set_text(&b, &BIND[i], d, cyl, buf, NULL, &err), &err);
                param_format(&b, &BIND[i], d, cyl, again, sizeof again);
                assert_string_equal(buf, again);
                checked++;
            }
        }
    assert_int_equal(checked, 11 + 12);
    assert_memory_equal(&a.cyl, &b.cyl, sizeof a.cyl);
    assert_memory_equal(&a.comb, &b.comb, sizeof a.comb);
    assert_memory_equal(&a.valves, &b.valves, sizeof a.valves);
    param_format(&a, &BIND[0], &cyl_desc[5], -1, buf, sizeof buf);
    assert_string_equal(buf, "1-4-2-6-3-5");
    param_format(&a, &BIND[1], &comb_desc[0], -1, buf, sizeof buf);
    assert_string_equal(buf, "idi");
    param_format(&a, &BIND[1], &comb_desc[1], -1, buf, sizeof buf);
    assert_string_equal(buf, "true");
    param_format(&a, &BIND[0], &cyl_desc[3], 2, buf, sizeof buf);
    assert_string_equal(buf, "77.125");
    param_format(&a, &BIND[2], &valve_desc[0], -1, buf, sizeof buf);
    assert_string_equal(buf, "-13.75");
    param_format(&a, &BIND[0], &cyl_desc[0], -1, buf, 4);
    assert_string_equal(buf, "128");
}

/* The parameter table: exact rows, per-cylinder note, unknown section. */
static void test_print(void **state)
{
    (void)state;
    td_error err;
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    assert_non_null(f);
    assert_ok(param_print(f, BIND, NBIND, "valves", &err), &err);
    fclose(f);
    /* the header names the columns and widens them to its words ("unit", "default") */
    assert_string_equal(text, "  key        unit  default  range        description\n"
                              "[valves]  valve timing\n"
                              "  open_deg   deg   -12.5    [-360, 360]  inlet valve opening\n"
                              "  close_deg  deg   217.75   [-360, 360]  inlet valve closing\n");
    free(text);

    f = open_memstream(&text, &len);
    assert_non_null(f);
    assert_ok(param_print(f, BIND, NBIND, NULL, &err), &err);
    fclose(f);
    /* one header line first; "unit" widens the unit column from 3 ("deg") to 4 characters */
    assert_true(strncmp(text, "  key                unit  default         range        description\n"
                              "[cylinder]  cylinder geometry\n", 98) == 0);
    assert_non_null(strstr(text, "\n[combustion]  combustion model\n"));
    assert_non_null(strstr(text, "\n  bore_mm            mm    137.25          (0, inf)     "
                                 "cylinder bore\n"));
    assert_non_null(strstr(text, "\n  stroke_mm          mm    required        (0, inf)     "
                                 "piston stroke\n"));
    assert_non_null(strstr(text, "\n  inj_mass_mg        mg    83.5            [0, 500]     "
                                 "injected fuel per cycle (per cylinder: inj_mass_mg_cylN)\n"));
    assert_non_null(strstr(text, "\n  mode               -     di              idi|di       "
                                 "injection system\n"));
    assert_non_null(strstr(text, "\n  firing_order       -     1-3-4-2         1..12 items  "
                                 "firing order\n"));
    assert_non_null(strstr(text, "\n  label              -     \"\"              -            "
                                 "free text for reports\n"));
    free(text);

    f = open_memstream(&text, &len);
    assert_non_null(f);
    assert_int_equal(param_print(f, BIND, NBIND, "valve", &err), TD_ERR_INPUT);
    fclose(f);
    assert_string_equal(text, "");
    free(text);
    assert_string_equal(err.msg, "unknown section 'valve'; sections: cylinder, combustion, valves");
}

/* param_fail without origins says "default". */
static void test_param_fail_where(void **state)
{
    (void)state;
    td_error err;
    param_check none = {.ctx = NULL, .origin = NULL, .err = &err};
    assert_int_equal(param_fail(&none, "valves", "open_deg", "bad %s", "thing"), TD_ERR_INPUT);
    assert_int_equal(err.code, TD_ERR_INPUT);
    assert_string_equal(err.msg, "default: valves.open_deg: bad thing");
    assert_int_equal(param_fail(NULL, "valves", "open_deg", "x"), TD_ERR_INPUT);
}

/* --- long lines, odd files and odd bytes --------------------------------------------------- */

/* A scratch directory for generated fixtures (made once, removed by the group teardown). */
static char scratch[64];

static int make_scratch(void **state)
{
    (void)state;
    snprintf(scratch, sizeof scratch, "/tmp/tdsim_test_cfg_XXXXXX");
    return mkdtemp(scratch) ? 0 : -1;
}

static int remove_scratch(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", scratch);
    return system(cmd) == 0 ? 0 : -1;
}

/* Write len bytes of text to scratch/name; returns the path (static buffer per call site). */
static const char *put_file(char *path, size_t n, const char *name, const char *text, size_t len)
{
    snprintf(path, n, "%s/%s", scratch, name);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(text, 1, len, f), len);
    assert_int_equal(fclose(f), 0);
    return path;
}

/* "[cylinder]\nstroke_mm = 152.4\n[combustion]\n" + line + "\n": a minimal case around a line. */
static const char *put_case(char *path, size_t n, const char *name, const char *line)
{
    size_t len = strlen(line);
    char *text = malloc(len + 64);
    assert_non_null(text);
    int w = snprintf(text, len + 64, "[cylinder]\nstroke_mm = 152.4\n[combustion]\n%s\n", line);
    put_file(path, n, name, text, (size_t)w);
    free(text);
    return path;
}

/* A line of prefix followed by fill characters c up to total characters. */
static char *make_line(const char *prefix, char c, size_t total)
{
    char *s = malloc(total + 1);
    assert_non_null(s);
    size_t pl = strlen(prefix);
    assert_true(pl <= total);
    memcpy(s, prefix, pl);
    memset(s + pl, c, total - pl);
    s[total] = '\0';
    return s;
}

/* Lines up to 4096 characters are read whole (inih's buffer holds 198), longer ones fail at
 * once with the limit in the message; memory stays bounded for a file without any newline. */
static void test_long_lines(void **state)
{
    (void)state;
    char path[256], want[512];
    block b;
    td_error err;
    /* a 4096-character line: "label = " and 4088 'x' */
    char *line = make_line("label = ", 'x', 4096);
    assert_ok(cfg_load(put_case(path, sizeof path, "l4096.ini", line), NULL, 0, &b, BIND, NBIND,
                       NULL, &err),
              &err);
    assert_int_equal(strlen(b.comb.label), 4088);
    assert_int_equal(strspn(b.comb.label, "x"), 4088);
    free(line);
    /* one character more: line 4 of the file */
    line = make_line("label = ", 'x', 4097);
    assert_int_equal(cfg_load(put_case(path, sizeof path, "l4097.ini", line), NULL, 0, &b, BIND,
                              NBIND, NULL, &err),
                     TD_ERR_INPUT);
    snprintf(want, sizeof want, "%s:4: line longer than 4096 characters", path);
    assert_string_equal(err.msg, want);
    free(line);
    /* a '\r' before the '\n' is not part of the line: 4096 characters + "\r\n" are fine */
    line = make_line("label = ", 'y', 4097);
    line[4096] = '\r';
    assert_ok(cfg_load(put_case(path, sizeof path, "l4096crlf.ini", line), NULL, 0, &b, BIND,
                       NBIND, NULL, &err),
              &err);
    assert_int_equal(strlen(b.comb.label), 4088);
    free(line);
    /* 8 MB without a newline (the reader used to grow a buffer for all of it): line 1 fails */
    const size_t big = 8u << 20;
    line = make_line("; ", 'z', big);
    put_file(path, sizeof path, "oneline.ini", line, big);
    free(line);
    assert_int_equal(cfg_load(path, NULL, 0, &b, BIND, NBIND, NULL, &err), TD_ERR_INPUT);
    snprintf(want, sizeof want, "%s:1: line longer than 4096 characters", path);
    assert_string_equal(err.msg, want);
}

/* A long line means what the same line means short: the value cut out for inih's stand-in
 * follows inih's rules (name ends at '=' or ':', ';' after white space starts a comment, white
 * space trimmed).  Each value is read once from a short line and once with a 300-character
 * comment appended, which makes the line too long for inih's buffer. */
static void test_long_line_same_meaning(void **state)
{
    (void)state;
    static const char *const lines[] = {
        "label = run B",         "label = run B ; a comment", "label=a;b",
        "label = a ;b",          "label :  spaced out  ",     "label = x:y=z",
        "label = =eq",           "label = tab\there",         "label = ;starts with semicolon",
        "label =",               "label = a\t;tab comment",
    };
    for (size_t i = 0; i < sizeof lines / sizeof lines[0]; i++) {
        char path[256], short_value[PARAM_STR_MAX];
        block b;
        td_error err;
        assert_ok(cfg_load(put_case(path, sizeof path, "short.ini", lines[i]), NULL, 0, &b, BIND,
                           NBIND, NULL, &err),
                  &err);
        snprintf(short_value, sizeof short_value, "%s", b.comb.label);
        char *line = make_line(lines[i], 'c', strlen(lines[i]) + 300);
        memcpy(line + strlen(lines[i]), " ; ", 3);
        assert_ok(cfg_load(put_case(path, sizeof path, "long.ini", line), NULL, 0, &b, BIND,
                           NBIND, NULL, &err),
                  &err);
        free(line);
        if (strcmp(b.comb.label, short_value) != 0)
            fail_msg("line '%s': short '%s', long '%s'", lines[i], short_value, b.comb.label);
    }
    /* a long section line and a long line without '=' (malformed, quoted cut short) */
    char path[256], want[512];
    block b;
    td_error err;
    char *line = make_line("[valves] ; ", 's', 500);
    char *text = malloc(1024);
    assert_non_null(text);
    int w = snprintf(text, 1024, "[cylinder]\nstroke_mm = 152.4\n%s\nopen_deg = 11.5\n", line);
    assert_ok(cfg_load(put_file(path, sizeof path, "sect.ini", text, (size_t)w), NULL, 0, &b,
                       BIND, NBIND, NULL, &err),
              &err);
    assert_rel(b.valves.open, 11.5 * TD_DEG, 1e-15);
    free(line);
    free(text);
    line = make_line("no equals sign ", 'm', 700);
    assert_int_equal(cfg_load(put_case(path, sizeof path, "noeq.ini", line), NULL, 0, &b, BIND,
                              NBIND, NULL, &err),
                     TD_ERR_INPUT);
    free(line);
    snprintf(want, sizeof want, "%s:4: malformed line: 'no equals sign mmm", path);
    assert_non_null(strstr(err.msg, want));
    assert_non_null(strstr(err.msg, "mmm...'"));
    assert_true(strlen(err.msg) < 400); /* quoted up to 255 characters */
    char longkey[320];
    memset(longkey, 'k', 300);
    memcpy(longkey + 300, " = 1", 5);
    assert_int_equal(cfg_load(put_case(path, sizeof path, "longkey.ini", longkey), NULL, 0, &b,
                              BIND, NBIND, NULL, &err),
                     TD_ERR_INPUT);
    snprintf(want, sizeof want, "%s:4: key name too long (300 characters)", path);
    assert_string_equal(err.msg, want);
}

/* Directories, devices and pipes are refused at once (a pipe without a writer would block an
 * open without O_NONBLOCK; /dev/zero would be read for ever). */
static void test_not_regular_files(void **state)
{
    (void)state;
    char path[256], want[512];
    const char *inc = "include = /dev/zero\n";
    put_file(path, sizeof path, "inc_zero.ini", inc, strlen(inc));
    snprintf(want, sizeof want,
             "%s:1: include: cannot open '/dev/zero': not a regular file (a character device)",
             path);
    expect_error(path, NULL, 0, want);
    inc = "include = /tmp\n";
    put_file(path, sizeof path, "inc_dir.ini", inc, strlen(inc));
    snprintf(want, sizeof want, "%s:1: include: cannot open '/tmp': Is a directory", path);
    expect_error(path, NULL, 0, want);
    char fifo[256];
    snprintf(fifo, sizeof fifo, "%s/fifo", scratch);
    assert_int_equal(mkfifo(fifo, 0600), 0);
    snprintf(want, sizeof want, "cannot open '%s': not a regular file (a pipe)", fifo);
    expect_error(fifo, NULL, 0, want);
    expect_error("/dev/null", NULL, 0,
                 "cannot open '/dev/null': not a regular file (a character device)");
}

/* NUL bytes stop the reader; control bytes are escaped wherever file content is quoted, so a
 * binary file cannot drive the terminal. */
static void test_binary_content(void **state)
{
    (void)state;
    char path[256], want[512];
    static const char nul[] = "[cylinder]\nstroke_mm = 15\0002.4\n";
    put_file(path, sizeof path, "nul.ini", nul, sizeof nul - 1);
    snprintf(want, sizeof want, "%s:2: NUL byte in the line (is this a binary file?)", path);
    expect_error(path, NULL, 0, want);
    /* ESC [31m (red), BEL, DEL and a stray UTF-8 continuation byte in a malformed line */
    put_case(path, sizeof path, "ctl.ini", "\033[31mred\a\177\x80 ok");
    snprintf(want, sizeof want, "%s:4: malformed line: '\\x1b[31mred\\x07\\x7f\\x80 ok'", path);
    expect_error(path, NULL, 0, want);
    /* in a key name and in a value; valid UTF-8 is kept */
    put_case(path, sizeof path, "ctlkey.ini", "lab\033el = 1");
    snprintf(want, sizeof want, "%s:4: combustion.lab\\x1bel: unknown key; did you mean 'label'?",
             path);
    expect_error(path, NULL, 0, want);
    put_case(path, sizeof path, "ctlval.ini", "label = 20 \xc2\xb0" "C\033]0;title\a");
    snprintf(want, sizeof want,
             "%s:4: combustion.label: must not contain control characters, got '20 \xc2\xb0"
             "C\\x1b]0;title\\x07'",
             path);
    expect_error(path, NULL, 0, want);
    put_case(path, sizeof path, "ctlnum.ini", "[valves]\nopen_deg = 1\033[2J");
    snprintf(want, sizeof want,
             "%s:5: valves.open_deg: must not contain control characters, got '1\\x1b[2J'", path);
    expect_error(path, NULL, 0, want);
    const char *sets[] = {"valves.open\033[2J=1"};
    expect_error(D "good.ini", sets, 1,
                 "--set valves.open\\x1b[2J: unknown key");
}

/* Hexadecimal and other non-decimal numbers are refused in files and in --set alike. */
static void test_decimal_only(void **state)
{
    (void)state;
    char path[256], want[512];
    put_case(path, sizeof path, "hex.ini", "[cylinder]\nbore_mm = 0x8C");
    snprintf(want, sizeof want,
             "%s:5: cylinder.bore_mm: must be a finite decimal number, got '0x8C'", path);
    expect_error(path, NULL, 0, want);
    const char *sets[] = {"cylinder.bore_mm=0x8C"};
    expect_error(D "good.ini", sets, 1,
                 "--set cylinder.bore_mm: must be a finite decimal number, got '0x8C'");
    const char *sets2[] = {"cylinder.compression_ratio=infinity"};
    expect_error(D "good.ini", sets2, 1,
                 "--set cylinder.compression_ratio: must be a finite decimal number, got "
                 "'infinity'");
}

/* key_cylN for a cylinder beyond the count is an error at its origin, whichever key it is. */
static void test_cylinder_count(void **state)
{
    (void)state;
    block b;
    td_error err;
    cfg *c = NULL;
    /* percyl.ini sets cyl2 (line 3), all (4), cyl5 (5), cyl12 (6); cylinder.n_cyl is 4 */
    assert_ok(cfg_load(D "percyl.ini", NULL, 0, &b, BIND, NBIND, &c, &err), &err);
    assert_int_equal(cfg_check_cylinders(c, &b, "cylinder.n_cyl", &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, D "percyl.ini:5: cylinder.inj_mass_mg_cyl5: cylinder 5 does not "
                                   "exist (cylinder.n_cyl = 4)");
    cfg_free(c);
    /* with 12 cylinders every element exists */
    const char *twelve[] = {"cylinder.n_cyl=12"};
    assert_ok(cfg_load(D "percyl.ini", twelve, 1, &b, BIND, NBIND, &c, &err), &err);
    assert_ok(cfg_check_cylinders(c, &b, "cylinder.n_cyl", &err), &err);
    /* a later override (a sweep variant) is checked too, and named by its label */
    assert_ok(cfg_apply_set(c, &b, "cylinder.n_cyl=6", "sweep variant 2", &err), &err);
    assert_int_equal(cfg_check_cylinders(c, &b, "cylinder.n_cyl", &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, D "percyl.ini:6: cylinder.inj_mass_mg_cyl12: cylinder 12 does "
                                   "not exist (cylinder.n_cyl = 6)");
    cfg_free(c);
    /* good.ini: 6 cylinders, cyl2 and cyl3 set; a --set of cylinder 9 */
    const char *nine[] = {"cylinder.inj_mass_mg_cyl9=80.5"};
    assert_ok(cfg_load(D "good.ini", nine, 1, &b, BIND, NBIND, &c, &err), &err);
    assert_int_equal(cfg_check_cylinders(c, &b, "cylinder.n_cyl", &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "--set cylinder.inj_mass_mg_cyl9: cylinder 9 does not exist "
                                 "(cylinder.n_cyl = 6)");
    /* the count must be an integer key */
    assert_int_equal(cfg_check_cylinders(c, &b, "cylinder.bore_mm", &err), TD_ERR_INPUT);
    cfg_free(c);
}

/* cfg_keys_set counts distinct keys: good.ini and its includes set, by hand, cylinder bore_mm,
 * stroke_mm, compression_ratio, n_cyl, firing_order, inj_mass_mg, inj_mass_mg_cyl2,
 * inj_mass_mg_cyl3; combustion mode, egr, wiebe_file, label; valves open_deg, close_deg = 14
 * (bore_mm, stroke_mm and others are set twice along the chain and count once). */
static void test_keys_set(void **state)
{
    (void)state;
    block b;
    td_error err;
    cfg *c = NULL;
    assert_ok(cfg_load(D "good.ini", NULL, 0, &b, BIND, NBIND, &c, &err), &err);
    assert_int_equal(cfg_keys_set(c), 14);
    cfg_free(c);
    const char *sets[] = {"cylinder.inj_mass_mg_cyl7=80.5", "cylinder.bore_mm=131.5"};
    assert_ok(cfg_load(D "good.ini", sets, 2, &b, BIND, NBIND, &c, &err), &err);
    assert_int_equal(cfg_keys_set(c), 15); /* cyl7 is new, bore_mm is not */
    cfg_free(c);
}

/* text_dir_label: one safe directory name whatever the case is called. */
static void test_dir_label(void **state)
{
    (void)state;
    static const struct {
        const char *name, *label;
    } cases[] = {
        {"load_step_10_75", "load_step_10_75"},
        {"run A, 1730 rpm", "run_A__1730_rpm"},
        {"../../../tmp/x", "_._.__.__tmp_x"},
        {".hidden", "_hidden"},
        {"a..b...c", "a._b._.c"},
        {"", "_"},
        {"/", "_"},
        {"v1.5", "v1.5"},
        {"\xc2\xb0" "C", "__C"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char out[64];
        assert_string_equal(text_dir_label(out, sizeof out, cases[i].name), cases[i].label);
        assert_null(strstr(out, ".."));
        assert_null(strchr(out, '/'));
        assert_true(out[0] != '.' && out[0] != '\0');
    }
    char small[4];
    assert_string_equal(text_dir_label(small, sizeof small, "abcdef"), "abc");
    char *longname = make_line("", 'n', 400), big[512];
    assert_int_equal(strlen(text_dir_label(big, sizeof big, longname)), 255); /* NAME_MAX */
    free(longname);
}

/* text_escape: control bytes and invalid UTF-8 as \xNN, valid UTF-8 kept, cut with "...". */
static void test_escape(void **state)
{
    (void)state;
    char out[32];
    assert_string_equal(text_escape(out, sizeof out, "plain text"), "plain text");
    assert_string_equal(text_escape(out, sizeof out, "a\tb\n"), "a\\x09b\\x0a");
    assert_string_equal(text_escape(out, sizeof out, "\xc2\xb0 \xe2\x80\x93"), "\xc2\xb0 \xe2\x80\x93");
    /* C1 control U+009B (CSI) in UTF-8, an overlong '/', a surrogate, a truncated sequence */
    assert_string_equal(text_escape(out, sizeof out, "\xc2\x9b"), "\\xc2\\x9b");
    assert_string_equal(text_escape(out, sizeof out, "\xc0\xaf"), "\\xc0\\xaf");
    assert_string_equal(text_escape(out, sizeof out, "\xed\xa0\x80"), "\\xed\\xa0\\x80");
    assert_string_equal(text_escape(out, sizeof out, "\xe2\x80"), "\\xe2\\x80");
    /* 31 characters fit exactly; 32 are cut to 28 and "..." */
    assert_string_equal(text_escape(out, sizeof out, "0123456789012345678901234567890"),
                        "0123456789012345678901234567890");
    assert_string_equal(text_escape(out, sizeof out, "01234567890123456789012345678901"),
                        "0123456789012345678901234567...");
    /* an escape is never cut in half */
    assert_string_equal(text_escape(out, 8, "ab\x01\x02"), "ab...");
}

/* --- out of memory ------------------------------------------------------------------------ */

/* The test binary is linked with --wrap=malloc,calloc,realloc (see the Makefile): while
 * fail_at > 0, the fail_at-th allocation from here on fails; allocs counts them. */
static long fail_at, allocs;
void *__real_malloc(size_t n);
void *__real_calloc(size_t k, size_t n);
void *__real_realloc(void *p, size_t n);
void *__wrap_malloc(size_t n);
void *__wrap_calloc(size_t k, size_t n);
void *__wrap_realloc(void *p, size_t n);

/* True if this allocation is the one to fail. */
static int oom_now(void)
{
    allocs++;
    return fail_at > 0 && allocs == fail_at;
}

void *__wrap_malloc(size_t n)
{
    return oom_now() ? NULL : __real_malloc(n);
}

void *__wrap_calloc(size_t k, size_t n)
{
    return oom_now() ? NULL : __real_calloc(k, n);
}

void *__wrap_realloc(void *p, size_t n)
{
    return oom_now() ? NULL : __real_realloc(p, n);
}

/* Every allocation of a load can fail: each failure is reported as out of memory (never as a
 * missing key or a syntax error, as a failed getline once was), and nothing leaks (the
 * sanitizer build checks that).  The load of good.ini (3 files, 2 overrides) makes a few dozen
 * allocations; the loop fails each in turn until a load makes no failing allocation. */
static void test_out_of_memory(void **state)
{
    (void)state;
    const char *sets[] = {"cylinder.bore_mm=131.5", "valves.open_deg=-11.25"};
    block b;
    td_error err;
    long n = 0;
    for (fail_at = 1; fail_at < 10000; fail_at++) {
        cfg *c = NULL;
        allocs = 0;
        td_status st = cfg_load(D "good.ini", sets, 2, &b, BIND, NBIND, &c, &err);
        const long made = allocs;
        if (st == TD_OK) {
            /* the check after loading allocates nothing */
            assert_ok(cfg_check_cylinders(c, &b, "cylinder.n_cyl", &err), &err);
            cfg_free(c);
            assert_true(made < fail_at); /* succeeded only because nothing failed */
            break;
        }
        if (st != TD_ERR_NOMEM || !strstr(err.msg, "out of memory"))
            fail_msg("allocation %ld failed: status %d, '%s'", fail_at, (int)st, err.msg);
        assert_null(c);
        n++;
    }
    fail_at = 0;
    assert_true(n >= 10); /* the case file, 2 includes, records and overrides all allocate */
    assert_rel(b.cyl.bore, 0.1315, 1e-15);
}


/* --- families of sections and named values ----------------------------------------------- */

/* A family [probe.NAME] (at most 3) with a required path, a real, a named-values map and a
 * cross-key check, after the fake registry's own sections. */
typedef struct probe_p {
    char name[PARAM_NAME_MAX];
    char file[PARAM_STR_MAX];
    double gain;
    param_real_map sigma;
} probe_p;

#define NPROBE 3
typedef struct fblock {
    block base;
    probe_p probe[NPROBE];
} fblock;

static const param_desc probe_desc[] = {
    {.key = "file", .type = PARAM_PATH, .unit = "-", .flags = PARAM_REQUIRED,
     .offset = offsetof(probe_p, file), .doc = "data file"},
    {.key = "gain_kPa", .type = PARAM_REAL, .unit = "kPa", .scale = 1e3, .def = 2.375,
     .min = 0, .max = 100, .offset = offsetof(probe_p, gain), .doc = "gain"},
    {.key = "sigma", .type = PARAM_REAL_MAP, .unit = "bar", .scale = 1e5, .min = 0,
     .max = INFINITY, .flags = PARAM_MIN_EXCL, .offset = offsetof(probe_p, sigma),
     .doc = "noise of a channel"},
};

static td_status probe_validate(const void *sec, const param_check *chk)
{
    const probe_p *p = sec;
    char section[PARAM_NAME_MAX + 8];
    snprintf(section, sizeof section, "probe.%s", p->name);
    if (p->gain > 50e3)
        return param_fail(chk, section, "gain_kPa", "must be <= 50 with a file, got %.10g",
                          p->gain / 1e3);
    return TD_OK;
}

static const param_section probe_sec = {.name = "probe", .doc = "a probe",
                                        .params = probe_desc,
                                        .n = sizeof probe_desc / sizeof probe_desc[0],
                                        .validate = probe_validate,
                                        .family_max = NPROBE,
                                        .family_stride = sizeof(probe_p),
                                        .family_name_offset = offsetof(probe_p, name)};

static void family_registry(param_registry *r)
{
    static const param_binding fam[] = {{&probe_sec, offsetof(fblock, probe)}};
    r->n = 0;
    param_registry_add(r, BIND, NBIND, offsetof(fblock, base));
    param_registry_add(r, fam, 1, 0);
}

/* Instances are named by the user, each with its own values, defaults and origins; an included
 * file's instance is refined by the case; --set and param_resolve reach "probe.NAME.key" and
 * "probe.NAME.sigma.CHANNEL". */
static void test_family_sections(void **state)
{
    (void)state;
    char p1[256], p2[256];
    put_file(p1, sizeof p1, "probes_engine.ini",
             "[cylinder]\nstroke_mm = 152.4\n[probe.alpha]\nfile = a.txt\ngain_kPa = 3.125\n",
             strlen("[cylinder]\nstroke_mm = 152.4\n[probe.alpha]\nfile = a.txt\n"
                    "gain_kPa = 3.125\n"));
    const char *text = "include = probes_engine.ini\n"
                       "[probe.beta-2]\n"
                       "file = sub/b.txt\n"
                       "sigma.p_bar = 0.0375\n"
                       "sigma.boost_bar = 0.0125\n"
                       "[probe.alpha]\n"
                       "gain_kPa = 4.625\n"
                       "sigma.p_bar = 0.0625\n";
    put_file(p2, sizeof p2, "probes.ini", text, strlen(text));
    param_registry reg;
    family_registry(&reg);
    fblock *b = calloc(1, sizeof *b);
    assert_non_null(b);
    const char *sets[] = {"probe.beta-2.gain_kPa=7.75", "probe.alpha.sigma.boost_bar = 0.5"};
    cfg *c = NULL;
    td_error err;
    assert_ok(cfg_load(p2, sets, 2, b, reg.b, reg.n, &c, &err), &err);
    /* slots in order of first appearance: alpha (engine file), then beta-2; the third unused */
    assert_string_equal(b->probe[0].name, "alpha");
    assert_string_equal(b->probe[1].name, "beta-2");
    assert_string_equal(b->probe[2].name, "");
    assert_rel(b->probe[0].gain, 4625, 1e-15);   /* the case overrides the engine file */
    assert_rel(b->probe[1].gain, 7750, 1e-15);   /* --set */
    assert_rel(b->probe[2].gain, 2375, 1e-15);   /* the default */
    char want[600];
    snprintf(want, sizeof want, "%s/a.txt", scratch); /* relative to the file that set it */
    assert_string_equal(b->probe[0].file, want);
    snprintf(want, sizeof want, "%s/sub/b.txt", scratch);
    assert_string_equal(b->probe[1].file, want);
    /* map entries in order of first appearance, SI */
    assert_int_equal(b->probe[1].sigma.n, 2);
    assert_string_equal(b->probe[1].sigma.name[0], "p_bar");
    assert_rel(b->probe[1].sigma.v[0], 3750, 1e-15);
    assert_string_equal(b->probe[1].sigma.name[1], "boost_bar");
    assert_rel(b->probe[1].sigma.v[1], 1250, 1e-15);
    assert_int_equal(b->probe[0].sigma.n, 2);
    assert_rel(b->probe[0].sigma.v[param_map_index(&b->probe[0].sigma, "boost_bar")], 5e4, 1e-15);
    assert_int_equal(param_map_index(&b->probe[0].sigma, "T_K"), -1);
    /* origins name the instance's own lines */
    char w[600], e1[600];
    snprintf(e1, sizeof e1, "%s:7", p2);
    assert_string_equal(where(c, "probe.alpha", "gain_kPa", -1, w, sizeof w), e1);
    snprintf(e1, sizeof e1, "%s:4", p1);
    assert_string_equal(where(c, "probe.alpha", "file", -1, w, sizeof w), e1);
    snprintf(e1, sizeof e1, "%s:5", p2);
    assert_string_equal(where(c, "probe.beta-2", "sigma.boost_bar", -1, w, sizeof w), e1);
    assert_string_equal(where(c, "probe.beta-2", "gain_kPa", -1, w, sizeof w), "--set");
    assert_string_equal(where(c, "probe.alpha", "sigma.boost_bar", -1, w, sizeof w), "--set");
    assert_string_equal(where(c, "probe.gamma", "gain_kPa", -1, w, sizeof w), "default");
    assert_true(cfg_is_set(c, "probe.alpha", "gain_kPa"));
    assert_false(cfg_is_set(c, "probe.beta-2", "sigma.T_K"));
    /* 1 (stroke) + alpha file, gain, 2 sigma + beta-2 file, gain, 2 sigma */
    assert_int_equal(cfg_keys_set(c), 9);
    /* resolving full names on the block */
    param_binding eb;
    int cyl = 7;
    char entry[PARAM_NAME_MAX];
    const param_desc *d = param_resolve(b, reg.b, reg.n, "probe.beta-2.sigma.p_bar", &eb, &cyl,
                                        entry, sizeof entry);
    assert_non_null(d);
    assert_int_equal(d->type, PARAM_REAL_MAP);
    assert_string_equal(entry, "p_bar");
    assert_int_equal(cyl, -1);
    assert_ok(param_set_entry_user(b, &eb, d, entry, 0.0425, &err), &err);
    assert_rel(b->probe[1].sigma.v[0], 4250, 1e-15);
    d = param_resolve(b, reg.b, reg.n, "probe.alpha.gain_kPa", &eb, &cyl, NULL, 0);
    assert_non_null(d);
    double v = 0;
    assert_ok(param_get_user(b, &eb, d, -1, &v, &err), &err);
    assert_rel(v, 4.625, 1e-15);
    assert_ok(param_set_user(b, &eb, d, -1, 1.875, &err), &err);
    assert_rel(b->probe[0].gain, 1875, 1e-15);
    d = param_resolve(b, reg.b, reg.n, "cylinder.inj_mass_mg_cyl2", &eb, &cyl, NULL, 0);
    assert_non_null(d);
    assert_int_equal(cyl, 1);
    assert_null(param_resolve(b, reg.b, reg.n, "probe.gamma.gain_kPa", &eb, &cyl, NULL, 0));
    assert_null(param_resolve(b, reg.b, reg.n, "probe.alpha.gain", &eb, &cyl, NULL, 0));
    assert_null(param_resolve(b, reg.b, reg.n, "probe.alpha.sigma.", &eb, &cyl, NULL, 0));
    /* a later override of a map entry through cfg_apply_set */
    assert_ok(cfg_apply_set(c, b, "probe.beta-2.sigma.T_K=2.5", "calibration", &err), &err);
    assert_int_equal(b->probe[1].sigma.n, 3);
    assert_string_equal(where(c, "probe.beta-2", "sigma.T_K", -1, w, sizeof w), "calibration");
    cfg_free(c);
    free(b);
}

/* Load text as a case of the family registry; it must fail with exactly want, where a leading
 * "%s" stands for the case file's path. */
static void family_error(const char *text, const char *const *sets, size_t nsets,
                         const char *want)
{
    char path[256], msg[1024];
    put_file(path, sizeof path, "family_err.ini", text, strlen(text));
    param_registry reg;
    family_registry(&reg);
    fblock *b = calloc(1, sizeof *b);
    assert_non_null(b);
    cfg *c = NULL;
    td_error err;
    td_error_clear(&err);
    assert_int_equal(cfg_load(path, sets, nsets, b, reg.b, reg.n, &c, &err), TD_ERR_INPUT);
    assert_null(c);
    if (strncmp(want, "%s", 2) == 0)
        snprintf(msg, sizeof msg, "%s%s", path, want + 2);
    else
        snprintf(msg, sizeof msg, "%s", want);
    assert_string_equal(err.msg, msg);
    free(b);
}

/* Every misuse of a family names the file, line and key. */
static void test_family_errors(void **state)
{
    (void)state;
    const char *base = "[cylinder]\nstroke_mm = 152.4\n";
    char t[2048];
    snprintf(t, sizeof t, "%s[probe]\nfile = x\n", base);
    family_error(t, NULL, 0, "%s:3: [probe]: name the section: [probe.NAME] (any number up to "
                             "3, each with its own name)");
    snprintf(t, sizeof t, "%s[probe.a b]\nfile = x\n", base);
    family_error(t, NULL, 0, "%s:3: [probe.a b]: the name after 'probe.' must be letters, "
                             "digits, '_' or '-', got 'a b'");
    snprintf(t, sizeof t, "%s[probe.]\nfile = x\n", base);
    family_error(t, NULL, 0, "%s:3: [probe.]: the name after 'probe.' must be letters, digits, "
                             "'_' or '-', got ''");
    snprintf(t, sizeof t, "%s[probe.a]\nfile=1\n[probe.b]\nfile=2\n[probe.c]\nfile=3\n"
                          "[probe.d]\nfile=4\n", base);
    family_error(t, NULL, 0, "%s:9: [probe.d]: more than 3 [probe.NAME] sections");
    snprintf(t, sizeof t, "%s[probe.%s]\nfile = x\n", base,
             "a_name_that_is_far_too_long_for_inih_to_keep");
    family_error(t, NULL, 0, "%s:3: [probe.a_name_that_is_far_too_long_for_inih_to_keep]: "
                             "section name longer than 49 characters");
    snprintf(t, sizeof t, "%s[probe.a]\nfile = x\ngain_kPa = 1.5\n[probe.b]\nfile = y\n"
                          "gain_kPa = 2.5\n[probe.a]\ngain_kPa = 3.5\n", base);
    family_error(t, NULL, 0, "%s:10: probe.a.gain_kPa: already set at line 5");
    snprintf(t, sizeof t, "%s[probe.a]\nfile = x\nsigma.p_bar = 0.25\nsigma.p_bar = 0.5\n", base);
    family_error(t, NULL, 0, "%s:6: probe.a.sigma.p_bar: already set at line 5");
    snprintf(t, sizeof t, "%s[probe.a]\nfile = x\n[probe.b]\ngain_kPa = 2.5\n", base);
    family_error(t, NULL, 0, "%s: probe.b.file: required key missing");
    snprintf(t, sizeof t, "%s[probe.a]\nfile = x\ngain_kpa = 2.5\n", base);
    family_error(t, NULL, 0, "%s:5: probe.a.gain_kpa: unknown key; did you mean 'gain_kPa'?");
    snprintf(t, sizeof t, "%s[probe.a]\nfile = x\nsigma = 2.5\n", base);
    family_error(t, NULL, 0, "%s:5: probe.a.sigma: names its entries: sigma.NAME = value");
    snprintf(t, sizeof t, "%s[probe.a]\nfile = x\nsigma.p_bar = -2.5\n", base);
    family_error(t, NULL, 0, "%s:5: probe.a.sigma.p_bar: must be > 0, got -2.5");
    snprintf(t, sizeof t, "%s[probe.a]\nfile = x\nsigma.p_bar = 0x10\n", base);
    family_error(t, NULL, 0, "%s:5: probe.a.sigma.p_bar: must be a finite decimal number, got "
                             "'0x10'");
    snprintf(t, sizeof t, "%s[probe.a]\nfile = x\n[probe.b]\nfile = y\ngain_kPa = 62.5\n", base);
    family_error(t, NULL, 0, "%s:7: probe.b.gain_kPa: must be <= 50 with a file, got 62.5");
    snprintf(t, sizeof t, "%s[probe.a]\nfile = x\n", base);
    const char *s1[] = {"probe.z.gain_kPa=1"};
    family_error(t, s1, 1, "--set probe.z.gain_kPa: unknown key (no section [probe.z]; the case "
                           "names: a)");
    const char *s2[] = {"probe.a.gain_kpa=1"};
    family_error(t, s2, 1, "--set probe.a.gain_kpa: unknown key; did you mean 'gain_kPa'?");
    /* a family is not an ordinary section, and ordinary sections take no instance */
    snprintf(t, sizeof t, "%s[valves.a]\nopen_deg = 1\n", base);
    family_error(t, NULL, 0, "%s:3: [valves.a]: unknown section (known: cylinder, combustion, "
                             "valves, probe.NAME)");
}

/* The named values: more than PARAM_MAP_MAX entries, and bad entry names. */
static void test_map_limits(void **state)
{
    (void)state;
    param_registry reg;
    family_registry(&reg);
    fblock *b = calloc(1, sizeof *b);
    assert_non_null(b);
    param_set_defaults(b, reg.b, reg.n);
    assert_int_equal(param_family_claim(b, &reg.b[NBIND], "p1"), 0);
    param_binding eb;
    td_error err;
    const param_desc *d = param_resolve(b, reg.b, reg.n, "probe.p1.sigma.x", &eb, NULL, NULL, 0);
    assert_non_null(d);
    for (int i = 0; i < PARAM_MAP_MAX; i++) {
        char e[16];
        snprintf(e, sizeof e, "ch%d", i);
        assert_ok(param_set_entry_text(b, &eb, d, e, "1.5", NULL, &err), &err);
    }
    assert_int_equal(param_set_entry_text(b, &eb, d, "one_more", "1.5", NULL, &err),
                     TD_ERR_INPUT);
    assert_string_equal(err.msg, "has more than 32 entries");
    int idx = -1;
    assert_ok(param_set_entry_text(b, &eb, d, "ch7", " 2.25 ", &idx, &err), &err); /* replaces */
    assert_int_equal(idx, 7);
    assert_rel(b->probe[0].sigma.v[7], 2.25e5, 1e-15);
    assert_int_equal(param_set_entry_text(b, &eb, d, "a\x01", "1", NULL, &err), TD_ERR_INPUT);
    assert_string_equal(err.msg, "entry name must not contain blanks or control characters, got "
                                 "'a\\x01'");
    char buf[64];
    param_format(b, &eb, d, -1, buf, sizeof buf);
    /* cut at the buffer's 63 characters, terminated */
    assert_string_equal(buf, "ch0=1.5, ch1=1.5, ch2=1.5, ch3=1.5, ch4=1.5, ch5=1.5, ch6=1.5, ");
    /* names of instances */
    assert_false(param_instance_name_ok(""));
    assert_false(param_instance_name_ok("a.b"));
    assert_false(param_instance_name_ok("a/b"));
    assert_true(param_instance_name_ok("Full_load-2"));
    assert_int_equal(param_family_claim(b, &reg.b[NBIND], "p1"), 0); /* already named */
    assert_int_equal(param_family_claim(b, &reg.b[NBIND], "p2"), 1);
    assert_int_equal(param_family_claim(b, &reg.b[NBIND], "p3"), 2);
    assert_int_equal(param_family_claim(b, &reg.b[NBIND], "p4"), -1);
    assert_int_equal(param_family_slot(b, &reg.b[NBIND], "p3"), 2);
    assert_rel(b->probe[2].gain, 2375, 1e-15); /* a claimed element has the defaults */
    free(b);
}

/* Every allocation of a load with families (the instance table among them) failing in turn:
 * an out-of-memory error each time, never a crash or a half-made cfg. */
static void test_family_out_of_memory(void **state)
{
    (void)state;
    char p2[256];
    const char *text = "[cylinder]\nstroke_mm = 152.4\n[probe.a]\nfile = x\nsigma.p_bar = 0.5\n"
                       "[probe.b]\nfile = y\n";
    put_file(p2, sizeof p2, "probes_oom.ini", text, strlen(text));
    param_registry reg;
    family_registry(&reg);
    fblock *b = calloc(1, sizeof *b);
    assert_non_null(b);
    const char *sets[] = {"probe.b.sigma.T_K=2.5"};
    td_error err;
    long n = 0;
    for (fail_at = 1; fail_at < 10000; fail_at++) {
        cfg *c = NULL;
        allocs = 0;
        td_status st = cfg_load(p2, sets, 1, b, reg.b, reg.n, &c, &err);
        if (st == TD_OK) {
            cfg_free(c);
            break;
        }
        if (st != TD_ERR_NOMEM || !strstr(err.msg, "out of memory"))
            fail_msg("allocation %ld failed: status %d, '%s'", fail_at, (int)st, err.msg);
        assert_null(c);
        n++;
    }
    fail_at = 0;
    assert_true(n >= 6); /* the file, two instances, records, the override */
    assert_rel(b->probe[1].sigma.v[0], 2.5e5, 1e-15);
    free(b);
}

/* The parameter table shows a family and a map as a user writes them. */
static void test_family_print(void **state)
{
    (void)state;
    param_registry reg;
    family_registry(&reg);
    char path[256];
    snprintf(path, sizeof path, "%s/probe_params.txt", scratch);
    FILE *f = fopen(path, "w+");
    assert_non_null(f);
    td_error err;
    assert_ok(param_print(f, reg.b, reg.n, "probe", &err), &err);
    rewind(f);
    char text[2048] = "";
    size_t got = fread(text, 1, sizeof text - 1, f);
    text[got] = '\0';
    fclose(f);
    assert_non_null(strstr(text, "[probe.NAME]  a probe (up to 3 sections, each named)\n"));
    assert_non_null(strstr(text, "  sigma.NAME  bar   none      (0, inf)  noise of a channel\n"));
}

/* A section in parts: [switches] takes one key from each of two modules, bound at different
 * places of the block.  A file, --set, param_find, the origins and the hints reach either part;
 * `tdsim params` prints one [switches] block with both keys. */
typedef struct sw_block {
    block base;
    int on_a;
    double pad;
    int on_b;
} sw_block;

static const param_desc sw_a_desc[] = {{.key = "alpha", .type = PARAM_BOOL, .unit = "-",
                                        .offset = 0, .doc = "switch alpha on"}};
static const param_desc sw_b_desc[] = {{.key = "beta_two", .type = PARAM_BOOL, .unit = "-",
                                        .def = 1, .offset = 0, .doc = "switch beta on"}};
static const param_section sw_a = {.name = "switches", .doc = "what is on", .params = sw_a_desc,
                                   .n = 1};
static const param_section sw_b = {.name = "switches", .doc = "what is on", .params = sw_b_desc,
                                   .n = 1};

static void test_section_parts(void **state)
{
    (void)state;
    param_registry reg;
    reg.n = 0;
    param_registry_add(&reg, BIND, NBIND, offsetof(sw_block, base));
    const param_binding parts[] = {{&sw_a, offsetof(sw_block, on_a)},
                                   {&sw_b, offsetof(sw_block, on_b)}};
    param_registry_add(&reg, parts, 2, 0);
    char path[256];
    const char *text = "[cylinder]\nstroke_mm = 152.4\n[switches]\nbeta_two = off\nalpha = on\n";
    put_file(path, sizeof path, "parts.ini", text, strlen(text));
    sw_block *b = calloc(1, sizeof *b);
    assert_non_null(b);
    cfg *c = NULL;
    td_error err;
    assert_ok(cfg_load(path, NULL, 0, b, reg.b, reg.n, &c, &err), &err);
    /* each key landed in its own part's place (a wrong offset would set on_a twice) */
    assert_int_equal(b->on_a, 1);
    assert_int_equal(b->on_b, 0);
    param_origin o;
    cfg_origin(c, "switches", "alpha", -1, &o);
    assert_int_equal(o.line, 5);
    cfg_origin(c, "switches", "beta_two", -1, &o);
    assert_int_equal(o.line, 4);
    assert_ok(cfg_apply_set(c, b, "switches.beta_two=on", NULL, &err), &err);
    assert_int_equal(b->on_b, 1);
    const param_binding *pb = NULL;
    int cyl;
    assert_ptr_equal(param_find_dotted(reg.b, reg.n, "switches.beta_two", &pb, &cyl), sw_b_desc);
    assert_int_equal(pb->offset, offsetof(sw_block, on_b));
    param_binding eb;
    assert_ptr_equal(param_resolve(b, reg.b, reg.n, "switches.alpha", &eb, &cyl, NULL, 0),
                     sw_a_desc);
    assert_int_equal(eb.offset, offsetof(sw_block, on_a));
    /* an unknown key is matched against every part */
    assert_int_equal(cfg_apply_set(c, b, "switches.beta_tow=on", NULL, &err), TD_ERR_INPUT);
    assert_non_null(strstr(err.msg, "did you mean 'beta_two'?"));
    cfg_free(c);
    /* one block in the table, both keys in it */
    snprintf(path, sizeof path, "%s/parts_params.txt", scratch);
    FILE *f = fopen(path, "w+");
    assert_non_null(f);
    assert_ok(param_print(f, reg.b, reg.n, NULL, &err), &err);
    rewind(f);
    char out[4096] = "";
    out[fread(out, 1, sizeof out - 1, f)] = '\0';
    fclose(f);
    const char *first = strstr(out, "[switches]");
    assert_non_null(first);
    assert_null(strstr(first + 1, "[switches]"));
    assert_non_null(strstr(first, "alpha"));
    assert_non_null(strstr(first, "beta_two"));
    free(b);
}

/* text_join_path: dir/name exactly when it fits (the last byte for the terminator counted);
 * one byte short, an I/O error naming both parts, never a truncated path (it would name
 * another file). */
static void test_join_path(void **state)
{
    (void)state;
    char out[12];
    td_error err;
    assert_ok(text_join_path(out, sizeof out, "out/a", "b.csv", &err), &err); /* 11 + NUL */
    assert_string_equal(out, "out/a/b.csv");
    assert_int_equal(text_join_path(out, sizeof out, "out/ab", "b.csv", &err), TD_ERR_IO);
    assert_non_null(strstr(err.msg, "out/ab/b.csv: path too long"));
    assert_string_equal(out, "");
    /* the report writer's form: dir/name written through its temporary file, or the same error */
    csv_writer w;
    assert_ok(csv_writer_open_in(&w, "build", "test_cfg_join.csv", &err), &err);
    csv_put_str(&w, "x");
    csv_end_row(&w);
    assert_ok(csv_writer_commit(&w, &err), &err);
    struct stat st;
    assert_int_equal(stat("build/test_cfg_join.csv", &st), 0);
    remove("build/test_cfg_join.csv");
    char dir[1200];
    memset(dir, 'd', sizeof dir - 1);
    dir[sizeof dir - 1] = '\0';
    assert_int_equal(csv_writer_open_in(&w, dir, "b.csv", &err), TD_ERR_IO);
}

/* Run every test. */
int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults_in_si),
        cmocka_unit_test(test_include_chain),
        cmocka_unit_test(test_per_cylinder_order),
        cmocka_unit_test(test_set_overrides),
        cmocka_unit_test(test_set_errors),
        cmocka_unit_test(test_typo),
        cmocka_unit_test(test_required_missing),
        cmocka_unit_test(test_range_and_values),
        cmocka_unit_test(test_syntax_errors),
        cmocka_unit_test(test_include_errors),
        cmocka_unit_test(test_validate_origin),
        cmocka_unit_test(test_param_find),
        cmocka_unit_test(test_set_text_strict),
        cmocka_unit_test(test_set_user_range),
        cmocka_unit_test(test_format_round_trip),
        cmocka_unit_test(test_print),
        cmocka_unit_test(test_param_fail_where),
        cmocka_unit_test(test_long_lines),
        cmocka_unit_test(test_long_line_same_meaning),
        cmocka_unit_test(test_not_regular_files),
        cmocka_unit_test(test_binary_content),
        cmocka_unit_test(test_decimal_only),
        cmocka_unit_test(test_cylinder_count),
        cmocka_unit_test(test_keys_set),
        cmocka_unit_test(test_dir_label),
        cmocka_unit_test(test_escape),
        cmocka_unit_test(test_out_of_memory),
        cmocka_unit_test(test_family_sections),
        cmocka_unit_test(test_family_errors),
        cmocka_unit_test(test_map_limits),
        cmocka_unit_test(test_family_print),
        cmocka_unit_test(test_family_out_of_memory),
        cmocka_unit_test(test_section_parts),
        cmocka_unit_test(test_join_path),
    };
    return cmocka_run_group_tests(tests, make_scratch, remove_scratch);
}
