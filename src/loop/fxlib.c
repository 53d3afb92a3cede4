/* fxlib_: the registry of the measurement effects, their action on trace processing and the
 * listing of every effect (see include/tdsim/fxlib.h). */
#include "tdsim/fxlib.h"

#include <math.h>
#include <string.h>

/* The measurement effects, one line each: the descriptor fx_NAME of src/loop/fx_NAME.c.  Adding
 * one is its file and its line here. */
#define MEASUREMENT_EFFECTS(X) \
    X(fx_tdc_offset)           \
    X(fx_pressure_offset)

#define DECLARE(d) extern const effect_desc d;
MEASUREMENT_EFFECTS(DECLARE)
#undef DECLARE

void fxlib_measurement_list(effect_list *l)
{
#define ENTRY(d) &d,
    static const effect_desc *const list[] = {MEASUREMENT_EFFECTS(ENTRY) NULL};
#undef ENTRY
    l->n = 0;
    for (size_t i = 0; list[i] && l->n < EFFECT_MAX; i++)
        l->fx[l->n++] = list[i];
}

void fxlib_all(effect_list *l)
{
    effect_list m;
    effect_model_list(l);
    fxlib_measurement_list(&m);
    for (int i = 0; i < m.n && l->n < EFFECT_MAX; i++)
        l->fx[l->n++] = m.fx[i];
}

void fxlib_trace(const effect_store *store, const char *measurement, ptrace_params *pp)
{
    effect_list l;
    fxlib_measurement_list(&l);
    for (int i = 0; i < l.n; i++)
        if (store->on[i])
            l.fx[i]->trace(effect_params(store, i), measurement, pp);
}

/* The registry of the measurement effects' keys in an effect_store at offset 0. */
static void measurement_registry(param_registry *r)
{
    effect_list l;
    fxlib_measurement_list(&l);
    r->n = 0;
    effect_list_bind(&l, 0, r, 0);
}

int fxlib_is_measurement_key(const char *name)
{
    param_registry r;
    measurement_registry(&r);
    const param_binding *b;
    int cyl;
    char key[256];
    snprintf(key, sizeof key, "%s", name);
    char *eq = strchr(key, '=');
    if (eq)
        *eq = '\0';
    for (char *t = key + strlen(key); t > key && (t[-1] == ' ' || t[-1] == '\t');)
        *--t = '\0';
    return param_find_dotted(r.b, r.n, key, &b, &cyl) != NULL;
}

td_status fxlib_apply(effect_store *store, const char *name, const char *text, double value,
                      td_error *err)
{
    param_registry r;
    measurement_registry(&r);
    const param_binding *b;
    int cyl;
    const param_desc *d = param_find_dotted(r.b, r.n, name, &b, &cyl);
    if (!d)
        return td_fail(err, TD_ERR_INPUT, "override %s: not a measurement effect's key", name);
    td_status st = text ? param_set_text(store, b, d, cyl, text, NULL, err)
                        : param_set_user(store, b, d, cyl, value, err);
    if (st)
        td_error_prefix(err, "override %s: ", name);
    return st;
}

/* ---------------------------------------------------------------- listing */

/* A CSV cell: quoted when it holds a comma, a quote or a line break. */
static void put_cell(FILE *out, const char *s, int first)
{
    if (!first)
        fputc(',', out);
    if (!strpbrk(s, ",\"\n\r")) {
        fputs(s, out);
        return;
    }
    fputc('"', out);
    for (; *s; s++) {
        if (*s == '"')
            fputc('"', out);
        fputc(*s, out);
    }
    fputc('"', out);
}

/* The off value and bounds of parameter d of effect e as text ("-" / the range when it is set,
 * not fitted). */
