/* vol_: open single-zone gas volume (equations in include/tdsim/vol.h).
 * Invariant: functions are pure; vol_eval is the only place the state is checked. */
#include "tdsim/vol.h"

#include <math.h>

#define VOL_T_MIN 150.0  /* K, below any engine gas temperature */
#define VOL_T_MAX 4500.0 /* K, above any adiabatic flame temperature of a diesel */

int vol_eval(const thermo_db *db, double m, double T, double mb, double V, vol_gas *g)
{
    if (!(m > 0) || !(T > VOL_T_MIN && T < VOL_T_MAX) || !(V > 0) || !isfinite(mb))
        return 1;
    double F = mb / m;
    if (F < 0)
        F = 0;
    else if (F > 1)
        F = 1;
    g->m = m;
    g->T = T;
    g->F = F;
    g->V = V;
    thermo_props_eval(db, F, T, &g->pr);
    g->rho = m / V;
    g->p = g->rho * g->pr.R * T;
    return 0;
}

void vol_rates(const thermo_db *db, const vol_gas *g, double dVdt, const vol_flux *f,
               double *dm, double *dT, double *dmb)
{
    const double dm_ = f->mdot + f->fuel;
    const double dmb_ = f->mbdot + (1 + db->afr_stoich) * f->fuel;
    const double dU = -g->p * dVdt + f->qdot + f->hdot + db->lhv * f->fuel;
    *dm = dm_;
    *dmb = dmb_;
    *dT = (dU - g->pr.u_s * dm_ - g->pr.du_dF * (dmb_ - g->F * dm_)) / (g->m * g->pr.cv);
}

static int clamp(double *v, double lo, double hi)
{
    if (*v < lo) {
        *v = lo;
        return 1;
    }
    if (*v > hi) {
        *v = hi;
        return 1;
    }
    return 0;
}

int vol_sanitize(double *y, double mref)
{
    int n = clamp(&y[0], 1e-4 * mref, INFINITY);
    n += clamp(&y[1], 200, 4000);
    n += clamp(&y[2], 0, y[0]);
    return n;
}
