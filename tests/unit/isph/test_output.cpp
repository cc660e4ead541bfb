// OutputWriter: HDF5 datasets read back with the HDF5 C API and compared exactly, the XDMF index,
// kind filter, extra fields, empty ranks, errors. Runs at any rank count (each rank writes its
// own particles; every rank then reads the whole file): e.g.
//   mpirun -np 2 build/tests/unit/isph_unit_tests --gtest_filter='Output*'
// Output.WritesSampleForPythonReader leaves build/tests/unit/output_sample/ for
// tests/regression/test_isph_output_reader.py.
#include "isph/output.h"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using isph::Kind;
using isph::OutputWriter;
using isph::Particles;
using isph::Vec3;

// The unit-test binary is linked with gtest_main: initialise MPI here unless someone already did.
class MpiEnvironment : public ::testing::Environment {
public:
  void SetUp() override {
    int initialised = 0;
    MPI_Initialized(&initialised);
    if (!initialised) {
      MPI_Init(nullptr, nullptr);
      owner_ = true;
    }
  }
  void TearDown() override {
    int finalised = 0;
    MPI_Finalized(&finalised);
    if (owner_ && !finalised) MPI_Finalize();
  }

private:
  bool owner_ = false;
};
::testing::Environment *const mpi_environment =
    ::testing::AddGlobalTestEnvironment(new MpiEnvironment);

int world_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int world_size() {
  int s = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &s);
  return s;
}

// A fresh directory beside the test binary, the same path on every rank.
fs::path fresh_dir(const std::string &name) {
  const fs::path dir = fs::read_symlink("/proc/self/exe").parent_path() / name;
  if (world_rank() == 0) fs::remove_all(dir);
  MPI_Barrier(MPI_COMM_WORLD);
  return dir;
}

// Particle values are functions of the global id, so the expected file is known at any rank
// count. tests/regression/test_isph_output_reader.py repeats these formulas: keep them in step.
std::int64_t global_id(int rank, std::size_t i) { return 1000 * rank + static_cast<int>(i); }
Vec3 position_of(std::int64_t id) {
  const double d = static_cast<double>(id);
  return {0.5 * d, 0.25 * d - 3.0, 0.001 * d};
}
Vec3 velocity_of(std::int64_t id) {
  const double d = static_cast<double>(id);
  return {-d, 0.125 * d, 1e-6 * d};
}
Kind kind_of(std::int64_t id) { return static_cast<Kind>(id % 3); }
double pressure_of(std::int64_t id) { return 2.5 * static_cast<double>(id); }
double porosity_of(std::int64_t id) { return 1.0 - 0.001 * static_cast<double>(id); }
double density_of(std::int64_t id) { return 1000.0 + 0.5 * static_cast<double>(id); }
std::uint8_t surface_of(std::int64_t id) { return static_cast<std::uint8_t>(id % 2); }
double head_of(std::int64_t id) { return 0.1 * static_cast<double>(id); }
Vec3 gradient_of(std::int64_t id) {
  const double d = static_cast<double>(id);
  return {d, 0.0, -d};
}

// `owned` particles of `rank`, then `ghosts` ghost particles (which must not be written).
Particles make_particles(int rank, std::size_t owned, std::size_t ghosts) {
  Particles p;
  for (std::size_t i = 0; i < owned + ghosts; ++i) {
    const bool ghost = i >= owned;
    const std::int64_t id = ghost ? -1 - static_cast<std::int64_t>(i) : global_id(rank, i);
    p.add(id, ghost ? Kind::fluid : kind_of(id), position_of(id), 1.0);
    p.velocity[i] = velocity_of(id);
    p.pressure[i] = pressure_of(id);
    p.porosity[i] = porosity_of(id);
    p.apparent_density[i] = density_of(id);
    p.free_surface[i] = surface_of(id);
  }
  return p;
}

std::size_t owned_on(int rank) { return 5 + static_cast<std::size_t>(rank); }

