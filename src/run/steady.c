/* sim_ steady state: the periodic operating point of a run as the fixed point of the one-cycle
 * map (solve_'s steady_solve: KINSOL Anderson acceleration or plain relaxation).
 *
 * The cycle map G takes the state at phi = 0 (the non-quadrature states and the discrete
 * per-cycle data, "x") to the state 720 deg later.  With the governor's setting to be matched to
 * a target speed, the speed and rack are held during the map and the rack is corrected after
 * each cycle by the mean torque imbalance divided by an estimate of the torque per rack travel (a
 * virtual integral controller whose fixed point has zero imbalance: its gain, from the pump's
 * delivery per rack travel and a guessed indicated efficiency, only sets how fast it converges);
 * after convergence the governor setting a5 is chosen so that the state is the governor's
 * equilibrium (gov_setting_for, R13), and the free periodic state is found once more.
 *
 * The unknowns x are the whole state at the cycle boundary: every physical state (the
 * quadratures and time excluded) and the discrete per-cycle data — each cylinder's pending
 * injection (mass, start relative to the boundary, duration, pressure drop, K1, SMD) and wall
 * temperature, and the last cycle's bmep — so that G is a function of x alone and its fixed
 * point is the periodic state.  (Treating the in-cylinder states as "fast" and carrying them
 * between evaluations instead creates false fixed points: the carried blowdown energy of one
 * cycle can balance a real turbocharger imbalance.)  The carry only keeps bookkeeping that x
 * does not describe.
 * Invariant: G is one fixed function of x during an accelerated round; the carry changes only
 * when the solver accepts a point (steady_accept). */
#include "sim_impl.h"

#include "tdsim/gov.h"
#include "tdsim/pump.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { XD_MASS = 0, XD_START, XD_DUR, XD_DP, XD_K1, XD_SMD, XD_TW, XD_PER_CYL };

/* The convergence test weighs the in-cylinder states (and the pending injection) this many
 * times less than the slow states: they settle within a cycle once the slow states have, and
 * the integration leaves a noise of 1e-5 .. 1e-4 in them (the steps are split at injection
 * angles that move with the speed) which the combustion amplifies from cycle to cycle; a
 * governed engine carries that noise into its rack (~5e-4 mm) and fuelling (~0.01 mg) as well,
 * which is why steady.tol defaults to 1e-4. */
#define FAST_WEIGHT 100.0

static int in_x(const engine_model *m, int i)
{
    return !engine_is_quadrature(m, i);
}

static int x_index_of(const sim *s, int iy)
{
    for (int j = 0; j < s->st.nxy; j++)
        if (s->st.xi[j] == iy)
            return j;
    return -1;
}

