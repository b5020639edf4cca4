#pragma once
//! Self filter (SPEC §1.4): which measured points belong to the robot.
#include <closerange/core/types.hpp>
#include <closerange/filter/ray_labels.hpp>
#include <closerange/render/render.hpp>
#include <closerange/sensor/sensor.hpp>

#include <optional>
#include <vector>

namespace closerange::filter {

//! The floor plane z = `z` in B; a point less than `margin` above it (or below it) is floor.
struct Floor {
  double z = 0.0;        //!< [m] in B
  double margin = 0.05;  //!< [m]
};

//! Labels every ray of a sensor frame none / obstacle / robot / floor (see RayLabel).
//!
//! A measured point (value · ray) is robot iff it lies within `padding` of the robot's collision
//! geometry — an exact 3D point–triangle distance, so a ray grazing the padded robot that hits
//! something behind it gives an obstacle. The geometry is held per link in its own frame, one BVH
//! per link built once at construction; a frame only moves the links. Candidates are picked fast
//! from a conservative virtual range image of the padded robot: per link, a cut through its BVH of
//! boxes inflated by the padding, placed with the link's pose and projected with the sensor's own
//! model into a tile grid of [near, far] ranges (8 × 8 pixel tiles for cameras, single beams for
//! scanners) — a measurement outside its tile's interval cannot be within the padding. A candidate
//! is tested against the links stamped in its tile whose bounding spheres, inflated by the padding,
//! contain it: moved into the link's frame, it asks the link's BVH for a triangle within the
//! padding. Most robot rays skip that search: a point within the padding of the surface point
//! found for an earlier robot ray (the anchor) is robot, and that ray's triangle is tried first.
//! Likewise a candidate that is no robot point (a person's hand near the arm) bounds its distance
//! to every link of its tile; a later candidate within that distance less the padding of it, in a
//! tile of no other links, is no robot point either (the triangle inequality), without a search.
//! "Within padding" is measured to the surface: a point deeper than the padding inside a link's
//! solid (which no sensor sees) counts as obstacle — the safe side. Too-close returns (finite, below range_min) are
//! tested at their measured point and their value is moved to range_min. Robot wins over floor. Immutable after
//! construction; apply() is const and thread-safe.
class SelfFilter {
 public:
  struct Config {
    double padding = 0.03;  //!< [m] inflation of the collision geometry (SPEC §3.1 robot.padding); ≥ 0
  };
  //! link_meshes_link: the collision mesh of every link in the link's own frame [m]
  //! (RobotModel::collision_mesh(link), link_names() order; empty meshes allowed).
  //! Throws std::invalid_argument naming `padding` when it is negative or not finite, and naming
  //! the link and face for a face index out of range or a non-finite vertex.
  SelfFilter(const Config& config, std::vector<TriangleMesh> link_meshes_link);

  //! T_base_link: the pose in B of every link at the frame's capture time (RobotState::T_base_link),
  //! one per link mesh; T_base_sensor: the sensor frame in B at that time; range: the frame, of the
  //! model's size. Throws std::invalid_argument when the range image's size differs from the model
  //! or T_base_link has the wrong length.
  LabelledRays apply(const std::vector<Isometry3>& T_base_link, const sensor::SensorModel& model,
                     const Isometry3& T_base_sensor, const sensor::RangeImage& range,
                     const std::optional<Floor>& floor = std::nullopt) const;
  //! The same for a configured sensor (its model; T_base_sensor given since the link may move).
  LabelledRays apply(const std::vector<Isometry3>& T_base_link, const sensor::Sensor& sensor,
                     const Isometry3& T_base_sensor, const sensor::RangeImage& range,
                     const std::optional<Floor>& floor = std::nullopt) const {
    return apply(T_base_link, sensor.model, T_base_sensor, range, floor);
  }
  //! The same, into `out`, whose buffers are reused: a caller filtering every frame keeps one
  //! LabelledRays (sized at set-up) and avoids a fresh 5 × (width · height) byte allocation, its
  //! zero fill and, on a first frame, its page faults (≈ 0.7 ms for 640 × 480 on the bench
  //! machine). All of `out` is overwritten; on std::invalid_argument it is left unchanged.
  void apply(const std::vector<Isometry3>& T_base_link, const sensor::SensorModel& model,
             const Isometry3& T_base_sensor, const sensor::RangeImage& range, const std::optional<Floor>& floor,
             LabelledRays& out) const;

  const Config& config() const { return config_; }
  std::size_t link_count() const { return links_.size(); }

  //! One link's geometry in its frame: its BVH and bounding sphere.
  struct Link {
    render::RayCaster bvh;       //!< over the link mesh, in the link frame
    Vec3 centre = Vec3::Zero();  //!< bounding sphere of the mesh, link frame [m]
    double radius = -1.0;        //!< [m]; −1 for a link without triangles
  };

 private:
  Config config_;
  std::vector<Link> links_;
};

}  // namespace closerange::filter
