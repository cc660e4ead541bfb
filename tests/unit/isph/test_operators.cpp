// SPH operators of Tsuji et al. (2023), Eq. (17)-(21), and the corrected gradient, on fields
// with analytic derivatives: gradients and divergence of linear fields, the Laplacian of a
// quadratic field, on regular and jittered lattices in 2D and 3D at the paper's h = 1.2 r0 and
// eta^2 = 1e-4 (h/2)^2. Interior particles only (more than r_e = 2h from the edge of the
// particle block), except for the corrected gradient, which is exact for a linear field also
// where the support is cut.
//
// Where the errors come from, which sets the tolerances:
// - regular lattice: for a linear field every operator reduces to the lattice second moment
//   sum_j V_j grad W_ij (x) r_ij = b I (cubic symmetry), and b - 1 is the lattice quadrature
//   error of the cubic spline at 1.2 points per h (measured below: b = 0.9908 in 2D, 0.9817 in
//   3D). So the regular-lattice errors are predicted to round-off from b.
// - jittered lattice (uniform jitter of +-0.05 or +-0.1 r0 per axis, fixed seed): the disorder
//   perturbs that moment by O(jitter) and the odd moment sum_j V_j grad W_ij = O(jitter / h) no
//   longer vanishes, independently of r0 (the disorder is relative to r0).
#include "isph/box.h"
#include "isph/kernel.h"
#include "isph/neighbours.h"
#include "isph/operators.h"
#include "isph/particles.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <initializer_list>
#include <random>
#include <string>
#include <vector>

namespace {

using isph::Box;
using isph::CubicSplineKernel;
using isph::NeighbourList;
using isph::Particles;
using isph::Vec3;

constexpr double r0 = 0.01;    // particle spacing [m]
constexpr double h = 1.2 * r0; // the paper's smoothing length
constexpr double rho = 1000.0; // water density; m_j / rho_j = r0^dim
constexpr double eta2 = 1e-4 * 0.25 * h * h; // the paper's eta^2 in Eq. (21)

// Round-off allowance for a sum of ~20-80 neighbour terms, each carrying a few ulps, relative
// to the result: measured below 3e-14 except Eq. (20) on the regular lattice, 1.6e-13 (its
// terms phi_j grad W are ~50 times the result, |phi| / h against |a|); 1e-12 bounds both.
constexpr double roundoff = 1e-12;

// A block of n^dim particles on a lattice of spacing r0 (cell centres of [0, n r0]^dim), each
// displaced by a uniform random jitter in [-jitter, jitter] r0 per axis (fixed seed), in a
// bounded box. `fill` < 1 keeps only particles with y < fill * n r0 (a cut support at the top).
struct Cloud {
  int dim;
  double length; // n r0
  Particles particles;
  Box box;
  NeighbourList list;
  CubicSplineKernel kernel;
  std::vector<std::size_t> interior; // more than 2h from every face of the block

  Cloud(int dimension, int n, double jitter, unsigned seed = 12345u, double fill = 1.0)
      : dim(dimension), length(n * r0), kernel(dimension, h) {
    std::mt19937 gen(seed);
    // Uniform in (-1, 1) from the raw mt19937 stream, which the standard fixes: portable.
    auto uniform = [&gen] { return 2.0 * (gen() + 0.5) / 4294967296.0 - 1.0; };
    const int nz = dim == 3 ? n : 1;
    std::int64_t id = 0;
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          Vec3 x((i + 0.5) * r0, (j + 0.5) * r0, dim == 3 ? (k + 0.5) * r0 : 0.0);
          const double jx = uniform(), jy = uniform(), jz = uniform();
          x += Vec3(jx, jy, dim == 3 ? jz : 0.0) * (jitter * r0);
          if (x.y >= fill * length) continue;
          particles.add(id++, isph::Kind::fluid, x, rho * std::pow(r0, dim));
        }
    box.lo = Vec3(-r0, -r0, dim == 3 ? -r0 : -0.5 * r0);
    box.hi = Vec3(length + r0, length + r0, dim == 3 ? length + r0 : 0.5 * r0);
    list.build(particles.position, box, kernel.support(), box.lo, box.hi);
    const double top = fill * length;
    for (std::size_t i = 0; i < particles.size(); ++i) {
      const Vec3 &x = particles.position[i];
      bool inside = x.x > 2 * h && x.x < length - 2 * h && x.y > 2 * h && x.y < top - 2 * h;
      if (dim == 3) inside = inside && x.z > 2 * h && x.z < length - 2 * h;
      if (inside) interior.push_back(i);
    }
  }

  isph::Neighbourhood neighbourhood() const { return {particles, list, kernel, box, eta2}; }
  Vec3 centre() const { return Vec3(0.5 * length, 0.5 * length, dim == 3 ? 0.5 * length : 0.0); }

