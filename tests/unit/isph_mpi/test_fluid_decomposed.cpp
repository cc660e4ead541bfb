// The fluid solver decomposed over the ranks (FluidSolver::decompose) against the serial solver
// from the same initial state: a 2-d dam break, 40 x 50 water particles at r0 = 4 mm (a column
// 0.16 m wide, H = 0.2 m high, in a 0.24 m square tank, so that the sub-boxes of 2 and 4 ranks
// cut through the water from the first step), dt = 0.2 ms, with each distributed PPE backend.
// Every rank also runs the serial solver, so the comparison needs no file.
//
// Tolerances, from the PPE's: each solve stops at a relative residual of 1e-8. The decomposed
// run differs from the serial one by the order of the SPH sums (round-off, 1e-16 relative) and,
// with hypre, by the AMG hierarchy, which depends on the partition (other iterates, a few more
// iterations); either way the two pressures of a step solve (nearly) the same system to 1e-8 in
// the residual, so they differ by at most 1e-8 times the condition number of the PPE matrix
// (~(H / r0)^2 = 2500 here), ~3e-5 of rho g H: 1 % of rho g H is that bound with a margin of
// 300. That error lies in the smooth modes (the smallest eigenvalues, which is where the
// condition number comes from), so its gradient is ~ delta p / H and a step changes the
// velocity by dv ~ dt g (delta p / rho g H) = 6e-8 m/s; over N = 200 steps the positions move
// by N dt dv ~ 6e-7 r0 if the errors are independent from step to step, N^2 dt dv / 2 ~ 6e-5
// r0 if they were all of one sign; 1e-3 r0 leaves room for the growth of the differences at the
// splash front, where the flow amplifies them.
// Measured (r0 units, rho g H units): hypre-amg at 2 / 4 ranks 2.4e-11 / 4.6e-11 in position,
// 4.7e-10 / 5.9e-10 in pressure; isph-cg (partition-independent iterates) ~1e-13 for both.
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

struct Row {
  std::int64_t id;
  double x, y, p;
  std::uint8_t kind;
  double eps, head; // porosity Eq. (32), piezo head Eq. (56) (porous scenes; else 1, 0)
  std::uint8_t free_surface;
};

// The owned particles of every rank (a serial solver's own), sorted by id.
std::vector<Row> gathered(const isph::FluidSolver &fluid) {
  const auto &p = fluid.particles();
  std::vector<Row> mine;
  for (std::size_t i = 0; i < fluid.owned(); ++i)
    mine.push_back({p.id[i], p.position[i].x, p.position[i].y, p.pressure[i],
                    static_cast<std::uint8_t>(p.kind[i]), p.porosity[i],
                    fluid.porous() ? fluid.piezo_head()[i] : 0.0, p.free_surface[i]});
  auto all = fluid.decomposed() ? all_gather(mine) : mine;
  std::sort(all.begin(), all.end(), [](const Row &a, const Row &b) { return a.id < b.id; });
  return all;
}

bool ids_unique_and_complete(const std::vector<Row> &rows, std::size_t expected) {
  if (rows.size() != expected) return false;
  for (std::size_t k = 0; k < rows.size(); ++k)
    if (rows[k].id != static_cast<std::int64_t>(k)) return false; // ids are 0 .. N-1
  return true;
}

