/* sim_ tracer: crank-angle samples of the traced cycles on a regular grid (run.trace_step_deg),
 * taken from the integrator's dense output after each step, so that tracing never changes the
 * step sequence or the result.  At each grid angle the state is interpolated (solve_dense) and
 * the right-hand side is evaluated on it into the tracer's own workspace (for the rates a trace
 * reports: heat release, wall heat, friction).
 *
 * Which cycles: run.trace_cycles if given; otherwise the last reported cycle, which is known in
 * advance for a fixed number of cycles; with run.until_periodic every cycle is sampled
 * tentatively and the report writer keeps the last.  The trace window of row n is
 * [720 n - 360, 720 n + 360) deg (cylinder 1's gas-exchange TDC to gas-exchange TDC).
 * Invariant: the tracer reads the integrator and never changes its state. */
#include "sim_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

td_status trace_setup(sim *s, td_error *err)
{
    sim_trace *tr = &s->tr;
    memset(tr, 0, sizeof *tr);
    tr->only_row = -1;
    tr->last_phi = -INFINITY;
    if (!(s->opt && s->opt->traces))
        return TD_OK;
    tr->on = 1;
    tr->dphi = s->cfg->run->trace_step;
    tr->y = calloc((size_t)s->m.ny, sizeof *tr->y);
    tr->dy = calloc((size_t)s->m.ny, sizeof *tr->dy);
    if (!tr->y || !tr->dy)
        return td_fail(err, TD_ERR_NOMEM, "out of memory for the traces");
    return TD_OK;
}

static int wanted(const sim *s, int row)
{
    if (row < 0 || row >= s->o.nrows_target)
        return 0;
    const param_int_list *l = &s->cfg->run->trace_cycles;
    if (l->n > 0) {
        for (int i = 0; i < l->n; i++)
            if (l->v[i] - 1 == row)
                return 1;
        return 0;
    }
    if (s->cfg->run->until_periodic)
        return 1; /* tentatively: the last cycle is not known yet */
    return row == s->o.nrows_target - 1;
}

/* The row whose trace window [4 pi n - 2 pi, 4 pi n + 2 pi) contains phi; an angle within
 * SIM_EPS_PHI of a window's end is that window's end, the next one's start. */
static int row_of(double phi)
{
    return (int)floor((phi + TD_2PI + SIM_EPS_PHI) / TD_4PI);
}

td_status trace_step(sim *s, double phi0, double phi1, td_error *err)
{
    sim_trace *tr = &s->tr;
    if (!tr->on || !s->observe)
        return TD_OK;
    /* grid angles g = k dphi in (phi0, phi1]; phi0 itself was the end of the previous step.
     * Each is computed from its index, not by adding dphi up (a sum drifts, and put the window's
     * last point on the next window's first) */
    double k = floor(phi0 / tr->dphi + SIM_EPS_PHI) + 1;
    if (k * tr->dphi <= tr->last_phi + SIM_EPS_PHI)
        k = floor(tr->last_phi / tr->dphi + 0.5) + 1;
    for (double g = k * tr->dphi; g <= phi1 + SIM_EPS_PHI; g = ++k * tr->dphi) {
        const int row = row_of(g);
        if (!wanted(s, row))
            continue;
        const double phi = g < phi1 ? g : phi1;
        td_status st = solve_dense(s->s, phi, tr->y, err);
        if (st)
            return st;
        tr->last_phi = g;
        if (engine_rhs(&s->m, &s->d, &tr->ws, phi, tr->y, tr->dy))
            continue; /* no trace point where the model cannot be evaluated */
        const record_sample smp = {.cycle = row,
                                   .phi = phi,
                                   .tentative = s->cfg->run->until_periodic &&
                                                s->cfg->run->trace_cycles.n == 0,
                                   .m = &s->m,
                                   .y = tr->y,
                                   .ws = &tr->ws};
        if ((st = sim_emit_sample(s, &smp, err)))
            return st;
    }
    return TD_OK;
}

void trace_free(sim_trace *tr)
{
    free(tr->y);
    free(tr->dy);
    memset(tr, 0, sizeof *tr);
}