// Ids the file must hold, in file order (by rank, then local index), for kinds in `kinds`.
std::vector<std::int64_t> expected_ids(std::size_t (*owned)(int),
                                       const std::vector<Kind> &kinds = {Kind::fluid, Kind::wall,
                                                                         Kind::moving_wall}) {
  std::vector<std::int64_t> ids;
  for (int r = 0; r < world_size(); ++r)
    for (std::size_t i = 0; i < owned(r); ++i) {
      const std::int64_t id = global_id(r, i);
      for (Kind k : kinds)
        if (kind_of(id) == k) ids.push_back(id);
    }
  return ids;
}

// Serial read-back with the HDF5 C API.
class H5File {
public:
  explicit H5File(const std::string &path)
      : file_(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT)) {}
  ~H5File() {
    if (file_ >= 0) H5Fclose(file_);
  }
  H5File(const H5File &) = delete;
  H5File &operator=(const H5File &) = delete;
  bool ok() const { return file_ >= 0; }

  bool has(const std::string &name) const {
    return H5Lexists(file_, name.c_str(), H5P_DEFAULT) > 0;
  }

  std::vector<hsize_t> dims(const std::string &name) const {
    const hid_t d = H5Dopen2(file_, name.c_str(), H5P_DEFAULT);
    const hid_t s = H5Dget_space(d);
    std::vector<hsize_t> out(static_cast<std::size_t>(H5Sget_simple_extent_ndims(s)));
    H5Sget_simple_extent_dims(s, out.data(), nullptr);
    H5Sclose(s);
    H5Dclose(d);
    return out;
  }
  // True when the stored type of the dataset equals `type`.
  bool stored_as(const std::string &name, hid_t type) const {
    const hid_t d = H5Dopen2(file_, name.c_str(), H5P_DEFAULT);
    const hid_t t = H5Dget_type(d);
    const bool same = H5Tequal(t, type) > 0;
    H5Tclose(t);
    H5Dclose(d);
    return same;
  }
  template <class T> std::vector<T> read(const std::string &name, hid_t mem_type) const {
    std::size_t n = 1;
    for (hsize_t d : dims(name)) n *= static_cast<std::size_t>(d);
    std::vector<T> out(n);
    const hid_t d = H5Dopen2(file_, name.c_str(), H5P_DEFAULT);
    if (n > 0) H5Dread(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data());
    H5Dclose(d);
    return out;
  }
  template <class T> T attribute(const char *name, hid_t mem_type, hid_t stored) const {
    T value{};
    const hid_t a = H5Aopen(file_, name, H5P_DEFAULT);
    const hid_t t = H5Aget_type(a);
    EXPECT_GT(H5Tequal(t, stored), 0) << name;
    H5Tclose(t);
    H5Aread(a, mem_type, &value);
    H5Aclose(a);
    return value;
  }

private:
  hid_t file_;
};

