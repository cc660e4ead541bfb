// Flume instruments read from the fluid after a step, as in the experiments of the paper's
// breakwater (piezometers in the mound, wave gauges on either side, the harbour-side outflow):
// pressure and piezo head at a point, free-surface elevation at a fixed x over the whole width,
// and the water's volume flux through a plane x = const.
#pragma once

#include "isph/fluid_solver.h"
#include "isph/vec3.h"

namespace isph {

// Pressure p = p' + G.x at a point: the Shepard-normalised kernel average
// sum p_j V_j W / sum V_j W over the fluid and wall particles within r_e (on a wall face it
// averages the water's and the wall particles' extended pressures). 0 where no particle reaches.
double pressure_at(const FluidSolver &solver, const Vec3 &point);

// Piezo head Eq. (56) at a point: Delta H = p / (rho_f |g|) + z - head_datum, with p from
// pressure_at and z the height along -g. 0 without gravity.
double piezo_head_at(const FluidSolver &solver, const Vec3 &point);

// Free-surface elevation at x (a wave gauge across the whole width): along the vertical line at
// x (in 3-d one line per lattice site across the width, y = lo + (k + 1/2) r0, averaged), the
// highest height where the kernel concentration of water and walls,
// C = sum_j V_j W / C_lattice (V_j = m_j / (eps_j rho_f) for water, so the pores of a porous zone
// count as filled; r0^d for a wall particle), reaches 1/2, searched downwards in steps of r0/8.
// Walls count up to the top of the water near the line (r0/2 above its highest particle), so a
// side wall or a body piercing the surface is not read as water. On a lattice this is half a
// spacing above the top row's centres, also next to a side wall; the floor's walls make a film
// read its own thickness; over a submerged obstacle it reads the water above it. The box's floor
// where a line meets no water. Needs gravity along -y (2-d) or -z (3-d).
double surface_elevation(const FluidSolver &solver, double x);

// Volume flux of water through the plane x = const, along +x, over the whole cross-section:
// sum over the water particles within half a spacing of the plane of (m_j / rho_f) u_j,x / r0,
// u_j = v_D,j / eps_j the intrinsic velocity (so in a porous zone this is the Darcy flux). Volume
// per time in 3-d, area per time (per unit depth) in 2-d.
double volume_flux(const FluidSolver &solver, double x);

} // namespace isph
