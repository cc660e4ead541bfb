#include "fix_isph_wall.h"

#include "atom_exchange.h"
#include "restart_buffer.h"
#include "fix_isph_fluid.h"

#include "isph/fluid_solver.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "fix_rigid.h"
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

namespace {
// FixRigid keeps its bodies' state protected; a pointer to member named through a derived
// class reads and writes it without changing LIGGGHTS (the class is never instantiated).
struct RigidBodies : LAMMPS_NS::FixRigid {
  static int FixRigid::*count() { return &RigidBodies::nbody; }
  static double **FixRigid::*angular_momentum() { return &RigidBodies::angmom; }
  static double **FixRigid::*principal_inertia() { return &RigidBodies::inertia; }
  static double **FixRigid::*axis(int a) {
    return a == 0 ? &RigidBodies::ex_space : a == 1 ? &RigidBodies::ey_space : &RigidBodies::ez_space;
  }
};
} // namespace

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
    } else if (key == "body" && k + 1 < narg) {
      body_id_ = arg[++k];
    } else if (key == "body") {
      error->all(FLERR, "fix isph/wall: keyword 'body' expects group-ID");
    } else {
      error->all(FLERR, ("fix isph/wall: unknown keyword '" + key +
                         "' (known: fluid, added_mass, body)").c_str());
    }
  }
  vector_flag = 1;
  size_vector = 5; // total pressure force on the group, added mass M_a (z), M_s applied
  restart_global = 1;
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
  if (!body_id_.empty()) {
    const int body = group->find(body_id_.c_str());
    if (body < 0)
      error->all(FLERR, ("fix isph/wall: body group '" + body_id_ + "' does not exist").c_str());
    body_bit_ = group->bitmask[body];
    body_group_ = body;
  } else {
    body_bit_ = groupbit;
    body_group_ = igroup;
  }
  // The forces must be complete (and scaled) before fix rigid sums them in its final_integrate.
  const int me = modify->find_fix(id);
  for (int i = 0; i < me; ++i) {
    const std::string style = modify->fix[i]->style;
    if (style.compare(0, 5, "rigid") == 0 || style.compare(0, 11, "multisphere") == 0)
      error->all(FLERR, ("fix isph/wall: must be defined before fix " + style + " (" +
                         modify->fix[i]->id + "), which sums the forces it applies")
                            .c_str());
  }
  // In a run's setup the fixes add their forces in the order they are defined, so a force fix
  // defined after this one escapes the scaling by 1/(1 + s) in the setup (only there: in a step,
  // final_integrate comes after every post_force). It shifts the first step of every run, and
  // a restarted run from the uninterrupted one (4e-4 cm after 200 steps of a floating block).
  for (int i = me + 1; i < modify->nfix && comm->me == 0 && !order_checked_; ++i) {
    const std::string style = modify->fix[i]->style;
    if (style.compare(0, 5, "rigid") == 0 || style.compare(0, 11, "multisphere") == 0) break;
    if (modify->fmask[i] & LAMMPS_NS::FixConst::POST_FORCE)
      error->warning(FLERR, ("fix isph/wall: fix " + std::string(modify->fix[i]->id) + " (" + style +
                             ") adds forces after this fix: define it before fix isph/wall, so "
                             "that the first step of a run scales its force too")
                                .c_str());
  }
  order_checked_ = true;
}

void FixIsphWall::setup(int) {
  if (restore_spin_) restore_body_spin();
  restore_spin_ = false;
  if (replay_) apply_forces(previous_force_, previous_ratio_);
  else apply_forces();
  replay_ = false;
}

