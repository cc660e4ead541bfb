// The fluid's domain: an axis-aligned box, each axis periodic or bounded.
#pragma once

#include "isph/vec3.h"

#include <array>
#include <cmath>

namespace isph {

struct Box {
  Vec3 lo, hi;
  std::array<bool, 3> periodic{false, false, false};

  double length(int d) const { return hi[d] - lo[d]; }

  // Minimum-image displacement along periodic axes (requires |d| < L for the raw difference).
  Vec3 minimum_image(Vec3 d) const {
    for (int a = 0; a < 3; ++a) {
      if (!periodic[a]) continue;
      const double L = length(a);
      if (d[a] > 0.5 * L) d[a] -= L;
      else if (d[a] < -0.5 * L) d[a] += L;
    }
    return d;
  }

  // Wraps a position back into the box along periodic axes.
  Vec3 wrap(Vec3 r) const {
    for (int a = 0; a < 3; ++a) {
      if (!periodic[a]) continue;
      const double L = length(a);
      if (r[a] < lo[a]) r[a] += L * std::ceil((lo[a] - r[a]) / L);
      if (r[a] >= hi[a]) r[a] -= L * std::floor((r[a] - lo[a]) / L);
    }
    return r;
  }
};

} // namespace isph
