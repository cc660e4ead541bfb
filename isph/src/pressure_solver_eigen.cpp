// Eigen backends of the PPE solver: conjugate gradients with a Jacobi or an incomplete-Cholesky
// preconditioner, on the fluid solver's CSR arrays mapped without copying (Jacobi case).
#include "isph/pressure_solver.h"

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCore>

#include <stdexcept>

namespace isph {

namespace {

using RowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;
using MappedMatrix = Eigen::Map<const RowMatrix>;

MappedMatrix map(const CsrMatrix &A) {
  return MappedMatrix(A.rows, A.rows, static_cast<Eigen::Index>(A.nonzeros()), A.row_start.data(),
                      A.column.data(), A.value.data());
}

// Runs an Eigen iterative solver on A x = b from the x given and reports as SolveReport.
template <class Solver, class Matrix>
SolveReport solve_with(Solver &cg, const Matrix &M, const CsrMatrix &A, const std::vector<double> &b,
                       std::vector<double> &x, const SolverControl &control) {
  SolveReport report;
  cg.setTolerance(control.tolerance);
  cg.setMaxIterations(control.max_iterations);
  cg.compute(M);
  if (cg.info() != Eigen::Success) throw std::runtime_error("isph PPE: preconditioner setup failed");
  Eigen::Map<const Eigen::VectorXd> rhs(b.data(), A.rows);
  Eigen::Map<Eigen::VectorXd> guess(x.data(), A.rows);
  Eigen::VectorXd result = cg.solveWithGuess(rhs, guess);
  guess = result;
  report.iterations = static_cast<int>(cg.iterations());
  report.residual = cg.error();
  report.converged = cg.info() == Eigen::Success;
  return report;
}

class EigenJacobiCg final : public PressureSolver {
public:
  std::string name() const override { return "eigen-cg"; }
  SolveReport solve(const CsrMatrix &A, const std::vector<double> &b, std::vector<double> &x,
                    const SolverControl &control) override {
    if (A.rows == 0) return SolveReport{0, 0.0, true};
    // Lower|Upper: the full matrix is stored, so the product runs row-parallel (OpenMP); the
    // solver keeps a Ref to the mapped matrix: no copy.
    Eigen::ConjugateGradient<RowMatrix, Eigen::Lower | Eigen::Upper,
                             Eigen::DiagonalPreconditioner<double>> cg;
    return solve_with(cg, map(A), A, b, x, control);
  }
};

class EigenIncompleteCholeskyCg final : public PressureSolver {
public:
  std::string name() const override { return "eigen-ic"; }
  SolveReport solve(const CsrMatrix &A, const std::vector<double> &b, std::vector<double> &x,
                    const SolverControl &control) override {
    if (A.rows == 0) return SolveReport{0, 0.0, true};
    Eigen::SparseMatrix<double> M = map(A); // column-major copy for the factorisation
    Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper,
                             Eigen::IncompleteCholesky<double>> cg;
    return solve_with(cg, M, A, b, x, control);
  }
};

} // namespace

std::unique_ptr<PressureSolver> make_hypre_pressure_solver();   // pressure_solver_hypre.cpp
std::unique_ptr<PressureSolver> make_builtin_pressure_solver(); // pressure_solver_cg.cpp
std::unique_ptr<PressureSolver> make_ssor_pressure_solver();    // pressure_solver_cg.cpp

std::vector<std::string> pressure_solver_names() {
  return {"isph-cg", "isph-ssor", "eigen-cg", "eigen-ic", "hypre-amg"};
}

std::unique_ptr<PressureSolver> make_pressure_solver(const std::string &name) {
  if (name == "isph-cg") return make_builtin_pressure_solver();
  if (name == "isph-ssor") return make_ssor_pressure_solver();
  if (name == "eigen-cg") return std::make_unique<EigenJacobiCg>();
  if (name == "eigen-ic") return std::make_unique<EigenIncompleteCholeskyCg>();
  if (name == "hypre-amg") return make_hypre_pressure_solver();
  std::string valid;
  for (const auto &n : pressure_solver_names()) valid += " " + n;
  throw std::invalid_argument("isph PPE: unknown solver '" + name + "'; valid:" + valid);
}

} // namespace isph
