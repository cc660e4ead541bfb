// The style registry: a style inserted into LIGGGHTS's private fix table is usable from an input
// script, at whatever rank count the test runs with (ctest registers it at 1, 2 and 4 ranks).
#include "style_registry.h"

#include "liggghts_instance.h"

#include "atom.h"
#include "comm.h"
#include "fix.h"
#include "fix_multisphere.h"
#include "input.h"
#include "lammps.h"
#include "modify.h"
#include "update.h"

#include <gtest/gtest.h>
#include <mpi.h>

#include <string>
#include <vector>

namespace {

using isphdem_test::quiet_instance;
using isphdem_test::run_lines;

// A fix style that exists only in this test: counts its end_of_step calls on each rank.
class FixTestCounter : public LAMMPS_NS::Fix {
public:
  FixTestCounter(LAMMPS_NS::LAMMPS *lmp, int narg, char **arg) : Fix(lmp, narg, arg) {}
  int setmask() override { return LAMMPS_NS::FixConst::END_OF_STEP; }
  void end_of_step() override { ++calls; }
  long calls = 0;
};

LAMMPS_NS::Fix *create_counter(LAMMPS_NS::LAMMPS *lmp, int narg, char **arg) {
  return new FixTestCounter(lmp, narg, arg);
}

TEST(StyleRegistry, RegisteredStyleRunsFromScript) {
  auto *lmp = quiet_instance();
  EXPECT_FALSE(isphdem::has_fix_style(lmp, "test/counter"));
  isphdem::register_fix_style(lmp, "test/counter", &create_counter);
  EXPECT_TRUE(isphdem::has_fix_style(lmp, "test/counter"));
  run_lines(lmp, {"atom_modify map array sort 0 0", "region box block 0 1 0 1 0 1",
                  "create_box 1 box", "mass 1 1.0", "fix c all test/counter", "run 7"});
  int ifix = lmp->modify->find_fix("c");
  ASSERT_GE(ifix, 0);
  auto *fix = dynamic_cast<FixTestCounter *>(lmp->modify->fix[ifix]);
  ASSERT_NE(fix, nullptr);
  EXPECT_EQ(fix->calls, 7);
  long total = 0;
  MPI_Allreduce(&fix->calls, &total, 1, MPI_LONG, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(total, 7L * lmp->comm->nprocs);
  delete lmp;
}

TEST(StyleRegistry, BuiltinStylesStayAvailable) {
  auto *lmp = quiet_instance();
  isphdem::register_styles(lmp);
  EXPECT_TRUE(isphdem::has_fix_style(lmp, "nve/sphere"));
  EXPECT_TRUE(isphdem::has_fix_style(lmp, "rigid"));
  EXPECT_TRUE(isphdem::has_fix_style(lmp, "multisphere"));
  delete lmp;
}

} // namespace
