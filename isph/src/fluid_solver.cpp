// One fluid step of the stabilized ISPH (paper Eq. (22)-(31)), with porosity 1 (plain water).
//
// Walls: layers of wall particles fill the kernel support outside each wall face. Their
// pressure, as a fluid particle i sees it, is the hydrostatic extension
//   p_w = p_i + rho_f (g - a_w) . (x_w - x_i),
// the Neumann condition dp/dn = rho_f (g - a_w) . n of a wall moving with acceleration a_w
// (Adami, Hu & Adams 2012 use the same extension). It moves the wall terms of Eq. (27) to the
// right-hand side, so the PPE keeps only fluid unknowns and stays symmetric. For consistency the
// wall's predicted velocity in the divergence, Eq. (26), is v_w + dt (g - a_w): the velocity the
// corrector would turn back into v_w, so a still tank has no spurious source at its walls.
//
// Moving walls (fix isph/wall: a body's spheres) instead carry the Neumann condition of the
// projection itself (Cummins & Rudman 1999, J. Comput. Phys. 152; Gresho & Sani 1987): the
// corrector Eq. (24) must leave v^{n+1} . n = v_w^{n+1} . n, so
//   p_w = p_i + rho_f beta_i / dt (v*_i - v_w^{n+1}) . (x_w - x_i),  v_w^{n+1} = v_w + dt a_w,
// and the wall adds nothing to the divergence Eq. (26) (its velocity is in this term). The
// extension above only keeps the fluid's acceleration at the wall equal to a_w; it never
// corrects the normal velocity, and under a body (a "ceiling", where gravity does not press
// the water on the wall) a gap opened by any transient stays: a submerged block moved up at a
// constant 2 cm/s had the water beneath it follow at 0.8 -> 0.3 cm/s, the gap grew from r0 to
// 1.5 r0 in 0.18 s and the pressure force fell from 0.9 to 0.17 of the buoyancy before the
// water broke into the block. With this condition the water follows at 2.00 cm/s, the gap
// stays 1.02 r0 and the force stays within 3 % of the buoyancy.
#include "isph/fluid_solver.h"

#ifdef _OPENMP
#include <omp.h>
#endif

#include "isph/operators.h"
#include "isph/porous_resistance.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>

namespace isph {

namespace {

// The small-cluster rule of detect_free_surface(): a pair of interior particles ties their
// clusters only if it is closer than this many h. The cubic spline's gradient at q = 1.9 is 1 %
// of a nearest neighbour's (0.75 (2 - q)^2 against 0.75 at q = 1), so the PPE coupling of such a
// pair, ~grad W / r, is below 0.5 %: a group held to the rest by such links alone is nearly a
// floating group, and its pressure, its sources over the weak coupling, grows with 1 / coupling
// (three particles tied by one q = 1.97 link got -1.3e7 Pa in the violent impact, and how far
// CG resolved that near-null mode at tolerance 1e-8 depended on the summation order).
constexpr double cluster_link_q = 1.9;
bool cluster_linked(const Neighbourhood &nb, std::size_t i, std::size_t j) {
  const double reach = cluster_link_q * nb.h(i, j);
  return norm2(nb.r_ij(i, j)) < reach * reach;
}

// Disjoint sets over particle indices (union by smaller root, path halving): the connected
// groups of water in the serial PPE (floating groups) and in the free-surface test (small
// interior clusters).
class DisjointSets {
public:
  explicit DisjointSets(std::size_t n) : parent_(n) {
    for (std::size_t i = 0; i < n; ++i) parent_[i] = static_cast<std::uint32_t>(i);
  }
  std::uint32_t root(std::uint32_t i) {
    while (parent_[i] != i) i = parent_[i] = parent_[parent_[i]];
    return i;
  }
  std::uint32_t root(std::size_t i) { return root(static_cast<std::uint32_t>(i)); }
  void join(std::size_t i, std::size_t j) {
    const auto a = root(i), b = root(j);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

private:
  std::vector<std::uint32_t> parent_;
};

// The groups of the first n particles for which member(i) holds, joined by their pairs within
// cluster_link_q h (cluster_linked): the interior clusters and the porous zones' surface groups
// of detect_free_surface (serial runs).
template <class Member>
DisjointSets linked_groups(const Neighbourhood &nb, std::size_t n, Member member) {
  DisjointSets groups(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!member(i)) continue;
    for (auto k = nb.list.begin(i); k < nb.list.end(i); ++k) {
      const auto j = nb.list[k];
      if (member(j) && cluster_linked(nb, i, j)) groups.join(i, j);
    }
  }
  return groups;
}

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

const char *axis_name(int a) { return a == 0 ? "x" : (a == 1 ? "y" : "z"); }

bool is_wall(Kind k) { return k != Kind::fluid; }

// Marrone, Colagrossi, Le Touze & Graziani (2010, J. Comput. Phys. 229) free-surface scan: with
// the outward normal n = -grad C / |grad C| (grad C = sum_j V_j grad W_ij) and the point
// T = x_i + h n, particle i faces open space unless some neighbour j lies in the "umbrella" over
// it: |x_j - x_i| >= sqrt(2) h and |x_j - T| < h, or |x_j - x_i| < sqrt(2) h and its distance
// from the normal axis plus |n . (x_j - T)| is below h. Returns true when a neighbour covers i.
template <class Volume>
bool covered_outward(const Neighbourhood &nb, std::size_t i, double h, Volume volume) {
  Vec3 grad_c;
  for (auto k = nb.list.begin(i); k < nb.list.end(i); ++k) {
    const auto j = nb.list[k];
    grad_c += nb.grad_W(i, j, nb.r_ij(i, j)) * volume(j);
  }
  const double g = norm(grad_c);
  if (!(g > 0.0)) return true; // a full, symmetric support
  const Vec3 normal = grad_c * (-1.0 / g);
  const Vec3 tip = normal * h; // T - x_i
  for (auto k = nb.list.begin(i); k < nb.list.end(i); ++k) {
    const Vec3 r = nb.r_ij(i, nb.list[k]);
    const double d = norm(r);
    if (d >= std::sqrt(2.0) * h) {
      if (norm(r - tip) < h) return true;
    } else {
      const double along = dot(normal, r);
      const double across = norm(r - normal * along);
      if (across + std::abs(along - h) < h) return true;
    }
  }
  return false;
}

} // namespace

FluidSolver::FluidSolver(FluidSettings settings)
    : settings_(std::move(settings)), kernel_(settings_.dimension, settings_.h()) {
  const auto &s = settings_;
  if (!(s.spacing > 0.0)) throw std::invalid_argument("isph: spacing must be > 0");
  if (!(s.density > 0.0)) throw std::invalid_argument("isph: rho must be > 0");
  if (s.viscosity < 0.0) throw std::invalid_argument("isph: nu must be >= 0");
  if (s.gamma < 0.0 || s.gamma > 1.0) throw std::invalid_argument("isph: gamma must be in [0, 1]");
  if (!(s.free_surface_ratio > 0.0 && s.free_surface_ratio < 1.0))
    throw std::invalid_argument("isph: free_surface ratio must be in (0, 1)");
  const int dims = s.dimension;
  for (int a = 0; a < dims; ++a) {
    const double L = s.box.length(a);
    if (!(L > 0.0))
      throw std::invalid_argument(std::string("isph: box has no extent along ") + axis_name(a));
    const double cells = L / s.spacing;
    if (std::abs(cells - std::round(cells)) > 1e-6 * cells)
      throw std::invalid_argument(std::string("isph: spacing ") + std::to_string(s.spacing) +
                                  " does not divide the box length " + std::to_string(L) +
                                  " along " + axis_name(a));
    if (s.box.periodic[a] && (s.wall[2 * a] || s.wall[2 * a + 1]))
      throw std::invalid_argument(std::string("isph: axis ") + axis_name(a) +
                                  " is periodic and cannot carry walls");
    if (s.box.periodic[a] && L < 2.0 * s.support())
      throw std::invalid_argument(std::string("isph: periodic axis ") + axis_name(a) +
                                  " must be at least 2 r_e = " + std::to_string(2 * s.support()) +
                                  " long");
  }
  for (int a = 0; a < 3; ++a)
    if (s.mean_pressure_gradient[a] != 0.0 && !(a < dims && s.box.periodic[a]))
      throw std::invalid_argument(std::string("isph: a mean pressure gradient needs a periodic axis; ") +
                                  axis_name(a) + " is not one");
  if (dims == 2 && (s.wall[4] || s.wall[5]))
    throw std::invalid_argument("isph: a 2-d fluid lies in the x-y plane; it has no z walls");
  if (s.added_mass_every < 1)
    throw std::invalid_argument("isph: added_mass_every must be >= 1 (fluid steps between the added-mass estimates)");
  for (const auto &zone : s.levels) {
    if (up_axis() < 0)
      throw std::invalid_argument("isph: level control needs gravity along one axis of the box");
    if (zone.axis == up_axis() || zone.axis < 0 || zone.axis >= dims)
      throw std::invalid_argument("isph: a level zone spans a horizontal axis of the fluid");
    if (!(zone.lo < zone.hi) || zone.lo < s.box.lo[zone.axis] || zone.hi > s.box.hi[zone.axis])
      throw std::invalid_argument("isph: a level zone must lie inside the box, lo < hi");
    if (!(zone.damping_time >= 0.0))
      throw std::invalid_argument("isph: a level zone's damping_time must be >= 0 (0: no sponge)");
  }
  pressure_solver_ = make_pressure_solver(s.ppe_solver);
  lattice_sum_ = lattice_kernel_sum(kernel_, s.spacing);
  lattice_moment_ = lattice_gradient_moment(kernel_, s.spacing);
  surface_gradient_ = lattice_surface_gradient(kernel_, s.spacing);
  {
    // Neighbours of a site of a full lattice (the reference of the free-surface count).
    const int reach = static_cast<int>(std::ceil(s.support() / s.spacing));
    const double re2 = s.support() * s.support() / (s.spacing * s.spacing);
    lattice_neighbours_ = 0;
    for (int a = -reach; a <= reach; ++a)
      for (int b = -reach; b <= reach; ++b)
        for (int c = (s.dimension == 3 ? -reach : 0); c <= (s.dimension == 3 ? reach : 0); ++c) {
          const double d2 = double(a * a + b * b + c * c);
          if (d2 > 0.0 && d2 < re2) ++lattice_neighbours_;
        }
  }
  eta2_ = 1e-4 * (0.5 * s.h()) * (0.5 * s.h()); // Eq. (21): eta^2 = 0.0001 (h/2)^2
  // The cell grid covers the box and its wall layers on bounded axes, with one layer to spare.
  const double margin = (s.layers() + 1) * s.spacing;
  for (int a = 0; a < 3; ++a) {
    if (a < dims) {
      grid_lo_[a] = s.box.lo[a] - margin;
      grid_hi_[a] = s.box.hi[a] + margin;
    } else {
      grid_lo_[a] = grid_hi_[a] = 0.5 * (s.box.lo[a] + s.box.hi[a]);
    }
  }
}

// Calls visit(site index, position) for every lattice site lo + (k + 1/2) r0 of the box; in 2-d
// the sites lie in the plane z = the box's mid-height. Site indices run x fastest.
template <class Visit> void FluidSolver::for_each_site(Visit &&visit) const {
  const auto &s = settings_;
  const int dims = s.dimension;
  int n[3] = {1, 1, 1};
  for (int a = 0; a < dims; ++a) n[a] = static_cast<int>(std::lround(s.box.length(a) / s.spacing));
  std::size_t index = 0;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i, ++index)
        visit(index, Vec3(s.box.lo.x + (i + 0.5) * s.spacing, s.box.lo.y + (j + 0.5) * s.spacing,
                          dims == 3 ? s.box.lo.z + (k + 0.5) * s.spacing : grid_lo_.z));
}

std::size_t FluidSolver::site_total() const {
  std::size_t total = 1;
  for (int a = 0; a < settings_.dimension; ++a)
    total *= static_cast<std::size_t>(std::lround(settings_.box.length(a) / settings_.spacing));
  return total;
}

// Scene building on a decomposed solver would add every particle on every rank.
void FluidSolver::refuse_if_decomposed(const char *what) const {
  if (decomposition_)
    throw std::logic_error(std::string("isph: ") + what + " must come before decompose()");
}

std::size_t FluidSolver::fill(const std::function<bool(const Vec3 &)> &inside) {
  refuse_if_decomposed("fill");
  const double mass = settings_.density * settings_.particle_volume();
  std::size_t added = 0;
  for_each_site([&](std::size_t, const Vec3 &r) {
    if (!inside(r)) return;
    particles_.add(next_id_++, Kind::fluid, r, mass);
    ++added;
  });
  return added;
}

std::size_t FluidSolver::build_walls() {
  refuse_if_decomposed("build_walls");
  const auto &s = settings_;
  const int dims = s.dimension;
  const int layers = s.layers();
  int lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
  for (int a = 0; a < dims; ++a) {
    const int n = static_cast<int>(std::lround(s.box.length(a) / s.spacing));
    lo[a] = s.box.periodic[a] ? 0 : -layers;
    hi[a] = s.box.periodic[a] ? n : n + layers;
  }
  const double mass = s.density * s.particle_volume();
  std::size_t added = 0;
  for (int k = lo[2]; k < hi[2]; ++k)
    for (int j = lo[1]; j < hi[1]; ++j)
      for (int i = lo[0]; i < hi[0]; ++i) {
        const int index[3] = {i, j, k};
        bool outside = false, walled = true;
        for (int a = 0; a < dims; ++a) {
          const int n = static_cast<int>(std::lround(s.box.length(a) / s.spacing));
          if (index[a] < 0) { outside = true; walled = walled && s.wall[2 * a]; }
          if (index[a] >= n) { outside = true; walled = walled && s.wall[2 * a + 1]; }
        }
        if (!outside || !walled) continue;
        Vec3 r(s.box.lo.x + (i + 0.5) * s.spacing, s.box.lo.y + (j + 0.5) * s.spacing,
               dims == 3 ? s.box.lo.z + (k + 0.5) * s.spacing : grid_lo_.z);
        particles_.add(next_id_++, Kind::wall, r, mass);
        ++added;
      }
  return added;
}

std::size_t FluidSolver::add_solid(const std::function<bool(const Vec3 &)> &solid) {
  refuse_if_decomposed("add_solid");
  std::size_t added = 0;
  // Fluid already inside the obstacle becomes wall; the obstacle's empty sites get wall particles.
  std::vector<std::uint8_t> occupied(site_total(), 0);
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    if (particles_.kind[i] != Kind::fluid) continue;
    occupied[site_of(particles_.position[i])] = 1;
    if (solid(particles_.position[i])) {
      particles_.kind[i] = Kind::wall;
      ++added;
    }
  }
  const double mass = settings_.density * settings_.particle_volume();
  for_each_site([&](std::size_t index, const Vec3 &r) {
    if (occupied[index] || !solid(r)) return;
    particles_.add(next_id_++, Kind::wall, r, mass);
    ++added;
  });
  if (added > 0) solid_obstacles_.push_back(solid);
  return added;
}

std::size_t FluidSolver::add_porous_zone(const std::function<bool(const Vec3 &)> &inside,
                                         double porosity, double d50) {
  if (!(porosity > 0.0 && porosity < 1.0))
    throw std::invalid_argument("isph: porous zone porosity must be in (0, 1)");
  if (!(d50 > 0.0)) throw std::invalid_argument("isph: porous zone d50 must be > 0");
  if (prepared_) throw std::logic_error("isph: porous zones must be added before the first step");
  refuse_if_decomposed("add_porous_zone");
  if (!grains_.empty()) throw std::logic_error("isph: porous zones must be added before the grains");
  const double volume = (1.0 - porosity) * settings_.particle_volume();
  std::size_t added = 0;
  for_each_site([&](std::size_t, const Vec3 &r) {
    if (!inside(r)) return;
    solids_.add(r, volume, d50);
    ++added;
  });
  zone_points_ = solids_.size();
  solids_moved_ = true;
  return added;
}

void FluidSolver::set_grains(SolidPhase grains, const GrainOptions &options) {
  const std::size_t n = grains.size();
  if (grains.volume.size() != n || grains.diameter.size() != n || grains.velocity.size() != n)
    throw std::invalid_argument("isph: grains: positions, volumes, diameters and velocities differ in count");
  for (std::size_t k = 0; k < n; ++k)
    if (!(grains.volume[k] > 0.0 && grains.diameter[k] > 0.0))
      throw std::invalid_argument("isph: grains: every grain needs a volume and a diameter > 0");
  if (!(options.porosity_floor >= 0.0 && options.porosity_floor < 1.0))
    throw std::invalid_argument("isph: grains: porosity floor must be in [0, 1)");
  if (!(options.solid_scale > 0.0 && options.solid_scale <= 1.0))
    throw std::invalid_argument("isph: grains: solid scale must be in (0, 1]");
  if (grains.mass.empty()) grains.mass.assign(n, 0.0);
  if (grains.mass.size() != n)
    throw std::invalid_argument("isph: grains: masses and positions differ in count");
  for (double m : grains.mass)
    if (!(m >= 0.0 && std::isfinite(m)))
      throw std::invalid_argument("isph: grains: every grain's mass must be finite and >= 0");
  grains_ = std::move(grains);
  grain_options_ = options;
  solids_.position.resize(zone_points_);
  solids_.volume.resize(zone_points_);
  solids_.diameter.resize(zone_points_);
  solids_.velocity.resize(zone_points_);
  for (std::size_t k = 0; k < n; ++k) {
    solids_.add(grains_.position[k], grains_.volume[k], grains_.diameter[k]);
    solids_.velocity.back() = grains_.velocity[k];
  }
  solids_moved_ = true;
}

std::size_t FluidSolver::add_moving_walls(const std::vector<Vec3> &positions, std::size_t *removed) {
  if (restored_) { // the state holds the blocks, with the water around them already removed
    if (walls_claimed_ >= wall_blocks_.size())
      throw std::invalid_argument("isph: restart: the checkpoint holds " + std::to_string(wall_blocks_.size()) +
                                  " moving-wall blocks, this scene adds more");
    const std::size_t b = walls_claimed_++;
    if (wall_blocks_[b].force.size() != positions.size())
      throw std::invalid_argument("isph: restart: moving-wall block " + std::to_string(b + 1) + " has " +
                                  std::to_string(wall_blocks_[b].force.size()) + " particles in the checkpoint, " +
                                  std::to_string(positions.size()) + " atoms here");
    if (removed) *removed = 0;
    return b;
  }
  if (prepared_) throw std::logic_error("isph: moving walls must be added before the first step");
  if (decomposition_) throw std::logic_error("isph: moving walls must be added before decompose()");
  // Water closer than r0/2 to a wall particle would sit inside the body: remove it.
  const double reach = 0.5 * settings_.spacing;
  PointBins bins;
  bins.build(positions, settings_.box, reach, grid_lo_, grid_hi_);
  std::vector<std::uint32_t> keep;
  keep.reserve(particles_.size());
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    bool inside = false;
    if (particles_.kind[i] == Kind::fluid)
      bins.for_each_near(particles_.position[i], [&](std::uint32_t, const Vec3 &) { inside = true; });
    if (!inside) keep.push_back(static_cast<std::uint32_t>(i));
  }
  if (removed) *removed = particles_.size() - keep.size();
  removed_by_walls_ += static_cast<long>(particles_.size() - keep.size());
  particles_.reorder(keep);
  particles_.resize(keep.size());
  WallBlock block;
  block.first_id = next_id_;
  const double mass = settings_.density * settings_.particle_volume();
  for (const Vec3 &r : positions) particles_.add(next_id_++, Kind::moving_wall, settings_.box.wrap(r), mass);
  block.force.assign(positions.size(), Vec3());
  wall_blocks_.push_back(std::move(block));
  locate_moving_walls();
  return wall_blocks_.size() - 1;
}

