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
#include "isph/fluid_solver.h"

#include "isph/operators.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

namespace isph {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

const char *axis_name(int a) { return a == 0 ? "x" : (a == 1 ? "y" : "z"); }

bool is_wall(Kind k) { return k != Kind::fluid; }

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
  if (dims == 2 && (s.wall[4] || s.wall[5]))
    throw std::invalid_argument("isph: a 2-d fluid lies in the x-y plane; it has no z walls");
  pressure_solver_ = make_pressure_solver(s.ppe_solver);
  lattice_sum_ = lattice_kernel_sum(kernel_, s.spacing);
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

std::size_t FluidSolver::fill(const std::function<bool(const Vec3 &)> &inside) {
  const auto &s = settings_;
  const int dims = s.dimension;
  int n[3] = {1, 1, 1};
  for (int a = 0; a < dims; ++a) n[a] = static_cast<int>(std::lround(s.box.length(a) / s.spacing));
  const double mass = s.density * s.particle_volume();
  std::size_t added = 0;
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        Vec3 r(s.box.lo.x + (i + 0.5) * s.spacing, s.box.lo.y + (j + 0.5) * s.spacing,
               dims == 3 ? s.box.lo.z + (k + 0.5) * s.spacing : grid_lo_.z);
        if (!inside(r)) continue;
        particles_.add(next_id_++, Kind::fluid, r, mass);
        ++added;
      }
  return added;
}

std::size_t FluidSolver::build_walls() {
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
  std::size_t added = 0;
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    if (particles_.kind[i] == Kind::fluid && solid(particles_.position[i])) {
      particles_.kind[i] = Kind::wall;
      ++added;
    }
  }
  // Lattice sites of the box not yet taken (fluid filled only part of it).
  added += fill([&](const Vec3 &r) {
    if (!solid(r)) return false;
    for (std::size_t i = 0; i < particles_.size(); ++i)
      if (norm2(particles_.position[i] - r) < 1e-12 * settings_.spacing * settings_.spacing)
        return false;
    return true;
  });
  for (std::size_t i = 0; i < particles_.size(); ++i)
    if (solid(particles_.position[i])) particles_.kind[i] = Kind::wall;
  return added;
}

void FluidSolver::sort_by_cell() {
  const auto &order = neighbours_.sort_order(particles_.position, settings_.box,
                                             settings_.support(), grid_lo_, grid_hi_);
  particles_.reorder(order);
}

// Lists for the fluid and for the wall particles near it; walls far from water get none.
void FluidSolver::build_neighbours() {
  const std::size_t n = particles_.size();
  active_.resize(n);
  for (std::size_t i = 0; i < n; ++i) active_[i] = particles_.kind[i] == Kind::fluid;
  neighbours_.build(particles_.position, settings_.box, settings_.support(), grid_lo_, grid_hi_,
                    &active_);
}

void FluidSolver::update_neighbours_and_density() {
  build_neighbours();
  compute_density();
  detect_free_surface();
}

// Numerical apparent density <rho_hat_f>_i: the summation density (own mass included) divided
// by its perfect-lattice value, so that a particle in an undisturbed lattice has exactly
// eps rho_f. Eq. (31) compares it with eps rho_f.
void FluidSolver::compute_density() {
  const Neighbourhood nb{particles_, neighbours_, kernel_, settings_.box, eta2_};
  const std::size_t n = particles_.size();
  const double inv_lattice = 1.0 / lattice_sum_;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    particles_.apparent_density[i] =
        particles_.kind[i] == Kind::fluid ? summation_density(nb, i) * inv_lattice : 0.0;
  }
}

// Free surface: a particle whose kernel support is not filled by fluid and walls, i.e. whose
// summation density falls below free_surface_ratio of eps rho_f, gets the Dirichlet condition
// p = 0. On a regular lattice the surface row has about 0.6 and the row below about 0.9 of the
// bulk value, while bulk particles of a flow stay within a few per cent: 0.95 marks the top one or
// two rows and no interior particle. Isolated splash particles are surface particles too, so
// they never enter the PPE with an empty row.
void FluidSolver::detect_free_surface() {
  const std::size_t n = particles_.size();
  const double ratio = settings_.free_surface_ratio;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    const double target = particles_.porosity[i] * settings_.density;
    particles_.free_surface[i] =
        particles_.kind[i] == Kind::fluid && particles_.apparent_density[i] < ratio * target;
  }
}

