// Fluid output: HDF5 per step (collective MPI-IO) + XDMF temporal collection. See output.h.
#include "isph/output.h"

#include "hdf5_handle.h"

#include <hdf5.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <utility>

namespace isph {

namespace {

namespace fs = std::filesystem;
using hdf5::Handle;
using hdf5::QuietHdf5;

const char *const kPrefix = "isph output: ";

// Names extra fields may not take: the fixed datasets, and the root attributes (which
// scripts/isph_output.py returns beside the datasets).
const std::array<const char *, 11> kReservedNames = {
    "id",           "kind",   "position", "velocity", "pressure", "porosity", "apparent_density",
    "free_surface", "vertex", "time",     "step"};

// Throws, on every rank of comm, the message of the lowest rank whose local_error is not empty.
// Collective; returns normally on every rank when no rank has an error.
void agree_on_error(MPI_Comm comm, const std::string &local_error) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  const int mine = local_error.empty() ? size : rank;
  int first = size;
  MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm);
  if (first == size) return;
  int length = rank == first ? static_cast<int>(local_error.size()) : 0;
  MPI_Bcast(&length, 1, MPI_INT, first, comm);
  std::string message = rank == first ? local_error : std::string(length, '\0');
  MPI_Bcast(message.data(), length, MPI_CHAR, first, comm);
  throw std::runtime_error(message);
}

void check(herr_t status, const std::string &what) {
  if (status < 0) throw std::runtime_error(kPrefix + what);
}
hid_t check_id(hid_t id, const std::string &what) {
  if (id < 0) throw std::runtime_error(kPrefix + what);
  return id;
}

// Writes rows [offset, offset + local) of a dataset of `total` rows and `components` (1 or 3)
// columns, collectively. `data` holds local * components values of mem_type.
void write_dataset(hid_t file, hid_t dxpl, const std::string &path, const std::string &name,
                   hid_t file_type, hid_t mem_type, const void *data, hsize_t total,
                   hsize_t offset, hsize_t local, int components) {
  const std::string where = "dataset /" + name + " in '" + path + "'";
  const int rank = components == 1 ? 1 : 2;
  const hsize_t dims[2] = {total, static_cast<hsize_t>(components)};
  Handle file_space(check_id(H5Screate_simple(rank, dims, nullptr), "dataspace for " + where),
                    H5Sclose);
  Handle dataset(check_id(H5Dcreate2(file, name.c_str(), file_type, file_space.get(), H5P_DEFAULT,
                                     H5P_DEFAULT, H5P_DEFAULT),
                          "cannot create " + where),
                 H5Dclose);
  if (total == 0) return; // nothing to write, and no storage to write into (every rank agrees)
  // A rank with no rows still takes part in the collective write with an empty selection.
  const hsize_t mem_dims[2] = {std::max<hsize_t>(local, 1), static_cast<hsize_t>(components)};
  Handle mem_space(check_id(H5Screate_simple(rank, mem_dims, nullptr), "dataspace for " + where),
                   H5Sclose);
  if (local == 0) {
    check(H5Sselect_none(file_space.get()), "selection for " + where);
    check(H5Sselect_none(mem_space.get()), "selection for " + where);
  } else {
    const hsize_t start[2] = {offset, 0};
    const hsize_t count[2] = {local, static_cast<hsize_t>(components)};
    check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr),
          "selection for " + where);
  }
  static const double dummy = 0.0;
  check(H5Dwrite(dataset.get(), mem_type, mem_space.get(), file_space.get(), dxpl,
                 local == 0 ? &dummy : data),
        "cannot write " + where);
}

void write_attribute(hid_t file, const char *name, hid_t file_type, hid_t mem_type,
                     const void *value, const std::string &path) {
  const std::string where = "attribute " + std::string(name) + " in '" + path + "'";
  Handle space(check_id(H5Screate(H5S_SCALAR), "dataspace for " + where), H5Sclose);
  Handle attribute(check_id(H5Acreate2(file, name, file_type, space.get(), H5P_DEFAULT,
                                       H5P_DEFAULT),
                            "cannot create " + where),
                   H5Aclose);
  check(H5Awrite(attribute.get(), mem_type, value), "cannot write " + where);
}

