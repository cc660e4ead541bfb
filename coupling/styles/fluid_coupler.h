// The interface between fix isph/fluid and the fixes that couple it to LIGGGHTS atoms
// (isph/porous, isph/wall). The fluid fix calls every registered coupler around each fluid step:
// before it, the coupler hands the solver its atoms (grains, moving walls); after it, the coupler
// takes the forces, which it holds constant over the next N DEM steps (post_force).
#pragma once

#include <string>

namespace isph {
class FluidSolver;
}
namespace LAMMPS_NS {
class LAMMPS;
}

namespace isphdem {

class FixIsphFluid;

// The fix isph/fluid a coupling fix talks to: the one with ID `id`, or (id empty) the only one
// in the script. Stops with error->all naming `style` when there is none or more than one.
FixIsphFluid *find_fluid(LAMMPS_NS::LAMMPS *lmp, const std::string &id, const char *style);

class FluidCoupler {
public:
  virtual ~FluidCoupler() = default;
  // Called at the setup of the first run, before the fluid is prepared (moving walls must be
  // added then), and before every fluid step.
  virtual void before_fluid_step(isph::FluidSolver &solver) = 0;
  // Called after every fluid step with the step's length.
  virtual void after_fluid_step(isph::FluidSolver &solver, double dt) = 0;
  // One line for the fluid's resolved settings: the effect this coupler adds and its equations.
  virtual std::string effect() const = 0;
};

// find_fluid, then registers `coupler` with that fluid and keeps a copy of its ID in *joined_id
// (a coupling fix may outlive the fluid fix: unfix, destruction order).
FixIsphFluid *join_fluid(LAMMPS_NS::LAMMPS *lmp, const std::string &id, const char *style,
                         FluidCoupler *coupler, std::string *joined_id);
// Unregisters `coupler` if the fix with ID joined_id is still `fluid` (for destructors).
void leave_fluid(LAMMPS_NS::LAMMPS *lmp, FixIsphFluid *fluid, const std::string &joined_id,
                 FluidCoupler *coupler);

} // namespace isphdem
