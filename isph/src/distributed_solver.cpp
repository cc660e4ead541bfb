// Distributed PPE backends: the factory, and the project's Jacobi-preconditioned CG over MPI
// (the serial one is pressure_solver_cg.cpp). A matrix-vector product fetches the values of the
// columns owned by other ranks (the ghost unknowns), point to point with just the ranks that
// hold them, while it multiplies the owned block, stored as its upper triangle as in the serial
// backend; the dot products are one MPI_Allreduce each.
#include "isph/distributed_solver.h"

#include "sparse_rows.h"
#include "ssor_cg.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace isph {

// The size checks of both backends (declared again in pressure_solver_hypre.cpp).
void check_sizes(const DistributedCsrMatrix &A, const std::vector<double> &b,
                 const std::vector<double> &x, const char *backend) {
  const auto rows = static_cast<std::size_t>(std::max(A.rows, 0));
  std::string problem;
  if (A.rows < 0 || A.row_start.size() != rows + 1)
    problem = "row_start has " + std::to_string(A.row_start.size()) + " entries for " +
              std::to_string(A.rows) + " rows";
  else if (A.column.size() != A.value.size() ||
           A.value.size() != static_cast<std::size_t>(A.row_start[rows]))
    problem = "columns, values and row_start disagree on the number of entries";
  else if (b.size() != rows || x.size() != rows)
    problem = "b and x must hold the " + std::to_string(rows) + " rows of this rank";
  if (!problem.empty())
    throw std::invalid_argument(std::string("isph PPE (") + backend + "): " + problem);
}

namespace {

// The rank's rows with local columns (own rows first, then the external columns sorted by
// global row), and who sends which values to whom so that a vector's external part can be
// filled in: point to point, with just the ranks that hold them.
class Halo {
public:
  explicit Halo(MPI_Comm comm) : comm_(comm) { MPI_Comm_size(comm_, &size_); }

  void setup(const DistributedCsrMatrix &A) {
    rows_ = A.rows;
    std::vector<long long> first(size_ + 1);
    long long mine = A.first_row;
    MPI_Allgather(&mine, 1, MPI_LONG_LONG, first.data(), 1, MPI_LONG_LONG, comm_);
    first[size_] = A.global_rows;

    std::vector<std::int64_t> external;
    for (const std::int64_t c : A.column)
      if (c < A.first_row || c >= A.first_row + rows_) external.push_back(c);
    std::sort(external.begin(), external.end());
    external.erase(std::unique(external.begin(), external.end()), external.end());
    externals_ = static_cast<int>(external.size());

    column_.resize(A.column.size());
    for (std::size_t k = 0; k < A.column.size(); ++k) {
      const std::int64_t c = A.column[k];
      if (c >= A.first_row && c < A.first_row + rows_) {
        column_[k] = static_cast<int>(c - A.first_row);
        continue;
      }
      if (c < 0 || c >= A.global_rows)
        throw std::out_of_range("isph PPE: column " + std::to_string(c) + " outside the " +
                                std::to_string(A.global_rows) + " rows");
      column_[k] = rows_ + static_cast<int>(std::lower_bound(external.begin(), external.end(), c) -
                                            external.begin());
    }

    // Externals are sorted, so each owner's are consecutive: ask each owner for its share.
    std::vector<int> asked(size_, 0), asking(size_, 0);
    receive_from_.assign(size_ + 1, 0);
    for (const std::int64_t c : external) {
      const int owner =
          static_cast<int>(std::upper_bound(first.begin(), first.end() - 1, c) - first.begin()) - 1;
      ++asked[owner];
    }
    for (int q = 0; q < size_; ++q) receive_from_[q + 1] = receive_from_[q] + asked[q];
    MPI_Alltoall(asked.data(), 1, MPI_INT, asking.data(), 1, MPI_INT, comm_);
    send_to_.assign(size_ + 1, 0);
    for (int q = 0; q < size_; ++q) send_to_[q + 1] = send_to_[q] + asking[q];
    std::vector<long long> wanted(external.begin(), external.end()), requests(send_to_[size_]);
    MPI_Alltoallv(wanted.data(), asked.data(), receive_from_.data(), MPI_LONG_LONG,
                  requests.data(), asking.data(), send_to_.data(), MPI_LONG_LONG, comm_);
    send_row_.resize(requests.size());
    for (std::size_t k = 0; k < requests.size(); ++k)
      send_row_[k] = static_cast<int>(requests[k] - A.first_row);
    send_buffer_.resize(send_row_.size());
  }

  const std::vector<int> &column() const { return column_; }
  int extended() const { return rows_ + externals_; }

