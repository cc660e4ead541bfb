// Connected components across ranks (the PPE's floating groups): for random particles whose
// neighbour graph falls into many clusters, the label (smallest key) and the flag (any member
// flagged) of each owned node's component equal those of a serial union-find over all particles
// with the periodic search; the labels of unflagged components gathered over the ranks are the
// serial ones; element-wise reductions.
#include "isph/neighbours.h"
#include "support.h"

#include <gtest/gtest.h>

#include <numeric>

namespace {

using namespace isph_test; // Box, Particles, Random, ... of support.h

bool node(std::int64_t id) { return id % 7 != 3; }
bool flag(std::int64_t id) { return id % 41 == 0; }

void check_scene(unsigned seed) {
  Random u(seed);
  const Box box = random_box(u, seed % 8);
  Decomposition d = Decomposition::regular_grid(MPI_COMM_WORLD, box);
  // Near the percolation threshold of 800 points in the box: clusters of all sizes.
  double volume = 1.0;
  for (int a = 0; a < 3; ++a) volume *= box.length(a);
  double cutoff = std::min(smallest_width(d), 0.8 * std::cbrt(volume / 800.0));
  for (int a = 0; a < 3; ++a)
    if (box.periodic[a]) cutoff = std::min(cutoff, 0.45 * box.length(a));
  Particles all, p;
  for (int k = 0; k < 800; ++k) {
    const Vec3 r(u(box.lo.x, box.hi.x), u(box.lo.y, box.hi.y), u(box.lo.z, box.hi.z));
    all.add(k, isph::Kind::fluid, r, 1.0);
    if (d.owns(r)) p.add(k, isph::Kind::fluid, r, 1.0);
  }

  // Serial: union-find over every node pair of the periodic search.
  isph::NeighbourList serial;
  serial.build(all.position, box, cutoff, box.lo, box.hi);
  std::vector<std::int64_t> parent(all.size());
  std::iota(parent.begin(), parent.end(), 0);
  const auto root = [&parent](std::int64_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (std::size_t i = 0; i < all.size(); ++i)
    for (auto k = serial.begin(i); k < serial.end(i); ++k)
      if (node(all.id[i]) && node(serial[k])) {
        const auto a = root(static_cast<std::int64_t>(i)), b = root(serial[k]);
        parent[std::max(a, b)] = std::min(a, b); // the root is the smallest id
      }
  std::vector<std::uint8_t> serial_flag(all.size(), 0);
  for (std::size_t i = 0; i < all.size(); ++i)
    if (node(all.id[i]) && flag(all.id[i])) serial_flag[root(static_cast<std::int64_t>(i))] = 1;
  std::vector<std::int64_t> serial_floating;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (node(all.id[i]) && root(static_cast<std::int64_t>(i)) == static_cast<std::int64_t>(i) &&
        !serial_flag[i])
      serial_floating.push_back(static_cast<std::int64_t>(i));

  // Distributed.
  d.build_ghosts(p, cutoff);
  isph::NeighbourList local;
  Vec3 lo = box.lo, hi = box.hi;
  for (const auto &r : p.position)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], r[a]);
      hi[a] = std::max(hi[a], r[a]);
    }
  local.build(p.position, Box{}, cutoff, lo, hi);
  std::vector<std::int64_t> key(p.size());
  std::vector<std::uint8_t> flags(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    key[i] = node(p.id[i]) ? p.id[i] : -1;
    flags[i] = flag(p.id[i]);
  }
  const auto c = d.connected_components(key, flags, local);
  long long wrong = 0;
  std::vector<std::int64_t> floating;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!node(p.id[i])) {
      wrong += c.label[i] != -1;
      continue;
    }
    const auto r = root(p.id[i]);
    wrong += c.label[i] != r || c.flagged[i] != serial_flag[r];
    if (i < d.n_owned() && !c.flagged[i]) floating.push_back(c.label[i]);
  }
  SCOPED_TRACE("seed " + std::to_string(seed) + ", cutoff " + std::to_string(cutoff));
  EXPECT_EQ(sum_over_ranks(wrong), 0);
  EXPECT_EQ(d.union_over_ranks(floating), serial_floating);
  if (world_rank() == 0 && seed % 8 == 7)
    std::printf("[          ] seed %u: %zu floating groups, %d exchange round(s)\n", seed,
                serial_floating.size(), c.rounds);
}

TEST(Components, SameAsSerialUnionFind) {
  for (unsigned seed = 300; seed < 316; ++seed) check_scene(seed);
}

TEST(Components, ElementWiseReductions) {
  Box box;
  box.hi = Vec3(1, 1, 1);
  const Decomposition d = Decomposition::regular_grid(MPI_COMM_WORLD, box);
  const double r = world_rank(), n = world_size();
  std::vector<double> sums{1.0, r}, minima{r, -r};
  d.sum(sums);
  d.min(minima);
  EXPECT_EQ(sums, (std::vector<double>{n, n * (n - 1) / 2}));
  EXPECT_EQ(minima, (std::vector<double>{0.0, -(n - 1)}));
}

} // namespace
