/* sim_ observer: the per-cycle bookkeeping of a run (see include/tdsim/sim.h for the cycle and
 * window definitions and src/run/sim_impl.h for the state).
 *
 * The observer is called at every integrator step (obs_sample: extremes, peak pressure,
 * combustion phasing) and at its own events (obs_events: engine cycle boundaries, each
 * cylinder's window boundaries, IVC and EVO), where it differences the running integrals
 * (quadratures) of the state to get each cycle's and each window's totals.  Peaks and crossings
 * between steps are refined by interpolation (a parabola through the last three pressure samples;
 * linear in the burned fraction).
 * Invariant: the observer reads the integrated state and never changes it. */
#include "sim_impl.h"

#include "tdsim/load.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define T_EXH_TOL_K 1e-6  /* exhaust temperature from the mean enthalpy: far below the report's 6 digits */
#define T_EXH_MAX_ITER 40 /* Newton on h(T): converges in < 6 iterations from 800 K for 300-2500 K */
#define T_EXH_GUESS_K 800.0

static double total_vd(const engine_model *m)
{
    return m->n_cyl * m->cyl[0].g.v_disp;
}

static obs_pending *pend_row(sim *s, int n)
{
    if (n < 0)
        return NULL;
    obs_pending *p = &s->o.pend[n % SIM_PENDING];
    if (!p->used || p->idx != n) {
        memset(p, 0, sizeof *p);
        p->used = 1;
        p->idx = n;
        p->row.cycle = n + 1;
        p->row.n_cyl = s->m.n_cyl;
    }
    return p;
}

static td_status grow(void **buf, int *cap, int need, size_t elem, td_error *err)
{
    if (need <= *cap)
        return TD_OK;
    int nc = *cap ? *cap * 2 : 64;
    while (nc < need)
        nc *= 2;
    void *p = realloc(*buf, (size_t)nc * elem);
    if (!p)
        return td_fail(err, TD_ERR_NOMEM, "out of memory for %d cycles", need);
    *buf = p;
    *cap = nc;
    return TD_OK;
}

static td_status row_complete(sim *s, obs_pending *p, td_error *err)
{
    sim_obs *o = &s->o;
    record_cycle *r = &p->row;
    record_cycle_finish(r);
    td_status st = sim_emit_cycle(s, r, err);
    if (st)
        return st;
    if (s->opt && s->opt->keep_rows) {
        if ((st = grow((void **)&o->rows, &o->caprows, o->nrows + 1, sizeof *o->rows, err)))
            return st;
        o->rows[o->nrows++] = *r;
    }
    int cap = o->capsp;
    st = grow((void **)&o->sp_speed, &cap, o->nsp + 1, sizeof(double), err);
    if (!st) {
        cap = o->capsp;
        st = grow((void **)&o->sp_t, &cap, o->nsp + 1, sizeof(double), err);
    }
    if (!st) {
        cap = o->capsp;
        st = grow((void **)&o->sp_rackmax, &cap, o->nsp + 1, sizeof(double), err);
        o->capsp = cap;
    }
    if (st)
        return st;
    o->sp_speed[o->nsp] = r->speed;
    o->sp_t[o->nsp] = r->t + r->dt;
    o->sp_rackmax[o->nsp] = r->rack_max;
    o->nsp++;
    o->nrows_done++;
    o->last_row = *r;
    if (s->opt && s->opt->progress)
        s->opt->progress(s->opt->progress_ctx, o->nrows_done, o->nrows_target);
    p->used = 2; /* done */
    return TD_OK;
}

static td_status maybe_complete(sim *s, obs_pending *p, td_error *err)
{
    if (!p || p->used != 1 || !p->eng_done)
        return TD_OK;
    for (int k = 0; k < s->m.n_cyl; k++)
        if (!p->cyl_done[k])
            return TD_OK;
    return row_complete(s, p, err);
}

/* Gas mass and sensible internal energy of cylinder k's chambers. */
static void cyl_mass_energy(const sim *s, int k, const double *y, double *mass, double *U)
{
    const engine_model *m = &s->m;
    const double *yc = y + m->iy_cyl[k];
    *mass = 0;
    *U = 0;
    for (int c = 0; c < (m->idi ? 2 : 1); c++) {
        const double mm = yc[c ? CYL_M_PC : CYL_M_MC];
        const double F = mm > 0 ? yc[c ? CYL_MB_PC : CYL_MB_MC] / mm : 0;
        *mass += mm;
        *U += mm * thermo_u_s(m->db, F, yc[c ? CYL_T_PC : CYL_T_MC]);
    }
}

