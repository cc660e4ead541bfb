// Helpers of the MPI tests: gathering particles from all ranks, random boxes and particles
// drawn identically on every rank (same seed), and agreeing on a verdict.
#pragma once

#include "isph/box.h"
#include "isph/decomposition.h"
#include "isph/particles.h"

#include <mpi.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <random>
#include <vector>

namespace isph_test {

using isph::Box;
using isph::Decomposition;
using isph::Particles;
using isph::Vec3;

inline int world_size() {
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

inline int world_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

// Uniform in [lo, hi) from the raw mt19937 stream (fixed by the standard): the same on every
// rank and every platform.
struct Random {
  std::mt19937 gen;
  explicit Random(unsigned seed) : gen(seed) {}
  double operator()(double lo, double hi) { return lo + (hi - lo) * (gen() / 4294967296.0); }
  unsigned below(unsigned n) { return gen() % n; }
};

// Every rank's values, concatenated in rank order, on every rank.
template <class T> std::vector<T> all_gather(const std::vector<T> &mine) {
  const int n = world_size();
  int bytes = static_cast<int>(mine.size() * sizeof(T));
  std::vector<int> counts(n), offsets(n + 1, 0);
  MPI_Allgather(&bytes, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  for (int r = 0; r < n; ++r) offsets[r + 1] = offsets[r] + counts[r];
  std::vector<T> all(offsets[n] / sizeof(T));
  MPI_Allgatherv(mine.data(), bytes, MPI_BYTE, all.data(), counts.data(), offsets.data(), MPI_BYTE,
                 MPI_COMM_WORLD);
  return all;
}

inline long long sum_over_ranks(long long v) {
  long long total = 0;
  MPI_Allreduce(&v, &total, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  return total;
}

// A random box: lengths in [1, 3), corner in [-1, 1), periodic axes from the bits of `periodic`.
inline Box random_box(Random &u, unsigned periodic) {
  Box box;
  for (int a = 0; a < 3; ++a) {
    box.lo[a] = u(-1.0, 1.0);
    box.hi[a] = box.lo[a] + u(1.0, 3.0);
    box.periodic[a] = (periodic >> a) & 1u;
  }
  return box;
}

// A brick grid with uneven cuts (as LIGGGHTS's load balancing makes), built from outside
// through the constructor that takes sub-box and neighbours: MPI_Dims_create's factors, each
// sub-box at least a third of the even width.
inline isph::Decomposition uneven_grid(const Box &box, Random &u) {
  const int size = world_size(), rank = world_rank();
  int dims[3] = {0, 0, 0};
  MPI_Dims_create(size, 3, dims);
  std::array<int, 3> grid{dims[0], dims[1], dims[2]}, location{};
  location[0] = rank % grid[0];
  location[1] = (rank / grid[0]) % grid[1];
  location[2] = rank / (grid[0] * grid[1]);
  Vec3 lo, hi;
  isph::FaceNeighbours neighbours{};
  for (int a = 0; a < 3; ++a) {
    std::vector<double> weight(grid[a]);
    double total = 0.0;
    for (auto &w : weight) total += (w = u(1.0, 3.0));
    std::vector<double> cut(grid[a] + 1, box.lo[a]);
    for (int k = 0; k < grid[a]; ++k) cut[k + 1] = cut[k] + box.length(a) * weight[k] / total;
    cut[grid[a]] = box.hi[a];
    lo[a] = cut[location[a]];
    hi[a] = cut[location[a] + 1];
    for (int side = 0; side < 2; ++side) {
      auto l = location;
      l[a] = (l[a] + (side == 0 ? grid[a] - 1 : 1)) % grid[a];
      neighbours[a][side] = l[0] + grid[0] * (l[1] + grid[1] * l[2]);
    }
  }
  return isph::Decomposition(MPI_COMM_WORLD, box, lo, hi, grid, location, neighbours);
}

// The smallest sub-box width over all ranks and axes that have neighbours (the largest cutoff
// allowed), the same on every rank.
inline double smallest_width(const isph::Decomposition &d) {
  double w = 1e300;
  for (int a = 0; a < 3; ++a)
    if (d.neighbours()[a][0] != MPI_PROC_NULL || d.neighbours()[a][1] != MPI_PROC_NULL)
      w = std::min(w, d.region_hi()[a] - d.region_lo()[a]);
  double all = w;
  MPI_Allreduce(&w, &all, 1, MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
  return all;
}

// Fields derived from the id, to check that every field travels with its particle.
inline void set_fields_from_id(isph::Particles &p, std::size_t i) {
  const auto id = static_cast<double>(p.id[i]);
  p.kind[i] = static_cast<isph::Kind>(p.id[i] % 3);
  p.velocity[i] = Vec3(id, -id, 0.5 * id);
  p.acceleration[i] = Vec3(0.25 * id, 1.0, -id);
  p.mass[i] = 1.0 + id;
  p.pressure[i] = 2.0 * id;
  p.porosity[i] = 1.0 / (1.0 + id);
  p.grain_diameter[i] = 1e-3 * id;
  p.apparent_density[i] = 1000.0 + id;
  p.free_surface[i] = static_cast<std::uint8_t>(p.id[i] % 2);
}

// Number of particles among [first, last) whose fields differ from set_fields_from_id's.
inline std::size_t fields_not_from_id(const isph::Particles &p, std::size_t first,
                                      std::size_t last) {
  isph::Particles expected = p;
  std::size_t wrong = 0;
  for (std::size_t i = first; i < last; ++i) {
    set_fields_from_id(expected, i);
    const auto same = [](const Vec3 &a, const Vec3 &b) {
      return a.x == b.x && a.y == b.y && a.z == b.z;
    };
    wrong += !(p.kind[i] == expected.kind[i] && same(p.velocity[i], expected.velocity[i]) &&
               same(p.acceleration[i], expected.acceleration[i]) &&
               p.mass[i] == expected.mass[i] && p.pressure[i] == expected.pressure[i] &&
               p.porosity[i] == expected.porosity[i] &&
               p.grain_diameter[i] == expected.grain_diameter[i] &&
               p.apparent_density[i] == expected.apparent_density[i] &&
               p.free_surface[i] == expected.free_surface[i]);
  }
  return wrong;
}

} // namespace isph_test
