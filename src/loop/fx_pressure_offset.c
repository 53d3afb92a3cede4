/* pressure_offset: a pegging error of the measured traces — the absolute level the pegging gives
 * the piezoelectric pressure is off.
 *
 * A piezoelectric transducer measures changes; the pegging (ptrace.h, step 2: intake BDC, or a
 * polytropic compression) gives each cycle its absolute level.  When the reference is off (the
 * intake pressure measured elsewhere than at the valve, a polytropic index that is not the
 * cylinder's), every sample of the pegged trace is off by the same dp: this effect adds dp after
 * the pegging, where a transducer offset before it (measurement.NAME.pressure_offset_bar) would
 * be removed by any pegging (Randolph, SAE 900351, 1990; Brunt & Pond, SAE 970536, 1997).  The
 * residual is a constant: the same in every window, largest relative to the pressure in the gas
 * exchange; the net IMEP does not see it, the polytropic indices do.  It acts on how a measured
 * trace is read, not on the model.
 * Invariant: with dp = 0 the processing is unchanged. */
#include "tdsim/effect.h"
#include "tdsim/ptrace.h"
#include "tdsim/units.h"

#include <stddef.h>

typedef struct pressure_offset_params {
    double dp; /* Pa */
} pressure_offset_params;

static const param_desc po_desc[] = {
    {.key = "offset_bar", .type = PARAM_REAL, .unit = "bar", .scale = TD_BAR, .def = 0.1,
     .min = -5, .max = 5, .offset = offsetof(pressure_offset_params, dp),
     .doc = "added to every trace after its pegging (the pegging's error)"},
};

static const param_section po_section = {
    .name = "pressure_offset",
    .doc = "a pegging error of the traces (effects.pressure_offset = on)",
    .params = po_desc, .n = sizeof po_desc / sizeof po_desc[0],
};

static void po_trace(const void *par, const char *measurement, ptrace_params *pp)
{
    (void)measurement;
    const pressure_offset_params *p = par;
    pp->peg_error += p->dp;
}

static const effect_fit po_fit[] = {
    {.key = "offset_bar", .off = 0, .lower = -1, .upper = 1},
};

static const effect_sig po_sig[] = {
    {"p_bar", "gas_exchange", EFFECT_MOVES, "a constant: the largest share of the pressure here"},
    {"p_bar", "compression", EFFECT_MOVES, "the same constant"},
    {"n_compression", "points", EFFECT_MOVES, "the polytropic indices (trace features)"},
    {"imep_net_bar", "points", EFFECT_MOVES, "not at all: a constant does no work over a cycle"},
};

const effect_desc fx_pressure_offset = {
    EFFECT_SWITCH(fx_pressure_offset, "pressure_offset", "a pegging error of the measured traces"),
    .physics = "pegging error of a measured trace (a constant offset of its absolute level after "
               "the pegging)",
    .source = "Randolph, SAE 900351 (1990); Brunt & Pond, SAE 970536 (1997)",
    .kind = EFFECT_MEASUREMENT,
    .section = &po_section,
    .params_size = sizeof(pressure_offset_params),
    .fit = po_fit,
    .nfit = sizeof po_fit / sizeof po_fit[0],
    .sig = po_sig,
    .nsig = sizeof po_sig / sizeof po_sig[0],
    .trace = po_trace,
};
