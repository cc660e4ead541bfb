// CubicSplineKernel: normalisation by fine quadrature (2D, 3D), compact support and continuity,
// gradient_factor against a finite difference of value(), the lattice sum at the paper's
// h = 1.2 r0 (Tsuji et al. 2023, after Eq. (21)) against lattice_kernel_sum(), and the zero
// gradient sum at an interior particle of a regular lattice.
#include "isph/box.h"
#include "isph/kernel.h"
#include "isph/neighbours.h"
#include "isph/operators.h"
#include "isph/particles.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <stdexcept>
#include <vector>

namespace {

using isph::Box;
using isph::CubicSplineKernel;
using isph::NeighbourList;
using isph::Particles;
using isph::Vec3;

constexpr double r0 = 0.01;     // particle spacing [m], of the order of the paper's flume runs
constexpr double h = 1.2 * r0;  // the paper's smoothing length

// Midpoint (cell-centred) tensor quadrature of W over [-2h, 2h]^dim with `per_h` cells per h.
double integral_of_w(const CubicSplineKernel &w, int per_h) {
  const int n = 4 * per_h; // cells across the support diameter 4h
  const double dx = 4.0 * w.h() / n;
  const int nz = w.dimension() == 3 ? n : 1;
  double sum = 0.0;
  for (int k = 0; k < nz; ++k) {
    const double z = w.dimension() == 3 ? -2.0 * w.h() + (k + 0.5) * dx : 0.0;
    for (int j = 0; j < n; ++j) {
      const double y = -2.0 * w.h() + (j + 0.5) * dx;
      for (int i = 0; i < n; ++i) {
        const double x = -2.0 * w.h() + (i + 0.5) * dx;
        sum += w.value(std::sqrt(x * x + y * y + z * z));
      }
    }
  }
  return sum * std::pow(dx, w.dimension());
}

TEST(Kernel, NormalisedIn2D) {
  const CubicSplineKernel w(2, h);
  const double integral = integral_of_w(w, 400);
  std::printf("[ measured ] 2D integral of W - 1 = %.3e\n", integral - 1.0);
  // Midpoint quadrature with h/400 cells: measured error 2e-13 (W is C2 with compact support,
  // so the rule converges fast); 1e-6 is the normalisation accuracy asked for.
  EXPECT_NEAR(integral, 1.0, 1e-6);
}

TEST(Kernel, NormalisedIn3D) {
  const CubicSplineKernel w(3, h);
  const double integral = integral_of_w(w, 60);
  std::printf("[ measured ] 3D integral of W - 1 = %.3e\n", integral - 1.0);
  // Midpoint quadrature with h/60 cells (240^3 points): measured error 2e-12; 1e-6 is the
  // normalisation accuracy asked for, well above that quadrature error.
  EXPECT_NEAR(integral, 1.0, 1e-6);
}

TEST(Kernel, NormalisationHoldsForAnyH) {
  // sigma scales as h^-dim: the integral must not depend on h (a wrong power would show here).
  for (int dim : {2, 3})
    for (double hh : {1e-3, 1.0, 7.5}) {
      const CubicSplineKernel w(dim, hh);
      // Coarser grid than above (h/40): measured error 5e-10 (2D), 7e-11 (3D) for every h, as
      // it depends only on cells per h; 1e-6 is the normalisation accuracy asked for.
      EXPECT_NEAR(integral_of_w(w, 40), 1.0, 1e-6) << "dim " << dim << " h " << hh;
    }
}

TEST(Kernel, CompactSupportAndContinuity) {
  for (int dim : {2, 3}) {
    const CubicSplineKernel w(dim, h);
    EXPECT_DOUBLE_EQ(w.support(), 2.0 * h);
    EXPECT_EQ(w.value(2.0 * h), 0.0);
    EXPECT_EQ(w.value(2.5 * h), 0.0);
    EXPECT_EQ(w.gradient_factor(2.0 * h), 0.0);
    EXPECT_EQ(w.gradient_factor(3.0 * h), 0.0);
    EXPECT_GT(w.value(2.0 * h * (1.0 - 1e-6)), 0.0);

    const double sigma = dim == 3 ? 1.0 / (M_PI * h * h * h) : 10.0 / (7.0 * M_PI * h * h);
    // Rounding of the relative expressions (a handful of flops on O(1) values).
    const double roundoff = 1e-14;
    EXPECT_NEAR(w.value(0.0) / sigma, 1.0, roundoff);
    EXPECT_NEAR(w.value(h) / sigma, 0.25, roundoff);

    // Continuity at q = 1 of W and of -W'/r (both branches give sigma/4 and 3 sigma/(4 h^2)).
    const double below = h * (1.0 - 1e-12), above = h * (1.0 + 1e-12);
    // W is C2, so across q = 1 +- 1e-12 it changes by ~1e-12 W'(h) h = O(1e-12) sigma.
    EXPECT_NEAR(w.value(below) / sigma, w.value(above) / sigma, 1e-11);
    EXPECT_NEAR(w.gradient_factor(below) * h * h / sigma, 0.75, 1e-11);
    EXPECT_NEAR(w.gradient_factor(above) * h * h / sigma, 0.75, 1e-11);
    // Just inside the support W and its derivative vanish continuously (as (2-q)^3, (2-q)^2).
    const double q_edge = 2.0 - 1e-4;
    // W = sigma (1e-4)^3 / 4; 2 - q carries a rounding of 1e-16 / 1e-4 = 1e-12 relative, so
    // 1e-20 (4e-8 relative) is a loose round-off bound that still pins the cubic power.
    EXPECT_NEAR(w.value(q_edge * h) / sigma, 0.25e-12, 1e-20);
    // -W'/r = sigma 0.75 (2-q)^2 / (q h^2) = 3.75e-9 sigma / h^2; below 1e-8 pins the square.
    EXPECT_LT(w.gradient_factor(q_edge * h) * h * h / sigma, 1e-8);
    // Finite at r = 0: -W'/r -> 3 sigma / h^2.
    EXPECT_NEAR(w.gradient_factor(0.0) * h * h / sigma, 3.0, roundoff);
  }
}

TEST(Kernel, RejectsBadArguments) {
  EXPECT_THROW(CubicSplineKernel(1, h), std::invalid_argument);
  EXPECT_THROW(CubicSplineKernel(4, h), std::invalid_argument);
  EXPECT_THROW(CubicSplineKernel(2, 0.0), std::invalid_argument);
  EXPECT_THROW(CubicSplineKernel(3, -h), std::invalid_argument);
}

TEST(Kernel, GradientFactorMatchesFiniteDifference) {
  for (int dim : {2, 3}) {
    const CubicSplineKernel w(dim, h);
    const double scale = w.gradient_factor(0.0); // 3 sigma / h^2, the largest |W'/r|
    double worst = 0.0;
    for (int k = 1; k < 200; ++k) {
      const double r = 2.0 * h * k / 200.0;
      if (std::abs(r - h) < 1e-3 * h) continue; // the third derivative jumps at q = 1
      const double dr = 1e-5 * h;
      const double dwdr = (w.value(r + dr) - w.value(r - dr)) / (2.0 * dr);
      const double fd = -dwdr / r;
      const double err = std::abs(w.gradient_factor(r) - fd) / scale;
      worst = std::max(worst, err);
      // Central difference: truncation dr^2 W'''/6 ~ 1e-10 relative, round-off
      // a few eps W / (dr r) ~ 1e-16 / (1e-5 q) ~ 1e-9 relative at the smallest q = 0.01;
      // measured worst 2.6e-9 (2D, 3D), so 1e-8 leaves room and catches any wrong coefficient.
      EXPECT_LT(err, 1e-8) << "dim " << dim << " q " << r / h;
    }
    std::printf("[ measured ] %dD |gradient_factor - FD| / max = %.3e\n", dim, worst);
    // The gradient points from i to j: grad W(r_ij) = gradient_factor(r) r_ij, with a positive
    // factor because W decreases with r.
    const Vec3 r_ij(0.3 * h, -0.4 * h, 0.5 * h);
    const Vec3 g = w.gradient(r_ij, isph::norm(r_ij));
    EXPECT_GT(isph::dot(g, r_ij), 0.0);
  }
}

// A regular lattice of spacing r0 filling a periodic box of n^dim cells.
struct PeriodicLattice {
  Particles particles;
  Box box;
  NeighbourList list;
};

PeriodicLattice periodic_lattice(int dim, int n, double cutoff) {
  PeriodicLattice l;
  l.box.lo = Vec3(0, 0, 0);
  l.box.hi = Vec3(n * r0, n * r0, dim == 3 ? n * r0 : r0);
  l.box.periodic = {true, true, dim == 3};
  const int nz = dim == 3 ? n : 1;
  std::int64_t id = 0;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        l.particles.add(id++, isph::Kind::fluid,
                        Vec3((i + 0.5) * r0, (j + 0.5) * r0, dim == 3 ? (k + 0.5) * r0 : 0.0),
                        1000.0 * std::pow(r0, dim));
  l.list.build(l.particles.position, l.box, cutoff, l.box.lo, l.box.hi);
  return l;
}

TEST(Kernel, LatticeSumAtPaperSmoothingLength) {
  for (int dim : {2, 3}) {
    const CubicSplineKernel w(dim, h);
    // Direct sum over lattice offsets, reaching well past the support.
    double direct = 0.0;
    const int reach = 5;
    for (int a = -reach; a <= reach; ++a)
      for (int b = -reach; b <= reach; ++b)
        for (int c = (dim == 3 ? -reach : 0); c <= (dim == 3 ? reach : 0); ++c)
          direct += w.value(r0 * std::sqrt(double(a * a + b * b + c * c)));
    direct *= std::pow(r0, dim);

    // The same through the neighbour list and summation_density on a periodic lattice.
    const PeriodicLattice l = periodic_lattice(dim, 10, w.support());
    const isph::Neighbourhood nb{l.particles, l.list, w, l.box, 1e-4 * 0.25 * h * h};
    const double rho = 1000.0;
    const double via_list = isph::summation_density(nb, 0) / rho;

    const double library = isph::lattice_kernel_sum(w, r0);
    std::printf("[ measured ] %dD lattice sum at h = 1.2 r0: %.10f (direct %.10f, list %.10f)\n",
                dim, library, direct, via_list);
    // The same finite sum (~50-500 terms of at most W(0) r0^d ~ 0.5) in another order:
    // accumulated rounding ~1e-14 (measured: agreement to all 10 printed digits), bound 1e-13.
    EXPECT_NEAR(library, direct, 1e-13);
    EXPECT_NEAR(via_list, direct, 1e-13);
    // Every particle of a periodic lattice sees the same sum.
    for (std::size_t i = 0; i < l.particles.size(); ++i)
      ASSERT_NEAR(isph::summation_density(nb, i) / rho, direct, 1e-13) << "particle " << i;
    // Lattice quadrature of the cubic spline at h = 1.2 r0: measured 0.99976 (2D) and
    // 1.00081 (3D); a midpoint rule with 1.2 points per h has error O(1e-3), so 2e-3 is its
    // bound (a wrong sigma, off by > 10% for the usual mistakes, fails).
    EXPECT_NEAR(library, 1.0, 2e-3);
  }
}

TEST(Kernel, ZeroGradientSumOnRegularLattice) {
  // In a periodic lattice every particle is interior: the full support is filled.
  for (int dim : {2, 3}) {
    const CubicSplineKernel w(dim, h);
    const PeriodicLattice l = periodic_lattice(dim, 10, w.support());
    const isph::Neighbourhood nb{l.particles, l.list, w, l.box, 0.0};
    const double scale = w.gradient_factor(0.0) * r0; // size of one term |grad W| at r ~ r0
    double worst = 0.0;
    for (std::size_t i = 0; i < l.particles.size(); ++i) {
      Vec3 sum;
      for (auto k = l.list.begin(i); k < l.list.end(i); ++k) {
        const Vec3 r = nb.r_ij(i, l.list[k]);
        sum += w.gradient(r, isph::norm(r));
      }
      worst = std::max(worst, isph::norm(sum) / scale);
      // Opposite neighbours cancel pairwise; rounding of positions (x ~ 10 r0, eps 1e-16)
      // leaves ~1e-15 per term, summed over <= 80 neighbours: 1e-12 relative to one term.
      ASSERT_LT(isph::norm(sum) / scale, 1e-12) << "particle " << i;
    }
    std::printf("[ measured ] %dD |sum_j grad W_ij| / |grad W(r0)| = %.3e\n", dim, worst);
  }
}

} // namespace
