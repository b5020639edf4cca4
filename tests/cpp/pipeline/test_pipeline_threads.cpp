// threads: 2 — the sensors of one update processed in parallel give the frames a serial pipeline
// gives, over a run where sensors of all three kinds arrive at their own rates while the robot
// moves (new frames, kept frames, staleness, C(t) swept and advanced). `make test-tsan` runs
// these under ThreadSanitizer.
#include "pipeline/camera_config.hpp"

#include <gtest/gtest.h>
#include <closerange/pipeline.hpp>

#include <cmath>
#include <numbers>
#include <vector>

namespace closerange {
namespace {

//! The built-in robot seen by two depth cameras, a laser scanner and a lidar.
PipelineConfig four_sensors(int threads) {
  PipelineConfig config = test::built_in_robot();
  config.threads = threads;
  for (int i = 0; i < 2; ++i)
    config.sensors.push_back(
        test::camera_along_x(i == 0 ? "cam_left" : "cam_right", 80, 60, Vec3(-2.0, i == 0 ? 0.6 : -0.6, 1.2), 0.15));
  test::add_laser_and_lidar(config);
  return config;
}

//! Sensor `s`'s synthetic frame number k: a surface whose distance changes with k.
sensor::RangeImage frame_of(const sensor::SensorModel& model, int s, int k) {
  const int w = std::visit([](const auto& m) { return m.width_rays(); }, model);
  const int h = std::visit([](const auto& m) { return m.height_rays(); }, model);
  sensor::RangeImage image{w, h, std::vector<float>(static_cast<std::size_t>(w) * static_cast<std::size_t>(h))};
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u)
      image.value[static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u)] =
          static_cast<float>(1.5 + 0.3 * s + 0.05 * k + 0.2 * std::sin(0.1 * (u + v + k)));
  return image;
}

TEST(PipelineThreads, TwoThreadsGiveTheSerialFramesOverARunOfAllSensorKinds) {
  Pipeline serial(four_sensors(1)), parallel(four_sensors(2));
  const auto n = static_cast<Eigen::Index>(serial.robot().joint_names().size());
  const int sensors = static_cast<int>(serial.config().sensors.size());
  int stale_frames = 0;
  for (int k = 0; k < 12; ++k) {
    const double t = 0.05 * k;
    Eigen::VectorXd q = Eigen::VectorXd::Zero(n), q_dot = Eigen::VectorXd::Zero(n);
    for (Eigen::Index j = 0; j < n; ++j) {
      q[j] = 0.3 * std::sin(2.0 * t + static_cast<double>(j));
      q_dot[j] = 0.6 * std::cos(2.0 * t + static_cast<double>(j));
    }
    for (int s = 0; s < sensors; ++s) {
      // Sensor s sends every (s + 1)-th frame; cam_right stops after t = 0.25 s and goes stale.
      if (k % (s + 1) != 0 || (s == 1 && k > 5)) continue;
      for (Pipeline* p : {&serial, &parallel}) {
        p->set_sensor_frame(s, t, frame_of(p->config().sensors[static_cast<std::size_t>(s)].model, s, k), q);
      }
    }
    const FrameResult a = serial.update(t, q, q_dot);
    const FrameResult b = parallel.update(t, q, q_dot);
    ASSERT_EQ(a.reachable, b.reachable) << "frame " << k;
    EXPECT_EQ(a.fusion.obstacle, b.fusion.obstacle) << "frame " << k;
    EXPECT_EQ(a.fusion.measured, b.fusion.measured) << "frame " << k;
    EXPECT_EQ(a.fusion.free, b.fusion.free) << "frame " << k;
    EXPECT_EQ(a.fusion.stale_sensors, b.fusion.stale_sensors) << "frame " << k;
    EXPECT_EQ(a.distance.min_distance, b.distance.min_distance) << "frame " << k;
    EXPECT_EQ(a.distance.min_distance_bound, b.distance.min_distance_bound) << "frame " << k;
    stale_frames += a.fusion.stale_sensors.empty() ? 0 : 1;
  }
  EXPECT_GT(stale_frames, 0);  // the run did exercise a stale sensor
}

}  // namespace
}  // namespace closerange
