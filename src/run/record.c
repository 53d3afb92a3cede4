/* record_: the column table of cycles.csv and summary.csv (see include/tdsim/record.h).  Units
 * are converted here, at the edge: bar, rpm, mg, deg, g/kWh.
 * Invariant: every CSV writer and every by-name lookup goes through these tables, so a column
 * has one name, one unit and one meaning everywhere. */
#include "tdsim/record.h"
#include "tdsim/units.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define G_KWH(x) ((x) / TD_G_PER_KWH)
#define PER_S(c, x) ((c)->dt > 0 ? (x) / (c)->dt : 0)

/* ---------------------------------------------------------------- engine cycle */

/* aggregates of the per-cylinder values */
static double cyl_mean(const record_cycle *c, double (*f)(const record_cyl *))
{
    if (c->n_cyl <= 0)
        return NAN;
    double s = 0;
    for (int k = 0; k < c->n_cyl; k++)
        s += f(&c->cyl[k]);
    return s / c->n_cyl;
}

static double cyl_max(const record_cycle *c, double (*f)(const record_cyl *))
{
    double m = -INFINITY;
    for (int k = 0; k < c->n_cyl; k++)
        if (f(&c->cyl[k]) > m)
            m = f(&c->cyl[k]);
    return c->n_cyl > 0 ? m : NAN;
}

#define CYL(name, expr)                                                                            \
    static double cget_##name(const record_cyl *c) { return (expr); }
CYL(fuel_mg, c->fuel / TD_MG)
CYL(pmax_bar, c->pmax / TD_BAR)
CYL(pmax_angle_deg, c->pmax_angle / TD_DEG)
CYL(imep_bar, c->imep / TD_BAR)
CYL(T_exh_K, c->T_exh)
CYL(bsfc_g_kWh, G_KWH(c->bsfc))
CYL(trapped_air_mg, c->trapped_air / TD_MG)
CYL(burned_mg, c->burned / TD_MG)
CYL(Tw_K, c->Tw)
CYL(soi_deg, c->soi / TD_DEG)
CYL(injection_duration_deg, c->inj_dur / TD_DEG)
CYL(ignition_delay_ms, c->ign_delay / TD_MS)
CYL(ca50_deg, c->ca50 / TD_DEG)
CYL(burn_10_90_deg, (c->ca90 - c->ca10) / TD_DEG)
CYL(burned_at_evo_pct, 100 * c->burned_evo)
#undef CYL

#define ENG(name, expr)                                                                            \
    static double get_##name(const record_cycle *c) { return (expr); }
ENG(t_s, c->t)
ENG(speed_rpm, c->speed / TD_RPM)
ENG(speed_min_rpm, c->speed_min / TD_RPM)
ENG(speed_max_rpm, c->speed_max / TD_RPM)
ENG(accel_rad_s2, c->accel)
ENG(rack_mm, c->rack / TD_MM)
ENG(rack_max_mm, c->rack_max / TD_MM)
ENG(boost_bar, c->boost / TD_BAR)
ENG(p_exh_bar, c->p_exh / TD_BAR)
ENG(T_im_K, c->T_im)
ENG(T_em_K, c->T_em)
ENG(tc_rpm, c->tc_speed / TD_RPM)
ENG(load_pct, c->load_pct)
ENG(load_torque_Nm, c->load_torque)
ENG(friction_torque_Nm, c->fric_torque)
ENG(brake_torque_Nm, c->brake_torque)
ENG(power_kW, c->brake_torque * c->speed / TD_KW)
ENG(bmep_bar, c->bmep / TD_BAR)
ENG(bsfc_g_kWh, G_KWH(c->bsfc))
ENG(afr, c->afr)
ENG(air_flow_kg_s, PER_S(c, c->m_comp))
ENG(exhaust_flow_kg_s, PER_S(c, c->m_turb))
ENG(fuel_flow_kg_h, 3600 * PER_S(c, c->n_cyl * cyl_mean(c, cget_fuel_mg) * TD_MG))
ENG(compressor_power_kW, PER_S(c, c->W_comp) / TD_KW)
ENG(turbine_power_kW, PER_S(c, c->W_turb_is) / TD_KW)
ENG(compressor_map_flags, (double)c->map_flags_c)
ENG(turbine_map_flags, (double)c->map_flags_t)
ENG(fuel_mg, cyl_mean(c, cget_fuel_mg))
ENG(pmax_bar, cyl_max(c, cget_pmax_bar))
ENG(imep_bar, cyl_mean(c, cget_imep_bar))
ENG(T_exh_K, cyl_mean(c, cget_T_exh_K))
#undef ENG

#define E(name, unit, dig, meaning) {#name, unit, meaning, dig, get_##name, NULL, NULL, NULL}
#define K(name, unit, dig, meaning) {#name, unit, meaning, dig, NULL, cget_##name, NULL, NULL}

