/* pump_: Bosch PE pump element delivery (equations in include/tdsim/pump.h). Pure functions.
 * Defaults: a PE-P pump of a 140 mm bore engine (12 mm plunger, 0.2 mm per pump degree cam
 * rate, 0.6 ms delay); the delivery slope and characteristic are matched so that the rack at
 * the full-load stop gives the torque curve of Table 2 (README, "Engine matching"). */
#include "tdsim/pump.h"
#include "tdsim/units.h"

#include <math.h>
#include <stddef.h>

static const param_desc pump_params_desc[] = {
    {.key = "static_timing_deg_abdc", .type = PARAM_REAL_CYL, .unit = "deg", .scale = TD_DEG,
     .def = 154, .min = 90, .max = 270, .offset = offsetof(pump_params, static_timing),
     .doc = "static injection timing after BDC (Rakopoulos et al.: 154 = 26 deg bTDC; faulty pump 180/200)"},
    {.key = "plunger_diameter_mm", .type = PARAM_REAL, .unit = "mm", .scale = TD_MM, .def = 12,
     .min = 0, .max = 100, .flags = PARAM_MIN_EXCL, .offset = offsetof(pump_params, plunger_d),
     .doc = "pump plunger diameter (PE-P size; assumed)"},
    {.key = "stroke_per_rack", .type = PARAM_REAL, .unit = "mm/mm", .scale = 1, .def = 0.2192,
     .min = 0, .max = 10, .flags = PARAM_MIN_EXCL | PARAM_FIT,
     .offset = offsetof(pump_params, stroke_per_rack),
     .doc = "effective plunger stroke per mm of rack (helix; matched to the full-load torque)"},
    {.key = "rack_zero_mm", .type = PARAM_REAL, .unit = "mm", .scale = TD_MM, .def = 1.0,
     .min = -50, .max = 50, .offset = offsetof(pump_params, rack_zero),
     .doc = "rack position of zero delivery"},
    {.key = "cam_rate_mm_per_deg", .type = PARAM_REAL, .unit = "mm/deg", .scale = TD_MM / TD_DEG,
     .def = 0.2, .min = 0, .max = 10, .flags = PARAM_MIN_EXCL, .offset = offsetof(pump_params, cam_rate),
     .doc = "plunger lift per pump-shaft degree during delivery (assumed)"},
    {.key = "ref_speed_rpm", .type = PARAM_REAL, .unit = "rpm", .scale = TD_RPM, .def = 1250,
     .min = 1, .max = 1e5, .offset = offsetof(pump_params, speed_ref),
     .doc = "engine speed of the delivery characteristic's reference"},
    {.key = "delivery_d1", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = -0.159, .min = -10,
     .max = 10, .flags = PARAM_FIT, .offset = offsetof(pump_params, d1),
     .doc = "delivery characteristic: eta_d = 1 + d1 n + d2 n^2 + d3 n^3, n = N/N_ref - 1"},
    {.key = "delivery_d2", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = -0.655, .min = -10,
     .max = 10, .flags = PARAM_FIT, .offset = offsetof(pump_params, d2),
     .doc = "delivery characteristic, quadratic term"},
    {.key = "delivery_d3", .type = PARAM_REAL, .unit = "1", .scale = 1, .def = 3.61, .min = -100,
     .max = 100, .flags = PARAM_FIT, .offset = offsetof(pump_params, d3),
     .doc = "delivery characteristic, cubic term"},
    {.key = "delay_ms", .type = PARAM_REAL, .unit = "ms", .scale = TD_MS, .def = 0.6, .min = 0,
     .max = 20, .offset = offsetof(pump_params, delay),
     .doc = "injection delay after the static timing (pressure wave in the pipe + needle lift)"},
    {.key = "nozzle_cdA_mm2", .type = PARAM_REAL, .unit = "mm^2", .scale = TD_MM * TD_MM, .def = 0.38,
     .min = 0, .max = 100, .flags = PARAM_MIN_EXCL, .offset = offsetof(pump_params, nozzle_cdA),
     .doc = "effective flow area of the (pintle) nozzle (assumed: ~30 MPa at rated speed)"},
};

const param_section pump_param_section = {
    .name = "pump",
    .doc = "Bosch PE in-line pump: delivery, timing and pressure per element (Rakopoulos et al., SAE 2004)",
    .params = pump_params_desc,
    .n = sizeof pump_params_desc / sizeof pump_params_desc[0],
};

void pump_deliver(const pump_params *p, double fuel_density, double z, double omega,
                  pump_delivery *out)
{
    const double A = TD_PI / 4 * p->plunger_d * p->plunger_d;
    double h = (z - p->rack_zero) * p->stroke_per_rack;
    if (h < 0)
        h = 0;
    const double n = omega / p->speed_ref - 1;
    double eta = 1 + n * (p->d1 + n * (p->d2 + n * p->d3));
    if (eta < 0)
        eta = 0;
    out->volume = eta * A * h;
    out->mass = fuel_density * out->volume;
    out->duration = 2 * h / p->cam_rate;
    out->delay = fabs(omega) * p->delay;
    const double q = A * p->cam_rate * fabs(omega) / 2; /* m^3/s */
    const double v = q / p->nozzle_cdA;
    out->dp = 0.5 * fuel_density * v * v;
}

double pump_mass_per_rack(const pump_params *p, double fuel_density)
{
    return fuel_density * TD_PI / 4 * p->plunger_d * p->plunger_d * p->stroke_per_rack;
}

double pump_static_local(const pump_params *p, int k)
{
    /* after the BDC that precedes firing TDC: local angle = -pi + timing */
    return p->static_timing[k] - TD_PI;
}
