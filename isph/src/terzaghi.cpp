#include "isph/terzaghi.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace isph {

NeighbourQuery all_candidates(std::size_t n) {
  return [n](std::size_t, const std::function<void(std::size_t)> &visit) {
    for (std::size_t j = 0; j < n; ++j) visit(j);
  };
}

NeighbourQuery candidates_from(const NeighbourList &list) {
  return [&list](std::size_t i, const std::function<void(std::size_t)> &visit) {
    for (std::uint32_t k = list.begin(i); k < list.end(i); ++k) visit(list[k]);
  };
}

Vec3 smoothed_gradient(std::size_t sphere, const Vec3 &x_s, const std::vector<Vec3> &position,
                       const std::vector<double> &volume, const std::vector<Vec3> &gradient,
                       const CubicSplineKernel &w, const NeighbourQuery &fluid_near) {
  if (volume.size() != position.size() || gradient.size() != position.size())
    throw std::invalid_argument("isph terzaghi: fluid position, volume and gradient sizes differ");
  Vec3 i_s;
  fluid_near(sphere, [&](std::size_t j) {
    const double r = norm(position[j] - x_s);
    if (r < w.support()) i_s += gradient[j] * (volume[j] * w.value(r)); // Eq. (58)
  });
  return i_s;
}

SurfaceNormal surface_normal(std::size_t i, const std::vector<Vec3> &position,
                             const std::vector<double> &volume, const std::vector<bool> &piping,
                             const CubicSplineKernel &w, const NeighbourQuery &neighbours,
                             double min_resultant) {
  Vec3 sum;
  double gross = 0.0;
  neighbours(i, [&](std::size_t j) {
    if (j == i || piping[j]) return; // Eq. (63): stable j != i only
    const Vec3 r_ij = position[j] - position[i];
    const double r = norm(r_ij);
    if (!(r < w.support())) return;
    const Vec3 term = w.gradient(r_ij, r) * volume[j];
    sum += term;
    gross += norm(term);
  });
  SurfaceNormal out;
  const double length = norm(sum);
  out.resultant = gross > 0.0 ? length / gross : 0.0;
  if (gross > 0.0 && out.resultant >= min_resultant) {
    out.normal = -sum / length; // Eq. (62)
    out.defined = true;
  }
  return out;
}

std::vector<SurfaceNormal> surface_normals(const std::vector<Vec3> &position,
                                           const std::vector<double> &volume,
                                           const std::vector<bool> &piping,
                                           const CubicSplineKernel &w, double min_resultant,
                                           std::size_t wanted) {
  const std::size_t n = position.size();
  wanted = std::min(wanted, n);
  if (volume.size() != n || piping.size() != n)
    throw std::invalid_argument("isph terzaghi: position, volume and piping sizes differ");
  std::vector<SurfaceNormal> out(n);
  if (n == 0) return out;
  const double re = w.support(), re2 = re * re;

  // Cells of side >= r_e / 2 over the points' bounding box (a pair within r_e lies at most two
  // cells apart: 5^3 cells of (r_e/2)^3 hold 27 % of their points within r_e, 3^3 of r_e^3 15 %);
  // items sorted by cell.
  constexpr long reach = 2;
  Vec3 lo = position[0], hi = position[0];
  for (const Vec3 &x : position)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], x[a]);
      hi[a] = std::max(hi[a], x[a]);
    }
  long cells[3];
  for (int a = 0; a < 3; ++a)
    cells[a] = std::max(1L, static_cast<long>((hi[a] - lo[a]) / (re / reach)));
  auto cell_coord = [&](const Vec3 &x, int a) {
    const double extent = hi[a] - lo[a] > 0.0 ? hi[a] - lo[a] : 1.0;
    const long c = static_cast<long>((x[a] - lo[a]) / extent * cells[a]);
    return std::min(std::max(c, 0L), cells[a] - 1);
  };
  const std::size_t ncell = static_cast<std::size_t>(cells[0] * cells[1] * cells[2]);
  std::vector<std::size_t> cell_of(n), start(ncell + 1, 0), sorted(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 &x = position[i];
    cell_of[i] = static_cast<std::size_t>(
        (cell_coord(x, 2) * cells[1] + cell_coord(x, 1)) * cells[0] + cell_coord(x, 0));
    ++start[cell_of[i] + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) start[c + 1] += start[c];
  {
    std::vector<std::size_t> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) sorted[fill[cell_of[i]]++] = i;
  }

  // The points in cell order (positions, volumes, stable flags), so that the cells of one row
  // along x are one contiguous range.
  std::vector<Vec3> x(n);
  std::vector<double> v(n), stable(n);
  std::vector<std::uint8_t> neighbour_only(n);
  for (std::size_t s = 0; s < n; ++s) {
    x[s] = position[sorted[s]];
    v[s] = volume[sorted[s]];
    stable[s] = piping[sorted[s]] ? 0.0 : 1.0;
    neighbour_only[s] = sorted[s] >= wanted;
  }
  std::vector<Vec3> sum_sorted(n);
  std::vector<double> gross_sorted(n, 0.0);
  // Each pair (a, b) once: grad W(x_b - x_a) V_b onto a when b is stable, and its opposite
  // V_a onto b when a is (Eq. 63). Every sum takes its terms in the order of a cell-by-cell
  // pass over the pairs, so the normals are the same to the last bit whatever the grouping.
  const auto pairs = [&](std::size_t a, std::size_t b0, std::size_t b1) {
    const Vec3 xa = x[a];
    const double va = v[a] * stable[a];
    const bool a_neighbour_only = neighbour_only[a] != 0;
    for (std::size_t b = b0; b < b1; ++b) {
      if (a_neighbour_only && neighbour_only[b]) continue; // neither end's normal is wanted
      const Vec3 r_ab = x[b] - xa;
      const double r2 = norm2(r_ab);
      if (!(r2 < re2)) continue;
      const double r = std::sqrt(r2);
      const double factor = w.gradient_factor(r);
      const Vec3 g = r_ab * factor;
      const double g_len = std::abs(factor) * r;
      const double vb = v[b] * stable[b];
      sum_sorted[a] += g * vb;
      gross_sorted[a] += g_len * vb;
      sum_sorted[b] -= g * va;
      gross_sorted[b] += g_len * va;
    }
  };
  for (long cz = 0; cz < cells[2]; ++cz)
    for (long cy = 0; cy < cells[1]; ++cy)
      for (long cx = 0; cx < cells[0]; ++cx) {
        const std::size_t c = static_cast<std::size_t>((cz * cells[1] + cy) * cells[0] + cx);
        const long x0 = std::max(cx - reach, 0L), x1 = std::min(cx + reach, cells[0] - 1);
        for (std::size_t a = start[c]; a < start[c + 1]; ++a) {
          // The rest of this cell and the cells after it along x.
          pairs(a, a + 1, start[c + static_cast<std::size_t>(x1 - cx) + 1]);
          // The rows "after" this one within the reach.
          for (long dz = 0; dz <= reach; ++dz)
            for (long dy = dz == 0 ? 1 : -reach; dy <= reach; ++dy) {
              const long ny = cy + dy, nz = cz + dz;
              if (ny < 0 || ny >= cells[1] || nz >= cells[2]) continue;
              const std::size_t row = static_cast<std::size_t>((nz * cells[1] + ny) * cells[0]);
              pairs(a, start[row + x0], start[row + x1 + 1]);
            }
        }
      }
  std::vector<Vec3> sum(n);
  std::vector<double> gross(n, 0.0);
  for (std::size_t s = 0; s < n; ++s) {
    sum[sorted[s]] = sum_sorted[s];
    gross[sorted[s]] = gross_sorted[s];
  }
  for (std::size_t i = 0; i < wanted; ++i) {
    SurfaceNormal &o = out[i];
    const double length = norm(sum[i]);
    o.resultant = gross[i] > 0.0 ? length / gross[i] : 0.0;
    if (gross[i] > 0.0 && o.resultant >= min_resultant) {
      o.normal = -sum[i] / length; // Eq. (62)
      o.defined = true;
    }
  }
  return out;
}

