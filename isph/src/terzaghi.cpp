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

namespace {
// The terms of the pairs (a, b_k), k < m, of surface_normals: with g = grad W(x_b - x_a) and
// |g|, b's sums (on_*) get -g V_a and |g| V_a, and a's terms (out_*) are g V_b and |g| V_b. No
// branch and no aliasing (restrict), so that the loop is vectorised; compiled also for AVX2,
// which the machine's processor picks at run time where it has it (4 pairs at a time instead
// of 2; the same values: no fused multiply-add).
__attribute__((target_clones("avx2", "default"))) void pair_terms(
    const CubicSplineKernel &w, double ax, double ay, double az, double va,
    const double *__restrict__ bx, const double *__restrict__ by, const double *__restrict__ bz,
    const double *__restrict__ bv, std::size_t m, double *__restrict__ on_x,
    double *__restrict__ on_y, double *__restrict__ on_z, double *__restrict__ on_g,
    double *__restrict__ out_x, double *__restrict__ out_y, double *__restrict__ out_z,
    double *__restrict__ out_g) {
  const CubicSplineKernel kernel = w; // a local copy: its constants stay in registers
  for (std::size_t k = 0; k < m; ++k) {
    const double dx = bx[k] - ax, dy = by[k] - ay, dz = bz[k] - az;
    const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double factor = kernel.gradient_factor_selected(r);
    const double gx = dx * factor, gy = dy * factor, gz = dz * factor;
    const double g_len = std::abs(factor) * r, vb = bv[k];
    out_x[k] = gx * vb;
    out_y[k] = gy * vb;
    out_z[k] = gz * vb;
    out_g[k] = g_len * vb;
    on_x[k] -= gx * va;
    on_y[k] -= gy * va;
    on_z[k] -= gz * va;
    on_g[k] += g_len * va;
  }
}

// In x[0, m), sorted ascending: b0 += how many are below lo, b1 += how many are at most hi (so
// [b0, b1) are those in [lo, hi]), counted without a branch.
__attribute__((target_clones("avx2", "default"))) void count_within(
    const double *__restrict__ x, std::size_t m, double lo, double hi, std::size_t &b0,
    std::size_t &b1) {
  std::size_t below = 0, upto = 0;
  for (std::size_t k = 0; k < m; ++k) {
    below += x[k] < lo;
    upto += x[k] <= hi;
  }
  b0 += below;
  b1 += upto;
}
} // namespace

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

  // Rows: cells of side >= r_e / 2 across y and z over the points' bounding box (a pair within
  // r_e lies at most two rows apart), the points of each row sorted along x. For a point a and a
  // row within the reach, only the points of the row whose x lies within sqrt(r_e^2 - g^2) of
  // a's are tried, g the distance in y-z from a to the row's band: on the breakwater's mound at
  // r0 = 1 cm (r_e = 4.8 d) 54 % of those tried are within r_e, against 24 % for the points of
  // whole cells of r_e / 2 (README, "Speed").
  constexpr long reach = 2;
  Vec3 lo = position[0], hi = position[0];
  for (const Vec3 &x : position)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], x[a]);
      hi[a] = std::max(hi[a], x[a]);
    }
  long cells[3] = {1, 1, 1};
  double side[3] = {1.0, 1.0, 1.0};
  for (int a = 1; a < 3; ++a) {
    const double extent = hi[a] - lo[a];
    cells[a] = std::max(1L, static_cast<long>(extent / (re / reach)));
    side[a] = extent > 0.0 ? extent / static_cast<double>(cells[a]) : 1.0;
  }
  auto cell_coord = [&](const Vec3 &x, int a) {
    const long c = static_cast<long>((x[a] - lo[a]) / side[a]);
    return std::min(std::max(c, 0L), cells[a] - 1);
  };
  const std::size_t nrow = static_cast<std::size_t>(cells[1] * cells[2]);
  std::vector<std::size_t> row_of(n), start(nrow + 1, 0), sorted(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 &x = position[i];
    row_of[i] = static_cast<std::size_t>(cell_coord(x, 2) * cells[1] + cell_coord(x, 1));
    ++start[row_of[i] + 1];
  }
  for (std::size_t c = 0; c < nrow; ++c) start[c + 1] += start[c];
  {
    std::vector<std::size_t> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) sorted[fill[row_of[i]]++] = i;
    // Along x, ties by index: the same order every call.
    const auto along_x = [&](std::size_t a, std::size_t b) {
      return position[a].x < position[b].x || (position[a].x == position[b].x && a < b);
    };
    for (std::size_t c = 0; c < nrow; ++c)
      std::sort(sorted.begin() + static_cast<long>(start[c]),
                sorted.begin() + static_cast<long>(start[c + 1]), along_x);
  }

  // The points in row order, by component (positions; volumes of the stable points, 0 for the
  // piping ones, Eq. (63)).
  std::vector<double> px(n), py(n), pz(n), vs(n);
  std::vector<std::uint8_t> neighbour_only(n);
  for (std::size_t s = 0; s < n; ++s) {
    const Vec3 &r = position[sorted[s]];
    px[s] = r.x;
    py[s] = r.y;
    pz[s] = r.z;
    vs[s] = piping[sorted[s]] ? 0.0 : volume[sorted[s]];
    neighbour_only[s] = sorted[s] >= wanted;
  }
  std::vector<double> sx(n, 0.0), sy(n, 0.0), sz(n, 0.0), sg(n, 0.0); // sum and gross, Eq. (62)
  // Each pair (a, b) once: grad W(x_b - x_a) V_b onto a when b is stable, and its opposite
  // V_a onto b when a is (Eq. 63). A pair beyond r_e has a factor of 0 and adds nothing.
  // For one a the candidates b of a row are contiguous: their terms are computed without a
  // branch (pair_terms, vectorised), b's added in place and a's kept in t*, then added to a's
  // sums in the order of b (one by one: the order does not depend on the vector width). Every
  // sum takes its terms in the order of a row-by-row pass over the pairs, so the normals are
  // the same to the last bit whatever the grouping.
  std::vector<double> tx, ty, tz, tg;
  const auto pairs = [&](std::size_t a, std::size_t b0, std::size_t b1) {
    if (b1 <= b0) return;
    const std::size_t m = b1 - b0;
    if (tx.size() < m) {
      tx.resize(m);
      ty.resize(m);
      tz.resize(m);
      tg.resize(m);
    }
    pair_terms(w, px[a], py[a], pz[a], vs[a], px.data() + b0, py.data() + b0, pz.data() + b0,
               vs.data() + b0, m, sx.data() + b0, sy.data() + b0, sz.data() + b0, sg.data() + b0,
               tx.data(), ty.data(), tz.data(), tg.data());
    double ux = sx[a], uy = sy[a], uz = sz[a], ug = sg[a];
    for (std::size_t k = 0; k < m; ++k) {
      ux += tx[k];
      uy += ty[k];
      uz += tz[k];
      ug += tg[k];
    }
    sx[a] = ux;
    sy[a] = uy;
    sz[a] = uz;
    sg[a] = ug;
  };
  // The bands' gaps are taken a little short (round-off of the binning), so that no pair
  // within r_e is missed.
  const double slack = 1e-9 * (re + std::abs(hi.y - lo.y) + std::abs(hi.z - lo.z));
  // The candidates of a row for a: [b0, b1), the points within `half` of a along x, counted
  // (without a branch) among the row's points within r_e of a along x, [lo, hi); without the
  // pairs of two neighbour-only points at either end (neither normal is wanted).
  const auto window = [&](std::size_t a, std::size_t lo_index, std::size_t hi_index, double half) {
    std::size_t b0 = lo_index, b1 = lo_index;
    count_within(px.data() + lo_index, hi_index - lo_index, px[a] - half, px[a] + half, b0, b1);
    if (neighbour_only[a]) {
      while (b0 < b1 && neighbour_only[b0]) ++b0;
      while (b1 > b0 && neighbour_only[b1 - 1]) --b1;
    }
    pairs(a, b0, b1);
  };
  // The rows "after" a row within the reach: (dy, dz) with dz > 0, or dz = 0 and dy > 0; and
  // in each the range of points within r_e of a along x, which only moves on as a does along
  // its own row.
  std::vector<std::pair<long, long>> after;
  for (long dz = 0; dz <= reach; ++dz)
    for (long dy = dz == 0 ? 1 : -reach; dy <= reach; ++dy) after.emplace_back(dy, dz);
  std::vector<std::size_t> lo_cursor(after.size()), hi_cursor(after.size());
  for (long cz = 0; cz < cells[2]; ++cz)
    for (long cy = 0; cy < cells[1]; ++cy) {
      const std::size_t row = static_cast<std::size_t>(cz * cells[1] + cy);
      for (std::size_t j = 0; j < after.size(); ++j) {
        const long ny = cy + after[j].first, nz = cz + after[j].second;
        const bool inside = ny >= 0 && ny < cells[1] && nz < cells[2];
        const std::size_t first = inside ? start[static_cast<std::size_t>(nz * cells[1] + ny)] : 0;
        lo_cursor[j] = hi_cursor[j] = first;
      }
      std::size_t own_end = start[row];
      for (std::size_t a = start[row]; a < start[row + 1]; ++a) {
        // The rest of this row, to r_e along x.
        while (own_end < start[row + 1] && px[own_end] <= px[a] + re) ++own_end;
        std::size_t b1 = own_end;
        if (neighbour_only[a])
          while (b1 > a + 1 && neighbour_only[b1 - 1]) --b1;
        pairs(a, a + 1, std::max(b1, a + 1));
        for (std::size_t j = 0; j < after.size(); ++j) {
          const long dy = after[j].first, dz = after[j].second, ny = cy + dy, nz = cz + dz;
          if (ny < 0 || ny >= cells[1] || nz >= cells[2]) continue;
          const std::size_t end_other = start[static_cast<std::size_t>(nz * cells[1] + ny) + 1];
          while (lo_cursor[j] < end_other && px[lo_cursor[j]] < px[a] - re) ++lo_cursor[j];
          hi_cursor[j] = std::max(hi_cursor[j], lo_cursor[j]);
          while (hi_cursor[j] < end_other && px[hi_cursor[j]] <= px[a] + re) ++hi_cursor[j];
          const double gy = dy > 0 ? lo.y + static_cast<double>(ny) * side[1] - py[a]
                            : dy < 0 ? py[a] - (lo.y + static_cast<double>(ny + 1) * side[1]) : 0.0;
          const double gz = dz > 0 ? lo.z + static_cast<double>(nz) * side[2] - pz[a] : 0.0;
          const double ey = std::max(0.0, gy - slack), ez = std::max(0.0, gz - slack);
          const double g2 = ey * ey + ez * ez;
          if (!(g2 < re2)) continue;
          window(a, lo_cursor[j], hi_cursor[j], std::sqrt(re2 - g2) + slack);
        }
      }
    }
  std::vector<Vec3> sum(n);
  std::vector<double> gross(n, 0.0);
  for (std::size_t s = 0; s < n; ++s) {
    sum[sorted[s]] = Vec3(sx[s], sy[s], sz[s]);
    gross[sorted[s]] = sg[s];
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
