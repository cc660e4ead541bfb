// fix ID group isph/fluid keyword value ...
//
// The fluid of a scene: owns an isph::FluidSolver and advances it one fluid step every N DEM
// steps (dt_ISPH = N dt_DEM). The fluid domain is the LIGGGHTS simulation box (its periodic
// axes are the fluid's), walls are layers of wall particles outside the box faces named by
// `wall`, and water fills the LIGGGHTS regions named by `fill`. Keywords, defaults and units
// are in keyword_table() (fix_isph_fluid.cpp) and the README's reference section.
#pragma once

#include "fix.h"
#include "fluid_coupler.h"

#include "isph/vec3.h"

#include <chrono>
#include <memory>
#include <utility>
#include <string>
#include <vector>

namespace isph {
class FluidSolver;
class OutputWriter;
struct FluidSettings;
} // namespace isph

namespace isphdem {

class FixIsphFluid : public LAMMPS_NS::Fix {
public:
  FixIsphFluid(LAMMPS_NS::LAMMPS *lmp, int narg, char **arg);
  ~FixIsphFluid() override;

  int setmask() override;
  void init() override;
  void setup(int vflag) override;
  void end_of_step() override;
  void post_run() override;
  double compute_vector(int n) override;

  isph::FluidSolver &solver() { return *solver_; }
  // Couplers (isph/porous, isph/wall) register in their init() and leave in their destructor.
  void add_coupler(FluidCoupler *coupler);
  void remove_coupler(FluidCoupler *coupler);
  int every() const { return every_; }

  // One row per keyword: name, value form, default, meaning (used for parsing errors and docs).
  struct KeywordDoc {
    const char *name, *form, *default_value, *meaning;
  };
  static const std::vector<KeywordDoc> &keyword_table();

private:
  void parse(int narg, char **arg, isph::FluidSettings &settings);
  void build_fluid(const isph::FluidSettings &settings);
  void report_settings();
  void choose_parallel_mode();
  void open_output();
  void write_output();
  void check_time_step();
  void check_ppe();
  void write_checkpoint();
  void read_checkpoint();
  std::string last_checkpoint_note() const;
  void utils_print(const std::string &text);
  void fail_one(const std::string &message);
  std::pair<double, double> progress();
  void print_progress();

  std::unique_ptr<isph::FluidSolver> solver_;
  std::vector<FluidCoupler *> couplers_;
  std::unique_ptr<isph::OutputWriter> output_;
  int every_ = 1;
  int output_every_ = 0;      // in fluid steps; 0: no output
  std::string output_path_ = "isph_output";
  std::vector<std::string> fill_regions_, solid_regions_;
  // Flume instruments (isph/probes.h), in the order of the script: each adds its columns to
  // the thermo globals after g_count, and to the CSV of 'probe_output'.
  struct Sensor {
    enum class Type { probe, piezometer, wave_gauge, outflow } type;
    isph::Vec3 point; // the point (probe, piezometer) or x in point.x (wave gauge, outflow)
  };
  std::vector<Sensor> sensors_;
  std::vector<std::string> sensor_columns_; // column names, the level zones' levels last
  std::vector<double> sensor_values_;       // of fluid step sensor_step_
  long sensor_step_ = -1;
  int probe_every_ = 0;                     // CSV row every N fluid steps; 0: no file
  std::string probe_file_;
  const std::vector<double> &sensor_values();
  void start_probe_file();
  void write_probe_header();
  void write_probe_row();
  int progress_every_ = 0;      // print a progress line every N fluid steps; 0: none
  int checkpoint_every_ = 0;    // in fluid steps; 0: no checkpoints
  std::string checkpoint_path_; // the link to the last complete checkpoint folder
  std::string last_checkpoint_; // its folder, once one is written (or read)
  std::string restart_path_;    // checkpoint to start from ('restart')
  struct PorousZone {
    std::string region;
    double porosity, d50;
  };
  std::vector<PorousZone> porous_zones_;
  bool reported_ = false;
  // nprocs > 1: why the fluid is replicated on every rank (empty: decomposed, or one rank).
  std::string replicated_reason_;
  long dt_warnings_ = 0;
  long ppe_warnings_ = 0;
  bool ppe_failure_is_error_ = false;
  double wall_seconds_ = 0.0; // wall time spent in fluid steps
  double coupling_seconds_ = 0.0; // of which in the couplers' before/after_fluid_step
  long ppe_iterations_ = 0;   // summed over fluid steps
  long porous_surface_kept_interior_ = 0; // porous_surface connected: flags lifted, summed over fluid steps
  long steps_taken_ = 0;      // fluid steps taken by this fix (a restart's count from its start)
  long progress_step_ = -1;   // fluid step of the last progress() evaluation
  std::chrono::steady_clock::time_point progress_clock_;
  double steps_per_second_ = 0.0;
};

} // namespace isphdem
