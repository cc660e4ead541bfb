// Checkpoint of the fluid (isph/checkpoint.h): a 2-d water column collapsing onto a porous layer
// (variable smoothing lengths, the medium's porosity, piezo head), written after 30 steps, read
// into a solver built from the same input, both stepped 30 more: every per-particle field equal
// to the last bit. A checkpoint of another scene is refused with what differs.
#include "isph/checkpoint.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace {

isph::FluidSettings scene() {
  isph::FluidSettings s;
  s.dimension = 2;
  s.spacing = 0.005;
  s.density = 1000.0;
  s.viscosity = 1e-6;
  s.gravity = isph::Vec3(0.0, -9.81, 0.0);
  s.box.lo = isph::Vec3(0.0, 0.0, -0.5);
  s.box.hi = isph::Vec3(0.2, 0.15, 0.5);
  s.wall[static_cast<int>(isph::Face::xlo)] = true;
  s.wall[static_cast<int>(isph::Face::xhi)] = true;
  s.wall[static_cast<int>(isph::Face::ylo)] = true;
  return s;
}

void build(isph::FluidSolver &fluid, double column_width = 0.06) {
  fluid.fill([&](const isph::Vec3 &r) { return r.x < column_width && r.y < 0.1; });
  fluid.build_walls();
  fluid.add_porous_zone([](const isph::Vec3 &r) { return r.y < 0.03; }, 0.45, 0.01);
}

std::string temporary(const char *name) {
  return (std::filesystem::temp_directory_path() / (std::string("isph_checkpoint_") + name)).string();
}

TEST(Checkpoint, RestartedSolverRepeatsTheStepsBitForBit) {
  const double dt = 5e-4;
  isph::FluidSolver uninterrupted(scene());
  build(uninterrupted);
  for (int k = 0; k < 30; ++k) uninterrupted.step(dt);
  const std::string path = temporary("roundtrip.h5");
  isph::write_checkpoint(path, uninterrupted, 300);

  isph::FluidSolver restarted(scene());
  build(restarted);
  isph::Checkpoint c = isph::read_checkpoint(path, restarted.settings());
  EXPECT_EQ(c.host_step, 300);
  EXPECT_EQ(c.state.steps, 30);
  ASSERT_FALSE(c.state.medium_porosity.empty());
  restarted.restore(std::move(c.state));
  EXPECT_TRUE(restarted.restored());
  for (int k = 0; k < 30; ++k) {
    uninterrupted.step(dt);
    restarted.step(dt);
  }
  EXPECT_EQ(uninterrupted.time(), restarted.time());
  EXPECT_EQ(uninterrupted.steps(), restarted.steps());
  auto &a = uninterrupted.particles();
  auto &b = restarted.particles();
  ASSERT_EQ(a.size(), b.size());
  int fields = 0;
  a.for_each_named_field([&](const char *name, auto &field) {
    ++fields;
    b.for_each_named_field([&](const char *other, auto &same) {
      if (std::strcmp(name, other) != 0) return;
      if constexpr (std::is_same_v<decltype(field), decltype(same)>) {
        bool equal = field.size() == same.size();
        for (std::size_t i = 0; equal && i < field.size(); ++i)
          equal = std::memcmp(&field[i], &same[i], sizeof field[i]) == 0;
        EXPECT_TRUE(equal) << "field " << name << " differs after the restart";
      }
    });
  });
  EXPECT_EQ(fields, 11);
  EXPECT_EQ(uninterrupted.piezo_head(), restarted.piezo_head());
  std::filesystem::remove(path);
}

