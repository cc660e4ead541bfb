// Spatial decomposition of the fluid over MPI ranks: each rank owns the particles in its
// sub-box, exchanges the particles that leave it with its face neighbours (migration), and holds
// copies of the particles of other sub-boxes (and periodic images) within a cutoff of its own
// (the ghost layer), so that every SPH sum over the owned particles is rank-local.
//
// The processor grid is a brick, as in LAMMPS/LIGGGHTS: sub-boxes meet face to face along
// each axis. Communication is staged per axis (x, then y, then z), each stage with the two face
// neighbours of that axis; ghosts received in one stage are forwarded in the later ones, so the
// edge and corner regions are covered without diagonal neighbours (LAMMPS Comm::borders).
//
// Ownership: a particle belongs to the rank whose sub-box holds it, sub-boxes half-open
// [lo, hi). On a bounded axis the first and last sub-boxes extend to -inf and +inf, so wall
// layers outside the box and particles that crossed a bounded face stay owned. On a periodic
// axis a particle leaving the box re-enters on the other side (wrapped position).
//
// The ghost layer: every image of a particle (itself or a periodic image, x + s L) whose
// position lies in this rank's sub-box grown by the cutoff on each side, [lo - c, hi + c) per
// axis, other than the owned particles themselves. It is the box-shaped halo of LAMMPS: a
// superset of what a neighbour search within c of the owned particles needs. Ghosts sit after
// the owned particles (indices n_owned() ..), with all fields copied; a rank may be its own
// neighbour (one rank on a periodic axis, or two ranks with a periodic axis), in which case the
// same particle can appear as owned and as images.
//
// Everything here is collective over the communicator: every rank calls the same functions in
// the same order. Errors found on some ranks are agreed on (one reduction) and thrown as
// std::runtime_error on all ranks with the same message, so no rank is left waiting.
#pragma once

#include "isph/box.h"
#include "isph/particles.h"
#include "isph/vec3.h"

#include <mpi.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

namespace isph {

namespace detail {
// A per-particle field seen as bytes, for packing several fields of any type together.
struct FieldBytes {
  unsigned char *data;
  std::size_t element;
  std::size_t length;
  template <class T> static FieldBytes of(std::vector<T> &field) {
    static_assert(std::is_trivially_copyable_v<T>,
                  "isph decomposition: a field's type must be trivially copyable");
    return {reinterpret_cast<unsigned char *>(field.data()), sizeof(T), field.size()};
  }
};
} // namespace detail

class NeighbourList;

// Connected components of a graph over particles that spans ranks (connected_components()).
struct ComponentLabels {
  // Per particle, owned and ghosts: the smallest key of its component, -1 for non-members.
  std::vector<std::int64_t> label;
  // Per particle: 1 if any member of its component is flagged.
  std::vector<std::uint8_t> flagged;
  int rounds = 0; // exchanges until no label changed (the same on every rank)
};

// Ranks of the face neighbours: [axis][0] below (lower coordinate), [axis][1] above.
using FaceNeighbours = std::array<std::array<int, 2>, 3>;

// Global row numbers of the PPE unknowns: rows first .. first + local - 1 are this rank's.
struct RowNumbering {
  std::int64_t first = 0;  // global row of this rank's first unknown
  std::int64_t local = 0;  // unknowns owned by this rank
  std::int64_t global = 0; // unknowns on all ranks
  // Per particle, owned and ghosts: its global row, -1 where the particle is not an unknown.
  std::vector<std::int64_t> row;
};

class Decomposition {
public:
  // A regular grid of the ranks of comm over the box: MPI_Dims_create's factors, the largest
  // along the longest axis, and equal sub-boxes. Collective.
  static Decomposition regular_grid(MPI_Comm comm, const Box &box);

  // A brick grid given from outside, e.g. by LIGGGHTS (domain->sublo/subhi, comm->procgrid,
  // comm->myloc, comm->procneigh): this rank's sub-box, the processor grid, this rank's place in
  // it and its face neighbours. The neighbours across a bounded face of the box are ignored
  // (LAMMPS lists the wrapped rank there). Throws std::invalid_argument, on all ranks, when the
  // grid does not match the communicator's size, the sub-box is empty or outside the box.
  // The communicator is used as given (not duplicated) and must outlive the decomposition.
  Decomposition(MPI_Comm comm, const Box &box, const Vec3 &sub_lo, const Vec3 &sub_hi,
                const std::array<int, 3> &grid, const std::array<int, 3> &location,
                const FaceNeighbours &neighbours);

