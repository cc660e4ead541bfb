// NeighbourList: the cell-list search against brute force O(N^2) with minimum-image distances,
// for bounded, partly periodic and fully periodic boxes, periodic axes of only 2 or 3 cells, a
// bounded axis of one cell, and particles outside the grid on bounded axes (clamped cells);
// sort_order() with Particles::reorder; the refusal of a periodic axis shorter than 2 r_e.
// Everything here is exact (sets of indices), so no tolerances.
#include "isph/box.h"
#include "isph/neighbours.h"
#include "isph/particles.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using isph::Box;
using isph::NeighbourList;
using isph::Vec3;

using Sets = std::vector<std::vector<std::uint32_t>>;

// Uniform in [lo, hi) from the raw mt19937 stream (fixed by the standard): portable.
struct Random {
  std::mt19937 gen;
  explicit Random(unsigned seed) : gen(seed) {}
  double operator()(double lo, double hi) { return lo + (hi - lo) * (gen() / 4294967296.0); }
};

std::vector<Vec3> random_positions(std::size_t n, const Vec3 &lo, const Vec3 &hi, unsigned seed) {
  Random u(seed);
  std::vector<Vec3> x(n);
  for (auto &p : x) p = Vec3(u(lo.x, hi.x), u(lo.y, hi.y), u(lo.z, hi.z));
  return x;
}

// Brute force: every j != i with |minimum_image(x_j - x_i)| < cutoff (the paper's r_e > r_ij).
Sets brute_force(const std::vector<Vec3> &x, const Box &box, double cutoff) {
  Sets sets(x.size());
  for (std::size_t i = 0; i < x.size(); ++i)
    for (std::size_t j = 0; j < x.size(); ++j) {
      if (i == j) continue;
      if (isph::norm2(box.minimum_image(x[j] - x[i])) < cutoff * cutoff)
        sets[i].push_back(static_cast<std::uint32_t>(j));
    }
  return sets; // ascending j already
}

Sets from_list(const NeighbourList &list) {
  Sets sets(list.size());
  for (std::size_t i = 0; i < list.size(); ++i) {
    for (auto k = list.begin(i); k < list.end(i); ++k) sets[i].push_back(list[k]);
    std::sort(sets[i].begin(), sets[i].end());
  }
  return sets;
}

// Builds the list and compares it with brute force, particle by particle.
void expect_matches_brute_force(const std::vector<Vec3> &x, const Box &box, double cutoff,
                                const Vec3 &grid_lo, const Vec3 &grid_hi, const std::string &what) {
  NeighbourList list;
  list.build(x, box, cutoff, grid_lo, grid_hi);
  ASSERT_EQ(list.size(), x.size()) << what;
  const Sets expected = brute_force(x, box, cutoff);
  const Sets found = from_list(list);
  std::size_t pairs = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    ASSERT_EQ(found[i], expected[i]) << what << ": particle " << i;
    pairs += expected[i].size();
  }
  EXPECT_EQ(list.pair_count(), pairs) << what;
  // Not a vacuous comparison: on average several neighbours per particle.
  EXPECT_GT(pairs, 2 * x.size()) << what;
}

Box make_box(const Vec3 &lo, const Vec3 &hi, std::array<bool, 3> periodic) {
  Box b;
  b.lo = lo;
  b.hi = hi;
  b.periodic = periodic;
  return b;
}

constexpr double re = 0.1; // the cutoff r_e = 2h in these tests

TEST(Neighbours, BoundedBoxMatchesBruteForce) {
  const Box box = make_box(Vec3(0, 0, 0), Vec3(1.0, 0.7, 0.45), {false, false, false});
  const auto x = random_positions(1500, box.lo, box.hi, 1u);
  expect_matches_brute_force(x, box, re, box.lo, box.hi, "bounded");
  // A cell size that does not divide the box (0.7 / 0.1 = 7 cells, 0.45 -> 4 cells of 0.1125).
  expect_matches_brute_force(x, box, 0.093, box.lo, box.hi, "bounded, odd cutoff");
}

TEST(Neighbours, OnePeriodicAxisMatchesBruteForce) {
  for (int axis = 0; axis < 3; ++axis) {
    std::array<bool, 3> periodic{false, false, false};
    periodic[axis] = true;
    const Box box = make_box(Vec3(-0.2, 0, 0.1), Vec3(0.6, 0.5, 0.55), periodic);
    const auto x = random_positions(1200, box.lo, box.hi, 2u + axis);
    expect_matches_brute_force(x, box, re, box.lo, box.hi, "periodic axis " + std::to_string(axis));
  }
}

