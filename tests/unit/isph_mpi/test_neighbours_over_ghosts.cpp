// The neighbour search the fluid solver will run on each rank: a cell list over the owned
// particles and their ghosts, in a box with every axis bounded (the ghosts are the periodic
// images), gives each owned particle exactly the neighbours (by id) that the serial search over
// all particles finds with periodic axes and minimum images. Random particles, boxes with every
// mix of periodic axes, particles beyond the bounded faces (wall layers). Exact sets.
#include "isph/neighbours.h"
#include "support.h"

#include <gtest/gtest.h>

namespace {

using namespace isph_test; // Box, Particles, Random, ... of support.h

void check_scene(unsigned seed) {
  Random u(seed);
  Box box = random_box(u, seed % 8);
  Decomposition d = Decomposition::regular_grid(MPI_COMM_WORLD, box);
  double cutoff = smallest_width(d) * u(0.3, 0.9);
  for (int a = 0; a < 3; ++a) // the serial search needs 2 r_e per periodic axis
    if (box.periodic[a]) cutoff = std::min(cutoff, 0.45 * box.length(a));

  // All particles on every rank (serial reference), each rank keeping its own.
  Particles all, p;
  Vec3 grid_lo = box.lo, grid_hi = box.hi;
  for (int k = 0; k < 600; ++k) {
    Vec3 r;
    for (int a = 0; a < 3; ++a) {
      const double beyond = box.periodic[a] ? 0.0 : 0.3 * cutoff;
      r[a] = u(box.lo[a] - beyond, box.hi[a] + beyond);
      grid_lo[a] = std::min(grid_lo[a], r[a]);
      grid_hi[a] = std::max(grid_hi[a], r[a]);
    }
    all.add(k, isph::Kind::fluid, r, 1.0);
    if (d.owns(r)) p.add(k, isph::Kind::fluid, r, 1.0);
  }
  isph::NeighbourList serial;
  serial.build(all.position, box, cutoff, grid_lo, grid_hi);

  d.build_ghosts(p, cutoff);
  const Box bounded{}; // no periodic axis: the ghosts are the images
  Vec3 lo = grid_lo, hi = grid_hi;
  for (const auto &r : p.position)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], r[a]);
      hi[a] = std::max(hi[a], r[a]);
    }
  isph::NeighbourList local;
  local.build(p.position, bounded, cutoff, lo, hi);

  long long differ = 0, pairs = 0;
  for (std::size_t i = 0; i < d.n_owned(); ++i) {
    std::vector<std::int64_t> mine, reference;
    for (auto k = local.begin(i); k < local.end(i); ++k) mine.push_back(p.id[local[k]]);
    const auto s = static_cast<std::size_t>(p.id[i]); // ids are the serial indices
    for (auto k = serial.begin(s); k < serial.end(s); ++k) reference.push_back(serial[k]);
    std::sort(mine.begin(), mine.end());
    std::sort(reference.begin(), reference.end());
    differ += mine != reference;
    pairs += static_cast<long long>(mine.size());
  }
  SCOPED_TRACE("seed " + std::to_string(seed) + ", cutoff " + std::to_string(cutoff));
  EXPECT_EQ(sum_over_ranks(differ), 0);
  EXPECT_EQ(sum_over_ranks(pairs), static_cast<long long>(serial.pair_count()));
}

TEST(NeighboursOverGhosts, SameListsAsTheSerialPeriodicSearch) {
  for (unsigned seed = 200; seed < 216; ++seed) check_scene(seed);
}

} // namespace