void compare_with_serial(const std::string &backend, const std::string &serial_backend,
                         double closest_approach = 0.0, int steps = 200) {
  isph::FluidSettings serial_settings = dam_break_settings(serial_backend);
  isph::FluidSettings decomposed_settings = dam_break_settings(backend);
  serial_settings.closest_approach = decomposed_settings.closest_approach = closest_approach;
  isph::FluidSolver serial(serial_settings);
  build_dam_break(serial);
  isph::FluidSolver decomposed(decomposed_settings);
  build_dam_break(decomposed);
  const std::size_t total = serial.particles().size();
  decomposed.decompose(Decomposition::regular_grid(MPI_COMM_WORLD, decomposed.settings().box));
  serial.update_neighbours_and_density();
  decomposed.update_neighbours_and_density();
  int iterations_serial = 0, iterations_decomposed = 0;
  long set_apart_serial = 0, set_apart_decomposed = 0;
  for (int k = 0; k < steps; ++k) {
    const auto serial_report = serial.step(dt);
    iterations_serial += serial_report.ppe.iterations;
    set_apart_serial = serial_report.set_apart;
    const auto report = decomposed.step(dt);
    iterations_decomposed += report.ppe.iterations;
    set_apart_decomposed = report.set_apart;
    ASSERT_TRUE(report.ppe.converged) << "step " << k + 1;
  }
  // the pair safeguard acts on the same pairs, across the ranks' borders too
  EXPECT_EQ(set_apart_decomposed, set_apart_serial);
  if (closest_approach > 0.0) {
    EXPECT_GT(set_apart_serial, 0);
  }
  const auto a = gathered(serial), b = gathered(decomposed);
  ASSERT_TRUE(ids_unique_and_complete(a, total));
  ASSERT_TRUE(ids_unique_and_complete(b, total)) << b.size() << " particles for " << total;
  double dx = 0.0, dp = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].kind, b[k].kind);
    dx = std::max(dx, std::hypot(a[k].x - b[k].x, a[k].y - b[k].y));
    if (a[k].kind == 0) dp = std::max(dp, std::abs(a[k].p - b[k].p));
  }
  const auto ds = serial.diagnostics(), dd = decomposed.diagnostics();
  if (world_rank() == 0)
    std::printf("[ measured ] dam break, %s at %d ranks vs serial %s, %d steps: max |dx| %.3e r0, "
                "max |dp| %.3e rho g H, PPE iterations %d vs %d, volume %.9f vs %.9f, set apart %ld\n",
                backend.c_str(), world_size(), serial_backend.c_str(), steps, dx / r0,
                dp / (rho * g * H), iterations_decomposed, iterations_serial, dd.volume, ds.volume,
                set_apart_serial);
  EXPECT_LT(dx, 1e-3 * r0);
  EXPECT_LT(dp, 1e-2 * rho * g * H);
  EXPECT_EQ(dd.fluid_particles, ds.fluid_particles);
  EXPECT_NEAR(dd.volume, ds.volume, 1e-6 * ds.volume);
  EXPECT_NEAR(dd.kinetic_energy, ds.kinetic_energy, 1e-3 * ds.kinetic_energy);
  EXPECT_NEAR(dd.max_speed, ds.max_speed, 1e-3 * ds.max_speed);
}

TEST(FluidDecomposed, DamBreakMatchesSerialHypre) { compare_with_serial("hypre-amg", "hypre-amg"); }

TEST(FluidDecomposed, DamBreakMatchesSerialJacobiCg) { compare_with_serial("isph-cg", "isph-cg"); }

// Block SSOR over the ranks: a preconditioner that changes with the rank count, the same
// solution to the PPE tolerance.
TEST(FluidDecomposed, DamBreakMatchesSerialSsor) { compare_with_serial("isph-ssor", "isph-ssor"); }

// The pair safeguard (closest_approach) reads the ghosts' positions and velocities after the
// position update, and a pair across a sub-box border is set apart by each rank from its ghost
// copy. At 0.95 r0 it sets apart 553 particle-steps of this dam break in 100 steps (4 in the
// first 50); 100 steps, as the 4-rank run on 2 cores is slow (~2 min).
TEST(FluidDecomposed, DamBreakWithPairSafeguardMatchesSerial) {
  compare_with_serial("isph-cg", "isph-cg", 0.95, 100);
}

