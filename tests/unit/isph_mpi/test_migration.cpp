// Migration: random walks of particles over 1000 migrate() calls, each particle moving up to
// 0.45 of a sub-box width per axis and call, in boxes with every mix of bounded and periodic
// axes. No particle is lost or duplicated (ids gathered), every field travels with its particle
// (fields derived from the id), positions stay owned and wrapped; ghost layers built on the way
// are dropped by the next migration. A particle moving further, or a NaN position, is refused
// on all ranks.
#include "support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace {

using namespace isph_test; // Box, Particles, Random, ... of support.h

// Particles drawn identically on every rank, each kept by its owner.
Particles scatter(const Decomposition &d, Random &u, std::size_t n) {
  Particles p;
  const auto &box = d.box();
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3 r(u(box.lo.x, box.hi.x), u(box.lo.y, box.hi.y), u(box.lo.z, box.hi.z));
    if (!d.owns(r)) continue;
    p.add(static_cast<std::int64_t>(k) * 3 + 11, isph::Kind::fluid, r, 1.0);
    isph_test::set_fields_from_id(p, p.size() - 1);
  }
  return p;
}

// The ids of all ranks are 11, 14, ... once each.
long long ids_wrong(const Particles &p, std::size_t n) {
  auto ids = isph_test::all_gather(p.id);
  std::sort(ids.begin(), ids.end());
  long long wrong = ids.size() != n;
  for (std::size_t k = 0; k < ids.size() && !wrong; ++k)
    wrong += ids[k] != static_cast<std::int64_t>(k) * 3 + 11;
  return wrong;
}

TEST(Migration, RandomWalksLoseAndDuplicateNothing) {
  const std::size_t n = 600;
  const int steps = 1000;
  long long moved = 0;
  for (unsigned periodic : {0u, 7u, 5u}) { // bounded, periodic, mixed
    Random shared(40 + periodic);
    Box box = isph_test::random_box(shared, periodic);
    Decomposition d = Decomposition::regular_grid(MPI_COMM_WORLD, box);
    Particles p = scatter(d, shared, n);
    Vec3 step;
    for (int a = 0; a < 3; ++a) step[a] = 0.45 * (d.sub_hi()[a] - d.sub_lo()[a]);
    double smallest = 1e300;
    for (int a = 0; a < 3; ++a) smallest = std::min(smallest, box.length(a) / d.grid()[a]);
    Random walk(1000u * periodic + static_cast<unsigned>(isph_test::world_rank()));
    long long lost = 0, misplaced = 0, wrong_fields = 0, wrong_ids = 0;
    for (int s = 0; s < steps; ++s) {
      for (auto &r : p.position)
        for (int a = 0; a < 3; ++a) {
          r[a] += walk(-step[a], step[a]);
          // Bounded axes: reflect a little beyond the faces (wall layers live there).
          const double lo = box.lo[a] - 0.1, hi = box.hi[a] + 0.1;
          if (!box.periodic[a] && r[a] < lo) r[a] = 2 * lo - r[a];
          if (!box.periodic[a] && r[a] > hi) r[a] = 2 * hi - r[a];
        }
      moved += static_cast<long long>(d.migrate(p));
      lost += isph_test::sum_over_ranks(static_cast<long long>(p.size())) !=
              static_cast<long long>(n);
      for (const auto &r : p.position) {
        bool wrapped = true;
        for (int a = 0; a < 3; ++a)
          wrapped = wrapped && (!box.periodic[a] || (r[a] >= box.lo[a] && r[a] < box.hi[a]));
        misplaced += !d.owns(r) || !wrapped;
      }
      if (s % 100 == 99 || s == steps - 1) {
        wrong_fields += static_cast<long long>(isph_test::fields_not_from_id(p, 0, p.size()));
        wrong_ids += ids_wrong(p, n);
      }
      if (s % 50 == 49) d.build_ghosts(p, 0.3 * smallest); // dropped by the next migrate()
    }
    SCOPED_TRACE("periodic axes (bits) " + std::to_string(periodic));
    EXPECT_EQ(lost, 0);
    EXPECT_EQ(isph_test::sum_over_ranks(misplaced), 0);
    EXPECT_EQ(isph_test::sum_over_ranks(wrong_fields), 0);
    EXPECT_EQ(wrong_ids, 0);
  }
  const long long total = isph_test::sum_over_ranks(moved);
  if (isph_test::world_rank() == 0)
    std::printf("[          ] %lld particles sent by migrate() at %d rank(s)\n", total,
                isph_test::world_size());
  if (isph_test::world_size() > 1) {
    EXPECT_GT(total, 0);
  }
}

