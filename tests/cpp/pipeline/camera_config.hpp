#pragma once
// The pipeline tests' shared setup: the built-in robot with one depth camera behind the platform, and the laser
// scanner and lidar of the multi-sensor tests.
#include <closerange/pipeline.hpp>

#include <numbers>
#include <string>

namespace closerange::test {

//! The built-in robot with its platform in a 5 × 5 × 2.2 m box at 0.10 m, no sensors.
inline PipelineConfig built_in_robot() {
  PipelineConfig config;
  config.robot.urdf = std::string(CLOSERANGE_DATA_DIR) + "/robots/omni_lwr.urdf";
  config.robot.base_frame = "base_link";
  config.robot.platform = robot::PlatformConfig{1.0, 1.0, 1.5};
  config.resolution = 0.1;
  config.bounds = Box{Vec3(-2.5, -2.5, 0.0), Vec3(2.5, 2.5, 2.2)};
  return config;
}

//! A sensor pose at `origin` looking along B's +x; `optical`: z forward, x right, y down (a camera).
inline Isometry3 looking_along_x(const Vec3& origin, bool optical) {
  Isometry3 T = Isometry3::Identity();
  if (optical) T.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  T.translation() = origin;
  return T;
}

//! A width × height depth camera (57° × 43°, 0.3–7 m) on the base at `origin`, looking along B's +x.
inline sensor::Sensor camera_along_x(const std::string& name, int width, int height, const Vec3& origin,
                                     double timeout) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  sensor::Sensor camera;
  camera.name = name;
  camera.model = sensor::DepthCamera::from_fov(width, height, 57 * kDeg, 43 * kDeg, 0.3, 7.0);
  camera.frame = "base_link";
  camera.T_frame_sensor = looking_along_x(origin, true);
  camera.invalid = sensor::InvalidPolicy::unknown;
  camera.timeout = timeout;
  return camera;
}

//! The built-in robot with one depth camera 2 m behind the platform looking along +x (it sees the robot).
inline PipelineConfig camera_config() {
  PipelineConfig config = built_in_robot();
  config.sensors.push_back(camera_along_x("cam", 160, 120, Vec3(-2.0, 0.0, 1.0), 0.2));
  return config;
}

//! Adds a laser scanner at the platform's front (no return: free) and an upright lidar 1 m above the base.
inline void add_laser_and_lidar(PipelineConfig& config) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  sensor::Sensor laser;
  laser.name = "laser";
  laser.model = sensor::LaserScanner{-2.0, 0.5 * kDeg, 461, 0.05, 8.0};
  laser.frame = "base_link";
  laser.T_frame_sensor = looking_along_x(Vec3(0.6, 0.0, 0.15), false);
  laser.invalid = sensor::InvalidPolicy::free;
  config.sensors.push_back(laser);
  sensor::Sensor lidar;
  lidar.name = "lidar";
  lidar.model = sensor::Lidar{-std::numbers::pi, 4 * kDeg, 90, -15 * kDeg, 5 * kDeg, 7, 0.2, 10.0};
  lidar.frame = "base_link";
  lidar.T_frame_sensor = looking_along_x(Vec3(0.0, 0.0, 1.0), false);
  config.sensors.push_back(lidar);
}

}  // namespace closerange::test