  // sum_j V_j grad W_ij, the odd moment that vanishes on a regular lattice.
  Vec3 zeroth_moment(std::size_t i) const {
    Vec3 s;
    for (auto k = list.begin(i); k < list.end(i); ++k) {
      const auto j = list[k];
      const Vec3 r = box.minimum_image(particles.position[j] - particles.position[i]);
      s += kernel.gradient(r, isph::norm(r)) * (particles.mass[j] / rho);
    }
    return s;
  }
};

int block_size(int dim) { return dim == 3 ? 16 : 30; } // 4096 / 900 particles

double uniform_density(std::size_t) { return rho; }

// b with sum_j V grad W_ij (x) r_ij = b I on the infinite regular lattice, and b_eta, the same
// with the factor r^2 / (r^2 + eta^2) of Eq. (21). Summed directly over lattice offsets.
struct SecondMoment {
  double b = 0.0, b_eta = 0.0;
};
SecondMoment lattice_second_moment(int dim) {
  const CubicSplineKernel w(dim, h);
  SecondMoment m;
  const int reach = 4;
  for (int a = -reach; a <= reach; ++a)
    for (int b = -reach; b <= reach; ++b)
      for (int c = (dim == 3 ? -reach : 0); c <= (dim == 3 ? reach : 0); ++c) {
        const Vec3 r = Vec3(a, b, c) * r0;
        const double r2 = isph::norm2(r);
        const double term = w.gradient_factor(std::sqrt(r2)) * r.x * r.x * std::pow(r0, dim);
        m.b += term;
        if (r2 > 0) m.b_eta += term * r2 / (r2 + eta2);
      }
  return m;
}

// A linear scalar field phi = c + a . x, gradient a.
struct Linear {
  double c;
  Vec3 a;
  double operator()(const Vec3 &x) const { return c + dot(a, x); }
};
Linear linear_field(int dim) { return {1.5, Vec3(2.0, -3.0, dim == 3 ? 0.5 : 0.0)}; }

std::string label(int dim, double jitter) {
  char s[64];
  std::snprintf(s, sizeof s, "%dD jitter %.2f r0", dim, jitter);
  return s;
}

// max over interior particles of |<grad phi>_i - a| / |a|, for Eq. (19) or Eq. (20).
template <class Op> double gradient_error(const Cloud &cloud, const Linear &phi, Op op) {
  const auto nb = cloud.neighbourhood();
  auto value = [&](std::size_t j) { return phi(cloud.particles.position[j]); };
  double worst = 0.0;
  for (std::size_t i : cloud.interior) {
    const Vec3 g = op(nb, i, uniform_density, value);
    worst = std::max(worst, isph::norm(g - phi.a) / isph::norm(phi.a));
  }
  return worst;
}
auto eq19 = [](const auto &nb, std::size_t i, auto d, auto v) { return isph::gradient(nb, i, d, v); };
auto eq20 = [](const auto &nb, std::size_t i, auto d, auto v) {
  return isph::gradient_symmetric(nb, i, d, v);
};

TEST(Operators, LatticeSecondMomentIsCloseToIdentity) {
  for (int dim : {2, 3}) {
    const SecondMoment m = lattice_second_moment(dim);
    std::printf("[ measured ] %dD lattice second moment b = %.6f, with eta: %.6f\n", dim, m.b,
                m.b_eta);
    // Lattice quadrature of the cubic spline's moment at 1.2 points per h: -W'(r) r is only
    // C1, so the error is O(1e-2) (measured 9e-3 in 2D, 1.8e-2 in 3D); 2.5e-2 bounds it and the
    // regular-lattice gradient must be O(1e-2) or better.
    EXPECT_NEAR(m.b, 1.0, 2.5e-2);
    // eta^2 / r^2 <= 1e-4 (h/2)^2 / r0^2 = 3.6e-5 at the nearest neighbour.
    EXPECT_NEAR(m.b_eta, m.b, 3.6e-5 * std::abs(m.b));
  }
}

