/* ignition_delay: an explicit ignition-delay correlation (DI) gating the Whitehouse-Way
 * reaction.
 *
 * Whitehouse-Way's reaction rate R2 has its own, implicit delay (the prepared fuel must first
 * accumulate).  This effect adds the delay of a correlation: the fuel prepares from the start of
 * injection, but the reaction is held until the Livengood-Wu integral of the correlation's delay
 * at the chamber's instantaneous state reaches one (Livengood & Wu, 5th Symposium (Int.) on
 * Combustion, 1955):
 *     I(t) = int_SOI^t dt / (f tau(p, T)),     R = R_WW g(I),   g = clamp((I - 1) / 0.05, 0, 1)
 * (the gate opens over 5 % of the delay, so the rate stays continuous).  tau, the delay at a
 * fixed state, from
 *   Hardenberg & Hase (SAE 790493, 1979; Heywood 1988, eq. 10.37), in crank degrees:
 *     tau = (0.36 + 0.22 S_p) exp[E_A (1/(R T) - 1/17190) (21.2 / (p - 12.4))^0.63]
 *     E_A = 618840 / (CN + 25) J/mol,  R = 8.3143 J/(mol K),  p in bar, T in K, S_p the mean
 *     piston speed in m/s; no progress at p <= 12.4 bar;
 *   Wolfer (VDI-Forschungsheft 392, 1938; Heywood 1988, Table 10.3), in ms:
 *     tau = 0.44 p^-1.19 exp(4650 / T),  p in atm.
 * f (delay_factor) scales the correlation's delay; f = 0 opens the gate at the start of
 * injection (the effect does nothing).  The gate only binds when the correlation's delay is the
 * longer one: with the shipped Whitehouse-Way constants the DI case's own delay (SOI to 1 %
 * burned) is 1.4 ms, Hardenberg & Hase's at its state 0.4 ms, so f > 3.5 (a low cetane number, a
 * cold charge) or a faster-preparing calibration (k1, k2) lets the correlation set the start of
 * combustion.  DI only: in the IDI engine the fuel ignites in the prechamber's swirl, which these
 * correlations were not fitted to.
 * States of each cylinder: I, the integral (dynamic), reset at each injection decision.
 * Invariant: before I = 1 no fuel of the cycle burns. */
#include "tdsim/effect.h"
#include "tdsim/units.h"

#include <math.h>
#include <stddef.h>

#define GATE_WIDTH 0.05    /* share of the delay over which the gate opens */
#define HH_R 8.3143        /* J/(mol K), as Hardenberg & Hase wrote it */
#define HH_RT_REF 17190.0  /* J/mol: their reference R T (T = 2068 K) */
#define HH_P_MIN_BAR 12.4
#define ATM 101325.0

typedef enum { ID_HARDENBERG_HASE = 0, ID_WOLFER = 1 } id_correlation;

typedef struct ignition_delay_params {
    int correlation;  /* id_correlation */
    double cetane;    /* 1 */
    double factor;    /* 1 */
} ignition_delay_params;

static const param_desc id_desc[] = {
    {.key = "correlation", .type = PARAM_ENUM, .unit = "-", .def = ID_HARDENBERG_HASE,
     .choices = "hardenberg_hase|wolfer", .offset = offsetof(ignition_delay_params, correlation),
     .doc = "the delay correlation: Hardenberg & Hase 1979 or Wolfer 1938"},
    {.key = "cetane_number", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 45, .min = 15,
     .max = 100, .offset = offsetof(ignition_delay_params, cetane),
     .doc = "the fuel's cetane number (Hardenberg & Hase's activation energy)"},
    {.key = "delay_factor", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 1, .min = 0,
     .max = 20, .offset = offsetof(ignition_delay_params, factor),
     .doc = "multiplies the correlation's delay (0: the gate opens at the start of injection)"},
};

static const param_section id_section = {
    .name = "ignition_delay", .doc = "an explicit DI ignition delay (effects.ignition_delay = on)",
    .params = id_desc, .n = sizeof id_desc / sizeof id_desc[0],
};

enum { ID_I = 0, ID_N };

