#include "fix_terzaghi_density.h"

#include "atom_exchange.h"
#include "restart_buffer.h"

#include "fix_isph_fluid.h"
#include "fix_isph_porous.h"

#include "isph/fluid_solver.h"
#include "isph/neighbours.h"

#include "atom.h"
#include "comm.h"
#include "domain.h"
#include "error.h"
#include "fix_multisphere.h"
#include "group.h"
#include "memory.h"
#include "modify.h"
#include "update.h"

#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>

using namespace LAMMPS_NS;

namespace isphdem {

namespace {

constexpr double pi = 3.14159265358979323846;
const char *const prefix = "fix terzaghi/density: ";

// Thermo outputs f_ID[1..8].
enum Global {
  g_piping = 1,     // spheres in Omega_m^piping after the last fluid step
  g_mass_lost,      // sum over spheres of V_s (rho_s0 - rho_s), since the start
  g_first_time,     // simulation time of the first piping (-1 before)
  g_first_x, g_first_y, g_first_z, // where it happened (the most critical sphere of that step)
  g_ever_piped,     // spheres that have piped at least once
  g_margin,         // max over wet spheres of (-i_s . n_s) / i_c: piping where it reaches 1
  g_count = g_margin
};

// Per-atom columns f_ID[1..12].
enum Column {
  c_gradient = 0, // i_s (3), Eq. (58)
  c_normal = 3,   // n_s (3) used in Eq. (61)
  c_outflow = 6,  // -i_s . n_s
  c_critical,     // i_c, Eq. (59)
  c_piping,       // 1 when Eq. (61) holds after the last fluid step
  c_density,      // rho_s
  c_has_piped,    // 1 once the sphere has piped
  c_packing,      // eps_s of Eq. (64): the grains' porosity without isph/porous's floor
};

double sphere_volume(double r) { return 4.0 / 3.0 * pi * r * r * r; }

// "value" as a number, or nothing.
bool parse_number(const std::string &text, double &out) {
  char *end = nullptr;
  out = std::strtod(text.c_str(), &end);
  return end != text.c_str() && *end == '\0' && std::isfinite(out);
}

} // namespace

const std::vector<FixTerzaghiDensity::KeywordDoc> &FixTerzaghiDensity::keyword_table() {
  static const std::vector<KeywordDoc> table = {
      {"Gs", "value", "rho_s0 / rho_f of each sphere",
       "specific gravity G_s of the grains in Eq. (59), > 1"},
      {"rho_min", "value", "1.1 rho_f",
       "density of a piped sphere at eps_s >= eps_susp, Eq. (64) (density; paper: 1.1 g/cm3)"},
      {"eps_ave", "value", "0.493",
       "porosity below which a piped sphere keeps rho_s0, Eq. (64) (the bed's mean); 0 < eps_ave < eps_susp"},
      {"eps_susp", "value", "0.80",
       "porosity above which a piped sphere has rho_min, Eq. (64); eps_ave < eps_susp <= 1"},
      {"porous", "fix-ID", "the only isph/porous", "the fix isph/porous whose spheres may pipe"},
      {"sign", "outward|absolute", "outward",
       "Eq. (61): -i_s.n_s >= i_c (seepage out of the bed) or |i_s.n_s| >= i_c (as printed)"},
      {"resultant", "value", "0.15",
       "Eq. (62) normal defined where |sum V grad W| / sum V |grad W| >= value, else up; [0, 1]"},
  };
  return table;
}

FixTerzaghiDensity::FixTerzaghiDensity(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg) {
  auto fail = [&](const std::string &message) {
    error->all(FLERR, (std::string(prefix) + message).c_str());
  };
  for (int k = 3; k < narg; ++k) {
    const std::string key = arg[k];
    const KeywordDoc *doc = nullptr;
    for (const auto &d : keyword_table())
      if (key == d.name) doc = &d;
    if (!doc) {
      std::string known;
      for (const auto &d : keyword_table()) known += std::string(" ") + d.name;
      fail("unknown keyword '" + key + "' (known:" + known + ")");
    }
    if (k + 1 >= narg) fail("keyword '" + key + "' expects " + doc->form);
    const std::string text = arg[++k];
    double x = 0.0;
    auto number = [&](bool ok, const char *range) {
      if (!ok) fail("keyword '" + key + "' expects a number " + range + ", got '" + text + "'");
      return x;
    };
    if (key == "Gs") {
      gs_ = number(parse_number(text, x) && x > 1.0, "> 1");
    } else if (key == "rho_min") {
      rho_min_ = number(parse_number(text, x) && x > 0.0, "> 0");
    } else if (key == "eps_ave") {
      eps_ave_ = number(parse_number(text, x) && x > 0.0 && x < 1.0, "in (0, 1)");
    } else if (key == "eps_susp") {
      eps_susp_ = number(parse_number(text, x) && x > 0.0 && x <= 1.0, "in (0, 1]");
    } else if (key == "porous") {
      porous_id_ = text;
    } else if (key == "sign") {
      if (text == "outward") sign_ = isph::PipingSign::outward;
      else if (text == "absolute") sign_ = isph::PipingSign::absolute;
      else fail("keyword 'sign' expects outward|absolute, got '" + text + "'");
    } else if (key == "resultant") {
      min_resultant_ = number(parse_number(text, x) && x >= 0.0 && x <= 1.0, "in [0, 1]");
    }
  }
  if (!(eps_ave_ < eps_susp_)) { // Eq. (64) needs a non-empty band
    char message[160];
    std::snprintf(message, sizeof message, "eps_ave (%g) must be below eps_susp (%g), Eq. (64)",
                  eps_ave_, eps_susp_);
    fail(message);
  }
  if (!atom->radius_flag || !atom->rmass_flag || !atom->density_flag)
    fail("the spheres need a radius, a mass and a density (atom_style granular or sphere)");
  vector_flag = 1;
  size_vector = g_count;
  global_freq = 1;
  extvector = 0;
  peratom_flag = 1;
  size_peratom_cols = columns_;
  peratom_freq = 1;
  restart_global = 1;
}

FixTerzaghiDensity::~FixTerzaghiDensity() {
  leave_fluid(lmp, fluid_, fluid_id_, this);
  memory->destroy(array_atom);
}

int FixTerzaghiDensity::setmask() { return FixConst::END_OF_STEP; }

void FixTerzaghiDensity::resolve_porous() {
  porous_ = nullptr;
  int count = 0;
  for (int f = 0; f < modify->nfix; ++f) {
    if (std::strcmp(modify->fix[f]->style, "isph/porous") != 0) continue;
    if (!porous_id_.empty() && porous_id_ != modify->fix[f]->id) continue;
    porous_ = static_cast<FixIsphPorous *>(modify->fix[f]);
    ++count;
  }
  const std::string p = prefix;
  if (count == 0)
    error->all(FLERR, (p + (porous_id_.empty()
                                ? "needs a fix isph/porous (the spheres that may pipe) defined "
                                  "before the run"
                                : "no fix isph/porous with ID '" + porous_id_ + "'"))
                          .c_str());
  if (count > 1)
    error->all(FLERR, (p + "several fix isph/porous: name one with 'porous ID'").c_str());
}

// A rigid body's mass is its own (fix rigid, fix multisphere keep body masses and inertia):
// changing its atoms' rmass would leave it inconsistent, so such atoms are refused.
void FixTerzaghiDensity::check_rigid_bodies() {
  for (int f = 0; f < modify->nfix; ++f) {
    Fix *other = modify->fix[f];
    const bool multisphere = std::strncmp(other->style, "multisphere", 11) == 0;
    if (!(other->rigid_flag || multisphere || std::strncmp(other->style, "rigid", 5) == 0))
      continue;
    long mine = 0;
    for (int i = 0; i < atom->nlocal; ++i) {
      if (!(atom->mask[i] & groupbit) || !(atom->mask[i] & other->groupbit)) continue;
      if (multisphere && static_cast<FixMultisphere *>(other)->belongs_to(i) < 0) continue;
      ++mine;
    }
    long total = 0;
    MPI_Allreduce(&mine, &total, 1, MPI_LONG, MPI_SUM, world);
    if (total > 0)
      error->all(FLERR, (std::string(prefix) + std::to_string(total) + " atom(s) of group '" +
                         group->names[igroup] + "' belong to rigid bodies of fix " + other->id +
                         " (" + other->style + "), whose mass would not follow the density: "
                         "leave them out of the group")
                            .c_str());
  }
}

void FixTerzaghiDensity::init() {
  resolve_porous();
  fluid_ = join_fluid(lmp, porous_->fluid_id(), "terzaghi/density", this, &fluid_id_);
  const auto &s = fluid_->solver().settings();
  rho_f_ = s.density;
  if (!(isph::norm(s.gravity) > 0.0))
    error->all(FLERR, (std::string(prefix) + "the fluid has no gravity: Eq. (56)-(61) need the "
                                             "direction up = -g/|g|")
                          .c_str());
  if (rho_min_ == 0.0) rho_min_ = 1.1 * rho_f_; // default: the paper's 1.1 g/cm3 in water of 1
  // Every sphere of the group must be a sphere of the porous fix.
  long outside = 0;
  for (int i = 0; i < atom->nlocal; ++i)
    if ((atom->mask[i] & groupbit) && !(atom->mask[i] & porous_->groupbit)) ++outside;
  long total = 0;
  MPI_Allreduce(&outside, &total, 1, MPI_LONG, MPI_SUM, world);
  if (total > 0)
    error->all(FLERR, (std::string(prefix) + std::to_string(total) + " atom(s) of group '" +
                       group->names[igroup] + "' are not in the group of fix isph/porous " +
                       porous_->id)
                          .c_str());
  check_rigid_bodies();
}

void FixTerzaghiDensity::setup(int) {
  // Record rho_s0 of the spheres (first run) and check the settings against them.
  const GroupAtoms all = gather_group(lmp, porous_->groupbit, groupbit);
  for (std::size_t k = 0; k < all.size(); ++k) {
    if (!all.in_subgroup[k] || spheres_.count(all.tag[k])) continue;
    Sphere s;
    s.rho0 = all.density[k];
    s.state.density = s.rho0;
    spheres_[all.tag[k]] = s;
  }
  for (std::size_t k = 0; k < all.size(); ++k) { // by atom ID: the lowest offender is named
    if (!all.in_subgroup[k]) continue;
    const int tag = all.tag[k];
    const double rho0 = spheres_[tag].rho0;
    char message[320];
    if (!(rho_min_ < rho0)) {
      std::snprintf(message, sizeof message,
                    "%srho_min %g must be below the initial density %g of atom %d (Eq. (64) "
                    "only lowers the density)",
                    prefix, rho_min_, rho0, tag);
      error->all(FLERR, message);
    }
    if (gs_ == 0.0 && !(rho0 > rho_f_)) {
      std::snprintf(message, sizeof message,
                    "%satom %d is not heavier than the fluid (density %g, rho_f %g): G_s = "
                    "rho_s0/rho_f must be > 1; set 'Gs'",
                    prefix, tag, rho0, rho_f_);
      error->all(FLERR, message);
    }
  }
  if (!reported_) report_settings();
  reported_ = true;
  refresh_atom_array();
}

void FixTerzaghiDensity::report_settings() {
  const auto &s = fluid_->solver().settings();
  const isph::Vec3 up = s.gravity * (-1.0 / isph::norm(s.gravity));
  double rho0_lo = 0.0, rho0_hi = 0.0;
  bool first = true;
  for (const auto &entry : spheres_) {
    const double r = entry.second.rho0;
    rho0_lo = first ? r : std::min(rho0_lo, r);
    rho0_hi = first ? r : std::max(rho0_hi, r);
    first = false;
  }
  std::ostringstream out;
  out << "fix terzaghi/density resolved settings:\n"
      << "  spheres: " << spheres_.size() << " of fix isph/porous " << porous_->id
      << ", rho_s0 " << rho0_lo << (rho0_hi > rho0_lo ? " .. " + std::to_string(rho0_hi) : "")
      << ", rho_f " << rho_f_ << "\n"
      << "  G_s " << (gs_ > 0.0 ? std::to_string(gs_) : std::string("rho_s0/rho_f per sphere"))
      << "; i_c = (G_s - 1)/(1 + e) at eps_s, Eq. (59)";
  if (!spheres_.empty()) {
    const double gs = gs_ > 0.0 ? gs_ : rho0_lo / rho_f_;
    out << " (" << isph::critical_gradient(gs, eps_ave_) << " at eps_s = eps_ave)";
  }
  out << "\n"
      << "  piping test Eq. (61) " << (sign_ == isph::PipingSign::outward ? "outward" : "absolute")
      << ", normal Eq. (62) with h " << s.h() << " where the resultant >= " << min_resultant_
      << ", else up = (" << up.x << ", " << up.y << ", " << up.z << ")\n"
      << "  density Eq. (64): rho_min " << rho_min_ << ", eps_ave " << eps_ave_ << ", eps_susp "
      << eps_susp_ << "\n";
  if (comm->me == 0) print_to_screen_and_log(lmp, out.str());
}

// Layout: [totals (10 values)] then per sphere, by atom ID, [tag, rho_s0, piping, has piped,
// density, i_s (3), n_s (3), -i_s.n_s, i_c] (13 values).
namespace {
constexpr std::size_t kTotals = 10, kPerSphere = 13;
}

void FixTerzaghiDensity::write_restart(FILE *fp) {
  std::vector<int> tags;
  for (const auto &entry : spheres_) tags.push_back(entry.first);
  std::sort(tags.begin(), tags.end());
  std::vector<double> list = {static_cast<double>(tags.size()), static_cast<double>(piping_),
                              static_cast<double>(ever_piped_), mass_lost_, margin_,
                              first_seen_ ? 1.0 : 0.0, first_time_, first_position_.x,
                              first_position_.y, first_position_.z};
  for (int tag : tags) {
    const Sphere &s = spheres_.at(tag);
    const double values[kPerSphere] = {static_cast<double>(tag), s.rho0, s.state.piping ? 1.0 : 0.0,
                                       s.state.has_piped ? 1.0 : 0.0, s.state.density,
                                       s.gradient.x, s.gradient.y, s.gradient.z,
                                       s.normal.x, s.normal.y, s.normal.z, s.outflow, s.critical};
    list.insert(list.end(), values, values + kPerSphere);
  }
  write_restart_values(fp, comm->me, list);
}

void FixTerzaghiDensity::restart(char *buf) {
  const double *list = restart_values(buf);
  const std::size_t n = static_cast<std::size_t>(list[0]);
  piping_ = static_cast<long>(list[1]);
  ever_piped_ = static_cast<long>(list[2]);
  mass_lost_ = list[3];
  margin_ = list[4];
  first_seen_ = list[5] != 0.0;
  first_time_ = list[6];
  first_position_ = isph::Vec3(list[7], list[8], list[9]);
  spheres_.clear();
  for (std::size_t k = 0; k < n; ++k) {
    const double *v = list + kTotals + k * kPerSphere;
    Sphere s;
    s.rho0 = v[1];
    s.state.piping = v[2] != 0.0;
    s.state.has_piped = v[3] != 0.0;
    s.state.density = v[4];
    s.gradient = isph::Vec3(v[5], v[6], v[7]);
    s.normal = isph::Vec3(v[8], v[9], v[10]);
    s.outflow = v[11];
    s.critical = v[12];
    spheres_[static_cast<int>(v[0])] = s;
  }
}

void FixTerzaghiDensity::before_fluid_step(isph::FluidSolver &) {}

// Eq. (62)-(63) for the real spheres (the first all.size() of `position`, the rest their
// periodic images), in one pass over the pairs. On several ranks each computes the normals of
// the spheres LIGGGHTS gave it (its local atoms), from them and every point within r_e of their
// bounding box, and one sum hands every rank all normals: the pass costs each rank about its
// share of the pairs instead of all of them (0.09 s a step for the 20 000 spheres of
// the breakwater at r0 = 1 cm on one rank, r_e = 4.8 d).
std::vector<isph::SurfaceNormal> FixTerzaghiDensity::shared_surface_normals(
    const GroupAtoms &all, const std::vector<isph::Vec3> &position, const std::vector<double> &volume,
    const std::vector<bool> &was_piping, const isph::CubicSplineKernel &w) const {
  const std::size_t n = all.size();
  if (comm->nprocs == 1) return isph::surface_normals(position, volume, was_piping, w, min_resultant_, n);
  std::vector<char> mine(n, 0);
  for (int i = 0; i < atom->nlocal; ++i) {
    const auto it = all.index_of_tag.find(atom->tag[i]);
    if (it != all.index_of_tag.end()) mine[it->second] = 1;
  }
  // This rank's spheres first, then the other points within r_e of their bounding box.
  isph::Vec3 lo(1e300, 1e300, 1e300), hi(-1e300, -1e300, -1e300);
  std::vector<std::size_t> subset;
  for (std::size_t k = 0; k < n; ++k) {
    if (!mine[k]) continue;
    subset.push_back(k);
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], position[k][a]);
      hi[a] = std::max(hi[a], position[k][a]);
    }
  }
  const std::size_t own = subset.size();
  const double re = w.support();
  for (std::size_t k = 0; k < position.size() && own > 0; ++k) {
    if (k < n && mine[k]) continue;
    bool near = true;
    for (int a = 0; a < 3; ++a) near = near && position[k][a] > lo[a] - re && position[k][a] < hi[a] + re;
    if (near) subset.push_back(k);
  }
  std::vector<isph::Vec3> x(subset.size());
  std::vector<double> v(subset.size());
  std::vector<bool> piped(subset.size());
  for (std::size_t m = 0; m < subset.size(); ++m) {
    x[m] = position[subset[m]];
    v[m] = volume[subset[m]];
    piped[m] = was_piping[subset[m]];
  }
  const std::vector<isph::SurfaceNormal> part = isph::surface_normals(x, v, piped, w, min_resultant_, own);
  std::vector<double> packed(5 * n, 0.0); // normal, defined, resultant of each real sphere
  for (std::size_t m = 0; m < own; ++m) {
    double *row = &packed[5 * subset[m]];
    for (int a = 0; a < 3; ++a) row[a] = part[m].normal[a];
    row[3] = part[m].defined ? 1.0 : 0.0;
    row[4] = part[m].resultant;
  }
  MPI_Allreduce(MPI_IN_PLACE, packed.data(), static_cast<int>(packed.size()), MPI_DOUBLE, MPI_SUM, world);
  std::vector<isph::SurfaceNormal> normals(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double *row = &packed[5 * k];
    normals[k].normal = isph::Vec3(row[0], row[1], row[2]);
    normals[k].defined = row[3] > 0.5;
    normals[k].resultant = row[4];
  }
  return normals;
}

