// The unresolved coupling with moving grains: the resistance law of Eq. (9)-(12) and the pairwise
// drag exchange of FluidSolver (momentum conserved to round-off).
#include "isph/fluid_solver.h"
#include "isph/porous_resistance.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

constexpr double pi = 3.14159265358979323846;

// Water at rest filling a fully periodic 4 cm box, r0 = 0.5 cm, no gravity.
isph::FluidSettings periodic_box() {
  isph::FluidSettings s;
  s.dimension = 3;
  s.spacing = 0.5;
  s.density = 1.0;
  s.viscosity = 0.01;
  s.gravity = isph::Vec3(0, 0, 0);
  s.box.lo = isph::Vec3(0, 0, 0);
  s.box.hi = isph::Vec3(4, 4, 4);
  s.box.periodic = {true, true, true};
  return s;
}

TEST(GrainResistance, ErgunBranchIsEquation9) {
  const double alpha = 150, beta = 0.5, nu = 0.01, eps = 0.45, d = 0.5, speed = 3.0;
  const double a = isph::linear_resistance(alpha, nu, eps, d);
  const double b = isph::nonlinear_resistance(beta, eps, d);
  // Eq. (9): -a eps v_r - b eps^2 |v_r| v_r = -(a + b |u|) u with u = eps v_r: exact algebra
  EXPECT_NEAR(isph::relative_resistance(alpha, beta, nu, eps, d, speed), a + b * speed, 1e-12 * (a + b * speed));
}

TEST(GrainResistance, WenYuBranchIsEquation10And11) {
  const double nu = 0.01, eps = 0.9, d = 0.5;
  for (double speed : {1e-3, 0.05, 5.0, 100.0}) { // Re from 0.045 to 4500, both Cd branches
    const double vr = speed / eps;
    const double re = eps * vr * d / nu;
    const double c = 0.75 * isph::drag_coefficient(re) * (1 - eps) / (std::pow(eps, 2.7) * d);
    const double expected = c * vr / eps; // -c |v_r| v_r = -(c |v_r| / eps) u
    // the same formula, evaluated with C_d Re folded: equal to round-off
    EXPECT_NEAR(isph::relative_resistance(150, 0.5, nu, eps, d, speed), expected, 1e-12 * expected)
        << "speed " << speed;
  }
  // Stokes limit: finite as u -> 0 (C_d |v_r| stays finite), 18 nu (1 - eps) eps^-3.7 / d^2 ... x 1
  const double stokes = 0.75 * 24 * nu / (eps * d) * (1 - eps) / (std::pow(eps, 2.7) * d) / eps;
  EXPECT_NEAR(isph::relative_resistance(150, 0.5, nu, eps, d, 0.0), stokes, 1e-12 * stokes);
}

// Water in a closed, fully periodic box (a floating PPE group) with grains moving through it:
// every fluid step, the drag on the grains and the resistance the water felt cancel to round-off.
TEST(GrainCoupling, PairwiseExchangeConservesMomentum) {
  const isph::FluidSettings s = periodic_box();
  isph::FluidSolver solver(s);
  solver.fill([](const isph::Vec3 &) { return true; });
  std::mt19937 random(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  isph::SolidPhase grains;
  for (int k = 0; k < 40; ++k) {
    const double r = 0.25;
    grains.add(isph::Vec3(4 * unit(random), 4 * unit(random), 4 * unit(random)), 4.0 / 3.0 * pi * r * r * r, 2 * r);
    grains.velocity.back() = isph::Vec3(10 * unit(random) - 5, 10 * unit(random) - 5, -20 * unit(random));
  }
  for (auto exchange : {isph::GrainExchange::pairwise, isph::GrainExchange::paper}) {
    isph::GrainOptions options;
    options.exchange = exchange;
    for (int step = 0; step < 5; ++step) {
      solver.set_grains(grains, options);
      solver.step(1e-3);
      const auto &c = solver.grain_coupling();
      ASSERT_EQ(c.drag.size(), grains.size());
      const double drag = isph::norm(c.total_drag);
      ASSERT_GT(drag, 0.0);
      const double imbalance = isph::norm(c.total_drag + c.reaction);
      if (exchange == isph::GrainExchange::pairwise) {
        EXPECT_LT(imbalance, 1e-12 * drag) << "step " << step; // round-off of a few thousand sums
      } else {
        EXPECT_GT(imbalance, 1e-6 * drag) << "step " << step; // the paper's form is not pairwise
      }
      for (double e : c.porosity) {
        EXPECT_GT(e, 0.0);
        EXPECT_LE(e, 1.0);
      }
      for (auto &g : grains.position) g += isph::Vec3(0, 0, -0.01); // move the grains a little
      for (auto &g : grains.position) g = s.box.wrap(g);
    }
  }
}

// The porosity of Eq. (32) with grains: solid_scale c multiplies the grains' solid fraction
// (1 - eps_i scales by c at every water particle), and the coupling's packing porosity is the
// grains' eps_s before the floor (equal to eps_s without a floor, below it where the floor lifts).
TEST(GrainCoupling, SolidScaleAndPackingPorosity) {
  const isph::FluidSettings s = periodic_box();
  isph::SolidPhase grains;
  for (int i = 0; i < 4; ++i) // a block of grains 0.5 cm apart: porosity ~0.48 inside
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 4; ++k)
        grains.add(isph::Vec3(1.25 + 0.5 * i, 1.25 + 0.5 * j, 1.25 + 0.5 * k), pi / 6 * 0.125, 0.5);
  const auto run = [&](double scale, double floor) {
    isph::FluidSolver solver(s);
    solver.fill([](const isph::Vec3 &) { return true; });
    isph::GrainOptions options;
    options.solid_scale = scale;
    options.porosity_floor = floor;
    solver.set_grains(grains, options);
    solver.step(1e-4);
    return std::make_pair(solver.particles().porosity, solver.grain_coupling());
  };
  const auto [full, full_coupling] = run(1.0, 0.0);
  const auto [half, half_coupling] = run(0.5, 0.0);
  ASSERT_EQ(full.size(), half.size());
  double lowest = 1.0;
  for (std::size_t i = 0; i < full.size(); ++i) {
    lowest = std::min(lowest, full[i]);
    EXPECT_NEAR(1.0 - half[i], 0.5 * (1.0 - full[i]), 1e-14) << i; // round-off of one product
  }
  EXPECT_LT(lowest, 0.6); // the block's interior is reached
  for (std::size_t g = 0; g < grains.size(); ++g) // no floor: the two readings are one
    EXPECT_EQ(full_coupling.packing_porosity[g], full_coupling.porosity[g]) << g;
  const auto [floored, floored_coupling] = run(1.0, 0.7);
  int below = 0;
  for (std::size_t g = 0; g < grains.size(); ++g) {
    EXPECT_GE(floored_coupling.porosity[g], 0.7) << g;
    below += floored_coupling.packing_porosity[g] < 0.7;
  }
  EXPECT_GT(below, 0); // the packing's own porosity lies under the floor inside the block
}

} // namespace