static const effect_state id_states[ID_N] = {
    {.name = "I", .kind = EFFECT_STATE_DYNAMIC, .scale = 1, .nonneg = 1},
};

static td_status id_setup(effect_run *r, const effect_env *env, td_error *err)
{
    (void)r;
    if (env->cyl[0].idi)
        return td_fail(err, TD_ERR_INPUT, "a DI correlation: needs cylinder.chamber = di");
    return TD_OK;
}

/* The correlation's delay at (p Pa, T K), s; INFINITY where it predicts no progress. */
static double delay_s(const ignition_delay_params *p, double pr, double T, double cm,
                      double omega)
{
    if (p->correlation == ID_WOLFER)
        return 0.44e-3 * pow(pr / ATM, -1.19) * exp(4650 / T);
    const double p_bar = pr / TD_BAR;
    if (!(p_bar > HH_P_MIN_BAR))
        return INFINITY;
    const double EA = 618840 / (p->cetane + 25);
    const double deg = (0.36 + 0.22 * cm) * exp(EA * (1 / (HH_R * T) - 1 / HH_RT_REF) *
                                                 pow(21.2 / (p_bar - HH_P_MIN_BAR), 0.63));
    return deg * TD_DEG / fabs(omega);
}

static void id_initial(const effect_run *r, effect_event *e)
{
    (void)r;
    e->s[ID_I] = e->y[CYL_MI_MC] > 0 ? 1 + GATE_WIDTH : 0; /* a first guess past the start */
}

static void id_cycle_start(const effect_run *r, effect_event *e)
{
    (void)r;
    e->s[ID_I] = 0;
}

static double id_gate(const effect_run *r, effect_cyl *e)
{
    const ignition_delay_params *p = r->par;
    if (!(p->factor > 0))
        return 1;
    const double I = e->s[ID_I];
    const inj_event *inj = e->in->inj;
    if (inj->mass > 0 && e->phi >= inj->phi_start && I < 1 + GATE_WIDTH) {
        const vol_gas *g = &e->v->gm;
        const double tau = delay_s(p, g->p, g->T, cyl_mean_piston_speed(e->c, e->omega),
                                   e->omega);
        /* at the start itself the rate counts half, the mean of its one-sided limits: a step
         * ending at the start (the events split the steps there) and the one beginning there
         * then share it, and the integral starts at the start of injection */
        e->ds[ID_I] = (e->phi > inj->phi_start ? 1 : 0.5) / (p->factor * tau);
    }
    const double gate = (I - 1) / GATE_WIDTH;
    return gate < 0 ? 0 : gate > 1 ? 1 : gate;
}

static const effect_fit id_fit[] = {
    {.key = "delay_factor", .off = 0, .lower = 0, .upper = 10},
};

static const effect_sig id_sig[] = {
    {"p_bar", "combustion", EFFECT_MOVES,
     "a later, steeper rise: the fuel prepared during the delay burns at once"},
    {"ignition_delay_ms_cylK", "points", EFFECT_RAISES, "by the correlation's delay"},
    {"ca50_deg_cylK", "points", EFFECT_RAISES, "later"},
    {"pmax_bar", "points", EFFECT_MOVES, "higher with a premixed spike, lower if late"},
};

const effect_desc fx_ignition_delay = {
    EFFECT_SWITCH(fx_ignition_delay, "ignition_delay", "an explicit DI ignition delay"),
    .physics = "an explicit DI ignition-delay correlation (Hardenberg-Hase or Wolfer) gating the "
               "Whitehouse-Way reaction",
    .source = "Hardenberg & Hase, SAE 790493 (1979); Wolfer 1938; Livengood & Wu 1955; Heywood "
              "1988, sec. 10.6",
    .kind = EFFECT_MODEL,
    .section = &id_section,
    .params_size = sizeof(ignition_delay_params),
    .fit = id_fit,
    .nfit = sizeof id_fit / sizeof id_fit[0],
    .sig = id_sig,
    .nsig = sizeof id_sig / sizeof id_sig[0],
    .cyl_states = id_states,
    .ncyl_states = ID_N,
    .setup = id_setup,
    .initial = id_initial,
    .cycle_start = id_cycle_start,
    .gate = id_gate,
};
