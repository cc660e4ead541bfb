// The level zones' sponge (keyword level_damping, LevelZone::damping_time): a linear resistance
// c u with c = s^2 / damping_time, s from 0 at the zone's edge facing the scene to 1 at its edge
// nearer the box's face, taken implicitly in beta_i (FluidSolver::predict), so the corrector
// divides by the same beta_i and water at rest stays at rest.
#include "isph/fluid_solver.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace {

constexpr double r0 = 0.01, rho = 1000.0, g = 9.81;

// A 2-d tank 0.2 m broad, water to `surface(x)`, walls at both sides and the floor; a level zone
// at each end (0.05 m broad), held at 0.2 m, with the sponge time `tau` (0: none).
isph::FluidSolver tank(double tau) {
  isph::FluidSettings s;
  s.dimension = 2;
  s.spacing = r0;
  s.density = rho;
  s.viscosity = 1e-6;
  s.gravity = isph::Vec3(0.0, -g, 0.0);
  s.box.lo = isph::Vec3(0.0, 0.0, -0.5);
  s.box.hi = isph::Vec3(0.2, 0.4, 0.5);
  for (const isph::Face f : {isph::Face::xlo, isph::Face::xhi, isph::Face::ylo})
    s.wall[static_cast<int>(f)] = true;
  for (const double lo : {0.0, 0.15}) {
    isph::LevelZone zone;
    zone.lo = lo;
    zone.hi = lo + 0.05;
    zone.level = zone.level_max = 0.2;
    zone.damping_time = tau;
    s.levels.push_back(zone);
  }
  return isph::FluidSolver(s);
}

TEST(LevelDamping, RateRisesFromTheSceneToTheBoxFace) {
  const double tau = 0.05;
  const isph::FluidSolver fluid = tank(tau);
  const auto c = [&](double x) { return fluid.level_damping(isph::Vec3(x, 0.1, 0.0)); };
  EXPECT_NEAR(c(0.0), 1.0 / tau, 1e-12);         // the left zone's face side
  EXPECT_NEAR(c(0.025), 0.25 / tau, 1e-12);      // s = 1/2
  EXPECT_NEAR(c(0.0499), 4e-6 / tau, 1e-9);      // its edge facing the scene
  EXPECT_EQ(c(0.1), 0.0);                        // outside the zones
  EXPECT_NEAR(c(0.1875), 0.5625 / tau, 1e-12);   // the right zone: s = 3/4 from x = 0.15
  EXPECT_EQ(tank(0.0).level_damping(isph::Vec3(0.0, 0.1, 0.0)), 0.0); // no sponge
}

TEST(LevelDamping, ANegativeTimeIsRefused) {
  // A library user's negative time would act as no sponge; the solver refuses it, as the
  // script's keyword does.
  EXPECT_THROW(tank(-0.1), std::invalid_argument);
  EXPECT_NO_THROW(tank(0.0));
}

TEST(LevelDamping, StillWaterStaysStill) {
  // A strong sponge (c dt up to 2 at the faces): beta_i enters the predictor, the PPE and the
  // corrector alike, so hydrostatic water gets no velocity from it.
  isph::FluidSolver fluid = tank(5e-4);
  fluid.fill([](const isph::Vec3 &r) { return r.y < 0.2; });
  fluid.build_walls();
  for (int k = 0; k < 100; ++k) fluid.step(1e-3);
  double fastest = 0.0;
  const auto &p = fluid.particles();
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.kind[i] == isph::Kind::fluid) fastest = std::max(fastest, isph::norm(p.velocity[i]));
  // Without the sponge the same tank's lattice settles at ~1e-3 m/s; 0.1 sqrt(g r0) bounds it.
  EXPECT_LT(fastest, 0.1 * std::sqrt(g * r0));
  EXPECT_EQ(fluid.particles_added() + fluid.particles_removed(), 0);
}

// A periodic channel 0.2 m long, water 0.1 m deep on a slip floor, all of it moving at 0.1 m/s
// along x; a level zone over [0, 0.05) holding the still level, with the sponge time `tau`.
// Returns the water's momentum along x after `time`, over its start.
double channel_momentum_left(double tau, double time) {
  isph::FluidSettings s;
  s.dimension = 2;
  s.spacing = r0;
  s.density = rho;
  s.viscosity = 1e-6;
  s.no_slip = false;
  s.gravity = isph::Vec3(0.0, -g, 0.0);
  s.box.lo = isph::Vec3(0.0, 0.0, -0.5);
  s.box.hi = isph::Vec3(0.2, 0.3, 0.5);
  s.box.periodic[0] = true;
  s.wall[static_cast<int>(isph::Face::ylo)] = true;
  isph::LevelZone zone;
  zone.hi = 0.05;
  zone.level = zone.level_max = 0.1;
  zone.damping_time = tau;
  s.levels.push_back(zone);
  isph::FluidSolver fluid(s);
  fluid.fill([](const isph::Vec3 &r) { return r.y < 0.1; });
  fluid.build_walls();
  const auto momentum = [&]() {
    const auto &p = fluid.particles();
    double sum = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.kind[i] == isph::Kind::fluid) sum += p.mass[i] * p.velocity[i].x;
    return sum;
  };
  auto &p = fluid.particles();
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.kind[i] == isph::Kind::fluid) p.velocity[i] = isph::Vec3(0.1, 0.0, 0.0);
  const double start = momentum();
  for (int k = 0; k < static_cast<int>(std::lround(time / 1e-3)); ++k) fluid.step(1e-3);
  return momentum() / start;
}

TEST(LevelDamping, AChannelsFlowDecaysAtTheSpongesMeanRate) {
  // The pressure's and the slip floor's forces along x sum to ~0 over the periodic channel, and
  // continuity keeps the flow nearly uniform, so dP/dt = -sum m c u ~ -cbar P with cbar the
  // sponge's rate averaged over the channel, (0.05 / 0.2) (1/3) / tau.
  const double tau = 0.05, time = 0.3;
  const double expected = std::exp(-0.25 / 3.0 / tau * time);
  const double free = channel_momentum_left(0.0, time), damped = channel_momentum_left(tau, time);
  std::printf("[ measured ] channel momentum left after %.1f s: %.4f without the sponge, %.4f with "
              "it (tau %.2f s; e^(-cbar t) = %.4f)\n", time, free, damped, tau, expected);
  EXPECT_NEAR(free, 1.0, 0.01); // nothing else takes momentum out of the channel
  // 2 %: the five columns of the zone average s^2 = 0.330 (not 1/3), and the flow is not quite uniform
  EXPECT_NEAR(damped, expected, 0.02 * expected);
}

} // namespace
