#include "isph/settings.h"

#include <cmath>

namespace isph {

int FluidSettings::layers() const {
  if (wall_layers > 0) return wall_layers;
  return static_cast<int>(std::ceil(support() / spacing - 1e-9));
}

double FluidSettings::particle_volume() const {
  return dimension == 3 ? spacing * spacing * spacing : spacing * spacing;
}

} // namespace isph