  // Fills v[rows .. extended) from the owners: start, work on the own rows, finish.
  void start(std::vector<double> &v) {
    for (std::size_t k = 0; k < send_row_.size(); ++k) send_buffer_[k] = v[send_row_[k]];
    requests_.clear();
    for (int q = 0; q < size_; ++q) {
      const int count = receive_from_[q + 1] - receive_from_[q];
      if (count == 0) continue;
      requests_.emplace_back();
      MPI_Irecv(v.data() + rows_ + receive_from_[q], count, MPI_DOUBLE, q, 7401, comm_,
                &requests_.back());
    }
    for (int q = 0; q < size_; ++q) {
      const int count = send_to_[q + 1] - send_to_[q];
      if (count == 0) continue;
      requests_.emplace_back();
      MPI_Isend(send_buffer_.data() + send_to_[q], count, MPI_DOUBLE, q, 7401, comm_,
                &requests_.back());
    }
  }
  void finish() {
    MPI_Waitall(static_cast<int>(requests_.size()), requests_.data(), MPI_STATUSES_IGNORE);
  }
  void exchange(std::vector<double> &v) { start(v); finish(); }

private:
  MPI_Comm comm_;
  int size_ = 1, rows_ = 0, externals_ = 0;
  std::vector<int> column_;
  std::vector<int> receive_from_, send_to_, send_row_;
  std::vector<double> send_buffer_;
  std::vector<MPI_Request> requests_;
};

class DistributedJacobiCg final : public DistributedPressureSolver {
public:
  explicit DistributedJacobiCg(MPI_Comm comm) : comm_(comm), halo_(comm) {}
  std::string name() const override { return "isph-cg"; }

  SolveReport solve(const DistributedCsrMatrix &A, const std::vector<double> &b,
                    std::vector<double> &x, const SolverControl &control) override {
    SolveReport report;
    check_sizes(A, b, x, "isph-cg");
    if (A.global_rows == 0) { report.converged = true; return report; }
    halo_.setup(A);
    split(A);
    const int n = A.rows;
    std::vector<double> r(n), z(n), q(n);
    std::vector<double> p(halo_.extended()); // own rows, then the external columns
    std::copy(x.begin(), x.begin() + n, p.begin());
    multiply(p, q);
    double sums[3] = {0.0, 0.0, 0.0}; // r.z, b.b, r.r
    for (int i = 0; i < n; ++i) {
      r[i] = b[i] - q[i];
      z[i] = r[i] * inverse_diagonal_[i];
      p[i] = z[i];
      sums[0] += r[i] * z[i];
      sums[1] += b[i] * b[i];
      sums[2] += r[i] * r[i];
    }
    all_sum(sums, 3);
    double rz = sums[0];
    const double norm_b = std::sqrt(sums[1]);
    if (norm_b == 0.0) {
      std::fill(x.begin(), x.begin() + n, 0.0);
      report.converged = true;
      return report;
    }
    report.residual = std::sqrt(sums[2]) / norm_b;
    int k = 0;
    while (report.residual > control.tolerance && k < control.max_iterations) {
      multiply(p, q);
      double pq = 0.0;
      for (int i = 0; i < n; ++i) pq += p[i] * q[i];
      all_sum(&pq, 1);
      const double alpha = rz / pq;
      double next[2] = {0.0, 0.0}; // r.z, r.r
      for (int i = 0; i < n; ++i) {
        x[i] += alpha * p[i];
        r[i] -= alpha * q[i];
        z[i] = r[i] * inverse_diagonal_[i];
        next[0] += r[i] * z[i];
        next[1] += r[i] * r[i];
      }
      all_sum(next, 2);
      const double beta = next[0] / rz;
      rz = next[0];
      for (int i = 0; i < n; ++i) p[i] = z[i] + beta * p[i];
      report.residual = std::sqrt(next[1]) / norm_b;
      ++k;
    }
    report.iterations = k;
    report.converged = report.residual <= control.tolerance;
    return report;
  }

private:
  void all_sum(double *values, int n) const {
    MPI_Allreduce(MPI_IN_PLACE, values, n, MPI_DOUBLE, MPI_SUM, comm_);
  }

