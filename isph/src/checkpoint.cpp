// Fluid checkpoint: a SolverState and its scene in one HDF5 file (layout in checkpoint.h).
#include "isph/checkpoint.h"

#include "hdf5_handle.h"

#include <hdf5.h>

#include <mpi.h>

#include <algorithm>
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
constexpr long long kFormat = 3; // 2: the moving walls and removed_by_walls; 3: set_apart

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

// Where this process's rows go: rows [offset, offset + local) of `total` (decomposed runs: the
// exclusive scan of the ranks' owned counts, written collectively); serial: all of them.
struct Rows {
  hsize_t total = 0, offset = 0;
  bool whole = true;          // this process holds every row (serial, or a field written once)
  hid_t dxpl = H5P_DEFAULT;   // collective transfer in a parallel file
};

template <class T>
void write_field(hid_t where, const std::string &name, const std::vector<T> &values,
                 const std::string &path, const Rows *rows = nullptr) {
  static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 is three packed doubles");
  const int rank = components<T>() == 1 ? 1 : 2;
  const hsize_t total = rows ? rows->total : values.size();
  const hsize_t dims[2] = {total, 3};
  Handle space(check_id(H5Screate_simple(rank, dims, nullptr), "dataspace of " + name), H5Sclose);
  Handle set(check_id(H5Dcreate2(where, name.c_str(), native_type<T>(), space.get(), H5P_DEFAULT,
                                 H5P_DEFAULT, H5P_DEFAULT),
                      "cannot create dataset " + name + " in '" + path + "'"),
             H5Dclose);
  const std::string failed = "cannot write dataset " + name + " in '" + path + "'";
  if (!rows) {
    if (!values.empty())
      check(H5Dwrite(set.get(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), failed);
    return;
  }
  if (total == 0) return; // no storage to write into, on every rank
  // Every rank takes part in the collective write, one with no rows with an empty selection.
  const hsize_t local = values.size(), offset = rows->whole ? 0 : rows->offset;
  const hsize_t mem_dims[2] = {std::max<hsize_t>(local, 1), 3};
  Handle memory(check_id(H5Screate_simple(rank, mem_dims, nullptr), "dataspace of " + name), H5Sclose);
  const hsize_t start[2] = {offset, 0}, count[2] = {local, 3};
  check(local == 0 ? H5Sselect_none(space.get())
                   : H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr),
        "selection of " + name);
  if (local == 0) check(H5Sselect_none(memory.get()), "selection of " + name);
  const T none{};
  check(H5Dwrite(set.get(), native_type<T>(), memory.get(), space.get(), rows->dxpl,
                 local == 0 ? &none : values.data()),
        failed);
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
std::string response_name(std::size_t block) {
  return "moving_walls_response_" + std::to_string(block);
}
const char *const kRealNames[] = {"spacing", "smoothing", "box xlo", "box ylo", "box zlo",
                                  "box xhi", "box yhi", "box zhi"};
const char *const kIntegerNames[] = {"dimension", "periodic x", "periodic y", "periodic z",
                                     "wall xlo", "wall xhi", "wall ylo", "wall yhi",
                                     "wall zlo", "wall zhi", "wall_layers"};

} // namespace

