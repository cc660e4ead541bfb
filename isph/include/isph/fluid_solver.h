// The stabilized ISPH solver of the unified equations (paper Eq. (22)-(31)), one fluid step at a
// time. With no porous effect in the scene, porosity is 1 everywhere and the step reduces to
// incompressible Navier-Stokes with a free surface.
#pragma once

#include "isph/decomposition.h"
#include "isph/distributed_solver.h"
#include "isph/kernel.h"
#include "isph/neighbours.h"
#include "isph/operators.h"
#include "isph/particles.h"
#include "isph/pressure_solver.h"
#include "isph/settings.h"
#include "isph/solid_phase.h"

#include <functional>
#include <memory>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

namespace isph {

struct StepReport {
  SolveReport ppe;
  std::size_t ppe_unknowns = 0;
  std::size_t free_surface_particles = 0;
  std::size_t pinned = 0;           // floating PPE groups (no free surface): lowest p set to 0
  long wall_reflections = 0;        // particles reflected at a wall face since the start
  long set_apart = 0;               // water particles set apart from a too close one since the start
  long porous_surface_kept_interior = 0; // this step: porous-zone surface flags with no link to open water, lifted (porous_surface connected)
  double dt_limit_cfl = 0.0;     // 0.25 h / v_max (cfl from the settings)
  double dt_limit_viscous = 0.0; // 0.125 h^2 / nu
};

struct Diagnostics {
  std::size_t fluid_particles = 0;
  double volume = 0.0;         // water volume, see FluidSolver::diagnostics
  double kinetic_energy = 0.0; // sum 1/2 m |v_f|^2 (intrinsic velocity)
  double max_speed = 0.0;      // max |v_f|
  double density_error = 0.0;  // max |<rho_hat> / (eps rho_f) - 1| where the support is complete
};

// The unresolved coupling with moving grains (DEM spheres), Eq. (9)-(12) and (38)-(45).
enum class GrainExchange {
  // Default: the resistance each water particle feels, m_i K_i u_i (Eq. (9)), is handed to the
  // grains in its kernel support in proportion to V_s W; the two sum to zero to round-off.
  pairwise,
  // The paper: each grain's drag from Eq. (43)-(45) with the fluid velocity and porosity
  // interpolated at the grain, independent of the fluid side.
  paper,
};

struct GrainOptions {
  GrainExchange exchange = GrainExchange::pairwise;
  double porosity_floor = 0.0; // lower bound of eps at water particles and at grains (paper: 0.493)
  // Factor c on the grains' solid fraction in Eq. (32), eps = 1 - c sum_k V_sk W: below 1 where
  // the packed spheres lie denser than the rubble they stand for, so that their mean porosity is
  // the rubble's and a loosening of the packing is still felt (a floor above the packing's mean
  // hides it). The fixed zones' solids keep c = 1.
  double solid_scale = 1.0;
  // The porosity's rate d(eps)/dt of the grains' motion in the PPE source, with the grains'
  // response to the new pressure implicit (FluidSolver::add_porosity_rate). Off: the porosity
  // is taken as steady within a fluid step, as the paper's Eq. (3), div v_D = 0, does.
  bool porosity_rate = false;
};

// What the water does to each grain in the last step (index = grain index of set_grains).
struct GrainCoupling {
  std::vector<double> porosity;        // eps_s, Eq. (45) (1 where no water reaches the grain)
  std::vector<double> packing_porosity; // eps_s of Eq. (45) before the floor of GrainOptions
                                        // (the paper's Fig. 10 against Fig. 11)
  std::vector<Vec3> drag;              // f_d, Eq. (43)-(44) or its pairwise form
  std::vector<Vec3> buoyancy;          // -grad p V_s, Eq. (38)
  std::vector<Vec3> fluid_velocity;    // intrinsic water velocity at the grain (kernel average)
  std::vector<Vec3> hydraulic_gradient; // i_s, Eq. (58): kernel average of Eq. (57)
  std::vector<double> piezo_head;       // Delta H of Eq. (56), kernel average at the grain
  Vec3 total_drag, total_buoyancy;
  Vec3 reaction;  // force of the grains on the water, -sum_i m_i K_i u_i (grain share)
};

// Time spent per stage (seconds, accumulated since construction).
// How many times the code of each optional effect ran: the promise that a scene pays only for
// the effects it names (a fluid-only scene shows zeros throughout).
struct EffectRuns {
  long porosity = 0;      // Eq. (32) from the solids
  long resistance = 0;    // steps with the porous resistance Eq. (6)-(12) in the predictor
  long piezo_head = 0;    // Eq. (56)-(57)
  long grains = 0;        // the unresolved coupling, Eq. (38)-(45)
  long porosity_rate = 0; // the moving grains' d(eps)/dt in the PPE (GrainOptions::porosity_rate)
  long moving_walls = 0;  // the resolved coupling: added mass, wall forces
  long turbulence = 0;    // the Smagorinsky eddy viscosity of Eq. (5)
  long level_control = 0; // level zones
};

struct StageTimes {
  double neighbours = 0.0, density = 0.0, predictor = 0.0, assembly = 0.0, solve = 0.0,
         corrector = 0.0;
  double added_mass = 0.0; // the moving walls' added-mass solves (estimate_added_mass)
  double porosity = 0.0;   // Eq. (32) from the solids and the grains' pairs (compute_porosity)
  // Decomposed runs: the ghost exchanges, migration and reductions, waits for slower ranks
  // included; spent inside the stages above (not the PPE backends' own communication).
  double halo = 0.0;
};

// Everything a fluid step reads from the steps before it: the particles in their current order
// (the order of the SPH sums, so a restarted run repeats them bit for bit), the pressure that
// warm-starts the PPE, the porosity the smoothing lengths follow, the counters (time, steps,
// next particle ID, level-control and safeguard counts) and the per-particle outputs of
// the last step. The checkpoint file (isph/checkpoint.h) holds one of these.
struct SolverState {
  Particles particles;
  double time = 0.0;
  long steps = 0;
  std::int64_t next_id = 0;
  long wall_reflections = 0;
  long set_apart = 0;                     // particles set apart by keep_pairs_apart
  long particles_added = 0, particles_removed = 0;
  std::vector<double> levels;             // measured level of each level zone
  std::vector<double> medium_porosity;    // porous scenes: the medium's porosity per particle
  std::vector<Vec3> pressure_gradient;    // porous scenes: <grad p> of the last corrector
  std::vector<double> piezo_head;         // porous scenes: Eq. (56) of the last step
  std::vector<Vec3> hydraulic_gradient;   // porous scenes: Eq. (57) of the last step
  SolveReport last_ppe;                   // for the thermo output of the first restarted step
  // Moving walls (fix isph/wall), one entry per block in the order they were added: the IDs of
  // its particles (first_id, first_id + 1, ...), the last step's pressure force on each, its
  // added mass, the last added-mass estimate's response dp (per axis) of each particle of this
  // state, in its order (0 where the estimate had no PPE row; the next estimate's warm start);
  // and the water removed where the blocks were placed.
  struct MovingWalls {
    std::int64_t first_id = 0;
    std::vector<Vec3> force;
    Vec3 added_mass;
    std::vector<Vec3> response;
  };
  std::vector<MovingWalls> moving_walls;
  long removed_by_walls = 0;
  // A decomposed solver's state is its rank's part: the owned particles (and their per-particle
  // fields), with the counters and levels of the whole fluid; owned_counts lists every rank's
  // owned count in rank order (empty for a serial solver). A checkpoint file holds the ranks'
  // parts end to end, in rank order.
  std::vector<std::int64_t> owned_counts;
};

class FluidSolver {
public:
  // Validates the settings; throws std::invalid_argument naming the bad setting.
  explicit FluidSolver(FluidSettings settings);

