// The distributed PPE: an SPD system assembled from particles as the PPE is (a graph Laplacian
// of kernel-like pair weights over neighbour pairs, rows of the unknowns, Dirichlet neighbours
// moving to the diagonal), assembled rank by rank over owned particles and ghosts with global
// rows from Decomposition::number_rows, and solved by the distributed backends at any rank
// count, gives the solution of the whole system assembled and solved serially (Eigen and
// serial hypre), to the solver tolerance. Also with ranks that hold no unknown.
#include "isph/distributed_solver.h"
#include "isph/neighbours.h"
#include "isph/pressure_solver.h"
#include "support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace {

using namespace isph_test; // Box, Particles, Random, ... of support.h

constexpr double spacing = 0.1, cutoff = 2.1 * spacing;

double weight(double r) { return (1.0 - r / cutoff) * (1.0 - r / cutoff); }
double source(std::int64_t id) { return 0.5 + std::sin(0.37 * static_cast<double>(id)); }

Box scene_box() {
  Box box;
  box.lo = Vec3(-0.3, 0.0, 0.1);
  box.hi = box.lo + Vec3(1.2, 1.0, 0.8);
  box.periodic = {true, false, true};
  return box;
}

// A jittered lattice, the same on every rank.
Particles lattice(const Box &box) {
  isph_test::Random u(17);
  Particles p;
  std::int64_t id = 0;
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 10; ++j)
      for (int i = 0; i < 12; ++i) {
        const Vec3 jitter(u(-0.2, 0.2), u(-0.2, 0.2), u(-0.2, 0.2));
        const Vec3 r = box.lo + (Vec3(i + 0.5, j + 0.5, k + 0.5) + jitter) * spacing;
        p.add(id++, isph::Kind::fluid, r, 1.0);
      }
  return p;
}

// The rows of the unknowns among particles [0, n_rows) with neighbours from `list`; columns are
// row[j] (-1: a Dirichlet particle, p = 0). `displacement` gives x_j - x_i.
template <class Displacement>
void assemble(const Particles &p, std::size_t n_rows, const isph::NeighbourList &list,
              const std::vector<std::int64_t> &row, Displacement displacement,
              std::vector<int> &row_start, std::vector<std::int64_t> &column,
              std::vector<double> &value, std::vector<double> &b) {
  row_start.assign(1, 0);
  column.clear();
  value.clear();
  b.clear();
  for (std::size_t i = 0; i < n_rows; ++i) {
    if (row[i] < 0) continue;
    const std::size_t diagonal = value.size();
    column.push_back(row[i]);
    value.push_back(0.01);
    for (auto k = list.begin(i); k < list.end(i); ++k) {
      const std::uint32_t j = list[k];
      const double w = weight(isph::norm(displacement(i, j)));
      value[diagonal] += w;
      if (row[j] < 0) continue;
      column.push_back(row[j]);
      value.push_back(-w);
    }
    row_start.push_back(static_cast<int>(value.size()));
    b.push_back(source(p.id[i]));
  }
}

