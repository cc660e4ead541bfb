// fix ID group isph/wall [fluid fix-ID]
//
// Resolved coupling: the group's atoms (a caisson's spheres, a box) are moving wall particles of
// the fluid of fix isph/fluid, impermeable, moving with the atoms. Each fluid step the water's
// pressure force on every atom (the SPH form of Eq. (52)) is computed and held constant over the
// next N DEM steps (post_force), so fix rigid (or fix multisphere in serial) sums it into the
// body's Eq. (48)-(53).
#pragma once

#include "fix.h"
#include "fluid_coupler.h"

#include "isph/vec3.h"

#include <string>
#include <unordered_map>
#include <vector>

namespace isphdem {

class FixIsphFluid;

class FixIsphWall : public LAMMPS_NS::Fix, public FluidCoupler {
public:
  FixIsphWall(LAMMPS_NS::LAMMPS *lmp, int narg, char **arg);
  ~FixIsphWall() override;

  int setmask() override;
  void init() override;
  void setup(int vflag) override;
  void post_force(int vflag) override;
  double compute_vector(int n) override;
  double memory_usage() override;

  void before_fluid_step(isph::FluidSolver &solver) override;
  void after_fluid_step(isph::FluidSolver &solver, double dt) override;

private:
  void refresh_atom_array();

  std::string fluid_id_;
  FixIsphFluid *fluid_ = nullptr;
  std::string fluid_found_id_; // ID of fluid_, a copy: fluid_ may be deleted before this fix
  bool added_ = false;
  std::size_t block_ = 0;
  std::vector<int> tags_;                       // the block's atoms, sorted by ID
  std::unordered_map<int, std::size_t> member_; // atom ID -> place in the block
  std::vector<isph::Vec3> last_velocity_, force_;
  double last_time_ = -1.0; // fluid time of last_velocity_
  isph::Vec3 total_;
  int nmax_ = 0;
};

} // namespace isphdem
