#include "isph/operators.h"

#include <algorithm>
#include <cmath>

namespace isph {

namespace {

// Calls visit(r) with the distance r of every lattice point k r0 (k integer, the origin
// included) within reach of the kernel support; returns r0^d.
template <class Visit>
double for_each_lattice_distance(const CubicSplineKernel &kernel, double spacing, Visit &&visit) {
  const int reach = static_cast<int>(std::ceil(kernel.support() / spacing));
  const int dim = kernel.dimension();
  for (int a = -reach; a <= reach; ++a)
    for (int b = -reach; b <= reach; ++b)
      for (int c = (dim == 3 ? -reach : 0); c <= (dim == 3 ? reach : 0); ++c)
        visit(spacing * std::sqrt(double(a * a + b * b + c * c)));
  return dim == 3 ? spacing * spacing * spacing : spacing * spacing;
}

} // namespace

double lattice_kernel_sum(const CubicSplineKernel &kernel, double spacing) {
  double sum = 0.0;
  const double volume = for_each_lattice_distance(kernel, spacing, [&](double r) { sum += kernel.value(r); });
  return sum * volume;
}

double lattice_gradient_moment(const CubicSplineKernel &kernel, double spacing) {
  double sum = 0.0; // sum of r_ij . grad W_ij
  const double volume = for_each_lattice_distance(kernel, spacing, [&](double r) {
    if (r > 0.0) sum += kernel.gradient_factor(r) * r * r;
  });
  return sum * volume / kernel.dimension();
}

double lattice_surface_gradient(const CubicSplineKernel &kernel, double spacing) {
  const int d = kernel.dimension();
  const int reach = static_cast<int>(std::ceil(kernel.support() / spacing));
  double sum = 0.0; // the component along the last axis; the others cancel
  for (int a = -reach; a <= reach; ++a)
    for (int b = (d == 3 ? -reach : 0); b <= (d == 3 ? reach : 0); ++b)
      for (int c = -reach; c <= 0; ++c) { // the site's layer and those below it
        const double r = spacing * std::sqrt(double(a * a + b * b + c * c));
        if (r > 0.0) sum += kernel.gradient_factor(r) * c * spacing;
      }
  return std::abs(sum) * std::pow(spacing, d);
}

namespace {

// Smallest eigenvalue of a symmetric 2x2 or 3x3 matrix (closed form, Smith 1961 for 3x3).
double smallest_eigenvalue(const double S[3][3], int dimension) {
  if (dimension == 2) {
    const double mean = 0.5 * (S[0][0] + S[1][1]);
    const double half_diff = 0.5 * (S[0][0] - S[1][1]);
    return mean - std::sqrt(half_diff * half_diff + S[0][1] * S[0][1]);
  }
  const double p1 = S[0][1] * S[0][1] + S[0][2] * S[0][2] + S[1][2] * S[1][2];
  const double q = (S[0][0] + S[1][1] + S[2][2]) / 3.0;
  const double p2 = (S[0][0] - q) * (S[0][0] - q) + (S[1][1] - q) * (S[1][1] - q) +
                    (S[2][2] - q) * (S[2][2] - q) + 2.0 * p1;
  const double p = std::sqrt(p2 / 6.0);
  if (p == 0.0) return q;
  double C[3][3];
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) C[a][b] = (S[a][b] - (a == b ? q : 0.0)) / p;
  const double det = C[0][0] * (C[1][1] * C[2][2] - C[1][2] * C[2][1]) -
                     C[0][1] * (C[1][0] * C[2][2] - C[1][2] * C[2][0]) +
                     C[0][2] * (C[1][0] * C[2][1] - C[1][1] * C[2][0]);
  const double r = std::clamp(0.5 * det, -1.0, 1.0);
  const double phi = std::acos(r) / 3.0;
  return q + 2.0 * p * std::cos(phi + 2.0 * M_PI / 3.0);
}

} // namespace

bool solve_renormalised(const double B[3][3], int dimension, double min_eigenvalue, const Vec3 &s,
                        Vec3 &x) {
  // sum_j V (phi_j - phi_i) grad W = B grad phi for linear phi, with B_ab = sum V gradW_a r_b.
  double S[3][3];
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) S[a][b] = 0.5 * (B[a][b] + B[b][a]);
  if (!(smallest_eigenvalue(S, dimension) >= min_eigenvalue)) return false;
  x = Vec3();
  if (dimension == 2) {
    const double det = B[0][0] * B[1][1] - B[0][1] * B[1][0];
    x.x = (B[1][1] * s.x - B[0][1] * s.y) / det;
    x.y = (-B[1][0] * s.x + B[0][0] * s.y) / det;
    return true;
  }
  const double c00 = B[1][1] * B[2][2] - B[1][2] * B[2][1];
  const double c01 = B[1][2] * B[2][0] - B[1][0] * B[2][2];
  const double c02 = B[1][0] * B[2][1] - B[1][1] * B[2][0];
  const double det = B[0][0] * c00 + B[0][1] * c01 + B[0][2] * c02;
  const double inv = 1.0 / det;
  // x = B^{-1} s via the adjugate.
  const double a[3][3] = {
      {c00, B[0][2] * B[2][1] - B[0][1] * B[2][2], B[0][1] * B[1][2] - B[0][2] * B[1][1]},
      {c01, B[0][0] * B[2][2] - B[0][2] * B[2][0], B[0][2] * B[1][0] - B[0][0] * B[1][2]},
      {c02, B[0][1] * B[2][0] - B[0][0] * B[2][1], B[0][0] * B[1][1] - B[0][1] * B[1][0]}};
  x.x = (a[0][0] * s.x + a[0][1] * s.y + a[0][2] * s.z) * inv;
  x.y = (a[1][0] * s.x + a[1][1] * s.y + a[1][2] * s.z) * inv;
  x.z = (a[2][0] * s.x + a[2][1] * s.y + a[2][2] * s.z) * inv;
  return true;
}

} // namespace isph
