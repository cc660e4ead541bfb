// The fluid's decomposition taken from LIGGGHTS (fluid_decomposition.h): the same sub-boxes,
// grid and neighbours as LIGGGHTS's Domain and Comm, the same owner for every point of the box,
// and ghosts built over it; a fluid box that is not LIGGGHTS's is refused on all ranks. Runs at
// whatever rank count ctest gives it (1, 2 and 4).
#include "fluid_decomposition.h"
#include "liggghts_instance.h"

#include "comm.h"
#include "domain.h"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>

namespace {

using isphdem_test::quiet_instance;
using isphdem_test::run_lines;

isph::Box box_of(LAMMPS_NS::LAMMPS *lmp) {
  const auto *d = lmp->domain;
  isph::Box box;
  box.lo = isph::Vec3(d->boxlo[0], d->boxlo[1], d->boxlo[2]);
  box.hi = isph::Vec3(d->boxhi[0], d->boxhi[1], d->boxhi[2]);
  box.periodic = {d->xperiodic != 0, d->yperiodic != 0, d->zperiodic != 0};
  return box;
}

long long sum(long long v) {
  long long total = 0;
  MPI_Allreduce(&v, &total, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  return total;
}

void check_scene(const std::vector<std::string> &setup) {
  auto *lmp = quiet_instance();
  run_lines(lmp, setup);
  const isph::Box box = box_of(lmp);
  isph::Decomposition d = isphdem::fluid_decomposition(lmp, box);
  const auto *domain = lmp->domain;
  const auto *comm = lmp->comm;
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(d.sub_lo()[a], domain->sublo[a]);
    EXPECT_EQ(d.sub_hi()[a], domain->subhi[a]);
    EXPECT_EQ(d.grid()[a], comm->procgrid[a]);
    EXPECT_EQ(d.location()[a], comm->myloc[a]);
    for (int side = 0; side < 2; ++side) {
      const int last = side == 0 ? 0 : comm->procgrid[a] - 1; // the grid's edge on this side
      const bool edge = !box.periodic[a] && comm->myloc[a] == last;
      EXPECT_EQ(d.neighbours()[a][side], edge ? MPI_PROC_NULL : comm->procneigh[a][side]);
    }
  }
  // Every point of the box has one owner, LIGGGHTS's (sublo <= x < subhi inside the box).
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  long long disagree = 0, owners = 0;
  isph::Particles p;
  for (int k = 0; k < 2000; ++k) {
    isph::Vec3 r;
    for (int a = 0; a < 3; ++a) r[a] = box.lo[a] + u(rng) * box.length(a);
    bool liggghts = true;
    for (int a = 0; a < 3; ++a)
      liggghts = liggghts && r[a] >= domain->sublo[a] && r[a] < domain->subhi[a];
    disagree += d.owns(r) != liggghts;
    owners += d.owns(r);
    if (d.owns(r)) p.add(k, isph::Kind::fluid, r, 1.0);
  }
  EXPECT_EQ(sum(disagree), 0);
  EXPECT_EQ(sum(owners), 2000);
  d.build_ghosts(p, 0.2);
  EXPECT_EQ(p.size(), d.n_owned() + d.n_ghosts());
  EXPECT_GT(sum(static_cast<long long>(d.n_ghosts())), 0); // a periodic axis at least
  d.migrate(p);
  EXPECT_EQ(sum(static_cast<long long>(p.size())), 2000);

  isph::Box other = box;
  other.periodic[0] = !other.periodic[0];
  EXPECT_THROW(isphdem::fluid_decomposition(lmp, other), std::invalid_argument);
  delete lmp;
}

TEST(FluidDecomposition, FollowsLiggghtsDefaultGrid) {
  check_scene({"atom_style granular", "atom_modify map array sort 0 0", "boundary p f f",
               "region box block 0 2 0 1 0 1", "create_box 1 box"});
}

TEST(FluidDecomposition, FollowsLiggghtsGridAlongY) {
  check_scene({"atom_style granular", "atom_modify map array sort 0 0", "boundary f p p",
               "processors 1 * 1", "region box block -1 0 0 3 0 1", "create_box 1 box"});
}

} // namespace
