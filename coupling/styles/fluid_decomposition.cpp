#include "fluid_decomposition.h"

#include "comm.h"
#include "domain.h"
#include "lammps.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace isphdem {

isph::Decomposition fluid_decomposition(LAMMPS_NS::LAMMPS *lmp, const isph::Box &fluid_box) {
  const auto *domain = lmp->domain;
  const auto *comm = lmp->comm;
  if (domain->triclinic)
    throw std::invalid_argument("isph decomposition: a triclinic LIGGGHTS box is not supported");
  const int periodic[3] = {domain->xperiodic, domain->yperiodic, domain->zperiodic};
  for (int a = 0; a < 3; ++a) {
    const double tolerance = 1e-12 * domain->prd[a];
    // In 2-d the fluid keeps z bounded whatever LIGGGHTS says (one layer of sub-boxes).
    const bool fluid_periodic = fluid_box.periodic[a];
    const bool same_periodicity = fluid_periodic == (periodic[a] != 0) ||
                                  (a == 2 && domain->dimension == 2 && !fluid_periodic);
    if (std::abs(fluid_box.lo[a] - domain->boxlo[a]) > tolerance ||
        std::abs(fluid_box.hi[a] - domain->boxhi[a]) > tolerance || !same_periodicity)
      throw std::invalid_argument(std::string("isph decomposition: the fluid's box differs from "
                                              "LIGGGHTS's along ") +
                                  "xyz"[a] + " (bounds or periodicity)");
  }
  isph::FaceNeighbours neighbours{};
  for (int a = 0; a < 3; ++a)
    for (int side = 0; side < 2; ++side) neighbours[a][side] = comm->procneigh[a][side];
  return isph::Decomposition(
      lmp->world, fluid_box, isph::Vec3(domain->sublo[0], domain->sublo[1], domain->sublo[2]),
      isph::Vec3(domain->subhi[0], domain->subhi[1], domain->subhi[2]),
      {comm->procgrid[0], comm->procgrid[1], comm->procgrid[2]},
      {comm->myloc[0], comm->myloc[1], comm->myloc[2]}, neighbours);
}

} // namespace isphdem