// Predictor, Eq. (23) with eps = 1: v* = v^n + dt (g + nu lap v^n). The wall particles get the
// predicted velocity described at the top of this file.
void FluidSolver::predict(double dt) {
  const auto &s = settings_;
  const Neighbourhood nb{particles_, neighbours_, kernel_, s.box, eta2_};
  const std::size_t n = particles_.size();
  predicted_velocity_.resize(n);
  const auto &kind = particles_.kind;
  const auto &v = particles_.velocity;
  const auto &porosity = particles_.porosity;
  const double rho = s.density;
  const bool no_slip = s.no_slip;
  const bool viscous = s.viscosity > 0.0;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (is_wall(kind[i])) {
      predicted_velocity_[i] = v[i] + (s.gravity - particles_.acceleration[i]) * dt;
      continue;
    }
    Vec3 acceleration = s.gravity;
    if (viscous) {
      // Eq. (21) applied to each velocity component; a no-slip wall contributes its own
      // velocity, a slip wall nothing.
      const auto density = [&](std::size_t j) {
        return is_wall(kind[j]) ? porosity[i] * rho : porosity[j] * rho;
      };
      const auto value = [&](std::size_t j) {
        if (!is_wall(kind[j])) return v[j];
        return no_slip ? v[j] : v[i];
      };
      acceleration += laplacian<Vec3>(nb, i, density, value) * s.viscosity;
    }
    predicted_velocity_[i] = v[i] + acceleration * dt;
    if (s.dimension == 2) predicted_velocity_[i].z = 0.0;
  }
}

// Stabilized PPE, Eq. (31) with Eq. (26)-(27), as the SPD system -<lap p> = -source over the
// fluid particles that are not on the free surface.
void FluidSolver::assemble_ppe(double dt) {
  const auto &s = settings_;
  const Neighbourhood nb{particles_, neighbours_, kernel_, s.box, eta2_};
  const std::size_t n = particles_.size();
  const auto &kind = particles_.kind;
  const auto &surface = particles_.free_surface;
  const auto &porosity = particles_.porosity;
  const double rho = s.density;

  // Unknowns: fluid particles off the free surface. A group of them that touches no free-surface
  // particle (water pocketed against a wall, a closed tank) would make the system singular
  // (pure Neumann): one particle of each such group is pinned at p = 0, the pressure level a
  // closed volume leaves free.
  ppe_row_.assign(n, -1);
  std::vector<std::uint32_t> parent(n);
  for (std::size_t i = 0; i < n; ++i) parent[i] = static_cast<std::uint32_t>(i);
  auto root = [&parent](std::uint32_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  auto unknown = [&](std::size_t i) { return kind[i] == Kind::fluid && !surface[i]; };
  std::vector<std::uint8_t> anchored(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!unknown(i)) continue;
    for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
      const auto j = neighbours_[k];
      if (kind[j] != Kind::fluid) continue;
      if (!unknown(j)) { anchored[i] = 1; continue; }
      const auto a = root(static_cast<std::uint32_t>(i)), b = root(j);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  }
  for (std::size_t i = 0; i < n; ++i)
    if (unknown(i) && anchored[i]) anchored[root(static_cast<std::uint32_t>(i))] = 1;
  ppe_particle_.clear();
  pinned_ = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!unknown(i)) continue;
    const auto r = root(static_cast<std::uint32_t>(i));
    if (!anchored[r]) { anchored[r] = 1; ++pinned_; continue; } // i is the first of its group
    ppe_row_[i] = static_cast<int>(ppe_particle_.size());
    ppe_particle_.push_back(i);
  }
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
#pragma omp parallel for schedule(static)
  for (int r = 0; r < rows; ++r) {
    const std::size_t i = ppe_particle_[r];
    const double rho_hat_i = apparent(i);
    // Eq. (26): divergence of the predicted Darcy velocity.
    const double div = divergence(nb, i, apparent, [&](std::size_t j) {
      return predicted_velocity_[j];
    });
    // Eq. (31): C_r/eps (rho_f/dt div + gamma (rho_hat - <rho_hat>)/dt^2); C_r = eps = 1 here.
    double source = rho / dt * div +
                    s.gamma * (rho_hat_i - particles_.apparent_density[i]) / (dt * dt);
    // Eq. (27), one coefficient per neighbour.
    int slot = A.row_start[r] + 1;
    double diagonal = 0.0;
    for (auto k = neighbours_.begin(i); k < neighbours_.end(i); ++k) {
      const auto j = neighbours_[k];
      const Vec3 rij = nb.r_ij(i, j);
      if (is_wall(kind[j])) {
        const double c = laplacian_coefficient(nb, rij, particles_.mass[j], rho_hat_i, rho_hat_i);
        // Known wall term: c (p_w - p_i) with the hydrostatic extension.
        source -= c * rho * dot(s.gravity - particles_.acceleration[j], rij);
        continue;
      }
      const double c = laplacian_coefficient(nb, rij, particles_.mass[j], rho_hat_i, apparent(j));
      diagonal += c;
      if (ppe_row_[j] >= 0) {
        A.column[slot] = ppe_row_[j];
        A.value[slot] = -c;
        ++slot;
      } // free-surface neighbour: p_j = 0 adds only to the diagonal
    }
    A.column[A.row_start[r]] = r;
    A.value[A.row_start[r]] = diagonal;
    ppe_rhs_[r] = -source;
    ppe_solution_[r] = particles_.pressure[i]; // warm start
  }
}

