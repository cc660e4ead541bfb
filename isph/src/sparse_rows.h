// The inner loop of the sparse products and sweeps of the built-in PPE backends: a row's entries
// times a vector, summed in four interleaved partial sums so that consecutive entries do not wait
// on one another's additions (one running sum is a chain of dependent floating-point adds, which
// bounds a row of ~30 entries by the add latency, not by the memory it reads).
#pragma once

namespace isph::detail {

inline double row_dot(const int *column, const double *value, int begin, int end, const double *x) {
  double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
  int k = begin;
  for (; k + 4 <= end; k += 4) {
    s0 += value[k] * x[column[k]];
    s1 += value[k + 1] * x[column[k + 1]];
    s2 += value[k + 2] * x[column[k + 2]];
    s3 += value[k + 3] * x[column[k + 3]];
  }
  for (; k < end; ++k) s0 += value[k] * x[column[k]];
  return (s0 + s1) + (s2 + s3);
}

// The symmetric product's row: returns the row times x and adds the row's transpose times x_i to
// y (y[column[k]] += value[k] x_i), in one pass over the row.
inline double row_dot_scatter(const int *column, const double *value, int begin, int end,
                              const double *x, double xi, double *y) {
  double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
  int k = begin;
  for (; k + 4 <= end; k += 4) {
    const int j0 = column[k], j1 = column[k + 1], j2 = column[k + 2], j3 = column[k + 3];
    s0 += value[k] * x[j0];
    s1 += value[k + 1] * x[j1];
    s2 += value[k + 2] * x[j2];
    s3 += value[k + 3] * x[j3];
    y[j0] += value[k] * xi;
    y[j1] += value[k + 1] * xi;
    y[j2] += value[k + 2] * xi;
    y[j3] += value[k + 3] * xi;
  }
  for (; k < end; ++k) {
    s0 += value[k] * x[column[k]];
    y[column[k]] += value[k] * xi;
  }
  return (s0 + s1) + (s2 + s3);
}

} // namespace isph::detail
