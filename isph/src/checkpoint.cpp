// Fluid checkpoint: a SolverState and its scene in one HDF5 file (layout in checkpoint.h).
#include "isph/checkpoint.h"

#include "hdf5_handle.h"

#include <hdf5.h>

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace isph {

namespace {

using hdf5::Handle;
using hdf5::QuietHdf5;

const char *const kPrefix = "isph checkpoint: ";
constexpr long long kFormat = 2; // 2: the moving walls and removed_by_walls

hid_t check_id(hid_t id, const std::string &what) {
  if (id < 0) throw std::runtime_error(kPrefix + what);
  return id;
}
void check(herr_t status, const std::string &what) {
  if (status < 0) throw std::runtime_error(kPrefix + what);
}

// The HDF5 type of one stored value and how many of them an element holds.
template <class T> hid_t native_type() {
  if constexpr (std::is_same_v<T, double> || std::is_same_v<T, Vec3>) return H5T_NATIVE_DOUBLE;
  else if constexpr (std::is_same_v<T, std::int64_t>) return H5T_NATIVE_INT64;
  else {
    static_assert(sizeof(T) == 1, "one-byte fields (Kind, flags) are stored as uint8");
    return H5T_NATIVE_UINT8;
  }
}
template <class T> constexpr int components() { return std::is_same_v<T, Vec3> ? 3 : 1; }

template <class T>
void write_field(hid_t where, const std::string &name, const std::vector<T> &values,
                 const std::string &path) {
  static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 is three packed doubles");
  const int rank = components<T>() == 1 ? 1 : 2;
  const hsize_t dims[2] = {values.size(), 3};
  Handle space(check_id(H5Screate_simple(rank, dims, nullptr), "dataspace of " + name), H5Sclose);
  Handle set(check_id(H5Dcreate2(where, name.c_str(), native_type<T>(), space.get(), H5P_DEFAULT,
                                 H5P_DEFAULT, H5P_DEFAULT),
                      "cannot create dataset " + name + " in '" + path + "'"),
             H5Dclose);
  if (!values.empty())
    check(H5Dwrite(set.get(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()),
          "cannot write dataset " + name + " in '" + path + "'");
}

// Reads dataset `name` into values. A missing dataset is an error naming the field when
// `required`, else leaves values empty.
template <class T>
void read_field(hid_t where, const std::string &name, std::vector<T> &values, bool required,
                const std::string &path) {
  values.clear();
  if (H5Lexists(where, name.c_str(), H5P_DEFAULT) <= 0) {
    if (required)
      throw std::invalid_argument(kPrefix + std::string("'") + path + "' has no field " + name +
                                  " (written by another version or scene)");
    return;
  }
  Handle set(check_id(H5Dopen2(where, name.c_str(), H5P_DEFAULT), "cannot open " + name), H5Dclose);
  Handle space(check_id(H5Dget_space(set.get()), "dataspace of " + name), H5Sclose);
  hsize_t dims[2] = {0, 0};
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank != (components<T>() == 1 ? 1 : 2))
    throw std::invalid_argument(kPrefix + std::string("field ") + name + " in '" + path +
                                "' has the wrong shape");
  H5Sget_simple_extent_dims(space.get(), dims, nullptr);
  if (rank == 2 && dims[1] != 3)
    throw std::invalid_argument(kPrefix + std::string("field ") + name + " is not N x 3");
  values.resize(dims[0]);
  if (dims[0] > 0)
    check(H5Dread(set.get(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()),
          "cannot read dataset " + name + " in '" + path + "'");
}

template <class T> void write_attribute(hid_t file, const char *name, const std::vector<T> &v) {
  const hsize_t dims[1] = {v.size()};
  Handle space(check_id(H5Screate_simple(1, dims, nullptr), "attribute space"), H5Sclose);
  Handle a(check_id(H5Acreate2(file, name, native_type<T>(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
                    std::string("cannot create attribute ") + name),
           H5Aclose);
  check(H5Awrite(a.get(), native_type<T>(), v.data()), std::string("cannot write attribute ") + name);
}

template <class T>
std::vector<T> read_attribute(hid_t file, const char *name, std::size_t count, const std::string &path) {
  if (H5Aexists(file, name) <= 0)
    throw std::invalid_argument(kPrefix + std::string("'") + path + "' has no attribute " + name +
                                " (not a fluid checkpoint, or another format)");
  Handle a(check_id(H5Aopen(file, name, H5P_DEFAULT), std::string("attribute ") + name), H5Aclose);
  Handle space(check_id(H5Aget_space(a.get()), "attribute space"), H5Sclose);
  if (static_cast<std::size_t>(H5Sget_simple_extent_npoints(space.get())) != count)
    throw std::invalid_argument(kPrefix + std::string("attribute ") + name + " in '" + path +
                                "' has the wrong length");
  std::vector<T> v(count);
  check(H5Aread(a.get(), native_type<T>(), v.data()), std::string("cannot read attribute ") + name);
  return v;
}

// The settings that fix the particle lattice and the walls: a checkpoint from a scene where
// one of them differs cannot continue this one.
struct Scene {
  std::vector<double> real;          // spacing, smoothing, box lo (3), box hi (3)
  std::vector<std::int64_t> integer; // dimension, periodic (3), walls (6), wall layers
};
Scene scene_of(const FluidSettings &s) {
  Scene sc;
  sc.real = {s.spacing, s.smoothing_ratio, s.box.lo.x, s.box.lo.y, s.box.lo.z,
             s.box.hi.x, s.box.hi.y, s.box.hi.z};
  sc.integer = {s.dimension, s.box.periodic[0], s.box.periodic[1], s.box.periodic[2]};
  for (bool w : s.wall) sc.integer.push_back(w);
  sc.integer.push_back(s.layers());
  return sc;
}
const char *const kRealNames[] = {"spacing", "smoothing", "box xlo", "box ylo", "box zlo",
                                  "box xhi", "box yhi", "box zhi"};
const char *const kIntegerNames[] = {"dimension", "periodic x", "periodic y", "periodic z",
                                     "wall xlo", "wall xhi", "wall ylo", "wall yhi",
                                     "wall zlo", "wall zhi", "wall_layers"};

} // namespace

void write_checkpoint(const std::string &path, const FluidSolver &solver, long long host_step) {
  SolverState st = solver.state();
  QuietHdf5 quiet;
  Handle file(check_id(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT),
                       "cannot create '" + path + "'"),
              H5Fclose);
  const Scene sc = scene_of(solver.settings());
  write_attribute<std::int64_t>(file.get(), "format", {kFormat});
  write_attribute(file.get(), "scene_real", sc.real);
  write_attribute(file.get(), "scene_integer", sc.integer);
  write_attribute<double>(file.get(), "time", {st.time});
  write_attribute<double>(file.get(), "ppe_residual", {st.last_ppe.residual});
  write_attribute<std::int64_t>(
      file.get(), "counters",
      {st.steps, st.next_id, st.wall_reflections, st.particles_added, st.particles_removed,
       st.last_ppe.iterations, st.last_ppe.converged, host_step, st.removed_by_walls});
  Handle group(check_id(H5Gcreate2(file.get(), "particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                        "cannot create group particles in '" + path + "'"),
               H5Gclose);
  st.particles.for_each_named_field([&](const char *name, const auto &field) {
    write_field(group.get(), name, field, path);
  });
  write_field(file.get(), "levels", st.levels, path);
  if (!st.medium_porosity.empty()) write_field(file.get(), "medium_porosity", st.medium_porosity, path);
  if (!st.pressure_gradient.empty()) write_field(file.get(), "pressure_gradient", st.pressure_gradient, path);
  if (!st.piezo_head.empty()) write_field(file.get(), "piezo_head", st.piezo_head, path);
  if (!st.hydraulic_gradient.empty())
    write_field(file.get(), "hydraulic_gradient", st.hydraulic_gradient, path);
  if (!st.moving_walls.empty()) { // the blocks' IDs and sizes, their forces end to end
    std::vector<std::int64_t> first, count;
    std::vector<Vec3> force, added_mass;
    for (const auto &block : st.moving_walls) {
      first.push_back(block.first_id);
      count.push_back(static_cast<std::int64_t>(block.force.size()));
      force.insert(force.end(), block.force.begin(), block.force.end());
      added_mass.push_back(block.added_mass);
    }
    write_field(file.get(), "moving_walls_first_id", first, path);
    write_field(file.get(), "moving_walls_count", count, path);
    write_field(file.get(), "moving_walls_force", force, path);
    write_field(file.get(), "moving_walls_added_mass", added_mass, path);
  }
  check(H5Fflush(file.get(), H5F_SCOPE_GLOBAL), "cannot flush '" + path + "'");
}

Checkpoint read_checkpoint(const std::string &path, const FluidSettings &settings) {
  QuietHdf5 quiet;
  if (H5Fis_hdf5(path.c_str()) <= 0)
    throw std::runtime_error(kPrefix + std::string("'") + path + "' is not an HDF5 file (or is missing)");
  Handle file(check_id(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), "cannot open '" + path + "'"),
              H5Fclose);
  const auto format = read_attribute<std::int64_t>(file.get(), "format", 1, path);
  if (format[0] != kFormat)
    throw std::invalid_argument(kPrefix + std::string("'") + path + "' has format " +
                                std::to_string(format[0]) + ", this program reads " +
                                std::to_string(kFormat));
  // The scene: name the first setting that differs.
  const Scene here = scene_of(settings);
  const auto real = read_attribute<double>(file.get(), "scene_real", here.real.size(), path);
  const auto integer = read_attribute<std::int64_t>(file.get(), "scene_integer", here.integer.size(), path);
  for (std::size_t k = 0; k < here.integer.size(); ++k)
    if (integer[k] != here.integer[k])
      throw std::invalid_argument(kPrefix + std::string("'") + path + "' is of another scene: " +
                                  kIntegerNames[k] + " " + std::to_string(integer[k]) +
                                  " there, " + std::to_string(here.integer[k]) + " here");
  for (std::size_t k = 0; k < here.real.size(); ++k)
    if (std::abs(real[k] - here.real[k]) > 1e-12 * std::max(1.0, std::abs(here.real[k])))
      throw std::invalid_argument(kPrefix + std::string("'") + path + "' is of another scene: " +
                                  kRealNames[k] + " " + std::to_string(real[k]) + " there, " +
                                  std::to_string(here.real[k]) + " here");
  Checkpoint c;
  SolverState &st = c.state;
  st.time = read_attribute<double>(file.get(), "time", 1, path)[0];
  st.last_ppe.residual = read_attribute<double>(file.get(), "ppe_residual", 1, path)[0];
  const auto counters = read_attribute<std::int64_t>(file.get(), "counters", 9, path);
  st.steps = counters[0];
  st.next_id = counters[1];
  st.wall_reflections = counters[2];
  st.particles_added = counters[3];
  st.particles_removed = counters[4];
  st.last_ppe.iterations = static_cast<int>(counters[5]);
  st.last_ppe.converged = counters[6] != 0;
  c.host_step = counters[7];
  st.removed_by_walls = counters[8];
  if (H5Lexists(file.get(), "particles", H5P_DEFAULT) <= 0)
    throw std::invalid_argument(kPrefix + std::string("'") + path + "' has no particles group");
  Handle group(check_id(H5Gopen2(file.get(), "particles", H5P_DEFAULT), "cannot open particles"),
               H5Gclose);
  st.particles.for_each_named_field([&](const char *name, auto &field) {
    read_field(group.get(), name, field, true, path);
  });
  read_field(file.get(), "levels", st.levels, true, path);
  read_field(file.get(), "medium_porosity", st.medium_porosity, false, path);
  read_field(file.get(), "pressure_gradient", st.pressure_gradient, false, path);
  read_field(file.get(), "piezo_head", st.piezo_head, false, path);
  read_field(file.get(), "hydraulic_gradient", st.hydraulic_gradient, false, path);
  std::vector<std::int64_t> first, count;
  std::vector<Vec3> force, added_mass;
  read_field(file.get(), "moving_walls_first_id", first, false, path);
  if (!first.empty()) {
    read_field(file.get(), "moving_walls_count", count, true, path);
    read_field(file.get(), "moving_walls_force", force, true, path);
    read_field(file.get(), "moving_walls_added_mass", added_mass, true, path);
    std::size_t total = 0;
    for (auto n : count) total += static_cast<std::size_t>(n);
    if (count.size() != first.size() || added_mass.size() != first.size() || force.size() != total)
      throw std::invalid_argument(kPrefix + std::string("'") + path + "': the moving-wall fields disagree in size");
    std::size_t at = 0;
    for (std::size_t b = 0; b < first.size(); ++b) {
      SolverState::MovingWalls block;
      block.first_id = first[b];
      block.force.assign(force.begin() + static_cast<long>(at), force.begin() + static_cast<long>(at + count[b]));
      block.added_mass = added_mass[b];
      at += static_cast<std::size_t>(count[b]);
      st.moving_walls.push_back(std::move(block));
    }
  }
  return c;
}

} // namespace isph