// The block a moving-wall particle id belongs to (-1 for none) and its place in the block.
std::int64_t FluidSolver::wall_block_of_id(std::int64_t id, std::size_t *member) const {
  for (std::size_t b = 0; b < wall_blocks_.size(); ++b) {
    const std::int64_t k = id - wall_blocks_[b].first_id;
    if (k >= 0 && k < static_cast<std::int64_t>(wall_blocks_[b].force.size())) {
      if (member) *member = static_cast<std::size_t>(k);
      return static_cast<std::int64_t>(b);
    }
  }
  return -1;
}

// Each block's members are the particles with ids first_id, first_id + 1, ...: find where the
// cell sort put them. Decomposed runs: among the owned particles (call with no ghosts present);
// the members another rank owns get no_particle.
void FluidSolver::locate_moving_walls() {
  if (wall_blocks_.empty()) return;
  for (auto &block : wall_blocks_) block.index.assign(block.force.size(), no_particle);
  for (std::size_t i = 0; i < owned(); ++i) {
    if (particles_.kind[i] != Kind::moving_wall) continue;
    std::size_t k = 0;
    const std::int64_t b = wall_block_of_id(particles_.id[i], &k);
    if (b >= 0) wall_blocks_[static_cast<std::size_t>(b)].index[k] = i;
  }
}

// The block of each particle (owned and ghosts), -1 for none.
std::vector<std::int64_t> FluidSolver::moving_wall_block_of() const {
  std::vector<std::int64_t> block_of(particles_.size(), -1);
  for (std::size_t i = 0; i < particles_.size(); ++i)
    if (particles_.kind[i] == Kind::moving_wall) block_of[i] = wall_block_of_id(particles_.id[i]);
  return block_of;
}

void FluidSolver::move_walls(std::size_t b, const std::vector<Vec3> &positions,
                             const std::vector<Vec3> &velocities, const std::vector<Vec3> &accelerations) {
  if (b >= wall_blocks_.size()) throw std::invalid_argument("isph: no such moving-wall block");
  auto &block = wall_blocks_[b];
  const std::size_t n = block.index.size();
  if (positions.size() != n || velocities.size() != n || accelerations.size() != n)
    throw std::invalid_argument("isph: moving walls: the block has " + std::to_string(n) +
                                " particles, the update a different count");
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = block.index[k];
    if (i == no_particle) continue; // another rank's
    particles_.position[i] = settings_.box.wrap(positions[k]);
    particles_.velocity[i] = velocities[k];
    particles_.acceleration[i] = accelerations[k];
    if (settings_.dimension == 2) particles_.position[i].z = grid_lo_.z;
  }
}

// Eq. (32): <eps_f>_i = 1 - sum_{solids k} V_sk W_ik / (1 - sum_{walls j} m_j/rho_f W_ij), with
// the grain diameter seen by i as the V_s W-weighted mean of the solids' diameters. Skipped in
// scenes without solids (porosity stays 1). Floored at porosity_min (and at the grains' floor).
// With grains, the solids' V_s W-weighted mean velocity is v_s in the relative velocity of
// Eq. (9). A wall particle takes the kernel average of its water neighbours' porosity: it
// stands in for the medium next to it (see Neighbourhood::mass). The result is also the medium
// porosity of the apparent volumes (operator_density).
void FluidSolver::compute_porosity() {
  if (solids_.empty()) return;
  ++effect_runs_.porosity;
  const auto &s = settings_;
  // The solids within reach of each particle's own support 2 h_i (variable smoothing: up to the
  // largest h_i, as the neighbour lists); with the fixed 2 h a particle whose h_i had grown
  // (water that entered a zone) missed the solids beyond 2 h and saw too high a porosity.
  double radius = s.support();
  if (variable_smoothing())
    for (double h : smoothing_) radius = std::max(radius, 2.0 * h);
  if (solids_moved_ || has_grains() || radius > solid_radius_) {
    solid_bins_.build(solids_.position, s.box, radius, grid_lo_, grid_hi_);
    solid_radius_ = radius;
    solids_moved_ = false;
  }
  // Decomposed runs: the owned particles (every rank holds all the fixed zones' solids), then
  // their ghosts (the walls' average reads ghost water; the later sums read the medium there).
  const std::size_t n = owned();
  const bool grains = has_grains();
  const bool rate = grains && grain_options_.porosity_rate;
  if (grains) {
    solid_weight_.assign(n, 0.0);
    solid_velocity_.assign(n, Vec3());
    packing_porosity_.assign(n, 1.0);
  }
  if (rate) floored_.assign(n, 0);
  const double floor = std::max(s.porosity_min, grains ? grain_options_.porosity_floor : 0.0);
  const double scale = grains ? grain_options_.solid_scale : 1.0;
  const Neighbourhood nb = neighbourhood();
  int threads = 1;
#ifdef _OPENMP
  threads = omp_get_max_threads();
#endif
  if (grains) { // the pairs, for couple_grains
    solid_pairs_.resize(static_cast<std::size_t>(threads));
    for (auto &buffer : solid_pairs_) buffer.clear();
    solid_pairs_thread_.assign(n, 0);
    solid_pairs_begin_.assign(n, 0);
    solid_pairs_end_.assign(n, 0);
  }
#pragma omp parallel for schedule(static) num_threads(threads)
  for (std::size_t i = 0; i < n; ++i) {
    if (particles_.kind[i] != Kind::fluid) continue;
    double solid = 0.0, diameter = 0.0;
    Vec3 velocity;
    double packed = 0.0; // the solid fraction of Eq. (32), the grains' share scaled by c
    int thread = 0;
#ifdef _OPENMP
    thread = omp_get_thread_num();
#endif
    auto *pairs = grains ? &solid_pairs_[static_cast<std::size_t>(thread)] : nullptr;
    if (pairs) {
      solid_pairs_thread_[i] = static_cast<std::uint32_t>(thread);
      solid_pairs_begin_[i] = pairs->size();
    }
    solid_bins_.for_each_near(particles_.position[i], [&](std::uint32_t k, const Vec3 &r) {
      const double W = own_W(i, norm(r));
      if (pairs) pairs->push_back({k, W});
      const double w = solids_.volume[k] * W;
      solid += w;
      packed += k < zone_points_ ? w : scale * w;
      diameter += w * solids_.diameter[k];
      velocity += solids_.velocity[k] * w;
    });
    if (pairs) solid_pairs_end_[i] = pairs->size();
    double wall = 0.0;
    for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
      const auto j = neighbours_[k];
      if (!is_wall(particles_.kind[j])) continue;
      wall += particles_.mass[j] / s.density * nb.W(i, j, norm(nb.r_ij(i, j)));
    }
    const double open = std::max(1.0 - wall, 1e-6);
    const double unfloored = 1.0 - packed / open;
    particles_.porosity[i] = std::clamp(unfloored, floor, 1.0);
    if (rate) floored_[i] = unfloored <= floor; // the grains' motion does not change eps_i
    particles_.grain_diameter[i] = solid > 0.0 ? diameter / solid : 0.0;
    if (grains) {
      solid_weight_[i] = solid;
      solid_velocity_[i] = solid > 0.0 ? velocity / solid : Vec3();
      packing_porosity_[i] = std::clamp(unfloored, 0.0, 1.0);
    }
  }
  if (grains) solid_pairs_step_ = steps_;
  if (decomposition_) decomposition_->update_ghosts(particles_.porosity, particles_.grain_diameter);
  // A wall particle stands in for the medium next to it: the kernel average of its water
  // neighbours' porosity (see Neighbourhood::mass).
#pragma omp parallel for schedule(static)
  for (std::size_t w = 0; w < n; ++w) {
    if (!is_wall(particles_.kind[w])) continue;
    double sum = 0.0, weight = 0.0;
    for (auto k = neighbours_.begin(w); k < neighbours_.end(w); ++k) {
      const auto j = neighbours_[k];
      if (is_wall(particles_.kind[j])) continue;
      const double W = nb.W(w, j, norm(nb.r_ij(w, j)));
      sum += W * particles_.porosity[j];
      weight += W;
    }
    particles_.porosity[w] = weight > 0.0 ? sum / weight : 1.0;
  }
  if (decomposition_) decomposition_->update_ghosts(particles_.porosity);
  medium_porosity_ = particles_.porosity;
}

// Once, before the first step: neighbours, porosity and (for the water filled in at the start)
// the apparent mass eps rho r0^d of Eq. (35)-(36), so that a lattice in a porous zone starts at
// its apparent density.
void FluidSolver::prepare() {
  if (prepared_) return;
  build_neighbours();
  if (porous()) {
    compute_porosity();
    // Eq. (35)-(36): a lattice particle keeps the volume r0^d, so its mass is eps rho_f r0^d with
    // eps Eq. (32)'s porosity there (see operator_density).
    const double volume = settings_.particle_volume();
    for (std::size_t i = 0; i < owned(); ++i)
      if (particles_.kind[i] == Kind::fluid)
        particles_.mass[i] = medium_porosity_[i] * settings_.density * volume;
    // The smoothing lengths follow the new masses (decomposed: so do the ghosts' masses and the
    // ghost layer's reach).
    if (decomposition_) build_ghost_layer();
    build_neighbours();
    compute_porosity();
  }
  compute_density();
  detect_free_surface();
  if (porous()) compute_head();
  prepared_ = true;
}

// Eq. (56): Delta H_i = p_i / (rho_f |g|) + Delta z_i, with p = p' + G . x (the mean gradient G
// of a periodic column) and Delta z the height above head_datum along -g. Eq. (57):
// i_i = <grad Delta H>_i = (<grad p'>_i + G) / (rho_f |g|) + e_up, with the corrector's pressure
// gradient (the last step's; 0 before the first): the height term's gradient is e_up exactly,
// where the symmetric form of Eq. (57) would differentiate the jump of z across a periodic
// boundary and carry the lattice error of Eq. (29).
void FluidSolver::compute_head() {
  ++effect_runs_.piezo_head;
  const auto &s = settings_;
  const std::size_t n = owned(), all = particles_.size();
  const double g = norm(s.gravity);
  piezo_head_.assign(all, 0.0);
  hydraulic_gradient_.assign(all, Vec3());
  if (g == 0.0) return;
  const Vec3 up = s.gravity * (-1.0 / g);
  const Vec3 &G = s.mean_pressure_gradient;
  const bool have_gradient = pressure_gradient_.size() == all;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 &x = particles_.position[i];
    piezo_head_[i] = (particles_.pressure[i] + dot(G, x)) / (s.density * g) + dot(up, x) - s.head_datum;
    if (particles_.kind[i] != Kind::fluid) continue;
    const Vec3 grad_p = have_gradient ? pressure_gradient_[i] : Vec3();
    hydraulic_gradient_[i] = (grad_p + G) / (s.density * g) + up;
  }
  // Decomposed: the owners' values at the ghosts too (a wall's pressure, and so its head, is
  // the owner's kernel average).
  if (decomposition_) decomposition_->update_ghosts(piezo_head_, hydraulic_gradient_);
}

void FluidSolver::sort_by_cell() {
  const auto &order = neighbours_.sort_order(particles_.position, settings_.box,
                                             settings_.support(), grid_lo_, grid_hi_);
  particles_.reorder(order);
}

Neighbourhood FluidSolver::neighbourhood() const {
  Neighbourhood nb{particles_, neighbours_, kernel_, settings_.box, eta2_};
  if (!medium_porosity_.empty()) nb.porosity = &medium_porosity_;
  if (variable_smoothing()) nb.smoothing = &smoothing_;
  return nb;
}

bool FluidSolver::variable_smoothing() const {
  return settings_.smoothing_follows_volume && porous();
}

// W(r, h_i): the kernel of particle i alone (sums over points that are not particles: solids).
double FluidSolver::own_W(std::size_t i, double r) const {
  return variable_smoothing() ? kernel_.value(r, smoothing_[i]) : kernel_.value(r);
}

// Smoothing length of each particle in porous scenes: h_i = (h / r0) V_hat_i^(1/d), with the
// apparent volume V_hat_i = m_i / (eps_i rho_f) of Eq. (36) (Eq. (32) of the last
// step), capped at 1.6 h (and at a quarter of a periodic axis). Water that flows from open water into a porous zone keeps its mass
// rho_f r0^d, so its apparent volume swells to r0^d / eps (Fig. 3 of the paper) and its
// neighbours spread out: with the fixed h = 1.2 r0 a particle that entered a zone of eps 0.45
// in 2-d keeps only 6-8 neighbours and its pressure and velocity swing (the inflowing face of a
// porous dam, Liu et al. 1999, blew up at 0.4 s). Scaling h with the particle's own spacing
// keeps the neighbour count of the lattice; lattice water (mass eps rho r0^d in a zone, rho r0^d
// in open water) keeps h = 1.2 r0. Walls keep h.
void FluidSolver::compute_smoothing() {
  if (!variable_smoothing()) return;
  const auto &s = settings_;
  const std::size_t n = particles_.size();
  double cap = 1.6 * s.h(); // and the lists' reach 2 h within half of a periodic axis
  for (int a = 0; a < s.dimension; ++a)
    if (s.box.periodic[a]) cap = std::min(cap, 0.25 * s.box.length(a));
  const double h0 = s.h(), exponent = 1.0 / s.dimension;
  smoothing_.assign(n, h0);
  for (std::size_t i = 0; i < n; ++i) {
    if (particles_.kind[i] != Kind::fluid) continue;
    const double eps = particles_.porosity[i]; // Eq. (32) of the last step
    const double volume = particles_.mass[i] / (eps * s.density);
    smoothing_[i] = std::clamp(s.smoothing_ratio * std::pow(volume, exponent), h0, std::max(h0, cap));
  }
}

// The neighbour search radius from smoothing_ (compute_smoothing first): r_e = 2 h, or with
// variable smoothing 2 max h_i (walls keep h). Decomposed runs: over the owned particles of all
// ranks (collective), the same on every rank and the reach of the ghost layer.
double FluidSolver::search_radius() const {
  double radius = settings_.support();
  if (variable_smoothing())
    for (std::size_t i = 0; i < owned(); ++i) radius = std::max(radius, 2.0 * smoothing_[i]);
  return decomposition_ ? decomposition_->max(radius) : radius;
}

// Decomposed runs: the ghost layer within the search radius of the owned particles (all fields
// current there; h_i is a function of the particle's own fields, so a ghost's is its owner's).
// A radius wider than a sub-box (variable smoothing: up to 3.2 h) is refused on every rank by
// build_ghosts, naming the widths.
void FluidSolver::build_ghost_layer() {
  if (decomposition_->has_ghosts()) decomposition_->drop_ghosts(particles_);
  compute_smoothing();
  decomposition_->build_ghosts(particles_, search_radius());
}

// Lists for the fluid and for the wall particles near it; walls far from water get none.
void FluidSolver::build_neighbours() {
  compute_smoothing();
  const std::size_t n = particles_.size();
  active_.resize(n);
  for (std::size_t i = 0; i < n; ++i) active_[i] = particles_.kind[i] == Kind::fluid;
  if (!decomposition_) {
    neighbours_.build(particles_.position, settings_.box, search_radius(), grid_lo_, grid_hi_, &active_);
    return;
  }
  // Over owned + ghosts: every axis bounded (the ghosts are the periodic images), the grid grown
  // by the ghost layer on periodic axes. Ghost water is active too, so that an owned wall whose
  // only water neighbours are ghosts gets its list; only the owned particles' lists are read.
  Box bounded = settings_.box;
  Vec3 lo = grid_lo_, hi = grid_hi_;
  for (int a = 0; a < 3; ++a)
    if (bounded.periodic[a]) {
      bounded.periodic[a] = false;
      if (a >= settings_.dimension) continue; // 2-d: z is one cell
      lo[a] -= decomposition_->cutoff();
      hi[a] += decomposition_->cutoff();
    }
  // The ghost layer's reach: the serial radius, reduced over the ranks.
  neighbours_.build(particles_.position, bounded, decomposition_->cutoff(), lo, hi, &active_);
}

// Stage 0 of a step: decomposed runs send the particles that left this rank's region to their
// new owners (positions wrapped) before the cell sort of the owned particles, and build the
// ghost layer within the kernel support after it (every Particles field is current there).
void FluidSolver::exchange_particles() {
  if (decomposition_) decomposition_->migrate(particles_);
  const bool sort = settings_.sort_every > 0 && steps_ % settings_.sort_every == 0;
  if (sort) sort_by_cell();
  if (sort || decomposition_) locate_moving_walls();
  if (decomposition_) build_ghost_layer();
}

void FluidSolver::decompose(Decomposition decomposition) {
  // The conditions are the same on every rank (same scene, same settings): all throw together.
  const auto refuse = [](bool bad, const std::string &what) {
    if (bad) throw std::invalid_argument("isph: not decomposed over MPI ranks: " + what);
  };
  refuse(decomposition_ != nullptr, "the fluid is decomposed already");
  refuse((prepared_ || steps_ > 0) && !restored_, "decompose() must come before the first step");
  refuse(settings_.dimension == 2 && decomposition.grid()[2] != 1,
         "a 2-d fluid split along z (the processor grid must be 1 along z)");
  const auto names = distributed_pressure_solver_names();
  if (std::find(names.begin(), names.end(), settings_.ppe_solver) == names.end()) {
    std::string valid;
    for (const auto &name : names) valid += (valid.empty() ? "" : ", ") + name;
    refuse(true, "PPE solver '" + settings_.ppe_solver + "' (over ranks: " + valid + ")");
  }
  distributed_solver_ = make_distributed_pressure_solver(settings_.ppe_solver, decomposition.communicator());
  // Each rank keeps the particles it owns; a state restored from a checkpoint of this rank count
  // the rows its rank wrote, in their order (some may have left the sub-box in the step that
  // wrote them: the next step's migration sends them on, as it would have without the restart).
  std::vector<std::uint32_t> keep;
  const std::size_t ranks = static_cast<std::size_t>(decomposition.ranks());
  std::int64_t written = 0, first = 0;
  for (std::size_t r = 0; r < restored_counts_.size(); ++r) {
    if (r == static_cast<std::size_t>(decomposition.rank())) first = written;
    written += restored_counts_[r];
  }
  // The writer's sub-boxes must be these: its rows within one sub-box of this rank's region
  // (the next migration delivers them), else every rank takes the particles it owns. The
  // restored state is the same on every rank, so every rank takes the same branch.
  const auto near = [&decomposition, this](const Vec3 &x) {
    for (int a = 0; a < 3; ++a) {
      const double w = decomposition.sub_hi()[a] - decomposition.sub_lo()[a];
      bool ok = false;
      for (int image = -1; image <= 1 && !ok; ++image) {
        if (image != 0 && !settings_.box.periodic[a]) continue;
        const double xa = x[a] + image * settings_.box.length(a);
        ok = xa >= decomposition.region_lo()[a] - w && xa < decomposition.region_hi()[a] + w;
      }
      if (!ok) return false;
    }
    return true;
  };
  bool rows_of_the_writer = restored_ && restored_counts_.size() == ranks &&
                            written == static_cast<std::int64_t>(particles_.size());
  if (rows_of_the_writer) {
    long long far = 0;
    for (std::int64_t i = first; i < first + restored_counts_[static_cast<std::size_t>(decomposition.rank())]; ++i) {
      keep.push_back(static_cast<std::uint32_t>(i));
      far += !near(particles_.position[static_cast<std::size_t>(i)]);
    }
    rows_of_the_writer = decomposition.sum(far) == 0;
  }
  if (!rows_of_the_writer) {
    keep.clear();
    for (std::size_t i = 0; i < particles_.size(); ++i)
      if (decomposition.owns(particles_.position[i])) keep.push_back(static_cast<std::uint32_t>(i));
  }
  keep_particles(keep);
  if (decomposition.rank() != 0) wall_reflections_ = 0; // each rank counts its own from here
  restored_counts_.clear();
  decomposition_ = std::make_unique<Decomposition>(std::move(decomposition));
  locate_moving_walls();
}

