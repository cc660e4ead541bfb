// fix ID group isph/wall [fluid fix-ID] [added_mass c] [body group-ID]
//
// Resolved coupling: the group's atoms (a caisson's spheres, a box) are moving wall particles of
// the fluid of fix isph/fluid, impermeable, moving with the atoms. Each fluid step the water's
// pressure force on every atom (the SPH form of Eq. (52)) is computed and held constant over the
// next N DEM steps, so fix rigid (or fix multisphere in serial) sums it into the body's
// Eq. (48)-(53).
//
// Added-mass stabilisation (artificial added mass, Idelsohn, Del Pin, Rossi & Onate 2009,
// "Fluid-structure interaction problems with strong added-mass effect", IJNME 80; the
// instability of the explicit scheme: Causin, Gerbeau & Nobile 2005, CMAME 194). The fluid step
// takes the wall velocity of its start as the one at its end, so its force F^n carries no
// reaction to the body's acceleration a over the next N DEM steps; the water's reaction, -M_a a,
// comes back one step late as a velocity mismatch, and the staggered update amplifies an error by
// -M_a / m: it blows up when the added mass M_a exceeds the body's mass m (a light floating
// block; a heavy one squeezing the water off the floor, where M_a grows as the gap closes).
// Each atom k (mass m_k) carries an artificial fluid mass mu_k = s m_k instead:
//   (m_k + mu_k) a_k = f_k + F_k^n,
// which fix rigid sums into a body of mass (1 + s) m and inertia (1 + s) I. The amplification
// becomes (M_a - M_s) / (m + M_s), M_s = s m, stable for M_a < m + 2 M_s, and the rest state
// (a = 0) is unchanged. M_s = max(c rho_f V, M_a) with V = N r0^d the volume the N wall
// particles stand for and M_a the fluid step's own estimate (FluidSolver::wall_added_mass).
// Applied in final_integrate, after every other force of the step, so the fix must come before
// fix rigid in the script. `body group-ID`: the scaled body is that group (the whole rigid body,
// containing this fix's group): m is its mass and every force and torque on its atoms is
// scaled, as for a caisson (liggghts_inputs/caisson.in) whose wall particles are massless and
// whose contact spheres carry its mass. Default: the fix's own group.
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
  void final_integrate() override;
  double compute_vector(int n) override;
  double memory_usage() override;
  // Restart (global, the block is replicated on every rank): the pressure forces and the
  // artificial added mass of the last fluid step, and those applied at the checkpoint's step
  // (replayed by the restarted run's setup, as fix isph/porous does). The setup after a restart
  // also gives the fix rigid body that carries the block its angular momentum back (see
  // restore_body_spin).
  void write_restart(FILE *fp) override;
  void restart(char *buf) override;

  void before_fluid_step(isph::FluidSolver &solver) override;
  void after_fluid_step(isph::FluidSolver &solver, double dt) override;
  std::string effect() const override;

private:
  void refresh_atom_array();
  void apply_forces();
  void apply_forces(const std::vector<isph::Vec3> &forces, double mass_ratio);
  void restore_body_spin();

  std::string fluid_id_;
  FixIsphFluid *fluid_ = nullptr;
  std::string fluid_found_id_; // ID of fluid_, a copy: fluid_ may be deleted before this fix
  std::string body_id_;        // keyword body: the group scaled with the added mass
  int body_bit_ = 0, body_group_ = 0;
  bool added_ = false;
  std::size_t block_ = 0;
  std::vector<int> tags_;                       // the block's atoms, sorted by ID
  std::unordered_map<int, std::size_t> member_; // atom ID -> place in the block
  std::vector<isph::Vec3> force_;
  std::vector<isph::Vec3> acceleration_; // a_w handed to the fluid (zero, see before_fluid_step)
  double added_mass_ = 1.0;              // c: artificial added mass in units of rho_f V
  double mass_ratio_ = 0.0;              // s = M_s / m of the group
  double group_mass_ = 0.0, base_mass_ = 0.0; // m, c rho_f V
  isph::Vec3 estimated_;                 // M_a of the last fluid step, per axis
  double applied_ = 0.0;                 // M_s of the last fluid step
  isph::Vec3 total_;
  std::vector<isph::Vec3> previous_force_; // applied before the last fluid step, with
  double previous_ratio_ = 0.0;            // this mass ratio
  std::vector<double> restored_;           // the restart buffer, until the block is attached
  bool order_checked_ = false;             // the warning on the fix order is given once
  bool replay_ = false;                    // the setup applies previous_force_ (restart)
  bool restore_spin_ = false;              // the first setup mends the body's spin (restart)
  static constexpr std::size_t restart_header = 10, restart_per_atom = 7;
  int nmax_ = 0;
};

} // namespace isphdem
