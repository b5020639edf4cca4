// One fused frame from C++, the path a ROS 2 node takes:
//
//   one_frame [ROBOT.urdf]
//
// The node builds a PipelineConfig from its own parameters (here: the built-in setup's robot
// and its left Kinect, written out below), keeps one Pipeline, and per message calls
// set_sensor_frame (sensor data with the joint state at its capture time) and per control
// cycle update (the current joint state). The YAML setup file of `closerange run` is read by the
// Python package; a C++ node takes the same values from ROS parameters instead.
//
// The frame here is synthetic and needs no bag: a wall 2.2 m in front of the camera.
#include <closerange/pipeline.hpp>

#include <cmath>
#include <cstdio>
#include <exception>
#include <numbers>
#include <string>

namespace {

using closerange::Isometry3;
using closerange::Vec3;

//! The pose `xyz`, `rpy` of a setup file (URDF's R = Rz(yaw)·Ry(pitch)·Rx(roll)).
Isometry3 pose(const Vec3& xyz, double roll, double pitch, double yaw) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
                Eigen::AngleAxisd(roll, Vec3::UnitX()))
                   .toRotationMatrix();
  T.translation() = xyz;
  return T;
}

//! The built-in setup (SPEC §2) with one of its depth cameras.
closerange::PipelineConfig builtin_config(const std::string& urdf) {
  closerange::PipelineConfig config;
  config.robot.urdf = urdf;
  config.robot.base_frame = "base_link";
  config.robot.platform = closerange::robot::PlatformConfig{1.0, 1.0, 1.5};
  config.padding = 0.05;
  config.resolution = 0.10;
  config.horizon = 0.5;
  config.bounds = closerange::Box{Vec3(-2.5, -2.5, 0.0), Vec3(2.5, 2.5, 2.2)};
  config.floor = closerange::filter::Floor{0.0, 0.05};
  closerange::sensor::Sensor camera;
  camera.name = "kinect_left";
  constexpr double kDeg = std::numbers::pi / 180.0;  // from_fov takes radians
  camera.model = closerange::sensor::DepthCamera::from_fov(640, 480, 57.0 * kDeg, 43.0 * kDeg, 0.6, 7.0);
  camera.frame = "base_link";
  camera.T_frame_sensor = pose(Vec3(-0.55, 0.30, 1.90), -2.1255, 0.0, -1.4010);
  camera.invalid = closerange::sensor::InvalidPolicy::unknown;
  camera.noise = closerange::sensor::NoiseModel{0.0, 0.0, 0.0029, 3.0};
  config.sensors.push_back(camera);
  return config;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string urdf = argc > 1 ? argv[1] : std::string(CLOSERANGE_INSTALLED_DATA) + "/robots/omni_lwr.urdf";
  try {
    closerange::Pipeline pipeline(builtin_config(urdf));
    const auto joints = static_cast<Eigen::Index>(pipeline.robot().joint_names().size());
    const Eigen::VectorXd q = Eigen::VectorXd::Zero(joints);  // the joint state (RobotModel::joint_names order)

    // A depth image as a camera driver sends it, converted as closerange does for sensor_msgs/Image:
    // 32FC1 z-depth in metres, every pixel 2.2 m.
    const auto& camera = std::get<closerange::sensor::DepthCamera>(pipeline.config().sensors[0].model);
    closerange::sensor::RangeImage image{
        camera.width, camera.height, std::vector<float>(static_cast<std::size_t>(camera.width * camera.height), 2.2f)};
    pipeline.set_sensor_frame(0, 0.0, std::move(image), q);

    const closerange::FrameResult frame = pipeline.update(0.0, q, Eigen::VectorXd::Zero(joints));
    std::printf("C(t): %zu voxels, O(t): %zu voxels (%zu measured)\n", frame.fusion.reachable_voxels,
                frame.fusion.obstacle_voxels, frame.fusion.measured_voxels);
    if (frame.distance.min_distance) {
      std::printf("min_distance %.3f m (bound %.3f m), link %s\n", *frame.distance.min_distance,
                  frame.distance.min_distance_bound.value_or(NAN), frame.distance.link_name.value_or("?").c_str());
    } else {
      std::printf("min_distance: none (no obstacle within reach)\n");
    }
    std::printf("speed factor %.3f, %.2f ms\n", frame.separation.speed_factor, frame.timings.total);
  } catch (const std::exception& err) {
    std::fprintf(stderr, "one_frame: error: %s\n", err.what());
    return 1;
  }
  return 0;
}
