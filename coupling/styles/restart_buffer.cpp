#include "restart_buffer.h"

namespace isphdem {

void write_restart_values(FILE *fp, int rank, const std::vector<double> &values) {
  if (rank != 0) return;
  const int bytes = static_cast<int>(values.size() * sizeof(double));
  fwrite(&bytes, sizeof(int), 1, fp);
  fwrite(values.data(), sizeof(double), values.size(), fp);
}

} // namespace isphdem