td_status steady_setup(sim *s, td_error *err)
{
    const engine_model *m = &s->m;
    sim_search *st = &s->st;
    int n = 0;
    st->xi = malloc((size_t)m->ny * sizeof *st->xi);
    st->ycarry = malloc((size_t)m->ny * sizeof *st->ycarry);
    st->ypend = malloc((size_t)m->ny * sizeof *st->ypend);
    if (!st->xi || !st->ycarry || !st->ypend)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    for (int i = 0; i < m->ny; i++)
        if (in_x(m, i))
            st->xi[n++] = i;
    st->nxy = n;
    /* the last cycle's bmep, and with Chen-Flynn friction its peak pressure (R9c, fric.h) */
    st->nx = n + m->n_cyl * XD_PER_CYL + 1 + (s->track_pmax ? 1 : 0);
    st->x = malloc((size_t)st->nx * sizeof *st->x);
    st->xscale = malloc((size_t)st->nx * sizeof *st->xscale);
    if (!st->x || !st->xscale)
        return td_fail(err, TD_ERR_NOMEM, "out of memory");
    for (int j = 0; j < n; j++) {
        st->xscale[j] = engine_state_scale(m, st->xi[j]);
        if (engine_state_cylinder(m, st->xi[j]) >= 0) /* a cylinder's, or an effect's of one */
            st->xscale[j] *= FAST_WEIGHT;
    }
    for (int k = 0; k < m->n_cyl; k++) { /* the pending injection follows rack and speed */
        double *sc = st->xscale + n + k * XD_PER_CYL;
        sc[XD_MASS] = FAST_WEIGHT * 1e-4;  /* kg */
        sc[XD_START] = FAST_WEIGHT * 1;    /* rad */
        sc[XD_DUR] = FAST_WEIGHT * 1;      /* rad */
        sc[XD_DP] = FAST_WEIGHT * 3e7;     /* Pa */
        sc[XD_K1] = FAST_WEIGHT * m->comb.k1;
        sc[XD_SMD] = FAST_WEIGHT * 4e-5;   /* m */
        sc[XD_TW] = 500;                   /* K */
    }
    st->xscale[n + m->n_cyl * XD_PER_CYL] = 1e6; /* bmep, Pa */
    if (s->track_pmax)
        st->xscale[st->nx - 1] = FAST_WEIGHT * 1e7; /* the peak pressure settles with the cylinders */
    const int ish = airpath_index_shaft(m->ap), iac = airpath_index_aftercooler(m->ap);
    st->j_shaft = ish >= 0 ? x_index_of(s, m->iy_ap + ish) : -1;
    st->j_ac = iac >= 0 && s->P->ac.lag ? x_index_of(s, m->iy_ap + iac) : -1;
    st->shaft_scale0 = st->j_shaft >= 0 ? st->xscale[st->j_shaft] : 0;
    const td_params *P = s->P;
    st->match = m->governed && P->gov.match_speed;
    /* mean torque per rack travel ~ eta_i LHV (dm_fuel/dz) n_cyl / (4 pi) */
    const double dTdz = s->cfg->steady->eta_guess * m->db->fuel.lhv *
                        pump_mass_per_rack(&P->pump, m->db->fuel.density) * m->n_cyl / TD_4PI;
    st->rack_gain = dTdz > 0 ? 1 / dTdz : 0;
    st->cycle_time = TD_4PI / P->op.speed;
    return TD_OK;
}

void steady_free(sim_search *st)
{
    free(st->xi);
    free(st->ycarry);
    free(st->ypend);
    free(st->x);
    free(st->xscale);
    memset(st, 0, sizeof *st);
}

void steady_pack(sim *s, const double *y, const engine_disc *d, double phi, double *x)
{
    const engine_model *m = &s->m;
    sim_search *st = &s->st;
    const int n = st->nxy;
    for (int j = 0; j < n; j++)
        x[j] = y[st->xi[j]];
    for (int k = 0; k < m->n_cyl; k++) {
        double *xd = x + n + k * XD_PER_CYL;
        const inj_event *e = &d->inj[k];
        xd[XD_MASS] = e->mass;
        xd[XD_START] = e->phi_start - phi;
        xd[XD_DUR] = e->dur;
        xd[XD_DP] = e->dp;
        xd[XD_K1] = e->k1;
        xd[XD_SMD] = e->smd;
        xd[XD_TW] = d->Tw[k];
    }
    x[n + m->n_cyl * XD_PER_CYL] = d->bmep;
    if (s->track_pmax)
        x[st->nx - 1] = d->pmax;
    memcpy(st->ypend, y, (size_t)m->ny * sizeof *y);
    st->dpend = *d;
    st->phi_pend = phi;
    st->t_pend = y[m->iy_t];
}

void steady_accept(void *user)
{
    sim *s = user;
    sim_search *st = &s->st;
    memcpy(st->ycarry, st->ypend, (size_t)s->m.ny * sizeof *st->ycarry);
    st->dcarry = st->dpend;
    st->phi_carry = st->phi_pend;
    st->t_carry = st->t_pend;
}