static void win_start(sim *s, int k)
{
    obs_window *w = &s->o.win[k];
    w->start_phi = s->phi;
    cyl_mass_energy(s, k, s->y, &w->m0, &w->U0);
    memcpy(w->q0, s->y + s->m.iy_cyl[k], sizeof w->q0);
    w->pmax = -1;
    w->pmax_phi = 0;
    w->nsamp = 0;
    w->air_ivc = NAN;
    w->valid = 1;
    w->burn_base = NAN;
    for (int i = 0; i < 4; i++)
        w->ca[i] = NAN;
    w->prev_frac = 0;
    w->burned_evo = NAN;
}

static const double burn_fracs[4] = {0.01, 0.10, 0.50, 0.90};

/* Burned fraction of cylinder k's injection in its window, or NaN before the decision. */
static double win_burn_frac(const sim *s, int k, const double *y)
{
    const obs_window *w = &s->o.win[k];
    const double mass = s->d.inj[k].mass;
    if (isnan(w->burn_base) || !(mass > 0))
        return NAN;
    return (y[s->m.iy_cyl[k] + CYL_Q_BURN] - w->burn_base) / mass;
}

/* Energy-mean temperature of the gas that left through the exhaust valve. */
static double exhaust_temperature(const sim *s, const record_cyl *c)
{
    const thermo_db *db = s->m.db;
    if (!(c->m_out > 0))
        return NAN;
    double F = (1 + db->afr_stoich) * c->burned / c->m_out;
    F = F > 1 ? 1 : F < 0 ? 0 : F;
    double T;
    td_error e;
    if (thermo_T_from_h(db, F, c->H_out / c->m_out, T_EXH_GUESS_K, T_EXH_TOL_K, T_EXH_MAX_ITER,
                        &T, &e))
        return NAN;
    return T;
}

static void win_finish(sim *s, int k, record_cyl *c, double tdc)
{
    const engine_model *m = &s->m;
    const obs_window *w = &s->o.win[k];
    const double *yc = s->y + m->iy_cyl[k];
    double dq[CYL_NSTATE];
    for (int i = CYL_NDYN; i < CYL_NSTATE; i++)
        dq[i] = yc[i] - w->q0[i];
    memset(c, 0, sizeof *c);
    c->fuel = dq[CYL_Q_FINJ];
    c->burned = dq[CYL_Q_BURN];
    c->W_ind = dq[CYL_Q_WIND];
    c->W_fric = dq[CYL_Q_WFRIC];
    c->Q_wall = dq[CYL_Q_QMC] + dq[CYL_Q_QPC];
    c->Q_fuel = dq[CYL_Q_FUEL];
    c->m_in = dq[CYL_Q_MIV];
    c->H_in = dq[CYL_Q_HIV];
    c->m_out = dq[CYL_Q_MEV];
    c->H_out = dq[CYL_Q_HEV];
    c->fuel_lost = dq[CYL_Q_FLOST];
    c->imep = c->W_ind / m->cyl[k].g.v_disp;
    const double wb = c->W_ind - c->W_fric;
    c->bsfc = wb != 0 ? c->fuel / wb : NAN;
    c->pmax = w->pmax;
    c->pmax_angle = w->pmax_phi - tdc;
    c->trapped_air = w->air_ivc;
    c->Tw = s->d.Tw[k];
    c->soi = s->d.inj[k].phi_start - tdc;
    c->inj_dur = s->d.inj[k].dur;
    c->ca1 = w->ca[0] - tdc;
    c->ca10 = w->ca[1] - tdc;
    c->ca50 = w->ca[2] - tdc;
    c->ca90 = w->ca[3] - tdc;
    c->ign_delay = (w->ca[0] - s->d.inj[k].phi_start) / engine_omega(m, s->y);
    c->burned_evo = w->burned_evo;
    c->m_start = w->m0;
    c->U_start = w->U0;
    cyl_mass_energy(s, k, s->y, &c->m_end, &c->U_end);
    c->T_exh = exhaust_temperature(s, c);
}