TEST(Neighbours, AllPeriodicMatchesBruteForce) {
  const Box box = make_box(Vec3(0, 0, 0), Vec3(0.5, 0.42, 0.61), {true, true, true});
  const auto x = random_positions(1500, box.lo, box.hi, 5u);
  expect_matches_brute_force(x, box, re, box.lo, box.hi, "all periodic");
}

TEST(Neighbours, ShortPeriodicAxisMatchesBruteForce) {
  // Periodic axes just over 2 r_e (2 cells: the -1 and +1 neighbour cells coincide) and just
  // over 3 r_e (3 cells), exactly 2 r_e, and a bounded axis shorter than r_e (1 cell).
  for (double length : {2.0 * re, 2.05 * re, 2.5 * re, 3.05 * re}) {
    const Box box = make_box(Vec3(0, 0, 0), Vec3(length, 0.5, 0.4), {true, false, false});
    const auto x = random_positions(800, box.lo, box.hi, 7u);
    expect_matches_brute_force(x, box, re, box.lo, box.hi,
                               "periodic x of " + std::to_string(length / re) + " r_e");
  }
  {
    const Box box = make_box(Vec3(0, 0, 0), Vec3(2.05 * re, 2.05 * re, 2.05 * re),
                             {true, true, true});
    const auto x = random_positions(400, box.lo, box.hi, 8u);
    expect_matches_brute_force(x, box, re, box.lo, box.hi, "all periodic, 2 cells each");
  }
  {
    // A quasi-2D slab: bounded z of 0.5 r_e (one cell), periodic x of 2.05 r_e.
    const Box box = make_box(Vec3(0, 0, 0), Vec3(2.05 * re, 0.6, 0.05), {true, false, false});
    const auto x = random_positions(600, box.lo, box.hi, 9u);
    expect_matches_brute_force(x, box, re, box.lo, box.hi, "thin bounded z");
  }
}

TEST(Neighbours, ParticlesOutsideBoundedGridAreClampedExactly) {
  // The grid covers only the middle of the cloud on the bounded axes x and z; particles beyond
  // it, some far beyond, land in the edge cells. y is periodic.
  const Box box = make_box(Vec3(0, 0, 0), Vec3(1.0, 0.4, 0.6), {false, true, false});
  auto x = random_positions(1500, Vec3(-0.3, 0, -0.2), Vec3(1.3, 0.4, 0.8), 11u);
  Random u(12u);
  for (int k = 0; k < 40; ++k) { // clusters far outside, so they have neighbours there
    const Vec3 c(k % 2 ? 5.0 : -4.0, u(0, 0.4), k % 3 ? 3.0 : -2.0);
    x.push_back(c + Vec3(u(-0.05, 0.05), u(-0.05, 0.05), u(-0.05, 0.05)));
  }
  expect_matches_brute_force(x, box, re, Vec3(0.2, 0, 0.25), Vec3(0.8, 0.4, 0.45),
                             "outside the grid");
  // The grid smaller than one cell on x: everything in one column of cells.
  expect_matches_brute_force(x, box, re, Vec3(0.45, 0, 0.0), Vec3(0.5, 0.4, 0.6),
                             "grid of one cell on x");
}

TEST(Neighbours, DegenerateCounts) {
  const Box box = make_box(Vec3(0, 0, 0), Vec3(1, 1, 1), {true, false, false});
  NeighbourList list;
  list.build({}, box, re, box.lo, box.hi);
  EXPECT_EQ(list.size(), 0u);
  EXPECT_EQ(list.pair_count(), 0u);
  list.build({Vec3(0.5, 0.5, 0.5)}, box, re, box.lo, box.hi);
  ASSERT_EQ(list.size(), 1u);
  EXPECT_EQ(list.begin(0), list.end(0));
  // Coincident particles are neighbours (r = 0 < r_e); a pair across the periodic face too.
  list.build({Vec3(0.5, 0.5, 0.5), Vec3(0.5, 0.5, 0.5), Vec3(0.99, 0.5, 0.5),
              Vec3(0.02, 0.5, 0.5)},
             box, re, box.lo, box.hi);
  const Sets sets = from_list(list);
  EXPECT_EQ(sets[0], (std::vector<std::uint32_t>{1}));
  EXPECT_EQ(sets[1], (std::vector<std::uint32_t>{0}));
  EXPECT_EQ(sets[2], (std::vector<std::uint32_t>{3}));
  EXPECT_EQ(sets[3], (std::vector<std::uint32_t>{2}));
}