void solve_scene(bool half) {
  const Box box = scene_box();
  Particles all = lattice(box);
  const auto is_unknown = [&](const Vec3 &r, std::int64_t id) {
    return id % 9 != 0 && (!half || r.x < box.lo.x + 0.45 * box.length(0));
  };
  isph::SolverControl control;
  control.tolerance = 1e-11;
  control.max_iterations = 5000;

  // Serial: the whole system on every rank, rows in id order.
  std::vector<std::int64_t> serial_row(all.size(), -1);
  std::int64_t unknowns = 0;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (is_unknown(all.position[i], all.id[i])) serial_row[i] = unknowns++;
  isph::NeighbourList serial_list;
  serial_list.build(all.position, box, cutoff, box.lo, box.hi);
  isph::CsrMatrix serial;
  std::vector<std::int64_t> columns;
  std::vector<double> b_serial;
  assemble(all, all.size(), serial_list, serial_row,
           [&](std::size_t i, std::size_t j) {
             return box.minimum_image(all.position[j] - all.position[i]);
           },
           serial.row_start, columns, serial.value, b_serial);
  serial.rows = static_cast<int>(unknowns);
  serial.column.assign(columns.begin(), columns.end());
  std::vector<std::vector<double>> serial_x;
  std::vector<int> serial_iterations;
  for (const char *name : {"eigen-cg", "hypre-amg"}) {
    auto solver = isph::make_pressure_solver(name);
    std::vector<double> x(serial.rows, 0.0);
    const auto report = solver->solve(serial, b_serial, x, control);
    EXPECT_TRUE(report.converged) << name;
    serial_x.push_back(x);
    serial_iterations.push_back(report.iterations);
  }

  // Distributed: owned particles, ghosts, global rows, this rank's block of rows.
  Decomposition d = Decomposition::regular_grid(MPI_COMM_WORLD, box);
  Particles p;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (d.owns(all.position[i])) p.add(all.id[i], isph::Kind::fluid, all.position[i], 1.0);
  d.migrate(p);
  d.build_ghosts(p, cutoff);
  std::vector<std::uint8_t> unknown(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) unknown[i] = is_unknown(p.position[i], p.id[i]);
  const auto rows = d.number_rows(unknown);
  EXPECT_EQ(rows.global, unknowns);
  Vec3 lo = p.position.empty() ? Vec3() : p.position[0], hi = lo;
  for (const auto &r : p.position)
    for (int a = 0; a < 3; ++a) { lo[a] = std::min(lo[a], r[a]); hi[a] = std::max(hi[a], r[a]); }
  Box bounded; // the ghosts stand in for the periodic images
  bounded.lo = lo;
  bounded.hi = hi;
  isph::NeighbourList list;
  list.build(p.position, bounded, cutoff, lo, hi);
  isph::DistributedCsrMatrix A;
  std::vector<double> b;
  assemble(p, d.n_owned(), list, rows.row,
           [&](std::size_t i, std::size_t j) { return p.position[j] - p.position[i]; },
           A.row_start, A.column, A.value, b);
  A.first_row = rows.first;
  A.global_rows = rows.global;
  A.rows = static_cast<int>(rows.local);

  double scale = 0.0;
  for (double v : serial_x[0]) scale = std::max(scale, std::abs(v));
  for (const auto &name : isph::distributed_pressure_solver_names()) {
    auto solver = isph::make_distributed_pressure_solver(name, MPI_COMM_WORLD);
    std::vector<double> x(A.rows, 0.0);
    const auto report = solver->solve(A, b, x, control);
    EXPECT_TRUE(report.converged) << name;
    long long off = 0;
    for (std::size_t i = 0; i < d.n_owned(); ++i) {
      if (rows.row[i] < 0) continue;
      const double xi = x[rows.row[i] - rows.first];
      const std::int64_t s = serial_row[p.id[i]]; // lattice ids are indices
      for (const auto &reference : serial_x) off += std::abs(xi - reference[s]) > 1e-7 * scale;
    }
    EXPECT_EQ(isph_test::sum_over_ranks(off), 0) << name;
    // Warm start from the solution: nothing (isph-cg, isph-ssor: their first residual is the
    // true one) or next to nothing (hypre) left to do.
    const auto again = solver->solve(A, b, x, control);
    EXPECT_LE(again.iterations, name == "hypre-amg" ? 1 : 0) << name;
    if (isph_test::world_rank() == 0)
      std::printf("[          ] %s%s: %lld unknowns, %d rank(s): %d iterations (serial: eigen-cg "
                  "%d, hypre-amg %d); warm restart %d\n",
                  name.c_str(), half ? " (half the ranks without rows)" : "",
                  static_cast<long long>(rows.global), isph_test::world_size(), report.iterations,
                  serial_iterations[0], serial_iterations[1], again.iterations);
  }
}

TEST(DistributedSolver, SameSolutionAsSerialAtAnyRankCount) { solve_scene(false); }

TEST(DistributedSolver, RanksWithoutRowsTakePart) { solve_scene(true); }

TEST(DistributedSolver, UnknownNameIsRefusedWithTheValidOnes) {
  try {
    isph::make_distributed_pressure_solver("magic", MPI_COMM_WORLD);
    FAIL() << "no exception";
  } catch (const std::invalid_argument &e) {
    EXPECT_NE(std::string(e.what()).find("hypre-amg"), std::string::npos);
  }
}

} // namespace
