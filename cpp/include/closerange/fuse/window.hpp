#pragma once
//! A box of whole cells of a lattice: where a frame's sets can have members (the bounding box of
//! the swept set C(t) lies in). Per-frame passes visit only its rows instead of the whole box.
#include <closerange/core/lattice.hpp>

#include <cstddef>

namespace closerange::fuse {

//! Cells lo ≤ (x, y, z) < hi, relative to Lattice::min_cell() (the dense index's coordinates).
struct CellWindow {
  Vec3i lo = Vec3i::Zero(), hi = Vec3i::Zero();

  //! The whole lattice.
  static CellWindow all(const Lattice& lattice) { return CellWindow{Vec3i::Zero(), lattice.dims()}; }
  bool empty() const { return (hi.array() <= lo.array()).any(); }
  std::size_t size() const { return empty() ? 0 : static_cast<std::size_t>((hi - lo).prod()); }
  bool contains(const Vec3i& rel) const {
    return (rel.array() >= lo.array()).all() && (rel.array() < hi.array()).all();
  }
  //! This window clipped to `other`.
  CellWindow intersect(const CellWindow& other) const {
    return CellWindow{lo.cwiseMax(other.lo), hi.cwiseMin(other.hi)};
  }
};

//! The smallest window holding every member of `mask` (lattice.size() bytes, nonzero = member);
//! an empty window when there is none. One pass over the mask, empty rows by a word OR.
//! Throws std::invalid_argument when the size differs from the lattice.
CellWindow bounding_window(const Lattice& lattice, const VoxelMask& mask);

}  // namespace closerange::fuse
