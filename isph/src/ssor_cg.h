// SSOR-preconditioned conjugate gradients with Eisenstat's trick (S. C. Eisenstat, "Efficient
// implementation of a class of preconditioned conjugate gradient methods", SIAM J. Sci. Stat.
// Comput. 2 (1981) 1-4), shared by the serial and the distributed "isph-ssor" backends.
//
// The system is first scaled to a unit diagonal, A' = D^-1/2 A D^-1/2 = I + L + U (U = L^T, the
// strict upper triangle of the rank's own block; E the couplings to other ranks' unknowns).
// With C = sigma I + L (sigma = 1/omega) the preconditioner is M = C C^T, block-diagonal over the
// ranks, and CG runs on the split system C^-1 A' C^-T y = C^-1 b'. Since
// A' = C + C^T - (2 sigma - 1) I + E, a product with the split operator is
//     t = C^-T v,  C^-1 A' C^-T v = t + C^-1 (v - (2 sigma - 1) t + E t),
// one backward and one forward triangular sweep over the stored upper triangle: two passes over
// the matrix per iteration, where Jacobi CG streams it once, for far fewer iterations. The
// sweeps are sequential (one thread per rank).
//
// The split residual is C^-1 of the true one; the true residual |b - A x| / |b| (what every
// backend reports) is C r' scaled back, computed when the split residual predicts convergence.
#pragma once

#include "isph/pressure_solver.h"

#include "sparse_rows.h"

#include <cmath>
#include <cstddef>
#include <vector>

