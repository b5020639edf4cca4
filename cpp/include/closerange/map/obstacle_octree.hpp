#pragma once
//! The obstacle octree (SPEC §1.7) as a standard OctoMap OcTree and `.bt` files.
//!
//! Files of one fused frame NNNNNN (six digits):
//!   NNNNNN.bt           occupied = O(t) (measured and occluded), free = F(t), unknown absent.
//!                       What OctoMap's tools (octovis, octomap_server, OcTree::readBinary) read.
//!   NNNNNN.measured.bt  occupied = M(t) = C ∩ ∪ P_i, the measured part of O(t); nothing else
//!                       (no free nodes). Occluded = occupied in NNNNNN.bt and not here.
//!   NNNNNN.reach.bt     occupied = C(t), only with `--save reach`.
//! Why a companion file and not a ColorOcTree or a custom node type: `.bt` stores one bit of
//! state per node (occupied/free), so a standard reader could never see a third class; a
//! ColorOcTree would need OctoMap's `.ot` format and a reader that knows colours. Two plain
//! `.bt` files keep both readable by every OctoMap tool, and M(t) ⊆ O(t) makes the split exact.
//!
//! Tree layout: depth 16, leaf size = lattice resolution, cell k of the lattice is the leaf with
//! key k + 32768 (core/lattice.hpp). Occupied leaves hold the clamping maximum log-odds (3.5,
//! p = 0.971), free leaves the clamping minimum (−2.0, p = 0.12), inner nodes the maximum of their
//! children (OctoMap's updateInnerOccupancy); the tree is pruned (eight equal leaf children are
//! one node) — exactly the tree OctoMap's toMaxLikelihood + prune would give.
#include <octomap/OcTree.h>
#include <closerange/core/lattice.hpp>
#include <closerange/fuse/cell_bits.hpp>
#include <closerange/fuse/window.hpp>

#include <cstddef>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>

namespace closerange::map {

//! Dense sets to put into a tree; masks have lattice.size() bytes, nonzero = member.
//! A cell in both is occupied. A null `free` means no free nodes.
struct OctreeCells {
  const VoxelMask* occupied = nullptr;  //!< required
  const VoxelMask* free = nullptr;      //!< optional
  //! Optional: a window holding every member of both sets (the caller guarantees it); only its rows
  //! are read. The same tree as without it under that condition.
  const fuse::CellWindow* within = nullptr;
};

//! The same sets as bit sets (CellBits of lattice.size() cells). A cell in both is occupied; a null
//! `free` means no free nodes.
struct OctreeBits {
  const fuse::CellBits* occupied = nullptr;  //!< required
  const fuse::CellBits* free = nullptr;      //!< optional
  //! Optional: a window holding every member of both sets (the caller guarantees it); only its rows are read.
  const fuse::CellWindow* within = nullptr;
};

//! A pruned OctoMap tree built bottom-up from dense masks: a pyramid of per-node codes
//! (unknown / free / occupied / mixed) over the lattice, then one top-down pass writing the
//! nodes a pruned tree has in OctoMap's binary node format (the `.bt` data) — no tree node is
//! allocated until tree() is asked for. Cost: one pass over the lattice (empty rows by a byte OR)
//! plus the pyramid (≈ 1/7 more) plus two bytes per inner node; no per-leaf key descents.
//! Thread safety: const methods may be called from several threads (tree() is built once).
class ObstacleOctree {
 public:
  //! Throws std::invalid_argument when a mask's size differs from the lattice.
  ObstacleOctree(const Lattice& lattice, const OctreeCells& cells);
  //! The same tree from bit sets. Throws std::invalid_argument when a set's size differs from the lattice.
  ObstacleOctree(const Lattice& lattice, const OctreeBits& cells);

  //! The tree as an OctoMap OcTree, read from the node data with OctoMap's reader on first call
  //! (then kept): frames that only write `.bt` files allocate no tree node.
  const octomap::OcTree& tree() const;
  double resolution() const { return resolution_; }
  std::size_t num_nodes() const { return num_nodes_; }
  std::size_t num_leaf_nodes() const { return num_leaf_nodes_; }

  //! Writes a standard `.bt` file. Throws std::runtime_error naming the file when it cannot.
  void write_bt(const std::filesystem::path& path) const;
  //! The `.bt` bytes (what write_bt writes): OctoMap's writeBinaryConst output byte for byte,
  //! serialised here so that no library message is printed per file.
  std::string to_bt_bytes() const;

 private:
  double resolution_;
  std::string node_data_;  //!< the pruned tree in OctoMap's binary node format (what follows "data" in a .bt)
  std::size_t num_nodes_ = 0, num_leaf_nodes_ = 0;
  bool root_occupied_ = false;
  mutable std::once_flag tree_once_;
  mutable std::unique_ptr<octomap::OcTree> tree_;
};

//! The reference construction: OcTree::setNodeValue per member cell (lazy), then
//! updateInnerOccupancy and prune. Slow; the test oracle and the benchmark's baseline.
std::unique_ptr<octomap::OcTree> build_octree_reference(const Lattice& lattice, const OctreeCells& cells);

//! Dense masks of a tree on a lattice: each leaf covers 2^(16 − depth) cells per axis.
struct OctreeMasks {
  VoxelMask occupied;             //!< cells in an occupied leaf
  VoxelMask free;                 //!< cells in a free leaf
  std::size_t outside_cells = 0;  //!< leaf cells outside the lattice (dropped)
};

//! The masks of `tree` on `lattice`. Throws std::invalid_argument when the resolutions differ.
OctreeMasks masks_of(const octomap::OcTree& tree, const Lattice& lattice);

//! Reads a `.bt` file with OctoMap's reader and returns its masks on `lattice`.
//! Throws std::runtime_error naming the file (missing, not a .bt OcTree, other resolution).
OctreeMasks read_bt(const std::filesystem::path& path, const Lattice& lattice);

//! Sets of one fused frame to write (masks on the lattice). `reachable` null = no reach file.
struct FrameSets {
  const VoxelMask* obstacle = nullptr;   //!< O(t), required
  const VoxelMask* measured = nullptr;   //!< M(t), required
  const VoxelMask* free = nullptr;       //!< F(t), required
  const VoxelMask* reachable = nullptr;  //!< C(t), optional (`--save reach`)
};

//! Paths of the files of one frame in `dir`: NNNNNN.bt, NNNNNN.measured.bt, NNNNNN.reach.bt.
struct FrameOctreePaths {
  std::filesystem::path obstacle, measured, reach;
};
FrameOctreePaths frame_octree_paths(const std::filesystem::path& dir, int frame);

//! Writes the frame's files (see the file comment). Throws std::runtime_error naming the file.
FrameOctreePaths write_frame_octrees(const std::filesystem::path& dir, int frame, const Lattice& lattice,
                                     const FrameSets& sets);

}  // namespace closerange::map
