#include "fix_isph_porous.h"

#include "atom_exchange.h"
#include "restart_buffer.h"
#include "fix_isph_fluid.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "group.h"
#include "memory.h"
#include "modify.h"
#include "neighbor.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

using namespace LAMMPS_NS;

namespace isphdem {

namespace {

// Thermo outputs f_ID[1..8].
enum Global {
  g_drag_x = 1, g_drag_y, g_drag_z,       // sum of the drag on the group
  g_buoyancy_x, g_buoyancy_y, g_buoyancy_z, // sum of the buoyancy on the group
  g_imbalance,          // |drag on grains + reaction on water|, in force units
  g_imbalance_relative, // the same over |drag on grains| (0 when there is no drag)
  g_count = g_imbalance_relative
};

constexpr double pi = 3.14159265358979323846;

} // namespace

const std::vector<FixIsphPorous::KeywordDoc> &FixIsphPorous::keyword_table() {
  static const std::vector<KeywordDoc> table = {
      {"fluid", "fix-ID", "the only isph/fluid", "the fix isph/fluid to couple with"},
      {"exchange", "pairwise|paper", "pairwise",
       "drag exchange: pairwise kernel weights (momentum-conserving) or the paper's Eq. (43)-(45)"},
      {"porosity_min", "value", "0 (none)",
       "floor of the porosity at water particles and grains (the paper uses 0.493)"},
      {"solid_scale", "value", "1",
       "factor c on the grains' solid fraction, eps = 1 - c sum V_s W (Eq. 32); (0, 1]"},
      {"porosity_rate", "off|implicit", "off",
       "d(eps)/dt of the moving grains in the PPE source (Eq. (3) assumes it 0), their response implicit"},
  };
  return table;
}

FixIsphPorous::FixIsphPorous(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg) {
  const std::string prefix = "fix isph/porous: ";
  auto fail = [&](const std::string &message) { error->all(FLERR, (prefix + message).c_str()); };
  for (int k = 3; k < narg; ++k) {
    const std::string key = arg[k];
    auto value = [&]() -> std::string {
      if (k + 1 >= narg) {
        for (const auto &doc : keyword_table())
          if (key == doc.name) fail("keyword '" + key + "' expects " + doc.form);
      }
      return arg[++k];
    };
    // The keyword's value as a number inside its range, or a clear error.
    auto number = [&](const char *range, auto inside) {
      const std::string text = value();
      char *end = nullptr;
      const double x = std::strtod(text.c_str(), &end);
      if (end == text.c_str() || *end != '\0' || !std::isfinite(x) || !inside(x))
        fail("keyword '" + key + "' expects a number " + range + ", got '" + text + "'");
      return x;
    };
    if (key == "fluid") {
      fluid_id_ = value();
    } else if (key == "exchange") {
      const std::string mode = value();
      if (mode == "pairwise") options_.exchange = isph::GrainExchange::pairwise;
      else if (mode == "paper") options_.exchange = isph::GrainExchange::paper;
      else fail("keyword 'exchange' expects pairwise|paper, got '" + mode + "'");
    } else if (key == "porosity_min") {
      options_.porosity_floor = number("in [0, 1)", [](double x) { return x >= 0.0 && x < 1.0; });
    } else if (key == "porosity_rate") {
      const std::string mode = value();
      if (mode == "implicit") options_.porosity_rate = true;
      else if (mode == "off") options_.porosity_rate = false;
      else fail("keyword 'porosity_rate' expects off|implicit, got '" + mode + "'");
    } else if (key == "solid_scale") {
      options_.solid_scale = number("in (0, 1]", [](double x) { return x > 0.0 && x <= 1.0; });
    } else {
      std::string known;
      for (const auto &doc : keyword_table()) known += std::string(" ") + doc.name;
      fail("unknown keyword '" + key + "' (known:" + known + ")");
    }
  }
  if (domain->dimension != 3) fail("the coupling with grains needs a 3-d scene");
  if (!atom->radius_flag || !atom->rmass_flag)
    fail("the group's atoms need a radius and a mass (atom_style sphere or granular)");
  vector_flag = 1;
  size_vector = g_count;
  global_freq = 1;
  extvector = 0;
  peratom_flag = 1;
  size_peratom_cols = columns_;
  peratom_freq = 1;
  restart_peratom = 1;
  restart_global = 1;
  atom->add_callback(1); // pack_restart at write_restart
}

FixIsphPorous::~FixIsphPorous() {
  atom->delete_callback(id, 1);
  leave_fluid(lmp, fluid_, fluid_found_id_, this);
  memory->destroy(array_atom);
}

int FixIsphPorous::setmask() { return LAMMPS_NS::FixConst::POST_FORCE; }

void FixIsphPorous::init() {
  fluid_ = join_fluid(lmp, fluid_id_, "isph/porous", this, &fluid_found_id_);
  // Ghost atoms must reach the kernel support once the fluid is decomposed like the DEM (today
  // the coupling gathers the group on every rank, but scripts written now keep working then).
  if (comm->nprocs > 1) {
    const double support = fluid_->solver().settings().support();
    const double ghost = std::max(neighbor->cutneighmax, comm->cutghostuser);
    if (ghost < support) {
      char message[256];
      std::snprintf(message, sizeof message,
                    "fix isph/porous: ghost atoms reach %g, less than the kernel support r_e = %g; "
                    "add 'communicate single cutoff %g' before the fix",
                    ghost, support, support);
      error->all(FLERR, message);
    }
  }
}

void FixIsphPorous::setup(int vflag) {
  in_setup_ = true;
  post_force(vflag);
  in_setup_ = false;
}

namespace {

// Fix styles whose atoms do not answer the water's force one by one: fix move prescribes the
// motion, fix freeze holds the atoms (force and torque zeroed every step), and a rigid body
// (fix rigid*, multisphere, concave) answers it as a whole, with the body's mass.
bool prescribes_motion(const char *style) {
  return std::strcmp(style, "move") == 0 || std::strcmp(style, "freeze") == 0 ||
         std::strncmp(style, "rigid", 5) == 0 || std::strncmp(style, "multisphere", 11) == 0 ||
         std::strcmp(style, "concave") == 0;
}

} // namespace

void FixIsphPorous::before_fluid_step(isph::FluidSolver &solver) {
  // With porosity_rate the fluid needs the mass of each grain the water's force accelerates: a
  // grain in the group of a time-integrating fix and in none whose style prescribes_motion; 0
  // for the others (a frozen mound, a carried bed, the spheres of a rigid clump). A grain held
  // by fix setforce with its integrator on still counts as free (its fix's values are private).
  int moved = 0, held = 0;
  if (options_.porosity_rate)
    for (int f = 0; f < modify->nfix; ++f) {
      const LAMMPS_NS::Fix *fix = modify->fix[f];
      if (prescribes_motion(fix->style)) held |= fix->groupbit;
      else if (fix->time_integrate) moved |= fix->groupbit;
    }
  const GroupAtoms atoms = gather_group(lmp, groupbit, moved, held);
  isph::SolidPhase grains;
  std::size_t responding = 0;
  for (std::size_t k = 0; k < atoms.size(); ++k) {
    const double r = atoms.radius[k], volume = 4.0 / 3.0 * pi * r * r * r;
    grains.add(atoms.position[k], volume, 2.0 * r);
    grains.velocity.back() = atoms.velocity[k];
    if (atoms.in_subgroup[k]) {
      grains.mass.back() = atoms.density[k] * volume;
      ++responding;
    }
  }
  if (options_.porosity_rate && responding != responding_ && comm->me == 0) {
    const std::string text = "fix isph/porous: porosity_rate: " + std::to_string(responding) + " of " +
                             std::to_string(atoms.size()) +
                             " grains answer the pressure (time-integrated, not by fix move, freeze or a rigid body)\n";
    print_to_screen_and_log(lmp, text);
  }
  responding_ = responding;
  solver.set_grains(std::move(grains), options_);
  grain_of_tag_ = atoms.index_of_tag;
}

void FixIsphPorous::after_fluid_step(isph::FluidSolver &solver, double) {
  coupling_ = solver.grain_coupling();
  restored_.clear();
}

long FixIsphPorous::grain_of(int tag) const {
  const auto it = grain_of_tag_.find(tag);
  if (it == grain_of_tag_.end() || it->second >= coupling_.drag.size()) return -1;
  return static_cast<long>(it->second);
}

// Drag plus buoyancy of the last fluid step on local atom i. After a restart, before the first
// fluid step: the restart file's, and in the setup the force the checkpoint's step applied (the
// one in the velocity-Verlet half kick of the next step in the uninterrupted run).
isph::Vec3 FixIsphPorous::held_force(int i) const {
  if (!restored_.empty()) {
    const auto it = restored_.find(atom->tag[i]);
    if (it == restored_.end()) return isph::Vec3();
    const std::vector<double> &c = in_setup_ ? it->second.applied : it->second.columns;
    return isph::Vec3(c[1] + c[4], c[2] + c[5], c[3] + c[6]); // drag + buoyancy
  }
  const long g = grain_of(atom->tag[i]);
  return g < 0 ? isph::Vec3() : coupling_.drag[g] + coupling_.buoyancy[g];
}

// The forces of the last fluid step, on the group's local atoms (every rank holds all grains).
void FixIsphPorous::post_force(int) {
  double **f = atom->f;
  for (int i = 0; i < atom->nlocal; ++i) {
    if (!(atom->mask[i] & groupbit)) continue;
    const isph::Vec3 force = held_force(i);
    f[i][0] += force.x;
    f[i][1] += force.y;
    f[i][2] += force.z;
  }
  refresh_atom_array();
}

// buf: count, flag (1: the atom has a coupling), the 14 columns applied at this step (as
// refresh_atom_array() recorded them in this step's post_force), the 14 columns of the last fluid
// step (drag and buoyancy among them: what the next steps apply).
int FixIsphPorous::pack_restart(int i, double *buf) {
  for (int k = 0; k < restart_values_; ++k) buf[k] = 0.0;
  buf[0] = restart_values_;
  if (!(atom->mask[i] & groupbit)) return restart_values_;
  const long g = grain_of(atom->tag[i]);
  const auto found = restored_.find(atom->tag[i]);
  if (g < 0 && found == restored_.end()) return restart_values_;
  buf[1] = 1.0;
  double *applied = buf + 2, *next = buf + 2 + columns_;
  if (i < nmax_)
    for (int c = 0; c < columns_; ++c) applied[c] = array_atom[i][c];
  if (g >= 0) {
    const isph::Vec3 *fields[4] = {&coupling_.drag[g], &coupling_.buoyancy[g],
                                   &coupling_.fluid_velocity[g], &coupling_.hydraulic_gradient[g]};
    next[0] = coupling_.porosity[g];
    for (int v = 0; v < 4; ++v)
      for (int a = 0; a < 3; ++a) next[1 + 3 * v + a] = (*fields[v])[a];
    next[13] = coupling_.piezo_head[g];
  } else { // a restart file written before the restarted run's first fluid step
    for (int c = 0; c < columns_; ++c) next[c] = found->second.columns[c];
  }
  return restart_values_;
}

void FixIsphPorous::unpack_restart(int nlocal, int nth) {
  double **extra = atom->extra;
  int m = 0;
  for (int k = 0; k < nth; ++k) m += static_cast<int>(extra[nlocal][m]); // this fix's values
  const double *values = &extra[nlocal][m];
  if (values[1] == 0.0) return;
  Restored r;
  r.applied.assign(values + 2, values + 2 + columns_);
  r.columns.assign(values + 2 + columns_, values + 2 + 2 * columns_);
  restored_[atom->tag[nlocal]] = std::move(r);
}

// The group's totals of the last fluid step: [drag (3), buoyancy (3), reaction on the water (3)].
void FixIsphPorous::write_restart(FILE *fp) {
  const isph::Vec3 &d = coupling_.total_drag, &b = coupling_.total_buoyancy, &r = coupling_.reaction;
  write_restart_values(fp, comm->me, {d.x, d.y, d.z, b.x, b.y, b.z, r.x, r.y, r.z});
}

void FixIsphPorous::restart(char *buf) {
  const double *v = restart_values(buf);
  coupling_.total_drag = isph::Vec3(v[0], v[1], v[2]);
  coupling_.total_buoyancy = isph::Vec3(v[3], v[4], v[5]);
  coupling_.reaction = isph::Vec3(v[6], v[7], v[8]);
}

// Per-atom columns f_ID[1..14]: porosity eps_s, drag (3), buoyancy (3), water velocity seen (3),
// hydraulic gradient i_s (3), piezo head Delta H (Eq. (56), kernel-averaged).
void FixIsphPorous::refresh_atom_array() {
  if (atom->nmax > nmax_) {
    nmax_ = atom->nmax;
    memory->destroy(array_atom);
    memory->create(array_atom, nmax_, columns_, "isph/porous:array_atom");
  }
  for (int i = 0; i < atom->nlocal; ++i) {
    double *row = array_atom[i];
    for (int c = 0; c < columns_; ++c) row[c] = 0.0;
    if (!(atom->mask[i] & groupbit)) continue;
    if (!restored_.empty()) { // read from a restart file, until the first fluid step
      const auto it = restored_.find(atom->tag[i]);
      if (it == restored_.end()) row[0] = 1.0;
      else {
        const std::vector<double> &c = in_setup_ ? it->second.applied : it->second.columns;
        for (int k = 0; k < columns_; ++k) row[k] = c[k];
      }
      continue;
    }
    const long g = grain_of(atom->tag[i]);
    if (g < 0) { row[0] = 1.0; continue; }
    row[0] = coupling_.porosity[g];
    const isph::Vec3 *fields[4] = {&coupling_.drag[g], &coupling_.buoyancy[g],
                                   &coupling_.fluid_velocity[g], &coupling_.hydraulic_gradient[g]};
    for (int v = 0; v < 4; ++v)
      for (int a = 0; a < 3; ++a) row[1 + 3 * v + a] = (*fields[v])[a];
    row[13] = coupling_.piezo_head[g];
  }
}

std::string FixIsphPorous::effect() const {
  std::string line = "grains: group " + std::string(group->names[igroup]) +
                     " (porosity Eq. (32)-(34), (45); drag Eq. (9)-(12), (43)-(44); buoyancy Eq. (38); exchange " +
                     (options_.exchange == isph::GrainExchange::pairwise ? "pairwise" : "paper") + ")";
  if (options_.porosity_floor > 0.0) line += ", porosity floor " + std::to_string(options_.porosity_floor);
  if (options_.solid_scale != 1.0) line += ", solid scale " + std::to_string(options_.solid_scale);
  if (options_.porosity_rate) line += ", porosity rate d(eps)/dt in the PPE (grains' response implicit)";
  if (fluid_) { // the resistance's coefficients are the fluid's (Eq. (7)-(8) in Eq. (9))
    const auto &s = fluid_->solver().settings();
    char coefficients[64];
    std::snprintf(coefficients, sizeof coefficients, ", alpha %g, beta %g", s.alpha, s.beta);
    line += coefficients;
  }
  return line;
}

double FixIsphPorous::compute_vector(int n) {
  const isph::Vec3 &drag = coupling_.total_drag, &buoyancy = coupling_.total_buoyancy;
  switch (n + 1) {
  case g_drag_x: return drag.x;
  case g_drag_y: return drag.y;
  case g_drag_z: return drag.z;
  case g_buoyancy_x: return buoyancy.x;
  case g_buoyancy_y: return buoyancy.y;
  case g_buoyancy_z: return buoyancy.z;
  case g_imbalance: return isph::norm(drag + coupling_.reaction);
  case g_imbalance_relative: {
    const double total = isph::norm(drag);
    return total > 0.0 ? isph::norm(drag + coupling_.reaction) / total : 0.0;
  }
  default: return 0.0;
  }
}

double FixIsphPorous::memory_usage() { return static_cast<double>(nmax_) * columns_ * sizeof(double); }

} // namespace isphdem
