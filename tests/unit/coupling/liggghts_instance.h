// A LIGGGHTS instance for the coupling tests, on MPI_COMM_WORLD, printing nothing.
#pragma once

#include "input.h"
#include "lammps.h"

#include <mpi.h>

#include <string>
#include <vector>

namespace isphdem_test {

inline LAMMPS_NS::LAMMPS *quiet_instance() {
  std::vector<std::string> args = {"isphdem_test", "-log", "none", "-screen", "none"};
  std::vector<char *> argv;
  for (auto &a : args) argv.push_back(a.data());
  return new LAMMPS_NS::LAMMPS(static_cast<int>(argv.size()), argv.data(), MPI_COMM_WORLD);
}

inline void run_lines(LAMMPS_NS::LAMMPS *lmp, const std::vector<std::string> &lines) {
  for (auto line : lines) lmp->input->one(line.c_str());
}

} // namespace isphdem_test
