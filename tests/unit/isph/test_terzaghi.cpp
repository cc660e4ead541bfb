// The piping model of Tsuji, Asai & Kasama (2023), Eq. (58)-(64): critical gradient against hand
// values, the density law at and around its breakpoints, the piping test on both sides of i_c and
// for both signs of seepage, the smoothed gradient of a uniform and a linear field, the surface
// normal of a flat and a 1:2 sloped lattice bed, piping neighbours left out of the normal, and the
// per-step update (counts, mass lost, the erosion front moving one layer upstream per step,
// irreversibility).
#include "isph/box.h"
#include "isph/kernel.h"
#include "isph/neighbours.h"
#include "isph/operators.h"
#include "isph/terzaghi.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <vector>

namespace {

using isph::CubicSplineKernel;
using isph::PipingDensityLaw;
using isph::PipingSign;
using isph::Vec3;

constexpr double d = 0.5;     // sphere diameter = lattice spacing [cm], the paper's d_s = r0
constexpr double h = 1.2 * d; // the paper's smoothing length h = 1.2 r0
const double sphere_volume = M_PI * d * d * d / 6.0;
const Vec3 up{0.0, 0.0, 1.0};

double degrees_between(const Vec3 &a, const Vec3 &b) {
  const double c = dot(a, b) / (norm(a) * norm(b));
  return std::acos(std::max(-1.0, std::min(1.0, c))) * 180.0 / M_PI;
}

// Spheres on a simple cubic lattice of spacing d, site (i, j, k) at (i, j, k) d for
// 0 <= i < nx, 0 <= j < ny, 0 <= k < nz, kept where keep(x) is true.
struct Bed {
  std::vector<Vec3> position;
  std::vector<int> i, j, k;
  std::vector<double> volume;
  std::vector<bool> piping;