std::string slurp(const fs::path &path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::size_t occurrences(const std::string &text, const std::string &what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

void expect_vec3_rows(const std::vector<double> &rows, const std::vector<std::int64_t> &ids,
                      Vec3 (*f)(std::int64_t), const char *what) {
  ASSERT_EQ(rows.size(), 3 * ids.size()) << what;
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const Vec3 v = f(ids[k]);
    EXPECT_EQ(rows[3 * k], v.x) << what << " row " << k;
    EXPECT_EQ(rows[3 * k + 1], v.y) << what << " row " << k;
    EXPECT_EQ(rows[3 * k + 2], v.z) << what << " row " << k;
  }
}

// Checks every fixed dataset of a file against the formulas above.
void expect_fixed_datasets(const H5File &h5, const std::vector<std::int64_t> &ids) {
  const hsize_t n = ids.size();
  EXPECT_EQ(h5.dims("id"), std::vector<hsize_t>{n});
  EXPECT_EQ(h5.dims("position"), (std::vector<hsize_t>{n, 3}));
  EXPECT_EQ(h5.dims("velocity"), (std::vector<hsize_t>{n, 3}));
  EXPECT_TRUE(h5.stored_as("id", H5T_STD_I64LE));
  EXPECT_TRUE(h5.stored_as("kind", H5T_STD_U8LE));
  EXPECT_TRUE(h5.stored_as("free_surface", H5T_STD_U8LE));
  for (const char *name : {"position", "velocity", "pressure", "porosity", "apparent_density"})
    EXPECT_TRUE(h5.stored_as(name, H5T_IEEE_F64LE)) << name;

  EXPECT_EQ(h5.read<std::int64_t>("id", H5T_NATIVE_INT64), ids);
  EXPECT_TRUE(h5.stored_as("vertex", H5T_STD_I64LE));
  const auto vertex = h5.read<std::int64_t>("vertex", H5T_NATIVE_INT64);
  ASSERT_EQ(vertex.size(), n);
  for (std::size_t k = 0; k < n; ++k) EXPECT_EQ(vertex[k], static_cast<std::int64_t>(k));
  const auto kind = h5.read<std::uint8_t>("kind", H5T_NATIVE_UINT8);
  const auto surface = h5.read<std::uint8_t>("free_surface", H5T_NATIVE_UINT8);
  const auto pressure = h5.read<double>("pressure", H5T_NATIVE_DOUBLE);
  const auto porosity = h5.read<double>("porosity", H5T_NATIVE_DOUBLE);
  const auto density = h5.read<double>("apparent_density", H5T_NATIVE_DOUBLE);
  ASSERT_EQ(kind.size(), n);
  ASSERT_EQ(surface.size(), n);
  ASSERT_EQ(pressure.size(), n);
  ASSERT_EQ(porosity.size(), n);
  ASSERT_EQ(density.size(), n);
  for (std::size_t k = 0; k < n; ++k) {
    EXPECT_EQ(kind[k], static_cast<std::uint8_t>(kind_of(ids[k])));
    EXPECT_EQ(surface[k], surface_of(ids[k]));
    EXPECT_EQ(pressure[k], pressure_of(ids[k]));
    EXPECT_EQ(porosity[k], porosity_of(ids[k]));
    EXPECT_EQ(density[k], density_of(ids[k]));
  }
  expect_vec3_rows(h5.read<double>("position", H5T_NATIVE_DOUBLE), ids, position_of, "position");
  expect_vec3_rows(h5.read<double>("velocity", H5T_NATIVE_DOUBLE), ids, velocity_of, "velocity");
}

TEST(Output, WritesDatasetsAndAttributes) {
  const fs::path dir = fresh_dir("output_test_datasets");
  const int rank = world_rank();
  const Particles p = make_particles(rank, owned_on(rank), 3);
  OutputWriter writer(dir.string(), "fluid", MPI_COMM_WORLD);
  EXPECT_EQ(writer.last_file(), "");
  writer.write(p, owned_on(rank), 0.375, 12);
  EXPECT_EQ(writer.last_file(), (dir / "fluid_00000012.h5").string());

  MPI_Barrier(MPI_COMM_WORLD);
  H5File h5(writer.last_file());
  ASSERT_TRUE(h5.ok());
  expect_fixed_datasets(h5, expected_ids(owned_on));
  EXPECT_EQ(h5.attribute<double>("time", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE), 0.375);
  EXPECT_EQ(h5.attribute<std::int64_t>("step", H5T_NATIVE_INT64, H5T_STD_I64LE), 12);
  EXPECT_FALSE(h5.has("acceleration"));
  EXPECT_FALSE(h5.has("mass"));
}

TEST(Output, XdmfListsEveryStep) {
  const fs::path dir = fresh_dir("output_test_xdmf");
  const int rank = world_rank();
  const Particles p = make_particles(rank, owned_on(rank), 0);
  OutputWriter writer(dir.string(), "fluid", MPI_COMM_WORLD);
  writer.write(p, p.size(), 0.0, 0);
  writer.write(p, p.size(), 0.25, 7);
  writer.write(p, p.size(), 0.25, 7); // the same step again replaces, not duplicates
  EXPECT_EQ(writer.xdmf_file(), (dir / "fluid.xdmf").string());

  MPI_Barrier(MPI_COMM_WORLD);
  EXPECT_TRUE(fs::exists(dir / "fluid_00000000.h5"));
  EXPECT_TRUE(fs::exists(dir / "fluid_00000007.h5"));
  EXPECT_FALSE(fs::exists(dir / "fluid.xdmf.tmp"));
  const std::string x = slurp(dir / "fluid.xdmf");
  const std::string n = std::to_string(expected_ids(owned_on).size());
  EXPECT_NE(x.find("<Xdmf Version=\"3.0\""), std::string::npos);
  EXPECT_NE(x.find("GridType=\"Collection\" CollectionType=\"Temporal\""), std::string::npos);
  EXPECT_EQ(occurrences(x, "<Grid Name=\"step_"), 2u);
  EXPECT_NE(x.find("<Grid Name=\"step_00000000\""), std::string::npos);
  EXPECT_NE(x.find("<Grid Name=\"step_00000007\""), std::string::npos);
  EXPECT_LT(x.find("step_00000000"), x.find("step_00000007")); // in step order
  EXPECT_NE(x.find("<Time Value=\"0\"/>"), std::string::npos);
  EXPECT_NE(x.find("<Time Value=\"0.25\"/>"), std::string::npos);
  EXPECT_EQ(occurrences(x, "TopologyType=\"Polyvertex\" NumberOfElements=\"" + n + "\""), 2u);
  EXPECT_NE(x.find("fluid_00000000.h5:/position</DataItem>"), std::string::npos);
  EXPECT_NE(x.find("fluid_00000007.h5:/position</DataItem>"), std::string::npos);
  EXPECT_NE(x.find("NodesPerElement=\"1\">\n          <DataItem Dimensions=\"" + n +
                   "\" NumberType=\"Int\" Precision=\"8\" Format=\"HDF\">fluid_00000007.h5:/vertex"
                   "</DataItem>\n        </Topology>"),
            std::string::npos);
  EXPECT_EQ(x.find(dir.string()), std::string::npos); // file names are relative
  for (const char *name : {"id", "kind", "velocity", "pressure", "porosity", "apparent_density",
                           "free_surface"}) {
    EXPECT_EQ(occurrences(x, "<Attribute Name=\"" + std::string(name) + "\""), 2u) << name;
    EXPECT_NE(x.find("fluid_00000007.h5:/" + std::string(name) + "</DataItem>"),
              std::string::npos)
        << name;
  }
  EXPECT_NE(x.find("<Attribute Name=\"velocity\" AttributeType=\"Vector\""), std::string::npos);
  EXPECT_NE(x.find("Dimensions=\"" + n + " 3\" NumberType=\"Float\" Precision=\"8\""),
            std::string::npos);
  EXPECT_NE(x.find("Dimensions=\"" + n + "\" NumberType=\"UChar\" Precision=\"1\""),
            std::string::npos);
  EXPECT_NE(x.find("Dimensions=\"" + n + "\" NumberType=\"Int\" Precision=\"8\""),
            std::string::npos);

  // A second writer on the same directory starts its own list.
  OutputWriter again(dir.string(), "fluid", MPI_COMM_WORLD);
  again.write(p, p.size(), 1.5, 20);
  MPI_Barrier(MPI_COMM_WORLD);
  EXPECT_EQ(occurrences(slurp(dir / "fluid.xdmf"), "<Grid Name=\"step_"), 1u);
}

TEST(Output, ExtraFieldsAndKindFilter) {
  const fs::path dir = fresh_dir("output_test_extra");
  const int rank = world_rank();
  const std::size_t owned = owned_on(rank);
  const Particles p = make_particles(rank, owned, 2);
  std::vector<double> head(p.size());
  std::vector<Vec3> gradient(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    head[i] = head_of(p.id[i]);
    gradient[i] = gradient_of(p.id[i]);
  }
  const std::vector<Kind> kinds = {Kind::fluid, Kind::moving_wall};
  OutputWriter writer(dir.string(), "water", MPI_COMM_WORLD, kinds);
  writer.write(p, owned, 2.0, 3, {{"piezo_head", &head}}, {{"hydraulic_gradient", &gradient}});

  MPI_Barrier(MPI_COMM_WORLD);
  const std::vector<std::int64_t> ids = expected_ids(owned_on, kinds);
  H5File h5((dir / "water_00000003.h5").string());
  ASSERT_TRUE(h5.ok());
  expect_fixed_datasets(h5, ids);
  EXPECT_TRUE(h5.stored_as("piezo_head", H5T_IEEE_F64LE));
  EXPECT_EQ(h5.dims("hydraulic_gradient"), (std::vector<hsize_t>{ids.size(), 3}));
  const auto h = h5.read<double>("piezo_head", H5T_NATIVE_DOUBLE);
  ASSERT_EQ(h.size(), ids.size());
  for (std::size_t k = 0; k < ids.size(); ++k) EXPECT_EQ(h[k], head_of(ids[k]));
  expect_vec3_rows(h5.read<double>("hydraulic_gradient", H5T_NATIVE_DOUBLE), ids, gradient_of,
                   "hydraulic_gradient");

  const std::string x = slurp(dir / "water.xdmf");
  EXPECT_NE(x.find("<Attribute Name=\"piezo_head\" AttributeType=\"Scalar\""), std::string::npos);
  EXPECT_NE(x.find("<Attribute Name=\"hydraulic_gradient\" AttributeType=\"Vector\""),
            std::string::npos);
  EXPECT_NE(x.find("water_00000003.h5:/hydraulic_gradient</DataItem>"), std::string::npos);
}

std::size_t owned_on_even(int rank) { return rank % 2 == 0 ? 4 : 0; }
std::size_t owned_none(int) { return 0; }

TEST(Output, EmptyRanksAndEmptySteps) {
  const fs::path dir = fresh_dir("output_test_empty");
  const int rank = world_rank();
  {
    const Particles p = make_particles(rank, owned_on_even(rank), 1);
    OutputWriter writer(dir.string(), "fluid", MPI_COMM_WORLD);
    writer.write(p, owned_on_even(rank), 0.5, 1);
    MPI_Barrier(MPI_COMM_WORLD);
    H5File h5(writer.last_file());
    ASSERT_TRUE(h5.ok());
    expect_fixed_datasets(h5, expected_ids(owned_on_even));
  }
  {
    const Particles p = make_particles(rank, 0, 2); // ghosts only
    OutputWriter writer(dir.string(), "none", MPI_COMM_WORLD);
    writer.write(p, 0, 0.0, 0);
    MPI_Barrier(MPI_COMM_WORLD);
    H5File h5(writer.last_file());
    ASSERT_TRUE(h5.ok());
    expect_fixed_datasets(h5, expected_ids(owned_none));
    const std::string x = slurp(dir / "none.xdmf");
    EXPECT_NE(x.find("NumberOfElements=\"0\""), std::string::npos);
    EXPECT_NE(x.find("<Geometry GeometryType=\"None\"/>"), std::string::npos);
    EXPECT_EQ(x.find("<DataItem"), std::string::npos); // empty items upset ParaView's Xdmf2 reader
  }
}

void expect_throw_naming(const std::function<void()> &f, const std::string &needle) {
  try {
    f();
    ADD_FAILURE() << "no exception; expected one naming " << needle;
  } catch (const std::runtime_error &e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(needle), std::string::npos) << message;
    EXPECT_EQ(message.rfind("isph output: ", 0), 0u) << message;
  }
}