// 1000 steps (0.2 s) of a column 0.12 m wide in a 0.4 m tank (the 0.24 m tank's run-up would
// leave it over the top): the surge crosses the sub-boxes and reaches the far wall; every
// particle is still there, once.
TEST(FluidDecomposed, DamBreakLosesNoParticle) {
  isph::FluidSolver fluid(dam_break_settings("isph-cg", 0.4));
  build_dam_break(fluid, 0.12);
  const std::size_t total = fluid.particles().size();
  fluid.decompose(Decomposition::regular_grid(MPI_COMM_WORLD, fluid.settings().box));
  fluid.update_neighbours_and_density();
  for (int k = 0; k < 1000; ++k) fluid.step(dt);
  const auto rows = gathered(fluid);
  EXPECT_TRUE(ids_unique_and_complete(rows, total)) << rows.size() << " particles for " << total;
  double front = 0.0;
  for (const Row &r : rows)
    if (r.kind == 0) front = std::max(front, r.x);
  if (world_rank() == 0)
    std::printf("[ measured ] dam break at %d ranks, 1000 steps: %zu particles, front %.4f m\n",
                world_size(), rows.size(), front);
  EXPECT_GT(front, 0.38); // the surge has reached the far wall
}

// A closed, full tank (walls on all four sides, 25 x 25 particles): no free surface, so the
// whole water is one floating PPE group spanning the ranks (mean of the right-hand side
// removed, lowest pressure pinned to 0 over all ranks). 20 steps against the serial solver.
TEST(FluidDecomposed, ClosedTankFloatingGroupMatchesSerial) {
  auto s = dam_break_settings("isph-cg", 0.1);
  s.box.hi.y = 0.1;
  s.wall[static_cast<int>(isph::Face::yhi)] = true;
  isph::FluidSolver serial(s), decomposed(s);
  for (auto *fluid : {&serial, &decomposed}) {
    fluid->fill([](const Vec3 &) { return true; });
    fluid->build_walls();
  }
  decomposed.decompose(Decomposition::regular_grid(MPI_COMM_WORLD, s.box));
  serial.update_neighbours_and_density();
  decomposed.update_neighbours_and_density();
  isph::StepReport a, b;
  for (int k = 0; k < 20; ++k) {
    a = serial.step(dt);
    b = decomposed.step(dt);
  }
  EXPECT_EQ(a.pinned, 1u);
  EXPECT_EQ(b.pinned, 1u);
  EXPECT_EQ(b.ppe_unknowns, a.ppe_unknowns);
  const auto ra = gathered(serial), rb = gathered(decomposed);
  ASSERT_EQ(ra.size(), rb.size());
  double dp = 0.0, lowest = 1e300, highest = 0.0;
  for (std::size_t k = 0; k < ra.size(); ++k) {
    if (ra[k].kind != 0) continue;
    dp = std::max(dp, std::abs(ra[k].p - rb[k].p));
    lowest = std::min(lowest, rb[k].p);
    highest = std::max(highest, rb[k].p);
  }
  const double scale = rho * g * 0.1;
  if (world_rank() == 0)
    std::printf("[ measured ] closed tank at %d ranks: max |dp| %.3e rho g H, p from %.3e to %.3e "
                "rho g H\n", world_size(), dp / scale, lowest / scale, highest / scale);
  EXPECT_LT(dp, 1e-2 * scale);
  EXPECT_EQ(lowest, 0.0);             // the pinned level
  EXPECT_NEAR(highest, scale, 0.1 * scale); // hydrostatic to the floor
}

