#pragma once
//! numpy <-> VoxelMask conversions for the fuse, map and dist bindings (one place; may move into
//! convert.hpp). A mask in Python is a C-contiguous bool or uint8 array with lattice.size()
//! elements, any shape — naturally (nz, ny, nx), the lattice's dense order (index = (z·ny + y)·nx + x).
#include "convert.hpp"

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <closerange/core/lattice.hpp>

#include <cstring>
#include <stdexcept>
#include <string>

namespace closerange::python {
namespace nb = nanobind;

using MaskArray = nb::ndarray<nb::c_contig, nb::device::cpu>;
using MaskOut = nb::ndarray<nb::numpy, bool>;

//! Copies a bool / uint8 array into a mask; throws std::invalid_argument naming `name`.
inline VoxelMask to_mask(const MaskArray& array, const Lattice& lattice, const char* name) {
  if (array.dtype() != nb::dtype<uint8_t>() && array.dtype() != nb::dtype<bool>()) {
    throw std::invalid_argument(std::string(name) + ": dtype must be bool or uint8");
  }
  if (array.size() != lattice.size()) {
    throw std::invalid_argument(std::string(name) + ": has " + std::to_string(array.size()) +
                                " elements, the lattice " + std::to_string(lattice.size()) + " cells");
  }
  VoxelMask mask(lattice.size());
  if (!mask.empty()) std::memcpy(mask.data(), array.data(), mask.size());
  return mask;
}

//! A mask as a (nz, ny, nx) bool array owning its data (values are 0 or 1).
inline MaskOut to_numpy(VoxelMask mask, const Lattice& lattice) {
  for (uint8_t& v : mask) v = v != 0;
  const Vec3i d = lattice.dims();
  return to_numpy<uint8_t, bool>(std::move(mask), {static_cast<std::size_t>(d.z()), static_cast<std::size_t>(d.y()),
                                                   static_cast<std::size_t>(d.x())});
}

}  // namespace closerange::python
