// The one place where isphdem's styles enter LIGGGHTS's style table.
//
// Access to the private member Modify::fix_map: C++17 [temp.explicit]/14 says the usual access
// checking rules do not apply to names used to specify an explicit instantiation. So an explicit
// instantiation of a class template may name &Modify::fix_map as a template argument, and a
// friend function defined in that template hands the pointer-to-member out. Nothing is cast,
// nothing is copied out of LIGGGHTS, and the table is used exactly as Modify uses it itself.
#include "style_registry.h"

#include "fix_isph_fluid.h"
#include "fix_isph_porous.h"
#include "fix_isph_wall.h"
#include "fix_terzaghi_density.h"

#include "comm.h"
#include "error.h"
#include "fix_multisphere.h"
#include "fix_multisphere_break.h"
#include "lammps.h"
#include "modify.h"

#include <map>

namespace isphdem {
namespace {

using FixMap = std::map<std::string, FixCreator>;
using FixMapMember = FixMap *LAMMPS_NS::Modify::*;

FixMapMember modify_fix_map(); // defined by the friend in FixMapAccess below

template <FixMapMember member> struct FixMapAccess {
  friend FixMapMember modify_fix_map() { return member; }
};
template struct FixMapAccess<&LAMMPS_NS::Modify::fix_map>;

FixMap &fix_map_of(LAMMPS_NS::LAMMPS *lmp) { return *(lmp->modify->*modify_fix_map()); }

template <class T> LAMMPS_NS::Fix *create(LAMMPS_NS::LAMMPS *lmp, int narg, char **arg) {
  return new T(lmp, narg, arg);
}

// fix multisphere in LIGGGHTS-PUBLIC 3.8 loses every body that reaches a sub-domain boundary
// when run on more than one rank (checked on these machines, see DESIGN.md). Refuse it there.
template <class T>
LAMMPS_NS::Fix *create_serial_multisphere(LAMMPS_NS::LAMMPS *lmp, int narg, char **arg) {
  if (lmp->comm->nprocs > 1) {
    lmp->error->all(FLERR,
                    "isphdem: fix multisphere refused on more than one MPI rank: LIGGGHTS-PUBLIC "
                    "3.8 loses every body that reaches a sub-domain boundary in parallel. Run it "
                    "on 1 rank, or build the clump with 'fix ID group rigid single' instead");
  }
  return new T(lmp, narg, arg);
}

} // namespace

void register_fix_style(LAMMPS_NS::LAMMPS *lmp, const std::string &name, FixCreator creator) {
  fix_map_of(lmp)[name] = creator;
}

bool has_fix_style(LAMMPS_NS::LAMMPS *lmp, const std::string &name) {
  return fix_map_of(lmp).count(name) > 0;
}

void register_styles(LAMMPS_NS::LAMMPS *lmp) {
  // style name <-> file <-> class, one line each.
  register_fix_style(lmp, "isph/fluid", &create<FixIsphFluid>);   // styles/fix_isph_fluid.{h,cpp}
  register_fix_style(lmp, "isph/porous", &create<FixIsphPorous>); // styles/fix_isph_porous.{h,cpp}
  register_fix_style(lmp, "isph/wall", &create<FixIsphWall>);     // styles/fix_isph_wall.{h,cpp}
  register_fix_style(lmp, "terzaghi/density", &create<FixTerzaghiDensity>); // styles/fix_terzaghi_density.{h,cpp}

  register_fix_style(lmp, "multisphere", &create_serial_multisphere<LAMMPS_NS::FixMultisphere>);
  register_fix_style(lmp, "multisphere/nointegration",
                     &create_serial_multisphere<LAMMPS_NS::FixMultisphere>);
  register_fix_style(lmp, "multisphere/break",
                     &create_serial_multisphere<LAMMPS_NS::FixMultisphereBreak>);
}

} // namespace isphdem