TEST(Operators, LatticeSurfaceGradientIsTheTopRowsGradC) {
  // The top row of a regular block cut at half its height, away from the side faces: its
  // sum_j V_j grad W_ij (grad C) points down into the water with the lattice sum's length;
  // the row below has a small fraction of it (the free-surface correction's threshold sits
  // between the two, FluidSolver::correct).
  for (int dim : {2, 3}) {
    const Cloud cloud(dim, block_size(dim), 0.0, 12345u, 0.5);
    const double expected = isph::lattice_surface_gradient(cloud.kernel, r0);
    const double top = (std::floor(0.5 * block_size(dim)) - 0.5) * r0;
    int rows[2] = {0, 0};
    for (std::size_t i = 0; i < cloud.particles.size(); ++i) {
      const Vec3 &x = cloud.particles.position[i];
      bool away = x.x > 2 * h && x.x < cloud.length - 2 * h;
      if (dim == 3) away = away && x.z > 2 * h && x.z < cloud.length - 2 * h;
      const Vec3 g = cloud.zeroth_moment(i);
      if (away && std::abs(x.y - top) < 0.1 * r0) {
        ++rows[0];
        EXPECT_NEAR(g.y, -expected, roundoff * expected);
        EXPECT_NEAR(std::hypot(g.x, g.z), 0.0, roundoff * expected);
      } else if (away && std::abs(x.y - (top - r0)) < 0.1 * r0) {
        ++rows[1];
        EXPECT_LT(isph::norm(g), 0.1 * expected);
      }
    }
    EXPECT_GT(rows[0], 0);
    EXPECT_GT(rows[1], 0);
    std::printf("[ measured ] %dD lattice surface |grad C| r0 = %.4f\n", dim, expected * r0);
  }
}

TEST(Operators, InteriorIsLargeEnough) {
  for (int dim : {2, 3}) {
    const Cloud cloud(dim, block_size(dim), 0.1);
    EXPECT_GT(cloud.interior.size(), dim == 3 ? 1000u : 500u);
  }
}

TEST(Operators, InterpolationOfConstantOnRegularLattice) {
  // Eq. (17) sums over neighbours only (the set S_i excludes i): <1>_i = lattice sum - V W(0).
  for (int dim : {2, 3}) {
    const Cloud cloud(dim, block_size(dim), 0.0);
    const auto nb = cloud.neighbourhood();
    const double expected =
        isph::lattice_kernel_sum(cloud.kernel, r0) - std::pow(r0, dim) * cloud.kernel.value(0.0);
    for (std::size_t i : cloud.interior)
      ASSERT_NEAR(isph::interpolate<double>(nb, i, uniform_density, [](std::size_t) { return 1.0; }),
                  expected, roundoff)
          << "particle " << i;
  }
}

TEST(Operators, GradientOfLinearFieldRegularLattice) {
  for (int dim : {2, 3}) {
    const Cloud cloud(dim, block_size(dim), 0.0);
    const double b = lattice_second_moment(dim).b;
    const double err = gradient_error(cloud, linear_field(dim), eq19);
    std::printf("[ measured ] Eq. (19) %s: max |grad - a|/|a| = %.3e\n", label(dim, 0).c_str(), err);
    // Eq. (19) of a linear field is b a exactly on a regular lattice: the error is |b - 1|.
    EXPECT_NEAR(err, std::abs(b - 1.0), roundoff) << label(dim, 0);
    // ... which is the O(1e-2) kernel quadrature error (see LatticeSecondMomentIsCloseToIdentity).
    EXPECT_LT(err, 2.5e-2) << label(dim, 0);
  }
}

TEST(Operators, GradientOfLinearFieldJitteredLattice) {
  for (int dim : {2, 3}) {
    const double b = lattice_second_moment(dim).b;
    double previous = 0.0;
    for (double jitter : {0.05, 0.1}) {
      const Cloud cloud(dim, block_size(dim), jitter);
      const double err = gradient_error(cloud, linear_field(dim), eq19);
      std::printf("[ measured ] Eq. (19) %s: max |grad - a|/|a| = %.3e = |b-1| + %.2f jitter\n",
                  label(dim, jitter).c_str(), err, (err - std::abs(b - 1.0)) / jitter);
      // Disorder perturbs the second moment linearly in the jitter: measured |b - 1| + 0.96 to
      // 1.24 x jitter (max over 600-1300 particles); 2 x jitter leaves room for another seed.
      EXPECT_LT(err, std::abs(b - 1.0) + 2.0 * jitter) << label(dim, jitter);
      // Less disorder, smaller error.
      EXPECT_GT(err, previous) << label(dim, jitter);
      previous = err;
    }
  }
}