static const record_col cycle_cols[] = {
    E(t_s, "s", 7, "time at the start of the cycle"),
    E(speed_rpm, "rpm", 7, "crank speed, cycle mean"),
    E(speed_min_rpm, "rpm", 7, "crank speed, minimum within the cycle"),
    E(speed_max_rpm, "rpm", 7, "crank speed, maximum within the cycle"),
    E(accel_rad_s2, "rad/s^2", 5, "cycle-mean crank acceleration (speed change / duration)"),
    E(rack_mm, "mm", 6, "fuel pump rack position, cycle mean"),
    E(rack_max_mm, "mm", 6, "fuel pump rack position, maximum"),
    E(boost_bar, "bar", 6, "intake manifold pressure, absolute"),
    E(p_exh_bar, "bar", 6, "exhaust manifold pressure, absolute (mean of the entries)"),
    E(T_im_K, "K", 6, "intake manifold temperature"),
    E(T_em_K, "K", 6, "exhaust manifold temperature (mean of the entries)"),
    E(tc_rpm, "rpm", 6, "turbocharger speed"),
    E(load_pct, "%", 6, "load at the end of the cycle, % of full-load torque"),
    E(load_torque_Nm, "N m", 6, "mean load torque"),
    E(friction_torque_Nm, "N m", 6, "mean friction torque, all cylinders (R5-R8)"),
    E(brake_torque_Nm, "N m", 6, "mean torque at the flywheel"),
    E(power_kW, "kW", 6, "brake power: brake torque x mean speed"),
    E(bmep_bar, "bar", 6, "brake mean effective pressure"),
    E(bsfc_g_kWh, "g/kWh", 6, "brake specific fuel consumption of the row's working cycles"),
    E(afr, "1", 5, "air-fuel ratio of the row's working cycles"),
    E(air_flow_kg_s, "kg/s", 6, "mean compressor mass flow (fixed plenums: the net flow the cylinders draw from the intake plenum)"),
    E(exhaust_flow_kg_s, "kg/s", 6, "mean turbine mass flow"),
    E(fuel_flow_kg_h, "kg/h", 6, "fuel injected by all cylinders per hour"),
    E(compressor_power_kW, "kW", 6, "mean compressor power"),
    E(turbine_power_kW, "kW", 6, "mean turbine power before the bearing losses"),
    E(compressor_map_flags, "1", 2,
      "compressor map regions met (0 inside; 4 surge side, 8 choke side, 1 below, 2 above the "
      "speed lines)"),
    E(turbine_map_flags, "1", 2,
      "turbine map regions met (0 inside; 4 low, 8 high expansion ratio, 1 below, 2 above the "
      "speed lines)"),
    E(fuel_mg, "mg", 6, "fuel injected per cylinder and cycle, mean of the cylinders"),
    E(pmax_bar, "bar", 6, "peak main-chamber pressure, highest of the cylinders"),
    E(imep_bar, "bar", 6, "net indicated mean effective pressure, mean of the cylinders"),
    E(T_exh_K, "K", 6, "exhaust valve gas temperature, mean of the cylinders"),
    K(fuel_mg, "mg", 6, "fuel injected in the working cycle"),
    K(pmax_bar, "bar", 6, "peak main-chamber pressure"),
    K(pmax_angle_deg, "deg", 5, "angle of the peak pressure after firing TDC"),
    K(imep_bar, "bar", 6, "net indicated mean effective pressure (720 deg, gas exchange included)"),
    K(T_exh_K, "K", 6, "energy-mean temperature of the gas leaving through the exhaust valve"),
    K(bsfc_g_kWh, "g/kWh", 6,
      "fuel / (indicated - friction work) of the cylinder; negative: motored by the others"),
    K(trapped_air_mg, "mg", 6, "fresh air in the cylinder at IVC"),
    K(burned_mg, "mg", 6, "fuel burned in the window"),
    K(Tw_K, "K", 5, "wall temperature during the cycle (R4)"),
    K(soi_deg, "deg", 5, "dynamic start of injection after TDC (negative before)"),
    K(injection_duration_deg, "deg", 5, "injection duration (the pump's, or the law's from the mass)"),
    K(ignition_delay_ms, "ms", 4, "time from the start of injection to 1 % burned"),
    K(ca50_deg, "deg", 4, "angle of 50 % of the injected fuel burned"),
    K(burn_10_90_deg, "deg", 4, "10-90 % burn duration"),
    K(burned_at_evo_pct, "%", 5, "share of the injected fuel burned by exhaust valve opening"),
};
#undef E
#undef K

/* ---------------------------------------------------------------- summary */

static const char *sget_status(const record_summary *s)
{
    return s->stalled ? "stalled" : "ok";
}

#define S(name, expr)                                                                              \
    static double sget_##name(const record_summary *s) { return (expr); }
