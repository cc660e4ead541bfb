// Piping of soil spheres by Terzaghi's critical hydraulic gradient, Tsuji, Asai & Kasama (2023),
// Eq. (58)-(64): the gradient of the piezo head smoothed onto a sphere (58), the critical gradient
// (59), the piping test on a horizontal bed (60) and on any surface (61) with the outward normal of
// the stable bed (62)-(63), and the density of a piped sphere falling with its porosity (64).
//
// Conventions. i = grad(Delta H) (Eq. 57), so seepage flows along -i. n_s is the OUTWARD normal of
// the bed. `up` is -g/|g|. Sphere data are indexed 0..N-1 (positions, volumes V_s, flags, ...).
#pragma once

#include "isph/kernel.h"
#include "isph/neighbours.h"
#include "isph/vec3.h"

#include <cmath>
#include <cstddef>
#include <functional>
#include <vector>

namespace isph {

// Void ratio from porosity, e = eps / (1 - eps) (text after Eq. (59)).
inline double void_ratio(double eps) { return eps / (1.0 - eps); }

// Eq. (59): i_c = (G_s - 1) / (1 + e), G_s = rho_s / rho_f the specific gravity of the grains.
inline double critical_gradient(double gs, double eps) {
  return (gs - 1.0) / (1.0 + void_ratio(eps));
}

// Which side of the surface the seepage must leave through for Eq. (61) to fire.
enum class PipingSign {
  // -i_s . n_s >= i_c: seepage (along -i_s) pushes grains OUT of the bed. The physical form and
  // the default: seepage INTO the bed presses the grains together and cannot lift them. On a
  // horizontal bed (n_s = up) it is Eq. (60) with i_sz read as the upward head loss -dH/dz.
  outward,
  // |-i_s . n_s| >= i_c: Eq. (61) as printed; also fires on inflow of the same strength.
  absolute,
};

// Eq. (61): the component of the seepage gradient along the outward normal against i_c.
inline bool piping_criterion(const Vec3 &i_s, const Vec3 &n_s, double i_c,
                             PipingSign sign = PipingSign::outward) {
  const double outflow = -dot(i_s, n_s);
  return (sign == PipingSign::absolute ? std::abs(outflow) : outflow) >= i_c;
}

// Eq. (60): horizontal bed, the special case n_s = up of Eq. (61).
inline bool piping_criterion_horizontal(const Vec3 &i_s, const Vec3 &up, double i_c) {
  return piping_criterion(i_s, up, i_c, PipingSign::outward);
}

// A neighbour query: query(i, visit) calls visit(j) for every candidate j near item i. Candidates
// may include i itself and items beyond r_e; the functions below filter them, so a brute force
// visitor over all j is exact and a cell list only makes it faster.
using NeighbourQuery =
    std::function<void(std::size_t i, const std::function<void(std::size_t j)> &visit)>;

// Visits j = 0 .. n-1 for every i (O(N^2), for tests and small sets).
NeighbourQuery all_candidates(std::size_t n);
// Visits the full list of i in `list`, which must outlive the query.
NeighbourQuery candidates_from(const NeighbourList &list);

// Eq. (58): i_s = sum_j (m_j / rho_j) i_j W(|x_j - x_s|, h) over the fluid particles j within
// r_e of the sphere at x_s, with volume[j] = m_j / rho_j and gradient[j] = i_j (Eq. 57). As
// printed: not Shepard-normalised, so i_s is low where the fluid does not fill the support.
// `fluid_near(sphere, visit)` lists fluid candidates of sphere index `sphere`.
Vec3 smoothed_gradient(std::size_t sphere, const Vec3 &x_s, const std::vector<Vec3> &position,
                       const std::vector<double> &volume, const std::vector<Vec3> &gradient,
                       const CubicSplineKernel &w, const NeighbourQuery &fluid_near);

// Result of Eq. (62) for one sphere.
struct SurfaceNormal {
  Vec3 normal;          // unit outward normal; zero when undefined
  bool defined = false; // false inside the bed, where the stable neighbours balance
  double resultant = 0; // |sum V_sj grad W| / sum V_sj |grad W| in [0, 1]
};

// Eq. (62)-(63): n_si = -sum_j V_sj grad W(r_ij, h) / |sum ...| over the stable spheres j != i
// with r_ij < r_e (a sphere with piping[j] true is left out, Eq. 63). The sum is the gradient of
// the stable bed's solid fraction, so it points into the bed and n_si out of it. Inside a uniform
// bed the terms cancel and the direction is noise: the normal is reported undefined when the
// resultant ratio falls below min_resultant. Measured with h = 1.2 d on a cubic lattice of
// spacing d: 0.30 at a flat top, 0.23-0.43 on a 1:2 slope, 0 inside; with sites jittered by
// +-0.2 d, 0.22 at the top and up to 0.11 inside, hence the default 0.15. A sphere just inside
// a concave edge (eroded pocket) sees 0.07 and counts as interior. Distances are
// x_j - x_i as given (no minimum image: periodic neighbours must come as ghost copies).
SurfaceNormal surface_normal(std::size_t i, const std::vector<Vec3> &position,
                             const std::vector<double> &volume, const std::vector<bool> &piping,
                             const CubicSplineKernel &w, const NeighbourQuery &neighbours,
                             double min_resultant = 0.15);

// Eq. (62)-(63) for every sphere at once, the same terms as surface_normal(i, ...) for each i:
// one pass over the pairs within r_e (a cell list of cells >= r_e/2, each pair visited once and
// its kernel gradient, odd in r_ij, used for both ends), no neighbour list stored. For the
// ~20 000 spheres of the breakwater with r_e ~ 5 d (~500 neighbours each) the stored list cost
// a third of a coupled step. Positions as for surface_normal (periodic images as copies).
// Only the first `wanted` points get their normal (the rest, periodic images or another rank's
// spheres, are neighbours only and come back undefined): a pair of two such points is skipped,
// which leaves every wanted sum the same terms in the same order.
std::vector<SurfaceNormal> surface_normals(const std::vector<Vec3> &position,
                                           const std::vector<double> &volume,
                                           const std::vector<bool> &piping,
                                           const CubicSplineKernel &w,
                                           double min_resultant = 0.15,
                                           std::size_t wanted = static_cast<std::size_t>(-1));

// Eq. (64) parameters; the paper's experiment: rho_s0 = 1.86, rho_min = 1.1 g/cm^3,
// eps_ave = 0.493, and eps_susp = 0.80, the porosity above which a sphere counts as suspended
// in the drag law, Eq. (44).
struct PipingDensityLaw {
  double rho_s0 = 1.86;
  double rho_min = 1.1;
  double eps_ave = 0.493;
  double eps_susp = 0.80;
};

// Eq. (64): rho_s0 below eps_ave, rho_min above eps_susp, linear in between. Throws
// std::invalid_argument unless eps_ave < eps_susp.
double piped_density(const PipingDensityLaw &law, double eps_s);

struct PipingSettings {
  double gs = 2.63;                      // G_s in Eq. (59) (the paper's value)
  PipingDensityLaw density;              // Eq. (64)
  PipingSign sign = PipingSign::outward; // Eq. (61) as physical or as printed
  Vec3 up{0.0, 0.0, 1.0};                // -g/|g|: the normal of Eq. (60) where (62) is undefined
  double min_resultant = 0.15;           // see surface_normal
};

// Per sphere. `piping` is this step's verdict of Eq. (61) (Omega_m^piping, left out of Eq. (62)
// at the next step); `has_piped` stays true once set and density follows Eq. (64) from then on.
struct PipingState {
  bool piping = false;
  bool has_piped = false;
  double density = 0.0; // rho_s; start at rho_s0
};

std::vector<PipingState> initial_piping_states(std::size_t n, const PipingDensityLaw &law);

struct PipingStepCounts {
  std::size_t newly_piping = 0; // spheres that piped for the first time this step
  std::size_t piping = 0;       // spheres in Omega_m^piping after this step
  std::size_t ever_piped = 0;   // spheres with has_piped
  double mass_lost = 0.0;       // sum_i V_si (rho_old - rho_new) this step, >= 0
};

// One fluid step of the piping model for all spheres. For each sphere i:
//   n_i  = Eq. (62) with the piping flags as they were at the start of the step (so the result
//          does not depend on the order of the spheres); where undefined, n_i = up, i.e.
//          Eq. (60): inside the bed the only resistance left is the buoyant weight acting along
//          -up, the balance Terzaghi's i_c expresses.
//   piping_i = Eq. (61) with i_c = Eq. (59) at the sphere's own porosity eps_si;
//   rho_i = min(rho_i, Eq. (64)(eps_si)) once the sphere has piped (never recovers), else
//          unchanged (rho_s0).
// `gradient` is i_s of each sphere (Eq. 58). Throws std::invalid_argument on size mismatch.
PipingStepCounts update_piping(std::vector<PipingState> &state, const std::vector<Vec3> &position,
                               const std::vector<double> &volume,
                               const std::vector<double> &porosity,
                               const std::vector<Vec3> &gradient, const CubicSplineKernel &w,
                               const NeighbourQuery &neighbours, const PipingSettings &settings);

} // namespace isph
