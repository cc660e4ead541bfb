#include "atom_exchange.h"

#include "atom.h"
#include "lammps.h"

#include <cstdio>

#include <algorithm>
#include <numeric>

namespace isphdem {

GroupAtoms gather_group(LAMMPS_NS::LAMMPS *lmp, int groupbit, int subgroup_bit, int excluded_bit) {
  LAMMPS_NS::Atom *atom = lmp->atom;
  constexpr int width = 10; // tag, x, v, radius, density, in subgroup
  std::vector<double> mine;
  for (int i = 0; i < atom->nlocal; ++i) {
    if (!(atom->mask[i] & groupbit)) continue;
    mine.insert(mine.end(), {static_cast<double>(atom->tag[i]), atom->x[i][0], atom->x[i][1],
                             atom->x[i][2], atom->v[i][0], atom->v[i][1], atom->v[i][2],
                             atom->radius ? atom->radius[i] : 0.0,
                             atom->density ? atom->density[i] : 0.0,
                             (atom->mask[i] & subgroup_bit) && !(atom->mask[i] & excluded_bit) ? 1.0 : 0.0});
  }
  int nprocs = 1;
  MPI_Comm_size(lmp->world, &nprocs);
  int count = static_cast<int>(mine.size());
  std::vector<int> counts(nprocs), offsets(nprocs, 0);
  MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, lmp->world);
  std::partial_sum(counts.begin(), counts.end() - 1, offsets.begin() + 1);
  std::vector<double> all(static_cast<std::size_t>(offsets.back() + counts.back()));
  MPI_Allgatherv(mine.data(), count, MPI_DOUBLE, all.data(), counts.data(), offsets.data(),
                 MPI_DOUBLE, lmp->world);

  const std::size_t n = all.size() / width;
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return all[a * width] < all[b * width]; });
  GroupAtoms g;
  g.tag.resize(n);
  g.position.resize(n);
  g.velocity.resize(n);
  g.radius.resize(n);
  g.density.resize(n);
  g.in_subgroup.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double *row = &all[order[k] * width];
    g.tag[k] = static_cast<int>(row[0]);
    g.position[k] = isph::Vec3(row[1], row[2], row[3]);
    g.velocity[k] = isph::Vec3(row[4], row[5], row[6]);
    g.radius[k] = row[7];
    g.density[k] = row[8];
    g.in_subgroup[k] = row[9] != 0.0;
    g.index_of_tag[g.tag[k]] = k;
  }
  return g;
}

void print_to_screen_and_log(LAMMPS_NS::LAMMPS *lmp, const std::string &text) {
  if (lmp->screen) std::fputs(text.c_str(), lmp->screen);
  if (lmp->logfile) std::fputs(text.c_str(), lmp->logfile);
}

} // namespace isphdem
