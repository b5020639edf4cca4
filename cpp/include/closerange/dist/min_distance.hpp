#pragma once
//! Minimum distance between the robot and the obstacle set O(t) (SPEC §1.8, paper §4.3).
//!
//! Two distances per frame:
//!  (a) `min_distance` — the paper's definition: the minimum over robot surface sample points
//!      and centres of obstacle voxels. Differs from the distance to the obstacle inside the
//!      voxels by up to ±(√3/2)·r (paper eq. 5), and by the sample spacing on the robot side.
//!  (b) `min_distance_bound` — a guaranteed lower bound: the exact distance from the robot's
//!      collision geometry (triangle meshes in B, one per link) to the union of the obstacle
//!      voxels' boxes (exact triangle–box distances: separating-axis overlap test, then the
//!      vertex–face and edge–edge feature pairs). Anything inside O(t) lies in those boxes, so
//!      the true distance is never smaller. Where a link's sample points are nearer to the boxes
//!      than its mesh (samples off the mesh), the smaller value is reported: still a lower bound.
//!
//! Pruning: only *boundary* obstacle cells (an obstacle cell with a face neighbour that is not
//! an obstacle cell) can be nearest to a point outside O(t), or nearest to a mesh with no vertex
//! inside an obstacle cell; a point inside an obstacle cell has that cell's centre as its nearest
//! centre, a mesh with a vertex there has distance 0. Boundary cells are grouped into blocks of
//! 8³ cells with tight bounding boxes; a query visits blocks nearest first and skips every block
//! (and cell) whose box is no nearer than the best distance found so far for the same link — tested
//! once for a group of 8 faces or sample points, then per face or point; a face also skips a cell whose
//! centre's distance to it, less the box's extent towards it, is no nearer. Every skip is one the
//! cell-by-cell search would make: the same results.
#include <closerange/core/lattice.hpp>
#include <closerange/core/types.hpp>
#include <closerange/fuse/cell_bits.hpp>
#include <closerange/fuse/window.hpp>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace closerange::dist {

//! The robot at one joint state, in B (what the robot stage gives per frame).
struct RobotGeometry {
  Points3 sample_points_base;                  //!< (N, 3) float64 [m], surface sample points in B
  std::vector<int> link_of_point;              //!< (N,) link index of each sample point, ≥ 0
  std::vector<TriangleMesh> link_meshes_base;  //!< per link index: collision geometry in B [m] (empty = none)
  std::vector<std::string> link_names;         //!< optional, per link index, for the result
};

//! A spatial index of the obstacle voxels of one frame. Copies what it needs from the mask,
//! so the mask may be dropped after construction. Immutable: queries are thread-safe.
class ObstacleIndex {
 public:
  //! Throws std::invalid_argument when the mask's size differs from the lattice.
  ObstacleIndex(const Lattice& lattice, const VoxelMask& obstacle);
  //! The same reading only the rows of `within`, when every member of `obstacle` lies there (the
  //! caller guarantees it: members outside are not indexed). Equal to the index of the whole mask then.
  //! Throws std::invalid_argument also when the window is not inside the lattice.
  ObstacleIndex(const Lattice& lattice, const VoxelMask& obstacle, const fuse::CellWindow& within);
  //! The index of the members of `local`, a set on the cells of `window` alone (window.size() bytes,
  //! index ((z − lo.z)·wy + (y − lo.y))·wx + (x − lo.x), nonzero = member); nothing outside the window
  //! is a member. Throws std::invalid_argument when the sizes differ or the window is not inside.
  ObstacleIndex(const Lattice& lattice, const fuse::CellWindow& window, const VoxelMask& local);

  //! The index of the members of `set` (a bit set of lattice.size() cells) inside `within`: equal to the
  //! index of those members as a mask read through the window (its faces count as the lattice's, members
  //! outside are not indexed). Throws std::invalid_argument when the size differs or the window is not inside.
  ObstacleIndex(const Lattice& lattice, const fuse::CellBits& set, const fuse::CellWindow& within);

  const Lattice& lattice() const { return lattice_; }
  bool empty() const { return obstacle_voxels_ == 0; }
  std::size_t obstacle_voxels() const { return obstacle_voxels_; }
  std::size_t boundary_voxels() const { return centres_.size(); }
  //! Whether p [m] lies in an obstacle cell.
  bool in_obstacle(const Vec3& p) const;

  struct Block {
    Vec3 centre_lo, centre_hi;       //!< bounding box of its cells' centres [m]
    std::size_t begin = 0, end = 0;  //!< range in centres()
  };
  const std::vector<Block>& blocks() const { return blocks_; }
  const std::vector<Vec3>& centres() const { return centres_; }  //!< boundary cell centres, by block

 private:
  static void check_window(const Lattice& lattice, const fuse::CellWindow& window);
  //! Indexes the window `w`'s members: cell (x, y, z) of it is first[(z − lo.z)·sz + (y − lo.y)·sy + x − lo.x].
  void build(const fuse::CellWindow& w, const uint8_t* first, std::size_t sy, std::size_t sz);
  //! The blocks and centres from the boundary cells (block, Lattice::index) in increasing index order and
  //! block_count[b + 1] = the boundary cells of block b.
  void finish(const std::vector<std::pair<uint32_t, uint32_t>>& boundary, std::vector<uint32_t>& block_count);

  Lattice lattice_;
  std::vector<uint64_t> obstacle_bits_;  // bit k of word k/64: cell k is an obstacle
  std::size_t obstacle_voxels_ = 0;
  std::vector<Block> blocks_;
  std::vector<Vec3> centres_;
};

//! Options of one query.
struct DistanceRequest {
  bool compute_bound = true;  //!< (b) from the meshes; off: `min_distance_bound` only from the sample points' boxes
};

//! Per-link minimum distances (none when the link has no samples / no geometry, or O(t) is empty).
struct LinkDistance {
  std::optional<double> min_distance;        //!< (a) from this link's samples [m]
  std::optional<double> min_distance_bound;  //!< (b) from this link's mesh (and samples) [m]
};

//! Every distance is none when O(t) is empty.
struct DistanceResult {
  std::optional<double> min_distance;        //!< (a) [m]
  std::optional<Vec3> robot_point;           //!< sample point of (a), in B [m]
  std::optional<Vec3> obstacle_point;        //!< obstacle voxel centre of (a), in B [m]
  std::optional<int> link;                   //!< link of (a)
  std::optional<std::string> link_name;      //!< its name, when names were given
  std::optional<double> min_distance_bound;  //!< (b) [m], ≤ the true distance
  std::optional<Vec3> bound_robot_point;     //!< point on the robot's geometry of (b) [m]
  std::optional<Vec3> bound_obstacle_point;  //!< point on an obstacle voxel's box of (b) [m]
  std::optional<int> bound_link;             //!< link of (b)
  std::vector<LinkDistance> links;           //!< per link index
  std::size_t obstacle_voxels = 0;           //!< |O(t)|
  std::size_t boundary_voxels = 0;           //!< obstacle cells the search considered
};

//! Minimum distance between the robot and the indexed obstacles. Throws std::invalid_argument
//! naming the field for inconsistent input (link_of_point length, negative link, NaN point).
DistanceResult min_distance(const RobotGeometry& robot, const ObstacleIndex& obstacles,
                            const DistanceRequest& request = {});

//! All-pairs reference for (a) over every obstacle cell (not only boundary cells): the test oracle.
DistanceResult min_distance_brute_force(const RobotGeometry& robot, const Lattice& lattice, const VoxelMask& obstacle);

}  // namespace closerange::dist