// Keeps the particles `keep` (indices in increasing order) and the rows of the per-particle
// fields of the last step (or of a restored state) that are sized to the particles.
void FluidSolver::keep_particles(const std::vector<std::uint32_t> &keep) {
  const std::size_t n = particles_.size();
  const auto rows = [&keep, n](auto &field) {
    if (field.size() != n) return;
    for (std::size_t k = 0; k < keep.size(); ++k) field[k] = field[keep[k]];
    field.resize(keep.size());
  };
  rows(medium_porosity_);
  each_step_output([&rows](auto &field, int) { rows(field); });
  particles_.reorder(keep);
  particles_.resize(keep.size());
}

void FluidSolver::rebuild_neighbours() {
  if (decomposition_) { // the ghost layer at the restored positions, owned particles migrated
    decomposition_->migrate(particles_);
    locate_moving_walls();
    build_ghost_layer();
    // The per-particle outputs of a porous scene do not follow the migration: the head of
    // each particle again, from its pressure (the last corrector's <grad p> left out).
    if (porous()) {
      pressure_gradient_.clear();
      compute_head();
    }
  }
  build_neighbours();
}

void FluidSolver::update_neighbours_and_density() {
  if (decomposition_) { // the ghost layer at the current positions
    decomposition_->migrate(particles_);
    locate_moving_walls();
    build_ghost_layer();
  }
  if (!prepared_) { prepare(); return; }
  build_neighbours();
  compute_porosity();
  compute_density();
  detect_free_surface();
}

// Numerical apparent density <rho_hat_f>_i = eps_i rho_f C_i / C_lattice, with the volume
// summation C_i = sum_j V_hat_j W_ij (own volume included), V_hat_j = m_j / rho_hat_j the
// apparent volume of Eq. (36): the apparent density eps_i rho_f scaled by how much the apparent
// volumes around i are compressed (C_i above its perfect-lattice value) or stretched. In open
// water it is the summation density sum_j m_j W_ij / C_lattice; where the porosity varies it is
// not the summation of the masses, which would smooth the porosity a second time (the masses
// carry eps_j) and leave a spurious source in Eq. (31) across every porosity gradient, so that
// still water over or around grains would not stay still. Eq. (31) compares it with eps rho_f.
void FluidSolver::compute_density() {
  const Neighbourhood nb = neighbourhood();
  const std::size_t n = owned();
  const double inv_lattice = 1.0 / lattice_sum_;
  const double rho = settings_.density;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (particles_.kind[i] != Kind::fluid) {
      particles_.apparent_density[i] = 0.0;
      continue;
    }
    double volume_sum = particles_.mass[i] / operator_density(i) * nb.W(i, i, 0.0);
    for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
      const auto j = neighbours_[k];
      volume_sum += nb.mass(i, j) / operator_density(j) * nb.W(i, j, norm(nb.r_ij(i, j)));
    }
    particles_.apparent_density[i] = particles_.porosity[i] * rho * volume_sum * inv_lattice;
  }
  if (decomposition_) decomposition_->update_ghosts(particles_.apparent_density); // V_j of the PPE
}

// The density that turns a particle's mass into its volume in the SPH sums, Eq. (35)-(36):
// rho_hat = eps rho_f with eps the porosity of Eq. (32) at the particle, the same eps as in the
// position update Eq. (30), the resistance and C_r. Lattice water starts with the mass
// eps rho_f r0^d (prepare), so every particle has the volume r0^d at the start, across a zone's
// edge too; water that moves across the edge swells and shrinks with the kernel-smoothed eps
// as it moves, continuously. (The zone's own porosity at the particle's lattice site, a step,
// made the volume and the intrinsic velocity of a particle jump by 1/eps in one step as it
// crossed the edge: each crossing jolted its neighbours' summation density by up to ~10 %, the
// band stretched and compressed, and water at nu = 0.01 flowing through a block broke down,
// tests/validation/test_porous_channel.py.) A wall particle stands in for the medium next to it.
double FluidSolver::operator_density(std::size_t j) const {
  return medium_porosity_.empty() ? settings_.density : medium_porosity_[j] * settings_.density;
}

// Index of the lattice site nearest to x, clamped into the box (x fastest, as for_each_site).
std::size_t FluidSolver::site_of(const Vec3 &x) const {
  std::size_t index = 0, stride = 1;
  for (int a = 0; a < settings_.dimension; ++a) {
    const int count = static_cast<int>(std::lround(settings_.box.length(a) / settings_.spacing));
    const int k = std::clamp(
        static_cast<int>(std::floor((x[a] - settings_.box.lo[a]) / settings_.spacing)), 0, count - 1);
    index += stride * static_cast<std::size_t>(k);
    stride *= static_cast<std::size_t>(count);
  }
  return index;
}

// Free surface: a particle whose kernel support is not filled by fluid and walls, i.e. whose
// summation density falls below free_surface_ratio of eps rho_f, gets the Dirichlet condition
// p = 0. On a regular lattice the surface row has about 0.6 and the row below about 0.9 of the
// bulk value, while bulk particles of a flow stay within a few per cent: 0.95 marks the top one or
// two rows and no interior particle. Isolated splash particles are surface particles too, so
// they never enter the PPE with an empty row.
//
// In porous media (eps_i < 1) the density test alone is not enough: water that flows into a bed
// speeds up to U/eps within the kernel-smoothed edge, and the band where its spacing grows sits
// a few per cent below its apparent density (0.947 at the bottom of the fluidised bed in water,
// r0 = 0.5 cm), so a whole layer inside a full periodic column was flagged (p = 0 in the middle
// of the water), flipped back and forth and threw the pressure by several times the drive. There
// a particle below the ratio is a free-surface particle only if nothing covers it on the side of
// its outward normal (covered_outward, Marrone et al. 2010): the top row of a surface in a
// porous zone is, the stretched band is not (nor, in 2-d, the row under the top row).
// With the keyword unsaturated (off by default; cases/dambreak_porous sets 0.8), water below
// unsaturated_ratio of eps rho_f is a free-surface particle there even when covered, if a
// free-surface particle is among its neighbours (mark_unsaturated): a seepage
// front that runs into a bed ahead of the saturated water leaves it sparse in the pores (0.7-0.8
// of eps rho_f; a lattice surface row's density is ~0.6, the row below ~0.9), reached by the
// pore air at p = 0. Kept interior, such a particle is a PPE row with a cut-off support (where,
// we read it, Eq. (29)'s 2 p_i grad C pushes it by its own pressure): in the Liu porous dam
// break at r0 = 0.892 cm a particle at 0.74-0.79 of eps rho_f inside the dam, covered, saw its
// divergence source flip sign and double every step from step 305 (-1.7e4 ... +8.9e5) until it
// was thrown (session 15; 6 of 11 draws at dt x 0.90-1.10 finished before, 8 with this rule).
// Sparse water with no surface particle near is left to the PPE: in a saturated column that a
// bed leaves faster than the water follows (without porosity_rate, the porosity's rate is not
// in the PPE source), it is sparse with no air to reach it (the piped bed of tests/stability
// without porosity_rate: the water's volume dips 6.1 % without this rule, 9.1 % with it and no neighbour condition, 8.8 % as built: the
// density test alone already flags layers of that column). Not the default: in the breakwater's
// stage 3 (scripts/run) it held the piping off, one sphere piped by 1.0 s (first at 0.916 s)
// against 1483 from 0.504 s without it, which is not understood yet.
//
// A particle with fewer water neighbours than a quarter of a full lattice's neighbours is a
// free-surface particle too, whatever its density short of compressed (see compressed()): in a
// porous zone a single particle of water that came in from open water (mass rho r0^d against eps rho r0^d there) reaches the zone's
// apparent density with its own mass and one neighbour, and would otherwise enter the PPE as a
// two-particle closed volume. In open water (eps = 1) wall particles do not count: they fill a
// support, but the wall condition carries the particle's own pressure (Neumann), so they anchor
// nothing, and a film one or two particles thick along a wall is a free jet at p ~ 0. Counted
// with them, the two leading particles of a dam-break front skating on the floor (0.34 r0 apart,
// one of them with just the other as water neighbour, density 0.95-1.08 with the wall's share)
// were interior rows held to the rest by one link at q = 1.8, got p ~ 60 rho g H and were thrown
// (the violent impact at dt x 1.05; the dam break at a/r0 = 80). A corner site of a lattice has 7
// of 20 water neighbours in 2-d and 16 of 56 in 3-d, so water along walls and in corners stays
// in. Inside a porous zone the walls still count: water along a floor there is seepage carried
// by the pore pressure, and counting water only flagged the thin seepage film under the Liu dam
// at coarse spacing (its profile error at r0 = 1.784 cm went from 8.7 % to 21.6 %).
// Compressed water: a particle whose apparent density is above compressed_ratio (1.05) of
// eps rho_f, as far above as the free-surface test's 0.95 is below. It is never a free-surface
// particle by the neighbour count or the cluster size below, only by the density test (which it
// fails): the PPE must see it. Water pushed into a wall corner at p = 0 piles up there
// unopposed, because a free-surface particle's pressure gradient does not hold it off the walls:
// in the violent impact at H/r0 = 60 six particles reached 2.2 rho_f in the end-wall corner, two of
// them 0.001 r0 apart, and when the wave arrived and turned them interior the pressure went from
// +1.9e4 to -3.9e5 Pa in one step and one left at 79 m/s; at H/r0 = 30 a corner pile at
// 1.4-1.8 rho_f was slammed in one step at the first impact. Seen at once, the pile gets the
// pressure that parts it while it forms (session 14, docs/robustness.md).
// Open water only: inside a porous zone a lone particle that came in from open water is above
// the zone's apparent density by its own mass (see detect_free_surface), and the count must
// keep it a surface particle there. Nor next to a moving wall: the film squeezed between a
// body and the floor, made PPE rows, shook the heavy box resting on the floor
// (tests/validation/test_floating_box.py: |v_z| 1.18 cm/s against its 0.2; with the film at
// p = 0 as before, 0.005 cm/s).
bool FluidSolver::compressed(std::size_t i) const {
  if (particles_.porosity[i] < 1.0 ||
      !(particles_.apparent_density[i] > settings_.compressed_ratio * settings_.density))
    return false;
  for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k)
    if (particles_.kind[neighbours_[k]] == Kind::moving_wall) return false;
  return true;
}

void FluidSolver::detect_free_surface() {
  const std::size_t n = owned();
  const double ratio = settings_.free_surface_ratio;
  const std::uint32_t fewest = static_cast<std::uint32_t>(lattice_neighbours_ / 4);
  const bool variable = variable_smoothing();
  const Neighbourhood nb = neighbourhood();
  const bool unsaturated = settings_.unsaturated_ratio > 0.0 && porous();
  if (unsaturated) unsaturated_.assign(n, 0); // read by mark_unsaturated only
  const bool connected = settings_.porous_surface_connected && porous();
  if (connected) porous_candidate_.assign(n, 0); // read by keep_connected_porous_surface only
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (particles_.kind[i] != Kind::fluid) { particles_.free_surface[i] = 0; continue; }
    const double target = particles_.porosity[i] * settings_.density;
    // Open water: water neighbours only (walls fill a support but do not anchor a row); in a
    // porous zone, walls too (see above). Only count < fewest matters: stop at fewest.
    const bool open_water = particles_.porosity[i] >= 1.0;
    std::uint32_t count = 0;
    for (auto k = neighbours_.begin(i); k < neighbours_.end(i) && count < fewest; ++k) {
      const auto j = neighbours_[k];
      if (j == i || (open_water && particles_.kind[j] != Kind::fluid)) continue;
      // variable smoothing: the lists reach the largest support; count the pair's own only
      count += !variable || norm(nb.r_ij(i, j)) < 2.0 * nb.h(i, j);
    }
    bool surface = particles_.apparent_density[i] < ratio * target;
    if (surface && particles_.porosity[i] < 1.0) {
      const double h = variable ? smoothing_[i] : settings_.h();
      surface = !covered_outward(nb, i, h, [&](std::size_t j) { return nb.mass(i, j) / operator_density(j); });
      if (unsaturated)
        unsaturated_[i] = !surface && particles_.apparent_density[i] < settings_.unsaturated_ratio * target;
    }
    particles_.free_surface[i] = surface || (count < fewest && !compressed(i));
    if (connected) porous_candidate_[i] = surface && particles_.porosity[i] < 1.0 && count >= fewest;
  }
  if (connected) keep_connected_porous_surface(); // collective in decomposed runs
  if (unsaturated) mark_unsaturated(); // collective in decomposed runs
  // Interior water (not compressed) in a cluster of fewer than half a kernel's worth of
  // particles (a lone particle skating along a wall into a corner or up a wall, where the wall
  // fills its support; a few particles at the tip of a front entering a porous zone) would be PPE rows coupled to each
  // other and to p = 0 neighbours only: their pressure is then their source alone, tens of
  // rho g H for one step, and they are thrown off (the Lobovsky impact: a particle skating up
  // the wall shot across the tank at 8 m/s; the Liu dam break). Such clusters are surface too.
  // Only pairs closer than cluster_link_q h tie a cluster (see its definition).
  const std::size_t smallest = std::max<std::size_t>(3, static_cast<std::size_t>(lattice_neighbours_ / 2));
  auto &surface = particles_.free_surface;
  if (decomposition_) decomposition_->update_ghosts(surface);
  const auto interior = [&](std::size_t i) { return particles_.kind[i] == Kind::fluid && !surface[i]; };
  if (decomposition_) {
    mark_small_clusters_across_ranks(smallest);
    return;
  }
  DisjointSets clusters = linked_groups(nb, n, interior);
  std::vector<std::uint32_t> members(n, 0);
  for (std::size_t i = 0; i < n; ++i)
    if (interior(i)) ++members[clusters.root(i)];
  for (std::size_t i = 0; i < n; ++i)
    if (interior(i) && members[clusters.root(i)] < smallest && !compressed(i)) surface[i] = 1;
}

// porous_surface connected: a free-surface particle of a porous zone by the density test alone
// (porous_candidate_) keeps its flag only if its group of free-surface particles (linked by
// pairs within cluster_link_q h, as the clusters below) holds a free-surface particle of open
// water or has at least half a kernel's worth of members (a water table inside a bed, with no
// open water, is such a sheet); the others are interior rows. Measured on the breakwater's
// stage 1 at water's viscosity (nu = 0.01 cm2/s, r0 = 1 cm, session 18): the stream under the
// caisson leaves bands of the mound's water at 0.93-0.94 of eps rho_f with an empty umbrella
// on one side (17 water neighbours where the saturated mound has ~28); a row of five of them
// across the slab turned free surface (p = 0), or back, and the heads of all the piezometers
// in the mound jumped together by 1-21 cm (of the 14.5 cm head difference) and came back over
// 5-12 steps. No air reaches them; as PPE rows they take the pressure that closes the gap.
void FluidSolver::keep_connected_porous_surface() {
  const std::size_t n = owned();
  const std::size_t smallest = std::max<std::size_t>(3, static_cast<std::size_t>(lattice_neighbours_ / 2));
  auto &surface = particles_.free_surface;
  const auto flagged = [&](std::size_t i) { return particles_.kind[i] == Kind::fluid && surface[i] != 0; };
  const auto open_water = [&](std::size_t i) { return flagged(i) && particles_.porosity[i] >= 1.0; };
  long lifted = 0;
  if (decomposition_) {
    const Decomposition &d = *decomposition_;
    d.update_ghosts(surface);
    std::vector<std::int64_t> key(particles_.size(), -1);
    for (std::size_t i = 0; i < key.size(); ++i)
      if (flagged(i)) key[i] = particles_.id[i];
    const std::vector<std::int64_t> cluster = clusters_linked(key);
    std::vector<std::int64_t> labels;
    for (std::size_t i = 0; i < n; ++i)
      if (key[i] >= 0) labels.push_back(cluster[i]);
    labels = d.union_over_ranks(std::move(labels)); // sorted, each label once
    const auto index = [&labels](std::int64_t label) {
      return static_cast<std::size_t>(std::lower_bound(labels.begin(), labels.end(), label) - labels.begin());
    };
    std::vector<double> members(labels.size(), 0.0), anchors(labels.size(), 0.0);
    for (std::size_t i = 0; i < n; ++i) {
      if (key[i] < 0) continue;
      members[index(cluster[i])] += 1.0;
      if (open_water(i)) anchors[index(cluster[i])] += 1.0;
    }
    d.sum(members);
    d.sum(anchors);
    for (std::size_t i = 0; i < n; ++i) {
      if (!porous_candidate_[i] || key[i] < 0) continue;
      const std::size_t c = index(cluster[i]);
      if (anchors[c] > 0.0 || members[c] >= static_cast<double>(smallest)) continue;
      surface[i] = 0;
      ++lifted;
    }
    lifted = static_cast<long>(d.sum(static_cast<long long>(lifted)));
    d.update_ghosts(surface);
  } else {
    DisjointSets links = linked_groups(neighbourhood(), n, flagged);
    std::vector<std::uint32_t> members(n, 0);
    std::vector<std::uint8_t> anchored(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
      if (!flagged(i)) continue;
      ++members[links.root(i)];
      if (open_water(i)) anchored[links.root(i)] = 1;
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (!porous_candidate_[i] || !flagged(i)) continue;
      const auto root = links.root(i);
      if (anchored[root] || members[root] >= smallest) continue;
      surface[i] = 0;
      ++lifted;
    }
  }
  porous_surface_kept_interior_ = lifted;
}

