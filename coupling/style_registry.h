// Registration of isphdem's LIGGGHTS styles.
//
// LIGGGHTS 3.8 keeps its fix-style table (Modify::fix_map) private, so a program linking the
// library cannot add styles the usual way. style_registry.cpp reaches the table through a
// standard-conforming pointer-to-member (see the comment there) and inserts our creators before
// the input script is read, so `fix ID group isph/fluid ...` works like a built-in style.
#pragma once

#include <string>

namespace LAMMPS_NS {
class LAMMPS;
class Fix;
} // namespace LAMMPS_NS

namespace isphdem {

using FixCreator = LAMMPS_NS::Fix *(*)(LAMMPS_NS::LAMMPS *, int, char **);

// Adds (or replaces) the fix style `name` in this LAMMPS instance's style table.
void register_fix_style(LAMMPS_NS::LAMMPS *lmp, const std::string &name, FixCreator creator);

// True when this instance's style table knows `name`.
bool has_fix_style(LAMMPS_NS::LAMMPS *lmp, const std::string &name);

// Every isphdem style, plus the guard that refuses `fix multisphere` on more than one rank.
void register_styles(LAMMPS_NS::LAMMPS *lmp);

} // namespace isphdem
