// Particle storage, structure of arrays. Every per-particle field is listed once in
// for_each_named_field(), so reordering (cell sort), resizing and removal carry all of them.
#pragma once

#include "isph/vec3.h"

#include <cstdint>
#include <vector>

namespace isph {

enum class Kind : std::uint8_t {
  fluid = 0,       // water particle, unknown of the PPE
  wall = 1,        // fixed wall particle (flume walls, several layers)
  moving_wall = 2, // wall particle whose motion is imposed from outside (a caisson sphere)
};

struct Particles {
  std::vector<std::int64_t> id;  // global identity, stable across sorting and migration
  std::vector<Kind> kind;
  std::vector<Vec3> position;    // r
  std::vector<Vec3> velocity;    // Darcy velocity v_D (= intrinsic velocity where eps = 1)
  std::vector<Vec3> acceleration; // imposed wall acceleration a_w (moving walls), else 0
  std::vector<double> mass;      // m (constant per particle)
  std::vector<double> pressure;  // p
  std::vector<double> porosity;  // eps_f, Eq. (32); 1 outside porous zones
  std::vector<double> grain_diameter; // D50 of the solids around, for Eq. (7)-(8); 0 outside
  std::vector<double> apparent_density; // numerical <rho_hat_f>_i, summation over neighbours
  std::vector<std::uint8_t> free_surface; // 1 where the Dirichlet condition p = 0 is applied

  std::size_t size() const { return position.size(); }

  // Calls f(name, field) for every per-particle field: the one list that sorting, resizing,
  // removal and the checkpoint (isph/checkpoint.h) all go through.
  template <class F> void for_each_named_field(F &&f) {
    f("id", id); f("kind", kind); f("position", position); f("velocity", velocity);
    f("acceleration", acceleration); f("mass", mass); f("pressure", pressure);
    f("porosity", porosity); f("grain_diameter", grain_diameter);
    f("apparent_density", apparent_density); f("free_surface", free_surface);
  }
  // Calls f(field) for every per-particle field.
  template <class F> void for_each_field(F &&f) {
    for_each_named_field([&f](const char *, auto &field) { f(field); });
  }

  void resize(std::size_t n) {
    for_each_field([n](auto &field) { field.resize(n); });
  }

  // Appends a particle at rest with the given identity.
  void add(std::int64_t identity, Kind k, const Vec3 &r, double m) {
    const std::size_t n = size();
    resize(n + 1);
    id[n] = identity;
    kind[n] = k;
    position[n] = r;
    mass[n] = m;
    porosity[n] = 1.0;
  }

  // new_order[k] = old index of the particle that goes to place k.
  void reorder(const std::vector<std::uint32_t> &new_order) {
    for_each_field([&new_order](auto &field) {
      auto copy = field;
      for (std::size_t k = 0; k < new_order.size(); ++k) field[k] = copy[new_order[k]];
    });
  }
};

} // namespace isph