namespace isph::detail {

// omega of the sweeps. Measured on the 64k 3-d dam break (cases/dambreak3d, 20 steps from rest,
// tolerance 1e-8): 48.3 iterations a step at 1.0 (symmetric Gauss-Seidel), 39.1 at 1.3, 35.5 at
// 1.5, 36.2 at 1.7; Jacobi CG takes 103.4.
constexpr double ssor_relaxation = 1.5;

struct ScaledBlock {
  int rows = 0;     // the rank's own rows; vectors with externals hold them after these
  int extended = 0; // rows + the external columns
  std::vector<int> upper_start, upper_column;       // strict upper triangle of the own block
  std::vector<double> upper_value;                  // scaled by 1 / sqrt(d_i d_j)
  std::vector<int> external_start, external_column; // columns >= rows
  std::vector<double> external_value;               // scaled likewise
  std::vector<double> root_diagonal;                // sqrt(d_i), 1 where d_i is 0
};

// From full rows with local column indices (own columns < rows, external ones from rows on) and
// the diagonal of every local column (own and external). The own block must be symmetric; its
// entries (i, j) with j > i serve (j, i) too. A row with a zero diagonal (an unknown with no
// coupling at all) is taken as x_i = b_i.
inline ScaledBlock scale_block(int rows, const std::vector<int> &row_start,
                               const std::vector<int> &column, const std::vector<double> &value,
                               const std::vector<double> &diagonal) {
  ScaledBlock B;
  B.rows = rows;
  B.extended = static_cast<int>(diagonal.size());
  std::vector<double> inverse_root(diagonal.size());
  B.root_diagonal.resize(rows);
  for (std::size_t i = 0; i < diagonal.size(); ++i) {
    const double root = diagonal[i] > 0.0 ? std::sqrt(diagonal[i]) : 1.0;
    inverse_root[i] = 1.0 / root;
    if (static_cast<int>(i) < rows) B.root_diagonal[i] = root;
  }
  B.upper_start.assign(rows + 1, 0);
  B.external_start.assign(rows + 1, 0);
  for (int i = 0; i < rows; ++i) {
    int upper = 0, outside = 0;
    for (int k = row_start[i]; k < row_start[i + 1]; ++k) {
      upper += column[k] > i && column[k] < rows;
      outside += column[k] >= rows;
    }
    B.upper_start[i + 1] = B.upper_start[i] + upper;
    B.external_start[i + 1] = B.external_start[i] + outside;
  }
  B.upper_column.resize(B.upper_start[rows]);
  B.upper_value.resize(B.upper_start[rows]);
  B.external_column.resize(B.external_start[rows]);
  B.external_value.resize(B.external_start[rows]);
  for (int i = 0; i < rows; ++i) {
    int u = B.upper_start[i], e = B.external_start[i];
    for (int k = row_start[i]; k < row_start[i + 1]; ++k) {
      const int j = column[k];
      const double scaled = value[k] * inverse_root[i] * inverse_root[j];
      if (j >= rows) { B.external_column[e] = j; B.external_value[e++] = scaled; }
      else if (j > i) { B.upper_column[u] = j; B.upper_value[u++] = scaled; }
    }
  }
  return B;
}

// Solves A x = b from the x given (warm start). `exchange(v)` fills v[rows .. extended) with
// the other ranks' values of their rows; `sum(values, count)` adds over the ranks in place.
// Serial: both do nothing.
template <class Exchange, class Sum>
SolveReport ssor_cg(const ScaledBlock &A, double omega, const std::vector<double> &b,
                    std::vector<double> &x, const SolverControl &control, Exchange exchange,
                    Sum sum) {
  const int n = A.rows;
  const double sigma = 1.0 / omega, kappa = 2.0 * sigma - 1.0;
  const auto &us = A.upper_start;
  const auto &uc = A.upper_column;
  const auto &uv = A.upper_value;

  // t = (sigma I + U)^-1 v, rows from the last.
  const auto backward = [&](const std::vector<double> &v, std::vector<double> &t) {
    for (int i = n - 1; i >= 0; --i)
      t[i] = (v[i] - row_dot(uc.data(), uv.data(), us[i], us[i + 1], t.data())) / sigma;
  };
  // s = (sigma I + L)^-1 g in place, L = U^T taken column by column.
  const auto forward = [&](std::vector<double> &s) {
    for (int i = 0; i < n; ++i) {
      const double si = s[i] / sigma;
      s[i] = si;
      for (int k = us[i]; k < us[i + 1]; ++k) s[uc[k]] -= uv[k] * si;
    }
  };
  // y += E v (v with its external part filled in).
  const auto add_external = [&](const std::vector<double> &v, std::vector<double> &y) {
    for (int i = 0; i < n; ++i)
      y[i] += row_dot(A.external_column.data(), A.external_value.data(), A.external_start[i],
                      A.external_start[i + 1], v.data());
  };
  // |D^1/2 v|^2 over the ranks' rows (v a residual of the scaled system).
  const auto true_norm2 = [&](const std::vector<double> &v) {
    double s = 0.0;
    for (int i = 0; i < n; ++i) s += (A.root_diagonal[i] * v[i]) * (A.root_diagonal[i] * v[i]);
    return s;
  };

  SolveReport report;
  std::vector<double> xs(A.extended), r(A.extended), t(A.extended), p(n), q(n);
  double norms[2] = {0.0, 0.0}; // |b|^2, then |r|^2
  for (int i = 0; i < n; ++i) {
    xs[i] = x[i] * A.root_diagonal[i];
    norms[0] += b[i] * b[i];
  }
  // r = b' - A' x' (scaled), from the full product.
  exchange(xs);
  for (int i = 0; i < n; ++i) r[i] = b[i] / A.root_diagonal[i] - xs[i];
  for (int i = 0; i < n; ++i) {
    r[i] -= row_dot_scatter(uc.data(), uv.data(), us[i], us[i + 1], xs.data(), -xs[i], r.data());
  }
  for (int i = 0; i < n; ++i)
    for (int k = A.external_start[i]; k < A.external_start[i + 1]; ++k)
      r[i] -= A.external_value[k] * xs[A.external_column[k]];
  norms[1] = true_norm2(r);
  sum(norms, 2);
  const double norm_b = std::sqrt(norms[0]);
  if (norm_b == 0.0) {
    for (int i = 0; i < n; ++i) x[i] = 0.0;
    report.converged = true;
    return report;
  }
  report.residual = std::sqrt(norms[1]) / norm_b;
  if (report.residual <= control.tolerance) {
    report.converged = true;
    return report;
  }

  // Split system: y = C^T x', residual C^-1 r.
  std::vector<double> y(n);
  for (int i = 0; i < n; ++i) {
    y[i] = sigma * xs[i] + row_dot(uc.data(), uv.data(), us[i], us[i + 1], xs.data());
  }
  forward(r);
  double rr = 0.0;
  for (int i = 0; i < n; ++i) rr += r[i] * r[i];
  sum(&rr, 1);
  // The split residual's norm over the true one's, updated at each check.
  double ratio = std::sqrt(rr) / (report.residual * norm_b);
  for (int i = 0; i < n; ++i) p[i] = r[i];
  // |b - A x| / |b| from the split residual: C r' = (sigma I + L) r', scaled back.
  const auto true_residual = [&]() {
    for (int i = 0; i < n; ++i) t[i] = sigma * r[i];
    for (int i = 0; i < n; ++i)
      for (int m = us[i]; m < us[i + 1]; ++m) t[uc[m]] += uv[m] * r[i];
    double true2 = true_norm2(t);
    sum(&true2, 1);
    return std::sqrt(true2) / norm_b;
  };

  int k = 0;
  while (k < control.max_iterations) {
    // q = C^-1 A' C^-T p (Eisenstat).
    backward(p, t);
    exchange(t);
    for (int i = 0; i < n; ++i) q[i] = p[i] - kappa * t[i];
    add_external(t, q);
    forward(q);
    double pq = 0.0;
    for (int i = 0; i < n; ++i) {
      q[i] += t[i];
      pq += p[i] * q[i];
    }
    sum(&pq, 1);
    const double alpha = rr / pq;
    double rr_new = 0.0;
    for (int i = 0; i < n; ++i) {
      y[i] += alpha * p[i];
      r[i] -= alpha * q[i];
      rr_new += r[i] * r[i];
    }
    sum(&rr_new, 1);
    ++k;
    if (std::sqrt(rr_new) <= control.tolerance * norm_b * ratio || k == control.max_iterations) {
      report.residual = true_residual();
      if (report.residual <= control.tolerance) break;
      ratio = std::sqrt(rr_new) / (report.residual * norm_b);
    }
    const double beta = rr_new / rr;
    rr = rr_new;
    for (int i = 0; i < n; ++i) p[i] = r[i] + beta * p[i];
  }
  report.iterations = k;
  report.converged = report.residual <= control.tolerance;
  // x = D^-1/2 C^-T y.
  backward(y, t);
  for (int i = 0; i < n; ++i) x[i] = t[i] / A.root_diagonal[i];
  return report;
}

} // namespace isph::detail
