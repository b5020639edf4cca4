#pragma once
//! Helpers of sensor placement evaluation (SPEC §3.3 `closerange coverage`) that run once per fused frame
//! on the cells of C(t): its members, and the 6-connected components of a set of cells (the blind spots).
#include <closerange/core/voxel_sets.hpp>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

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

}  // namespace closerange::coverage
