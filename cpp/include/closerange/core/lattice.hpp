#pragma once
#include <closerange/core/types.hpp>

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace closerange {

//! The voxel lattice every set lives on (SPEC §1): leaf size r, aligned with OctoMap keys —
//! cell k covers [k·r, (k+1)·r) on each axis and has OctoMap key k + 32768 — limited to the
//! configured box widened outward to whole cells.
//!
//! Hard limits: OctoMap keys are 16 bit, so every cell index lies in [-32768, 32767]
//! (±327.68 m at 1 cm); the constructor rejects a box outside that range.
//! Dense indexing: index = (z·ny + y)·nx + x of the cell relative to `min_cell()`.
//! Immutable after construction, so safe to share between threads.
class Lattice {
 public:
  static constexpr int kKeyOffset = 32768;  //!< OctoMap's tree_max_val at depth 16
  //! Most cells a lattice may have: 2^27 (134 M; a 5 × 5 × 2.2 m box at 1 cm is 55 M). Every set
  //! is a byte per cell and the pipeline keeps tens of them, so a larger box is refused rather
  //! than left to the out-of-memory killer.
  static constexpr std::size_t kMaxCells = std::size_t{1} << 27;

  //! Throws std::invalid_argument naming `resolution` or `bounds` when impossible.
  Lattice(double resolution, const Box& bounds);

  //! The first and last cell index per axis of `bounds` widened outward to whole cells (a max on a
  //! cell border ends the previous cell), with the constructor's arithmetic, before the key-range
  //! check: as doubles, so a box far outside the 16-bit keys can be reported without overflow.
  //! Requires resolution > 0 and finite bounds.
  static std::pair<Vec3, Vec3> cell_range(double resolution, const Box& bounds);

  double resolution() const { return resolution_; }
  const Vec3i& min_cell() const { return min_cell_; }  //!< first cell index on each axis
  const Vec3i& dims() const { return dims_; }          //!< cells on each axis
  std::size_t size() const { return static_cast<std::size_t>(dims_.x()) * dims_.y() * dims_.z(); }
  Box bounds() const;  //!< the widened box, exactly whole cells

  //! Cell index k = floor(p / r) per axis, with OctoMap's arithmetic (p · (1/r)).
  Vec3i cell_of(const Vec3& p) const;
  bool contains(const Vec3i& cell) const {
    const Vec3i rel = cell - min_cell_;
    return rel.x() >= 0 && rel.y() >= 0 && rel.z() >= 0 && rel.x() < dims_.x() && rel.y() < dims_.y() &&
           rel.z() < dims_.z();
  }
  std::size_t index(const Vec3i& cell) const {
    const Vec3i rel = cell - min_cell_;
    return (static_cast<std::size_t>(rel.z()) * dims_.y() + rel.y()) * dims_.x() + rel.x();
  }
  Vec3i cell(std::size_t index) const;
  Vec3 centre(const Vec3i& cell) const { return (cell.cast<double>().array() + 0.5).matrix() * resolution_; }
  Box cell_box(const Vec3i& cell) const;
  //! The OctoMap key of a cell (k + 32768 per axis).
  Eigen::Matrix<uint16_t, 3, 1> octomap_key(const Vec3i& cell) const {
    return (cell.array() + kKeyOffset).cast<uint16_t>();
  }

 private:
  double resolution_;
  double inv_resolution_;
  Vec3i min_cell_;
  Vec3i dims_;
};

//! A dense set on a lattice: one byte per cell, nonzero = member. Indexed by Lattice::index.
using VoxelMask = std::vector<uint8_t>;

//! Number of members of a mask.
std::size_t count(const VoxelMask& mask);

}  // namespace closerange