// Corrector Eq. (24) with the pressure gradient Eq. (29), then the position update Eq. (30).
void FluidSolver::correct(double dt) {
  const auto &s = settings_;
  const Neighbourhood nb{particles_, neighbours_, kernel_, s.box, eta2_};
  const std::size_t n = particles_.size();
  const auto &kind = particles_.kind;
  const auto &porosity = particles_.porosity;
  const auto &p = particles_.pressure;
  const double rho = s.density;
  std::vector<Vec3> &v = particles_.velocity;
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    if (is_wall(kind[i])) continue;
    const auto density = [&](std::size_t j) {
      return is_wall(kind[j]) ? porosity[i] * rho : porosity[j] * rho;
    };
    const auto pressure = [&](std::size_t j) {
      if (!is_wall(kind[j])) return p[j];
      return p[i] + rho * dot(s.gravity - particles_.acceleration[j], nb.r_ij(i, j));
    };
    Vec3 grad_p;
    switch (s.pressure_gradient) {
    case GradientForm::symmetric: grad_p = gradient_symmetric(nb, i, density, pressure); break;
    case GradientForm::difference: grad_p = gradient(nb, i, density, pressure); break;
    case GradientForm::corrected:
      // Near the free surface (cut support) the corrected Eq. (19); in the bulk, and where the
      // correction is ill-conditioned, the paper's momentum-conserving Eq. (29).
      if (!(particles_.apparent_density[i] < s.correction_ratio * porosity[i] * rho &&
            gradient_corrected(nb, i, density, pressure, 0.25, grad_p)))
        grad_p = gradient_symmetric(nb, i, density, pressure);
      break;
    }
    v[i] = predicted_velocity_[i] - grad_p * (dt / rho); // Eq. (24), eps = C_r = 1
    if (s.dimension == 2) v[i].z = 0.0;
  }
  // Eq. (30): r^{n+1} = r^n + v_D^{n+1} / eps dt
  for (std::size_t i = 0; i < n; ++i) {
    if (kind[i] != Kind::fluid) continue;
    Vec3 r = s.box.wrap(particles_.position[i] + v[i] * (dt / porosity[i]));
    // Safeguard: the pressure keeps particles off the walls, but a free-surface particle (p = 0)
    // sliding along a wall is not held by it. One that crosses a wall face is reflected back
    // and loses its velocity into the wall; the count is reported.
    for (int a = 0; a < s.dimension; ++a) {
      if (s.wall[2 * a] && r[a] < s.box.lo[a]) {
        r[a] = 2.0 * s.box.lo[a] - r[a];
        v[i][a] = std::max(v[i][a], 0.0);
        ++wall_reflections_;
      }
      if (s.wall[2 * a + 1] && r[a] > s.box.hi[a]) {
        r[a] = 2.0 * s.box.hi[a] - r[a];
        v[i][a] = std::min(v[i][a], 0.0);
        ++wall_reflections_;
      }
    }
    particles_.position[i] = r;
  }
  // Wall pressures for output and wall forces: the kernel average of the extension seen from
  // the fluid neighbours.
