// isphdem: the LIGGGHTS command line and input language, with isphdem's fix styles added.
// Every LIGGGHTS flag (-in, -log, -screen, -var, -echo, ...) is handled by LIGGGHTS itself.
#include "style_registry.h"

#include "input.h"
#include "lammps.h"

#include <mpi.h>

int main(int argc, char **argv) {
  MPI_Init(&argc, &argv);
  auto *lmp = new LAMMPS_NS::LAMMPS(argc, argv, MPI_COMM_WORLD);
  isphdem::register_styles(lmp);
  lmp->input->file();
  delete lmp;
  MPI_Finalize();
  return 0;
}
