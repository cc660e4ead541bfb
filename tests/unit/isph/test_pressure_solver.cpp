// The PPE backends solve the same SPD system to their tolerance, and a warm start from the
// solution needs no iteration. The matrix is a 2-d 5-point Laplacian with Dirichlet edges plus a
// random symmetric perturbation of its off-diagonal weights (SPD, like the PPE).
#include "isph/pressure_solver.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

isph::CsrMatrix poisson(int m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> weight(0.5, 1.5);
  const int n = m * m;
  // Symmetric edge weights: right and up links.
  std::vector<double> right(n), up(n);
  for (auto &w : right) w = weight(rng);
  for (auto &w : up) w = weight(rng);
  isph::CsrMatrix A;
  A.rows = n;
  A.row_start.assign(1, 0);
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      const int r = j * m + i;
      double diagonal = 0.0;
      std::vector<std::pair<int, double>> row;
      auto link = [&](int c, double w) {
        diagonal += w;
        if (c >= 0) row.emplace_back(c, -w);
      };
      link(i > 0 ? r - 1 : -1, i > 0 ? right[r - 1] : 1.0);
      link(i < m - 1 ? r + 1 : -1, right[r]);
      link(j > 0 ? r - m : -1, j > 0 ? up[r - m] : 1.0);
      link(j < m - 1 ? r + m : -1, up[r]);
      A.column.push_back(r);
      A.value.push_back(diagonal);
      for (auto &[c, v] : row) { A.column.push_back(c); A.value.push_back(v); }
      A.row_start.push_back(static_cast<int>(A.column.size()));
    }
  return A;
}

std::vector<double> multiply(const isph::CsrMatrix &A, const std::vector<double> &x) {
  std::vector<double> y(A.rows, 0.0);
  for (int r = 0; r < A.rows; ++r)
    for (int k = A.row_start[r]; k < A.row_start[r + 1]; ++k) y[r] += A.value[k] * x[A.column[k]];
  return y;
}

double relative_residual(const isph::CsrMatrix &A, const std::vector<double> &x,
                         const std::vector<double> &b) {
  const auto Ax = multiply(A, x);
  double r2 = 0.0, b2 = 0.0;
  for (int i = 0; i < A.rows; ++i) { r2 += (b[i] - Ax[i]) * (b[i] - Ax[i]); b2 += b[i] * b[i]; }
  return std::sqrt(r2 / b2);
}

TEST(PressureSolver, BackendsAgreeToTheirTolerance) {
  const auto A = poisson(40, 7);
  std::vector<double> b(A.rows);
  std::mt19937 rng(11);
  std::normal_distribution<double> normal;
  for (auto &v : b) v = normal(rng);
  isph::SolverControl control;
  control.tolerance = 1e-10;
  control.max_iterations = 5000;
  std::vector<std::vector<double>> solutions;
  for (const auto &name : isph::pressure_solver_names()) {
    auto solver = isph::make_pressure_solver(name);
    std::vector<double> x(A.rows, 0.0);
    const auto report = solver->solve(A, b, x, control);
    EXPECT_TRUE(report.converged) << name;
    // The reported residual is the true one (recomputed here), at the tolerance asked for;
    // 1e-9 leaves a decade for the round-off of recomputing it.
    EXPECT_LT(relative_residual(A, x, b), 1e-9) << name;
    solutions.push_back(x);
  }
  // Same solution: residual 1e-10 and a condition number of ~1e3 (40 x 40 Laplacian) bound the
  // difference by ~1e-7 relative.
  double scale = 0.0;
  for (double v : solutions[0]) scale = std::max(scale, std::abs(v));
  for (std::size_t s = 1; s < solutions.size(); ++s)
    for (int i = 0; i < A.rows; ++i)
      EXPECT_NEAR(solutions[s][i], solutions[0][i], 1e-6 * scale) << s;
}

TEST(PressureSolver, WarmStartFromSolutionNeedsNoIteration) {
  const auto A = poisson(20, 3);
  std::vector<double> x_true(A.rows);
  for (int i = 0; i < A.rows; ++i) x_true[i] = std::sin(0.1 * i);
  const auto b = multiply(A, x_true);
  isph::SolverControl control;
  control.tolerance = 1e-8;
  for (const auto &name : {std::string("isph-cg"), std::string("isph-ssor"), std::string("eigen-cg")}) {
    auto solver = isph::make_pressure_solver(name);
    auto x = x_true;
    const auto report = solver->solve(A, b, x, control);
    EXPECT_EQ(report.iterations, 0) << name;
    EXPECT_TRUE(report.converged) << name;
  }
}

TEST(PressureSolver, UnknownNameIsRefusedWithTheValidOnes) {
  try {
    isph::make_pressure_solver("magic");
    FAIL() << "no exception";
  } catch (const std::invalid_argument &e) {
    EXPECT_NE(std::string(e.what()).find("isph-cg"), std::string::npos);
  }
}

} // namespace