// Call order: the fluid fix calls before_fluid_step of every coupler, steps, then
// after_fluid_step of every coupler, in the order they joined. This fix reads this step's
// i_s and eps_s from the solver itself (grain_coupling()), not from fix isph/porous's copy, so it
// sees this step's values whether it runs before or after the porous fix. The grains there are
// the porous fix's group sorted by atom ID, gathered at this same DEM step (no atom has moved
// since), which is the order gather_group() returns.
void FixTerzaghiDensity::after_fluid_step(isph::FluidSolver &solver, double) {
  const isph::GrainCoupling &c = solver.grain_coupling();
  const GroupAtoms all = gather_group(lmp, porous_->groupbit, groupbit);
  const std::size_t n = all.size();
  if (c.porosity.size() != n || c.hydraulic_gradient.size() != n)
    throw std::runtime_error(std::string(prefix) + "the fluid holds " +
                             std::to_string(c.porosity.size()) + " grains, fix isph/porous " +
                             porous_->id + " " + std::to_string(n) + " spheres");
  for (std::size_t k = 0; k < n; ++k) { // spheres inserted since: rho_s0 is their density now
    if (!all.in_subgroup[k] || spheres_.count(all.tag[k])) continue;
    if (!(rho_min_ < all.density[k]))
      throw std::runtime_error(std::string(prefix) + "rho_min must be below the density of atom " +
                               std::to_string(all.tag[k]));
    Sphere s;
    s.rho0 = all.density[k];
    s.state.density = s.rho0;
    spheres_[all.tag[k]] = s;
  }

  // The spheres plus their periodic images within r_e of the box (Eq. (62) takes x_j - x_i as
  // given), with each one's volume and its piping flag from the start of the step (Eq. 63).
  const isph::CubicSplineKernel &w = solver.kernel();
  const double re = w.support();
  std::vector<isph::Vec3> position(all.position);
  std::vector<double> volume(n);
  std::vector<bool> was_piping(n, false);
  for (std::size_t k = 0; k < n; ++k) {
    volume[k] = sphere_volume(all.radius[k]);
    if (all.in_subgroup[k]) was_piping[k] = spheres_[all.tag[k]].state.piping;
  }
  const int periodic[3] = {domain->xperiodic, domain->yperiodic, domain->zperiodic};
  for (int sx = -1; sx <= 1; ++sx)
    for (int sy = -1; sy <= 1; ++sy)
      for (int sz = -1; sz <= 1; ++sz) {
        const int shift[3] = {sx, sy, sz};
        bool skip = sx == 0 && sy == 0 && sz == 0;
        for (int a = 0; a < 3; ++a) skip = skip || (shift[a] != 0 && !periodic[a]);
        if (skip) continue;
        for (std::size_t k = 0; k < n; ++k) {
          isph::Vec3 x = all.position[k];
          bool near = true;
          for (int a = 0; a < 3; ++a) {
            x[a] += shift[a] * domain->prd[a];
            if (shift[a] != 0)
              near = near && x[a] > domain->boxlo[a] - re && x[a] < domain->boxhi[a] + re;
          }
          if (!near) continue;
          position.push_back(x);
          volume.push_back(volume[k]);
          was_piping.push_back(was_piping[k]);
        }
      }
  const std::vector<isph::SurfaceNormal> normals = shared_surface_normals(all, position, volume, was_piping, w);

  const auto &s = solver.settings();
  const isph::Vec3 up = s.gravity * (-1.0 / isph::norm(s.gravity));
  long piping = 0, ever = 0;
  long newly = 0;
  double margin = 0.0;
  double worst = -1.0;
  std::size_t worst_k = 0;
  for (std::size_t k = 0; k < n; ++k) {
    if (!all.in_subgroup[k]) continue;
    Sphere &sp = spheres_[all.tag[k]];
    const double eps = c.porosity[k];
    sp.packing = c.packing_porosity[k];
    sp.gradient = c.hydraulic_gradient[k]; // Eq. (58)
    const isph::SurfaceNormal &sn = normals[k];
    sp.normal = sn.defined ? sn.normal : up; // Eq. (62); inside the bed Eq. (60)
    sp.outflow = -isph::dot(sp.gradient, sp.normal);
    const bool wet = eps < 1.0; // no water reaches the sphere: no seepage, no test
    const double gs = gs_ > 0.0 ? gs_ : sp.rho0 / rho_f_;
    sp.critical = wet ? isph::critical_gradient(gs, eps) : 0.0; // Eq. (59)
    sp.state.piping = wet && isph::piping_criterion(sp.gradient, sp.normal, sp.critical, sign_);
    if (wet) {
      const double compared =
          sign_ == isph::PipingSign::absolute ? std::abs(sp.outflow) : sp.outflow;
      margin = std::max(margin, compared / sp.critical);
    }
    if (sp.state.piping && !sp.state.has_piped) {
      sp.state.has_piped = true;
      ++newly;
      const double ratio = std::abs(sp.outflow) / sp.critical;
      if (ratio > worst) {
        worst = ratio;
        worst_k = k;
      }
    }
    if (sp.state.has_piped) {
      // Eq. (64) reads the packing's own porosity, the kernel average of 1 - sum V_s W without
      // isph/porous's floor: the law says how far the sphere's packing has loosened beyond the
      // bed's mean eps_ave. The floored eps_s is the fluid's permeability (the paper floors it
      // because packed spheres give a lower porosity than the rubble); with a floor above
      // eps_ave (the breakwater's dense mound, 0.39, floored at 0.493) every piped sphere would
      // read eps_ave or more whatever its packing, and with the floor at eps_ave none under
      // the caisson could ever lose mass.
      const isph::PipingDensityLaw law{sp.rho0, rho_min_, eps_ave_, eps_susp_};
      const double rho = std::min(sp.state.density, isph::piped_density(law, sp.packing));
      mass_lost_ += volume[k] * (sp.state.density - rho);
      sp.state.density = rho;
      ++ever;
    }
    if (sp.state.piping) ++piping;
  }
  piping_ = piping;
  ever_piped_ = ever;
  margin_ = margin;
  if (newly > 0 && !first_seen_) {
    first_seen_ = true;
    first_time_ = update->get_cur_time();
    first_position_ = all.position[worst_k];
    const Sphere &sp = spheres_[all.tag[worst_k]];
    char message[512];
    std::snprintf(message, sizeof message,
                  "fix terzaghi/density: first piping at time %g (step " BIGINT_FORMAT
                  "): %ld sphere(s); most critical atom %d at %g %g %g: -i_s.n_s = %g, i_c = %g, "
                  "eps_s = %g\n",
                  first_time_, update->ntimestep, newly, all.tag[worst_k], first_position_.x,
                  first_position_.y, first_position_.z, sp.outflow, sp.critical,
                  c.porosity[worst_k]);
    if (comm->me == 0) print_to_screen_and_log(lmp, message);
  }
  write_atoms();
  refresh_atom_array();
}

