// fix ID group isph/porous keyword value ...
//
// Unresolved coupling of a DEM group (the rubble) with the fluid of fix isph/fluid: the group's
// spheres make the porosity, Eq. (32)-(34), feel the drag, Eq. (43)-(44) (pairwise by default),
// and the buoyancy -grad p V_s, Eq. (38); the water feels the resistance of Eq. (9)-(12). The
// forces of a fluid step are held constant over the N DEM steps that follow (post_force).
// Keywords in keyword_table() and the README's reference section.
#pragma once

#include "fix.h"
#include "fluid_coupler.h"

#include "isph/fluid_solver.h"

#include <string>
#include <unordered_map>
#include <vector>

namespace isphdem {

class FixIsphFluid;

class FixIsphPorous : public LAMMPS_NS::Fix, public FluidCoupler {
public:
  FixIsphPorous(LAMMPS_NS::LAMMPS *lmp, int narg, char **arg);
  ~FixIsphPorous() override;

  int setmask() override;
  void init() override;
  void setup(int vflag) override;
  void post_force(int vflag) override;
  double compute_vector(int n) override;
  double memory_usage() override;
  // Restart (per atom, LIGGGHTS's restart_peratom): the per-atom columns applied at the
  // checkpoint's step and those of the last fluid step, so the DEM steps before the first fluid
  // step of a restarted run feel (and its outputs show) what they would have without the stop;
  // (global) the group's totals of the last fluid step.
  void write_restart(FILE *fp) override;
  void restart(char *buf) override;
  int pack_restart(int i, double *buf) override;
  void unpack_restart(int nlocal, int nth) override;
  int maxsize_restart() override { return restart_values_; }
  int size_restart(int) override { return restart_values_; }

  void before_fluid_step(isph::FluidSolver &solver) override;
  void after_fluid_step(isph::FluidSolver &solver, double dt) override;
  std::string effect() const override;

  // Per grain (sorted by atom ID) of the last fluid step, and where each atom ID sits there.
  const isph::GrainCoupling &coupling() const { return coupling_; }
  // Index of atom ID `tag` in coupling(), or -1 when the fluid has not seen it yet.
  long grain_of(int tag) const;
  // The 'fluid' keyword's fix ID (empty: the only isph/fluid), for fixes that act on this one.
  const std::string &fluid_id() const { return fluid_id_; }

  struct KeywordDoc {
    const char *name, *form, *default_value, *meaning;
  };
  static const std::vector<KeywordDoc> &keyword_table();

private:
  void refresh_atom_array();
  isph::Vec3 held_force(int i) const;

  // One atom's coupling read from a restart file, until the first fluid step replaces it.
  struct Restored {
    std::vector<double> applied; // the columns f_ID[1..14] at the checkpoint's step (the setup's)
    std::vector<double> columns; // those of the last fluid step (the steps after)
  };
  std::unordered_map<int, Restored> restored_;
  bool in_setup_ = false;
  static constexpr int restart_values_ = 1 + 1 + 14 + 14; // count, flag, applied, columns

  std::string fluid_id_;
  FixIsphFluid *fluid_ = nullptr;
  std::string fluid_found_id_; // ID of fluid_, a copy: fluid_ may be deleted before this fix
  isph::GrainOptions options_;
  isph::GrainCoupling coupling_;
  std::unordered_map<int, std::size_t> grain_of_tag_;
  int columns_ = 14;
  std::size_t responding_ = static_cast<std::size_t>(-1); // grains with a mass (porosity_rate), last printed
  int nmax_ = 0;
};

} // namespace isphdem
