// Neighbour search with a cell list of cells no smaller than the kernel support r_e.
//
// Lists are full (each pair appears in the lists of both particles) and stored compressed:
// the neighbours of i are neighbour[offset[i] .. offset[i+1]). Periodic images are found through
// wrapped cells and the minimum-image displacement, so a periodic axis must be at least 2 r_e
// long. Particles outside the grid on a bounded axis are clamped into the edge cells, which keeps
// the search exact (clamping never separates two particles closer than one cell).
#pragma once

#include "isph/box.h"
#include "isph/vec3.h"

#include <array>
#include <cstdint>
#include <vector>

namespace isph {

class NeighbourList {
public:
  // grid_lo/grid_hi bound the cell grid on bounded axes (the box plus its wall layers); on
  // periodic axes the grid is the box itself. Throws std::invalid_argument on a periodic axis
  // shorter than 2 * cutoff.
  //
  // With `active` given (one flag per particle), lists are built only for active particles and
  // for particles in a cell next to a cell holding an active one (e.g. the wall particles near
  // the fluid); every other list is left empty. Active particles' lists are complete.
  void build(const std::vector<Vec3> &position, const Box &box, double cutoff,
             const Vec3 &grid_lo, const Vec3 &grid_hi,
             const std::vector<std::uint8_t> *active = nullptr);

  // Bins particles into cells only (no lists) and returns the order that sorts them by cell
  // (row-major cells), for memory locality: apply it with Particles::reorder, then build().
  const std::vector<std::uint32_t> &sort_order(const std::vector<Vec3> &position, const Box &box,
                                               double cutoff, const Vec3 &grid_lo,
                                               const Vec3 &grid_hi);

  std::size_t size() const { return offset_.empty() ? 0 : offset_.size() - 1; }
  std::uint32_t begin(std::size_t i) const { return offset_[i]; }
  std::uint32_t end(std::size_t i) const { return offset_[i + 1]; }
  std::uint32_t operator[](std::uint32_t k) const { return neighbour_[k]; }
  std::size_t pair_count() const { return neighbour_.size(); }

  const std::vector<std::uint32_t> &offsets() const { return offset_; }
  const std::vector<std::uint32_t> &neighbours() const { return neighbour_; }

private:
  void bin(const std::vector<Vec3> &position, const Box &box, double cutoff, const Vec3 &grid_lo,
           const Vec3 &grid_hi);

  std::array<int, 3> cells_{1, 1, 1};
  std::vector<std::uint32_t> cell_of_, cell_start_, sorted_;
  std::vector<std::uint32_t> offset_, neighbour_;
  std::vector<std::uint8_t> cell_active_, needs_list_;
  std::vector<Vec3> sorted_position_; // positions in cell order (bounded grids)
  std::vector<std::vector<std::uint32_t>> buffers_; // one per thread, kept between builds
  std::vector<std::size_t> used_;                   // entries of each buffer in this build
};

} // namespace isph
