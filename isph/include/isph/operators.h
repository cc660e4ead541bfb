// SPH approximations of the paper, Eq. (17)-(21), evaluated at one particle i.
//
// Each operator takes `value(j)`, the value of the field at neighbour j as particle i sees it:
// boundaries enter here (a wall particle's extrapolated pressure, a wall's velocity), so one
// implementation of each equation serves fluid and wall neighbours alike. `density(j)` gives
// rho_j; the paper uses the apparent density rho_hat = eps rho_f in the porous equations.
#pragma once

#include "isph/box.h"
#include "isph/kernel.h"
#include "isph/neighbours.h"
#include "isph/particles.h"

#include <array>
#include <cmath>

namespace isph {

// Solves B x = s for the first `dimension` components (the gradient correction). Returns false
// when the smallest eigenvalue of (B + B^T)/2 is below min_eigenvalue.
bool solve_renormalised(const double B[3][3], int dimension, double min_eigenvalue, const Vec3 &s,
                        Vec3 &x);

// What every operator needs: the particles, their neighbour lists, the kernel and the box.
struct Neighbourhood {
  const Particles &particles;
  const NeighbourList &list;
  const CubicSplineKernel &kernel;
  const Box &box;
  double eta2; // eta^2 of Eq. (21), 1e-4 (h/2)^2 in the paper
  // When set (porous scenes), a wall particle j counts with the apparent mass eps_j m_j, eps_j the
  // porosity of the medium next to it: the wall stands in for that medium, so it fills a kernel
  // as water in that medium would.
  const std::vector<double> *porosity = nullptr;
  // When set, each particle's own smoothing length h_i; a pair uses h_ij = (h_i + h_j) / 2, so
  // every pair term stays symmetric. Unset: the kernel's h for every pair.
  const std::vector<double> *smoothing = nullptr;

  double h(std::size_t i, std::size_t j) const {
    return smoothing ? 0.5 * ((*smoothing)[i] + (*smoothing)[j]) : kernel.h();
  }
  // W(r_ij, h_ij) and grad W(r_ij, h_ij) (with respect to x_i, pointing from i to j).
  double W(std::size_t i, std::size_t j, double r) const {
    return smoothing ? kernel.value(r, h(i, j)) : kernel.value(r);
  }
  double gradient_factor(std::size_t i, std::size_t j, double r) const {
    return smoothing ? kernel.gradient_factor(r, h(i, j)) : kernel.gradient_factor(r);
  }
  Vec3 grad_W(std::size_t i, std::size_t j, const Vec3 &r_ij) const {
    return r_ij * gradient_factor(i, j, norm(r_ij));
  }

  double mass(std::size_t /*i*/, std::size_t j) const {
    if (porosity && particles.kind[j] != Kind::fluid) return particles.mass[j] * (*porosity)[j];
    return particles.mass[j];
  }