// Sparse covered water in a porous zone (unsaturated_ flags it in detect_free_surface) next to
// a free-surface particle is a free-surface particle too (see detect_free_surface). Read from
// the flags before this pass, so that it does not spread from one sparse particle to the next.
void FluidSolver::mark_unsaturated() {
  const std::size_t n = owned();
  auto &surface = particles_.free_surface;
  if (decomposition_) decomposition_->update_ghosts(surface);
  std::vector<std::size_t> open;
  for (std::size_t i = 0; i < n; ++i) {
    if (!unsaturated_[i] || surface[i]) continue;
    for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
      const auto j = neighbours_[k];
      if (particles_.kind[j] == Kind::fluid && surface[j]) { open.push_back(i); break; }
    }
  }
  for (const std::size_t i : open) surface[i] = 1;
}

// Decomposed runs: the small interior clusters of detect_free_surface() as the connected
// components over all ranks (keys: particle ids), their sizes summed over the ranks.
void FluidSolver::mark_small_clusters_across_ranks(std::size_t smallest) {
  const Decomposition &d = *decomposition_;
  const std::size_t owned_count = owned(), n = particles_.size();
  auto &surface = particles_.free_surface;
  std::vector<std::int64_t> key(n, -1);
  for (std::size_t i = 0; i < n; ++i)
    if (particles_.kind[i] == Kind::fluid && !surface[i]) key[i] = particles_.id[i];
  // Only the pairs within cluster_link_q h_ij tie clusters, as in the serial test (not every
  // pair of the lists, which connected_components would join).
  const std::vector<std::int64_t> cluster = clusters_linked(key);
  std::vector<std::int64_t> labels;
  for (std::size_t i = 0; i < owned_count; ++i)
    if (key[i] >= 0) labels.push_back(cluster[i]);
  labels = d.union_over_ranks(std::move(labels));
  std::vector<double> members(labels.size(), 0.0);
  const auto index = [&labels](std::int64_t label) {
    return static_cast<std::size_t>(std::lower_bound(labels.begin(), labels.end(), label) - labels.begin());
  };
  for (std::size_t i = 0; i < owned_count; ++i)
    if (key[i] >= 0) members[index(cluster[i])] += 1.0;
  d.sum(members);
  for (std::size_t i = 0; i < owned_count; ++i)
    if (key[i] >= 0 && members[index(cluster[i])] < static_cast<double>(smallest) && !compressed(i)) surface[i] = 1;
  d.update_ghosts(surface);
}

// The small clusters over the ranks: the serial test joins only the pairs within cluster_link_q
// h_ij (with variable smoothing the lists reach 2 max h_i, and a pair beyond its own support
// joined clusters that the serial run keeps apart, 0.55 s into cases/dambreak_porous at r0 = 1 cm;
// with fixed smoothing too since the links are cut at 1.9 h). Each particle's label:
// the smallest id of its cluster over all ranks (-1 where key is). The clusters this rank sees
// (union-find over the owned particles' pairs, a particle held twice one node), then their
// smallest labels handed between owners and ghosts until no owned label changes.
std::vector<std::int64_t> FluidSolver::clusters_linked(const std::vector<std::int64_t> &key) const {
  const Decomposition &d = *decomposition_;
  const Neighbourhood nb = neighbourhood();
  const std::size_t n = key.size(), owned_count = owned();
  DisjointSets local(n);
  std::vector<std::uint32_t> member;
  for (std::size_t i = 0; i < n; ++i) {
    if (key[i] < 0) continue;
    member.push_back(static_cast<std::uint32_t>(i));
    if (i >= owned_count) continue;
    for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
      const auto j = neighbours_[k];
      if (key[j] >= 0 && cluster_linked(nb, i, j)) local.join(i, j);
    }
  }
  std::sort(member.begin(), member.end(), [&key](std::uint32_t a, std::uint32_t b) { return key[a] < key[b]; });
  for (std::size_t m = 1; m < member.size(); ++m)
    if (key[member[m]] == key[member[m - 1]]) local.join(member[m], member[m - 1]);
  std::vector<std::int64_t> label = key, smallest(n);
  for (long long changed = 1; changed > 0; changed = d.sum(changed)) {
    for (std::uint32_t i : member) smallest[local.root(i)] = std::numeric_limits<std::int64_t>::max();
    for (std::uint32_t i : member) smallest[local.root(i)] = std::min(smallest[local.root(i)], label[i]);
    changed = 0;
    for (std::uint32_t i : member) {
      changed += i < owned_count && label[i] != smallest[local.root(i)];
      label[i] = smallest[local.root(i)];
    }
    d.update_ghosts(label);
  }
  return label;
}

// Predictor, Eq. (23), with the resistance Eq. (6) taken point-implicitly: with
// beta_i = C_r/eps + dt (a + b |v_D^n|),
//   v_D* = [C_r/eps v_D^n + dt (g + nu_E lap v_D^n)] / beta_i,
// and the corrector divides by the same beta_i, so a dt >> 1 (fine sand) stays stable and the
// steady state is exactly g = (a + b |v_D|) v_D (Darcy-Forchheimer). At eps = 1, beta = 1 and
// this is v* = v^n + dt (g + nu lap v^n). A level zone's sponge adds its rate c to the
// resistance, beta_i += dt c (level_damping): not the paper's, a numerical absorber of the
// buffer zones; it leaves water at rest at rest. Wall particles get the predicted velocity described
// at the top of this file (divided by the fluid neighbour's beta where it is used).
void FluidSolver::predict(double dt) {
  const auto &s = settings_;
  const Vec3 body = s.body_force(); // g - G / rho_f
  const Neighbourhood nb = neighbourhood();
  const std::size_t n = owned(), all = particles_.size();
  predicted_velocity_.resize(all);
  beta_.assign(all, 1.0);
  const auto &kind = particles_.kind;
  const auto &v = particles_.velocity;
  const auto &porosity = particles_.porosity;
  const bool no_slip = s.no_slip;
  const bool viscous = s.viscosity > 0.0;
  const bool turbulent = viscous && s.smagorinsky > 0.0;
  const bool porous_scene = porous();
  const bool grains = has_grains();
  if (grains) resistance_.assign(n, 0.0);
  // The velocity a neighbour j shows particle i in the viscous terms: a no-slip wall the
  // velocity that puts v = v_w on the wall itself, 2 v_w - (Shepard average of the water around
  // it) (Adami, Hu & Adams 2012; with v_w alone the no-slip plane sits inside the wall layers and
  // a 20-particle Poiseuille channel runs 15 % fast); a slip wall i's (no shear across it).
  if (viscous && no_slip) extrapolate_wall_velocity(nb);
  const auto wall_value = [&](std::size_t i, std::size_t j) {
    if (!is_wall(kind[j])) return v[j];
    return no_slip ? wall_velocity_[j] : v[i];
  };
  if (turbulent) compute_eddy_viscosity(nb, wall_value);
  if (grains || porous_scene) ++effect_runs_.resistance;
  bool sponge = false; // level zones with damping: a linear resistance c in beta_i, implicitly
  for (const LevelZone &zone : s.levels) sponge = sponge || zone.damping_time > 0.0;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (is_wall(kind[i])) {
      predicted_velocity_[i] = v[i] + (body - particles_.acceleration[i]) * dt;
      continue;
    }
    const double eps = porosity[i];
    const double damping = sponge ? dt * level_damping(particles_.position[i]) : 0.0;
    Vec3 acceleration = body;
    if (viscous) {
      // Eq. (21) applied to each velocity component with nu_E of Eq. (5); a no-slip wall
      // contributes its own velocity, a slip wall nothing.
      const auto density = [&](std::size_t j) {
        return operator_density(j);
      };
      const auto value = [&](std::size_t j) { return wall_value(i, j); };
      if (!turbulent) {
        acceleration += laplacian_volume<Vec3>(nb, i, density, value) *
                        effective_viscosity(s.viscosity, 0.0, eps);
      } else {
        // Eq. (5) with a nu_T that varies from particle to particle: the pair viscosity
        // nu_f + (nu_T,i + nu_T,j) / 2 inside the sum of Eq. (21), the SPH form of
        // div((nu_f + nu_T) grad v_D), which conserves momentum pair by pair. A wall neighbour
        // takes i's nu_T.
        const auto pair_viscosity = [&](std::size_t j) {
          const double nu_t = 0.5 * (eddy_viscosity_[i] + (is_wall(kind[j]) ? eddy_viscosity_[i] : eddy_viscosity_[j]));
          return effective_viscosity(s.viscosity, nu_t, eps);
        };
        acceleration += laplacian_volume<Vec3>(nb, i, density, value, pair_viscosity);
      }
    }
    if (grains) {
      // Eq. (9)-(12) on the relative Darcy velocity u = v_D - eps v_s, point-implicitly:
      // beta_i v_D* = C_r/eps v_D^n + dt (g + nu_E lap v_D + K eps v_s), K from |u^n|.
      const double c_r = inertial_coefficient(eps);
      const Vec3 solid_darcy = solid_velocity_[i] * eps;
      const double K = relative_resistance(s.alpha, s.beta, s.viscosity, eps,
                                           particles_.grain_diameter[i], norm(v[i] - solid_darcy));
      resistance_[i] = K;
      beta_[i] = c_r / eps + dt * K + damping;
      predicted_velocity_[i] = (v[i] * (c_r / eps) + (acceleration + solid_darcy * K) * dt) / beta_[i];
    } else if (!porous_scene || eps >= 1.0) {
      beta_[i] = 1.0 + damping;
      predicted_velocity_[i] = (v[i] + acceleration * dt) / beta_[i];
    } else {
      const double d50 = particles_.grain_diameter[i];
      const double c_r = inertial_coefficient(eps);                      // Eq. (4)
      const double a = linear_resistance(s.alpha, s.viscosity, eps, d50); // Eq. (7)
      const double b = nonlinear_resistance(s.beta, eps, d50);            // Eq. (8)
      beta_[i] = c_r / eps + dt * (a + b * norm(v[i])) + damping;         // Eq. (6), implicit
      predicted_velocity_[i] = (v[i] * (c_r / eps) + acceleration * dt) / beta_[i];
    }
    if (s.dimension == 2) predicted_velocity_[i].z = 0.0;
  }
  // The PPE reads both at the neighbours (divergence, pair coefficients).
  if (decomposition_) decomposition_->update_ghosts(predicted_velocity_, beta_);
}

// wall_velocity_[w] = 2 v_w - sum_f v_f W_wf / sum_f W_wf over the fluid neighbours f of each
// wall particle w (v_w where it has none), the no-slip wall velocity of the viscous terms.
void FluidSolver::extrapolate_wall_velocity(const Neighbourhood &nb) {
  const std::size_t n = owned();
  const auto &kind = particles_.kind;
  const auto &v = particles_.velocity;
  wall_velocity_.resize(particles_.size());
#pragma omp parallel for schedule(static)
  for (std::size_t w = 0; w < n; ++w) {
    wall_velocity_[w] = v[w];
    if (!is_wall(kind[w])) continue;
    Vec3 sum;
    double weight = 0.0;
    for (auto k = nb.list.begin(w); k < nb.list.end(w); ++k) {
      const auto f = nb.list[k];
      if (is_wall(kind[f])) continue;
      const double W = nb.W(w, f, norm(nb.r_ij(w, f)));
      sum += v[f] * W;
      weight += W;
    }
    if (weight > 0.0) wall_velocity_[w] = v[w] * 2.0 - sum / weight;
  }
  if (decomposition_) decomposition_->update_ghosts(wall_velocity_);
}

// The Smagorinsky eddy viscosity of Eq. (5) at each fluid particle, nu_T = (Cs r0)^2 |S|, |S| from
// the corrected velocity gradient (walls as the viscous term sees them); 0 at wall particles.
template <class WallValue>
void FluidSolver::compute_eddy_viscosity(const Neighbourhood &nb, WallValue wall_value) {
  ++effect_runs_.turbulence;
  const std::size_t n = owned();
  eddy_viscosity_.assign(particles_.size(), 0.0);
  const auto density = [&](std::size_t j) { return operator_density(j); };
  const double cs = settings_.smagorinsky, delta = settings_.spacing;
  double largest = 0.0;
#pragma omp parallel for schedule(static) reduction(max : largest)
  for (std::size_t i = 0; i < n; ++i) {
    if (is_wall(particles_.kind[i])) continue;
    const auto value = [&](std::size_t j) { return wall_value(i, j); };
    const auto G = vector_gradient(nb, i, density, value, 0.25);
    eddy_viscosity_[i] = smagorinsky_viscosity(cs, delta, strain_rate_magnitude(G));
    largest = std::max(largest, eddy_viscosity_[i]);
  }
  max_eddy_viscosity_ = largest;
  if (decomposition_) {
    decomposition_->update_ghosts(eddy_viscosity_);
    max_eddy_viscosity_ = decomposition_->max(largest);
  }
}

// Stabilized PPE, Eq. (31) with Eq. (26)-(27), as the SPD system -<lap p> = -source over the
// fluid particles that are not on the free surface.
void FluidSolver::assemble_ppe(double dt) {
  const auto &s = settings_;
  const Vec3 body = s.body_force(); // g - G / rho_f
  const Neighbourhood nb = neighbourhood();
  const std::size_t n = particles_.size();
  const auto &kind = particles_.kind;
  const auto &surface = particles_.free_surface;
  const auto &porosity = particles_.porosity;
  const double rho = s.density;

  // Unknowns: fluid particles off the free surface. A group of them that touches no free-surface
  // particle (a closed or periodic volume, water pocketed against a wall) has a pure Neumann
  // problem: its matrix is singular with the constant as null vector. Such a floating group keeps
  // every equation; its right-hand side is made compatible (mean removed) and, after the solve,
  // its lowest pressure is set to 0, the level a closed volume leaves free.
  ppe_row_.assign(n, -1);
  auto unknown = [&](std::size_t i) { return kind[i] == Kind::fluid && !surface[i]; };
  ppe_particle_.clear();
  floating_.clear();
  if (decomposition_) {
    // The owned unknowns and whether each has a free-surface neighbour; the groups are found
    // across ranks.
    const std::size_t owned_count = owned();
    std::vector<std::uint8_t> is_unknown(owned_count, 0), anchored(owned_count, 0);
    for (std::size_t i = 0; i < owned_count; ++i) {
      if (!unknown(i)) continue;
      is_unknown[i] = 1;
      for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
        const auto j = neighbours_[k];
        if (kind[j] == Kind::fluid && !unknown(j)) anchored[i] = 1;
      }
    }
    number_unknowns_across_ranks(is_unknown, anchored);
  } else {
    DisjointSets groups(n);
    std::vector<std::uint8_t> anchored(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
      if (!unknown(i)) continue;
      for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
        const auto j = neighbours_[k];
        if (kind[j] != Kind::fluid) continue;
        if (!unknown(j)) { anchored[i] = 1; continue; }
        groups.join(i, j);
      }
    }
    for (std::size_t i = 0; i < n; ++i)
      if (unknown(i) && anchored[i]) anchored[groups.root(i)] = 1;
    std::vector<int> group_of_root(n, -1);
    for (std::size_t i = 0; i < n; ++i) {
      if (!unknown(i)) continue;
      const auto r = groups.root(i);
      ppe_row_[i] = static_cast<int>(ppe_particle_.size());
      ppe_particle_.push_back(i);
      if (!anchored[r]) {
        if (group_of_root[r] < 0) {
          group_of_root[r] = static_cast<int>(floating_.size());
          floating_.emplace_back();
        }
        floating_[group_of_root[r]].push_back(ppe_row_[i]);
      }
    }
  }
  pinned_ = floating_.size();
  const int rows = static_cast<int>(ppe_particle_.size());
  auto &A = ppe_matrix_;
  A.rows = rows;
  A.row_start.assign(rows + 1, 0);
  for (int r = 0; r < rows; ++r) {
    const std::size_t i = ppe_particle_[r];
    int count = 1;
    for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k)
      count += ppe_row_[neighbours_[k]] >= 0;
    A.row_start[r + 1] = A.row_start[r] + count;
  }
  A.column.resize(A.row_start[rows]);
  A.value.resize(A.row_start[rows]);
  ppe_rhs_.resize(rows);
  ppe_solution_.resize(rows);

  const auto apparent = [&](std::size_t j) { return porosity[j] * rho; };
  // The moving grains' porosity rate (add_porosity_rate): the solid flux (1 - eps_j) v_sj.
  const bool mixture = has_grains() && grain_options_.porosity_rate;
  if (mixture) {
    solid_flux_.assign(n, Vec3());
    for (std::size_t j = 0; j < owned(); ++j)
      if (kind[j] == Kind::fluid) solid_flux_[j] = solid_velocity_[j] * (1.0 - porosity[j]);
    if (decomposition_) decomposition_->update_ghosts(solid_flux_);
  }
