// Resolved settings of the fluid: everything the solver needs, in the input script's units.
#pragma once

#include "isph/box.h"
#include "isph/pressure_solver.h"
#include "isph/vec3.h"

#include <algorithm>
#include <array>
#include <limits>
#include <string>
#include <vector>

namespace isph {

enum class Face { xlo = 0, xhi = 1, ylo = 2, yhi = 3, zlo = 4, zhi = 5 };

enum class TimeStepCheck { off, warn, error };

// Form of the pressure gradient in the corrector: the paper's symmetric Eq. (29) (from Eq. (20)),
// or the difference form of Eq. (19), exact for a linear field in a full kernel support.
// or the same with the kernel-gradient correction of Bonet & Lok (paper ref. [52]).
enum class GradientForm { symmetric, difference, corrected };
// everywhere: corrected Eq. (19) at every particle; surface: Eq. (29) plus the corrected normal
// component at free-surface particles; automatic: everywhere in 3-d, surface in 2-d.
enum class GradientCorrection { automatic, everywhere, surface, cut_off };

// A level-control zone, an inflow or outflow buffer: the open water between lo and hi along the
// horizontal axis `axis` (across its whole width, from the floor up) is held at the level
// level + rate t (until it reaches level_max), measured along -g from the box's floor, by adding water
// particles on its surface when it is low and removing the highest ones when it is high.
struct LevelZone {
  int axis = 0;
  double lo = 0.0, hi = 0.0;
  double level = 0.0, rate = 0.0;
  double level_max = std::numeric_limits<double>::infinity(); // the end level (a floor if rate < 0)
  // Damping (a sponge, 0: none): the zone's water feels a linear resistance c u with
  // c = s^2 / damping_time, s the distance from the zone's inner edge over its width (0 at the
  // edge facing the scene, 1 at the edge nearer the box's face), so that waves and the stirring
  // of the particles it adds die out in the zone instead of reflecting into the scene.
  double damping_time = 0.0;
  double target(double time) const {
    const double z = level + rate * time;
    return rate >= 0.0 ? std::min(z, level_max) : std::max(z, level_max);
  }
};

struct FluidSettings {
  int dimension = 3;            // 2: the x-y plane (as LIGGGHTS 'dimension 2'); 3
  double spacing = 0.0;         // r0, initial particle distance
  double smoothing_ratio = 1.2; // h / r0 (paper: 1.2), r_e = 2h
  // Porous scenes: each particle's h follows its apparent volume, h_i = (h/r0) V_hat_i^(1/d)
  // (FluidSolver::compute_smoothing); false: h everywhere.
  bool smoothing_follows_volume = true;
  double density = 1.0;         // rho_f
  double viscosity = 0.0;       // nu_f, kinematic
  // Smagorinsky constant Cs of the eddy viscosity in Eq. (5), nu_T = (Cs r0)^2 |S|; 0: no
  // turbulence model (nu_T = 0).
  double smagorinsky = 0.0;
  double gamma = 0.01;          // relaxation coefficient of Eq. (31)
  Vec3 gravity;                 // g
  // Mean pressure gradient G along periodic axes (pressure/length): the pressure is
  // p = p' + G . x with p' periodic, so a periodic column can carry a head drop (seepage driven
  // through a periodic bed). The water feels the body force g - G / rho_f.
  Vec3 mean_pressure_gradient;
  Box box;                      // the fluid domain; walls lie outside its faces
  std::array<bool, 6> wall{};   // which faces carry wall particles (indexed by Face)
  bool no_slip = true;          // wall condition for the viscous term
  int wall_layers = 0;          // 0: enough layers to fill the kernel support, ceil(r_e / r0)
  // Free surface: a fluid particle whose summation density is below this fraction of its
  // apparent density eps rho_f gets p = 0 (see FluidSolver::detect_free_surface).
  double free_surface_ratio = 0.95;
  // Open water above this fraction of rho_f is compressed: never a free-surface particle by the
  // neighbour count or the cluster size (FluidSolver::compressed).
  double compressed_ratio = 1.05;
  // Water in a porous zone below this fraction of eps rho_f with a free-surface neighbour is an
  // unsaturated seepage front: a free-surface particle whether or not water covers it
  // (FluidSolver::detect_free_surface); 0: off (the default; keyword unsaturated).
  double unsaturated_ratio = 0.0;
  // In a porous zone the density test (with its covered-outward check) flags water at the edge of
  // a void as free surface, p = 0, although no air reaches it (a stretched band of the flow
  // under the breakwater's caisson at water's viscosity). With this on, such a particle stays a
  // free-surface particle only if its group of free-surface particles reaches open water or
  // holds half a kernel's worth of particles; the neighbour count's particles keep their flag
  // (FluidSolver::keep_connected_porous_surface).
  // false: off (the default; keyword porous_surface connected).
  bool porous_surface_connected = false;
  GradientForm pressure_gradient = GradientForm::corrected;
  // With the corrected form: where the correction applies (FluidSolver::correct explains both).
  GradientCorrection gradient_correction = GradientCorrection::automatic;
  // Particles whose density ratio is below this shift only tangentially (the surface band).
  double correction_ratio = 0.99;
  // Particle shifting (Skillen et al. 2013): after the position update each particle moves by
  // -A h |v| dt grad C down the gradient of the particle concentration C = sum_j V_j W_ij,
  // tangentially only on the free surface. 0 turns it off.
  double shifting = 2.0;
  // Closest approach of two water particles, in r0: a pair closer than this after the position
  // update is set apart to it and loses its approach speed (FluidSolver::keep_pairs_apart).
  // 0 (the default) turns it off.
  double closest_approach = 0.0;
  std::string ppe_solver = "isph-ssor";
  SolverControl ppe;
  int sort_every = 10;          // reorder particles by cell every this many steps
  // Moving walls: the added mass M_a of each block (FluidSolver::estimate_added_mass, three more
  // PPE solves) every this many steps, the last estimate kept in between.
  int added_mass_every = 1;
  TimeStepCheck dt_check = TimeStepCheck::warn;
  double cfl = 0.25;            // dt <= cfl * h / max speed
  // Porous model, Eq. (6)-(8): empirical coefficients of the linear and non-linear resistance.
  double alpha = 150.0;
  double beta = 0.5;
  double porosity_min = 0.2;    // floor of the fluid porosity from Eq. (32)
  double head_datum = 0.0;      // height (along -g) where the piezo head Eq. (56) is zero
  std::vector<LevelZone> levels; // water levels held by adding and removing particles

  double h() const { return smoothing_ratio * spacing; }
  Vec3 body_force() const { return gravity - mean_pressure_gradient / density; }
  double support() const { return 2.0 * h(); }
  int layers() const;           // wall layers actually used
  double particle_volume() const; // r0^dimension
};

} // namespace isph