  // r_ij = x_j - x_i with periodic images.
  Vec3 r_ij(std::size_t i, std::size_t j) const {
    return box.minimum_image(particles.position[j] - particles.position[i]);
  }
};

// Eq. (17): <phi>_i = sum_j m_j / rho_j phi_j W_ij (neighbours only, as the paper's set S_i).
template <class T, class Density, class Value>
T interpolate(const Neighbourhood &nb, std::size_t i, Density density, Value value) {
  T sum{};
  for (auto k = nb.list.begin(i); k < nb.list.end(i); ++k) {
    const auto j = nb.list[k];
    const Vec3 r = nb.r_ij(i, j);
    sum += value(j) * (nb.mass(i, j) / density(j) * nb.W(i, j, norm(r)));
  }
  return sum;
}

// Eq. (18): <div phi>_i = 1/rho_i sum_j m_j (phi_j - phi_i) . grad W_ij
template <class Density, class Value>
double divergence(const Neighbourhood &nb, std::size_t i, Density density, Value value) {
  const Vec3 phi_i = value(i);
  double sum = 0.0;
  for (auto k = nb.list.begin(i); k < nb.list.end(i); ++k) {
    const auto j = nb.list[k];
    const Vec3 r = nb.r_ij(i, j);
    sum += nb.mass(i, j) * dot(value(j) - phi_i, nb.grad_W(i, j, r));
  }
  return sum / density(i);
}

// Eq. (19): <grad phi>_i = 1/rho_i sum_j m_j (phi_j - phi_i) grad W_ij
template <class Density, class Value>
Vec3 gradient(const Neighbourhood &nb, std::size_t i, Density density, Value value) {
  const double phi_i = value(i);
  Vec3 sum;
  for (auto k = nb.list.begin(i); k < nb.list.end(i); ++k) {
    const auto j = nb.list[k];
    const Vec3 r = nb.r_ij(i, j);
    sum += nb.grad_W(i, j, r) * (nb.mass(i, j) * (value(j) - phi_i));
  }
  return sum / density(i);
}

// Eq. (19) with the kernel-gradient correction of Bonet & Lok (1999), the paper's ref. [52]:
// <grad phi>_i = B_i^{-1} sum_j V_j (phi_j - phi_i) grad W_ij, B_i = sum_j V_j grad W_ij (x) r_ij,
// exact for a linear field also where the kernel support is cut (free surface). Returns false,
// leaving `result` untouched, where B_i is poorly conditioned: the smallest eigenvalue of its
// symmetric part below min_eigenvalue (B = I in a full support), as in a thin jet or a droplet.
template <class Density, class Value>
bool gradient_corrected(const Neighbourhood &nb, std::size_t i, Density density, Value value,
                        double min_eigenvalue, Vec3 &result) {
  const double phi_i = value(i);
  Vec3 sum;
  double B[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  for (auto k = nb.list.begin(i); k < nb.list.end(i); ++k) {
    const auto j = nb.list[k];
    const Vec3 r = nb.r_ij(i, j);
    const double volume = nb.mass(i, j) / density(j);
    const Vec3 g = nb.grad_W(i, j, r) * volume;
    sum += g * (value(j) - phi_i);
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) B[a][b] += g[a] * r[b];
  }
  return solve_renormalised(B, nb.kernel.dimension(), min_eigenvalue, sum, result);
}

// The gradient of a vector field, row a = <grad phi_a>_i: Eq. (19) for each component with the
// Bonet & Lok correction B_i^{-1} where B_i is well conditioned (exact for a linear field), the
// uncorrected volume form sum_j V_j (phi_j - phi_i) (x) grad W_ij elsewhere.
template <class Density, class Value>
std::array<Vec3, 3> vector_gradient(const Neighbourhood &nb, std::size_t i, Density density,
                                    Value value, double min_eigenvalue) {
  const Vec3 phi_i = value(i);
  std::array<Vec3, 3> sum{};
  double B[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  for (auto k = nb.list.begin(i); k < nb.list.end(i); ++k) {
    const auto j = nb.list[k];
    const Vec3 r = nb.r_ij(i, j);
    const Vec3 g = nb.grad_W(i, j, r) * (nb.mass(i, j) / density(j));
    const Vec3 d = value(j) - phi_i;
    for (int a = 0; a < 3; ++a) sum[a] += g * d[a];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) B[a][b] += g[a] * r[b];
  }
  std::array<Vec3, 3> result = sum;
  for (int a = 0; a < 3; ++a) {
    Vec3 corrected;
    if (!solve_renormalised(B, nb.kernel.dimension(), min_eigenvalue, sum[a], corrected)) return sum;
    result[a] = corrected;
  }
  return result;
}

// |S| = sqrt(2 S:S) of the strain rate S = (G + G^T) / 2, G[a][b] = d v_a / d x_b.
inline double strain_rate_magnitude(const std::array<Vec3, 3> &G) {
  double ss = 0.0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      const double s_ab = 0.5 * (G[a][b] + G[b][a]);
      ss += s_ab * s_ab;
    }
  return std::sqrt(2.0 * ss);
}

// Eq. (20): <grad phi>_i = rho_i sum_j m_j (phi_j / rho_j^2 + phi_i / rho_i^2) grad W_ij
// (the form the paper uses for the pressure gradient, Eq. (29), and hydraulic gradient, Eq. (57))
template <class Density, class Value>
Vec3 gradient_symmetric(const Neighbourhood &nb, std::size_t i, Density density, Value value) {
  const double rho_i = density(i);
  const double term_i = value(i) / (rho_i * rho_i);
  Vec3 sum;
  for (auto k = nb.list.begin(i); k < nb.list.end(i); ++k) {
    const auto j = nb.list[k];
    const double rho_j = density(j);
    const Vec3 r = nb.r_ij(i, j);
    sum += nb.grad_W(i, j, r) *
           (nb.mass(i, j) * (value(j) / (rho_j * rho_j) + term_i));
  }
  return sum * rho_i;
}

// The pair coefficient of Eq. (21): m_j (rho_i + rho_j)/(rho_i rho_j) (r_ij . grad W)/(r^2 + eta^2)
inline double laplacian_coefficient(const Neighbourhood &nb, std::size_t i, std::size_t j,
                                    const Vec3 &r, double mass_j, double rho_i, double rho_j) {
  const double r2 = norm2(r);
  const double r_dot_grad = r2 * nb.gradient_factor(i, j, std::sqrt(r2));
  return mass_j * (rho_i + rho_j) / (rho_i * rho_j) * r_dot_grad / (r2 + nb.eta2);
}

// Eq. (21): <lap phi>_i = sum_j coefficient_ij (phi_j - phi_i), for scalar or vector phi.
template <class T, class Density, class Value>
T laplacian(const Neighbourhood &nb, std::size_t i, Density density, Value value) {
  const T phi_i = value(i);
  const double rho_i = density(i);
  T sum{};
  for (auto k = nb.list.begin(i); k < nb.list.end(i); ++k) {
    const auto j = nb.list[k];
    const Vec3 r = nb.r_ij(i, j);
    sum += (value(j) - phi_i) * laplacian_coefficient(nb, i, j, r, nb.mass(i, j), rho_i, density(j));
  }
  return sum;
}