static void eng_start(sim *s, int n)
{
    const engine_model *m = &s->m;
    sim_obs *o = &s->o;
    memcpy(o->eq0, s->y + m->iy_q, sizeof o->eq0);
    o->t0 = s->y[m->iy_t];
    o->w0 = engine_omega(m, s->y);
    o->wmin = o->wmax = o->w0;
    o->zmax = s->y[m->iy_z];
    o->ncur = n;
}

/* Engine-cycle means of cycle n (which ends now) into row r. */
static void eng_finish(sim *s, record_cycle *r)
{
    const engine_model *m = &s->m;
    const sim_obs *o = &s->o;
    const double *q = s->y + m->iy_q;
    double dq[EQ_NQ];
    for (int i = 0; i < EQ_NQ; i++)
        dq[i] = q[i] - o->eq0[i];
    const double t1 = s->y[m->iy_t];
    const double w1 = engine_omega(m, s->y);
    r->n_cyl = m->n_cyl;
    r->t = o->t0;
    r->dt = t1 - o->t0;
    r->speed = dq[EQ_OMEGA] / TD_4PI;
    r->speed_min = o->wmin;
    r->speed_max = o->wmax;
    r->accel = r->dt > 0 ? (w1 - o->w0) / r->dt : 0;
    r->rack = dq[EQ_Z] / TD_4PI;
    r->rack_max = o->zmax;
    r->boost = dq[EQ_PIM] / TD_4PI;
    r->T_im = dq[EQ_TIM] / TD_4PI;
    r->p_exh = dq[EQ_PEM] / TD_4PI;
    r->T_em = dq[EQ_TEM] / TD_4PI;
    r->tc_speed = dq[EQ_WTC] / TD_4PI;
    r->load_torque = dq[EQ_TL] / TD_4PI;
    r->fric_torque = dq[EQ_TFRIC] / TD_4PI;
    r->brake_torque = dq[EQ_TBRAKE] / TD_4PI;
    r->load_pct = load_pct(&s->P->load, t1);
    r->W_brake = dq[EQ_WBRAKE];
    r->W_load = dq[EQ_WLOAD];
    r->bmep = r->W_brake / total_vd(m);
    r->W_turb = dq[EQ_WTURB];
    r->W_turb_is = dq[EQ_WTURB_IS];
    r->W_comp = dq[EQ_WCOMP];
    r->m_comp = dq[EQ_MCOMP];
    r->m_turb = dq[EQ_MTURB];
    r->H_turb_in = dq[EQ_HTURB];
    r->H_turb_out = dq[EQ_HTOUT];
    r->Q_exh = dq[EQ_QEXH];
    r->Q_ac = dq[EQ_QAC];
    /* the map regions met since the last cycle end (the right-hand side OR-s them in) */
    r->map_flags_c = s->ws.map_flags_c;
    r->map_flags_t = s->ws.map_flags_t;
    s->ws.map_flags_c = s->ws.map_flags_t = 0;
}

void obs_cycle_feedback(sim *s, double dt, double dw, double W_brake)
{
    s->d.eps = dt > 0 ? dw / dt : 0;       /* (R8) */
    s->d.bmep = W_brake / total_vd(&s->m); /* (R9c) */
    if (s->track_pmax) { /* Chen-Flynn: the mean of the cylinders' peaks of the cycle */
        double sum = 0;
        for (int k = 0; k < s->m.n_cyl; k++)
            sum += s->pmax_run[k];
        s->d.pmax = sum / s->m.n_cyl;
        obs_pmax_reset(s, s->y);
    }
}

void obs_pmax_reset(sim *s, const double *y)
{
    for (int k = 0; k < s->m.n_cyl; k++)
        s->pmax_run[k] = engine_cyl_pressure(&s->m, k, s->phi, y);
}

void obs_pmax_track(sim *s, double phi, const double *y)
{
    for (int k = 0; k < s->m.n_cyl; k++) {
        const double p = engine_cyl_pressure(&s->m, k, phi, y);
        if (p > s->pmax_run[k])
            s->pmax_run[k] = p;
    }
}

void obs_begin(sim *s, int nrows)
{
    sim_obs *o = &s->o;
    o->nrows_target = nrows;
    o->nrows_done = 0;
    memset(o->pend, 0, sizeof o->pend);
    for (int k = 0; k < s->m.n_cyl; k++)
        o->win[k].valid = 0;
    o->periodic_after = -1;
    o->flags_c_all = o->flags_t_all = 0;
    o->first_out_cycle = -1;
    eng_start(s, -1);
}