  MPI_Comm communicator() const { return comm_; }
  int rank() const { return rank_; }
  int ranks() const { return size_; }
  const Box &box() const { return box_; }
  const Vec3 &sub_lo() const { return sub_lo_; }
  const Vec3 &sub_hi() const { return sub_hi_; }
  const std::array<int, 3> &grid() const { return grid_; }
  const std::array<int, 3> &location() const { return location_; }
  // Face neighbours, MPI_PROC_NULL across a bounded face of the box.
  const FaceNeighbours &neighbours() const { return neighbour_; }
  // Added to a position sent to neighbour [axis][side]: +L or -L across a periodic face, else 0.
  double shift(int axis, int side) const { return shift_[axis][side]; }

  // The region this rank owns: the sub-box, open to -inf / +inf across bounded faces of the box.
  const Vec3 &region_lo() const { return own_lo_; }
  const Vec3 &region_hi() const { return own_hi_; }
  // True if the position belongs to this rank: region_lo() <= r < region_hi() on every axis.
  bool owns(const Vec3 &r) const;

  // Sends the particles that left this rank's region to the ranks that now own them, all fields
  // (Particles::for_each_named_field), positions wrapped across periodic faces; drops the ghost
  // layer first. Particles may move at most one sub-box per call and axis; a particle that ends
  // up outside its new owner's region (moved further, or a NaN position) makes every rank throw
  // std::runtime_error naming it. Returns the number of particles this rank sent.
  std::size_t migrate(Particles &particles);

  // Appends the ghost layer within `cutoff` of the sub-box (see the top of this file) to the
  // particles, which must all be owned (call after migrate()); replaces an existing layer.
  // Throws std::invalid_argument on all ranks when the cutoff exceeds a sub-box's width along
  // an axis that has neighbours (ghosts come from face neighbours only), or when a particle is
  // not this rank's.
  void build_ghosts(Particles &particles, double cutoff);
  // Removes the ghost layer (particles back to the owned ones).
  void drop_ghosts(Particles &particles);

  bool has_ghosts() const { return halo_built_; }
  std::size_t n_owned() const { return n_owned_; }
  std::size_t n_ghosts() const { return n_ghosts_; }
  double cutoff() const { return cutoff_; }
  // Periodic image of ghost g (0-based, particle n_owned() + g): the ghost's position is the
  // owner's plus image[a] * L_a per axis.
  const std::array<std::int8_t, 3> &ghost_image(std::size_t g) const { return image_[g]; }

  // Forward communication: copies the owners' values of the given per-particle fields (each
  // sized n_owned() + n_ghosts()) into their ghosts, along the send lists of build_ghosts().
  template <class... T> void update_ghosts(std::vector<T> &...fields) const {
    static_assert(sizeof...(T) > 0, "isph decomposition: update_ghosts() of no field");
    const detail::FieldBytes views[] = {detail::FieldBytes::of(fields)...};
    forward(views, sizeof...(T), nullptr);
  }
  // Forward communication of positions, with the periodic shift of each image applied.
  void update_ghost_positions(std::vector<Vec3> &position) const;
  // Reverse communication: adds each ghost's value to its owner's (through the ranks it was
  // forwarded by), for sums whose pair terms were added at ghosts. Ghost values are left as
  // they were. T: double or Vec3.
  template <class T> void sum_ghosts_into_owners(std::vector<T> &field) const;

  // Numbers the PPE unknowns: owned particles with unknown[i] != 0 get consecutive global rows,
  // rank by rank (exclusive scan of the counts); ghosts learn their owners' rows. `unknown` is
  // read for the owned particles only.
  RowNumbering number_rows(const std::vector<std::uint8_t> &unknown) const;

