// Checkpoints of a fluid decomposed over the ranks (isph/checkpoint.h): the dam break with a
// level zone of test_fluid_levels.cpp (the back of the reservoir held at a rising level, so the
// state carries added particles and the next id), 60 steps, a checkpoint, 40 more steps.
//   - The checkpoint restored at the same rank count (restore the whole file, then decompose:
//     each rank its rows, in their order) continues bit for bit: every rank's owned particles,
//     in their order, and every field equal to the uninterrupted run's.
//   - Restored by a serial solver (every rank runs one), it continues to round-off: the same
//     ids, positions within 1e-3 r0, pressures within 1 % of rho g H. The serial run sums in
//     another order and solves an unpartitioned PPE: each solve stops at a relative residual of
//     1e-8, the PPE's condition number ~(H / r0)^2 = 2500 bounds a step's pressure difference
//     by ~3e-5 rho g H (1 % leaves a margin of 300) and the positions follow it far below
//     1e-3 r0 in 40 steps (test_fluid_decomposed.cpp).
#include "isph/checkpoint.h"
#include "isph/fluid_solver.h"
#include "dam_break_scene.h"
#include "support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace {

using namespace isph_test;

constexpr double H = 0.2, dt = 2e-4;

isph::FluidSettings settings() {
  isph::FluidSettings s = dam_break_settings("isph-cg");
  s.levels = {rising_back_zone()};
  return s;
}

struct Row {
  std::int64_t id;
  double x, y, u, v, p;
};

std::vector<Row> rows_of(const isph::FluidSolver &fluid) {
  const auto &p = fluid.particles();
  std::vector<Row> rows;
  for (std::size_t i = 0; i < fluid.owned(); ++i)
    rows.push_back({p.id[i], p.position[i].x, p.position[i].y, p.velocity[i].x, p.velocity[i].y,
                    p.pressure[i]});
  return rows;
}

std::vector<Row> sorted(std::vector<Row> rows) {
  std::sort(rows.begin(), rows.end(), [](const Row &a, const Row &b) { return a.id < b.id; });
  return rows;
}

TEST(FluidCheckpoint, DecomposedRestartContinuesBitForBitAndSeriallyToRoundOff) {
  const std::string path = testing::TempDir() + "isph_fluid_checkpoint_np" + std::to_string(world_size()) + ".h5";
  isph::FluidSolver full(settings());
  build_dam_break(full);
  full.decompose(Decomposition::regular_grid(MPI_COMM_WORLD, full.settings().box));
  full.update_neighbours_and_density();
  for (int k = 0; k < 60; ++k) full.step(dt);
  isph::write_checkpoint(path, full, 60);
  for (int k = 0; k < 40; ++k) full.step(dt);
  ASSERT_GT(full.particles_added(), 0);

  // The same rank count: bit for bit, owned order included.
  isph::FluidSolver again(settings());
  build_dam_break(again);
  const isph::Checkpoint checkpoint = isph::read_checkpoint(path, again.settings());
  EXPECT_EQ(checkpoint.host_step, 60);
  EXPECT_EQ(static_cast<int>(checkpoint.state.owned_counts.size()), world_size());
  again.restore(checkpoint.state);
  again.decompose(Decomposition::regular_grid(MPI_COMM_WORLD, again.settings().box));
  again.rebuild_neighbours();
  for (int k = 0; k < 40; ++k) again.step(dt);
  const auto a = rows_of(full), b = rows_of(again);
  ASSERT_EQ(a.size(), b.size());
  std::size_t differ = 0;
  for (std::size_t k = 0; k < a.size(); ++k)
    differ += a[k].id != b[k].id || a[k].x != b[k].x || a[k].y != b[k].y || a[k].u != b[k].u ||
              a[k].v != b[k].v || a[k].p != b[k].p;
  EXPECT_EQ(differ, 0u) << "of " << a.size() << " owned particles differ after the restart";
  EXPECT_EQ(again.particles_added(), full.particles_added());
  EXPECT_EQ(again.levels(), full.levels());
  EXPECT_EQ(again.time(), full.time());

  // A serial solver on every rank from the same file: to round-off.
  isph::FluidSolver serial(settings());
  build_dam_break(serial);
  serial.restore(isph::read_checkpoint(path, serial.settings()).state);
  serial.rebuild_neighbours();
  for (int k = 0; k < 40; ++k) serial.step(dt);
  const auto all = sorted(all_gather(a)), one = sorted(rows_of(serial));
  ASSERT_EQ(all.size(), one.size());
  double dx = 0.0, dp = 0.0;
  std::size_t ids_differ = 0;
  for (std::size_t k = 0; k < all.size(); ++k) {
    ids_differ += all[k].id != one[k].id;
    dx = std::max(dx, std::hypot(all[k].x - one[k].x, all[k].y - one[k].y));
    dp = std::max(dp, std::abs(all[k].p - one[k].p));
  }
  EXPECT_EQ(ids_differ, 0u);
  EXPECT_EQ(serial.particles_added(), full.particles_added());
  const long long differ_anywhere = sum_over_ranks(static_cast<long long>(differ));
  if (world_rank() == 0)
    std::printf("[ measured ] checkpoint at %d ranks, step 60 (+%ld particles): restart at %d ranks "
                "bit for bit (%lld owned rows differ); serial restart after 40 steps: max |dx| %.3e r0, "
                "max |dp| %.3e rho g H\n",
                world_size(), full.particles_added(), world_size(), differ_anywhere, dx / dam_r0,
                dp / (dam_rho * dam_g * H));
  EXPECT_LT(dx, 1e-3 * dam_r0);
  EXPECT_LT(dp, 1e-2 * dam_rho * dam_g * H);
  if (world_rank() == 0) std::remove(path.c_str());
}

} // namespace