int obs_done(const sim *s)
{
    return s->o.nrows_done >= s->o.nrows_target;
}

/* Observer events: engine cycle boundaries, cylinder window boundaries, IVC and EVO. */
double obs_next_event(const sim *s, double phi)
{
    const engine_model *m = &s->m;
    double next = engine_next_periodic(0, phi + SIM_EPS_PHI);
    for (int k = 0; k < m->n_cyl; k++) {
        const double ivc = m->cyl[k].iv.open + m->cyl[k].iv.dur; /* local, > 2 pi */
        const double a[3] = {engine_next_periodic(m->tdc[k] + TD_2PI, phi + SIM_EPS_PHI),
                             engine_next_periodic(m->tdc[k] + ivc, phi + SIM_EPS_PHI),
                             engine_next_periodic(m->tdc[k] + m->cyl[k].ev.open, phi + SIM_EPS_PHI)};
        for (int i = 0; i < 3; i++)
            if (a[i] < next)
                next = a[i];
    }
    return next;
}

static int near(double a, double b)
{
    return fabs(a - b) < 1e-7;
}

/* 1 if phi is base + 4 pi j for some integer j. */
static int at_angle(double phi, double base)
{
    const double r = (phi - base) / TD_4PI;
    return near(r * TD_4PI, floor(r + 0.5) * TD_4PI);
}

/* The peak of a window's pressure, refined by a parabola through the last three samples. */
static void track_pmax(obs_window *wn, double phi, double p)
{
    if (wn->nsamp >= 2 && wn->p1 >= wn->p2 && wn->p1 > p && wn->p1 >= wn->pmax) {
        const double x0 = wn->phi2, x1 = wn->phi1, x2 = phi;
        const double y0 = wn->p2, y1 = wn->p1, y2 = p;
        const double d0 = (y1 - y0) / (x1 - x0), d1 = (y2 - y1) / (x2 - x1);
        const double a2 = (d1 - d0) / (x2 - x0);
        double xv = x1, yv = y1;
        if (a2 < 0) {
            const double b = d0 - a2 * (x0 + x1);
            xv = -b / (2 * a2);
            if (xv > x0 && xv < x2)
                yv = y1 + (xv - x1) * (d0 + a2 * (xv - x0));
            else
                xv = x1;
            if (yv < y1)
                yv = y1, xv = x1;
        }
        wn->pmax = yv;
        wn->pmax_phi = xv;
    } else if (p > wn->pmax && p >= wn->p1) {
        wn->pmax = p;
        wn->pmax_phi = phi;
    }
    wn->p2 = wn->p1;
    wn->phi2 = wn->phi1;
    wn->p1 = p;
    wn->phi1 = phi;
    wn->nsamp++;
}

/* Combustion phasing: the angles where 1, 10, 50 and 90 % of the injected fuel have burned. */
static void track_burn(sim *s, int k, double phi, const double *y)
{
    obs_window *wn = &s->o.win[k];
    /* the injection of this window is decided inside it */
    if (isnan(wn->burn_base) && s->d.inj[k].phi_start > wn->start_phi) {
        wn->burn_base = y[s->m.iy_cyl[k] + CYL_Q_BURN];
        wn->prev_frac = 0;
        wn->prev_phi = phi;
    }
    const double f = win_burn_frac(s, k, y);
    if (isnan(f))
        return;
    for (int i = 0; i < 4; i++)
        if (isnan(wn->ca[i]) && f >= burn_fracs[i]) {
            const double df = f - wn->prev_frac;
            wn->ca[i] = df > 0 ? wn->prev_phi + (burn_fracs[i] - wn->prev_frac) / df *
                                                    (phi - wn->prev_phi)
                               : phi;
        }
    wn->prev_frac = f;
    wn->prev_phi = phi;
}

td_status obs_sample(sim *s, double phi, const double *y, td_error *err)
{
    (void)err;
    const engine_model *m = &s->m;
    sim_obs *o = &s->o;
    const double w = engine_omega(m, y);
    if (w < o->wmin)
        o->wmin = w;
    if (w > o->wmax)
        o->wmax = w;
    if (y[m->iy_z] > o->zmax)
        o->zmax = y[m->iy_z];
    for (int k = 0; k < m->n_cyl; k++) {
        if (!o->win[k].valid)
            continue;
        track_pmax(&o->win[k], phi, engine_cyl_pressure(m, k, phi, y));
        track_burn(s, k, phi, y);
    }
    return TD_OK;
}