std::vector<double> pack_vec3(const std::vector<Vec3> &v, const std::vector<std::size_t> &rows) {
  std::vector<double> out(3 * rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const Vec3 &a = v[rows[k]];
    out[3 * k] = a.x;
    out[3 * k + 1] = a.y;
    out[3 * k + 2] = a.z;
  }
  return out;
}

template <class T>
std::vector<T> pack(const std::vector<T> &v, const std::vector<std::size_t> &rows) {
  std::vector<T> out(rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k) out[k] = v[rows[k]];
  return out;
}

std::string xml_escape(const std::string &s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
    case '&': out += "&amp;"; break;
    case '<': out += "&lt;"; break;
    case '>': out += "&gt;"; break;
    case '"': out += "&quot;"; break;
    case '\'': out += "&apos;"; break;
    default: out += c;
    }
  }
  return out;
}

// Shortest decimal text that reads back as the same double.
std::string exact(double x) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, x);
  return std::string(buffer, result.ptr);
}

std::string check_field_name(const std::string &name, std::vector<std::string> &seen) {
  if (name.empty() || name == "." || name.find('/') != std::string::npos)
    return std::string(kPrefix) + "invalid field name '" + name + "' (empty, '.' or with '/')";
  if (std::find(kReservedNames.begin(), kReservedNames.end(), name) != kReservedNames.end())
    return std::string(kPrefix) + "field name '" + name + "' is reserved";
  if (std::find(seen.begin(), seen.end(), name) != seen.end())
    return std::string(kPrefix) + "field name '" + name + "' given twice";
  seen.push_back(name);
  return {};
}

} // namespace

OutputWriter::OutputWriter(std::string directory, std::string basename, MPI_Comm comm,
                           std::vector<Kind> kinds)
    : directory_(std::move(directory)), basename_(std::move(basename)), comm_(comm),
      kinds_(std::move(kinds)) {
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised) throw std::runtime_error(std::string(kPrefix) + "MPI is not initialised");

  std::string error;
  if (basename_.empty() || basename_.find('/') != std::string::npos)
    error = std::string(kPrefix) + "invalid basename '" + basename_ + "' (empty or with '/')";
  int rank = 0;
  MPI_Comm_rank(comm_, &rank);
  if (error.empty() && rank == 0) {
    std::error_code ec;
    fs::create_directories(directory_, ec);
    if (ec)
      error = std::string(kPrefix) + "cannot create directory '" + directory_ +
              "': " + ec.message();
    else if (!fs::is_directory(directory_, ec))
      error = std::string(kPrefix) + "cannot create directory '" + directory_ +
              "': not a directory";
  }
  agree_on_error(comm_, error);
}

std::string OutputWriter::step_file(long step) const {
  char number[32];
  std::snprintf(number, sizeof number, "_%08ld.h5", step);
  return (fs::path(directory_) / (basename_ + number)).string();
}

std::string OutputWriter::xdmf_file() const {
  return (fs::path(directory_) / (basename_ + ".xdmf")).string();
}

std::string OutputWriter::last_file() const { return last_file_; }

