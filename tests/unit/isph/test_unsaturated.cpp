// Water that is sparse in the pores of a porous zone (below FluidSettings::unsaturated_ratio of
// eps rho_f) and has a free-surface particle among its neighbours is a free-surface particle
// even where water covers it on every side (FluidSolver::detect_free_surface); sparse water
// with no surface near stays a PPE row. A lattice of water 13 rows deep fills a porous zone;
// two particles are made sparse by taking out their two nearest neighbours along x: one two
// rows under the top row (a surface particle by its density), one deep inside. Both supports
// are symmetric, so the outward-cover test alone keeps both interior.
#include "isph/fluid_solver.h"

#include <gtest/gtest.h>

#include <cmath>

namespace {

struct Sparse {
  double ratio;       // apparent density over eps rho_f
  bool free_surface;
};

struct Result {
  Sparse near_surface, deep;
};

Result sparse_particles(double unsaturated_ratio) {
  isph::FluidSettings s;
  s.dimension = 2;
  s.spacing = 0.01;
  s.density = 1000.0;
  s.viscosity = 1e-6;
  s.unsaturated_ratio = unsaturated_ratio;
  s.box.lo = isph::Vec3(0.0, 0.0, -0.5);
  s.box.hi = isph::Vec3(0.2, 0.2, 0.5);
  isph::FluidSolver fluid(s);
  const isph::Vec3 near_surface(0.105, 0.105, 0.0), deep(0.105, 0.055, 0.0); // top row: y = 0.125
  const auto taken_out = [&](const isph::Vec3 &r, const isph::Vec3 &c) {
    return std::abs(r.y - c.y) < 1e-6 && std::abs(std::abs(r.x - c.x) - s.spacing) < 1e-6;
  };
  fluid.fill([&](const isph::Vec3 &r) {
    return r.y < 0.13 && !taken_out(r, near_surface) && !taken_out(r, deep);
  });
  fluid.add_porous_zone([](const isph::Vec3 &) { return true; }, 0.5, 0.001);
  fluid.update_neighbours_and_density();
  const auto &p = fluid.particles();
  const auto at = [&](const isph::Vec3 &x) {
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.kind[i] == isph::Kind::fluid && isph::norm(p.position[i] - x) < 1e-6)
        return Sparse{p.apparent_density[i] / (p.porosity[i] * s.density), p.free_surface[i] != 0};
    ADD_FAILURE() << "no particle at the site";
    return Sparse{};
  };
  return {at(near_surface), at(deep)};
}

TEST(UnsaturatedWater, SparseWaterNextToTheSurfaceIsFreeSurfaceThoughCovered) {
  const Result on = sparse_particles(0.8);
  // the premise: both as sparse as a seepage front's water (a lattice surface row: ~0.6)
  for (const Sparse &sparse : {on.near_surface, on.deep}) {
    EXPECT_GT(sparse.ratio, 0.6);
    EXPECT_LT(sparse.ratio, 0.8);
  }
  EXPECT_TRUE(on.near_surface.free_surface);
  EXPECT_FALSE(on.deep.free_surface); // no air can reach it: the PPE keeps it
  const Result off = sparse_particles(0.0); // the control: the cover test alone keeps both
  EXPECT_FALSE(off.near_surface.free_surface);
  EXPECT_FALSE(off.deep.free_surface);
}

} // namespace
