#pragma once
//! Fusion of the per-sensor sets into the obstacle set O(t) (SPEC §1.6, paper eq. 3–4).
//!
//!   Õ_i  = O_i \ ∪_{j≠i} F_j
//!   O(t) = C(t) ∩ ∪_i ( P_i ∪ Õ_i )          obstacle: measured or occluded, reachable
//!   M(t) = C(t) ∩ ∪_i P_i                    measured part of O(t) (M ⊆ O)
//!   F(t) = C(t) ∩ ∪_i F_i \ O(t)             monitored free space
//!   unknown = C(t) \ (O(t) ∪ F(t))
//!
//! R_i and U_i are not inputs: eq. 2 already removed them from F_i, and space occluded only
//! by the robot (R_i) is not an obstacle (paper Fig. 5). Space occluded by the robot *and* by an
//! obstacle lies in O_i, so it is an obstacle unless another sensor sees it free (paper Fig. 6).
#include <closerange/core/lattice.hpp>
#include <closerange/fuse/cell_bits.hpp>
#include <closerange/fuse/window.hpp>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace closerange::fuse {

//! What a stale sensor (SPEC §1.9: newest frame older than its timeout) contributes.
enum class StalePolicy {
  unknown,         //!< SPEC §1.9: no free space, and its old P_i / O_i are dropped too — its space becomes unknown
  keep_obstacles,  //!< no free space, but its old P_i / O_i still count (more obstacles, never fewer)
};

struct FusionConfig {
  StalePolicy stale = StalePolicy::unknown;  //!< SPEC §1.9 reads "its space becomes unknown"
};

//! One sensor's sets on the lattice, by reference (the classify stage owns them).
//! Every mask has lattice.size() bytes, nonzero = member. A null P/O/F is the empty set.
struct SensorSetsView {
  std::string name;              //!< the sensor's name, for `stale_sensors` and error messages
  const VoxelMask* P = nullptr;  //!< voxels holding an obstacle point
  const VoxelMask* O = nullptr;  //!< voxels occupied or occluded by obstacle points (P ⊆ O)
  const VoxelMask* F = nullptr;  //!< voxels certified free: V_i \ (O_i ∪ R_i ∪ U_i)
  bool stale = false;            //!< newest frame older than the sensor's timeout
};

//! The fused sets of one frame. Masks hold 0 or 1 per cell, lattice.size() bytes.
struct FusionResult {
  VoxelMask obstacle;                      //!< O(t)
  VoxelMask measured;                      //!< M(t) = C ∩ ∪ P_i (a subset of O(t))
  VoxelMask free;                          //!< F(t)
  std::size_t reachable_voxels = 0;        //!< |C(t)|
  std::size_t obstacle_voxels = 0;         //!< |O(t)|
  std::size_t measured_voxels = 0;         //!< |M(t)|
  std::size_t occluded_voxels = 0;         //!< |O(t) \ M(t)|
  std::size_t free_voxels = 0;             //!< |F(t)|
  std::size_t unknown_voxels = 0;          //!< |C(t)| − |O(t)| − |F(t)|
  std::vector<std::string> stale_sensors;  //!< names of the sensors treated as stale, input order
  //! Lattice::index of every member of O(t), increasing: filled by the windowed restricted() (what the
  //! distance index is built from without a pass over the box); empty from the other functions.
  std::vector<uint32_t> obstacle_cells;
  //! Per block of 1024 cells: whether fuse_into wrote nonzero cells there (lets a reused result
  //! clear only those blocks next frame). Bookkeeping, not part of the sets.
  std::vector<uint8_t> written_blocks;
};

//! Fuses per-sensor sets (eq. 3–4). `reachable` is C(t). Cost: one pass over the cells of
//! C(t) in blocks; blocks with no reachable cell are skipped without reading the sensor masks.
//! Throws std::invalid_argument naming the sensor and set when a mask has the wrong size,
//! or when more than 255 sensors are given.
//! Thread safety: a pure function of its inputs.
FusionResult fuse(const Lattice& lattice, const VoxelMask& reachable, const std::vector<SensorSetsView>& sensors,
                  const FusionConfig& config = {});

//! The same into `result`, reusing its buffers: what a pipeline calls per frame (a fresh 3 × 6.9 MB
//! at 0.02 m costs more in page faults than the fusion itself).
void fuse_into(const Lattice& lattice, const VoxelMask& reachable, const std::vector<SensorSetsView>& sensors,
               const FusionConfig& config, FusionResult& result);

//! The fused sets within a smaller C(t): `wide` fused with a superset of `reachable` (the same
//! sensor sets), intersected with it. Every formula of eq. 3–4 is C ∩ (something without C), so
//! this equals fusing the sensors with `reachable` itself — at a third of the memory reads.
//! Throws std::invalid_argument when the sizes differ.
FusionResult restricted(const FusionResult& wide, const VoxelMask& reachable);

