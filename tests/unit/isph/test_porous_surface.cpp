// Two guards of session 18, both off the default paths:
// - porous_surface connected (FluidSolver::keep_connected_porous_surface): in a porous zone under
//   open water, a small cavity leaves the water at its edge below the free-surface density with
//   an empty umbrella; the density test flags it (p = 0) although no air reaches it. With the
//   option it is an interior row; a sheet of surface particles with no open water (the top row of
//   water that lies wholly in a porous bed) keeps its flags.
// - keep_off_walls with a solid obstacle (add_solid): a water particle thrown at the obstacle
//   stays r0/2 off its wall particles and loses its velocity into it.
#include "isph/fluid_solver.h"

#include <gtest/gtest.h>

#include <cmath>

namespace {

isph::FluidSettings tank_2d() {
  isph::FluidSettings s;
  s.dimension = 2;
  s.spacing = 0.01;
  s.density = 1000.0;
  s.viscosity = 1e-6;
  s.box.lo = isph::Vec3(0.0, 0.0, -0.5);
  s.box.hi = isph::Vec3(0.2, 0.3, 0.5);
  return s;
}

bool same_site(const isph::Vec3 &a, const isph::Vec3 &b) { return isph::norm(a - b) < 1e-6; }

struct Flag {
  double ratio;      // apparent density over eps rho_f
  bool free_surface;
};

// Water to y = 0.25 (the top row at y = 0.245); a porous zone of porosity 0.5 below y = bed_top.
// A cavity of two sites to the right of `edge` (at y = 0.055, deep in the bed). Returns the
// flags of the cavity's edge particle and of the top row's particle at x = 0.105.
std::pair<Flag, Flag> cavity_and_top(bool connected, double bed_top) {
  isph::FluidSettings s = tank_2d();
  s.porous_surface_connected = connected;
  isph::FluidSolver fluid(s);
  const isph::Vec3 edge(0.095, 0.055, 0.0), top(0.105, 0.245, 0.0);
  const auto cavity = [&](const isph::Vec3 &r) {
    return std::abs(r.y - edge.y) < 1e-6 && (std::abs(r.x - edge.x - s.spacing) < 1e-6 ||
                                            std::abs(r.x - edge.x - 2.0 * s.spacing) < 1e-6);
  };
  fluid.fill([&](const isph::Vec3 &r) { return r.y < 0.25 && !cavity(r); });
  fluid.add_porous_zone([&](const isph::Vec3 &r) { return r.y < bed_top; }, 0.5, 0.001);
  fluid.update_neighbours_and_density();
  const auto &p = fluid.particles();
  const auto at = [&](const isph::Vec3 &x) {
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.kind[i] == isph::Kind::fluid && same_site(p.position[i], x))
        return Flag{p.apparent_density[i] / (p.porosity[i] * s.density), p.free_surface[i] != 0};
    ADD_FAILURE() << "no particle at the site";
    return Flag{};
  };
  return {at(edge), at(top)};
}

TEST(PorousSurface, ACavityDeepInABedUnderOpenWaterIsNoFreeSurfaceWhenConnected) {
  // The bed's top at y = 0.15: ten rows of open water above it.
  const auto local = cavity_and_top(false, 0.15);
  // the premise: the edge is below the density test's 0.95, uncovered, so flagged by default
  EXPECT_LT(local.first.ratio, 0.95);
  EXPECT_TRUE(local.first.free_surface);
  EXPECT_TRUE(local.second.free_surface); // the open water's top row
  const auto connected = cavity_and_top(true, 0.15);
  EXPECT_FALSE(connected.first.free_surface); // no air reaches it: a PPE row
  EXPECT_TRUE(connected.second.free_surface);
}

TEST(PorousSurface, AWaterTableInsideABedKeepsItsSurfaceWhenConnected) {
  // The whole water in the bed (its top above the water): the top row is a porous zone's surface
  // with no open water, a sheet of 20 particles; the cavity's edge, a group of its own, is lifted.
  const auto connected = cavity_and_top(true, 1.0);
  EXPECT_TRUE(connected.second.free_surface);
  EXPECT_FALSE(connected.first.free_surface);
  const auto local = cavity_and_top(false, 1.0);
  EXPECT_TRUE(local.second.free_surface);
  EXPECT_TRUE(local.first.free_surface);
}

TEST(SolidObstacle, WaterThrownAtItStaysHalfASpacingOff) {
  isph::FluidSettings s = tank_2d();
  s.gravity = isph::Vec3(0.0, -9.81, 0.0);
  for (const isph::Face f : {isph::Face::xlo, isph::Face::xhi, isph::Face::ylo})
    s.wall[static_cast<int>(f)] = true;
  isph::FluidSolver fluid(s);
  // Water 5 rows deep over the floor; a block from x = 0.10 to 0.14 standing on the floor to
  // y = 0.10; one particle above the water at (0.085, 0.085), thrown at the block's left face
  // at 0.5 m/s (r0/20 a step): alone, it is a free-surface particle (p = 0), which the pressure
  // does not hold off a wall.
  const isph::Vec3 start(0.085, 0.085, 0.0);
  fluid.fill([&](const isph::Vec3 &r) { return r.y < 0.05 || same_site(r, start); });
  fluid.build_walls();
  fluid.add_solid([](const isph::Vec3 &r) { return r.x > 0.10 && r.x < 0.14 && r.y < 0.10; });
  auto &p = fluid.particles();
  std::size_t thrown = p.size();
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.kind[i] == isph::Kind::fluid && same_site(p.position[i], start)) thrown = i;
  ASSERT_LT(thrown, p.size());
  const long id = p.id[thrown];
  p.velocity[thrown] = isph::Vec3(0.5, 0.0, 0.0);
  isph::StepReport report;
  for (int k = 0; k < 60; ++k) report = fluid.step(0.001); // 3 r0 at the start's speed
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.id[i] == id) thrown = i; // the solver may reorder its particles
  double nearest = 1.0;
  for (std::size_t j = 0; j < p.size(); ++j)
    if (p.kind[j] == isph::Kind::wall && p.position[j].x > 0.10 && p.position[j].x < 0.14)
      nearest = std::min(nearest, isph::norm(p.position[thrown] - p.position[j]));
  EXPECT_GE(nearest, 0.5 * s.spacing - 1e-9);
  EXPECT_LT(p.position[thrown].x, 0.10 + 1e-9); // not inside the block
  EXPECT_GE(report.wall_reflections, 1);         // the safeguard, not the pressure, held it
}

} // namespace