#pragma omp parallel for schedule(static)
  for (std::size_t w = 0; w < n; ++w) {
    if (!is_wall(kind[w])) continue;
    double sum = 0.0, weight = 0.0;
    for (auto k = neighbours_.begin(w); k < neighbours_.end(w); ++k) {
      const auto j = neighbours_[k];
      if (is_wall(kind[j])) continue;
      const Vec3 r = nb.r_ij(j, w); // x_w - x_j
      const double W = kernel_.value(norm(r));
      sum += W * (p[j] + rho * dot(s.gravity - particles_.acceleration[w], r));
      weight += W;
    }
    particles_.pressure[w] = weight > 0.0 ? sum / weight : 0.0;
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
  const Neighbourhood nb{particles_, neighbours_, kernel_, s.box, eta2_};
  const std::size_t n = particles_.size();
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
      const double volume = particles_.mass[j] / (particles_.porosity[j] * s.density);
      grad_c += kernel_.gradient(r, norm(r)) * volume;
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

StepReport FluidSolver::step(double dt) {
  if (!(dt > 0.0)) throw std::invalid_argument("isph: time step must be > 0");
  StepReport report;
  auto t0 = Clock::now();
  // 1. Neighbour search, with a cell sort now and then for memory locality.
  if (settings_.sort_every > 0 && steps_ % settings_.sort_every == 0) sort_by_cell();
  build_neighbours();
  times_.neighbours += seconds_since(t0);
  // 2. Porosity: 1 everywhere (no porous effect in this scene).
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
  report.ppe = pressure_solver_->solve(ppe_matrix_, ppe_rhs_, ppe_solution_, settings_.ppe);
  times_.solve += seconds_since(t0);
  report.ppe_unknowns = ppe_particle_.size();
  report.pinned = pinned_;
  report.wall_reflections = wall_reflections_;
  {
    auto &p = particles_.pressure;
    for (std::size_t i = 0; i < particles_.size(); ++i)
      if (particles_.kind[i] == Kind::fluid) p[i] = ppe_row_[i] >= 0 ? ppe_solution_[ppe_row_[i]] : 0.0;
  }
  // 7. Corrector, Eq. (24), and position update, Eq. (30).
  t0 = Clock::now();
  correct(dt);
  if (settings_.shifting > 0.0) shift(dt);
  times_.corrector += seconds_since(t0);

  for (std::size_t i = 0; i < particles_.size(); ++i) {
    report.free_surface_particles += particles_.free_surface[i];
    if (particles_.kind[i] != Kind::fluid) continue;
    const Vec3 &r = particles_.position[i];
    if (!std::isfinite(r.x) || !std::isfinite(r.y) || !std::isfinite(r.z) ||
        !std::isfinite(particles_.pressure[i]))
      throw std::runtime_error("isph: particle " + std::to_string(particles_.id[i]) +
                               " has a non-finite position or pressure at step " +
                               std::to_string(steps_ + 1));
  }
  const Diagnostics d = diagnostics();
  report.dt_limit_cfl = d.max_speed > 0.0 ? settings_.cfl * settings_.h() / d.max_speed : 0.0;
  report.dt_limit_viscous =
      settings_.viscosity > 0.0 ? 0.125 * settings_.h() * settings_.h() / settings_.viscosity : 0.0;
  time_ += dt;
  ++steps_;
  last_ = report;
  return report;
}

double FluidSolver::probe_pressure(const Vec3 &point) const {
  double sum = 0.0, weight = 0.0;
  const double reach2 = settings_.support() * settings_.support();
  for (std::size_t j = 0; j < particles_.size(); ++j) {
    const Vec3 r = settings_.box.minimum_image(particles_.position[j] - point);
    const double r2 = norm2(r);
    if (r2 >= reach2) continue;
    const double w = kernel_.value(std::sqrt(r2)) * particles_.mass[j] /
                     (particles_.porosity[j] * settings_.density);
    sum += w * particles_.pressure[j];
    weight += w;
  }
  return weight > 0.0 ? sum / weight : 0.0;
}

// Volume: a particle with a complete kernel support (neither itself nor any neighbour on the free
// surface) counts m / <rho_hat>, so compression and expansion of the bulk show; the surface band,
// where the summation density is cut by the missing air side, counts its nominal m / (eps rho_f).
Diagnostics FluidSolver::diagnostics() const {
  Diagnostics d;
  const double rho = settings_.density;
  const bool have_lists = neighbours_.size() == particles_.size();
  for (std::size_t i = 0; i < particles_.size(); ++i) {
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
      d.volume += particles_.mass[i] / measured;
      d.density_error = std::max(d.density_error, std::abs(measured / target - 1.0));
    } else {
      d.volume += particles_.mass[i] / target;
    }
    const Vec3 vf = particles_.velocity[i] / eps;
    const double v2 = norm2(vf);
    d.kinetic_energy += 0.5 * particles_.mass[i] * v2;
    d.max_speed = std::max(d.max_speed, std::sqrt(v2));
  }
  return d;
}

} // namespace isph
