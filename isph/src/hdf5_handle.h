// RAII for HDF5 identifiers and a guard that silences HDF5's own error printing, shared by the
// writers in this folder (output.cpp, checkpoint.cpp). Internal to the isph library.
#pragma once

#include <hdf5.h>

namespace isph {
namespace hdf5 {

// Owns an HDF5 identifier and closes it with the matching H5?close.
class Handle {
public:
  using Closer = herr_t (*)(hid_t);
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Handle(const Handle &) = delete;
  Handle &operator=(const Handle &) = delete;
  ~Handle() {
    if (id_ >= 0) closer_(id_);
  }
  hid_t get() const { return id_; }

private:
  hid_t id_;
  Closer closer_;
};

// Silences HDF5's automatic error-stack printing while alive (we report errors ourselves).
class QuietHdf5 {
public:
  QuietHdf5() {
    H5Eget_auto2(H5E_DEFAULT, &function_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  QuietHdf5(const QuietHdf5 &) = delete;
  QuietHdf5 &operator=(const QuietHdf5 &) = delete;
  ~QuietHdf5() { H5Eset_auto2(H5E_DEFAULT, function_, data_); }

private:
  H5E_auto2_t function_ = nullptr;
  void *data_ = nullptr;
};

} // namespace hdf5
} // namespace isph
