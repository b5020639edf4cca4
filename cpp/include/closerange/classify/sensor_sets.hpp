#pragma once
//! Per-sensor sets P_i, O_i, R_i, U_i, F_i, V_i on the lattice (SPEC §1.5; paper §4.2.2–4.2.3, eq. 1–2).
//!
//! Semantics shared by both methods, ray by ray. A ray of the sensor's grid is the half-line
//! {t · d : t ≥ 0} in the sensor frame with t the RangeImage's quantity (z-depth for a camera, whose d has
//! z = 1; distance along the beam for a scanner, whose d is a unit vector). Each ray has a free extent
//! [range_min, f) and then a hidden part [f, e] of one kind:
//!   obstacle ray, value m:     f = m − k·σ(m), hidden = obstacle (→ O), e = ∞ (up to the box)
//!   robot ray, value m:        f = m − k·σ(m), hidden = robot (→ R),    e = ∞
//!   floor ray, value m:        f = m − k·σ(m), hidden = unknown (→ U),  e = ∞  (no P, no O: SPEC §1.5)
//!   no return, `unknown`:      f = range_min,  hidden = unknown (→ U),  e = range_max
//!   no return, `free`:         f = range_max − k·σ(range_max), hidden = unknown (→ U), e = range_max
//!   no return, `obstacle`:     f = range_min,  hidden = obstacle (→ O), e = ∞
//! The noise margin k·σ before a measured point is thus hidden, never free (O over-, F under-approximated).
//! A labelled ray whose value is not finite or exceeds range_max counts as a no return; a value below
//! range_min is taken as range_min (SPEC §3.1; the self filter already does this).
//!
//! Voxel sets: P = voxels holding an obstacle point (exact: the points binned with Lattice::cell_of);
//! O / R / U = voxels some ray's hidden part of that kind reaches; V = voxels of the field of view
//! within [range_min, range_max]; F = voxels every ray through which passes beyond them (see FreeSpace).
//! Any method may compute these if it over-approximates O, R, U, keeps P exact and under-approximates F.
#include <closerange/core/lattice.hpp>
#include <closerange/filter/ray_labels.hpp>
#include <closerange/fuse/cell_bits.hpp>
#include <closerange/sensor/sensor.hpp>

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace closerange::classify {

//! What it takes for a sensor to certify a voxel free (SPEC §1.5 `free_space`).
enum class FreeSpace {
  strict,  //!< the rays cover the whole voxel: its footprint lies inside the ray grid, bracketed by rays that
           //!< all pass beyond it, and the voxel lies inside [range_min, range_max]; a planar laser never frees
  paper,   //!< some ray crosses the voxel, and no ray's hidden part reaches it (the paper's choice)
};

//! How the sets are computed.
enum class Method {
  projection,  //!< fast path: each voxel from min-tables over its footprint in the range image (projection.hpp)
  traversal,   //!< reference: per-ray voxel traversal with OctoMap's computeRayKeys (ray_traversal.hpp)
};

//! Which sets a call computes.
enum class Outputs {
  all,          //!< P, O, R, U, F, V
  fusion_only,  //!< P, O and F, what fusion reads (R and U are already out of F); R, U, V are left empty:
                //!< half the memory and writes of a frame (6.9 MB per set at 0.02 m)
};

//! Options of the per-sensor sets.
struct Config {
  FreeSpace free_space = FreeSpace::strict;  //!< strict by default: a voxel is free only where rays cover it
  Method method = Method::projection;        //!< projection: ≥ 20× faster than traversal, and conservative
  //! Optional (lattice.size(),) mask, e.g. the reachability grid C(t): when not empty, only its members are
  //! classified and every set is intersected with it (only C(t) matters downstream). Not owned.
  std::span<const uint8_t> restrict_to = {};
  //! The same restriction as bits (lattice.size() cells), e.g. the pipeline's swept set, instead of a mask: at most
  //! one of restrict_to and restrict_bits may be given. Not owned.
  const fuse::CellBits* restrict_bits = nullptr;
  Outputs outputs = Outputs::all;  //!< all by default: every set of SPEC §1.5
};

//! The per-sensor sets, dense masks on the lattice (Lattice::index), one byte per cell, nonzero = member.
struct SensorSets {
  VoxelMask P;  //!< voxels holding at least one obstacle point (exact)
  VoxelMask O;  //!< occupied or occluded by obstacle rays (over-approximated)
  VoxelMask R;  //!< occupied or occluded by robot rays (over-approximated)
  VoxelMask U;  //!< crossed by invalid rays per the `invalid` policy, or hidden by floor points (over-approximated)
  VoxelMask F;  //!< certified free (under-approximated); F ⊆ V \ (O ∪ R ∪ U)
  VoxelMask V;  //!< in the field of view within [range_min, range_max] (the projection's is a superset)
};

//! The same sets as bits (fuse::CellBits, one bit per cell, Lattice::index): an eighth of the bytes, what a pipeline
//! keeps. A set that `config.outputs` leaves out has size 0.
struct SensorBits {
  fuse::CellBits P, O, R, U, F, V;
  //! The words [written_begin, written_end) of every set: where the last compute_sensor_bits_into may have set bits
  //! (all others are zero), so that the next call into these bits clears only those (sets of another size, e.g.
  //! fresh ones, are cleared whole).
  std::size_t written_begin = 0, written_end = 0;
};

//! Computes the sets of one sensor frame with `config.method`.
//! `T_base_sensor` maps the sensor frame (optical frame for cameras) into B; `sensor.T_frame_sensor` is not used.
//! `rays`: the self filter's output for this frame, of the model's width × height.
//! Throws std::invalid_argument naming the field when sizes disagree or the model is unusable.
SensorSets compute_sensor_sets(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                               const filter::LabelledRays& rays, const Config& config = {});

//! The part of a prepared sensor frame that does not depend on its pose: the min sparse table of the rays' free
//! ends and the frame's obstacle points in the sensor frame. Immutable; shared by every placement of the frame.
struct PreparedTable {
  //! The table's levels, 4 interleaved int16 lanes per ray; allocated without initialisation (each entry is written
  //! once). Level 0 at offset 0, ray (u, v) at 4·(v·width + u): with f a ray's free end floored to whole
  //! millimetres (clamped to [0, 65534]), f − 32768 in the lane of its hidden kind (0 obstacle, 1 robot, 2 unknown;
  //! 32767 in the others) and 32767 − f in lane 3. Then the levels k = min_level … L − 1, L = min(7, floor(log2
  //! width) + 1), each of (width + pad) × (height + pad) entries with pad = 2^min_level − 1: level k's window
  //! starting at (u, v), for u in [−pad, width), v in [−pad, height), at 4·((v + pad)·(width + pad) + u + pad)
  //! within it, holds per lane the min of level 0 over the window of 2^k columns × 2^min(k, floor(log2 height))
  //! rows starting there, clipped to the grid (32767 where that is empty). From a min_level ≥ 2 (a camera's table,
  //! sized to the resolution) L is at most max(min_level + 2, 5): wider footprints read more windows of the top level.
  std::unique_ptr<int16_t[]> table;
  std::size_t table_size = 0;      //!< entries of `table` in use
  std::size_t table_capacity = 0;  //!< entries of `table` allocated (a recycled table's may be more than in use)
  //! The lowest level above 0 that is stored (≥ 1): a camera's footprints at the lattice's resolution never need
  //! narrower windows (fewer levels, e.g. 4 instead of 7 at 0.10 m: 10 MB instead of 17 MB for 640×480); 1 for
  //! scanners (their table is read at every level).
  int min_level = 1;
  //! The obstacle points that may lie in the box: their rays (v·width + u) and values (clamped to range_min).
  std::vector<uint32_t> obstacle_rays;
  std::vector<double> obstacle_values;
  std::vector<uint32_t> obstacle_row_begin;  //!< the points of row v: [obstacle_row_begin[v], [v + 1])
  //! Lidars only (empty otherwise): min tables along each row, for the columns of an upright lidar, stored column by
  //! column (an azimuth column's rows together). Level k (0 ≤ k ≤ row_levels) at offset k·4·width·height holds per
  //! lane, at 4·(u·height + v), the min of the table's level 0 over columns [u, u + 2^k) of row v, where they lie
  //! inside the grid (kNoRay lanes beyond).
  std::vector<int16_t> row_table;
  int row_levels = 0;
};

//! What the projection method needs of one sensor frame and that does not depend on `Config::restrict_to`:
//! the lattice, sensor and pose, the cells of the obstacle points (P before restriction) and the min tables of
//! the rays' free ends. Built once per sensor frame by prepare_rays, then classified against any restriction
//! (e.g. C(t) of every fused frame until the sensor's next frame); moved to another pose by place_prepared,
//! which keeps the table. Immutable; shareable between threads.
struct PreparedRays {
  Lattice lattice;                          //!< the lattice the sets live on (a copy)
  sensor::Sensor sensor;                    //!< the sensor (a copy)
  Isometry3 T_base_sensor;                  //!< sensor (optical) frame → B
  FreeSpace free_space;                     //!< as prepared; compute_sensor_sets uses the config's
  int width = 0, height = 0;                //!< the ray grid
  std::vector<std::size_t> obstacle_cells;  //!< Lattice::index of every obstacle point inside the box (repeats allowed)
  std::shared_ptr<const PreparedTable> rays;  //!< the pose-independent part (never null after prepare_rays)
};

//! Validates the frame as compute_sensor_sets does (all but restrict_to) and prepares it for the projection
//! method (`config.method` and `config.restrict_to` are not used). Throws std::invalid_argument naming the field.
PreparedRays prepare_rays(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                          const filter::LabelledRays& rays, const Config& config = {});

//! As prepare_rays, writing the table into the storage of `recycled` (e.g. the sensor's previous frame's table, or
//! reserve_table's) when nothing else holds it and it is large enough, else into fresh storage: a fresh table's
//! pages are faulted in as it is written (some ms for 10–15 MB), a recycled one's are mapped already. The same
//! preparation bit for bit.
PreparedRays prepare_rays(const Lattice& lattice, const sensor::Sensor& sensor, const Isometry3& T_base_sensor,
                          const filter::LabelledRays& rays, const Config& config,
                          std::shared_ptr<const PreparedTable> recycled);

//! Storage for the table of a frame of `sensor` at `T_base_sensor` (no frame yet: its contents mean nothing), its
//! pages touched: given to prepare_rays as `recycled`, the first frame costs no more than the next ones.
std::shared_ptr<const PreparedTable> reserve_table(const Lattice& lattice, const sensor::Sensor& sensor,
                                                   const Isometry3& T_base_sensor);

//! The sets of a prepared frame by projection, restricted to `config.restrict_to`; bit for bit equal to
//! compute_sensor_sets(lattice, sensor, T_base_sensor, rays, config) with Method::projection.
//! Throws std::invalid_argument when `config.method` is traversal (it needs the rays) or restrict_to's size is wrong.
SensorSets compute_sensor_sets(const PreparedRays& prepared, const Config& config = {});

//! As compute_sensor_sets(prepared, config), into `sets`, whose masks' storage is reused where it is large enough
//! (a retired frame's sets: zeroing pages already mapped costs a fraction of faulting in fresh ones). Masks that
//! `config.outputs` leaves empty are released. Bit for bit the same sets; throws as compute_sensor_sets.
void compute_sensor_sets_into(const PreparedRays& prepared, const Config& config, SensorSets& sets);

//! As compute_sensor_sets_into(prepared, config, ·), as bits: the classification writes them directly (no byte
//! masks), each bit set exactly where that call's mask is nonzero; sets that `config.outputs` leaves out get size 0.
//! The storage of `bits` is reused: a set of the lattice's size is taken to be zero outside the words of the last
//! call's range (SensorBits::written_begin, written_end), so its words must be as that call left them (or zero).
//! Throws as compute_sensor_sets.
void compute_sensor_bits_into(const PreparedRays& prepared, const Config& config, SensorBits& bits);

//! The prepared frame placed at `T_base_sensor` instead (the platform moved, SPEC §1.10): shares the table, bins
//! the obstacle points anew. Bit for bit equal to prepare_rays at that pose. Throws std::invalid_argument when
//! the pose is not finite.
PreparedRays place_prepared(const PreparedRays& prepared, const Isometry3& T_base_sensor);

}  // namespace closerange::classify