void steady_unpack(sim *s, const double *x, double phi, double t)
{
    const engine_model *m = &s->m;
    const sim_search *st = &s->st;
    engine_disc *d = &s->d;
    const int n = st->nxy;
    for (int i = 0; i < m->ny; i++)
        s->y[i] = engine_is_quadrature(m, i) ? 0 : st->ycarry[i];
    for (int j = 0; j < n; j++)
        s->y[st->xi[j]] = x[j];
    s->y[m->iy_t] = t;
    const double a5 = d->a5;
    const int hs = d->hold_speed, hr = d->hold_rack, hsh = d->hold_shaft, wt = d->wall_at_target;
    const int hac = d->hold_aftercooler;
    *d = st->dcarry;
    d->a5 = a5;
    d->hold_speed = hs;
    d->hold_rack = hr;
    d->hold_shaft = hsh;
    d->hold_aftercooler = hac;
    d->wall_at_target = wt;
    for (int k = 0; k < m->n_cyl; k++) {
        const double *xd = x + n + k * XD_PER_CYL;
        inj_event *e = &d->inj[k];
        e->mass = xd[XD_MASS] > 0 ? xd[XD_MASS] : 0;
        e->phi_start = phi + xd[XD_START];
        e->dur = xd[XD_DUR] > 0 ? xd[XD_DUR] : 0;
        e->dp = xd[XD_DP];
        e->k1 = xd[XD_K1];
        e->smd = xd[XD_SMD];
        d->Tw[k] = xd[XD_TW];
        d->t_wall[k] = t - (st->t_carry - st->dcarry.t_wall[k]);
        d->next_sample[k] = engine_next_periodic(m->tdc[k] + m->sample_local[k], phi);
        /* a start of injection still ahead sets K1 from the density then; one already past
         * keeps K1 from x */
        e->k1_ready = e->phi_start < phi;
        d->next_soi[k] = e->k1_ready ? INFINITY : e->phi_start;
        /* a table law's injection under way at the boundary */
        e->active = inj_law_steps(&m->inj_law) && e->k1_ready && phi < e->phi_start + e->dur;
    }
    d->bmep = x[n + m->n_cyl * XD_PER_CYL];
    d->eps = 0;
    engine_sanitize(m, s->y);
    s->phi = phi;
    if (s->track_pmax) {
        d->pmax = x[st->nx - 1];
        obs_pmax_reset(s, s->y);
    }
}

/* A start taken from another operating point keeps its slow states as the guess, but what the
 * case holds is the case's own: the speed (fixed speed, or the target of a governor match) and,
 * on a dynamometer, the rack. */
void steady_hold_operating_point(sim *s)
{
    const engine_model *m = &s->m;
    sim_search *st = &s->st;
    const int jw = x_index_of(s, m->iy_w), jz = x_index_of(s, m->iy_z);
    const int jdz = x_index_of(s, m->iy_dz);
    if (!m->free_speed || st->match)
        st->x[jw] = s->P->op.speed;
    if (!m->governed) {
        st->x[jz] = s->P->op.rack;
        st->x[jdz] = 0;
    }
}