/* The cylinder windows that end at phi: their totals into the pending rows. */
static td_status window_events(sim *s, double phi, td_error *err)
{
    const engine_model *m = &s->m;
    for (int k = 0; k < m->n_cyl; k++) {
        const double ivc = m->cyl[k].iv.open + m->cyl[k].iv.dur;
        if (at_angle(phi, m->tdc[k] + ivc))
            s->o.win[k].air_ivc = engine_air_mass(m, k, s->y);
        if (at_angle(phi, m->tdc[k] + m->cyl[k].ev.open) && s->o.win[k].valid)
            s->o.win[k].burned_evo = win_burn_frac(s, k, s->y);
    }
    for (int k = 0; k < m->n_cyl; k++) {
        const double rel = (phi - m->tdc[k] - TD_2PI) / TD_4PI;
        const double j = floor(rel + 0.5);
        if (!near(rel * TD_4PI, j * TD_4PI))
            continue;
        const int row_end = (int)j;
        if (s->o.win[k].valid && row_end >= 0) {
            obs_pending *p = pend_row(s, row_end);
            win_finish(s, k, &p->row.cyl[k], m->tdc[k] + TD_4PI * row_end);
            p->cyl_done[k] = 1;
            td_status st = maybe_complete(s, p, err);
            if (st)
                return st;
        }
        win_start(s, k);
    }
    return TD_OK;
}

/* run.until_periodic: has the state repeated over the cycle that ended? */
static void periodic_check(sim *s, int ended)
{
    const engine_model *m = &s->m;
    double r = 0;
    for (int i = 0; i < m->ny; i++) {
        if (engine_is_quadrature(m, i))
            continue;
        const double dv = fabs(s->y[i] - s->yprev[i]) / engine_state_scale(m, i);
        if (dv > r)
            r = dv;
    }
    sim_log(s, 0, "cycle %d: largest relative change %.3g", ended + 1, r);
    if (r < s->cfg->run->periodic_tol) {
        s->o.periodic_after = ended + 1;
        s->o.nrows_target = ended + 1;
    }
}

td_status obs_events(sim *s, double phi, int *changed, td_error *err)
{
    const engine_model *m = &s->m;
    sim_obs *o = &s->o;
    td_status st = window_events(s, phi, err);
    if (st)
        return st;
    const double c = phi / TD_4PI;
    const double n = floor(c + 0.5);
    if (!near(c * TD_4PI, n * TD_4PI))
        return TD_OK;
    /* an engine cycle boundary */
    const int ended = (int)n - 1;
    record_cycle tmp;
    memset(&tmp, 0, sizeof tmp);
    eng_finish(s, &tmp);
    if (tmp.dt > 0) { /* not at the boundary where the run starts: no cycle elapsed yet */
        obs_cycle_feedback(s, tmp.dt, engine_omega(m, s->y) - o->w0, tmp.W_brake);
        *changed = 1;
    }
    if (ended == -1)
        o->speed_lead = tmp.speed;
    if (ended >= 0 && ended < o->nrows_target) {
        obs_pending *p = pend_row(s, ended);
        record_cyl keep[TD_MAX_CYL];
        memcpy(keep, p->row.cyl, sizeof keep);
        tmp.cycle = ended + 1;
        o->flags_c_all |= tmp.map_flags_c;
        o->flags_t_all |= tmp.map_flags_t;
        if ((tmp.map_flags_c || tmp.map_flags_t) && o->first_out_cycle < 0)
            o->first_out_cycle = tmp.cycle;
        p->row = tmp;
        memcpy(p->row.cyl, keep, sizeof keep);
        p->eng_done = 1;
        if ((st = maybe_complete(s, p, err)))
            return st;
    }
    if (s->cfg->run->until_periodic && o->periodic_after < 0 && ended >= 0)
        periodic_check(s, ended);
    memcpy(s->yprev, s->y, (size_t)m->ny * sizeof *s->y);
    eng_start(s, (int)n);
    return TD_OK;
}

/* ---------------------------------------------------------------- summary */