  Bed(int nx, int ny, int nz, const std::function<bool(const Vec3 &)> &keep) {
    for (int c = 0; c < nz; ++c)
      for (int b = 0; b < ny; ++b)
        for (int a = 0; a < nx; ++a) {
          const Vec3 x(a * d, b * d, c * d);
          if (!keep(x)) continue;
          position.push_back(x);
          i.push_back(a);
          j.push_back(b);
          k.push_back(c);
        }
    volume.assign(position.size(), sphere_volume);
    piping.assign(position.size(), false);
  }
  std::size_t size() const { return position.size(); }
  std::size_t index(int a, int b, int c) const {
    for (std::size_t s = 0; s < size(); ++s)
      if (i[s] == a && j[s] == b && k[s] == c) return s;
    throw std::out_of_range("no such site");
  }
  isph::SurfaceNormal normal(std::size_t s, const CubicSplineKernel &w) const {
    return isph::surface_normal(s, position, volume, piping, w, isph::all_candidates(size()));
  }
};

// ---- Eq. (59)

TEST(TerzaghiCriticalGradient, HandValues) {
  // Exact binary arithmetic for eps = 0.5 and 0.75; 1e-12 is round-off.
  EXPECT_NEAR(isph::void_ratio(0.5), 1.0, 1e-12);
  EXPECT_NEAR(isph::void_ratio(0.75), 3.0, 1e-12);
  EXPECT_NEAR(isph::critical_gradient(2.63, 0.5), 0.815, 1e-12);
  EXPECT_NEAR(isph::critical_gradient(3.0, 0.75), 0.5, 1e-12);
  // The paper's G_s = 2.63 and eps_ave = 0.493: e = 0.972387, i_c = 1.63 * 0.507 = 0.82641 by
  // hand; 1e-6 is the hand value's last digit.
  EXPECT_NEAR(isph::void_ratio(0.493), 0.972387, 1e-6);
  EXPECT_NEAR(isph::critical_gradient(2.63, 0.493), 0.82641, 1e-6);
  // A denser bed resists more: i_c falls with porosity.
  EXPECT_GT(isph::critical_gradient(2.63, 0.4), isph::critical_gradient(2.63, 0.493));
}

// ---- Eq. (64)

TEST(TerzaghiDensityLaw, BreakpointsAndContinuity) {
  const PipingDensityLaw law; // the paper's 1.86, 1.1, 0.493, 0.80
  const double slope = (law.rho_min - law.rho_s0) / (law.eps_susp - law.eps_ave);
  // At and outside the breakpoints; 1e-12 is round-off.
  EXPECT_NEAR(isph::piped_density(law, 0.3), 1.86, 1e-12);
  EXPECT_NEAR(isph::piped_density(law, 0.493), 1.86, 1e-12);
  EXPECT_NEAR(isph::piped_density(law, 0.80), 1.1, 1e-12);
  EXPECT_NEAR(isph::piped_density(law, 0.95), 1.1, 1e-12);
  // Midpoint of the ramp is the mean density; 1e-12 is round-off.
  EXPECT_NEAR(isph::piped_density(law, 0.5 * (0.493 + 0.80)), 0.5 * (1.86 + 1.1), 1e-12);
  // Continuity: a step of 1e-9 either side of a breakpoint moves rho by at most |slope| 1e-9
  // (plus round-off 1e-12).
  for (double eps : {law.eps_ave, law.eps_susp}) {
    const double below = isph::piped_density(law, eps - 1e-9);
    const double above = isph::piped_density(law, eps + 1e-9);
    EXPECT_LE(std::abs(above - below), std::abs(slope) * 2e-9 + 1e-12) << "eps = " << eps;
  }
  // Non-increasing in eps over the whole range (exact comparison: the law is piecewise linear).
  double last = isph::piped_density(law, 0.0);
  for (int n = 1; n <= 1000; ++n) {
    const double rho = isph::piped_density(law, n / 1000.0);
    EXPECT_LE(rho, last) << "eps = " << n / 1000.0;
    last = rho;
  }
  PipingDensityLaw bad = law;
  bad.eps_ave = 0.9;
  EXPECT_THROW(isph::piped_density(bad, 0.5), std::invalid_argument);
}

// ---- Eq. (60), (61)

TEST(TerzaghiPipingCriterion, BothSidesOfCriticalGradient) {
  const double i_c = isph::critical_gradient(2.63, 0.493);
  // Upward seepage: head falls upwards, i_s = grad H points down. Exactly at i_c it pipes (>=).
  EXPECT_TRUE(isph::piping_criterion(up * -i_c, up, i_c));
  EXPECT_TRUE(isph::piping_criterion(up * (-1.001 * i_c), up, i_c));
  EXPECT_FALSE(isph::piping_criterion(up * (-0.999 * i_c), up, i_c));
  EXPECT_TRUE(isph::piping_criterion_horizontal(up * (-1.001 * i_c), up, i_c));
  EXPECT_FALSE(isph::piping_criterion_horizontal(up * (-0.999 * i_c), up, i_c));
  // Downward seepage into the bed presses it down: no piping, unless Eq. (61) is read as printed.
  EXPECT_FALSE(isph::piping_criterion(up * (2.0 * i_c), up, i_c, PipingSign::outward));
  EXPECT_TRUE(isph::piping_criterion(up * (2.0 * i_c), up, i_c, PipingSign::absolute));
  EXPECT_FALSE(isph::piping_criterion(up * (0.999 * i_c), up, i_c, PipingSign::absolute));
  // Sloped surface: only the component along the outward normal counts.
  const Vec3 n = Vec3(1.0, 0.0, 2.0) / std::sqrt(5.0);
  EXPECT_TRUE(isph::piping_criterion(n * (-1.001 * i_c), n, i_c));
  EXPECT_FALSE(isph::piping_criterion(n * (-0.999 * i_c), n, i_c));
  const Vec3 along_slope = Vec3(2.0, 0.0, -1.0) / std::sqrt(5.0); // tangent, n . t = 0
  EXPECT_FALSE(isph::piping_criterion(along_slope * (-100.0 * i_c), n, i_c));
}

// ---- Eq. (58)

TEST(TerzaghiSmoothedGradient, UniformAndLinearFieldsOnFluidLattice) {
  const CubicSplineKernel w(3, h);
  const double r0 = d; // fluid spacing = sphere diameter, as in the paper
  std::vector<Vec3> x, grad;
  std::vector<double> vol;
  const Vec3 a(0.1, -0.2, -1.3);
  const Vec3 centre(2.0, 2.0, 2.0);
  for (int c = 0; c <= 8; ++c)
    for (int b = 0; b <= 8; ++b)
      for (int e = 0; e <= 8; ++e) {
        x.emplace_back(e * r0, b * r0, c * r0);
        vol.push_back(r0 * r0 * r0);
        // Linear field i_j = a + 0.7 (z_j - z_s) e_z; its first moment cancels on the lattice.
        grad.push_back(a + Vec3(0.0, 0.0, 0.7 * (c * r0 - centre.z)));
      }
  // A particle far outside r_e with a huge gradient must be filtered out.
  x.emplace_back(10.0, 10.0, 10.0);
  vol.push_back(r0 * r0 * r0);
  grad.emplace_back(1e9, 1e9, 1e9);
  const Vec3 i_s =
      isph::smoothed_gradient(0, centre, x, vol, grad, w, isph::all_candidates(x.size()));
  // The kernel sum over a lattice is lattice_kernel_sum, not 1: i_s = a S; 1e-12 is round-off.
  const double s = isph::lattice_kernel_sum(w, r0);
  EXPECT_NEAR(s, 1.0, 0.05); // the paper's h = 1.2 r0 puts S within a few percent of 1
  EXPECT_NEAR(i_s.x, a.x * s, 1e-12);
  EXPECT_NEAR(i_s.y, a.y * s, 1e-12);
  EXPECT_NEAR(i_s.z, a.z * s, 1e-12);
}

// ---- Eq. (62), (63)

TEST(TerzaghiSurfaceNormal, FlatBedTopPointsOutAndInteriorIsUndefined) {
  const CubicSplineKernel w(3, h);
  const int nx = 12, ny = 12, nz = 8;
  const Bed bed(nx, ny, nz, [](const Vec3 &) { return true; });
  int top = 0, interior = 0;
  for (std::size_t s = 0; s < bed.size(); ++s) {
    // Away from the side faces and bottom by more than r_e = 2.4 d.
    if (bed.i[s] < 3 || bed.i[s] > nx - 4 || bed.j[s] < 3 || bed.j[s] > ny - 4 || bed.k[s] < 3)
      continue;
    const isph::SurfaceNormal sn = bed.normal(s, w);
    if (bed.k[s] == nz - 1) {
      ++top;
      ASSERT_TRUE(sn.defined);
      EXPECT_LT(degrees_between(sn.normal, up), 1.0); // brief's tolerance; exact by symmetry
      EXPECT_NEAR(norm(sn.normal), 1.0, 1e-12);       // unit vector up to round-off
    } else if (bed.k[s] <= nz - 3) {
      ++interior; // two layers down the support holds a full lattice: terms cancel
      EXPECT_FALSE(sn.defined) << "resultant " << sn.resultant;
      EXPECT_EQ(norm(sn.normal), 0.0);
    }
  }
  EXPECT_EQ(top, 36);
  EXPECT_EQ(interior, 108);
}

TEST(TerzaghiSurfaceNormal, SlopeOneToTwo) {
  // The bed z <= c - x/2 (1 up : 2 across) on the lattice; outward normal (1, 0, 2)/sqrt(5).
  // The lattice turns the plane into steps two sites wide and one high: a sphere at a step's
  // nose and one at its heel. With the paper's h = 1.2 d the kernel spans ~1 step, so the
  // per-sphere normal leans 3.7 deg (nose) and 9.5 deg (heel); their mean and, with h = 1.5 d,
  // every sphere come within the brief's 5 deg.
  const double c = 12.0 * d;
  const int nx = 16, ny = 12, nz = 13;
  const Bed bed(nx, ny, nz, [c](const Vec3 &x) { return x.z <= c - 0.5 * x.x + 1e-9; });
  const Vec3 n_slope = Vec3(1.0, 0.0, 2.0) / std::sqrt(5.0);
  for (double h_over_d : {1.2, 1.5}) {
    const CubicSplineKernel w(3, h_over_d * d);
    Vec3 mean;
    int surface = 0;
    for (std::size_t s = 0; s < bed.size(); ++s) {
      const Vec3 &x = bed.position[s];
      const bool on_top = x.z + d > c - 0.5 * x.x + 1e-9; // highest site of its column
      if (!on_top || bed.i[s] < 3 || bed.i[s] > nx - 4 || bed.j[s] < 3 || bed.j[s] > ny - 4)
        continue;
      const isph::SurfaceNormal sn = bed.normal(s, w);
      ASSERT_TRUE(sn.defined);
      const bool nose = std::abs(x.z - (c - 0.5 * x.x)) < 1e-9; // on the plane
      // 5 deg: the brief's; 10 deg for heels at h = 1.2 d (9.5 deg measured, see above).
      const double tolerance = (h_over_d > 1.2 || nose) ? 5.0 : 10.0;
      EXPECT_LT(degrees_between(sn.normal, n_slope), tolerance)
          << "h/d " << h_over_d << " site " << bed.i[s] << " " << bed.j[s] << " " << bed.k[s];
      EXPECT_NEAR(sn.normal.y, 0.0, 1e-12); // mirror symmetry in y, round-off
      mean += sn.normal;
      ++surface;
    }
    EXPECT_EQ(surface, 10 * 6);
    EXPECT_LT(degrees_between(mean, n_slope), 5.0) << "h/d " << h_over_d; // the brief's
  }
}

TEST(TerzaghiSurfaceNormal, PipingNeighboursAreLeftOut) {
  const CubicSplineKernel w(3, h);
  const int n = 11;
  Bed bed(n, n, n, [](const Vec3 &) { return true; });
  const std::size_t centre = bed.index(5, 5, 5);
  ASSERT_FALSE(bed.normal(centre, w).defined); // deep inside: undefined

  // Spheres above the centre have piped: the centre is now the top of the stable bed.
  for (std::size_t s = 0; s < bed.size(); ++s) bed.piping[s] = bed.k[s] > 5;
  isph::SurfaceNormal sn = bed.normal(centre, w);
  ASSERT_TRUE(sn.defined);
  EXPECT_LT(degrees_between(sn.normal, up), 1.0); // brief's tolerance; exact by symmetry

  // Leaving piping spheres out is the same as removing them; 1e-12 is round-off.
  const Bed cut(n, n, n, [](const Vec3 &x) { return x.z <= 5 * d + 1e-9; });
  const isph::SurfaceNormal sn_cut = cut.normal(cut.index(5, 5, 5), w);
  EXPECT_NEAR(sn.normal.x, sn_cut.normal.x, 1e-12);
  EXPECT_NEAR(sn.normal.y, sn_cut.normal.y, 1e-12);
  EXPECT_NEAR(sn.normal.z, sn_cut.normal.z, 1e-12);

  // Piping above and on the +x side: the centre is now the edge of the stable bed, its normal
  // along (1, 0, 1)/sqrt(2) by the x <-> z mirror symmetry of what is left.
  for (std::size_t s = 0; s < bed.size(); ++s) bed.piping[s] = bed.i[s] > 5 || bed.k[s] > 5;
  sn = bed.normal(centre, w);
  ASSERT_TRUE(sn.defined);
  EXPECT_LT(degrees_between(sn.normal, Vec3(1.0, 0.0, 1.0)), 1.0); // exact by symmetry

  // The sphere's own flag does not matter, only its neighbours'.
  bed.piping[centre] = true;
  EXPECT_LT(degrees_between(bed.normal(centre, w).normal, Vec3(1.0, 0.0, 1.0)), 1.0);
}

TEST(TerzaghiSurfaceNormal, CellListMatchesBruteForce) {
  const CubicSplineKernel w(3, h);
  const Bed bed(8, 8, 6, [](const Vec3 &x) { return x.z <= 4.0 * d - 0.25 * x.x + 1e-9; });
  isph::Box box;
  box.lo = Vec3(-d, -d, -d);
  box.hi = Vec3(9 * d, 9 * d, 7 * d);
  isph::NeighbourList list;
  list.build(bed.position, box, w.support(), box.lo, box.hi);
  const isph::NeighbourQuery cells = isph::candidates_from(list);
  for (std::size_t s = 0; s < bed.size(); ++s) {
    const auto a = bed.normal(s, w);
    const auto b = isph::surface_normal(s, bed.position, bed.volume, bed.piping, w, cells);
    ASSERT_EQ(a.defined, b.defined) << s;
    // Same terms, maybe summed in another order: 1e-12 is round-off.
    EXPECT_NEAR(norm(a.normal - b.normal), 0.0, 1e-12) << s;
  }
}

TEST(TerzaghiSurfaceNormal, AllAtOnceMatchesOneByOne) {
  // surface_normals (one pass over the pairs, each used for both ends) against surface_normal
  // by brute force on a jittered sloping bed with piping spheres left out and uneven volumes.
  const CubicSplineKernel w(3, h);
  Bed bed(9, 7, 6, [](const Vec3 &x) { return x.z <= 4.0 * d - 0.3 * x.x + 1e-9; });
  unsigned state = 12345u;
  auto uniform = [&state] { // a small LCG: the same points on every machine
    state = state * 1664525u + 1013904223u;
    return (state >> 8) / double(1u << 24);
  };
  for (std::size_t s = 0; s < bed.size(); ++s) {
    for (int a = 0; a < 3; ++a) bed.position[s][a] += 0.3 * d * (uniform() - 0.5);
    bed.volume[s] *= 0.5 + uniform();
    bed.piping[s] = uniform() < 0.2;
  }
  const auto all = isph::surface_normals(bed.position, bed.volume, bed.piping, w);
  ASSERT_EQ(all.size(), bed.size());
  std::size_t defined = 0;
  for (std::size_t s = 0; s < bed.size(); ++s) {
    const auto one = bed.normal(s, w);
    ASSERT_EQ(all[s].defined, one.defined) << s;
    defined += one.defined;
    // The same terms summed in another order: 1e-12 is round-off.
    EXPECT_NEAR(all[s].resultant, one.resultant, 1e-12) << s;
    EXPECT_NEAR(norm(all[s].normal - one.normal), 0.0, 1e-12) << s;
  }
  // Both kinds occur, so the comparison covers each (surface and interior spheres).
  EXPECT_GT(defined, 0u);
  EXPECT_LT(defined, bed.size());
  EXPECT_TRUE(isph::surface_normals({}, {}, {}, w).empty());

  // Only the first `wanted` normals (the rest neighbours only, as periodic images are): those
  // are the full call's to the last bit, the pairs of two neighbour-only points being skipped.
  const std::size_t wanted = bed.size() / 2;
  const auto part = isph::surface_normals(bed.position, bed.volume, bed.piping, w, 0.15, wanted);
  ASSERT_EQ(part.size(), bed.size());
  for (std::size_t s = 0; s < bed.size(); ++s) {
    if (s < wanted) {
      EXPECT_EQ(part[s].defined, all[s].defined) << s;
      EXPECT_EQ(part[s].resultant, all[s].resultant) << s;
      EXPECT_EQ(part[s].normal.x, all[s].normal.x) << s;
      EXPECT_EQ(part[s].normal.y, all[s].normal.y) << s;
      EXPECT_EQ(part[s].normal.z, all[s].normal.z) << s;
    } else {
      EXPECT_FALSE(part[s].defined) << s;
    }
  }
}

// The row pass of surface_normals (rows across y-z, points sorted along x, each row's
// candidates within r_e of a along x) on a random packing at the breakwater's ratio r_e = 4.8 d
// (r0 = 1 cm, d = 0.5 cm), many rows deep: against brute force, with points that share an x
// (ties in the rows' order) and whole rows of neighbour-only points.
TEST(TerzaghiSurfaceNormal, RowPassMatchesBruteForceOnARandomPacking) {
  const CubicSplineKernel w(3, 2.4 * d); // h = 1.2 r0 with r0 = 2 d
  unsigned state = 2024u;
  auto uniform = [&state] {
    state = state * 1664525u + 1013904223u;
    return (state >> 8) / double(1u << 24);
  };
  const std::size_t n = 2500, wanted = 1800;
  std::vector<Vec3> position;
  std::vector<double> volume;
  std::vector<bool> piping;
  for (std::size_t s = 0; s < n; ++s) {
    Vec3 x(24.0 * d * uniform(), 10.0 * d * uniform(), 8.0 * d * uniform());
    if (s % 50 == 1) x.x = position.back().x; // a tie along x
    if (s >= wanted) x.y += 10.0 * d;          // the neighbour-only points: a band beside
    position.push_back(x);
    volume.push_back(sphere_volume * (0.5 + uniform()));
    piping.push_back(uniform() < 0.15);
  }
  const auto all = isph::surface_normals(position, volume, piping, w, 0.15, wanted);
  std::size_t defined = 0;
  for (std::size_t s = 0; s < wanted; ++s) {
    const auto one = isph::surface_normal(s, position, volume, piping, w, isph::all_candidates(n), 0.15);
    ASSERT_EQ(all[s].defined, one.defined) << s;
    defined += one.defined;
    // The same terms summed in another order: 1e-12 is round-off (sums of ~500 terms).
    EXPECT_NEAR(all[s].resultant, one.resultant, 1e-12) << s;
    EXPECT_NEAR(norm(all[s].normal - one.normal), 0.0, 1e-12) << s;
  }
  EXPECT_GT(defined, 0u);
  EXPECT_LT(defined, wanted);
}

// ---- One step of the model

TEST(TerzaghiUpdate, UpwardSeepageThroughAColumnOfSpheres) {
  const CubicSplineKernel w(3, h);
  const int n = 10, nz = 6;
  const Bed bed(n, n, nz, [](const Vec3 &) { return true; });
  const isph::PipingSettings settings;
  const double eps = 0.6;
  const double i_c = isph::critical_gradient(settings.gs, eps);
  const std::vector<double> porosity(bed.size(), eps);
  const double rho_piped = isph::piped_density(settings.density, eps);
  // Sort the spheres by normal: undefined (inside) or within 5 deg of up (top face), within
  // 5 deg of down (bottom face), and the rest (sides, edges, corners), which must lean by more
  // than 40 deg so that a gradient 1.01 i_c along up or down (cos 8 deg) cannot make them pipe.
  std::size_t upward = 0, downward = 0;
  for (std::size_t s = 0; s < bed.size(); ++s) {
    const auto sn = bed.normal(s, w);
    const double tilt = sn.defined ? degrees_between(sn.normal, up) : 0.0;
    if (tilt < 5.0) {
      ++upward;
    } else if (tilt > 175.0) {
      ++downward;
    } else {
      EXPECT_TRUE(tilt > 40.0 && tilt < 140.0) << "tilt " << tilt;
    }
  }
  ASSERT_EQ(downward, static_cast<std::size_t>((n - 2) * (n - 2))); // bottom face, not its rim
  ASSERT_GT(upward, 4u * 4u * (nz - 2)); // at least the core, far from every face

  for (double factor : {0.99, 1.01}) {
    auto state = isph::initial_piping_states(bed.size(), settings.density);
    const std::vector<Vec3> gradient(bed.size(), up * (-factor * i_c)); // upward seepage
    const auto counts = isph::update_piping(state, bed.position, bed.volume, porosity, gradient,
                                            w, isph::all_candidates(bed.size()), settings);
    const std::size_t expected = factor > 1.0 ? upward : 0;
    EXPECT_EQ(counts.newly_piping, expected) << factor;
    EXPECT_EQ(counts.piping, expected) << factor;
    EXPECT_EQ(counts.ever_piped, expected) << factor;
    // Sum of equal terms; 1e-12 per term is round-off.
    EXPECT_NEAR(counts.mass_lost, expected * sphere_volume * (settings.density.rho_s0 - rho_piped),
                1e-12 * bed.size());
    for (std::size_t s = 0; s < bed.size(); ++s)
      EXPECT_EQ(state[s].density, state[s].piping ? rho_piped : settings.density.rho_s0);
  }

  // Downward seepage leaves only through the bottom face; as printed, Eq. (61) also fires where
  // it enters (top face and inside, where n = up).
  const std::vector<Vec3> down_flow(bed.size(), up * (1.01 * i_c));
  for (PipingSign sign : {PipingSign::outward, PipingSign::absolute}) {
    isph::PipingSettings s = settings;
    s.sign = sign;
    auto state = isph::initial_piping_states(bed.size(), s.density);
    const auto counts = isph::update_piping(state, bed.position, bed.volume, porosity, down_flow,
                                            w, isph::all_candidates(bed.size()), s);
    EXPECT_EQ(counts.piping, sign == PipingSign::outward ? downward : downward + upward);
  }
}

TEST(TerzaghiUpdate, BackwardErosionOneLayerPerStep) {
  // Horizontal seepage along +x leaves the bed through its x = max face. Inside (n = up) it has
  // no component along n, so only the face pipes; once flagged it drops out of Eq. (62) and the
  // next layer upstream becomes the face: the front moves one layer against the flow per step.
  // The flags of the step's start are used, so the result is independent of the sphere order.
  const CubicSplineKernel w(3, h);
  const int n = 10;
  const Bed bed(n, n, n, [](const Vec3 &) { return true; });
  const isph::PipingSettings settings;
  const double eps = 0.493;
  const double i_c = isph::critical_gradient(settings.gs, eps);
  const std::vector<double> porosity(bed.size(), eps);
  const std::vector<Vec3> gradient(bed.size(), Vec3(-1.01 * i_c, 0.0, 0.0));
  auto state = isph::initial_piping_states(bed.size(), settings.density);
  for (int step = 1; step <= 3; ++step) {
    isph::update_piping(state, bed.position, bed.volume, porosity, gradient, w,
                        isph::all_candidates(bed.size()), settings);
    const int front = n - step; // layers i >= front have been reached
    for (std::size_t s = 0; s < bed.size(); ++s) {
      if (bed.i[s] < front) {
        EXPECT_FALSE(state[s].has_piped) << "step " << step << " i " << bed.i[s];
      }
      const bool core = bed.j[s] >= 3 && bed.j[s] <= n - 4 && bed.k[s] >= 3 && bed.k[s] <= n - 4;
      if (bed.i[s] == front && core) {
        EXPECT_TRUE(state[s].piping) << "step " << step;
      }
    }
  }
}

TEST(TerzaghiUpdate, DensityNeverRecovers) {
  const CubicSplineKernel w(3, h);
  const std::vector<Vec3> x{Vec3()};
  const std::vector<double> v{sphere_volume};
  const isph::PipingSettings settings;
  const PipingDensityLaw &law = settings.density;
  auto state = isph::initial_piping_states(1, law);
  const auto step = [&](double eps, double gradient_factor) {
    const double i_c = isph::critical_gradient(settings.gs, eps);
    const std::vector<Vec3> g{up * (-gradient_factor * i_c)};
    return isph::update_piping(state, x, v, {eps}, g, w, isph::all_candidates(1), settings);
  };

  // Loose but below i_c: never piped, keeps rho_s0.
  auto counts = step(0.9, 0.5);
  EXPECT_FALSE(state[0].has_piped);
  EXPECT_EQ(state[0].density, law.rho_s0);
  EXPECT_EQ(counts.mass_lost, 0.0);

  // Pipes at eps = 0.6 (a lone sphere has no neighbours: the up direction, Eq. (60)).
  counts = step(0.6, 2.0);
  EXPECT_EQ(counts.newly_piping, 1u);
  EXPECT_TRUE(state[0].piping);
  const double rho_06 = isph::piped_density(law, 0.6);
  EXPECT_EQ(state[0].density, rho_06);
  EXPECT_NEAR(counts.mass_lost, sphere_volume * (law.rho_s0 - rho_06), 1e-12); // round-off

  // Low gradient: stable again, but the reduced density stays; it still follows Eq. (64) down.
  counts = step(0.7, 0.5);
  EXPECT_FALSE(state[0].piping);
  EXPECT_TRUE(state[0].has_piped);
  EXPECT_EQ(counts.newly_piping, 0u);
  EXPECT_EQ(counts.ever_piped, 1u);
  EXPECT_EQ(state[0].density, isph::piped_density(law, 0.7));

  // Denser again, with or without a high gradient: the density does not rise.
  const double rho_07 = state[0].density;
  for (double g : {0.5, 2.0}) {
    counts = step(0.45, g);
    EXPECT_EQ(state[0].density, rho_07) << g;
    EXPECT_EQ(counts.mass_lost, 0.0) << g;
    EXPECT_EQ(counts.newly_piping, 0u) << g;
  }
  EXPECT_LT(rho_07, rho_06);
}

TEST(TerzaghiUpdate, RefusesMismatchedSizes) {
  const CubicSplineKernel w(3, h);
  auto state = isph::initial_piping_states(2, PipingDensityLaw{});
  EXPECT_THROW(isph::update_piping(state, {Vec3()}, {1.0, 1.0}, {0.5, 0.5}, {Vec3(), Vec3()}, w,
                                   isph::all_candidates(1), isph::PipingSettings{}),
               std::invalid_argument);
}

} // namespace
