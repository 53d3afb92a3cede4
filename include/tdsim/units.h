/* Unit conversion factors used at the edges (configuration, reports).  Inside the model every
 * quantity is SI: Pa, K, kg, m, s, rad, J, W.  A user-unit value times the factor gives SI. */
#ifndef TDSIM_UNITS_H
#define TDSIM_UNITS_H

#define TD_PI 3.14159265358979323846
#define TD_2PI (2.0 * TD_PI)                /* one revolution, rad */
#define TD_4PI (4.0 * TD_PI)                /* one four-stroke cycle, rad */
#define TD_DEG (TD_PI / 180.0)              /* rad per degree */
#define TD_RPM (2.0 * TD_PI / 60.0)         /* rad/s per rpm */
#define TD_BAR 1.0e5                        /* Pa per bar */
#define TD_MPA 1.0e6                        /* Pa per MPa */
#define TD_MM 1.0e-3                        /* m per mm */
#define TD_UM 1.0e-6                        /* m per micrometre */
#define TD_L 1.0e-3                         /* m^3 per litre */
#define TD_CM3 1.0e-6                       /* m^3 per cm^3 */
#define TD_MM3 1.0e-9                       /* m^3 per mm^3 */
#define TD_MG 1.0e-6                        /* kg per mg */
#define TD_MS 1.0e-3                        /* s per ms */
#define TD_KW 1.0e3                         /* W per kW */
#define TD_KJ 1.0e3                         /* J per kJ */
#define TD_MJ 1.0e6                         /* J per MJ */
#define TD_G_PER_KWH (1.0e-3 / 3.6e6)       /* kg/J per g/kWh */
#define TD_SIGMA_SB 5.670374419e-8          /* Stefan-Boltzmann constant, W/(m^2 K^4) */

#endif
