#include "isph/terzaghi.h"

#include <algorithm>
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