TEST(Operators, GradientCorrectedExactForLinearFieldAlsoAtCutSupport) {
  for (int dim : {2, 3})
    for (double jitter : {0.0, 0.1})
      for (double fill : {1.0, 0.5}) {
        const Cloud cloud(dim, dim == 3 ? 12 : 24, jitter, 777u, fill);
        const Linear phi = linear_field(dim);
        const auto nb = cloud.neighbourhood();
        auto value = [&](std::size_t j) { return phi(cloud.particles.position[j]); };
        double worst = 0.0;
        std::size_t refused = 0;
        // Every particle, faces, edges and corners included, where the support is cut.
        for (std::size_t i = 0; i < cloud.particles.size(); ++i) {
          Vec3 g(-7, -7, -7);
          // A threshold far below the full-support value 1: only the exactness is tested here.
          if (!isph::gradient_corrected(nb, i, uniform_density, value, 1e-3, g)) {
            ++refused;
            continue;
          }
          worst = std::max(worst, isph::norm(g - phi.a) / isph::norm(phi.a));
        }
        std::printf("[ measured ] corrected %s fill %.1f: max |grad - a|/|a| = %.3e, refused %zu\n",
                    label(dim, jitter).c_str(), fill, worst, refused);
        // B^-1 B a = a: round-off amplified by the condition of B, at most ~10 at a corner.
        EXPECT_LT(worst, 10 * roundoff) << label(dim, jitter) << " fill " << fill;
        // A lattice corner still has a quarter (2D) or eighth (3D) of the support: none refused.
        EXPECT_EQ(refused, 0u) << label(dim, jitter) << " fill " << fill;
      }
}

// The velocity gradient of the Smagorinsky eddy viscosity (Eq. (5)): the corrected tensor is
// exact for a linear vector field at every particle, cut supports included, and |S| of a simple
// shear v = (gamma y, 0, 0) is gamma.
TEST(Operators, VectorGradientExactForLinearFieldAndStrainRateOfShear) {
  for (int dim : {2, 3})
    for (double jitter : {0.0, 0.1})
      for (double fill : {1.0, 0.5}) {
        const Cloud cloud(dim, dim == 3 ? 12 : 24, jitter, 4242u, fill);
        const auto nb = cloud.neighbourhood();
        // v_a = c_a + A_ab x_b with a full (non-symmetric) A in the first dim axes.
        const double A[3][3] = {{0.7, -1.3, 0.4}, {2.1, 0.2, -0.9}, {-0.5, 1.1, 0.3}};
        auto value = [&](std::size_t j) {
          const Vec3 &x = cloud.particles.position[j];
          Vec3 v(0.3, -0.2, 0.1);
          for (int a = 0; a < dim; ++a)
            for (int b = 0; b < dim; ++b) v[a] += A[a][b] * x[b];
          return v;
        };
        double worst = 0.0;
        for (std::size_t i = 0; i < cloud.particles.size(); ++i) {
          const auto G = isph::vector_gradient(nb, i, uniform_density, value, 1e-3);
          for (int a = 0; a < dim; ++a)
            for (int b = 0; b < dim; ++b) worst = std::max(worst, std::abs(G[a][b] - A[a][b]));
        }
        // As the scalar corrected gradient: round-off times the condition of B (|A| ~ 1).
        EXPECT_LT(worst, 10 * roundoff) << label(dim, jitter) << " fill " << fill;
      }
  const double gamma = 3.7;
  std::array<Vec3, 3> shear{};
  shear[0].y = gamma; // d v_x / d y
  EXPECT_NEAR(isph::strain_rate_magnitude(shear), gamma, 1e-14 * gamma);
  // A rigid rotation has no strain: no eddy viscosity.
  std::array<Vec3, 3> rotation{};
  rotation[0].y = gamma;
  rotation[1].x = -gamma;
  EXPECT_NEAR(isph::strain_rate_magnitude(rotation), 0.0, 1e-14 * gamma);
}

TEST(Operators, GradientCorrectedRefusesTooFewNeighbours) {
  // Two particles only: B has rank 1, its smallest eigenvalue is 0, the call must refuse and
  // leave the result untouched.
  for (int dim : {2, 3}) {
    Particles p;
    p.add(0, isph::Kind::fluid, Vec3(0, 0, 0), rho * std::pow(r0, dim));
    p.add(1, isph::Kind::fluid, Vec3(r0, 0, 0), rho * std::pow(r0, dim));
    Box box;
    box.lo = Vec3(-1, -1, -1);
    box.hi = Vec3(1, 1, 1);
    NeighbourList list;
    const CubicSplineKernel w(dim, h);
    list.build(p.position, box, w.support(), box.lo, box.hi);
    const isph::Neighbourhood nb{p, list, w, box, eta2};
    Vec3 g(-7, -7, -7);
    auto value = [&](std::size_t j) { return 2.0 * p.position[j].x; };
    EXPECT_FALSE(isph::gradient_corrected(nb, 0, uniform_density, value, 1e-3, g));
    EXPECT_EQ(g.x, -7.0);
    EXPECT_EQ(g.y, -7.0);
    EXPECT_EQ(g.z, -7.0);
  }
}

