// Decomposition: brick grid, migration and the ghost layer (see isph/decomposition.h).
//
// Every exchange is a pair of MPI_Sendrecv with the two face neighbours of one axis: a count,
// then the packed records. A record holds one particle's fields back to back, in the order of
// Particles::for_each_field (plus the image counter for ghosts). Shifts across periodic faces
// are applied by the receiver, which knows them from its own place in the grid.
#include "isph/decomposition.h"

#include "isph/neighbours.h"

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace isph {

namespace {

// Adds the time of the enclosing scope to a counter (the ranks' communication, waits included).
class CommunicationTimer {
public:
  explicit CommunicationTimer(double &seconds) : seconds_(seconds), start_(std::chrono::steady_clock::now()) {}
  ~CommunicationTimer() {
    seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  CommunicationTimer(const CommunicationTimer &) = delete;
  CommunicationTimer &operator=(const CommunicationTimer &) = delete;

private:
  double &seconds_;
  std::chrono::steady_clock::time_point start_;
};

using detail::FieldBytes;

const char *const axis_name = "xyz";
constexpr int tag_count = 7301, tag_data = 7302;

std::vector<FieldBytes> fields_of(Particles &p) {
  std::vector<FieldBytes> fields;
  p.for_each_field([&fields](auto &field) { fields.push_back(FieldBytes::of(field)); });
  return fields;
}

std::size_t record_size(const FieldBytes *fields, std::size_t n) {
  std::size_t bytes = 0;
  for (std::size_t f = 0; f < n; ++f) bytes += fields[f].element;
  return bytes;
}

// Appends the records of particles `list` to `out`.
void pack(const FieldBytes *fields, std::size_t n, const std::vector<std::uint32_t> &list,
          std::vector<unsigned char> &out) {
  const std::size_t record = record_size(fields, n);
  out.resize(list.size() * record);
  unsigned char *to = out.data();
  for (const std::uint32_t i : list)
    for (std::size_t f = 0; f < n; ++f) {
      std::memcpy(to, fields[f].data + i * fields[f].element, fields[f].element);
      to += fields[f].element;
    }
}

// Writes the records of `in` into particles first, first + 1, ...
void unpack(const FieldBytes *fields, std::size_t n, const std::vector<unsigned char> &in,
            std::size_t first) {
  const std::size_t record = record_size(fields, n);
  const std::size_t count = record == 0 ? 0 : in.size() / record;
  const unsigned char *from = in.data();
  for (std::size_t k = 0; k < count; ++k)
    for (std::size_t f = 0; f < n; ++f) {
      std::memcpy(fields[f].data + (first + k) * fields[f].element, from, fields[f].element);
      from += fields[f].element;
    }
}

// Keeps the particles with keep[i] != 0, in their order.
void compact(Particles &p, const std::vector<std::uint8_t> &keep) {
  p.for_each_field([&keep](auto &field) {
    std::size_t k = 0;
    for (std::size_t i = 0; i < field.size(); ++i)
      if (keep[i]) field[k++] = field[i];
    field.resize(k);
  });
}

int checked_int(std::size_t n, const char *what) {
  if (n > static_cast<std::size_t>(INT_MAX))
    throw std::runtime_error(std::string("isph decomposition: ") + what +
                             " message exceeds 2^31 bytes");
  return static_cast<int>(n);
}

std::string vec_text(const Vec3 &r) {
  std::ostringstream s;
  s.precision(17);
  s << "(" << r.x << ", " << r.y << ", " << r.z << ")";
  return s.str();
}

} // namespace

Decomposition Decomposition::regular_grid(MPI_Comm comm, const Box &box) {
  int size = 1, rank = 0;
  MPI_Comm_size(comm, &size);
  MPI_Comm_rank(comm, &rank);
  int dims[3] = {0, 0, 0};
  MPI_Dims_create(size, 3, dims); // non-increasing
  std::array<int, 3> by_length{0, 1, 2};
  std::stable_sort(by_length.begin(), by_length.end(),
                   [&box](int a, int b) { return box.length(a) > box.length(b); });
  std::array<int, 3> grid{}, location{};
  for (int k = 0; k < 3; ++k) grid[by_length[k]] = dims[k];
  location[0] = rank % grid[0];
  location[1] = (rank / grid[0]) % grid[1];
  location[2] = rank / (grid[0] * grid[1]);
  const auto rank_at = [&grid](std::array<int, 3> l) {
    return l[0] + grid[0] * (l[1] + grid[1] * l[2]);
  };
  // Sub-box edges from one formula, so that neighbours share them bit for bit.
  const auto edge = [&box, &grid](int a, int k) {
    return k == grid[a] ? box.hi[a] : box.lo[a] + box.length(a) * k / grid[a];
  };
  Vec3 sub_lo, sub_hi;
  FaceNeighbours neighbours{};
  for (int a = 0; a < 3; ++a) {
    sub_lo[a] = edge(a, location[a]);
    sub_hi[a] = edge(a, location[a] + 1);
    for (int side = 0; side < 2; ++side) {
      auto l = location;
      l[a] = (l[a] + (side == 0 ? grid[a] - 1 : 1)) % grid[a]; // wrapped: ignored when bounded
      neighbours[a][side] = rank_at(l);
    }
  }
  return Decomposition(comm, box, sub_lo, sub_hi, grid, location, neighbours);
}

Decomposition::Decomposition(MPI_Comm comm, const Box &box, const Vec3 &sub_lo,
                             const Vec3 &sub_hi, const std::array<int, 3> &grid,
                             const std::array<int, 3> &location, const FaceNeighbours &neighbours)
    : comm_(comm), box_(box), sub_lo_(sub_lo), sub_hi_(sub_hi), grid_(grid), location_(location),
      neighbour_(neighbours) {
  MPI_Comm_size(comm_, &size_);
  MPI_Comm_rank(comm_, &rank_);
  std::string problem;
  if (static_cast<long long>(grid[0]) * grid[1] * grid[2] != size_)
    problem = "processor grid " + std::to_string(grid[0]) + " x " + std::to_string(grid[1]) +
              " x " + std::to_string(grid[2]) + " does not match the " + std::to_string(size_) +
              " ranks of the communicator";
  for (int a = 0; a < 3 && problem.empty(); ++a) {
    const double tolerance = 1e-12 * box.length(a);
    if (!(box.length(a) > 0.0))
      problem = std::string("the box is empty along ") + axis_name[a];
    else if (location[a] < 0 || location[a] >= grid[a])
      problem = "rank " + std::to_string(rank_) + " has grid location " +
                std::to_string(location[a]) + " outside the grid along " + axis_name[a];
    else if (!(sub_lo[a] < sub_hi[a]))
      problem = "rank " + std::to_string(rank_) + " has an empty sub-box along " + axis_name[a];
    else if (sub_lo[a] < box.lo[a] - tolerance || sub_hi[a] > box.hi[a] + tolerance)
      problem = "rank " + std::to_string(rank_) + " has a sub-box outside the box along " +
                axis_name[a];
  }
  agree(!problem.empty(), "isph decomposition: " + problem, true);

  for (int a = 0; a < 3; ++a) {
    const bool at_lo = location_[a] == 0, at_hi = location_[a] == grid_[a] - 1;
    const double L = box_.length(a);
    if (box_.periodic[a]) {
      own_lo_[a] = at_lo ? box_.lo[a] : sub_lo_[a];
      own_hi_[a] = at_hi ? box_.hi[a] : sub_hi_[a];
      shift_[a][0] = at_lo ? L : 0.0;
      shift_[a][1] = at_hi ? -L : 0.0;
    } else {
      own_lo_[a] = at_lo ? -std::numeric_limits<double>::infinity() : sub_lo_[a];
      own_hi_[a] = at_hi ? std::numeric_limits<double>::infinity() : sub_hi_[a];
      if (at_lo) neighbour_[a][0] = MPI_PROC_NULL;
      if (at_hi) neighbour_[a][1] = MPI_PROC_NULL;
    }
  }
}

bool Decomposition::owns(const Vec3 &r) const {
  for (int a = 0; a < 3; ++a)
    if (!(r[a] >= own_lo_[a] && r[a] < own_hi_[a])) return false;
  return true;
}

void Decomposition::agree(bool failed, const std::string &message, bool bad_input) const {
  const CommunicationTimer timer(communication_seconds_);
  const int mine = failed ? rank_ : size_;
  int first = size_;
  MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm_);
  if (first == size_) return;
  std::string text = message;
  int length = static_cast<int>(text.size());
  MPI_Bcast(&length, 1, MPI_INT, first, comm_);
  text.resize(static_cast<std::size_t>(length));
  MPI_Bcast(text.data(), length, MPI_CHAR, first, comm_);
  if (bad_input) throw std::invalid_argument(text);
  throw std::runtime_error(text);
}

void Decomposition::exchange(int axis, int side, const std::vector<unsigned char> &out,
                             std::vector<unsigned char> &in) const {
  const CommunicationTimer timer(communication_seconds_);
  const int to = neighbour_[axis][side], from = neighbour_[axis][1 - side];
  unsigned long long sending = out.size(), receiving = 0;
  MPI_Sendrecv(&sending, 1, MPI_UNSIGNED_LONG_LONG, to, tag_count, &receiving, 1,
               MPI_UNSIGNED_LONG_LONG, from, tag_count, comm_, MPI_STATUS_IGNORE);
  in.resize(receiving);
  MPI_Sendrecv(out.data(), checked_int(out.size(), "an outgoing"), MPI_BYTE, to, tag_data,
               in.data(), checked_int(in.size(), "an incoming"), MPI_BYTE, from, tag_data, comm_,
               MPI_STATUS_IGNORE);
}

std::size_t Decomposition::migrate(Particles &particles) {
  if (halo_built_) drop_ghosts(particles);
  std::size_t sent = 0;
  std::vector<unsigned char> out[2], in;
  for (int a = 0; a < 3; ++a) {
    if (neighbour_[a][0] == MPI_PROC_NULL && neighbour_[a][1] == MPI_PROC_NULL) continue;
    const std::size_t n = particles.size();
    std::vector<std::uint32_t> leaving[2];
    std::vector<std::uint8_t> keep(n, 1);
    // Along a periodic axis a position may come wrapped into the box (the solver's position
    // update puts x + v dt past hi back near lo): its image nearest the sub-box says which way
    // it left, and the receiver's shift wraps it again. Taken as it is, a particle wrapped from
    // the top sub-box to just above lo went down through every sub-box between (with more than
    // two along the axis). A position outside the box is unwrapped: taken as it is.
    const double L = box_.length(a), centre = 0.5 * (sub_lo_[a] + sub_hi_[a]);
    for (std::size_t i = 0; i < n; ++i) {
      double &x = particles.position[i][a];
      if (box_.periodic[a] && x >= box_.lo[a] && x < box_.hi[a] && !(x >= own_lo_[a] && x < own_hi_[a]))
        x -= L * std::round((x - centre) / L);
      const int side = x < own_lo_[a] ? 0 : (x >= own_hi_[a] ? 1 : -1);
      if (side < 0) continue;
      leaving[side].push_back(static_cast<std::uint32_t>(i));
      keep[i] = 0;
    }
    {
      const auto fields = fields_of(particles);
      for (int side = 0; side < 2; ++side)
        pack(fields.data(), fields.size(), leaving[side], out[side]);
    }
    sent += leaving[0].size() + leaving[1].size();
    compact(particles, keep);
    for (int side = 0; side < 2; ++side) {
      exchange(a, side, out[side], in);
      const std::size_t first = particles.size();
      const auto before = fields_of(particles);
      const std::size_t record = record_size(before.data(), before.size());
      particles.resize(first + in.size() / record);
      const auto fields = fields_of(particles);
      unpack(fields.data(), fields.size(), in, first);
      const double shift = received_shift(a, side);
      if (shift == 0.0) continue;
      for (std::size_t k = first; k < particles.size(); ++k) {
        double &x = particles.position[k][a];
        x += shift;
        // x < lo by less than an ulp can round to x + L == hi: keep it inside [lo, hi).
        if (x == box_.hi[a]) x = std::nextafter(box_.hi[a], box_.lo[a]);
      }
    }
  }
  n_owned_ = particles.size();

  std::size_t stray = 0, first_stray = 0;
  for (std::size_t i = particles.size(); i-- > 0;)
    if (!owns(particles.position[i])) { ++stray; first_stray = i; }
  std::string message;
  if (stray > 0) {
    const auto &r = particles.position[first_stray];
    message = "isph decomposition: " + std::to_string(stray) + " particle(s) on rank " +
              std::to_string(rank_) + " outside its sub-box after migration, e.g. id " +
              std::to_string(particles.id[first_stray]) + " at " + vec_text(r) +
              ": a particle moved more than one sub-box in a step (time step too large?) or "
              "its position is not finite";
  }
  agree(stray > 0, message);
  return sent;
}

void Decomposition::drop_ghosts(Particles &particles) {
  if (!halo_built_) return;
  if (particles.size() != n_owned_ + n_ghosts_)
    throw std::logic_error("isph decomposition: particles were added or removed since the ghost "
                           "layer was built; drop_ghosts() before changing them");
  particles.resize(n_owned_);
  halo_built_ = false;
  n_ghosts_ = 0;
  swaps_.clear();
  image_.clear();
}

void Decomposition::build_ghosts(Particles &particles, double cutoff) {
  if (halo_built_) drop_ghosts(particles);
  std::string problem;
  if (!(cutoff > 0.0 && std::isfinite(cutoff)))
    problem = "the ghost cutoff must be positive and finite";
  for (int a = 0; a < 3 && problem.empty(); ++a) {
    const bool linked = neighbour_[a][0] != MPI_PROC_NULL || neighbour_[a][1] != MPI_PROC_NULL;
    if (linked && own_hi_[a] - own_lo_[a] < cutoff)
      problem = "the ghost cutoff " + std::to_string(cutoff) + " exceeds the width " +
                std::to_string(own_hi_[a] - own_lo_[a]) + " of rank " + std::to_string(rank_) +
                "'s sub-box along " + axis_name[a] + "; use fewer ranks along that axis";
  }
  for (std::size_t i = 0; i < particles.size() && problem.empty(); ++i)
    if (!owns(particles.position[i]))
      problem = "rank " + std::to_string(rank_) + " holds particle id " +
                std::to_string(particles.id[i]) + " at " + vec_text(particles.position[i]) +
                " outside its sub-box: migrate() before build_ghosts()";
  agree(!problem.empty(), "isph decomposition: " + problem, true);

  cutoff_ = cutoff;
  n_owned_ = particles.size();
  std::vector<std::array<std::int8_t, 3>> image(n_owned_, {0, 0, 0});
  const auto all_fields = [&] {
    auto fields = fields_of(particles);
    fields.push_back(FieldBytes::of(image));
    return fields;
  };
  swaps_.clear();
  std::vector<unsigned char> out, in;
  for (int a = 0; a < 3; ++a) {
    const std::size_t candidates = particles.size(); // not the ghosts of this axis' own swaps
    for (int side = 0; side < 2; ++side) {
      Swap swap;
      swap.axis = a;
      swap.side = side;
      if (neighbour_[a][side] != MPI_PROC_NULL)
        for (std::size_t i = 0; i < candidates; ++i) {
          const double x = particles.position[i][a];
          if (side == 0 ? x < own_lo_[a] + cutoff : x >= own_hi_[a] - cutoff)
            swap.send.push_back(static_cast<std::uint32_t>(i));
        }
      auto fields = all_fields();
      const std::size_t record = record_size(fields.data(), fields.size());
      pack(fields.data(), fields.size(), swap.send, out);
      exchange(a, side, out, in);
      swap.first = particles.size();
      swap.count = in.size() / record;
      particles.resize(swap.first + swap.count);
      image.resize(particles.size());
      fields = all_fields();
      unpack(fields.data(), fields.size(), in, swap.first);
      const double shift = received_shift(a, side);
      if (shift != 0.0)
        for (std::size_t k = swap.first; k < particles.size(); ++k) {
          particles.position[k][a] += shift;
          image[k][a] = static_cast<std::int8_t>(image[k][a] + (shift > 0.0 ? 1 : -1));
        }
      swaps_.push_back(std::move(swap));
    }
  }
  n_ghosts_ = particles.size() - n_owned_;
  image_.assign(image.begin() + static_cast<std::ptrdiff_t>(n_owned_), image.end());
  halo_built_ = true;
}

void Decomposition::forward(const FieldBytes *fields, std::size_t n_fields,
                            std::vector<Vec3> *position) const {
  const CommunicationTimer timer(communication_seconds_);
  if (!halo_built_)
    throw std::logic_error("isph decomposition: update_ghosts() before build_ghosts()");
  for (std::size_t f = 0; f < n_fields; ++f)
    if (fields[f].length != n_owned_ + n_ghosts_)
      throw std::logic_error("isph decomposition: a field of " + std::to_string(fields[f].length) +
                             " values for " + std::to_string(n_owned_ + n_ghosts_) +
                             " owned and ghost particles");
  const std::size_t record = record_size(fields, n_fields);
  std::vector<unsigned char> out, in;
  for (const Swap &swap : swaps_) {
    pack(fields, n_fields, swap.send, out);
    in.resize(swap.count * record);
    MPI_Sendrecv(out.data(), checked_int(out.size(), "an outgoing"), MPI_BYTE,
                 neighbour_[swap.axis][swap.side], tag_data, in.data(),
                 checked_int(in.size(), "an incoming"), MPI_BYTE,
                 neighbour_[swap.axis][1 - swap.side], tag_data, comm_, MPI_STATUS_IGNORE);
    unpack(fields, n_fields, in, swap.first);
    const double shift = received_shift(swap.axis, swap.side);
    if (position && shift != 0.0)
      for (std::size_t k = swap.first; k < swap.first + swap.count; ++k)
        (*position)[k][swap.axis] += shift;
  }
}

void Decomposition::update_ghost_positions(std::vector<Vec3> &position) const {
  const FieldBytes view = FieldBytes::of(position);
  forward(&view, 1, &position);
}

void Decomposition::reverse_add(unsigned char *data, std::size_t element, std::size_t length,
                                void (*add)(unsigned char *, const unsigned char *)) const {
  const CommunicationTimer timer(communication_seconds_);
  if (!halo_built_)
    throw std::logic_error("isph decomposition: sum_ghosts_into_owners() before build_ghosts()");
  if (length != n_owned_ + n_ghosts_)
    throw std::logic_error("isph decomposition: a field of " + std::to_string(length) +
                           " values for " + std::to_string(n_owned_ + n_ghosts_) +
                           " owned and ghost particles");
  std::vector<unsigned char> in;
  for (auto swap = swaps_.rbegin(); swap != swaps_.rend(); ++swap) {
    // Back the way the ghosts came: to the rank that sent them, from the rank they were sent to.
    in.resize(swap->send.size() * element);
    MPI_Sendrecv(data + swap->first * element, checked_int(swap->count * element, "an outgoing"),
                 MPI_BYTE, neighbour_[swap->axis][1 - swap->side], tag_data, in.data(),
                 checked_int(in.size(), "an incoming"), MPI_BYTE,
                 neighbour_[swap->axis][swap->side], tag_data, comm_, MPI_STATUS_IGNORE);
    for (std::size_t k = 0; k < swap->send.size(); ++k)
      add(data + swap->send[k] * element, in.data() + k * element);
  }
}

RowNumbering Decomposition::number_rows(const std::vector<std::uint8_t> &unknown) const {
  if (unknown.size() < n_owned_)
    throw std::logic_error("isph decomposition: number_rows() needs a flag per owned particle");
  RowNumbering rows;
  for (std::size_t i = 0; i < n_owned_; ++i) rows.local += unknown[i] != 0;
  long long local = rows.local, first = 0, global = 0;
  {
    const CommunicationTimer timer(communication_seconds_);
    MPI_Exscan(&local, &first, 1, MPI_LONG_LONG, MPI_SUM, comm_);
    MPI_Allreduce(&local, &global, 1, MPI_LONG_LONG, MPI_SUM, comm_);
  }
  if (rank_ == 0) first = 0; // MPI_Exscan leaves rank 0's result undefined
  rows.first = first;
  rows.global = global;
  rows.row.assign(n_owned_ + n_ghosts_, -1);
  std::int64_t next = rows.first;
  for (std::size_t i = 0; i < n_owned_; ++i)
    if (unknown[i]) rows.row[i] = next++;
  if (halo_built_) update_ghosts(rows.row);
  return rows;
}

ComponentLabels Decomposition::connected_components(const std::vector<std::int64_t> &key,
                                                    const std::vector<std::uint8_t> &flag,
                                                    const NeighbourList &edges) const {
  const std::size_t n = n_owned_ + n_ghosts_;
  if (key.size() != n || flag.size() < n_owned_ || edges.size() < n_owned_)
    throw std::logic_error("isph decomposition: connected_components() needs a key per owned "
                           "and ghost particle, a flag and a list per owned particle");
  // Local union-find over the owned nodes' edges (to owned or ghost nodes); the root is the
  // member of lowest index, fixed across rounds.
  std::vector<std::uint32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0u);
  const auto root = [&parent](std::uint32_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  const auto join = [&root, &parent](std::uint32_t i, std::uint32_t j) {
    const auto a = root(i), b = root(j);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  };
  for (std::size_t i = 0; i < n_owned_; ++i) {
    if (key[i] < 0) continue;
    for (auto k = edges.begin(i); k < edges.end(i); ++k)
      if (key[edges[k]] >= 0) join(static_cast<std::uint32_t>(i), edges[k]);
  }
  // A particle held here twice (owned and a periodic image, or two images) is one node.
  std::vector<std::uint32_t> by_key;
  for (std::size_t i = 0; i < n; ++i)
    if (key[i] >= 0) by_key.push_back(static_cast<std::uint32_t>(i));
  std::sort(by_key.begin(), by_key.end(),
            [&key](std::uint32_t a, std::uint32_t b) { return key[a] < key[b]; });
  for (std::size_t k = 1; k < by_key.size(); ++k)
    if (key[by_key[k]] == key[by_key[k - 1]]) join(by_key[k], by_key[k - 1]);
  ComponentLabels c;
  c.label = key;
  c.flagged.assign(n, 0);
  for (std::size_t i = 0; i < n_owned_; ++i) c.flagged[i] = key[i] >= 0 && flag[i];
  if (halo_built_) update_ghosts(c.flagged);
  std::vector<std::int64_t> lowest(n);
  std::vector<std::uint8_t> any(n);
  for (;;) {
    // The local component's smallest label and OR of flags, over owned and ghost members...
    std::fill(lowest.begin(), lowest.end(), std::numeric_limits<std::int64_t>::max());
    std::fill(any.begin(), any.end(), 0);
    for (std::size_t i = 0; i < n; ++i) {
      if (key[i] < 0) continue;
      const auto r = root(static_cast<std::uint32_t>(i));
      lowest[r] = std::min(lowest[r], c.label[i]);
      any[r] = any[r] | c.flagged[i];
    }
    // ... handed to the owned members; then the owners' values to their ghosts.
    long long changed = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (key[i] < 0) continue;
      const auto r = root(static_cast<std::uint32_t>(i));
      if (i < n_owned_) changed += c.label[i] != lowest[r] || c.flagged[i] != any[r];
      c.label[i] = lowest[r];
      c.flagged[i] = any[r];
    }
    ++c.rounds;
    if (halo_built_) update_ghosts(c.label, c.flagged);
    if (sum(changed) == 0) break;
  }
  return c;
}

