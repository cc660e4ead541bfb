// Checkpoint of the fluid: one HDF5 file holding a SolverState (fluid_solver.h) and the scene it
// belongs to, so that a restarted run continues bit for bit and a file from another scene is
// refused with what differs. A serial solver is written by one process (a replicated fluid: any
// one rank); a decomposed one by all ranks of its decomposition into the one file (parallel
// HDF5), each rank its owned particles, in the same layout, so that a restart at any rank count,
// serial or decomposed, reads it (isph/PARALLEL.md). The caller makes it atomic (fix
// isph/fluid writes into a fresh folder, then swaps a link).
//
// Layout (rows = particles in the solver's current order):
//   /particles/<field>    every field of Particles (id int64, kind uint8, position N x 3, ...)
//   /medium_porosity, /pressure_gradient, /piezo_head, /hydraulic_gradient   when non-empty
//   /levels               measured level of each level zone
//   /owned_counts         decomposed writers: the rows of each rank, in rank order (rank r's
//                         owned particles follow ranks 0 .. r-1's), so that a restart at the
//                         same rank count gives each rank its rows back, in their order
//   /moving_walls_*       per block first_id, count, added_mass; force per block member (fix
//                         isph/wall); moving_walls_response_<block>, rows: the added-mass
//                         solves' last response (their warm start; absent in older files)
//   attributes on "/": format; scene_real (spacing, h/r0, box lo xyz, box hi xyz) and
//     scene_integer (dimension, periodic xyz, walls xlo..zhi, wall layers), the scene; time;
//     ppe_residual; counters (steps, next_id, wall_reflections, particles_added,
//     particles_removed, ppe_iterations, ppe_converged, host_step = the DEM step,
//     removed_by_walls, set_apart)
#pragma once

#include "isph/fluid_solver.h"
#include "isph/settings.h"

#include <string>

namespace isph {

struct Checkpoint {
  SolverState state;
  long long host_step = 0; // the step of the program driving the fluid (LIGGGHTS' ntimestep)
};

// Writes solver.state() to `path` (overwritten). Throws std::runtime_error naming the path.
// Collective over the decomposition's communicator when the solver is decomposed.
void write_checkpoint(const std::string &path, const FluidSolver &solver, long long host_step);

// Reads a checkpoint written for a scene with these settings. Throws std::invalid_argument
// naming the first setting or field that differs (dimension, spacing, box, walls, a missing
// field) and std::runtime_error when the file cannot be read.
Checkpoint read_checkpoint(const std::string &path, const FluidSettings &settings);

} // namespace isph
