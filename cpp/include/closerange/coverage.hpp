#pragma once
//! Helpers of sensor placement evaluation (SPEC §3.3 `closerange coverage`) that run once per fused frame
//! on the cells of C(t): its members, the frame's counts and weighted sums, and the 6-connected components of
//! a set of cells (the blind spots).
#include <closerange/core/voxel_sets.hpp>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace closerange {
struct FrameResult;
}

namespace closerange::coverage {

//! The indices of the set cells of `mask`, increasing (64 cells at a time where none is set).
std::vector<int64_t> members(const VoxelMask& mask);

//! The 6-connected components of a set of lattice cells.
struct Components {
  //! One per cell: its component, 0-based, numbered by each component's first cell in increasing index
  //! order (the raster order of scipy.ndimage.label, whose labels are these + 1)
  std::vector<int32_t> label;
  std::vector<int64_t> size;  //!< cells per component
};

//! The components of `cells` (flat Lattice::index values, strictly increasing) on a lattice of nx × ny × nz
//! cells (x fastest). Throws std::invalid_argument when cells are not strictly increasing or not in the lattice.
Components components(std::span<const int64_t> cells, int64_t nx, int64_t ny, int64_t nz);

//! One component of `components`: its number, size and centroid.
struct Spot {
  int32_t label = 0;
  int64_t size = 0;
  //! [m] the mean of its cells' centres ((cell + min_cell + 0.5) · resolution), summed in increasing index
  //! order and divided by the size: the same double numpy's mean over axis 0 of those centres gives
  std::array<double, 3> centroid{};
};

//! The `count` largest components of `c` (ties: the lower number first), largest first; `cells` and nx, ny
//! as given to `components`, `min_cell` the lattice's, `resolution` [m].
std::vector<Spot> largest(const Components& c, std::span<const int64_t> cells, int64_t nx, int64_t ny,
                          const std::array<int64_t, 3>& min_cell, double resolution, std::size_t count);

//! The sum numpy's np.add.reduce gives for a contiguous float64 array (its pairwise summation: blocks of up to
//! 128 in eight running sums, halves above), bit for bit: the frame's weighted sums equal the numpy path's.
double pairwise_sum(std::span<const double> a);

//! One fused frame's classes on C(t) (SPEC §3.3; docs/coverage.md), counted in one pass over C(t)'s cells.
struct FrameAccount {
  int64_t reachable = 0, observed = 0, observed_2plus = 0, robot_hidden = 0;  //!< |class ∩ C(t)|
  //! the same weighted by w = 1 / (1 + d / weight_length), each a pairwise_sum of the class's weights in
  //! increasing cell order (what numpy's w[mask].sum() gives)
  double w_reachable = 0, w_observed = 0, w_observed_2plus = 0, w_robot_hidden = 0;
  std::vector<uint8_t> present;  //!< per sensor (config order): it has sets at this frame (not stale, a frame)
  //! per sensor: cells observed by it, and by it and no other sensor (0 where absent); weighted the same way
  std::vector<int64_t> sensor_observed, sensor_unique;
  std::vector<double> sensor_w_observed, sensor_w_unique;
  //! the unknown cells (flat Lattice indices, increasing), and those of them with d ≤ near
  std::vector<int64_t> unknown, near_unknown;
};

//! Counts a frame of a pipeline with PipelineConfig::all_sensor_sets: `d` holds each C(t) cell's distance to
//! the robot [m], in increasing cell order (|C(t)| values). Throws std::invalid_argument when d's length is not
//! |C(t)| or a present sensor's P, O, R or F is not on the lattice.
FrameAccount account(const FrameResult& result, std::span<const double> d, double weight_length, double near);

}  // namespace closerange::coverage
