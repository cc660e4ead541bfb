// Free-surface stability of the fluid step: a 2-d tank, periodic along x (no side walls, so no
// corner seeds a disturbance), 0.2 m of still water at r0 = 5 mm, every particle displaced by a
// uniform jitter of +-0.02 r0 per axis (fixed seed). The disorder starts small spurious flows;
// they must decay. With the Bonet-Lok correction applied in full on the surface band (as before
// the fix of the 20 000-step still-tank slosh) this surface breaks up: 0.27 m/s by 1 s, the kinetic
// energy growing 36-fold from 0.5 s to 1 s. Measured now: max speed 9e-3 m/s over 0.5-1 s, the
// kinetic energy falling by a third.
#include "isph/fluid_solver.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

namespace {

TEST(SurfaceStability, JitteredPeriodicTankSettles) {
  isph::FluidSettings s;
  s.dimension = 2;
  s.spacing = 0.005;
  s.density = 1000.0;
  s.viscosity = 1e-6;
  s.gravity = isph::Vec3(0.0, -9.81, 0.0);
  s.box.lo = isph::Vec3(0.0, 0.0, -0.5);
  s.box.hi = isph::Vec3(0.2, 0.3, 0.5);
  s.box.periodic = {true, false, false};
  s.wall[static_cast<int>(isph::Face::ylo)] = true;
  isph::FluidSolver fluid(s);
  fluid.fill([](const isph::Vec3 &r) { return r.y < 0.2; });
  fluid.build_walls();
  std::mt19937 random(12345);
  std::uniform_real_distribution<double> jitter(-0.02 * s.spacing, 0.02 * s.spacing);
  auto &p = fluid.particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != isph::Kind::fluid) continue;
    p.position[i].x += jitter(random);
    p.position[i].y += jitter(random);
  }
  fluid.update_neighbours_and_density();
  const double dt = 1e-3;
  double energy_half = 0.0, speed_late = 0.0;
  for (int k = 1; k <= 1000; ++k) {
    fluid.step(dt);
    const isph::Diagnostics d = fluid.diagnostics();
    if (k == 500) energy_half = d.kinetic_energy;
    if (k >= 500) speed_late = std::max(speed_late, d.max_speed);
    if (k == 1000) {
      std::printf("[ measured ] jittered tank: max speed 0.5-1 s %.3e m/s, kinetic energy "
                  "%.3e J at 0.5 s, %.3e J at 1 s, volume %.6f\n",
                  speed_late, energy_half, d.kinetic_energy, d.volume / 0.04);
      EXPECT_LT(d.kinetic_energy, energy_half); // the disturbance decays
      EXPECT_NEAR(d.volume / 0.04, 1.0, 1e-3);
    }
  }
  EXPECT_LT(speed_late, 0.02); // 1.4 % of sqrt(g H); the broken-up surface reached 0.27 m/s
}

} // namespace
