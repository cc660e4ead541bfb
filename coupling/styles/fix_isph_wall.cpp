#include "fix_isph_wall.h"

#include "atom_exchange.h"
#include "fix_isph_fluid.h"

#include "isph/fluid_solver.h"

#include "atom.h"
#include "comm.h"
#include "error.h"
#include "memory.h"
#include "modify.h"

#include <cmath>
#include <cstring>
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
    } else {
      error->all(FLERR, ("fix isph/wall: unknown keyword '" + key + "' (known: fluid)").c_str());
    }
  }
  vector_flag = 1;
  size_vector = 3; // total pressure force on the group
  global_freq = 1;
  extvector = 0;
  peratom_flag = 1;
  size_peratom_cols = 3; // pressure force on each atom
  peratom_freq = 1;
}

FixIsphWall::~FixIsphWall() {
  // The fluid fix may already be gone (unfix, or destruction order): look it up by its ID.
  const int f = fluid_found_id_.empty() ? -1 : modify->find_fix(fluid_found_id_.c_str());
  if (f >= 0 && modify->fix[f] == static_cast<Fix *>(fluid_)) fluid_->remove_coupler(this);
  memory->destroy(array_atom);
}

int FixIsphWall::setmask() { return LAMMPS_NS::FixConst::POST_FORCE; }

void FixIsphWall::init() {
  fluid_ = find_fluid(lmp, fluid_id_, "isph/wall");
  fluid_->add_coupler(this);
  fluid_found_id_ = fluid_->id;
}

void FixIsphWall::setup(int vflag) { post_force(vflag); }

void FixIsphWall::before_fluid_step(isph::FluidSolver &solver) {
  const GroupAtoms atoms = gather_group(lmp, groupbit);
  const double time = solver.time();
  if (!added_) {
    if (atoms.size() == 0) throw std::runtime_error("isph/wall: the group has no atoms");
    const double r0 = solver.settings().spacing;
    for (double r : atoms.radius)
      if (std::abs(2.0 * r - r0) > 0.25 * r0) {
        if (comm->me == 0)
          error->warning(FLERR, "fix isph/wall: atom diameters differ from the fluid spacing r0 by "
                                "more than r0/4; each wall particle stands for a volume r0^d");
        break;
      }
    std::size_t removed = 0;
    block_ = solver.add_moving_walls(atoms.position, &removed);
    tags_ = atoms.tag;
    for (std::size_t k = 0; k < tags_.size(); ++k) member_[tags_[k]] = k;
    force_.assign(tags_.size(), isph::Vec3());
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
  // The wall's acceleration in the Neumann pressure condition: the change of the atoms' velocity
  // over the last fluid step.
  std::vector<isph::Vec3> acceleration(atoms.size());
  if (last_time_ >= 0.0 && time > last_time_)
    for (std::size_t k = 0; k < atoms.size(); ++k)
      acceleration[k] = (atoms.velocity[k] - last_velocity_[k]) / (time - last_time_);
  solver.move_walls(block_, atoms.position, atoms.velocity, acceleration);
  last_velocity_ = atoms.velocity;
  last_time_ = time;
}

void FixIsphWall::after_fluid_step(isph::FluidSolver &solver, double) {
  force_ = solver.wall_forces(block_);
  total_ = isph::Vec3();
  for (const auto &f : force_) total_ += f;
}

void FixIsphWall::post_force(int) {
  double **f = atom->f;
  for (int i = 0; i < atom->nlocal; ++i) {
    if (!(atom->mask[i] & groupbit)) continue;
    const auto it = member_.find(atom->tag[i]);
    if (it == member_.end()) continue;
    const isph::Vec3 &force = force_[it->second];
    f[i][0] += force.x;
    f[i][1] += force.y;
    f[i][2] += force.z;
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

double FixIsphWall::compute_vector(int n) { return n >= 0 && n < 3 ? total_[n] : 0.0; }

double FixIsphWall::memory_usage() { return static_cast<double>(nmax_) * 3 * sizeof(double); }

} // namespace isphdem