// A moving-wall block (a caisson's resolved coupling) pushed through the column: its added-mass
// estimate, whose solves start from the last estimate's response (the checkpoint holds it, one
// field per block), and its pressure forces continue bit for bit after a restart. Before the
// response was in the checkpoint the first estimate after the restart started from 0 and its
// M_a differed at the solves' tolerance (1e-6).
TEST(Checkpoint, MovingWallsContinueWithTheAddedMassWarmStart) {
  const double dt = 5e-4;
  std::vector<isph::Vec3> block, velocity, acceleration;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) block.push_back(isph::Vec3(0.0225 + 0.005 * i, 0.0475 + 0.005 * j, 0.0));
  velocity.assign(block.size(), isph::Vec3(0.05, 0.02, 0.0));
  acceleration.assign(block.size(), isph::Vec3());
  isph::FluidSettings s = scene();
  s.added_mass_every = 3; // the estimate of step 33 starts from that of step 30, the checkpoint's
  const auto advance = [&](isph::FluidSolver &fluid, std::size_t handle, std::vector<isph::Vec3> &x) {
    fluid.step(dt);
    for (auto &r : x) r += velocity[0] * dt;
    fluid.move_walls(handle, x, velocity, acceleration);
  };
  isph::FluidSolver uninterrupted(s);
  build(uninterrupted);
  std::vector<isph::Vec3> xa = block;
  const std::size_t a = uninterrupted.add_moving_walls(xa);
  uninterrupted.move_walls(a, xa, velocity, acceleration);
  for (int k = 0; k < 30; ++k) advance(uninterrupted, a, xa);
  const std::string path = temporary("walls.h5");
  isph::write_checkpoint(path, uninterrupted, 30);

  isph::FluidSolver restarted(s);
  build(restarted);
  isph::Checkpoint c = isph::read_checkpoint(path, restarted.settings());
  ASSERT_EQ(c.state.moving_walls.size(), 1u);
  ASSERT_EQ(c.state.moving_walls[0].response.size(), c.state.particles.size());
  restarted.restore(std::move(c.state));
  std::vector<isph::Vec3> xb = xa;
  const std::size_t b = restarted.add_moving_walls(xb);
  restarted.move_walls(b, xb, velocity, acceleration);
  for (int k = 0; k < 6; ++k) {
    advance(uninterrupted, a, xa);
    advance(restarted, b, xb);
  }
  const isph::Vec3 ma = uninterrupted.wall_added_mass(a), mb = restarted.wall_added_mass(b);
  EXPECT_GT(ma.x, 0.0);
  for (int axis = 0; axis < 2; ++axis) EXPECT_EQ(ma[axis], mb[axis]) << "axis " << axis;
  const auto &fa = uninterrupted.wall_forces(a), &fb = restarted.wall_forces(b);
  ASSERT_EQ(fa.size(), fb.size());
  for (std::size_t k = 0; k < fa.size(); ++k) EXPECT_EQ(std::memcmp(&fa[k], &fb[k], sizeof fa[k]), 0);
  EXPECT_EQ(uninterrupted.particles().pressure, restarted.particles().pressure);
  std::filesystem::remove(path);
}

TEST(Checkpoint, AnotherSceneIsRefusedWithWhatDiffers) {
  isph::FluidSolver fluid(scene());
  build(fluid);
  fluid.step(5e-4);
  const std::string path = temporary("scene.h5");
  isph::write_checkpoint(path, fluid, 10);
  auto message = [&](const isph::FluidSettings &s, double column_width) -> std::string {
    isph::FluidSolver other(s);
    build(other, column_width);
    try {
      other.restore(isph::read_checkpoint(path, other.settings()).state);
    } catch (const std::invalid_argument &e) {
      return e.what();
    }
    return "accepted";
  };
  isph::FluidSettings wider = scene();
  wider.box.hi.x = 0.25;
  EXPECT_NE(message(wider, 0.06).find("is of another scene: box xhi 0.200000 there, 0.250000 here"),
            std::string::npos);
  isph::FluidSettings walls = scene();
  walls.wall[static_cast<int>(isph::Face::xhi)] = false;
  EXPECT_NE(message(walls, 0.06).find("is of another scene: wall xhi 1 there, 0 here"), std::string::npos);
  EXPECT_NE(message(scene(), 0.05).find("the checkpoint has 240 fluid particles, this scene fills 200"),
            std::string::npos)
      << message(scene(), 0.05);
  EXPECT_EQ(message(scene(), 0.06), "accepted");
  std::filesystem::remove(path);
}

} // namespace
