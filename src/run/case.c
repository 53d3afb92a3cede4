/* case_: the case block and its registry (see include/tdsim/case.h). */
#include "tdsim/case.h"

#include <stddef.h>
#include <string.h>

static const param_desc case_desc[] = {
    {.key = "name", .type = PARAM_STRING, .unit = "-", .def_str = "",
     .offset = offsetof(case_params, name),
     .doc = "name of the case (output directory out/<name>); default: the file's base name"},
    {.key = "description", .type = PARAM_STRING, .unit = "-", .def_str = "",
     .offset = offsetof(case_params, description), .doc = "one line for reports and plots"},
};

const param_section case_param_section = {
    .name = "case", .doc = "the case: name and description",
    .params = case_desc, .n = sizeof case_desc / sizeof case_desc[0],
};

#define BIND(sec, member) {&(sec), offsetof(td_case, member)}

static const param_binding run_bindings[] = {
    BIND(solver_param_section, solver),
    BIND(steady_param_section, steady),
    BIND(run_param_section, run),
};

void td_case_registry(param_registry *r)
{
    static const param_binding head[] = {BIND(case_param_section, case_)};
    param_registry mr;
    td_params_registry(&mr);
    r->n = 0;
    param_registry_add(r, head, 1, 0);
    param_registry_add(r, mr.b, mr.n, offsetof(td_case, model));
    param_registry_add(r, run_bindings, sizeof run_bindings / sizeof run_bindings[0], 0);
}

void td_case_defaults(td_case *c)
{
    param_registry r;
    td_case_registry(&r);
    param_set_defaults(c, r.b, r.n);
}

sim_config td_case_sim_config(const td_case *c)
{
    return (sim_config){.solver = &c->solver, .steady = &c->steady, .run = &c->run};
}

td_status td_case_apply(const param_registry *r, void *block, const char *assignment,
                        td_error *err)
{
    const char *eq = strchr(assignment, '=');
    char name[256];
    const size_t len = eq ? (size_t)(eq - assignment) : 0;
    if (!eq || len == 0 || len >= sizeof name)
        return td_fail(err, TD_ERR_INPUT, "override '%s': expected section.key=value", assignment);
    memcpy(name, assignment, len);
    name[len] = '\0';
    const param_binding *b;
    int cyl;
    const param_desc *d = param_find_dotted(r->b, r->n, name, &b, &cyl);
    if (!d)
        return td_fail(err, TD_ERR_INPUT, "override %s: unknown parameter (see tdsim params)", name);
    td_status st = param_set_text(block, b, d, cyl, eq + 1, NULL, err);
    if (st)
        td_error_prefix(err, "override %s: ", name);
    return st;
}
