// Distributed PPE backends: the factory, and the project's Jacobi-preconditioned CG over MPI
// (the serial one is pressure_solver_cg.cpp). A matrix-vector product first fetches the values
// of the columns owned by other ranks (the ghost unknowns), point to point with just the ranks
// that hold them; the dot products are one MPI_Allreduce each.
#include "isph/distributed_solver.h"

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

class DistributedJacobiCg final : public DistributedPressureSolver {
public:
  explicit DistributedJacobiCg(MPI_Comm comm) : comm_(comm) { MPI_Comm_size(comm_, &size_); }
  std::string name() const override { return "isph-cg"; }

  SolveReport solve(const DistributedCsrMatrix &A, const std::vector<double> &b,
                    std::vector<double> &x, const SolverControl &control) override {
    SolveReport report;
    check_sizes(A, b, x, "isph-cg");
    if (A.global_rows == 0) { report.converged = true; return report; }
    setup(A);
    const int n = A.rows;
    std::vector<double> r(n), z(n), q(n);
    std::vector<double> p(n + external_.size()); // own rows, then the external columns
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

  // Local columns (own rows first, then the external columns sorted by global row), the
  // diagonal, and who sends which values to whom in a product.
  void setup(const DistributedCsrMatrix &A) {
    const int n = A.rows;
    std::vector<long long> first(size_ + 1);
    long long mine = A.first_row;
    MPI_Allgather(&mine, 1, MPI_LONG_LONG, first.data(), 1, MPI_LONG_LONG, comm_);
    first[size_] = A.global_rows;

    external_.clear();
    for (const std::int64_t c : A.column)
      if (c < A.first_row || c >= A.first_row + n) external_.push_back(c);
    std::sort(external_.begin(), external_.end());
    external_.erase(std::unique(external_.begin(), external_.end()), external_.end());

    column_.resize(A.column.size());
    inverse_diagonal_.assign(n, 1.0);
    std::vector<double> diagonal(n, 0.0);
    for (int i = 0; i < n; ++i)
      for (int k = A.row_start[i]; k < A.row_start[i + 1]; ++k) {
        const std::int64_t c = A.column[k];
        if (c >= A.first_row && c < A.first_row + n) {
          column_[k] = static_cast<int>(c - A.first_row);
          if (column_[k] == i) diagonal[i] += A.value[k];
        } else {
          if (c < 0 || c >= A.global_rows)
            throw std::out_of_range("isph PPE (isph-cg): column " + std::to_string(c) +
                                    " outside the " + std::to_string(A.global_rows) + " rows");
          column_[k] = n + static_cast<int>(std::lower_bound(external_.begin(), external_.end(),
                                                             c) - external_.begin());
        }
      }
    for (int i = 0; i < n; ++i)
      if (diagonal[i] != 0.0) inverse_diagonal_[i] = 1.0 / diagonal[i];
    row_start_ = &A.row_start;
    value_ = &A.value;

    // Externals are sorted, so each owner's are consecutive: ask each owner for its share.
    std::vector<int> asked(size_, 0), asking(size_, 0);
    receive_from_.assign(size_ + 1, 0);
    for (const std::int64_t c : external_) {
      const int owner =
          static_cast<int>(std::upper_bound(first.begin(), first.end() - 1, c) - first.begin()) - 1;
      ++asked[owner];
    }
    for (int q = 0; q < size_; ++q) receive_from_[q + 1] = receive_from_[q] + asked[q];
    MPI_Alltoall(asked.data(), 1, MPI_INT, asking.data(), 1, MPI_INT, comm_);
    send_to_.assign(size_ + 1, 0);
    for (int q = 0; q < size_; ++q) send_to_[q + 1] = send_to_[q] + asking[q];
    std::vector<long long> wanted(external_.begin(), external_.end()), requests(send_to_[size_]);
    MPI_Alltoallv(wanted.data(), asked.data(), receive_from_.data(), MPI_LONG_LONG,
                  requests.data(), asking.data(), send_to_.data(), MPI_LONG_LONG, comm_);
    send_row_.resize(requests.size());
    for (std::size_t k = 0; k < requests.size(); ++k)
      send_row_[k] = static_cast<int>(requests[k] - A.first_row);
    send_buffer_.resize(send_row_.size());
  }

  // y = A p for the own rows; p's external part is fetched first.
  void multiply(std::vector<double> &p, std::vector<double> &y) {
    const int n = static_cast<int>(y.size());
    for (std::size_t k = 0; k < send_row_.size(); ++k) send_buffer_[k] = p[send_row_[k]];
    std::vector<MPI_Request> requests;
    for (int q = 0; q < size_; ++q) {
      const int count = receive_from_[q + 1] - receive_from_[q];
      if (count == 0) continue;
      requests.emplace_back();
      MPI_Irecv(p.data() + n + receive_from_[q], count, MPI_DOUBLE, q, 7401, comm_,
                &requests.back());
    }
    for (int q = 0; q < size_; ++q) {
      const int count = send_to_[q + 1] - send_to_[q];
      if (count == 0) continue;
      requests.emplace_back();
      MPI_Isend(send_buffer_.data() + send_to_[q], count, MPI_DOUBLE, q, 7401, comm_,
                &requests.back());
    }
    MPI_Waitall(static_cast<int>(requests.size()), requests.data(), MPI_STATUSES_IGNORE);
    const auto &start = *row_start_;
    const auto &value = *value_;
    for (int i = 0; i < n; ++i) {
      double sum = 0.0;
      for (int k = start[i]; k < start[i + 1]; ++k) sum += value[k] * p[column_[k]];
      y[i] = sum;
    }
  }

  MPI_Comm comm_;
  int size_ = 1;
  std::vector<std::int64_t> external_;
  std::vector<int> column_;
  std::vector<double> inverse_diagonal_;
  const std::vector<int> *row_start_ = nullptr;
  const std::vector<double> *value_ = nullptr;
  std::vector<int> receive_from_, send_to_, send_row_;
  std::vector<double> send_buffer_;
};

} // namespace

std::unique_ptr<DistributedPressureSolver> make_distributed_hypre_pressure_solver(MPI_Comm comm);

std::vector<std::string> distributed_pressure_solver_names() { return {"isph-cg", "hypre-amg"}; }

std::unique_ptr<DistributedPressureSolver> make_distributed_pressure_solver(const std::string &name,
                                                                            MPI_Comm comm) {
  if (name == "isph-cg") return std::make_unique<DistributedJacobiCg>(comm);
  if (name == "hypre-amg") return make_distributed_hypre_pressure_solver(comm);
  std::string valid;
  for (const auto &n : distributed_pressure_solver_names()) valid += " " + n;
  throw std::invalid_argument("isph PPE: unknown distributed solver '" + name +
                              "'; valid:" + valid);
}

} // namespace isph
