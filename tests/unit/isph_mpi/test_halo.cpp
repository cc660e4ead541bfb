// The ghost layer against brute force: for random particles in random boxes (every mix of
// bounded and periodic axes, even and uneven processor grids, cutoffs up to a sub-box width),
// the (id, periodic image) pairs each rank holds as ghosts are exactly the images of all
// particles, gathered from every rank, that lie in the rank's region grown by the cutoff, and
// the owned sets partition the ids. Then the forward and reverse communications and the PPE row
// numbering, checked against the same gathered data. Exact: no tolerances.
#include "support.h"

#include <gtest/gtest.h>

#include <map>
#include <stdexcept>
#include <tuple>

namespace {

using namespace isph_test; // Box, Particles, Random, ... of support.h

struct Image {
  std::int64_t id;
  std::array<int, 3> shift;
  bool operator<(const Image &o) const { return std::tie(id, shift) < std::tie(o.id, o.shift); }
  bool operator==(const Image &o) const { return id == o.id && shift == o.shift; }
};

struct Owned {
  std::int64_t id;
  Vec3 position;
};

// Random particles in the box, and beyond its bounded faces by up to `beyond` (wall layers),
// drawn identically on every rank; this rank keeps those it owns.
Particles owned_particles(const Decomposition &d, Random &u, std::size_t n, double beyond) {
  Particles p;
  const auto &box = d.box();
  for (std::size_t k = 0; k < n; ++k) {
    Vec3 r;
    for (int a = 0; a < 3; ++a) {
      const double extra = box.periodic[a] ? 0.0 : beyond;
      r[a] = u(box.lo[a] - extra, box.hi[a] + extra);
    }
    if (!d.owns(r)) continue;
    p.add(static_cast<std::int64_t>(1000 + 7 * k), isph::Kind::fluid, r, 1.0);
    set_fields_from_id(p, p.size() - 1);
  }
  return p;
}

// Every image of every particle in the region grown by the cutoff, but this rank's own
// particles themselves.
std::vector<Image> brute_force_ghosts(const Decomposition &d, const std::vector<Owned> &all) {
  const auto &box = d.box();
  const double c = d.cutoff();
  std::vector<Image> ghosts;
  for (const auto &o : all)
    for (int sx = -1; sx <= 1; ++sx)
      for (int sy = -1; sy <= 1; ++sy)
        for (int sz = -1; sz <= 1; ++sz) {
          const std::array<int, 3> s{sx, sy, sz};
          bool inside = true;
          Vec3 r = o.position;
          for (int a = 0; a < 3; ++a) {
            if (s[a] != 0 && !box.periodic[a]) inside = false;
            if (s[a] == 1) r[a] += box.length(a);
            if (s[a] == -1) r[a] -= box.length(a);
            inside = inside && r[a] >= d.region_lo()[a] - c && r[a] < d.region_hi()[a] + c;
          }
          if (!inside || (s == std::array<int, 3>{0, 0, 0} && d.owns(o.position))) continue;
          ghosts.push_back({o.id, s});
        }
  std::sort(ghosts.begin(), ghosts.end());
  return ghosts;
}

std::vector<Owned> gather_owned(const Particles &p, std::size_t n_owned) {
  std::vector<Owned> mine;
  for (std::size_t i = 0; i < n_owned; ++i) mine.push_back({p.id[i], p.position[i]});
  auto all = all_gather(mine);
  std::sort(all.begin(), all.end(), [](const Owned &a, const Owned &b) { return a.id < b.id; });
  return all;
}

const Owned &find(const std::vector<Owned> &all, std::int64_t id) {
  return *std::lower_bound(all.begin(), all.end(), id,
                           [](const Owned &a, std::int64_t v) { return a.id < v; });
}

// Position of the image of `r` that ghost g of d is.
Vec3 image_of(const Decomposition &d, std::size_t g, Vec3 r) {
  for (int a = 0; a < 3; ++a) {
    if (d.ghost_image(g)[a] == 1) r[a] += d.box().length(a);
    if (d.ghost_image(g)[a] == -1) r[a] -= d.box().length(a);
  }
  return r;
}

bool same(const Vec3 &a, const Vec3 &b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

// Every check ends in a verdict agreed by all ranks (EXPECT on a sum over ranks, never an
// ASSERT before a collective call), so a failure on one rank leaves no rank waiting.

// The ghost set, its positions (the owner's plus the image shift, bit for bit) and fields.
void check_ghost_set(const Decomposition &d, const Particles &p, const std::vector<Owned> &all) {
  std::vector<Image> held;
  long long misplaced = 0;
  for (std::size_t g = 0; g < d.n_ghosts(); ++g) {
    const std::size_t i = d.n_owned() + g;
    const auto &image = d.ghost_image(g);
    held.push_back({p.id[i], {image[0], image[1], image[2]}});
    misplaced += !same(image_of(d, g, find(all, p.id[i]).position), p.position[i]);
  }
  std::sort(held.begin(), held.end());
  const auto expected = brute_force_ghosts(d, all);
  EXPECT_EQ(sum_over_ranks(held == expected ? 0 : 1), 0)
      << "rank " << world_rank() << " holds " << held.size() << " ghosts, brute force "
      << expected.size();
  EXPECT_EQ(sum_over_ranks(misplaced), 0);
  const auto wrong = fields_not_from_id(p, d.n_owned(), p.size());
  EXPECT_EQ(sum_over_ranks(static_cast<long long>(wrong)), 0);
}

// Forward communication: new owner values reach every ghost, positions with their shifts.
void check_forward(const Decomposition &d, Particles &p) {
  const std::size_t n_owned = d.n_owned();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const bool owned = i < n_owned;
    p.pressure[i] = owned ? 3.0 * static_cast<double>(p.id[i]) : -1.0;
    p.kind[i] = owned ? isph::Kind::moving_wall : isph::Kind::fluid;
    p.position[i] = owned ? p.position[i] + Vec3(1e-3, -2e-3, 0.5e-3) * (p.id[i] % 5) : Vec3();
  }
  d.update_ghosts(p.pressure, p.kind);
  d.update_ghost_positions(p.position);
  const auto moved = gather_owned(p, n_owned);
  long long stale = 0;
  for (std::size_t g = 0; g < d.n_ghosts(); ++g) {
    const std::size_t i = n_owned + g;
    stale += p.pressure[i] != 3.0 * static_cast<double>(p.id[i]) ||
             p.kind[i] != isph::Kind::moving_wall ||
             !same(image_of(d, g, find(moved, p.id[i]).position), p.position[i]);
  }
  EXPECT_EQ(sum_over_ranks(stale), 0);
}

// Reverse communication: each owner receives the sum over all its ghosts on all ranks.
void check_reverse(const Decomposition &d, const Particles &p) {
  const std::size_t n_owned = d.n_owned();
  std::vector<double> count(p.size(), 0.0);
  std::vector<Vec3> vector_count(p.size());
  for (std::size_t i = n_owned; i < p.size(); ++i) {
    count[i] = 1.0;
    vector_count[i] = Vec3(1.0, -2.0, 0.5);
  }
  d.sum_ghosts_into_owners(count);
  d.sum_ghosts_into_owners(vector_count);
  auto every_ghost = all_gather(std::vector<std::int64_t>(
      p.id.begin() + static_cast<std::ptrdiff_t>(n_owned), p.id.end()));
  std::sort(every_ghost.begin(), every_ghost.end());
  long long miscounted = 0;
  for (std::size_t i = 0; i < n_owned; ++i) {
    const auto range = std::equal_range(every_ghost.begin(), every_ghost.end(), p.id[i]);
    const auto copies = static_cast<double>(range.second - range.first);
    miscounted += count[i] != copies || !same(vector_count[i], Vec3(1.0, -2.0, 0.5) * copies);
  }
  EXPECT_EQ(sum_over_ranks(miscounted), 0);
}

// PPE rows: consecutive over the ranks, each unknown once, ghosts carrying their owner's.
void check_rows(const Decomposition &d, const Particles &p) {
  const std::size_t n_owned = d.n_owned();
  std::vector<std::uint8_t> unknown(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) unknown[i] = p.id[i] % 5 != 0;
  const auto rows = d.number_rows(unknown);
  struct Row {
    std::int64_t id, row;
    bool operator<(const Row &o) const { return id < o.id; }
  };
  std::vector<Row> mine;
  for (std::size_t i = 0; i < n_owned; ++i) mine.push_back({p.id[i], rows.row[i]});
  auto every_row = all_gather(mine);
  std::sort(every_row.begin(), every_row.end());
  std::vector<std::int64_t> numbers;
  long long bad = 0;
  for (const auto &r : every_row) {
    if (r.row >= 0) numbers.push_back(r.row);
    bad += (r.row >= 0) != (r.id % 5 != 0);
  }
  std::sort(numbers.begin(), numbers.end());
  for (std::size_t k = 0; k < numbers.size(); ++k) bad += numbers[k] != std::int64_t(k);
  bad += static_cast<long long>(numbers.size()) != rows.global;
  for (std::size_t i = 0; i < n_owned; ++i)
    bad += rows.row[i] >= 0 && (rows.row[i] < rows.first || rows.row[i] >= rows.first + rows.local);
  for (std::size_t i = n_owned; i < p.size(); ++i) {
    const auto owner = std::lower_bound(every_row.begin(), every_row.end(), Row{p.id[i], 0});
    bad += rows.row[i] != owner->row;
  }
  EXPECT_EQ(sum_over_ranks(bad), 0);
}

// All checks on one decomposition, particles and cutoff. Returns how many ghosts on this rank
// are a second or third image of a particle already among its ghosts.
long long check_halo(Decomposition &d, Particles &p, double cutoff) {
  const std::size_t n_owned = p.size();
  const auto all = gather_owned(p, n_owned);

  // Owned sets partition the ids.
  EXPECT_EQ(static_cast<long long>(all.size()), sum_over_ranks(static_cast<long long>(n_owned)));
  long long duplicates = 0;
  for (std::size_t k = 1; k < all.size(); ++k) duplicates += all[k].id == all[k - 1].id;
  EXPECT_EQ(duplicates, 0);

  d.build_ghosts(p, cutoff);
  EXPECT_EQ(d.n_owned(), n_owned);
  EXPECT_EQ(p.size(), d.n_owned() + d.n_ghosts());
  std::vector<std::int64_t> ghost_ids(p.id.begin() + static_cast<std::ptrdiff_t>(n_owned),
                                      p.id.end());
  std::sort(ghost_ids.begin(), ghost_ids.end());
  long long repeated = 0;
  for (std::size_t k = 1; k < ghost_ids.size(); ++k) repeated += ghost_ids[k] == ghost_ids[k - 1];
  check_ghost_set(d, p, all);
  check_forward(d, p);
  check_reverse(d, p);
  check_rows(d, p);

  // Migration drops the ghosts and hands over the few owned particles check_forward moved out.
  d.migrate(p);
  EXPECT_FALSE(d.has_ghosts());
  EXPECT_EQ(sum_over_ranks(static_cast<long long>(p.size())), static_cast<long long>(all.size()));
  return repeated;
}

void check_scene(unsigned seed, bool uneven) {
  Random u(seed);
  const Box box = random_box(u, seed % 8);
  Decomposition d = uneven ? uneven_grid(box, u) : Decomposition::regular_grid(MPI_COMM_WORLD, box);
  const double cutoff = smallest_width(d) * u(0.2, 1.0);
  Particles p = owned_particles(d, u, 500, 0.5 * cutoff);
  SCOPED_TRACE("seed " + std::to_string(seed) + (uneven ? " uneven" : " even") + " grid, cutoff " +
               std::to_string(cutoff));
  check_halo(d, p, cutoff);
}

TEST(Halo, GhostSetsEqualBruteForceOnEvenGrids) {
  for (unsigned seed = 0; seed < 16; ++seed) check_scene(seed, false);
}

TEST(Halo, GhostSetsEqualBruteForceOnUnevenGrids) {
  for (unsigned seed = 100; seed < 116; ++seed) check_scene(seed, true);
}

TEST(Halo, CutoffWiderThanASubBoxIsRefusedOnAllRanks) {
  Box box;
  box.lo = Vec3(0, 0, 0);
  box.hi = Vec3(2, 1, 1);
  box.periodic = {true, true, true}; // every rank has neighbours, even alone
  Decomposition d = Decomposition::regular_grid(MPI_COMM_WORLD, box);
  Particles p;
  const double too_wide = 1.01 * smallest_width(d);
  EXPECT_THROW(d.build_ghosts(p, too_wide), std::invalid_argument);
  EXPECT_NO_THROW(d.build_ghosts(p, 0.99 * smallest_width(d)));
}

TEST(Halo, GhostsOfParticlesNotMigratedAreRefusedOnAllRanks) {
  Box box;
  box.hi = Vec3(1, 1, 1);
  box.periodic = {true, false, false};
  Decomposition d = Decomposition::regular_grid(MPI_COMM_WORLD, box);
  Particles p;
  if (world_rank() == 0) p.add(1, isph::Kind::fluid, Vec3(1.5, 0.5, 0.5), 1.0); // x beyond hi
  try {
    d.build_ghosts(p, 0.1);
    FAIL() << "no exception";
  } catch (const std::invalid_argument &e) {
    EXPECT_NE(std::string(e.what()).find("migrate() before build_ghosts()"), std::string::npos)
        << e.what();
  }
}

TEST(Halo, GridNotMatchingTheRanksIsRefusedOnAllRanks) {
  Box box;
  box.hi = Vec3(1, 1, 1);
  const int n = world_size();
  try {
    Decomposition d(MPI_COMM_WORLD, box, box.lo, box.hi, {n + 1, 1, 1}, {0, 0, 0},
                    isph::FaceNeighbours{});
    FAIL() << "no exception";
  } catch (const std::invalid_argument &e) {
    EXPECT_NE(std::string(e.what()).find("does not match"), std::string::npos) << e.what();
  }
}

// A rank that is its own neighbour, or has the same rank on both sides (one or two ranks along
// a periodic axis), holds a particle as two images when the cutoff exceeds half a period of
// sub-boxes: the case is exercised here, and the brute force still agrees.
TEST(Halo, OneParticleAsTwoImagesWhereARankNeighboursItselfOrOneRankTwice) {
  Box box;
  box.hi = Vec3(4.0, 1.5, 1.0); // x longest: the most ranks along x
  box.periodic = {true, false, false};
  Decomposition d = Decomposition::regular_grid(MPI_COMM_WORLD, box);
  Random u(77);
  const double cutoff = 0.9 * (d.sub_hi().x - d.sub_lo().x);
  Particles p = owned_particles(d, u, 400, 0.0);
  const long long repeated = sum_over_ranks(check_halo(d, p, cutoff));
  if (d.grid()[0] <= 2) {
    EXPECT_GT(repeated, 0);
  } else {
    EXPECT_EQ(repeated, 0); // different ranks on the two sides: one image each
  }
}

} // namespace
