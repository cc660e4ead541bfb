// The 2-d dam-break tank of the decomposed fluid tests (test_fluid_*.cpp): r0 = 4 mm, water of
// 1000 kg/m3 at nu = 1e-6 under g = 9.81 m/s2 along -y, a tank `tank` wide and 0.24 m high with
// walls left, right and below.
#pragma once

#include "isph/fluid_solver.h"
#include "isph/settings.h"

#include <string>

namespace isph_test {

constexpr double dam_r0 = 0.004, dam_rho = 1000.0, dam_g = 9.81, dam_H = 0.2;

inline isph::FluidSettings dam_break_settings(const std::string &ppe_solver, double tank = 0.24) {
  isph::FluidSettings s;
  s.dimension = 2;
  s.spacing = dam_r0;
  s.density = dam_rho;
  s.viscosity = 1e-6;
  s.gravity = isph::Vec3(0.0, -dam_g, 0.0);
  s.box.lo = isph::Vec3(0.0, 0.0, -0.5 * dam_r0);
  s.box.hi = isph::Vec3(tank, 0.24, 0.5 * dam_r0);
  s.wall[static_cast<int>(isph::Face::xlo)] = true;
  s.wall[static_cast<int>(isph::Face::xhi)] = true;
  s.wall[static_cast<int>(isph::Face::ylo)] = true;
  s.ppe_solver = ppe_solver;
  return s;
}

// The water column, `column` wide and 0.2 m high at the left wall, and the walls.
inline void build_dam_break(isph::FluidSolver &fluid, double column = 0.16) {
  fluid.fill([column](const isph::Vec3 &r) { return r.x < column && r.y < dam_H; });
  fluid.build_walls();
}

// A level zone over the back of the reservoir, x in [0, 0.04), held at a level rising from
// 0.2 m at 0.5 m/s to 0.21 m: as the column collapses it gets new particles every few steps.
inline isph::LevelZone rising_back_zone() {
  isph::LevelZone back;
  back.lo = 0.0;
  back.hi = 0.04;
  back.level = dam_H;
  back.rate = 0.5;
  back.level_max = dam_H + 0.01;
  return back;
}

} // namespace isph_test
