#pragma once
//! Plain value types shared by every stage.
//!
//! Frames legend (names carry their frames, see STYLE.md):
//!   base  B, the map frame: `robot.base_frame`, the platform at the current time
//!   link  a URDF link frame
//!   sensor / cam  a sensor's frame (optical frame for depth cameras: z forward, x right, y down;
//!         laser and lidar frames: x forward, z up)
//! `T_a_b` maps points from frame b into frame a: p_a = T_a_b * p_b.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace closerange {

using Vec3 = Eigen::Vector3d;
using Vec3f = Eigen::Vector3f;
using Vec3i = Eigen::Vector3i;
using Isometry3 = Eigen::Isometry3d;

//! (N, 3) float64 points [m], row-major so that it maps onto a numpy array without a copy.
using Points3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
//! (F, 3) int32 vertex indices of triangles.
using Faces = Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>;

//! A triangle mesh. Invariant: every face index is in [0, vertices.rows()).
struct TriangleMesh {
  Points3 vertices;  //!< (V, 3) [m]
  Faces faces;       //!< (F, 3)
};

//! Returns `mesh` with every vertex mapped by `T_to_from`.
TriangleMesh transformed(const TriangleMesh& mesh, const Isometry3& T_to_from);

//! Concatenates meshes into one (indices re-based).
TriangleMesh merged(const std::vector<TriangleMesh>& meshes);

//! An axis-aligned box [min, max] [m].
struct Box {
  Vec3 min = Vec3::Zero();
  Vec3 max = Vec3::Zero();
};

}  // namespace closerange