S(cycles, s->cycles)
S(speed_initial_rpm, s->speed_initial / TD_RPM)
S(speed_min_rpm, s->speed_min / TD_RPM)
S(speed_min_cycle, s->speed_min_cycle)
S(speed_final_rpm, s->speed_final / TD_RPM)
S(droop_max_pct, s->droop_max_pct)
S(droop_final_pct, s->droop_final_pct)
S(recovered, s->recovered)
S(recovery_time_s, s->recovered ? s->recovery_time : NAN)
S(rack_max_mm, s->rack_max / TD_MM)
S(rack_stop_cycle, s->rack_stop_cycle)
S(boost_final_bar, s->boost_final / TD_BAR)
S(tc_final_rpm, s->tc_final / TD_RPM)
S(stall_cycle, s->stalled ? s->stall_cycle : -1)
S(steady_cycle_evals, s->steady_evals)
S(steady_residual, s->steady_residual)
S(periodic_after_cycles, s->periodic_after)
S(governor_a5_mm_per_rad2, s->a5 / TD_MM)
S(wall_time_s, s->wall_time)
S(simulated_time_s, s->sim_time)
#undef S

#define N(name, unit, dig, meaning) {#name, unit, meaning, dig, NULL, NULL, sget_##name, NULL}

static const record_col summary_cols[] = {
    {"status", "-", "ok | stalled", 0, NULL, NULL, NULL, sget_status},
    N(cycles, "1", 9, "cycles reported"),
    N(speed_initial_rpm, "rpm", 7, "mean speed of the initial steady cycle"),
    N(speed_min_rpm, "rpm", 7, "lowest cycle-mean speed"),
    N(speed_min_cycle, "1", 9, "cycle of the lowest speed"),
    N(speed_final_rpm, "rpm", 7, "cycle-mean speed of the last cycle"),
    N(droop_max_pct, "%", 5, "(initial - lowest speed) / initial"),
    N(droop_final_pct, "%", 5, "(initial - final speed) / initial"),
    N(recovered, "1", 1,
      "1 if the speed settled in the recovery band and the last cycles no longer drift"),
    N(recovery_time_s, "s", 5,
      "from the start of the load change until the speed stays in the band (nan: not recovered)"),
    N(rack_max_mm, "mm", 6, "highest rack position"),
    N(rack_stop_cycle, "1", 9, "first cycle with the rack at its full-load stop (-1 never)"),
    N(boost_final_bar, "bar", 6, "boost of the last cycle"),
    N(tc_final_rpm, "rpm", 6, "turbocharger speed of the last cycle"),
    N(stall_cycle, "1", 9, "cycle in which the engine stalled (-1 it did not)"),
    N(steady_cycle_evals, "1", 9, "cycle evaluations of the steady-state search"),
    N(steady_residual, "1", 4, "scaled residual of the steady state found"),
    N(periodic_after_cycles, "1", 9, "until_periodic: cycles needed (-1 not reached or not asked)"),
    N(governor_a5_mm_per_rad2, "mm/rad^2", 8, "governor setting a5 (R13) used"),
    N(wall_time_s, "s", 4, "wall time of the reported cycles"),
    N(simulated_time_s, "s", 6, "simulated time of the reported cycles"),
};
#undef N

const record_col *record_columns(record_table t, size_t *n)
{
    if (t == RECORD_SUMMARY) {
        *n = sizeof summary_cols / sizeof summary_cols[0];
        return summary_cols;
    }
    *n = sizeof cycle_cols / sizeof cycle_cols[0];
    return cycle_cols;
}

const record_col *record_find(record_table t, const char *name, int n_cyl, int *cyl)
{
    size_t n;
    const record_col *cols = record_columns(t, &n);
    *cyl = -1;
    for (size_t i = 0; i < n; i++)
        if (!cols[i].get_cyl && strcmp(cols[i].name, name) == 0)
            return &cols[i];
    const char *suf = strstr(name, "_cyl");
    for (const char *p = suf; p; p = strstr(p + 1, "_cyl"))
        suf = p;
    if (!suf || !suf[4])
        return NULL;
    char *end;
    const long k = strtol(suf + 4, &end, 10);
    if (*end || k < 1 || k > n_cyl)
        return NULL;
    const size_t len = (size_t)(suf - name);
    for (size_t i = 0; i < n; i++)
        if (cols[i].get_cyl && strlen(cols[i].name) == len && strncmp(cols[i].name, name, len) == 0) {
            *cyl = (int)k - 1;
            return &cols[i];
        }
    return NULL;
}

double record_cycle_value(const record_col *c, const record_cycle *r, int cyl)
{
    if (c->get)
        return c->get(r);
    if (c->get_cyl && cyl >= 0 && cyl < r->n_cyl)
        return c->get_cyl(&r->cyl[cyl]);
    return NAN;
}

void record_col_name(const record_col *c, int cyl, char *buf, size_t n)
{
    if (c->get_cyl && cyl >= 0)
        snprintf(buf, n, "%s_cyl%d", c->name, cyl + 1);
    else
        snprintf(buf, n, "%s", c->name);
}

void record_cycle_finish(record_cycle *r)
{
    double fuel = 0, air = 0;
    for (int k = 0; k < r->n_cyl; k++) {
        fuel += r->cyl[k].fuel;
        air += r->cyl[k].m_in;
    }
    r->bsfc = r->W_brake > 0 ? fuel / r->W_brake : NAN;
    r->afr = fuel > 0 ? air / fuel : NAN;
}
