// The PPE as one system distributed over MPI ranks: each rank holds a block of consecutive
// global rows, those of its owned unknowns (RowNumbering, isph/decomposition.h), with columns as
// global row numbers (owned or ghost particles' rows). The serial interface of
// isph/pressure_solver.h stays as it is for one-rank runs and the serial-only backends.
#pragma once

#include "isph/pressure_solver.h"

#include <mpi.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace isph {

struct DistributedCsrMatrix {
  std::int64_t first_row = 0;   // global row of local row 0
  std::int64_t global_rows = 0; // rows on all ranks together
  int rows = 0;                 // rows held by this rank: first_row .. first_row + rows - 1
  std::vector<int> row_start;   // rows + 1 entries
  std::vector<std::int64_t> column; // global row numbers
  std::vector<double> value;

  std::size_t nonzeros() const { return value.size(); }
};

class DistributedPressureSolver {
public:
  virtual ~DistributedPressureSolver() = default;
  virtual std::string name() const = 0;
  // Collective over the solver's communicator: solves A x = b, b and x holding this rank's rows,
  // starting from the x given. The report (iterations, residual |b - A x| / |b| of the whole
  // system) is the same on every rank. An inconsistent row block (row_start not rows + 1 long,
  // b or x not `rows` long) is a caller's bug: std::invalid_argument on the rank that has it.
  virtual SolveReport solve(const DistributedCsrMatrix &A, const std::vector<double> &b,
                            std::vector<double> &x, const SolverControl &control) = 0;
};

// Names accepted: "hypre-amg" (CG preconditioned by a BoomerAMG V-cycle, the settings of the
// serial backend), "isph-cg" (Jacobi-preconditioned CG), "isph-ssor" (CG preconditioned by
// SSOR sweeps over each rank's own block: block SSOR, so its iterations grow with the ranks). Throws std::invalid_argument listing
// the valid names for anything else. The communicator must outlive the solver.
std::unique_ptr<DistributedPressureSolver> make_distributed_pressure_solver(const std::string &name,
                                                                            MPI_Comm comm);
std::vector<std::string> distributed_pressure_solver_names();

} // namespace isph