#pragma omp parallel for schedule(static)
  for (int r = 0; r < rows; ++r) {
    const std::size_t i = ppe_particle_[r];
    const double rho_hat_i = apparent(i);
    const double beta_i = beta_[i];
    // Row i is multiplied by its apparent volume V_i = m_i / rho_hat_i: V_i V_j is symmetric where
    // volumes differ (water that entered a porous zone swells to r0^d / eps), so CG sees a
    // symmetric matrix; the equations are unchanged.
    const double row_volume = particles_.mass[i] / operator_density(i);
    // One pass over the neighbours gives both the divergence of the predicted Darcy velocity
    // (Eq. (26), the volume form of divergence_volume) and the Laplacian's coefficients
    // (Eq. (27), laplacian_volume_coefficient), from one r_ij, kernel gradient and volume V_j.
    // A moving wall's velocity enters through the Neumann term (its value is v*_i here); a
    // fixed wall's is its own plus the body force it does not feel.
    const Vec3 v_i = predicted_velocity_[i];
    double div = 0.0, div_solid = 0.0; // the water's, the solids' flux (add_porosity_rate)
    // The known wall terms, subtracted from the source in the neighbours' order once the
    // divergence is complete (the order of the two-pass assembly, to the last bit).
    static thread_local std::vector<double> wall_terms;
    wall_terms.clear();
    int slot = A.row_start[r] + 1;
    double diagonal = 0.0;
    for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
      const auto j = neighbours_[k];
      const Vec3 rij = nb.r_ij(i, j);
      const double r2 = norm2(rij);
      const double factor = nb.gradient_factor(i, j, std::sqrt(r2));
      const double volume_j = nb.mass(i, j) / operator_density(j);
      const double laplacian = 2.0 * volume_j * r2 * factor / (r2 + nb.eta2);
      Vec3 v_j = predicted_velocity_[j];
      if (kind[j] == Kind::moving_wall) v_j = v_i;
      else if (is_wall(kind[j]))
        v_j = particles_.velocity[j] + (body - particles_.acceleration[j]) * (dt / beta_i);
      div += volume_j * dot(v_j - v_i, rij * factor);
      if (mixture && kind[j] == Kind::fluid) div_solid += volume_j * dot(solid_flux_[j] - solid_flux_[i], rij * factor);
      if (is_wall(kind[j])) {
        // Known wall term: c (p_w - p_i) with the hydrostatic extension.
        wall_terms.push_back(laplacian / beta_i * wall_extension(i, j, rij, dt));
        continue;
      }
      const double c = laplacian * 0.5 * (1.0 / beta_i + 1.0 / beta_[j]);
      diagonal += c;
      if (ppe_row_[j] >= 0) {
        A.column[slot] = ppe_row_[j];
        A.value[slot] = -c * row_volume;
        ++slot;
      } // free-surface neighbour: p_j = 0 adds only to the diagonal
    }
    // Eq. (31): C_r/eps (rho_f/dt div + gamma (rho_hat - <rho_hat>)/dt^2). The factor C_r/eps
    // (here beta, which adds the implicit resistance) moves into the Laplacian as the pair
    // coefficient K_ij = (1/beta_i + 1/beta_j) / 2: the same as Eq. (31) inside a uniform zone;
    // where beta jumps (open water on a porous layer) it is the mean that makes still water, with
    // v* = g dt / beta on both sides, an exact discrete solution. Eq. (31) as written (K = 1,
    // source times beta_i) is not: it drives spurious flow at the interface.
    if (mixture && !floored_[i]) div += div_solid;
    double source = rho / dt * div +
                    s.gamma * (rho_hat_i - particles_.apparent_density[i]) / (dt * dt);
    for (const double term : wall_terms) source -= term;
    A.column[A.row_start[r]] = r;
    A.value[A.row_start[r]] = diagonal * row_volume;
    ppe_rhs_[r] = -source * row_volume;
    ppe_solution_[r] = particles_.pressure[i]; // warm start
  }
  if (mixture) add_porosity_rate();
  remove_floating_means(ppe_rhs_);
  if (decomposition_) { // the owned rows with global columns
    auto &D = distributed_matrix_;
    D.first_row = ppe_first_row_;
    D.global_rows = static_cast<std::int64_t>(ppe_global_rows_);
    D.rows = rows;
    D.row_start = A.row_start;
    D.column.resize(A.column.size());
    for (std::size_t k = 0; k < A.column.size(); ++k) D.column[k] = ppe_global_[A.column[k]];
    D.value = A.value;
    if (mixture) merge_rate_entries(ppe_first_row_, D.row_start, D.column, D.value);
  } else if (mixture) {
    merge_rate_entries(0, A.row_start, A.column, A.value);
  }
}

// The porosity's rate of moving grains (GrainOptions::porosity_rate). The paper's Eq. (3),
// div(v_D) = 0, holds where the porosity is steady; with moving grains the water's continuity
// is d(eps)/dt + div(v_D) = 0 (Eq. (2) at a fixed point, rho_hat = eps rho_f), and with the
// solids' own, d(1 - eps)/dt + div((1 - eps) v_s) = 0, it is the mixture's:
//     div(v_D + (1 - eps) v_s) = 0.
// assemble_ppe takes the solid flux S_j = (1 - eps_j) v_sj (eps_j of Eq. (32) as the water sees
// it; v_sj its V_s W-weighted solid velocity, solid_flux_) through the same SPH divergence as
// the water's predicted velocity: water that moves with the grains then makes no source at all,
// whatever the kernel sums at a bed's edge (rows whose eps_i the porosity floor holds get none:
// there the water does not see the grains move; walls add no solid flux). Taken with the grains'
// velocities at the step's start alone, this makes the coupling unstable: the pressure that moves
// the displaced water aside acts back on the grains within the next DEM sub-steps, and a light
// bed (rho_s 1.1; the water it must move outweighs it) reversed its velocity every fluid step,
// growing x2 a step. So the grains' response to the new pressure enters the PPE here. Over the
// step a grain's velocity becomes v_k + dt / m_k (F_k(p) - F_k(p^n)); to first order the rate of
// eps_i it adds is sum_k g_ik . dt (F_k(p) - F_k(p^n)) / m_k with the kernel form of Eq. (32),
//     g_ik = d eps_i / d v_k = (1 - eps_i) / sum_k' V_sk' W_ik' V_sk (-W'(r)/r) (x_k - x_i)
// (the same rate as the divergence of S to first order, on one support instead of two; used for
// the whole rate, it left the water of a bed carried at 5 cm/s a gap above the bed's top that
// grew until a layer there was taken for a free surface), and the pressure force
// on the grain the adjoint of the rate, F_k(p) = sum_i V_i p_i g_ik ~ -V_sk grad p (the pressure's
// work on the grains is sum_i V_i p_i d eps_i/dt); p^n is the last step's pressure (the warm
// start). Row i of the PPE (times V_i) then gains the Schur-complement term
//     rho sum_k V_i V_j g_ik . g_jk / m_k p_j,
// symmetric positive semi-definite (the matrix stays SPD; its pattern grows to the rows two
// supports apart), and its right-hand side V_i rho sum_k g_ik . F_k(p^n) / m_k. The response is
// free: contacts, drag and the buoyancy's kernel average are left out of it (they are in the
// velocity the next step starts from). A grain with m_k = 0 moves as it is told (a frozen
// mound: at rest; fix move: at its prescribed velocity) and adds no term here.
void FluidSolver::add_porosity_rate() {
  ++effect_runs_.porosity_rate;
  const double rho = settings_.density;
  auto &A = ppe_matrix_;
  const int rows = A.rows;
  const bool variable = variable_smoothing();
  rate_rows_.resize(grains_.size());
  for (auto &list : rate_rows_) list.clear();
  std::vector<double> volume(rows);
  for (int r = 0; r < rows; ++r) {
    const std::size_t i = ppe_particle_[r];
    volume[r] = particles_.mass[i] / operator_density(i);
    if (floored_[i] || !(solid_weight_[i] > 0.0)) continue;
    const double scale = (1.0 - particles_.porosity[i]) / solid_weight_[i];
    solid_bins_.for_each_near(particles_.position[i], [&](std::uint32_t k, const Vec3 &x) {
      if (k < zone_points_) return;
      const std::size_t g = k - zone_points_;
      if (!(grains_.mass[g] > 0.0)) return;
      const double r_ik = norm(x);
      const double f = variable ? kernel_.gradient_factor(r_ik, smoothing_[i]) : kernel_.gradient_factor(r_ik);
      const double w = solids_.volume[k] * own_W(i, r_ik);
      if (f != 0.0) rate_rows_[g].push_back({r, x * (scale * solids_.volume[k] * f), w});
    });
  }
  // Per grain, over all ranks: sum_i V_i g_ik and sum_i V_i V_sk W_ik (the correction below),
  // then F_k(p^n).
  const std::size_t G = rate_rows_.size();
  std::vector<double> sums(4 * G, 0.0);
  for (std::size_t g = 0; g < G; ++g)
    for (const auto &e : rate_rows_[g]) {
      for (int a = 0; a < 3; ++a) sums[4 * g + a] += e.rate[a] * volume[e.row];
      sums[4 * g + 3] += e.weight * volume[e.row];
    }
  if (decomposition_) decomposition_->sum(sums);
  std::vector<Vec3> force(G);
  for (std::size_t g = 0; g < G; ++g) {
    // sum_i V_i g_ik = 0, made exact: a grain's motion moves the porosity, it does not change
    // the pores' total volume (and a uniform pressure pushes no grain, so the constant stays the
    // null vector of a closed volume's PPE). The remainder of the disordered sum is taken off
    // in proportion to V_i V_sk W_ik.
    const double weight = sums[4 * g + 3];
    const Vec3 sum(sums[4 * g], sums[4 * g + 1], sums[4 * g + 2]);
    for (auto &e : rate_rows_[g]) {
      if (weight > 0.0) e.rate -= sum * (e.weight / weight);
      force[g] += e.rate * (volume[e.row] * ppe_solution_[e.row]);
    }
  }
  if (decomposition_) decomposition_->sum(force);
  // Decomposed: each grain's entries on the other ranks too, (global row, V_i g_ik), gathered in
  // rank order (serial runs read rate_rows_ itself).
  std::vector<std::vector<std::pair<std::int64_t, Vec3>>> everywhere;
  if (decomposition_) {
    everywhere.resize(G);
    std::vector<double> mine;
    for (std::size_t g = 0; g < G; ++g)
      for (const auto &e : rate_rows_[g]) {
        const Vec3 v = e.rate * volume[e.row];
        mine.insert(mine.end(), {static_cast<double>(g), static_cast<double>(ppe_global_[e.row]), v.x, v.y, v.z});
      }
    const std::vector<double> all = decomposition_->gather(mine);
    for (std::size_t k = 0; k + 4 < all.size(); k += 5)
      everywhere[static_cast<std::size_t>(all[k])].emplace_back(static_cast<std::int64_t>(all[k + 1]),
                                                               Vec3(all[k + 2], all[k + 3], all[k + 4]));
  }
  rate_entries_.resize(rows);
  for (auto &entries : rate_entries_) entries.clear();
  std::vector<std::pair<std::int64_t, Vec3>> own; // serial: one grain's (row, V_i g_ik), reused
  for (std::size_t g = 0; g < G; ++g) {
    if (rate_rows_[g].empty()) continue;
    if (!decomposition_) {
      own.clear();
      for (const auto &e : rate_rows_[g]) own.emplace_back(e.row, e.rate * volume[e.row]);
    }
    const auto &columns = decomposition_ ? everywhere[g] : own;
    const double response = rho / grains_.mass[g];
    for (const auto &a : rate_rows_[g]) {
      const double scale = response * volume[a.row];
      ppe_rhs_[a.row] += scale * dot(a.rate, force[g]);
      auto &entries = rate_entries_[a.row];
      for (const auto &[column, b] : columns) entries.emplace_back(column, scale * dot(a.rate, b));
    }
  }
}

// The Schur-complement entries of add_porosity_rate added into the PPE's rows (columns global
// rows; serial runs: local = global). Entries in a column the row has are summed into it, the
// others appended; the diagonal stays first.
template <class Column>
void FluidSolver::merge_rate_entries(std::int64_t first_row, std::vector<int> &row_start,
                                     std::vector<Column> &column, std::vector<double> &value) const {
  const int rows = static_cast<int>(row_start.size()) - 1;
  // Marker indices of the columns met: the own rows' directly, the others' (decomposed: other
  // ranks' rows) compacted after them.
  std::unordered_map<std::int64_t, int> compact;
  const auto index = [&](std::int64_t c) {
    if (c >= first_row && c < first_row + rows) return static_cast<int>(c - first_row);
    return rows + compact.emplace(c, static_cast<int>(compact.size())).first->second;
  };
  std::vector<int> start(rows + 1, 0);
  std::vector<Column> merged_column;
  std::vector<double> merged_value;
  merged_column.reserve(column.size());
  merged_value.reserve(value.size());
  std::vector<int> at(rows, -1);
  for (int r = 0; r < rows; ++r) {
    start[r] = static_cast<int>(merged_column.size());
    const auto place = [&](std::int64_t c) -> int & {
      const int k = index(c);
      if (k >= static_cast<int>(at.size())) at.resize(2 * k + 64, -1);
      return at[k];
    };
    for (int k = row_start[r]; k < row_start[r + 1]; ++k) {
      place(column[k]) = static_cast<int>(merged_column.size());
      merged_column.push_back(column[k]);
      merged_value.push_back(value[k]);
    }
    for (const auto &[c, v] : rate_entries_[r]) {
      int &slot = place(c);
      if (slot < 0) {
        slot = static_cast<int>(merged_column.size());
        merged_column.push_back(static_cast<Column>(c));
        merged_value.push_back(v);
      } else {
        merged_value[slot] += v;
      }
    }
    for (int k = start[r]; k < static_cast<int>(merged_column.size()); ++k) place(merged_column[k]) = -1;
  }
  start[rows] = static_cast<int>(merged_column.size());
  row_start = std::move(start);
  column = std::move(merged_column);
  value = std::move(merged_value);
}

// Decomposed runs: global rows for the owned unknowns (Decomposition::number_rows), local
// columns for the ghost unknowns after the owned rows (ppe_global_ maps both to global rows),
// and the floating groups as the connected components of the PPE graph over all ranks that hold
// no anchored unknown, indexed by their labels in the union over the ranks.
void FluidSolver::number_unknowns_across_ranks(const std::vector<std::uint8_t> &unknown,
                                               const std::vector<std::uint8_t> &anchored) {
  const Decomposition &d = *decomposition_;
  const std::size_t owned_count = owned(), n = particles_.size();
  const RowNumbering rows = d.number_rows(unknown);
  const ComponentLabels groups = d.connected_components(rows.row, anchored, neighbours_);
  ppe_global_.clear();
  std::vector<std::int64_t> labels;
  for (std::size_t i = 0; i < owned_count; ++i) {
    if (rows.row[i] < 0) continue;
    ppe_row_[i] = static_cast<int>(ppe_particle_.size());
    ppe_particle_.push_back(i);
    ppe_global_.push_back(rows.row[i]);
    if (!groups.flagged[i]) labels.push_back(groups.label[i]);
  }
  for (std::size_t g = owned_count; g < n; ++g) {
    if (rows.row[g] < 0) continue;
    ppe_row_[g] = static_cast<int>(ppe_global_.size());
    ppe_global_.push_back(rows.row[g]);
  }
  labels = d.union_over_ranks(std::move(labels));
  floating_.assign(labels.size(), {});
  for (std::size_t r = 0; r < ppe_particle_.size(); ++r) {
    const std::size_t i = ppe_particle_[r];
    if (groups.flagged[i]) continue;
    const auto at = std::lower_bound(labels.begin(), labels.end(), groups.label[i]);
    floating_[static_cast<std::size_t>(at - labels.begin())].push_back(static_cast<int>(r));
  }
  ppe_first_row_ = rows.first;
  ppe_global_rows_ = static_cast<std::size_t>(rows.global);
}

// A floating group's right-hand side made compatible: its mean (over all ranks) removed, twice.
// The source of a closed volume is often a large constant (gamma's density term, where the
// summation density of the whole volume sits off rho_hat) over a small varying part; one pass
// leaves a mean of the constant's rounding error, ~1e-16 of it, which can be the same order as
// the tolerance times the varying part, and no solver can remove it: in cases/darcy_channel
// (varying part 6e-14, left mean 5e-9 of it) block SSOR CG then ran 1000 iterations and
// diverged (residual 1e5 |b|) at 1 step in 10, Jacobi CG less often. The second pass removes the
// first one's rounding, leaving ~1e-16 of the varying part.
void FluidSolver::remove_floating_means(std::vector<double> &rhs) const {
  if (floating_.empty()) return;
  std::vector<double> count(floating_.size(), 0.0);
  for (std::size_t g = 0; g < floating_.size(); ++g) count[g] = static_cast<double>(floating_[g].size());
  if (decomposition_) decomposition_->sum(count);
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<double> sum(floating_.size(), 0.0);
    for (std::size_t g = 0; g < floating_.size(); ++g)
      for (int r : floating_[g]) sum[g] += rhs[r];
    if (decomposition_) decomposition_->sum(sum);
    for (std::size_t g = 0; g < floating_.size(); ++g) {
      const double mean = sum[g] / count[g];
      for (int r : floating_[g]) rhs[r] -= mean;
    }
  }
}

// A floating group's lowest pressure (over all ranks) set to 0, the level a closed volume
// leaves free.
void FluidSolver::pin_floating_minima(std::vector<double> &x) const {
  if (floating_.empty()) return;
  std::vector<double> lowest(floating_.size(), std::numeric_limits<double>::infinity());
  for (std::size_t g = 0; g < floating_.size(); ++g)
    for (int r : floating_[g]) lowest[g] = std::min(lowest[g], x[r]);
  if (decomposition_) decomposition_->min(lowest);
  for (std::size_t g = 0; g < floating_.size(); ++g)
    for (int r : floating_[g]) x[r] -= lowest[g];
}

