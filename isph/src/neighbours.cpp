#include "isph/neighbours.h"

#include <algorithm>

#ifdef _OPENMP
#include <omp.h>
#endif
#include <cmath>
#include <stdexcept>
#include <string>

namespace isph {

namespace {

// Up to three distinct neighbouring cell indices along one axis (fewer when the axis has fewer
// than three cells, so that a periodic axis with 1 or 2 cells visits no cell twice).
int axis_neighbours(int c, int n, bool periodic, int out[3]) {
  int count = 0;
  for (int d = -1; d <= 1; ++d) {
    int k = c + d;
    if (periodic) k = (k % n + n) % n;
    else if (k < 0 || k >= n) continue;
    bool seen = false;
    for (int m = 0; m < count; ++m) seen = seen || out[m] == k;
    if (!seen) out[count++] = k;
  }
  return count;
}

} // namespace

const std::vector<std::uint32_t> &NeighbourList::sort_order(const std::vector<Vec3> &position,
                                                             const Box &box, double cutoff,
                                                             const Vec3 &grid_lo,
                                                             const Vec3 &grid_hi) {
  bin(position, box, cutoff, grid_lo, grid_hi);
  return sorted_;
}

void NeighbourList::bin(const std::vector<Vec3> &position, const Box &box, double cutoff,
                        const Vec3 &grid_lo, const Vec3 &grid_hi) {
  const std::size_t n = position.size();
  Vec3 lo, size;
  for (int a = 0; a < 3; ++a) {
    lo[a] = box.periodic[a] ? box.lo[a] : grid_lo[a];
    const double L = box.periodic[a] ? box.length(a) : grid_hi[a] - grid_lo[a];
    if (box.periodic[a] && L < 2.0 * cutoff)
      throw std::invalid_argument("isph neighbours: periodic axis " + std::to_string(a) +
                                  " is shorter than twice the kernel support r_e");
    cells_[a] = std::max(1, static_cast<int>(std::floor(L / cutoff)));
    size[a] = L / cells_[a];
  }
  const std::size_t ncell = static_cast<std::size_t>(cells_[0]) * cells_[1] * cells_[2];

  // Counting sort of particles by cell.
  cell_of_.resize(n);
  cell_start_.assign(ncell + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    int c[3];
    for (int a = 0; a < 3; ++a) {
      int k = static_cast<int>(std::floor((position[i][a] - lo[a]) / size[a]));
      if (box.periodic[a]) k = (k % cells_[a] + cells_[a]) % cells_[a];
      c[a] = std::clamp(k, 0, cells_[a] - 1);
    }
    const std::uint32_t cell =
        static_cast<std::uint32_t>((static_cast<std::size_t>(c[2]) * cells_[1] + c[1]) * cells_[0] + c[0]);
    cell_of_[i] = cell;
    ++cell_start_[cell + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) cell_start_[c + 1] += cell_start_[c];
  sorted_.resize(n);
  {
    std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t i = 0; i < n; ++i) sorted_[fill[cell_of_[i]]++] = static_cast<std::uint32_t>(i);
  }
}

void NeighbourList::build(const std::vector<Vec3> &position, const Box &box, double cutoff,
                          const Vec3 &grid_lo, const Vec3 &grid_hi,
                          const std::vector<std::uint8_t> *active) {
  bin(position, box, cutoff, grid_lo, grid_hi);
  const std::size_t n = position.size();
  const std::size_t ncell = cell_start_.size() - 1;

  // Visits every cell next to (or equal to) the cell of particle i.
  auto for_each_neighbour_cell = [&](std::size_t i, auto &&visit) {
    const std::uint32_t cell = cell_of_[i];
    const int cx = static_cast<int>(cell % cells_[0]);
    const int cy = static_cast<int>((cell / cells_[0]) % cells_[1]);
    const int cz = static_cast<int>(cell / (static_cast<std::size_t>(cells_[0]) * cells_[1]));
    int nx[3], ny[3], nz[3];
    const int kx = axis_neighbours(cx, cells_[0], box.periodic[0], nx);
    const int ky = axis_neighbours(cy, cells_[1], box.periodic[1], ny);
    const int kz = axis_neighbours(cz, cells_[2], box.periodic[2], nz);
    for (int a = 0; a < kz; ++a)
      for (int b = 0; b < ky; ++b)
        for (int c = 0; c < kx; ++c)
          visit((static_cast<std::size_t>(nz[a]) * cells_[1] + ny[b]) * cells_[0] + nx[c]);
  };
  const double cutoff2 = cutoff * cutoff;
  const bool any_periodic = box.periodic[0] || box.periodic[1] || box.periodic[2];
  // Visits every j != i within the cutoff of i.
  auto for_each_neighbour = [&](std::size_t i, auto &&visit) {
    const Vec3 xi = position[i];
    for_each_neighbour_cell(i, [&](std::size_t nb) {
      for (std::uint32_t s = cell_start_[nb]; s < cell_start_[nb + 1]; ++s) {
        const std::uint32_t j = sorted_[s];
        if (j == i) continue;
        Vec3 d = position[j] - xi;
        if (any_periodic) d = box.minimum_image(d);
        if (norm2(d) < cutoff2) visit(j);
      }
    });
  };

  // Which particles get a list: all, or the active ones and those in a cell next to an active one.
  needs_list_.assign(n, 1);
  if (active) {
    cell_active_.assign(ncell, 0);
    for (std::size_t i = 0; i < n; ++i)
      if ((*active)[i]) cell_active_[cell_of_[i]] = 1;
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      if ((*active)[i] || cell_active_[cell_of_[i]]) continue;
      bool near = false;
      for_each_neighbour_cell(i, [&](std::size_t cell) { near = near || cell_active_[cell]; });
      needs_list_[i] = near;
    }
  }

