// fix ID group terzaghi/density keyword value ...
//
// Piping of soil spheres by Terzaghi's critical hydraulic gradient, Tsuji, Asai & Kasama (2023),
// Eq. (58)-(64), on the spheres of a fix isph/porous. After every fluid step, for each sphere of
// the group: the hydraulic gradient i_s (Eq. 58, from the fluid), the outward normal of the
// stable bed (Eq. 62-63; up = -g/|g| inside the bed, Eq. 60), the critical gradient i_c of
// Eq. (59) at the sphere's own porosity eps_s (Eq. 45), the piping test of Eq. (61), and the
// density law of Eq. (64) for a sphere that has piped (never recovered). The LIGGGHTS atom's
// density and mass change together (rmass = density 4/3 pi r^3); its radius, and so the porosity
// it makes, do not. The physics is isph/terzaghi.h; this file gathers the spheres, finds their
// neighbours and writes the result back to the atoms. Keywords in keyword_table() and the
// README's reference section.
#pragma once

#include "atom_exchange.h"
#include "fix.h"
#include "fluid_coupler.h"

#include "isph/terzaghi.h"
#include "isph/vec3.h"

#include <string>
#include <unordered_map>
#include <vector>

namespace isphdem {

class FixIsphFluid;
class FixIsphPorous;

class FixTerzaghiDensity : public LAMMPS_NS::Fix, public FluidCoupler {
public:
  FixTerzaghiDensity(LAMMPS_NS::LAMMPS *lmp, int narg, char **arg);
  ~FixTerzaghiDensity() override;

  int setmask() override;
  void init() override;
  void setup(int vflag) override;
  void end_of_step() override;
  double compute_vector(int n) override;
  double memory_usage() override;
  // Restart (global: the state is replicated on every rank, keyed by atom ID): rho_s0, the
  // piping state and the last verdict of every sphere, and the running totals.
  void write_restart(FILE *fp) override;
  void restart(char *buf) override;

  void before_fluid_step(isph::FluidSolver &solver) override;
  void after_fluid_step(isph::FluidSolver &solver, double dt) override;
  std::string effect() const override;

  struct KeywordDoc {
    const char *name, *form, *default_value, *meaning;
  };
  static const std::vector<KeywordDoc> &keyword_table();

private:
  // Everything the fix knows about one sphere (replicated on every rank, keyed by atom ID, like
  // the fluid: migration between ranks needs no per-atom exchange).
  struct Sphere {
    double rho0 = 0.0;      // rho_s0: the atom's density when the fix first saw it
    isph::PipingState state; // Eq. (61) verdict, has piped, density (Eq. 64)
    isph::Vec3 gradient;    // i_s, Eq. (58)
    isph::Vec3 normal;      // n_s used in Eq. (61): Eq. (62), or up where it is undefined
    double outflow = 0.0;   // -i_s . n_s, the left side of Eq. (61)
    double critical = 0.0;  // i_c, Eq. (59)
    double packing = 1.0;   // eps_s read by Eq. (64): the porosity without the floor
  };

  void resolve_porous();
  void check_rigid_bodies();
  void report_settings();
  void write_atoms();
  void refresh_atom_array();
  std::vector<isph::SurfaceNormal> shared_surface_normals(const GroupAtoms &all,
                                                          const std::vector<isph::Vec3> &position,
                                                          const std::vector<double> &volume,
                                                          const std::vector<bool> &was_piping,
                                                          const isph::CubicSplineKernel &w) const;

  // settings
  std::string porous_id_;
  double gs_ = 0.0; // 0: rho_s0 / rho_f per sphere
  double rho_min_ = 0.0; // 0: 1.1 rho_f
  double eps_ave_ = 0.493, eps_susp_ = 0.80;
  isph::PipingSign sign_ = isph::PipingSign::outward;
  double min_resultant_ = 0.15;

  // links, resolved at init
  FixIsphPorous *porous_ = nullptr;
  FixIsphFluid *fluid_ = nullptr;
  std::string fluid_id_; // to leave the fluid's coupler list without touching a deleted fix
  double rho_f_ = 1.0;
  bool reported_ = false;

  std::unordered_map<int, Sphere> spheres_;
  long piping_ = 0, ever_piped_ = 0;
  double mass_lost_ = 0.0;
  double margin_ = 0.0; // max (-i_s.n_s)/i_c of the last step
  bool first_seen_ = false;
  double first_time_ = -1.0;
  isph::Vec3 first_position_;

  int columns_ = 12;
  int nmax_ = 0;
};

} // namespace isphdem