// Corrector Eq. (24) with the pressure gradient Eq. (29), then the piezo head and hydraulic
// gradient (porous scenes), then the position update Eq. (30).
void FluidSolver::correct(double dt) {
  const auto &s = settings_;
  const Neighbourhood nb = neighbourhood();
  const std::size_t n = owned();
  const auto &kind = particles_.kind;
  const auto &porosity = particles_.porosity;
  const auto &p = particles_.pressure;
  const double rho = s.density;
  std::vector<Vec3> &v = particles_.velocity;
  // Wall pressures: the kernel average of the extension seen from the fluid neighbours.
#pragma omp parallel for schedule(static)
  for (std::size_t w = 0; w < n; ++w) {
    if (!is_wall(kind[w])) continue;
    double sum = 0.0, weight = 0.0;
    for (auto k = neighbours_.begin(w); k < neighbours_.end(w); ++k) {
      const auto j = neighbours_[k];
      if (is_wall(kind[j])) continue;
      const Vec3 r = nb.r_ij(j, w); // x_w - x_j
      const double W = nb.W(w, j, norm(r));
      sum += W * (p[j] + wall_extension(j, w, r, dt));
      weight += W;
    }
    particles_.pressure[w] = weight > 0.0 ? sum / weight : 0.0;
  }
  const bool correct_everywhere =
      s.gradient_correction == GradientCorrection::everywhere ||
      (s.gradient_correction == GradientCorrection::automatic && s.dimension == 3);
  const bool correct_cut_off = s.gradient_correction == GradientCorrection::cut_off;
  const bool keep_gradient = porous(); // for the hydraulic gradient and the buoyancy
  if (keep_gradient) pressure_gradient_.assign(particles_.size(), Vec3());
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (is_wall(kind[i])) continue;
    const auto density = [&](std::size_t j) {
      return operator_density(j);
    };
    const auto pressure = [&](std::size_t j) {
      if (!is_wall(kind[j])) return p[j];
      return p[i] + wall_extension(i, j, nb.r_ij(i, j), dt);
    };
    Vec3 grad_p;
    switch (s.pressure_gradient) {
    case GradientForm::symmetric: grad_p = gradient_symmetric_volume(nb, i, density, pressure); break;
    case GradientForm::difference: grad_p = gradient(nb, i, density, pressure); break;
    case GradientForm::corrected: {
      // Two schemes, both measured (README, method notes), the default by dimension:
      // - everywhere (3-d default): the Bonet-Lok corrected Eq. (19) (the paper's ref. [52]) at
      //   every particle. Eq. (29) in the bulk carries the term 2 p_i sum_j V_j grad W_ij, a
      //   lattice stiffness proportional to the pressure: at the bottom of a 10 cm, r0 = 0.5 cm
      //   3-d tank it drives a checkerboard of vertical velocities that grows e-fold every
      //   ~0.015 s whatever dt, gamma or shifting; corrected, the tank comes to rest.
      // - at the surface (2-d default): Eq. (29) everywhere, and at a free-surface particle
      //   (p_i = 0, where Eq. (29) sees about half the gradient across the surface) the component
      //   of the corrected gradient along the surface normal grad C is added, which holds the
      //   top row at rest. The full correction is not reciprocal between the surface row and
      //   the row beneath (one is pulled, the other pushed, and the pair drives itself along the
      //   surface): a 2-d still tank sloshed from ~2 s; with this scheme it stays still for
      //   20 000 steps. A mixture (corrected in the bulk, Eq. (29) near the surface) fails both.
      //   The same holds wherever the support is cut off, not only at particles flagged free
      //   surface: Eq. (29)'s 2 p_i grad C pushes a particle with a cut-off support outward in
      //   proportion to its own pressure. Water thrown against a wall is interior by its
      //   density (the wall's share, the impact's compression) while its kernel is still open
      //   on the far side: in the violent impact at H/r0 = 30 a tongue two particles thick
      //   reached the end wall's corner, turned interior at p ~ 1e5 Pa (32 rho g H, the
      //   one-step impulse of stopping it) and its top particles (|grad C| = 0.65-0.8 of a
      //   lattice surface's) left at 13 m/s (5.5 sqrt(2 g H)). gradient_correction cut also
      //   corrects the normal part where |grad C| exceeds half a lattice surface row's
      //   (surface_gradient_): about 1 % of the interior water of that run, none of a
      //   lattice's (the row below a lattice surface has 0.06 of the surface's, the bulk 0;
      //   walls fill the support). With closest_approach 0.5 it kept every draw of that case
      //   below 2.1 sqrt(2 g H), but the tongue, no longer thrown, is stopped in one step: a
      //   one-step pressure spike at the end-wall sensor of 19-53 rho g H at the first impact
      //   (docs/robustness.md); not the default. (These figures were
      //   measured before compressed water was kept off the free surface, session 14.)
      // Where the correction is ill-conditioned (jets, droplets) Eq. (29) is kept.
      Vec3 corrected;
      if (correct_everywhere) {
        if (!gradient_corrected(nb, i, density, pressure, 0.25, grad_p))
          grad_p = gradient_symmetric_volume(nb, i, density, pressure);
        break;
      }
      grad_p = gradient_symmetric_volume(nb, i, density, pressure);
      if (!particles_.free_surface[i] && !correct_cut_off) break;
      Vec3 normal; // grad C = sum_j V_j grad W_ij, along the surface normal
      for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
        const auto j = neighbours_[k];
        normal += nb.grad_W(i, j, nb.r_ij(i, j)) * (nb.mass(i, j) / density(j));
      }
      const double n2 = norm2(normal);
      const bool cut_off = particles_.free_surface[i] || (correct_cut_off && n2 > 0.25 * surface_gradient_ * surface_gradient_);
      if (cut_off && n2 > 0.0 && gradient_corrected(nb, i, density, pressure, 0.25, corrected))
        grad_p += normal * (dot(normal, corrected - grad_p) / n2);
      break;
    }
    }
    // Eq. (24): dv_D = -eps dt / (C_r rho) grad p, with the implicit resistance: / (rho beta_i)
    v[i] = predicted_velocity_[i] - grad_p * (dt / (rho * beta_[i]));
    if (s.dimension == 2) v[i].z = 0.0;
    if (keep_gradient) pressure_gradient_[i] = grad_p;
  }
  if (porous()) compute_head();
  // Forces on grains and moving walls at the positions the step's operators used.
  if (has_grains()) couple_grains();
  if (!wall_blocks_.empty()) sum_wall_forces(dt);
  // Eq. (30): r^{n+1} = r^n + v_D^{n+1} / eps dt
  for (std::size_t i = 0; i < n; ++i) {
    if (kind[i] != Kind::fluid) continue;
    // The intrinsic velocity with the porosity of the particle's apparent volume (see
    // operator_density), so that the particles spread as their apparent volumes swell.
    const Vec3 moved = reflect_at_box_walls(particles_.position[i] + v[i] * (dt / porosity[i]), v[i]);
    if (!solid_obstacles_.empty() && inside_obstacle(moved)) keep_out_of_obstacle(nb, i, v[i]);
    else particles_.position[i] = moved;
  }
  if (s.closest_approach > 0.0) keep_pairs_apart();
  if (!wall_blocks_.empty()) keep_off_moving_walls(dt);
}

// Safeguard: the pressure keeps particles off the walls, but a free-surface particle (p = 0)
// sliding along a wall is not held by it. One that crosses a wall face is reflected back and
// loses its velocity into the wall; the count is reported. Returns r wrapped into the box.
Vec3 FluidSolver::reflect_at_box_walls(Vec3 r, Vec3 &v) {
  const auto &s = settings_;
  r = s.box.wrap(r);
  for (int a = 0; a < s.dimension; ++a) {
    if (s.wall[2 * a] && r[a] < s.box.lo[a]) {
      r[a] = 2.0 * s.box.lo[a] - r[a];
      v[a] = std::max(v[a], 0.0);
      ++wall_reflections_;
    }
    if (s.wall[2 * a + 1] && r[a] > s.box.hi[a]) {
      r[a] = 2.0 * s.box.hi[a] - r[a];
      v[a] = std::min(v[a], 0.0);
      ++wall_reflections_;
    }
  }
  return r;
}

// Safeguard for pairs of water particles, as the reflection is for walls: a pair closer than
// closest_approach r0 after the position update is set apart to that distance along the line
// of centres, each particle moving by the other's share of the pair's mass, and loses the
// normal part of its relative (intrinsic) velocity if it approaches (a perfectly inelastic
// collision along the line of centres: momentum is kept, energy only lost). Nothing else
// keeps two free-surface particles (p = 0) apart: their pressure gradient is that of their
// neighbours, and the shifting's grad W vanishes as they meet. Particles at p = 0 skating
// along the floor into the end-wall corner of the violent impact at H/r0 = 60 met there, six
// in one r0 by r0 square at 2.2 times the water's density, two of them 0.001 r0 apart; when
// the wave came in they became interior rows and one was thrown at 79 m/s; at
// closest_approach 0.5 that run finishes within its bounds. It then set apart 0.6 % of the
// particle-steps, half of them by less than 0.0007 r0 (pairs just inside 0.5 r0 in the mixing
// after the impact). Off by
// default: at the violent impact's coarse spacing it moved the draws' failures rather than
// removing them (docs/robustness.md). The count is reported. (Measured
// before compressed water was kept off the free surface, session 14, which alone lets that
// H/r0 = 60 run pass.)
void FluidSolver::keep_pairs_apart() {
  const auto &s = settings_;
  const double closest = s.closest_approach * s.spacing;
  const std::size_t n = owned();
  const auto &kind = particles_.kind;
  const auto &mass = particles_.mass;
  const auto &porosity = particles_.porosity;
  auto &x = particles_.position;
  auto &v = particles_.velocity;
  if (decomposition_) {
    decomposition_->update_ghost_positions(x);
    decomposition_->update_ghosts(v);
  }
  shift_.assign(n, Vec3());
  auto &kick = pair_kick_;
  kick.assign(n, Vec3());
  long moved = 0;
#pragma omp parallel for schedule(static) reduction(+ : moved)
  for (std::size_t i = 0; i < n; ++i) {
    if (kind[i] != Kind::fluid) continue;
    for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
      const auto j = neighbours_[k];
      if (j == i || kind[j] != Kind::fluid) continue;
      const Vec3 r = s.box.minimum_image(x[i] - x[j]);
      const double d = norm(r);
      if (d >= closest) continue;
      // the line of centres; a coincident pair parts along the first axis, by ID
      const Vec3 e = d > 1e-9 * closest ? r / d : Vec3(particles_.id[i] < particles_.id[j] ? 1.0 : -1.0, 0.0, 0.0);
      const double share = mass[j] / (mass[i] + mass[j]);
      shift_[i] += e * (share * (closest - d));
      const double approach = dot(v[i] / porosity[i] - v[j] / porosity[j], e);
      if (approach < 0.0) kick[i] -= e * (share * approach);
    }
    moved += norm2(shift_[i]) > 0.0;
  }
  if (moved == 0) return;
  set_apart_ += moved;
  for (std::size_t i = 0; i < n; ++i) {
    if (kind[i] != Kind::fluid || (norm2(shift_[i]) == 0.0 && norm2(kick[i]) == 0.0)) continue;
    v[i] += kick[i] * porosity[i];
    if (s.dimension == 2) { shift_[i].z = 0.0; v[i].z = 0.0; }
    x[i] = reflect_at_box_walls(x[i] + shift_[i], v[i]);
  }
}

double FluidSolver::wall_extension(std::size_t i, std::size_t j, const Vec3 &r, double dt) const {
  const double rho = settings_.density;
  if (particles_.kind[j] != Kind::moving_wall)
    return rho * dot(settings_.body_force() - particles_.acceleration[j], r);
  // Eq. (24) with v^{n+1} . n = v_w^{n+1} . n: grad p = rho beta / dt (v* - v_w^{n+1})
  const Vec3 wall = particles_.velocity[j] + particles_.acceleration[j] * dt; // v_w^{n+1}
  return rho * beta_[i] / dt * dot(predicted_velocity_[i] - wall, r);
}

// Added mass of each moving-wall block, for the stabilisation of its explicit coupling (fix
// isph/wall): the pressure is linear in the wall velocity v_w^{n+1} = v_w + dt a_w of the Neumann
// term above, so dF/da_w along axis a follows from one more solve of the step's PPE with the
// right-hand side d(rhs)/d(v_w^{n+1} . e_a) (a unit velocity of the whole block), and the
// force sum of sum_wall_forces (apparent volumes) differentiated the same way:
// M_a = -dt dF_a / dv_a. In a gap (the water squeezed between a sinking block and the floor) it
// grows as the gap closes.
// These solves took 3/4 of the PPE time (the main solve and one per axis, each from zero to the
// PPE's 1e-8): each now starts from the last step's response of the same particle (by id; 0 for
// a particle new to the rows or to this rank) and stops at a relative residual of
// added_mass_tolerance (1e-6) or the PPE's, whichever is looser. M_a only sets the coupling's
// stabilisation mass (fix isph/wall), whose effect is a transient, so its error of ~1e-6 times
// the condition number (~(H / r0)^2 ~ 1e3) is far below what matters.
void FluidSolver::estimate_added_mass(double dt) {
  ++effect_runs_.moving_walls;
  const auto &s = settings_;
  const Neighbourhood nb = neighbourhood();
  const double rho = s.density;
  const double inv_moment = 1.0 / lattice_moment_;
  const int rows = static_cast<int>(ppe_particle_.size()); // decomposed: the owned unknowns
  const std::vector<std::int64_t> block_of = moving_wall_block_of(); // ghost walls too
  std::vector<double> rhs(rows), dp(rows);
  SolverControl control = s.ppe;
  control.tolerance = std::max(control.tolerance, added_mass_tolerance);
  for (std::size_t b = 0; b < wall_blocks_.size(); ++b) {
    Vec3 mass;
    auto &response = wall_blocks_[b].response; // the last step's dp per particle id and axis
    std::vector<Vec3> start(static_cast<std::size_t>(rows));
    for (int r = 0; r < rows; ++r) {
      const auto last = response.find(particles_.id[ppe_particle_[r]]);
      if (last != response.end()) start[r] = last->second;
    }
    for (int a = 0; a < s.dimension; ++a) {
      // d ext_ij / dv = -rho beta_i / dt r_a; the row's rhs is -(source) V_i, source -= c ext
      for (int r = 0; r < rows; ++r) {
        const std::size_t i = ppe_particle_[r];
        const double row_volume = particles_.mass[i] / operator_density(i);
        double d = 0.0;
        for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
          const auto j = neighbours_[k];
          if (block_of[j] != static_cast<std::int64_t>(b)) continue;
          const Vec3 rij = nb.r_ij(i, j);
          const double c = laplacian_volume_coefficient(nb, i, j, rij, nb.mass(i, j) / operator_density(j)) / beta_[i];
          d += c * (-rho * beta_[i] / dt * rij[a]);
        }
        rhs[r] = d * row_volume;
        dp[r] = start[r][a];
      }
      remove_floating_means(rhs);
      if (decomposition_) distributed_solver_->solve(distributed_matrix_, rhs, dp, control);
      else pressure_solver_->solve(ppe_matrix_, rhs, dp, control);
      for (int r = 0; r < rows; ++r) start[r][a] = dp[r];
      pin_floating_minima(dp); // the level of a closed volume does not push
      double dF = 0.0;
      for (std::size_t i = 0; i < owned(); ++i) {
        if (particles_.kind[i] != Kind::fluid) continue;
        const double dp_i = ppe_row_[i] >= 0 ? dp[ppe_row_[i]] : 0.0;
        const double volume_i = particles_.mass[i] / operator_density(i);
        for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
          const auto j = neighbours_[k];
          if (block_of[j] != static_cast<std::int64_t>(b)) continue;
          const Vec3 r = nb.r_ij(i, j);
          const double dext = -rho * beta_[i] / dt * r[a];
          const double volume_j = nb.mass(i, j) / operator_density(j);
          dF += nb.grad_W(i, j, r)[a] * (volume_i * volume_j * (2.0 * dp_i + dext) * inv_moment);
        }
      }
      if (decomposition_) dF = decomposition_->sum(dF);
      mass[a] = -dt * dF;
    }
    response.clear();
    for (int r = 0; r < rows; ++r) response[particles_.id[ppe_particle_[r]]] = start[r];
    wall_blocks_[b].added_mass = mass;
  }
}

// Safeguard for solid obstacles (add_solid), as the reflection above is for the box faces: a
// position update that would put water inside an obstacle's region is not made; the particle
// stays where it is and loses the part of its velocity toward the nearest obstacle wall
// particle (the count is reported with the wall reflections). The pressure holds water off an
// obstacle only while it pushes: in the breakwater's stage 1 at water's viscosity (nu = 0.01
// cm2/s, session 18) water leaving the harbour crest beside the caisson's face went to a
// suction of -1.3e4 dyn/cm2 in 14 steps (its neighbours above gone), was drawn into the face
// (the wall pressure mirrors the particle's own, so a suction does not push back), slipped
// between the face's wall particles (a point midway between two of them is r0/2 from both, so
// no distance test on the particles closes the lattice) and crossed the block at 54 cm/s.
bool FluidSolver::inside_obstacle(const Vec3 &r) const {
  for (const auto &solid : solid_obstacles_)
    if (solid(r)) return true;
  return false;
}

void FluidSolver::keep_out_of_obstacle(const Neighbourhood &nb, std::size_t i, Vec3 &v) {
  double nearest = std::numeric_limits<double>::infinity();
  Vec3 normal;
  for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
    const auto j = neighbours_[k];
    if (particles_.kind[j] != Kind::wall || !inside_obstacle(particles_.position[j])) continue;
    const Vec3 r = nb.r_ij(j, i); // from the wall particle to i
    const double d = norm(r);
    if (d < nearest && d > 0.0) {
      nearest = d;
      normal = r / d;
    }
  }
  if (std::isfinite(nearest)) {
    const double into = dot(v, normal);
    if (into < 0.0) v -= normal * into;
  } else {
    v = Vec3(); // no obstacle particle in reach (a step of more than r_e): stop
  }
  ++wall_reflections_;
}

// Safeguard for moving walls, as the reflection above is for the box faces: a water particle
// closer than r0/2 to a moving wall particle (where that particle will be after the step,
// x_w + v_w dt) is inside the body. It is put back at r0/2 from that wall particle and loses the
// part of its velocity relative to the wall that points into it. The count is reported with the
// wall reflections.
void FluidSolver::keep_off_moving_walls(double dt) {
  const auto &s = settings_;
  const double reach = 0.5 * s.spacing;
  const std::size_t n = owned(); // decomposed: ghost walls stand where their owners do
  std::vector<Vec3> &v = particles_.velocity;
  for (std::size_t i = 0; i < n; ++i) {
    if (particles_.kind[i] != Kind::fluid) continue;
    for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
      const auto j = neighbours_[k];
      if (particles_.kind[j] != Kind::moving_wall) continue;
      const Vec3 wall = particles_.position[j] + particles_.velocity[j] * dt;
      Vec3 r = s.box.minimum_image(particles_.position[i] - wall); // from the wall particle to i
      const double d = norm(r);
      if (d >= reach) continue;
      const Vec3 normal = d > 1e-12 * reach ? r / d : Vec3(0, 0, 1);
      particles_.position[i] = s.box.wrap(wall + normal * reach);
      const Vec3 relative = v[i] / particles_.porosity[i] - particles_.velocity[j];
      const double into = dot(relative, normal);
      if (into < 0.0) v[i] -= normal * (into * particles_.porosity[i]);
      ++wall_reflections_;
    }
  }
}