  const FluidSettings &settings() const { return settings_; }
  const CubicSplineKernel &kernel() const { return kernel_; }

  // --- Running over MPI ranks (isph/PARALLEL.md) ---
  // From now on the fluid is decomposed: each rank keeps the particles of the scene that it owns
  // (Decomposition::owns), and every step migrates them, builds the ghost layer within the
  // kernel support and solves the PPE over global rows with the distributed backend of
  // settings().ppe_solver. Call on every rank after the scene is built (fill, walls, solids),
  // identically on all, before the first step (or right after restore()). Without it the solver is serial: every rank
  // that runs one holds and computes the whole fluid. Fixed porous zones (add_porous_zone) and
  // the grains (set_grains, the same set on every rank) stay on every rank; moving walls
  // (add_moving_walls, before this call) are split with the water, and move_walls takes the
  // whole block on every rank. Collective. Throws std::invalid_argument, on all ranks, for a
  // 2-d fluid split along z or a PPE solver with no distributed backend.
  void decompose(Decomposition decomposition);
  bool decomposed() const { return decomposition_ != nullptr; }
  const Decomposition *decomposition() const { return decomposition_.get(); }
  // The particles of this rank: [0, owned()) of particles(); ghosts (decomposed runs, after a
  // step or update_neighbours_and_density()) follow them. All particles in a serial run.
  std::size_t owned() const {
    return decomposition_ && decomposition_->has_ghosts() ? decomposition_->n_owned() : particles_.size();
  }

