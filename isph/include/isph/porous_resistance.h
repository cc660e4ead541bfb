// Coefficients of the unified Darcy-Brinkman equations, Tsuji, Asai & Kasama (2023):
// inertial coefficient C_r Eq. (4), effective viscosity Eq. (5) and the extended-Darcy
// resistance F_r = -a v_D - b |v_D| v_D, Eq. (6)-(8). At eps = 1 they vanish (C_r = 1, a = b = 0)
// and Eq. (1) is the incompressible Navier-Stokes equation.
#pragma once

namespace isph {

// Eq. (4): C_r(eps) = 1 + 0.34 (1 - eps) / eps
inline double inertial_coefficient(double eps) { return 1.0 + 0.34 * (1.0 - eps) / eps; }

// Eq. (5): nu_E(eps) = (nu_f + nu_T) / eps
inline double effective_viscosity(double nu, double nu_turbulent, double eps) {
  return (nu + nu_turbulent) / eps;
}

// Eq. (7): a(eps) = alpha nu_f (1 - eps)^2 / (eps^3 D50^2)
inline double linear_resistance(double alpha, double nu, double eps, double d50) {
  if (eps >= 1.0 || d50 <= 0.0) return 0.0;
  return alpha * nu * (1.0 - eps) * (1.0 - eps) / (eps * eps * eps * d50 * d50);
}

// Eq. (8): b(eps) = beta (1 - eps) / (eps^3 D50)
inline double nonlinear_resistance(double beta, double eps, double d50) {
  if (eps >= 1.0 || d50 <= 0.0) return 0.0;
  return beta * (1.0 - eps) / (eps * eps * eps * d50);
}

} // namespace isph
