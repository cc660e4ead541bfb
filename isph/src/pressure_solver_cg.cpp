// Built-in PPE backend: Jacobi-preconditioned conjugate gradients on the upper triangle of the
// symmetric PPE matrix. A matrix-vector product reads each off-diagonal entry once for both
// (i, j) and (j, i), so it streams about half the bytes of a full-row product: the solve is
// bound by memory bandwidth, and this halves its cost. OpenMP threads scatter the transposed
// part into private buffers that are summed after each product.
#include "isph/pressure_solver.h"

#include "sparse_rows.h"
#include "ssor_cg.h"

#include <cmath>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace isph {

namespace {

class SymmetricJacobiCg final : public PressureSolver {
public:
  std::string name() const override { return "isph-cg"; }

  SolveReport solve(const CsrMatrix &A, const std::vector<double> &b, std::vector<double> &x,
                    const SolverControl &control) override {
    SolveReport report;
    const int n = A.rows;
    if (n == 0) { report.converged = true; return report; }
    upper(A);
    std::vector<double> r(n), z(n), p(n), q(n);
    // r = b - A x, z = D^-1 r
    multiply(x, q);
    double rz = 0.0, bb = 0.0;
#pragma omp parallel for reduction(+ : rz, bb) schedule(static)
    for (int i = 0; i < n; ++i) {
      r[i] = b[i] - q[i];
      z[i] = r[i] * inverse_diagonal_[i];
      p[i] = z[i];
      rz += r[i] * z[i];
      bb += b[i] * b[i];
    }
    const double norm_b = std::sqrt(bb);
    if (norm_b == 0.0) {
      for (auto &v : x) v = 0.0;
      report.converged = true;
      return report;
    }
    double rr = 0.0;
    for (int i = 0; i < n; ++i) rr += r[i] * r[i];
    report.residual = std::sqrt(rr) / norm_b;
    int k = 0;
    while (report.residual > control.tolerance && k < control.max_iterations) {
      multiply(p, q);
      double pq = 0.0;
#pragma omp parallel for reduction(+ : pq) schedule(static)
      for (int i = 0; i < n; ++i) pq += p[i] * q[i];
      const double alpha = rz / pq;
      double rz_new = 0.0;
      rr = 0.0;
#pragma omp parallel for reduction(+ : rz_new, rr) schedule(static)
      for (int i = 0; i < n; ++i) {
        x[i] += alpha * p[i];
        r[i] -= alpha * q[i];
        z[i] = r[i] * inverse_diagonal_[i];
        rz_new += r[i] * z[i];
        rr += r[i] * r[i];
      }
      const double beta = rz_new / rz;
      rz = rz_new;
#pragma omp parallel for schedule(static)
      for (int i = 0; i < n; ++i) p[i] = z[i] + beta * p[i];
      report.residual = std::sqrt(rr) / norm_b;
      ++k;
    }
    report.iterations = k;
    report.converged = report.residual <= control.tolerance;
    return report;
  }

private:
  // Keeps the diagonal and the entries right of it, row by row.
  void upper(const CsrMatrix &A) {
    const int n = A.rows;
    start_.assign(n + 1, 0);
    inverse_diagonal_.assign(n, 0.0);
    for (int i = 0; i < n; ++i) {
      int count = 0;
      for (int k = A.row_start[i]; k < A.row_start[i + 1]; ++k) count += A.column[k] > i;
      start_[i + 1] = start_[i] + count;
    }
    column_.resize(start_[n]);
    value_.resize(start_[n]);
    diagonal_.resize(n);
#pragma omp parallel for schedule(static)
    for (int i = 0; i < n; ++i) {
      int slot = start_[i];
      double d = 0.0;
      for (int k = A.row_start[i]; k < A.row_start[i + 1]; ++k) {
        const int j = A.column[k];
        if (j == i) d += A.value[k];
        else if (j > i) { column_[slot] = j; value_[slot] = A.value[k]; ++slot; }
      }
      diagonal_[i] = d;
      inverse_diagonal_[i] = d != 0.0 ? 1.0 / d : 1.0;
    }
  }

  // y = A x from the upper triangle.
  void multiply(const std::vector<double> &x, std::vector<double> &y) {
    const int n = static_cast<int>(diagonal_.size());
    int threads = 1;
#ifdef _OPENMP
    threads = omp_get_max_threads();
#endif
    if (threads == 1) {
      for (int i = 0; i < n; ++i) y[i] = diagonal_[i] * x[i];
      for (int i = 0; i < n; ++i) // four partial sums per row (sparse_rows.h)
        y[i] += detail::row_dot_scatter(column_.data(), value_.data(), start_[i], start_[i + 1], x.data(), x[i], y.data());
      return;
    }
    scatter_.assign(static_cast<std::size_t>(threads) * n, 0.0);
#pragma omp parallel
    {
      int t = 0;
#ifdef _OPENMP
      t = omp_get_thread_num();
#endif
      double *mine = scatter_.data() + static_cast<std::size_t>(t) * n;
#pragma omp for schedule(static)
      for (int i = 0; i < n; ++i) {
        const double xi = x[i];
        mine[i] += diagonal_[i] * xi +
                   detail::row_dot_scatter(column_.data(), value_.data(), start_[i], start_[i + 1], x.data(), xi, mine);
      }
#pragma omp for schedule(static)
      for (int i = 0; i < n; ++i) {
        double sum = 0.0;
        for (int s = 0; s < threads; ++s) sum += scatter_[static_cast<std::size_t>(s) * n + i];
        y[i] = sum;
      }
    }
  }

  std::vector<int> start_, column_;
  std::vector<double> value_, diagonal_, inverse_diagonal_, scatter_;
};

// SSOR-preconditioned CG (ssor_cg.h), one block: the whole system.
class SsorCg final : public PressureSolver {
public:
  std::string name() const override { return "isph-ssor"; }

  SolveReport solve(const CsrMatrix &A, const std::vector<double> &b, std::vector<double> &x,
                    const SolverControl &control) override {
    if (A.rows == 0) return SolveReport{0, 0.0, true};
    std::vector<double> diagonal(A.rows, 0.0);
    for (int i = 0; i < A.rows; ++i)
      for (int k = A.row_start[i]; k < A.row_start[i + 1]; ++k)
        if (A.column[k] == i) diagonal[i] += A.value[k];
    const detail::ScaledBlock block = detail::scale_block(A.rows, A.row_start, A.column, A.value, diagonal);
    return detail::ssor_cg(block, detail::ssor_relaxation, b, x, control, [](std::vector<double> &) {},
                           [](double *, int) {});
  }
};

} // namespace

std::unique_ptr<PressureSolver> make_builtin_pressure_solver() {
  return std::make_unique<SymmetricJacobiCg>();
}

std::unique_ptr<PressureSolver> make_ssor_pressure_solver() { return std::make_unique<SsorCg>(); }

} // namespace isph