std::vector<std::int64_t> Decomposition::union_over_ranks(std::vector<std::int64_t> values) const {
  const CommunicationTimer timer(communication_seconds_);
  std::sort(values.begin(), values.end());
  values.erase(std::unique(values.begin(), values.end()), values.end());
  int count = static_cast<int>(values.size());
  std::vector<int> counts(size_), offsets(size_ + 1, 0);
  MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, comm_);
  for (int r = 0; r < size_; ++r) offsets[r + 1] = offsets[r] + counts[r];
  std::vector<long long> mine(values.begin(), values.end()), all(offsets[size_]);
  MPI_Allgatherv(mine.data(), count, MPI_LONG_LONG, all.data(), counts.data(), offsets.data(),
                 MPI_LONG_LONG, comm_);
  std::vector<std::int64_t> result(all.begin(), all.end());
  std::sort(result.begin(), result.end());
  result.erase(std::unique(result.begin(), result.end()), result.end());
  return result;
}

std::vector<double> Decomposition::gather(const std::vector<double> &mine) const {
  const CommunicationTimer timer(communication_seconds_);
  int count = static_cast<int>(mine.size());
  std::vector<int> counts(size_), offsets(size_ + 1, 0);
  MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, comm_);
  for (int r = 0; r < size_; ++r) offsets[r + 1] = offsets[r] + counts[r];
  std::vector<double> all(static_cast<std::size_t>(offsets[size_]));
  MPI_Allgatherv(mine.data(), count, MPI_DOUBLE, all.data(), counts.data(), offsets.data(), MPI_DOUBLE, comm_);
  return all;
}