/* One engine cycle from the state x at phi = 0: the steady-state cycle map. */
static td_status cycle_map(const double *x, double *gx, void *user, td_error *err)
{
    sim *s = user;
    const engine_model *m = &s->m;
    sim_search *st = &s->st;
    steady_unpack(s, x, 0, SIM_STEADY_T0);
    td_status status = solve_reset(s->s, 0, s->y, err);
    if (status)
        return status;
    s->observe = 0;
    s->stalled = 0;
    const double w0 = engine_omega(m, s->y);
    if ((status = sim_integrate(s, TD_4PI, err)))
        return status;
    if (s->stalled)
        return td_fail(err, TD_ERR_SOLVER,
                       "the engine stalled while searching for the steady state: the load is more "
                       "than it can carry at this speed");
    const double *q = s->y + m->iy_q;
    const double dt = s->y[m->iy_t] - SIM_STEADY_T0;
    obs_cycle_feedback(s, dt, engine_omega(m, s->y) - w0, q[EQ_WBRAKE]);
    st->cycle_time = dt;
    if (s->opt && s->opt->progress)
        s->opt->progress(s->opt->progress_ctx, -(++st->evals_seen), 0);

    steady_pack(s, s->y, &s->d, TD_4PI, gx);
    if (s->d.hold_rack) {
        const int jz = x_index_of(s, m->iy_z);
        const double imbalance = (q[EQ_TBRAKE] - q[EQ_TL]) / TD_4PI; /* N m */
        gx[jz] = x[jz] - st->rack_gain * imbalance; /* too much torque: less fuel */
    }
    if (s->d.hold_aftercooler && st->j_ac >= 0 && dt > 0) /* (R9a) at rest: its R9b mean */
        gx[st->j_ac] = q[EQ_TACST] / dt;
    if (s->d.hold_shaft && st->j_shaft >= 0 && q[EQ_WCOMP] > 0) {
        /* the shaft's net work over the cycle, relative to the compressor's: a surplus speeds
         * it up (a virtual controller whose fixed point is the shaft's power balance) */
        const double r = q[EQ_ESHAFT] / q[EQ_WCOMP];
        gx[st->j_shaft] = x[st->j_shaft] * (1 + s->cfg->steady->shaft_gain * r);
    }
    return TD_OK;
}

/* Free, the engine's speed ripples about its mean with the net torque:
 * omega(phi) = omega(0) + W(phi)/(G omega_m), W the net work since the cycle start (balanced:
 * W(4 pi) = 0).  So that the free cycle has the target mean speed, start it at
 * omega(0) = omega_m - <W>/(G omega_m), and set the governor with the cycle mean of
 * omega^2 = omega_m^2 + var(W)/(G omega_m)^2 (the held cycle just run gives W). */
static void match_governor(sim *s)
{
    const td_params *P = s->P;
    const engine_model *m = &s->m;
    sim_search *st = &s->st;
    const int jz = x_index_of(s, m->iy_z), jw = x_index_of(s, m->iy_w);
    const double *q = st->ypend + m->iy_q;
    const double wm = st->x[jw], G = P->crank.inertia;
    const double Wm = q[EQ_WNET1] / TD_4PI, W2 = q[EQ_WNET2] / TD_4PI;
    const double dw0 = -Wm / (G * wm);
    const double var = (W2 - Wm * Wm) / (G * wm * G * wm);
    const double w2 = wm * wm + (var > 0 ? var : 0);
    st->x[jw] = wm + dw0;
    s->d.a5 = gov_setting_for(&P->gov, st->x[jz], sqrt(w2));
    s->d.hold_speed = s->d.hold_rack = 0;
    if (st->x[jz] >= P->gov.z_max)
        sim_log(s, 1, "warning: the initial state needs the rack at its full-load stop");
    sim_log(s, 0, "governor setting a5 = %.6g mm/rad^2 for %.1f rpm at rack %.3f mm "
                  "(speed ripple %.3f rpm rms)",
            s->d.a5 / TD_MM, wm / TD_RPM, st->x[jz] / TD_MM, sqrt(var > 0 ? var : 0) / TD_RPM);
}

/* The turbocharger's speed ripples about its mean with the shaft's net work E(phi) since the
 * cycle start: omega_tc(phi) = omega_tc(0) + E(phi) / (G_TC omega_m).  So that the free shaft has
 * the held speed as its cycle mean, start it at omega_tc(0) = omega_m - <E> / (G_TC omega_m)
 * (the held cycle just run gives E). */
