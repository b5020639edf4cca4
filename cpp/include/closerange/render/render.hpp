#pragma once
//! Depth rendering of triangle meshes for every sensor kind (used by the self filter and the
//! simulator): z-buffer rasterisation for pinhole cameras, BVH ray casting for scanners.
#include <closerange/core/types.hpp>
#include <closerange/sensor/sensor.hpp>

#include <cstdint>
#include <optional>
#include <vector>

namespace closerange::render {

//! A rendered range image and, per ray, which mesh it hit (−1 = none).
struct Rendering {
  sensor::RangeImage range;      //!< same convention as measured data; NaN where nothing is hit
  std::vector<int32_t> mesh_id;  //!< index into the meshes rendered, row-major like range.value
};

//! Renders meshes given in the sensor frame with the sensor's own projection.
//! Depth cameras: z-buffer rasterisation of pixel centres; scanners: ray casting.
Rendering render(const sensor::SensorModel& model, const std::vector<TriangleMesh>& meshes_sensor);

//! A bounding-volume hierarchy over triangles of several meshes, for ray casting.
//! Immutable after construction; cast() is thread-safe.
class RayCaster {
 public:
  explicit RayCaster(const std::vector<TriangleMesh>& meshes);
  struct Hit {
    double distance = 0.0;  //!< along the unit direction [m]
    int32_t mesh = -1;
    int32_t face = -1;
  };
  //! First hit along origin + t·direction (direction unit), t in (0, max_distance].
  std::optional<Hit> cast(const Vec3& origin, const Vec3& direction, double max_distance) const;

 private:
  struct Node;
  std::vector<Node> nodes_;
  std::vector<Eigen::Vector3f> v0_, e1_, e2_;  // triangles, Möller–Trumbore form
  std::vector<int32_t> mesh_of_, face_of_;
};

}  // namespace closerange::render