  // Fills the lattice sites lo + (k + 1/2) r0 of the box for which inside(x) holds with fluid
  // particles at rest. Returns how many were added.
  std::size_t fill(const std::function<bool(const Vec3 &)> &inside);
  // Adds the wall layers outside the box faces the settings ask for. Returns the count.
  std::size_t build_walls();
  // Turns lattice sites inside the box where solid(x) holds into wall particles (obstacles),
  // removing any fluid there. Returns the count. The solver keeps solid (a copy) to hold the
  // water out of the obstacle at every position update: it must stay valid for the run.
  std::size_t add_solid(const std::function<bool(const Vec3 &)> &solid);

  // Adds a fixed porous zone: solid points with V_s = (1 - porosity) r0^d and diameter d50 on
  // the lattice sites where inside(x) holds (Eq. (32) then smooths the zone's edge). Call
  // before the first step; fluid filled into the zone gets the apparent mass eps rho r0^d.
  std::size_t add_porous_zone(const std::function<bool(const Vec3 &)> &inside, double porosity,
                              double d50);
  bool porous() const { return !solids_.empty(); }
  const SolidPhase &solids() const { return solids_; }

  // --- Coupling with a DEM (called between steps by the coupling fixes) ---
  // The grains of the unresolved coupling: positions, volumes V_s, diameters d_s and velocities
  // v_s; replaces the previous set. Eq. (32) counts them with the fixed zones, Eq. (9)-(12) give
  // the resistance, and after each step grain_coupling() holds the forces on them. Decomposed:
  // every rank passes all grains, and every rank gets the forces on all of them.
  void set_grains(SolidPhase grains, const GrainOptions &options);
  bool has_grains() const { return !grains_.empty(); }
  const GrainCoupling &grain_coupling() const { return grain_coupling_; }

  // Moving wall particles (resolved coupling, a caisson): adds `positions.size()` particles of
  // kind moving_wall, removing water closer than r0/2 to any of them (reported in
  // *removed). Returns the block's handle. Call before the first step. On a restored solver
  // (restore()) the blocks of the state are handed out instead, in the order they were added.
  std::size_t add_moving_walls(const std::vector<Vec3> &positions, std::size_t *removed = nullptr);
  // Imposes the block's positions, velocities and accelerations for the next step.
  void move_walls(std::size_t block, const std::vector<Vec3> &positions,
                  const std::vector<Vec3> &velocities, const std::vector<Vec3> &accelerations);
  // Pressure force of the water on each particle of the block in the last step: the reaction of
  // the wall terms of the pressure gradient Eq. (29) on the water, the SPH form of Eq. (52).
  const std::vector<Vec3> &wall_forces(std::size_t block) const { return wall_blocks_[block].force; }
  bool has_moving_walls() const { return !wall_blocks_.empty(); }
  // The block's added mass in the last step, per axis: -dF_a / da_a, the change of its pressure
  // force with its acceleration a_w (the same for all its particles), from the step's own PPE.
  Vec3 wall_added_mass(std::size_t block) const { return wall_blocks_[block].added_mass; }

  // Water level of each level-control zone after the last step (settings().levels order), and
  // the particles the zones added and removed since the start.
  const std::vector<double> &levels() const { return levels_; }
  long particles_added() const { return particles_added_; }
  long particles_removed() const { return particles_removed_; }

