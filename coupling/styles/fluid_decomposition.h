// The fluid's decomposition over LIGGGHTS's sub-domains (DESIGN.md "Parallel"): the same
// sub-boxes, processor grid and face neighbours, so that every coupling sum is rank-local plus
// ghosts. The one place that turns LIGGGHTS's Domain and Comm into an isph::Decomposition.
#pragma once

#include "isph/box.h"
#include "isph/decomposition.h"

namespace LAMMPS_NS {
class LAMMPS;
}

namespace isphdem {

// Collective. `fluid_box` must be LIGGGHTS's box (the fluid takes it, fix isph/fluid) with the
// same periodic axes. Throws std::invalid_argument, on all ranks (the conditions are global),
// for a triclinic box, a fluid box that is not LIGGGHTS's, or a processor grid that does not
// match the ranks.
isph::Decomposition fluid_decomposition(LAMMPS_NS::LAMMPS *lmp, const isph::Box &fluid_box);

} // namespace isphdem
