#pragma once
//! Depth rendering of triangle meshes for every sensor kind (used by the self filter and the
//! simulator): z-buffer rasterisation for pinhole cameras, BVH ray casting for scanners.
#include <closerange/core/types.hpp>
#include <closerange/sensor/sensor.hpp>

#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

namespace closerange::render {

//! A rendered range image and, per ray, which mesh it hit (−1 = none).
struct Rendering {
  sensor::RangeImage range;      //!< same convention as measured data; NaN where nothing is hit
  std::vector<int32_t> mesh_id;  //!< index into the meshes rendered, row-major like range.value
};

//! Nearest geometry to a point (RayCaster::closest).
struct Closest {
  double distance = 0.0;      //!< Euclidean distance from the query point [m]
  Vec3 point = Vec3::Zero();  //!< closest point on the triangle, in the meshes' frame [m]
  int32_t mesh = -1;
  int32_t face = -1;
};

//! A bounding-volume hierarchy over triangles of several meshes, for ray casting and
//! closest-point queries. Binned-SAH build (12 bins, leaves of at most 4 triangles), in double
//! precision. Immutable after construction; cast() and closest() are thread-safe.
//! Throws std::invalid_argument naming the mesh and face for a face index out of range.
class RayCaster {
 public:
  explicit RayCaster(const std::vector<TriangleMesh>& meshes);

  struct Hit {
    double distance = 0.0;  //!< along the unit direction [m]
    int32_t mesh = -1;
    int32_t face = -1;
  };
  //! First hit along origin + t·direction (direction unit), t in (0, max_distance].
  //! Both faces of a triangle are hit (no culling).
  std::optional<Hit> cast(const Vec3& origin, const Vec3& direction, double max_distance) const;
  //! The closest point of all triangles to `point`, if one is within max_distance [m].
  std::optional<Closest> closest(const Vec3& point, double max_distance) const;
  //! Some triangle within max_distance [m] of `point` (distance <= max_distance), or −1: the
  //! search stops at the first one found (nearest boxes first). `hint`: a triangle index returned
  //! before, tested first, then the hierarchy from its leaf upwards (neighbouring queries are
  //! often near the same triangle); −1 for none (the search starts at the root).
  //! Indices are in the internal order (see triangle()). `closest` receives the point of the found
  //! triangle nearest to `point` when given.
  int32_t find_within(const Vec3& point, double max_distance, int32_t hint = -1, Vec3* closest = nullptr) const;
  //! The same answer as find_within (a triangle within max_distance, or −1) and, when there is
  //! none, `distance_bound` receives a lower bound of the distance from `point` to every triangle:
  //! the nearest one's distance if it is below `bound_up_to` [m] (>= max_distance), else
  //! bound_up_to. The search visits the boxes within that bound, not only those within
  //! max_distance: a wider search, whose bound lets a caller decide the points near `point` too.
  int32_t find_within_or_bound(const Vec3& point, double max_distance, double bound_up_to, int32_t hint, Vec3* closest,
                               double& distance_bound) const;
  //! Mesh and face of a triangle in the internal order (an index of find_within()).
  std::pair<int32_t, int32_t> triangle(int32_t index) const { return {mesh_of_[index], face_of_[index]}; }

  //! One node: a box over its triangles; a leaf (count > 0) holds triangles [first, first + count)
  //! of the internal order, an inner node (count == 0) has children first and first + 1.
  struct Node {
    Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
    int32_t first = 0;
    int32_t count = 0;
  };
  //! The hierarchy, root first; empty when there are no triangles.
  const std::vector<Node>& nodes() const { return nodes_; }
  std::size_t triangle_count() const { return v0_.size(); }

 private:
  //! find_within's and find_within_or_bound's one descent: a triangle within sqrt(r2), or −1 with
  //! `best` (>= r2 on entry: the squared distance up to which boxes are visited) shrunk to a lower
  //! bound of the squared distance to every triangle.
  int32_t search(const Vec3& point, double r2, double& best, int32_t hint, Vec3* closest) const;

  std::vector<Node> nodes_;
  std::vector<Vec3> v0_, e1_, e2_;  // triangles, Möller–Trumbore form, in BVH leaf order
  std::vector<int32_t> mesh_of_, face_of_;
  std::vector<int32_t> parent_;   // per node, −1 for the root
  std::vector<int32_t> leaf_of_;  // per triangle (internal order), its leaf node
};

//! Renders meshes given in the sensor frame with the sensor's own projection.
//! Depth camera: z-buffer rasterisation that samples pixel centres exactly (a pixel is covered
//! iff the ray through its centre hits a triangle at z > 1e-6 m; its value is the exact z of that
//! intersection); laser scanner and lidar: one BVH ray cast per beam (distance along the unit ray).
//! No range limits are applied: every hit is reported, also beyond range_max or below range_min.
//! Throws std::invalid_argument for a bad face index or a model with no rays.
Rendering render(const sensor::SensorModel& model, const std::vector<TriangleMesh>& meshes_sensor);

//! The same, into `out`, whose buffers are reused: a caller rendering every frame keeps one
//! Rendering and avoids a fresh 2 × (width · height) allocation (and its page faults) per frame.
//! All of `out` is overwritten; on a throw its contents are unspecified.
void render(const sensor::SensorModel& model, const std::vector<TriangleMesh>& meshes_sensor, Rendering& out);

//! The same rendering by casting every ray of the model through `caster` (built over meshes in
//! the sensor frame). For cameras it is the slow reference of the rasteriser.
Rendering render(const sensor::SensorModel& model, const RayCaster& caster_sensor);

//! Squared distance from p to the triangle (a, b, c), exact (Ericson, Real-Time Collision
//! Detection §5.1.5); `closest` receives the closest point when given.
double point_triangle_distance_squared(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c,
                                       Vec3* closest = nullptr);

}  // namespace closerange::render
