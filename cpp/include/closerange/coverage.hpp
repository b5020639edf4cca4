#pragma once
//! Helpers of sensor placement evaluation (SPEC §3.3 `closerange coverage`) that run once per fused frame
//! on the cells of C(t): its members, the frame's counts and weighted sums, and the 6-connected components of
//! a set of cells (the blind spots).
#include <closerange/core/lattice.hpp>
#include <closerange/core/types.hpp>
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

//! Exact unsigned distances to one triangle mesh, in the mesh's own frame, through a bounding-box hierarchy of its
//! triangles built once.
class MeshDistance {
 public:
  explicit MeshDistance(const TriangleMesh& mesh);
  //! The distance [m] from p to the nearest triangle when it is below `bound` (and that triangle into `nearest`);
  //! else `bound` (the distance is ≥ it). +inf for a mesh without triangles.
  double below(const Vec3& p, double bound, int32_t* nearest = nullptr) const;
  //! The distance [m] from p to triangle t (a `nearest` of below)
  double to_triangle(const Vec3& p, int32_t t) const;
  const Vec3& centre() const { return centre_; }  //!< of a sphere holding every vertex
  double radius() const { return radius_; }
  const std::vector<Vec3>& vertices() const { return vertices_; }
  bool empty() const { return a_.empty(); }

 private:
  struct Node {
    Eigen::AlignedBox3d box;
    int32_t first = 0, count = 0;  //!< a leaf's triangles; an inner node: count 0, children first, first + 1
  };
  //! Fills node `at` with the triangles order[begin, end), splitting them below it
  void build(int32_t at, int32_t begin, int32_t end, std::vector<int32_t>& order, const std::vector<Vec3>& centroid);
  std::vector<Vec3> vertices_, a_, b_, c_;  //!< the triangles' corners, in leaf order
  std::vector<Node> nodes_;
  Vec3 centre_ = Vec3::Zero();
  double radius_ = 0.0;
};

//! Each lattice cell's distance d to the robot's collision surface [m] (SPEC §3.3's weights), frame after frame:
//! exact (MeshDistance per link, in the link's frame) for the links that have not moved in B since the first frame,
//! once per cell; for the moving ones exact at some earlier pose, reused while every moving surface point has
//! moved at most δ ≤ tolerance · (weight_length + d) since (δ: the largest displacement of a vertex, which bounds
//! every surface point's), and searched again beyond. So d is within tolerance · (weight_length + d) of the exact
//! distance, and a weight 1 / (1 + d / weight_length) within a factor 1 ± tolerance of the exact one.
class RobotDistance {
 public:
  //! links: each link's collision mesh in its own frame (RobotModel::collision_mesh)
  RobotDistance(const std::vector<TriangleMesh>& links, const Lattice& lattice, double tolerance, double weight_length);
  //! d of `cells` (flat Lattice indices) with the links at T_base_link. Throws std::invalid_argument for a wrong
  //! number of poses or a cell outside the lattice.
  std::vector<double> distances(const std::vector<Isometry3>& T_base_link, std::span<const int64_t> cells);
  int64_t static_searches = 0, moving_searches = 0;  //!< cells searched exactly, so far

 private:
  //! The static links' distance from p when below `bound`, else `bound`
  double static_distance(const Vec3& p, double bound) const;
  //! The moving links' distance from p when below `bound` (its link and triangle into `nearest`), else `bound`
  double moving_distance(const Vec3& p, double bound, const std::vector<Isometry3>& T,
                         std::pair<int32_t, int32_t>& nearest) const;
  std::vector<MeshDistance> links_;
  Lattice lattice_;
  double tolerance_, weight_length_;
  std::vector<Isometry3> first_;  //!< the links' poses at the first frame
  std::vector<uint8_t> moving_;   //!< per link: it has moved since the first frame
  std::vector<Isometry3> static_T_;
  std::vector<Vec3> centre_;      //!< per link: its bounding sphere's centre in B at the current frame
  std::vector<double> static_d_;  //!< per cell, NaN until searched
  std::vector<double> moving_d_;  //!< per cell: the moving links' distance at its pose's generation (or a lower bound
                                  //!< above static_d_)
  std::vector<int32_t> generation_;  //!< per cell, −1: none
  //! per cell: the moving link and triangle nearest at its last search (−1: none), whose distance at the next search
  //! bounds the search tightly
  std::vector<std::pair<int32_t, int32_t>> nearest_;
  struct Generation {
    std::vector<Isometry3> T;        //!< the links' poses
    double moved = 0.0;              //!< δ to the current frame's poses
    std::vector<double> link_moved;  //!< the same per link (0 for static links)
    bool live = true;                //!< δ below the largest tolerance once; never used again after
  };
  std::vector<Generation> generations_;
  double largest_tolerance_ = 0.0;
};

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
  std::vector<double> unknown_d, near_unknown_d;  //!< their d (the blind spots' nearest distances)
};

//! Counts a frame of a pipeline with PipelineConfig::all_sensor_sets: `d` holds each C(t) cell's distance to
//! the robot [m], in increasing cell order (|C(t)| values). Throws std::invalid_argument when d's length is not
//! |C(t)| or a present sensor's P, O, R or F is not on the lattice.
FrameAccount account(const FrameResult& result, std::span<const double> d, double weight_length, double near);

}  // namespace closerange::coverage
