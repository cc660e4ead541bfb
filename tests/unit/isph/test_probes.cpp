// Flume instruments (isph/probes.h) on water at rest on its lattice, where the answers are known:
// the wave gauge reads the top row plus r0/2 (2-d, and 3-d averaged across the width), the
// outflow of a uniform velocity u is u times the water's cross-section, the piezo head is
// p / (rho g) + z for an imposed hydrostatic pressure.
#include "isph/probes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

namespace {

isph::FluidSolver tank(int dimension, double depth) {
  isph::FluidSettings s;
  s.dimension = dimension;
  s.spacing = 0.5;
  s.density = 1.0;
  s.viscosity = 0.01;
  s.box.lo = isph::Vec3(0.0, 0.0, 0.0);
  s.box.hi = dimension == 2 ? isph::Vec3(10.0, 8.0, 1.0) : isph::Vec3(10.0, 3.0, 8.0);
  s.box.periodic = {false, dimension == 3, false};
  s.gravity = dimension == 2 ? isph::Vec3(0.0, -981.0, 0.0) : isph::Vec3(0.0, 0.0, -981.0);
  s.wall[static_cast<int>(isph::Face::xlo)] = s.wall[static_cast<int>(isph::Face::xhi)] = true;
  s.wall[static_cast<int>(dimension == 2 ? isph::Face::ylo : isph::Face::zlo)] = true;
  isph::FluidSolver fluid(s);
  const int up = dimension - 1;
  fluid.fill([&](const isph::Vec3 &r) { return r[up] < depth; });
  fluid.build_walls();
  return fluid;
}

TEST(Probes, WaveGaugeReadsTheLatticeSurface) {
  for (int dimension : {2, 3}) {
    const double depth = 4.0, r0 = 0.5; // top row at 3.75: the water's top at 4.0
    isph::FluidSolver fluid = tank(dimension, depth);
    for (double x : {2.25, 5.0, 7.6}) {
      const double level = isph::surface_elevation(fluid, x);
      EXPECT_NEAR(level, depth, 0.05 * r0) << dimension << "-d gauge at x = " << x;
    }
    EXPECT_NEAR(isph::surface_elevation(fluid, 0.0), depth, 0.1 * r0) << "at the wall";
  }
}

TEST(Probes, WaveGaugeReadsTheFloorWhereThereIsNoWater) {
  isph::FluidSolver fluid = tank(2, 4.0);
  auto &p = fluid.particles();
  std::vector<std::uint32_t> keep; // the water left of x = 6 and the walls
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.kind[i] != isph::Kind::fluid || p.position[i].x < 6.0) keep.push_back(static_cast<std::uint32_t>(i));
  p.reorder(keep);
  p.resize(keep.size());
  EXPECT_EQ(isph::surface_elevation(fluid, 8.0), 0.0);
  EXPECT_NEAR(isph::surface_elevation(fluid, 3.0), 4.0, 0.025);
}

TEST(Probes, OutflowOfAUniformVelocityIsItTimesTheSection) {
  for (int dimension : {2, 3}) {
    const double depth = 4.0, u = 3.0;
    isph::FluidSolver fluid = tank(dimension, depth);
    auto &p = fluid.particles();
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.kind[i] == isph::Kind::fluid) p.velocity[i] = isph::Vec3(u, 0.0, 0.0);
    const double section = dimension == 2 ? depth : depth * 3.0; // per unit depth in 2-d
    for (double x : {2.25, 5.0, 7.6})
      EXPECT_NEAR(isph::volume_flux(fluid, x), u * section, 1e-12 * u * section) << dimension << "-d, x = " << x;
  }
}

TEST(Probes, PiezometerOfHydrostaticPressureReadsTheLevel) {
  const double depth = 4.0, g = 981.0;
  isph::FluidSolver fluid = tank(2, depth);
  auto &p = fluid.particles();
  for (std::size_t i = 0; i < p.size(); ++i) p.pressure[i] = g * (depth - p.position[i].y);
  const isph::Vec3 point(5.0, 2.0, 0.5);
  EXPECT_NEAR(isph::pressure_at(fluid, point), g * (depth - 2.0), 1e-9 * g);
  EXPECT_NEAR(isph::piezo_head_at(fluid, point), depth, 1e-9); // Eq. (56), datum 0
}

} // namespace
