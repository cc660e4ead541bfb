// Linear solvers for the pressure Poisson equation, behind one interface.
//
// The PPE matrix is assembled by the fluid solver as a symmetric positive definite system
// A p = b in compressed-row form (the negative of the Laplacian of Eq. (27), Dirichlet rows of
// free-surface particles removed). Backends: the project's Jacobi and SSOR CG, Eigen's
// preconditioned CG (serial), and hypre BoomerAMG-PCG; the system distributed over MPI ranks (global rows) goes through
// isph/distributed_solver.h instead. Every solve is warm-started from x.
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace isph {

struct CsrMatrix {
  int rows = 0;
  std::vector<int> row_start; // rows + 1 entries
  std::vector<int> column;
  std::vector<double> value;

  void clear() { rows = 0; row_start.assign(1, 0); column.clear(); value.clear(); }
  std::size_t nonzeros() const { return value.size(); }
};

struct SolveReport {
  int iterations = 0;
  double residual = 0.0; // final |b - A x| / |b|
  bool converged = false;
};

struct SolverControl {
  double tolerance = 1e-8; // relative residual
  int max_iterations = 1000;
};

class PressureSolver {
public:
  virtual ~PressureSolver() = default;
  virtual std::string name() const = 0;
  // Solves A x = b, starting from the x given.
  virtual SolveReport solve(const CsrMatrix &A, const std::vector<double> &b,
                            std::vector<double> &x, const SolverControl &control) = 0;
};

// Names accepted: "isph-cg" (Jacobi-preconditioned CG on the upper triangle), "isph-ssor"
// (SSOR-preconditioned CG, Eisenstat's trick), "eigen-cg" (Jacobi-preconditioned CG),
// "eigen-ic" (incomplete-Cholesky CG), "hypre-amg" (CG preconditioned by a BoomerAMG V-cycle).
// Throws std::invalid_argument listing the valid names for anything else.
std::unique_ptr<PressureSolver> make_pressure_solver(const std::string &name);
std::vector<std::string> pressure_solver_names();

} // namespace isph
