// Global fix state in LIGGGHTS restart files (Fix::write_restart / Fix::restart, restart_global):
// a fix replicated on every rank packs its state into doubles; rank 0 writes the byte count and
// the values, and Modify hands the same bytes back to Fix::restart after read_restart.
#pragma once

#include <cstdio>
#include <vector>

namespace isphdem {

// Writes values as one global restart record (rank 0 only; the other ranks write nothing).
void write_restart_values(FILE *fp, int rank, const std::vector<double> &values);
// The values of a record written by write_restart_values, as Fix::restart receives them.
inline const double *restart_values(const char *buf) { return reinterpret_cast<const double *>(buf); }

} // namespace isphdem