  // Connected components of the graph whose nodes are the particles with key >= 0 (keys unique
  // over all ranks, e.g. PPE rows; ghosts carry their owner's) and whose edges are the node
  // pairs of the owned particles' lists (lists built over owned + ghosts, cutoff within the
  // ghost layer's). Each component gets the smallest key of its members as label, and the OR
  // of the members' `flag` (read for owned particles): for the PPE, nodes are the unknowns and
  // flag = "has a Dirichlet neighbour", so components not flagged are the floating groups.
  // Local union-find, then exchanges of the labels with the ghosts until none changes: as many
  // rounds as a component crosses sub-boxes, plus one.
  ComponentLabels connected_components(const std::vector<std::int64_t> &key,
                                       const std::vector<std::uint8_t> &flag,
                                       const NeighbourList &edges) const;
  // The sorted union of the values given on every rank (e.g. the labels of floating groups).
  std::vector<std::int64_t> union_over_ranks(std::vector<std::int64_t> values) const;
  // Every rank's values end to end, in rank order (any length on each).
  std::vector<double> gather(const std::vector<double> &mine) const;
  // Element-wise sums and minima over the ranks, in place (vectors of equal length on all).
  void sum(std::vector<double> &values) const;
  void sum(std::vector<Vec3> &values) const; // component-wise
  void min(std::vector<double> &values) const;

  // Collective error: throws std::runtime_error on every rank if `failed` on any, with the
  // message of the lowest failing rank (one reduction when none failed). For the physics'
  // rank-local checks (a non-finite value, a particle out of the domain), so that no rank is
  // left waiting in the next exchange.
  void throw_if_any(bool failed, const std::string &message) const { agree(failed, message); }

  // Reductions over the ranks, for diagnostics and time-step limits.
  double sum(double value) const;
  double max(double value) const;
  long long sum(long long value) const;

  // Wall-clock seconds spent in this decomposition's communication since its construction:
  // the ghost exchanges (packing included), migration's exchanges, the reductions and the
  // collective errors, waits for slower ranks included (the PPE backends' own are not).
  double communication_seconds() const { return communication_seconds_; }

private:
  mutable double communication_seconds_ = 0.0;
  // One stage of the ghost exchange: particles `send` go to neighbour[axis][side] (shifted by
  // shift[axis][side]); `count` ghosts arrive from the opposite neighbour into first.. .
  struct Swap {
    int axis = 0, side = 0;
    std::vector<std::uint32_t> send;
    std::size_t first = 0, count = 0;
  };
  void forward(const detail::FieldBytes *fields, std::size_t n_fields,
               std::vector<Vec3> *position) const;
  void reverse_add(unsigned char *data, std::size_t element, std::size_t length,
                   void (*add)(unsigned char *to, const unsigned char *from)) const;
  // Exchanges byte buffers with the two neighbours of an axis: sends `out` to neighbour
  // [axis][side], receives from neighbour [axis][1 - side] into `in` (resized).
  void exchange(int axis, int side, const std::vector<unsigned char> &out,
                std::vector<unsigned char> &in) const;
  // Throws on all ranks if `failed` on any, with the message of the lowest failing rank:
  // std::invalid_argument for a bad input, else std::runtime_error.
  void agree(bool failed, const std::string &message, bool bad_input = false) const;
  // Shift of the positions received in swap (axis, side): the sender's shift, seen from here.
  double received_shift(int axis, int side) const { return -shift_[axis][1 - side]; }

  MPI_Comm comm_ = MPI_COMM_NULL;
  int rank_ = 0, size_ = 1;
  Box box_;
  Vec3 sub_lo_, sub_hi_;
  Vec3 own_lo_, own_hi_; // ownership region: the sub-box, infinite on bounded faces
  std::array<int, 3> grid_{1, 1, 1}, location_{0, 0, 0};
  FaceNeighbours neighbour_{};
  std::array<std::array<double, 2>, 3> shift_{};

  bool halo_built_ = false;
  double cutoff_ = 0.0;
  std::size_t n_owned_ = 0, n_ghosts_ = 0;
  std::vector<Swap> swaps_;
  std::vector<std::array<std::int8_t, 3>> image_;
};

template <class T> void Decomposition::sum_ghosts_into_owners(std::vector<T> &field) const {
  static_assert(std::is_same_v<T, double> || std::is_same_v<T, Vec3>,
                "isph decomposition: reverse communication sums double or Vec3 fields");
  reverse_add(reinterpret_cast<unsigned char *>(field.data()), sizeof(T), field.size(),
              [](unsigned char *to, const unsigned char *from) {
                T a, b;
                std::memcpy(&a, to, sizeof(T));
                std::memcpy(&b, from, sizeof(T));
                a += b;
                std::memcpy(to, &a, sizeof(T));
              });
}

} // namespace isph
