/* flow_: restrictions between gas volumes.
 *
 * Compressible orifice (isentropic nozzle with discharge coefficient; Heywood 1988, App. C;
 * Biteus 2004, "variable restriction"):
 *     mdot = Cd A p_up / sqrt(R T_up) * Psi(pi, gamma),   pi = p_down / p_up in (0, 1]
 *     Psi  = sqrt(2 gamma/(gamma-1) (pi^(2/gamma) - pi^((gamma+1)/gamma)))   pi > pi*
 *     Psi  = sqrt(gamma (2/(gamma+1))^((gamma+1)/(gamma-1)))                  pi <= pi* (choked)
 *     pi*  = (2/(gamma+1))^(gamma/(gamma-1))
 * Flow goes from the higher to the lower pressure with the upstream state (reverse flow
 * allowed).  Psi has an infinite slope at pi -> 1; for pi > pi_lin the function is replaced by
 * the odd cubic Psi_e (a x + b x^3), x = (1 - pi)/(1 - pi_lin), with a + b = 1 and a + 3b equal
 * to the normalised slope of Psi at pi_lin, so the flow is C1 there and has a finite derivative
 * as the pressure difference goes to zero.
 *
 * Quadratic restriction (filter, aftercooler; Biteus 2004, "quadratic restriction"):
 *     p_up - p_down = k mdot^2 / rho_up,   k = dp_ref rho_ref / mdot_ref^2
 * regularised the same way below |dp| < dp_lin.
 */
#ifndef TDSIM_FLOW_H
#define TDSIM_FLOW_H

/* Isentropic flow function Psi(pi, gamma) for 0 < pi <= 1 (no regularisation). */
double flow_psi(double pi, double gamma);

/* Signed mass flow (kg/s) from side a to side b through an orifice of effective area cd_area
 * (m^2).  Side a: p_a, T_a, R_a, gamma_a; side b likewise; the upstream side's state is used.
 * pi_lin in (pi*, 1) sets the regularisation (e.g. 0.98). */
double flow_orifice(double cd_area, double p_a, double T_a, double R_a, double g_a, double p_b,
                    double T_b, double R_b, double g_b, double pi_lin);

/* An orifice's regularisation with its constants formed once (flow_reg_init): pi_lin, its
 * logarithm and the reciprocals the odd cubic needs. */
typedef struct flow_reg {
    double pi_lin, ln_pi_lin, inv_pi_lin, span, inv_span; /* span = 1 - pi_lin */
} flow_reg;

void flow_reg_init(flow_reg *r, double pi_lin);

/* flow_orifice with the regularisation r (flow_reg_init(r, pi_lin): the same flow). */
double flow_orifice_reg(double cd_area, double p_a, double T_a, double R_a, double g_a,
                        double p_b, double T_b, double R_b, double g_b, const flow_reg *r);

/* Signed mass flow (kg/s) from a to b through a quadratic restriction with constant k (1/m^4),
 * upstream density rho_a or rho_b chosen by the flow direction; dp_lin (Pa) regularises. */
double flow_quadratic(double k, double p_a, double rho_a, double p_b, double rho_b, double dp_lin);

/* Restriction constant k from a reference pressure drop at a reference flow and density. */
double flow_quadratic_k(double dp_ref, double mdot_ref, double rho_ref);

#endif