void OutputWriter::write(const Particles &p, std::size_t count, double time, long step,
                         const std::vector<ScalarField> &scalars,
                         const std::vector<VectorField> &vectors) {
  // Check the input on every rank, then agree, so that no rank enters a collective call alone.
  std::string error;
  if (step < 0) error = std::string(kPrefix) + "negative step " + std::to_string(step);
  const std::size_t shortest =
      std::min({p.id.size(), p.kind.size(), p.position.size(), p.velocity.size(),
                p.pressure.size(), p.porosity.size(), p.apparent_density.size(),
                p.free_surface.size()});
  if (error.empty() && count > shortest)
    error = std::string(kPrefix) + "count " + std::to_string(count) +
            " exceeds the particle arrays (" + std::to_string(shortest) + ")";
  std::vector<std::string> names;
  std::string signature; // field names and types, must match across ranks
  for (const ScalarField &f : scalars) {
    if (error.empty()) error = check_field_name(f.name, names);
    if (error.empty() && (f.values == nullptr || f.values->size() < count))
      error = std::string(kPrefix) + "scalar field '" + f.name + "' has fewer than " +
              std::to_string(count) + " values";
    signature += "s:" + f.name + "\n";
  }
  for (const VectorField &f : vectors) {
    if (error.empty()) error = check_field_name(f.name, names);
    if (error.empty() && (f.values == nullptr || f.values->size() < count))
      error = std::string(kPrefix) + "vector field '" + f.name + "' has fewer than " +
              std::to_string(count) + " values";
    signature += "v:" + f.name + "\n";
  }
  agree_on_error(comm_, error);

  // Every rank must write the same step, time and fields.
  int rank = 0;
  MPI_Comm_rank(comm_, &rank);
  {
    long long step_min = step, step_max = step;
    double time_min = time, time_max = time;
    MPI_Allreduce(MPI_IN_PLACE, &step_min, 1, MPI_LONG_LONG, MPI_MIN, comm_);
    MPI_Allreduce(MPI_IN_PLACE, &step_max, 1, MPI_LONG_LONG, MPI_MAX, comm_);
    MPI_Allreduce(MPI_IN_PLACE, &time_min, 1, MPI_DOUBLE, MPI_MIN, comm_);
    MPI_Allreduce(MPI_IN_PLACE, &time_max, 1, MPI_DOUBLE, MPI_MAX, comm_);
    int length = static_cast<int>(signature.size());
    MPI_Bcast(&length, 1, MPI_INT, 0, comm_);
    std::string root_signature = rank == 0 ? signature : std::string(length, '\0');
    MPI_Bcast(root_signature.data(), length, MPI_CHAR, 0, comm_);
    if (step_min != step_max || time_min != time_max)
      error = std::string(kPrefix) + "ranks disagree on step or time (step " +
              std::to_string(step_min) + ".." + std::to_string(step_max) + ")";
    else if (root_signature != signature)
      error = std::string(kPrefix) + "ranks pass different extra fields to write()";
  }
  agree_on_error(comm_, error);

  // Rows of this rank and their place in the file: offset = exclusive prefix sum of counts.
  std::array<bool, 256> wanted{};
  for (Kind k : kinds_) wanted[static_cast<std::uint8_t>(k)] = true;
  std::vector<std::size_t> rows;
  rows.reserve(count);
  for (std::size_t i = 0; i < count; ++i)
    if (wanted[static_cast<std::uint8_t>(p.kind[i])]) rows.push_back(i);
  const std::uint64_t local = rows.size();
  std::uint64_t offset = 0, total = 0;
  MPI_Exscan(&local, &offset, 1, MPI_UINT64_T, MPI_SUM, comm_);
  if (rank == 0) offset = 0; // MPI_Exscan leaves rank 0's result undefined
  MPI_Allreduce(&local, &total, 1, MPI_UINT64_T, MPI_SUM, comm_);

  const std::string path = step_file(step);
  std::vector<FieldRecord> fields;
  {
    Handle fapl(check_id(H5Pcreate(H5P_FILE_ACCESS), "file access list"), H5Pclose);
    check(H5Pset_fapl_mpio(fapl.get(), comm_, MPI_INFO_NULL), "H5Pset_fapl_mpio");
    check(H5Pset_all_coll_metadata_ops(fapl.get(), true), "collective metadata reads");
    check(H5Pset_coll_metadata_write(fapl.get(), true), "collective metadata writes");
    hid_t file_id = -1;
    {
      QuietHdf5 quiet;
      file_id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get());
    }
    if (file_id < 0) error = std::string(kPrefix) + "cannot create file '" + path + "'";
    agree_on_error(comm_, error);
    Handle file(file_id, H5Fclose);
    Handle dxpl(check_id(H5Pcreate(H5P_DATASET_XFER), "transfer list"), H5Pclose);
    check(H5Pset_dxpl_mpio(dxpl.get(), H5FD_MPIO_COLLECTIVE), "H5Pset_dxpl_mpio");

    const hid_t f = file.get(), x = dxpl.get();
    auto scalar = [&](const std::string &name, const std::vector<double> &v) {
      const std::vector<double> buf = pack(v, rows);
      write_dataset(f, x, path, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, buf.data(), total, offset,
                    local, 1);
      fields.push_back({name, "Float", 8, 1});
    };
    auto vector = [&](const std::string &name, const std::vector<Vec3> &v) {
      const std::vector<double> buf = pack_vec3(v, rows);
      write_dataset(f, x, path, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, buf.data(), total, offset,
                    local, 3);
      if (name != "position") fields.push_back({name, "Float", 8, 3});
    };
    auto bytes = [&](const std::string &name, std::vector<std::uint8_t> buf) {
      write_dataset(f, x, path, name, H5T_STD_U8LE, H5T_NATIVE_UINT8, buf.data(), total, offset,
                    local, 1);
      fields.push_back({name, "UChar", 1, 1});
    };

    {
      const std::vector<std::int64_t> ids = pack(p.id, rows);
      write_dataset(f, x, path, "id", H5T_STD_I64LE, H5T_NATIVE_INT64, ids.data(), total, offset,
                    local, 1);
      fields.push_back({"id", "Int", 8, 1});
      // Connectivity of the Polyvertex topology (row numbers): the Xdmf3 readers of ParaView
      // make no vertex cells without it, and then render nothing.
      std::vector<std::int64_t> vertex(rows.size());
      for (std::size_t k = 0; k < rows.size(); ++k)
        vertex[k] = static_cast<std::int64_t>(offset + k);
      write_dataset(f, x, path, "vertex", H5T_STD_I64LE, H5T_NATIVE_INT64, vertex.data(), total,
                    offset, local, 1);
    }
    {
      std::vector<std::uint8_t> kinds(rows.size());
      for (std::size_t k = 0; k < rows.size(); ++k)
        kinds[k] = static_cast<std::uint8_t>(p.kind[rows[k]]);
      bytes("kind", std::move(kinds));
    }
    vector("position", p.position);
    vector("velocity", p.velocity);
    scalar("pressure", p.pressure);
    scalar("porosity", p.porosity);
    scalar("apparent_density", p.apparent_density);
    bytes("free_surface", pack(p.free_surface, rows));
    for (const ScalarField &s : scalars) scalar(s.name, *s.values);
    for (const VectorField &v : vectors) vector(v.name, *v.values);

    const std::int64_t step64 = step;
    write_attribute(f, "time", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &time, path);
    write_attribute(f, "step", H5T_STD_I64LE, H5T_NATIVE_INT64, &step64, path);
  } // Handles close here (H5Fclose is collective). Only file creation is agreed on: a rank-local
  // HDF5 failure inside a collective call above cannot be recovered from anyway.

  // Remember the step (every rank keeps the same list) and rewrite the XDMF file on rank 0.
  StepRecord record{step, time, fs::path(path).filename().string(),
                    static_cast<unsigned long long>(total), std::move(fields)};
  auto at = std::lower_bound(steps_.begin(), steps_.end(), step,
                             [](const StepRecord &r, long s) { return r.step < s; });
  if (at != steps_.end() && at->step == step)
    *at = std::move(record);
  else
    steps_.insert(at, std::move(record));
  last_file_ = path;

  if (rank == 0) {
    try {
      write_xdmf();
    } catch (const std::exception &e) {
      error = e.what();
    }
  }
  agree_on_error(comm_, error);
}