  // Bounded axes only (the decomposed runs' grids, and most scenes): the cells next to i along
  // x are consecutive in the cell order, so each of the (up to) 9 rows of cells is one range of
  // positions copied in that order, and a candidate is appended without a branch (the slot is
  // written, the count advances if it is a neighbour). The order of the neighbours is the
  // cell-by-cell order of the general search below.
  if (!any_periodic) {
    sorted_position_.resize(n);
    for (std::size_t s = 0; s < n; ++s) sorted_position_[s] = position[sorted_[s]];
  }
  auto search_rows = [&](std::size_t i, std::vector<std::uint32_t> &buffer, std::size_t used) {
    const Vec3 xi = position[i];
    const std::uint32_t cell = cell_of_[i];
    const int cx = static_cast<int>(cell % cells_[0]);
    const int cy = static_cast<int>((cell / cells_[0]) % cells_[1]);
    const int cz = static_cast<int>(cell / (static_cast<std::size_t>(cells_[0]) * cells_[1]));
    const int x0 = std::max(cx - 1, 0), x1 = std::min(cx + 1, cells_[0] - 1);
    for (int z = std::max(cz - 1, 0); z <= std::min(cz + 1, cells_[2] - 1); ++z)
      for (int y = std::max(cy - 1, 0); y <= std::min(cy + 1, cells_[1] - 1); ++y) {
        const std::size_t row = (static_cast<std::size_t>(z) * cells_[1] + y) * cells_[0];
        const std::uint32_t s0 = cell_start_[row + x0], s1 = cell_start_[row + x1 + 1];
        if (used + (s1 - s0) > buffer.size()) buffer.resize(2 * (used + (s1 - s0)));
        std::uint32_t *out = buffer.data() + used;
        std::size_t count = 0;
        for (std::uint32_t s = s0; s < s1; ++s) {
          const Vec3 d = sorted_position_[s] - xi;
          const std::uint32_t j = sorted_[s];
          out[count] = j;
          count += (norm2(d) < cutoff2) & (j != i);
        }
        used += count;
      }
    return used;
  };

  // One search pass: each thread takes a contiguous block of particles and appends their
  // neighbours to its own buffer; the blocks are then copied into place behind the offsets.
  offset_.assign(n + 1, 0);
  int threads = 1;
#ifdef _OPENMP
  threads = omp_get_max_threads();
#endif
  buffers_.resize(threads);
  used_.assign(threads, 0);
#pragma omp parallel num_threads(threads)
  {
    int t = 0;
#ifdef _OPENMP
    t = omp_get_thread_num();
#endif
    const std::size_t first = n * t / threads, last = n * (t + 1) / threads;
    auto &buffer = buffers_[t];
    std::size_t used = 0;
    for (std::size_t i = first; i < last; ++i) {
      if (needs_list_[i]) {
        if (!any_periodic) used = search_rows(i, buffer, used);
        else
          for_each_neighbour(i, [&buffer, &used](std::uint32_t j) {
            if (used == buffer.size()) buffer.resize(2 * used + 64);
            buffer[used++] = j;
          });
      }
      offset_[i + 1] = static_cast<std::uint32_t>(used);
    }
    used_[t] = used;
#pragma omp barrier
#pragma omp single
    {
      // Block-local counts to global offsets.
      std::uint32_t base = 0;
      for (int b = 0; b < threads; ++b) {
        const std::size_t lo = n * b / threads, hi = n * (b + 1) / threads;
        for (std::size_t i = lo; i < hi; ++i) offset_[i + 1] += base;
        base += static_cast<std::uint32_t>(used_[b]);
      }
      neighbour_.resize(base);
    }
    std::copy(buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(used),
              neighbour_.begin() + offset_[first]);
  }
}

} // namespace isph