void write_checkpoint(const std::string &path, const FluidSolver &solver, long long host_step) {
  SolverState st = solver.state(); // decomposed: this rank's owned particles, global counters
  QuietHdf5 quiet;
  // Decomposed: one file on the decomposition's communicator (parallel HDF5), each rank's rows
  // at the exclusive scan of the owned counts, the counters and levels (the same on every rank)
  // written once.
  const Decomposition *decomposition = solver.decomposition();
  const MPI_Comm comm = decomposition ? decomposition->communicator() : MPI_COMM_NULL;
  Rows rows, once;
  Handle fapl(check_id(H5Pcreate(H5P_FILE_ACCESS), "file access list"), H5Pclose);
  Handle dxpl(check_id(H5Pcreate(H5P_DATASET_XFER), "transfer list"), H5Pclose);
  if (decomposition) {
    std::uint64_t local = st.particles.size(), offset = 0, total = 0;
    MPI_Exscan(&local, &offset, 1, MPI_UINT64_T, MPI_SUM, comm);
    if (decomposition->rank() == 0) offset = 0; // MPI_Exscan leaves rank 0's undefined
    MPI_Allreduce(&local, &total, 1, MPI_UINT64_T, MPI_SUM, comm);
    check(H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL), "H5Pset_fapl_mpio");
    check(H5Pset_all_coll_metadata_ops(fapl.get(), true), "collective metadata reads");
    check(H5Pset_coll_metadata_write(fapl.get(), true), "collective metadata writes");
    check(H5Pset_dxpl_mpio(dxpl.get(), H5FD_MPIO_COLLECTIVE), "H5Pset_dxpl_mpio");
    rows = {total, offset, false, dxpl.get()};
    once = {0, 0, true, dxpl.get()};
  }
  const auto write = [&](hid_t where, const char *name, const auto &values, bool per_particle) {
    if (!decomposition) return write_field(where, name, values, path);
    if (per_particle) return write_field(where, name, values, path, &rows);
    // Written once: rank 0's values (the same on every rank), the others select none.
    once.total = values.size();
    using T = typename std::decay_t<decltype(values)>::value_type;
    write_field(where, name, decomposition->rank() == 0 ? values : std::vector<T>(), path, &once);
  };
  // An optional per-particle field is written when any rank holds it.
  const auto present = [&](const auto &values) {
    int here = !values.empty(), anywhere = here;
    if (decomposition) MPI_Allreduce(&here, &anywhere, 1, MPI_INT, MPI_MAX, comm);
    return anywhere != 0;
  };
  Handle file(check_id(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()),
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
       st.last_ppe.iterations, st.last_ppe.converged, host_step, st.removed_by_walls, st.set_apart});
  Handle group(check_id(H5Gcreate2(file.get(), "particles", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                        "cannot create group particles in '" + path + "'"),
               H5Gclose);
  st.particles.for_each_named_field([&](const char *name, const auto &field) {
    write(group.get(), name, field, true);
  });
  write(file.get(), "levels", st.levels, false);
  if (present(st.medium_porosity)) write(file.get(), "medium_porosity", st.medium_porosity, true);
  if (present(st.pressure_gradient)) write(file.get(), "pressure_gradient", st.pressure_gradient, true);
  if (present(st.piezo_head)) write(file.get(), "piezo_head", st.piezo_head, true);
  if (present(st.hydraulic_gradient)) write(file.get(), "hydraulic_gradient", st.hydraulic_gradient, true);
  if (!st.owned_counts.empty()) write(file.get(), "owned_counts", st.owned_counts, false);
  if (!st.moving_walls.empty()) { // the blocks' IDs and sizes, their forces end to end (once)
    std::vector<std::int64_t> first, count;
    std::vector<Vec3> force, added_mass;
    for (const auto &block : st.moving_walls) {
      first.push_back(block.first_id);
      count.push_back(static_cast<std::int64_t>(block.force.size()));
      force.insert(force.end(), block.force.begin(), block.force.end());
      added_mass.push_back(block.added_mass);
    }
    write(file.get(), "moving_walls_first_id", first, false);
    write(file.get(), "moving_walls_count", count, false);
    write(file.get(), "moving_walls_force", force, false);
    write(file.get(), "moving_walls_added_mass", added_mass, false);
    // The added-mass solves' warm start, per particle, one field per block.
    for (std::size_t b = 0; b < st.moving_walls.size(); ++b)
      if (present(st.moving_walls[b].response))
        write(file.get(), response_name(b).c_str(), st.moving_walls[b].response, true);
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
  const auto counters = read_attribute<std::int64_t>(file.get(), "counters", 10, path);
  st.steps = counters[0];
  st.next_id = counters[1];
  st.wall_reflections = counters[2];
  st.particles_added = counters[3];
  st.particles_removed = counters[4];
  st.last_ppe.iterations = static_cast<int>(counters[5]);
  st.last_ppe.converged = counters[6] != 0;
  c.host_step = counters[7];
  st.removed_by_walls = counters[8];
  st.set_apart = counters[9];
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
  read_field(file.get(), "owned_counts", st.owned_counts, false, path);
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
      read_field(file.get(), response_name(b).c_str(), block.response, false, path);
      at += static_cast<std::size_t>(count[b]);
      st.moving_walls.push_back(std::move(block));
    }
  }
  return c;
}

} // namespace isph