  // The owned block as its upper triangle with the diagonal apart (the serial backend's
  // storage: each entry serves (i, j) and (j, i), half the bytes a product streams), and the
  // external columns by row.
  void split(const DistributedCsrMatrix &A) {
    const int n = A.rows;
    const auto &column = halo_.column();
    diagonal_.assign(n, 0.0);
    upper_start_.assign(n + 1, 0);
    external_start_.assign(n + 1, 0);
    for (int i = 0; i < n; ++i) {
      int upper = 0, outside = 0;
      for (int k = A.row_start[i]; k < A.row_start[i + 1]; ++k) {
        if (column[k] == i) diagonal_[i] += A.value[k];
        upper += column[k] > i && column[k] < n;
        outside += column[k] >= n;
      }
      upper_start_[i + 1] = upper_start_[i] + upper;
      external_start_[i + 1] = external_start_[i] + outside;
    }
    inverse_diagonal_.resize(n);
    for (int i = 0; i < n; ++i) inverse_diagonal_[i] = diagonal_[i] != 0.0 ? 1.0 / diagonal_[i] : 1.0;
    upper_column_.resize(upper_start_[n]);
    upper_value_.resize(upper_start_[n]);
    external_column_.resize(external_start_[n]);
    external_value_.resize(external_start_[n]);
    for (int i = 0; i < n; ++i) {
      int u = upper_start_[i], e = external_start_[i];
      for (int k = A.row_start[i]; k < A.row_start[i + 1]; ++k) {
        const int j = column[k];
        if (j >= n) { external_column_[e] = j; external_value_[e++] = A.value[k]; }
        else if (j > i) { upper_column_[u] = j; upper_value_[u++] = A.value[k]; }
      }
    }
  }

  // y = A p for the own rows. The external part of p is fetched while the owned block's product
  // runs, and added when it has arrived.
  void multiply(std::vector<double> &p, std::vector<double> &y) {
    const int n = static_cast<int>(y.size());
    halo_.start(p);
    for (int i = 0; i < n; ++i) y[i] = diagonal_[i] * p[i];
    for (int i = 0; i < n; ++i)
      y[i] += detail::row_dot_scatter(upper_column_.data(), upper_value_.data(), upper_start_[i],
                                      upper_start_[i + 1], p.data(), p[i], y.data());
    halo_.finish();
    for (int i = 0; i < n; ++i)
      y[i] += detail::row_dot(external_column_.data(), external_value_.data(), external_start_[i],
                              external_start_[i + 1], p.data());
  }

  MPI_Comm comm_;
  Halo halo_;
  std::vector<double> diagonal_, inverse_diagonal_;
  std::vector<int> upper_start_, upper_column_, external_start_, external_column_;
  std::vector<double> upper_value_, external_value_;
};

// SSOR-preconditioned CG (ssor_cg.h), block SSOR over the ranks: each rank's sweeps cover its
// own block, the couplings to other ranks' unknowns enter through the product only.
class DistributedSsorCg final : public DistributedPressureSolver {
public:
  explicit DistributedSsorCg(MPI_Comm comm) : comm_(comm), halo_(comm) {}
  std::string name() const override { return "isph-ssor"; }

  SolveReport solve(const DistributedCsrMatrix &A, const std::vector<double> &b,
                    std::vector<double> &x, const SolverControl &control) override {
    check_sizes(A, b, x, "isph-ssor");
    if (A.global_rows == 0) return SolveReport{0, 0.0, true};
    halo_.setup(A);
    std::vector<double> diagonal(halo_.extended(), 0.0);
    for (int i = 0; i < A.rows; ++i)
      for (int k = A.row_start[i]; k < A.row_start[i + 1]; ++k)
        if (halo_.column()[k] == i) diagonal[i] += A.value[k];
    halo_.exchange(diagonal);
    const detail::ScaledBlock block =
        detail::scale_block(A.rows, A.row_start, halo_.column(), A.value, diagonal);
    return detail::ssor_cg(
        block, detail::ssor_relaxation, b, x, control, [this](std::vector<double> &v) { halo_.exchange(v); },
        [this](double *values, int count) {
          MPI_Allreduce(MPI_IN_PLACE, values, count, MPI_DOUBLE, MPI_SUM, comm_);
        });
  }

private:
  MPI_Comm comm_;
  Halo halo_;
};

} // namespace

std::unique_ptr<DistributedPressureSolver> make_distributed_hypre_pressure_solver(MPI_Comm comm);

std::vector<std::string> distributed_pressure_solver_names() {
  return {"isph-cg", "isph-ssor", "hypre-amg"};
}

std::unique_ptr<DistributedPressureSolver> make_distributed_pressure_solver(const std::string &name,
                                                                            MPI_Comm comm) {
  if (name == "isph-cg") return std::make_unique<DistributedJacobiCg>(comm);
  if (name == "isph-ssor") return std::make_unique<DistributedSsorCg>(comm);
  if (name == "hypre-amg") return make_distributed_hypre_pressure_solver(comm);
  std::string valid;
  for (const auto &n : distributed_pressure_solver_names()) valid += " " + n;
  throw std::invalid_argument("isph PPE: unknown distributed solver '" + name +
                              "'; valid:" + valid);
}

} // namespace isph