static void fit_text(const effect_desc *e, const param_desc *d, char *off, char *lo, char *hi,
                     size_t n)
{
    const effect_fit *f = effect_fit_of(e, d->key);
    if (f) {
        snprintf(off, n, "%.10g", f->off);
        snprintf(lo, n, "%.10g", f->lower);
        snprintf(hi, n, "%.10g", f->upper);
        return;
    }
    snprintf(off, n, "-");
    if (d->type == PARAM_ENUM || d->type == PARAM_BOOL || d->type == PARAM_STRING) {
        snprintf(lo, n, "%s", "");
        snprintf(hi, n, "%s", "");
    } else {
        snprintf(lo, n, "%.10g", d->min);
        snprintf(hi, n, "%.10g", d->max);
    }
}

static void print_csv(FILE *out, const effect_list *l)
{
    fputs("effect,key,unit,off,lower,upper,description\n", out);
    for (int i = 0; i < l->n; i++) {
        const effect_desc *e = l->fx[i];
        for (size_t j = 0; j < e->section->n; j++) {
            const param_desc *d = &e->section->params[j];
            char key[160], off[64], lo[64], hi[64], doc[512];
            snprintf(key, sizeof key, "%s.%s", e->name, d->key);
            fit_text(e, d, off, lo, hi, sizeof off);
            snprintf(doc, sizeof doc, "%s%s%s%s", d->doc,
                     d->type == PARAM_REAL_CYL ? " (per cylinder: " : "",
                     d->type == PARAM_REAL_CYL ? d->key : "",
                     d->type == PARAM_REAL_CYL ? "_cylN)" : "");
            if (d->type == PARAM_ENUM)
                snprintf(doc + strlen(doc), sizeof doc - strlen(doc), " (%s)", d->choices);
            put_cell(out, e->name, 1);
            put_cell(out, key, 0);
            put_cell(out, d->unit, 0);
            put_cell(out, off, 0);
            put_cell(out, lo, 0);
            put_cell(out, hi, 0);
            put_cell(out, doc, 0);
            fputc('\n', out);
        }
    }
}

static const char *direction_word(int d)
{
    return d > 0 ? "raises" : d < 0 ? "lowers" : "moves";
}

static void print_table(FILE *out, const effect_list *l)
{
    fprintf(out, "effects (switch one on with [effects] NAME = on, or --set effects.NAME=on; its "
                 "parameters are [NAME] keys)\n");
    for (int i = 0; i < l->n; i++) {
        const effect_desc *e = l->fx[i];
        fprintf(out, "\n%s  (%s effect)\n  %s\n  source: %s\n", e->name,
                e->kind == EFFECT_MODEL ? "model" : "measurement", e->physics, e->source);
        for (size_t j = 0; j < e->section->n; j++) {
            const param_desc *d = &e->section->params[j];
            char key[160], off[64], lo[64], hi[64];
            snprintf(key, sizeof key, "%s.%s", e->name, d->key);
            fit_text(e, d, off, lo, hi, sizeof off);
            char def[64], fit[256];
            if (d->type == PARAM_ENUM)
                snprintf(def, sizeof def, "%s", d->choices);
            else
                snprintf(def, sizeof def, "%.6g", d->def);
            if (effect_fit_of(e, d->key))
                snprintf(fit, sizeof fit, "off %s, fit [%s, %s]", off, lo, hi);
            else
                snprintf(fit, sizeof fit, "set, not fitted");
            fprintf(out, "  %s [%s] default %s; %s\n      %s%s\n", key, d->unit, def, fit, d->doc,
                    d->type == PARAM_REAL_CYL ? " (per cylinder: _cylN)" : "");
        }
        fprintf(out, "  signature:\n");
        for (int j = 0; j < e->nsig; j++)
            fprintf(out, "    %s %s (%s): %s\n", direction_word(e->sig[j].direction),
                    e->sig[j].channel, e->sig[j].window, e->sig[j].note);
    }
}

td_status fxlib_print(FILE *out, const effect_list *l, int csv, td_error *err)
{
    if (csv)
        print_csv(out, l);
    else
        print_table(out, l);
    if (ferror(out))
        return td_fail(err, TD_ERR_IO, "writing the list of effects failed");
    return TD_OK;
}