double piped_density(const PipingDensityLaw &law, double eps_s) {
  if (!(law.eps_ave < law.eps_susp))
    throw std::invalid_argument("isph terzaghi: eps_ave must be below eps_susp (Eq. 64)");
  // Eq. (64)
  if (eps_s < law.eps_ave) return law.rho_s0;
  if (eps_s > law.eps_susp) return law.rho_min;
  return (law.rho_min - law.rho_s0) / (law.eps_susp - law.eps_ave) * (eps_s - law.eps_ave) +
         law.rho_s0;
}

std::vector<PipingState> initial_piping_states(std::size_t n, const PipingDensityLaw &law) {
  return std::vector<PipingState>(n, PipingState{false, false, law.rho_s0});
}

PipingStepCounts update_piping(std::vector<PipingState> &state, const std::vector<Vec3> &position,
                               const std::vector<double> &volume,
                               const std::vector<double> &porosity,
                               const std::vector<Vec3> &gradient, const CubicSplineKernel &w,
                               const NeighbourQuery &neighbours, const PipingSettings &settings) {
  const std::size_t n = state.size();
  if (position.size() != n || volume.size() != n || porosity.size() != n || gradient.size() != n)
    throw std::invalid_argument("isph terzaghi: state, position, volume, porosity and gradient "
                                "sizes differ (" + std::to_string(n) + " spheres)");
  const double up_length = norm(settings.up);
  if (!(up_length > 0.0)) throw std::invalid_argument("isph terzaghi: up must be non-zero");
  const Vec3 up = settings.up / up_length;

  // Omega_m^piping as it stood at the start of the step, for Eq. (63).
  std::vector<bool> was_piping(n);
  for (std::size_t i = 0; i < n; ++i) was_piping[i] = state[i].piping;

  PipingStepCounts counts;
  for (std::size_t i = 0; i < n; ++i) {
    const SurfaceNormal sn =
        surface_normal(i, position, volume, was_piping, w, neighbours, settings.min_resultant);
    const Vec3 normal = sn.defined ? sn.normal : up; // inside the bed: Eq. (60)
    const double i_c = critical_gradient(settings.gs, porosity[i]);
    PipingState &s = state[i];
    s.piping = piping_criterion(gradient[i], normal, i_c, settings.sign); // Eq. (61)
    if (s.piping && !s.has_piped) {
      s.has_piped = true;
      ++counts.newly_piping;
    }
    if (s.has_piped) {
      const double rho = std::min(s.density, piped_density(settings.density, porosity[i]));
      counts.mass_lost += volume[i] * (s.density - rho);
      s.density = rho;
      ++counts.ever_piped;
    }
    if (s.piping) ++counts.piping;
  }
  return counts;
}

} // namespace isph