// A dam break onto a fixed porous layer (keyword 'porous'): the column, 40 x 40 particles
// (0.16 m wide, H = 0.16 m: the sub-boxes of 2 and 4 ranks cut it from the first step), stands on a layer of porosity 0.45 and d50 1 cm that covers the
// floor 0.04 m deep, filled with water under the column and dry beyond it. The water sinks into
// the dry layer and runs over it: the porosity Eq. (32) from the zone's solids, the apparent
// masses, the resistance and, as water from open water enters the layer and its apparent volume
// swells, variable smoothing lengths h_i (lists and ghosts reach 2 max h_i over the ranks). 200
// steps of 0.2 ms against the serial solver. The tolerances follow from the PPE's as for the
// dam break above: a relative residual of 1e-8 and a condition number ~(H / r0)^2 = 1600 (times
// the ratio ~3 of the resistance factors beta inside and outside the layer) bound the pressure
// difference of a step by ~5e-5 rho g H, 1 % leaves a margin of 200; the positions follow as
// there. The porosity and the piezo head at the owned particles must agree too.
// Measured (r0 units, rho g H units): hypre-amg at 2 / 4 ranks 4.4e-11 / 3.9e-11 in position,
// 4.1e-10 / 4.3e-10 in pressure; isph-cg 9e-14 / 4e-13 and 3e-14 / 1e-13; 2 max h_i reached
// 1.35 r_e.
void compare_porous_with_serial(const std::string &backend, bool unsaturated = false, bool connected = false) {
  const int steps = 200;
  const double H_water = 0.16, layer = 0.04, column = 0.16;
  auto s = dam_break_settings(backend);
  if (unsaturated) s.unsaturated_ratio = 0.8; // the Liu deck's (one more ghost exchange a step)
  s.porous_surface_connected = connected;      // the groups of surface particles over the ranks
  isph::FluidSolver serial(s), decomposed(s);
  for (auto *fluid : {&serial, &decomposed}) {
    fluid->fill([&](const Vec3 &r) { return r.x < column && r.y < H_water; });
    fluid->add_porous_zone([&](const Vec3 &r) { return r.y < layer; }, 0.45, 0.01);
    fluid->build_walls();
  }
  ASSERT_TRUE(decomposed.settings().smoothing_follows_volume);
  const std::size_t total = serial.particles().size();
  decomposed.decompose(Decomposition::regular_grid(MPI_COMM_WORLD, s.box));
  serial.update_neighbours_and_density();
  decomposed.update_neighbours_and_density();
  std::vector<int> water_here{0};
  for (std::size_t i = 0; i < decomposed.owned(); ++i) water_here[0] += decomposed.particles().kind[i] == isph::Kind::fluid;
  for (int count : all_gather(water_here)) EXPECT_GT(count, 0); // every rank holds water
  int iterations_serial = 0, iterations_decomposed = 0;
  long lifted_serial = 0, lifted_decomposed = 0; // porous_surface connected: flags lifted
  double widest = 0.0; // the largest search radius 2 max h_i of the run, in r_e = 2 h
  for (int k = 0; k < steps; ++k) {
    const auto serial_report = serial.step(dt);
    iterations_serial += serial_report.ppe.iterations;
    lifted_serial += serial_report.porous_surface_kept_interior;
    const auto report = decomposed.step(dt);
    iterations_decomposed += report.ppe.iterations;
    lifted_decomposed += report.porous_surface_kept_interior;
    ASSERT_TRUE(report.ppe.converged) << "step " << k + 1;
    widest = std::max(widest, decomposed.decomposition()->cutoff() / s.support());
  }
  const auto a = gathered(serial), b = gathered(decomposed);
  ASSERT_TRUE(ids_unique_and_complete(a, total));
  ASSERT_TRUE(ids_unique_and_complete(b, total)) << b.size() << " particles for " << total;
  const double scale = rho * g * H_water;
  double dx = 0.0, dp = 0.0, deps = 0.0, dhead = 0.0, lowest_eps = 1.0, deepest = 1.0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].kind, b[k].kind);
    dx = std::max(dx, std::hypot(a[k].x - b[k].x, a[k].y - b[k].y));
    deps = std::max(deps, std::abs(a[k].eps - b[k].eps));
    lowest_eps = std::min(lowest_eps, b[k].eps);
    if (a[k].kind != 0) continue;
    dp = std::max(dp, std::abs(a[k].p - b[k].p));
    dhead = std::max(dhead, std::abs(a[k].head - b[k].head));
    if (a[k].x > column + 2 * r0) deepest = std::min(deepest, a[k].y); // water beyond the column
  }
  const auto ds = serial.diagnostics(), dd = decomposed.diagnostics();
  if (world_rank() == 0)
    std::printf("[ measured ] porous dam break%s%s, %s at %d ranks vs serial, %d steps: max |dx| %.3e r0, "
                "max |dp| %.3e rho g H, max |d eps| %.3e, max |d head| %.3e H, PPE iterations %d vs %d, "
                "volume %.9f vs %.9f, search radius up to %.3f r_e, lowest eps %.3f, water beyond the "
                "column down to y = %.4f m, porous surface flags lifted %ld vs %ld\n",
                unsaturated ? " (unsaturated 0.8)" : "", connected ? " (porous_surface connected)" : "",
                backend.c_str(), world_size(), steps, dx / r0, dp / scale, deps, dhead / H_water,
                iterations_decomposed, iterations_serial, dd.volume, ds.volume, widest, lowest_eps,
                deepest, lifted_decomposed, lifted_serial);
  EXPECT_LT(dx, 1e-3 * r0);
  EXPECT_LT(dp, 1e-2 * scale);
  EXPECT_LT(deps, 1e-6);
  EXPECT_LT(dhead, 1e-2 * H_water); // head = p / (rho g) + z: the pressure's bound
  EXPECT_LT(lowest_eps, 0.5);       // the layer is there
  EXPECT_LT(deepest, layer);        // water entered the dry layer
  EXPECT_GT(widest, 1.0);           // some h_i grew: the lists reached beyond 2 h
  EXPECT_EQ(dd.fluid_particles, ds.fluid_particles);
  EXPECT_NEAR(dd.volume, ds.volume, 1e-6 * ds.volume);
  EXPECT_NEAR(dd.kinetic_energy, ds.kinetic_energy, 1e-3 * ds.kinetic_energy);
  EXPECT_NEAR(dd.max_speed, ds.max_speed, 1e-3 * ds.max_speed);
  EXPECT_EQ(lifted_decomposed, lifted_serial); // the same flags lifted, step by step summed
}

