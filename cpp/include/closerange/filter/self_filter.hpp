#pragma once
//! Self filter (SPEC §1.4): which measured points belong to the robot.
#include <closerange/core/types.hpp>
#include <closerange/filter/ray_labels.hpp>
#include <closerange/sensor/sensor.hpp>

#include <optional>
#include <vector>

namespace closerange::filter {

//! The floor plane z = `z` in B; a point less than `margin` above it (or below it) is floor.
struct Floor {
  double z = 0.0;       //!< [m] in B
  double margin = 0.05; //!< [m]
};

//! Labels every ray of a sensor frame none / obstacle / robot / floor (see RayLabel).
//!
//! A measured point (value · ray) is robot iff it lies within `padding` of the robot's collision
//! geometry — an exact 3D point–triangle distance (BVH closest-point query), so a ray grazing the
//! padded robot that hits something behind it gives an obstacle. Candidates are picked fast from a
//! conservative virtual range image of the padded robot: BVH boxes inflated by the padding,
//! projected with the sensor's own model into a tile grid of [near, far] ranges (8 × 8 pixel tiles
//! for cameras, single beams for scanners) — a measurement outside its tile's interval cannot be
//! within the padding. A candidate whose ray hits the rendered (unpadded) robot within `padding`
//! of the measurement is robot at once (the rendered hit is a robot point); others get the exact
//! query. "Within padding" is measured to the surface: a point deeper than the padding inside a
//! link's solid (which no sensor sees) counts as obstacle — the safe side. Too-close returns (finite, below range_min) are tested at their measured point and
//! their value is moved to range_min. Robot wins over floor.
//! Stateless apart from its Config; apply() is const and thread-safe.
class SelfFilter {
 public:
  struct Config {
    double padding = 0.03;  //!< [m] inflation of the collision geometry (SPEC §3.1 robot.padding); ≥ 0
  };
  //! Throws std::invalid_argument naming `padding` when it is negative or not finite.
  explicit SelfFilter(const Config& config);

  //! meshes_base: collision geometry in B at the frame's capture time, one mesh per link (empty
  //! meshes allowed); T_base_sensor: the sensor frame in B at that time; range: the frame, of the
  //! model's size. Throws std::invalid_argument when the range image's size differs from the model.
  LabelledRays apply(const std::vector<TriangleMesh>& meshes_base, const sensor::SensorModel& model,
                     const Isometry3& T_base_sensor, const sensor::RangeImage& range,
                     const std::optional<Floor>& floor = std::nullopt) const;
  //! The same for a configured sensor (its model; T_base_sensor given since the link may move).
  LabelledRays apply(const std::vector<TriangleMesh>& meshes_base, const sensor::Sensor& sensor,
                     const Isometry3& T_base_sensor, const sensor::RangeImage& range,
                     const std::optional<Floor>& floor = std::nullopt) const {
    return apply(meshes_base, sensor.model, T_base_sensor, range, floor);
  }

  const Config& config() const { return config_; }

 private:
  Config config_;
};

}  // namespace closerange::filter