static void release_shaft(sim *s)
{
    sim_search *st = &s->st;
    s->d.hold_shaft = 0;
    if (st->j_shaft < 0)
        return;
    const double *q = st->ypend + s->m.iy_q;
    const double wm = st->x[st->j_shaft];
    st->x[st->j_shaft] = wm - q[EQ_ESHAFT1] / TD_4PI / (s->P->turbo.inertia * wm);
}

/* The weight of the turbocharger's unknown in the convergence test, so that the test reads as
 * the shaft's mean power imbalance relative to the compressor's power, below
 * steady.shaft_power_tol: held, the unknown changes by gain omega r per cycle (r that
 * imbalance); free, by E / (G_TC omega) = r E_c / (G_TC omega) (E_c the compressor's work over
 * a cycle, from the last cycle run).  A free turbocharger is the slowest state of the engine
 * (tau = G_TC omega^2 / W_c, tens of cycles), so a small per-cycle change alone would leave it
 * far from its balance; weighed by power, the error no longer grows with the inertia. */
static void weigh_shaft(sim *s)
{
    sim_search *st = &s->st;
    if (st->j_shaft < 0)
        return;
    const steady_params *sp = s->cfg->steady;
    const double w = fabs(st->x[st->j_shaft]);
    const double E_c = st->ypend[s->m.iy_q + EQ_WCOMP];
    double sc;
    if (s->d.hold_shaft)
        sc = sp->shaft_gain * w * sp->shaft_tol / sp->tol;
    else
        sc = E_c > 0 && w > 0 ? sp->shaft_tol / sp->tol * E_c / (s->P->turbo.inertia * w)
                              : st->shaft_scale0;
    st->xscale[st->j_shaft] = sc > 0 ? sc : st->shaft_scale0;
}

/* One search with the holds as they are set; the evaluations and residual are added to sm. */
static td_status search(sim *s, const steady_params *sp, record_summary *sm, const char *what,
                        td_error *err)
{
    sim_search *st = &s->st;
    weigh_shaft(s);
    steady_result r;
    td_status status = steady_solve(st->nx, cycle_map, steady_accept, s, st->x, st->xscale, sp,
                                    &r, err);
    sm->steady_evals += r.evals;
    sm->steady_residual = r.residual;
    if (status) {
        td_error_prefix(err, "steady state (%s): ", what);
        return status;
    }
    sim_log(s, 0, "steady state (%s): %d cycle evaluations (%s), residual %.2g", what, r.evals,
            sp->method == STEADY_PLAIN ? "plain relaxation" : "Anderson-accelerated", r.residual);
    return TD_OK;
}

td_status steady_find(sim *s, record_summary *sm, td_error *err)
{
    const steady_params *sp = s->cfg->steady;
    sim_search *st = &s->st;
    sm->steady_evals = 0;
    if (sp->method == STEADY_NONE)
        return TD_OK;
    /* 1: the turbocharger held and driven to its power balance, the wall at its target, and the
     * speed and rack held when the governor is to be matched to the case's speed */
    s->d.hold_speed = st->match;
    s->d.hold_rack = st->match;
    s->d.hold_shaft = st->j_shaft >= 0;
    s->d.hold_aftercooler = st->j_ac >= 0;
    s->d.wall_at_target = 1;
    steady_params first = *sp;
    if (st->warm) /* a neighbour's state is already in the basin: no plain warm-up cycles */
        first.warmup = 0;
    td_status status =
        search(s, &first, sm, s->d.hold_shaft ? "turbocharger held" : "periodic", err);
    /* 2: everything free from there: the governor set to the state found, the turbocharger
     * started on its ripple; a short search, the slow states are in place already */
    if (!status && (st->match || s->d.hold_shaft || s->d.hold_aftercooler)) {
        if (st->match)
            match_governor(s);
        release_shaft(s);
        s->d.hold_aftercooler = 0;
        steady_params free_sp = *sp;
        free_sp.warmup = 0;
        status = search(s, &free_sp, sm, "free", err);
    }
    s->d.wall_at_target = 0;
    return status;
}