// What the water does to the grains, with the kernel weights of the step (positions x^n):
// - drag: pairwise (default), the resistance of Eq. (9) the water particle i felt,
//   -m_i K_i u_i with u_i = v_D^{n+1} - eps_i v_s (the implicit force the step applied), goes
//   with the opposite sign to the solids in its support in proportion to V_sk W_ik, so the
//   exchange conserves momentum to round-off (the fixed zones keep their share). Paper: Eq.
//   (43)-(44) at the grain, f_d = rho_f eps_s K u_s V_s / (1 - eps_s), with u_s = eps_s (v_f - v_s)
//   from the kernel-averaged water velocity. Eq. (43) as printed omits rho_f eps_s: without
//   them a uniform bed's drag is not the reaction of Eq. (9) (the fluid feels m_i K u_i, and
//   m_i = rho_f eps_s V_hat_i), and Terzaghi's heave balance (1 - n)(rho_s/rho_f - 1) fails.
// - buoyancy, Eq. (38): -grad p V_s, with grad p the kernel average of the corrector's
//   gradient over the water around the grain, scaled by its wetness (the share of its kernel
//   filled by water and walls) so that a grain sticking out of the water feels less.
// - porosity Eq. (45), water velocity and hydraulic gradient Eq. (58): kernel averages
//   sum_j V_j phi_j W / sum_j V_j W over the water particles near the grain.
void FluidSolver::couple_grains() {
  ++effect_runs_.grains;
  const auto &s = settings_;
  const std::size_t G = grains_.size();
  auto &c = grain_coupling_;
  c.porosity.assign(G, 1.0);
  c.packing_porosity.assign(G, 1.0);
  c.drag.assign(G, Vec3());
  c.buoyancy.assign(G, Vec3());
  c.fluid_velocity.assign(G, Vec3());
  c.hydraulic_gradient.assign(G, Vec3());
  c.piezo_head.assign(G, 0.0);
  c.total_drag = c.total_buoyancy = c.reaction = Vec3();
  std::vector<double> water(G, 0.0), wall(G, 0.0), eps(G, 0.0), packing(G, 0.0), head(G, 0.0);
  std::vector<Vec3> velocity(G), grad_p(G), head_gradient(G);
  const bool pairwise = grain_options_.exchange == GrainExchange::pairwise;
  const bool heads = hydraulic_gradient_.size() == particles_.size();
  const std::size_t n = owned(); // decomposed: every rank holds all grains, its own water
  const auto &kind = particles_.kind;
  // The pairs of this step's compute_porosity, at the positions of now (they move after this,
  // Eq. (30)), for these particles.
  if (solid_pairs_step_ != steps_ || solid_pairs_begin_.size() != n)
    throw std::logic_error("isph: couple_grains without this step's compute_porosity");
  for (std::size_t i = 0; i < n; ++i) {
    if (kind[i] == Kind::fluid) {
      const double eps_i = particles_.porosity[i];
      const double volume = particles_.mass[i] / operator_density(i);
      const Vec3 u = particles_.velocity[i] - solid_velocity_[i] * eps_i;
      const Vec3 on_solids = u * (particles_.mass[i] * resistance_[i]); // water on solids
      const double share = solid_weight_[i] > 0.0 ? 1.0 / solid_weight_[i] : 0.0;
      double grain_weight = 0.0;
      const auto add = [&](std::uint32_t k, double W) {
        if (k < zone_points_) return;
        const std::size_t g = k - zone_points_;
        grain_weight += solids_.volume[k] * W;
        if (pairwise) {
          const Vec3 f = on_solids * (solids_.volume[k] * W * share);
          c.drag[g] += f;
          c.reaction -= f;
        }
        const double w = volume * W;
        water[g] += w;
        eps[g] += w * eps_i;
        packing[g] += w * packing_porosity_[i];
        velocity[g] += particles_.velocity[i] * (w / eps_i);
        grad_p[g] += pressure_gradient_[i] * w;
        if (heads) {
          head_gradient[g] += hydraulic_gradient_[i] * w;
          head[g] += piezo_head_[i] * w;
        }
      };
      const auto &pairs = solid_pairs_[solid_pairs_thread_[i]]; // in compute_porosity's order
      for (std::size_t q = solid_pairs_begin_[i]; q < solid_pairs_end_[i]; ++q) add(pairs[q].solid, pairs[q].W);
      if (!pairwise) c.reaction -= on_solids * (share * grain_weight);
    } else if (neighbours_.end(i) > neighbours_.begin(i)) { // a wall next to water
      const double volume = s.particle_volume();
      solid_bins_.for_each_near(particles_.position[i], [&](std::uint32_t k, const Vec3 &r) {
        if (k >= zone_points_) wall[k - zone_points_] += volume * kernel_.value(norm(r));
      });
    }
  }
  if (decomposition_) { // every rank's water's share, summed
    for (auto *f : {&water, &wall, &eps, &packing, &head}) decomposition_->sum(*f);
    std::vector<Vec3> reaction{c.reaction};
    for (auto *f : {&velocity, &grad_p, &head_gradient, &c.drag, &reaction}) decomposition_->sum(*f);
    c.reaction = reaction[0];
  }
  const double floor = grain_options_.porosity_floor;
  for (std::size_t g = 0; g < G; ++g) {
    if (!(water[g] > 0.0)) continue;
    const double inv = 1.0 / water[g];
    c.porosity[g] = std::max(floor, eps[g] * inv);
    c.packing_porosity[g] = packing[g] * inv;
    c.fluid_velocity[g] = velocity[g] * inv;
    c.hydraulic_gradient[g] = head_gradient[g] * inv;
    c.piezo_head[g] = head[g] * inv;
    const double wetness = std::min(1.0, (water[g] + wall[g]) / lattice_sum_);
    // -(<grad p'> + G) V_s: the mean gradient of a periodic column pushes on the grains too
    c.buoyancy[g] = (grad_p[g] * inv + s.mean_pressure_gradient) * (-grains_.volume[g] * wetness);
    if (!pairwise) {
      const double e = c.porosity[g];
      if (e < 1.0) {
        const Vec3 u = (c.fluid_velocity[g] - grains_.velocity[g]) * e;
        const double K = relative_resistance(s.alpha, s.beta, s.viscosity, e, grains_.diameter[g], norm(u));
        c.drag[g] = u * (s.density * e * K * grains_.volume[g] / (1.0 - e) * wetness);
      }
    }
    c.total_drag += c.drag[g];
    c.total_buoyancy += c.buoyancy[g];
  }
}

// The pressure force of the water on each moving wall particle j, Eq. (52): the SPH surface
// integral of -p n dA, sum_i V_i V_j (p_i + p_j^ext) grad_i W_ij over the water particles i with
// the wall pressure p_j^ext of the Neumann extension (top of this file); it needs no normals or
// areas. V_i is the apparent volume m_i / (eps_i rho_f), Eq. (36), the volume the particle
// stands for: in open water (eps = 1) this is the reaction of the wall terms of Eq. (29) on the
// water, next to a porous medium the pore pressure acts on the whole face, as p_j a_j of
// Eq. (52) does. With the true volume m_i / rho_f (the water's own share, eps p A) a caisson on
// a rubble bed would feel only eps of its uplift: a 3 cm block resting on a bed of porosity 0.48
// felt 5.5e3 dyn of pressure force instead of its displaced weight 2.65e4
// (cases/caisson_drop/README.md). Divided by the lattice moment M (lattice_gradient_moment),
// which makes it exact for hydrostatic pressure on a lattice (without, a submerged box feels
// 1.8 % less than its displaced weight at h = 1.2 r0).
void FluidSolver::sum_wall_forces(double dt) {
  const double inv_moment = 1.0 / lattice_moment_;
  const Neighbourhood nb = neighbourhood();
  std::vector<Vec3> force(particles_.size());
  for (std::size_t i = 0; i < owned(); ++i) {
    if (particles_.kind[i] != Kind::fluid) continue;
    const double p_i = particles_.pressure[i];
    const double volume_i = particles_.mass[i] / operator_density(i); // Eq. (36)
    for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
      const auto j = neighbours_[k];
      if (particles_.kind[j] != Kind::moving_wall) continue;
      const Vec3 r = nb.r_ij(i, j);
      const double p_j = p_i + wall_extension(i, j, r, dt);
      const double volume_j = nb.mass(i, j) / operator_density(j);
      force[j] += nb.grad_W(i, j, r) * (volume_i * volume_j * (p_i + p_j) * inv_moment);
    }
  }
  // Decomposed: the terms at ghost walls go to their owners, and every rank gets every
  // member's force (the blocks' members end to end, summed over the ranks).
  if (decomposition_) decomposition_->sum_ghosts_into_owners(force);
  for (auto &block : wall_blocks_) {
    for (std::size_t k = 0; k < block.index.size(); ++k)
      block.force[k] = block.index[k] == no_particle ? Vec3() : force[block.index[k]];
    if (decomposition_) decomposition_->sum(block.force);
  }
}

// Particle shifting after Skillen, Lind, Stansby & Rogers (2013): not in the paper; it keeps the
// particle distribution regular so that a particle cannot close in on a wall or a neighbour
// until the pressure gradient overshoots. delta r_i = -A h |v_i| dt grad C_i with
// grad C_i = sum_j V_j grad W_ij over fluid and wall neighbours. In the surface band (free-surface
// particles and those with a cut support, density ratio below correction_ratio) only the part
// tangential to the surface is kept (its normal is -grad C / |grad C|), so the surface neither
// diffuses nor swells. The shift is capped at 0.1 r0 per step.
void FluidSolver::shift(double dt) {
  const auto &s = settings_;
  // grad C at the updated positions: the ghosts' too.
  if (decomposition_) decomposition_->update_ghost_positions(particles_.position);
  const Neighbourhood nb = neighbourhood();
  const std::size_t n = owned();
  const auto &kind = particles_.kind;
  shift_.assign(n, Vec3());
  const double cap = 0.1 * s.spacing;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (kind[i] != Kind::fluid) continue;
    Vec3 grad_c;
    for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
      const auto j = neighbours_[k];
      const Vec3 r = nb.r_ij(i, j);
      grad_c += nb.grad_W(i, j, r) * (nb.mass(i, j) / operator_density(j)); // V_j of the sums
    }
    const double speed = norm(particles_.velocity[i]) / particles_.porosity[i];
    Vec3 delta = grad_c * (-s.shifting * s.h() * speed * dt);
    if (particles_.free_surface[i] ||
        particles_.apparent_density[i] < s.correction_ratio * particles_.porosity[i] * s.density) {
      const double g2 = norm2(grad_c);
      if (g2 > 0.0) delta -= grad_c * (dot(delta, grad_c) / g2);
    }
    const double length = norm(delta);
    if (length > cap) delta *= cap / length;
    if (s.dimension == 2) delta.z = 0.0;
    shift_[i] = delta;
  }
  for (std::size_t i = 0; i < n; ++i)
    if (kind[i] == Kind::fluid) particles_.position[i] = s.box.wrap(particles_.position[i] + shift_[i]);
}

// The axis along -g, or -1 when gravity is not along an axis of the box.
int FluidSolver::up_axis() const {
  const Vec3 &g = settings_.gravity;
  int axis = -1;
  for (int a = 0; a < settings_.dimension; ++a)
    if (g[a] != 0.0) axis = axis < 0 ? a : -2;
  return axis >= 0 && g[axis] < 0.0 ? axis : -1;
}

// The level zones' sponge at r: c = s^2 / damping_time (LevelZone), the largest over the zones
// that hold r; 0 outside them. The ramp starts at 0 on the zone's edge that faces the scene, so
// that a wave entering it meets no step in the resistance to reflect from.
double FluidSolver::level_damping(const Vec3 &r) const {
  const auto &s = settings_;
  double c = 0.0;
  for (const LevelZone &zone : s.levels) {
    if (!(zone.damping_time > 0.0)) continue;
    const double x = r[zone.axis];
    if (x < zone.lo || x >= zone.hi) continue;
    const bool face_at_lo = zone.lo - s.box.lo[zone.axis] <= s.box.hi[zone.axis] - zone.hi;
    const double depth = (face_at_lo ? zone.hi - x : x - zone.lo) / (zone.hi - zone.lo);
    c = std::max(c, depth * depth / zone.damping_time);
  }
  return c;
}

// The zone's water level: the floor plus the apparent volume of its water particles over its
// plan area (exact for water at rest whatever the particle arrangement), the volume summed over
// the ranks in a decomposed run (collective there). `members`, if given, receives this rank's
// particles in the zone.
double FluidSolver::measure_level(const LevelZone &zone, std::vector<std::size_t> *members) const {
  const auto &s = settings_;
  const int up = up_axis();
  double area = zone.hi - zone.lo;
  for (int a = 0; a < s.dimension; ++a)
    if (a != up && a != zone.axis) area *= s.box.length(a);
  double volume = 0.0;
  for (std::size_t i = 0; i < owned(); ++i) {
    if (particles_.kind[i] != Kind::fluid) continue;
    const double x = particles_.position[i][zone.axis];
    if (x < zone.lo || x >= zone.hi) continue;
    volume += particles_.mass[i] / (particles_.porosity[i] * s.density);
    if (members) members->push_back(i);
  }
  if (decomposition_) volume = decomposition_->sum(volume);
  return s.box.lo[up] + volume / area;
}

// Level control, after the step: water below its zone's target gets new particles one lattice
// spacing above the lowest column tops, moving with the column's top particle (one particle per
// column per step at most); water above it loses its highest particles. The
// count of particles moved is the volume error over r0^d, so the level is held to within half a
// particle layer's volume over the zone.
// Decomposed (collective; every decision is the serial one, made from reductions, so that the
// particles added and removed, and their ids, are the 1-rank run's): the level is a sum over the
// ranks, a column's top the highest owned particle over the ranks (ties: the smallest id), its
// velocity summed from the rank that holds it; a site is crowded if a particle of any rank (or a
// particle this call added before it) is within 0.9 r0, and only the rank that owns the site
// adds the particle, with the id the serial run gives it (next_id in the order of the sites,
// the same on every rank); the highest particles to remove are chosen from every rank's highest
// candidates, gathered, and each rank removes its own. Before it changes its particles a rank
// drops its ghost layer (the next step builds it again).
void FluidSolver::control_levels() {
  const auto &s = settings_;
  if (s.levels.empty()) return;
  ++effect_runs_.level_control;
  const int up = up_axis();
  const double r0 = s.spacing, volume = s.particle_volume();
  const Decomposition *D = decomposition_.get();
  const auto sum = [D](std::vector<double> &v) { if (D) D->sum(v); };
  const auto least = [D](std::vector<double> &v) { if (D) D->min(v); };
  const double infinity = std::numeric_limits<double>::infinity();
  levels_.resize(s.levels.size());
  bool changed = false;
  // Which per-particle outputs follow the particles (sized on any rank), and the ghost layer
  // dropped: once, before the first change (the same on every rank).
  std::array<bool, 4> follow{};
  const auto prepare_change = [&]() {
    if (changed) return;
    changed = true;
    const std::size_t n = particles_.size(), n_owned = owned();
    std::vector<double> sized(follow.size(), 0.0);
    each_step_output([&sized](auto &field, int k) { sized[k] = double(!field.empty()); });
    sum(sized);
    for (std::size_t k = 0; k < follow.size(); ++k) follow[k] = sized[k] > 0.0;
    const bool ghosts = D && D->has_ghosts();
    if (ghosts) decomposition_->drop_ghosts(particles_);
    // The owned rows: the ghosts' dropped, and a field this rank had not sized yet sized.
    each_step_output([&](auto &field, int k) {
      if ((ghosts && field.size() == n) || follow[k]) field.resize(n_owned);
    });
  };
  for (std::size_t z = 0; z < s.levels.size(); ++z) {
    const LevelZone &zone = s.levels[z];
    std::vector<std::size_t> members;
    const double level = measure_level(zone, &members);
    const double target = zone.target(time_);
    double area = zone.hi - zone.lo;
    int across = -1; // the horizontal axis across the zone (3-d)
    for (int a = 0; a < s.dimension; ++a)
      if (a != up && a != zone.axis) {
        area *= s.box.length(a);
        across = a;
      }
    const long count = std::lround((target - level) * area / volume);
    levels_[z] = level;
    if (count == 0) continue;
    const auto& position = particles_.position;
    const auto& id = particles_.id;
    // The higher of two particles, the smaller id between equals: the order of the choices.
    const auto higher = [&](std::size_t a, std::size_t b) {
      return position[a][up] != position[b][up] ? position[a][up] > position[b][up] : id[a] < id[b];
    };
    // Columns of the zone's lattice.
    const int nx = std::max(1, static_cast<int>(std::floor((zone.hi - zone.lo) / r0 + 1e-9)));
    const int ny = across >= 0 ? static_cast<int>(std::lround(s.box.length(across) / r0)) : 1;
    const std::size_t columns_total = static_cast<std::size_t>(nx) * ny;
    if (count > 0) {
      // The highest particle of each column over the ranks: its height, id, velocity and
      // hydraulic gradient.
      std::vector<long> top(columns_total, -1);
      for (std::size_t i : members) {
        const Vec3 &x = position[i];
        const int cx = std::clamp(static_cast<int>((x[zone.axis] - zone.lo) / r0), 0, nx - 1);
        const int cy = across >= 0 ? std::clamp(static_cast<int>((x[across] - s.box.lo[across]) / r0), 0, ny - 1) : 0;
        long &t = top[static_cast<std::size_t>(cy) * nx + cx];
        if (t < 0 || higher(i, static_cast<std::size_t>(t))) t = static_cast<long>(i);
      }
      std::vector<double> depth(columns_total, infinity), top_id(columns_total, infinity),
          carried(6 * columns_total, 0.0);
      for (std::size_t c = 0; c < columns_total; ++c)
        if (top[c] >= 0) depth[c] = -position[static_cast<std::size_t>(top[c])][up];
      least(depth);
      for (std::size_t c = 0; c < columns_total; ++c)
        if (top[c] >= 0 && -position[static_cast<std::size_t>(top[c])][up] == depth[c])
          top_id[c] = static_cast<double>(id[static_cast<std::size_t>(top[c])]);
      least(top_id);
      for (std::size_t c = 0; c < columns_total; ++c) {
        if (top[c] < 0 || static_cast<double>(id[static_cast<std::size_t>(top[c])]) != top_id[c]) continue;
        const auto t = static_cast<std::size_t>(top[c]);
        const Vec3 v = particles_.velocity[t];
        const Vec3 grad = t < hydraulic_gradient_.size() ? hydraulic_gradient_[t] : Vec3();
        for (int a = 0; a < 3; ++a) {
          carried[6 * c + a] = v[a];
          carried[6 * c + 3 + a] = grad[a];
        }
      }
      sum(carried); // one rank holds each column's top: the others add zeros
      std::vector<std::size_t> columns(columns_total);
      for (std::size_t c = 0; c < columns.size(); ++c) columns[c] = c;
      const auto height = [&](std::size_t c) { return depth[c] == infinity ? s.box.lo[up] - 0.5 * r0 : -depth[c]; };
      // The lowest layer first, and within a layer in column order, so that a layer grows as
      // one contiguous sheet: a new particle beside new particles lets the row under it become
      // interior (its support filled) and carry it; a lone particle on a free surface, where
      // p = 0 above and below, would sink through it at g.
      const auto layer = [&](std::size_t c) { return std::lround((height(c) - s.box.lo[up]) / r0); };
      std::sort(columns.begin(), columns.end(), [&](std::size_t a, std::size_t b) {
        return layer(a) != layer(b) ? layer(a) < layer(b) : a < b;
      });
      // A site over every column, tried in that order until `count` are taken: the lowest
      // columns' sites are the ones a displaced neighbour crowds, and trying only the first
      // `count` of them starved the breakwater's harbour zone (in 0.6 s it tried 1209 sites,
      // all among its lowest columns, and could take 8; its level sank 1.6 mm below target).
      const std::size_t sites = columns.size();
      std::vector<Vec3> site(sites);
      for (std::size_t k = 0; k < sites; ++k) {
        const std::size_t c = columns[k];
        Vec3 &r = site[k];
        r[zone.axis] = zone.lo + (static_cast<double>(c % nx) + 0.5) * r0;
        if (across >= 0) r[across] = s.box.lo[across] + (static_cast<double>(c / nx) + 0.5) * r0;
        r[up] = height(c) + r0;
        if (s.dimension == 2) r.z = grid_lo_.z;
      }
      // Not closer than 0.9 r0 to any particle, in the zone or beside it (a disordered or
      // sloshing surface): a particle dropped onto another starts with a pressure spike. This
      // rank's particles (owned: together the ranks' are all of them) near the zone, binned,
      // then, below, the sites taken before.
      std::vector<Vec3> near_zone;
      Vec3 middle;
      middle[zone.axis] = 0.5 * (zone.lo + zone.hi);
      const double reach = 0.5 * (zone.hi - zone.lo) + r0;
      for (std::size_t i = 0; i < owned(); ++i)
        if (std::abs(s.box.minimum_image(position[i] - middle)[zone.axis]) < reach) near_zone.push_back(position[i]);
      PointBins bins;
      bins.build(near_zone, s.box, 0.9 * r0, grid_lo_, grid_hi_);
      std::vector<double> crowded(sites, 0.0);
      for (std::size_t k = 0; k < sites; ++k)
        bins.for_each_near(site[k], [&](std::uint32_t, const Vec3 &) { crowded[k] = 1.0; });
      sum(crowded);
      std::vector<std::size_t> taken;
      for (std::size_t k = 0; k < sites && taken.size() < static_cast<std::size_t>(count); ++k) {
        const Vec3 &r = site[k];
        if (r[up] > s.box.hi[up] || crowded[k] > 0.0) continue;
        bool near_new = false;
        for (std::size_t q : taken)
          near_new = near_new || norm2(s.box.minimum_image(site[q] - r)) < 0.81 * r0 * r0;
        if (near_new) continue;
        taken.push_back(k);
      }
      if (!taken.empty()) prepare_change();
      for (std::size_t k : taken) {
        const std::size_t c = columns[k];
        const Vec3 &r = site[k];
        const std::int64_t new_id = next_id_++;
        ++particles_added_;
        if (D && !D->owns(r)) continue; // the site's owner adds it
        particles_.add(new_id, Kind::fluid, r, s.density * volume);
        particles_.velocity.back() = Vec3(carried[6 * c], carried[6 * c + 1], carried[6 * c + 2]);
        // The step's per-particle outputs follow the particles (head of water at rest, p = 0).
        if (follow[0]) piezo_head_.push_back(dot(s.gravity, r) / -norm(s.gravity) - s.head_datum);
        if (follow[1]) hydraulic_gradient_.push_back(Vec3(carried[6 * c + 3], carried[6 * c + 4], carried[6 * c + 5]));
        if (follow[2]) pressure_gradient_.push_back(Vec3());
        if (follow[3]) eddy_viscosity_.push_back(0.0);
      }
    } else {
      // The highest particles of the zone: this rank's candidates, then the choice among all
      // ranks' (each rank's `removes` highest hold the global `removes` highest).
      const std::size_t removes = std::min<std::size_t>(static_cast<std::size_t>(-count), columns_total);
      const std::size_t mine = std::min(removes, members.size());
      std::partial_sort(members.begin(), members.begin() + static_cast<long>(mine), members.end(), higher);
      const int ranks = D ? D->ranks() : 1, rank = D ? D->rank() : 0;
      std::vector<double> height(static_cast<std::size_t>(ranks) * removes, 0.0), ids(height.size(), 0.0);
      for (std::size_t k = 0; k < removes; ++k) {
        const std::size_t at = static_cast<std::size_t>(rank) * removes + k;
        height[at] = k < mine ? position[members[k]][up] : -infinity;
        ids[at] = k < mine ? static_cast<double>(id[members[k]]) : -1.0;
      }
      sum(height);
      sum(ids);
      std::vector<std::size_t> order;
      for (std::size_t k = 0; k < height.size(); ++k)
        if (ids[k] >= 0.0) order.push_back(k);
      const std::size_t chosen = std::min(removes, order.size());
      std::partial_sort(order.begin(), order.begin() + static_cast<long>(chosen), order.end(),
                        [&](std::size_t a, std::size_t b) {
                          return height[a] != height[b] ? height[a] > height[b] : ids[a] < ids[b];
                        });
      if (chosen == 0) continue;
      prepare_change();
      std::vector<std::uint8_t> drop(particles_.size(), 0);
      for (std::size_t k = 0; k < chosen; ++k)
        if (static_cast<int>(order[k] / removes) == rank) drop[members[order[k] % removes]] = 1;
      std::vector<std::uint32_t> keep;
      keep.reserve(particles_.size());
      for (std::size_t i = 0; i < particles_.size(); ++i)
        if (!drop[i]) keep.push_back(static_cast<std::uint32_t>(i));
      particles_removed_ += static_cast<long>(chosen);
      keep_particles(keep);
    }
  }
  if (changed) locate_moving_walls();
}

