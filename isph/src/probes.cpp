// Flume instruments: pressure, piezo head, surface elevation, volume flux. See probes.h.
#include "isph/probes.h"

#include "isph/decomposition.h"
#include "isph/operators.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace isph {

namespace {
// The sensors are sums over the particles each rank owns, reduced over the ranks of a decomposed
// fluid (ghosts left out: they are other ranks' particles); the serial solver owns them all.
void reduce_sum(const FluidSolver &solver, std::vector<double> &values) {
  if (const Decomposition *d = solver.decomposition()) d->sum(values);
}
// Element-wise maxima over the ranks, in one reduction.
void reduce_max(const FluidSolver &solver, std::vector<double> &values) {
  const Decomposition *d = solver.decomposition();
  if (!d) return;
  for (double &v : values) v = -v;
  d->min(values);
  for (double &v : values) v = -v;
}
} // namespace

double pressure_at(const FluidSolver &solver, const Vec3 &point) {
  const auto &s = solver.settings();
  const auto &p = solver.particles();
  std::vector<double> sums = {0.0, 0.0}; // sum p_j V_j W, sum V_j W
  const double reach2 = s.support() * s.support();
  for (std::size_t j = 0; j < solver.owned(); ++j) {
    const Vec3 r = s.box.minimum_image(p.position[j] - point);
    const double r2 = norm2(r);
    if (r2 >= reach2) continue;
    const double w = solver.kernel().value(std::sqrt(r2)) * p.mass[j] / (p.porosity[j] * s.density);
    sums[0] += w * p.pressure[j];
    sums[1] += w;
  }
  reduce_sum(solver, sums);
  return sums[1] > 0.0 ? sums[0] / sums[1] + dot(s.mean_pressure_gradient, point) : 0.0;
}

double piezo_head_at(const FluidSolver &solver, const Vec3 &point) {
  const auto &s = solver.settings();
  const double g = norm(s.gravity);
  if (g == 0.0) return 0.0;
  const Vec3 up = s.gravity * (-1.0 / g);
  return pressure_at(solver, point) / (s.density * g) + dot(up, point) - s.head_datum; // Eq. (56)
}

double surface_elevation(const FluidSolver &solver, double x) {
  const auto &s = solver.settings();
  const auto &p = solver.particles();
  const int up = solver.up_axis();
  if (up != s.dimension - 1)
    throw std::invalid_argument("isph: a wave gauge needs gravity along -y (2-d) or -z (3-d)");
  const double r0 = s.spacing, re = s.support();
  const double lattice = lattice_kernel_sum(solver.kernel(), r0);
  const auto volume = [&](std::size_t j) { // V_hat_j; a wall particle stands for r0^d
    return p.kind[j] == Kind::fluid ? p.mass[j] / (p.porosity[j] * s.density) : s.particle_volume();
  };
  const double lowest = -std::numeric_limits<double>::infinity();
  // Water and walls within r_e of the gauge's plane.
  std::vector<std::size_t> near;
  for (std::size_t j = 0; j < solver.owned(); ++j)
    if (std::abs(s.box.minimum_image(p.position[j] - Vec3(x, 0, 0)).x) < re) near.push_back(j);
  const int lines = s.dimension == 3 ? static_cast<int>(std::lround(s.box.length(1) / r0)) : 1;
  const double floor = s.box.lo[up], step = r0 / 8.0;
  const auto line_point = [&](int k) {
    Vec3 point(x, 0.0, 0.5 * (s.box.lo.z + s.box.hi.z)); // 2-d particles lie at mid-depth in z
    if (s.dimension == 3) point.y = s.box.lo.y + (k + 0.5) * r0;
    return point;
  };
  // Those within r_e of each vertical line, and the top of the water near it (over all ranks).
  std::vector<std::vector<std::size_t>> line(static_cast<std::size_t>(lines));
  std::vector<double> top(static_cast<std::size_t>(lines), lowest);
  for (int k = 0; k < lines; ++k) {
    const Vec3 point = line_point(k);
    for (std::size_t j : near) {
      Vec3 d = s.box.minimum_image(p.position[j] - point);
      d[up] = 0.0;
      if (norm2(d) >= re * re) continue;
      line[k].push_back(j);
      if (p.kind[j] == Kind::fluid) top[k] = std::max(top[k], p.position[j][up]);
    }
  }
  reduce_max(solver, top);
  // Walls count up to the water's top only: a side wall or a body piercing the surface is not
  // water above it. The search starts r_e above the highest particle a line keeps.
  std::vector<double> start(static_cast<std::size_t>(lines), lowest);
  for (int k = 0; k < lines; ++k) {
    auto &members = line[k];
    members.erase(std::remove_if(members.begin(), members.end(),
                                 [&](std::size_t j) {
                                   return p.kind[j] != Kind::fluid && p.position[j][up] > top[k] + 0.5 * r0;
                                 }),
                  members.end());
    for (std::size_t j : members) start[k] = std::max(start[k], p.position[j][up] + re);
  }
  reduce_max(solver, start);
  // The concentration C = sum_j V_j W / C_lattice at the samples z = start - m step down to the
  // floor, line after line, summed over the ranks in one reduction.
  std::vector<std::size_t> first(static_cast<std::size_t>(lines) + 1, 0);
  for (int k = 0; k < lines; ++k) {
    const bool water = std::isfinite(top[k]);
    const long samples = water ? std::max(0L, static_cast<long>(std::floor((start[k] - floor) / step))) : 0;
    first[k + 1] = first[k] + static_cast<std::size_t>(samples);
  }
  std::vector<double> concentration(first[lines], 0.0);
  for (int k = 0; k < lines; ++k) {
    Vec3 point = line_point(k);
    for (std::size_t m = first[k]; m < first[k + 1]; ++m) {
      point[up] = start[k] - static_cast<double>(m - first[k] + 1) * step;
      double c = 0.0;
      for (std::size_t j : line[k]) {
        const double dz = p.position[j][up] - point[up];
        if (dz > re || dz < -re) continue;
        c += solver.kernel().value(norm(s.box.minimum_image(p.position[j] - point))) * volume(j);
      }
      concentration[m] = c / lattice;
    }
  }
  reduce_sum(solver, concentration);
  // The first sample from above where C reaches 1/2, between it and the sample above it
  // linearly; the floor if the line meets nothing.
  double total = 0.0;
  for (int k = 0; k < lines; ++k) {
    double elevation = floor, c_above = 0.0;
    for (std::size_t m = first[k]; m < first[k + 1]; ++m) {
      const double z = start[k] - static_cast<double>(m - first[k] + 1) * step, c = concentration[m];
      if (c >= 0.5) {
        elevation = z + step * (c - 0.5) / (c - c_above);
        break;
      }
      c_above = c;
    }
    total += std::max(elevation, floor);
  }
  return total / lines;
}

double volume_flux(const FluidSolver &solver, double x) {
  const auto &s = solver.settings();
  const auto &p = solver.particles();
  const double half = 0.5 * s.spacing;
  std::vector<double> flux = {0.0};
  for (std::size_t j = 0; j < solver.owned(); ++j) {
    if (p.kind[j] != Kind::fluid) continue;
    const double d = s.box.minimum_image(p.position[j] - Vec3(x, 0, 0)).x;
    if (d < -half || d >= half) continue;
    flux[0] += p.mass[j] / s.density * p.velocity[j].x / p.porosity[j];
  }
  reduce_sum(solver, flux);
  return flux[0] / s.spacing;
}

} // namespace isph
