#include "isph/solid_phase.h"

#include <algorithm>
#include <cmath>

namespace isph {

int PointBins::cell_index(int a, double coordinate) const {
  int k = static_cast<int>(std::floor((coordinate - lo_[a]) / size_[a]));
  if (box_.periodic[a]) return (k % cells_[a] + cells_[a]) % cells_[a];
  return std::clamp(k, 0, cells_[a] - 1);
}

void PointBins::build(const std::vector<Vec3> &points, const Box &box, double radius,
                      const Vec3 &grid_lo, const Vec3 &grid_hi) {
  box_ = box;
  radius2_ = radius * radius;
  for (int a = 0; a < 3; ++a) {
    lo_[a] = box.periodic[a] ? box.lo[a] : grid_lo[a];
    const double L = box.periodic[a] ? box.length(a) : grid_hi[a] - grid_lo[a];
    cells_[a] = std::max(1, static_cast<int>(std::floor(L / radius)));
    size_[a] = L > 0.0 ? L / cells_[a] : 1.0;
  }
  const std::size_t ncell = static_cast<std::size_t>(cells_[0]) * cells_[1] * cells_[2];
  std::vector<std::uint32_t> cell_of(points.size());
  start_.assign(ncell + 1, 0);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::size_t cell =
        (static_cast<std::size_t>(cell_index(2, points[i].z)) * cells_[1] + cell_index(1, points[i].y)) *
            cells_[0] +
        cell_index(0, points[i].x);
    cell_of[i] = static_cast<std::uint32_t>(cell);
    ++start_[cell + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) start_[c + 1] += start_[c];
  sorted_.resize(points.size());
  std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
  for (std::size_t i = 0; i < points.size(); ++i) sorted_[fill[cell_of[i]]++] = static_cast<std::uint32_t>(i);
  sorted_points_.resize(points.size());
  for (std::size_t s = 0; s < points.size(); ++s) sorted_points_[s] = points[sorted_[s]];
}

} // namespace isph