//! The fused sets of fuse() in one byte per cell (a third of its memory): what a pipeline keeps
//! between frames to restrict to each frame's C(t).
struct PackedFusion {
  static constexpr uint8_t kObstacle = 1, kMeasured = 2, kFree = 4;  //!< the bits of a cell's code
  VoxelMask code;                                                    //!< lattice.size() bytes
  std::vector<std::string> stale_sensors;                            //!< as FusionResult::stale_sensors
};

//! fuse() packed: code = O | M << 1 | F << 2 per cell. Same cost as fuse(), one output mask.
//! Throws as fuse() does.
PackedFusion fuse_packed(const Lattice& lattice, const VoxelMask& reachable, const std::vector<SensorSetsView>& sensors,
                         const FusionConfig& config = {});
//! The same into `result`, reusing its buffer (a fresh 6.9 MB at 0.02 m costs more in page faults
//! than the fusion's reads).
void fuse_packed_into(const Lattice& lattice, const VoxelMask& reachable, const std::vector<SensorSetsView>& sensors,
                      const FusionConfig& config, PackedFusion& result);

//! restricted(fuse(lattice, wide_C, ...), reachable) from the packed fusion `wide` (fused with
//! wide_C ⊇ reachable), visiting only the rows of `within`: a window that holds every member of
//! `wide` and of `reachable` (the bounding window of wide_C; the caller guarantees it). The masks are
//! zero outside it. Also fills `obstacle_cells`. Throws std::invalid_argument when the sizes differ
//! or the window is not inside the lattice.
FusionResult restricted(const Lattice& lattice, const PackedFusion& wide, const VoxelMask& reachable,
                        const CellWindow& within);

//! One sensor's sets as bit sets on the lattice (CellBits of lattice.size() cells), by reference. A null
//! P/O/F is the empty set.
struct SensorBitsView {
  std::string name;             //!< the sensor's name, for `stale_sensors` and error messages
  const CellBits* P = nullptr;  //!< voxels holding an obstacle point
  const CellBits* O = nullptr;  //!< voxels occupied or occluded by obstacle points (P ⊆ O)
  const CellBits* F = nullptr;  //!< voxels certified free
  bool stale = false;           //!< newest frame older than the sensor's timeout
  //! Every member of P, O and F lies in the words [words_begin, words_end) (classify::SensorBits::written_begin,
  //! written_end; the caller guarantees it): fusion reads the sensor's words there only (a laser's sets span a few
  //! rows of the box; recycled bits outside their last range are not even in cache). Clipped to the sets' words.
  std::size_t words_begin = 0, words_end = static_cast<std::size_t>(-1);
};

//! The fused sets of one frame as bit sets (an eighth of FusionResult's memory): what a pipeline's frame holds.
struct FusedBits {
  CellBits obstacle;                       //!< O(t)
  CellBits measured;                       //!< M(t) = C ∩ ∪ P_i (a subset of O(t))
  CellBits free;                           //!< F(t)
  std::size_t reachable_voxels = 0;        //!< |C(t)|
  std::size_t obstacle_voxels = 0;         //!< |O(t)|
  std::size_t measured_voxels = 0;         //!< |M(t)|
  std::size_t occluded_voxels = 0;         //!< |O(t) \ M(t)|
  std::size_t free_voxels = 0;             //!< |F(t)|
  std::size_t unknown_voxels = 0;          //!< |C(t)| − |O(t)| − |F(t)|
  std::vector<std::string> stale_sensors;  //!< names of the sensors treated as stale, input order
};

//! fuse() on bit sets: the same sets (eq. 3–4), 64 cells per word operation, words with no member of
//! `reachable` skipped. Throws std::invalid_argument naming the sensor and set when a set's size differs
//! from `reachable`'s.
FusedBits fuse_bits(const CellBits& reachable, const std::vector<SensorBitsView>& sensors,
                    const FusionConfig& config = {});
//! The same into `result`, reusing its buffers.
void fuse_bits_into(const CellBits& reachable, const std::vector<SensorBitsView>& sensors, const FusionConfig& config,
                    FusedBits& result);
//! `wide` (fused with a superset of `reachable`, the same sensor sets) intersected with `reachable`: equal to
//! fusing with `reachable` itself (every formula of eq. 3–4 is C ∩ something without C). Throws
//! std::invalid_argument when the sizes differ.
FusedBits restricted(const FusedBits& wide, const CellBits& reachable);

//! The same by direct evaluation of the set formulas, cell by cell: the test oracle.
FusionResult fuse_reference(const Lattice& lattice, const VoxelMask& reachable,
                            const std::vector<SensorSetsView>& sensors, const FusionConfig& config = {});

}  // namespace closerange::fuse