TEST(Operators, SolveRenormalisedThresholdIsSmallestEigenvalue) {
  // B = R diag(l) R^T + K (K antisymmetric: not seen by the eigenvalue test, but solved with).
  const double c = std::cos(0.3), s = std::sin(0.3);
  const double R[3][3] = {{c, -s, 0}, {s, c, 0}, {0, 0, 1}};
  const double R2[3][3] = {{1, 0, 0}, {0, c, -s}, {0, s, c}};
  for (int dim : {2, 3}) {
    const double l[3] = {1.2, 0.4, dim == 3 ? 0.3 : 0.0};
    const double smallest = dim == 3 ? 0.3 : 0.4;
    double Q[3][3] = {}, B[3][3] = {};
    // Q = R (R2 in 3D) so that the 3D matrix is not block-diagonal.
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        for (int k = 0; k < 3; ++k) Q[a][b] += R[a][k] * (dim == 3 ? R2[k][b] : (k == b ? 1 : 0));
    for (int a = 0; a < dim; ++a)
      for (int b = 0; b < dim; ++b) {
        for (int k = 0; k < dim; ++k) B[a][b] += Q[a][k] * l[k] * Q[b][k];
        B[a][b] += (a < b ? 0.05 : (a > b ? -0.05 : 0.0));
      }
    const Vec3 x_true(0.7, -1.3, dim == 3 ? 2.1 : 0.0);
    Vec3 rhs;
    for (int a = 0; a < dim; ++a)
      for (int b = 0; b < dim; ++b) rhs[a] += B[a][b] * x_true[b];
    Vec3 x(9, 9, 9);
    // The closed-form eigenvalue is accurate to round-off: 1e-9 either side of it decides.
    EXPECT_FALSE(isph::solve_renormalised(B, dim, smallest + 1e-9, rhs, x)) << dim << "D";
    EXPECT_EQ(x.x, 9.0);
    ASSERT_TRUE(isph::solve_renormalised(B, dim, smallest - 1e-9, rhs, x)) << dim << "D";
    // Solution of a well-conditioned (condition ~4) system: round-off.
    EXPECT_NEAR(x.x, x_true.x, roundoff);
    EXPECT_NEAR(x.y, x_true.y, roundoff);
    EXPECT_NEAR(x.z, x_true.z, roundoff);
  }
}

TEST(Operators, GradientSymmetricOfLinearFieldRegularLattice) {
  for (int dim : {2, 3}) {
    const Cloud cloud(dim, block_size(dim), 0.0);
    const double b = lattice_second_moment(dim).b;
    const double err = gradient_error(cloud, linear_field(dim), eq20);
    std::printf("[ measured ] Eq. (20) %s: max |grad - a|/|a| = %.3e\n", label(dim, 0).c_str(), err);
    // The odd moment vanishes by symmetry, so Eq. (20) = Eq. (19) = b a.
    EXPECT_NEAR(err, std::abs(b - 1.0), roundoff) << label(dim, 0);
    EXPECT_LT(err, 2.5e-2) << label(dim, 0);
  }
}

TEST(Operators, GradientSymmetricOfLinearFieldJitteredLattice) {
  // Eq. (20) is not zeroth-order consistent: at uniform density it equals Eq. (19) plus
  // 2 phi_i sum_j V_j grad W_ij, so on disordered particles its error grows with |phi_i| / h
  // (measured up to 7 |a| and 14 |a| at jitter 0.05 and 0.1 r0 for phi = 1.5 + a . x). What is
  // tested: that decomposition to round-off, and the size of the odd moment.
  for (int dim : {2, 3})
    for (double jitter : {0.05, 0.1}) {
      const Cloud cloud(dim, block_size(dim), jitter);
      const Linear phi = linear_field(dim);
      const auto nb = cloud.neighbourhood();
      auto value = [&](std::size_t j) { return phi(cloud.particles.position[j]); };
      double worst = 0.0, worst_identity = 0.0, worst_moment = 0.0;
      for (std::size_t i : cloud.interior) {
        const Vec3 g20 = isph::gradient_symmetric(nb, i, uniform_density, value);
        const Vec3 g19 = isph::gradient(nb, i, uniform_density, value);
        const Vec3 s = cloud.zeroth_moment(i);
        worst = std::max(worst, isph::norm(g20 - phi.a) / isph::norm(phi.a));
        // Scale: the size of the terms, |phi_i| / h.
        const double scale = std::abs(value(i)) / h + isph::norm(phi.a);
        worst_identity =
            std::max(worst_identity, isph::norm(g20 - g19 - s * (2.0 * value(i))) / scale);
        worst_moment = std::max(worst_moment, isph::norm(s) * h);
      }
      std::printf("[ measured ] Eq. (20) %s: max |grad - a|/|a| = %.3e, identity %.1e, "
                  "|sum V grad W| h = %.3f jitter\n",
                  label(dim, jitter).c_str(), worst, worst_identity, worst_moment / jitter);
      EXPECT_LT(worst_identity, roundoff) << label(dim, jitter);
      // The odd moment is linear in the disorder: measured max 1.9 (2D) and 1.75 (3D) x
      // jitter / h over the interior; 3 leaves room for the spread of a maximum over another seed.
      EXPECT_LT(worst_moment, 3.0 * jitter) << label(dim, jitter);
    }
}