void Decomposition::sum(std::vector<double> &values) const {
  const CommunicationTimer timer(communication_seconds_);
  MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_DOUBLE,
                MPI_SUM, comm_);
}

void Decomposition::sum(std::vector<Vec3> &values) const {
  static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 is three packed doubles");
  const CommunicationTimer timer(communication_seconds_);
  MPI_Allreduce(MPI_IN_PLACE, reinterpret_cast<double *>(values.data()), static_cast<int>(3 * values.size()),
                MPI_DOUBLE, MPI_SUM, comm_);
}

void Decomposition::min(std::vector<double> &values) const {
  const CommunicationTimer timer(communication_seconds_);
  MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_DOUBLE,
                MPI_MIN, comm_);
}

double Decomposition::sum(double value) const {
  const CommunicationTimer timer(communication_seconds_);
  double total = 0.0;
  MPI_Allreduce(&value, &total, 1, MPI_DOUBLE, MPI_SUM, comm_);
  return total;
}

double Decomposition::max(double value) const {
  const CommunicationTimer timer(communication_seconds_);
  double largest = 0.0;
  MPI_Allreduce(&value, &largest, 1, MPI_DOUBLE, MPI_MAX, comm_);
  return largest;
}

long long Decomposition::sum(long long value) const {
  const CommunicationTimer timer(communication_seconds_);
  long long total = 0;
  MPI_Allreduce(&value, &total, 1, MPI_LONG_LONG, MPI_SUM, comm_);
  return total;
}

} // namespace isph
