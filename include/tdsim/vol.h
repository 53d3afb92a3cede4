/* vol_: single-zone open gas volume (filling and emptying; a cylinder chamber is one with a
 * moving boundary).
 *
 * State: total mass m, temperature T, burned-gas (stoichiometric products) mass m_b; the
 * burned-gas fraction is F = m_b/m (see thermo.h).  With U = m u_s(T, F):
 *     dm/dt   = sum_k mdot_k + mdot_fuel
 *     dm_b/dt = sum_k mdot_k F_k + (1 + AFR_st) mdot_fuel
 *     dU/dt   = -p dV/dt + Qdot_in + sum_k mdot_k h_k + LHV mdot_fuel
 *     m c_v dT/dt = dU/dt - u_s dm/dt - (du_s/dF)_T (dm_b/dt - F dm/dt)
 * where mdot_k > 0 flows in (with the upstream flow enthalpy h = u_s + R T and F, thermo.h) and mdot_fuel is the fuel burned in
 * this volume (liquid fuel enters at the reference state; its sensible energy and heat of
 * vaporisation are part of the LHV bookkeeping).  (Heywood 1988, sec. 14.2; Benson &
 * Whitehouse 1979; Rakopoulos et al., SAE 2004, "General process description".)
 */
#ifndef TDSIM_VOL_H
#define TDSIM_VOL_H

#include "tdsim/thermo.h"

/* Evaluated gas state of a volume (filled once per right-hand-side evaluation). */
typedef struct vol_gas {
    double m, T, F;   /* kg, K, 1 */
    double V;         /* m^3 */
    double p, rho;    /* Pa, kg/m^3 */
    thermo_props pr;  /* R, cp, cv, h, u_s, gamma, dh_dF, du_dF */
} vol_gas;

/* Flows into a volume, accumulated over its connections during one evaluation. */
typedef struct vol_flux {
    double mdot;  /* net mass flow in, kg/s */
    double mbdot; /* net burned-gas flow in, kg/s */
    double hdot;  /* net enthalpy flow in (sensible), W */
    double qdot;  /* heat into the gas, W */
    double fuel;  /* fuel burned in the volume, kg/s */
} vol_flux;

/* Evaluate the gas state from (m, T, m_b) and the volume.  Returns 0, or 1 if the state is
 * unphysical (m or T not positive or T outside the property range) so that the integrator can
 * retry with a smaller step. */
int vol_eval(const thermo_db *db, double m, double T, double mb, double V, vol_gas *g);

/* Add a flow mdot (> 0 into dst) between a volume and its upstream: the convected enthalpy and
 * burned fraction are those of the gas that leaves. */
static inline void vol_connect(vol_flux *a, const vol_gas *ga, vol_flux *b, const vol_gas *gb,
                               double mdot_ab)
{
    /* mdot_ab > 0: from a to b with a's state (inline: several calls per cylinder and
     * evaluation) */
    const vol_gas *up = mdot_ab >= 0 ? ga : gb;
    const double h = mdot_ab * up->pr.h;
    const double mb = mdot_ab * up->F;
    if (a) {
        a->mdot -= mdot_ab;
        a->hdot -= h;
        a->mbdot -= mb;
    }
    if (b) {
        b->mdot += mdot_ab;
        b->hdot += h;
        b->mbdot += mb;
    }
}

/* Time derivatives of (m, T, m_b) given the fluxes and dV/dt. */
void vol_rates(const thermo_db *db, const vol_gas *g, double dVdt, const vol_flux *f,
               double *dm, double *dT, double *dmb);

/* Put (m, T, m_b) back into the physical domain: m >= 1e-4 mref, 200 <= T <= 4000 K,
 * 0 <= m_b <= m.  Returns the number of values changed. */
int vol_sanitize(double *y, double mref);

#endif
