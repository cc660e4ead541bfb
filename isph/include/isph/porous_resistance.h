// Coefficients of the unified Darcy-Brinkman equations, Tsuji, Asai & Kasama (2023):
// inertial coefficient C_r Eq. (4), effective viscosity Eq. (5) and the extended-Darcy
// resistance F_r = -a v_D - b |v_D| v_D, Eq. (6)-(8). At eps = 1 they vanish (C_r = 1, a = b = 0)
// and Eq. (1) is the incompressible Navier-Stokes equation. With moving grains (the DEM coupling)
// the resistance is the modified F_r* of Eq. (9)-(12) on the relative velocity.
#pragma once

#include <algorithm>
#include <cmath>

namespace isph {

// Eq. (4): C_r(eps) = 1 + 0.34 (1 - eps) / eps
inline double inertial_coefficient(double eps) { return 1.0 + 0.34 * (1.0 - eps) / eps; }

// Eq. (5): nu_E(eps) = (nu_f + nu_T) / eps
inline double effective_viscosity(double nu, double nu_turbulent, double eps) {
  return (nu + nu_turbulent) / eps;
}

// The eddy viscosity of Eq. (5), Smagorinsky's model: nu_T = (Cs Delta)^2 |S|, with the filter
// width Delta (the particle spacing r0 here) and |S| = sqrt(2 S:S) of the strain rate.
inline double smagorinsky_viscosity(double cs, double delta, double strain_rate) {
  const double l = cs * delta;
  return l * l * strain_rate;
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

// Eq. (11): drag coefficient of a sphere, C_d = 24 (1 + 0.15 Re^0.687) / Re up to Re = 1000, then
// 0.44 (Schiller-Naumann). Re = 0 gives the Stokes limit through the caller (see
// wen_yu_resistance), so this is only called with Re > 0.
inline double drag_coefficient(double reynolds) {
  if (reynolds > 1000.0) return 0.44;
  return 24.0 * (1.0 + 0.15 * std::pow(reynolds, 0.687)) / reynolds;
}

// Porosity at and above which the suspended-state (Wen-Yu) branch of Eq. (9) and (44) applies.
constexpr double wen_yu_porosity = 0.80;

// The resistance of Eq. (9) written as F_r* = -K u on the relative Darcy velocity
// u = eps (v_f - v_s) = v_D - eps v_s; returns K (1/time), so that the predictor can take it
// point-implicitly. speed is |u|, nu the kinematic viscosity, d the grain diameter.
//   eps < 0.8:  -a eps v_r - b eps^2 |v_r| v_r = -(a + b |u|) u                  (Ergun form)
//   eps >= 0.8: -c |v_r| v_r = -(c |u| / eps^2) u, with Eq. (10) for c         (Wen & Yu)
// Eq. (10) as printed carries a minus sign that would accelerate the fluid along its relative
// velocity; the drag opposes it, c = 3/4 C_d (1 - eps) / (eps^2.7 D). The Reynolds number, Eq. (12),
// is Wen & Yu's eps |v_r| d / nu_f (the print's rho_hat = eps rho_f would count eps twice).
// Multiplying C_d by Re removes the 1/Re of Eq. (11), so the Stokes limit u -> 0 is finite.
inline double relative_resistance(double alpha, double beta, double nu, double eps, double d,
                                  double speed) {
  if (eps >= 1.0 || d <= 0.0) return 0.0;
  if (eps < wen_yu_porosity)
    return linear_resistance(alpha, nu, eps, d) + nonlinear_resistance(beta, eps, d) * speed;
  const double relative_speed = speed / eps; // |v_r|
  // C_d |v_r|, finite as |v_r| -> 0: (C_d Re) nu / (eps d) below Re = 1000, 0.44 |v_r| above.
  const double reynolds = nu > 0.0 ? eps * relative_speed * d / nu : 1e300;
  const double cd_times_speed =
      reynolds > 1000.0 ? 0.44 * relative_speed
                        : 24.0 * (1.0 + 0.15 * std::pow(reynolds, 0.687)) * nu / (eps * d);
  const double c_times_speed = 0.75 * cd_times_speed * (1.0 - eps) / (std::pow(eps, 2.7) * d);
  return c_times_speed / eps; // K = c |u| / eps^2 = c |v_r| / eps
}

} // namespace isph