StepReport FluidSolver::step(double dt) {
  if (!(dt > 0.0)) throw std::invalid_argument("isph: time step must be > 0");
  if (restored_ && walls_claimed_ != wall_blocks_.size())
    throw std::invalid_argument("isph: restart: the checkpoint holds " + std::to_string(wall_blocks_.size()) +
                                " moving-wall blocks (fix isph/wall), this scene moves " +
                                std::to_string(walls_claimed_));
  StepReport report;
  auto t0 = Clock::now();
  // 1. Neighbour search, with a cell sort now and then for memory locality (decomposed runs:
  //    migration to the owning ranks first, the ghost layer after the sort).
  exchange_particles();
  build_neighbours();
  times_.neighbours += seconds_since(t0);
  // 2. Porosity, Eq. (32), from the solids (fixed zones); skipped where the scene has none.
  if (!prepared_) prepare();
  t0 = Clock::now();
  compute_porosity();
  times_.porosity += seconds_since(t0);
  // 3. Apparent density <rho_hat>, the stabilization term's measure of compression.
  t0 = Clock::now();
  compute_density();
  times_.density += seconds_since(t0);
  // 4. Predictor, Eq. (23).
  t0 = Clock::now();
  predict(dt);
  times_.predictor += seconds_since(t0);
  // 5. Free surface, Dirichlet p = 0.
  detect_free_surface();
  // 6. Stabilized PPE, Eq. (31), warm-started from the last pressure.
  t0 = Clock::now();
  assemble_ppe(dt);
  times_.assembly += seconds_since(t0);
  t0 = Clock::now();
  if (decomposition_)
    report.ppe = distributed_solver_->solve(distributed_matrix_, ppe_rhs_, ppe_solution_, settings_.ppe);
  else
    report.ppe = pressure_solver_->solve(ppe_matrix_, ppe_rhs_, ppe_solution_, settings_.ppe);
  pin_floating_minima(ppe_solution_); // a floating group's lowest pressure is 0
  times_.solve += seconds_since(t0);
  if (!wall_blocks_.empty() && (steps_ % settings_.added_mass_every == 0 || !added_mass_estimated_)) {
    t0 = Clock::now();
    estimate_added_mass(dt);
    added_mass_estimated_ = true;
    times_.added_mass += seconds_since(t0);
  }
  report.ppe_unknowns = decomposition_ ? ppe_global_rows_ : ppe_particle_.size();
  report.pinned = pinned_;
  {
    auto &p = particles_.pressure;
    for (std::size_t i = 0; i < owned(); ++i)
      if (particles_.kind[i] == Kind::fluid) p[i] = ppe_row_[i] >= 0 ? ppe_solution_[ppe_row_[i]] : 0.0;
    if (decomposition_) decomposition_->update_ghosts(p); // the corrector's gradient reads them
  }
  // 7. Corrector, Eq. (24), and position update, Eq. (30).
  t0 = Clock::now();
  correct(dt);
  if (settings_.shifting > 0.0) shift(dt);
  times_.corrector += seconds_since(t0);
  // The safeguards' counts since the start, over all ranks (one reduction for both; exact in
  // doubles below 2^53).
  report.wall_reflections = wall_reflections_;
  report.set_apart = set_apart_;
  report.porous_surface_kept_interior = porous_surface_kept_interior_;
  if (decomposition_) {
    std::vector<double> counts{static_cast<double>(wall_reflections_), static_cast<double>(set_apart_)};
    decomposition_->sum(counts);
    report.wall_reflections = static_cast<long>(counts[0]);
    report.set_apart = static_cast<long>(counts[1]);
  }

  // 8. Checks (collective in decomposed runs: every rank stops with the same message) and limits.
  std::string failure;
  for (std::size_t i = 0; i < owned(); ++i) {
    report.free_surface_particles += particles_.free_surface[i];
    if (particles_.kind[i] != Kind::fluid || !failure.empty()) continue;
    const Vec3 &r = particles_.position[i];
    const Vec3 &v = particles_.velocity[i];
    const auto finite = [](const Vec3 &a) {
      return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z);
    };
    if (!finite(r) || !finite(v) || !std::isfinite(particles_.pressure[i])) {
      char what[200];
      std::snprintf(what, sizeof what, "position (%g, %g, %g), velocity (%g, %g, %g), pressure %g",
                    r.x, r.y, r.z, v.x, v.y, v.z, particles_.pressure[i]);
      failure = "isph: particle " + std::to_string(particles_.id[i]) +
                " has a non-finite value at step " + std::to_string(steps_ + 1) + ": " + what;
      continue;
    }
    // A particle beyond a bounded face of the box (an open top, or through a wall's layers)
    // has left the fluid domain: stop rather than lose it.
    for (int a = 0; a < settings_.dimension; ++a) {
      if (settings_.box.periodic[a]) continue;
      if (r[a] < grid_lo_[a] || r[a] > grid_hi_[a]) {
        char where[160];
        std::snprintf(where, sizeof where, "(%g, %g, %g)", r.x, r.y, r.z);
        failure = "isph: particle " + std::to_string(particles_.id[i]) + " left the fluid domain at " +
                  where + " at step " + std::to_string(steps_ + 1) + " (the box and its wall layers)";
        break;
      }
    }
  }
  if (decomposition_) decomposition_->throw_if_any(!failure.empty(), failure);
  else if (!failure.empty()) throw std::runtime_error(failure);
  double max_speed = 0.0; // of the intrinsic velocity, for the CFL limit
  for (std::size_t i = 0; i < owned(); ++i)
    if (particles_.kind[i] == Kind::fluid)
      max_speed = std::max(max_speed, norm(particles_.velocity[i]) / particles_.porosity[i]);
  if (decomposition_) {
    max_speed = decomposition_->max(max_speed);
    report.free_surface_particles = static_cast<std::size_t>(
        decomposition_->sum(static_cast<long long>(report.free_surface_particles)));
  }
  report.dt_limit_cfl = max_speed > 0.0 ? settings_.cfl * settings_.h() / max_speed : 0.0;
  // With turbulence, the largest nu_f + nu_T of the predictor (eps >= porosity_min enlarges nu_E
  // inside porous zones by 1/eps; the limit is stated for open water, as without turbulence).
  const double nu_max = settings_.viscosity + (settings_.smagorinsky > 0.0 ? max_eddy_viscosity_ : 0.0);
  report.dt_limit_viscous = settings_.viscosity > 0.0 ? 0.125 * settings_.h() * settings_.h() / nu_max : 0.0;
  time_ += dt;
  ++steps_;
  control_levels();
  last_ = report;
  return report;
}

// The solver's members that make up a SolverState, paired with their place in it: the one list
// that state() and restore() go through.
template <class State, class Solver, class F>
void FluidSolver::pair_state(State &st, Solver &solver, F &&f) {
  f(st.particles, solver.particles_);
  f(st.time, solver.time_);
  f(st.steps, solver.steps_);
  f(st.next_id, solver.next_id_);
  f(st.wall_reflections, solver.wall_reflections_);
  f(st.set_apart, solver.set_apart_);
  f(st.particles_added, solver.particles_added_);
  f(st.particles_removed, solver.particles_removed_);
  f(st.levels, solver.levels_);
  f(st.medium_porosity, solver.medium_porosity_);
  f(st.pressure_gradient, solver.pressure_gradient_);
  f(st.piezo_head, solver.piezo_head_);
  f(st.hydraulic_gradient, solver.hydraulic_gradient_);
  f(st.last_ppe, solver.last_.ppe);
  f(st.removed_by_walls, solver.removed_by_walls_);
}

SolverState FluidSolver::state() const {
  SolverState st;
  pair_state(st, *this, [](auto &saved, const auto &member) { saved = member; });
  const std::size_t n = owned();
  for (const WallBlock &block : wall_blocks_) {
    std::vector<Vec3> response(block.response.empty() ? 0 : n);
    for (std::size_t i = 0; i < response.size(); ++i) {
      const auto last = block.response.find(particles_.id[i]);
      if (last != block.response.end()) response[i] = last->second;
    }
    st.moving_walls.push_back({block.first_id, block.force, block.added_mass, std::move(response)});
  }
  if (!decomposition_) return st;
  // This rank's part: the owned particles and their fields (the ghosts dropped), the counts of
  // all ranks, the wall reflections of all ranks (each rank counts its own).
  const Decomposition &D = *decomposition_;
  st.particles.resize(n);
  const auto trim = [n](auto &field) { if (field.size() > n) field.resize(n); };
  trim(st.medium_porosity);
  trim(st.pressure_gradient);
  trim(st.piezo_head);
  trim(st.hydraulic_gradient);
  st.wall_reflections = static_cast<long>(D.sum(static_cast<long long>(wall_reflections_)));
  st.set_apart = static_cast<long>(D.sum(static_cast<long long>(set_apart_)));
  std::vector<double> counts(static_cast<std::size_t>(D.ranks()), 0.0);
  counts[static_cast<std::size_t>(D.rank())] = static_cast<double>(n);
  D.sum(counts);
  for (double c : counts) st.owned_counts.push_back(static_cast<std::int64_t>(c));
  return st;
}

void FluidSolver::restore(SolverState st) {
  if (decomposition_)
    throw std::logic_error("isph: restart: restore() the whole state, then decompose()");
  if (!wall_blocks_.empty() || prepared_)
    throw std::logic_error("isph: restart: restore a solver right after building it");
  const Particles &p = st.particles;
  const std::size_t n = p.size();
  bool consistent = true;
  st.particles.for_each_field([&](const auto &field) { consistent = consistent && field.size() == n; });
  if (!consistent) throw std::invalid_argument("isph: restart: the particle fields differ in length");
  // The scene this solver was built from must be the checkpoint's: same walls (built from the
  // box faces, layers and solid regions), same water up to what the level zones moved.
  std::size_t walls_here = 0, fluid_here = 0, walls_there = 0, fluid_there = 0, moving = 0;
  for (Kind k : particles_.kind) (k == Kind::fluid ? fluid_here : walls_here)++;
  for (Kind k : p.kind) {
    if (k == Kind::moving_wall) ++moving;
    else (k == Kind::fluid ? fluid_there : walls_there)++;
  }
  std::size_t in_blocks = 0;
  for (const auto &block : st.moving_walls) in_blocks += block.force.size();
  if (moving != in_blocks)
    throw std::invalid_argument("isph: restart: the checkpoint's moving-wall blocks list " +
                                std::to_string(in_blocks) + " particles, it holds " + std::to_string(moving));
  if (walls_there != walls_here)
    throw std::invalid_argument("isph: restart: the checkpoint has " + std::to_string(walls_there) +
                                " wall particles, this scene " + std::to_string(walls_here) +
                                " (walls, wall_layers, solid or the box differ)");
  const long expected = static_cast<long>(fluid_here) + st.particles_added - st.particles_removed -
                        st.removed_by_walls;
  if (static_cast<long>(fluid_there) != expected)
    throw std::invalid_argument(
        "isph: restart: the checkpoint has " + std::to_string(fluid_there) +
        " fluid particles, this scene fills " + std::to_string(fluid_here) +
        (st.particles_added || st.particles_removed || st.removed_by_walls
             ? " (+" + std::to_string(st.particles_added) + " - " + std::to_string(st.particles_removed) +
                   " by level control, - " + std::to_string(st.removed_by_walls) +
                   " under moving walls = " + std::to_string(expected) + ")"
             : std::string()) +
        " (the fill regions or the box differ)");
  if (st.levels.size() != settings_.levels.size() && !(st.levels.empty() && st.steps == 0))
    throw std::invalid_argument("isph: restart: the checkpoint has " + std::to_string(st.levels.size()) +
                                " level zones, this scene " + std::to_string(settings_.levels.size()));
  const auto sized = [n](std::size_t size, const char *name) {
    if (size != 0 && size != n)
      throw std::invalid_argument(std::string("isph: restart: field ") + name + " has " +
                                  std::to_string(size) + " values for " + std::to_string(n) + " particles");
  };
  sized(st.medium_porosity.size(), "medium_porosity");
  sized(st.pressure_gradient.size(), "pressure_gradient");
  sized(st.piezo_head.size(), "piezo_head");
  sized(st.hydraulic_gradient.size(), "hydraulic_gradient");
  for (const auto &walls : st.moving_walls) sized(walls.response.size(), "moving_walls_response");
  if (zone_points_ > 0 && st.medium_porosity.empty() && st.steps > 0)
    throw std::invalid_argument("isph: restart: this scene has porous zones, the checkpoint no "
                                "field medium_porosity (it was written without them)");
  last_ = StepReport();
  pair_state(st, *this, [](auto &saved, auto &member) { member = std::move(saved); });
  restored_counts_ = std::move(st.owned_counts);
  for (auto &walls : st.moving_walls) {
    WallBlock block;
    block.first_id = walls.first_id;
    block.force = std::move(walls.force);
    block.added_mass = walls.added_mass;
    // The warm start of the next estimate. Decomposed runs restore the whole state on every
    // rank, so each rank then has the response of every particle, where the uninterrupted run
    // has only that of its rows at the last estimate: particles that changed ranks since start
    // from it here, from 0 there (the same within the solves' tolerance).
    for (std::size_t i = 0; i < walls.response.size(); ++i)
      if (norm2(walls.response[i]) > 0.0) block.response[particles_.id[i]] = walls.response[i];
    added_mass_estimated_ = true; // the checkpoint's estimate, as the uninterrupted run keeps it
    wall_blocks_.push_back(std::move(block));
  }
  locate_moving_walls();
  walls_claimed_ = 0;
  last_.wall_reflections = wall_reflections_;
  last_.set_apart = set_apart_;
  diagnostics_step_ = -1;
  solids_moved_ = true;
  prepared_ = true;
  restored_ = true;
}

// Water volume: a particle with a complete kernel support (neither itself nor any neighbour on
// the free surface) counts eps m / <rho_hat> (the water in its apparent volume m / <rho_hat>), so
// compression and expansion of the bulk show; the surface band, where the summation density is
// cut by the missing air side, counts its nominal m / rho_f.
Diagnostics FluidSolver::diagnostics() const {
  if (diagnostics_step_ == steps_) return diagnostics_; // thermo asks for each field in turn
  Diagnostics d;
  const double rho = settings_.density;
  const bool have_lists = neighbours_.size() == particles_.size();
  for (std::size_t i = 0; i < owned(); ++i) {
    if (particles_.kind[i] != Kind::fluid) continue;
    ++d.fluid_particles;
    const double eps = particles_.porosity[i];
    const double target = eps * rho;
    const double measured = particles_.apparent_density[i];
    bool complete = have_lists && !particles_.free_surface[i] && measured > 0.0;
    if (complete)
      for (auto k = neighbours_.begin(i); k < neighbours_.end(i) && complete; ++k)
        complete = !particles_.free_surface[neighbours_[k]];
    if (complete) {
      d.volume += particles_.mass[i] * eps / measured; // water volume: eps x apparent volume
      d.density_error = std::max(d.density_error, std::abs(measured / target - 1.0));
    } else {
      d.volume += particles_.mass[i] / rho;
    }
    const Vec3 vf = particles_.velocity[i] / eps;
    const double v2 = norm2(vf);
    d.kinetic_energy += 0.5 * particles_.mass[i] * v2;
    d.max_speed = std::max(d.max_speed, std::sqrt(v2));
  }
  if (decomposition_) {
    const Decomposition &D = *decomposition_;
    d.fluid_particles = static_cast<std::size_t>(D.sum(static_cast<long long>(d.fluid_particles)));
    d.volume = D.sum(d.volume);
    d.kinetic_energy = D.sum(d.kinetic_energy);
    d.max_speed = D.max(d.max_speed);
    d.density_error = D.max(d.density_error);
  }
  diagnostics_ = d;
  diagnostics_step_ = steps_;
  return d;
}

} // namespace isph