void OutputWriter::adopt_steps(long up_to) {
  std::string error;
  const std::string prefix = basename_ + "_";
  std::error_code ec;
  for (const auto &entry : fs::directory_iterator(directory_, ec)) {
    const std::string name = entry.path().filename().string();
    long step = -1;
    if (name.size() != prefix.size() + 11 || name.compare(0, prefix.size(), prefix) != 0 ||
        name.compare(name.size() - 3, 3, ".h5") != 0 ||
        std::sscanf(name.c_str() + prefix.size(), "%ld", &step) != 1 || step > up_to)
      continue;
    try {
      QuietHdf5 quiet;
      Handle file(check_id(H5Fopen(entry.path().c_str(), H5F_ACC_RDONLY, H5P_DEFAULT),
                           "cannot open '" + entry.path().string() + "'"),
                  H5Fclose);
      StepRecord record{step, 0.0, name, 0, {}};
      Handle time(check_id(H5Aopen(file.get(), "time", H5P_DEFAULT), "no time in '" + name + "'"),
                  H5Aclose);
      check(H5Aread(time.get(), H5T_NATIVE_DOUBLE, &record.time), "time of '" + name + "'");
      // The datasets in the order write() makes them, extra fields after the fixed ones.
      std::vector<std::string> names;
      H5Literate(file.get(), H5_INDEX_NAME, H5_ITER_NATIVE, nullptr,
                 [](hid_t, const char *n, const H5L_info_t *, void *out) -> herr_t {
                   static_cast<std::vector<std::string> *>(out)->push_back(n);
                   return 0;
                 },
                 &names);
      const auto rank_of = [](const std::string &n) {
        const auto at = std::find(kReservedNames.begin(), kReservedNames.end(), n);
        return static_cast<std::size_t>(at - kReservedNames.begin());
      };
      std::stable_sort(names.begin(), names.end(),
                       [&](const std::string &a, const std::string &b) { return rank_of(a) < rank_of(b); });
      for (const std::string &n : names) {
        Handle set(check_id(H5Dopen2(file.get(), n.c_str(), H5P_DEFAULT), "dataset " + n), H5Dclose);
        Handle space(check_id(H5Dget_space(set.get()), "dataspace of " + n), H5Sclose);
        Handle type(check_id(H5Dget_type(set.get()), "type of " + n), H5Tclose);
        hsize_t dims[2] = {0, 1};
        const int rank = H5Sget_simple_extent_dims(space.get(), dims, nullptr);
        if (n == "id") record.count = dims[0];
        if (n == "vertex" || n == "position") continue;
        const bool real = H5Tget_class(type.get()) == H5T_FLOAT;
        const int size = static_cast<int>(H5Tget_size(type.get()));
        record.fields.push_back({n, real ? "Float" : (size == 1 ? "UChar" : "Int"), size,
                                 rank == 2 ? static_cast<int>(dims[1]) : 1});
      }
      auto at = std::lower_bound(steps_.begin(), steps_.end(), step,
                                 [](const StepRecord &r, long s) { return r.step < s; });
      if (at == steps_.end() || at->step != step) steps_.insert(at, std::move(record));
    } catch (const std::exception &e) {
      error = e.what();
      break;
    }
  }
  agree_on_error(comm_, error);
}

