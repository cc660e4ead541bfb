#include "fluid_coupler.h"

#include "fix_isph_fluid.h"

#include "error.h"
#include "lammps.h"
#include "modify.h"

#include <cstring>

using namespace LAMMPS_NS;

namespace isphdem {

FixIsphFluid *find_fluid(LAMMPS *lmp, const std::string &id, const char *style) {
  Modify *modify = lmp->modify;
  FixIsphFluid *found = nullptr;
  int count = 0;
  for (int f = 0; f < modify->nfix; ++f) {
    if (std::strcmp(modify->fix[f]->style, "isph/fluid") != 0) continue;
    if (!id.empty() && id != modify->fix[f]->id) continue;
    found = static_cast<FixIsphFluid *>(modify->fix[f]);
    ++count;
  }
  const std::string prefix = std::string("fix ") + style + ": ";
  if (count == 0)
    lmp->error->all(FLERR, (prefix + (id.empty() ? "needs a fix isph/fluid defined before the run"
                                                 : "no fix isph/fluid with ID '" + id + "'"))
                               .c_str());
  if (count > 1)
    lmp->error->all(FLERR, (prefix + "several fix isph/fluid: name one with 'fluid ID'").c_str());
  return found;
}

FixIsphFluid *join_fluid(LAMMPS *lmp, const std::string &id, const char *style,
                         FluidCoupler *coupler, std::string *joined_id) {
  FixIsphFluid *fluid = find_fluid(lmp, id, style);
  fluid->add_coupler(coupler);
  *joined_id = fluid->id;
  return fluid;
}

void leave_fluid(LAMMPS *lmp, FixIsphFluid *fluid, const std::string &joined_id,
                 FluidCoupler *coupler) {
  if (!fluid || joined_id.empty()) return;
  const int f = lmp->modify->find_fix(joined_id.c_str());
  if (f >= 0 && lmp->modify->fix[f] == static_cast<Fix *>(fluid)) fluid->remove_coupler(coupler);
}

} // namespace isphdem