TEST(Output, ErrorsNameThePath) {
  const fs::path dir = fresh_dir("output_test_errors");
  const int rank = world_rank();
  if (rank == 0) {
    fs::create_directories(dir);
    std::ofstream(dir / "blocker") << "a file, not a directory\n";
    fs::create_directories(dir / "fluid_00000004.h5"); // a directory where the file should go
    fs::create_directories(dir / "busy.xdmf");         // a directory where the XDMF should go
  }
  MPI_Barrier(MPI_COMM_WORLD);

  const std::string below_file = (dir / "blocker" / "out").string();
  expect_throw_naming([&] { (void)OutputWriter(below_file, "fluid", MPI_COMM_WORLD); }, below_file);

  const Particles p = make_particles(rank, owned_on(rank), 0);
  OutputWriter writer(dir.string(), "fluid", MPI_COMM_WORLD);
  const std::string h5 = (dir / "fluid_00000004.h5").string();
  expect_throw_naming([&] { writer.write(p, p.size(), 0.0, 4); }, h5);

  OutputWriter busy(dir.string(), "busy", MPI_COMM_WORLD);
  expect_throw_naming([&] { busy.write(p, p.size(), 0.0, 1); },
                      (dir / "busy.xdmf").string());

  // Bad input on one rank only still throws on every rank, so no rank is left in a collective.
  const std::size_t count = rank == world_size() - 1 ? p.size() + 1 : p.size();
  expect_throw_naming([&] { writer.write(p, count, 0.0, 5); }, "exceeds");
  std::vector<double> short_field(rank == 0 ? 1 : p.size());
  expect_throw_naming([&] { writer.write(p, p.size(), 0.0, 5, {{"head", &short_field}}); },
                      "head");
  std::vector<double> field(p.size());
  std::vector<Vec3> gradient(p.size());
  expect_throw_naming([&] { writer.write(p, p.size(), 0.0, 5, {{"pressure", &field}}); },
                      "pressure");
  expect_throw_naming([&] { writer.write(p, p.size(), 0.0, 5, {{"a/b", &field}}); }, "a/b");
  expect_throw_naming([&] { writer.write(p, p.size(), 0.0, 5, {}, {{"time", &gradient}}); },
                      "time");
  expect_throw_naming([&] { writer.write(p, p.size(), 0.0, -1); }, "negative step");
  EXPECT_FALSE(fs::exists(dir / "fluid_00000005.h5"));

  // The writer is still usable after refused calls.
  writer.write(p, p.size(), 0.0, 6);
  MPI_Barrier(MPI_COMM_WORLD);
  EXPECT_TRUE(fs::exists(dir / "fluid_00000006.h5"));
}

// Leaves build/tests/unit/output_sample/ (fluid.xdmf, fluid_00000000.h5, fluid_00000010.h5) for
// tests/regression/test_isph_output_reader.py, which checks it against the formulas above.
TEST(Output, WritesSampleForPythonReader) {
  const fs::path dir = fresh_dir("output_sample");
  const int rank = world_rank();
  const std::size_t owned = owned_on(rank);
  Particles p = make_particles(rank, owned, 2);
  std::vector<double> head(p.size());
  std::vector<Vec3> gradient(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    head[i] = head_of(p.id[i]);
    gradient[i] = gradient_of(p.id[i]);
  }
  OutputWriter writer(dir.string(), "fluid", MPI_COMM_WORLD);
  writer.write(p, owned, 0.0, 0, {{"piezo_head", &head}}, {{"hydraulic_gradient", &gradient}});
  writer.write(p, owned, 0.125, 10, {{"piezo_head", &head}},
               {{"hydraulic_gradient", &gradient}});
  MPI_Barrier(MPI_COMM_WORLD);
  H5File h5(writer.last_file());
  ASSERT_TRUE(h5.ok());
  expect_fixed_datasets(h5, expected_ids(owned_on));
}

} // namespace
