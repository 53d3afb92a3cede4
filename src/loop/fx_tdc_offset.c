/* tdc_offset: a crank-angle phasing error of the measured traces — the encoder's TDC mark is not
 * at the firing TDC.
 *
 * The indicating system's angle scale is off by dtheta: every trace measurement's TDC shift
 * (given, found by auto on a motored trace, or taken with tdc_from, which then carries it
 * already) is moved by dtheta before the pegging and the features (ptrace.h, step 1).  A phasing
 * error of 1 deg changes the net IMEP by several percent and moves the pressure peak and the
 * loss angle by about as much (Brunt & Emtage, SAE 960609, 1996; Heywood 1988, sec. 9.2): the
 * residual is antisymmetric about TDC.  It acts on how a measured trace is read, not on the
 * model.
 * Invariant: with dtheta = 0 the processing is unchanged. */
#include "tdsim/effect.h"
#include "tdsim/ptrace.h"
#include "tdsim/units.h"

#include <stddef.h>

typedef struct tdc_offset_params {
    double shift; /* rad */
} tdc_offset_params;

static const param_desc to_desc[] = {
    {.key = "shift_deg", .type = PARAM_REAL, .unit = "deg", .scale = TD_DEG, .def = 0.5,
     .min = -30, .max = 30, .offset = offsetof(tdc_offset_params, shift),
     .doc = "added to every trace's TDC shift (positive: the measured angles move later)"},
};

static const param_section to_section = {
    .name = "tdc_offset", .doc = "a TDC phasing error of the traces (effects.tdc_offset = on)",
    .params = to_desc, .n = sizeof to_desc / sizeof to_desc[0],
};

static void to_trace(const void *par, const char *measurement, ptrace_params *pp)
{
    (void)measurement;
    const tdc_offset_params *p = par;
    pp->tdc_extra += p->shift;
}

static const effect_fit to_fit[] = {
    {.key = "shift_deg", .off = 0, .lower = -3, .upper = 3},
};

static const effect_sig to_sig[] = {
    {"p_bar", "compression", EFFECT_MOVES, "opposite to the expansion: antisymmetric about TDC"},
    {"p_bar", "expansion", EFFECT_MOVES, "most where the pressure changes fastest"},
    {"imep_net_bar", "points", EFFECT_MOVES, "several percent per degree (a trace feature)"},
    {"pmax_angle_deg", "points", EFFECT_MOVES, "by the shift (a trace feature)"},
    {"loss_angle_deg", "points", EFFECT_MOVES, "of a motored trace, by the shift"},
};

const effect_desc fx_tdc_offset = {
    EFFECT_SWITCH(fx_tdc_offset, "tdc_offset", "a TDC phasing error of the measured traces"),
    .physics = "crank-angle phasing error of a measured trace (the encoder's TDC mark is off)",
    .source = "Brunt & Emtage, SAE 960609 (1996); Heywood 1988, sec. 9.2",
    .kind = EFFECT_MEASUREMENT,
    .section = &to_section,
    .params_size = sizeof(tdc_offset_params),
    .fit = to_fit,
    .nfit = sizeof to_fit / sizeof to_fit[0],
    .sig = to_sig,
    .nsig = sizeof to_sig / sizeof to_sig[0],
    .trace = to_trace,
};