// The solver wraps positions into the box before migrating (the position update, Eq. (30)):
// a particle that leaves the top sub-box of a periodic axis arrives at migrate() just above lo.
// All ranks in a row along periodic x (N sub-boxes: with N >= 3 the way down to the bottom
// sub-box is N - 1 sub-boxes long, the way up one), 500 wrapped random-walk steps of up to
// 0.45 sub-box: nothing lost, everything owned. Before migrate() took the image nearest the
// sub-box, the 4-rank run refused the first particle that wrapped.
TEST(Migration, WrappedPositionsCrossThePeriodicSeam) {
  const int n_ranks = world_size(), rank = world_rank();
  Box box;
  box.hi = Vec3(2.0 * n_ranks, 1, 1);
  box.periodic = {true, false, false};
  const double width = 2.0;
  const isph::FaceNeighbours neighbours = {{{(rank + n_ranks - 1) % n_ranks, (rank + 1) % n_ranks},
                                            {rank, rank}, {rank, rank}}};
  Decomposition d(MPI_COMM_WORLD, box, Vec3(rank * width, 0, 0), Vec3((rank + 1) * width, 1, 1),
                  {n_ranks, 1, 1}, {rank, 0, 0}, neighbours);
  Random shared(77);
  const std::size_t n = 400;
  Particles p = scatter(d, shared, n);
  Random walk(500u + static_cast<unsigned>(rank));
  long long lost = 0, misplaced = 0;
  for (int s = 0; s < 500; ++s) {
    for (auto &r : p.position) {
      r.x += walk(-0.45 * width, 0.45 * width) + 0.2 * width; // a drift along +x: seam crossings
      r = box.wrap(r);
    }
    d.migrate(p);
    lost += sum_over_ranks(static_cast<long long>(p.size())) != static_cast<long long>(n);
    for (const auto &r : p.position) misplaced += !d.owns(r);
  }
  EXPECT_EQ(lost, 0);
  EXPECT_EQ(sum_over_ranks(misplaced), 0);
  EXPECT_EQ(ids_wrong(p, n), 0);
  EXPECT_EQ(isph_test::fields_not_from_id(p, 0, p.size()), 0u);
}

// An unwrapped position 2.5 sub-box widths beyond the box along a periodic axis lands outside
// the receiving rank at any rank count. (A position wrapped into the box is judged by its image
// nearest the sub-box: a move is then known only modulo the box, and 2.5 widths up a ring of 3
// sub-boxes is half a width down.)
TEST(Migration, ParticleMovingTooFarIsRefusedOnAllRanks) {
  Box box;
  box.hi = Vec3(4, 1, 1);
  box.periodic = {true, false, false};
  Decomposition d = Decomposition::regular_grid(MPI_COMM_WORLD, box);
  Random u(5);
  Particles p = scatter(d, u, 200);
  const double width = d.sub_hi().x - d.sub_lo().x;
  if (isph_test::world_rank() == 0 && p.size() > 0) p.position[0].x = box.hi.x + 2.5 * width;
  try {
    d.migrate(p);
    FAIL() << "no exception";
  } catch (const std::runtime_error &e) {
    EXPECT_NE(std::string(e.what()).find("more than one sub-box"), std::string::npos) << e.what();
  }
}

TEST(Migration, NonFinitePositionIsRefusedOnAllRanks) {
  Box box;
  box.hi = Vec3(1, 1, 1);
  Decomposition d = Decomposition::regular_grid(MPI_COMM_WORLD, box);
  Random u(6);
  Particles p = scatter(d, u, 200);
  if (isph_test::world_rank() == isph_test::world_size() - 1 && p.size() > 0)
    p.position[0].y = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(d.migrate(p), std::runtime_error);
}

TEST(Migration, RankLocalFailureIsThrownOnAllRanksWithItsMessage) {
  Box box;
  box.hi = Vec3(1, 1, 1);
  const Decomposition d = Decomposition::regular_grid(MPI_COMM_WORLD, box);
  const int last = world_size() - 1;
  EXPECT_NO_THROW(d.throw_if_any(false, "unused"));
  try {
    d.throw_if_any(world_rank() == last, "isph: trouble on rank " + std::to_string(world_rank()));
    FAIL() << "no exception";
  } catch (const std::runtime_error &e) {
    EXPECT_EQ(std::string(e.what()), "isph: trouble on rank " + std::to_string(last));
  }
}

} // namespace