// Density and mass of the piped spheres, on owned AND ghost atoms: LIGGGHTS forwards only
// positions (and velocities) to ghosts every step, their rmass only when it rebuilds the
// neighbour lists, and the pair style reads the ghost's rmass for the contact's effective mass.
void FixTerzaghiDensity::write_atoms() {
  const int total = atom->nlocal + atom->nghost;
  for (int i = 0; i < total; ++i) {
    if (!(atom->mask[i] & groupbit)) continue;
    const auto it = spheres_.find(atom->tag[i]);
    if (it == spheres_.end() || !it->second.state.has_piped) continue;
    atom->density[i] = it->second.state.density;
    atom->rmass[i] = it->second.state.density * sphere_volume(atom->radius[i]);
  }
}

// The per-atom array follows the atoms (they migrate and get sorted between fluid steps).
void FixTerzaghiDensity::end_of_step() { refresh_atom_array(); }

void FixTerzaghiDensity::refresh_atom_array() {
  if (atom->nmax > nmax_) {
    nmax_ = atom->nmax;
    memory->destroy(array_atom);
    memory->create(array_atom, nmax_, columns_, "terzaghi/density:array_atom");
  }
  for (int i = 0; i < atom->nlocal; ++i) {
    double *row = array_atom[i];
    for (int col = 0; col < columns_; ++col) row[col] = 0.0;
    if (!(atom->mask[i] & groupbit)) continue;
    const auto it = spheres_.find(atom->tag[i]);
    if (it == spheres_.end()) continue;
    const Sphere &sp = it->second;
    for (int a = 0; a < 3; ++a) {
      row[c_gradient + a] = sp.gradient[a];
      row[c_normal + a] = sp.normal[a];
    }
    row[c_outflow] = sp.outflow;
    row[c_critical] = sp.critical;
    row[c_piping] = sp.state.piping ? 1.0 : 0.0;
    row[c_density] = sp.state.density;
    row[c_has_piped] = sp.state.has_piped ? 1.0 : 0.0;
    row[c_packing] = sp.packing;
  }
}

std::string FixTerzaghiDensity::effect() const {
  return "piping: terzaghi/density on group " + std::string(group->names[igroup]) +
         " (critical hydraulic gradient Eq. (59)-(63), density Eq. (64))";
}

double FixTerzaghiDensity::compute_vector(int n) {
  switch (n + 1) {
  case g_piping: return static_cast<double>(piping_);
  case g_mass_lost: return mass_lost_;
  case g_first_time: return first_time_;
  case g_first_x: return first_position_.x;
  case g_first_y: return first_position_.y;
  case g_first_z: return first_position_.z;
  case g_ever_piped: return static_cast<double>(ever_piped_);
  case g_margin: return margin_;
  default: return 0.0;
  }
}

double FixTerzaghiDensity::memory_usage() {
  return static_cast<double>(nmax_) * columns_ * sizeof(double) +
         static_cast<double>(spheres_.size()) * (sizeof(Sphere) + sizeof(int));
}

} // namespace isphdem