/* Recovery (ISO 8528-5's settling time with the last cycle standing for the final speed): the
 * earliest cycle after which every cycle-mean speed stays within the band around the last one.
 * It is only a recovery if the last cycle does stand for the final speed: the speed must have
 * stayed in the band for more than RECOVERY_MIN_SETTLED cycles, and it must have settled — over
 * the last two spans of RECOVERY_SPAN cycles its change d2 is below a tenth of the band, or it
 * approaches a limit geometrically (d2/d1 = q in [0, RECOVERY_QMAX)) that the extrapolation
 * s_inf = s_last + d2 q/(1 - q) puts within half the band of the last cycle.  A run that is
 * still recovering (a slow turbocharger still spooling up) has d2 ~ d1 and is not recovered. */
#define RECOVERY_MIN_SETTLED 3
#define RECOVERY_SPAN 10
#define RECOVERY_QMAX 0.7

/* 1 if the speed has settled at its end (see above). */
static int speed_settled(const double *sp, int n, double band)
{
    if (n < 2 * RECOVERY_SPAN + 1)
        return 0;
    const double s0 = sp[n - 1 - 2 * RECOVERY_SPAN], s1 = sp[n - 1 - RECOVERY_SPAN], s2 = sp[n - 1];
    const double d1 = s1 - s0, d2 = s2 - s1;
    if (fabs(d2) <= 0.1 * band)
        return 1;
    if (d1 == 0)
        return 0;
    const double q = d2 / d1;
    if (!(q >= 0 && q < RECOVERY_QMAX))
        return 0;
    return fabs(d2 * q / (1 - q)) <= 0.5 * band;
}

void obs_summarise(sim *s, record_summary *sm)
{
    const sim_obs *o = &s->o;
    const td_params *P = s->P;
    sm->cycles = o->nsp;
    sm->speed_initial = o->speed_lead;
    sm->speed_min = INFINITY;
    sm->speed_min_cycle = 0;
    sm->rack_max = -INFINITY;
    sm->rack_stop_cycle = -1;
    sm->recovered = 0;
    sm->recovery_time = NAN;
    for (int i = 0; i < o->nsp; i++) {
        if (o->sp_speed[i] < sm->speed_min) {
            sm->speed_min = o->sp_speed[i];
            sm->speed_min_cycle = i + 1;
        }
        if (o->sp_rackmax[i] > sm->rack_max)
            sm->rack_max = o->sp_rackmax[i];
        if (sm->rack_stop_cycle < 0 && s->m.governed && o->sp_rackmax[i] >= P->gov.z_max - 1e-9)
            sm->rack_stop_cycle = i + 1;
    }
    if (o->nsp == 0) {
        sm->speed_min = sm->speed_final = NAN;
        sm->speed_initial = NAN;
        sm->droop_max_pct = sm->droop_final_pct = NAN;
        sm->boost_final = sm->tc_final = NAN;
        sm->rack_max = NAN;
        return;
    }
    sm->speed_final = o->sp_speed[o->nsp - 1];
    sm->droop_max_pct = 100 * (sm->speed_initial - sm->speed_min) / sm->speed_initial;
    sm->droop_final_pct = 100 * (sm->speed_initial - sm->speed_final) / sm->speed_initial;
    sm->boost_final = o->last_row.boost;
    sm->tc_final = o->last_row.tc_speed;
    const double band = s->cfg->run->recovery_band * sm->speed_final;
    int settle = o->nsp - 1;
    for (int i = o->nsp - 1; i >= 0; i--) {
        if (fabs(o->sp_speed[i] - sm->speed_final) > band)
            break;
        settle = i;
    }
    if (s->stalled)
        return;
    if (settle == 0) { /* the speed never left the band */
        sm->recovered = 1;
        sm->recovery_time = 0;
        return;
    }
    if (settle >= o->nsp - RECOVERY_MIN_SETTLED || !speed_settled(o->sp_speed, o->nsp, band))
        return;
    sm->recovered = 1;
    sm->recovery_time = o->sp_t[settle - 1] - P->load.start;
    if (sm->recovery_time < 0)
        sm->recovery_time = 0;
}

void obs_free(sim_obs *o)
{
    free(o->rows);
    free(o->sp_speed);
    free(o->sp_t);
    free(o->sp_rackmax);
    memset(o, 0, sizeof *o);
}