TEST(Neighbours, SortOrderIsPermutationAndKeepsNeighbourSets) {
  const Box box = make_box(Vec3(0, 0, 0), Vec3(0.8, 0.5, 0.4), {true, false, true});
  isph::Particles p;
  const auto x = random_positions(1000, box.lo, box.hi, 21u);
  for (std::size_t i = 0; i < x.size(); ++i)
    p.add(static_cast<std::int64_t>(1000 + 7 * i), isph::Kind::fluid, x[i], 1.0 + i);

  NeighbourList list;
  list.build(p.position, box, re, box.lo, box.hi);
  // Neighbour sets by particle id before sorting.
  std::vector<std::vector<std::int64_t>> before(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    for (auto k = list.begin(i); k < list.end(i); ++k) before[i].push_back(p.id[list[k]]);
    std::sort(before[i].begin(), before[i].end());
  }

  const std::vector<std::uint32_t> order = list.sort_order(p.position, box, re, box.lo, box.hi);
  ASSERT_EQ(order.size(), p.size());
  std::vector<std::uint32_t> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  std::vector<std::uint32_t> identity(p.size());
  std::iota(identity.begin(), identity.end(), 0u);
  EXPECT_EQ(sorted, identity) << "sort_order() is not a permutation";
  EXPECT_NE(order, identity) << "random particles should need reordering";

  const std::vector<std::int64_t> old_id = p.id;
  const std::vector<double> old_mass = p.mass;
  p.reorder(order);
  for (std::size_t k = 0; k < p.size(); ++k) { // fields travel with the particle
    ASSERT_EQ(p.id[k], old_id[order[k]]);
    ASSERT_EQ(p.mass[k], old_mass[order[k]]);
    ASSERT_EQ(p.position[k].x, x[order[k]].x);
  }

  // Sorted by cell: consecutive particles are mostly close. On random input, neighbours of a
  // particle are nearer in index after sorting than before (a locality check, not exactness).
  list.build(p.position, box, re, box.lo, box.hi);
  double spread_after = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (auto k = list.begin(i); k < list.end(i); ++k)
      spread_after += std::abs(static_cast<double>(list[k]) - static_cast<double>(i));
  double spread_before = 0.0;
  {
    NeighbourList unsorted;
    unsorted.build(x, box, re, box.lo, box.hi);
    for (std::size_t i = 0; i < x.size(); ++i)
      for (auto k = unsorted.begin(i); k < unsorted.end(i); ++k)
        spread_before += std::abs(static_cast<double>(unsorted[k]) - static_cast<double>(i));
  }
  EXPECT_LT(spread_after, 0.5 * spread_before);

  // The same neighbour sets by id.
  std::vector<std::size_t> index_of_old(p.size()); // old index -> new index
  for (std::size_t k = 0; k < p.size(); ++k) index_of_old[order[k]] = k;
  for (std::size_t i = 0; i < p.size(); ++i) {
    std::vector<std::int64_t> after;
    const std::size_t inew = index_of_old[i];
    for (auto k = list.begin(inew); k < list.end(inew); ++k) after.push_back(p.id[list[k]]);
    std::sort(after.begin(), after.end());
    ASSERT_EQ(after, before[i]) << "particle id " << old_id[i];
  }
}

TEST(Neighbours, PeriodicAxisShorterThanTwoCutoffsThrows) {
  NeighbourList list;
  const std::vector<Vec3> x = {Vec3(0.05, 0.05, 0.05)};
  for (int axis = 0; axis < 3; ++axis) {
    std::array<bool, 3> periodic{false, false, false};
    periodic[axis] = true;
    Vec3 hi(1, 1, 1);
    hi[axis] = 1.99 * re;
    const Box box = make_box(Vec3(0, 0, 0), hi, periodic);
    EXPECT_THROW(list.build(x, box, re, box.lo, box.hi), std::invalid_argument) << axis;
    EXPECT_THROW(list.sort_order(x, box, re, box.lo, box.hi), std::invalid_argument) << axis;
    // The same length on a bounded axis is fine (one cell), and a periodic 2 r_e is allowed.
    const Box bounded = make_box(Vec3(0, 0, 0), hi, {false, false, false});
    EXPECT_NO_THROW(list.build(x, bounded, re, bounded.lo, bounded.hi)) << axis;
    hi[axis] = 2.0 * re;
    const Box exact = make_box(Vec3(0, 0, 0), hi, periodic);
    EXPECT_NO_THROW(list.build(x, exact, re, exact.lo, exact.hi)) << axis;
  }
}

} // namespace