  // Piezo head Eq. (56) and hydraulic gradient Eq. (57) of each particle, from the last step
  // (computed when the scene is porous or compute_head() is called).
  const std::vector<double> &piezo_head() const { return piezo_head_; }
  const std::vector<Vec3> &hydraulic_gradient() const { return hydraulic_gradient_; }
  // Smagorinsky eddy viscosity nu_T of Eq. (5) of each particle from the last predictor (empty
  // without turbulence).
  const std::vector<double> &eddy_viscosity() const { return eddy_viscosity_; }
  void compute_head();

  // Advances the fluid by dt: neighbours, density, predictor Eq. (23), free surface, PPE
  // Eq. (31), corrector Eq. (24), position update Eq. (30).
  StepReport step(double dt);

  Particles &particles() { return particles_; }
  const Particles &particles() const { return particles_; }
  const NeighbourList &neighbours() const { return neighbours_; }
  // Sums and maxima over all ranks in a decomposed run (collective there).
  Diagnostics diagnostics() const;
  StageTimes stage_times() const {
    StageTimes t = times_;
    if (decomposition_) t.halo = decomposition_->communication_seconds();
    return t;
  }
  const EffectRuns &effect_runs() const { return effect_runs_; }
  double time() const { return time_; }
  long steps() const { return steps_; }
  const StepReport &last_step() const { return last_; }

  // The axis along -g, or -1 when gravity is not along an axis of the box (or points up).
  int up_axis() const;
  double level_damping(const Vec3 &r) const; // the sponge rate c of the level zones at r (1/time)

  // Rebuilds neighbour lists and densities at the current positions (for tests and output).
  void update_neighbours_and_density();

  // --- Checkpoint and restart ---
  // A copy of the state (see SolverState). Decomposed: this rank's part (collective).
  SolverState state() const;
  // Replaces this solver's particles and counters by a state saved from the same scene: this
  // solver was built from the same input (fill, walls, solids, zones), so the state must hold
  // the same wall particles and as many fluid particles as this fill plus those the level zones
  // added minus those they removed. Throws std::invalid_argument naming what differs. The
  // solver counts as prepared afterwards (masses are the state's, not recomputed).
  // Decomposed runs: restore the whole state (every rank reads the whole file: a checkpoint of
  // any rank count, or a serial one), then decompose(): each rank keeps its part. With the
  // rank count of the writer (state.owned_counts) a rank keeps the rows that rank wrote, in
  // their order, so the run continues bit for bit; otherwise the particles it owns (to
  // round-off, as any two rank counts).
  void restore(SolverState state);
  // After restore() (and decompose()): neighbour lists at the restored positions for the
  // diagnostics, without recomputing the porosity, density or free surface the next step
  // starts from. Decomposed: migrates first (the next step's migration is then a no-op) and
  // builds the ghost layer; collective.
  void rebuild_neighbours();
  bool restored() const { return restored_; }

private:
  template <class State, class Solver, class F> static void pair_state(State &st, Solver &solver, F &&f);
  Neighbourhood neighbourhood() const;
  double operator_density(std::size_t j) const;
  template <class Visit> void for_each_site(Visit &&visit) const;
  std::size_t site_total() const;
  std::size_t site_of(const Vec3 &x) const;
  void prepare();
  void compute_porosity();
  void sort_by_cell();
  void build_neighbours();
  void compute_density();
  void detect_free_surface();
  void mark_unsaturated();
  void keep_connected_porous_surface();
  void mark_small_clusters_across_ranks(std::size_t smallest);
  std::vector<std::int64_t> clusters_linked(const std::vector<std::int64_t> &key) const;
  void predict(double dt);
  template <class WallValue> void compute_eddy_viscosity(const Neighbourhood &nb, WallValue wall_value);
  void extrapolate_wall_velocity(const Neighbourhood &nb);
  void assemble_ppe(double dt);
  void add_porosity_rate();
  template <class Column>
  void merge_rate_entries(std::int64_t first_row, std::vector<int> &row_start, std::vector<Column> &column,
                          std::vector<double> &value) const;
  void number_unknowns_across_ranks(const std::vector<std::uint8_t> &unknown,
                                    const std::vector<std::uint8_t> &anchored);
  void remove_floating_means(std::vector<double> &rhs) const;
  void pin_floating_minima(std::vector<double> &x) const;
  void exchange_particles();
  void refuse_if_decomposed(const char *what) const;
  void correct(double dt);
  void shift(double dt);
  Vec3 wall_pressure_gradient_extension(std::size_t wall) const;
  void locate_moving_walls();
  std::int64_t wall_block_of_id(std::int64_t id, std::size_t *member = nullptr) const;
  std::vector<std::int64_t> moving_wall_block_of() const;
  void couple_grains();
  void sum_wall_forces(double dt);
  void estimate_added_mass(double dt);
  // p_w - p_i for fluid particle i and wall particle j, r = x_j - x_i (top of fluid_solver.cpp).
  double wall_extension(std::size_t i, std::size_t j, const Vec3 &r, double dt) const;
  void keep_off_moving_walls(double dt);
  bool inside_obstacle(const Vec3 &r) const;
  void keep_out_of_obstacle(const Neighbourhood &nb, std::size_t i, Vec3 &v);
  void keep_pairs_apart();
  bool compressed(std::size_t i) const;
  Vec3 reflect_at_box_walls(Vec3 r, Vec3 &v);
  bool variable_smoothing() const;
  double own_W(std::size_t i, double r) const;
  void compute_smoothing();
  double search_radius() const;
  void build_ghost_layer();
  double measure_level(const LevelZone &zone, std::vector<std::size_t> *members) const;
  void control_levels();
  void keep_particles(const std::vector<std::uint32_t> &keep);
  // f(field, k) for each per-particle output of the last step that must follow the particles
  // when they are added, removed or reordered: k = 0 piezo head, 1 hydraulic gradient,
  // 2 pressure gradient, 3 eddy viscosity.
  template <class F> void each_step_output(F &&f) {
    f(piezo_head_, 0);
    f(hydraulic_gradient_, 1);
    f(pressure_gradient_, 2);
    f(eddy_viscosity_, 3);
  }