TEST(FluidDecomposed, PorousDamBreakMatchesSerialHypre) { compare_porous_with_serial("hypre-amg"); }

TEST(FluidDecomposed, PorousDamBreakMatchesSerialJacobiCg) { compare_porous_with_serial("isph-cg"); }

TEST(FluidDecomposed, PorousDamBreakUnsaturatedMatchesSerialJacobiCg) {
  compare_porous_with_serial("isph-cg", true);
}

TEST(FluidDecomposed, PorousDamBreakConnectedSurfaceMatchesSerialJacobiCg) {
  compare_porous_with_serial("isph-cg", false, true);
}

// The coupling decomposed: the dam break of compare_with_serial with a bed of DEM-like grains
// (set_grains, the same set on every rank, moved by the test) covering the floor 0.04 m deep
// (one grain per lattice site, V_s = 0.55 r0^2, d = 3 mm, drifting at a few cm/s), and a moving
// wall block (add_moving_walls: a 5 x 5 square of wall particles in the water column, pushed
// along +x and up at a prescribed speed, move_walls every step). The sub-boxes of 2 and 4 ranks
// cut the column, the bed and the block (on lattice sites, across x and y = 0.12 m) from the first step. After 200 steps against the
// serial solver: particle positions and pressures as for the dam break (the same PPE-tolerance
// argument: the grains' resistance only raises beta, ~3 at eps = 0.45, as the porous layer's
// does); the grains' drag, buoyancy, porosity, water velocity and hydraulic gradient, and the
// block's pressure force (member by member) and added mass, each within 1e-3 of its own scale:
// they are kernel sums of the pressures and velocities, whose step-to-step differences of
// ~5e-5 (the pressure bound above) they inherit, 1e-3 leaves a margin of 20.
void compare_coupled_with_serial(const std::string &backend, isph::GrainExchange exchange,
                                 bool porosity_rate = false) {
  const int steps = 200;
  const double bed = 0.04;
  const auto s = dam_break_settings(backend);
  isph::FluidSolver serial(s), decomposed(s);
  isph::SolidPhase grains;
  for (double x = 0.5 * r0; x < s.box.hi.x; x += r0)
    for (double y = 0.5 * r0; y < bed; y += r0) grains.add(Vec3(x, y, 0.0), 0.55 * r0 * r0, 0.003);
  // With the porosity rate the grains also respond to the pressure in the PPE (the Schur term,
  // whose rows reach other ranks' beyond the ghost layer): a mass (rubble, 2650 kg/m3) per grain.
  if (porosity_rate)
    for (double &m : grains.mass) m = 2650.0 * 0.55 * r0 * r0;
  std::vector<Vec3> block, block_velocity, block_acceleration;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) block.push_back(Vec3(0.108 + (i + 0.5) * r0, 0.108 + (j + 0.5) * r0, 0.0));
  block_velocity.assign(block.size(), Vec3(0.05, 0.02, 0.0));
  block_acceleration.assign(block.size(), Vec3());
  isph::GrainOptions options;
  options.exchange = exchange;
  options.porosity_floor = 0.3;
  options.porosity_rate = porosity_rate;
  const auto grain_velocity = [](const Vec3 &x, double t) {
    return Vec3(0.02 * std::sin(40.0 * x.y + 30.0 * t), 0.01 * std::cos(60.0 * x.x), 0.0);
  };
  std::size_t handle[2];
  for (int f = 0; f < 2; ++f) {
    isph::FluidSolver &fluid = f == 0 ? serial : decomposed;
    build_dam_break(fluid);
    handle[f] = fluid.add_moving_walls(block);
    fluid.move_walls(handle[f], block, block_velocity, block_acceleration);
    fluid.set_grains(grains, options);
  }
  const std::size_t total = serial.particles().size();
  decomposed.decompose(Decomposition::regular_grid(MPI_COMM_WORLD, s.box));
  serial.update_neighbours_and_density();
  decomposed.update_neighbours_and_density();
  std::vector<int> members_here{0};
  for (std::size_t i = 0; i < decomposed.owned(); ++i)
    members_here[0] += decomposed.particles().kind[i] == isph::Kind::moving_wall;
  int ranks_with_members = 0;
  for (int count : all_gather(members_here)) ranks_with_members += count > 0;
  EXPECT_EQ(ranks_with_members, std::min(world_size(), 4)); // the block straddles the cuts
  for (int k = 0; k < steps; ++k) {
    const auto a = serial.step(dt);
    const auto b = decomposed.step(dt);
    ASSERT_TRUE(a.ppe.converged && b.ppe.converged) << "step " << k + 1;
    // The grains and the block move on, the same on every rank and in both solvers.
    for (std::size_t g = 0; g < grains.size(); ++g) {
      grains.velocity[g] = grain_velocity(grains.position[g], (k + 1) * dt);
      grains.position[g] += grains.velocity[g] * dt;
    }
    for (auto &x : block) x += block_velocity[0] * dt;
    for (int f = 0; f < 2; ++f) {
      isph::FluidSolver &fluid = f == 0 ? serial : decomposed;
      fluid.set_grains(grains, options);
      fluid.move_walls(handle[f], block, block_velocity, block_acceleration);
    }
  }
  // The water under the block was removed (ids with gaps): the same ids, each once.
  const auto a = gathered(serial), b = gathered(decomposed);
  ASSERT_EQ(a.size(), total);
  ASSERT_EQ(b.size(), total);
  double dx = 0.0, dp = 0.0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].id, b[k].id);
    if (k > 0) {
      ASSERT_LT(b[k - 1].id, b[k].id);
    }
    EXPECT_EQ(a[k].kind, b[k].kind);
    dx = std::max(dx, std::hypot(a[k].x - b[k].x, a[k].y - b[k].y));
    if (a[k].kind == 0) dp = std::max(dp, std::abs(a[k].p - b[k].p));
  }
  // The largest difference of a per-grain (per-member) vector field over its largest magnitude.
  const auto relative = [](const std::vector<Vec3> &u, const std::vector<Vec3> &v) {
    double diff = 0.0, scale = 0.0;
    for (std::size_t k = 0; k < u.size(); ++k) {
      diff = std::max(diff, norm(u[k] - v[k]));
      scale = std::max(scale, norm(u[k]));
    }
    return scale > 0.0 ? diff / scale : (diff > 0.0 ? 1.0 : 0.0);
  };
  const auto &ca = serial.grain_coupling(), &cb = decomposed.grain_coupling();
  ASSERT_EQ(ca.drag.size(), grains.size());
  ASSERT_EQ(cb.drag.size(), grains.size());
  double deps = 0.0, wet = 0.0;
  for (std::size_t g = 0; g < grains.size(); ++g) {
    deps = std::max(deps, std::abs(ca.porosity[g] - cb.porosity[g]));
    wet += ca.porosity[g] < 1.0;
  }
  const double drag = relative(ca.drag, cb.drag), buoyancy = relative(ca.buoyancy, cb.buoyancy),
               velocity = relative(ca.fluid_velocity, cb.fluid_velocity),
               gradient = relative(ca.hydraulic_gradient, cb.hydraulic_gradient),
               wall = relative(serial.wall_forces(handle[0]), decomposed.wall_forces(handle[1]));
  Vec3 force_a, force_b;
  for (const Vec3 &f : serial.wall_forces(handle[0])) force_a += f;
  for (const Vec3 &f : decomposed.wall_forces(handle[1])) force_b += f;
  const Vec3 ma = serial.wall_added_mass(handle[0]), mb = decomposed.wall_added_mass(handle[1]);
  const double added = norm(ma - mb) / norm(ma);
  if (world_rank() == 0)
    std::printf("[ measured ] coupled dam break (%s exchange%s), %s at %d ranks vs serial, %d steps: "
                "max |dx| %.3e r0, max |dp| %.3e rho g H; grains (%g wet): drag %.3e, buoyancy %.3e, "
                "water velocity %.3e, hydraulic gradient %.3e, max |d eps| %.3e; block: member forces "
                "%.3e, total (%.6g, %.6g) vs (%.6g, %.6g) N/m, added mass %.3e (%.6g kg/m)\n",
                exchange == isph::GrainExchange::pairwise ? "pairwise" : "paper",
                porosity_rate ? ", porosity rate" : "", backend.c_str(),
                world_size(), steps, dx / r0, dp / (rho * g * H), wet, drag, buoyancy, velocity,
                gradient, deps, wall, force_b.x, force_b.y, force_a.x, force_a.y, added, ma.x);
  EXPECT_LT(dx, 1e-3 * r0);
  EXPECT_LT(dp, 1e-2 * rho * g * H);
  EXPECT_GT(wet, 0.5 * grains.size()); // the water reached the bed
  EXPECT_LT(drag, 1e-3);
  EXPECT_LT(buoyancy, 1e-3);
  EXPECT_LT(velocity, 1e-3);
  EXPECT_LT(gradient, 1e-3);
  EXPECT_LT(deps, 1e-6);
  EXPECT_LT(wall, 1e-3);
  EXPECT_GT(norm(force_a), 0.0);
  EXPECT_LT(norm(force_a - force_b), 1e-3 * norm(force_a));
  EXPECT_GT(ma.x, 0.0);
  EXPECT_LT(added, 1e-3);
  EXPECT_EQ(decomposed.diagnostics().fluid_particles, serial.diagnostics().fluid_particles);
}