// Apparent-volume forms, V_j = m_j / rho_j in every term (in place of m_j / rho_i): the same as
// Eq. (18), (20) and (21) where the density is uniform, and consistent across a jump of the
// apparent density rho_hat = eps rho_f (open water on a porous layer), where the forms with
// m_j / rho_i weigh the two sides unequally and still water does not stay still.

// sum_j V_j (phi_j - phi_i) . grad W_ij     (Eq. (18), (26))
template <class Density, class Value>
double divergence_volume(const Neighbourhood &nb, std::size_t i, Density density, Value value) {
  const Vec3 phi_i = value(i);
  double sum = 0.0;
  for (auto k = nb.list.begin(i); k < nb.list.end(i); ++k) {
    const auto j = nb.list[k];
    const Vec3 r = nb.r_ij(i, j);
    sum += nb.mass(i, j) / density(j) * dot(value(j) - phi_i, nb.grad_W(i, j, r));
  }
  return sum;
}

// sum_j V_j (phi_j + phi_i) grad W_ij       (Eq. (20), (29), (57))
template <class Density, class Value>
Vec3 gradient_symmetric_volume(const Neighbourhood &nb, std::size_t i, Density density, Value value) {
  const double phi_i = value(i);
  Vec3 sum;
  for (auto k = nb.list.begin(i); k < nb.list.end(i); ++k) {
    const auto j = nb.list[k];
    const Vec3 r = nb.r_ij(i, j);
    sum += nb.grad_W(i, j, r) * (nb.mass(i, j) / density(j) * (value(j) + phi_i));
  }
  return sum;
}

// The pair coefficient 2 V_j (r_ij . grad W) / (r^2 + eta^2)   (Eq. (21), (27))
inline double laplacian_volume_coefficient(const Neighbourhood &nb, std::size_t i, std::size_t j,
                                           const Vec3 &r, double volume_j) {
  const double r2 = norm2(r);
  return 2.0 * volume_j * r2 * nb.gradient_factor(i, j, std::sqrt(r2)) / (r2 + nb.eta2);
}

// sum_j coefficient_ij (phi_j - phi_i); with `weight`, sum_j weight(j) coefficient_ij (phi_j - phi_i)
// (a pair coefficient such as a viscosity that varies between particles).
template <class T, class Density, class Value>
T laplacian_volume(const Neighbourhood &nb, std::size_t i, Density density, Value value) {
  return laplacian_volume<T>(nb, i, density, value, [](std::size_t) { return 1.0; });
}
template <class T, class Density, class Value, class Weight>
T laplacian_volume(const Neighbourhood &nb, std::size_t i, Density density, Value value, Weight weight) {
  const T phi_i = value(i);
  T sum{};
  for (auto k = nb.list.begin(i); k < nb.list.end(i); ++k) {
    const auto j = nb.list[k];
    const Vec3 r = nb.r_ij(i, j);
    sum += (value(j) - phi_i) * (laplacian_volume_coefficient(nb, i, j, r, nb.mass(i, j) / density(j)) * weight(j));
  }
  return sum;
}

// Summation density with the particle's own contribution: sum_j m_j W_ij + m_i W(0).
inline double summation_density(const Neighbourhood &nb, std::size_t i) {
  double sum = nb.particles.mass[i] * nb.W(i, i, 0.0);
  for (auto k = nb.list.begin(i); k < nb.list.end(i); ++k) {
    const auto j = nb.list[k];
    sum += nb.mass(i, j) * nb.W(i, j, norm(nb.r_ij(i, j)));
  }
  return sum;
}

// sum_j W(|x_j - x_i|) r0^d (self included) over an infinite regular lattice of spacing r0:
// the value summation_density / rho takes in the bulk of a perfect lattice (close to 1, not 1).
double lattice_kernel_sum(const CubicSplineKernel &kernel, double spacing);

// (1/d) sum_j r_ij . grad W_ij r0^d over the same lattice: the diagonal of the correction matrix
// B = sum_j V_j grad W_ij (x) r_ij of a perfect lattice (B = M I; 1 for the exact kernel integral,
// 0.98 for the cubic spline at h = 1.2 r0 in 3-d). Pair sums of the symmetric gradient on a
// lattice are M times the integral they approximate.
double lattice_gradient_moment(const CubicSplineKernel &kernel, double spacing);

// |sum_j r0^d grad W_ij| at a site of the top layer of a half-space lattice of spacing r0: the
// concentration gradient |grad C| of a flat free surface (0.47 / r0 for the cubic spline at
// h = 1.2 r0 in 2-d), the measure of a cut-off support.
double lattice_surface_gradient(const CubicSplineKernel &kernel, double spacing);

} // namespace isph
