// The solid phase seen by the fluid in the unresolved coupling: points carrying a solid volume
// V_s, a grain diameter d and a velocity v_s. A fixed porous zone of the input script is a
// lattice of such points (each V_s = (1 - eps) r0^d, d = D50, at rest); in the coupled model
// they are the DEM spheres. Porosity Eq. (32) and resistance Eq. (6)-(12) read only this.
#pragma once

#include "isph/box.h"
#include "isph/vec3.h"

#include <cstdint>
#include <vector>

namespace isph {

struct SolidPhase {
  std::vector<Vec3> position;
  std::vector<double> volume;   // V_s
  std::vector<double> diameter; // D50 of a zone, d_s of a sphere
  std::vector<Vec3> velocity;   // v_s
  // Grains only: the mass that the water's force accelerates (0: held in place, as a fixed
  // zone's points or a frozen DEM group). Read by GrainOptions::porosity_rate.
  std::vector<double> mass;

  std::size_t size() const { return position.size(); }
  bool empty() const { return position.empty(); }
  void add(const Vec3 &r, double v, double d) {
    position.push_back(r);
    volume.push_back(v);
    diameter.push_back(d);
    velocity.emplace_back();
    mass.push_back(0.0);
  }
};

// Points binned in cells no smaller than a search radius, for queries from other particles.
class PointBins {
public:
  void build(const std::vector<Vec3> &points, const Box &box, double radius, const Vec3 &grid_lo,
             const Vec3 &grid_hi);
  // Calls visit(k, r) for every point k within the radius of x, r = x_k - x (minimum image).
  template <class Visit> void for_each_near(const Vec3 &x, Visit &&visit) const;

private:
  int cell_index(int a, double coordinate) const;
  Box box_;
  double radius2_ = 0.0;
  Vec3 lo_, size_;
  int cells_[3] = {1, 1, 1};
  std::vector<std::uint32_t> start_, sorted_;
  std::vector<Vec3> sorted_points_; // the points in cell order (a query reads them in sequence)
};

template <class Visit> void PointBins::for_each_near(const Vec3 &x, Visit &&visit) const {
  if (sorted_points_.empty()) return;
  // Up to three distinct cells per axis (fewer on a short periodic axis or at a bounded edge).
  int cells[3][3], count[3];
  for (int a = 0; a < 3; ++a) {
    const int c = cell_index(a, x[a]);
    count[a] = 0;
    for (int d = -1; d <= 1; ++d) {
      int k = c + d;
      if (box_.periodic[a]) k = (k % cells_[a] + cells_[a]) % cells_[a];
      else if (k < 0 || k >= cells_[a]) continue;
      bool seen = false;
      for (int m = 0; m < count[a]; ++m) seen = seen || cells[a][m] == k;
      if (!seen) cells[a][count[a]++] = k;
    }
  }
  for (int iz = 0; iz < count[2]; ++iz)
    for (int iy = 0; iy < count[1]; ++iy)
      for (int ix = 0; ix < count[0]; ++ix) {
        const std::size_t cell =
            (static_cast<std::size_t>(cells[2][iz]) * cells_[1] + cells[1][iy]) * cells_[0] + cells[0][ix];
        for (std::uint32_t s = start_[cell]; s < start_[cell + 1]; ++s) {
          const Vec3 r = box_.minimum_image(sorted_points_[s] - x);
          if (norm2(r) < radius2_) visit(sorted_[s], r);
        }
      }
}

} // namespace isph
