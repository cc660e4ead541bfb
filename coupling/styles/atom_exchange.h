// The atoms of a LIGGGHTS group as the replicated fluid needs them: gathered from every rank and
// sorted by atom ID, so that every rank hands the solver the same list in the same order (the
// fluid's answer then does not depend on the decomposition). Until the fluid is decomposed over
// ranks (DESIGN.md, "Parallel"), this is the coupling's communication.
#pragma once

#include "isph/vec3.h"

#include <mpi.h>

#include <string>

#include <unordered_map>
#include <vector>

namespace LAMMPS_NS {
class LAMMPS;
}

namespace isphdem {

struct GroupAtoms {
  std::vector<int> tag;
  std::vector<isph::Vec3> position, velocity;
  std::vector<double> radius;
  std::vector<double> density;        // atom->density (0 where the style has none)
  std::vector<bool> in_subgroup;      // in `subgroup_bit` and not in `excluded_bit` (gather_group)
  std::unordered_map<int, std::size_t> index_of_tag; // tag -> place in the lists

  std::size_t size() const { return tag.size(); }
};

// Collective over the LAMMPS world: every rank gets all atoms of the group (mask bit groupbit),
// each flagged in_subgroup when its mask also has a bit of subgroup_bit and none of excluded_bit.
GroupAtoms gather_group(LAMMPS_NS::LAMMPS *lmp, int groupbit, int subgroup_bit = 0,
                        int excluded_bit = 0);

// Text to the screen and the log file of this rank (callers print on rank 0).
void print_to_screen_and_log(LAMMPS_NS::LAMMPS *lmp, const std::string &text);

} // namespace isphdem
