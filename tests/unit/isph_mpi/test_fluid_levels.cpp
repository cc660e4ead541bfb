// Level control (keyword 'level', FluidSolver::control_levels) on a fluid decomposed over the
// ranks against the serial solver: the 2-d dam break of test_fluid_decomposed.cpp (40 x 50
// particles at r0 = 4 mm, H = 0.2 m, in a 0.24 m square tank, dt = 0.2 ms) with two zones:
//   - the reservoir's back, x in [0, 0.04), held at a level rising from H at 0.5 m/s to
//     H + 0.01 m: as the column collapses the zone gets new particles every few steps;
//   - x in [0.10, 0.14), held at 0.19 m: at first above it, the zone loses its highest
//     particles (the top layer is level: equal heights, so the choice among ties counts), then,
//     as the dam break drains it, gets new particles.
// The sub-boxes of 2 ranks meet at x = 0.12 (4 ranks: and at y = 0.12), through the second
// zone: its columns' tops, its highest particles and its new sites are on both sides.
// Every decision of the decomposed run (how many particles, which, where, with which id) is the
// serial one, so the particles added and removed, and their ids, are equal; the states then
// differ by the order of the SPH sums and of the level's sum (round-off), which the flow carries
// as in the plain dam break: the tolerances are that test's. Each PPE solve stops at a relative
// residual of 1e-8; the condition number of the PPE matrix, ~(H / r0)^2 = 2500, bounds a step's
// pressure difference by ~3e-5 rho g H, so 1 % of rho g H leaves a margin of 300; the positions
// follow from the pressure gradient's difference over the steps, ~1e-6 r0 or less, and 1e-3 r0
// leaves room for the splash front, where the flow amplifies differences. A site exactly on the
// edge of a decision (a level a round-off from a rounding boundary, heights equal to round-off)
// could still make the runs part: none does here, and the test would say so by the counts.
#include "isph/fluid_solver.h"
#include "dam_break_scene.h"
#include "support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace {

using namespace isph_test;

constexpr double r0 = 0.004, H = 0.2, rho = 1000.0, g = 9.81, dt = 2e-4;

isph::FluidSettings level_settings(const std::string &ppe_solver) {
  isph::FluidSettings s = dam_break_settings(ppe_solver);
  isph::LevelZone middle;
  middle.lo = 0.10;
  middle.hi = 0.14;
  middle.level = middle.level_max = 0.19;
  s.levels = {rising_back_zone(), middle};
  return s;
}

struct Row {
  std::int64_t id;
  double x, y, p, u, v;
  std::uint8_t kind;
};

std::vector<Row> gathered(const isph::FluidSolver &fluid) {
  const auto &p = fluid.particles();
  std::vector<Row> mine;
  for (std::size_t i = 0; i < fluid.owned(); ++i)
    mine.push_back({p.id[i], p.position[i].x, p.position[i].y, p.pressure[i], p.velocity[i].x,
                    p.velocity[i].y, static_cast<std::uint8_t>(p.kind[i])});
  auto all = fluid.decomposed() ? all_gather(mine) : mine;
  std::sort(all.begin(), all.end(), [](const Row &a, const Row &b) { return a.id < b.id; });
  return all;
}

TEST(FluidLevels, LevelControlMatchesSerial) {
  const int steps = 200;
  isph::FluidSolver serial(level_settings("isph-cg")), decomposed(level_settings("isph-cg"));
  build_dam_break(serial);
  build_dam_break(decomposed);
  decomposed.decompose(Decomposition::regular_grid(MPI_COMM_WORLD, decomposed.settings().box));
  serial.update_neighbours_and_density();
  decomposed.update_neighbours_and_density();
  long changes_differ_at = -1;
  for (int k = 0; k < steps; ++k) {
    serial.step(dt);
    const auto report = decomposed.step(dt);
    ASSERT_TRUE(report.ppe.converged) << "step " << k + 1;
    if (changes_differ_at < 0 && (serial.particles_added() != decomposed.particles_added() ||
                                  serial.particles_removed() != decomposed.particles_removed()))
      changes_differ_at = k + 1;
  }
  EXPECT_EQ(changes_differ_at, -1) << "the runs added or removed different counts from this step";
  EXPECT_GT(serial.particles_added(), 20);   // both zones added water ...
  EXPECT_GT(serial.particles_removed(), 10); // ... and the middle one removed its top layer
  EXPECT_EQ(decomposed.particles_added(), serial.particles_added());
  EXPECT_EQ(decomposed.particles_removed(), serial.particles_removed());
  const auto a = gathered(serial), b = gathered(decomposed);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.size(), serial.particles().size()); // no particle lost, none twice
  double dx = 0.0, dp = 0.0;
  std::size_t ids_differ = 0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (a[k].id != b[k].id) {
      ++ids_differ;
      continue;
    }
    if (k > 0) {
      EXPECT_NE(b[k].id, b[k - 1].id);
    }
    EXPECT_EQ(a[k].kind, b[k].kind);
    dx = std::max(dx, std::hypot(a[k].x - b[k].x, a[k].y - b[k].y));
    if (a[k].kind == 0) dp = std::max(dp, std::abs(a[k].p - b[k].p));
  }
  EXPECT_EQ(ids_differ, 0u);
  ASSERT_EQ(serial.levels().size(), 2u);
  ASSERT_EQ(decomposed.levels().size(), 2u);
  const double dlevel = std::max(std::abs(serial.levels()[0] - decomposed.levels()[0]),
                                 std::abs(serial.levels()[1] - decomposed.levels()[1]));
  const auto ds = serial.diagnostics(), dd = decomposed.diagnostics();
  if (world_rank() == 0)
    std::printf("[ measured ] level control at %d ranks vs serial, %d steps: %ld added, %ld removed "
                "(serial %ld, %ld), levels %.6f %.6f m (max diff %.2e m), max |dx| %.3e r0, "
                "max |dp| %.3e rho g H, %zu particles\n",
                world_size(), steps, decomposed.particles_added(), decomposed.particles_removed(),
                serial.particles_added(), serial.particles_removed(), decomposed.levels()[0],
                decomposed.levels()[1], dlevel, dx / r0, dp / (rho * g * H), b.size());
  EXPECT_LT(dx, 1e-3 * r0);
  EXPECT_LT(dp, 1e-2 * rho * g * H);
  EXPECT_LT(dlevel, 1e-9);
  EXPECT_EQ(dd.fluid_particles, ds.fluid_particles);
}

} // namespace
