// Flume instruments: pressure, piezo head, surface elevation, volume flux. See probes.h.
#include "isph/probes.h"

#include "isph/operators.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

namespace isph {

namespace {
// The sensors sum over the particles of one rank: a decomposed fluid's would be partial sums.
void refuse_decomposed(const FluidSolver &solver) {
  if (solver.decomposed())
    throw std::logic_error("isph: sensors of a fluid decomposed over MPI ranks are not ported yet");
}
} // namespace

double pressure_at(const FluidSolver &solver, const Vec3 &point) {
  refuse_decomposed(solver);
  const auto &s = solver.settings();
  const auto &p = solver.particles();
  double sum = 0.0, weight = 0.0;
  const double reach2 = s.support() * s.support();
  for (std::size_t j = 0; j < p.size(); ++j) {
    const Vec3 r = s.box.minimum_image(p.position[j] - point);
    const double r2 = norm2(r);
    if (r2 >= reach2) continue;
    const double w = solver.kernel().value(std::sqrt(r2)) * p.mass[j] / (p.porosity[j] * s.density);
    sum += w * p.pressure[j];
    weight += w;
  }
  return weight > 0.0 ? sum / weight + dot(s.mean_pressure_gradient, point) : 0.0;
}

double piezo_head_at(const FluidSolver &solver, const Vec3 &point) {
  const auto &s = solver.settings();
  const double g = norm(s.gravity);
  if (g == 0.0) return 0.0;
  const Vec3 up = s.gravity * (-1.0 / g);
  return pressure_at(solver, point) / (s.density * g) + dot(up, point) - s.head_datum; // Eq. (56)
}

double surface_elevation(const FluidSolver &solver, double x) {
  refuse_decomposed(solver);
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
  // Water and walls within r_e of the gauge's plane, highest first.
  std::vector<std::size_t> near;
  for (std::size_t j = 0; j < p.size(); ++j)
    if (std::abs(s.box.minimum_image(p.position[j] - Vec3(x, 0, 0)).x) < re) near.push_back(j);
  std::sort(near.begin(), near.end(),
            [&](std::size_t a, std::size_t b) { return p.position[a][up] > p.position[b][up]; });
  const int lines = s.dimension == 3 ? static_cast<int>(std::lround(s.box.length(1) / r0)) : 1;
  const double floor = s.box.lo[up], step = r0 / 8.0;
  double total = 0.0;
  for (int k = 0; k < lines; ++k) {
    Vec3 point(x, 0.0, 0.5 * (s.box.lo.z + s.box.hi.z)); // 2-d particles lie at mid-depth in z
    if (s.dimension == 3) point.y = s.box.lo.y + (k + 0.5) * r0;
    std::vector<std::size_t> line; // those within r_e of this vertical line, highest first
    double top = -std::numeric_limits<double>::infinity(); // of the water near the line
    for (std::size_t j : near) {
      Vec3 d = s.box.minimum_image(p.position[j] - point);
      d[up] = 0.0;
      if (norm2(d) >= re * re) continue;
      line.push_back(j);
      if (p.kind[j] == Kind::fluid) top = std::max(top, p.position[j][up]);
    }
    // Walls count up to the water's top only: a side wall or a body piercing the surface is
    // not water above it.
    line.erase(std::remove_if(line.begin(), line.end(),
                              [&](std::size_t j) {
                                return p.kind[j] != Kind::fluid && p.position[j][up] > top + 0.5 * r0;
                              }),
               line.end());
    const auto concentration = [&](double z) {
      point[up] = z;
      double c = 0.0;
      for (std::size_t j : line) {
        if (p.position[j][up] > z + re) continue;
        if (p.position[j][up] < z - re) break;
        c += solver.kernel().value(norm(s.box.minimum_image(p.position[j] - point))) * volume(j);
      }
      return c / lattice;
    };
    // The first point from above where C reaches 1/2, between it and the sample above it
    // linearly; the floor if the line meets nothing.
    double elevation = floor;
    if (std::isfinite(top)) {
      double z_above = p.position[line.front()][up] + re, c_above = 0.0;
      for (double z = z_above - step; z >= floor; z -= step) {
        const double c = concentration(z);
        if (c >= 0.5) {
          elevation = z + step * (c - 0.5) / (c - c_above);
          break;
        }
        z_above = z;
        c_above = c;
      }
    }
    total += std::max(elevation, floor);
  }
  return total / lines;
}

double volume_flux(const FluidSolver &solver, double x) {
  refuse_decomposed(solver);
  const auto &s = solver.settings();
  const auto &p = solver.particles();
  const double half = 0.5 * s.spacing;
  double flux = 0.0;
  for (std::size_t j = 0; j < p.size(); ++j) {
    if (p.kind[j] != Kind::fluid) continue;
    const double d = s.box.minimum_image(p.position[j] - Vec3(x, 0, 0)).x;
    if (d < -half || d >= half) continue;
    flux += p.mass[j] / s.density * p.velocity[j].x / p.porosity[j];
  }
  return flux / s.spacing;
}

} // namespace isph