// v = b + A x, div v = tr A.
struct LinearVector {
  int dim;
  double A[3][3] = {{2, -1, 0.5}, {3, 1, -2}, {0.25, 4, -1.5}};
  Vec3 b{0.3, -0.7, 1.1};
  Vec3 operator()(const Vec3 &x) const {
    Vec3 v;
    for (int r = 0; r < dim; ++r) {
      v[r] = b[r];
      for (int c = 0; c < dim; ++c) v[r] += A[r][c] * x[c];
    }
    return v;
  }
  double trace() const { return dim == 3 ? A[0][0] + A[1][1] + A[2][2] : A[0][0] + A[1][1]; }
  double norm() const { // Frobenius norm, the size of the velocity gradient
    double s = 0;
    for (int r = 0; r < dim; ++r)
      for (int c = 0; c < dim; ++c) s += A[r][c] * A[r][c];
    return std::sqrt(s);
  }
};

double divergence_error(const Cloud &cloud, const LinearVector &v) {
  const auto nb = cloud.neighbourhood();
  auto value = [&](std::size_t j) { return v(cloud.particles.position[j]); };
  double worst = 0.0;
  for (std::size_t i : cloud.interior)
    worst = std::max(worst, std::abs(isph::divergence(nb, i, uniform_density, value) - v.trace()));
  return worst;
}

TEST(Operators, DivergenceOfLinearVectorFieldRegularLattice) {
  for (int dim : {2, 3}) {
    const Cloud cloud(dim, block_size(dim), 0.0);
    const LinearVector v{dim};
    const double b = lattice_second_moment(dim).b;
    const double err = divergence_error(cloud, v);
    std::printf("[ measured ] Eq. (18) %s: max |div - tr A| / |tr A| = %.3e\n",
                label(dim, 0).c_str(), err / std::abs(v.trace()));
    // Eq. (18) of a linear field is b tr A exactly on a regular lattice.
    EXPECT_NEAR(err, std::abs((b - 1.0) * v.trace()), roundoff * v.norm()) << label(dim, 0);
  }
}

TEST(Operators, DivergenceOfLinearVectorFieldJitteredLattice) {
  for (int dim : {2, 3}) {
    const double b = lattice_second_moment(dim).b;
    for (double jitter : {0.05, 0.1}) {
      const Cloud cloud(dim, block_size(dim), jitter);
      const LinearVector v{dim};
      const double err = divergence_error(cloud, v) / v.norm();
      std::printf("[ measured ] Eq. (18) %s: max |div - tr A| / |A| = %.3e = |b-1| + %.2f jitter\n",
                  label(dim, jitter).c_str(), err, (err - std::abs(b - 1.0)) / jitter);
      // As the gradient, the second moment is off by O(jitter): measured |b - 1| + 0.2 to
      // 0.56 x jitter (the trace averages part of it out); 1.0 x jitter leaves room.
      EXPECT_LT(err, std::abs(b - 1.0) + 1.0 * jitter) << label(dim, jitter);
    }
  }
}

// phi = (x-xc)^2 + 2 (y-yc)^2 (+ 3 (z-zc)^2): lap phi = 6 (2D) or 12 (3D), grad = H (x - xc).
struct Quadratic {
  Vec3 c;
  double operator()(const Vec3 &x) const {
    const Vec3 d = x - c;
    return d.x * d.x + 2 * d.y * d.y + 3 * d.z * d.z;
  }
  Vec3 gradient(const Vec3 &x) const {
    const Vec3 d = x - c;
    return Vec3(2 * d.x, 4 * d.y, 6 * d.z);
  }
};
double laplacian_exact(int dim) { return dim == 3 ? 12.0 : 6.0; }

