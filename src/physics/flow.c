/* flow_: compressible orifice and quadratic restriction (equations in include/tdsim/flow.h).
 * Invariant: the returned flow is finite and odd in the pressure difference for equal
 * upstream states; every function is pure. */
#include "tdsim/flow.h"

#include <math.h>

double flow_psi(double pi, double gamma)
{
    const double gm1 = gamma - 1;
    const double q = pow(pi, 1 / gamma); /* pi^(1/gamma) */
    /* dPsi/dpi = 0 where pi^(1/gamma - 1) = (gamma+1)/2; smaller pi is choked */
    if (q >= 0.5 * (gamma + 1) * pi)
        return sqrt(gamma * pow(2 / (gamma + 1), (gamma + 1) / gm1));
    const double v = 2 * gamma / gm1 * (q * q - pi * q);
    return v > 0 ? sqrt(v) : 0;
}

void flow_reg_init(flow_reg *r, double pi_lin)
{
    r->pi_lin = pi_lin;
    r->ln_pi_lin = log(pi_lin);
    r->inv_pi_lin = 1 / pi_lin;
    r->span = 1 - pi_lin;
    r->inv_span = 1 / r->span;
}

/* Psi with the regularisation near pi = 1: for pi >= pi_lin the odd cubic of flow.h,
 *   Psi_e = Psi(pi_lin) = sqrt(2 gamma/(gamma-1) q (q - pi_lin)),  q = pi_lin^(1/gamma),
 * and the normalised slope s = d(Psi/Psi_e)/dx at x = 1, x = (1 - pi)/(1 - pi_lin):
 *   s = -(1 - pi_lin) dPsi^2/dpi / (2 Psi_e^2)
 *     = -(1 - pi_lin) (2 q / pi_lin - (gamma + 1)) / (2 gamma (q - pi_lin)). */
static double psi_reg(double pi, double gamma, const flow_reg *r)
{
    if (pi < r->pi_lin)
        return flow_psi(pi, gamma);
    const double q = exp(r->ln_pi_lin / gamma);
    const double qd = q - r->pi_lin;
    const double psi_e = sqrt(2 * gamma / (gamma - 1) * (q * qd));
    const double s = -r->span * (2 * q * r->inv_pi_lin - (gamma + 1)) / (2 * gamma * qd);
    const double b = (s - 1) / 2;
    const double a = 1 - b;
    const double x = (1 - pi) * r->inv_span;
    return psi_e * x * (a + b * x * x);
}

double flow_orifice_reg(double cd_area, double p_a, double T_a, double R_a, double g_a,
                        double p_b, double T_b, double R_b, double g_b, const flow_reg *r)
{
    if (cd_area <= 0)
        return 0;
    if (p_a >= p_b) {
        const double pi = p_b / p_a;
        return cd_area * p_a / sqrt(R_a * T_a) * psi_reg(pi, g_a, r);
    }
    const double pi = p_a / p_b;
    return -cd_area * p_b / sqrt(R_b * T_b) * psi_reg(pi, g_b, r);
}

double flow_orifice(double cd_area, double p_a, double T_a, double R_a, double g_a, double p_b,
                    double T_b, double R_b, double g_b, double pi_lin)
{
    if (cd_area <= 0)
        return 0;
    flow_reg r;
    flow_reg_init(&r, pi_lin);
    return flow_orifice_reg(cd_area, p_a, T_a, R_a, g_a, p_b, T_b, R_b, g_b, &r);
}

double flow_quadratic(double k, double p_a, double rho_a, double p_b, double rho_b, double dp_lin)
{
    const double dp = p_a - p_b;
    const double rho = dp >= 0 ? rho_a : rho_b;
    const double adp = fabs(dp);
    double m;
    if (adp >= dp_lin) {
        m = sqrt(rho * adp / k);
    } else {
        /* sqrt has normalised slope 1/2 at the edge: a = 5/4, b = -1/4 */
        const double x = adp / dp_lin;
        m = sqrt(rho * dp_lin / k) * x * (1.25 - 0.25 * x * x);
    }
    return dp >= 0 ? m : -m;
}

double flow_quadratic_k(double dp_ref, double mdot_ref, double rho_ref)
{
    return dp_ref * rho_ref / (mdot_ref * mdot_ref);
}
