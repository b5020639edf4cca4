// A pipeline computes each sensor's sets into the bits of a retired frame's sets (SensorSlot::spare_sets),
// clearing only the words that frame wrote. Every frame of a run must equal what a pipeline with fresh storage
// gives (a new pipeline fed the same newest frames), serial and with threads: 2, and frames a caller keeps must not
// change when later frames reuse the storage.
#include "pipeline/camera_config.hpp"

#include <gtest/gtest.h>
#include <closerange/pipeline.hpp>

#include <cmath>
#include <numbers>
#include <optional>
#include <vector>

namespace closerange {
namespace {

//! A depth camera, a laser scanner and a lidar; C(t) swept at every frame (no slack), so that a fresh pipeline
//! has the C(t) of a running one.
PipelineConfig three_sensors(int threads) {
  PipelineConfig config = test::built_in_robot();
  config.threads = threads;
  config.reach_slack = 0.0;
  config.background_sweep = false;
  config.sensors.push_back(test::camera_along_x("cam", 80, 60, Vec3(-2.0, 0.4, 1.2), 0.15));
  test::add_laser_and_lidar(config);
  return config;
}

//! Sensor `s`'s frame k: a surface whose distance changes with k, some rays invalid (a different part each frame),
//! so that consecutive frames write different words.
sensor::RangeImage frame_of(const sensor::SensorModel& model, int s, int k) {
  const int w = std::visit([](const auto& m) { return m.width_rays(); }, model);
  const int h = std::visit([](const auto& m) { return m.height_rays(); }, model);
  sensor::RangeImage image{w, h, std::vector<float>(static_cast<std::size_t>(w) * static_cast<std::size_t>(h))};
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const bool invalid = (u + 7 * k) % 23 < 3 + (k % 4);
      image.value[static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u)] =
          invalid ? std::nanf("")
                  : static_cast<float>(1.2 + 0.3 * s + 0.15 * (k % 5) + 0.3 * std::sin(0.1 * (u + v + 3 * k)));
    }
  return image;
}

struct Sent {
  double stamp;
  sensor::RangeImage range;
  Eigen::VectorXd q;
};

void expect_same(const FrameResult& a, const FrameResult& b, int k) {
  ASSERT_EQ(a.reachable, b.reachable) << "frame " << k;
  EXPECT_EQ(a.fusion.obstacle, b.fusion.obstacle) << "frame " << k;
  EXPECT_EQ(a.fusion.measured, b.fusion.measured) << "frame " << k;
  EXPECT_EQ(a.fusion.free, b.fusion.free) << "frame " << k;
  EXPECT_EQ(a.fusion.obstacle_voxels, b.fusion.obstacle_voxels) << "frame " << k;
  EXPECT_EQ(a.fusion.free_voxels, b.fusion.free_voxels) << "frame " << k;
  EXPECT_EQ(a.fusion.stale_sensors, b.fusion.stale_sensors) << "frame " << k;
  EXPECT_EQ(a.distance.min_distance_bound, b.distance.min_distance_bound) << "frame " << k;
  EXPECT_EQ(a.min_distance_unseen_bound, b.min_distance_unseen_bound) << "frame " << k;
}

void run_against_fresh(int threads) {
  Pipeline running(three_sensors(threads));
  const auto n = static_cast<Eigen::Index>(running.robot().joint_names().size());
  const int sensors = static_cast<int>(running.config().sensors.size());
  std::vector<std::optional<Sent>> newest(static_cast<std::size_t>(sensors));
  std::vector<FrameResult> kept, fresh_results;  // the caller holds every frame
  int stale_frames = 0;
  for (int k = 0; k < 14; ++k) {
    const double t = 0.05 * k;
    Eigen::VectorXd q = Eigen::VectorXd::Zero(n), q_dot = Eigen::VectorXd::Zero(n);
    for (Eigen::Index j = 0; j < n; ++j) {
      q[j] = 0.3 * std::sin(2.0 * t + static_cast<double>(j));
      q_dot[j] = 0.6 * std::cos(2.0 * t + static_cast<double>(j));
    }
    for (int s = 0; s < sensors; ++s) {
      // The camera sends every other frame and pauses long enough to go stale at k = 7, 8; the others every frame.
      if ((s == 0 && (k % 2 != 0 || k == 6))) continue;
      Sent sent{t, frame_of(running.config().sensors[static_cast<std::size_t>(s)].model, s, k), q};
      running.set_sensor_frame(s, sent.stamp, sent.range, sent.q);
      newest[static_cast<std::size_t>(s)] = std::move(sent);
    }
    kept.push_back(running.update(t, q, q_dot));
    Pipeline fresh(three_sensors(1));  // its sets computed into new storage
    for (int s = 0; s < sensors; ++s)
      if (const auto& sent = newest[static_cast<std::size_t>(s)])
        fresh.set_sensor_frame(s, sent->stamp, sent->range, sent->q);
    fresh_results.push_back(fresh.update(t, q, q_dot));
    expect_same(kept.back(), fresh_results.back(), k);
    stale_frames += kept.back().fusion.stale_sensors.empty() ? 0 : 1;
  }
  EXPECT_GT(stale_frames, 0);  // the run did exercise a stale sensor
  // The frames the caller kept are as they were when made, though later frames reused the storage.
  for (std::size_t k = 0; k < kept.size(); ++k) expect_same(kept[k], fresh_results[k], static_cast<int>(k));
}

TEST(PipelineRecycle, RecycledSetsGiveTheFramesOfFreshStorage) { run_against_fresh(1); }

// The robot stands (the sweep of C(t) is kept) while every sensor sends a new frame at each update: each sensor's
// new sets are computed into the storage its previous sets just left (one spare per slot), so the fusion must tell
// them apart by more than their address. Every frame equals a fresh pipeline's fed the same newest frames.
TEST(PipelineRecycle, SetsRecycledInPlaceUnderAKeptSweepAreFusedAnew) {
  PipelineConfig config = three_sensors(1);
  config.reach_slack = 0.05;  // the sweep is kept: the robot does not move
  Pipeline running(config);
  const auto n = static_cast<Eigen::Index>(running.robot().joint_names().size());
  const Eigen::VectorXd q = Eigen::VectorXd::Constant(n, 0.2), q_dot = Eigen::VectorXd::Zero(n);
  const int sensors = static_cast<int>(running.config().sensors.size());
  for (int k = 0; k < 8; ++k) {
    const double t = 0.05 * k;
    std::vector<sensor::RangeImage> ranges;
    for (int s = 0; s < sensors; ++s) {
      ranges.push_back(frame_of(running.config().sensors[static_cast<std::size_t>(s)].model, s, k));
      running.set_sensor_frame(s, t, ranges.back(), q);
    }
    const FrameResult got = running.update(t, q, q_dot);
    if (k > 0) {
      EXPECT_FALSE(got.reach_swept) << "frame " << k;  // the kept sweep served
    }
    Pipeline fresh(config);
    for (int s = 0; s < sensors; ++s) fresh.set_sensor_frame(s, t, ranges[static_cast<std::size_t>(s)], q);
    expect_same(got, fresh.update(t, q, q_dot), k);
  }
}

TEST(PipelineRecycle, RecycledSetsGiveTheFramesOfFreshStorageWithTwoThreads) { run_against_fresh(2); }

}  // namespace
}  // namespace closerange