TEST(Operators, LaplacianOfQuadraticFieldRegularLattice) {
  for (int dim : {2, 3}) {
    const Cloud cloud(dim, block_size(dim), 0.0);
    const Quadratic phi{cloud.centre()};
    const double exact = laplacian_exact(dim);
    const double b_eta = lattice_second_moment(dim).b_eta;
    const auto nb = cloud.neighbourhood();
    auto value = [&](std::size_t j) { return phi(cloud.particles.position[j]); };
    double worst = 0.0;
    for (std::size_t i : cloud.interior) {
      const double lap = isph::laplacian<double>(nb, i, uniform_density, value);
      // Eq. (21) of a quadratic field is b_eta tr H on a regular lattice (the odd terms cancel).
      ASSERT_NEAR(lap / exact, b_eta, roundoff) << label(dim, 0) << " particle " << i;
      worst = std::max(worst, std::abs(lap - exact) / exact);
    }
    std::printf("[ measured ] Eq. (21) %s: max |lap - %g| / %g = %.3e\n", label(dim, 0).c_str(),
                exact, exact, worst);
    // The O(1e-2) kernel quadrature error of the second moment.
    EXPECT_LT(worst, 2.5e-2) << label(dim, 0);
  }
}

TEST(Operators, LaplacianOfQuadraticFieldJitteredLattice) {
  // On disordered particles Eq. (21) of a quadratic field is
  //   H : (1/2 sum_j c_ij r_ij (x) r_ij) + grad phi_i . sum_j c_ij r_ij,
  // the first term off tr H by O(jitter) (the second moment), the second an O(jitter / h) odd
  // moment times the local gradient: Eq. (21) is not first-order consistent. Measured both apart:
  // the field centred at x_i (no gradient there) isolates the first; the field centred at the
  // block centre has both.
  for (int dim : {2, 3}) {
    const double b = lattice_second_moment(dim).b_eta;
    for (double jitter : {0.05, 0.1}) {
      const Cloud cloud(dim, block_size(dim), jitter);
      const double exact = laplacian_exact(dim);
      const auto nb = cloud.neighbourhood();
      const Quadratic global{cloud.centre()};
      double worst_local = 0.0, worst_global = 0.0, worst_odd = 0.0, worst_ratio = 0.0;
      for (std::size_t i : cloud.interior) {
        const Vec3 xi = cloud.particles.position[i];
        const Quadratic local{xi};
        auto local_value = [&](std::size_t j) { return local(cloud.particles.position[j]); };
        auto global_value = [&](std::size_t j) { return global(cloud.particles.position[j]); };
        const double e_local =
            std::abs(isph::laplacian<double>(nb, i, uniform_density, local_value) - exact) / exact;
        const double e_global =
            std::abs(isph::laplacian<double>(nb, i, uniform_density, global_value) - exact) / exact;
        Vec3 odd; // sum_j c_ij r_ij
        for (auto k = cloud.list.begin(i); k < cloud.list.end(i); ++k) {
          const auto j = cloud.list[k];
          const Vec3 r = nb.r_ij(i, j);
          odd += r * isph::laplacian_coefficient(nb, i, j, r, cloud.particles.mass[j], rho, rho);
        }
        worst_local = std::max(worst_local, e_local);
        worst_global = std::max(worst_global, e_global);
        worst_odd = std::max(worst_odd, isph::norm(odd) * h);
        // Global error against its predicted bound: local error + |grad phi_i| |odd| / tr H.
        const double bound = e_local + isph::norm(global.gradient(xi)) * isph::norm(odd) / exact;
        worst_ratio = std::max(worst_ratio, e_global / bound);
      }
      std::printf("[ measured ] Eq. (21) %s: centred at x_i max err %.3e = |b-1| + %.2f jitter; "
                  "global field max err %.3e; |sum c r| h = %.2f jitter; err/bound %.6f\n",
                  label(dim, jitter).c_str(), worst_local, (worst_local - std::abs(b - 1)) / jitter,
                  worst_global, worst_odd / jitter, worst_ratio);
      // Second moment under disorder: measured |b - 1| + 0.56 to 0.61 x jitter; 1.0 leaves room.
      EXPECT_LT(worst_local, std::abs(b - 1.0) + 1.0 * jitter) << label(dim, jitter);
      // Odd moment of Eq. (21)'s coefficients, c_ij ~ 2 V_j (-W'/r), so twice the odd moment of
      // Eq. (20) above: measured 3.8 (2D), 3.5 (3D) x jitter / h; twice that test's bound, 6.
      EXPECT_LT(worst_odd, 6.0 * jitter) << label(dim, jitter);
      // The decomposition above bounds the error of the global field (triangle inequality,
      // up to round-off).
      EXPECT_LT(worst_ratio, 1.0 + roundoff) << label(dim, jitter);
    }
  }
}

