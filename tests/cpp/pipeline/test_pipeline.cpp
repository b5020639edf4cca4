// End-to-end checks of Pipeline::update on the built-in robot with analytic sensor data.
#include <closerange/pipeline.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

namespace closerange {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

//! The built-in robot with one depth camera 2 m behind the platform looking along +x.
PipelineConfig camera_config() {
  PipelineConfig config;
  config.robot.urdf = std::string(CLOSERANGE_DATA_DIR) + "/robots/omni_lwr.urdf";
  config.robot.base_frame = "base_link";
  config.robot.platform = robot::PlatformConfig{1.0, 1.0, 1.5};
  config.resolution = 0.1;
  config.bounds = Box{Vec3(-2.5, -2.5, 0.0), Vec3(2.5, 2.5, 2.2)};
  sensor::Sensor camera;
  camera.name = "cam";
  camera.model = sensor::DepthCamera::from_fov(160, 120, 57 * kDeg, 43 * kDeg, 0.3, 7.0);
  camera.frame = "base_link";
  // Optical frame (z forward, x right, y down) looking along B's +x from (-2, 0, 1).
  Isometry3 T = Isometry3::Identity();
  T.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  T.translation() = Vec3(-2.0, 0.0, 1.0);
  camera.T_frame_sensor = T;
  camera.invalid = sensor::InvalidPolicy::unknown;
  camera.timeout = 0.2;
  config.sensors.push_back(camera);
  return config;
}

sensor::RangeImage flat_image(const sensor::SensorModel& model, float depth) {
  const auto& camera = std::get<sensor::DepthCamera>(model);
  sensor::RangeImage image{camera.width, camera.height, {}};
  image.value.assign(static_cast<std::size_t>(camera.width) * camera.height, depth);
  return image;
}

TEST(Pipeline, WallBeyondTheRobotIsObstacleOnlyWhereReachable) {
  Pipeline pipeline(camera_config());
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(pipeline.robot().joint_names().size()));
  // A wall at x = 1.5 m (3.5 m depth): the robot stands between camera and wall.
  pipeline.set_sensor_frame(0, 0.0, flat_image(pipeline.config().sensors[0].model, 3.5f), q);
  const FrameResult result = pipeline.update(0.0, q, Eigen::VectorXd::Zero(q.size()));

  EXPECT_GT(result.fusion.reachable_voxels, 0u);
  EXPECT_TRUE(result.fusion.stale_sensors.empty());
  // Every obstacle voxel is reachable (O(t) ⊆ C(t)), measured ⊆ obstacle, free ∩ obstacle = ∅.
  for (std::size_t i = 0; i < pipeline.lattice().size(); ++i) {
    if (result.fusion.obstacle[i]) ASSERT_TRUE(result.reach.reachable[i]);
    if (result.fusion.measured[i]) ASSERT_TRUE(result.fusion.obstacle[i]);
    if (result.fusion.free[i]) ASSERT_FALSE(result.fusion.obstacle[i]);
  }
  // The wall's cells near the robot are measured obstacles; the distance bound is below the
  // paper's centre distance plus the voxel error, and never negative.
  ASSERT_TRUE(result.distance.min_distance_bound.has_value());
  EXPECT_GE(*result.distance.min_distance_bound, 0.0);
  EXPECT_LE(*result.distance.min_distance_bound, *result.distance.min_distance + 1e-9);
  EXPECT_GT(result.fusion.measured_voxels, 0u);
  EXPECT_GT(result.timings.total, 0.0);
  EXPECT_GE(result.timings.total, result.timings.reachability);
}

TEST(Pipeline, StaleSensorContributesNothing) {
  Pipeline pipeline(camera_config());
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(pipeline.robot().joint_names().size()));
  pipeline.set_sensor_frame(0, 0.0, flat_image(pipeline.config().sensors[0].model, 3.5f), q);
  const FrameResult result = pipeline.update(1.0, q, Eigen::VectorXd::Zero(q.size()));  // 1 s > timeout 0.2 s
  ASSERT_EQ(result.fusion.stale_sensors.size(), 1u);
  EXPECT_EQ(result.fusion.stale_sensors[0], "cam");
  EXPECT_EQ(result.fusion.obstacle_voxels, 0u);
  EXPECT_EQ(result.fusion.free_voxels, 0u);
  EXPECT_FALSE(result.distance.min_distance.has_value());
}

TEST(Pipeline, RejectsBadInputNamingIt) {
  PipelineConfig config = camera_config();
  config.sensors[0].frame = "no_such_link";
  EXPECT_THROW({ Pipeline p(config); }, std::invalid_argument);
  Pipeline pipeline(camera_config());
  const Eigen::VectorXd q = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(pipeline.robot().joint_names().size()));
  sensor::RangeImage small{10, 10, std::vector<float>(100, 1.0f)};
  try {
    pipeline.set_sensor_frame(0, 0.0, small, q);
    FAIL() << "a wrong image size must throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("cam"), std::string::npos) << e.what();
  }
  Eigen::VectorXd nan_q = q;
  nan_q[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(pipeline.set_sensor_frame(0, 0.0, flat_image(pipeline.config().sensors[0].model, 3.5f), nan_q),
               std::invalid_argument);
}

}  // namespace
}  // namespace closerange