TEST(FluidDecomposed, CoupledDamBreakMatchesSerialHypre) {
  compare_coupled_with_serial("hypre-amg", isph::GrainExchange::pairwise);
}

TEST(FluidDecomposed, CoupledDamBreakMatchesSerialJacobiCgPaperExchange) {
  compare_coupled_with_serial("isph-cg", isph::GrainExchange::paper);
}

TEST(FluidDecomposed, CoupledDamBreakWithPorosityRateMatchesSerialJacobiCg) {
  compare_coupled_with_serial("isph-cg", isph::GrainExchange::pairwise, true);
}

// porous_surface connected over the ranks (FluidSolver::keep_connected_porous_surface): the
// scene of tests/unit/isph/test_porous_surface.cpp (2-d, r0 = 1 cm, water to 0.25 m over a
// porous bed below 0.15 m, a cavity of two sites in the bed right of x = 0.095 m, y = 0.055 m,
// which the sub-boxes of 2 and 4 ranks cut at x = 0.1 m). The water at the cavity's edge is
// flagged by the density test; with the option it is interior, and every particle's flag is
// the serial solver's.
TEST(FluidDecomposed, PorousSurfaceConnectedFlagsMatchSerial) {
  const double spacing = 0.01;
  const Vec3 edge(0.095, 0.055, 0.0);
  const auto cavity = [&](const Vec3 &r) {
    return std::abs(r.y - edge.y) < 1e-9 && (std::abs(r.x - edge.x - spacing) < 1e-9 ||
                                            std::abs(r.x - edge.x - 2.0 * spacing) < 1e-9);
  };
  const auto build = [&](isph::FluidSolver &fluid) {
    fluid.fill([&](const Vec3 &r) { return r.y < 0.25 && !cavity(r); });
    fluid.add_porous_zone([](const Vec3 &r) { return r.y < 0.15; }, 0.5, 0.001);
  };
  isph::FluidSettings s;
  s.dimension = 2;
  s.spacing = spacing;
  s.density = 1000.0;
  s.viscosity = 1e-6;
  s.ppe_solver = "isph-cg";
  s.box.lo = Vec3(0.0, 0.0, -0.5 * spacing); // one cell across z: the grid splits x and y
  s.box.hi = Vec3(0.2, 0.3, 0.5 * spacing);
  isph::FluidSolver local(s);
  s.porous_surface_connected = true;
  isph::FluidSolver serial(s), decomposed(s);
  for (auto *fluid : {&local, &serial, &decomposed}) build(*fluid);
  decomposed.decompose(Decomposition::regular_grid(MPI_COMM_WORLD, s.box));
  for (auto *fluid : {&local, &serial, &decomposed}) fluid->update_neighbours_and_density();
  const auto a = gathered(serial), b = gathered(decomposed), c = gathered(local);
  ASSERT_EQ(a.size(), b.size());
  long differ = 0, lifted = 0, at = -1;
  for (std::size_t k = 0; k < a.size(); ++k) {
    differ += a[k].free_surface != b[k].free_surface;
    lifted += c[k].free_surface && !a[k].free_surface;
    if (std::abs(a[k].x - edge.x) < 1e-9 && std::abs(a[k].y - edge.y) < 1e-9) at = static_cast<long>(k);
  }
  ASSERT_GE(at, 0);
  EXPECT_TRUE(c[at].free_surface);  // the premise: flagged by the density test alone
  EXPECT_FALSE(a[at].free_surface); // interior with the option
  EXPECT_GE(lifted, 1);
  EXPECT_EQ(differ, 0);
  if (world_rank() == 0)
    std::printf("[ measured ] porous_surface connected at %d ranks: %ld flags lifted, %ld differ from serial\n",
                world_size(), lifted, differ);
}

// What is not decomposed is refused on every rank, naming it.
TEST(FluidDecomposed, RefusesWhatIsNotDecomposed) {
  auto s = dam_break_settings("eigen-ic");
  isph::FluidSolver fluid(s);
  build_dam_break(fluid);
  try {
    fluid.decompose(Decomposition::regular_grid(MPI_COMM_WORLD, s.box));
    FAIL() << "a serial-only PPE solver was accepted";
  } catch (const std::invalid_argument &e) {
    EXPECT_NE(std::string(e.what()).find("eigen-ic"), std::string::npos) << e.what();
  }
}

} // namespace
