// Fluid output: one HDF5 file per output step, written collectively with MPI-IO, plus one XDMF
// file (a Temporal collection of Polyvertex grids) beside them that ParaView opens.
//
// Layout of <directory>/<basename>_<step, 8 digits>.h5 (rows = particles, ordered by rank, then by
// local index, so a file has the same layout whatever the rank count for the same ordering):
//   /id               int64   N
//   /kind             uint8   N      0 fluid, 1 wall, 2 moving_wall (isph::Kind)
//   /position         float64 N x 3
//   /velocity         float64 N x 3
//   /pressure         float64 N
//   /porosity         float64 N
//   /apparent_density float64 N
//   /free_surface     uint8   N
//   /vertex           int64   N      row numbers 0..N-1: the XDMF Polyvertex connectivity
//   /<extra>          float64 N or N x 3   (piezo head, hydraulic gradient, ...)
//   attributes on "/": time (float64), step (int64)
// <directory>/<basename>.xdmf lists every step written by this writer so far; rank 0 rewrites it
// (temp file + rename) after each step. File names in it are relative, so the folder can move.
// scripts/isph_output.py reads this layout.
#pragma once

#include "isph/particles.h"
#include "isph/vec3.h"

#include <mpi.h>

#include <cstddef>
#include <string>
#include <vector>

namespace isph {

class OutputWriter {
public:
  // Collective over comm. The directory is created if missing. Only particles whose kind is in
  // `kinds` are written (default: all kinds). Throws std::runtime_error (on every rank, same
  // message) naming the path when the directory cannot be created.
  OutputWriter(std::string directory, std::string basename, MPI_Comm comm,
               std::vector<Kind> kinds = {Kind::fluid, Kind::wall, Kind::moving_wall});

  // Extra per-particle fields beyond Particles, passed by name; values must hold at least
  // `count` entries. Names must be valid dataset names (no '/') and may not be a fixed dataset's
  // name, "time" or "step".
  struct ScalarField {
    std::string name;
    const std::vector<double> *values;
  };
  struct VectorField {
    std::string name;
    const std::vector<Vec3> *values;
  };

  // Collective. Writes particles [0, count) of this rank (count <= p.size(); ghosts beyond count
  // are not written) as step `step` (>= 0) at time `time`, then rewrites the XDMF file. All ranks
  // must pass the same field names in the same order. Writing a step number again replaces it.
  // Throws std::runtime_error (on every rank, same message) on bad input or I/O failure.
  void write(const Particles &p, std::size_t count, double time, long step,
             const std::vector<ScalarField> &scalars = {},
             const std::vector<VectorField> &vectors = {});

  // A restarted run's writer: lists in the XDMF file the steps <= up_to already in the
  // directory (the files of this basename), so that the time series stays whole; steps a stopped
  // run wrote beyond its checkpoint are left out (and overwritten when the run gets there).
  // Collective; every rank reads the files' metadata. Throws std::runtime_error on a bad file.
  void adopt_steps(long up_to);

  // Path of the HDF5 file of the last write ("" before the first).
  std::string last_file() const;
  // Path of the XDMF file.
  std::string xdmf_file() const;
  // Path of the HDF5 file for a step.
  std::string step_file(long step) const;

private:
  struct FieldRecord {
    std::string name;
    std::string number_type; // XDMF NumberType: Float, Int, UChar
    int precision;           // bytes
    int components;          // 1 or 3
  };
  struct StepRecord {
    long step;
    double time;
    std::string file; // relative to directory_
    unsigned long long count;
    std::vector<FieldRecord> fields; // position excluded (it is the geometry)
  };

  void write_xdmf() const; // rank 0 only; throws on failure

  std::string directory_;
  std::string basename_;
  MPI_Comm comm_;
  std::vector<Kind> kinds_;
  std::vector<StepRecord> steps_; // sorted by step
  std::string last_file_;
};

} // namespace isph
