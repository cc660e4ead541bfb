#include "fix_isph_fluid.h"

#include "atom_exchange.h"
#include "fluid_decomposition.h"

#include "isph/checkpoint.h"
#include "isph/distributed_solver.h"
#include "isph/fluid_solver.h"
#include "isph/output.h"
#include "isph/probes.h"

#include "comm.h"
#include "domain.h"
#include "error.h"
#include "fix.h"
#include "modify.h"
#include "region.h"
#include "update.h"
#include "write_restart.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

using namespace LAMMPS_NS;

namespace isphdem {

namespace {

// Thermo outputs f_ID[1..N], in this order.
enum Global {
  g_fluid_particles = 1,
  g_volume,
  g_kinetic_energy,
  g_max_speed,
  g_ppe_iterations,
  g_ppe_residual,
  g_fluid_time,
  g_density_error,
  g_steps_per_second, // fluid steps per wall-clock second since the last call
  g_time_left,        // estimated wall-clock seconds to the end of the current run
  g_count = g_time_left
};

const char *face_names[6] = {"xlo", "xhi", "ylo", "yhi", "zlo", "zhi"};

} // namespace

const std::vector<FixIsphFluid::KeywordDoc> &FixIsphFluid::keyword_table() {
  static const std::vector<KeywordDoc> table = {
      {"spacing", "r0", "required", "initial particle distance r0 (length)"},
      {"rho", "value", "required", "fluid density rho_f (mass/length^3)"},
      {"nu", "value", "required", "kinematic viscosity nu_f (length^2/time)"},
      {"gravity", "gx gy gz", "required", "gravitational acceleration g (length/time^2)"},
      {"mean_pressure_gradient", "Gx Gy Gz", "0 0 0",
       "mean pressure gradient along periodic axes (pressure/length): p = p' + G.x, body force g - G/rho"},
      {"fill", "region-ID ...", "required", "LIGGGHTS regions filled with water at start"},
      {"porous", "region-ID porosity eps d50 D", "none",
       "fixed porous zone (repeatable): porosity eps, mean grain diameter D50 (length)"},
      {"alpha", "value", "150", "coefficient of the linear resistance, Eq. (7)"},
      {"beta", "value", "0.5", "coefficient of the non-linear resistance, Eq. (8)"},
      {"porosity_min", "value", "0.2", "floor of the porosity computed by Eq. (32)"},
      {"turbulence", "none|smagorinsky Cs C", "none",
       "eddy viscosity of Eq. (5): nu_T = (Cs r0)^2 |S| (Smagorinsky; Cs 0 turns it off), or none (nu_T = 0)"},
      {"head_datum", "z", "0", "height (along -g) where the piezo head Eq. (56) is zero"},
      {"every", "N", "1", "one fluid step every N DEM steps: dt_ISPH = N dt"},
      {"gamma", "value", "0.01", "relaxation coefficient of the stabilized PPE, Eq. (31)"},
      {"smoothing", "h/r0", "1.2", "smoothing length h in units of r0; r_e = 2h"},
      {"wall", "face ...", "none", "box faces (xlo xhi ylo yhi zlo zhi) carrying wall layers"},
      {"wall_condition", "noslip|slip", "noslip", "velocity condition of walls (viscous term)"},
      {"wall_layers", "N", "ceil(r_e/r0)", "layers of wall particles outside each wall face"},
      {"solid", "region-ID ...", "none", "regions turned into fixed wall particles (obstacles)"},
      {"free_surface", "ratio", "0.95", "density ratio below which p = 0 (free surface)"},
      {"unsaturated", "ratio", "0",
       "in porous zones, water below this density ratio next to a free-surface particle gets p = 0 too; 0: off"},
      {"porous_surface", "local|connected", "local",
       "in porous zones, the density test's free-surface particles: as found (local), or only where their group of free-surface particles reaches open water or holds half a kernel's worth (connected)"},
      {"pressure_gradient", "corrected|symmetric|difference", "corrected",
       "pressure gradient of the corrector (symmetric is the paper's Eq. (29))"},
      {"gradient_correction", "auto|all|surface|cut", "auto",
       "with the corrected gradient: at every particle (all), or Eq. (29) plus the corrected normal part at the free surface (surface), and also where the support is cut off (cut: |grad C| above half a lattice surface's); auto: all in 3-d, surface in 2-d"},
      {"shifting", "A", "2", "particle shifting coefficient (Skillen et al. 2013); 0: off"},
      {"closest_approach", "d/r0", "0",
       "water pairs closer than d r0 are set apart to it after the position update; 0: off"},
      {"ppe_solver", "isph-cg|isph-ssor|eigen-cg|eigen-ic|hypre-amg|default", "isph-ssor",
       "linear solver of the PPE (default: the library's, so a deck's variable need not repeat it)"},
      {"ppe_tol", "value", "1e-8", "relative residual of the PPE solve"},
      {"ppe_maxiter", "N", "1000", "iteration limit of the PPE solve"},
      {"ppe_check", "warn|error", "warn",
       "what to do when the PPE solve stops at ppe_maxiter above ppe_tol"},
      {"dt_check", "warn|error|off", "warn", "what to do when dt_ISPH exceeds the CFL/viscous limit"},
      {"cfl", "value", "0.25", "CFL number: dt_ISPH <= cfl h / max speed"},
      {"sort_every", "N", "10", "reorder particles by cell every N fluid steps (0: never)"},
      {"added_mass_every", "N", "1",
       "moving walls: estimate each block's added mass every N fluid steps (three more PPE solves), the last estimate kept in between"},
      {"level", "x0 x1 z", "none",
       "hold the water between x0 and x1 (full width, from the floor) at level z (repeatable)"},
      {"level_rate", "dz/dt zmax", "0", "the last level rises at dz/dt up to zmax (time from the start)"},
      {"level_damping", "tau", "none",
       "the last level zone is a sponge too: resistance c u, c = s^2 / tau, s from 0 at its edge facing the scene to 1 at the box's side"},
      {"probe", "x y z", "none", "pressure sensor at a point: 1 column, p (repeatable)"},
      {"piezometer", "x y z", "none", "piezometer at a point: 2 columns, p and piezo head Eq. (56) (repeatable)"},
      {"wave_gauge", "x", "none", "free-surface elevation at x over the whole width: 1 column (repeatable)"},
      {"outflow", "x", "none", "volume flux of water through the plane at x, along +x: 1 column (repeatable)"},
      {"probe_output", "every N file PATH", "none", "CSV of the sensor columns every N fluid steps"},
      {"progress", "N", "0", "print simulated time, fluid steps per second and the time left every N fluid steps (0: never)"},
      {"checkpoint", "every N file PATH", "none",
       "every N fluid steps write the fluid state and LIGGGHTS's restart into the folder PATH.<step>, then point the link PATH at it (N = 0: none)"},
      {"restart", "PATH", "none",
       "start from the fluid state of checkpoint PATH (after read_restart PATH/liggghts.restart); none: a fresh start"},
      {"output_every", "N", "0", "write HDF5/XDMF every N fluid steps (0: never)"},
      {"output_path", "dir", "isph_output", "folder of the fluid output"},
  };
  return table;
}

FixIsphFluid::FixIsphFluid(LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg) {
  vector_flag = 1;
  global_freq = 1;
  extvector = 0;

  isph::FluidSettings settings;
  parse(narg, arg, settings);
  // Sensor columns, in the script's order, then the level zones' levels.
  int counts[4] = {0, 0, 0, 0};
  for (const Sensor &sensor : sensors_) {
    const std::string k = std::to_string(++counts[static_cast<int>(sensor.type)]);
    switch (sensor.type) {
    case Sensor::Type::probe: sensor_columns_.push_back("probe" + k + "_p"); break;
    case Sensor::Type::piezometer:
      sensor_columns_.push_back("piezometer" + k + "_p");
      sensor_columns_.push_back("piezometer" + k + "_head");
      break;
    case Sensor::Type::wave_gauge: sensor_columns_.push_back("wave_gauge" + k + "_elevation"); break;
    case Sensor::Type::outflow: sensor_columns_.push_back("outflow" + k + "_flux"); break;
    }
  }
  for (std::size_t z = 0; z < settings.levels.size(); ++z)
    sensor_columns_.push_back("level" + std::to_string(z + 1));
  size_vector = g_count + static_cast<int>(sensor_columns_.size());
  if (counts[static_cast<int>(Sensor::Type::wave_gauge)] > 0) {
    const isph::Vec3 &g = settings.gravity;
    const bool down = settings.dimension == 2 ? (g.x == 0.0 && g.y < 0.0) : (g.x == 0.0 && g.y == 0.0 && g.z < 0.0);
    if (!down) error->all(FLERR, "fix isph/fluid: keyword 'wave_gauge' needs gravity along -y (2-d) or -z (3-d)");
  }
  std::string failure;
  try {
    solver_ = std::make_unique<isph::FluidSolver>(settings);
  } catch (const std::exception &e) {
    failure = std::string("fix isph/fluid: ") + e.what();
  }
  if (!failure.empty()) error->all(FLERR, failure.c_str());
  build_fluid(settings);
  if (!restart_path_.empty()) read_checkpoint();
}

// The first setup, once the coupling fixes have handed over their grains and walls: on several
// ranks the fluid is decomposed over LIGGGHTS's sub-domains (isph/PARALLEL.md), coupling
// included, unless the PPE solver is a serial one; then every rank holds and computes the whole
// fluid (replicated, identical results at any rank count), and the resolved settings say why.
void FixIsphFluid::choose_parallel_mode() {
  if (comm->nprocs == 1) return;
  const auto &s = solver_->settings();
  const auto names = isph::distributed_pressure_solver_names();
  std::string &why = replicated_reason_;
  if (std::find(names.begin(), names.end(), s.ppe_solver) == names.end())
    why = "PPE solver '" + s.ppe_solver + "' is serial (decomposed runs take hypre-amg, isph-cg or isph-ssor)";
  if (!why.empty()) return;
  std::string failure;
  try {
    solver_->decompose(fluid_decomposition(lmp, s.box));
  } catch (const std::exception &e) {
    failure = std::string("fix isph/fluid: ") + e.what();
  }
  if (!failure.empty()) error->all(FLERR, failure.c_str());
}

// Decomposed: every rank writes its owned particles into the same files (parallel HDF5);
// replicated: rank 0 writes the whole fluid.
void FixIsphFluid::open_output() {
  if (output_every_ == 0) return;
  const bool decomposed = solver_->decomposed();
  MPI_Comm comm_out = world;
  if (!decomposed) MPI_Comm_split(world, comm->me == 0 ? 0 : MPI_UNDEFINED, 0, &comm_out);
  if (!decomposed && comm->me != 0) return;
  std::string output_failure;
  try {
    output_ = std::make_unique<isph::OutputWriter>(output_path_, "fluid", comm_out);
    if (solver_->restored()) output_->adopt_steps(solver_->steps()); // the series so far
  } catch (const std::exception &e) {
    output_failure = std::string("fix isph/fluid: output_path: ") + e.what();
  }
  if (!output_failure.empty()) fail_one(output_failure);
}

FixIsphFluid::~FixIsphFluid() = default;

void FixIsphFluid::parse(int narg, char **arg, isph::FluidSettings &s) {
  const std::string prefix = "fix isph/fluid: ";
  auto fail = [&](const std::string &message) { error->all(FLERR, (prefix + message).c_str()); };
  auto number = [&](int k, const char *keyword) {
    if (k >= narg) fail(std::string("keyword '") + keyword + "' is missing its value");
    char *end = nullptr;
    const double v = std::strtod(arg[k], &end);
    if (end == arg[k] || *end != '\0')
      fail(std::string("keyword '") + keyword + "' expects a number, got '" + arg[k] + "'");
    return v;
  };
  auto integer = [&](int k, const char *keyword) {
    const double v = number(k, keyword);
    if (v != std::floor(v)) fail(std::string("keyword '") + keyword + "' expects an integer");
    return static_cast<int>(v);
  };
  auto word = [&](int k, const char *keyword) -> std::string {
    if (k >= narg) fail(std::string("keyword '") + keyword + "' is missing its value");
    return arg[k];
  };
  auto is_keyword = [&](const char *w) {
    for (const auto &row : keyword_table())
      if (std::strcmp(row.name, w) == 0) return true;
    return false;
  };
  // A list of words up to the next keyword.
  auto words = [&](int &k, const char *keyword) {
    std::vector<std::string> list;
    while (k < narg && !is_keyword(arg[k])) list.emplace_back(arg[k++]);
    if (list.empty()) fail(std::string("keyword '") + keyword + "' expects at least one value");
    return list;
  };

  // "keyword every N file PATH", N >= least
  auto every_file = [&](int &k, const std::string &keyword, int &every, std::string &path, int least) {
    if (k + 3 >= narg || std::strcmp(arg[k], "every") != 0 || std::strcmp(arg[k + 2], "file") != 0)
      fail("keyword '" + keyword + "' expects: " + keyword + " every N file PATH");
    every = integer(k + 1, keyword.c_str());
    if (every < least)
      fail("keyword '" + keyword + "' expects every N with N >= " + std::to_string(least));
    path = arg[k + 3];
    k += 4;
  };

  bool have_spacing = false, have_rho = false, have_nu = false, have_gravity = false;
  int k = 3;
  while (k < narg) {
    const std::string key = arg[k++];
    if (key == "spacing") { s.spacing = number(k++, "spacing"); have_spacing = true; }
    else if (key == "rho") { s.density = number(k++, "rho"); have_rho = true; }
    else if (key == "nu") { s.viscosity = number(k++, "nu"); have_nu = true; }
    else if (key == "mean_pressure_gradient") {
      s.mean_pressure_gradient = isph::Vec3(number(k, key.c_str()), number(k + 1, key.c_str()),
                                            number(k + 2, key.c_str()));
      k += 3;
    }
    else if (key == "gravity") {
      s.gravity = isph::Vec3(number(k, "gravity"), number(k + 1, "gravity"), number(k + 2, "gravity"));
      k += 3;
      have_gravity = true;
    }
    else if (key == "fill") fill_regions_ = words(k, "fill");
    else if (key == "solid") solid_regions_ = words(k, "solid");
    else if (key == "porous") {
      PorousZone zone{word(k, "porous"), 0.0, 0.0};
      if (k + 4 >= narg)
        fail("keyword 'porous' expects: porous region-ID porosity eps d50 D");
      if (std::strcmp(arg[k + 1], "porosity") != 0 || std::strcmp(arg[k + 3], "d50") != 0)
        fail("keyword 'porous' expects: porous region-ID porosity eps d50 D");
      zone.porosity = number(k + 2, "porous ... porosity");
      zone.d50 = number(k + 4, "porous ... d50");
      if (!(zone.porosity > 0.0 && zone.porosity < 1.0)) fail("keyword 'porous': porosity must be in (0, 1)");
      if (!(zone.d50 > 0.0)) fail("keyword 'porous': d50 must be > 0");
      porous_zones_.push_back(zone);
      k += 5;
    }
    else if (key == "alpha") s.alpha = number(k++, "alpha");
    else if (key == "beta") s.beta = number(k++, "beta");
    else if (key == "porosity_min") s.porosity_min = number(k++, "porosity_min");
    else if (key == "turbulence") {
      const std::string model = word(k++, "turbulence");
      if (model == "none") s.smagorinsky = 0.0;
      else if (model == "smagorinsky") {
        if (k + 1 >= narg || std::strcmp(arg[k], "Cs") != 0)
          fail("keyword 'turbulence smagorinsky' expects: turbulence smagorinsky Cs C");
        s.smagorinsky = number(k + 1, "turbulence smagorinsky Cs");
        if (!(s.smagorinsky >= 0.0)) fail("keyword 'turbulence smagorinsky': Cs must be >= 0 (0: no model)");
        k += 2;
      } else fail("keyword 'turbulence' expects none or smagorinsky, got '" + model + "'");
    }
    else if (key == "head_datum") s.head_datum = number(k++, "head_datum");
    else if (key == "every") {
      every_ = integer(k++, "every");
      if (every_ < 1) fail("keyword 'every' expects N >= 1");
    }
    else if (key == "gamma") s.gamma = number(k++, "gamma");
    else if (key == "smoothing") s.smoothing_ratio = number(k++, "smoothing");
    else if (key == "wall") {
      for (const auto &face : words(k, "wall")) {
        int f = -1;
        for (int i = 0; i < 6; ++i) if (face == face_names[i]) f = i;
        if (f < 0) fail("keyword 'wall' expects faces among xlo xhi ylo yhi zlo zhi, got '" + face + "'");
        s.wall[f] = true;
      }
    }
    else if (key == "wall_condition") {
      const std::string w = word(k++, "wall_condition");
      if (w == "noslip") s.no_slip = true;
      else if (w == "slip") s.no_slip = false;
      else fail("keyword 'wall_condition' expects noslip or slip, got '" + w + "'");
    }
    else if (key == "wall_layers") s.wall_layers = integer(k++, "wall_layers");
    else if (key == "free_surface") s.free_surface_ratio = number(k++, "free_surface");
    else if (key == "unsaturated") {
      s.unsaturated_ratio = number(k++, "unsaturated");
      if (!(s.unsaturated_ratio >= 0.0 && s.unsaturated_ratio < 1.0))
        fail("keyword 'unsaturated' expects 0 <= ratio < 1 (of eps rho_f)");
    }
    else if (key == "porous_surface") {
      const std::string w = word(k++, "porous_surface");
      if (w == "local") s.porous_surface_connected = false;
      else if (w == "connected") s.porous_surface_connected = true;
      else fail("keyword 'porous_surface' expects local or connected, got '" + w + "'");
    }
    else if (key == "pressure_gradient") {
      const std::string w = word(k++, "pressure_gradient");
      if (w == "corrected") s.pressure_gradient = isph::GradientForm::corrected;
      else if (w == "symmetric") s.pressure_gradient = isph::GradientForm::symmetric;
      else if (w == "difference") s.pressure_gradient = isph::GradientForm::difference;
      else fail("keyword 'pressure_gradient' expects corrected, symmetric or difference, got '" + w + "'");
    }
    else if (key == "ppe_check") {
      const std::string w = word(k++, "ppe_check");
      if (w == "warn") ppe_failure_is_error_ = false;
      else if (w == "error") ppe_failure_is_error_ = true;
      else fail("keyword 'ppe_check' expects warn or error, got '" + w + "'");
    }
    else if (key == "ppe_solver") {
      s.ppe_solver = word(k++, "ppe_solver");
      if (s.ppe_solver == "default") s.ppe_solver = isph::FluidSettings{}.ppe_solver;
      bool known = false;
      std::string valid;
      for (const auto &name : isph::pressure_solver_names()) {
        known = known || name == s.ppe_solver;
        valid += " " + name;
      }
      if (!known) fail("keyword 'ppe_solver' expects one of" + valid + " default, got '" + s.ppe_solver + "'");
    }
    else if (key == "gradient_correction") {
      const std::string w = word(k++, "gradient_correction");
      if (w == "auto") s.gradient_correction = isph::GradientCorrection::automatic;
      else if (w == "all") s.gradient_correction = isph::GradientCorrection::everywhere;
      else if (w == "surface") s.gradient_correction = isph::GradientCorrection::surface;
      else if (w == "cut") s.gradient_correction = isph::GradientCorrection::cut_off;
      else fail("keyword 'gradient_correction' expects auto, all, surface or cut, got '" + w + "'");
    }
    else if (key == "closest_approach") {
      s.closest_approach = number(k++, "closest_approach");
      if (!(s.closest_approach >= 0.0 && s.closest_approach < 1.0))
        fail("keyword 'closest_approach' expects 0 <= d/r0 < 1 (a lattice's pairs are r0 apart)");
    }
    else if (key == "shifting") {
      s.shifting = number(k++, "shifting");
      if (s.shifting < 0.0) fail("keyword 'shifting' expects A >= 0");
    }
    else if (key == "ppe_tol") s.ppe.tolerance = number(k++, "ppe_tol");
    else if (key == "ppe_maxiter") s.ppe.max_iterations = integer(k++, "ppe_maxiter");
    else if (key == "dt_check") {
      const std::string w = word(k++, "dt_check");
      if (w == "warn") s.dt_check = isph::TimeStepCheck::warn;
      else if (w == "error") s.dt_check = isph::TimeStepCheck::error;
      else if (w == "off") s.dt_check = isph::TimeStepCheck::off;
      else fail("keyword 'dt_check' expects warn, error or off, got '" + w + "'");
    }
    else if (key == "cfl") s.cfl = number(k++, "cfl");
    else if (key == "sort_every") s.sort_every = integer(k++, "sort_every");
    else if (key == "added_mass_every") {
      s.added_mass_every = integer(k++, "added_mass_every");
      if (s.added_mass_every < 1) fail("keyword 'added_mass_every' expects N >= 1");
    }
    else if (key == "level") {
      isph::LevelZone zone;
      zone.lo = number(k, "level");
      zone.hi = number(k + 1, "level");
      zone.level = number(k + 2, "level");
      zone.level_max = zone.level;
      s.levels.push_back(zone);
      k += 3;
    }
    else if (key == "level_rate") {
      if (s.levels.empty()) fail("keyword 'level_rate' must follow a 'level' keyword");
      s.levels.back().rate = number(k, "level_rate");
      s.levels.back().level_max = number(k + 1, "level_rate");
      k += 2;
    }
    else if (key == "level_damping") {
      if (s.levels.empty()) fail("keyword 'level_damping' must follow a 'level' keyword");
      s.levels.back().damping_time = number(k++, "level_damping");
      if (!(s.levels.back().damping_time > 0.0)) fail("keyword 'level_damping' expects a time > 0");
    }
    else if (key == "probe" || key == "piezometer") {
      const isph::Vec3 point(number(k, key.c_str()), number(k + 1, key.c_str()), number(k + 2, key.c_str()));
      sensors_.push_back({key == "probe" ? Sensor::Type::probe : Sensor::Type::piezometer, point});
      k += 3;
    }
    else if (key == "wave_gauge" || key == "outflow") {
      const double x = number(k++, key.c_str());
      if (x < domain->boxlo[0] || x > domain->boxhi[0])
        fail("keyword '" + key + "': x " + arg[k - 1] + " lies outside the box");
      sensors_.push_back({key == "wave_gauge" ? Sensor::Type::wave_gauge : Sensor::Type::outflow,
                          isph::Vec3(x, 0.0, 0.0)});
    }
    else if (key == "probe_output") every_file(k, "probe_output", probe_every_, probe_file_, 1);
    // every 0 and restart none are the defaults, so that a script can always write the keywords
    // with its own variables (the breakwater deck's checkpoint_every and restart).
    else if (key == "checkpoint") every_file(k, "checkpoint", checkpoint_every_, checkpoint_path_, 0);
    else if (key == "restart") {
      restart_path_ = word(k++, "restart");
      if (restart_path_ == "none") restart_path_.clear();
    }
    else if (key == "progress") {
      progress_every_ = integer(k++, "progress");
      if (progress_every_ < 0) fail("keyword 'progress' expects N >= 0");
    }
    else if (key == "output_every") output_every_ = integer(k++, "output_every");
    else if (key == "output_path") output_path_ = word(k++, "output_path");
    else {
      std::string valid;
      for (const auto &row : keyword_table()) valid += std::string(" ") + row.name;
      fail("unknown keyword '" + key + "'; valid keywords:" + valid);
    }
  }
  if (!have_spacing) fail("keyword 'spacing' is required (spacing r0)");
  if (!have_rho) fail("keyword 'rho' is required (rho value)");
  if (!have_nu) fail("keyword 'nu' is required (nu value)");
  if (!have_gravity) fail("keyword 'gravity' is required (gravity gx gy gz)");
  if (fill_regions_.empty()) fail("keyword 'fill' is required (fill region-ID ...)");
  if (s.ppe.tolerance <= 0.0) fail("keyword 'ppe_tol' expects a value > 0");
  if (s.ppe.max_iterations < 1) fail("keyword 'ppe_maxiter' expects N >= 1");
  if (output_every_ < 0) fail("keyword 'output_every' expects N >= 0");
  if (s.cfl <= 0.0) fail("keyword 'cfl' expects a value > 0");

  // The fluid domain is the LIGGGHTS box.
  s.dimension = domain->dimension;
  s.box.lo = isph::Vec3(domain->boxlo[0], domain->boxlo[1], domain->boxlo[2]);
  s.box.hi = isph::Vec3(domain->boxhi[0], domain->boxhi[1], domain->boxhi[2]);
  s.box.periodic = {domain->xperiodic != 0, domain->yperiodic != 0,
                    s.dimension == 3 && domain->zperiodic != 0};
  if (s.dimension == 2 && s.gravity.z != 0.0)
    fail("keyword 'gravity': a 2-d fluid lies in the x-y plane, gz must be 0");
}

void FixIsphFluid::build_fluid(const isph::FluidSettings &s) {
  auto region = [&](const std::string &name) {
    const int index = domain->find_region(name.c_str());
    if (index < 0)
      error->all(FLERR, ("fix isph/fluid: region '" + name + "' does not exist").c_str());
    return domain->regions[index];
  };
  std::vector<Region *> fill, solid;
  for (const auto &name : fill_regions_) fill.push_back(region(name));
  for (const auto &name : solid_regions_) solid.push_back(region(name));
  auto inside_any = [](const std::vector<Region *> &regions, const isph::Vec3 &r) {
    for (auto *reg : regions)
      if (reg->match(r.x, r.y, r.z)) return true;
    return false;
  };
  const std::size_t fluid = solver_->fill([&](const isph::Vec3 &r) {
    return inside_any(fill, r) && !inside_any(solid, r);
  });
  if (fluid == 0) error->all(FLERR, "fix isph/fluid: the fill regions hold no lattice site of the box");
  solver_->build_walls();
  // The solver keeps the obstacles' test for the run (FluidSolver::keep_out_of_obstacle): by
  // value; the regions themselves live as long as LIGGGHTS.
  if (!solid.empty()) solver_->add_solid([solid, inside_any](const isph::Vec3 &r) { return inside_any(solid, r); });
  for (const auto &zone : porous_zones_) {
    Region *reg = region(zone.region);
    if (solver_->add_porous_zone([&](const isph::Vec3 &r) { return reg->match(r.x, r.y, r.z) != 0; },
                                 zone.porosity, zone.d50) == 0)
      error->all(FLERR, ("fix isph/fluid: porous region '" + zone.region +
                         "' holds no lattice site of the box").c_str());
  }
  (void)s;
}

int FixIsphFluid::setmask() { return LAMMPS_NS::FixConst::END_OF_STEP | LAMMPS_NS::FixConst::POST_RUN; }

void FixIsphFluid::init() {}

void FixIsphFluid::add_coupler(FluidCoupler *coupler) {
  for (auto *c : couplers_)
    if (c == coupler) return;
  couplers_.push_back(coupler);
}

void FixIsphFluid::remove_coupler(FluidCoupler *coupler) {
  couplers_.erase(std::remove(couplers_.begin(), couplers_.end(), coupler), couplers_.end());
}

void FixIsphFluid::setup(int) {
  if (!reported_) {
    // The couplers' atoms (grains, caisson walls) must be in the solver before it is prepared:
    // they make the porosity and the water's masses.
    std::string failure;
    try {
      for (auto *c : couplers_) c->before_fluid_step(*solver_);
    } catch (const std::exception &e) {
      failure = std::string("fix isph/fluid: coupling: ") + e.what();
    }
    if (!failure.empty()) error->all(FLERR, failure.c_str());
    choose_parallel_mode();
    open_output();
    report_settings();
    // A restarted fluid starts its next step from the state as read (porosity, density and
    // free surface of the step that wrote it); only the lists are rebuilt, for the thermo output.
    if (solver_->restored()) solver_->rebuild_neighbours();
    else solver_->update_neighbours_and_density();
    write_output();
    start_probe_file();
    reported_ = true;
  }
  progress(); // the rate of the first progress line and thermo column counts from here
}

void FixIsphFluid::report_settings() {
  const auto &s = solver_->settings();
  const auto &p = solver_->particles();
  long long counts[2] = {0, 0}; // fluid, walls (decomposed: over all ranks)
  for (std::size_t i = 0; i < solver_->owned(); ++i) ++counts[p.kind[i] == isph::Kind::fluid ? 0 : 1];
  if (solver_->decomposed()) MPI_Allreduce(MPI_IN_PLACE, counts, 2, MPI_LONG_LONG, MPI_SUM, world);
  const long long fluid = counts[0], walls = counts[1];
  std::ostringstream out;
  out << "fix isph/fluid resolved settings:\n"
      << "  effects: free-surface water"
      << (porous_zones_.empty() ? std::string()
                                : ", fixed porous zones (porosity Eq. (32), resistance Eq. (6)-(8), "
                                  "alpha " + std::to_string(s.alpha) + ", beta " + std::to_string(s.beta) + ")")
      << (porous_zones_.empty() && couplers_.empty() ? " (porosity 1 everywhere, no coupling)" : "")
      << "\n";
  if (s.smagorinsky > 0.0)
    out << "  turbulence: Smagorinsky eddy viscosity in Eq. (5), nu_T = (Cs r0)^2 |S|, Cs " << s.smagorinsky
        << (s.viscosity > 0.0 ? "" : " (inactive: nu = 0 turns the viscous term off)") << "\n";
  // The other effects, each once: the coupling fixes (in the order they joined) and level control.
  for (const auto *c : couplers_) out << "  " << c->effect() << "\n";
  for (const auto &zone : s.levels) {
    out << "  level control: water between " << zone.lo << " and " << zone.hi << " held at " << zone.level
        << (zone.rate != 0.0 ? " rising at " + std::to_string(zone.rate) + " to " + std::to_string(zone.level_max) : std::string());
    if (zone.damping_time > 0.0) out << ", damped (sponge time " << zone.damping_time << " at the box's side)";
    out << "\n";
  }
  out
      << "  dimension " << s.dimension << ", r0 " << s.spacing << ", h " << s.h() << ", r_e "
      << s.support() << ", eta^2 " << 1e-4 * 0.25 * s.h() * s.h() << "\n"
      << "  dt_ISPH " << every_ * update->dt << " = " << every_ << " x dt_DEM " << update->dt << "\n"
      << "  rho " << s.density << ", nu " << s.viscosity << ", gamma " << s.gamma << ", gravity "
      << s.gravity.x << " " << s.gravity.y << " " << s.gravity.z << "\n"
      << "  walls:";
  for (int f = 0; f < 6; ++f) if (s.wall[f]) out << " " << face_names[f];
  out << " (" << s.layers() << " layers, " << (s.no_slip ? "noslip" : "slip") << ")\n"
      << "  periodic:" << (s.box.periodic[0] ? " x" : "") << (s.box.periodic[1] ? " y" : "")
      << (s.box.periodic[2] ? " z" : "") << "\n"
      << "  particles: " << fluid << " fluid, " << walls << " wall\n"
      << "  free surface below " << s.free_surface_ratio << " of eps rho_f";
  if (s.unsaturated_ratio > 0.0)
    out << " (in porous zones also below " << s.unsaturated_ratio << " next to the surface: unsaturated)";
  if (s.porous_surface_connected)
    out << " (in porous zones only in a surface reaching open water or of half a kernel's worth: porous_surface connected)";
  out << "; pressure gradient "
      << (s.pressure_gradient == isph::GradientForm::corrected
              ? "corrected"
              : (s.pressure_gradient == isph::GradientForm::symmetric ? "symmetric" : "difference"))
      << (s.pressure_gradient == isph::GradientForm::corrected
              ? ((s.gradient_correction == isph::GradientCorrection::everywhere ||
                  (s.gradient_correction == isph::GradientCorrection::automatic && s.dimension == 3))
                     ? " (corrected at every particle)"
                     : (s.gradient_correction == isph::GradientCorrection::cut_off
                            ? " (Eq. (29), corrected normal part at the free surface and where the support is cut off)"
                            : " (Eq. (29), corrected normal part at the free surface)"))
              : "")
      << "\n"
      << "  shifting A " << s.shifting;
  if (s.closest_approach > 0.0) out << "; water pairs kept " << s.closest_approach << " r0 apart";
  out << "\n"
      << "  PPE " << s.ppe_solver << ", tol " << s.ppe.tolerance << ", maxiter "
      << s.ppe.max_iterations;
  if (s.added_mass_every > 1) out << "; moving walls' added mass estimated every " << s.added_mass_every << " fluid steps";
  out << "\n";
  if (const isph::Decomposition *d = solver_->decomposition())
    out << "  parallel: fluid decomposed over " << d->ranks() << " ranks (LIGGGHTS's sub-domains, "
        << d->grid()[0] << " x " << d->grid()[1] << " x " << d->grid()[2] << "), ghosts within the kernel support\n";
  else if (!replicated_reason_.empty())
    out << "  parallel: fluid replicated on every rank: " << replicated_reason_ << "\n";
  out
      << "  output: " << (output_every_ > 0 ? output_path_ + " every " + std::to_string(output_every_) + " fluid steps" : std::string("none")) << "\n"
      << "  checkpoints: " << (checkpoint_every_ > 0 ? checkpoint_path_ + " every " + std::to_string(checkpoint_every_) + " fluid steps" : std::string("none"))
      << (solver_->restored() ? "; restarted from " + restart_path_ + " at fluid step " + std::to_string(solver_->steps()) +
                                    ", time " + std::to_string(solver_->time())
                              : std::string())
      << "\n";
  if (!sensor_columns_.empty()) {
    out << "  sensors (f_ID[" << g_count + 1 << "..." << g_count + sensor_columns_.size() << "]):";
    for (const auto &name : sensor_columns_) out << " " << name;
    out << (probe_every_ > 0 ? "; CSV " + probe_file_ + " every " + std::to_string(probe_every_) + " fluid steps" : std::string())
        << "\n";
  }
  if (comm->me == 0) {
    utils_print(out.str());
    if (output_every_ > 0) {
      std::ofstream file(output_path_ + "/settings.txt");
      file << out.str();
    }
  }
}

void FixIsphFluid::utils_print(const std::string &text) { print_to_screen_and_log(lmp, text); }

// error->one aborts without flushing buffered screen and log output: flush first, so the
// thermo lines before a failure are not lost.
void FixIsphFluid::fail_one(const std::string &message) {
  // error->one of LIGGGHTS 3.8 does not always reach the screen before MPI_Abort: print it here.
  if (screen) {
    fprintf(screen, "ERROR on proc %d: %s\n", comm->me, message.c_str());
    fflush(screen);
  }
  if (logfile) {
    fprintf(logfile, "ERROR on proc %d: %s\n", comm->me, message.c_str());
    fflush(logfile);
  }
  error->one(FLERR, message.c_str());
}

void FixIsphFluid::write_output() {
  if (!output_) return;
  const auto &p = solver_->particles();
  std::string failure;
  std::vector<isph::OutputWriter::ScalarField> scalars;
  std::vector<isph::OutputWriter::VectorField> vectors;
  if (solver_->porous()) {
    scalars.push_back({"piezo_head", &solver_->piezo_head()});
    vectors.push_back({"hydraulic_gradient", &solver_->hydraulic_gradient()});
  }
  // nu_T of the last predictor; zero before the first step (the same fields in every output).
  std::vector<double> no_eddy_viscosity;
  if (solver_->settings().smagorinsky > 0.0) {
    if (solver_->eddy_viscosity().size() == p.size()) scalars.push_back({"eddy_viscosity", &solver_->eddy_viscosity()});
    else {
      no_eddy_viscosity.assign(p.size(), 0.0);
      scalars.push_back({"eddy_viscosity", &no_eddy_viscosity});
    }
  }
  try {
    output_->write(p, solver_->owned(), solver_->time(), solver_->steps(), scalars, vectors);
  } catch (const std::exception &e) {
    failure = std::string("fix isph/fluid: output: ") + e.what();
  }
  if (!failure.empty()) fail_one(failure);
}

// "; last checkpoint: ..." for the failure messages, so the user knows where to restart from.
std::string FixIsphFluid::last_checkpoint_note() const {
  if (checkpoint_every_ == 0 && last_checkpoint_.empty()) return "; no checkpoints (keyword 'checkpoint')";
  if (last_checkpoint_.empty()) return "; no checkpoint written yet";
  return "; last checkpoint: " + last_checkpoint_;
}

namespace {
// LIGGGHTS 3.8's fix rigid writes, beside a restart file, PATH.rigid (the bodies' mass, centre
// and inertia, what its `infile` keyword reads back), and numbers the bodies of `single` and
// `group` 0-based there while its reader takes them 1-based ("Invalid rigid body ID in fix
// rigid file"). Such a file is recognised by a body ID 0, which `molecule` bodies never have
// (their IDs are molecule IDs >= 1), and its IDs are raised by one. No file: nothing to do.
// Returns "" or what failed.
std::string mend_rigid_body_ids(const std::string &path) {
  std::ifstream in(path);
  if (!in) return "";
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  in.close();
  // The header: comment and blank lines, then the number of bodies; then one line per body.
  std::size_t first = 0;
  while (first < lines.size() && (lines[first].empty() || lines[first][0] == '#')) ++first;
  if (first + 1 >= lines.size()) return "";
  try {
    std::size_t end = 0;
    if (std::stol(lines[first + 1], &end) != 0) return ""; // molecule bodies, or mended
    for (std::size_t k = first + 1; k < lines.size(); ++k) {
      if (lines[k].empty()) continue;
      const long id = std::stol(lines[k], &end);
      lines[k] = std::to_string(id + 1) + lines[k].substr(end);
    }
  } catch (const std::exception &) {
    return "unreadable body line in '" + path + "'";
  }
  std::ofstream out(path, std::ios::trunc);
  for (const auto &line : lines) out << line << '\n';
  out.close();
  if (!out) return "cannot rewrite '" + path + "'";
  return "";
}
} // namespace

// Checkpoint: the folder PATH.<DEM step> gets liggghts.restart (LIGGGHTS's write_restart of this
// step, with the per-atom and global state of the coupling fixes) and fluid.h5 (the fluid's
// SolverState); then the link PATH is pointed at it by rename(2) of a new link over the old one,
// the atomic step: a run killed before it leaves PATH on the previous, complete checkpoint (and
// a stray folder), killed after it the new one. The previous folder is removed last.
void FixIsphFluid::write_checkpoint() {
  namespace fs = std::filesystem;
  const bigint step = update->ntimestep;
  const fs::path link(checkpoint_path_);
  const fs::path folder = link.string() + "." + std::to_string(step);
  const std::string prefix = "fix isph/fluid: checkpoint: ";
  // Every rank takes the verdict of the lowest rank that failed (rank 0 alone where only it
  // works on the files), so a failure stops all of them with the same message.
  auto agree = [&](std::string failure) {
    int first = failure.empty() ? comm->nprocs : comm->me;
    MPI_Allreduce(MPI_IN_PLACE, &first, 1, MPI_INT, MPI_MIN, world);
    if (first == comm->nprocs) return;
    int length = static_cast<int>(failure.size());
    MPI_Bcast(&length, 1, MPI_INT, first, world);
    failure.resize(static_cast<std::size_t>(length));
    MPI_Bcast(failure.data(), length, MPI_CHAR, first, world);
    error->all(FLERR, (prefix + failure).c_str());
  };
  std::string failure;
  if (comm->me == 0) {
    std::error_code ec;
    if (fs::exists(fs::symlink_status(link)) && !fs::is_symlink(fs::symlink_status(link)))
      failure = "'" + link.string() + "' exists and is not a link to a checkpoint folder";
    else {
      if (link.has_parent_path()) fs::create_directories(link.parent_path(), ec);
      fs::remove_all(folder, ec); // what a run killed at this very step may have left
      if (!fs::create_directory(folder, ec))
        failure = "cannot create folder '" + folder.string() + "': " + ec.message();
    }
  }
  agree(failure);
  {
    // The contact history goes into the restart from fix contacthistory's per-atom arrays,
    // which LIGGGHTS fills from the pair's neighbour lists only before re-neighbouring (the
    // write_restart command's setup_pre_exchange does it first): filled now, the file holds
    // this step's tangential and rolling springs, not those of the last re-neighbouring.
    for (int f = 0; f < modify->nfix; ++f)
      if (std::strcmp(modify->fix[f]->style, "contacthistory") == 0) modify->fix[f]->pre_exchange();
    // Between re-neighbourings an atom may stand outside a periodic box by up to the skin, and
    // read_restart, which hands atoms to ranks by their coordinates, then stops ("Did not assign
    // all atoms correctly"). The file gets the atoms mapped into the box, image flags counted,
    // as the write_restart command's own re-neighbouring would do; the positions are put back
    // after it, so that this step's neighbour lists stay valid.
    const int nlocal = atom->nlocal;
    std::vector<double> position(3 * static_cast<std::size_t>(nlocal));
    std::vector<tagint> image(atom->image, atom->image + nlocal);
    for (int i = 0; i < nlocal; ++i) {
      for (int a = 0; a < 3; ++a) position[3 * i + a] = atom->x[i][a];
      domain->remap(atom->x[i], atom->image[i]);
    }
    std::string name = (folder / "liggghts.restart").string();
    LAMMPS_NS::WriteRestart writer(lmp); // the class behind write_restart, without its init()
    writer.write(name.data());
    for (int i = 0; i < nlocal; ++i) {
      for (int a = 0; a < 3; ++a) atom->x[i][a] = position[3 * i + a];
      atom->image[i] = image[i];
    }
    if (comm->me == 0) failure = mend_rigid_body_ids(name + ".rigid");
  }
  agree(failure);
  // Decomposed: every rank writes its owned particles into the one file (collective).
  // Replicated: rank 0 writes.
  if (solver_->decomposed() || comm->me == 0) {
    try {
      isph::write_checkpoint((folder / "fluid.h5").string(), *solver_, step);
    } catch (const std::exception &e) {
      failure = e.what();
    }
  }
  agree(failure);
  if (comm->me == 0) {
    // Test hook (tests/regression/test_checkpoint.py): hold the complete but uncommitted
    // checkpoint so that the test can kill the run between writing and committing.
    // ISPHDEM_CHECKPOINT_PAUSE="<DEM step> <seconds>" pauses at that step's checkpoint only.
    long long pause_step = -1;
    double pause_seconds = 0.0;
    if (const char *pause = std::getenv("ISPHDEM_CHECKPOINT_PAUSE"))
      std::sscanf(pause, "%lld %lf", &pause_step, &pause_seconds);
    if (pause_step == step) {
      utils_print("fix isph/fluid: checkpoint " + folder.string() + " written, pausing before the commit\n");
      if (screen) fflush(screen);
      std::this_thread::sleep_for(std::chrono::duration<double>(pause_seconds));
    }
    std::error_code ec;
    fs::path previous;
    if (fs::is_symlink(fs::symlink_status(link))) previous = fs::read_symlink(link, ec);
    const fs::path staged = link.string() + ".tmp";
    fs::remove(staged, ec);
    fs::create_symlink(folder.filename(), staged, ec); // relative: the set can move as a whole
    if (!ec) fs::rename(staged, link, ec);
    if (ec) failure = "cannot point '" + link.string() + "' at '" + folder.string() + "': " + ec.message();
    else if (!previous.empty() && previous != folder.filename())
      fs::remove_all(link.parent_path() / previous, ec);
  }
  agree(failure);
  last_checkpoint_ = link.string() + " (" + folder.string() + ", DEM step " + std::to_string(step) +
                     ", fluid time " + std::to_string(solver_->time()) + ")";
  if (comm->me == 0) utils_print("fix isph/fluid: checkpoint " + last_checkpoint_ + "\n");
}

// 'restart PATH': the fluid state of a checkpoint (the folder or link PATH, or a fluid.h5 file)
// replaces the freshly built fluid. The script reads the LIGGGHTS half first (read_restart
// PATH/liggghts.restart), so the DEM step must be the checkpoint's.
void FixIsphFluid::read_checkpoint() {
  namespace fs = std::filesystem;
  const std::string prefix = "fix isph/fluid: restart: ";
  const fs::path given(restart_path_);
  const fs::path file = fs::is_directory(given) ? given / "fluid.h5" : given;
  std::string failure;
  isph::Checkpoint checkpoint;
  try {
    checkpoint = isph::read_checkpoint(file.string(), solver_->settings());
  } catch (const std::exception &e) {
    failure = prefix + e.what();
  }
  if (failure.empty() && checkpoint.host_step != update->ntimestep)
    failure = prefix + "'" + file.string() + "' holds DEM step " + std::to_string(checkpoint.host_step) +
              ", LIGGGHTS is at step " + std::to_string(update->ntimestep) +
              ": read_restart the liggghts.restart of the same checkpoint before this fix";
  if (failure.empty() && checkpoint.host_step % every_ != 0)
    failure = prefix + "DEM step " + std::to_string(checkpoint.host_step) +
              " is not a multiple of 'every' " + std::to_string(every_);
  if (failure.empty()) {
    try {
      solver_->restore(std::move(checkpoint.state));
    } catch (const std::exception &e) {
      failure = prefix + "'" + file.string() + "': " + e.what();
    }
  }
  if (!failure.empty()) error->all(FLERR, failure.c_str());
  // LIGGGHTS 3.8's restart file does not hold the simulated time (its `time` would count from
  // the restart step at whatever timestep is set): the fluid's time of the checkpoint's step is
  // the coupled run's, so LIGGGHTS' clock continues from it.
  update->atime = solver_->time();
  update->atimestep = update->ntimestep;
  last_checkpoint_ = restart_path_ + " (read at DEM step " + std::to_string(update->ntimestep) + ")";
}

// A PPE solve that stopped at its iteration limit above the tolerance: warn (the first time and
// every 1000th) or stop, by `ppe_check`, after writing an output of the state.
void FixIsphFluid::check_ppe() {
  const auto &report = solver_->last_step().ppe;
  if (report.converged) return;
  char message[256];
  std::snprintf(message, sizeof message,
                "fix isph/fluid: the PPE did not converge at fluid step %ld: residual %g after %d "
                "iterations (ppe_tol %g, ppe_maxiter %d)",
                solver_->steps(), report.residual, report.iterations,
                solver_->settings().ppe.tolerance, solver_->settings().ppe.max_iterations);
  if (ppe_failure_is_error_) {
    write_output();
    fail_one(message + last_checkpoint_note());
  }
  if (ppe_warnings_++ % 1000 == 0 && comm->me == 0) error->warning(FLERR, message);
}

void FixIsphFluid::check_time_step() {
  const auto &s = solver_->settings();
  if (s.dt_check == isph::TimeStepCheck::off) return;
  const auto &report = solver_->last_step();
  const double dt = every_ * update->dt;
  const bool cfl = report.dt_limit_cfl > 0.0 && dt > report.dt_limit_cfl;
  const bool viscous = report.dt_limit_viscous > 0.0 && dt > report.dt_limit_viscous;
  if (!cfl && !viscous) return;
  char message[512];
  std::snprintf(message, sizeof message,
                "fix isph/fluid: dt_ISPH %g exceeds the %s limit %g at fluid step %ld", dt,
                cfl ? "CFL" : "viscous", cfl ? report.dt_limit_cfl : report.dt_limit_viscous,
                solver_->steps());
  if (s.dt_check == isph::TimeStepCheck::error) error->all(FLERR, message);
  // Warn at the first violation and then every 1000th, so a long run's log stays readable.
  if (dt_warnings_++ % 1000 == 0 && comm->me == 0) error->warning(FLERR, message);
}

void FixIsphFluid::end_of_step() {
  if (update->ntimestep % every_ != 0) return;
  if (const isph::Decomposition *d = solver_->decomposition()) {
    // The fluid's sub-boxes are LIGGGHTS's of the first run; rebuilding them is not done yet.
    int moved = 0;
    for (int a = 0; a < 3; ++a)
      moved |= domain->sublo[a] != d->sub_lo()[a] || domain->subhi[a] != d->sub_hi()[a];
    MPI_Allreduce(MPI_IN_PLACE, &moved, 1, MPI_INT, MPI_MAX, world);
    if (moved)
      error->all(FLERR, "fix isph/fluid: LIGGGHTS changed its sub-domains (balance, shrink-wrapped "
                        "boundaries); the decomposed fluid keeps those of its first run");
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::string failure;
  try {
    for (auto *c : couplers_) c->before_fluid_step(*solver_);
    const auto t1 = std::chrono::steady_clock::now();
    solver_->step(every_ * update->dt);
    const auto t2 = std::chrono::steady_clock::now();
    for (auto *c : couplers_) c->after_fluid_step(*solver_, every_ * update->dt);
    coupling_seconds_ += std::chrono::duration<double>(t1 - t0).count() +
                         std::chrono::duration<double>(std::chrono::steady_clock::now() - t2).count();
  } catch (const std::exception &e) {
    failure = std::string("fix isph/fluid: ") + e.what();
  }
  if (!failure.empty()) {
    write_output(); // the state that failed, for inspection
    fail_one(failure + last_checkpoint_note());
  }
  wall_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ppe_iterations_ += solver_->last_step().ppe.iterations;
  porous_surface_kept_interior_ += solver_->last_step().porous_surface_kept_interior;
  ++steps_taken_;
  check_ppe();
  check_time_step();
  if (output_every_ > 0 && solver_->steps() % output_every_ == 0) write_output();
  if (probe_every_ > 0 && solver_->steps() % probe_every_ == 0) write_probe_row();
  if (progress_every_ > 0 && solver_->steps() % progress_every_ == 0) print_progress();
  if (checkpoint_every_ > 0 && solver_->steps() % checkpoint_every_ == 0) write_checkpoint();
}

// (fluid steps per wall-clock second over the last thermo interval, seconds left in this run),
// evaluated once per step however many thermo columns ask.
std::pair<double, double> FixIsphFluid::progress() {
  const long steps = solver_->steps();
  if (progress_step_ != steps) {
    const auto now = std::chrono::steady_clock::now();
    if (progress_step_ >= 0 && steps > progress_step_) {
      const double seconds = std::chrono::duration<double>(now - progress_clock_).count();
      steps_per_second_ = seconds > 0.0 ? (steps - progress_step_) / seconds : 0.0;
    }
    progress_step_ = steps;
    progress_clock_ = now;
  }
  const double dem_steps_left = static_cast<double>(update->laststep - update->ntimestep);
  const double fluid_steps_left = dem_steps_left / every_;
  return {steps_per_second_, steps_per_second_ > 0.0 ? fluid_steps_left / steps_per_second_ : 0.0};
}

// One line for long runs (keyword 'progress'): where the run is in DEM steps and simulated time,
// the rate over the interval since the last evaluation, and the wall-clock time left at that rate.
void FixIsphFluid::print_progress() {
  const auto [rate, left] = progress();
  if (comm->me != 0) return;
  const double dt = every_ * update->dt;
  const double end_time = solver_->time() + (update->laststep - update->ntimestep) / every_ * dt;
  char line[320];
  std::snprintf(line, sizeof line,
                "fix isph/fluid progress: DEM step " BIGINT_FORMAT " of " BIGINT_FORMAT
                ", fluid step %ld, time %.6g of %.6g, %.3g fluid steps/s, %.3g s left\n",
                update->ntimestep, update->laststep, solver_->steps(), solver_->time(), end_time,
                rate, left);
  utils_print(line);
  if (screen) fflush(screen);
}

// Where the fluid's time went since the start, printed after each run (benchmarks parse it).
// The porosity (Eq. (32), with the grains' pairs the coupling reads), the coupling fixes' share
// (their before/after calls: gathering the atoms, Terzaghi's test), the moving walls' added-mass
// solves and, decomposed, the ranks' communication (inside the stages) are printed only where the
// scene has them. Rank 0's times.
void FixIsphFluid::post_run() {
  if (comm->me != 0) return;
  const auto t = solver_->stage_times();
  const double total = wall_seconds_ > 0.0 ? wall_seconds_ : 1.0;
  // Each stage as it is timed, whether the scene has it or not (the porosity's call returns at
  // once without solids, the couplers' loop is empty without couplers); rest is what the stages
  // printed leave, so that the printed figures add up to the total.
  const struct {
    const char *name;
    double seconds;
    bool shown;
  } timed[] = {{"neighbours", t.neighbours, true},
               {"porosity", t.porosity, solver_->effect_runs().porosity > 0},
               {"density", t.density, true},
               {"predictor", t.predictor, true},
               {"ppe_assembly", t.assembly, true},
               {"ppe_solve", t.solve, true},
               {"corrector", t.corrector, true},
               {"added_mass", t.added_mass, solver_->has_moving_walls()},
               {"coupling", coupling_seconds_, !couplers_.empty()}};
  const auto stage = [total](const char *name, double seconds) {
    char text[96];
    std::snprintf(text, sizeof text, "%s %.6g s (%.1f%%)", name, seconds, 100 * seconds / total);
    return std::string(text);
  };
  std::string stages;
  double rest = wall_seconds_;
  for (const auto &s : timed) {
    if (!s.shown) continue;
    stages += stage(s.name, s.seconds) + ", ";
    rest -= s.seconds;
  }
  stages += stage("rest", rest);
  if (solver_->decomposed()) stages += ", of which in the stages " + stage("halo", t.halo);
  char line[1024];
  std::snprintf(line, sizeof line, "fix isph/fluid timing: %ld fluid steps, %.6g s; %s; ppe_iterations_mean %.2f\n",
                steps_taken_, wall_seconds_, stages.c_str(),
                steps_taken_ > 0 ? double(ppe_iterations_) / steps_taken_ : 0.0);
  utils_print(line);
  const auto &e = solver_->effect_runs();
  std::snprintf(line, sizeof line,
                "fix isph/fluid effects run: porosity %ld, resistance %ld, piezo_head %ld, grains %ld, "
                "porosity_rate %ld, moving_walls %ld, turbulence %ld, level_control %ld\n",
                e.porosity, e.resistance, e.piezo_head, e.grains, e.porosity_rate, e.moving_walls,
                e.turbulence, e.level_control);
  utils_print(line);
  // The position update's safeguards (FluidSolver::reflect_at_box_walls, keep_off_moving_walls,
  // keep_pairs_apart): how often the scheme alone did not keep the water in place.
  const auto &report = solver_->last_step();
  std::snprintf(line, sizeof line, "fix isph/fluid safeguards: wall reflections %ld, particles set apart %ld",
                report.wall_reflections, report.set_apart);
  std::string safeguards = line;
  if (solver_->settings().porous_surface_connected)
    safeguards += ", porous-zone surface flags lifted " + std::to_string(porous_surface_kept_interior_) +
                  " (particle-steps; porous_surface connected)";
  utils_print(safeguards + "\n");
}

double FixIsphFluid::compute_vector(int n) {
  const isph::Diagnostics d = solver_->diagnostics();
  const auto &report = solver_->last_step();
  switch (n + 1) {
  case g_fluid_particles: return static_cast<double>(d.fluid_particles);
  case g_volume: return d.volume;
  case g_kinetic_energy: return d.kinetic_energy;
  case g_max_speed: return d.max_speed;
  case g_ppe_iterations: return report.ppe.iterations;
  case g_ppe_residual: return report.ppe.residual;
  case g_fluid_time: return solver_->time();
  case g_density_error: return d.density_error;
  case g_steps_per_second: return progress().first;
  case g_time_left: return progress().second;
  default: {
    const std::size_t column = static_cast<std::size_t>(n - g_count);
    const auto &values = sensor_values();
    return column < values.size() ? values[column] : 0.0;
  }
  }
}

// The sensors' columns after the last fluid step, evaluated once per step.
const std::vector<double> &FixIsphFluid::sensor_values() {
  if (sensor_step_ == solver_->steps() && sensor_values_.size() == sensor_columns_.size())
    return sensor_values_;
  sensor_values_.clear();
  for (const Sensor &sensor : sensors_) {
    switch (sensor.type) {
    case Sensor::Type::probe: sensor_values_.push_back(isph::pressure_at(*solver_, sensor.point)); break;
    case Sensor::Type::piezometer:
      sensor_values_.push_back(isph::pressure_at(*solver_, sensor.point));
      sensor_values_.push_back(isph::piezo_head_at(*solver_, sensor.point));
      break;
    case Sensor::Type::wave_gauge:
      sensor_values_.push_back(isph::surface_elevation(*solver_, sensor.point.x));
      break;
    case Sensor::Type::outflow: sensor_values_.push_back(isph::volume_flux(*solver_, sensor.point.x)); break;
    }
  }
  for (std::size_t z = 0; z < solver_->settings().levels.size(); ++z) {
    const auto &levels = solver_->levels();
    sensor_values_.push_back(z < levels.size() ? levels[z] : 0.0);
  }
  sensor_step_ = solver_->steps();
  return sensor_values_;
}

// The CSV of 'probe_output': a header, then one row per N fluid steps. A restarted run keeps
// the rows up to its DEM step and drops those a stopped run wrote past its checkpoint.
void FixIsphFluid::start_probe_file() {
  if (probe_every_ == 0) return;
  if (comm->me == 0) write_probe_header();
  if (!solver_->restored()) write_probe_row();
}

void FixIsphFluid::write_probe_header() {
  std::vector<std::string> kept;
  if (solver_->restored()) {
    std::ifstream old(probe_file_);
    std::string line;
    while (std::getline(old, line)) {
      const bool header = kept.empty();
      if (header || std::atoll(line.c_str()) <= update->ntimestep) kept.push_back(line);
    }
  }
  std::ofstream file(probe_file_, std::ios::trunc);
  if (!file) fail_one("fix isph/fluid: probe_output: cannot write '" + probe_file_ + "'");
  if (kept.empty()) {
    file << "step,time";
    for (const auto &name : sensor_columns_) file << "," << name;
    file << "\n";
  }
  for (const auto &line : kept) file << line << "\n";
}

// Collective: a decomposed fluid's sensors are sums over the ranks; rank 0 writes the row.
void FixIsphFluid::write_probe_row() {
  if (probe_every_ == 0) return;
  const auto &values = sensor_values();
  if (comm->me != 0) return;
  std::ofstream file(probe_file_, std::ios::app);
  char cell[32];
  file << update->ntimestep;
  std::snprintf(cell, sizeof cell, ",%.12g", solver_->time());
  file << cell;
  for (double v : values) {
    std::snprintf(cell, sizeof cell, ",%.12g", v);
    file << cell;
  }
  file << "\n";
}

} // namespace isphdem