void OutputWriter::write_xdmf() const {
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n"
    << "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
    << "<Xdmf Version=\"3.0\" xmlns:xi=\"http://www.w3.org/2001/XInclude\">\n"
    << "  <Domain>\n"
    << "    <Grid Name=\"" << xml_escape(basename_)
    << "\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const StepRecord &s : steps_) {
    const std::string n = std::to_string(s.count);
    const std::string file = xml_escape(s.file);
    auto item = [&](const std::string &dataset, const char *type, int precision,
                    int components) {
      x << "          <DataItem Dimensions=\"" << n << (components == 3 ? " 3" : "")
        << "\" NumberType=\"" << type << "\" Precision=\"" << precision
        << "\" Format=\"HDF\">" << file << ":/" << xml_escape(dataset) << "</DataItem>\n";
    };
    char name[32];
    std::snprintf(name, sizeof name, "step_%08ld", s.step);
    x << "      <Grid Name=\"" << name << "\" GridType=\"Uniform\">\n"
      << "        <Time Value=\"" << exact(s.time) << "\"/>\n"
      << "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n
      << "\" NodesPerElement=\"1\"";
    if (s.count == 0) {
      // Empty data items make the Xdmf2 reader report errors: an empty step has no data at all.
      x << "/>\n        <Geometry GeometryType=\"None\"/>\n      </Grid>\n";
      continue;
    }
    x << ">\n";
    item("vertex", "Int", 8, 1);
    x << "        </Topology>\n"
      << "        <Geometry GeometryType=\"XYZ\">\n";
    item("position", "Float", 8, 3);
    x << "        </Geometry>\n";
    for (const FieldRecord &f : s.fields) {
      x << "        <Attribute Name=\"" << xml_escape(f.name) << "\" AttributeType=\""
        << (f.components == 3 ? "Vector" : "Scalar") << "\" Center=\"Node\">\n";
      item(f.name, f.number_type.c_str(), f.precision, f.components);
      x << "        </Attribute>\n";
    }
    x << "      </Grid>\n";
  }
  x << "    </Grid>\n  </Domain>\n</Xdmf>\n";

  // Write beside the target and rename, so a reader never sees a half-written file.
  const std::string target = xdmf_file();
  const std::string temporary = target + ".tmp";
  {
    std::ofstream out(temporary, std::ios::trunc);
    if (!out) throw std::runtime_error(std::string(kPrefix) + "cannot create file '" +
                                       temporary + "'");
    out << x.str();
    out.close();
    if (!out) throw std::runtime_error(std::string(kPrefix) + "cannot write file '" +
                                       temporary + "'");
  }
  std::error_code ec;
  fs::rename(temporary, target, ec);
  if (ec)
    throw std::runtime_error(std::string(kPrefix) + "cannot rename '" + temporary + "' to '" +
                             target + "': " + ec.message());
}

} // namespace isph
