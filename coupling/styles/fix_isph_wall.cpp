#include "fix_isph_wall.h"

#include "atom_exchange.h"
#include "fix_isph_fluid.h"

#include "isph/fluid_solver.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "group.h"
#include "memory.h"
#include "modify.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

using namespace LAMMPS_NS;

namespace isphdem {

FixIsphWall::FixIsphWall(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg) {
  for (int k = 3; k < narg; ++k) {
    const std::string key = arg[k];
    if (key == "fluid" && k + 1 < narg) {
      fluid_id_ = arg[++k];
    } else if (key == "fluid") {
      error->all(FLERR, "fix isph/wall: keyword 'fluid' expects fix-ID");
    } else if (key == "added_mass" && k + 1 < narg) {
      char *end = nullptr;
      added_mass_ = std::strtod(arg[++k], &end);
      if (*end != '\0' || !(added_mass_ >= 0.0))
        error->all(FLERR, "fix isph/wall: keyword 'added_mass' expects c >= 0");
    } else if (key == "added_mass") {
      error->all(FLERR, "fix isph/wall: keyword 'added_mass' expects c >= 0");
    } else {
      error->all(FLERR,
                 ("fix isph/wall: unknown keyword '" + key + "' (known: fluid, added_mass)").c_str());
    }
  }
  vector_flag = 1;
  size_vector = 5; // total pressure force on the group, added mass M_a (z), M_s applied
  global_freq = 1;
  extvector = 0;
  peratom_flag = 1;
  size_peratom_cols = 3; // pressure force on each atom
  peratom_freq = 1;
}

FixIsphWall::~FixIsphWall() {
  leave_fluid(lmp, fluid_, fluid_found_id_, this);
  memory->destroy(array_atom);
}

int FixIsphWall::setmask() { return LAMMPS_NS::FixConst::FINAL_INTEGRATE; }

void FixIsphWall::init() {
  fluid_ = join_fluid(lmp, fluid_id_, "isph/wall", this, &fluid_found_id_);
  // The forces must be complete (and scaled) before fix rigid sums them in its final_integrate.
  const int me = modify->find_fix(id);
  for (int i = 0; i < me; ++i) {
    const std::string style = modify->fix[i]->style;
    if (style.compare(0, 5, "rigid") == 0 || style.compare(0, 11, "multisphere") == 0)
      error->all(FLERR, ("fix isph/wall: must be defined before fix " + style + " (" +
                         modify->fix[i]->id + "), which sums the forces it applies")
                            .c_str());
  }
}

void FixIsphWall::setup(int) { apply_forces(); }

void FixIsphWall::before_fluid_step(isph::FluidSolver &solver) {
  const GroupAtoms atoms = gather_group(lmp, groupbit);
  if (!added_) {
    if (atoms.size() == 0) throw std::runtime_error("isph/wall: the group has no atoms");
    const double r0 = solver.settings().spacing;
    // Each wall particle stands for a volume r0^d: the atoms should sit on a lattice of spacing
    // r0 (their diameter does not matter to the fluid). Checked on a few of them.
    const std::size_t n = atoms.size(), samples = std::min<std::size_t>(n, 8);
    for (std::size_t k = 0; k < samples && n > 1; ++k) {
      const std::size_t a = k * n / samples;
      double nearest = std::numeric_limits<double>::infinity();
      for (std::size_t b = 0; b < n; ++b)
        if (b != a) nearest = std::min(nearest, isph::norm(atoms.position[b] - atoms.position[a]));
      if (std::abs(nearest - r0) > 0.25 * r0) {
        if (comm->me == 0)
          error->warning(FLERR, "fix isph/wall: the atoms' spacing differs from the fluid spacing r0 "
                                "by more than r0/4; each wall particle stands for a volume r0^d");
        break;
      }
    }
    std::size_t removed = 0;
    block_ = solver.add_moving_walls(atoms.position, &removed);
    tags_ = atoms.tag;
    for (std::size_t k = 0; k < tags_.size(); ++k) member_[tags_[k]] = k;
    force_.assign(tags_.size(), isph::Vec3());
    acceleration_.assign(tags_.size(), isph::Vec3());
    group_mass_ = group->mass(igroup);
    const double volume = static_cast<double>(tags_.size()) *
                          std::pow(r0, solver.settings().dimension);
    base_mass_ = added_mass_ * solver.settings().density * volume;
    mass_ratio_ = group_mass_ > 0.0 ? base_mass_ / group_mass_ : 0.0;
    added_ = true;
    if (comm->me == 0 && removed > 0) {
      const std::string text = "fix isph/wall: removed " + std::to_string(removed) +
                               " water particles inside the wall atoms\n";
      if (screen) fputs(text.c_str(), screen);
      if (logfile) fputs(text.c_str(), logfile);
    }
  }
  if (atoms.tag != tags_)
    throw std::runtime_error("isph/wall: the group's atoms changed (" + std::to_string(atoms.size()) +
                             " now, " + std::to_string(tags_.size()) + " at the start)");
  // The wall velocity at the end of the fluid step is taken as the atoms' velocity now
  // (a_w = 0 in the Neumann condition of FluidSolver::wall_extension): the water's reaction to
  // the body's acceleration over the next N DEM steps is the implicit added mass M_s of
  // apply_forces. Extrapolating with the finite difference of the atoms' velocities over the
  // last fluid step instead made a contact impulse (a block landing on the floor, its velocity
  // reversed within one fluid step) a predicted acceleration of ~1e4 cm/s^2 and a pressure
  // force spike of -1.5e6 dyn that threw the block out of the tank.
  acceleration_.assign(atoms.size(), isph::Vec3());
  solver.move_walls(block_, atoms.position, atoms.velocity, acceleration_);
}

void FixIsphWall::after_fluid_step(isph::FluidSolver &solver, double) {
  force_ = solver.wall_forces(block_);
  total_ = isph::Vec3();
  for (const auto &f : force_) total_ += f;
  // M_s = max(c rho_f V, M_a): the step's own added mass M_a (largest over the axes) where it
  // is larger, so that M_a < m + 2 M_s holds in a closing gap too (c = 0: no stabilisation).
  // M_a jumps from step to step where the gap's water changes (0.6 -> 0.03 kg-scale drops on
  // the floor); too large an M_s only slows the transients, too small one blows up, so M_s
  // follows a rise at once and a fall with a time constant of 50 fluid steps.
  const isph::Vec3 m_a = solver.wall_added_mass(block_);
  estimated_ = m_a;
  const double target = std::max(base_mass_, std::max(m_a.x, std::max(m_a.y, m_a.z)));
  applied_ = added_mass_ > 0.0 ? std::max(target, applied_ * (1.0 - 1.0 / 50.0)) : 0.0;
  mass_ratio_ = group_mass_ > 0.0 ? applied_ / group_mass_ : 0.0;
}

void FixIsphWall::final_integrate() { apply_forces(); }

// f_k <- (f_k + F_k^n) / (1 + s), mu_k = s m_k: the atom's share of the body equation
// (m + M_s) a = F_other + F^n (header).
void FixIsphWall::apply_forces() {
  double **f = atom->f;
  const double scale = 1.0 / (1.0 + mass_ratio_);
  for (int i = 0; i < atom->nlocal; ++i) {
    if (!(atom->mask[i] & groupbit)) continue;
    const auto it = member_.find(atom->tag[i]);
    if (it == member_.end()) continue;
    const isph::Vec3 &force = force_[it->second];
    for (int a = 0; a < 3; ++a) f[i][a] = (f[i][a] + force[a]) * scale;
  }
  refresh_atom_array();
}

void FixIsphWall::refresh_atom_array() {
  if (atom->nmax > nmax_) {
    nmax_ = atom->nmax;
    memory->destroy(array_atom);
    memory->create(array_atom, nmax_, 3, "isph/wall:array_atom");
  }
  for (int i = 0; i < atom->nlocal; ++i) {
    const auto it = (atom->mask[i] & groupbit) ? member_.find(atom->tag[i]) : member_.end();
    for (int a = 0; a < 3; ++a) array_atom[i][a] = it == member_.end() ? 0.0 : force_[it->second][a];
  }
}

std::string FixIsphWall::effect() const {
  return "moving walls: group " + std::string(group->names[igroup]) +
         " (impermeable, pressure force Eq. (52) back to the atoms; artificial added mass " +
         std::to_string(added_mass_) + " rho_f V)";
}

double FixIsphWall::compute_vector(int n) {
  if (n >= 0 && n < 3) return total_[n];
  if (n == 3) return estimated_.z;
  if (n == 4) return applied_;
  return 0.0;
}

double FixIsphWall::memory_usage() { return static_cast<double>(nmax_) * 3 * sizeof(double); }

} // namespace isphdem