  FluidSettings settings_;
  CubicSplineKernel kernel_;
  Particles particles_;
  NeighbourList neighbours_;
  std::unique_ptr<PressureSolver> pressure_solver_;
  double lattice_sum_ = 1.0; // bulk summation density / rho on a perfect lattice
  double lattice_moment_ = 1.0; // lattice_gradient_moment: B = M I on a perfect lattice
  double surface_gradient_ = 0.0; // lattice_surface_gradient: |grad C| on a lattice's top row
  int lattice_neighbours_ = 0; // neighbours of a site of a perfect lattice
  double eta2_ = 0.0;
  Vec3 grid_lo_, grid_hi_;
  std::int64_t next_id_ = 0;
  std::size_t pinned_ = 0;
  long wall_reflections_ = 0;
  long set_apart_ = 0;
  double time_ = 0.0;
  long steps_ = 0;

  // Work arrays of one step.
  std::vector<Vec3> predicted_velocity_, shift_, pair_kick_;
  std::vector<double> beta_;
  std::vector<Vec3> wall_velocity_;    // no-slip velocity of wall particles in the viscous terms
  std::vector<double> eddy_viscosity_; // nu_T of Eq. (5) (Smagorinsky), when turbulence is on
  double max_eddy_viscosity_ = 0.0;
  std::vector<double> medium_porosity_; // Eq. (32) at each particle, walls: their water's (porous scenes)
  SolidPhase solids_; // fixed zones' points, then the grains (rebuilt by set_grains)
  std::size_t zone_points_ = 0; // solids_[0, zone_points_) are the fixed zones
  PointBins solid_bins_;
  double solid_radius_ = 0.0; // search radius solid_bins_ was built with
  SolidPhase grains_;
  GrainOptions grain_options_;
  GrainCoupling grain_coupling_;
  std::vector<double> resistance_;      // K_i of Eq. (9) used in the last step (grain scenes)
  std::vector<double> solid_weight_;    // sum_k V_sk W_ik over all solids
  std::vector<Vec3> solid_velocity_;    // v_s seen by water particle i: V_s W-weighted mean
  std::vector<double> packing_porosity_; // Eq. (32) with solid_scale, before any floor
  // The (solid, W_ik) pairs that compute_porosity found for each water particle i, in its visit
  // order: couple_grains, at the same positions later in the step, reads them instead of
  // searching again (grain scenes). Each thread's block of particles has its own buffer.
  struct SolidPair {
    std::uint32_t solid;
    double W;
  };
  std::vector<std::vector<SolidPair>> solid_pairs_;
  std::vector<std::uint32_t> solid_pairs_thread_;
  std::vector<std::size_t> solid_pairs_begin_, solid_pairs_end_;
  long solid_pairs_step_ = -1; // steps_ when they were found (-1: none)
  std::vector<std::uint8_t> floored_;    // porosity_rate: Eq. (32) below the floor at i
  std::vector<Vec3> solid_flux_;         // porosity_rate: (1 - eps_i) v_si
  struct RateEntry {
    int row;     // PPE row of water particle i
    Vec3 rate;   // g_ik = d eps_i / d v_k
    double weight; // V_sk W_ik: the row's share in making sum_i V_i g_ik zero
  };
  std::vector<std::vector<RateEntry>> rate_rows_; // per grain (add_porosity_rate)
  std::vector<std::vector<std::pair<std::int64_t, double>>> rate_entries_; // per PPE row: the Schur term's
                                                                          // (global column, value)
  std::vector<Vec3> pressure_gradient_; // <grad p>_i of the corrector (grain scenes)
  static constexpr std::size_t no_particle = static_cast<std::size_t>(-1);
  struct WallBlock {
    std::int64_t first_id = 0;
    std::vector<std::size_t> index; // particle index of each block member (after sorting;
                                    // decomposed: no_particle where another rank owns it)
    std::vector<Vec3> force;
    Vec3 added_mass;
    std::unordered_map<std::int64_t, Vec3> response; // the added-mass solves' dp, a warm start
  };
  static constexpr double added_mass_tolerance = 1e-6; // see estimate_added_mass
  std::vector<WallBlock> wall_blocks_;
  std::vector<double> levels_;
  std::vector<double> smoothing_; // h_i of each particle (porous scenes, smoothing_follows_volume)
  long particles_added_ = 0, particles_removed_ = 0;
  bool solids_moved_ = false; // solid_bins_ must be rebuilt
  bool prepared_ = false;
  bool added_mass_estimated_ = false; // this run's first step estimates it whatever the cadence
  bool restored_ = false;
  long removed_by_walls_ = 0;    // water removed where moving walls were placed
  std::vector<std::int64_t> restored_counts_; // the restored state's owned_counts (decompose)
  std::size_t walls_claimed_ = 0; // restored blocks handed out by add_moving_walls
  std::vector<double> piezo_head_;
  std::vector<Vec3> hydraulic_gradient_;
  std::vector<std::uint8_t> active_; // fluid flags handed to the neighbour search
  std::vector<std::uint8_t> unsaturated_; // sparse covered water in a porous zone (detect_free_surface)
  std::vector<std::uint8_t> porous_candidate_; // porous-zone surface by the density test alone (detect_free_surface)
  long porous_surface_kept_interior_ = 0; // such particles kept interior this step (keep_connected_porous_surface)
  std::vector<std::function<bool(const Vec3 &)>> solid_obstacles_; // add_solid's regions (keep_out_of_obstacle)
  std::vector<int> ppe_row_; // PPE row of each particle, -1 for none
  std::vector<std::size_t> ppe_particle_;
  std::vector<std::vector<int>> floating_; // PPE rows of each group with no free surface
  CsrMatrix ppe_matrix_;
  std::vector<double> ppe_rhs_, ppe_solution_;
  // Decomposed runs: the ranks' layout, the PPE over global rows.
  std::unique_ptr<Decomposition> decomposition_;
  std::unique_ptr<DistributedPressureSolver> distributed_solver_;
  DistributedCsrMatrix distributed_matrix_;
  std::vector<std::int64_t> ppe_global_;  // global row of each column of ppe_matrix_
  std::int64_t ppe_first_row_ = 0;        // global row of this rank's first unknown
  std::size_t ppe_global_rows_ = 0;       // unknowns on all ranks
  StepReport last_;
  mutable Diagnostics diagnostics_; // of step diagnostics_step_
  mutable long diagnostics_step_ = -1;
  StageTimes times_;
  EffectRuns effect_runs_;
};

} // namespace isph
