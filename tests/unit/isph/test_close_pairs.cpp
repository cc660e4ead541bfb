// The pair safeguard of the position update (FluidSolver::keep_pairs_apart): two free water
// particles (no gravity, no walls, so both are free-surface particles at p = 0 and nothing else
// parts them) sent at each other end one step at least closest_approach r0 apart, with their
// momentum kept and no speed of approach left. With the safeguard off the same step leaves them
// closer than that, so the test sees the safeguard act.
#include "isph/fluid_solver.h"

#include <gtest/gtest.h>

#include <cmath>

namespace {

struct Pair {
  double distance, approach; // after the step: |x_b - x_a| in r0, (v_b - v_a) . e_ab
  isph::Vec3 momentum_before, momentum_after;
  long set_apart;
};

// Particles a and b, `gap` r0 apart along the diagonal (x and y), moving at each other at
// `speed` each; one step of dt.
Pair collide(double closest_approach, double gap, double speed) {
  isph::FluidSettings s;
  s.dimension = 2;
  s.spacing = 0.01;
  s.density = 1000.0;
  s.viscosity = 1e-6;
  s.gravity = isph::Vec3();
  s.shifting = 0.0;
  s.closest_approach = closest_approach;
  s.box.lo = isph::Vec3(0.0, 0.0, -0.5);
  s.box.hi = isph::Vec3(0.2, 0.2, 0.5);
  isph::FluidSolver fluid(s);
  // two lattice sites of the box's middle
  fluid.fill([](const isph::Vec3 &r) { return r.y > 0.1 && r.y < 0.11 && r.x > 0.1 && r.x < 0.12; });
  auto &p = fluid.particles();
  EXPECT_EQ(p.size(), 2u);
  const isph::Vec3 e = isph::Vec3(1.0, 1.0, 0.0) / std::sqrt(2.0);
  const isph::Vec3 centre(0.105, 0.105, 0.0);
  p.position[0] = centre - e * (0.5 * gap * s.spacing);
  p.position[1] = centre + e * (0.5 * gap * s.spacing);
  p.velocity[0] = e * speed;
  p.velocity[1] = e * -speed;
  p.mass[1] *= 1.5; // unequal masses: the shares must follow them
  const auto momentum = [&] { return p.velocity[0] * p.mass[0] + p.velocity[1] * p.mass[1]; };
  Pair out{};
  out.momentum_before = momentum();
  fluid.update_neighbours_and_density();
  fluid.step(1e-3);
  const isph::Vec3 r = p.position[1] - p.position[0];
  out.distance = isph::norm(r) / s.spacing;
  out.approach = isph::dot(p.velocity[1] - p.velocity[0], r / isph::norm(r));
  out.momentum_after = momentum();
  out.set_apart = fluid.last_step().set_apart;
  return out;
}

TEST(ClosePairs, AreSetApartToTheClosestApproach) {
  // 0.3 r0 apart, closing at 2 x 1 m/s: 0.2 r0 in one step of 1 ms at r0 = 1 cm
  const Pair kept = collide(0.5, 0.3, 1.0);
  EXPECT_GE(kept.distance, 0.5 - 1e-9);
  EXPECT_GE(kept.approach, -1e-12);
  EXPECT_EQ(kept.set_apart, 2);
  EXPECT_NEAR(isph::norm(kept.momentum_after - kept.momentum_before), 0.0, 1e-15);
  const Pair off = collide(0.0, 0.3, 1.0);
  EXPECT_LT(off.distance, 0.2); // the control: nothing else parts them
  EXPECT_EQ(off.set_apart, 0);
}

TEST(ClosePairs, CoincidentPairIsParted) {
  const Pair kept = collide(0.5, 0.0, 0.0);
  EXPECT_GE(kept.distance, 0.5 - 1e-9);
  EXPECT_NEAR(isph::norm(kept.momentum_after - kept.momentum_before), 0.0, 1e-15);
}

} // namespace