// A fix rigid defined after read_restart rebuilds its bodies in init() from the atoms: the
// angular momentum L = sum m_i r_i x v_i + sum I_i omega_i of the atoms, which is the body's
// only when the body's inertia is the atoms' own. With an `infile` inertia (a caisson of
// surface spheres carrying the full block's, liggghts_inputs/caisson.in) the restarted body
// would spin at I_body^-1 I_atoms omega, 1.26-1.31 times too fast for the caisson. The spheres
// of a body turn with it (fix rigid's set_v gives each the body's omega, and the restart file
// holds them), so omega is read from one of this fix's atoms and L = I Omega of Eq. (49) set
// with the body's inertia I = sum_k I_k e_k e_k^T (principal moments and axes); fix rigid's
// setup, after this one, turns L back into omega. Only fix rigid (style "rigid") is handled.
void FixIsphWall::restore_body_spin() {
  for (int f = modify->find_fix(id) + 1; f < modify->nfix; ++f) {
    if (std::strcmp(modify->fix[f]->style, "rigid") != 0) continue;
    auto *rigid = static_cast<FixRigid *>(modify->fix[f]);
    int dim = 0;
    const int *body = static_cast<const int *>(rigid->extract("body", dim));
    if (body == nullptr || !atom->omega_flag) return;
    int found = -1;
    for (int i = 0; i < atom->nlocal && found < 0; ++i)
      if ((atom->mask[i] & groupbit) && body[i] >= 0) found = i;
    int owner = found >= 0 ? comm->me : comm->nprocs, first = comm->nprocs;
    MPI_Allreduce(&owner, &first, 1, MPI_INT, MPI_MIN, world);
    if (first == comm->nprocs) continue; // this fix rigid does not carry the block
    double shared[4] = {0.0, 0.0, 0.0, 0.0}; // the body's index and omega
    if (comm->me == first) {
      shared[0] = body[found];
      for (int a = 0; a < 3; ++a) shared[1 + a] = atom->omega[found][a];
    }
    MPI_Bcast(shared, 4, MPI_DOUBLE, first, world);
    const int ibody = static_cast<int>(shared[0]);
    if (ibody < 0 || ibody >= rigid->*RigidBodies::count()) return;
    const double *moments = (rigid->*RigidBodies::principal_inertia())[ibody];
    double *momentum = (rigid->*RigidBodies::angular_momentum())[ibody];
    for (int a = 0; a < 3; ++a) momentum[a] = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double *e = (rigid->*RigidBodies::axis(k))[ibody];
      const double along = e[0] * shared[1] + e[1] * shared[2] + e[2] * shared[3];
      for (int a = 0; a < 3; ++a) momentum[a] += moments[k] * along * e[a];
    }
    return;
  }
}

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
    group_mass_ = group->mass(body_group_);
    int outside = 0;
    for (int i = 0; i < atom->nlocal; ++i)
      outside += (atom->mask[i] & groupbit) && !(atom->mask[i] & body_bit_);
    int outside_all = 0;
    MPI_Allreduce(&outside, &outside_all, 1, MPI_INT, MPI_SUM, world);
    if (outside_all > 0)
      throw std::runtime_error("isph/wall: " + std::to_string(outside_all) +
                               " atoms of the group are not in the body group '" + body_id_ + "'");
    const double volume = static_cast<double>(tags_.size()) *
                          std::pow(r0, solver.settings().dimension);
    base_mass_ = added_mass_ * solver.settings().density * volume;
    mass_ratio_ = group_mass_ > 0.0 ? base_mass_ / group_mass_ : 0.0;
    added_ = true;
    if (!restored_.empty()) { // a restart: the state of the checkpoint's step
      const double *v = restored_.data();
      const std::size_t n = static_cast<std::size_t>(v[0]);
      if (n != tags_.size())
        throw std::runtime_error("isph/wall: the restart file holds " + std::to_string(n) +
                                 " atoms of the block, the group " + std::to_string(tags_.size()));
      mass_ratio_ = v[1];
      previous_ratio_ = v[2];
      applied_ = v[3];
      estimated_ = isph::Vec3(v[4], v[5], v[6]);
      total_ = isph::Vec3(v[7], v[8], v[9]);
      force_.resize(n);
      previous_force_.resize(n);
      for (std::size_t k = 0; k < n; ++k) {
        const double *a = v + restart_header + k * restart_per_atom;
        if (static_cast<int>(a[0]) != tags_[k])
          throw std::runtime_error("isph/wall: the restart file's block is another set of atoms");
        force_[k] = isph::Vec3(a[1], a[2], a[3]);
        previous_force_[k] = isph::Vec3(a[4], a[5], a[6]);
      }
      restored_.clear();
      replay_ = true;
    }
    if (comm->me == 0 && removed > 0) {
      const std::string text = "fix isph/wall: removed " + std::to_string(removed) +
                               " water particles inside the wall atoms\n";
      print_to_screen_and_log(lmp, text);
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
  previous_force_ = force_;
  previous_ratio_ = mass_ratio_;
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

void FixIsphWall::apply_forces() { apply_forces(force_, mass_ratio_); }

// f_k <- (f_k + F_k^n) / (1 + s), mu_k = s m_k: the atom's share of the body equation
// (m + M_s) a = F_other + F^n (header); over every atom of the body (keyword body: a caisson
// whose contact spheres carry its mass and whose wall particles carry none), torques too, so
// the body's inertia is (1 + s) I.
void FixIsphWall::apply_forces(const std::vector<isph::Vec3> &forces, double mass_ratio) {
  double **f = atom->f;
  double **torque = atom->torque_flag ? atom->torque : nullptr;
  const double scale = 1.0 / (1.0 + mass_ratio);
  for (int i = 0; i < atom->nlocal; ++i) {
    if (!(atom->mask[i] & body_bit_)) continue;
    isph::Vec3 force;
    if (atom->mask[i] & groupbit) {
      const auto it = member_.find(atom->tag[i]);
      if (it != member_.end() && it->second < forces.size()) force = forces[it->second];
    }
    for (int a = 0; a < 3; ++a) f[i][a] = (f[i][a] + force[a]) * scale;
    if (torque)
      for (int a = 0; a < 3; ++a) torque[i][a] *= scale;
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
         std::to_string(added_mass_) + " rho_f V" +
         (body_id_.empty() ? std::string() : ", scaled body " + body_id_) + ")";
}

double FixIsphWall::compute_vector(int n) {
  if (n >= 0 && n < 3) return total_[n];
  if (n == 3) return estimated_.z;
  if (n == 4) return applied_;
  return 0.0;
}

// Layout: [atoms n, mass ratio s, s before the last fluid step, M_s, M_a (3), total force (3)],
// then per atom of the block (by atom ID) [tag, force (3), force before the last step (3)].
void FixIsphWall::write_restart(FILE *fp) {
  std::vector<double> list = {static_cast<double>(tags_.size()), mass_ratio_, previous_ratio_,
                              applied_, estimated_.x, estimated_.y, estimated_.z,
                              total_.x, total_.y, total_.z};
  for (std::size_t k = 0; k < tags_.size(); ++k) {
    const isph::Vec3 now = k < force_.size() ? force_[k] : isph::Vec3();
    const isph::Vec3 before = k < previous_force_.size() ? previous_force_[k] : isph::Vec3();
    const double values[restart_per_atom] = {static_cast<double>(tags_[k]), now.x, now.y, now.z,
                                             before.x, before.y, before.z};
    list.insert(list.end(), values, values + restart_per_atom);
  }
  write_restart_values(fp, comm->me, list);
}

void FixIsphWall::restart(char *buf) {
  const double *list = restart_values(buf);
  const std::size_t n = static_cast<std::size_t>(list[0]);
  restored_.assign(list, list + restart_header + n * restart_per_atom);
  restore_spin_ = true;
}

double FixIsphWall::memory_usage() { return static_cast<double>(nmax_) * 3 * sizeof(double); }

} // namespace isphdem