TEST(Operators, LaplacianOfVectorFieldIsComponentwise) {
  const Cloud cloud(3, 10, 0.1);
  const Quadratic phi{cloud.centre()};
  const auto nb = cloud.neighbourhood();
  auto scalar = [&](std::size_t j) { return phi(cloud.particles.position[j]); };
  auto vector = [&](std::size_t j) {
    const double p = phi(cloud.particles.position[j]);
    return Vec3(p, -2.0 * p, 0.5 * p);
  };
  for (std::size_t i = 0; i < cloud.particles.size(); ++i) {
    const double s = isph::laplacian<double>(nb, i, uniform_density, scalar);
    const Vec3 v = isph::laplacian<Vec3>(nb, i, uniform_density, vector);
    // Same sums with scaled values: round-off relative to |s| (scaled by 2 for the y one).
    const double tol = roundoff * (std::abs(s) + 1.0);
    ASSERT_NEAR(v.x, s, tol);
    ASSERT_NEAR(v.y, -2.0 * s, 2 * tol);
    ASSERT_NEAR(v.z, 0.5 * s, tol);
  }
}

TEST(Operators, DensitiesAndMassesEnterAsInThePaper) {
  // Non-uniform masses and densities (as in porous zones, rho_hat = eps rho_f): each operator
  // against Eq. (17)-(21) written out here term by term, to round-off. Catches rho_i / rho_j
  // and m_i / m_j mix-ups that a uniform density hides.
  const Cloud base(2, 12, 0.1);
  Particles p = base.particles;
  std::mt19937 gen(99u);
  auto uniform = [&gen] { return (gen() + 0.5) / 4294967296.0; };
  std::vector<double> dens(p.size());
  for (std::size_t j = 0; j < p.size(); ++j) {
    p.mass[j] *= 0.5 + uniform();
    dens[j] = rho * (0.6 + 0.8 * uniform());
  }
  const isph::Neighbourhood nb{p, base.list, base.kernel, base.box, eta2};
  auto density = [&](std::size_t j) { return dens[j]; };
  auto scalar = [&](std::size_t j) { return std::sin(50.0 * p.position[j].x) + p.position[j].y; };
  auto vector = [&](std::size_t j) {
    return Vec3(std::cos(30.0 * p.position[j].y), p.position[j].x * p.position[j].y, 0.0);
  };
  for (std::size_t i = 0; i < p.size(); ++i) {
    double interp = 0, div = 0, lap = 0, scale_div = 0, scale_lap = 0, scale_interp = 0;
    Vec3 grad, grad_sym;
    double scale_grad = 0, scale_sym = 0;
    const double rho_i = dens[i];
    for (auto k = base.list.begin(i); k < base.list.end(i); ++k) {
      const auto j = base.list[k];
      const Vec3 r = p.position[j] - p.position[i];
      const double rr = isph::norm(r);
      const Vec3 gw = base.kernel.gradient(r, rr);
      const double m = p.mass[j], rho_j = dens[j];
      interp += m / rho_j * scalar(j) * base.kernel.value(rr); // Eq. (17)
      scale_interp += std::abs(m / rho_j * scalar(j) * base.kernel.value(rr));
      div += m * isph::dot(vector(j) - vector(i), gw) / rho_i; // Eq. (18)
      scale_div += m * isph::norm(vector(j) - vector(i)) * isph::norm(gw) / rho_i;
      grad += gw * (m * (scalar(j) - scalar(i)) / rho_i); // Eq. (19)
      scale_grad += m * std::abs(scalar(j) - scalar(i)) * isph::norm(gw) / rho_i;
      grad_sym += gw * (rho_i * m * (scalar(j) / (rho_j * rho_j) + scalar(i) / (rho_i * rho_i)));
      scale_sym += rho_i * m * (std::abs(scalar(j)) / (rho_j * rho_j) +
                                std::abs(scalar(i)) / (rho_i * rho_i)) * isph::norm(gw); // Eq. (20)
      const double c = m * (rho_i + rho_j) / (rho_i * rho_j) * isph::dot(r, gw) / (rr * rr + eta2);
      lap += c * (scalar(j) - scalar(i)); // Eq. (21)
      scale_lap += std::abs(c * (scalar(j) - scalar(i)));
    }
    // Reference and library sum the same terms in the same order, possibly with differently
    // associated products: round-off relative to the sum of |terms|.
    ASSERT_NEAR(isph::interpolate<double>(nb, i, density, scalar), interp, roundoff * scale_interp);
    ASSERT_NEAR(isph::divergence(nb, i, density, vector), div, roundoff * scale_div);
    const Vec3 g = isph::gradient(nb, i, density, scalar);
    ASSERT_LT(isph::norm(g - grad), roundoff * scale_grad);
    const Vec3 gs = isph::gradient_symmetric(nb, i, density, scalar);
    ASSERT_LT(isph::norm(gs - grad_sym), roundoff * scale_sym);
    ASSERT_NEAR(isph::laplacian<double>(nb, i, density, scalar), lap, roundoff * scale_lap);
  }
}

} // namespace
